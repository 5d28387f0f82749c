"""The real biped_impedance_controller_node over DDS: it answers a complete step, and bytes that
are no message count as invalid input (never a crash, never a NaN command).

The five inputs of a step are published by the test, as rclpy messages or as raw bytes (a corrupt
publisher's); the node runs with its default ``fast_cdr: true`` (raw subscriptions decoded by
``biped_common.fastcdr``) and, for comparison, with ``fast_cdr: false``.
"""

from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from biped_common import fastcdr, topics
from biped_common.conversions import (diagnostic_values, fill_joint_state, fill_odom,
                                      fill_wrench, set_stamp)
from biped_model.kinematics import standing_configuration
from biped_model.params import JOINT_NAMES, RobotParams
from ros_helpers import CONFIG, NodeProcess, RosProbe, reliable, ros_args, stamp_ns

MS = 1_000_000
Q_STAND = standing_configuration(RobotParams(), 0.58, (0.0, 0.0), (0.008, 0.008))
WEIGHT = RobotParams().total_mass * 9.81
INPUT_TOPICS = {
    'joint_states': (topics.JOINT_STATES, JointState),
    'odom': (topics.GROUND_TRUTH_ODOM, Odometry),
    'left_wrench': (topics.FOOT_WRENCH['left'], WrenchStamped),
    'right_wrench': (topics.FOOT_WRENCH['right'], WrenchStamped),
    'gait_phase': (topics.GAIT_PHASE, DiagnosticArray),
}


def standing_inputs(ns: int) -> dict[str, object]:
    """The five inputs of a robot standing still on both feet, stamped ``ns``."""
    phase = DiagnosticArray()
    set_stamp(phase.header.stamp, ns)
    phase.status = [DiagnosticStatus(name=topics.LEG_STATUS_NAME[leg], message='single_support')
                    for leg in ('left', 'right')]
    return {
        'joint_states': fill_joint_state(JointState(), ns, JOINT_NAMES, Q_STAND[3:],
                                         [0.0] * 6, [0.0] * 6),
        'odom': fill_odom(Odometry(), ns, 'odom', 'base_link', Q_STAND[:3], [0.0] * 3),
        'left_wrench': fill_wrench(WrenchStamped(), ns, 'l_sole', 0.0, WEIGHT / 2, 0.0),
        'right_wrench': fill_wrench(WrenchStamped(), ns, 'r_sole', 0.0, WEIGHT / 2, 0.0),
        'gait_phase': phase,
    }


class Rig:
    """The controller node and the test's publishers of its five inputs."""

    def __init__(self, probe: RosProbe, node: NodeProcess) -> None:
        self.probe, self.node = probe, node
        self.pubs = {k: probe.node.create_publisher(t, topic, reliable())
                     for k, (topic, t) in INPUT_TOPICS.items()}
        self.commands = probe.collect(topics.JOINT_COMMANDS, JointState, reliable())
        self.status = probe.collect(topics.CONTROLLER_STATUS, DiagnosticArray, reliable(10))
        n = probe.node
        probe.spin_until(lambda: all(n.count_subscribers(topic) >= 1
                                     for topic, _ in INPUT_TOPICS.values())
                         and n.count_publishers(topics.JOINT_COMMANDS) >= 1, 15.0,
                         'controller up', [node])
        # the controller's discovery of our publishers: each of them matched with its reader
        # (a reliable writer keeps no sample for a reader it matches later)
        probe.spin_until(lambda: all(pub.get_subscription_count() >= 1
                                     for pub in self.pubs.values()), 15.0,
                         'our publishers matched', [node])
        probe.spin_for(0.2)   # and the reader's side of that discovery (as wait_for_readers)

    def send(self, inputs: dict[str, object]) -> None:
        for kind, msg in inputs.items():
            self.pubs[kind].publish(msg)

    def command(self, ns: int) -> JointState:
        self.probe.spin_until(lambda: any(stamp_ns(m) == ns for m in self.commands), 10.0,
                              f'command stamped {ns} ns', [self.node])
        return next(m for m in self.commands if stamp_ns(m) == ns)

    def counts(self) -> dict[str, str]:
        return diagnostic_values(self.status[-1].status[0]) if self.status else {}


def controller(ros_env, tmp_path, fast_cdr: bool = True,
               state_timeout_s: float = 30.0) -> NodeProcess:
    # (the probe feeds steps seconds apart: no state-silence episode in between)
    args = ros_args({'status_period_steps': 1, 'fast_cdr': fast_cdr,
                     'state_timeout_s': state_timeout_s},
                    CONFIG / 'biped_impedance_controller.yaml')
    return NodeProcess('biped_impedance_controller_node', args, ros_env, tmp_path)


def test_undecodable_inputs_are_invalid_inputs_not_crashes(ros_env, tmp_path):
    with controller(ros_env, tmp_path) as node, RosProbe(ros_env) as p:
        rig = Rig(p, node)
        rig.send(standing_inputs(0))
        first = rig.command(0)
        assert list(first.name) == list(JOINT_NAMES)
        assert len(first.effort) == 6 and all(math.isfinite(e) for e in first.effort)
        assert any(e != 0.0 for e in first.effort)   # holding the robot up
        # step 1: the odometry truncated (its stamp readable): answered with zero torque
        inputs = standing_inputs(MS)
        odom = fastcdr.encode_odometry(MS, 'odom', 'base_link', (Q_STAND[0], 0.0, Q_STAND[1]),
                                       (0.0, 0.0, 0.0, 1.0), (0.0,) * 3, (0.0,) * 3)
        inputs['odom'] = odom[:len(odom) // 2]
        rig.send(inputs)
        assert list(rig.command(MS).effort) == [0.0] * 6
        p.spin_until(lambda: rig.counts().get('invalid_inputs') == '1', 5.0, 'counted', [node])
        # step 2: garbage without a stamp on a wrench topic (counted, dropped), then the step
        rig.pubs['left_wrench'].publish(b'\x00\x01\x00\x00\x07')
        rig.pubs['gait_phase'].publish(b'\x00\x01')
        # stamps that are no simulation time (rclpy's Time refused them: the node died)
        before_zero = JointState(name=list(JOINT_NAMES), position=[0.0] * 6,
                                 velocity=[0.0] * 6, effort=[0.0] * 6)
        before_zero.header.stamp.sec = -5
        rig.pubs['joint_states'].publish(before_zero)
        bad_nanosec = DiagnosticArray()
        bad_nanosec.header.stamp.nanosec = 4_000_000_000
        rig.pubs['gait_phase'].publish(bad_nanosec)
        p.spin_for(0.5)   # other topics than the step's: let them arrive first
        rig.send(standing_inputs(2 * MS))
        second = rig.command(2 * MS)
        assert all(math.isfinite(e) for e in second.effort) and any(second.effort)
        # (the status after the third command: others, e.g. one of a state-silence episode
        # while this test waits, carry the counts of their own moment)
        p.spin_until(lambda: rig.counts().get('invalid_inputs') == '5'
                     and rig.counts().get('commands') == '3', 5.0, 'counted', [node])
        assert node.poll() is None
        log = node.stderr()
    assert 'invalid inputs (odom: undecodable nav_msgs/msg/Odometry' in log
    assert 'Traceback' not in log


def test_rclpy_message_path_answers_the_same(ros_env, tmp_path):
    """``fast_cdr: false`` (rclpy message objects) computes the very same command."""
    answers = []
    for run, flag in (('cdr', True), ('rclpy', False)):
        with controller(ros_env, tmp_path / run, flag) as node, RosProbe(ros_env) as p:
            rig = Rig(p, node)
            rig.send(standing_inputs(0))
            answers.append(np.array(rig.command(0).effort))
            assert rig.counts().get('invalid_inputs', '0') == '0'
    assert answers[0].tobytes() == answers[1].tobytes()


@pytest.mark.parametrize('exe, prefix', [('biped_impedance_controller_node', ''),
                                         ('biped-system', 'biped_impedance_controller:')])
def test_a_signal_while_a_long_walk_is_planned_stops_the_node_quietly(ros_env, tmp_path, exe,
                                                                      prefix):
    """SIGTERM shut rclpy's context down under the planning constructor, whose next rcl call
    then failed with an RCLError traceback (alone, and composed in biped-system)."""
    args = ['--ros-args', '--params-file', str(CONFIG / 'biped_impedance_controller.yaml'),
            '-p', f'{prefix}gait.n_steps:=600']
    with NodeProcess(exe, args, ros_env, tmp_path) as ctl:
        deadline = time.monotonic() + 20.0
        while 'planning 600 steps' not in ctl.stderr():
            assert ctl.poll() is None and time.monotonic() < deadline, ctl.stderr()
            time.sleep(0.05)
        ctl.proc.send_signal(signal.SIGTERM)
        code = ctl.wait(timeout=30.0)   # the plan is finished first (pure Python)
    assert code == 0, ctl.stderr()
    assert 'Traceback' not in ctl.stderr() and 'RCLError' not in ctl.stderr(), ctl.stderr()
    assert 'controller ready' not in ctl.stderr()
