"""The simulator's supervisor without ROS: lockstep and realtime stepping, command loss, status.

:class:`SimSupervisor` owns the :class:`~biped_sim.simulator.Simulator` and decides, from decoded
inputs and the wall time given with each of them, when a step is integrated and with which
torque. Its inputs: a valid command with its stamp (:meth:`~SimSupervisor.command`), a rejected
one (:meth:`~SimSupervisor.reject`), the watchdog tick, the realtime tick, the lockstep
fallback tick and the publisher counts seen on the graph. Its outputs: every new state goes to
the ``publish`` callback (the node writes the state topics), each input returns the events it
caused (:mod:`biped_sim.run_events`; the node logs them), :meth:`~SimSupervisor.status` gives
the ``/sim/status`` content and :class:`~biped_sim.run_events.RunSummary` the end of a run.

The protocol (docs/interfaces.md, docs/faults.md): in ``lockstep`` the step runs when the
command answering the state just published arrives; in ``realtime`` the wall clock makes steps
due (:class:`~biped_sim.realtime.WallPacer`) and each takes the answer to its state, else the
latest command held (a missed deadline) for at most ``realtime_max_hold_steps``, else the
fallback. No command for ``command_timeout`` wall seconds is a loss episode
(:class:`biped_common.health.SilenceWatchdog`, :class:`~biped_sim.commands.CommandLoss`): the
run stops (exit code 3) or simulates on with ``timeout_fallback`` until a command answers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from biped_common.health import (DuplicatePublishers, Every, Level, SilenceWatchdog, Status,
                                 decide_status)
from biped_model.params import NJ
from biped_sim.commands import CommandLoss, Verdict, judge_command
from biped_sim.fallback import (DEFAULT_EFFORT_LIMIT, FALLBACKS, fallback_damping,
                                fallback_torque)
from biped_sim.realtime import StepSource, WallPacer, realtime_step_source
from biped_sim.run_events import (Collision, CommandLossBegan, CommandLossEnded, Diverged,
                                  DurationReached, Event, Finished, FreshAgain, HoldExpired,
                                  Progress, Rejected, RunSummary, SimStatus, write_summary)
from biped_sim.simulator import SimulationDiverged, Simulator

MODES = ('lockstep', 'realtime')
ON_COMMAND_LOSS = ('continue', 'stop')
#: exit code of a simulator stopped because its commands were lost (on_command_loss: stop)
EXIT_COMMAND_LOSS = 3
#: wall time between checks of the publisher counts (topic collisions) [s]
COLLISION_CHECK_S = 1.0
#: a status changed is published at once, but not more often than this [s]
_STATUS_MIN_GAP_S = 0.1
_NO_EVENTS: list = []   # returned (never appended to) when an input caused nothing


@dataclass(frozen=True)
class SupervisorParams:
    """The supervisor's parameters (ROS parameters of the same names, ``sim_node_params``).

    Attributes
    ----------
    mode : str
        ``lockstep`` or ``realtime`` (see the module docstring).
    command_timeout : float
        Wall time without a command after which the commands are lost [s].
    timeout_fallback : str
        Torque while commands are lost or too old, one of :data:`biped_sim.fallback.FALLBACKS`.
    on_command_loss : str
        ``continue`` (simulate on with the fallback) or ``stop`` (exit code 3).
    realtime_max_hold_steps : int
        Realtime: control periods of stamp age a held command may have (0 = no bound).
    fallback_damping : float
        Joint damping of ``damped_hold`` [N m s/rad].
    fallback_effort_limit : float
        Bound of the torque ``damped_hold`` holds on each joint [N m]; the default
        (:data:`biped_sim.fallback.DEFAULT_EFFORT_LIMIT`, 40) holds the robot's weight on one
        leg and no more. Near a joint stop the hold fades out (:func:`biped_sim.fallback.
        bounded_hold`).
    duration : float
        Simulated time after which the run finishes [s]; 0 = unlimited.
    real_time_factor : float
        Realtime: simulated seconds per wall second.
    realtime_wait_for_command : bool
        Realtime: hold state 0 until the first command arrives.
    startup_republish_period : float
        Wall time between re-publications of state 0 until the first command [s].
    status_period : float
        Wall period of ``/sim/status`` [s] (and at once on a change).
    progress_period : float
        Simulated time between :class:`Progress` events [s]; 0 = none.
    """

    mode: str = 'lockstep'
    command_timeout: float = 1.0
    timeout_fallback: str = 'damped_hold'
    on_command_loss: str = 'continue'
    realtime_max_hold_steps: int = 0
    fallback_damping: float = 5.0
    fallback_effort_limit: float = DEFAULT_EFFORT_LIMIT
    duration: float = 0.0
    real_time_factor: float = 1.0
    realtime_wait_for_command: bool = True
    startup_republish_period: float = 0.5
    status_period: float = 0.5
    progress_period: float = 1.0

    def __post_init__(self) -> None:
        for name, allowed in (('mode', MODES), ('timeout_fallback', FALLBACKS),
                              ('on_command_loss', ON_COMMAND_LOSS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f'{name} = {getattr(self, name)!r}: expected one of '
                                 f"{', '.join(allowed)}")
        for name in ('command_timeout', 'real_time_factor', 'startup_republish_period',
                     'status_period', 'fallback_effort_limit'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} = {value!r}: must be finite and > 0')
        for name in ('duration', 'progress_period', 'fallback_damping'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} = {value!r}: must be finite and >= 0')
        if self.realtime_max_hold_steps < 0:
            raise ValueError(f'realtime_max_hold_steps = {self.realtime_max_hold_steps!r}: '
                             'must be >= 0')


# ---------------------------------------------------------------------- the supervisor
class SimSupervisor:
    """Lockstep / realtime supervisor of one simulator run (see the module docstring).

    Parameters
    ----------
    sim : Simulator
        The physics, at state 0.
    params : SupervisorParams
    publish : callable
        ``publish() -> float`` writes the current state (``sim``, stamp :attr:`k_ns`) and
        returns the wall time once it is out [s] (the answer's deadline runs from then); called
        after every step and for every publication of state 0.
    now : float
        Wall time of construction [s] (monotonic).
    domain : str
        ``ROS_DOMAIN_ID``, named by the collision warnings.
    """

    def __init__(self, sim: Simulator, params: SupervisorParams, publish: Callable[[], float],
                 now: float, domain: str = '0') -> None:
        self.sim = sim
        self.params = params
        self._publish = publish
        self.domain = domain
        period = sim.params.control_period
        self.period_ns = int(round(period * 1e9))
        if abs(self.period_ns * 1e-9 - period) > 1e-12:
            raise ValueError(f'control period dt * steps_per_control = {period!r} s is not a '
                             'whole number of nanoseconds')
        p = params
        self.final_k = int(math.floor(p.duration / period + 1e-9)) if p.duration > 0 else None
        self.k = 0
        self.started = False
        self.finished = False
        self.exit_code = 0
        self.end_text = ''
        self.finish_wall = math.inf
        self.summary: RunSummary | None = None
        self.last_tau = np.zeros(NJ)
        self.counters = {'rejected_commands': 0, 'stale_commands': 0,
                         'overruns': 0, 'missed_deadlines': 0, 'held_steps': 0}
        self.loss = CommandLoss()
        self.watchdog = SilenceWatchdog(p.command_timeout)
        self.publishers = DuplicatePublishers({'command': 1, 'state': 1})  # one each: us
        self._collision_check = Every(COLLISION_CHECK_S)
        self._collision_check.next_s = now + COLLISION_CHECK_S
        self.loss_quiet_s = 0.0          # wall silence that began the latest loss [s]
        self.rt_stale = False            # realtime: held command older than the bound
        self.cmd_ns: int | None = None   # stamp of the latest valid command
        self._realtime = p.mode == 'realtime'
        self._pacer = WallPacer(p.real_time_factor / period)
        self._max_hold_ns = int(p.realtime_max_hold_steps) * self.period_ns
        self._damping_c = p.fallback_damping
        self._events: list[Event] = []
        self._status_snapshot: tuple = ()
        self._last_status_wall = -math.inf
        self._last_publish_wall = now
        self._first_step_wall: float | None = None
        self._progress_wall, self._progress_k = now, 0
        pk = p.progress_period / period
        self._progress_every = int(round(pk)) if pk > 0 else 0
        #: realtime catch-up (several steps in one tick): called between those steps (the
        #: composed runner lets the controller answer each state as it would if it kept up)
        self.between_steps: Callable[[], Any] | None = None
        if self._realtime and not p.realtime_wait_for_command:
            self._start_realtime(now)

    def describe(self) -> str:
        """The node's start-up line."""
        p, sp = self.params, self.sim.params
        duration = f'{p.duration} s' if p.duration > 0.0 else 'unlimited'
        return (f'{p.mode} simulator: dt {sp.dt} s x {sp.steps_per_control} = control period '
                f'{sp.control_period} s, duration {duration}, fallback {p.timeout_fallback}, '
                f'on command loss {p.on_command_loss}, ground steps '
                f'{list(self.sim.ground.steps)}')

    # ------------------------------------------------------------------ properties
    @property
    def k_ns(self) -> int:
        """Stamp of the current state t_k [ns]."""
        return self.k * self.period_ns

    @property
    def t_s(self) -> float:
        return self.k * self.period_ns / 1e9

    @property
    def final_ns(self) -> int | None:
        return None if self.final_k is None else self.final_k * self.period_ns

    @property
    def lost_stepping(self) -> bool:
        """Lockstep, commands lost, run going: the node's fallback timer must tick."""
        return not self._realtime and self.loss.lost and not self.finished

    def _drain(self) -> list[Event]:
        events = self._events
        if not events:
            return _NO_EVENTS
        self._events = []
        return events

    # ------------------------------------------------------------------ inputs
    def publish_initial(self) -> None:
        """Publish state 0 (start-up: once the readers are there, then every
        ``startup_republish_period`` while :meth:`startup_republish_due`)."""
        now = self._publish()
        self._last_publish_wall = now
        if not self._realtime:
            self.watchdog.reset(now)

    def startup_republish_due(self, now: float) -> bool:
        """Before the first command: whether state 0 is due to go out again."""
        return (not self.started and not self.finished
                and now - self._last_publish_wall >= self.params.startup_republish_period)

    def reject(self, why: str) -> list[Event]:
        """A command that is no valid JointState for these joints: counted, never applied."""
        if self.finished:
            return _NO_EVENTS
        self.counters['rejected_commands'] += 1
        return [Rejected(why, self.counters['rejected_commands'])]

    def command(self, stamp_ns: int, tau: np.ndarray, now: float) -> list[Event]:
        """A valid command (efforts in JOINT_NAMES order [N m]) stamped ``stamp_ns`` [ns],
        received at wall time ``now`` [s]."""
        if self.finished:
            return _NO_EVENTS
        k_ns = self.k * self.period_ns
        if self._realtime:
            verdict = judge_command('realtime', stamp_ns, k_ns, self.cmd_ns)
        else:   # judge_command's lockstep rule, inline: this is the loop's hot path
            verdict = Verdict.STEP if stamp_ns == k_ns else Verdict.STALE
        if verdict is Verdict.STALE:
            self.counters['stale_commands'] += 1
            return _NO_EVENTS
        self.last_tau = tau
        self.cmd_ns = stamp_ns
        if self.watchdog.heard(now):
            lost_s = self.loss.end(k_ns)
            self._events.append(CommandLossEnded(self.t_s, lost_s, self.params.timeout_fallback,
                                                 self.loss.episode_steps, self.params.mode))
        if verdict is Verdict.TAKE:
            if self.rt_stale and stamp_ns == k_ns:
                self.rt_stale = False
                self._events.append(FreshAgain(self.t_s))
            if not self.started:
                self._start_realtime(now)
            return self._drain()
        self.started = True
        self._step(tau, now)
        return self._drain() if self._events else _NO_EVENTS

    def watchdog_tick(self, now: float) -> list[Event]:
        """The node's frequent wall-clock tick: collisions aside, the lockstep loss check."""
        if self.finished or self._realtime or self.loss.lost or not self.started:
            return _NO_EVENTS
        if self.watchdog.check(now):
            self._begin_loss(f'no /joint_commands stamped {self.k_ns / 1e9:.6f} s', now)
            if not self.finished:
                self._step_fallback(now)
        return self._drain()

    def lost_tick(self, now: float) -> list[Event]:
        """Lockstep, commands lost: one fallback step (every ``lost_step_period`` wall)."""
        if self.lost_stepping:
            self._step_fallback(now)
        return self._drain()

    def realtime_tick(self, now: float) -> list[Event]:
        """Realtime pacing: the steps the wall clock has made due, each with its torque."""
        if not self.started or self.finished:
            return _NO_EVENTS
        if self.watchdog.check(now):
            self._begin_loss('no /joint_commands', now)
            if self.finished:
                return self._drain()
        due, overrun = self._pacer.due(now, self.k)
        if overrun:
            self.counters['overruns'] += 1
        for i in range(due):
            if i and self.between_steps is not None:
                self.between_steps()
            self._step(self._realtime_torque(), now)
            if self.finished:
                break
        return self._drain()

    def collision_check_due(self, now: float) -> bool:
        """Whether the node should count the publishers now (once per second)."""
        return not self.finished and self._collision_check.due(now)

    def publisher_counts(self, command: int, state: int) -> tuple[list[Event], bool]:
        """Publishers seen on /joint_commands and /joint_states. Returns the collision events
        and whether the counts changed (the status then goes out at once)."""
        counts = {'command': command, 'state': state}
        changed = counts != self.publishers.counts
        began = self.publishers.update(counts)
        return [Collision(key, counts[key], self.domain) for key in began], changed

    # ------------------------------------------------------------------ stepping
    def _start_realtime(self, now: float) -> None:
        self.started = True
        self._pacer.start(now, self.k)
        last = self.watchdog.last_s
        self.watchdog.reset(now if last is None else max(last, now))

    def _fallback_torque(self) -> np.ndarray:
        """``timeout_fallback`` at the current state (:mod:`biped_sim.fallback`)."""
        kind = self.params.timeout_fallback
        damping = None
        if kind == 'damped_hold':
            mm = self.sim.model.terms(self.sim.q, self.sim.v).mass_matrix
            damping = fallback_damping(mm, self.period_ns * 1e-9, self._damping_c)
        return fallback_torque(kind, self.last_tau, self.sim.v[3:], damping, self.sim.q[3:],
                               self.params.fallback_effort_limit)

    def _realtime_torque(self) -> np.ndarray:
        """Torque of the next realtime step: the answer to state k, else the held command while
        it is young enough, else the fallback (every non-answer is a missed deadline)."""
        if self.loss.lost:
            self.counters['missed_deadlines'] += 1
            self.loss.fallback_step()
            return self._fallback_torque()
        k_ns = self.k * self.period_ns
        source = realtime_step_source(k_ns, self.cmd_ns, self._max_hold_ns)
        if source is StepSource.ANSWER:
            return self.last_tau
        self.counters['missed_deadlines'] += 1
        if source is StepSource.FALLBACK:
            self.loss.held_too_long_step()
            if not self.rt_stale:
                self.rt_stale = True
                self._events.append(HoldExpired((k_ns - self.cmd_ns) / 1e9, self.t_s,
                                                self.params.realtime_max_hold_steps,
                                                self.params.timeout_fallback))
            return self._fallback_torque()
        self.counters['held_steps'] += 1
        return self.last_tau

    def _begin_loss(self, what: str, now: float) -> None:
        quiet = self.watchdog.quiet_s(now)
        self.loss_quiet_s = quiet
        self.loss.begin(self.k * self.period_ns)
        stop = self.params.on_command_loss == 'stop'
        self._events.append(CommandLossBegan(what, self.params.command_timeout, quiet,
                                             self.params.timeout_fallback, self.loss.episodes,
                                             stop))
        if stop:
            self._finish(EXIT_COMMAND_LOSS, 'stopped: commands lost', now)

    def _step_fallback(self, now: float) -> None:
        self.loss.fallback_step()
        self._step(self._fallback_torque(), now)

    def _step(self, tau: np.ndarray, now: float) -> None:
        try:
            self.sim.advance(tau)
        except SimulationDiverged as exc:
            self._events.append(Diverged(str(exc)))
            self._finish(1, 'stopped: simulation diverged', now)
            return
        if self._first_step_wall is None:
            self._first_step_wall = now
        self.k += 1   # (= steps integrated)
        now = self._publish()
        if not self._realtime:
            # watchdog.reset(now), inline on the hot path: the answer is due within the timeout
            self.watchdog.last_s = now
        if self._progress_every and self.k % self._progress_every == 0:
            rtf = (self.k - self._progress_k) * self.period_ns * 1e-9 / max(
                now - self._progress_wall, 1e-9)
            self._progress_wall, self._progress_k = now, self.k
            self._events.append(Progress(self.t_s, rtf))
        if self.final_k is not None and self.k >= self.final_k:
            self._events.append(DurationReached(self.k * self.period_ns / 1e9))
            self._finish(0, 'finished', now)

    def _finish(self, code: int, text: str, now: float) -> None:
        self.finished = True
        self.end_text = text
        self.exit_code = code
        self.finish_wall = now
        self.summary = self._summary(now)
        self._events.append(Finished(self.summary))

    def save_summary(self, path: str) -> str | None:
        """Write the run summary as JSON to ``path`` (``summary_file``; '' writes none) once
        the run finished. A write that fails fails the run (exit code 1 unless it failed
        already): returns why, for the log; else None."""
        if not path or self.summary is None:
            return None
        try:
            write_summary(path, self.summary)
        except OSError as exc:
            self.exit_code = self.exit_code or 1
            return f'summary_file {path}: {exc}'
        return None

    def _summary(self, now: float) -> RunSummary:
        c, loss, sim = self.counters, self.loss, self.sim
        start = self._first_step_wall
        realtime: dict[str, Any] = {}
        if self._realtime:
            steps, wall = self._pacer.elapsed(now, self.k)
            realtime = dict(missed_deadlines=c['missed_deadlines'],
                            missed_deadline_percent=(100.0 * c['missed_deadlines']
                                                     / max(self.k, 1)),
                            held_steps=c['held_steps'], overruns=c['overruns'],
                            paced_steps=steps, paced_wall_s=round(wall, 6))
        return RunSummary(
            mode=self.params.mode, end=self.end_text, exit_code=self.exit_code,
            steps=self.k, sim_time_s=self.k * self.period_ns / 1e9,
            wall_s=round(now - start, 6) if start is not None else 0.0,
            command_losses=loss.episodes, fallback_steps=loss.fallback_steps,
            recoveries=loss.recoveries, rejected_commands=c['rejected_commands'],
            stale_commands=c['stale_commands'], topic_collisions=self.publishers.episodes,
            joint_limit_steps=sim.joint_limit_steps, body_contact_steps=sim.body_contact_steps,
            **realtime)

    # ------------------------------------------------------------------ status
    def health(self) -> Status:
        """The status level and message (first matching rule, :func:`decide_status`)."""
        c, loss, fallback = self.counters, self.loss, self.params.timeout_fallback
        if self.finished:
            return Status(Level.OK if self.exit_code == 0 else Level.ERROR, self.end_text)
        return decide_status([
            (not self.started, Level.OK, 'waiting for the first command'),
            (loss.lost, Level.ERROR, f'commands lost: applying {fallback}'),
            (self.rt_stale, Level.WARN, f'commands stale: applying {fallback}'),
            (self.publishers.any, Level.WARN, 'topic collision: more than one publisher'),
            (bool(loss.episodes or c['rejected_commands'] or c['overruns']), Level.WARN,
             'running with timeouts or rejected commands'),
        ], default='running')

    def status(self, now: float, force: bool = False) -> SimStatus | None:
        """The ``/sim/status`` to publish now, or None: every ``status_period``, at once when
        ``force``, and on a change of the fault counts (at most every 0.1 s)."""
        c, loss = self.counters, self.loss
        snapshot = (loss.episodes, c['rejected_commands'], c['overruns'], loss.lost,
                    self.rt_stale, self.publishers.episodes, loss.recoveries)
        gap = now - self._last_status_wall
        changed = snapshot != self._status_snapshot
        if not (force or gap >= self.params.status_period
                or (changed and gap >= _STATUS_MIN_GAP_S)):
            return None
        self._status_snapshot = snapshot
        self._last_status_wall = now
        health = self.health()
        counts = self.publishers.counts
        values: list[tuple[str, Any]] = [
            ('mode', self.params.mode), ('sim_time_s', self.k * self.period_ns / 1e9),
            ('steps', self.k), ('timeouts', loss.episodes),
            ('rejected_commands', c['rejected_commands']),
            ('stale_commands', c['stale_commands']), ('overruns', c['overruns']),
            ('timeout_fallback', self.params.timeout_fallback), ('started', self.started),
            ('command_lost', loss.lost), ('fallback_steps', loss.fallback_steps),
            ('recoveries', loss.recoveries), ('missed_deadlines', c['missed_deadlines']),
            ('held_steps', c['held_steps']), ('topic_collisions', self.publishers.episodes),
            ('joint_limit_steps', self.sim.joint_limit_steps),
            ('body_contact_steps', self.sim.body_contact_steps),
            ('command_publishers', counts.get('command', 0)),
            ('state_publishers', counts.get('state', 0)),
            ('on_command_loss', self.params.on_command_loss)]
        if loss.episodes:   # the latest loss: the state it waited for, the silence it saw
            values += [('command_loss_since_s', loss.since_ns / 1e9),
                       ('command_loss_quiet_s', round(self.loss_quiet_s, 6))]
        if self.summary is not None:
            values.append(('run_summary', self.summary.to_json()))
        return SimStatus(health.level, health.message, self.k * self.period_ns, values)


__all__: Sequence[str] = (
    'SimSupervisor', 'SupervisorParams', 'RunSummary', 'SimStatus', 'Event', 'CommandLossBegan',
    'CommandLossEnded', 'HoldExpired', 'FreshAgain', 'Rejected', 'Collision', 'Progress',
    'Diverged', 'DurationReached', 'Finished', 'write_summary', 'EXIT_COMMAND_LOSS', 'MODES',
    'ON_COMMAND_LOSS')
