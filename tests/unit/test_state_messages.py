"""The simulator's state messages: one list of fields, the same bytes on both message paths."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from biped_common import fastcdr, messages_ros
from biped_common.conversions import fill_odom, fill_wrench
from biped_sim.simulator import Simulator
from biped_sim.state_messages import STATE_TOPICS, state_messages


@pytest.fixture(scope='module')
def moving_sim() -> Simulator:
    sim = Simulator()
    for _ in range(30):   # off the symmetric standing state: every field non-trivial
        sim.advance(np.array([5.0, -3.0, 1.0, -2.0, 4.0, 0.5]))
    return sim


def test_order_and_keys(moving_sim):
    out = state_messages(moving_sim, 30_000_000)
    assert [key for key, _, _ in out] == list(STATE_TOPICS)   # /foot_contacts first


def same(msg, data: bytes) -> bool:
    """``msg`` is the message of the CDR bytes ``data`` (rclpy's own serialisation leaves its
    padding bytes undefined, so bytes are compared as messages)."""
    return deserialize_message(data, type(msg)) == msg


def test_rclpy_objects_are_the_fastcdr_messages(moving_sim):
    for _, kind, args in state_messages(moving_sim, 30_000_000):
        encode = getattr(fastcdr, f'encode_{kind}')
        assert same(messages_ros.BUILDERS[kind](*args), encode(*args)), kind
    assert same(messages_ros.clock(1_234_567_890), fastcdr.encode_clock(1_234_567_890))
    # and a difference shows
    _, kind, args = state_messages(moving_sim, 30_000_000)[1]
    assert not same(messages_ros.BUILDERS[kind](*args), fastcdr.encode_joint_state(1, *args[1:]))


def test_odometry_and_wrench_fields_are_the_conversions_ones(moving_sim):
    sim, ns = moving_sim, 30_000_000
    fields = {key: args for key, _, args in state_messages(sim, ns)}
    odom = fill_odom(Odometry(), ns, 'odom', 'base_link', sim.q[:3], sim.v[:3])
    assert same(odom, fastcdr.encode_odometry(*fields['odom']))
    fx, fz, my = sim.contact_reading().wrench['left']
    wrench = fill_wrench(WrenchStamped(), ns, 'l_sole', fx, fz, my)
    assert same(wrench, fastcdr.encode_wrench_stamped(*fields['left']))
