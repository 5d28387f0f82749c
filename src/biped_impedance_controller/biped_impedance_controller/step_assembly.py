"""Lockstep step assembly: the controller's inputs of one simulation step, matched by stamp.

The simulator publishes state k on several topics, all stamped t_k, and waits for the command
stamped t_k; the gait-phase node answers the same state on ``/gait_phase``. The controller node
collects those inputs per stamp and computes a step once all of them are there. This module is
that bookkeeping, without ROS: which step is complete, which input arrived too late, which
incomplete steps can never complete, and which steps waited too long for their gait phase.

Stamps are integer nanoseconds; wall times are ``time.monotonic()`` seconds, passed in by the
caller so that the logic is testable without clocks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

#: a dropped incomplete step: its stamp [ns] and the input kinds it never received
Dropped = tuple[int, list[str]]


@dataclass(frozen=True)
class Offered:
    """What one input did to the assembly (see :meth:`StepAssembler.offer`)."""

    #: ``(stamp, inputs by kind)`` of the step it completed, to be computed now
    step: tuple[int, dict[str, Any]] | None = None
    #: the input's step was already answered (or passed over): it was discarded
    late: bool = False
    #: incomplete steps given up to bound the memory (the oldest first)
    dropped: tuple[Dropped, ...] = ()


# the two outcomes without data, shared: offer() runs for every input of every tick
_KEPT = Offered()
_LATE = Offered(late=True)


class StepAssembler:
    """Inputs of pending steps by stamp; a step is complete when every kind is there.

    Parameters
    ----------
    kinds : sequence of str
        Every input kind of a step, the gait phase among them.
    phase_kind : str
        The kind that may be missing: a step whose other inputs are complete waits for it at
        most ``phase_timeout_s`` (:meth:`waited_for_phase`), or not at all while the phases are
        known to be lost (``phase_lost`` of :meth:`offer`).
    max_pending : int
        Incomplete steps kept; beyond that the oldest is dropped.
    """

    def __init__(self, kinds: Sequence[str], phase_kind: str, max_pending: int) -> None:
        if phase_kind not in kinds:
            raise ValueError(f"phase kind '{phase_kind}' is not one of the inputs {list(kinds)}")
        if max_pending < 1:
            raise ValueError(f'max_pending must be >= 1, got {max_pending}')
        self.kinds = tuple(kinds)
        self.phase_kind = phase_kind
        self.max_pending = max_pending
        self.pending: dict[int, dict[str, Any]] = {}
        #: stamp of the latest step computed [ns] (-1 before the first)
        self.last_done_ns = -1
        self._state_complete_wall: dict[int, float] = {}  # stamp -> wall s, phase still missing

    def reset(self) -> None:
        """A new simulator run: forget every pending step and the last one done."""
        self.pending.clear()
        self._state_complete_wall.clear()
        self.last_done_ns = -1

    def is_late(self, stamp: int) -> bool:
        """True if the step stamped ``stamp`` [ns] was already answered or passed over."""
        return stamp <= self.last_done_ns

    def offer(self, kind: str, stamp: int, msg: Any, now: float,
              phase_lost: bool = False) -> Offered:
        """Add input ``kind`` of the step stamped ``stamp`` [ns], received at wall ``now`` [s].

        The step is returned complete (and removed) when it has every kind, or every kind but
        the phase while ``phase_lost``. A step with everything but the phase starts waiting for
        it (:meth:`waited_for_phase`).
        """
        if stamp <= self.last_done_ns:
            return _LATE
        entry = self.pending.setdefault(stamp, {})
        entry[kind] = msg
        n = len(entry)
        if n == len(self.kinds):
            del self.pending[stamp]
            return Offered(step=(stamp, entry))
        if self.phase_kind not in entry and n == len(self.kinds) - 1:
            if phase_lost:
                del self.pending[stamp]
                return Offered(step=(stamp, entry))
            self._state_complete_wall[stamp] = now
            return _KEPT
        if len(self.pending) > self.max_pending:
            return Offered(dropped=(self._drop(min(self.pending)),))
        return _KEPT

    def begin(self, stamp: int) -> list[Dropped]:
        """Mark the step stamped ``stamp`` [ns] as being computed; returns the older pending
        steps, which can never complete now (dropped, oldest first)."""
        dropped = [self._drop(old) for old in sorted(s for s in self.pending if s < stamp)]
        self.last_done_ns = stamp
        self._state_complete_wall.pop(stamp, None)
        return dropped

    def waited_for_phase(self, now: float, timeout_s: float) -> list[tuple[int, dict[str, Any]]]:
        """Steps complete but for their phase since at least ``timeout_s`` wall seconds at
        ``now``: removed and returned ``(stamp, inputs)``, oldest first, to be computed
        without a fresh phase."""
        waited = sorted(s for s, t0 in self._state_complete_wall.items() if now - t0 >= timeout_s)
        out = []
        for stamp in waited:
            del self._state_complete_wall[stamp]
            entry = self.pending.get(stamp)
            if entry is None or self.phase_kind in entry:
                continue
            del self.pending[stamp]
            out.append((stamp, entry))
        return out

    def _drop(self, stamp: int) -> Dropped:
        missing = sorted(set(self.kinds) - set(self.pending.pop(stamp)))
        self._state_complete_wall.pop(stamp, None)
        return stamp, missing


class StatePeriodCheck:
    """Whether the simulator's states come every ``control_period_s``.

    The control law is discretised with the period T it was given (backward-Euler impedance,
    force filter, reference differences); a simulator stepping at another period (its ``dt x
    steps_per_control``) would run it with the wrong T, silently. The states of one run are
    stamped ``k P`` with the simulator's period P, so the stamps tell P: a stamp that is not a
    multiple of T is a mismatch at once (P not a multiple of T); otherwise every gap is a
    multiple of T, and after ``window`` steps the closest pair must be exactly T (P = n T with
    n > 1 fails here; a realtime simulator may skip a state, never all of them).

    Parameters
    ----------
    period_ns : int
        The controller's T [ns].
    window : int
        Steps watched before the check retires (it then costs one comparison per step).
    """

    def __init__(self, period_ns: int, window: int = 50) -> None:
        if period_ns <= 0 or window < 1:
            raise ValueError(f'StatePeriodCheck: period_ns {period_ns} and window {window} '
                             'must be positive')
        self.period_ns = int(period_ns)
        self.window = int(window)
        self.reset()

    def reset(self) -> None:
        """Watch again from the next stamp (a new simulator run)."""
        self._last: int | None = None
        self._closest: int | None = None
        self._seen = 0
        self.done = False

    def observe(self, stamp_ns: int) -> str | None:
        """Note the stamp of a step about to be answered; a mismatch's description, else None."""
        if self.done:
            return None
        t = self.period_ns
        if stamp_ns % t:
            self.done = True
            return (f'the simulator stamped a state {stamp_ns / 1e9:.9g} s, not a multiple of '
                    f'{t / 1e9:g} s')
        last, self._last = self._last, stamp_ns
        if last is None or stamp_ns <= last:
            return None
        gap = stamp_ns - last
        self._closest = gap if self._closest is None else min(gap, self._closest)
        self._seen += 1
        if self._seen >= self.window and self._closest != t:
            self.done = True
            return f"the simulator's states come every {self._closest / 1e9:g} s"
        if self._seen >= self.window:
            self.done = True
        return None
