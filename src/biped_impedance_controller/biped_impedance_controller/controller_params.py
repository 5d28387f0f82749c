"""The controller node's parameters: each one's default, range and description. No rclpy.

``CONTROLLER_SPECS`` and ``GAIT_SPECS`` (prefix ``gait.``) come from the pure dataclasses
:class:`ControllerParams` and :class:`GaitParams`, ``SUPERVISOR_SPECS`` from
:class:`SupervisorParams` (fault supervision, top level), with the ranges and descriptions of
the tables here; ``NODE_SPECS`` are the shell's own (status, start-up, messages).
``config/biped_impedance_controller.yaml`` holds the same defaults
(``tests/unit/test_config_defaults.py``); :mod:`biped_common.params_ros` declares them;
the pure closed loop (``biped_bringup.core_loop``) takes overrides in the same names.
"""

from __future__ import annotations

from typing import Any

from biped_common.params import ParameterError, ParamSpec, build_dataclass, specs_for_dataclass
from biped_common.topics import RELIABILITY_CHOICES
from biped_model.kinematics import UnreachableError

from biped_impedance_controller.controller import (MODES, MODULATIONS, ControllerParams,
                                                   WalkingController)
from biped_impedance_controller.gait import GaitParams
from biped_impedance_controller.supervisor import SupervisorParams

NODE_NAME = 'biped_impedance_controller'
#: plans larger than this are announced before they are made (~50 us per sample here)
SLOW_PLAN_SAMPLES = 100_000

_POS = {'low': 1e-9, 'high': 1e6}   # positive: the dataclass rejects 0 (ROS ranges are closed)
CONTROLLER_TABLE: dict[str, dict[str, Any]] = {
    'mode': {'description': 'control law: ' + ', '.join(MODES), 'choices': MODES},
    'modulation': {'description': 'mode impedance, the foot impedance at the strike: '
                   'weight_acceptance = wa_mass, wa_natural_frequency at '
                   'modulation_damping_ratio; paper_literal = the swing mass and stiffness, '
                   'only the damping ratio changes (Section 3.4)', 'choices': MODULATIONS},
    'control_period_s': {'description': "control period T [s]: the simulator's dt x "
                         'steps_per_control (checked on the state stamps: exit 2 otherwise)',
                         'low': 1e-5, 'high': 1.0},
    'swing_mass': {'description': 'swing foot impedance mass (x, z, pitch) [kg, kg, kg m^2]',
                   'length': 3, **_POS},
    'swing_natural_frequency': {'description': 'swing impedance sqrt(K/M) [rad/s]',
                                'length': 3, **_POS},
    'swing_damping_ratio': {'description': 'swing impedance damping ratio', **_POS},
    'modulation_damping_ratio': {'description': 'damping ratio at heel strike (paper: 50)',
                                 **_POS},
    'wa_mass': {'description': 'weight-acceptance impedance mass [kg, kg, kg m^2]',
                'length': 3, **_POS},
    'wa_natural_frequency': {'description': 'weight-acceptance impedance sqrt(K/M) [rad/s]',
                             'length': 3, **_POS},
    'target_weight_fraction': {'description': 'w_t at the end of weight acceptance, fraction '
                                              'of the robot weight', 'low': 0.0, 'high': 1.0},
    'base_mass': {'description': 'base impedance mass (x, z, pitch)', 'length': 3, **_POS},
    'base_natural_frequency': {'description': 'base impedance sqrt(K/M) [rad/s]', 'length': 3,
                               **_POS},
    'base_damping_ratio': {'description': 'base impedance damping ratio', **_POS},
    'ct_natural_frequency': {'description': 'computed-torque joint PD bandwidth (hip, knee, '
                                            'ankle) [rad/s]', 'length': 3, **_POS},
    'ct_swing_natural_frequency': {'description': 'computed-torque joint PD bandwidth of the '
                                                  'swinging / weight-accepting leg [rad/s]',
                                   'length': 3, **_POS},
    'ct_damping_ratio': {'description': 'computed-torque joint PD damping ratio', **_POS},
    'torque_limit': {'description': 'commanded torque clip [N m]', **_POS},
    'fall_height_m': {'description': 'hip height below which the robot has fallen [m]',
                      **_POS},
    'fall_pitch_rad': {'description': 'base pitch beyond which the robot has fallen [rad]',
                       **_POS},
    'strike_timeout_s': {'description': 'assume the strike this long after the planned '
                                        'touchdown [s]', **_POS},
    'min_weight_acceptance_s': {'description': 'shortest weight acceptance [s]', **_POS},
    'min_swing_fraction': {'description': 'contacts before this fraction of the swing are not '
                                          'strikes', 'low': 0.0, 'high': 1.0},
    'force_filter_hz': {'description': 'low-pass cutoff of the pad wrenches [Hz]', **_POS},
    'cop_margin_m': {'description': 'stance CoP margin inside the sole [m]', **_POS},
    'model_base_mass_error_pct': {'description': "model mismatch: the controller's model has "
                                  'the base mass off by this much (the simulated robot does '
                                  'not change) [%]', 'low': -90.0, 'high': 1000.0},
}
GAIT_TABLE: dict[str, dict[str, Any]] = {
    'hip_height_m': {'description': 'nominal hip height [m]', 'low': 0.3, 'high': 0.7},
    'stand_time_s': {'description': 'standing time before the first step [s]', **_POS},
    'first_leg': {'description': 'leg lifted first', 'choices': ('left', 'right')},
    'first_step_length_m': {'description': 'first gait foot displacement [m]', **_POS},
    'first_swing_s': {'description': 'first gait swing duration [s]', **_POS},
    'first_step_height_m': {'description': 'first gait foot lift [m]', **_POS},
    'step_length_m': {'description': 'foot displacement from the second gait [m]', **_POS},
    'swing_s': {'description': 'swing duration from the second gait [s]', **_POS},
    'step_height_m': {'description': 'foot lift from the second gait [m]', **_POS},
    'weight_acceptance_s': {'description': 'weight acceptance after each strike [s]', **_POS},
    'n_steps': {'description': 'number of steps', 'low': 0, 'high': 10000},
    'touchdown_speed_m_s': {'description': 'vertical foot speed at touchdown [m/s]', **_POS},
    'max_reach_below_m': {'description': 'swing keeps descending this far below the '
                                         'expected ground [m]', **_POS},
    'horizontal_start_fraction': {'description': 'swing fraction at which the horizontal '
                                                 'motion starts', 'low': 0.0, 'high': 0.9},
    'horizontal_fraction': {'description': 'swing fraction at which the horizontal '
                                           'motion ends',
                            'low': 0.1, 'high': 1.0},
    'pad_thickness_m': {'description': 't_pad known to the controller [m]', **_POS},
    'stance_compression_m': {'description': 'expected pad compression under load [m]',
                             **_POS},
    'plan_dt_s': {'description': 'base trajectory sample period [s]', 'low': 1e-4,
                  'high': 0.1},
}

SUPERVISOR_TABLE: dict[str, dict[str, Any]] = {
    'status_period_steps': {'description': 'steps between status reports', 'low': 1,
                            'high': 10 ** 9},
    'max_pending_steps': {'description': 'incomplete steps kept while waiting for their '
                          'inputs', 'low': 1, 'high': 10 ** 6},
    'state_timeout_s': {'description': 'wall time without /joint_states after which the '
                        'simulator is reported gone [s]', 'low': 1e-3, 'high': 3600.0},
    'phase_timeout_s': {'description': 'wall time a step with its state complete waits for '
                        "/gait_phase before the phase fallback (keep below the simulator's "
                        'command_timeout) [s]', 'low': 1e-3, 'high': 60.0},
    'phase_hold_s': {'description': 'simulated time the last known gait phases stand in for a '
                     'missing /gait_phase; then the joint hold [s]', 'low': 0.0, 'high': 60.0},
    'join_threshold_s': {'description': 'a first state stamped later than this means the '
                         'controller joined a running simulation: joint hold, not the gait '
                         'plan [s]', 'low': 0.0, 'high': 1e7},
    'hold_stiffness': {'description': 'joint hold stiffness (hip, knee, ankle) [N m/rad]',
                       'low': 0.0, 'high': 1e5, 'length': 3},
    'hold_damping': {'description': 'joint hold damping (hip, knee, ankle) [N m s/rad]',
                     'low': 0.0, 'high': 1e4, 'length': 3},
}
NODE_SPECS = [
    ParamSpec('min_command_readers', 1, 'before its first command, wait (up to 5 s) until this '
              'many readers are matched on /joint_commands (2 with a recorder)', low=0, high=100),
    ParamSpec('qos_reliability', 'reliable', 'subscriptions to the loop topics: reliable, or '
              'best_effort (realtime over a lossy link: lost samples are not retransmitted; '
              'publishers stay reliable)', choices=RELIABILITY_CHOICES),
    ParamSpec('fast_cdr', True, 'decode the five inputs from raw bytes and publish '
              '/joint_commands as CDR bytes (biped_common.fastcdr); false: rclpy message '
              'objects (same messages, slower)'),
]
CONTROLLER_SPECS = specs_for_dataclass(ControllerParams, CONTROLLER_TABLE)
GAIT_SPECS = specs_for_dataclass(GaitParams, GAIT_TABLE, prefix='gait.')
SUPERVISOR_SPECS = specs_for_dataclass(SupervisorParams, SUPERVISOR_TABLE)
ALL_SPECS = CONTROLLER_SPECS + GAIT_SPECS + SUPERVISOR_SPECS + NODE_SPECS


def build_params(values: dict[str, Any]) -> tuple[ControllerParams, GaitParams, SupervisorParams]:
    """The node's three parameter sets from its declared ``values`` (name -> value).

    Raises
    ------
    ParameterError
        For a value a dataclass rejects.
    """
    return (build_dataclass(ControllerParams, CONTROLLER_SPECS, values),
            build_dataclass(GaitParams, GAIT_SPECS, values),
            build_dataclass(SupervisorParams, SUPERVISOR_SPECS, values))


def slow_plan_notice(gait: GaitParams) -> str | None:
    """The line that says why nothing happens for a while: planning ``gait`` takes about
    50 us per sample, announced above :data:`SLOW_PLAN_SAMPLES`; None for a quick plan."""
    if gait.plan_samples <= SLOW_PLAN_SAMPLES:
        return None
    return (f'planning {gait.n_steps} steps ({gait.duration_s:.0f} s of walk, '
            f'{gait.plan_samples} samples): about {gait.plan_samples * 5e-5:.0f} s')


def build_controller(params: ControllerParams, gait: GaitParams) -> WalkingController:
    """The control law with its gait plan (made here, the slow part of a node's start).

    Raises
    ------
    ParameterError
        Naming ``gait.hip_height_m`` when each gait value is in range but together they plan
        feet out of the legs' reach.
    """
    try:
        return WalkingController(params, gait)
    except UnreachableError as exc:
        raise ParameterError('gait.hip_height_m', gait.hip_height_m,
                             f'the planned gait is out of the legs\' reach with these gait '
                             f'parameters ({exc})') from None
