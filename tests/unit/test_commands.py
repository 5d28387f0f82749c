"""biped_sim.commands: which commands the simulator takes, and its command-loss episodes."""

from __future__ import annotations

import pytest

from biped_sim.commands import CommandLoss, Verdict, judge_command

MS = 1_000_000


def test_lockstep_steps_only_on_the_answer_to_the_state_just_published():
    assert judge_command('lockstep', 5 * MS, 5 * MS, 4 * MS) is Verdict.STEP
    assert judge_command('lockstep', 0, 0, None) is Verdict.STEP
    # a second answer to a re-published state 0, a late answer, an answer from the future
    assert judge_command('lockstep', 0, 1 * MS, 0) is Verdict.STALE
    assert judge_command('lockstep', 4 * MS, 5 * MS, 4 * MS) is Verdict.STALE
    assert judge_command('lockstep', 6 * MS, 5 * MS, 4 * MS) is Verdict.STALE


def test_realtime_takes_every_newer_command_and_never_goes_back():
    assert judge_command('realtime', 0, 0, None) is Verdict.TAKE
    # older than the state (a missed deadline's late answer) but newer than the latest: taken
    assert judge_command('realtime', 3 * MS, 5 * MS, 2 * MS) is Verdict.TAKE
    assert judge_command('realtime', 2 * MS, 5 * MS, 2 * MS) is Verdict.STALE   # re-sent
    assert judge_command('realtime', 1 * MS, 5 * MS, 2 * MS) is Verdict.STALE   # delayed
    # a stamp of a state not published yet: taken, it would make every real command stale
    assert judge_command('realtime', 6 * MS, 5 * MS, 2 * MS) is Verdict.STALE
    assert judge_command('realtime', 2**31 * 10**9, 5 * MS, None) is Verdict.STALE


def test_an_unknown_mode_is_an_error_naming_it():
    with pytest.raises(ValueError, match="mode 'bogus'"):
        judge_command('bogus', 0, 0, None)


def test_episodes_count_their_steps_and_length():
    loss = CommandLoss()
    loss.begin(2000 * MS)
    for _ in range(3):
        loss.fallback_step()
    assert loss.lost and loss.episode_steps == 3
    assert loss.end(2003 * MS) == pytest.approx(0.003)
    assert not loss.lost
    loss.held_too_long_step()          # realtime, outside an episode
    loss.begin(3000 * MS)
    loss.fallback_step()
    assert loss.episode_steps == 1 and loss.since_ns == 3000 * MS
    assert loss.end(3500 * MS) == pytest.approx(0.5)
    assert (loss.episodes, loss.recoveries, loss.fallback_steps) == (2, 2, 5)


def test_episodes_do_not_nest_and_do_not_end_twice():
    loss = CommandLoss()
    with pytest.raises(RuntimeError, match='no episode'):
        loss.end(0)
    loss.begin(0)
    with pytest.raises(RuntimeError, match='running already'):
        loss.begin(1)
    assert (loss.episodes, loss.since_ns) == (1, 0)
