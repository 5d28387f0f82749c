"""Strike metrics of a walk: the strikes before the fall, their bounces, loads and acceptance.

One definition for a recorded ROS run (``biped-analyze``, :mod:`biped_analysis.analyze`, on the
series read from the bag) and a run of the pure closed loop (``biped_bringup.footing`` on the
series of a core-loop log), so a footing-map cell made with either backend means the same.
Everything is computed from a *series* (a dict of arrays, the bag's topics)::

    contacts_t (n,) [s], compression (n, 4) [m], force (n, 4) [N]   /foot_contacts
        (pads l_heel, l_toe, r_heel, r_toe; force is what the sensors report)
    phase_t (m,) [s], phase [(left, right) phase names] (m)           /gait_phase
    strikes [(leg, t_strike [s], load [N])]                          /heel_strike
    odom_t (k,) [s], pose (k, 3) base x, z, pitch [m, m, rad]         /ground_truth/odom

Definitions (SI units):

* **fallen / fall_time_s**: first time the hip axis is below ``FALL_HEIGHT_M`` above the ground
  under it or ``|pitch| > FALL_PITCH_RAD``.
* **strike**: a /heel_strike event (the detector's) before the fall, after at least
  ``MIN_AIRBORNE_S`` in the air (shorter airborne spells are *recontacts*, not steps). Strikes
  after the fall are never counted.
* per strike, over its weight acceptance (strike to the phase leaving weight acceptance, or
  past a bounce of the supporting foot to its real lift-off, :func:`wa_end_seen`; at most
  ``WINDOW_MAX_S``; its length is **weight_acceptance_s**): **liftoffs** (contact losses
  from the raw pad compression: every bounce counts), **peak_force_n** (foot's vertical
  load), **impact_peak_force_n** (peak in the first ``IMPACT_WINDOW_S``),
  **max_compression_m**; and **accept_80_s**: the time from the
  strike until the foot's load reaches 80 % of the robot's weight and stays there to the end of
  ``ACCEPT_WINDOW_S`` or of the run (None if it never does: the impact spike alone does not
  count; None too if the run ends inside the weight acceptance).
* a run's summary (:func:`summary`): steps, bounces (strikes with a liftoff), liftoffs,
  max_peak_force_n, max_impact_peak_force_n, accept_80_s (median over the strikes that reach
  it), accept_80_missing.

No rclpy import.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from biped_analysis.coverage import Gap, RunSpan, first_overlap
from biped_common import topics
from biped_model.params import RobotParams
from biped_sim.ground import GroundProfile

FALL_HEIGHT_M = 0.35
FALL_PITCH_RAD = 0.7
WINDOW_MAX_S = 0.3
IMPACT_WINDOW_S = 0.03   #: the impact: the first 30 ms after the strike, before the weight comes
#: a heel strike ends a swing: a contact after a shorter time in the air is a re-contact (a
#: foot tapping down right after lift-off, or bouncing on after its weight acceptance)
MIN_AIRBORNE_S = 0.1
ACCEPT_FRACTION = 0.8    #: "accepted": the foot carries this fraction of the robot's weight
ACCEPT_WINDOW_S = 0.5    #: ... from then on until this long after the strike
LEGS = ('left', 'right')
#: per-strike values measured over its weight acceptance (None if that window lacks data)
WINDOW_KEYS = ('liftoffs', 'peak_force_n', 'max_compression_m', 'weight_acceptance_s')
#: the robot's weight [N] (the simulator's model, never changed by a run)
ROBOT_WEIGHT_N = RobotParams().total_mass * RobotParams().gravity


# ---------------------------------------------------------------------------- per strike
def _phase_end(series: dict[str, Any], leg: str, t_strike: float
               ) -> tuple[float, bool, str | None]:
    """The detector's end of the weight acceptance starting at ``t_strike`` [s]: the first
    phase sample after it that has ``leg`` out of weight acceptance (at most ``WINDOW_MAX_S``
    after the strike), whether that end is seen, and the phase the leg went to (None: the cap
    or the end of the phases)."""
    k = LEGS.index(leg)
    times = series['phase_t']
    end = t_strike + WINDOW_MAX_S
    start = int(np.searchsorted(times, t_strike))
    entered = False  # the strike time precedes its confirmation by the hold time
    for i in range(start, len(times)):
        if times[i] > end:
            return end, True, None
        phase = series['phase'][i][k]
        if phase == 'weight_acceptance':
            entered = True
        elif entered:
            return float(times[i]), True, phase
    return end, bool(len(times)) and float(times[-1]) >= end, None


def _off_spell(touching: np.ndarray, i: int) -> tuple[int, int]:
    """``(first, back)``: the first sample of the foot's airborne spell that is under way at
    sample ``i`` or starts after it, and the first sample after it with the foot back on the
    ground (``len(touching)`` for none)."""
    n = len(touching)
    first = i
    if first < n and not touching[first]:  # under way: back to its start
        while first > 0 and not touching[first - 1]:
            first -= 1
    while first < n and touching[first]:
        first += 1
    back = first
    while back < n and not touching[back]:
        back += 1
    return first, back


def wa_end_seen(series: dict[str, Any], leg: str, t_strike: float) -> tuple[float, bool]:
    """End of the weight acceptance that starts at ``t_strike`` [s], and whether that end is
    seen (False when the data run out before it: the run, or the bag, ends during the weight
    acceptance).

    The weight acceptance ends when the other leg starts its swing (Section 3.1 of the
    paper), at most ``WINDOW_MAX_S`` after the strike: where the detector's phases take
    ``leg`` out of weight acceptance. Except at a bounce of the supporting foot, a contact loss
    of the other foot that (a) is back on the ground (raw pad compression) less than
    ``MIN_AIRBORNE_S`` after it left (its return is a re-contact, :func:`classify_strikes`)
    while (b) ``leg`` carries less than ``ACCEPT_FRACTION`` of the robot's weight when it
    leaves: the striking foot has not taken the weight, the other foot comes back to carry the
    rest. The impact of a fast touchdown rocks the body on the pads so (touchdown 0.5 m/s: an
    8 ms loss 50 ms after the strike, the striking foot at 25 % of the weight); the detector
    calls it a lift-off. The weight acceptance then goes on to the next contact loss of the
    other foot that is not such a bounce (dated at its first sample off the ground).
    """
    t_end, seen, went_to = _phase_end(series, leg, t_strike)
    if went_to != 'single_support':
        return t_end, seen
    k = LEGS.index(leg)
    other = k ^ 1
    t = series['contacts_t']
    n = len(t)
    touching = series['compression'][:, 2 * other:2 * other + 2].max(axis=1) > 0.0
    load = series['force'][:, 2 * k] + series['force'][:, 2 * k + 1]
    cap = t_strike + WINDOW_MAX_S
    first, back = _off_spell(touching, min(int(np.searchsorted(t, t_end)), n))
    detector_end = True  # the first contact loss is the one the detector dated
    while True:
        if first == n:  # the other foot stays on the ground to the end of the data
            return cap, bool(n) and float(t[-1]) >= cap
        t_off = t_end if detector_end else float(t[first])
        if t_off > cap:
            return cap, True
        if back == n:  # off to the end of the data: a swing if it lasts long enough to tell
            return t_off, seen and float(t[-1] - t[first]) >= MIN_AIRBORNE_S
        bounce = (t[back] - t[first] < MIN_AIRBORNE_S
                  and load[first] < ACCEPT_FRACTION * ROBOT_WEIGHT_N)
        if not bounce:
            return t_off, seen
        first, back = _off_spell(touching, back)
        detector_end = False


def wa_end(series: dict[str, Any], leg: str, t_strike: float) -> float:
    """End of the weight acceptance that starts at ``t_strike`` (phase leaves it) [s]."""
    return wa_end_seen(series, leg, t_strike)[0]


def airborne_before(series: dict[str, Any], leg: str, t_strike: float) -> float:
    """Time in the air before the contact that ``t_strike`` belongs to [s] (inf: first contact).

    The strike is dated when the load crosses the detector's threshold; the pad touched a few
    samples earlier. Walk back over that contact, then over the airborne spell before it.
    """
    k = LEGS.index(leg)
    t = series['contacts_t']
    touching = series['compression'][:, 2 * k:2 * k + 2].max(axis=1) > 0.0
    i = min(int(np.searchsorted(t, t_strike)), len(t) - 1)
    while i > 0 and touching[i - 1]:
        i -= 1
    start = i
    while i > 0 and not touching[i - 1]:
        i -= 1
    if i == 0 and not touching[0]:
        return float('inf')
    return float(t[start] - t[i])


def accept_time(series: dict[str, Any], leg: str, t_strike: float,
                weight_n: float = ROBOT_WEIGHT_N) -> float | None:
    """Time from ``t_strike`` until the foot's load reaches ``ACCEPT_FRACTION`` of ``weight_n``
    and stays at or above it until ``t_strike + ACCEPT_WINDOW_S`` (or the end of the series,
    if that comes first) [s]; None if it never does, or if the series ends before the weight
    acceptance does."""
    k = LEGS.index(leg)
    t = series['contacts_t']
    if not len(t) or t[-1] < wa_end(series, leg, t_strike):
        return None
    end = min(t_strike + ACCEPT_WINDOW_S, float(t[-1]))
    w = (t >= t_strike) & (t <= end)
    load = series['force'][w][:, 2 * k] + series['force'][w][:, 2 * k + 1]
    below = np.flatnonzero(load < ACCEPT_FRACTION * weight_n)
    if not len(load) or (len(below) and below[-1] == len(load) - 1):
        return None
    first = 0 if not len(below) else int(below[-1]) + 1
    return float(t[w][first] - t_strike)


def gap_text(g: Gap) -> str:
    """``g`` in words, for a reason or a warning."""
    if g.kind == 'end':
        return f'the end of {g.topic} at t = {g.after_s:.3f} s'
    return f'the gap in {g.topic} at t = {g.after_s:.3f}..{g.before_s:.3f} s'


def strike_metrics(series: dict[str, Any], leg: str, t_strike: float) -> dict[str, Any]:
    """Liftoffs, peak load, compression and acceptance of one strike's weight acceptance.

    A series read from an incomplete bag also carries ``gaps`` (topic -> list of
    :class:`~biped_analysis.coverage.Gap`), ``span`` (:class:`RunSpan`) and ``phase_topic``
    (whose gaps the phases have). A value whose window overlaps a gap or the bag's cut-off end
    is None, and the strike has ``complete: False`` with the reason in ``incomplete``. A window
    the run's own end cuts (the run stopped during the weight acceptance; nothing is missing)
    keeps the values of the part recorded, marked the same way (``weight_acceptance_s`` None).
    """
    k = LEGS.index(leg)
    t = series['contacts_t']
    t_end, end_seen = wa_end_seen(series, leg, t_strike)
    w = (t >= t_strike) & (t < t_end)
    comp = series['compression'][w][:, 2 * k:2 * k + 2]
    load = series['force'][w][:, 2 * k] + series['force'][w][:, 2 * k + 1]
    impact = load[t[w] < t_strike + IMPACT_WINDOW_S]
    in_contact = comp.max(axis=1) > 0.0 if len(comp) else np.zeros(0, bool)
    liftoffs = int(np.sum(in_contact[:-1] & ~in_contact[1:])) if len(in_contact) > 1 else 0
    accept = accept_time(series, leg, t_strike)
    airborne = airborne_before(series, leg, t_strike)
    out: dict[str, Any] = {
        'leg': leg, 't': round(float(t_strike), 4), 'liftoffs': liftoffs,
        'peak_force_n': round(float(load.max()) if len(load) else 0.0, 2),
        'impact_peak_force_n': round(float(impact.max()) if len(impact) else 0.0, 2),
        'max_compression_m': round(float(comp.max()) if comp.size else 0.0, 5),
        'weight_acceptance_s': round(float(t_end - t_strike), 4),
        'airborne_s': round(min(airborne, 1e6), 4),
        'accept_80_s': None if accept is None else round(accept, 4),
        'complete': True, 'incomplete': None}
    gaps = series.get('gaps', {})
    contact_gaps = gaps.get(topics.FOOT_CONTACTS, [])
    phase_gaps = gaps.get(series.get('phase_topic', topics.GAIT_PHASE), [])
    span: RunSpan | None = series.get('span')
    reasons = []
    # weight acceptance: the phases up to its end (seen or not), the contacts within it
    gap = (first_overlap(phase_gaps, t_strike, t_end)
           or first_overlap(contact_gaps, t_strike, t_end))
    if gap is not None:
        reasons.append(f'its weight acceptance overlaps {gap_text(gap)}')
        out.update(dict.fromkeys(WINDOW_KEYS))
    elif not end_seen:
        end = span.end_s if span is not None else float(t[-1]) if len(t) else t_strike
        reasons.append(f'the run ended {end - t_strike:.3f} s into its weight acceptance '
                       '(values of the part recorded)')
        out['weight_acceptance_s'] = None
    gap = first_overlap(contact_gaps, t_strike, t_strike + IMPACT_WINDOW_S)
    if gap is not None:
        out['impact_peak_force_n'] = None
        if not reasons:
            reasons.append(f'its impact window overlaps {gap_text(gap)}')
    gap = first_overlap(contact_gaps, t_strike, t_strike + ACCEPT_WINDOW_S)
    if gap is not None:
        out['accept_80_s'] = None
        if not reasons:
            reasons.append(f'its acceptance window ({ACCEPT_WINDOW_S:g} s) overlaps '
                           f'{gap_text(gap)}')
    # the time in the air decides strike or re-contact: its first 0.1 s must be recorded
    look = min(airborne, MIN_AIRBORNE_S) + 0.01
    gap = first_overlap(contact_gaps, t_strike - look, t_strike)
    if gap is not None:
        out['airborne_s'] = None
        reasons.append(f'the time in the air before it overlaps {gap_text(gap)}')
    if reasons:
        out['complete'] = False
        out['incomplete'] = '; '.join(reasons)
    return out


def fall_time_on(t: np.ndarray, pose: np.ndarray,
                 ground_steps: Sequence[tuple[float, float]] = ()) -> float | None:
    """First time [s] the robot is down: hip axis below ``FALL_HEIGHT_M`` above the ground
    (steps ``((x_start, height), ...)``, GroundProfile's rule) or ``|pitch| > FALL_PITCH_RAD``;
    None if never. ``t`` (n,) [s], ``pose`` (n, 3) base x, z, pitch [m, m, rad]."""
    if not len(pose):
        return None
    ground = GroundProfile(tuple(ground_steps))
    floor = np.array([ground.height(float(x)) for x in pose[:, 0]])
    down = (pose[:, 1] - floor < FALL_HEIGHT_M) | (np.abs(pose[:, 2]) > FALL_PITCH_RAD)
    return float(t[int(np.argmax(down))]) if down.any() else None


def classify_strikes(series: dict[str, Any], fall_t: float | None
                     ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(strikes, recontacts): :func:`strike_metrics` of each /heel_strike event before the
    fall (``fall_t`` None: all), split by ``MIN_AIRBORNE_S`` in the air before it."""
    events = [strike_metrics(series, leg, t) for leg, t, _load in series['strikes']
              if fall_t is None or t < fall_t]
    # unknown time in the air (a gap before the strike): a strike, marked incomplete
    strikes = [e for e in events
               if e['airborne_s'] is None or e['airborne_s'] >= MIN_AIRBORNE_S]
    recontacts = [e for e in events
                  if e['airborne_s'] is not None and e['airborne_s'] < MIN_AIRBORNE_S]
    return strikes, recontacts


def summary(strikes: list[dict[str, Any]]) -> dict[str, Any]:
    """The map keys of a run's strikes (see the module docstring); a strike marked incomplete
    (``complete`` False: its window cut by the run's end or by missing data) counts as a step
    and is left out of the other figures."""
    whole = [s for s in strikes if s.get('complete', True)]
    accepted = [s['accept_80_s'] for s in whole if s.get('accept_80_s') is not None]
    return {
        'steps': len(strikes),
        'bounces': sum(1 for s in whole if s['liftoffs'] > 0),
        'liftoffs': sum(s['liftoffs'] for s in whole),
        'max_peak_force_n': max((s['peak_force_n'] for s in whole), default=None),
        'max_impact_peak_force_n': max((s['impact_peak_force_n'] for s in whole),
                                       default=None),
        'accept_80_s': round(float(np.median(accepted)), 4) if accepted else None,
        'accept_80_missing': len(whole) - len(accepted),
    }
