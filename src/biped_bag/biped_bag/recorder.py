"""``biped-record``: record the system's topics to a rosbag2 MCAP bag (sim-time stamps).

Thin rclpy node over :mod:`biped_bag.bagio`: it discovers topics (polling the graph, so
topics that appear later are recorded too), subscribes to each with ``raw=True`` and writes the
serialized bytes unchanged. Log time of a message = its ``header.stamp`` if the type starts with
a ``std_msgs/Header``, the clock value for ``rosgraph_msgs/Clock``, else the latest ``/clock``.

The readers are polled, not dispatched: every ``--poll-period`` a timer takes what each DDS
reader holds and writes the batch in publication order (the publishers' source timestamps).
A callback per message woke the recorder's executor thread for each of the 8-11 messages of a
1 kHz tick; on a VM every such wake-up costs the publisher a cross-CPU interrupt. The readers'
queues (``--depth``, 1 s at 1 kHz) hold far more than one period. In a composed process the
topics taken intra-process are written at publication and the others at the next poll, so a
message without a stamp among the latter would get a later ``/clock``; every topic of the
system has a stamp.

SIGINT/SIGTERM: stop subscribing new topics, drain what DDS still holds, close the bag (summary
+ metadata.yaml) and write the stats. SIGKILL: every chunk closed so far is on disk (chunks are
closed at ``--chunk-size`` bytes or every ``--chunk-interval`` seconds, then fsync'ed); rebuild
the bag with ``biped-bag-recover``. A write that fails (a full disk, a file size limit) stops
the recording: the bag keeps every complete chunk, the stats say ``write_error``, one line says
``disk full after t = X s; the bag holds 0..X s`` and the exit code is 3
(:data:`~biped_common.cli.EXIT_WRITE_FAILED`).
"""

from __future__ import annotations

import argparse
import errno
import json
import re
import signal
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from operator import itemgetter
from pathlib import Path
from typing import Any

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from biped_common.dds import use_fastdds_profiles
from biped_common.main_ros import argv_without_ros_args

from . import bagio
from biped_common.cli import (
    EXIT_WRITE_FAILED, MAX_WAIT_S, MIN_PERIOD_S, QOS_DEPTH_MAX, description, dir_location_error,
    file_location_error, finite_float, range_error, regex, topic_name,
)
from .seq_gaps import SequenceGaps

#: default ``--poll-period`` [s]: 10 ticks of the 1 kHz loop in a batch, 1 % of a queue
POLL_PERIOD_S = 0.01
#: largest ``--poll-period`` [s]: a tenth of what the default queues hold at 1 kHz
MAX_POLL_PERIOD_S = 0.1
#: ``--reliability``: auto = as the publishers offer (reliable unless one offers best effort)
RELIABILITY_CHOICES = ('auto', 'best_effort')
#: the fastest topic rate the queue-depth warning assumes (the lockstep loop) [Hz]
FASTEST_TOPIC_HZ = 1000.0

#: ROS infrastructure topics left out unless asked for (not the system's data).
DEFAULT_EXCLUDE = r'^/(rosout|parameter_events)$'


def qos_to_bag(profile: QoSProfile) -> bagio.Qos:
    """rclpy QoS (as offered by a discovered publisher) -> rosbags QoS for metadata.yaml."""
    return bagio.make_qos(
        history=int(profile.history), depth=int(profile.depth),
        reliability=int(profile.reliability), durability=int(profile.durability),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=int(profile.liveliness),
        liveliness_lease_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


class _LocalTap:
    """Stands for a subscription where the recorder taps an intra-process publisher."""

    @staticmethod
    def get_publisher_count() -> int:
        return 1


@dataclass(frozen=True)
class _PolledTopic:
    """One recorded topic read over DDS by :meth:`Recorder.poll`."""

    topic: str
    source: str          #: :func:`bagio.stamp_source` of its type
    sub: Any             #: rclpy Subscription (raw) on the recorder's readers node


def _never_called(_msg: Any) -> None:
    """Callback of the polled subscriptions: their node is never spun."""


class Recorder(Node):
    """Subscribe to topics as they appear and write every message to a :class:`BagWriter`.

    ``intra``: in a composed process (``biped-system --record``), the loop topics its nodes
    publish are taken at publication from :class:`biped_common.intra_ros.IntraProcess` (the
    same CDR bytes, no DDS reader); every other topic is subscribed over DDS as usual.
    """

    def __init__(self, args: argparse.Namespace, out: Path, intra: Any = None) -> None:
        super().__init__('biped_recorder')
        self._args = args
        self._intra = intra
        self._requested = set(args.topics or ())
        self._exclude = re.compile(args.exclude) if args.exclude else None
        # The DDS readers live on a node no executor spins (rclpy dispatches every subscription
        # of a spun node); the poll timer takes their messages. No global arguments: a
        # `__node:=` remap meant for the recorder must not give both nodes one name. Created
        # before the bag, so that a failure here leaves no bag behind.
        self._readers = Node(f'{self.get_name()}_readers', context=self.context,
                             use_global_arguments=False, start_parameter_services=False,
                             enable_rosout=False)
        self._polled: list[_PolledTopic] = []
        try:
            self.writer = bagio.BagWriter(out, chunk_bytes=args.chunk_size,
                                          compress=args.compress)
        except OSError as err:   # e.g. mkdir under /proc: no bag was created
            self._readers.destroy_node()
            raise bagio.BagError(f'{out}: {err.strerror or err}') from None
        self._stamper = bagio.SimTimeStamper()
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self.stopping = False
        self.received = 0
        self.lost: dict[str, int] = {}  # messages DDS knows it lost (rmw message_lost event)
        #: messages the readers never got, from the writers' sequence numbers (also those a
        #: keep-last queue dropped because they were taken too late, which DDS does not report)
        self.gaps = SequenceGaps()
        self._gaps_warned: dict[str, int] = {}
        self._gaps_warn_wall = -1.0
        self.done = Future()
        #: one-line reason the recording failed at run time (the bag is still closed properly,
        #: unless :attr:`write_error`)
        self.error: str | None = None
        #: the bag could not be written to the end: it holds the chunks before this failure
        self.write_error: bagio.BagWriteError | None = None
        self._ready_written = False
        self._t_start = time.monotonic()
        try:
            self._discover()
            self.create_timer(args.discovery_interval, self._discover)
            self.create_timer(args.poll_period, self.poll)
            self.create_timer(args.chunk_interval, self._close_chunk)
            self.create_timer(0.05, self._check_stop)
        except BaseException:
            # The bag exists already: close it (summary + metadata.yaml) rather than leave a
            # 43-byte file that nothing can read and that blocks reusing its name.
            self.writer.close()
            self._destroy_readers()
            raise
        self.get_logger().info(f'recording to {out}')

    def _wanted(self, topic: str) -> bool:
        if self._requested:
            return topic in self._requested
        return not (self._exclude and self._exclude.search(topic))

    def _discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher now (called periodically)."""
        if self.stopping:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped or not self._wanted(topic):
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue  # only subscribers so far: nothing to record, look again later
            self._subscribe(topic, types, pubs)
        self._maybe_ready()

    def _subscribe(self, topic: str, types: list[str], pubs: list[Any]) -> None:
        msgtype = types[0]
        if len(types) > 1:
            self.get_logger().warning(f'{topic} has types {types}: recording {msgtype}')
        if not self.writer.knows_type(msgtype):
            self.get_logger().warning(
                f'skipping {topic}: type {msgtype} is unknown to the rosbags Jazzy typestore')
            self._skipped.add(topic)
            return
        offered = [p.qos_profile for p in pubs]
        self.writer.add_topic(topic, msgtype, [qos_to_bag(q) for q in offered])
        rel, dur = bagio.playback_qos(qos_to_bag(q) for q in offered)
        if self._args.reliability == 'best_effort' and dur != 'transient_local':
            # latched topics stay reliable: their history arrives as guaranteed (and is rare)
            rel = 'best_effort'
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=self._args.depth,
            reliability=(ReliabilityPolicy.BEST_EFFORT if rel == 'best_effort'
                         else ReliabilityPolicy.RELIABLE),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if dur == 'transient_local'
                        else DurabilityPolicy.VOLATILE))
        source = bagio.stamp_source(msgtype)

        if self._intra is not None and topic in self._intra.published:
            write, stamp = self.writer.write, self._stamper

            def on_message(data: bytes) -> None:
                if self.write_error is not None:
                    return
                try:
                    write(topic, stamp(source, data), data)
                except bagio.BagWriteError as err:
                    self._write_failed(err)
                self.received += 1

            self._intra.tap(topic, on_message)
            self._subs[topic] = _LocalTap()
            self.get_logger().info(f'recording {topic} [{msgtype}] intra-process')
            return

        def on_lost(info: Any, topic: str = topic) -> None:
            self.lost[topic] = self.lost.get(topic, 0) + int(info.total_count_change)
            self.get_logger().warning(f'DDS reports {info.total_count_change} message(s) '
                                      f'lost on {topic}')

        sub = self._readers.create_subscription(
            self._msg_class(msgtype), topic, _never_called, qos, raw=True,
            event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost))
        # the loss events stay dispatched: they are rare, and the executor spins this node
        for handler in sub.event_handlers:
            self._readers.remove_waitable(handler)
            self.add_waitable(handler)
        self._polled.append(_PolledTopic(topic, source, sub))
        # clock topics last: see poll()
        self._polled.sort(key=lambda polled: polled.source == 'clock')
        self._subs[topic] = sub
        self.get_logger().info(f'recording {topic} [{msgtype}] {rel}/{dur}')

    def poll(self) -> int:
        """Write every message the DDS readers hold, in publication order; how many.

        Sorted by the publishers' source timestamps (one wall clock on one machine, and
        monotonic per publisher), so that a message without a stamp of its own is logged at
        the ``/clock`` published before it, as when every message was a callback. The clock
        topics are emptied last: a clock that arrives while the others are being taken would
        otherwise wait for the next batch, after a message published after it.
        """
        batch: list[tuple[int, _PolledTopic, bytes]] = []
        observe = self.gaps.observe
        for polled in self._polled:
            handle, msg_type = polled.sub.handle, polled.sub.msg_type
            start = len(batch)
            single = None
            with handle:
                while (taken := handle.take_message(msg_type, True)) is not None:
                    data, info = taken
                    batch.append((info['source_timestamp'], polled, data))
                    if single is None:
                        single = polled.sub.get_publisher_count() == 1
                    observe(polled.topic, info.get('publication_sequence_number'), single)
            missed = self.gaps.missed.get(polled.topic, 0)
            if len(batch) > start and missed > self._gaps_warned.get(polled.topic, 0):
                self._warn_gaps(polled.topic)
        if self.write_error is not None:
            return 0   # taken only to keep the queues from filling while the recording stops
        batch.sort(key=itemgetter(0))   # stable: equal stamps keep the order they were taken
        write, stamp = self.writer.write, self._stamper
        try:
            for _t, polled, data in batch:
                write(polled.topic, stamp(polled.source, data), data)
        except bagio.BagWriteError as err:
            self._write_failed(err)
        self.received += len(batch)
        return len(batch)

    def _close_chunk(self) -> None:
        if self.write_error is not None:
            return
        try:
            self.writer.close_chunk()
        except bagio.BagWriteError as err:
            self._write_failed(err)

    def _write_failed(self, err: bagio.BagWriteError) -> None:
        """Stop recording after a failed write; the bag keeps its complete chunks."""
        if self.write_error is None:
            self.write_error = err
            self.error = str(err)
            self.stopping = True

    def _warn_gaps(self, topic: str) -> None:
        """Log the messages found missing on ``topic``, at most once a second."""
        now = time.monotonic()
        if now - self._gaps_warn_wall < 1.0:
            return
        self._gaps_warn_wall = now
        missed = self.gaps.missed[topic]
        self._gaps_warned[topic] = missed
        self.get_logger().warning(
            f'{topic}: {missed} message(s) never received so far (the publisher\'s sequence '
            'numbers skip them): lost on the way, or dropped from a --depth queue taken too '
            'late')

    @staticmethod
    def _msg_class(msgtype: str) -> type:
        pkg, _, name = msgtype.split('/')
        module = __import__(f'{pkg}.msg', fromlist=[name])
        return getattr(module, name)

    def _maybe_ready(self) -> None:
        if self._ready_written or self.error or not self._args.ready_file:
            return
        if self._requested and not self._requested <= set(self._subs):
            return
        if not self._subs or any(s.get_publisher_count() == 0 for s in self._subs.values()):
            return
        path = Path(self._args.ready_file)
        try:
            path.write_text(json.dumps(sorted(self._subs)) + '\n')
        except OSError as err:
            # checked before the bag was created, so the location changed under us: whoever
            # waits for the file would wait for ever, so stop (and close the bag) instead
            self.error = f'cannot write the ready file {path}: {err.strerror or err}'
            self.stopping = True
            return
        self._ready_written = True

    def finish(self, out: Path, wall_s: float, stats: Path | None) -> str:
        """Close the bag (summary + metadata.yaml), write ``stats``; the one-line summary.

        A ``stats`` file that cannot be written sets :attr:`error` (the bag is complete).
        """
        if self.context.ok():
            self.poll()   # what arrived since the last poll
        try:
            counts = self.writer.close()
        except bagio.BagWriteError as err:
            self._write_failed(err)
            counts = dict(self.writer.counts)
        total = sum(counts.values())
        for topic in sorted(t for t in self._requested if not counts.get(t)):
            self.get_logger().warning(f'no messages on {topic}')
        if stats:
            try:
                stats.write_text(json.dumps({
                    'bag': str(out), 'wall_s': round(wall_s, 3), 'total': total,
                    'lost_reported_by_dds': dict(sorted(self.lost.items())),
                    'missed_by_sequence': dict(sorted(self.gaps.missed.items())),
                    'write_error': self._write_error_info(),
                    'topics': {t: {'type': self.writer.topics[t], 'count': n}
                               for t, n in sorted(counts.items())}}, indent=1) + '\n')
            except OSError as err:
                self.error = self.error or f'cannot write the stats {stats}: {err.strerror or err}'
        summary = ', '.join(f'{t} {n}' for t, n in sorted(counts.items()))
        return (f'biped-record: wrote {total} messages on {len(counts)} topics to {out} '
                f'in {wall_s:.1f} s ({summary})'
                + (f'; DDS reported lost: {self.lost}' if self.lost else '')
                + (f'; missed (sequence numbers): {self.gaps.missed}' if self.gaps.missed
                   else ''))

    def _write_error_info(self) -> dict[str, Any] | None:
        """The stats' ``write_error``: None, or what failed and what the bag holds."""
        err = self.write_error
        if err is None:
            return None
        return {'message': str(err), 'disk_full': err.disk_full,
                'errno': errno.errorcode.get(err.errno or 0, str(err.errno)),
                'start_ns': err.start_ns, 'end_ns': err.end_ns,
                'recover': recover_command(err)}

    def destroy_node(self) -> None:
        self._destroy_readers()
        super().destroy_node()

    def _destroy_readers(self) -> None:
        # rclpy destroys a subscription's event handlers with it, on the subscription's node
        for polled in self._polled:
            for handler in polled.sub.event_handlers:
                self.remove_waitable(handler)
                self._readers.add_waitable(handler)
        self._polled.clear()
        self._readers.destroy_node()

    def _check_stop(self) -> None:
        self._maybe_ready()
        duration = self._args.duration
        if not self.stopping and duration and time.monotonic() - self._t_start >= duration:
            self.stopping = True
        if self.stopping and not self.done.done():
            self.done.set_result(True)


def recover_command(err: bagio.BagWriteError) -> str:
    """The command that rebuilds a bag whose writing failed: on a full disk to another one."""
    if err.disk_full:
        return f'biped-bag-recover {err.path} --output NEW_DIR_ON_ANOTHER_DISK'
    return f'biped-bag-recover {err.path}'


def drain(node: Recorder, executor: Any, quiet_s: float = 0.5, max_s: float = 10.0) -> None:
    """Keep taking messages until none arrived for ``quiet_s`` (bounded by ``max_s``)."""
    t_end = time.monotonic() + max_s
    last, t_quiet = node.received, time.monotonic()
    while time.monotonic() < t_end:
        executor.spin_once(timeout_sec=0.02)
        if node.received != last:
            last, t_quiet = node.received, time.monotonic()
        elif time.monotonic() - t_quiet >= quiet_s:
            return


def default_output(name: str | None) -> Path:
    """``bags/<name>`` (relative to the working directory); name defaults to a timestamp."""
    return Path('bags') / (name or datetime.now().strftime('run_%Y%m%d_%H%M%S'))


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``biped-record``."""
    p = argparse.ArgumentParser(prog='biped-record', description=description(__doc__))
    p.add_argument('--topics', nargs='+', metavar='TOPIC', type=topic_name,
                   help='record only these topics (default: every topic that has a publisher)')
    p.add_argument('--exclude', default=DEFAULT_EXCLUDE, metavar='REGEX', type=regex,
                   help=f'topics not to record when --topics is not given '
                        f'(default {DEFAULT_EXCLUDE!r}; "" records everything)')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--name', help='bag name: writes bags/NAME (default: a timestamp)')
    where.add_argument('--output', type=Path, metavar='DIR', help='bag directory to create')
    p.add_argument('--duration', type=finite_float, default=0.0,
                   help='stop after this many wall seconds (default: until SIGINT/SIGTERM)')
    p.add_argument('--stats', type=Path, metavar='FILE',
                   help='write per-topic message counts as JSON when the bag is closed')
    p.add_argument('--ready-file', type=Path, metavar='FILE',
                   help='written (topic list) once every requested topic is subscribed and '
                        'matched to a publisher')
    p.add_argument('--compress', action='store_true',
                   help='zstd-compress the MCAP chunks (about 5x smaller; every MCAP reader '
                        'decompresses them)')
    p.add_argument('--reliability', choices=RELIABILITY_CHOICES, default='auto',
                   help='readers of the volatile topics: auto (default) = reliable unless a '
                        'publisher offers best effort; best_effort = never acknowledged: a '
                        'little cheaper for the publishers (3 processes in lockstep: ~2 %% '
                        'faster with the system\'s Fast DDS profile), but a recorder starved '
                        'for more than ~60 ms loses samples, which are counted '
                        '(lost_reported_by_dds, missed_by_sequence). '
                        'Transient-local topics stay reliable')
    p.add_argument('--depth', type=int, default=1000,
                   help=f'subscription queue depth per topic, 1..{QOS_DEPTH_MAX} '
                        '(default 1000: 1 s at 1 kHz)')
    p.add_argument('--chunk-size', type=int, default=bagio.MAX_CHUNK_BYTES,
                   help='close an MCAP chunk at this many bytes (1024..1048576)')
    p.add_argument('--chunk-interval', type=finite_float, default=1.0,
                   help='close the pending chunk at least this often [s]; bounds what a '
                        'SIGKILL loses (default 1.0)')
    p.add_argument('--discovery-interval', type=finite_float, default=0.2,
                   help='how often to look for new topics [s] (default 0.2)')
    p.add_argument('--poll-period', type=finite_float, default=POLL_PERIOD_S,
                   help='how often to take the messages DDS holds for the recorder [s] '
                        f'(default {POLL_PERIOD_S}, at most {MAX_POLL_PERIOD_S})')
    p.add_argument('--executor', choices=('events', 'single'), default='events',
                   help='rclpy executor (events: rclpy.experimental.EventsExecutor, faster)')
    return p


def check_args(args: argparse.Namespace, out: Path,
               flags: dict[str, str] | None = None) -> str | None:
    """One-line reason the options cannot make a recording, else None.

    Everything that can be checked is checked here, before the bag directory exists: a failure
    after it was created left a bag nobody could read. ``flags``: option names to report
    instead of ``--output`` / ``--stats`` / ... (``biped-system --record-stats``).
    """
    def flag(dest: str) -> str:
        return (flags or {}).get(dest, '--' + dest.replace('_', '-'))

    if out.exists() and not (out.is_dir() and not any(out.iterdir())):
        # an empty directory is a reservation (biped-walk's default name): nothing to overwrite
        return (f'{out} exists already, refusing to overwrite it '
                '(choose another --name or --output)')
    if not 1024 <= args.chunk_size <= bagio.MAX_CHUNK_BYTES:
        return (f'--chunk-size {args.chunk_size}: must be in [1024, '
                f'{bagio.MAX_CHUNK_BYTES}]')
    checks = [range_error('--depth', args.depth, 1, QOS_DEPTH_MAX)]
    checks += [range_error(flag(name), getattr(args, name), MIN_PERIOD_S, MAX_WAIT_S)
               for name in ('chunk_interval', 'discovery_interval')]
    # a longer period would let the 1 kHz topics overrun the default queues (1 s)
    checks.append(range_error('--poll-period', args.poll_period, MIN_PERIOD_S,
                              MAX_POLL_PERIOD_S))
    if args.duration < 0:
        checks.append(f'--duration {args.duration}: must be >= 0 (0: until SIGINT/SIGTERM)')
    checks.append(dir_location_error(flag('output'), out))
    checks += [file_location_error(flag(name), getattr(args, name))
               for name in ('stats', 'ready_file') if getattr(args, name) is not None]
    return next((c for c in checks if c), None)


def _error(msg: str, code: int = 2) -> int:
    print(f'biped-record: error: {msg}', file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    argv = sys.argv if argv is None else argv
    args = build_parser().parse_args(argv_without_ros_args('biped-record', argv)[1:])
    out = args.output if args.output is not None else default_output(args.name)
    problem = check_args(args, out)
    if problem:
        return _error(problem)

    use_fastdds_profiles()
    # Our own handlers: rclpy's would shut the context down before the queues are drained.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node: Recorder | None = None
    try:
        node = Recorder(args, out)
    except bagio.BagError as err:
        rclpy.try_shutdown()
        return _error(str(err))

    if args.depth < 10 * FASTEST_TOPIC_HZ * args.poll_period:
        node.get_logger().warning(
            f'--depth {args.depth} holds less than 10 poll periods of a '
            f'{FASTEST_TOPIC_HZ:.0f} Hz topic (--poll-period {args.poll_period} s): such a '
            'topic can lose messages without DDS reporting it')

    def on_signal(_signum: int, _frame: Any) -> None:
        node.stopping = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    if args.executor == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    executor.add_node(node)
    t0 = time.monotonic()
    try:
        while not node.done.done():
            # Always with a timeout: the Jazzy EventsExecutor never returns without one.
            executor.spin_until_future_complete(node.done, timeout_sec=0.5)
        drain(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # A second signal during closing must not leave a half-written summary.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        summary = node.finish(out, time.monotonic() - t0, args.stats)
        if node.write_error is None:   # else the error line says what the bag holds
            print(summary, file=sys.stderr)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    if node.write_error is not None:
        return _error(f'{node.write_error}; recover it with: '
                      f'{recover_command(node.write_error)}', code=EXIT_WRITE_FAILED)
    if node.error:
        return _error(node.error, code=1)   # a run-time failure; the bag itself is complete
    return 0


if __name__ == '__main__':
    sys.exit(main())
