"""biped_sim.supervisor: lockstep, realtime, command loss and status with a fake wall clock.

What tests/system/test_faults.py and tests/system/test_sim_node.py check through processes, here in
milliseconds: the same inputs (commands with their stamps, the wall time) give the decisions.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from biped_common.health import Level
from biped_sim.simulator import SimParams, SimulationDiverged, Simulator
from biped_sim.start_gate import StartGate
from biped_sim.supervisor import (EXIT_COMMAND_LOSS, Collision, CommandLossBegan,
                                  CommandLossEnded, DurationReached, Finished, FreshAgain,
                                  HoldExpired, Progress, Rejected, RunSummary, SimSupervisor,
                                  SupervisorParams, write_summary)

T_NS = 1_000_000   # control period of the default SimParams (1 ms)
TAU = np.full(6, 0.5)


class Clock:
    """The wall time the test gives; the publish callback records the stamps it sees."""

    def __init__(self) -> None:
        self.now = 100.0
        self.published: list[int] = []
        self.sup: SimSupervisor | None = None

    def publish(self) -> float:
        self.published.append(self.sup.k_ns)
        return self.now


def make(**params) -> tuple[SimSupervisor, Clock]:
    clock = Clock()
    sup = SimSupervisor(Simulator(params=SimParams()), SupervisorParams(**params),
                        clock.publish, clock.now, domain='7')
    clock.sup = sup
    return sup, clock


def answer(sup: SimSupervisor, clock: Clock, n: int, dt: float = 1e-3,
           tau: np.ndarray = TAU) -> list:
    """Answer the current state n times (lockstep), dt wall seconds apart."""
    events = []
    for _ in range(n):
        clock.now += dt
        events += sup.command(sup.k_ns, tau, clock.now)
    return events


def kinds(events) -> list[type]:
    return [type(e) for e in events]


# ---------------------------------------------------------------------- lockstep
def test_lockstep_steps_once_per_answer_and_ignores_other_stamps():
    sup, clock = make()
    sup.publish_initial()
    assert clock.published == [0] and not sup.started
    assert answer(sup, clock, 3) == []
    assert sup.k == 3 and clock.published == [0, T_NS, 2 * T_NS, 3 * T_NS]
    # a second answer to state 2, one from the future: stale, no step
    assert sup.command(2 * T_NS, TAU, clock.now) == []
    assert sup.command(9 * T_NS, TAU, clock.now) == []
    assert sup.k == 3 and sup.counters['stale_commands'] == 2
    np.testing.assert_array_equal(sup.sim.applied_torque, np.clip(TAU, -150, 150))


def test_lockstep_is_deterministic():
    runs = []
    for _ in range(2):
        sup, clock = make()
        rng = np.random.default_rng(3)
        for _ in range(50):
            clock.now += float(rng.uniform(1e-4, 5e-3))   # the wall time does not matter
            sup.command(sup.k_ns, rng.uniform(-5, 5, 6), clock.now)
        runs.append(np.concatenate([sup.sim.q, sup.sim.v]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_startup_republishes_state_0_until_the_first_answer():
    sup, clock = make(startup_republish_period=0.5)
    sup.publish_initial()
    clock.now += 0.4
    assert not sup.startup_republish_due(clock.now)
    clock.now += 0.1
    assert sup.startup_republish_due(clock.now)
    sup.publish_initial()
    assert clock.published == [0, 0]
    # no loss before the first answer, however long
    clock.now += 100.0
    assert sup.watchdog_tick(clock.now) == [] and not sup.loss.lost
    answer(sup, clock, 1)
    assert not sup.startup_republish_due(clock.now + 10.0)


def test_lockstep_command_loss_fallback_then_recovery():
    sup, clock = make(command_timeout=0.3, timeout_fallback='zero_torque')
    answer(sup, clock, 5)
    clock.now += 0.29
    assert sup.watchdog_tick(clock.now) == []
    clock.now += 0.02
    events = sup.watchdog_tick(clock.now)
    began = events[0]
    assert isinstance(began, CommandLossBegan) and began.episode == 1 and not began.stop
    assert began.quiet_s == pytest.approx(0.31) and 'stamped 0.005000 s' in began.what
    values = dict(sup.status(clock.now, force=True).values)
    assert values['command_loss_since_s'] == 0.005 and values['command_loss_quiet_s'] == 0.31
    assert sup.k == 6 and sup.lost_stepping          # one fallback step at once
    np.testing.assert_array_equal(sup.sim.applied_torque, np.zeros(6))
    status = sup.status(clock.now, force=True)
    assert status.level is Level.ERROR and status.message == 'commands lost: applying zero_torque'
    for _ in range(3):
        clock.now += 0.01
        sup.lost_tick(clock.now)
    assert sup.k == 9 and sup.loss.fallback_steps == 4
    assert sup.watchdog_tick(clock.now + 5.0) == []   # said once per episode
    # a late answer to an earlier state does not end it; one to the current state does
    assert sup.command(5 * T_NS, TAU, clock.now) == []
    ended = sup.command(sup.k_ns, TAU, clock.now)
    assert kinds(ended) == [CommandLossEnded] and ended[0].steps == 4
    assert ended[0].lost_s == pytest.approx(0.004) and ended[0].mode == 'lockstep'
    assert sup.k == 10 and not sup.lost_stepping and sup.loss.recoveries == 1
    status = sup.status(clock.now, force=True)
    assert status.level is Level.WARN and 'timeouts' in status.message
    assert dict(status.values)['timeouts'] == 1


def test_lockstep_command_loss_with_stop_finishes_with_exit_3():
    sup, clock = make(command_timeout=0.1, on_command_loss='stop')
    answer(sup, clock, 20)
    clock.now += 0.2
    events = sup.watchdog_tick(clock.now)
    assert kinds(events) == [CommandLossBegan, Finished] and events[0].stop
    summary = events[1].summary
    assert (summary.exit_code, summary.end, summary.steps) == (EXIT_COMMAND_LOSS,
                                                               'stopped: commands lost', 20)
    assert sup.finished and sup.k == 20 and events[1].level is Level.ERROR
    assert sup.command(sup.k_ns, TAU, clock.now) == [] and sup.k == 20
    assert sup.status(clock.now, force=True).message == 'stopped: commands lost'


def test_fallback_torques_at_loss():
    for kind, expected in (('hold_last', TAU), ('zero_torque', np.zeros(6))):
        sup, clock = make(command_timeout=0.1, timeout_fallback=kind)
        answer(sup, clock, 3)
        sup.watchdog_tick(clock.now + 0.2)
        np.testing.assert_array_equal(sup.sim.applied_torque, expected)
    sup, clock = make(command_timeout=0.1, timeout_fallback='damped_hold')
    answer(sup, clock, 30, tau=np.full(6, 3.0))
    v = sup.sim.v[3:].copy()
    sup.watchdog_tick(clock.now + 0.2)
    applied = sup.sim.applied_torque
    # the last command minus a damper opposing each joint's velocity
    assert np.all((applied - 3.0) * v <= 1e-12) and np.any(applied != 3.0)


def test_duration_finishes_the_run_with_its_summary():
    sup, clock = make(duration=0.01, progress_period=0.005)
    events = answer(sup, clock, 12)
    assert kinds(events) == [Progress, Progress, DurationReached, Finished]
    assert events[0].t_s == pytest.approx(0.005)
    assert events[0].real_time_factor == pytest.approx(1.0)   # 1 ms sim per 1 ms wall
    assert sup.k == 10 and sup.finished and sup.exit_code == 0
    s = events[-1].summary
    assert s.mode == 'lockstep' and s.end == 'finished' and s.steps == 10
    assert s.sim_time_s == pytest.approx(0.01) and s.missed_deadlines is None
    assert s.wall_s == pytest.approx(0.009)   # first step to the last
    assert 'run summary: 10 steps to t = 0.010 s' in s.text() and 'realtime' not in s.text()
    values = dict(sup.status(clock.now, force=True).values)
    assert RunSummary(**json.loads(values['run_summary'])) == s


def test_rejected_commands_are_counted_and_warned():
    sup, clock = make()
    answer(sup, clock, 2)
    events = sup.reject('non-finite efforts') + sup.reject('unknown joint')
    assert kinds(events) == [Rejected, Rejected] and events[1].count == 2
    assert 'unknown joint (2 rejected so far)' in events[1].text()
    assert sup.k == 2
    status = sup.status(clock.now, force=True)
    assert status.level is Level.WARN and dict(status.values)['rejected_commands'] == 2


def test_diverged_simulation_ends_the_run_with_exit_1():
    sup, clock = make()

    def boom(_tau):
        raise SimulationDiverged('non-finite state')

    sup.sim.advance = boom
    events = answer(sup, clock, 1)
    assert [type(e).__name__ for e in events] == ['Diverged', 'Finished']
    assert sup.exit_code == 1 and sup.k == 0
    assert events[1].summary.end == 'stopped: simulation diverged'


# ---------------------------------------------------------------------- realtime
def rt_ticks(sup, clock, seconds: float, step: float = 1e-3, answer_each: bool = False):
    events = []
    for _ in range(int(round(seconds / step))):
        clock.now += step
        if answer_each:
            events += sup.command(sup.k_ns, TAU, clock.now)
        events += sup.realtime_tick(clock.now)
    return events


def test_realtime_waits_for_the_first_command_then_paces_by_the_wall_clock():
    sup, clock = make(mode='realtime')
    sup.publish_initial()
    clock.now += 1.0
    assert sup.realtime_tick(clock.now) == [] and sup.k == 0
    assert sup.command(0, TAU, clock.now) == [] and sup.started and sup.k == 0
    rt_ticks(sup, clock, 0.05, answer_each=True)
    assert sup.k == pytest.approx(50, abs=1)
    assert sup.counters['missed_deadlines'] == 0 and sup.counters['held_steps'] == 0


def test_realtime_without_waiting_starts_at_once():
    sup, clock = make(mode='realtime', realtime_wait_for_command=False)
    assert sup.started
    rt_ticks(sup, clock, 0.01)
    assert sup.k == 10 and sup.counters['held_steps'] == 10   # initial zero torque held


def test_realtime_holds_the_latest_command_then_falls_back_after_the_bound():
    sup, clock = make(mode='realtime', realtime_max_hold_steps=5, timeout_fallback='zero_torque')
    sup.command(0, TAU, clock.now)
    events = rt_ticks(sup, clock, 0.02)          # nobody answers
    assert kinds(events) == [HoldExpired]        # said once
    assert events[0].bound_steps == 5 and events[0].age_s == pytest.approx(0.006)
    c = sup.counters
    assert c['missed_deadlines'] == 19 and c['held_steps'] == 5   # steps 1..5 held
    assert sup.loss.fallback_steps == 14 and not sup.loss.lost
    np.testing.assert_array_equal(sup.sim.applied_torque, np.zeros(6))
    assert sup.status(clock.now, force=True).message == 'commands stale: applying zero_torque'
    # an answer to an older state is taken (newer than the latest) but is no answer yet
    assert sup.command(3 * T_NS, TAU, clock.now) == []
    assert kinds(sup.command(sup.k_ns, TAU, clock.now)) == [FreshAgain]
    assert not sup.rt_stale


def test_realtime_stale_commands_are_never_applied():
    sup, clock = make(mode='realtime')
    sup.command(0, TAU, clock.now)
    rt_ticks(sup, clock, 0.005, answer_each=True)
    latest, before = sup.cmd_ns, sup.counters['stale_commands']
    # delayed behind a newer one, the same again, and one stamped after the latest state
    for stamp in (latest - 2 * T_NS, latest, sup.k_ns + T_NS):
        sup.command(stamp, -TAU, clock.now)
    assert sup.counters['stale_commands'] - before == 3
    np.testing.assert_array_equal(sup.last_tau, TAU)


def test_realtime_command_loss_steps_are_missed_deadlines_and_fallback_steps():
    sup, clock = make(mode='realtime', command_timeout=0.05)
    sup.command(0, TAU, clock.now)
    events = rt_ticks(sup, clock, 0.1)
    assert CommandLossBegan in kinds(events) and sup.loss.lost and not sup.lost_stepping
    assert sup.counters['missed_deadlines'] == sup.k - 1   # all but the answered state 0
    assert sup.loss.fallback_steps > 0
    ended = sup.command(sup.k_ns, TAU, clock.now)
    assert kinds(ended) == [CommandLossEnded] and ended[0].mode == 'realtime'
    c = sup.counters   # the books balance: every non-answer was held or fell back
    assert c['missed_deadlines'] == c['held_steps'] + sup.loss.fallback_steps


def test_realtime_overrun_drops_the_backlog_and_counts_it():
    sup, clock = make(mode='realtime', realtime_wait_for_command=False)
    clock.now += 1.0                              # a 1 s stall: far beyond the catch-up bound
    sup.realtime_tick(clock.now)
    assert sup.counters['overruns'] == 1 and sup.k == 1


def test_realtime_catch_up_calls_between_steps():
    sup, clock = make(mode='realtime', realtime_wait_for_command=False)
    calls = []
    sup.between_steps = lambda: calls.append(sup.k)
    clock.now += 0.0101
    sup.realtime_tick(clock.now)
    assert sup.k == 10 and calls == list(range(1, 10))


def test_realtime_summary_counts():
    sup, clock = make(mode='realtime', duration=0.02, realtime_max_hold_steps=2)
    sup.command(0, TAU, clock.now)
    events = rt_ticks(sup, clock, 0.03)
    s = [e for e in events if isinstance(e, Finished)][0].summary
    assert s.steps == 20 and s.missed_deadlines == 19 and s.held_steps == 2
    assert s.missed_deadline_percent == pytest.approx(95.0) and s.paced_steps == 20
    assert s.paced_wall_s == pytest.approx(0.02) and s.overruns == 0
    assert 'realtime: missed deadlines 19 (95.0 % of steps), held 2' in s.text()


# ---------------------------------------------------------------------- collisions, status
def test_topic_collisions_warned_once_per_episode():
    sup, clock = make()
    answer(sup, clock, 1)
    assert not sup.collision_check_due(clock.now)           # first check after a second
    assert sup.collision_check_due(clock.now + 1.0)
    assert sup.publisher_counts(1, 1) == ([], True)
    events, changed = sup.publisher_counts(2, 2)
    assert kinds(events) == [Collision, Collision] and changed
    assert 'two controllers' in events[0].text() and 'ROS_DOMAIN_ID 7' in events[1].text()
    assert sup.publisher_counts(2, 2) == ([], False)
    assert sup.status(clock.now, force=True).message == 'topic collision: more than one publisher'
    sup.publisher_counts(1, 1)
    assert kinds(sup.publisher_counts(2, 1)[0]) == [Collision]
    values = dict(sup.status(clock.now, force=True).values)
    assert values['topic_collisions'] == 3 and values['command_publishers'] == 2


def test_status_is_periodic_forced_or_on_change():
    sup, clock = make(status_period=0.5)
    first = sup.status(clock.now)
    assert first is not None and first.message == 'waiting for the first command'
    assert sup.status(clock.now + 0.2) is None
    assert sup.status(clock.now + 0.2, force=True) is not None
    sup.reject('bad')                                 # a change: out at once, 0.1 s apart
    assert sup.status(clock.now + 0.25) is None
    assert dict(sup.status(clock.now + 0.31).values)['rejected_commands'] == 1
    assert sup.status(clock.now + 0.81) is not None   # the period


def test_bad_parameters_are_value_errors():
    for kwargs in ({'mode': 'fast'}, {'timeout_fallback': 'none'}, {'command_timeout': 0.0},
                   {'realtime_max_hold_steps': -1}, {'duration': -1.0}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            SupervisorParams(**kwargs)
    with pytest.raises(ValueError, match='whole number of nanoseconds'):
        SimSupervisor(Simulator(params=SimParams(dt=1e-10 / 3)), SupervisorParams(),
                      lambda: 0.0, 0.0)


def test_write_summary_is_json_of_the_summary(tmp_path):
    sup, clock = make(duration=0.002)
    answer(sup, clock, 2)
    path = tmp_path / 'summary.json'
    write_summary(path, sup.summary)
    assert json.loads(path.read_text()) == sup.summary.to_dict()
    assert [p.name for p in tmp_path.iterdir()] == ['summary.json']   # no temporary left


def test_save_summary_writes_it_once_finished_and_a_failed_write_fails_the_run(tmp_path):
    sup, clock = make(duration=0.002)
    assert sup.save_summary(str(tmp_path / 'early.json')) is None     # not finished: nothing
    assert list(tmp_path.iterdir()) == []
    answer(sup, clock, 2)
    assert sup.save_summary('') is None and sup.exit_code == 0       # '' = no summary file
    assert sup.save_summary(str(tmp_path / 's.json')) is None
    assert json.loads((tmp_path / 's.json').read_text())['exit_code'] == 0
    why = sup.save_summary(str(tmp_path / 'gone' / 's.json'))
    assert why.startswith(f"summary_file {tmp_path / 'gone' / 's.json'}: ")
    assert sup.exit_code == 1


def test_the_start_gate_opens_once_the_readers_were_there_for_the_settle_time():
    gate = StartGate(need=2, settle_s=0.5)
    assert not gate.open(False, 10.0) and gate.announce_wait() and not gate.announce_wait()
    assert not gate.open(True, 11.0) and not gate.open(True, 11.4)
    assert gate.open(True, 11.5) and gate.since_s == 11.0
