"""Synthetic system-like traffic for testing and benchmarking the recorder and the player.

One tick of the lockstep loop publishes, all stamped with the tick's simulation time ``k * dt``:
``/clock`` first, ``/joint_states``, both foot wrenches, ``/gait_phase`` (and optionally the
other state topics). Message contents are a deterministic function of ``k`` (see
:func:`expected_position`) so a reader can check that what it got back is what was sent.
"""

from __future__ import annotations

import time
from collections import Counter

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

JOINTS = ('l_hip_pitch', 'l_knee_pitch', 'l_ankle_pitch',
          'r_hip_pitch', 'r_knee_pitch', 'r_ankle_pitch')
#: Topics of one tick in publishing order, with their types (the ``full`` set adds the rest).
BASIC = {
    '/clock': Clock,
    '/joint_states': JointState,
    '/l_foot/wrench': WrenchStamped,
    '/r_foot/wrench': WrenchStamped,
    '/gait_phase': DiagnosticArray,
}
FULL = {**BASIC, '/foot_contacts': JointState, '/ground_truth/odom': Odometry,
        '/joint_commands': JointState}


def stamp_of(k: int, dt_ns: int) -> Time:
    """Simulation time of tick ``k``; tick 0 is at ``dt`` (a zero stamp means "unset")."""
    sec, nsec = divmod((k + 1) * dt_ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def expected_position(k: int, joint: int) -> float:
    """``/joint_states`` position [rad] of ``joint`` at tick ``k`` (a recognisable pattern)."""
    return 1e-3 * k + joint


class TrafficNode(Node):
    """Publishes the messages of lockstep ticks on reliable keep-last publishers.

    ``depth`` is the writer history: at 1 kHz a depth of 100 leaves the reliable protocol only
    100 ms to repair a lost sample before the writer drops it (measured: occasional blocks of
    lost messages on a loaded 2-core machine); 1000 gives it a second.
    """

    def __init__(self, *, full: bool = False, dt_ns: int = 1_000_000, context=None,
                 name: str = 'biped_traffic', depth: int = 1000) -> None:
        super().__init__(name, context=context)
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        self.topics = FULL if full else BASIC
        self.pubs = {t: self.create_publisher(cls, t, qos) for t, cls in self.topics.items()}
        self.dt_ns = dt_ns
        self.sent: Counter[str] = Counter()

    def wait_for_subscribers(self, timeout_s: float = 10.0, count: int = 1) -> bool:
        """Block until every publisher is matched by ``count`` subscriptions (or timeout)."""
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            if all(p.get_subscription_count() >= count for p in self.pubs.values()):
                return True
            time.sleep(0.02)
        return False

    def publish_tick(self, k: int) -> None:
        """Publish every topic of tick ``k`` once, ``/clock`` first."""
        stamp = stamp_of(k, self.dt_ns)
        for topic in self.topics:
            self.pubs[topic].publish(self._message(topic, k, stamp))
            self.sent[topic] += 1

    def _message(self, topic: str, k: int, stamp: Time):
        cls = self.topics[topic]
        if cls is Clock:
            return Clock(clock=stamp)
        if cls is JointState:
            msg = JointState()
            msg.header.stamp = stamp
            msg.name = list(JOINTS)
            msg.position = [expected_position(k, i) for i in range(len(JOINTS))]
            msg.velocity = [0.1 * i for i in range(len(JOINTS))]
            msg.effort = [float(k % 7)] * len(JOINTS)
            return msg
        if cls is WrenchStamped:
            msg = WrenchStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = 'l_sole' if topic.startswith('/l_') else 'r_sole'
            msg.wrench.force.z = 100.0 + (k % 100)
            return msg
        if cls is Odometry:
            msg = Odometry()
            msg.header.stamp = stamp
            msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
            msg.pose.pose.position.x = 1e-4 * k
            return msg
        msg = DiagnosticArray()
        msg.header.stamp = stamp
        msg.status = [DiagnosticStatus(name=leg, message='swing',
                                       values=[KeyValue(key='tick', value=str(k))])
                      for leg in ('left_leg', 'right_leg')]
        return msg

    def run(self, ticks: int, rate_hz: float = 1000.0, start: int = 0) -> float:
        """Publish ``ticks`` ticks paced at ``rate_hz`` (0: as fast as possible); wall seconds."""
        t0 = time.perf_counter()
        period = 1.0 / rate_hz if rate_hz > 0 else 0.0
        for i in range(ticks):
            if period:
                delay = t0 + i * period - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            self.publish_tick(start + i)
        return time.perf_counter() - t0
