"""Where a recorded run has no data: gaps in the loop topics and a cut-off end (pure, no ROS).

The simulator publishes ``/foot_contacts``, ``/ground_truth/odom`` and ``/joint_states`` once
every control period, the gait-phase node answers each sample on ``/gait_phase`` and the
controller each state on ``/joint_commands``: in a complete bag these *loop topics* have one
message per period from the start of the run (t = 0 s) to its planned end (``duration_s`` in
``run.yaml``). A stamp spacing above :data:`GAP_FACTOR` periods is a gap (messages lost by the
recorder, a chunk dropped by ``biped-bag-recover``), a topic that stops before the run's end
is cut off (a recorder killed, a full disk). Event topics (``/heel_strike``) cannot show their
own gaps: their messages travel in the same chunks, so a gap of the loop topics is theirs too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from biped_common import topics

#: topics published once per control period (see the module docstring)
LOOP_TOPICS = (topics.FOOT_CONTACTS, topics.GAIT_PHASE, topics.GROUND_TRUTH_ODOM,
               topics.JOINT_COMMANDS, topics.JOINT_STATES)
#: a stamp spacing above this many control periods is a gap (one lost message makes 2)
GAP_FACTOR = 1.5


@dataclass(frozen=True)
class Gap:
    """A time range in which ``topic`` has no message although one was due every period.

    The messages missing lie strictly between ``after_s`` (the last one before, or the run's
    start) and ``before_s`` (the first one after; for a cut-off end, just past the run's end).
    ``kind``: ``'gap'`` (messages on both sides), ``'start'`` (none before), ``'end'`` (none
    after: the topic is cut off).
    """

    topic: str
    after_s: float
    before_s: float
    kind: str = 'gap'

    def overlaps(self, t0: float, t1: float) -> bool:
        """Whether a message of the window ``[t0, t1]`` [s] may be missing."""
        return self.after_s < t1 and self.before_s > t0


@dataclass(frozen=True)
class RunSpan:
    """When the run's loop topics are due: from ``start_s`` to ``end_s`` [s], every
    ``period_s``. ``planned``: ``end_s`` is the run's planned end (``run.yaml``), not merely
    the last message of the bag (then a cut-off end cannot be told)."""

    start_s: float
    end_s: float
    planned: bool


def planned_duration(info: dict[str, Any]) -> float | None:
    """The run's planned duration [s] from ``run.yaml`` (biped-walk's ``duration_s``, else the
    simulator's ``duration`` parameter), None if neither is recorded."""
    sim = ((info.get('parameters') or {}).get('biped_sim') or {}).get('ros__parameters') or {}
    for value in (info.get('duration_s'), sim.get('duration')):
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0:
            return float(value)
    return None


def recorded_period(info: dict[str, Any]) -> float | None:
    """Control period [s] = the simulator's ``dt * steps_per_control`` if ``run.yaml`` records
    both, else None (then each topic's median stamp spacing is taken)."""
    sim = ((info.get('parameters') or {}).get('biped_sim') or {}).get('ros__parameters') or {}
    dt, n = sim.get('dt'), sim.get('steps_per_control')
    if (isinstance(dt, (int, float)) and not isinstance(dt, bool) and dt > 0
            and isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        return float(dt) * n
    return None


def stamp_period(stamps: np.ndarray, recorded: float | None = None) -> float | None:
    """The period a loop topic's ``stamps`` (n,) [s] are due at: ``recorded``, else their
    median spacing (robust to a few gaps); None for fewer than two distinct stamps."""
    if recorded is not None:
        return recorded
    d = np.diff(np.unique(stamps))
    return float(np.median(d)) if len(d) else None


def run_span(info: dict[str, Any], stamps: dict[str, np.ndarray]) -> RunSpan:
    """The span the loop topics are due over: a run with ``run.yaml`` (a biped-walk run)
    starts at 0 s and ends at its planned duration; otherwise the span of the messages."""
    present = [s for s in stamps.values() if len(s)]
    first = min((float(s.min()) for s in present), default=0.0)
    last = max((float(s.max()) for s in present), default=0.0)
    duration = planned_duration(info)
    if duration is not None:
        return RunSpan(0.0, duration, True)
    return RunSpan(0.0 if info else first, last, False)


def topic_gaps(topic: str, stamps: np.ndarray, period: float, span: RunSpan) -> list[Gap]:
    """The gaps of one loop topic: its ``stamps`` (n,) [s] spaced more than
    :data:`GAP_FACTOR` ``period`` apart, a late start and an early end against ``span``."""
    t = np.unique(stamps)
    if not len(t):
        return [Gap(topic, span.start_s, span.end_s + 0.5 * period, 'end')]
    limit = GAP_FACTOR * period
    gaps = []
    if t[0] - span.start_s > limit:
        gaps.append(Gap(topic, span.start_s - 0.5 * period, float(t[0]), 'start'))
    d = np.diff(t)
    for i in np.flatnonzero(d > limit):
        gaps.append(Gap(topic, float(t[i]), float(t[i + 1])))
    # the last message is due at the last whole period of the run, at most a period early
    if span.end_s - t[-1] > limit:
        gaps.append(Gap(topic, float(t[-1]), span.end_s + 0.5 * period, 'end'))
    return gaps


def find_gaps(stamps: dict[str, np.ndarray], span: RunSpan,
              recorded: float | None = None) -> dict[str, list[Gap]]:
    """Gaps of each loop topic in ``stamps`` (topic -> (n,) stamps [s]); a topic absent from
    ``stamps`` is not in the bag (reported separately, not as a gap)."""
    out = {}
    for topic, t in stamps.items():
        period = stamp_period(t, recorded)
        out[topic] = [] if period is None else topic_gaps(topic, t, period, span)
    return out


def first_overlap(gaps: Sequence[Gap], t0: float, t1: float) -> Gap | None:
    """The first of ``gaps`` that overlaps the window ``[t0, t1]`` [s], None if none does."""
    return next((g for g in gaps if g.overlaps(t0, t1)), None)


def merged(gaps: Sequence[Gap]) -> list[tuple[float, float, str, tuple[str, ...]]]:
    """Overlapping gaps of several topics as one span each: ``(after_s, before_s, kind,
    topics)`` in time order (a chunk lost by the recorder is one gap of every topic)."""
    spans: list[list[Any]] = []
    for g in sorted(gaps, key=lambda g: (g.after_s, g.before_s)):
        if spans and g.after_s < spans[-1][1]:
            last = spans[-1]
            last[1] = max(last[1], g.before_s)
            last[3].add(g.topic)
            if g.kind == 'end':
                last[2] = 'end'
        else:
            spans.append([g.after_s, g.before_s, g.kind, {g.topic}])
    return [(a, b, kind, tuple(sorted(names))) for a, b, kind, names in spans]
