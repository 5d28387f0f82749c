"""Realtime mode's pure decisions (biped_sim.realtime): wall-clock pacing and the torque source
of a step whose answer may be missing."""

from __future__ import annotations

import math

import pytest

from biped_sim.realtime import StepSource, WallPacer, realtime_step_source

MS = 1_000_000


def test_the_answer_to_the_state_is_used_when_it_came():
    assert realtime_step_source(5 * MS, 5 * MS, 0) is StepSource.ANSWER
    assert realtime_step_source(5 * MS, 5 * MS, 2 * MS) is StepSource.ANSWER


def test_an_older_command_is_held_within_the_bound_then_the_fallback():
    bound = 20 * MS
    assert realtime_step_source(25 * MS, 5 * MS, bound) is StepSource.HELD     # age = bound
    assert realtime_step_source(26 * MS, 5 * MS, bound) is StepSource.FALLBACK
    # with a bound, a command newer than the state (not its answer) is not applied to it
    assert realtime_step_source(5 * MS, 6 * MS, bound) is StepSource.FALLBACK


def test_no_bound_holds_any_age_and_no_command_yet_holds_the_initial_torque():
    assert realtime_step_source(10_000 * MS, 0, 0) is StepSource.HELD
    assert realtime_step_source(7 * MS, None, 2 * MS) is StepSource.HELD


def test_pacer_makes_one_step_due_per_period_of_wall_time():
    pacer = WallPacer(rate_hz=1000.0)
    assert not pacer.started
    pacer.start(100.0, k=3)
    assert pacer.started
    assert pacer.due(100.0, 3) == (0, False)
    assert pacer.due(100.0105, 3) == (10, False)        # 10.5 periods: 10 whole steps
    assert pacer.due(100.0105, 13) == (0, False)        # taken: nothing more due
    assert pacer.due(100.0100, 20) == (0, False)        # ahead of the clock: never negative
    # real_time_factor 2 at 1 ms: two steps per wall millisecond
    fast = WallPacer(rate_hz=2000.0)
    fast.start(0.0, 0)
    assert fast.due(0.0051, 0) == (10, False)


def test_an_overrun_drops_the_backlog_and_restarts_the_pacing():
    pacer = WallPacer(rate_hz=1000.0, max_catchup=50)
    pacer.start(0.0, 0)
    assert pacer.due(0.0505, 0) == (50, False)          # 50 behind: still caught up
    assert pacer.due(0.0515, 0) == (1, True)            # 51 behind: overrun, one step
    assert pacer.due(0.0525, 1) == (0, False)           # paced from 0.0515 s, step 0
    assert pacer.due(0.0540, 1) == (1, False)
    # elapsed counts from the start, not from the overrun
    assert pacer.elapsed(0.1, 60) == (60, pytest.approx(0.1))


def test_pacer_rejects_bad_rates():
    for rate in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match='WallPacer.rate_hz'):
            WallPacer(rate_hz=rate)
    with pytest.raises(ValueError, match='WallPacer.max_catchup'):
        WallPacer(rate_hz=1.0, max_catchup=0)
    assert WallPacer(rate_hz=1.0).elapsed(5.0, 0) == (0, 0.0)   # never started
