"""QoS profiles of the biped topics (docs/interfaces.md: reliable, keep-last 1000 unless noted).

Lockstep needs every state and every command delivered, so the publishers are reliable and so
are the nodes' subscriptions by default. On one host ``biped-walk --loop-qos best_effort`` (its
default) subscribes the loop best effort: lockstep has one sample per topic in flight, so
nothing overflows, and the reliability protocol (heartbeats, acknowledgements) cost 7-12 % of
the speed in 3 processes (docs/performance.md). Depth 1000 (1 s at 1 kHz) absorbs a burst while a
subscriber (the recorder) is busy: with 100, a loaded machine was seen to lose blocks of
samples to a slow reliable reader.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from biped_common.topics import RELIABILITY_CHOICES  # noqa: F401 (re-exported)

#: depth of the lockstep topics (states, commands, gait phase)
LOCKSTEP_DEPTH = 1000

#: every stamped state / command topic of the lockstep loop
LOCKSTEP_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=LOCKSTEP_DEPTH,
    durability=DurabilityPolicy.VOLATILE,
)


def loop_subscription_qos(reliability: str) -> QoSProfile:
    """QoS of a node's subscriptions to the loop topics for ``qos_reliability``.

    ``best_effort`` (for realtime mode over a lossy link): the reader takes what arrives, with
    no retransmission, so a lost sample is a missed deadline instead of a late one. It matches
    the reliable publishers, which stay reliable so that a reliable reader (a recorder on
    another host, say) still gets every sample.
    """
    if reliability == 'reliable':
        return LOCKSTEP_QOS
    if reliability != 'best_effort':
        raise ValueError(f'qos_reliability must be one of {RELIABILITY_CHOICES}, got '
                         f'{reliability!r}')
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                      depth=LOCKSTEP_DEPTH, durability=DurabilityPolicy.VOLATILE)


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

#: event topics (/heel_strike): rare, must not be lost; volatile like the loop topics (a
#: viewer joining mid-run sees the strikes from then on; the bag has them all)
EVENT_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    history=HistoryPolicy.KEEP_LAST,
    depth=LOCKSTEP_DEPTH,
    durability=DurabilityPolicy.VOLATILE,
)
