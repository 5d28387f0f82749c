"""The weight-acceptance window of a strike (biped_analysis.strikes.wa_end_seen) on synthetic
foot loads, phased by the gait-phase detector itself: a brief contact loss of the supporting
foot (the bounce a fast touchdown causes) is not the other leg's swing."""

import numpy as np
import pytest

from biped_analysis.strikes import (
    ACCEPT_FRACTION, MIN_AIRBORNE_S, ROBOT_WEIGHT_N, classify_strikes, strike_metrics, wa_end,
    wa_end_seen,
)
from biped_gait_phase.detector import detect_trace

DT = 0.001        #: sample period [s]
K_PAD = 20000.0   #: pad stiffness for the compression of a load [N/m]
T_STRIKE = 0.1    #: left heel strike [s]
T_LIFT = 0.26     #: the right foot's real lift-off, its swing [s]


def series_of(bounce: tuple[float, float] | None) -> dict:
    """Left strikes at T_STRIKE (an 80 N impact spike, then a ramp to the weight by T_LIFT);
    right carries the rest and lifts at T_LIFT; ``bounce`` (start, end) [s]: an interval in
    which the right foot is off the ground (load and compression 0)."""
    t = np.round(np.arange(0.0, 0.5, DT), 6)
    w = ROBOT_WEIGHT_N
    ramp = np.clip((t - T_STRIKE) / (T_LIFT - T_STRIKE), 0.0, 1.0) * w
    spike = 80.0 * np.exp(-np.clip(t - T_STRIKE, 0.0, None) / 0.004)
    left = np.where(t >= T_STRIKE, np.maximum(ramp, spike), 0.0)
    right = np.where(t < T_LIFT, np.maximum(w - ramp, 0.0), 0.0)
    if bounce is not None:
        right[(t >= bounce[0]) & (t < bounce[1])] = 0.0
    out = detect_trace(t, left, right)
    force = np.column_stack([left / 2, left / 2, right / 2, right / 2])
    strikes = [(s.leg, s.t_strike, s.load_n) for o in out for s in o.heel_strikes]
    return {'contacts_t': t, 'compression': force / K_PAD, 'force': force, 'phase_t': t,
            'phase': [(o.phase['left'].value, o.phase['right'].value) for o in out],
            'strikes': strikes, 'odom_t': t, 'pose': np.zeros((len(t), 3))}


def test_a_clean_weight_acceptance_ends_where_the_detector_ends_it():
    s = series_of(None)
    end, seen = wa_end_seen(s, 'left', T_STRIKE)
    left_out = next(ti for ti, p in zip(s['phase_t'], s['phase'])
                    if ti > T_STRIKE + 0.01 and p[0] != 'weight_acceptance')
    assert seen and end == pytest.approx(left_out) and abs(end - T_LIFT) < 0.01
    m = strike_metrics(s, 'left', T_STRIKE)
    assert m['peak_force_n'] > ACCEPT_FRACTION * ROBOT_WEIGHT_N


def test_a_bounce_of_the_supporting_foot_does_not_end_the_weight_acceptance():
    """The old rule (the first phase sample out of weight acceptance) ended this window at
    the bounce, 50 ms in, with the impact spike (80 N) as its peak load."""
    s = series_of((0.15, 0.158))
    phases_out = next(ti for ti, p in zip(s['phase_t'], s['phase'])
                      if ti > T_STRIKE + 0.01 and p[0] != 'weight_acceptance')
    assert phases_out < 0.16  # the detector does take the bounce for the right leg's swing
    m = strike_metrics(s, 'left', T_STRIKE)
    assert m['weight_acceptance_s'] == pytest.approx(T_LIFT - T_STRIKE, abs=0.002)
    assert m['peak_force_n'] > ACCEPT_FRACTION * ROBOT_WEIGHT_N
    assert m['max_compression_m'] > 1.5 * 0.5 * 80.0 / K_PAD  # per pad: half the spike
    assert m['complete'] and m['liftoffs'] == 0
    # the return of the supporting foot is a re-contact, not a step
    strikes, recontacts = classify_strikes(s, None)
    assert [e['leg'] for e in strikes] == ['left'] and [e['leg'] for e in recontacts] == ['right']


def test_a_contact_loss_of_min_airborne_is_the_swing():
    start = 0.15
    s = series_of((start, start + MIN_AIRBORNE_S + 0.005))
    assert wa_end(s, 'left', T_STRIKE) < start + 0.005


def test_a_run_that_ends_after_the_bounce_leaves_the_end_unseen():
    s = series_of((0.15, 0.158))
    keep = s['contacts_t'] <= 0.2
    cut = {k: (v[keep] if isinstance(v, np.ndarray) else v[:int(keep.sum())])
           for k, v in s.items() if k != 'strikes'}
    cut['strikes'] = [e for e in s['strikes'] if e[1] <= 0.2]
    end, seen = wa_end_seen(cut, 'left', T_STRIKE)
    assert not seen and strike_metrics(cut, 'left', T_STRIKE)['weight_acceptance_s'] is None


def test_a_short_contact_loss_after_the_weight_is_taken_ends_it():
    """The striking foot carries 80 % of the weight by 0.228 s: a loss of the other foot
    after that is its swing even if the foot taps down again (a swing foot scuffing)."""
    s = series_of((0.24, 0.25))
    assert wa_end(s, 'left', T_STRIKE) == pytest.approx(0.24, abs=0.004)
