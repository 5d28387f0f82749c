"""QoS profiles of the biped topics (docs/interfaces.md: reliable, keep-last 100 unless noted).

Lockstep needs every state and every command delivered: best-effort (sensor-data QoS) would drop
samples silently and a best-effort subscriber would not even connect to a reliable publisher's
peer expectations. Depth 1000 (1 s at 1 kHz) absorbs a burst while a subscriber (the
recorder) is busy: with 100, a loaded machine was seen to lose blocks of samples to a slow
reliable reader.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: depth of the lockstep topics (states, commands, gait phase)
LOCKSTEP_DEPTH = 1000

#: every stamped state / command topic of the lockstep loop
LOCKSTEP_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=LOCKSTEP_DEPTH,
    durability=DurabilityPolicy.VOLATILE,
)

#: /clock: reliable like the rest (rclpy's own time source subscribes best effort, which is
#: compatible with a reliable publisher)
CLOCK_QOS = LOCKSTEP_QOS

#: health topics (/sim/status, /controller/status): a late subscriber gets the latest report
STATUS_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: event topics (/heel_strike): rare, must not be lost, late joiners get recent ones
EVENT_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=LOCKSTEP_DEPTH,
    durability=DurabilityPolicy.VOLATILE,
)
