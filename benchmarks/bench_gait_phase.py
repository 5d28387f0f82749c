"""Gait-phase cost: detector per sample, node callback, and DDS receive -> publish latency.

Run: ``.venv/bin/python benchmarks/bench_gait_phase.py [--samples N] [--out FILE]``
(about 30 s; writes benchmarks/RESULTS_gait_phase.md unless ``--out -``).

1. ``GaitPhaseDetector.update`` on a synthetic 1 kHz walking trace (strikes, lift-offs, noise).
2. ``GaitPhaseNode._on_contacts`` in-process (conversion + detector + message fill + publish):
   the node's own receive -> publish cost, without transport.
3. Round trip over DDS: a probe publishes ``/foot_contacts`` and times the ``/gait_phase`` with
   the same stamp coming back from the real executable (subprocess); the same probe against a
   minimal echo node (``/foot_contacts`` -> JointState back) gives the transport floor, so the
   difference is what the gait-phase node adds in the loop.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent

from biped_common.dds import allocate_domain_id, isolated_env  # noqa: E402

_DOMAIN = allocate_domain_id()
os.environ.update(isolated_env(_DOMAIN))

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from biped_common import topics  # noqa: E402
from biped_common.conversions import fill_joint_state, stamp_to_ns  # noqa: E402
from biped_gait_phase.detector import GaitPhaseDetector  # noqa: E402

ECHO = r'''
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('echo')
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(JointState, '/echo', qos)
node.create_subscription(JointState, '/foot_contacts', pub.publish, qos)
ex = EventsExecutor()
ex.add_node(node)
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.1)
except KeyboardInterrupt:
    pass
'''


def trace(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1 kHz loads of a 0.6 s gait cycle per leg, half a cycle apart, with 2 N noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    phase = (t % 0.6) / 0.6
    left = np.where(phase < 0.6, 80.0, 0.0) + rng.normal(0.0, 2.0, n)
    right = np.where(((phase + 0.5) % 1.0) < 0.6, 80.0, 0.0) + rng.normal(0.0, 2.0, n)
    return t, np.clip(left, 0.0, None), np.clip(right, 0.0, None)


def summary(samples_s: list[float]) -> tuple[float, float]:
    arr = np.asarray(samples_s) * 1e6
    return float(np.median(arr)), float(np.percentile(arr, 99))


def bench_detector(n: int) -> tuple[float, float, float]:
    t, left, right = trace(n)
    tl, ll, rl = t.tolist(), left.tolist(), right.tolist()
    det = GaitPhaseDetector()
    per = []
    clock = time.perf_counter
    for i in range(n):
        a = clock()
        det.update(tl[i], ll[i], rl[i])
        per.append(clock() - a)
    det = GaitPhaseDetector()
    a = clock()
    for i in range(n):
        det.update(tl[i], ll[i], rl[i])
    mean = (clock() - a) / n
    med, p99 = summary(per)
    return med, p99, mean * 1e6


def bench_node_callback(n: int) -> tuple[float, float]:
    from biped_gait_phase.gait_phase_node import GaitPhaseNode
    rclpy.init()
    node = GaitPhaseNode()
    t, left, right = trace(n, seed=1)
    msgs = [fill_joint_state(JointState(), int(round(ti * 1e9)), topics.CONTACT_POINT_NAMES,
                             [0.0] * 4, [0.0] * 4, [0.5 * lo, 0.5 * lo, 0.5 * ro, 0.5 * ro])
            for ti, lo, ro in zip(t, left, right)]
    per = []
    for m in msgs:
        a = time.perf_counter()
        node._on_contacts(m)
        per.append(time.perf_counter() - a)
    node.destroy_node()
    rclpy.try_shutdown()
    return summary(per)


def round_trip(cmd: list[str], reply_topic: str, reply_type: type, n: int,
               warmup: int = 200) -> tuple[float, float]:
    from rclpy.experimental import EventsExecutor
    proc = subprocess.Popen(cmd, env=dict(os.environ), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node('bench_probe', context=ctx)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        got: dict[int, float] = {}
        node.create_subscription(reply_type, reply_topic,
                                 lambda m: got.setdefault(stamp_to_ns(m.header.stamp),
                                                          time.perf_counter()), qos)
        pub = node.create_publisher(JointState, topics.FOOT_CONTACTS, qos)
        ex = EventsExecutor(context=ctx)
        ex.add_node(node)
        end = time.monotonic() + 20.0
        while (node.count_subscribers(topics.FOOT_CONTACTS) == 0
               or node.count_publishers(reply_topic) == 0):
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > end:
                raise RuntimeError(f'{cmd} did not come up')
        ex.spin_once(timeout_sec=0.5)
        rtts = []
        for k in range(n + warmup):
            ns = (k + 1) * 1_000_000
            load = 80.0 if (k // 300) % 2 == 0 else 0.0
            msg = fill_joint_state(JointState(), ns, topics.CONTACT_POINT_NAMES, [0.0] * 4,
                                   [0.0] * 4, [load / 2, load / 2, 40.0, 40.0])
            sent = time.perf_counter()
            pub.publish(msg)
            deadline = time.monotonic() + 2.0
            while ns not in got:
                ex.spin_once(timeout_sec=0.01)
                if time.monotonic() > deadline:
                    raise RuntimeError(f'no reply to sample {k}')
            if k >= warmup:
                rtts.append(got[ns] - sent)
        node.destroy_node()
        return summary(rtts)
    finally:
        rclpy.try_shutdown(context=ctx)
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--samples', type=int, default=2000, help='DDS round trips per case')
    ap.add_argument('--out', default=str(REPO / 'benchmarks' / 'RESULTS_gait_phase.md'))
    args = ap.parse_args()
    exe = str(Path(sys.executable).parent / 'biped_gait_phase_node')

    det_med, det_p99, det_mean = bench_detector(50_000)
    cb_med, cb_p99 = bench_node_callback(5_000)
    echo_med, echo_p99 = round_trip([sys.executable, '-c', ECHO], '/echo', JointState,
                                    args.samples)
    node_med, node_p99 = round_trip([exe, '--ros-args', '-p', 'use_sim_time:=false'],
                                    topics.GAIT_PHASE, DiagnosticArray, args.samples)
    load = os.getloadavg()[0]
    lines = [
        '# Gait-phase detector and node: cost and latency',
        '',
        f'Command: `.venv/bin/python benchmarks/bench_gait_phase.py --samples {args.samples}`  ',
        f'Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, '
        f'Python {platform.python_version()}, rclpy (Jazzy wheels), Fast DDS; '
        f'load average at the end {load:.1f} (other jobs were running).  ',
        f'Date: {time.strftime("%Y-%m-%d")}',
        '',
        '| what | median [us] | p99 [us] |',
        '|---|---|---|',
        f'| `GaitPhaseDetector.update`, 1 kHz walking trace, per sample (mean {det_mean:.1f}) '
        f'| {det_med:.1f} | {det_p99:.1f} |',
        f'| node callback in-process: `/foot_contacts` in -> `/gait_phase` published '
        f'| {cb_med:.1f} | {cb_p99:.1f} |',
        f'| DDS round trip probe -> echo node -> probe (transport floor) '
        f'| {echo_med:.0f} | {echo_p99:.0f} |',
        f'| DDS round trip probe -> biped_gait_phase_node -> probe '
        f'| {node_med:.0f} | {node_p99:.0f} |',
        f'| added by the gait-phase node in the loop (difference of medians) '
        f'| {node_med - echo_med:.0f} | |',
        '',
        'Both round trips use EventsExecutor on both ends, reliable QoS depth 100, one sample in',
        'flight at a time (as in lockstep). The detector itself is a few microseconds; the',
        "node's cost is dominated by rclpy message handling (rosidl setters, serialisation).",
        '',
    ]
    if load > (os.cpu_count() or 1):
        lines[-1:-1] = [
            f'The machine was oversubscribed during this run (load {load:.1f} on '
            f'{os.cpu_count()} cores): the p99 values and the difference of medians measure',
            'the scheduler as much as the code; rerun on an idle machine for tight numbers.',
        ]
    text = '\n'.join(lines)
    print(text)
    if args.out != '-':
        Path(args.out).write_text(text)


if __name__ == '__main__':
    main()
