"""Gait-phase detection from the foot force sensors (Section 3.1 of the paper), no ROS.

Each leg cycles swing -> weight acceptance -> single support -> swing. Weight acceptance starts
when the foot hits the ground (heel strike) and ends when the other leg starts its swing; lift-off
starts the swing. The only input is the load on each foot: the sum of the heel and toe vertical
pad forces ``f_v`` (Eq. 1), what a force sensor under the sole would measure.

Contact per leg is a Schmitt trigger with a hold time (the practice of ami-iit's
``SchmittTriggerDetector``): off -> on when the load stays >= ``make_threshold_n`` for
``min_hold_s``, on -> off when it stays <= ``break_threshold_n`` for ``min_hold_s``. A
transition is dated at the first sample of the run that confirmed it, so a heel strike carries
the time the foot really touched down, not the time the hold expired.

Phase rules (the controller relies on them exactly):

* first sample: a loaded leg is ``SINGLE_SUPPORT`` (a robot standing on both feet has both legs in
  single support until one lifts), an unloaded leg is ``SWING``;
* contact on -> off of a ``SINGLE_SUPPORT`` leg: lift-off, the leg enters ``SWING``;
* a leg entering ``SWING`` ends the other leg's ``WEIGHT_ACCEPTANCE`` (-> ``SINGLE_SUPPORT``)
  if that leg is in contact; a weight-accepting leg that is itself bouncing stays in weight
  acceptance (it cannot support while off the ground);
* contact off -> on of a ``SWING`` leg: ``WEIGHT_ACCEPTANCE`` and a :class:`HeelStrike` event;
* contact on -> off of a ``WEIGHT_ACCEPTANCE`` leg is a bounce: the phase stays, ``contact`` turns
  false, a lift-off is counted for that strike, and no new strike is emitted when contact returns;
  if contact stays lost longer than ``bounce_timeout_s`` the leg enters ``SWING`` (dated at the
  contact loss).

Bad input never raises: samples with a stamp not after the previous one, or non-finite stamps,
are ignored and counted; a non-finite load is ignored for that leg (like a missing sample) and
counted.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

LEGS: tuple[str, str] = ('left', 'right')
_OTHER = {'left': 'right', 'right': 'left'}
#: slack for comparing sums of sample periods with hold times [s]
_TIME_EPS = 1e-9


class Phase(str, enum.Enum):
    """Phase of one leg in the gait cycle (values are the strings published on /gait_phase)."""

    SWING = 'swing'
    WEIGHT_ACCEPTANCE = 'weight_acceptance'
    SINGLE_SUPPORT = 'single_support'


@dataclass(frozen=True)
class DetectorParams:
    """Thresholds of the contact Schmitt trigger and the bounce rule.

    Attributes
    ----------
    make_threshold_n : float
        Load at or above which a free foot counts as touching down [N].
    break_threshold_n : float
        Load at or below which a loaded foot counts as lifted [N]; below the make threshold.
    min_hold_s : float
        How long the load must stay beyond a threshold before contact changes [s]; 0 = at once.
    bounce_timeout_s : float
        A weight-accepting foot that has lost contact longer than this is swinging again [s].
    max_gap_s : float
        Sample spacing above which a gap is counted in :attr:`DetectorStats.gaps` [s]; a gap
        does not change the detection (a threshold run continues across it).
    """

    make_threshold_n: float = 15.0
    break_threshold_n: float = 3.0
    min_hold_s: float = 0.002
    bounce_timeout_s: float = 0.2
    max_gap_s: float = 0.01

    def __post_init__(self) -> None:
        for name in ('make_threshold_n', 'break_threshold_n', 'min_hold_s', 'bounce_timeout_s',
                     'max_gap_s'):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f'DetectorParams.{name} must be finite, got {value!r}')
        if self.break_threshold_n < 0.0:
            raise ValueError('DetectorParams.break_threshold_n must be >= 0, got '
                             f'{self.break_threshold_n!r}')
        if not self.make_threshold_n > self.break_threshold_n:
            raise ValueError(
                f'DetectorParams.make_threshold_n ({self.make_threshold_n!r}) must exceed '
                f'break_threshold_n ({self.break_threshold_n!r}) for hysteresis')
        if self.min_hold_s < 0.0:
            raise ValueError(f'DetectorParams.min_hold_s must be >= 0, got {self.min_hold_s!r}')
        if not self.bounce_timeout_s > 0.0:
            raise ValueError('DetectorParams.bounce_timeout_s must be > 0, got '
                             f'{self.bounce_timeout_s!r}')
        if not self.max_gap_s > 0.0:
            raise ValueError(f'DetectorParams.max_gap_s must be > 0, got {self.max_gap_s!r}')


@dataclass(frozen=True)
class HeelStrike:
    """A swinging foot touched down.

    Attributes
    ----------
    leg : str
        'left' or 'right'.
    t_strike : float
        Stamp of the first sample of the load run that confirmed contact [s] (what
        ``biped-analyze`` dates strikes by). The controller does not read this event: it takes
        the strike, and the contact height z_c from its own kinematics, at the first state
        whose ``/gait_phase`` says ``weight_acceptance``, ``min_hold_s`` (2 ms) later, when
        the pad is ~0.9 mm compressed by the impact (~40 N).
    load_n : float
        Load on that foot at ``t_strike`` [N].
    """

    leg: str
    t_strike: float
    load_n: float


@dataclass(frozen=True)
class LegState:
    """What the detector knows about one leg after a sample.

    Attributes
    ----------
    phase : Phase
    contact : bool
        Schmitt-trigger contact state (false during a bounce in weight acceptance).
    load_n : float
        Latest finite load [N] (NaN before the first one).
    time_in_phase_s : float
        Sample stamp minus the time the current phase began [s].
    liftoffs : int
        Contact losses in weight acceptance since the latest heel strike: the bounces of that
        strike (0 for a clean strike; the ordinary lift-off from single support is not one).
    liftoffs_total : int
        Every contact on -> off transition of this leg so far (lift-offs and bounces).
    """

    phase: Phase
    contact: bool
    load_n: float
    time_in_phase_s: float
    liftoffs: int
    liftoffs_total: int


@dataclass(frozen=True)
class DetectorOutput:
    """Result of :meth:`GaitPhaseDetector.update`.

    Attributes
    ----------
    t : float
        Stamp of the sample [s].
    accepted : bool
        False when the sample was ignored (stamp not after the previous one, or not finite); the
        leg states are then those of the last accepted sample and ``heel_strikes`` is empty.
    legs : dict[str, LegState]
        Keyed by 'left' and 'right'.
    heel_strikes : tuple[HeelStrike, ...]
        Strikes confirmed by this sample (usually none; at most one per leg).
    """

    t: float
    accepted: bool
    legs: dict[str, LegState]
    heel_strikes: tuple[HeelStrike, ...] = ()

    @property
    def phase(self) -> dict[str, Phase]:
        """Phase per leg."""
        return {leg: s.phase for leg, s in self.legs.items()}

    @property
    def contact(self) -> dict[str, bool]:
        """Contact per leg."""
        return {leg: s.contact for leg, s in self.legs.items()}

    @property
    def time_in_phase(self) -> dict[str, float]:
        """Time since the last phase change per leg [s]."""
        return {leg: s.time_in_phase_s for leg, s in self.legs.items()}


@dataclass
class DetectorStats:
    """Counters of ignored or suspicious input (never an exception)."""

    samples: int = 0        #: samples accepted
    repeated: int = 0       #: samples ignored because their stamp equals the previous one
    out_of_order: int = 0   #: samples ignored because their stamp is before the previous one
    bad_stamp: int = 0      #: samples ignored because their stamp is not finite
    nan_loads: int = 0      #: per-leg loads ignored because they are not finite
    gaps: int = 0           #: accepted samples more than max_gap_s after the previous one
    heel_strikes: dict[str, int] = field(default_factory=lambda: {'left': 0, 'right': 0})


class _Leg:
    """Mutable per-leg state of the detector (slots: this runs once per sample per leg)."""

    __slots__ = ('initialized', 'contact', 'phase', 'phase_start', 'run_start', 'run_load',
                 'lost_at', 'liftoffs', 'liftoffs_total', 'load')

    def __init__(self) -> None:
        self.initialized = False
        self.contact = False
        self.phase = Phase.SWING
        self.phase_start = math.nan
        self.run_start: float | None = None
        self.run_load = math.nan
        self.lost_at: float | None = None
        self.liftoffs = 0
        self.liftoffs_total = 0
        self.load = math.nan


class GaitPhaseDetector:
    """Per-leg contact (Schmitt trigger + hold) and the swing / weight-acceptance / support cycle.

    Feed samples in stamp order with :meth:`update`; see the module docstring for the rules.
    """

    def __init__(self, params: DetectorParams | None = None) -> None:
        self.params = params if params is not None else DetectorParams()
        self.stats = DetectorStats()
        self._legs = {leg: _Leg() for leg in LEGS}
        self._last_t: float | None = None
        self._last_output: DetectorOutput | None = None

    def reset(self) -> None:
        """Forget all history (the next sample is a first sample again)."""
        self.stats = DetectorStats()
        self._legs = {leg: _Leg() for leg in LEGS}
        self._last_t = None
        self._last_output = None

    @property
    def last_output(self) -> DetectorOutput | None:
        """Output of the last accepted sample (None before the first)."""
        return self._last_output

    def update(self, t: float, left_load_n: float, right_load_n: float) -> DetectorOutput:
        """Process one force sample.

        Parameters
        ----------
        t : float
            Sample stamp [s] (simulation time); must increase from sample to sample.
        left_load_n, right_load_n : float
            Heel + toe vertical pad force of each foot [N].

        Returns
        -------
        DetectorOutput
            Phases after this sample and the heel strikes it confirmed.
        """
        t = float(t)
        if not math.isfinite(t):
            self.stats.bad_stamp += 1
            return self._ignored(t)
        last = self._last_t
        if last is not None:
            if t == last:
                self.stats.repeated += 1
                return self._ignored(t)
            if t < last:
                self.stats.out_of_order += 1
                return self._ignored(t)
            if t - last > self.params.max_gap_s + _TIME_EPS:
                self.stats.gaps += 1
        self._last_t = t
        self.stats.samples += 1

        p = self.params
        makes: list[tuple[str, float, float]] = []
        breaks: list[tuple[str, float]] = []
        for leg, load in (('left', left_load_n), ('right', right_load_n)):
            load = float(load)
            s = self._legs[leg]
            if not math.isfinite(load):
                self.stats.nan_loads += 1
                continue
            s.load = load
            if not s.initialized:
                s.initialized = True
                s.contact = load >= p.make_threshold_n
                s.phase = Phase.SINGLE_SUPPORT if s.contact else Phase.SWING
                s.phase_start = t
                continue
            if not s.contact:
                if load >= p.make_threshold_n:
                    if s.run_start is None:
                        s.run_start, s.run_load = t, load
                    if t - s.run_start >= p.min_hold_s - _TIME_EPS:
                        s.contact = True
                        makes.append((leg, s.run_start, s.run_load))
                        s.run_start = None
                else:
                    s.run_start = None
            else:
                if load <= p.break_threshold_n:
                    if s.run_start is None:
                        s.run_start, s.run_load = t, load
                    if t - s.run_start >= p.min_hold_s - _TIME_EPS:
                        s.contact = False
                        breaks.append((leg, s.run_start))
                        s.run_start = None
                else:
                    s.run_start = None

        # Lift-offs before touch-downs: a leg that lifts in the same sample as the other strikes
        # ends nothing (the striking leg was swinging, not weight-accepting).
        for leg, t_off in breaks:
            s = self._legs[leg]
            s.liftoffs_total += 1
            if s.phase is Phase.SINGLE_SUPPORT:
                self._enter_swing(leg, t_off)
            elif s.phase is Phase.WEIGHT_ACCEPTANCE:
                s.liftoffs += 1
                s.lost_at = t_off
        strikes: list[HeelStrike] = []
        for leg, t_on, load_on in makes:
            s = self._legs[leg]
            if s.phase is Phase.SWING:
                s.phase = Phase.WEIGHT_ACCEPTANCE
                s.phase_start = t_on
                s.liftoffs = 0
                s.lost_at = None
                strikes.append(HeelStrike(leg, t_on, load_on))
                self.stats.heel_strikes[leg] += 1
            else:
                s.lost_at = None  # a bounce ended: same strike, no new event
        for leg in LEGS:
            s = self._legs[leg]
            if (s.phase is Phase.WEIGHT_ACCEPTANCE and s.lost_at is not None
                    and t - s.lost_at > p.bounce_timeout_s + _TIME_EPS):
                self._enter_swing(leg, s.lost_at)

        out = DetectorOutput(t, True, self._snapshot(t), tuple(strikes))
        self._last_output = out
        return out

    def _enter_swing(self, leg: str, t_event: float) -> None:
        s = self._legs[leg]
        s.phase = Phase.SWING
        s.phase_start = t_event
        s.lost_at = None
        o = self._legs[_OTHER[leg]]
        # Weight acceptance ends when the other leg starts its swing (Section 3.1).
        if o.phase is Phase.WEIGHT_ACCEPTANCE and o.contact:
            o.phase = Phase.SINGLE_SUPPORT
            o.phase_start = max(t_event, o.phase_start)

    def _snapshot(self, t: float) -> dict[str, LegState]:
        legs = {}
        for leg in LEGS:
            s = self._legs[leg]
            tip = t - s.phase_start if s.initialized else 0.0
            legs[leg] = LegState(s.phase, s.contact, s.load, tip, s.liftoffs, s.liftoffs_total)
        return legs

    def _ignored(self, t: float) -> DetectorOutput:
        if self._last_output is not None:
            return DetectorOutput(t, False, self._last_output.legs, ())
        return DetectorOutput(t, False, self._snapshot(t), ())


def detect_trace(t, left_load_n, right_load_n,
                 params: DetectorParams | None = None) -> list[DetectorOutput]:
    """Run a fresh detector over a recorded trace (offline analysis: same code as the node).

    Parameters
    ----------
    t, left_load_n, right_load_n : sequence of float
        Stamps [s] and foot loads [N], equal length.

    Returns
    -------
    list[DetectorOutput]
        One output per sample, ignored samples included (``accepted`` false).
    """
    if not (len(t) == len(left_load_n) == len(right_load_n)):
        raise ValueError(f'trace lengths differ: t {len(t)}, left {len(left_load_n)}, '
                         f'right {len(right_load_n)}')
    det = GaitPhaseDetector(params)
    return [det.update(ti, li, ri) for ti, li, ri in zip(t, left_load_n, right_load_n)]
