"""Marker node: /joint_states + /ground_truth/odom + /foot_contacts -> /robot_markers.

A thin shell around :mod:`biped_analysis.markers`: the three inputs of one simulator step are
paired by header stamp, every ``publish_every``-th state becomes a visualization_msgs/MarkerArray
in frame ``odom`` stamped with the state's stamp (links, feet, pad-force arrows, ground), so
Foxglove and RViz show the robot live or while a bag is replayed (``biped-play``). It also
publishes ``/foot_heights`` (sensor_msgs/JointState over l_heel, l_toe, r_heel, r_toe: position =
height of the rigid sole point above the ground [m], effort = vertical pad force [N]) at the same
rate, for plots. Parameters: :mod:`biped_analysis.markers_params`.

Subscriptions are best effort: a viewer must never hold back the lockstep loop, and a lost sample
only skips one drawing.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from biped_analysis.markers import (MarkerParams, MarkerSpec, StatePairer, foot_point_heights,
                                    robot_markers)
from biped_analysis.markers_params import NODE_NAME, PARAM_SPECS, build_params
from biped_common import topics
from biped_common.conversions import (STATE_LIMITS, MessageError, checked_stamp_ns,
                                      checked_values, fill_joint_state, foot_contact_arrays,
                                      joint_state_arrays, odom_planar, stamp_to_ns)
from biped_common.main_ros import run_node
from biped_common.params_ros import declare_parameters, default_use_sim_time

INPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                       history=HistoryPolicy.KEEP_LAST, depth=50,
                       durability=DurabilityPolicy.VOLATILE)
OUTPUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST, depth=10,
                        durability=DurabilityPolicy.VOLATILE)
_KIND = {'line_strip': Marker.LINE_STRIP, 'sphere_list': Marker.SPHERE_LIST,
         'arrow': Marker.ARROW}


def spec_to_marker(spec: MarkerSpec, header: Any) -> Marker:
    """One :class:`MarkerSpec` as a visualization_msgs/Marker (lifetime 0: until replaced)."""
    m = Marker()
    m.header = header
    m.ns = spec.ns
    m.id = spec.id
    m.type = _KIND[spec.kind]
    m.action = Marker.DELETE if spec.delete else Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in spec.scale)
    m.color = ColorRGBA(r=spec.rgba[0], g=spec.rgba[1], b=spec.rgba[2], a=spec.rgba[3])
    m.points = [Point(x=p[0], y=p[1], z=p[2]) for p in spec.points]
    m.colors = [ColorRGBA(r=c[0], g=c[1], b=c[2], a=c[3]) for c in spec.colors]
    m.lifetime = Duration()
    m.frame_locked = False
    return m


class MarkersNode(Node):
    """ROS shell of :func:`biped_analysis.markers.robot_markers`."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        default_use_sim_time(self, True)
        values = declare_parameters(self, PARAM_SPECS)
        self.params: MarkerParams = build_params(values)
        from biped_model.dynamics import BipedModel
        from biped_model.params import JOINT_NAMES
        self._model = BipedModel()
        self._joint_names = JOINT_NAMES
        self._pairer = StatePairer(
            (topics.JOINT_STATES, topics.GROUND_TRUTH_ODOM, topics.FOOT_CONTACTS),
            self.params.publish_every)
        self._pub = self.create_publisher(MarkerArray, topics.ROBOT_MARKERS, OUTPUT_QOS)
        self._pub_heights = self.create_publisher(JointState, topics.FOOT_HEIGHTS, OUTPUT_QOS)
        for topic, mtype in ((topics.JOINT_STATES, JointState),
                             (topics.GROUND_TRUTH_ODOM, Odometry),
                             (topics.FOOT_CONTACTS, JointState)):
            self.create_subscription(mtype, topic, self._callback(topic), INPUT_QOS)
        self.get_logger().info(f'markers on {topics.ROBOT_MARKERS}: one per '
                               f'{self.params.publish_every} states')

    def _callback(self, topic: str):
        def on_msg(msg: Any) -> None:
            try:
                stamp = checked_stamp_ns(msg.header.stamp)
            except MessageError as exc:
                self.get_logger().warning(f'{topic} ignored: {exc}', throttle_duration_sec=1.0)
                return
            state = self._pairer.offer(topic, stamp, msg)
            if state is not None:
                self._publish(state)
        return on_msg

    def _publish(self, state: dict[str, Any]) -> None:
        joints_msg = state[topics.JOINT_STATES]
        try:
            joints = joint_state_arrays(joints_msg, self._joint_names)[0]
            pose, _vel = odom_planar(state[topics.GROUND_TRUTH_ODOM])
            comp, _rate, force = foot_contact_arrays(state[topics.FOOT_CONTACTS])
            # the controller's bounds: a marker at NaN or 1e308 draws nothing useful, and the
            # kinematics' trigonometry fails on it (math domain error took the node down)
            q = checked_values('pose and joints', np.concatenate([pose, joints]),
                               len(pose) + len(joints), STATE_LIMITS['position'])
            checked_values('pad compressions', comp, len(comp), STATE_LIMITS['position'])
            checked_values('pad forces', force, len(force), STATE_LIMITS['wrench'])
        except (KeyError, IndexError, ValueError) as exc:
            self.get_logger().warning(f'state ignored: {exc}', throttle_duration_sec=1.0)
            return
        points = self._model.joint_positions(q)
        # the ground goes with every array (a few points): a viewer seeking in a bag has it
        specs = robot_markers(points, force, comp, self.params)
        header = joints_msg.header
        header.frame_id = topics.ODOM_FRAME
        arr = MarkerArray()
        arr.markers = [spec_to_marker(s, header) for s in specs]
        self._pub.publish(arr)
        heights = foot_point_heights(points, self.params.ground_steps)
        msg = fill_joint_state(JointState(), stamp_to_ns(header.stamp), topics.CONTACT_POINT_NAMES,
                               position=heights, effort=force)
        msg.header.frame_id = topics.ODOM_FRAME
        self._pub_heights.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``biped_markers_node``."""
    return run_node(MarkersNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
