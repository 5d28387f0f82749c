"""ROS 2 node of the walking controller: pairs the inputs of one simulation step, publishes torques.

Subscribes ``/joint_states``, ``/ground_truth/odom``, ``/l_foot/wrench``, ``/r_foot/wrench`` and
``/gait_phase``; when it holds all five with the same stamp it calls
:meth:`WalkingController.update` and publishes ``/joint_commands`` stamped with that stamp. Nothing
else is published for a step, so in the simulator's lockstep mode the loop is deterministic.
Incomplete, invalid or out-of-order inputs are counted, logged (rate limited) and reported on
``/controller/status``; a command is never NaN.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState

from biped_common import topics
from biped_common.conversions import (
    fill_joint_state, gait_phase_from_msg, joint_state_arrays, odom_planar, stamp_to_ns,
    wrench_planar,
)
from biped_common.main_ros import run_node
from biped_common.params_ros import (
    ParamSpec, build_dataclass, declare_parameters, default_use_sim_time, specs_for_dataclass,
)
from biped_common.qos import LOCKSTEP_QOS, STATUS_QOS
from biped_model.params import JOINT_NAMES

from biped_impedance_controller.controller import (
    MODES, ControllerInput, ControllerParams, WalkingController,
)
from biped_impedance_controller.gait import GaitParams

_POS = {'low': 0.0, 'high': 1e6}
CONTROLLER_TABLE: dict[str, dict[str, Any]] = {
    'mode': {'description': 'control law: ' + ', '.join(MODES), 'choices': MODES},
    'control_period_s': {'description': 'control period T [s] (matches the simulator)',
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
    'horizontal_fraction': {'description': 'swing fraction for the horizontal motion',
                            'low': 0.1, 'high': 1.0},
    'pad_thickness_m': {'description': 't_pad known to the controller [m]', **_POS},
    'stance_compression_m': {'description': 'expected pad compression under load [m]',
                             **_POS},
    'plan_dt_s': {'description': 'base trajectory sample period [s]', 'low': 1e-4,
                  'high': 0.1},
}

_INPUTS = ('joint_states', 'odom', 'left_wrench', 'right_wrench', 'gait_phase')


class ControllerNode(Node):
    """Thin ROS wrapper around :class:`WalkingController`."""

    def __init__(self) -> None:
        super().__init__('biped_impedance_controller')
        default_use_sim_time(self)
        c_specs = specs_for_dataclass(ControllerParams, CONTROLLER_TABLE)
        g_specs = specs_for_dataclass(GaitParams, GAIT_TABLE, prefix='gait.')
        node_specs = [ParamSpec('status_period_steps', 500, 'steps between status reports',
                                low=1, high=10 ** 9),
                      ParamSpec('max_pending_steps', 50, 'incomplete steps kept while waiting '
                                'for their inputs', low=1, high=10 ** 6)]
        values = declare_parameters(self, c_specs + g_specs + node_specs)
        params = build_dataclass(ControllerParams, c_specs, values)
        gait = build_dataclass(GaitParams, g_specs, values)
        self.status_period = int(values['status_period_steps'])
        self.max_pending = int(values['max_pending_steps'])
        self.controller = WalkingController(params, gait)
        self.pending: dict[int, dict[str, Any]] = {}
        self.last_done_ns = -1
        self.counts = {'commands': 0, 'incomplete_dropped': 0, 'late_inputs': 0,
                       'invalid_inputs': 0, 'compute_errors': 0}
        self.compute_s: list[float] = []
        self._last_warn = 0.0
        qos = LOCKSTEP_QOS
        self.pub = self.create_publisher(JointState, topics.JOINT_COMMANDS, qos)
        self.status_pub = self.create_publisher(DiagnosticArray, topics.CONTROLLER_STATUS,
                                                STATUS_QOS)
        self.create_subscription(JointState, topics.JOINT_STATES,
                                 lambda m: self._on_input('joint_states', m), qos)
        self.create_subscription(Odometry, topics.GROUND_TRUTH_ODOM,
                                 lambda m: self._on_input('odom', m), qos)
        self.create_subscription(WrenchStamped, topics.FOOT_WRENCH['left'],
                                 lambda m: self._on_input('left_wrench', m), qos)
        self.create_subscription(WrenchStamped, topics.FOOT_WRENCH['right'],
                                 lambda m: self._on_input('right_wrench', m), qos)
        self.create_subscription(DiagnosticArray, topics.GAIT_PHASE,
                                 lambda m: self._on_input('gait_phase', m), qos)
        self.get_logger().info(f'controller ready: mode={params.mode}, '
                               f'period={params.control_period_s} s')

    # ------------------------------------------------------------------ inputs
    def _warn(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn > 1.0:
            self._last_warn = now
            self.get_logger().warning(text)

    def _on_input(self, kind: str, msg: Any) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp <= self.last_done_ns:
            self.counts['late_inputs'] += 1
            self._warn(f'{kind} stamped {stamp} ns arrived after that step was answered')
            return
        entry = self.pending.setdefault(stamp, {})
        entry[kind] = msg
        if len(entry) == len(_INPUTS):
            del self.pending[stamp]
            self._step(stamp, entry)
        elif len(self.pending) > self.max_pending:
            oldest = min(self.pending)
            missing = sorted(set(_INPUTS) - set(self.pending.pop(oldest)))
            self.counts['incomplete_dropped'] += 1
            self._warn(f'dropped step {oldest} ns: never received {missing}')

    def _parse(self, stamp: int, entry: dict[str, Any]) -> ControllerInput | None:
        try:
            pos, vel, _ = joint_state_arrays(entry['joint_states'], JOINT_NAMES)
            pose, twist = odom_planar(entry['odom'])
            wrench = {'left': np.array(wrench_planar(entry['left_wrench'])),
                      'right': np.array(wrench_planar(entry['right_wrench']))}
            legs = gait_phase_from_msg(entry['gait_phase'])
            phase = {leg: str(legs[leg]['phase']) for leg in ('left', 'right')}
        except (KeyError, ValueError, IndexError, TypeError) as exc:
            self.counts['invalid_inputs'] += 1
            self._warn(f'step {stamp} ns: inconsistent inputs ({exc})')
            return None
        q = np.concatenate([pose, pos])
        v = np.concatenate([twist, vel])
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))
                and all(np.all(np.isfinite(w)) for w in wrench.values())):
            self.counts['invalid_inputs'] += 1
            self._warn(f'step {stamp} ns: non-finite state or wrench, holding zero torque')
            return None
        return ControllerInput(stamp * 1e-9, q, v, wrench, phase)

    def _step(self, stamp: int, entry: dict[str, Any]) -> None:
        # older incomplete steps can never complete now
        for old in [s for s in self.pending if s < stamp]:
            missing = sorted(set(_INPUTS) - set(self.pending.pop(old)))
            self.counts['incomplete_dropped'] += 1
            self._warn(f'dropped step {old} ns: never received {missing}')
        self.last_done_ns = stamp
        inp = self._parse(stamp, entry)
        tau = np.zeros(6)
        if inp is not None:
            t0 = time.perf_counter()
            try:
                tau = self.controller.update(inp)
            except (np.linalg.LinAlgError, ValueError, ZeroDivisionError) as exc:
                self.counts['compute_errors'] += 1
                self._warn(f'step {stamp} ns: control law failed ({exc}), zero torque')
                tau = np.zeros(6)
            self.compute_s.append(time.perf_counter() - t0)
        msg = JointState()
        fill_joint_state(msg, stamp, JOINT_NAMES, effort=[float(x) for x in tau])
        self.pub.publish(msg)
        self.counts['commands'] += 1
        if self.counts['commands'] % self.status_period == 0:
            self._publish_status(stamp)

    def _publish_status(self, stamp: int) -> None:
        c = self.controller
        level = DiagnosticStatus.ERROR if c.fallen else (
            DiagnosticStatus.WARN if any(self.counts[k] for k in
                                         ('incomplete_dropped', 'invalid_inputs',
                                          'compute_errors')) else DiagnosticStatus.OK)
        values = dict(self.counts)
        values.update(mode=c.params.mode, strikes=len(c.strikes), fallen=c.fallen,
                      clipped_ticks=c.clipped_ticks)
        if self.compute_s:
            arr = np.array(self.compute_s[-self.status_period:]) * 1e6
            values.update(compute_median_us=round(float(np.median(arr)), 1),
                          compute_p99_us=round(float(np.percentile(arr, 99)), 1))
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.status = [DiagnosticStatus(
            level=level, name='biped_impedance_controller',
            message='fallen' if c.fallen else 'ok',
            values=[KeyValue(key=k, value=str(v).lower() if isinstance(v, bool) else str(v))
                    for k, v in values.items()])]
        self.status_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``biped_impedance_controller_node``."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
