"""rclpy message objects from the arguments of :func:`biped_common.intra_ros.send`.

A node publishes through one path whatever its ``fast_cdr`` setting: ``send(pub, kind, ...)``
writes CDR bytes (:mod:`biped_common.fastcdr`), :func:`send_msg` with the same arguments fills
the rclpy message of that kind and lets rclpy serialise it (``fast_cdr: false``, the reference
the bytes are compared with). Uses rclpy message types.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from biped_common.conversions import fill_joint_state, set_stamp


def joint_state(ns: int, names: Sequence[str], position: Sequence[float] = (),
                velocity: Sequence[float] = (), effort: Sequence[float] = (),
                frame_id: str = '') -> JointState:
    msg = fill_joint_state(JointState(), ns, names, position, velocity, effort)
    msg.header.frame_id = frame_id
    return msg


def wrench_stamped(ns: int, frame_id: str, force: Sequence[float],
                   torque: Sequence[float]) -> WrenchStamped:
    msg = WrenchStamped()
    set_stamp(msg.header.stamp, ns)
    msg.header.frame_id = frame_id
    w = msg.wrench
    w.force.x, w.force.y, w.force.z = (float(a) for a in force)
    w.torque.x, w.torque.y, w.torque.z = (float(a) for a in torque)
    return msg


def odometry(ns: int, frame_id: str, child_frame_id: str, position: Sequence[float],
             orientation: Sequence[float], linear: Sequence[float],
             angular: Sequence[float]) -> Odometry:
    """nav_msgs/Odometry with zero covariances; orientation (x, y, z, w)."""
    msg = Odometry()
    set_stamp(msg.header.stamp, ns)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = (float(a) for a in position)
    o.x, o.y, o.z, o.w = (float(a) for a in orientation)
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = (float(a) for a in linear)
    ang.x, ang.y, ang.z = (float(a) for a in angular)
    return msg


def clock(ns: int) -> Clock:
    msg = Clock()
    set_stamp(msg.clock, ns)
    return msg


BUILDERS: dict[str, Callable[..., Any]] = {
    'joint_state': joint_state, 'wrench_stamped': wrench_stamped, 'odometry': odometry,
    'clock': clock}


def send_msg(pub: Any, kind: str, *args: Any, **kwargs: Any) -> None:
    """Publish the rclpy message ``kind`` built from ``args`` (those of ``fastcdr.encode_<kind>``)
    on ``pub``."""
    pub.publish(BUILDERS[kind](*args, **kwargs))
