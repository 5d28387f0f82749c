"""biped_common.conversions on rclpy messages and on the same bytes read back with rosbags."""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from biped_common import conversions as cv
from biped_common.topics import CONTACT_POINT_NAMES
from biped_model.params import JOINT_NAMES

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def as_rosbags(msg, typename: str):
    """The rclpy message serialized (CDR) and deserialized by rosbags: what a bag gives."""
    return TYPESTORE.deserialize_cdr(bytes(serialize_message(msg)), typename)


def test_stamps_round_trip_exactly():
    msg = JointState()
    for ns in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012):
        cv.set_stamp(msg.header.stamp, ns)
        assert cv.stamp_to_ns(msg.header.stamp) == ns
    cv.set_stamp(msg.header.stamp, 150_000_000)
    assert cv.stamp_to_sec(msg.header.stamp) == 0.15
    assert cv.sec_to_ns(0.15) == 150_000_000


@pytest.mark.parametrize('theta', [-3.0, -1.6, -0.3, 0.0, 0.2, 1.6, 3.1])
def test_pitch_quaternion_and_base_velocity_round_trip(theta):
    x, y, z, w = cv.pitch_to_quaternion(theta)
    assert x == 0.0 and z == 0.0 and x * x + y * y + z * z + w * w == pytest.approx(1.0)
    assert cv.quaternion_to_pitch(x, y, z, w) == pytest.approx(theta)
    vb = cv.world_to_base_velocity(theta, 0.4, -0.2)
    assert cv.base_to_world_velocity(theta, *vb) == pytest.approx((0.4, -0.2))


def test_pitch_convention_is_right_handed_about_y():
    # a positive pitch tips base_link's x axis down: world velocity straight down (-z) has a
    # positive component along the tipped x axis
    vx_b, vz_b = cv.world_to_base_velocity(0.5, 0.0, -1.0)
    assert vx_b == pytest.approx(math.sin(0.5)) and vz_b == pytest.approx(-math.cos(0.5))


def test_odometry_round_trip_rclpy_and_rosbags():
    pose = (0.12, 0.57, -0.2)
    vel = (0.3, -0.05, 0.7)
    msg = cv.fill_odom(Odometry(), 2_500_000, 'odom', 'base_link', pose, vel)
    for m in (msg, as_rosbags(msg, 'nav_msgs/msg/Odometry')):
        p, v = cv.odom_planar(m)
        np.testing.assert_allclose(p, pose, atol=1e-12)
        np.testing.assert_allclose(v, vel, atol=1e-12)
        assert cv.stamp_to_ns(m.header.stamp) == 2_500_000
        assert m.child_frame_id == 'base_link'


def test_joint_state_and_contacts_readers_on_both_libraries():
    order = [3, 0, 5, 1, 4, 2]                  # a publisher may order names as it likes
    names = [JOINT_NAMES[i] for i in order]
    q = np.arange(6) * 0.1
    msg = cv.fill_joint_state(JointState(), 7, names, q[order], -q[order], 2 * q[order])
    for m in (msg, as_rosbags(msg, 'sensor_msgs/msg/JointState')):
        pos, vel, eff = cv.joint_state_arrays(m, JOINT_NAMES)
        np.testing.assert_allclose(pos, q)
        np.testing.assert_allclose(vel, -q)
        np.testing.assert_allclose(eff, 2 * q)
    c_names = [CONTACT_POINT_NAMES[i] for i in (2, 3, 0, 1)]
    fc = cv.fill_joint_state(JointState(), 7, c_names, [0.0] * 4, [0.0] * 4,
                             [30.0, 40.0, 10.0, 20.0])
    for m in (fc, as_rosbags(fc, 'sensor_msgs/msg/JointState')):
        assert cv.foot_loads(m) == (30.0, 70.0)
        np.testing.assert_allclose(cv.foot_contact_arrays(m)[2], [10.0, 20.0, 30.0, 40.0])
    with pytest.raises(KeyError, match='l_heel'):
        cv.foot_loads(cv.fill_joint_state(JointState(), 0, ['a', 'b', 'c', 'd'],
                                          effort=[0.0] * 4))


def test_wrench_reader():
    msg = cv.fill_wrench(WrenchStamped(), 5, 'l_sole', 1.5, 80.0, -0.4)
    for m in (msg, as_rosbags(msg, 'geometry_msgs/msg/WrenchStamped')):
        assert cv.wrench_planar(m) == (1.5, 80.0, -0.4)
        assert m.header.frame_id == 'l_sole'


@pytest.mark.parametrize('names, effort, why', [
    (list(JOINT_NAMES), [0.0, math.nan, 0.0, 0.0, 0.0, 0.0], 'non-finite'),
    (list(JOINT_NAMES), [0.0] * 5, '5 efforts for 6 names'),
    (list(JOINT_NAMES[:5]), [0.0] * 5, 'missing joint names'),
    (list(JOINT_NAMES[:5]) + ['neck_pitch'], [0.0] * 6, 'unknown joint names'),
    (list(JOINT_NAMES[:5]) + ['l_hip_pitch'], [0.0] * 6, 'duplicate joint names'),
])
def test_invalid_commands_are_explained(names, effort, why):
    tau, reason = cv.validate_joint_command(
        cv.fill_joint_state(JointState(), 0, names, effort=effort), JOINT_NAMES)
    assert tau is None and why in reason


def test_valid_command_is_reordered_to_joint_order():
    names = list(reversed(JOINT_NAMES))
    msg = cv.fill_joint_state(JointState(), 0, names, effort=[6.0, 5.0, 4.0, 3.0, 2.0, 1.0])
    tau, reason = cv.validate_joint_command(msg, JOINT_NAMES)
    assert reason == '' and tau.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


def test_gait_phase_message_reader():
    arr = DiagnosticArray()
    arr.status = [DiagnosticStatus(name='left_leg', message='weight_acceptance',
                                   values=cv.key_values(KeyValue, [
                                       ('contact', False), ('load_n', 1.25),
                                       ('time_in_phase_s', 0.031), ('liftoffs', 2),
                                       ('liftoffs_total', 5)])),
                  DiagnosticStatus(name='right_leg', message='single_support')]
    for m in (arr, as_rosbags(arr, 'diagnostic_msgs/msg/DiagnosticArray')):
        got = cv.gait_phase_from_msg(m)
        assert got['left'] == {'phase': 'weight_acceptance', 'contact': False, 'load_n': 1.25,
                               'time_in_phase_s': 0.031, 'liftoffs': 2, 'liftoffs_total': 5}
        assert got['right'] == {'phase': 'single_support'}
