"""Sweep engine throughput: cells per minute, core against ros backend, 1 against 2 workers,
and the same sweep through a ``dask scheduler`` and two ``dask worker`` processes.

    .venv/bin/python benchmarks/bench_sweep.py [--duration 2] [--core-cells 8] [--ros-cells 4]

Every configuration runs ``biped-sweep`` as a user would (a spec over ``pad_k_v``, flat
scenario) in a fresh directory. Two figures per run: ``cells_per_min`` end to end (the
command's wall time: cluster start-up included) and ``steady_cells_per_min`` (the cells after
the first round, one per worker, per minute from that round's end to the last cell's: what a
large map runs at). Prints JSON,
and checks that the scheduler's and the 2-worker LocalCluster's result rows are the same.
Goals (issue 18): core >= 4x ros cells per minute; 2 workers >= 1.7x one.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from biped_bringup.sweep_store import ResultStore, comparable

BIN = Path(sys.executable).parent


def _spec(directory: Path, n: int, duration: float, backend: str) -> Path:
    path = directory / f'spec_{backend}_{n}.yaml'
    values = [15000.0 + 2500.0 * i for i in range(n)]
    path.write_text(yaml.safe_dump({'scenario': 'flat', 'duration': duration,
                                    'backend': backend, 'axes': {'pad_k_v': values}}))
    return path


def run(spec: Path, out: Path, extra: list[str]) -> dict:
    """One sweep; its wall time and throughput figures."""
    t0 = time.monotonic()
    res = subprocess.run([str(BIN / 'biped-sweep'), '--spec', str(spec), '--quiet', '--out',
                          str(out), *extra], capture_output=True, text=True,
                         stdin=subprocess.DEVNULL)
    wall = time.monotonic() - t0
    if res.returncode != 0:
        raise SystemExit(f'bench_sweep: {spec.name} {extra} failed: {res.stderr[-500:]}')
    rows = ResultStore(out).rows()
    ends = sorted(r['finished_at'] for r in rows)
    workers = len({r['worker'] for r in rows})
    # after the first round (one cell per worker, start-up included) the cells that end in
    # the time the rest took
    span = ends[-1] - ends[workers - 1]
    rest = len(rows) - workers
    return {'cells': len(rows), 'wall_s': round(wall, 2),
            'cells_per_min': round(60.0 * len(rows) / wall, 2),
            'steady_cells_per_min': round(60.0 * rest / span, 2) if rest > 0 and span > 0
            else None,
            'workers': workers}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def with_cluster(spec: Path, out: Path) -> dict:
    """The sweep on a scheduler and two single-thread workers started as separate processes."""
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    procs = []
    logs = out.parent / f'{out.name}_logs'
    logs.mkdir()

    def start(name: str, args: list[str]) -> None:
        log = open(logs / f'{name}.log', 'w')
        procs.append(subprocess.Popen([str(BIN / 'dask'), *args], stdout=log, stderr=log,
                                      stdin=subprocess.DEVNULL, start_new_session=True))
    try:
        start('scheduler', ['scheduler', '--host', '127.0.0.1', '--port', str(port),
                            '--no-dashboard'])
        for i in range(2):
            start(f'worker{i}', ['worker', address, '--nthreads', '1', '--host', '127.0.0.1',
                                 '--no-dashboard'])
        from distributed import Client
        with Client(address, timeout='60s') as client:
            client.wait_for_workers(2, timeout=120)
        return run(spec, out, ['--scheduler', address])
    finally:
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--duration', type=float, default=2.0, help='simulated s per cell')
    p.add_argument('--core-cells', type=int, default=8)
    p.add_argument('--ros-cells', type=int, default=4)
    args = p.parse_args()
    result: dict = {'machine': platform.processor() or platform.machine(),
                    'cpus': len(os.sched_getaffinity(0)), 'duration_s': args.duration,
                    'load_avg_at_start': os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix='bench_sweep_') as tmp:
        d = Path(tmp)
        core = _spec(d, args.core_cells, args.duration, 'core')
        ros = _spec(d, args.ros_cells, args.duration, 'ros')
        result['core_1_worker'] = run(core, d / 'core1', ['--workers', '1'])
        result['core_2_workers'] = run(core, d / 'core2', ['--workers', '2'])
        result['ros_1_worker'] = run(ros, d / 'ros1', ['--workers', '1'])
        result['ros_2_workers'] = run(ros, d / 'ros2', ['--workers', '2'])
        result['core_scheduler_2_workers'] = with_cluster(core, d / 'cluster')
        result['scheduler_rows_equal_local'] = (
            comparable(ResultStore(d / 'cluster').rows())
            == comparable(ResultStore(d / 'core2').rows()))
    for key in ('cells_per_min', 'steady_cells_per_min'):
        c1, c2 = result['core_1_worker'][key], result['core_2_workers'][key]
        r1, r2 = result['ros_1_worker'][key], result['ros_2_workers'][key]
        result[f'core_over_ros_1_worker_{key}'] = round(c1 / r1, 2) if c1 and r1 else None
        result[f'core_over_ros_2_workers_{key}'] = round(c2 / r2, 2) if c2 and r2 else None
        result[f'core_2_over_1_worker_{key}'] = round(c2 / c1, 2) if c1 and c2 else None
        result[f'ros_2_over_1_worker_{key}'] = round(r2 / r1, 2) if r1 and r2 else None
    result['load_avg_at_end'] = os.getloadavg()
    print(json.dumps(result, indent=1))


if __name__ == '__main__':
    main()
