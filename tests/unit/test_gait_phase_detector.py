"""Gait-phase detector on synthetic force traces (1 kHz samples unless noted)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_gait_phase.detector import (DetectorParams, GaitPhaseDetector, HeelStrike, Phase,
                                       detect_trace)

DT = 0.001
SW, WA, SS = Phase.SWING, Phase.WEIGHT_ACCEPTANCE, Phase.SINGLE_SUPPORT


def run(det: GaitPhaseDetector, t0: float, left, right):
    outs = []
    for i, (lo, ro) in enumerate(zip(left, right)):
        outs.append(det.update(t0 + i * DT, lo, ro))
    return outs


def strikes(outs) -> list[HeelStrike]:
    return [e for o in outs for e in o.heel_strikes]


def test_phase_values_are_the_published_strings():
    assert [p.value for p in Phase] == ['swing', 'weight_acceptance', 'single_support']


@pytest.mark.parametrize('kwargs', [
    dict(make_threshold_n=3.0, break_threshold_n=3.0),
    dict(make_threshold_n=2.0, break_threshold_n=3.0),
    dict(break_threshold_n=-1.0),
    dict(min_hold_s=-0.001),
    dict(bounce_timeout_s=0.0),
    dict(make_threshold_n=math.nan),
    dict(max_gap_s=0.0),
])
def test_invalid_params_rejected_with_the_name(kwargs):
    with pytest.raises(ValueError) as err:
        DetectorParams(**kwargs)
    assert any(name in str(err.value) for name in kwargs)


def test_both_feet_loaded_at_start_are_single_support():
    det = GaitPhaseDetector()
    out = det.update(0.0, 78.0, 79.0)
    assert out.phase == {'left': SS, 'right': SS}
    assert out.contact == {'left': True, 'right': True}
    assert out.heel_strikes == ()
    out = run(det, DT, [78.0] * 100, [79.0] * 100)[-1]
    assert out.phase == {'left': SS, 'right': SS}
    assert out.time_in_phase['left'] == pytest.approx(0.1)


def test_unloaded_at_start_is_swing_then_clean_strike():
    det = GaitPhaseDetector()
    left = [0.0] * 50 + [40.0] * 50
    outs = run(det, 0.0, left, [80.0] * 100)
    assert outs[0].phase == {'left': SW, 'right': SS}
    ev = strikes(outs)
    assert len(ev) == 1 and ev[0].leg == 'left'
    assert ev[0].t_strike == pytest.approx(0.050)  # first sample of the run, not the hold end
    assert ev[0].load_n == 40.0
    # The event is emitted once the hold (2 ms) is over: on the sample at 52 ms.
    i_event = next(i for i, o in enumerate(outs) if o.heel_strikes)
    assert i_event * DT == pytest.approx(0.052)
    assert outs[i_event - 1].phase['left'] is SW
    assert outs[i_event].phase['left'] is WA
    assert outs[-1].time_in_phase['left'] == pytest.approx(0.099 - 0.050)


def test_full_cycle_swing_wa_ss_and_weight_acceptance_ends_at_other_liftoff():
    det = GaitPhaseDetector()
    n = 400
    t = np.arange(n) * DT
    left = np.where(t < 0.1, 0.0, 80.0)            # left strikes at 0.1 s
    right = np.where(t < 0.2, 80.0, 0.0)           # right lifts off at 0.2 s
    outs = run(det, 0.0, left, right)
    phase = lambda leg, tt: outs[int(round(tt / DT))].phase[leg]  # noqa: E731
    assert phase('left', 0.05) is SW and phase('right', 0.05) is SS
    assert phase('left', 0.15) is WA and phase('right', 0.15) is SS
    assert phase('right', 0.25) is SW
    assert phase('left', 0.25) is SS       # weight acceptance ended with the right lift-off
    # The right lift-off is dated at its first sample below break (0.200 s).
    assert outs[300].time_in_phase['right'] == pytest.approx(0.100)
    assert outs[300].time_in_phase['left'] == pytest.approx(0.100)
    assert [e.leg for e in strikes(outs)] == ['left']
    assert outs[-1].legs['left'].liftoffs == 0 and outs[-1].legs['right'].liftoffs_total == 1


def test_noisy_strike_near_threshold_gives_one_strike():
    rng = np.random.default_rng(1)
    det = GaitPhaseDetector()
    n = 300
    t = np.arange(n) * DT
    # A load ramp through the make threshold with +-4 N sensor noise, then a firm stance.
    ramp = np.clip((t - 0.05) * 200.0, 0.0, None)   # 15 N reached at 0.125 s
    left = np.minimum(ramp, 60.0) + rng.uniform(-4.0, 4.0, n)
    left[:50] = rng.uniform(0.0, 2.0, 50)            # noise below break while in the air
    outs = run(det, 0.0, left, np.full(n, 80.0))
    ev = strikes(outs)
    assert len(ev) == 1
    contact = np.array([o.contact['left'] for o in outs])
    # no chatter: once on, contact stays on
    first_on = int(np.argmax(contact))
    assert contact[first_on:].all()
    assert 0.105 <= ev[0].t_strike <= 0.14
    assert ev[0].load_n >= 15.0


def test_chatter_shorter_than_hold_is_filtered():
    det = GaitPhaseDetector(DetectorParams(min_hold_s=0.003))
    # 2-sample spikes above make (< 3 ms hold) never make contact.
    left = ([0.0] * 5 + [50.0] * 2) * 20
    outs = run(det, 0.0, left, [80.0] * len(left))
    assert not any(o.contact['left'] for o in outs)
    assert strikes(outs) == []


def test_bounce_keeps_weight_acceptance_and_counts_liftoff():
    det = GaitPhaseDetector()
    left = [0.0] * 20 + [60.0] * 20 + [0.0] * 30 + [60.0] * 100
    outs = run(det, 0.0, left, [80.0] * len(left))
    ev = strikes(outs)
    assert len(ev) == 1 and ev[0].t_strike == pytest.approx(0.020)
    during = outs[60]
    assert during.phase['left'] is WA and during.contact['left'] is False
    assert during.legs['left'].liftoffs == 1
    after = outs[-1]
    assert after.phase['left'] is WA and after.contact['left'] is True
    assert after.legs['left'].liftoffs == 1          # still the same strike
    assert after.time_in_phase['left'] == pytest.approx(len(left) * DT - DT - 0.020)
    # every contact loss is visible sample by sample
    contact = [o.contact['left'] for o in outs]
    losses = sum(1 for a, b in zip(contact, contact[1:]) if a and not b)
    assert losses == 1


def test_long_bounce_times_out_to_swing_and_next_touch_is_a_new_strike():
    det = GaitPhaseDetector(DetectorParams(bounce_timeout_s=0.05))
    left = [0.0] * 20 + [60.0] * 20 + [0.0] * 80 + [60.0] * 30
    outs = run(det, 0.0, left, [80.0] * len(left))
    # contact lost at 40 ms; 50 ms later the leg swings
    assert outs[85].phase['left'] is WA
    assert outs[95].phase['left'] is SW
    assert outs[95].time_in_phase['left'] == pytest.approx(0.095 - 0.040)
    ev = strikes(outs)
    assert [round(e.t_strike, 3) for e in ev] == [0.020, 0.120]


def test_missing_samples_do_not_break_detection():
    det = GaitPhaseDetector()
    t = [0.0, 0.001, 0.002, 0.030, 0.031, 0.032, 0.033, 0.100, 0.101]
    left = [0.0, 0.0, 0.0, 50.0, 50.0, 50.0, 50.0, 50.0, 50.0]
    outs = [det.update(ti, li, 80.0) for ti, li in zip(t, left)]
    ev = strikes(outs)
    assert len(ev) == 1 and ev[0].t_strike == pytest.approx(0.030)
    assert outs[5].phase['left'] is WA          # 0.032 - 0.030 >= hold
    assert outs[-1].time_in_phase['left'] == pytest.approx(0.071)
    assert det.stats.gaps == 2                  # 2 ms -> 30 ms and 33 ms -> 100 ms
    assert det.stats.samples == len(t)


def test_out_of_order_and_repeated_stamps_are_ignored_and_counted():
    det = GaitPhaseDetector()
    run(det, 0.0, [80.0] * 10, [80.0] * 10)
    before = det.last_output
    rep = det.update(before.t, 0.0, 0.0)         # repeated stamp
    old = det.update(0.005, 0.0, 0.0)            # earlier stamp
    for out in (rep, old):
        assert not out.accepted
        assert out.legs == before.legs
        assert out.heel_strikes == ()
    assert det.stats.repeated == 1 and det.stats.out_of_order == 1
    # the ignored zero loads did not start a break run: contact holds at the next samples
    nxt = run(det, 0.010, [80.0] * 3, [80.0] * 3)
    assert all(o.accepted and o.phase == {'left': SS, 'right': SS} for o in nxt)


def test_nan_loads_are_ignored_per_leg_and_counted():
    det = GaitPhaseDetector()
    det.update(0.0, 80.0, 80.0)
    outs = [det.update(0.001 * i, math.nan if i % 2 else 0.0, 80.0) for i in range(1, 8)]
    assert det.stats.nan_loads == 4
    assert all(o.accepted for o in outs)
    # the finite zero samples (2, 4, 6 ms) lift the left foot after the 2 ms hold
    assert outs[-1].phase == {'left': SW, 'right': SS}
    assert outs[-1].legs['left'].load_n == 0.0
    assert det.update(0.01, math.inf, math.nan).accepted
    assert det.stats.nan_loads == 6
    out = det.update(math.nan, 1.0, 1.0)
    assert not out.accepted and det.stats.bad_stamp == 1


def test_zero_hold_switches_on_the_threshold_sample():
    det = GaitPhaseDetector(DetectorParams(min_hold_s=0.0))
    outs = run(det, 0.0, [0.0, 14.9, 15.0, 5.0, 3.0], [80.0] * 5)
    assert [o.contact['left'] for o in outs] == [False, False, True, True, False]
    assert strikes(outs)[0].t_strike == pytest.approx(0.002)


def test_drop_onto_both_feet_then_walk_sequence():
    """Both legs in the air at the first sample (a drop), land, then a step of the right leg."""
    det = GaitPhaseDetector()
    n = 600
    t = np.arange(n) * DT
    left = np.where(t >= 0.05, 80.0, 0.0)
    right = np.where((t >= 0.052) & ((t < 0.3) | (t >= 0.45)), 80.0, 0.0)
    outs = run(det, 0.0, left, right)
    assert outs[0].phase == {'left': SW, 'right': SW}
    assert outs[100].phase == {'left': WA, 'right': WA}
    # right lifts at 0.3: it was weight-accepting and loses contact -> bounce rule, then
    # after the 0.2 s bounce timeout it swings and ends the left weight acceptance
    assert outs[400].phase['right'] is WA and outs[400].contact['right'] is False
    assert outs[449].phase['right'] is WA
    # right touched down again at 0.45 (< 0.5): still the same strike, no new event
    assert [e.leg for e in strikes(outs)] == ['left', 'right']


def test_detect_trace_matches_incremental_updates():
    t = np.arange(200) * DT
    left = np.where(t > 0.05, 60.0, 0.0)
    right = np.full(200, 80.0)
    outs = detect_trace(t, left, right)
    det = GaitPhaseDetector()
    inc = [det.update(*x) for x in zip(t, left, right)]
    assert [o.legs for o in outs] == [o.legs for o in inc]
    with pytest.raises(ValueError):
        detect_trace(t, left[:-1], right)
