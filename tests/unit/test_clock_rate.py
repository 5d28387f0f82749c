"""``/clock`` decimation (biped_sim.clock_rate.ClockSchedule), the simulator's ``clock_period``."""

from __future__ import annotations

import pytest

from biped_sim.clock_rate import ClockSchedule

MS = 1_000_000


def published(schedule: ClockSchedule, stamps_ms: list[int]) -> list[int]:
    return [t for t in stamps_ms if schedule.due(t * MS)]


def test_every_multiple_of_the_period_from_state_0():
    assert published(ClockSchedule(10 * MS), list(range(36))) == [0, 10, 20, 30]


def test_zero_period_is_every_state():
    assert published(ClockSchedule(0), list(range(5))) == [0, 1, 2, 3, 4]


def test_period_not_a_multiple_of_the_step_takes_the_first_state_at_or_after_it():
    assert published(ClockSchedule(int(2.5 * MS)), list(range(11))) == [0, 3, 5, 8, 10]


def test_last_state_of_the_run_and_republished_states_go_out_too():
    # state 0 re-published at start-up (three times), a run ending at 23 ms
    stamps = [0, 0, 0, *range(1, 24)]
    assert published(ClockSchedule(10 * MS, final_ns=23 * MS), stamps) == [0, 0, 0, 10, 20, 23]


def test_negative_period_is_refused():
    with pytest.raises(ValueError, match='-1 ns'):
        ClockSchedule(-1)
