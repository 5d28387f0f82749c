"""Intra-process delivery (biped_common.intra_ros) and the stamp-driven sim clock, in process.

The behavioural check of the composed system (same recorded messages with and without the
shortcut, and as three processes) is tests/system/test_composed.py; these pin the mechanics:
routing, message forms, queue order, reader counts, and that nothing is delivered twice.
"""

from __future__ import annotations

import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from biped_common import fastcdr
from biped_common import intra_ros as intra
from biped_common.qos_ros import LOCKSTEP_QOS
from biped_common.stamp_clock_ros import StampClock


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes: list[Node] = []
    yield ctx, nodes
    intra.disable()
    for n in nodes:
        n.destroy_node()
    rclpy.shutdown(context=ctx)


def _node(ctx_nodes, name: str) -> Node:
    ctx, nodes = ctx_nodes
    node = Node(name, context=ctx)
    nodes.append(node)
    return node


def test_without_enable_the_helpers_are_plain_rclpy(context):
    node = _node(context, 'plain')
    pub = intra.create_loop_publisher(node, JointState, '/t_plain', LOCKSTEP_QOS)
    intra.create_loop_subscription(node, JointState, '/t_plain', lambda m: None, LOCKSTEP_QOS)
    assert node.count_subscribers('/t_plain') == 1      # a real DDS subscription
    assert pub.get_subscription_count() in (0, 1)       # DDS only (matching is asynchronous)
    pub.publish(fastcdr.encode_joint_state(5, ['a'], [1.0]))   # no queue to fill


def test_local_topics_go_intra_in_publication_order_in_both_message_forms(context):
    bus = intra.enable()
    a, b = _node(context, 'pub_node'), _node(context, 'sub_node')
    got: list[tuple[str, object]] = []
    intra.create_loop_subscription(b, JointState, '/t_loop', lambda m: got.append(('value', m)),
                                   LOCKSTEP_QOS, on_bytes=lambda d: got.append(('raw', d)))
    intra.create_loop_subscription(b, JointState, '/t_loop', lambda m: got.append(('msg', m)),
                                   LOCKSTEP_QOS)
    intra.create_loop_subscription(b, JointState, '/t_remote', lambda m: None, LOCKSTEP_QOS)
    pub = intra.create_loop_publisher(a, JointState, '/t_loop', LOCKSTEP_QOS)
    assert bus.connect() == {'/t_loop': 'intra', '/t_remote': 'dds'}
    # only the topic nobody in this process publishes has a DDS subscription
    assert b.count_subscribers('/t_loop') == 0 and b.count_subscribers('/t_remote') == 1
    assert pub.get_subscription_count() == 2
    assert intra.subscriber_count(b, '/t_loop') == 2

    data = fastcdr.encode_joint_state(7, ['j'], [0.5])
    msg = JointState(name=['k'], position=[2.0])
    msg.header.stamp.nanosec = 8
    pub.publish(data)
    pub.publish(msg)
    assert got == []                       # queued, not called inside publish()
    assert bus.drain(limit=3) == 3 and bus.drain() == 1 and bus.drain() == 0
    kinds = [k for k, _ in got]
    assert kinds == ['raw', 'msg', 'raw', 'msg']
    assert got[0][1] == data                                     # the very bytes
    assert got[1][1].name == ['j'] and list(got[1][1].position) == [0.5]
    assert got[2][1] == intra.cdr_bytes(msg)                     # what DDS would carry
    assert got[3][1] is not msg and got[3][1].name == ['k']      # a copy, never the object
    assert got[3][1].header.stamp.nanosec == 8


def test_a_loop_subscription_after_connect_is_an_error(context):
    bus = intra.enable()
    node = _node(context, 'late')
    bus.connect()
    with pytest.raises(RuntimeError, match='/t_late'):
        intra.create_loop_subscription(node, JointState, '/t_late', lambda m: None,
                                       LOCKSTEP_QOS)


def test_stamp_clock_replaces_the_clock_subscription(context):
    node = _node(context, 'timed')
    node.set_parameters([Parameter('use_sim_time', value=True)])
    assert node.count_subscribers('/clock') == 1        # rclpy's TimeSource
    clock = StampClock(node)
    assert clock.dropped_clock_subscription and node.count_subscribers('/clock') == 0
    clock.advance(1_234_000_000)
    assert node.get_clock().now().nanoseconds == 1_234_000_000
    clock.advance(0)                                    # a restarted run goes back
    assert node.get_clock().now().nanoseconds == 0
    node.set_parameters([Parameter('use_sim_time', value=False)])
    clock.advance(5_000_000_000)                        # wall time now: left alone
    assert node.get_clock().now().nanoseconds > 1_600_000_000 * 10**9


def test_a_light_message_goes_to_the_subscriptions_that_take_one(context):
    bus = intra.enable()
    a, b = _node(context, 'sender'), _node(context, 'receiver')
    values, raws = [], []
    intra.create_loop_subscription(b, JointState, '/t_value', values.append, LOCKSTEP_QOS,
                                   on_bytes=raws.append)
    pub = intra.create_loop_publisher(a, JointState, '/t_value', LOCKSTEP_QOS)
    plain = intra.create_loop_publisher(a, JointState, '/t_nobody', LOCKSTEP_QOS)
    bus.connect()
    assert pub.local and not plain.local
    intra.send(pub, 'joint_state', 9, ['j'], [1.5])
    pub.publish(fastcdr.encode_joint_state(10, ['j'], [2.5]))     # bytes only
    bus.drain()
    assert values == [fastcdr.make_joint_state(9, ['j'], [1.5])]
    assert raws == [fastcdr.encode_joint_state(10, ['j'], [2.5])]


def test_what_is_published_before_connect_is_delivered_by_it(context):
    # the simulator publishes state 0 from its constructor, before the runner connects
    bus = intra.enable()
    a, b = _node(context, 'early_pub'), _node(context, 'early_sub')
    got = []
    intra.create_loop_subscription(b, JointState, '/t_early', lambda m: None, LOCKSTEP_QOS,
                                   on_bytes=got.append)
    pub = intra.create_loop_publisher(a, JointState, '/t_early', LOCKSTEP_QOS)
    data = fastcdr.encode_joint_state(0, ['j'], [0.0])
    pub.publish(data)
    assert not bus.queue
    bus.connect()
    bus.drain()
    assert got == [data]


def test_taps_get_exact_cdr_bytes_of_bytes_and_of_messages(context):
    """A tap (the recorder of a composed process) gets what a DDS reader would: the published
    bytes, or exact CDR for a message object (rclpy's serialize_message pads a JointState)."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    bus = intra.enable()
    node = _node(context, 'tapped')
    pub = intra.create_loop_publisher(node, JointState, '/t_tap', LOCKSTEP_QOS)
    got: list[bytes] = []
    bus.tap('/t_tap', got.append)
    bus.connect()
    assert pub.get_subscription_count() >= 1 and not pub.local   # a reader, but no queue
    data = fastcdr.encode_joint_state(4, ['j'], [1.0])
    pub.publish(data)
    msg = JointState(name=['l_hip_pitch', 'r_knee_pitch'], effort=[1.0, -2.0])
    msg.header.stamp.sec = 2
    pub.publish(msg)
    assert got[0] is data and not bus.queue
    decoded = store.deserialize_cdr(got[1], 'sensor_msgs/msg/JointState')  # size checked
    assert list(decoded.name) == msg.name and list(decoded.effort) == [1.0, -2.0]
    assert decoded.header.stamp.sec == 2
    assert intra.cdr_bytes(msg) == got[1]
