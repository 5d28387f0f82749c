"""Proposed node speed-ups (issue 6), applied as in-process patches so they can be measured.

``apply_fast_paths(nodes)`` changes, for this process only:

* every subscription of the three nodes to a JointState / WrenchStamped / Odometry /
  DiagnosticArray topic is created with ``raw=True`` and decoded by :mod:`biped_bringup.fastcdr`
  (only the fields the nodes read); ``/clock`` (the TimeSource) is left alone;
* the simulator publishes its six state messages as CDR bytes written by ``fastcdr`` instead of
  filling rclpy messages (whose setters check every element) and serializing them.

Topics, types, stamps and values stay the same: ``tests/test_composed.py`` checks a run with the
fast paths against a normal run message by message. The same changes, made in the node files
themselves, are the patches proposed to their owners (``docs/performance.md``).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

from biped_bringup import fastcdr


def _type_name(msg_type: type) -> str:
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def _raw_create_subscription(base: Callable) -> Callable:
    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        decode = fastcdr.DECODERS.get(_type_name(msg_type))
        if decode is None or kwargs.get('raw'):
            return base(self, msg_type, topic, callback, qos_profile, **kwargs)
        return base(self, msg_type, topic, lambda data: callback(decode(data)), qos_profile,
                    raw=True, **kwargs)
    return create_subscription


def _fast_publish_state(self: Any) -> None:
    """``SimNode._publish_state`` writing CDR bytes (same messages, same order)."""
    from biped_common import topics
    from biped_model.params import JOINT_NAMES
    ns = self.k * self.period_ns
    sim = self.sim
    q, v = sim.q, sim.v
    reading = sim.contact_reading()
    self._pub_clock.publish(fastcdr.encode_clock(ns))
    self._pub_joints.publish(fastcdr.encode_joint_state(
        ns, JOINT_NAMES, q[3:].tolist(), v[3:].tolist(), sim.applied_torque.tolist()))
    for leg in ('left', 'right'):
        fx, fz, my = reading.wrench[leg].tolist()
        self._pub_wrench[leg].publish(fastcdr.encode_wrench_stamped(
            ns, topics.SOLE_FRAME[leg], (fx, 0.0, fz), (0.0, my, 0.0)))
    self._pub_contacts.publish(fastcdr.encode_joint_state(
        ns, topics.CONTACT_POINT_NAMES, reading.compression.tolist(),
        reading.compression_rate.tolist(), reading.vertical_force.tolist()))
    x, z, theta = (float(a) for a in q[:3])
    vx, vz, w = (float(a) for a in v[:3])
    c, s = math.cos(theta), math.sin(theta)
    # conversions.fill_odom: pitch quaternion, twist rotated into base_link
    self._pub_odom.publish(fastcdr.encode_odometry(
        ns, topics.ODOM_FRAME, topics.BASE_FRAME, (x, 0.0, z),
        (0.0, math.sin(0.5 * theta), 0.0, math.cos(0.5 * theta)),
        (c * vx - s * vz, 0.0, s * vx + c * vz), (0.0, w, 0.0)))
    self._last_publish_wall = time.monotonic()


def apply_fast_paths(nodes: set[str]) -> None:
    """Patch the node classes of ``nodes`` (subset of sim, gait_phase, controller)."""
    from rclpy.node import Node
    base = Node.create_subscription
    if 'controller' in nodes:
        from biped_impedance_controller.controller_node import ControllerNode
        ControllerNode.create_subscription = _raw_create_subscription(base)
    if 'gait_phase' in nodes:
        from builtin_interfaces.msg import Time
        from biped_gait_phase.gait_phase_node import GaitPhaseNode
        decode = fastcdr.decode_joint_state

        def decode_with_time(data: bytes) -> Any:
            # the node copies header.stamp into /heel_strike: it must be a real Time
            msg = decode(data)
            st = msg.header.stamp
            msg.header.stamp = Time(sec=st.sec, nanosec=st.nanosec)
            return msg

        def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
            if _type_name(msg_type) != 'sensor_msgs/msg/JointState':
                return base(self, msg_type, topic, callback, qos_profile, **kwargs)
            return base(self, msg_type, topic, lambda data: callback(decode_with_time(data)),
                        qos_profile, raw=True, **kwargs)
        GaitPhaseNode.create_subscription = create_subscription
    if 'sim' in nodes:
        from biped_sim.sim_node import SimNode
        SimNode.create_subscription = _raw_create_subscription(base)
        SimNode._publish_state = _fast_publish_state
