"""Realtime mode's two decisions, without ROS: how many steps the wall clock has made due, and
whose torque a step applies when the answer to its state may not have come yet.

In realtime mode the simulator does not wait for the controller: step k is integrated when the
wall clock reaches it, with the answer to state k if it arrived, else the latest valid command
(held, a *missed deadline*) for at most a bounded stamp age, else the timeout fallback.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field


class StepSource(enum.Enum):
    """Where the torque of a realtime step comes from."""

    ANSWER = 'answer'       #: the command answering this very state
    HELD = 'held'           #: an older command, within the hold bound (a missed deadline)
    FALLBACK = 'fallback'   #: the timeout fallback: the latest command is too old


def realtime_step_source(k_ns: int, command_ns: int | None, max_hold_ns: int) -> StepSource:
    """Torque source of the step from state ``k_ns``.

    Parameters
    ----------
    k_ns : int
        Stamp of the state the step starts from [ns].
    command_ns : int or None
        Stamp of the latest valid command [ns]; None before the first one (the simulator then
        holds its initial zero torque).
    max_hold_ns : int
        Largest stamp age ``k_ns - command_ns`` a held command may have [ns]; 0 = no bound.

    Returns
    -------
    StepSource
        ANSWER when the latest command answers state ``k_ns``; HELD when it is older within
        the bound; FALLBACK when it is older than the bound (or, impossibly for a simulator
        that drops stale commands, newer than the state).
    """
    if command_ns == k_ns:
        return StepSource.ANSWER
    age = k_ns - command_ns if command_ns is not None else 0
    if max_hold_ns and not 0 <= age <= max_hold_ns:
        return StepSource.FALLBACK
    return StepSource.HELD


@dataclass
class WallPacer:
    """Steps due by the wall clock: step ``k_start + floor((now - t_start) * rate_hz)``.

    Attributes
    ----------
    rate_hz : float
        Control steps per wall second: ``real_time_factor / T``.
    max_catchup : int
        Largest backlog caught up at once. Beyond it the physics is slower than the wall clock:
        the backlog is dropped (an *overrun*) and pacing restarts from now, so the simulator
        never spirals into ever longer catch-up bursts.
    """

    rate_hz: float
    max_catchup: int = 50
    t_start: float = math.nan
    k_start: int = 0
    began: tuple[float, int] = field(default=(math.nan, 0))  # not moved by overruns

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            raise ValueError(f'WallPacer.rate_hz = {self.rate_hz!r}: must be finite and > 0')
        if self.max_catchup < 1:
            raise ValueError(f'WallPacer.max_catchup = {self.max_catchup!r}: must be >= 1')

    @property
    def started(self) -> bool:
        return math.isfinite(self.t_start)

    def start(self, now: float, k: int) -> None:
        """Pace from step ``k`` at wall time ``now`` [s] on."""
        self.t_start, self.k_start = now, k
        self.began = (now, k)

    def due(self, now: float, k: int) -> tuple[int, bool]:
        """``(steps to take now, overrun)`` for a simulator at step ``k`` at wall time ``now``.

        An overrun (backlog above ``max_catchup``) gives one step and restarts the pacing.
        """
        behind = self.k_start + int((now - self.t_start) * self.rate_hz) - k
        if behind > self.max_catchup:
            self.t_start, self.k_start = now, k
            return 1, True
        return max(0, behind), False

    def elapsed(self, now: float, k: int) -> tuple[int, float]:
        """``(steps, wall seconds)`` since :meth:`start` (overruns included)."""
        t0, k0 = self.began
        return k - k0, (now - t0) if math.isfinite(t0) else 0.0
