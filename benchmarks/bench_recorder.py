"""Cost of recording: write path per message, and biped-record against live 1 kHz traffic.

Run: ``.venv/bin/python benchmarks/bench_recorder.py [--seconds 3] [--out FILE]``
(~40 s on 2 cores). Writes a Markdown table (default benchmarks/RESULTS_recorder.md).

Measured:
1. in-process write path (stamp decode + ``BagWriter.write``) per message;
2. biped-record (events / single-threaded executor) recording the full topic set (8 topics per
   tick) at 1 kHz: recorder CPU per message and per wall second, messages lost;
3. the same traffic published as fast as the Python publisher can: sustained messages/s with
   no loss;
4. what the loop pays in the publishing process: publish time per tick with and without the
   recorder subscribed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.context import Context

from biped_bag import bagio
from biped_common.dds import allocate_domain_id, isolated_env

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'tests'))   # the 1 kHz test publisher is test support
from traffic import TrafficNode  # noqa: E402


def bench_write_path(n: int = 50_000) -> float:
    """µs per message for stamp decode + write of a 6-joint JointState."""
    ts = bagio.jazzy_typestore()
    js = ts.types['sensor_msgs/msg/JointState']
    hdr, tm = ts.types['std_msgs/msg/Header'], ts.types['builtin_interfaces/msg/Time']
    data = bytes(ts.serialize_cdr(js(hdr(tm(1, 2), ''), ['j'] * 6, np.zeros(6), np.zeros(6),
                                     np.zeros(6)), js.__msgtype__))
    with tempfile.TemporaryDirectory() as tmp:
        writer = bagio.BagWriter(Path(tmp) / 'b')
        writer.add_topic('/joint_states', js.__msgtype__)
        stamp, source = bagio.SimTimeStamper(), bagio.stamp_source(js.__msgtype__)
        t0 = time.perf_counter()
        for _ in range(n):
            writer.write('/joint_states', stamp(source, data), data)
        dt = time.perf_counter() - t0
        writer.close()
    return dt / n * 1e6


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def bench_live(ctx: Context, env: dict[str, str], executor: str, ticks: int, rate_hz: float,
               tmp: Path, depth: int = 1000) -> dict[str, float]:
    """Record ``ticks`` ticks of the full topic set; recorder CPU and losses."""
    tag = f'{executor}_{int(rate_hz)}_{depth}'
    node = TrafficNode(context=ctx, full=True, name=f'bench_{tag}', depth=depth)
    bag, stats = tmp / tag, tmp / f'{tag}.json'
    cpu0 = _children_cpu()
    proc = subprocess.Popen([sys.executable, '-m', 'biped_bag.recorder', '--output',
                             str(bag), '--stats', str(stats), '--executor', executor],
                            env=env, stderr=subprocess.DEVNULL)
    try:
        assert node.wait_for_subscribers(20.0), 'recorder did not subscribe'
        idle0 = _proc_cpu(proc.pid)
        wall = node.run(ticks, rate_hz)
        time.sleep(0.3)
        busy = _proc_cpu(proc.pid) - idle0
        proc.send_signal(signal.SIGTERM)
        proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        node.destroy_node()
    total_cpu = _children_cpu() - cpu0
    sent = sum(node.sent.values())
    got = json.loads(stats.read_text())['total']
    return {'sent': sent, 'recorded': got, 'lost': sent - got, 'wall_s': wall,
            'msgs_per_s': sent / wall, 'cpu_us_per_msg': busy / sent * 1e6,
            'cpu_fraction': busy / (wall + 0.3), 'total_cpu_s': total_cpu}


def _proc_cpu(pid: int) -> float:
    """user + system CPU seconds of a live process (from /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def bench_publish_cost(ctx: Context, env: dict[str, str], ticks: int, tmp: Path
                       ) -> tuple[float, float]:
    """Median µs per tick (8 publishes) without and with the recorder subscribed."""
    def per_tick(node: TrafficNode) -> float:
        samples = []
        for k in range(ticks):
            t0 = time.perf_counter()
            node.publish_tick(k)
            samples.append(time.perf_counter() - t0)
            time.sleep(0.0005)
        return statistics.median(samples) * 1e6

    alone = TrafficNode(context=ctx, full=True, name='bench_alone')
    without = per_tick(alone)
    alone.destroy_node()
    node = TrafficNode(context=ctx, full=True, name='bench_with')
    proc = subprocess.Popen([sys.executable, '-m', 'biped_bag.recorder', '--output',
                             str(tmp / 'cost')], env=env, stderr=subprocess.DEVNULL)
    try:
        assert node.wait_for_subscribers(20.0)
        with_rec = per_tick(node)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(60)
        node.destroy_node()
    return without, with_rec


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=3.0, help='length of each live run')
    parser.add_argument('--out', type=Path, default=ROOT / 'benchmarks' / 'RESULTS_recorder.md')
    args = parser.parse_args()
    ticks = int(args.seconds * 1000)
    domain = allocate_domain_id()
    env = isolated_env(domain)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    rows = []
    try:
        write_us = bench_write_path()
        with tempfile.TemporaryDirectory() as tmpdir:
            tmp = Path(tmpdir)
            for executor, rate, depth in (('events', 1000.0, 1000), ('events', 0.0, 1000),
                                          ('single', 1000.0, 1000), ('events', 1000.0, 100)):
                rows.append((executor, rate, depth,
                             bench_live(ctx, env, executor, ticks, rate, tmp, depth)))
            without, with_rec = bench_publish_cost(ctx, env, 2000, tmp)
    finally:
        rclpy.try_shutdown(context=ctx)
    lines = [
        '# biped-record: cost of recording',
        '',
        f'Machine: {os.cpu_count()} cores, Python {sys.version.split()[0]}, rclpy (Jazzy '
        'wheels), Fast DDS; `benchmarks/bench_recorder.py --seconds '
        f'{args.seconds:g}`, {time.strftime("%Y-%m-%d")}.',
        '',
        f'- Write path in-process (stamp decode + `BagWriter.write`, 6-joint JointState): '
        f'**{write_us:.1f} µs/message**.',
        f'- Publisher side, one tick of 8 topics (median): {without:.0f} µs with no '
        f'subscriber, {with_rec:.0f} µs with the recorder subscribed.',
        '',
        '| recorder executor | ticks (8 topics each) | publisher depth | messages | lost '
        '| publish rate [msg/s] | recorder CPU [µs/msg] | recorder CPU [% of one core] |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for executor, rate, depth, r in rows:
        traffic = '1 kHz' if rate else 'back to back'
        lines.append(f'| {executor} | {traffic} | {depth} | {r["sent"]} | {r["lost"]} '
                     f'| {r["msgs_per_s"]:.0f} | {r["cpu_us_per_msg"]:.1f} '
                     f'| {100 * r["cpu_fraction"]:.0f} |')
    load = os.getloadavg()[0]
    lines += ['', '"back to back" publishes ticks as fast as one Python process can (the '
              'publisher, not the recorder, sets that rate); "lost" = published - recorded '
              '(from `--stats`); publisher depth = keep-last history of the publishing node. '
              'Recorder CPU is measured from /proc while the traffic runs (start-up and '
              f'discovery excluded). Load average during the run: {load:.1f} (other work on '
              'the machine competes for the 2 cores).', '']
    args.out.write_text('\n'.join(lines))
    print('\n'.join(lines))
    return 0


if __name__ == '__main__':
    sys.exit(main())
