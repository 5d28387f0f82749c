"""Simulator node: the pure :class:`biped_sim.simulator.Simulator` behind the lockstep protocol.

Publishes (docs/interfaces.md; all stamped with the simulation time of state k, ``/clock`` last)
``/joint_states``, ``/l_foot/wrench``, ``/r_foot/wrench``, ``/foot_contacts``,
``/ground_truth/odom`` after every control period, ``/clock`` every ``clock_period`` of simulated
time (100 Hz by default, as gazebo_ros's ``publish_rate``: no loop node reads it, and each
sample is one more wake-up of every observer), and ``/sim/status`` (~2 Hz wall and on change).
Subscribes ``/joint_commands`` (sensor_msgs/JointState: name + effort, header.stamp = the stamp of
the state it answers).

Modes
-----
``lockstep`` (default)
    Publish state k, wait for the command stamped t_k, integrate one control period, publish
    k+1 ... The step runs inside the command callback (no executor hop, no sleep), so the loop
    is as fast as the round trip allows and the run is deterministic: the same commands give
    the same states. Until the first answering command arrives state 0 is re-published every
    ``startup_republish_period`` wall seconds, without timeout. Afterwards, if no answer arrives
    within ``command_timeout`` wall seconds, the commands are *lost*: logged once, counted
    (``timeouts`` = loss episodes), and, per ``on_command_loss``, either the node stops (exit
    code 3, final /sim/status 'stopped: commands lost') or it simulates on with the
    ``timeout_fallback`` torque, one step every ``lost_step_period`` wall seconds, publishing
    every state. A command answering the state just published ends the loss (logged once):
    a restarted controller takes over where the robot is.
``realtime``
    Paced by the wall clock (times ``real_time_factor``). A step integrated without the command
    answering the state before it is a *missed deadline* (counted); the latest valid command is
    then held, for at most ``realtime_max_hold_steps`` control periods of stamp age (0 = no
    bound), after which the fallback applies until a fresh command arrives. A command older than
    the latest one (delayed on the way), or stamped after the latest state (it answers no
    state), is counted stale and never applied. No command at all
    for ``command_timeout`` wall seconds is a loss as in lockstep. Like lockstep it starts when
    the first command arrives, unless ``realtime_wait_for_command`` is false.

At the end (duration reached, loss with ``stop``, divergence) one summary line is logged and a
final /sim/status published: steps, losses, fallback steps, missed deadlines, held steps,
rejected and stale commands. A second publisher on ``/joint_commands`` (two controllers) or on
``/joint_states`` (two simulators on one domain) is warned about once and counted
(``topic_collisions``).

Timeout fallbacks: ``zero_torque`` (all joints limp), ``hold_last`` (keep the last valid command:
a zero-order hold), ``damped_hold`` (the default: the last command plus joint damping
``-c_j * qdot_j``, ``c_j = min(fallback_damping, 0.5 I_j / T)``, which bleeds energy out of a
robot whose controller stalled; the cap keeps the damper stable on the light foot).

A command with non-finite efforts, unknown, missing or duplicate joint names, or an effort
count different from the name count -- or bytes that are no JointState at all -- is rejected and
counted (throttled warning); the physics never sees it. Stale commands (a stamp other than
the awaited one, e.g. a second answer to a re-published state 0) are counted and ignored.
Which commands are taken and the loss episodes' counts are :mod:`biped_sim.commands`, the
fallback torques :mod:`biped_sim.fallback`, realtime pacing :mod:`biped_sim.realtime`.

Messages (``fast_cdr``, default true): the state is published as CDR bytes written by
:mod:`biped_common.fastcdr` and ``/joint_commands`` is taken raw and decoded there, instead of
filling and converting rclpy message objects (most of a tick's cost otherwise,
docs/performance.md); the messages on the wire are the same. ``fast_cdr: false`` uses rclpy
messages.
"""

from __future__ import annotations

import math
import os
import time
from typing import Any, Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import (MessageError, checked_stamp_ns, fill_odom, fill_wrench,
                                      key_values, pitch_to_quaternion, set_stamp,
                                      validate_joint_command, world_to_base_velocity)
from biped_common.cpu_latency import CpuLatencyError, CpuLatencyRequest
from biped_common.intra_ros import (create_loop_publisher, create_loop_subscription, send,
                                    subscriber_count)
from biped_common.main_ros import run_node
from biped_common.params_ros import ParameterError, build_dataclass, declare_parameters
from biped_common.qos_ros import CLOCK_QOS, LOCKSTEP_QOS, STATUS_QOS, loop_subscription_qos
from biped_model.dynamics import BipedModel
from biped_model.params import JOINT_NAMES, NJ
from biped_sim.clock_rate import ClockSchedule
from biped_sim.commands import CommandLoss, Verdict, judge_command
from biped_sim.contact import PadParams
from biped_sim.fallback import fallback_damping, fallback_torque
from biped_sim.ground import GroundProfile
from biped_sim.realtime import StepSource, WallPacer, realtime_step_source
from biped_sim.sensors import ForceSensor, SensorParams
from biped_sim.sim_params_ros import (
    ALL_SPECS, NODE_NAME, NODE_SPECS, PAD_SPECS, SENSOR_SPECS, SIM_SPECS,
)
from biped_sim.simulator import SimParams, SimulationDiverged, Simulator, standing_state

#: exit code of a simulator stopped because its commands were lost (on_command_loss: stop)
EXIT_COMMAND_LOSS = 3
#: wall time between "every reader is there" and the first state (min_subscribers > 0) [s]
_START_SETTLE_S = 0.5
#: wall time between checks of the publisher counts (topic collisions) [s]
_COLLISION_CHECK_S = 1.0

#: wall time kept alive after the last state so subscribers receive it before the node exits [s]
_LINGER_S = 0.3


class SimNode(Node):
    """ROS shell of the simulator; see the module docstring and ``config/biped_sim.yaml``."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        values = declare_parameters(self, ALL_SPECS)
        self.values = values
        self.sim_params: SimParams = build_dataclass(SimParams, SIM_SPECS, values)
        self.pad: PadParams = build_dataclass(PadParams, PAD_SPECS, values)
        ground_specs = [s for s in NODE_SPECS if s.name.startswith('ground_step')]
        xs, hs = values['ground_step_x'], values['ground_step_height']
        if len(xs) != len(hs):
            raise ParameterError('ground_step_height', hs,
                                 f'expected {len(xs)} elements (one per ground_step_x), '
                                 f'got {len(hs)}')
        try:
            self.ground = GroundProfile.from_lists(xs, hs)
        except ValueError as exc:
            raise ParameterError(ground_specs[0].name, xs, str(exc)) from None
        self.mode: str = values['mode']
        self.fast_cdr: bool = values['fast_cdr']
        self.fallback: str = values['timeout_fallback']
        self.command_timeout: float = values['command_timeout']
        self.model = BipedModel()
        q0, v0 = self._initial_state(values)
        self.sim = Simulator(self.model, self.pad, self.ground, self.sim_params, q0, v0)

        period = self.sim_params.control_period
        self.period_ns = int(round(period * 1e9))
        if abs(self.period_ns * 1e-9 - period) > 1e-12:
            raise ParameterError('dt', self.sim_params.dt,
                                 f'control period dt * steps_per_control = {period!r} s is not '
                                 'a whole number of nanoseconds')
        # what the foot sensors report (noise, delay): published, never fed back to the physics
        self.sensor = ForceSensor(build_dataclass(SensorParams, SENSOR_SPECS, values), period,
                                  0.5 * self.model.params.foot_length)
        duration = values['duration']
        self.final_k = int(math.floor(duration / period + 1e-9)) if duration > 0.0 else None
        # last of the checks: a rejected parameter leaves no request behind
        self._cpu_latency = self._request_cpu_latency(values['cpu_latency_us'])
        self.k = 0
        self.started = False
        self.finished = False
        self.done = Future()
        self.last_tau = np.zeros(NJ)
        self.counters = {'steps': 0, 'rejected_commands': 0, 'stale_commands': 0,
                         'overruns': 0, 'missed_deadlines': 0, 'held_steps': 0,
                         'topic_collisions': 0}
        self.on_command_loss: str = values['on_command_loss']
        self.loss = CommandLoss()   # no command for command_timeout: fallback until one comes
        self._rt_stale = False      # realtime: held command older than realtime_max_hold_steps
        self._cmd_ns: int | None = None  # stamp of the latest valid command
        self._publisher_counts = {'command': 0, 'state': 0}
        self._collision_warned = {'command': False, 'state': False}
        self._next_collision_check = time.monotonic() + _COLLISION_CHECK_S
        self._exit_code = 0
        self._status_snapshot: tuple = ()
        self._last_status_wall = -math.inf
        self._last_publish_wall = time.monotonic()
        self._last_command_wall = -math.inf
        self._finish_wall = math.inf
        self._pacer = WallPacer(values['real_time_factor'] / period)
        self._clock_schedule = ClockSchedule(int(round(values['clock_period'] * 1e9)),
                                             None if self.final_k is None
                                             else self.final_k * self.period_ns)
        self._max_hold_ns = int(values['realtime_max_hold_steps']) * self.period_ns

        #: realtime catch-up (several steps in one timer call, the wall clock ran ahead): called
        #: between those steps. The composed runner sets it to run the queued intra-process
        #: deliveries, so the controller answers each state as it would if it kept up; over DDS
        #: (None) the steps go out back to back and hold the last command.
        self.between_steps: Callable[[], Any] | None = None
        # a loop publisher too: no loop node reads /clock, but a recorder in a composed
        # process takes it at publication like the state topics
        self._pub_clock = create_loop_publisher(self, ClockMsg, topics.CLOCK, CLOCK_QOS)
        self._pub_joints = create_loop_publisher(self, JointState, topics.JOINT_STATES,
                                                 LOCKSTEP_QOS)
        self._pub_wrench = {leg: create_loop_publisher(self, WrenchStamped,
                                                       topics.FOOT_WRENCH[leg], LOCKSTEP_QOS)
                            for leg in ('left', 'right')}
        self._pub_contacts = create_loop_publisher(self, JointState, topics.FOOT_CONTACTS,
                                                   LOCKSTEP_QOS)
        self._pub_odom = create_loop_publisher(self, Odometry, topics.GROUND_TRUTH_ODOM,
                                               LOCKSTEP_QOS)
        self._pub_status = self.create_publisher(DiagnosticArray, topics.SIM_STATUS, STATUS_QOS)
        self._msg_clock = ClockMsg()
        self._msg_joints = JointState()
        self._msg_joints.name = list(JOINT_NAMES)
        self._msg_contacts = JointState()
        self._msg_contacts.name = list(topics.CONTACT_POINT_NAMES)
        self._msg_wrench = {leg: WrenchStamped() for leg in ('left', 'right')}
        self._msg_odom = Odometry()

        command_qos = loop_subscription_qos(values['qos_reliability'])
        create_loop_subscription(self, JointState, topics.JOINT_COMMANDS, self._on_command,
                                 command_qos,
                                 on_bytes=self._on_command_cdr if self.fast_cdr else None)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        watch = min(0.05, self.command_timeout / 4.0, values['startup_republish_period'] / 2.0)
        self.create_timer(watch, self._on_watchdog, clock=steady)
        # Paces the fallback steps while commands are lost (lockstep); idle otherwise.
        self._lost_timer = self.create_timer(values['lost_step_period'], self._on_lost_tick,
                                             clock=steady)
        self._lost_timer.cancel()
        if self.mode == 'realtime':
            self.create_timer(period / values['real_time_factor'], self._on_realtime_tick,
                              clock=steady)
            if not values['realtime_wait_for_command']:
                self._start_realtime()
        self.get_logger().info(
            f'{self.mode} simulator: dt {self.sim_params.dt} s x '
            f'{self.sim_params.steps_per_control} = control period {period} s, duration '
            f"{duration if duration > 0.0 else 'unlimited'} s, fallback {self.fallback}, "
            f'on command loss {self.on_command_loss}, '
            f'ground steps {list(self.ground.steps)}')
        self._subscribers_logged = False
        self._ready_since: float | None = None
        self._progress_wall = time.monotonic()
        self._progress_k = 0
        pk = values['progress_period'] / period
        self._progress_every = int(round(pk)) if pk > 0 else 0
        if self._subscribers_ready():
            self._publish_state()
        self._publish_status(force=True)

    def _subscribers_ready(self) -> bool:
        """Lockstep start-up gate: every state topic has ``min_subscribers`` subscribers."""
        need = self.values['min_subscribers']
        if need <= 0 or self.started:
            return True
        pubs = [self._pub_joints, self._pub_contacts, self._pub_odom,
                *self._pub_wrench.values()]
        ready = all(pub.get_subscription_count() >= need for pub in pubs)
        # /joint_commands and /gait_phase are published by other nodes: count their subscribers
        # in the graph (the simulator itself subscribes /joint_commands, the controller
        # /gait_phase), so a recorder misses neither the first commands nor the first phases.
        ready = ready and all(subscriber_count(self, t) >= need
                              for t in (topics.JOINT_COMMANDS, topics.GAIT_PHASE))
        # /clock has one reader fewer: the loop nodes take sim time from the stamps
        # (biped_common.stamp_clock_ros), only observers such as the recorder read it
        ready = ready and self._pub_clock.get_subscription_count() >= need - 1
        # Matched on this side is not yet matched on the reader's side: give discovery a moment
        # to finish both ways before the first sample (a recorder otherwise lost one, rarely).
        if ready:
            now = time.monotonic()
            if self._ready_since is None:
                self._ready_since = now
            ready = now - self._ready_since >= _START_SETTLE_S
        if not ready and not self._subscribers_logged:
            self._subscribers_logged = True
            self.get_logger().info(f'waiting for {need} subscriber(s) on every state topic')
        return ready

    # ------------------------------------------------------------------ set-up
    def _request_cpu_latency(self, latency_us: int) -> CpuLatencyRequest | None:
        """Hold the ``cpu_latency_us`` bound until the node is destroyed (None: -1, no
        request); a bound the kernel refuses is a ParameterError naming the cause."""
        if latency_us < 0:
            return None
        try:
            request = CpuLatencyRequest(latency_us)
        except CpuLatencyError as exc:
            raise ParameterError('cpu_latency_us', latency_us, str(exc)) from None
        self.get_logger().info(f'holding a CPU wake-up latency bound of {latency_us} us '
                               f'({request.device}) while running')
        return request

    def destroy_node(self) -> None:
        request = getattr(self, '_cpu_latency', None)
        if request is not None:
            request.release()
        super().destroy_node()

    def _initial_state(self, values: dict) -> tuple[np.ndarray, np.ndarray]:
        base_x = None if values['initial.center_com'] else values['initial.base_x']
        try:
            q0, v0 = standing_state(self.model, self.pad, self.ground,
                                    hip_height=values['initial.hip_height'],
                                    foot_x=tuple(values['initial.foot_x']), base_x=base_x,
                                    gravity=self.sim_params.gravity)
        except ValueError as exc:
            if 'straddle' in str(exc):
                raise ParameterError('initial.foot_x', values['initial.foot_x'],
                                     str(exc)) from None
            # out of reach: the hip height, the feet and the hip's x decide it together
            where = ('initial.center_com = true' if base_x is None
                     else f"initial.base_x = {values['initial.base_x']!r}")
            raise ParameterError(
                'initial.hip_height', values['initial.hip_height'],
                f"no standing pose with initial.foot_x = {list(values['initial.foot_x'])} and "
                f'{where}: {exc}') from None
        q0 = np.array(q0, dtype=float)
        q0[1] += values['initial.drop_height']
        return q0, v0

    # ------------------------------------------------------------------ commands
    def _on_command_cdr(self, data: bytes) -> None:
        """``/joint_commands`` as raw bytes (fast_cdr): decode, then :meth:`_on_command`."""
        if self.finished:
            return
        try:
            msg = fastcdr.decode_joint_state(data)
        except MessageError as exc:
            self._reject_command(str(exc))
            return
        self._on_command(msg)

    def _reject_command(self, why: str) -> None:
        self.counters['rejected_commands'] += 1
        self.get_logger().warning(
            f"rejected /joint_commands: {why} "
            f"({self.counters['rejected_commands']} rejected so far)",
            throttle_duration_sec=1.0)
        self._publish_status()

    def _on_command(self, msg: JointState) -> None:
        if self.finished:
            return
        tau, why = validate_joint_command(msg, JOINT_NAMES)
        if tau is None:
            self._reject_command(why)
            return
        try:
            stamp = checked_stamp_ns(msg.header.stamp)
        except MessageError as exc:
            self._reject_command(str(exc))
            return
        verdict = judge_command(self.mode, stamp, self.k * self.period_ns, self._cmd_ns)
        if verdict is Verdict.STALE:
            self.counters['stale_commands'] += 1
            return
        self.last_tau = tau
        self._cmd_ns = stamp
        if self.loss.lost:
            self._end_command_loss()
        if verdict is Verdict.TAKE:
            self._last_command_wall = time.monotonic()
            if self._rt_stale and stamp == self.k * self.period_ns:
                self._rt_stale = False
                self.get_logger().info(f'fresh commands again at t = {self._t_now():.3f} s')
            if not self.started:
                self._start_realtime()
            return
        self.started = True
        self._step(tau)

    def _fallback_torque(self) -> np.ndarray:
        """``timeout_fallback`` at the current state (:mod:`biped_sim.fallback`)."""
        damping = None
        if self.fallback == 'damped_hold':
            mm = self.model.terms(self.sim.q, self.sim.v).mass_matrix
            damping = fallback_damping(mm, self.period_ns * 1e-9,
                                       self.values['fallback_damping'])
        return fallback_torque(self.fallback, self.last_tau, self.sim.v[3:], damping)

    def _t_now(self) -> float:
        return self.k * self.period_ns / 1e9

    # ------------------------------------------------------------------ command loss
    def _begin_command_loss(self, what: str, quiet_s: float) -> None:
        """No command for ``command_timeout`` (``quiet_s`` wall seconds, measured): say so once,
        then stop or simulate on."""
        self.loss.begin(self.k * self.period_ns)
        then = ('stopping (on_command_loss=stop)' if self.on_command_loss == 'stop' else
                'simulating on (on_command_loss=continue) until a command answers a state')
        self.get_logger().warning(
            f'{what} within {self.command_timeout} s (quiet for {quiet_s:.3f} s wall): '
            f'applying {self.fallback} '
            f'(timeout {self.loss.episodes}); controller lost? {then}')
        self._publish_status(force=True)
        if self.on_command_loss == 'stop':
            self._finish(EXIT_COMMAND_LOSS, 'stopped: commands lost')

    def _end_command_loss(self) -> None:
        lost_s = self.loss.end(self.k * self.period_ns)
        self._lost_timer.cancel()
        self.get_logger().info(
            f'commands are back at t = {self._t_now():.3f} s after {lost_s:.3f} s simulated on '
            f'{self.fallback} ({self.loss.episode_steps} fallback steps): '
            f"{'lockstep' if self.mode == 'lockstep' else 'realtime'} control resumed")
        self._publish_status(force=True)

    def _step_fallback(self) -> None:
        self.loss.fallback_step()
        self._step(self._fallback_torque())

    def _on_lost_tick(self) -> None:
        if self.finished or not self.loss.lost:
            self._lost_timer.cancel()
            return
        self._step_fallback()

    # ------------------------------------------------------------------ stepping
    def _step(self, tau: np.ndarray) -> None:
        try:
            self.sim.advance(tau)
        except SimulationDiverged as exc:
            self.get_logger().error(f'simulation diverged: {exc}')
            self._finish(1, 'stopped: simulation diverged')
            return
        self.k += 1
        self.counters['steps'] += 1
        self._publish_state()
        if self._progress_every and self.k % self._progress_every == 0:
            now = time.monotonic()
            rtf = (self.k - self._progress_k) * self.period_ns * 1e-9 / max(
                now - self._progress_wall, 1e-9)
            self._progress_wall, self._progress_k = now, self.k
            self.get_logger().info(f't_sim={self.k * self.period_ns / 1e9:.2f} s, '
                                   f'real-time factor {rtf:.2f}')
        if self.final_k is not None and self.k >= self.final_k:
            self.get_logger().info(f'duration reached at t = {self.k * self.period_ns / 1e9} s')
            self._finish(0, 'finished')

    def _finish(self, code: int, text: str = 'finished') -> None:
        self.finished = True
        self._finish_text = text
        self._exit_code = code
        self._finish_wall = time.monotonic()
        self._lost_timer.cancel()
        c, loss = self.counters, self.loss
        summary = (f"run summary: {c['steps']} steps to t = {self._t_now():.3f} s; command "
                   f'losses {loss.episodes} ({loss.fallback_steps} fallback steps, '
                   f"{loss.recoveries} recoveries); rejected {c['rejected_commands']}, stale "
                   f"{c['stale_commands']}, topic collisions {c['topic_collisions']}")
        if self.mode == 'realtime':
            share = 100.0 * c['missed_deadlines'] / max(c['steps'], 1)
            steps, wall = self._pacer.elapsed(self._finish_wall, self.k)
            summary += (f"; realtime: missed deadlines {c['missed_deadlines']} ({share:.1f} % "
                        f"of steps), held {c['held_steps']}, overruns {c['overruns']}, "
                        f"{steps} steps in {wall:.3f} s wall")
        log = self.get_logger().info if code == 0 else self.get_logger().error
        log(summary)
        self._publish_status(force=True)

    def _start_realtime(self) -> None:
        self.started = True
        now = time.monotonic()
        self._pacer.start(now, self.k)
        self._last_command_wall = max(self._last_command_wall, now)

    def _realtime_torque(self) -> np.ndarray:
        """Torque of the next realtime step: the answer to state k, else the held command while
        it is young enough, else the fallback (every non-answer is a missed deadline)."""
        if self.loss.lost:   # no answer either: a missed deadline too
            self.counters['missed_deadlines'] += 1
            self.loss.fallback_step()
            return self._fallback_torque()
        k_ns = self.k * self.period_ns
        source = realtime_step_source(k_ns, self._cmd_ns, self._max_hold_ns)
        if source is StepSource.ANSWER:
            return self.last_tau
        self.counters['missed_deadlines'] += 1
        if source is StepSource.FALLBACK:
            self.loss.held_too_long_step()
            if not self._rt_stale:
                self._rt_stale = True
                self.get_logger().warning(
                    f'latest command is {(k_ns - self._cmd_ns) / 1e9:.3f} s older than state '
                    f"t = {self._t_now():.3f} s (bound realtime_max_hold_steps = "
                    f"{self.values['realtime_max_hold_steps']}): applying {self.fallback} "
                    'until a fresh command arrives')
            return self._fallback_torque()
        self.counters['held_steps'] += 1
        return self.last_tau

    def _on_realtime_tick(self) -> None:
        if not self.started or self.finished:
            return
        now = time.monotonic()
        if now - self._last_command_wall > self.command_timeout and not self.loss.lost:
            self._begin_command_loss('no /joint_commands', now - self._last_command_wall)
            if self.finished:
                return
        due, overrun = self._pacer.due(now, self.k)
        if overrun:
            self.counters['overruns'] += 1
        for i in range(due):
            if i and self.between_steps is not None:
                self.between_steps()   # composed: let the controller answer the last state
            self._step(self._realtime_torque())
            if self.finished:
                break

    def _check_collisions(self, now: float) -> None:
        """A second controller or simulator on this domain: warn once per episode, count it."""
        if now < self._next_collision_check:
            return
        self._next_collision_check = now + _COLLISION_CHECK_S
        counts = {'command': self.count_publishers(topics.JOINT_COMMANDS),
                  'state': self.count_publishers(topics.JOINT_STATES)}
        limits = {'command': 1, 'state': 1}  # one controller; this simulator itself
        for key, n in counts.items():
            if n > limits[key] and not self._collision_warned[key]:
                self._collision_warned[key] = True
                self.counters['topic_collisions'] += 1
                domain = os.environ.get('ROS_DOMAIN_ID', '0')
                if key == 'command':
                    text = (f'{n} publishers on {topics.JOINT_COMMANDS}: two controllers '
                            f'command this simulator (ROS_DOMAIN_ID {domain}); their commands '
                            'collide')
                else:
                    text = (f'{n} publishers on {topics.JOINT_STATES}: another simulator runs '
                            f'on ROS_DOMAIN_ID {domain}; controllers will mix both states '
                            '(give each system its own domain)')
                self.get_logger().warning(text)
            elif n <= limits[key]:
                self._collision_warned[key] = False
        if counts != self._publisher_counts:
            self._publisher_counts = counts
            self._publish_status(force=True)

    def _on_watchdog(self) -> None:
        now = time.monotonic()
        if self.finished:
            if now - self._finish_wall >= _LINGER_S and not self.done.done():
                self.done.set_result(self._exit_code)
            return
        self._check_collisions(now)
        self._publish_status()
        quiet = now - self._last_publish_wall
        if not self.started:
            if quiet >= self.values['startup_republish_period'] and self._subscribers_ready():
                self._publish_state()
        elif self.mode == 'lockstep' and not self.loss.lost and quiet >= self.command_timeout:
            self._begin_command_loss(
                f'no /joint_commands stamped {self.k * self.period_ns / 1e9:.6f} s', quiet)
            if not self.finished:
                self._step_fallback()
                self._lost_timer.reset()

    # ------------------------------------------------------------------ publishing
    def _publish_state(self) -> None:
        """Publish state k on the six state topics, ``/clock`` last, all stamped t_k."""
        if self.fast_cdr:
            self._publish_state_cdr()
        else:
            self._publish_state_msgs()
        self._last_publish_wall = time.monotonic()

    def _publish_state_cdr(self) -> None:
        """:meth:`_publish_state_msgs` as CDR bytes: the same messages, value for value."""
        ns = self.k * self.period_ns
        sim = self.sim
        q, v = sim.q, sim.v
        reading = self.sensor.read(self.k, sim.contact_reading())
        # /foot_contacts first: the gait-phase node (on the other core) computes the phase
        # while the rest goes out, and the controller waits for that phase last
        send(self._pub_contacts, 'joint_state', ns, topics.CONTACT_POINT_NAMES,
             reading.compression.tolist(), reading.compression_rate.tolist(),
             reading.vertical_force.tolist())
        send(self._pub_joints, 'joint_state', ns, JOINT_NAMES, q[3:].tolist(), v[3:].tolist(),
             sim.applied_torque.tolist())
        for leg in ('left', 'right'):
            fx, fz, my = reading.wrench[leg].tolist()
            send(self._pub_wrench[leg], 'wrench_stamped', ns, topics.SOLE_FRAME[leg],
                 (fx, 0.0, fz), (0.0, my, 0.0))
        # as conversions.fill_odom: pitch quaternion, twist rotated into base_link
        x, z, theta = (float(a) for a in q[:3])
        vx, vz, w = (float(a) for a in v[:3])
        vx_b, vz_b = world_to_base_velocity(theta, vx, vz)
        send(self._pub_odom, 'odometry', ns, topics.ODOM_FRAME, topics.BASE_FRAME,
             (x, 0.0, z), pitch_to_quaternion(theta), (vx_b, 0.0, vz_b), (0.0, w, 0.0))
        # last: no loop node reads /clock (they take sim time from the stamps), observers do
        if self._clock_schedule.due(ns):
            self._pub_clock.publish(fastcdr.encode_clock(ns))

    def _publish_state_msgs(self) -> None:
        ns = self.k * self.period_ns
        sim = self.sim
        q, v = sim.q, sim.v
        reading = self.sensor.read(self.k, sim.contact_reading())
        fc = self._msg_contacts   # first: see _publish_state_cdr
        set_stamp(fc.header.stamp, ns)
        fc.position = reading.compression.tolist()
        fc.velocity = reading.compression_rate.tolist()
        fc.effort = reading.vertical_force.tolist()
        self._pub_contacts.publish(fc)

        js = self._msg_joints
        set_stamp(js.header.stamp, ns)
        js.position = q[3:].tolist()
        js.velocity = v[3:].tolist()
        js.effort = sim.applied_torque.tolist()
        self._pub_joints.publish(js)

        for leg in ('left', 'right'):
            fx, fz, my = reading.wrench[leg].tolist()
            msg = fill_wrench(self._msg_wrench[leg], ns, topics.SOLE_FRAME[leg], fx, fz, my)
            self._pub_wrench[leg].publish(msg)

        odom = fill_odom(self._msg_odom, ns, topics.ODOM_FRAME, topics.BASE_FRAME, q[:3], v[:3])
        self._pub_odom.publish(odom)

        if self._clock_schedule.due(ns):
            clock = self._msg_clock   # last: see _publish_state_cdr
            set_stamp(clock.clock, ns)
            self._pub_clock.publish(clock)

    def _publish_status(self, force: bool = False) -> None:
        now = time.monotonic()
        c, loss = self.counters, self.loss
        snapshot = (loss.episodes, c['rejected_commands'], c['overruns'], loss.lost,
                    self._rt_stale, c['topic_collisions'], loss.recoveries)
        changed = snapshot != self._status_snapshot
        due = now - self._last_status_wall >= self.values['status_period']
        if not (force or due or (changed and now - self._last_status_wall >= 0.1)):
            return
        self._status_snapshot = snapshot
        self._last_status_wall = now
        if self.finished:
            level = DiagnosticStatus.OK if self._exit_code == 0 else DiagnosticStatus.ERROR
            text = self._finish_text
        elif not self.started:
            level, text = DiagnosticStatus.OK, 'waiting for the first command'
        elif loss.lost:
            level, text = DiagnosticStatus.ERROR, f'commands lost: applying {self.fallback}'
        elif self._rt_stale:
            level, text = DiagnosticStatus.WARN, f'commands stale: applying {self.fallback}'
        elif self._collision_warned['command'] or self._collision_warned['state']:
            level, text = DiagnosticStatus.WARN, 'topic collision: more than one publisher'
        elif loss.episodes or c['rejected_commands'] or c['overruns']:
            level, text = DiagnosticStatus.WARN, 'running with timeouts or rejected commands'
        else:
            level, text = DiagnosticStatus.OK, 'running'
        status = DiagnosticStatus(level=level, name='biped_sim', message=text,
                                  hardware_id='biped_sim')
        status.values = key_values(KeyValue, [
            ('mode', self.mode), ('sim_time_s', self.k * self.period_ns / 1e9),
            ('steps', c['steps']), ('timeouts', loss.episodes),
            ('rejected_commands', c['rejected_commands']),
            ('stale_commands', c['stale_commands']), ('overruns', c['overruns']),
            ('timeout_fallback', self.fallback), ('started', self.started),
            ('command_lost', loss.lost), ('fallback_steps', loss.fallback_steps),
            ('recoveries', loss.recoveries), ('missed_deadlines', c['missed_deadlines']),
            ('held_steps', c['held_steps']), ('topic_collisions', c['topic_collisions']),
            ('joint_limit_steps', self.sim.joint_limit_steps),
            ('body_contact_steps', self.sim.body_contact_steps),
            ('command_publishers', self._publisher_counts['command']),
            ('state_publishers', self._publisher_counts['state']),
            ('on_command_loss', self.on_command_loss)])
        arr = DiagnosticArray(status=[status])
        set_stamp(arr.header.stamp, self.k * self.period_ns)
        self._pub_status.publish(arr)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``biped_sim_node``."""
    return run_node(SimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
