"""The real biped_sim_node over DDS: topics, types, stamps, lockstep, commands applied."""

from __future__ import annotations

import math
import json
import time
from typing import Callable

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import diagnostic_values, fill_joint_state, odom_planar
from biped_model.params import JOINT_NAMES, RobotParams
from ros_helpers import CONFIG, NodeProcess, RosProbe, reliable, ros_args, stamp_ns

PERIOD_NS = 1_000_000  # default control period 1 ms
CLOCK_PERIOD_NS = 10_000_000  # default clock_period 10 ms
WEIGHT = RobotParams().total_mass * 9.81
STATE_TOPICS = {
    topics.CLOCK: 'rosgraph_msgs/msg/Clock',
    topics.JOINT_STATES: 'sensor_msgs/msg/JointState',
    topics.FOOT_WRENCH['left']: 'geometry_msgs/msg/WrenchStamped',
    topics.FOOT_WRENCH['right']: 'geometry_msgs/msg/WrenchStamped',
    topics.FOOT_CONTACTS: 'sensor_msgs/msg/JointState',
    topics.GROUND_TRUTH_ODOM: 'nav_msgs/msg/Odometry',
    topics.SIM_STATUS: 'diagnostic_msgs/msg/DiagnosticArray',
}


class LockstepAnswerer:
    """Answers every /joint_states with a command stamped like it (effort from ``policy``)."""

    def __init__(self, probe: RosProbe, policy, steps: int,
                 ready: Callable[[], bool] = lambda: True) -> None:
        self.probe = probe
        self.ready = ready      # answer nothing before (the simulator re-publishes state 0)
        self.policy = policy
        self.steps = steps
        self.answered: list[int] = []
        self.sent: dict[int, np.ndarray] = {}
        self.arrival: dict[int, float] = {}
        self.pub = probe.node.create_publisher(JointState, topics.JOINT_COMMANDS, reliable())
        self.states = probe.collect(topics.JOINT_STATES, JointState, reliable(),
                                    callback=self.on_state)

    def on_state(self, msg: JointState) -> None:
        ns = stamp_ns(msg)
        self.arrival.setdefault(ns, time.monotonic())
        if self.answered and ns == self.answered[-1]:
            # a re-published state (start-up): our first answer may have preceded discovery
            self.pub.publish(fill_joint_state(JointState(), ns, JOINT_NAMES,
                                              effort=self.sent[ns]))
            return
        if len(self.answered) >= self.steps or (self.answered and ns < self.answered[-1]):
            return
        if not self.answered and not self.ready():
            return
        k = ns // PERIOD_NS
        tau = np.asarray(self.policy(k, msg), dtype=float)
        cmd = fill_joint_state(JointState(), ns, JOINT_NAMES, effort=tau)
        self.sent[ns] = tau
        self.answered.append(ns)
        self.pub.publish(cmd)


def status_values(probe: RosProbe) -> dict[str, str]:
    msgs = probe.messages.get(topics.SIM_STATUS, [])
    return diagnostic_values(msgs[-1].status[0]) if msgs else {}


def by_stamp(msgs) -> dict[int, object]:
    return {stamp_ns(m): m for m in msgs}


def test_topics_stamps_and_commands_applied_in_lockstep(ros_env, tmp_path):
    args = ros_args({'command_timeout': 5.0}, CONFIG / 'biped_sim.yaml')
    with NodeProcess('biped_sim_node', args, ros_env, tmp_path) as sim, RosProbe(ros_env) as p:
        clocks = p.collect(topics.CLOCK, Clock, reliable())
        wrl = p.collect(topics.FOOT_WRENCH['left'], WrenchStamped, reliable())
        wrr = p.collect(topics.FOOT_WRENCH['right'], WrenchStamped, reliable())
        contacts = p.collect(topics.FOOT_CONTACTS, JointState, reliable())
        odom = p.collect(topics.GROUND_TRUTH_ODOM, Odometry, reliable())
        p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(10))
        steps = 120
        # +30 N m on the left knee for 40 periods (flexes it), then -30 N m (extends it)
        knee = JOINT_NAMES.index('l_knee_pitch')

        def policy(k, _msg):
            tau = np.zeros(6)
            tau[knee] = 30.0 if k < 40 else -30.0
            return tau

        # state 0 heard on every topic before the first answer: a subscription of the probe
        # can match later than the one to /joint_states
        ans = LockstepAnswerer(p, policy, steps,
                               ready=lambda: all((wrl, wrr, contacts, odom, clocks)))
        types = p.wait_for_topics(STATE_TOPICS, 15.0, [sim])
        assert topics.JOINT_COMMANDS in types  # our publisher
        p.spin_until(lambda: len(ans.states) >= steps + 1 and
                     stamp_ns(ans.states[-1]) >= steps * PERIOD_NS, 15.0, 'lockstep steps',
                     [sim])
        wall = ans.arrival[steps * PERIOD_NS] - ans.arrival[PERIOD_NS]
        # every state topic up to the last state (/clock goes out last of all)
        p.spin_until(lambda: all(msgs and max(map(stamp_ns, msgs)) >= steps * PERIOD_NS
                                 for msgs in (wrl, wrr, contacts, odom)) and clocks and
                     max(c.clock.sec * 10**9 + c.clock.nanosec for c in clocks)
                     >= steps * PERIOD_NS, 3.0, 'all state topics')

    states = by_stamp(ans.states)
    stamps = sorted(states)
    # Time advances exactly one control period per answered command, from 0.
    assert stamps[:steps + 1] == [k * PERIOD_NS for k in range(steps + 1)]
    # /clock every clock_period (10 ms, config/biped_sim.yaml) of those stamps, from state 0
    clock_ns = sorted({c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clocks})
    every = [s for s in stamps[:steps + 1] if s % CLOCK_PERIOD_NS == 0]
    assert len(every) == steps // 10 + 1 and clock_ns[:len(every)] == every
    # Every state topic carries every stamp, with the contract's frames and names.
    for msgs in (wrl, wrr, contacts, odom):
        assert set(stamps[:steps + 1]) <= set(by_stamp(msgs))
    assert wrl[0].header.frame_id == 'l_sole' and wrr[0].header.frame_id == 'r_sole'
    assert odom[0].header.frame_id == 'odom' and odom[0].child_frame_id == 'base_link'
    assert list(contacts[0].name) == list(topics.CONTACT_POINT_NAMES)
    js0 = states[0]
    assert list(js0.name) == list(JOINT_NAMES)
    assert len(js0.position) == len(js0.velocity) == len(js0.effort) == 6
    # State 0: standing still, pads carry the weight, split between the feet.
    c0 = by_stamp(contacts)[0]
    assert sum(c0.effort) == pytest.approx(WEIGHT, rel=0.02)
    fz = [by_stamp(w)[0].wrench.force.z for w in (wrl, wrr)]
    assert fz == pytest.approx([WEIGHT / 2] * 2, rel=0.05)
    assert all(p_ > 0.0 for p_ in c0.position)
    o0 = by_stamp(odom)[0].pose.pose
    assert o0.orientation.x == 0.0 and o0.orientation.z == 0.0
    assert o0.position.z == pytest.approx(0.58, abs=1e-6)
    # The applied torque published with state k+1 is the command answering state k.
    for k in (1, 10, 39, 41, 100):
        np.testing.assert_allclose(states[k * PERIOD_NS].effort, ans.sent[(k - 1) * PERIOD_NS])
    # The knee torque shows in the knee velocity: flexing, then extending.
    knee_v = {k: states[k * PERIOD_NS].velocity[knee] for k in range(steps + 1)}
    assert knee_v[40] > 0.05
    assert knee_v[steps] < -0.05
    # the floating base moves consistently with odom being its time derivative
    pose_a, vel_a = odom_planar(by_stamp(odom)[60 * PERIOD_NS])
    pose_b, _ = odom_planar(by_stamp(odom)[61 * PERIOD_NS])
    assert (pose_b - pose_a) / 1e-3 == pytest.approx(vel_a, abs=0.05)
    # lockstep runs as fast as the loop allows (~1000 steps/s here, with this probe as the
    # controller); the bound only catches a loop that waits on something (a loaded CI machine
    # can starve the probe for a while)
    assert (steps - 1) / wall > 25.0, f'{(steps - 1) / wall:.0f} steps/s'


def test_startup_republish_then_timeout_fallback(ros_env, tmp_path):
    args = ros_args({'command_timeout': 0.3, 'timeout_fallback': 'zero_torque',
                     'startup_republish_period': 0.2}, CONFIG / 'biped_sim.yaml')
    with NodeProcess('biped_sim_node', args, ros_env, tmp_path) as sim, RosProbe(ros_env) as p:
        states = p.collect(topics.JOINT_STATES, JointState, reliable())
        p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(10))
        pub = p.node.create_publisher(JointState, topics.JOINT_COMMANDS, reliable())
        p.spin_until(lambda: len(states) >= 3, 10.0, 'three start-up states', [sim])
        # start-up: the same state 0 re-published, never a timeout (the status comes every
        # 0.5 s; a loaded machine can discover it after the first states)
        p.spin_until(lambda: 'timeouts' in status_values(p), 5.0, 'a start-up status', [sim])
        assert {stamp_ns(m) for m in states} == {0}
        assert status_values(p)['timeouts'] == '0'
        assert status_values(p)['joint_limit_steps'] == '0'   # standing: no joint on a stop
        assert status_values(p)['body_contact_steps'] == '0'  # ... and only the pads touch
        # answer state 0 once with a torque, then go silent
        p.spin_until(lambda: pub.get_subscription_count() > 0, 5.0,
                     'command subscriber')
        pub.publish(fill_joint_state(JointState(), 0, JOINT_NAMES, effort=[5.0] * 6))
        p.spin_until(lambda: any(stamp_ns(m) == 2 * PERIOD_NS for m in states), 5.0,
                     'a state advanced by the fallback', [sim])
        p.spin_until(lambda: int(status_values(p).get('timeouts', 0)) >= 1, 3.0,
                     'timeout counted')
        stderr = sim.stderr()
    by = by_stamp(states)
    assert list(by[PERIOD_NS].effort) == [5.0] * 6      # the one real command
    assert list(by[2 * PERIOD_NS].effort) == [0.0] * 6  # zero_torque fallback
    assert 'no /joint_commands stamped 0.001000 s within 0.3 s (quiet for ' in stderr
    assert 's wall): applying zero_torque' in stderr


@pytest.mark.parametrize('fast_cdr', [True, False])
def test_invalid_commands_are_rejected_and_counted(ros_env, tmp_path, fast_cdr):
    args = ros_args({'command_timeout': 5.0, 'fast_cdr': fast_cdr}, CONFIG / 'biped_sim.yaml')
    with NodeProcess('biped_sim_node', args, ros_env, tmp_path) as sim, RosProbe(ros_env) as p:
        states = p.collect(topics.JOINT_STATES, JointState, reliable())
        p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(10))
        pub = p.node.create_publisher(JointState, topics.JOINT_COMMANDS, reliable())
        p.spin_until(lambda: states and pub.get_subscription_count() > 0,
                     10.0, 'sim up', [sim])
        names = list(JOINT_NAMES)
        bad = [
            fill_joint_state(JointState(), 0, names, effort=[0.0, math.nan, 0, 0, 0, 0]),
            fill_joint_state(JointState(), 0, names, effort=[0.0, math.inf, 0, 0, 0, 0]),
            fill_joint_state(JointState(), 0, names[:5] + ['tail_pitch'], effort=[0.0] * 6),
            fill_joint_state(JointState(), 0, names[:5], effort=[0.0] * 5),
            fill_joint_state(JointState(), 0, names[:5] + names[:1], effort=[0.0] * 6),
            fill_joint_state(JointState(), 0, names, effort=[0.0] * 5),
        ]
        if fast_cdr:  # bytes that are no JointState (rclpy could not take them at all)
            good = fastcdr.encode_joint_state(0, names, effort=[1.0] * 6)
            # cut at multiples of 4: DDS pads a payload to 4 bytes between processes, so a cut
            # inside the last word arrives as a whole message (read, then validated, as one)
            bad += [good[:-4], good[:20], b'\x00\x01\x00\x00', good[:4] + b'\xff' * 40,
                    b'\x00\x00' + good[2:]]
        for msg in bad:
            pub.publish(msg)
        p.spin_until(lambda: status_values(p).get('rejected_commands') == str(len(bad)), 5.0,
                     'rejections counted', [sim])
        # the physics never saw them: still state 0 only
        p.spin_for(0.3)
        assert {stamp_ns(m) for m in states} == {0}
        pub.publish(fill_joint_state(JointState(), 0, names, effort=[1.0] * 6))
        p.spin_until(lambda: any(stamp_ns(m) == PERIOD_NS for m in states), 5.0,
                     'valid command applied', [sim])
        stderr = sim.stderr()
    assert list(by_stamp(states)[PERIOD_NS].effort) == [1.0] * 6
    assert 'rejected /joint_commands: non-finite efforts' in stderr
    # throttled: six rejections within a second give one warning line
    assert stderr.count('rejected /joint_commands') == 1


def test_realtime_mode_holds_the_command_and_exits_0_after_duration(ros_env, tmp_path):
    summary_file = tmp_path / 'summary.json'
    args = ros_args({'mode': 'realtime', 'duration': 0.4, 'initial.drop_height': 0.02,
                     'startup_republish_period': 0.1, 'summary_file': str(summary_file)},
                    CONFIG / 'biped_sim.yaml')
    with NodeProcess('biped_sim_node', args, ros_env, tmp_path) as sim, RosProbe(ros_env) as p:
        states = p.collect(topics.JOINT_STATES, JointState, reliable(1000))
        contacts = p.collect(topics.FOOT_CONTACTS, JointState, reliable(1000))
        p.collect(topics.SIM_STATUS, DiagnosticArray, reliable(10))
        pub = p.node.create_publisher(JointState, topics.JOINT_COMMANDS, reliable())
        # state 0 on both topics (republished until a command comes) before the command
        p.spin_until(lambda: states and contacts and pub.get_subscription_count() > 0,
                     10.0, 'sim up', [sim])
        # one command, the answer to state 0: realtime starts on it and holds it (a command
        # stamped after the latest state answers no state and is stale: test_commands.py)
        pub.publish(fill_joint_state(JointState(), 0, JOINT_NAMES, effort=[2.0] * 6))
        t0 = time.monotonic()
        rc = None
        while rc is None and time.monotonic() - t0 < 15.0:
            p.spin_for(0.05)
            rc = sim.poll()
        # the last state on both topics (state 0 was heard more than once: re-published)
        p.spin_until(lambda: all(stamp_ns(m[-1]) == 400 * PERIOD_NS for m in (states, contacts))
                     and 'run_summary' in status_values(p), 10.0, 'the last states and status')
        final = status_values(p)
    assert rc == 0, sim.stderr()
    assert 'duration reached at t = 0.4 s' in sim.stderr()
    by = by_stamp(states)
    assert sorted(by) == [k * PERIOD_NS for k in range(401)]
    assert all(list(by[k * PERIOD_NS].effort) == [2.0] * 6 for k in range(1, 401))
    # paced by the wall clock: 0.4 s of simulated time took about 0.4 s of wall time (the
    # simulator's own account: a loaded probe drains its queue late, so its arrivals spread)
    summary = json.loads(summary_file.read_text())
    assert summary['mode'] == 'realtime' and summary['end'] == 'finished', summary
    assert summary['steps'] == 400 and summary['exit_code'] == 0
    assert json.loads(final['run_summary']) == summary   # the final /sim/status carries it
    # (an overrun, the simulator itself starved beyond its catch-up, drops the backlog: the
    # run then takes longer by the stall)
    wall = summary['paced_wall_s']
    assert summary['paced_steps'] == 400
    assert 0.38 < wall < (0.6 if summary['overruns'] == 0 else 3.0), summary
    # the drop: no pad touches at first (2 cm above the pads), the weight is caught later
    assert sum(by_stamp(contacts)[0].effort) == 0.0
    assert max(sum(m.effort) for m in contacts) > WEIGHT


@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_clean_shutdown_on_signal(ros_env, tmp_path, sig):
    import signal
    with NodeProcess('biped_sim_node', ros_args(), ros_env, tmp_path) as sim, \
            RosProbe(ros_env) as p:
        states = p.collect(topics.JOINT_STATES, JointState, reliable())
        p.spin_until(lambda: len(states) >= 1, 10.0, 'sim up', [sim])
        rc = sim.stop(getattr(signal, sig))
    assert rc == 0
    assert 'Traceback' not in sim.stderr() and 'Exception' not in sim.stderr()


def _closed_loop_run(env, tmp_path, steps: int) -> dict[int, tuple]:
    """Stand with a joint PD answered in lockstep; return state k -> (q, v, effort)."""
    kp = np.array([300.0, 300.0, 30.0] * 2)
    kd = np.array([3.0, 3.0, 0.3] * 2)
    args = ros_args({'command_timeout': 5.0, 'initial.drop_height': 0.005,
                     'duration': steps * PERIOD_NS / 1e9}, CONFIG / 'biped_sim.yaml')
    q_ref: list = []

    def policy(k, msg):
        q = np.array(msg.position)
        if not q_ref:
            q_ref.append(q.copy())
        return kp * (q_ref[0] - q) - kd * np.array(msg.velocity)

    with NodeProcess('biped_sim_node', args, env, tmp_path) as sim, RosProbe(env) as p:
        ans = LockstepAnswerer(p, policy, steps)
        p.spin_until(lambda: any(stamp_ns(m) == steps * PERIOD_NS for m in ans.states), 15.0,
                     'closed-loop run', [sim])
        # lockstep with a duration: the node exits 0 by itself after the last state
        assert sim.wait(10.0) == 0, sim.stderr()
    return {stamp_ns(m) // PERIOD_NS: (tuple(m.position), tuple(m.velocity), tuple(m.effort))
            for m in ans.states}


def test_lockstep_is_deterministic(ros_env, tmp_path):
    """Two runs of the same closed loop (a drop onto the pads) agree bit for bit."""
    steps = 150
    a = _closed_loop_run(ros_env, tmp_path / 'a', steps)
    b = _closed_loop_run(ros_env, tmp_path / 'b', steps)
    assert all(a[k] == b[k] for k in range(steps + 1))
    assert a[steps][1] != a[0][1]   # and something happened
