"""ControllerCore (the controller node without ROS): step assembly, faults, status; no processes.

The inputs are the decoded messages the node hands over (biped_common.fastcdr's ``make_*``,
what the fast-CDR path decodes); wall times are plain numbers, so every timeout is exact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_common import fastcdr, topics
from biped_common.health import Level
from biped_impedance_controller.controller import ControllerParams, WalkingController
from biped_impedance_controller.controller_params import SLOW_PLAN_SAMPLES, slow_plan_notice
from biped_impedance_controller.gait import GaitParams
from biped_impedance_controller.joint_hold import joint_hold_torque
from biped_impedance_controller.supervisor import (INPUTS, Command, ComputeTimes,
                                                   ControllerCore, StatusDue, SupervisorParams,
                                                   Undecodable)
from biped_model.kinematics import standing_configuration
from biped_model.params import JOINT_NAMES, RobotParams

MS = 1_000_000
Q_STAND = standing_configuration(RobotParams(), 0.58, (0.0, 0.0), (0.008, 0.008))
WEIGHT = RobotParams().total_mass * 9.81


def inputs(ns: int, q=Q_STAND, phase: str = 'single_support') -> dict[str, object]:
    """The five decoded inputs of a robot standing on both feet, stamped ``ns``."""
    x, z, pitch = q[:3]
    return {
        'joint_states': fastcdr.make_joint_state(ns, JOINT_NAMES, q[3:], [0.0] * 6, [0.0] * 6),
        'odom': fastcdr.make_odometry(ns, 'odom', 'base_link', (x, 0.0, z),
                                      (0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2)),
                                      (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        'left_wrench': fastcdr.make_wrench_stamped(ns, 'l_sole', (0.0, 0.0, WEIGHT / 2),
                                                   (0.0, 0.0, 0.0)),
        'right_wrench': fastcdr.make_wrench_stamped(ns, 'r_sole', (0.0, 0.0, WEIGHT / 2),
                                                    (0.0, 0.0, 0.0)),
        'gait_phase': fastcdr.make_diagnostic_array(ns, [
            (0, topics.LEG_STATUS_NAME[leg], phase, '', ()) for leg in ('left', 'right')]),
    }


@pytest.fixture(scope='module')
def planned():
    """One gait plan for every test (planning takes a while; the plan is read-only)."""
    params, gait = ControllerParams(), GaitParams()
    return params, gait, WalkingController(params, gait)


@pytest.fixture
def make_core(planned):
    params, gait, first = planned

    def make(**supervision) -> ControllerCore:
        controller = WalkingController(params, gait, first.model, plan=first.plan)
        return ControllerCore(params, gait, SupervisorParams(**supervision), controller)
    return make


def feed(core: ControllerCore, ns: int, now: float, kinds=INPUTS, **kw) -> list:
    msgs = inputs(ns, **kw)
    out = []
    for kind in kinds:
        out += list(core.offer(kind, msgs[kind], now))
    return out


def commands(out) -> list[Command]:
    return [o for o in out if isinstance(o, Command)]


def warnings(core: ControllerCore) -> list[str]:
    return [e.text for e in core.events if e.level == 'warning']


# ---------------------------------------------------------------------- assembly
def test_a_complete_step_is_answered_once_in_any_input_order(make_core):
    core = make_core()
    for order in (INPUTS, INPUTS[::-1]):
        stamp = core.last_done_ns + MS if core.last_done_ns >= 0 else 0
        out = feed(core, stamp, 0.0, kinds=order)
        [cmd] = commands(out)
        assert cmd.stamp_ns == stamp and cmd.effort.shape == (6,)
        assert np.all(np.isfinite(cmd.effort))
    status = core.status(MS)
    assert status.values['commands'] == 2 and status.level == Level.OK
    assert status.message == 'ok' and warnings(core) == []


def test_nothing_is_answered_before_all_five_inputs(make_core):
    core = make_core()
    assert commands(feed(core, 0, 0.0, kinds=INPUTS[:-1])) == []
    assert core.counts['commands'] == 0


def test_a_step_left_incomplete_is_dropped_once_a_later_one_is_answered(make_core):
    core = make_core()
    feed(core, 0, 0.0)
    feed(core, MS, 0.0, kinds=('joint_states', 'odom'))
    [cmd] = commands(feed(core, 2 * MS, 0.0))
    assert cmd.stamp_ns == 2 * MS
    assert core.counts['incomplete_dropped'] == 1
    assert core.status(2 * MS).level == Level.WARN


def test_periodic_status_every_status_period_steps(make_core):
    core = make_core(status_period_steps=3)
    due = [o.stamp_ns for k in range(7) for o in feed(core, k * MS, 0.0)
           if isinstance(o, StatusDue)]
    assert due == [2 * MS, 5 * MS]


def test_the_compute_times_are_a_bounded_ring():
    times = ComputeTimes(5)
    for k in range(1000):
        times.add(k * 1e-6)
    assert len(times) == 5
    assert times.summary_us()['compute_median_us'] == 997.0
    assert ComputeTimes(5).summary_us() == {}


def test_compute_statistics_stay_bounded_in_the_core(make_core):
    core = make_core(status_period_steps=4)
    for k in range(20):
        feed(core, k * MS, 0.0)
    assert len(core.compute) == 4
    assert {'compute_median_us', 'compute_p99_us'} <= set(core.status(19 * MS).values)


# ---------------------------------------------------------------------- repeats and late inputs
def test_start_up_repeats_of_state_0_are_neither_late_nor_warned(make_core):
    """The simulator re-publishes state 0 until its first command; the gait-phase node answers
    each copy. A second phase (and states) for the answered step 0 is a repeat."""
    core = make_core()
    assert commands(feed(core, 0, 0.0))
    out = feed(core, 0, 0.5)                       # the re-published copy, all five inputs
    assert commands(out) == []
    assert core.counts['repeated_inputs'] == 5 and core.counts['late_inputs'] == 0
    assert warnings(core) == []
    feed(core, MS, 0.6)
    status = core.status(MS)
    assert status.level == Level.OK and status.values['late_inputs'] == 0
    assert status.values['sim_restarts'] == 0


def test_a_phase_for_a_step_computed_without_it_is_late(make_core):
    core = make_core(phase_timeout_s=0.1, phase_hold_s=1.0)
    feed(core, 0, 0.0)
    feed(core, MS, 0.0, kinds=INPUTS[:-1])          # the phase does not come in time
    [cmd] = commands(core.tick(0.2))
    assert cmd.stamp_ns == MS and core.counts['phase_held_steps'] == 1
    core.events.clear()
    core.offer('gait_phase', inputs(MS)['gait_phase'], 0.3)   # now it arrives: too late
    assert core.counts['late_inputs'] == 1 and core.counts['repeated_inputs'] == 0
    assert any('gait_phase stamped 1000000 ns arrived after' in w for w in warnings(core))


def test_an_input_for_a_step_passed_over_is_late(make_core):
    core = make_core()
    feed(core, 0, 0.0)
    feed(core, 2 * MS, 0.0)
    core.offer('odom', inputs(MS)['odom'], 0.0)
    assert core.counts['late_inputs'] == 1 and core.counts['sim_restarts'] == 0


def test_late_warnings_are_rate_limited_but_all_counted(make_core):
    core = make_core()
    feed(core, 0, 0.0)
    feed(core, 5 * MS, 0.0)
    for k in range(1, 4):
        core.offer('odom', inputs(k * MS)['odom'], 0.1 * k)
    assert core.counts['late_inputs'] == 3 and len(warnings(core)) == 1


# ---------------------------------------------------------------------- new runs, joining
def test_a_stamp_back_to_0_is_a_new_run_with_the_plan_from_the_start(make_core):
    core = make_core()
    for k in range(5):
        feed(core, k * MS, 0.0)
    first = commands(feed(make_core(), 0, 0.0))[0].effort
    out = feed(core, 0, 0.1)
    assert isinstance(out[0], StatusDue) and out[0].stamp_ns == 0
    [cmd] = commands(out)
    assert core.counts['sim_restarts'] == 1
    np.testing.assert_array_equal(cmd.effort, first)   # the same answer as a fresh controller
    assert any('simulator restarted' in w for w in warnings(core))


def test_a_stamp_back_after_a_silence_is_a_new_run_without_it_not(make_core):
    core = make_core(state_timeout_s=1.0)
    for k in range(5):
        feed(core, k * MS, 0.0)
    core.offer('odom', inputs(2 * MS)['odom'], 0.5)       # merely late
    assert core.counts['sim_restarts'] == 0
    feed(core, 2 * MS, 2.0)                                 # after 2 s of silence: a new run
    assert core.counts['sim_restarts'] == 1


def test_joining_a_running_simulation_holds_the_joints(make_core):
    core = make_core(join_threshold_s=0.05)
    q = Q_STAND.copy()
    q[3:] += 0.01
    [cmd] = commands(feed(core, 1000 * MS, 0.0, q=q))
    s = core.sup
    expected = joint_hold_torque(q[3:], q[3:], np.zeros(6), s.hold_stiffness, s.hold_damping,
                                 core.params.torque_limit)
    np.testing.assert_array_equal(cmd.effort, expected)
    [cmd] = commands(feed(core, 1001 * MS, 0.0))          # the hold angles stay those of then
    np.testing.assert_allclose(cmd.effort, np.tile(s.hold_stiffness, 2) * 0.01)
    status = core.status(1001 * MS)
    assert status.level == Level.ERROR and status.message.startswith('joint hold: joined')
    assert core.counts['hold_steps'] == 2


# ---------------------------------------------------------------------- gait phase lost
def test_a_missing_phase_is_bridged_for_phase_hold_s_then_the_hold_latches(make_core):
    core = make_core(phase_timeout_s=0.5, phase_hold_s=0.005)
    feed(core, 0, 0.0)
    assert commands(feed(core, MS, 0.1, kinds=INPUTS[:-1])) == []   # waits for its phase
    assert commands(core.tick(0.5)) == []                          # not yet 0.5 s
    [cmd] = commands(core.tick(0.61))
    assert cmd.stamp_ns == MS and core.phase_lost and core.counts['phase_timeouts'] == 1
    # phases lost: the next steps need no phase, bridged until 5 ms after the last phase
    for k in range(2, 8):
        assert len(commands(feed(core, k * MS, 0.7, kinds=INPUTS[:-1]))) == 1
    assert core.counts['phase_held_steps'] == 5                    # 1 .. 5 ms
    assert core.hold is not None and core.counts['hold_steps'] == 2
    assert core.status(7 * MS).message == 'joint hold: no /gait_phase since t = 0.000 s'
    # the phase comes back: said so, the hold stays latched
    feed(core, 8 * MS, 0.8)
    assert not core.phase_lost and core.counts['hold_steps'] == 3
    assert any('/gait_phase is back' in e.text and 'stays latched' in e.text
               for e in core.events)
    assert core.counts['phase_timeouts'] == 1


def test_no_phase_fallback_before_the_first_phase_ever_arrived(make_core):
    core = make_core(phase_timeout_s=0.1)
    feed(core, 0, 0.0, kinds=INPUTS[:-1])
    assert core.tick(10.0) == [] and core.counts['phase_timeouts'] == 0


# ---------------------------------------------------------------------- simulator gone
def test_state_silence_is_one_episode_then_states_are_back(make_core):
    core = make_core(state_timeout_s=1.0)
    feed(core, 0, 0.0)
    assert core.tick(5.0) == []                   # not armed before the simulator stepped
    feed(core, MS, 5.0)
    assert core.tick(5.9) == []
    assert core.tick(6.1) == [StatusDue(MS)]
    assert core.tick(9.0) == [] and core.counts['state_timeouts'] == 1
    assert core.status(MS).message == 'no state: simulator gone?'
    out = feed(core, 2 * MS, 9.5)
    assert not core.state_lost and out[0] == StatusDue(2 * MS)   # the status changes
    assert [e.text for e in core.events if e.level == 'info'] == [
        '/joint_states are back (t = 0.002 s)']


# ---------------------------------------------------------------------- bad inputs
def test_invalid_values_are_answered_with_zero_torque(make_core):
    core = make_core()
    q = Q_STAND.copy()
    q[4] = math.nan
    [cmd] = commands(feed(core, 0, 0.0, q=q))
    np.testing.assert_array_equal(cmd.effort, np.zeros(6))
    assert core.counts['invalid_inputs'] == 1


def test_undecodable_bytes_are_answered_with_zero_torque(make_core):
    core = make_core()
    msgs = inputs(0)
    msgs['odom'] = Undecodable(0, 'truncated')
    out = [o for kind in INPUTS for o in core.offer(kind, msgs[kind], 0.0)]
    [cmd] = commands(out)
    np.testing.assert_array_equal(cmd.effort, np.zeros(6))
    assert core.counts['invalid_inputs'] == 1
    assert any('odom: truncated' in w for w in warnings(core))


def test_a_period_mismatch_stops_the_answers(make_core):
    core = make_core()
    assert commands(feed(core, 1_500_000, 0.0)) == []      # not a multiple of 1 ms
    assert core.stop is not None and 'not a multiple' in core.stop
    assert commands(feed(core, 2 * MS, 0.0)) == []


# ---------------------------------------------------------------------- collisions
def test_duplicate_publishers_are_one_episode_each(make_core):
    core = make_core()
    core.publishers({'command': 2, 'state': 1})
    core.publishers({'command': 2, 'state': 1})
    assert core.counts['topic_collisions'] == 1
    assert warnings(core) == ['2 publishers on /joint_commands: another controller publishes '
                              '/joint_commands; give each system its own ROS_DOMAIN_ID']
    core.publishers({'command': 1, 'state': 1})
    core.publishers({'command': 1, 'state': 3})
    assert core.counts['topic_collisions'] == 2
    assert core.status(0).level == Level.WARN


def test_supervisor_parameters_are_checked():
    with pytest.raises(ValueError, match='phase_timeout_s'):
        SupervisorParams(phase_timeout_s=0.0)
    with pytest.raises(ValueError, match='hold_stiffness'):
        SupervisorParams(hold_stiffness=(1.0, 2.0))


def test_joint_hold_is_a_clipped_damped_pd():
    q_hold = np.array([0.1, -0.2, 0.0, 0.3, 0.0, -0.1])
    q = np.zeros(6)
    v = np.array([1.0, 0.0, 0.0, 0.0, -1.0, math.nan])
    tau = joint_hold_torque(q_hold, q, v, (100.0, 200.0, 10.0), (1.0, 2.0, 0.5), 25.0)
    np.testing.assert_allclose(tau, [9.0, -25.0, 0.0, 25.0, 2.0, 0.0])


def test_one_step_stamped_in_the_future_does_not_wedge_the_core(make_core):
    """Behind a step stamped 10^6 s every real input is late, which is no sign of life: after
    state_timeout_s of only late inputs the next one starts a new run, as after a restart."""
    core = make_core(state_timeout_s=0.3)
    feed(core, 0, 0.0)
    assert commands(feed(core, 10**15, 0.0))
    answered = []
    for k in range(1, 30):
        answered += [c.stamp_ns for c in commands(feed(core, k * MS, 0.02 * k))]
    assert core.counts['late_inputs'] > 0 and core.counts['sim_restarts'] == 1
    assert answered and 0 < answered[0] < 10**15


def test_a_long_plan_is_announced_before_it_is_made():
    assert slow_plan_notice(GaitParams()) is None                 # 12 steps: quick
    long = GaitParams(n_steps=10000)
    assert long.plan_samples > SLOW_PLAN_SAMPLES
    assert slow_plan_notice(long) == (
        f'planning 10000 steps ({long.duration_s:.0f} s of walk, {long.plan_samples} '
        f'samples): about {long.plan_samples * 5e-5:.0f} s')
