"""The controller node's behaviour without ROS: step assembly and fault supervision.

:class:`ControllerCore` takes the five decoded inputs of each simulation step (joint states,
odometry, two sole wrenches, gait phase; any objects with the fields of those messages) with the
wall time they arrived, pairs them by stamp (:class:`~.step_assembly.StepAssembler`), calls
:meth:`WalkingController.update` for a complete step and returns what the node publishes: the
command for that stamp, and when a status report is due. The node converts and publishes; this
module reads no clock but ``time.perf_counter`` for the compute-time statistics.

Faults (docs/faults.md), each reported once per episode as an :class:`Event` and counted in
:meth:`ControllerCore.status`:

* no joint states for ``state_timeout_s`` wall seconds: the simulator is gone; nothing is
  answered (commands only ever answer received states) until states come back;
* a stamp going back (to 0, or after such a silence; :func:`biped_common.health.stamp_went_back`):
  a new simulator run; the controller starts afresh (new gait plan, pending steps dropped);
* the first state later than ``join_threshold_s``: the controller joined a running simulation;
  it takes over with a *joint hold* (:func:`.joint_hold.joint_hold_torque` on the joint angles
  measured then) instead of starting the gait plan mid-walk;
* a step whose four state inputs are complete but whose gait phase is missing after
  ``phase_timeout_s`` wall seconds: that step and the following ones are computed with the last
  known phases for up to ``phase_hold_s`` of simulated time, then the joint hold is latched;
* an input for the step just answered that the step already had (the simulator re-publishes
  state 0 at start-up, and the gait-phase node answers each copy) is a *repeat*, counted
  ``repeated_inputs`` and otherwise ignored; any other input for a step already answered or
  passed over is *late*: counted ``late_inputs`` and warned about;
* an input whose bytes did not decode (:class:`Undecodable`) or whose values are invalid: its
  step is answered with zero torque, counted ``invalid_inputs``.
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from biped_common.conversions import MessageError, checked_stamp_ns, controller_measurements
from biped_common.health import (DuplicatePublishers, Every, Level, SilenceWatchdog,
                                 any_count, decide_status, stamp_went_back)
from biped_model.params import JOINT_NAMES

from biped_impedance_controller.controller import (ControllerInput, ControllerParams,
                                                   WalkingController)
from biped_impedance_controller.gait import GaitParams
from biped_impedance_controller.joint_hold import joint_hold_torque
from biped_impedance_controller.step_assembly import Dropped, StatePeriodCheck, StepAssembler

#: the input kinds of a step, the gait phase last
INPUTS = ('joint_states', 'odom', 'left_wrench', 'right_wrench', 'gait_phase')
PHASE = 'gait_phase'
#: counters that make the status WARN once non-zero
FAULT_COUNTS = ('incomplete_dropped', 'invalid_inputs', 'compute_errors', 'state_timeouts',
                'phase_timeouts', 'topic_collisions')
#: wall time between two rate-limited warnings [s]
WARN_INTERVAL_S = 1.0
#: wall period of the duplicate-publisher check [s]
COLLISION_CHECK_S = 1.0
#: what each topic key's collision means
_COLLISION_TEXT = {'command': ('/joint_commands', 'another controller publishes /joint_commands'),
                   'state': ('/joint_states', 'more than one simulator publishes /joint_states')}


@dataclass(frozen=True)
class SupervisorParams:
    """The controller node's fault supervision (ROS parameters at the node's top level).

    Attributes
    ----------
    status_period_steps : int
        Commands between two periodic status reports; also the window of the compute-time
        statistics.
    max_pending_steps : int
        Incomplete steps kept while waiting for their inputs.
    state_timeout_s : float
        Wall time without joint states after which the simulator is reported gone [s].
    phase_timeout_s : float
        Wall time a step with its state complete waits for its gait phase [s].
    phase_hold_s : float
        Simulated time the last known phases stand in for missing ones; then the hold [s].
    join_threshold_s : float
        A first state stamped later than this means a running simulation was joined [s].
    hold_stiffness, hold_damping : tuple of 3 floats
        Joint hold gains (hip, knee, ankle) [N m/rad], [N m s/rad].
    """

    status_period_steps: int = 500
    max_pending_steps: int = 50
    state_timeout_s: float = 1.0
    phase_timeout_s: float = 0.5
    phase_hold_s: float = 0.05
    join_threshold_s: float = 0.05
    # About 0.7 of critical damping on the effective joint inertias (hip, knee ~0.035, foot
    # about the ankle ~0.001 kg m^2); D T / I stays far below the explicit-damper limit 2.
    hold_stiffness: tuple[float, float, float] = (600.0, 600.0, 100.0)
    hold_damping: tuple[float, float, float] = (6.0, 6.0, 0.4)

    def __post_init__(self) -> None:
        for name in ('status_period_steps', 'max_pending_steps'):
            if getattr(self, name) < 1:
                raise ValueError(f'{name} must be >= 1, got {getattr(self, name)}')
        for name in ('state_timeout_s', 'phase_timeout_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')
        for name in ('phase_hold_s', 'join_threshold_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be finite and >= 0, got {value}')
        for name in ('hold_stiffness', 'hold_damping'):
            value = tuple(getattr(self, name))
            if len(value) != 3 or not all(math.isfinite(x) and x >= 0.0 for x in value):
                raise ValueError(f'{name} must be 3 finite values >= 0, got {value}')


class Undecodable:
    """Stands in for an input whose bytes did not decode, under the stamp they start with: the
    step is then answered like one with invalid values (zero torque, ``invalid_inputs``)."""

    __slots__ = ('header', 'error')

    def __init__(self, stamp_ns: int, error: str) -> None:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        self.header = SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec))
        self.error = error


class Event(NamedTuple):
    """A fact for the log: ``level`` 'info' or 'warning', and one line (the node logs it:
    :func:`biped_common.node_ros.drain_events`; nothing parses it)."""

    level: str
    text: str


class Command(NamedTuple):
    """Publish ``/joint_commands`` stamped ``stamp_ns`` with ``effort`` [N m], shape (6,)."""

    stamp_ns: int
    effort: np.ndarray


class StatusDue(NamedTuple):
    """Publish ``/controller/status`` stamped ``stamp_ns`` (:meth:`ControllerCore.status`)."""

    stamp_ns: int


@dataclass(frozen=True)
class ControllerStatus:
    """``/controller/status``: level, message and key values (docs/interfaces.md)."""

    stamp_ns: int
    level: Level
    message: str
    values: dict[str, Any]


class ComputeTimes:
    """Wall times of the last ``window`` control-law calls [s], a ring of fixed size."""

    def __init__(self, window: int) -> None:
        self._ring: collections.deque[float] = collections.deque(maxlen=max(1, int(window)))

    def add(self, seconds: float) -> None:
        self._ring.append(seconds)

    def __len__(self) -> int:
        return len(self._ring)

    def summary_us(self) -> dict[str, float]:
        """Median and 99th percentile [us] (empty before the first call)."""
        if not self._ring:
            return {}
        arr = np.fromiter(self._ring, dtype=float, count=len(self._ring)) * 1e6
        return {'compute_median_us': round(float(np.median(arr)), 1),
                'compute_p99_us': round(float(np.percentile(arr, 99)), 1)}


_NOTHING: tuple = ()


class ControllerCore:
    """Input assembly and fault supervisor of the controller node (see the module docstring).

    Call :meth:`offer` for every input, :meth:`tick` from a wall-clock watchdog (every ~20 ms)
    and :meth:`publishers` with the publisher counts when :attr:`collision_check` is due. Each
    returns the outputs in order (:class:`Command`, :class:`StatusDue`); :attr:`events` collects
    the log lines, to be drained by the caller; :attr:`stop` is set (a reason) when the
    simulator's period does not match ``control_period_s`` and nothing more is answered.
    """

    def __init__(self, params: ControllerParams, gait: GaitParams,
                 supervision: SupervisorParams = SupervisorParams(),
                 controller: WalkingController | None = None, now: float = 0.0) -> None:
        self.params = params
        self.gait = gait
        self.sup = supervision
        self.controller = controller if controller is not None else WalkingController(params,
                                                                                      gait)
        self.steps = StepAssembler(INPUTS, PHASE, supervision.max_pending_steps)
        self.period_check = StatePeriodCheck(int(round(params.control_period_s * 1e9)))
        self.counts = {'commands': 0, 'incomplete_dropped': 0, 'late_inputs': 0,
                       'repeated_inputs': 0, 'invalid_inputs': 0, 'compute_errors': 0,
                       'state_timeouts': 0, 'sim_restarts': 0, 'phase_timeouts': 0,
                       'phase_held_steps': 0, 'hold_steps': 0, 'topic_collisions': 0}
        self.compute = ComputeTimes(supervision.status_period_steps)
        self.events: list[Event] = []
        self.stop: str | None = None
        #: stamp of the latest joint states received [ns] (the node's sim clock follows it)
        self.state_ns = 0
        self.collision_check = Every(COLLISION_CHECK_S)
        self._collisions = DuplicatePublishers({'command': 1, 'state': 1})
        self._states = SilenceWatchdog(supervision.state_timeout_s)
        self._phase_hold_ns = int(round(supervision.phase_hold_s * 1e9))
        self._hold_k = np.asarray(supervision.hold_stiffness, dtype=float)
        self._hold_d = np.asarray(supervision.hold_damping, dtype=float)
        self._last_warn = -math.inf
        # since the last input that was not late: a stream of late ones (all behind one step
        # stamped in the future, say) is no sign of life and ends in a restart
        self._last_input_wall = now
        self._new_run()

    def _new_run(self) -> None:
        """Per-run fault state (reset when a new simulator run starts)."""
        self._first_step = True
        self._phase_wall: float | None = None
        self._phase_ns: int | None = None
        self._last_phases: dict[str, str] | None = None
        self._done_had_phase = False   # the last answered step was computed with its phase
        self.phase_lost = False
        self.hold: np.ndarray | None = None   # latched joint hold angles [rad], shape (6,)
        self.hold_reason = ''

    # ------------------------------------------------------------------ log lines
    def _event(self, level: str, text: str) -> None:
        self.events.append(Event(level, text))

    def _warn(self, text: str, now: float) -> None:
        """A warning rate limited to one per :data:`WARN_INTERVAL_S` (repeated faults)."""
        if now - self._last_warn > WARN_INTERVAL_S:
            self._last_warn = now
            self._event('warning', text)

    def invalid(self, kind: str, error: str, now: float) -> None:
        """An input without even a readable stamp: counted and dropped."""
        self.counts['invalid_inputs'] += 1
        self._warn(f'{kind}: message dropped, {error}', now)

    @property
    def state_lost(self) -> bool:
        return self._states.lost

    @property
    def last_done_ns(self) -> int:
        """Stamp of the latest step answered [ns] (-1 before the first)."""
        return self.steps.last_done_ns

    # ------------------------------------------------------------------ inputs
    def alive(self, now: float) -> None:
        """The caller waited (e.g. for command readers): inputs queued meanwhile are no sign of
        the simulator's silence."""
        self._last_input_wall = now

    def offer(self, kind: str, msg: Any, now: float) -> Sequence[Command | StatusDue]:
        """Input ``kind`` (one of :data:`INPUTS`) received at wall time ``now`` [s]."""
        try:
            stamp = checked_stamp_ns(msg.header.stamp)
        except MessageError as exc:   # no step to match it to: count it, nothing else
            self.invalid(kind, str(exc), now)
            return _NOTHING
        steps = self.steps
        out: list[Command | StatusDue] | tuple = _NOTHING
        if kind == 'joint_states':
            self.state_ns = stamp
            if self._states.heard(now):
                self._event('info', f'/joint_states are back (t = {stamp / 1e9:.3f} s)')
                out = [StatusDue(stamp)]   # the status changes
        last = steps.last_done_ns
        if stamp <= last and stamp_went_back(stamp, last, now - self._last_input_wall,
                                             self.sup.state_timeout_s, repeat_counts=True):
            out = [*out, self._restart(stamp)]
        if kind == PHASE:
            self._phase_wall = now
            if self.phase_lost:
                self.phase_lost = False
                self._event('info', f'/gait_phase is back (t = {stamp / 1e9:.3f} s)'
                            + (' ; joint hold stays latched' if self.hold is not None else ''))
                out = [*out, StatusDue(stamp)]
        offered = steps.offer(kind, stamp, msg, now, self.phase_lost)
        if offered.late:
            if stamp == steps.last_done_ns:
                self._last_input_wall = now   # the answered step: the simulator is alive
                if kind != PHASE or self._done_had_phase:
                    # an input that step had, again: state 0 is re-published at start-up,
                    # and the gait-phase node answers each copy
                    self.counts['repeated_inputs'] += 1
                    return out
            self.counts['late_inputs'] += 1
            self._warn(f'{kind} stamped {stamp} ns arrived after that step was answered', now)
            return out
        self._last_input_wall = now
        if offered.dropped:
            self._count_dropped(offered.dropped, now)
        if offered.step is not None:
            if out is _NOTHING:
                out = []
            self._step(*offered.step, now, out)
        return out

    def tick(self, now: float) -> Sequence[Command | StatusDue]:
        """The wall-clock watchdog at ``now`` [s]: simulator silence, steps waiting for their
        gait phase beyond ``phase_timeout_s`` (computed now, with the last phases)."""
        out: list[Command | StatusDue] = []
        timeout = self.sup.state_timeout_s
        # Armed once the simulator has stepped (state 0 is re-published slowly at start-up).
        if self._states.check(now, armed=self.steps.last_done_ns > 0):
            self.counts['state_timeouts'] += 1
            self._event('warning',
                        f'no /joint_states for {timeout} s (last answered t = '
                        f'{max(self.steps.last_done_ns, 0) / 1e9:.3f} s): simulator gone? '
                        'publishing nothing until states return')
            out.append(StatusDue(max(self.steps.last_done_ns, 0)))
        # Before the first gait phase ever arrives the gait-phase node may still be starting
        # (discovery takes a while on a loaded machine): wait, do not fall back.
        if self._phase_wall is None:
            return out
        for stamp, entry in self.steps.waited_for_phase(now, self.sup.phase_timeout_s):
            if not self.phase_lost:
                self.phase_lost = True
                self.counts['phase_timeouts'] += 1
                self._event('warning',
                            f'no /gait_phase for step t = {stamp / 1e9:.3f} s within '
                            f'{self.sup.phase_timeout_s} s: gait-phase node gone? using the '
                            f'last phases for up to {self.sup.phase_hold_s} s, then a joint '
                            'hold')
            self._step(stamp, entry, now, out)
        return out

    def publishers(self, counts: Mapping[str, int]) -> None:
        """Publisher counts on ``/joint_commands`` ('command') and ``/joint_states`` ('state'):
        a collision episode begins above one each (two systems on one ROS domain)."""
        for key in self._collisions.update(counts):
            self.counts['topic_collisions'] += 1
            topic, what = _COLLISION_TEXT[key]
            self._event('warning', f'{counts[key]} publishers on {topic}: {what}; give each '
                        'system its own ROS_DOMAIN_ID')

    # ------------------------------------------------------------------ faults
    def _count_dropped(self, dropped: Sequence[Dropped], now: float) -> None:
        for stamp, missing in dropped:
            self.counts['incomplete_dropped'] += 1
            self._warn(f'dropped step {stamp} ns: never received {missing}', now)

    def _restart(self, stamp: int) -> StatusDue:
        """A stamp went back: a new simulator run. Start over (fresh plan and detector state)."""
        self.counts['sim_restarts'] += 1
        self._event('warning',
                    f'simulator restarted (stamp went back from '
                    f'{self.steps.last_done_ns / 1e9:.3f} s to {stamp / 1e9:.3f} s): new run, '
                    'the gait plan starts again')
        # the same plan: it is read-only, and planning a long walk again would take seconds
        self.controller = WalkingController(self.params, self.gait, self.controller.model,
                                            plan=self.controller.plan)
        self.steps.reset()
        self.period_check.reset()
        self._new_run()
        return StatusDue(stamp)

    def _latch_hold(self, q: np.ndarray, reason: str) -> None:
        self.hold = np.array(q[3:], dtype=float)
        self.hold_reason = reason
        self._event('warning', f'{reason}: joint hold at the measured joint angles')

    # ------------------------------------------------------------------ stepping
    def _step(self, stamp: int, entry: dict[str, Any], now: float, out: list) -> None:
        if self.stop is not None:   # a period mismatch: answer nothing more
            return
        if not self.period_check.done:
            problem = self.period_check.observe(stamp)
            if problem:
                self.stop = problem
                return
        dropped = self.steps.begin(stamp)   # older ones can never complete now
        if dropped:
            self._count_dropped(dropped, now)
        self._done_had_phase = PHASE in entry
        tau = self._compute(stamp, entry, now, out)
        out.append(Command(stamp, tau))
        counts = self.counts
        counts['commands'] += 1
        if counts['commands'] % self.sup.status_period_steps == 0:
            out.append(StatusDue(stamp))

    def _compute(self, stamp: int, entry: dict[str, Any], now: float, out: list) -> np.ndarray:
        try:
            bad = [f'{kind}: {m.error}' for kind, m in entry.items()
                   if isinstance(m, Undecodable)]
            if bad:
                raise MessageError('; '.join(bad))
            q, v, wrench, phases = controller_measurements(
                entry['joint_states'], entry['odom'], entry['left_wrench'],
                entry['right_wrench'], entry.get(PHASE), JOINT_NAMES)
        except ValueError as exc:
            self.counts['invalid_inputs'] += 1
            self._warn(f'step {stamp} ns: invalid inputs ({exc}), zero torque', now)
            return np.zeros(6)
        return self.control(stamp, q, v, wrench, phases, now=now, out=out)

    def control(self, stamp: int, q: np.ndarray, v: np.ndarray, wrench: dict[str, np.ndarray],
                phases: dict[str, str] | None, t_s: float | None = None, now: float = 0.0,
                out: list | None = None) -> np.ndarray:
        """The torque answering validated measurements of step ``stamp`` [ns]: the control law,
        or the joint hold once latched (joining a running run; phases missing beyond
        ``phase_hold_s``, bridged with the last ones until then). ``q, v`` shape (9,),
        ``phases`` None when missing; ``t_s`` the time the law sees (default ``stamp`` in s;
        the pure loop passes the simulator's own float). Returns shape (6,) [N m]."""
        if self._first_step:
            self._first_step = False
            if stamp > self.sup.join_threshold_s * 1e9:
                self._latch_hold(q, f'joined a running simulation at t = {stamp / 1e9:.3f} s')
        if phases is not None:
            self._last_phases, self._phase_ns = phases, stamp
        elif self.hold is None:
            if self._last_phases is not None and stamp - self._phase_ns <= self._phase_hold_ns:
                phases = self._last_phases
                self.counts['phase_held_steps'] += 1
            else:
                since = 'start' if self._phase_ns is None else f't = {self._phase_ns / 1e9:.3f} s'
                self._latch_hold(q, f'no /gait_phase since {since}')
                if out is not None:
                    out.append(StatusDue(stamp))
        if self.hold is not None:
            self.counts['hold_steps'] += 1
            return joint_hold_torque(self.hold, q[3:], v[3:], self._hold_k, self._hold_d,
                                     self.params.torque_limit)
        t0 = time.perf_counter()
        try:
            tau = self.controller.update(ControllerInput(
                stamp * 1e-9 if t_s is None else t_s, q, v, wrench, phases))
        except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
            self.counts['compute_errors'] += 1
            self._warn(f'step {stamp} ns: control law failed ({exc}), zero torque', now)
            tau = np.zeros(6)
        self.compute.add(time.perf_counter() - t0)
        return tau

    # ------------------------------------------------------------------ status
    def status(self, stamp: int) -> ControllerStatus:
        """The ``/controller/status`` report stamped ``stamp`` [ns]."""
        c = self.controller
        holding = self.hold is not None
        decided = decide_status([
            (c.fallen, Level.ERROR, 'fallen'),
            (holding, Level.ERROR, f'joint hold: {self.hold_reason}'),
            (self.state_lost, Level.WARN, 'no state: simulator gone?'),
            (self.phase_lost, Level.WARN, 'no gait phase: using the last phases'),
            (any_count(self.counts, FAULT_COUNTS), Level.WARN, 'ok'),
        ])
        values: dict[str, Any] = dict(self.counts)
        values.update(mode=c.params.mode, strikes=len(c.strikes), fallen=c.fallen,
                      clipped_ticks=c.clipped_ticks, singular_ticks=c.singular_ticks,
                      holding=holding, state_lost=self.state_lost, phase_lost=self.phase_lost)
        values.update(self.compute.summary_us())
        return ControllerStatus(stamp, decided.level, decided.message, values)
