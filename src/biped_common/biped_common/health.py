"""Fault rules every node applies the same way, without ROS: new runs, silence, collisions, level.

* :func:`stamp_went_back`: a stamp going back is a new simulator run (the controller and the
  gait-phase node start afresh);
* :class:`SilenceWatchdog`: nothing heard for ``timeout_s`` wall seconds is one *loss episode*,
  said once, ended by the next sign of life;
* :class:`DuplicatePublishers`: more publishers on a topic than the system has (two controllers,
  two simulators on one ROS domain) is one *collision episode* per topic;
* :func:`decide_status`: the ``/…/status`` level and message from an ordered list of rules, the
  first that holds wins.

Every time is an argument (wall seconds from a monotonic clock, or stamps in ns): nothing here
reads a clock, so the rules are tested without waiting. The nodes own the clocks and the log
lines.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence


# ---------------------------------------------------------------------- new runs
def stamp_went_back(stamp_ns: int, last_ns: int | None, quiet_s: float, timeout_s: float, *,
                    repeat_counts: bool = False) -> bool:
    """Whether a sample stamped ``stamp_ns`` begins a new simulator run.

    A simulator that restarts publishes from t = 0 again; one that was replaced after a pause
    may start anywhere. So a stamp behind the latest one is a new run when it is 0 (and the
    latest was not), or when the stream had been quiet for ``timeout_s``: a merely late or
    re-sent sample (the simulator re-publishes state 0 at start-up) is neither.

    Parameters
    ----------
    stamp_ns : int
        Stamp of the sample just received [ns].
    last_ns : int or None
        Latest stamp taken (or answered) before it [ns]; None before the first.
    quiet_s : float
        Wall time since the last sample that was a sign of life [s] (``math.inf`` if none).
    timeout_s : float
        Silence after which any stamp going back is a new run [s] (``state_timeout_s``).
    repeat_counts : bool
        Whether ``stamp_ns == last_ns`` counts as going back (the controller: the step was
        answered already) or not (the gait-phase detector: a repeat it answers again).
    """
    if last_ns is None:
        return False
    behind = stamp_ns <= last_ns if repeat_counts else stamp_ns < last_ns
    if not behind:
        return False
    return (stamp_ns == 0 and last_ns > 0) or quiet_s >= timeout_s


# ---------------------------------------------------------------------- silence
@dataclass
class SilenceWatchdog:
    """Loss episodes of a stream: nothing heard for ``timeout_s`` wall seconds.

    :meth:`heard` marks a sign of life (and ends an episode), :meth:`reset` restarts the wait
    without ending one (a deadline begins: the simulator published a state and waits for its
    answer), :meth:`check` begins an episode once the wait is over. Before the first
    :meth:`heard` or :meth:`reset` the watchdog is not armed.

    Attributes
    ----------
    timeout_s : float
        Silence that begins an episode [s], > 0.
    last_s : float or None
        Wall time of the latest sign of life or reset [s]; None: not armed yet.
    lost : bool
        An episode is running.
    episodes : int
        Episodes begun.
    """

    timeout_s: float
    last_s: float | None = None
    lost: bool = False
    episodes: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.timeout_s) and self.timeout_s > 0.0):
            raise ValueError(f'SilenceWatchdog.timeout_s = {self.timeout_s!r}: must be finite '
                             'and > 0')

    def quiet_s(self, now_s: float) -> float:
        """Wall time since the latest sign of life or reset [s]; ``inf`` if none."""
        return math.inf if self.last_s is None else now_s - self.last_s

    def heard(self, now_s: float) -> bool:
        """A sign of life at ``now_s``. Returns True if it ends an episode (the stream is back)."""
        self.last_s = now_s
        if self.lost:
            self.lost = False
            return True
        return False

    def reset(self, now_s: float) -> None:
        """Start waiting afresh at ``now_s`` (no sign of life: a running episode goes on)."""
        self.last_s = now_s

    def check(self, now_s: float, armed: bool = True) -> bool:
        """Returns True once when an episode begins: armed, none running, and quiet for
        ``timeout_s`` or longer."""
        if not armed or self.lost or self.last_s is None:
            return False
        if now_s - self.last_s < self.timeout_s:
            return False
        self.lost = True
        self.episodes += 1
        return True


# ---------------------------------------------------------------------- collisions
@dataclass
class Every:
    """A periodic check driven by the caller's clock: due at most once per ``period_s``."""

    period_s: float
    next_s: float = -math.inf

    def due(self, now_s: float) -> bool:
        """True (and the next one scheduled) if ``now_s`` reached the next due time."""
        if now_s < self.next_s:
            return False
        self.next_s = now_s + self.period_s
        return True


@dataclass
class DuplicatePublishers:
    """Collision episodes: more publishers on a topic than the system has.

    Attributes
    ----------
    limits : dict of str to int
        Per topic key (e.g. ``'command'``, ``'state'``), the publishers the system has.
    counts : dict of str to int
        Publishers seen at the latest :meth:`update` (empty before).
    colliding : dict of str to bool
        Per key, an episode is running (above the limit since it began).
    episodes : int
        Episodes begun, every key together (``topic_collisions``).
    """

    limits: dict[str, int]
    counts: dict[str, int] = field(default_factory=dict)
    colliding: dict[str, bool] = field(default_factory=dict)
    episodes: int = 0

    def update(self, counts: Mapping[str, int]) -> list[str]:
        """Take the publisher counts seen now; returns the keys whose episode begins now (to be
        warned about once). An episode ends when the count is back within the limit."""
        began = []
        for key, n in counts.items():
            limit = self.limits.get(key, 1)
            if n > limit and not self.colliding.get(key, False):
                self.colliding[key] = True
                self.episodes += 1
                began.append(key)
            elif n <= limit:
                self.colliding[key] = False
        self.counts = dict(counts)
        return began

    @property
    def any(self) -> bool:
        """An episode is running on some key."""
        return any(self.colliding.values())


# ---------------------------------------------------------------------- status level
class Level(enum.IntEnum):
    """``diagnostic_msgs/DiagnosticStatus`` levels (the shell sends ``bytes((level,))``)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class Rule:
    """One line of a status decision: when ``active``, the status is ``level``, ``message``."""

    active: bool
    level: Level
    message: str


@dataclass(frozen=True)
class Status:
    """A node's health: level and message (the key values are the node's own)."""

    level: Level
    message: str


def decide_status(rules: Iterable[Rule | tuple[bool, Level, str]],
                  default: str = 'ok') -> Status:
    """The first active rule's level and message, or ``Level.OK``, ``default``.

    Rules go from the worst case to the mildest, so that one list gives both the level and the
    message: e.g. ``[(fallen, ERROR, 'fallen'), (state_lost, WARN, 'no state'),
    (any_count(counts, FAULTS), WARN, 'ok')]``.
    """
    for rule in rules:
        active, level, message = ((rule.active, rule.level, rule.message)
                                  if isinstance(rule, Rule) else rule)
        if active:
            return Status(Level(level), message)
    return Status(Level.OK, default)


def any_count(counts: Mapping[str, int], keys: Sequence[str]) -> bool:
    """Whether any of the fault counters ``keys`` is non-zero (a missing key counts 0)."""
    return any(counts.get(k, 0) for k in keys)
