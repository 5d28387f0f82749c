"""The gait-phase node's parameters: each one's default, range and description. No rclpy.

``DETECTOR_SPECS`` come from the pure dataclass :class:`DetectorParams`, ``SUPERVISOR_SPECS``
from :class:`GaitPhaseSupervision`, with the ranges and descriptions of the tables here;
``NODE_SPECS`` are the shell's own (start-up, messages). ``config/biped_gait_phase.yaml`` holds
the same defaults (``tests/test_config_defaults.py``); :mod:`biped_common.params_ros` declares
them.
"""

from __future__ import annotations

from typing import Any

from biped_common.params import ParamSpec, build_dataclass, specs_for_dataclass
from biped_common.topics import RELIABILITY_CHOICES
from biped_gait_phase.detector import DetectorParams
from biped_gait_phase.supervisor import GaitPhaseSupervision

NODE_NAME = 'biped_gait_phase'

DETECTOR_TABLE: dict[str, dict[str, Any]] = {
    'make_threshold_n': dict(description='foot load that starts a contact [N]',
                             low=0.0, high=1.0e4),
    'break_threshold_n': dict(description='foot load that ends a contact [N] (< make)',
                              low=0.0, high=1.0e4),
    'min_hold_s': dict(description='time a threshold must hold before contact changes [s]',
                       low=0.0, high=1.0),
    'bounce_timeout_s': dict(description='weight-accepting foot off longer than this swings '
                                         'again [s]', low=1.0e-4, high=10.0),
    'max_gap_s': dict(description='sample spacing counted as a gap [s]', low=1.0e-4, high=10.0),
}
SUPERVISOR_TABLE: dict[str, dict[str, Any]] = {
    'state_timeout_s': dict(description='wall time without /foot_contacts after which the '
                            'simulator is reported gone [s]', low=1e-3, high=3600.0),
    'status_period_s': dict(description='wall time between two /gait_phase/status reports; a '
                            'change goes out at once [s]', low=1e-3, high=3600.0),
}
NODE_SPECS = [
    ParamSpec('min_phase_readers', 1, 'before the first /gait_phase, wait (up to 5 s) until '
              'this many readers are matched (2 with a recorder)', low=0, high=100),
    ParamSpec('fast_cdr', True, 'decode /foot_contacts from raw bytes and publish /gait_phase '
              'as CDR bytes (biped_common.fastcdr); false: rclpy message objects (same '
              'messages, slower)'),
    ParamSpec('qos_reliability', 'reliable', 'subscription to /foot_contacts: reliable, or '
              'best_effort (realtime over a lossy link: lost samples are not retransmitted; '
              'publishers stay reliable)', choices=RELIABILITY_CHOICES),
]
DETECTOR_SPECS = specs_for_dataclass(DetectorParams, DETECTOR_TABLE)
SUPERVISOR_SPECS = specs_for_dataclass(GaitPhaseSupervision, SUPERVISOR_TABLE)
ALL_SPECS = DETECTOR_SPECS + SUPERVISOR_SPECS + NODE_SPECS


def build_params(values: dict[str, Any]) -> tuple[DetectorParams, GaitPhaseSupervision]:
    """The node's two parameter sets from its declared ``values`` (name -> value).

    Raises
    ------
    ParameterError
        For a value a dataclass rejects.
    """
    return (build_dataclass(DetectorParams, DETECTOR_SPECS, values),
            build_dataclass(GaitPhaseSupervision, SUPERVISOR_SPECS, values))
