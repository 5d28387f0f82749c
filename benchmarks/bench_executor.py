"""CPU per received message of an rclpy node's spin loop: what the nodes' loop costs per input.

    .venv/bin/python benchmarks/bench_executor.py [--seconds 4] [--topics 5] [--rounds 2]

A publisher process sends ``--topics`` raw JointState topics at 1 kHz (a burst of one message
per topic each millisecond, as the simulator does); a subscriber process takes them with an
empty callback and reports its main thread's CPU time per message, after a 1 s warm-up. Both
run on their own DDS domain (localhost only) with the system's Fast DDS profile. Loops:

``spin_once``  ``while ...: EventsExecutor.spin_once(timeout_sec=0.1)`` (a Python turn per event)
``until``      ``while ...: EventsExecutor.spin_until_future_complete(done, timeout_sec=0.1)``
               (the events of each 0.1 s dispatched in C++; biped_common.main_ros.run_node)
``take``       no executor: every 2 ms ``take_message`` on each reader until it is empty
               (the recorder's polled readers), the floor of rclpy's take alone
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

MODES = ('spin_once', 'until', 'take')


def _publisher(n_topics: int, seconds: float) -> int:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('bench_executor_pub')
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [node.create_publisher(JointState, f'/bench_{i}', qos) for i in range(n_topics)]
    msg = JointState(name=['j'] * 6, position=[0.1] * 6, velocity=[0.2] * 6, effort=[0.3] * 6)
    data = serialize_message(msg)
    t_end = time.monotonic() + 30.0
    while any(p.get_subscription_count() == 0 for p in pubs):
        if time.monotonic() > t_end:
            return 1
        time.sleep(0.05)
    time.sleep(0.5)
    t0, k = time.monotonic(), 0
    while time.monotonic() - t0 < seconds:
        for p in pubs:
            p.publish(data)
        k += 1
        time.sleep(max(0.0, t0 + k * 1e-3 - time.monotonic()))
    return 0


def _subscriber(mode: str, n_topics: int, seconds: float) -> int:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.task import Future
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('bench_executor_sub')
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
    count = [0]
    mark: list[tuple[float, int]] = []   # (thread CPU, count) at the start of the window
    done = Future()

    def on_msg(_data: bytes) -> None:
        count[0] += 1

    subs = [node.create_subscription(JointState, f'/bench_{i}', on_msg, qos, raw=True)
            for i in range(n_topics)]
    warm = 1000 * n_topics   # 1 s of messages
    t_limit = time.monotonic() + seconds + 30.0

    def window_over() -> bool:
        if not mark and count[0] >= warm:
            mark.append((time.thread_time(), count[0]))
            mark.append((time.monotonic(), 0))
        return bool(mark) and time.monotonic() - mark[1][0] >= seconds - 2.0

    if mode == 'take':
        while not window_over() and time.monotonic() < t_limit:
            time.sleep(0.002)
            for sub in subs:
                with sub.handle:
                    while sub.handle.take_message(JointState, True) is not None:
                        count[0] += 1
    else:
        ex = EventsExecutor()
        ex.add_node(node)
        while not window_over() and time.monotonic() < t_limit:
            if mode == 'spin_once':
                ex.spin_once(timeout_sec=0.1)
            else:
                ex.spin_until_future_complete(done, timeout_sec=0.1)
    if not mark:
        print('no messages', file=sys.stderr)
        return 1
    cpu, n = time.thread_time() - mark[0][0], count[0] - mark[0][1]
    print(f'{1e6 * cpu / n:.2f} {n}')
    return 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--seconds', type=float, default=4.0, help='publishing time per run [s]')
    p.add_argument('--topics', type=int, default=5)
    p.add_argument('--rounds', type=int, default=2, help='runs of every mode, interleaved')
    p.add_argument('--role', choices=('pub', 'sub'), help=argparse.SUPPRESS)
    p.add_argument('--mode', choices=MODES, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.role == 'pub':
        return _publisher(args.topics, args.seconds + 1.0)
    if args.role == 'sub':
        return _subscriber(args.mode, args.topics, args.seconds)
    from biped_common.dds import allocate_domain_id, isolated_env, with_fastdds_profiles
    domain = allocate_domain_id()
    env = with_fastdds_profiles(isolated_env(domain))
    me = [sys.executable, os.path.abspath(__file__), '--seconds', str(args.seconds),
          '--topics', str(args.topics)]
    results: dict[str, list[float]] = {m: [] for m in MODES}
    for _ in range(args.rounds):
        for mode in MODES:
            sub = subprocess.Popen([*me, '--role', 'sub', '--mode', mode], env=env,
                                   stdout=subprocess.PIPE, text=True)
            pub = subprocess.Popen([*me, '--role', 'pub'], env=env)
            out, _ = sub.communicate(timeout=120)
            pub.wait(timeout=60)
            if sub.returncode != 0 or not out.strip():
                print(f'{mode}: the subscriber failed', file=sys.stderr)
                return 1
            us, n = out.split()
            results[mode].append(float(us))
            print(f'{mode:10s} {float(us):6.2f} us CPU per message ({n} messages)',
                  file=sys.stderr, flush=True)
    print(f'| loop | CPU per message [us], median of {args.rounds} | each run |')
    print('|---|---|---|')
    for mode, values in results.items():
        print(f'| {mode} | **{statistics.median(values):.1f}** '
              f'| {", ".join(f"{v:.1f}" for v in values)} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
