"""Which joint commands the simulator takes, and its command-loss episodes, without ROS.

A valid ``/joint_commands`` message (names and efforts already checked) is judged by its stamp
alone: in lockstep it must answer the state just published, in realtime it must be newer than
every command taken before. When no command comes for ``command_timeout`` wall seconds the
commands are *lost*: an episode begins, the fallback torque steps the robot, and the episode
ends when a command is taken again. The node owns the clocks and the log lines; this module owns
the decisions and the counts its status reports.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Verdict(enum.Enum):
    """What the simulator does with a valid command."""

    STEP = 'step'     #: lockstep: it answers the awaited state, integrate it now
    TAKE = 'take'     #: realtime: the newest command yet, applied from the next due step on
    STALE = 'stale'   #: another stamp (lockstep) or not newer than the latest (realtime): ignored


def judge_command(mode: str, stamp_ns: int, state_ns: int, latest_ns: int | None) -> Verdict:
    """The verdict on a valid command stamped ``stamp_ns``.

    Parameters
    ----------
    mode : {'lockstep', 'realtime'}
        The simulator's mode.
    stamp_ns : int
        The command's ``header.stamp`` [ns]: the stamp of the state it answers.
    state_ns : int
        Stamp of the state published last, t_k [ns].
    latest_ns : int or None
        Stamp of the latest command taken [ns]; None before the first.

    Returns
    -------
    Verdict
        Lockstep: STEP if ``stamp_ns == state_ns``, else STALE (a second answer to a
        re-published state 0, a late answer to an earlier state). Realtime: TAKE if the command
        is newer than ``latest_ns`` and answers a state already published (``<= state_ns``),
        else STALE: delayed or re-sent behind a newer one (the simulator never goes back to
        it), or stamped in the future, which no controller can answer (taken, one such
        command would make every real one stale).
    """
    if mode == 'lockstep':
        return Verdict.STEP if stamp_ns == state_ns else Verdict.STALE
    if mode == 'realtime':
        newer = latest_ns is None or stamp_ns > latest_ns
        return Verdict.TAKE if newer and stamp_ns <= state_ns else Verdict.STALE
    raise ValueError(f"mode '{mode}': expected 'lockstep' or 'realtime'")


@dataclass
class CommandLoss:
    """Command-loss episodes and the counts ``/sim/status`` reports.

    Attributes
    ----------
    lost : bool
        An episode is running: the fallback torque applies until a command is taken.
    since_ns : int
        Simulation time at which the running (or last) episode began [ns].
    episode_steps : int
        Fallback steps of the running (or last) episode.
    episodes : int
        Episodes begun (``timeouts`` in the status).
    recoveries : int
        Episodes ended by a command.
    fallback_steps : int
        Fallback steps of every episode, plus realtime steps whose held command was too old.
    """

    lost: bool = False
    since_ns: int = 0
    episode_steps: int = 0
    episodes: int = 0
    recoveries: int = 0
    fallback_steps: int = 0

    def begin(self, t_ns: int) -> None:
        """No command for ``command_timeout``: an episode begins at simulation time ``t_ns``."""
        if self.lost:
            raise RuntimeError('CommandLoss.begin: an episode is running already')
        self.lost = True
        self.since_ns = t_ns
        self.episode_steps = 0
        self.episodes += 1

    def fallback_step(self) -> None:
        """One step integrated with the fallback torque during the episode."""
        self.episode_steps += 1
        self.fallback_steps += 1

    def held_too_long_step(self) -> None:
        """Realtime, no episode: one step on the fallback because the latest command is older
        than ``realtime_max_hold_steps``."""
        self.fallback_steps += 1

    def end(self, t_ns: int) -> float:
        """A command was taken at simulation time ``t_ns``: the episode ends. Returns its
        length in simulated seconds."""
        if not self.lost:
            raise RuntimeError('CommandLoss.end: no episode is running')
        self.lost = False
        self.recoveries += 1
        return (t_ns - self.since_ns) / 1e9
