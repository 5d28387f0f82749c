"""The wiring every biped node shares: wall-clock timers, a core's log lines, the status topic.

Each node's pure core (its ``supervisor.py``) decides; these helpers turn the core's outputs
into rclpy calls the same way in every node, so that the nodes differ only in what they say:

* :func:`wall_timer`: a timer on the steady wall clock (the watchdogs);
* :func:`log_event`, :func:`drain_events`: a core's ``(level, text)`` events as log lines;
* :class:`StatusPublisher`: a core's status report (level, message, stamp, key values) as the
  node's ``/…/status`` DiagnosticArray, one status named after the node;
* :func:`raw_input`: the ``on_bytes`` callback of a ``fast_cdr`` loop subscription;
* :func:`loop_publisher_counts`: the publishers :class:`biped_common.health.DuplicatePublishers`
  counts.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Protocol, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.timer import Timer

from biped_common import topics
from biped_common.conversions import MessageError, key_values, set_stamp
from biped_common.health import Level
from biped_common.qos_ros import STATUS_QOS


def wall_timer(node: Node, period_s: float, callback: Callable[[], None]) -> Timer:
    """``node.create_timer`` on the steady wall clock: with ``use_sim_time`` a ROS timer stops
    with the simulator's ``/clock``, and a watchdog has to run exactly when that stops."""
    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


def log_event(logger: Any, level: str | Level, text: str) -> None:
    """One log line at ``level``: 'info' or ``Level.OK`` as info, 'error' or ``Level.ERROR`` as
    error, anything else as a warning."""
    # one call site per severity: rclpy's logger refuses a call site whose severity changes
    if level == 'info' or level is Level.OK:
        logger.info(text)
    elif level == 'error' or level is Level.ERROR:
        logger.error(text)
    else:
        logger.warning(text)


def drain_events(logger: Any, events: list[tuple[str, str]]) -> None:
    """Log a core's ``(level, text)`` events in order, then empty the list."""
    for level, text in events:
        log_event(logger, level, text)
    events.clear()


class StatusReport(Protocol):
    """What a core's status dataclass carries (``SimStatus``, ``ControllerStatus``, ...)."""

    level: Level
    message: str
    stamp_ns: int
    values: Mapping[str, Any] | Sequence[tuple[str, Any]]


def status_array(name: str, status: StatusReport) -> DiagnosticArray:
    """``status`` as a DiagnosticArray stamped ``status.stamp_ns`` with one DiagnosticStatus
    (name and hardware_id ``name``; values rendered by :func:`~biped_common.conversions.
    key_values`: bools ``true``/``false``, floats by ``repr``)."""
    values = status.values
    items = list(values.items()) if isinstance(values, Mapping) else values
    msg = DiagnosticStatus(level=bytes((int(status.level),)), name=name,
                           message=status.message, hardware_id=name)
    msg.values = key_values(KeyValue, items)
    arr = DiagnosticArray(status=[msg])
    set_stamp(arr.header.stamp, status.stamp_ns)
    return arr


class StatusPublisher:
    """A node's health topic (reliable, transient local: :data:`~biped_common.qos_ros.
    STATUS_QOS`), its status named ``name`` (the node's name)."""

    def __init__(self, node: Node, topic: str, name: str) -> None:
        self.name = name
        self.publisher = node.create_publisher(DiagnosticArray, topic, STATUS_QOS)

    def publish(self, status: StatusReport) -> None:
        self.publisher.publish(status_array(self.name, status))


def raw_input(decode: Callable[[bytes], Any], on_msg: Callable[[Any], None],
              on_error: Callable[[bytes, MessageError], None]) -> Callable[[bytes], None]:
    """The ``on_bytes`` callback of a loop subscription taking CDR bytes (``fast_cdr``):
    ``decode`` them and hand the message to ``on_msg``; bytes that do not decode go to
    ``on_error(data, exc)`` (each core counts them its own way)."""
    def on_bytes(data: bytes) -> None:
        try:
            msg = decode(data)
        except MessageError as exc:
            on_error(data, exc)
            return
        on_msg(msg)
    return on_bytes


def loop_publisher_counts(node: Node) -> dict[str, int]:
    """Publishers of ``/joint_commands`` (``'command'``) and ``/joint_states`` (``'state'``) in
    the graph: one of each is the system, more is a collision (two controllers, two
    simulators on one ROS domain)."""
    return {'command': node.count_publishers(topics.JOINT_COMMANDS),
            'state': node.count_publishers(topics.JOINT_STATES)}
