"""The gait-phase node's behaviour without ROS: the detector plus its fault supervision.

:class:`GaitPhaseCore` takes each decoded ``/foot_contacts`` sample (any object with the fields
of a JointState) with the wall time it arrived and returns what the node publishes: an
:class:`Answer` (``/gait_phase`` for the sample's stamp, and ``/heel_strike`` when the sample
confirmed strikes) or nothing. The load of a foot is the heel + toe vertical pad force.

* a repeated stamp (the simulator re-publishing state 0 at start-up) is answered again with the
  unchanged phases; an older stamp is dropped with a rate-limited warning;
* no sample for ``state_timeout_s`` wall seconds (:class:`biped_common.health.SilenceWatchdog`,
  armed once the simulator has stepped) is said once; nothing is published meanwhile, since
  every answer answers a received sample;
* a stamp going back to 0, or back after such a silence
  (:func:`biped_common.health.stamp_went_back`), is a new simulator run: the detector starts
  afresh;
* a sample without the contact names, or with a bad stamp, is ignored with a rate-limited
  warning.

:meth:`GaitPhaseCore.status` is the ``/gait_phase/status`` report (level by
:func:`biped_common.health.decide_status`: WARN while the simulator is silent or once a fault
counter is non-zero), :meth:`GaitPhaseCore.status_due` says when it goes out: every
``status_period_s`` and at once on a change.

Log lines come out as :attr:`GaitPhaseCore.events` (``(level, text)``, level 'info' or
'warning'), drained by the node. Nothing here reads a clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

from biped_common.conversions import MessageError, checked_stamp_ns, foot_loads
from biped_common.health import Level, SilenceWatchdog, any_count, decide_status, stamp_went_back
from biped_gait_phase.detector import DetectorOutput, DetectorParams, GaitPhaseDetector

#: wall time between two warnings of one kind [s]
WARN_INTERVAL_S = 1.0
#: counters that make the status WARN once non-zero (a repeat or a new run is no fault)
FAULT_COUNTS = ('state_timeouts', 'out_of_order', 'bad_stamp', 'nan_loads', 'ignored_samples')


@dataclass(frozen=True)
class GaitPhaseSupervision:
    """The gait-phase node's fault supervision (ROS parameters at the node's top level).

    Attributes
    ----------
    state_timeout_s : float
        Wall time without ``/foot_contacts`` after which the simulator is reported gone [s].
    status_period_s : float
        Wall time between two ``/gait_phase/status`` reports (a change goes out at once) [s].
    """

    state_timeout_s: float = 1.0
    status_period_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ('state_timeout_s', 'status_period_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')


class Answer(NamedTuple):
    """Publish ``/gait_phase`` stamped ``stamp_ns`` from ``out`` (and ``/heel_strike`` for
    ``out.heel_strikes``, if any)."""

    stamp_ns: int
    out: DetectorOutput


@dataclass(frozen=True)
class GaitPhaseStatus:
    """``/gait_phase/status`` (docs/interfaces.md): level and message, stamped with the latest
    sample, and the key values: new runs seen, simulator silent (now, and episodes), the
    detector's counters (:class:`~biped_gait_phase.detector.DetectorStats`), the ignored
    samples and the heel strikes of both legs."""

    stamp_ns: int
    level: Level
    message: str
    restarts: int
    state_lost: bool
    state_timeouts: int
    samples: int
    repeated: int
    out_of_order: int
    bad_stamp: int
    nan_loads: int
    ignored_samples: int
    heel_strikes: int

    @property
    def values(self) -> list[tuple[str, Any]]:
        """The key values: every field after ``message``, in order."""
        return [(f.name, getattr(self, f.name)) for f in fields(self)[3:]]


class GaitPhaseCore:
    """Detector and supervision of the gait-phase node (see the module docstring)."""

    def __init__(self, params: DetectorParams,
                 supervision: GaitPhaseSupervision = GaitPhaseSupervision()) -> None:
        self.params = params
        self.sup = supervision
        self.detector = GaitPhaseDetector(params)
        self.restarts = 0
        self.ignored_samples = 0   # no contact names, bad stamp, undecodable bytes
        self.events: list[tuple[str, str]] = []
        #: stamp of the latest sample received [ns] (the node's sim clock follows it)
        self.stamp_ns = 0
        self._last_ns: int | None = None   # the latest accepted sample's stamp [ns]
        self._watch = SilenceWatchdog(supervision.state_timeout_s)
        self._last_warn: dict[str, float] = {}
        self._status_snapshot: tuple | None = None
        self._status_wall = -math.inf

    @property
    def state_lost(self) -> bool:
        return self._watch.lost

    def _warn(self, key: str, text: str, now: float) -> None:
        if now - self._last_warn.get(key, -math.inf) >= WARN_INTERVAL_S:
            self._last_warn[key] = now
            self.events.append(('warning', text))

    def ignored(self, error: str, now: float) -> None:
        """A sample that is not even a message (bytes that do not decode)."""
        self.ignored_samples += 1
        self._warn('ignored', f'/foot_contacts sample ignored: {error}', now)

    def sample(self, msg: Any, now: float) -> Answer | None:
        """A ``/foot_contacts`` sample received at wall time ``now`` [s]."""
        try:
            ns = checked_stamp_ns(msg.header.stamp)
        except MessageError as exc:
            self.ignored(str(exc), now)
            return None
        last = self._last_ns
        # quiet since the last *accepted* sample: a stream of rejected ones (all behind one
        # sample stamped in the future, say) is no sign of life and ends in a restart
        if last is not None and ns < last and stamp_went_back(
                ns, last, self._watch.quiet_s(now), self.sup.state_timeout_s):
            self.restarts += 1
            self.events.append(('warning', f'simulator restarted (stamp went back from '
                                f'{last / 1e9:.3f} s to {ns / 1e9:.3f} s): detector reset'))
            self.detector.reset()
            self._last_ns = last = None
        self.stamp_ns = ns
        try:
            left, right = foot_loads(msg)
        except (KeyError, IndexError, ValueError) as exc:
            self.ignored(str(exc), now)
            return None
        out = self.detector.update(ns / 1e9, left, right)
        if not out.accepted:
            if last is not None and ns == last:
                return Answer(ns, out)   # answer a re-published state again
            s = self.detector.stats
            self._warn('order', f'/foot_contacts sample at {ns / 1e9:.6f} s ignored (out of '
                       f'order {s.out_of_order}, repeated {s.repeated}, bad stamps '
                       f'{s.bad_stamp})', now)
            return None
        self._last_ns = ns
        if self._watch.heard(now):
            self.events.append(('info', f'/foot_contacts are back (t = {ns / 1e9:.3f} s)'))
        if not (math.isfinite(left) and math.isfinite(right)):
            self._warn('nan', f'non-finite foot load ignored ({self.detector.stats.nan_loads} '
                       'so far)', now)
        for e in out.heel_strikes:
            self.events.append(('info', f'heel strike {e.leg} at {e.t_strike:.4f} s, '
                                f'load {e.load_n:.1f} N'))
        return Answer(ns, out)

    def tick(self, now: float) -> None:
        """The wall-clock watchdog: the simulator silent for ``state_timeout_s``."""
        # Armed once the simulator has stepped (state 0 is re-published slowly at start-up).
        if self._watch.check(now, armed=bool(self._last_ns)):
            last = (self._last_ns or 0) / 1e9
            self.events.append(('warning', f'no /foot_contacts for {self.sup.state_timeout_s} s '
                                f'(last t = {last:.3f} s): simulator gone? publishing nothing '
                                'until samples return'))

    def status(self) -> GaitPhaseStatus:
        """The ``/gait_phase/status`` report now (first matching rule: :func:`decide_status`)."""
        s = self.detector.stats
        counts: dict[str, Any] = dict(
            restarts=self.restarts, state_lost=self.state_lost,
            state_timeouts=self._watch.episodes, samples=s.samples, repeated=s.repeated,
            out_of_order=s.out_of_order, bad_stamp=s.bad_stamp, nan_loads=s.nan_loads,
            ignored_samples=self.ignored_samples, heel_strikes=sum(s.heel_strikes.values()))
        decided = decide_status([
            (self.state_lost, Level.WARN, 'no /foot_contacts: simulator gone?'),
            (any_count(counts, FAULT_COUNTS), Level.WARN, 'ok'),
        ])
        return GaitPhaseStatus(self.stamp_ns, decided.level, decided.message, **counts)

    def status_due(self, now: float) -> bool:
        """Whether ``/gait_phase/status`` goes out at wall time ``now`` [s] (the node asks from
        its watchdog): every ``status_period_s``, and at once when the silence, a new run or a
        fault counter changed."""
        s = self.detector.stats
        snapshot = (self.state_lost, self.restarts, self._watch.episodes, s.out_of_order,
                    s.bad_stamp, s.nan_loads, self.ignored_samples)
        if (snapshot == self._status_snapshot
                and now - self._status_wall < self.sup.status_period_s):
            return False
        self._status_snapshot, self._status_wall = snapshot, now
        return True
