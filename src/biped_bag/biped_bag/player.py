"""``biped-play BAG``: replay a bag onto its topics with the original timing and ``/clock``.

Serialized messages are published unchanged (``Publisher.publish(bytes)`` takes the raw CDR
path), each topic with the reliability/durability recorded in the bag. Wall time follows the
bag's log times divided by ``--rate``. ``/clock`` comes from the bag when it holds one, otherwise
a Clock is synthesised at each new log time, so nodes with ``use_sim_time`` run against it.

A missing, empty, truncated or corrupt bag, or one whose message types are not installed, ends
with one line on stderr and exit code 1 (2 for bad options).
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time
from pathlib import Path
from typing import Any

from biped_common.dds import use_fastdds_profiles
from biped_common.main_ros import argv_without_ros_args

from . import bagio
from biped_common.cli import MAX_WAIT_S, QOS_DEPTH_MAX, description, finite_float, range_error

CLOCK = '/clock'


class PlayError(Exception):
    """One-line reason the player cannot go on."""


def message_class(msgtype: str) -> type:
    """The installed rclpy message class of ``pkg/msg/Name``; :class:`PlayError` if absent."""
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        raise PlayError(f'unsupported message type name {msgtype!r}')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError):
        raise PlayError(f'message type {msgtype} is not installed') from None


def plan(info: bagio.BagInfo, topics: list[str] | None) -> tuple[list[str], bool]:
    """Topics to replay and whether ``/clock`` must be synthesised (not in the bag/selection)."""
    if topics:
        missing = sorted(set(topics) - set(info.topics))
        if missing:
            raise PlayError(f'{info.path}: no topic {", ".join(missing)} in the bag '
                            f'(it has {", ".join(sorted(info.topics))})')
        selected = list(dict.fromkeys(topics))
    else:
        selected = sorted(info.topics)
    return selected, CLOCK not in selected


def build_parser() -> argparse.ArgumentParser:
    """Command-line options of ``biped-play``."""
    p = argparse.ArgumentParser(prog='biped-play', description=description(__doc__))
    p.add_argument('bag', type=Path, help='bag directory (metadata.yaml + .mcap)')
    p.add_argument('--rate', type=finite_float, default=1.0,
                   help='playback speed factor (default 1)')
    p.add_argument('--start', type=finite_float, default=0.0, metavar='S',
                   help='skip the first S seconds of the bag')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='replay only these topics')
    p.add_argument('--loop', action='store_true', help='start again at the end, until SIGINT')
    p.add_argument('--delay', type=finite_float, default=0.5, metavar='S',
                   help='wait S wall seconds after creating the publishers so that '
                        'subscribers match before the first message (default 0.5)')
    p.add_argument('--wait-subscribers', type=finite_float, default=0.0, metavar='S',
                   help='additionally wait up to S seconds until every publisher has a '
                        'subscriber')
    p.add_argument('--depth', type=int, default=100,
                   help=f'publisher queue depth, 1..{QOS_DEPTH_MAX} (default 100)')
    return p


def _qos(offered: tuple[bagio.Qos, ...], depth: int) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    rel, dur = bagio.playback_qos(offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=(ReliabilityPolicy.BEST_EFFORT if rel == 'best_effort'
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if dur == 'transient_local'
                    else DurabilityPolicy.VOLATILE))


class _Stop:
    requested = False


def _play_once(info: bagio.BagInfo, selected: list[str], pubs: dict[str, Any],
               clock_pub: Any, clock_cls: type | None, time_cls: type | None,
               args: argparse.Namespace, stop: _Stop) -> int:
    """One pass over the bag; returns the number of messages published."""
    t_first = info.start_ns + int(args.start * 1e9)
    wall0: float | None = None
    last_clock = -1
    sent = 0
    for topic, t_ns, data, _type in bagio.read_raw(info.path, selected):
        if stop.requested:
            break
        if t_ns < t_first:
            continue
        if wall0 is None:
            wall0 = time.perf_counter()
        due = wall0 + (t_ns - t_first) * 1e-9 / args.rate
        # Sleep in slices so that a signal during a long gap in the bag stops us promptly.
        while not stop.requested and (delay := due - time.perf_counter()) > 0:
            time.sleep(min(delay, 0.1))
        if stop.requested:
            break
        if clock_cls is not None and t_ns != last_clock:
            sec, nsec = divmod(t_ns, 1_000_000_000)
            clock_pub.publish(clock_cls(clock=time_cls(sec=sec, nanosec=nsec)))
            last_clock = t_ns
        pubs[topic].publish(data)
        sent += 1
    return sent


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    argv = sys.argv if argv is None else argv
    parser = build_parser()
    args = parser.parse_args(argv_without_ros_args('biped-play', argv)[1:])
    if args.rate <= 0.0:
        print(f'biped-play: error: --rate {args.rate}: must be > 0.0', file=sys.stderr)
        return 2
    for name in ('start', 'delay', 'wait_subscribers'):
        if getattr(args, name) < 0:
            print(f'biped-play: error: --{name.replace("_", "-")} {getattr(args, name)}: '
                  'must be >= 0', file=sys.stderr)
            return 2
    # Upper bounds too, checked before ROS starts: rclpy's QoS takes a C int and
    # time.sleep a time_t, and both failed with a traceback once the publishers existed.
    problem = (range_error('--depth', args.depth, 1, QOS_DEPTH_MAX)
               or range_error('--delay', args.delay, 0.0, MAX_WAIT_S))
    if problem:
        print(f'biped-play: error: {problem}', file=sys.stderr)
        return 2
    try:
        info = bagio.open_bag(args.bag)
        selected, synth_clock = plan(info, args.topics)
        classes = {t: message_class(info.topics[t].msgtype) for t in selected}
        if args.start * 1e9 > info.end_ns - info.start_ns:
            raise PlayError(f'{info.path}: --start {args.start} s is past the end of the bag '
                            f'({info.duration_s:.3f} s)')
    except (bagio.BagError, PlayError) as err:
        print(f'biped-play: error: {err}', file=sys.stderr)
        return 1
    return _run(argv, args, info, selected, synth_clock, classes)


def _run(argv: list[str], args: argparse.Namespace, info: bagio.BagInfo, selected: list[str],
         synth_clock: bool, classes: dict[str, type]) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    use_fastdds_profiles()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = _Stop()

    def on_signal(_signum: int, _frame: Any) -> None:
        stop.requested = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = rclpy.create_node('biped_player')
    try:
        pubs = {t: node.create_publisher(
                    classes[t], t, _qos(info.topics[t].offered_qos, args.depth))
                for t in selected}
        clock_pub = clock_cls = time_cls = None
        if synth_clock:
            from builtin_interfaces.msg import Time
            from rosgraph_msgs.msg import Clock
            clock_pub = node.create_publisher(Clock, CLOCK, args.depth)
            clock_cls, time_cls = Clock, Time
        time.sleep(args.delay)
        t_wait = time.monotonic() + args.wait_subscribers
        writers = [*pubs.values(), *([clock_pub] if clock_pub is not None else [])]
        waited = False
        while time.monotonic() < t_wait and not stop.requested and any(
                p.get_subscription_count() == 0 for p in writers):
            waited = True
            time.sleep(0.02)
        if waited:
            time.sleep(0.2)   # matched here; let the readers' side of discovery finish too
        total, passes = 0, 0
        t0 = time.monotonic()
        while not stop.requested:
            total += _play_once(info, selected, pubs, clock_pub, clock_cls, time_cls, args, stop)
            passes += 1
            if not args.loop:
                break
        # Reliable delivery of the tail: the writers' unacknowledged samples die with them.
        from biped_common.main_ros import wait_for_acks
        wait_for_acks([node])
        print(f'biped-play: published {total} messages from {info.path} in '
              f'{time.monotonic() - t0:.1f} s ({passes} pass{"es" if passes > 1 else ""})',
              file=sys.stderr)
        return 0
    except bagio.BagError as err:
        print(f'biped-play: error: {err}', file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
