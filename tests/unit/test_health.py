"""biped_common.health: the shared fault rules, with the time as an argument."""

from __future__ import annotations

import math

import pytest

from biped_common.health import (DuplicatePublishers, Every, Level, Rule, SilenceWatchdog, Status,
                                 any_count, decide_status, stamp_went_back)


# ---------------------------------------------------------------------- stamp_went_back
@pytest.mark.parametrize('stamp, last, quiet, repeat, expected', [
    (0, None, math.inf, False, False),      # the first sample is no restart
    (5, 4, 10.0, False, False),             # forwards, however quiet
    (0, 3, 0.0, False, True),               # back to 0: a new run at once
    (0, 0, 10.0, False, False),             # state 0 again: a repeat (detector answers again)
    (0, 0, 10.0, True, True),               # ... which the controller counts after a silence
    (0, 0, 0.0, True, False),               # ... but not without one
    (2, 3, 0.1, False, False),              # back a little, not quiet: a late sample
    (2, 3, 1.0, False, True),               # back after the timeout: a replaced simulator
    (3, 3, 1.0, False, False),
    (3, 3, 1.0, True, True),
])
def test_stamp_went_back(stamp, last, quiet, repeat, expected):
    assert stamp_went_back(stamp, last, quiet, 1.0, repeat_counts=repeat) is expected


# ---------------------------------------------------------------------- SilenceWatchdog
def test_watchdog_not_armed_until_heard_or_reset():
    w = SilenceWatchdog(1.0)
    assert w.quiet_s(100.0) == math.inf
    assert not w.check(100.0)
    w.reset(100.0)
    assert not w.check(100.999)
    assert w.check(101.0)


def test_watchdog_episode_said_once_and_ended_by_a_sign_of_life():
    w = SilenceWatchdog(0.5)
    assert not w.heard(0.0)
    assert not w.check(0.4)
    assert w.check(0.6) and w.lost and w.episodes == 1
    assert not w.check(5.0)                  # once per episode
    w.reset(5.0)                             # a deadline restarts: the episode goes on
    assert w.lost and not w.check(9.0)
    assert w.heard(9.0) and not w.lost       # back
    assert not w.heard(9.1)
    assert w.check(9.7) and w.episodes == 2


def test_watchdog_armed_argument():
    w = SilenceWatchdog(0.5)
    w.heard(0.0)
    assert not w.check(2.0, armed=False) and not w.lost
    assert w.check(2.0, armed=True)
    assert w.quiet_s(2.5) == pytest.approx(2.5)


@pytest.mark.parametrize('timeout', [0.0, -1.0, math.inf, math.nan])
def test_watchdog_rejects_bad_timeout(timeout):
    with pytest.raises(ValueError, match='timeout_s'):
        SilenceWatchdog(timeout)


# ---------------------------------------------------------------------- Every
def test_every_is_due_once_per_period():
    e = Every(1.0)
    assert e.due(10.0)
    assert not e.due(10.5)
    assert e.due(11.0)
    assert [e.due(t) for t in (11.2, 12.1, 12.2)] == [False, True, False]


# ---------------------------------------------------------------------- DuplicatePublishers
def test_duplicate_publishers_episodes():
    d = DuplicatePublishers({'command': 1, 'state': 1})
    assert d.update({'command': 1, 'state': 1}) == [] and not d.any
    assert d.update({'command': 2, 'state': 1}) == ['command']
    assert d.any and d.episodes == 1 and d.counts == {'command': 2, 'state': 1}
    assert d.update({'command': 3, 'state': 2}) == ['state']   # command's episode goes on
    assert d.episodes == 2
    assert d.update({'command': 1, 'state': 1}) == [] and not d.any
    assert d.update({'command': 2, 'state': 1}) == ['command'] and d.episodes == 3


def test_duplicate_publishers_limit_per_key():
    d = DuplicatePublishers({'state': 2})
    assert d.update({'state': 2}) == []
    assert d.update({'state': 3}) == ['state']


# ---------------------------------------------------------------------- decide_status
def test_decide_status_first_active_rule_wins():
    rules = [(False, Level.ERROR, 'fallen'), Rule(True, Level.WARN, 'no state'),
             (True, Level.ERROR, 'later')]
    assert decide_status(rules) == Status(Level.WARN, 'no state')
    assert decide_status([(False, Level.ERROR, 'x')], default='running') == \
        Status(Level.OK, 'running')


def test_decide_status_counter_rule_sets_level_not_message():
    counts = {'timeouts': 0, 'rejected': 2}
    status = decide_status([(any_count(counts, ('timeouts', 'rejected')), Level.WARN, 'ok')])
    assert status.level is Level.WARN and status.message == 'ok'
    assert not any_count(counts, ('timeouts', 'missing'))


def test_levels_are_the_diagnostic_bytes():
    assert [int(v) for v in (Level.OK, Level.WARN, Level.ERROR, Level.STALE)] == [0, 1, 2, 3]
