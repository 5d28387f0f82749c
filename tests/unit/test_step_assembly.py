"""The controller's lockstep step assembly as pure logic (no ROS)."""

from __future__ import annotations

import pytest

from biped_impedance_controller.step_assembly import StatePeriodCheck, StepAssembler

KINDS = ('joint_states', 'odom', 'left_wrench', 'right_wrench', 'gait_phase')
STATE = KINDS[:4]
MS = 1_000_000


def offer_all(asm: StepAssembler, stamp: int, kinds=KINDS, now: float = 0.0, **kw):
    results = [asm.offer(k, stamp, f'{k}@{stamp}', now, **kw) for k in kinds]
    return results


def test_a_step_completes_with_its_last_input_in_any_order():
    asm = StepAssembler(KINDS, 'gait_phase', 10)
    results = offer_all(asm, 0, kinds=reversed(KINDS))
    assert [r.step is None for r in results] == [True] * 4 + [False]
    stamp, entry = results[-1].step
    assert stamp == 0 and set(entry) == set(KINDS) and entry['odom'] == 'odom@0'
    assert asm.pending == {}


def test_inputs_of_interleaved_steps_are_kept_apart():
    asm = StepAssembler(KINDS, 'gait_phase', 10)
    for k in STATE:
        asm.offer(k, 1 * MS, k, 0.0)
        asm.offer(k, 2 * MS, k, 0.0)
    assert sorted(asm.pending) == [1 * MS, 2 * MS]
    done = asm.offer('gait_phase', 2 * MS, 'p', 0.0).step
    assert done[0] == 2 * MS
    # computing step 2 gives up step 1: it can never be answered in lockstep now
    assert asm.begin(2 * MS) == [(1 * MS, ['gait_phase'])]
    assert asm.pending == {} and asm.last_done_ns == 2 * MS


def test_inputs_of_an_answered_step_are_late():
    asm = StepAssembler(KINDS, 'gait_phase', 10)
    stamp, _ = offer_all(asm, 5 * MS)[-1].step
    asm.begin(stamp)
    assert asm.is_late(5 * MS) and asm.is_late(4 * MS) and not asm.is_late(6 * MS)
    r = asm.offer('odom', 5 * MS, 'again', 0.0)
    assert r.late and r.step is None and asm.pending == {}


def test_a_step_without_its_phase_waits_then_is_handed_out_after_the_timeout():
    asm = StepAssembler(KINDS, 'gait_phase', 10)
    offer_all(asm, 3 * MS, kinds=STATE, now=10.0)
    assert asm.waited_for_phase(10.4, 0.5) == []
    out = asm.waited_for_phase(10.5, 0.5)
    assert [s for s, _ in out] == [3 * MS] and set(out[0][1]) == set(STATE)
    assert asm.pending == {} and asm.waited_for_phase(99.0, 0.5) == []


def test_a_phase_arriving_in_time_completes_the_step_and_ends_the_wait():
    asm = StepAssembler(KINDS, 'gait_phase', 10)
    offer_all(asm, 3 * MS, kinds=STATE, now=10.0)
    stamp, _ = asm.offer('gait_phase', 3 * MS, 'p', 10.1).step
    asm.begin(stamp)
    assert asm.waited_for_phase(20.0, 0.5) == []


def test_with_the_phases_lost_the_state_inputs_complete_a_step():
    asm = StepAssembler(KINDS, 'gait_phase', 10)
    results = offer_all(asm, 7 * MS, kinds=STATE, phase_lost=True)
    stamp, entry = results[-1].step
    assert stamp == 7 * MS and 'gait_phase' not in entry


def test_memory_is_bounded_by_dropping_the_oldest_incomplete_step():
    asm = StepAssembler(KINDS, 'gait_phase', 3)
    dropped = []
    for k in range(5):
        dropped += asm.offer('odom', k * MS, 'o', 0.0).dropped
    assert dropped == [(0, ['gait_phase', 'joint_states', 'left_wrench', 'right_wrench']),
                       (1 * MS, ['gait_phase', 'joint_states', 'left_wrench', 'right_wrench'])]
    assert sorted(asm.pending) == [2 * MS, 3 * MS, 4 * MS]


def test_reset_starts_a_new_run():
    asm = StepAssembler(KINDS, 'gait_phase', 10)
    asm.begin(offer_all(asm, 9 * MS)[-1].step[0])
    offer_all(asm, 10 * MS, kinds=STATE, now=1.0)
    asm.reset()
    assert asm.last_done_ns == -1 and asm.pending == {} and not asm.is_late(0)
    assert asm.waited_for_phase(99.0, 0.5) == []


@pytest.mark.parametrize('kw, match', [({'phase_kind': 'clock'}, 'clock'),
                                       ({'max_pending': 0}, 'max_pending')])
def test_bad_construction_names_the_value(kw, match):
    args = {'kinds': KINDS, 'phase_kind': 'gait_phase', 'max_pending': 10, **kw}
    with pytest.raises(ValueError, match=match):
        StepAssembler(**args)


def _first_problem(check: StatePeriodCheck, stamps) -> tuple[int, str] | None:
    for i, stamp in enumerate(stamps):
        problem = check.observe(stamp)
        if problem:
            return i, problem
    return None


def test_period_check_accepts_the_simulators_period_then_retires():
    check = StatePeriodCheck(MS, window=50)
    assert _first_problem(check, [k * MS for k in range(200)]) is None
    assert check.done


def test_period_check_tolerates_skipped_states_and_restarts():
    """Realtime may skip a state now and then; a new run starts the stamps from 0 again."""
    stamps = [k * MS for k in range(10)] + [k * MS for k in range(12, 60, 2)]
    assert _first_problem(StatePeriodCheck(MS), stamps) is None
    check = StatePeriodCheck(MS, window=5)
    assert _first_problem(check, [0, MS, 2 * MS]) is None
    check.reset()
    assert not check.done
    assert _first_problem(check, [0, MS, 2 * MS, 3 * MS, 4 * MS, 5 * MS]) is None
    assert check.done


def test_period_check_rearms_after_a_reset():
    """A new run (the simulator restarted, now at 2 ms) is checked again from its first state,
    also after an earlier run passed or failed the check."""
    check = StatePeriodCheck(MS, window=5)
    assert _first_problem(check, [k * MS for k in range(10)]) is None and check.done
    check.reset()
    assert _first_problem(check, [k * 2 * MS for k in range(10)]) == (
        5, "the simulator's states come every 0.002 s")
    check.reset()
    assert _first_problem(check, [0, 1500 * 1000]) is not None


def test_period_check_catches_a_slower_simulator_after_its_window():
    """dt x steps_per_control = 2 ms for a 1 ms controller: every gap is 2 ms."""
    found = _first_problem(StatePeriodCheck(MS, window=50), [k * 2 * MS for k in range(100)])
    assert found == (50, "the simulator's states come every 0.002 s")


def test_period_check_catches_a_faster_or_offset_simulator_at_once():
    assert _first_problem(StatePeriodCheck(2 * MS), [0, MS]) == (
        1, 'the simulator stamped a state 0.001 s, not a multiple of 0.002 s')
    assert _first_problem(StatePeriodCheck(3 * MS), [0, 6 * MS, 9 * MS, 12 * MS]) is None
    check = StatePeriodCheck(MS)
    assert _first_problem(check, [0, 1500 * 1000]) == (
        1, 'the simulator stamped a state 0.0015 s, not a multiple of 0.001 s')
    with pytest.raises(ValueError, match='period_ns 0'):
        StatePeriodCheck(0)
