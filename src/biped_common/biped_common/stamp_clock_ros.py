"""Simulation time for a loop node from its input stamps instead of a ``/clock`` subscription.

With ``use_sim_time: true`` rclpy's TimeSource subscribes ``/clock`` in every node: at 1 kHz
that is one more DDS delivery, executor event and Python callback per tick in the gait-phase
node and in the controller, whose every input already carries the simulation time in its
``header.stamp`` (the simulator stamps state k with t_k and publishes ``/clock`` t_k with it).
:class:`StampClock` drops that subscription and sets the node's ROS clock from those stamps, so
``node.get_clock().now()`` still reads simulation time and ``use_sim_time`` keeps its meaning.
The simulator still publishes ``/clock`` for every other node (recorder, RViz, markers).
"""

from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time

_ROS_TIME = ClockType.ROS_TIME


class StampClock:
    """The node's sim-time clock, advanced by :meth:`advance` with each new input stamp."""

    def __init__(self, node: Node) -> None:
        self._clock = node.get_clock()
        self._last_ns = -1
        # rclpy has no public handle on the node's TimeSource; its /clock subscription is the
        # only thing dropped here (a later use_sim_time change re-creates it, harmlessly).
        source = getattr(node, '_time_source', None)
        sub = getattr(source, '_clock_sub', None)
        if sub is not None:
            node.destroy_subscription(sub)
            source._clock_sub = None
        self.dropped_clock_subscription = sub is not None
        self.active = bool(self._clock.ros_time_is_active)
        node.add_on_set_parameters_callback(self._on_parameters)

    def _on_parameters(self, params: list[Parameter]) -> SetParametersResult:
        # TimeSource validates use_sim_time in its own callback; only follow the value here
        for p in params:
            if p.name == 'use_sim_time' and p.type_ == Parameter.Type.BOOL:
                self.active = bool(p.value)
        return SetParametersResult(successful=True)

    def advance(self, stamp_ns: int) -> None:
        """Set the clock to ``stamp_ns`` [ns] (any change: a restarted run goes back to 0)."""
        if stamp_ns == self._last_ns or not self.active:
            return
        self._last_ns = stamp_ns
        self._clock.set_ros_time_override(Time(nanoseconds=stamp_ns, clock_type=_ROS_TIME))
