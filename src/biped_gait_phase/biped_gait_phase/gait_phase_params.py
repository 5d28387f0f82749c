"""The gait-phase detector's parameters, as data (no rclpy): ranges, units and descriptions.

``PARAM_SPECS`` are the node's parameters of :class:`DetectorParams`; the pure closed loop
(``biped_bringup.core_loop``) takes overrides in the same names.
"""

from __future__ import annotations

from biped_common.params import specs_for_dataclass
from biped_gait_phase.detector import DetectorParams

PARAM_TABLE = {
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
PARAM_SPECS = specs_for_dataclass(DetectorParams, PARAM_TABLE)
