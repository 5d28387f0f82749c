"""Intra-process delivery of the lockstep topics between nodes composed in one process.

rclcpp's intra-process communication hands a message from a publisher to the subscriptions of
the same process without the middleware, while subscribers in other processes still get it
over DDS. rclpy has no such thing: with the three nodes composed on one executor (``biped-system``)
every state, phase and command still went through Fast DDS, the rmw take and an executor event,
about 0.4 ms of the 0.55 ms tick (benchmarks/RESULTS_pipeline.md). This module is that shortcut
for the loop topics, and only for them:

- :func:`create_loop_publisher` returns a :class:`LoopPublisher`: it always publishes on DDS
  (a recorder or any other process sees exactly the same traffic) and, when intra-process
  delivery is on, also queues the message for the process' own subscriptions of that topic.
- :func:`create_loop_subscription` subscribes over DDS, unless intra-process delivery is on:
  then the subscription is held until :meth:`IntraProcess.connect`, which feeds it from the
  queue when a node of this process publishes the topic, and over DDS otherwise (for example
  ``biped-system --nodes sim,controller`` with the gait-phase node in another process).
- The composed runner drains the queue (:meth:`IntraProcess.drain`) between executor turns, so a
  callback never runs inside another one's publish: the lockstep ring stays a loop, not a
  recursion.

Without :func:`enable` (every node in its own process) both helpers are plain rclpy calls.
Like rclcpp's, the shortcut hands over messages, not bytes: a publisher that gives the light
message of its CDR bytes (``fastcdr.make_*``, what ``fastcdr.decode_*`` would return) has it
delivered as is, as a message, to the subscriptions on the bytes path (``on_bytes``; the
nodes' ``fast_cdr`` default), so nothing is decoded. Otherwise a subscriber on the bytes path
gets the CDR bytes, and one on messages a fresh deserialized message, never the publisher's
own object (publishers reuse theirs).
"""

from __future__ import annotations

from collections import defaultdict, deque
from typing import Any, Callable

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from biped_common import fastcdr

Callback = Callable[[Any], None]

_active: 'IntraProcess | None' = None


class _Subscription:
    """A held subscription: node, type, topic, callback, QoS, raw, on_value."""

    __slots__ = ('node', 'msg_type', 'topic', 'callback', 'qos', 'raw', 'on_value')

    def __init__(self, node: Node, msg_type: Any, topic: str, callback: Callback,
                 qos: QoSProfile, raw: bool, on_value: Callback | None) -> None:
        self.node, self.msg_type, self.topic = node, msg_type, topic
        self.callback, self.qos, self.raw, self.on_value = callback, qos, raw, on_value


class IntraProcess:
    """The process' intra-process delivery: published topics, subscriptions, pending messages.

    ``queue`` holds ``(callback, message)`` pairs in publication order; :meth:`drain` runs them.
    """

    def __init__(self) -> None:
        self.published: set[str] = set()
        self.held: list[_Subscription] = []
        self.subscribers: dict[str, list[_Subscription]] = defaultdict(list)
        self.queue: deque[tuple[Callback, Any]] = deque()
        #: topic -> callbacks taking the CDR bytes of every message, at publication (recorder)
        self.taps: dict[str, list[Callback]] = defaultdict(list)
        self.connected = False
        # published while the nodes were still being created (the simulator sends state 0 from
        # its constructor): delivered by connect(), as DDS would once the readers match
        self._early: list[tuple[str, Any, Any, Any]] = []

    def connect(self) -> dict[str, str]:
        """Route every held subscription: intra-process when a node of this process publishes
        its topic, DDS otherwise. Returns {topic: 'intra' | 'dds'} for the log."""
        routes: dict[str, str] = {}
        for sub in self.held:
            if sub.topic in self.published:
                self.subscribers[sub.topic].append(sub)
                routes[sub.topic] = 'intra'
            else:
                sub.node.create_subscription(sub.msg_type, sub.topic, sub.callback, sub.qos,
                                             raw=sub.raw)
                routes.setdefault(sub.topic, 'dds')
        self.held.clear()
        self.connected = True
        early, self._early = self._early, []
        for args in early:
            self.deliver(*args)
        return routes

    def deliver(self, topic: str, msg_type: Any, data: Any, value: Any = None) -> None:
        """Queue ``data`` (CDR bytes or a message) for this process' subscribers of ``topic``;
        ``value``, the light message of those bytes (:mod:`biped_common.fastcdr` ``make_*``),
        goes instead to the subscribers that take one."""
        if not self.connected:
            self._early.append((topic, msg_type, data, value))
            return
        raw_bytes = data if isinstance(data, (bytes, bytearray)) else None
        taps = self.taps.get(topic)
        if taps:
            if raw_bytes is None:
                raw_bytes = cdr_bytes(data)
            for tap in taps:
                tap(raw_bytes)
        subs = self.subscribers.get(topic)
        if not subs:
            return
        for sub in subs:
            if value is not None and sub.on_value is not None:
                self.queue.append((sub.on_value, value))
                continue
            if raw_bytes is None:
                raw_bytes = cdr_bytes(data)
            self.queue.append((sub.callback, raw_bytes if sub.raw
                               else deserialize_message(raw_bytes, msg_type)))

    def drain(self, limit: int = 64) -> int:
        """Run up to ``limit`` queued callbacks (they may queue more); returns how many ran."""
        q = self.queue
        n = 0
        while q and n < limit:
            callback, data = q.popleft()
            callback(data)
            n += 1
        return n

    def tap(self, topic: str, callback: Callback) -> None:
        """Hand ``callback`` the CDR bytes of every message a node of this process publishes on
        ``topic``, when it is published (a recorder in the process: no DDS reader, no queue)."""
        self.taps[topic].append(callback)

    def intra_count(self, topic: str) -> int:
        """Subscriptions of this process fed intra-process on ``topic``."""
        return len(self.subscribers.get(topic, ()))

    def reader_count(self, topic: str) -> int:
        """Intra-process readers of ``topic``: subscriptions and taps."""
        return len(self.subscribers.get(topic, ())) + len(self.taps.get(topic, ()))


def cdr_bytes(msg: Any) -> bytes:
    """The CDR bytes a DDS reader would get for the rclpy message ``msg``.

    ``rclpy.serialization.serialize_message`` returns a sensor_msgs/JointState with trailing
    bytes past its end (seen: 8 for 6 names and efforts; rosbags then rejects the message as
    "CDR message size mismatch"), so JointState is written by :func:`fastcdr.encode_joint_state`
    (the same bytes, padding zeroed); every other type by ``serialize_message``.
    """
    if isinstance(msg, JointState):
        st = msg.header.stamp
        return fastcdr.encode_joint_state(
            st.sec * 1_000_000_000 + st.nanosec, list(msg.name), list(msg.position),
            list(msg.velocity), list(msg.effort), msg.header.frame_id)
    return serialize_message(msg)


def enable() -> IntraProcess:
    """Turn intra-process delivery on for the nodes created from now on (composed runner)."""
    global _active
    _active = IntraProcess()
    return _active


def disable() -> None:
    """Back to plain DDS for nodes created from now on."""
    global _active
    _active = None


class LoopPublisher:
    """A publisher of a loop topic: DDS always, plus this process' own subscribers.

    Offers what the nodes use of rclpy's Publisher; ``dds`` is the rclpy publisher itself.
    """

    __slots__ = ('dds', 'topic', 'msg_type', '_intra')

    def __init__(self, dds: Any, topic: str, msg_type: Any,
                 intra: IntraProcess | None) -> None:
        self.dds, self.topic, self.msg_type, self._intra = dds, topic, msg_type, intra

    def publish(self, data: Any, value: Any = None) -> None:
        """Publish ``data`` (a message or its CDR bytes) on DDS and to intra subscribers.

        ``value``: the light message of ``data`` (``fastcdr.make_*``), for the subscribers of
        this process that take one (no decoding); build it only when :attr:`local` is true.
        """
        self.dds.publish(data)
        if self._intra is not None:
            self._intra.deliver(self.topic, self.msg_type, data, value)

    @property
    def local(self) -> bool:
        """True when a subscription of this process is fed intra-process."""
        return self._intra is not None and self._intra.intra_count(self.topic) > 0

    def get_subscription_count(self) -> int:
        """Matched DDS readers plus intra-process readers (subscriptions, taps)."""
        extra = self._intra.reader_count(self.topic) if self._intra is not None else 0
        return self.dds.get_subscription_count() + extra

    @property
    def topic_name(self) -> str:
        return self.dds.topic_name

    def wait_for_all_acked(self, timeout: Any) -> bool:
        return self.dds.wait_for_all_acked(timeout)


def create_loop_publisher(node: Node, msg_type: Any, topic: str,
                          qos: QoSProfile) -> LoopPublisher:
    """``node.create_publisher`` for a loop topic, intra-process capable (see the module)."""
    if _active is not None:
        _active.published.add(topic)
    return LoopPublisher(node.create_publisher(msg_type, topic, qos), topic, msg_type, _active)


def create_loop_subscription(node: Node, msg_type: Any, topic: str, on_msg: Callback,
                             qos: QoSProfile, on_bytes: Callback | None = None) -> None:
    """``node.create_subscription`` for a loop topic, intra-process capable (see the module).

    ``on_msg`` takes a message. ``on_bytes`` (the nodes' ``fast_cdr`` path): the subscription
    takes CDR bytes (rclpy's ``raw=True``) and hands them to ``on_bytes``, except that a light
    message (``fastcdr.decode_*`` form) from an intra-process publisher goes to ``on_msg``.
    """
    raw = on_bytes is not None
    callback = on_bytes if raw else on_msg
    if _active is None:
        node.create_subscription(msg_type, topic, callback, qos, raw=raw)
        return
    if _active.connected:
        raise RuntimeError(f'loop subscription to {topic} created after IntraProcess.connect()')
    _active.held.append(_Subscription(node, msg_type, topic, callback, qos, raw,
                                      on_msg if raw else None))


def subscriber_count(node: Node, topic: str) -> int:
    """Subscribers of ``topic`` in the graph plus this process' intra-process readers."""
    extra = _active.reader_count(topic) if _active is not None else 0
    return node.count_subscribers(topic) + extra


def active() -> IntraProcess | None:
    """The process' intra-process delivery, if :func:`enable` turned it on."""
    return _active


def send(pub: LoopPublisher, kind: str, *args: Any, **kwargs: Any) -> None:
    """Publish ``fastcdr.encode_<kind>(*args, **kwargs)`` on ``pub``, with the light message
    ``fastcdr.make_<kind>(*args, **kwargs)`` when a subscriber of this process takes it."""
    encode, make = _CODECS[kind]
    pub.publish(encode(*args, **kwargs), make(*args, **kwargs) if pub.local else None)


_CODECS = {kind: (getattr(fastcdr, f'encode_{kind}'), getattr(fastcdr, f'make_{kind}'))
           for kind in ('joint_state', 'wrench_stamped', 'odometry', 'diagnostic_array')}
