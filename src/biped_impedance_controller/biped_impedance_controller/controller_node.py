"""ROS 2 node of the walking controller: pairs the inputs of one simulation step, answers it.

Subscribes ``/joint_states``, ``/ground_truth/odom``, ``/l_foot/wrench``, ``/r_foot/wrench`` and
``/gait_phase``; when it holds all five with the same stamp it calls
:meth:`WalkingController.update` and publishes ``/joint_commands`` stamped with that stamp. Nothing
else is published for a step, so in the simulator's lockstep mode the loop is deterministic.
Incomplete, invalid or out-of-order inputs are counted, logged (rate limited) and reported on
``/controller/status``; a command is never NaN.

Faults (docs/faults.md), each logged once per episode and counted on ``/controller/status``:

* no ``/joint_states`` for ``state_timeout_s`` wall seconds: the simulator is gone; nothing is
  published (commands only ever answer received states) until states come back;
* a stamp going back (to 0, or after such a silence): a new simulator run; the controller
  starts afresh (new gait plan, pending steps dropped);
* the first state later than ``join_threshold_s``: the controller joined a running simulation
  (e.g. restarted after a crash); it takes over with a *joint hold* (a damped PD on the joint
  angles measured then) instead of starting the gait plan mid-walk;
* a step whose four state inputs are complete but whose ``/gait_phase`` is missing after
  ``phase_timeout_s`` wall seconds: the gait-phase node is gone; that step and the following
  ones are computed with the last known phases for up to ``phase_hold_s`` of simulated time,
  then the joint hold is latched (resuming a gait whose plan ran on is not safe);
* ``test_drop_fraction`` > 0 (testing only): that fraction of commands is computed but not
  published, to exercise the simulator's realtime missed-deadline handling;
  ``test_delay_fraction`` > 0: that fraction is published ``test_delay_s`` wall seconds late;
* ``qos_reliability: best_effort``: the five inputs are subscribed best effort (a lost sample is
  not retransmitted: its step is never complete and is dropped, counted).

Messages (``fast_cdr``, default true): the five inputs are taken raw and decoded by
:mod:`biped_common.fastcdr`, and ``/joint_commands`` is published as CDR bytes written there,
instead of rclpy message objects (docs/performance.md); the messages are the same.
``fast_cdr: false`` uses rclpy messages. An input whose bytes do not decode counts as an invalid
input: its step (known from the leading stamp) is answered with zero torque like a step with
invalid values; without even a readable stamp it is counted and dropped.
"""

from __future__ import annotations

import random
import sys
import time
from types import SimpleNamespace
from typing import Any, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import (MessageError, checked_stamp_ns, controller_measurements,
                                      fill_joint_state)
from biped_common.intra_ros import create_loop_publisher, create_loop_subscription, send
from biped_common.main_ros import run_node, wait_for_readers
from biped_common.params_ros import (
    EXIT_BAD_PARAMETER, ParameterError, ParamSpec, build_dataclass, declare_parameters,
    default_use_sim_time,
)
from biped_common.qos_ros import (
    LOCKSTEP_QOS, RELIABILITY_CHOICES, STATUS_QOS, loop_subscription_qos,
)
from biped_common.stamp_clock_ros import StampClock
from biped_model.kinematics import UnreachableError
from biped_model.params import JOINT_NAMES

from biped_impedance_controller.controller import (
    ControllerInput, ControllerParams, WalkingController,
)
from biped_impedance_controller.controller_params import (  # noqa: F401 -- tests import them
    CONTROLLER_SPECS, CONTROLLER_TABLE, GAIT_SPECS, GAIT_TABLE,
)
from biped_impedance_controller.gait import GaitParams
from biped_impedance_controller.step_assembly import Dropped, StatePeriodCheck, StepAssembler

#: plans larger than this are announced before they are made (~50 us per sample here)
_SLOW_PLAN_SAMPLES = 100_000
_INPUTS = ('joint_states', 'odom', 'left_wrench', 'right_wrench', 'gait_phase')
#: wall period of the fault watchdog (state silence, missing gait phase, collisions) [s]
_WATCHDOG_S = 0.02
_COLLISION_CHECK_S = 1.0
NODE_SPECS = [
    ParamSpec('status_period_steps', 500, 'steps between status reports', low=1, high=10 ** 9),
    ParamSpec('min_command_readers', 1, 'before its first command, wait (up to 5 s) until this '
              'many readers are matched on /joint_commands (2 with a recorder)', low=0, high=100),
    ParamSpec('max_pending_steps', 50, 'incomplete steps kept while waiting for their inputs',
              low=1, high=10 ** 6),
    ParamSpec('state_timeout_s', 1.0, 'wall time without /joint_states after which the '
              'simulator is reported gone [s]', low=1e-3, high=3600.0),
    ParamSpec('phase_timeout_s', 0.5, 'wall time a step with its state complete waits for '
              '/gait_phase before the phase fallback (keep below the simulator\'s '
              'command_timeout) [s]', low=1e-3, high=60.0),
    ParamSpec('phase_hold_s', 0.05, 'simulated time the last known gait phases stand in for a '
              'missing /gait_phase; then the joint hold [s]', low=0.0, high=60.0),
    ParamSpec('join_threshold_s', 0.05, 'a first state stamped later than this means the '
              'controller joined a running simulation: joint hold, not the gait plan [s]',
              low=0.0, high=1e7),
    # About 0.7 of critical damping on the effective joint inertias (hip, knee ~0.035, foot
    # about the ankle ~0.001 kg m^2); D T / I stays far below the explicit-damper limit 2.
    ParamSpec('hold_stiffness', (600.0, 600.0, 100.0), 'joint hold stiffness (hip, knee, '
              'ankle) [N m/rad]', low=0.0, high=1e5, length=3),
    ParamSpec('hold_damping', (6.0, 6.0, 0.4), 'joint hold damping (hip, knee, ankle) '
              '[N m s/rad]', low=0.0, high=1e4, length=3),
    ParamSpec('test_drop_fraction', 0.0, 'TESTING ONLY: fraction of computed commands that are '
              'not published (fault injection for realtime mode)', low=0.0, high=0.9),
    ParamSpec('test_drop_seed', 1, 'random seed of test_drop_fraction and '
              'test_delay_fraction', low=0, high=2 ** 31 - 1),
    ParamSpec('test_delay_fraction', 0.0, 'TESTING ONLY: fraction of computed commands '
              'published test_delay_s wall seconds late (fault injection for realtime mode)',
              low=0.0, high=0.9),
    ParamSpec('test_delay_s', 0.01, 'wall-time delay of the commands test_delay_fraction '
              'holds back [s]', low=0.0, high=10.0),
    ParamSpec('qos_reliability', 'reliable', 'subscriptions to the loop topics: reliable, or '
              'best_effort (realtime over a lossy link: lost samples are not retransmitted; '
              'publishers stay reliable)', choices=RELIABILITY_CHOICES),
    ParamSpec('fast_cdr', True, 'decode the five inputs from raw bytes and publish '
              '/joint_commands as CDR bytes (biped_common.fastcdr); false: rclpy message '
              'objects (same messages, slower)'),
]


class _Undecodable:
    """Stands in for an input whose bytes did not decode, under the stamp they start with: the
    step is then answered like one with invalid values (zero torque, ``invalid_inputs``)."""

    __slots__ = ('header', 'error')

    def __init__(self, stamp_ns: int, error: str) -> None:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        self.header = SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec))
        self.error = error


def joint_hold_torque(q_hold: np.ndarray, q: np.ndarray, v: np.ndarray,
                      stiffness: np.ndarray, damping: np.ndarray, limit: float) -> np.ndarray:
    """Damped joint hold ``tau = K (q_hold - q) - D qdot``, clipped to ``+-limit`` [N m].

    Parameters
    ----------
    q_hold, q, v : ndarray, shape (6,)
        Held and measured joint angles [rad], joint velocities [rad/s].
    stiffness, damping : ndarray, shape (3,)
        Per hip, knee, ankle (the same for both legs) [N m/rad], [N m s/rad].
    limit : float
        Torque saturation [N m].
    """
    k = np.tile(np.asarray(stiffness, dtype=float), 2)
    d = np.tile(np.asarray(damping, dtype=float), 2)
    tau = k * (np.asarray(q_hold) - np.asarray(q)) - d * np.asarray(v)
    return np.clip(np.nan_to_num(tau, nan=0.0, posinf=0.0, neginf=0.0), -limit, limit)


class ControllerNode(Node):
    """Thin ROS wrapper around :class:`WalkingController`."""

    def __init__(self) -> None:
        super().__init__('biped_impedance_controller')
        default_use_sim_time(self)
        self.sim_clock = StampClock(self)  # sim time from the input stamps, no /clock
        c_specs, g_specs = CONTROLLER_SPECS, GAIT_SPECS
        values = declare_parameters(self, c_specs + g_specs + NODE_SPECS)
        self.params = build_dataclass(ControllerParams, c_specs, values)
        self.gait = build_dataclass(GaitParams, g_specs, values)
        self.values = values
        self.status_period = int(values['status_period_steps'])
        self.fast_cdr: bool = values['fast_cdr']
        if self.gait.plan_samples > _SLOW_PLAN_SAMPLES:   # ~50 us each: say why nothing happens
            self.get_logger().info(
                f'planning {self.gait.n_steps} steps ({self.gait.duration_s:.0f} s of walk, '
                f'{self.gait.plan_samples} samples): about {self.gait.plan_samples * 5e-5:.0f} s')
        try:
            self.controller = WalkingController(self.params, self.gait)
        except UnreachableError as exc:
            # each gait value is in range, but together they plan feet out of the legs' reach
            raise ParameterError('gait.hip_height_m', self.gait.hip_height_m,
                                 f'the planned gait is out of the legs\' reach with these gait '
                                 f'parameters ({exc})') from None
        self.steps = StepAssembler(_INPUTS, 'gait_phase', int(values['max_pending_steps']))
        self._period_check = StatePeriodCheck(int(round(self.params.control_period_s * 1e9)))
        #: completes with the exit code when the node must stop (a period mismatch: 2)
        self.done = Future()
        self.counts = {'commands': 0, 'incomplete_dropped': 0, 'late_inputs': 0,
                       'invalid_inputs': 0, 'compute_errors': 0, 'state_timeouts': 0,
                       'sim_restarts': 0, 'phase_timeouts': 0, 'phase_held_steps': 0,
                       'hold_steps': 0, 'topic_collisions': 0, 'dropped_for_test': 0,
                       'delayed_for_test': 0}
        self._delayed: list[tuple[float, Any]] = []   # (wall time due, message) for the test
        self._delay_timer = None
        self.compute_s: list[float] = []
        self._last_warn = 0.0
        self._rng = random.Random(int(values['test_drop_seed']))
        self._phase_hold_ns = int(round(values['phase_hold_s'] * 1e9))
        self._last_input_wall = time.monotonic()
        self._last_state_wall: float | None = None
        self._state_lost = False
        self._collision_warned = {'command': False, 'state': False}
        self._next_collision_check = 0.0
        self._new_run_state()
        qos = loop_subscription_qos(values['qos_reliability'])
        self.pub = create_loop_publisher(self, JointState, topics.JOINT_COMMANDS, LOCKSTEP_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, topics.CONTROLLER_STATUS,
                                                STATUS_QOS)
        inputs = (
            ('joint_states', JointState, topics.JOINT_STATES, fastcdr.decode_joint_state),
            ('odom', Odometry, topics.GROUND_TRUTH_ODOM, fastcdr.decode_odometry),
            ('left_wrench', WrenchStamped, topics.FOOT_WRENCH['left'],
             fastcdr.decode_wrench_stamped),
            ('right_wrench', WrenchStamped, topics.FOOT_WRENCH['right'],
             fastcdr.decode_wrench_stamped),
            ('gait_phase', DiagnosticArray, topics.GAIT_PHASE, fastcdr.decode_diagnostic_array),
        )
        for kind, msg_type, topic, decode in inputs:
            on_bytes = ((lambda data, k=kind, d=decode: self._on_cdr_input(k, d, data))
                        if self.fast_cdr else None)
            create_loop_subscription(self, msg_type, topic,
                                     lambda m, k=kind: self._on_input(k, m), qos, on_bytes)
        # Wall-clock watchdog: with use_sim_time a ROS timer stops with the simulator's /clock.
        self.create_timer(_WATCHDOG_S, self._on_watchdog,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'controller ready: mode={self.params.mode}, '
                               f'period={self.params.control_period_s} s')

    def _new_run_state(self) -> None:
        """Per-run fault state (reset when a new simulator run starts)."""
        self._first_step = True
        self._phase_wall: float | None = None
        self._phase_ns: int | None = None
        self._last_phases: dict[str, str] | None = None
        self._phase_lost = False
        self._hold: np.ndarray | None = None  # latched joint hold angles
        self._hold_reason = ''

    # ------------------------------------------------------------------ inputs
    def _warn(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn > 1.0:
            self._last_warn = now
            self.get_logger().warning(text)

    def _on_cdr_input(self, kind: str, decode: Any, data: bytes) -> None:
        """An input as raw bytes (fast_cdr): decode, then :meth:`_on_input`."""
        try:
            msg = decode(data)
        except MessageError as exc:
            try:
                msg = _Undecodable(fastcdr.leading_stamp_ns(data), str(exc))
            except MessageError:
                self.counts['invalid_inputs'] += 1
                self._warn(f'{kind}: message dropped, {exc}')
                return
        self._on_input(kind, msg)

    def _on_input(self, kind: str, msg: Any) -> None:
        try:
            stamp = checked_stamp_ns(msg.header.stamp)
        except MessageError as exc:   # no step to match it to: count it, nothing else
            self.counts['invalid_inputs'] += 1
            self._warn(f'{kind}: message dropped, {exc}')
            return
        now = time.monotonic()
        # since the last input that was not late: a stream of late ones (all behind one step
        # stamped in the future, say) is no sign of life and ends in a restart
        silent = now - self._last_input_wall
        if kind == 'joint_states':
            self._last_state_wall = now
            self.sim_clock.advance(stamp)
            if self._state_lost:
                self._state_lost = False
                self.get_logger().info(f'/joint_states are back (t = {stamp / 1e9:.3f} s)')
        if self.steps.is_late(stamp) and ((stamp == 0 and self.steps.last_done_ns > 0)
                                          or silent >= self.values['state_timeout_s']):
            self._restart(stamp)
        if kind == 'gait_phase':
            self._phase_wall = now
            if self._phase_lost:
                self._phase_lost = False
                self.get_logger().info(f'/gait_phase is back (t = {stamp / 1e9:.3f} s)'
                                       + (' ; joint hold stays latched' if self._hold is not None
                                          else ''))
        offered = self.steps.offer(kind, stamp, msg, now, self._phase_lost)
        if offered.late:
            if stamp == self.steps.last_done_ns:   # the answered state again (state 0 is
                self._last_input_wall = now        # re-published at start-up): alive
            self.counts['late_inputs'] += 1
            self._warn(f'{kind} stamped {stamp} ns arrived after that step was answered')
            return
        self._last_input_wall = now
        self._count_dropped(offered.dropped)
        if offered.step is not None:
            self._step(*offered.step)

    def _count_dropped(self, dropped: Sequence[Dropped]) -> None:
        for stamp, missing in dropped:
            self.counts['incomplete_dropped'] += 1
            self._warn(f'dropped step {stamp} ns: never received {missing}')

    def _stop_on_period_mismatch(self, problem: str) -> None:
        """A control law discretised with the wrong period: stop, one line, exit code 2."""
        if self.done.done():
            return
        period = self.params.control_period_s
        print(ParameterError('control_period_s', period,
                             f"{problem}: set it to the simulator's dt x steps_per_control"),
              file=sys.stderr, flush=True)
        self.done.set_result(EXIT_BAD_PARAMETER)

    def _restart(self, stamp: int) -> None:
        """A stamp went back: a new simulator run. Start over (fresh plan and detector state)."""
        self.counts['sim_restarts'] += 1
        self.get_logger().warning(
            f'simulator restarted (stamp went back from {self.steps.last_done_ns / 1e9:.3f} s to '
            f'{stamp / 1e9:.3f} s): new run, the gait plan starts again')
        # the same plan: it is read-only, and planning a long walk again would take seconds
        self.controller = WalkingController(self.params, self.gait, self.controller.model,
                                            plan=self.controller.plan)
        self.steps.reset()
        self._period_check.reset()
        self._new_run_state()
        self._publish_status(stamp)

    def _on_watchdog(self) -> None:
        now = time.monotonic()
        timeout = self.values['state_timeout_s']
        # Armed once the simulator has stepped (state 0 is re-published slowly at start-up).
        if (self._last_state_wall is not None and not self._state_lost
                and self.steps.last_done_ns > 0 and now - self._last_state_wall > timeout):
            self._state_lost = True
            self.counts['state_timeouts'] += 1
            self.get_logger().warning(
                f'no /joint_states for {timeout} s (last answered t = '
                f'{max(self.steps.last_done_ns, 0) / 1e9:.3f} s): simulator gone? publishing '
                'nothing until states return')
            self._publish_status(max(self.steps.last_done_ns, 0))
        # Before the first /gait_phase ever arrives the gait-phase node may still be starting
        # (discovery takes a while on a loaded machine): wait, do not fall back.
        waited = (self.steps.waited_for_phase(now, self.values['phase_timeout_s'])
                  if self._phase_wall is not None else [])
        for stamp, entry in waited:
            if not self._phase_lost:
                self._phase_lost = True
                self.counts['phase_timeouts'] += 1
                self.get_logger().warning(
                    f"no /gait_phase for step t = {stamp / 1e9:.3f} s within "
                    f"{self.values['phase_timeout_s']} s: gait-phase node gone? using the last "
                    f"phases for up to {self.values['phase_hold_s']} s, then a joint hold")
            self._step(stamp, entry)
        if now >= self._next_collision_check:
            self._next_collision_check = now + _COLLISION_CHECK_S
            self._check_collisions()

    def _check_collisions(self) -> None:
        counts = {'command': self.count_publishers(topics.JOINT_COMMANDS),
                  'state': self.count_publishers(topics.JOINT_STATES)}
        for key, n in counts.items():
            if n > 1 and not self._collision_warned[key]:
                self._collision_warned[key] = True
                self.counts['topic_collisions'] += 1
                what = ('another controller publishes /joint_commands' if key == 'command'
                        else 'more than one simulator publishes /joint_states')
                self.get_logger().warning(
                    f'{n} publishers on '
                    f"{topics.JOINT_COMMANDS if key == 'command' else topics.JOINT_STATES}: "
                    f'{what}; give each system its own ROS_DOMAIN_ID')
            elif n <= 1:
                self._collision_warned[key] = False

    # ------------------------------------------------------------------ stepping
    def _latch_hold(self, q: np.ndarray, reason: str) -> None:
        self._hold = np.array(q[3:], dtype=float)
        self._hold_reason = reason
        self.get_logger().warning(f'{reason}: joint hold at the measured joint angles')

    def _compute(self, stamp: int, entry: dict[str, Any]) -> np.ndarray:
        try:
            bad = [f'{kind}: {m.error}' for kind, m in entry.items()
                   if isinstance(m, _Undecodable)]
            if bad:
                raise MessageError('; '.join(bad))
            q, v, wrench, phases = controller_measurements(
                entry['joint_states'], entry['odom'], entry['left_wrench'],
                entry['right_wrench'], entry.get('gait_phase'), JOINT_NAMES)
        except ValueError as exc:
            self.counts['invalid_inputs'] += 1
            self._warn(f'step {stamp} ns: invalid inputs ({exc}), zero torque')
            return np.zeros(6)
        if self._first_step:
            self._first_step = False
            if stamp > self.values['join_threshold_s'] * 1e9:
                self._latch_hold(q, f'joined a running simulation at t = {stamp / 1e9:.3f} s')
        if phases is not None:
            self._last_phases, self._phase_ns = phases, stamp
        elif self._hold is None:
            if self._last_phases is not None and stamp - self._phase_ns <= self._phase_hold_ns:
                phases = self._last_phases
                self.counts['phase_held_steps'] += 1
            else:
                since = 'start' if self._phase_ns is None else f't = {self._phase_ns / 1e9:.3f} s'
                self._latch_hold(q, f'no /gait_phase since {since}')
                self._publish_status(stamp)
        if self._hold is not None:
            self.counts['hold_steps'] += 1
            return joint_hold_torque(self._hold, q[3:], v[3:], self.values['hold_stiffness'],
                                     self.values['hold_damping'], self.params.torque_limit)
        t0 = time.perf_counter()
        try:
            tau = self.controller.update(ControllerInput(stamp * 1e-9, q, v, wrench, phases))
        except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
            self.counts['compute_errors'] += 1
            self._warn(f'step {stamp} ns: control law failed ({exc}), zero torque')
            tau = np.zeros(6)
        self.compute_s.append(time.perf_counter() - t0)
        return tau

    def _step(self, stamp: int, entry: dict[str, Any]) -> None:
        if self.done.done():   # stopping (a period mismatch): answer nothing more
            return
        if not self._period_check.done:
            problem = self._period_check.observe(stamp)
            if problem:
                self._stop_on_period_mismatch(problem)
                return
        self._count_dropped(self.steps.begin(stamp))   # older ones can never complete now
        tau = self._compute(stamp, entry)
        drop = self.values['test_drop_fraction']
        if drop > 0.0 and self._rng.random() < drop:
            self.counts['dropped_for_test'] += 1
            return
        effort = [float(x) for x in tau]
        if self.counts['commands'] == 0:
            wait_for_readers(self.pub, self.values['min_command_readers'])
            # That wait (up to seconds on a loaded machine) is ours, not the simulator's
            # silence: a re-published state 0 queued meanwhile must not look like a restart.
            self._last_input_wall = time.monotonic()
        delay = self.values['test_delay_fraction']
        if delay > 0.0 and self._rng.random() < delay:
            self.counts['delayed_for_test'] += 1
            msg: Any = (fastcdr.encode_joint_state(stamp, JOINT_NAMES, effort=effort)
                        if self.fast_cdr else
                        fill_joint_state(JointState(), stamp, JOINT_NAMES, effort=effort))
            self._delayed.append((time.monotonic() + self.values['test_delay_s'], msg))
            if self._delay_timer is None:
                self._delay_timer = self.create_timer(
                    0.001, self._release_delayed, clock=Clock(clock_type=ClockType.STEADY_TIME))
            return
        if self.fast_cdr:
            send(self.pub, 'joint_state', stamp, JOINT_NAMES, effort=effort)
        else:
            self.pub.publish(fill_joint_state(JointState(), stamp, JOINT_NAMES, effort=effort))
        self.counts['commands'] += 1
        if self.counts['commands'] % self.status_period == 0:
            self._publish_status(stamp)

    def _release_delayed(self) -> None:
        """Publish the commands that ``test_delay_fraction`` held back once they are due."""
        now = time.monotonic()
        due = [m for t, m in self._delayed if t <= now]
        self._delayed = [(t, m) for t, m in self._delayed if t > now]
        for msg in due:
            self.pub.publish(msg)

    def _publish_status(self, stamp: int) -> None:
        c = self.controller
        faults = ('incomplete_dropped', 'invalid_inputs', 'compute_errors', 'state_timeouts',
                  'phase_timeouts', 'topic_collisions')
        if c.fallen or self._hold is not None:
            level = DiagnosticStatus.ERROR
        elif self._state_lost or self._phase_lost or any(self.counts[k] for k in faults):
            level = DiagnosticStatus.WARN
        else:
            level = DiagnosticStatus.OK
        if c.fallen:
            text = 'fallen'
        elif self._hold is not None:
            text = f'joint hold: {self._hold_reason}'
        elif self._state_lost:
            text = 'no state: simulator gone?'
        elif self._phase_lost:
            text = 'no gait phase: using the last phases'
        else:
            text = 'ok'
        values = dict(self.counts)
        values.update(mode=c.params.mode, strikes=len(c.strikes), fallen=c.fallen,
                      clipped_ticks=c.clipped_ticks, singular_ticks=c.singular_ticks,
                      holding=self._hold is not None,
                      state_lost=self._state_lost, phase_lost=self._phase_lost)
        if self.compute_s:
            arr = np.array(self.compute_s[-self.status_period:]) * 1e6
            values.update(compute_median_us=round(float(np.median(arr)), 1),
                          compute_p99_us=round(float(np.percentile(arr, 99)), 1))
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.status = [DiagnosticStatus(
            level=level, name='biped_impedance_controller', message=text,
            values=[KeyValue(key=k, value=str(v).lower() if isinstance(v, bool) else str(v))
                    for k, v in values.items()])]
        self.status_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``biped_impedance_controller_node``."""
    return run_node(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
