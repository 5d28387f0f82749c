"""What the simulator's supervisor tells its node, as data: events, status, the run summary.

Each :class:`Event` is one thing said once (the node logs :meth:`Event.text` at
:attr:`Event.level`); :class:`SimStatus` is one ``/sim/status``; :class:`RunSummary` the end of
a run, written as JSON by :func:`write_summary` (``summary_file``) and carried by the final
status (``run_summary``). Tools and tests read these, never the log lines. No rclpy.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from biped_common.health import Level


@dataclass(frozen=True)
class Event:
    """Something the node says once (its log line: :meth:`text` at :attr:`level`)."""

    level = Level.OK   # OK = info

    def text(self) -> str:
        raise NotImplementedError


@dataclass(frozen=True)
class CommandLossBegan(Event):
    """No command for ``command_timeout``: the fallback applies (or the run stops)."""

    what: str
    timeout_s: float
    quiet_s: float
    fallback: str
    episode: int
    stop: bool
    level = Level.WARN

    def text(self) -> str:
        then = ('stopping (on_command_loss=stop)' if self.stop else
                'simulating on (on_command_loss=continue) until a command answers a state')
        return (f'{self.what} within {self.timeout_s} s (quiet for {self.quiet_s:.3f} s wall): '
                f'applying {self.fallback} (timeout {self.episode}); controller lost? {then}')


@dataclass(frozen=True)
class CommandLossEnded(Event):
    """A command answered a state: the supervisor's control resumes where the robot is."""

    t_s: float
    lost_s: float
    fallback: str
    steps: int
    mode: str

    def text(self) -> str:
        return (f'commands are back at t = {self.t_s:.3f} s after {self.lost_s:.3f} s '
                f'simulated on {self.fallback} ({self.steps} fallback steps): {self.mode} '
                'control resumed')


@dataclass(frozen=True)
class HoldExpired(Event):
    """Realtime: the latest command is older than ``realtime_max_hold_steps``."""

    age_s: float
    t_s: float
    bound_steps: int
    fallback: str
    level = Level.WARN

    def text(self) -> str:
        return (f'latest command is {self.age_s:.3f} s older than state t = {self.t_s:.3f} s '
                f'(bound realtime_max_hold_steps = {self.bound_steps}): applying '
                f'{self.fallback} until a fresh command arrives')


@dataclass(frozen=True)
class FreshAgain(Event):
    """Realtime: a command answers the current state again after :class:`HoldExpired`."""

    t_s: float

    def text(self) -> str:
        return f'fresh commands again at t = {self.t_s:.3f} s'


@dataclass(frozen=True)
class Rejected(Event):
    """A command that is no valid JointState for these joints (the node throttles the line)."""

    why: str
    count: int
    level = Level.WARN

    def text(self) -> str:
        return f'rejected /joint_commands: {self.why} ({self.count} rejected so far)'


@dataclass(frozen=True)
class Collision(Event):
    """More publishers on a loop topic than one system has (warned once per episode)."""

    key: str          #: 'command' (/joint_commands) or 'state' (/joint_states)
    publishers: int
    domain: str
    level = Level.WARN

    def text(self) -> str:
        if self.key == 'command':
            return (f'{self.publishers} publishers on /joint_commands: two controllers command '
                    f'this simulator (ROS_DOMAIN_ID {self.domain}); their commands collide')
        return (f'{self.publishers} publishers on /joint_states: another simulator runs on '
                f'ROS_DOMAIN_ID {self.domain}; controllers will mix both states (give each '
                'system its own domain)')


@dataclass(frozen=True)
class Progress(Event):
    """Every ``progress_period`` of simulated time: where the run is and how fast."""

    t_s: float
    real_time_factor: float

    def text(self) -> str:
        return f't_sim={self.t_s:.2f} s, real-time factor {self.real_time_factor:.2f}'


@dataclass(frozen=True)
class Diverged(Event):
    """The integration failed; the run ends with exit code 1."""

    why: str
    level = Level.ERROR

    def text(self) -> str:
        return f'simulation diverged: {self.why}'


@dataclass(frozen=True)
class DurationReached(Event):
    t_s: float

    def text(self) -> str:
        return f'duration reached at t = {self.t_s} s'


@dataclass(frozen=True)
class RunSummary:
    """The end of a run as data: the JSON of ``summary_file`` and of the final ``/sim/status``.

    The realtime fields are None in lockstep. ``wall_s`` runs from the first step (lockstep:
    the first answered state; realtime: the start of pacing) to the end [s].
    """

    mode: str
    end: str                 #: 'finished', 'stopped: commands lost', 'stopped: ...diverged'
    exit_code: int
    steps: int
    sim_time_s: float
    wall_s: float
    command_losses: int
    fallback_steps: int
    recoveries: int
    rejected_commands: int
    stale_commands: int
    topic_collisions: int
    joint_limit_steps: int
    body_contact_steps: int
    missed_deadlines: int | None = None
    missed_deadline_percent: float | None = None
    held_steps: int | None = None
    overruns: int | None = None
    paced_steps: int | None = None
    paced_wall_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=False)

    def text(self) -> str:
        """The summary's log line (for people: tools read :meth:`to_dict`)."""
        line = (f'run summary: {self.steps} steps to t = {self.sim_time_s:.3f} s; command '
                f'losses {self.command_losses} ({self.fallback_steps} fallback steps, '
                f'{self.recoveries} recoveries); rejected {self.rejected_commands}, stale '
                f'{self.stale_commands}, topic collisions {self.topic_collisions}')
        if self.mode == 'realtime':
            line += (f'; realtime: missed deadlines {self.missed_deadlines} '
                     f'({self.missed_deadline_percent:.1f} % of steps), held {self.held_steps}, '
                     f'overruns {self.overruns}, {self.paced_steps} steps in '
                     f'{self.paced_wall_s:.3f} s wall')
        return line


@dataclass(frozen=True)
class Finished(Event):
    """The run ended (duration, loss with ``stop``, divergence): its summary."""

    summary: RunSummary

    @property
    def level(self) -> Level:   # type: ignore[override]
        return Level.OK if self.summary.exit_code == 0 else Level.ERROR

    def text(self) -> str:
        return self.summary.text()


def write_summary(path: str | os.PathLike, summary: RunSummary) -> None:
    """Write ``summary`` as JSON to ``path`` atomically (a reader never sees half a file)."""
    target = Path(path)
    tmp = target.with_name(f'.{target.name}.{os.getpid()}.tmp')
    tmp.write_text(summary.to_json() + '\n')
    os.replace(tmp, target)


@dataclass(frozen=True)
class SimStatus:
    """One ``/sim/status`` report: level, message and key values, at simulation time t_k."""

    level: Level
    message: str
    stamp_ns: int
    values: list[tuple[str, Any]] = field(default_factory=list)
