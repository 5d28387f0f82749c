"""The sweep engine on Dask: core against ros backend, resume after SIGINT, a real multi-process
cluster (with a worker killed mid-sweep), and bad input refused before anything starts.

Every sweep here is short (1-1.5 s cells) and small (1-6 cells).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from biped_bag.bagio import read_messages
from biped_bringup.sweep_cell import core_commands, run_core
from biped_bringup.sweep_store import ResultStore, comparable
from biped_common import topics
from biped_common.conversions import joint_state_arrays, stamp_to_ns
from biped_model.params import JOINT_NAMES
from ros_helpers import patient_sets

BIN = Path(sys.executable).parent


def _sweep(args: list[str], timeout: float = 600.0, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / 'biped-sweep'), *args], capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL, **kw)


def _rows(out: Path) -> list[dict]:
    return ResultStore(out).rows()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


# --------------------------------------------------------------------------- equivalence
def test_core_and_ros_backends_give_the_same_commands_on_every_tick(tmp_path):
    """One cell (a 1 cm step down before the second footfall, foot force sensor noise seeded
    from the cell) with the ros backend: its bag's /joint_commands against the core backend's
    torques, stamp by stamp, to 1e-9 N m; and the same footing metrics."""
    spec = tmp_path / 'spec.yaml'
    spec.write_text(yaml.safe_dump({'scenario': 'spaced', 'duration': 1.5, 'seed': 3, 'axes': {
        'controller': ['impedance'], 'step_height_m': [-0.01], 'sensor_noise_n': [2.0]}}))
    out = tmp_path / 'ros'
    res = _sweep(['--spec', str(spec), '--backend', 'ros', '--workers', '1', '--quiet',
                  '--out', str(out), *patient_sets()])
    assert res.returncode == 0, res.stderr[-2000:]
    row, = _rows(out)
    assert row['backend'] == 'ros' and row['error'] == ''
    run = yaml.safe_load((out / 'cells' / row['cell'] / 'bag' / 'run.yaml').read_text())
    sim = run['parameters']['biped_sim']['ros__parameters']
    assert sim['sensor']['seed'] == row['seed'] and sim['sensor']['noise_n'] == 2.0
    t, taus = core_commands(row['overrides'], row['scenario'], row['duration_s'], row['seed'])
    core = run_core(row['overrides'], row['scenario'], row['duration_s'], row['seed'])
    bag = out / 'cells' / row['cell'] / 'bag'
    recorded = {}
    for _topic, _t, msg in read_messages(bag, [topics.JOINT_COMMANDS]):
        recorded[stamp_to_ns(msg.header.stamp)] = joint_state_arrays(msg, JOINT_NAMES)[2]
    stamps = np.round(t * 1e9).astype(np.int64)
    assert len(recorded) >= len(stamps) > 1000
    worst = max(float(np.max(np.abs(recorded[int(s)] - tau))) for s, tau in zip(stamps, taus))
    assert worst <= 1e-9, worst
    ros = row['metrics']
    assert ros['steps'] >= 1
    for key in ('fallen', 'fall_time_s', 'steps', 'bounces', 'liftoffs', 'max_peak_force_n',
                'max_impact_peak_force_n', 'accept_80_s', 'strikes'):
        assert core[key] == ros[key], key


# --------------------------------------------------------------------------- resume
def _spec(tmp_path: Path, values: list[float], duration: float = 1.0,
          noise_n: float = 0.0) -> Path:
    path = tmp_path / 'spec.yaml'
    path.write_text(yaml.safe_dump({'scenario': 'flat', 'duration': duration, 'backend': 'core',
                                    'axes': {'pad_k_v': values, 'sensor_noise_n': [noise_n]}}))
    return path


def test_a_sweep_stopped_by_sigint_resumes_with_only_the_missing_cells(tmp_path):
    spec = _spec(tmp_path, [15000.0, 20000.0, 25000.0, 30000.0, 35000.0, 40000.0])
    out = tmp_path / 'stopped'
    argv = [str(BIN / 'biped-sweep'), '--spec', str(spec), '--workers', '1', '--quiet',
            '--out', str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while len(_rows(out)) < 3 and proc.poll() is None:
            assert time.monotonic() < deadline, 'no three cells in 300 s'
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGINT, err
    assert 'biped-sweep: stopped (SIGINT)' in err and 'Traceback' not in err, err
    first = _rows(out)
    assert 3 <= len(first) < 6, 'the sweep was not stopped halfway'
    assert 'not run: the sweep was stopped' in (out / 'summary.md').read_text()

    res = subprocess.run(argv + ['--resume'], capture_output=True, text=True, timeout=600,
                         stdin=subprocess.DEVNULL)
    assert res.returncode == 0, res.stderr[-2000:]
    resumed = _rows(out)
    assert resumed[:len(first)] == first                  # the finished cells kept as they were
    assert len(resumed) == 6 and len({r['key'] for r in resumed}) == 6   # only the missing ones
    summary = json.loads((out / 'sweep.json').read_text())
    assert len(summary['cells']) == 6 and all(c['error'] == '' for c in summary['cells'])

    whole = tmp_path / 'whole'
    res = _sweep(['--spec', str(spec), '--workers', '2', '--quiet', '--out', str(whole)])
    assert res.returncode == 0, res.stderr[-2000:]
    assert comparable(resumed) == comparable(_rows(whole))

    # a resume of a finished sweep computes nothing
    res = _sweep(['--spec', str(spec), '--workers', '1', '--resume', '--out', str(whole)])
    assert res.returncode == 0 and len(_rows(whole)) == 6, res.stderr[-2000:]


# --------------------------------------------------------------------------- a real cluster
class _Cluster:
    """``dask scheduler`` and two ``dask worker`` processes on localhost, each in a process
    group of its own (killed at the end, whatever happened)."""

    def __init__(self, tmp_path: Path) -> None:
        self.port = _free_port()
        self.address = f'tcp://127.0.0.1:{self.port}'
        self.procs: list[subprocess.Popen] = []
        self.logs = tmp_path
        self._start('scheduler', ['scheduler', '--host', '127.0.0.1', '--port',
                                  str(self.port), '--no-dashboard'])
        self.workers = [self._start(f'worker{i}', [
            'worker', self.address, '--nthreads', '1', '--nworkers', '1', '--host',
            '127.0.0.1', '--no-dashboard', '--death-timeout', '60']) for i in range(2)]

    def _start(self, name: str, args: list[str]) -> subprocess.Popen:
        log = open(self.logs / f'{name}.log', 'w')
        proc = subprocess.Popen([str(BIN / 'dask'), *args], stdout=log, stderr=log,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        self.procs.append(proc)
        return proc

    def wait_for_workers(self, n: int) -> None:
        from distributed import Client
        with Client(self.address, timeout='60s') as client:
            client.wait_for_workers(n, timeout=120)

    def busy_worker(self, timeout: float) -> tuple[list[str], int]:
        """(task keys, worker pid) of a worker that has cells (running or next), as soon as
        one has."""
        from distributed import Client
        deadline = time.monotonic() + timeout
        with Client(self.address, timeout='60s') as client:
            while time.monotonic() < deadline:
                for addr, keys in client.processing().items():
                    if keys:
                        pid = client.run(os.getpid, workers=[addr])[addr]
                        return [str(k) for k in keys], int(pid)
                time.sleep(0.02)
        raise AssertionError(f'no worker took a cell within {timeout} s')

    def kill_pid(self, pid: int) -> None:
        """SIGKILL the process group of the worker process ``pid`` (its nanny and it)."""
        group = os.getpgid(pid)
        for proc in self.workers:
            if proc.pid == group:
                self.kill(proc)
                return
        raise AssertionError(f'worker pid {pid} is not in one of the test\'s groups')

    def kill(self, proc: subprocess.Popen) -> None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()

    def close(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                self.kill(proc)


@pytest.fixture
def cluster(tmp_path):
    c = _Cluster(tmp_path)
    try:
        c.wait_for_workers(2)
        yield c
    finally:
        c.close()


def test_a_scheduler_and_two_workers_give_the_local_clusters_results(tmp_path, cluster):
    # sensor noise seeded per cell: the same numbers on any worker
    spec = _spec(tmp_path, [15000.0, 20000.0, 30000.0, 40000.0], duration=1.5, noise_n=2.0)
    local = tmp_path / 'local'
    res = _sweep(['--spec', str(spec), '--workers', '2', '--quiet', '--out', str(local)])
    assert res.returncode == 0, res.stderr[-2000:]
    remote = tmp_path / 'remote'
    res = _sweep(['--spec', str(spec), '--scheduler', cluster.address, '--quiet', '--out',
                  str(remote)])
    assert res.returncode == 0, res.stderr[-2000:]
    assert comparable(_rows(remote)) == comparable(_rows(local))
    assert len({r['worker'] for r in _rows(remote)}) == 2        # both workers took cells

    # a worker killed in the middle of the sweep: its cell runs again on the other one
    killed = tmp_path / 'killed'
    proc = subprocess.Popen([str(BIN / 'biped-sweep'), '--spec', str(spec), '--scheduler',
                             cluster.address, '--quiet', '--out', str(killed)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)
    try:
        keys, pid = cluster.busy_worker(timeout=300)   # a worker in the middle of a cell
        cluster.kill_pid(pid)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    rows = _rows(killed)
    assert len(rows) == 4 and all(r['error'] == '' for r in rows)
    lost = [r for r in rows if f"biped-cell-{r['key']}" in keys]
    assert lost and not any(r['worker'].endswith(f':{pid}') for r in lost)   # run elsewhere
    assert comparable(rows) == comparable(_rows(local))


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize('axes, words', [
    ({'pad_stifness': [1.0]}, ["unknown axis 'pad_stifness'"]),
    ({'pad_k_v': {'start': 2.0, 'stop': 1.0, 'step': 0.5}}, ['pad_k_v', 'empty range']),
    ({'pad_alpha': [0.5, '.nan']}, ['pad_alpha', 'nan']),
], ids=['unknown-axis', 'empty-range', 'nan'])
def test_a_bad_spec_is_one_line_exit_2_and_nothing_started(tmp_path, axes, words):
    spec = tmp_path / 'spec.yaml'
    text = yaml.safe_dump({'duration': 1.0, 'axes': axes}).replace("'.nan'", '.nan')
    spec.write_text(text)
    out = tmp_path / 'out'
    res = _sweep(['--spec', str(spec), '--out', str(out)], timeout=120)
    assert res.returncode == 2, res.stderr
    err = res.stderr.strip()
    assert err.startswith('biped-sweep: error: ') and '\n' not in err, err
    for w in words:
        assert w in err, err
    assert not out.exists() and res.stdout == ''


def test_an_unreachable_scheduler_is_one_line_and_a_failure(tmp_path):
    address = f'tcp://127.0.0.1:{_free_port()}'       # nothing listens there
    spec = _spec(tmp_path, [20000.0])
    res = _sweep(['--spec', str(spec), '--scheduler', address, '--connect-timeout', '2',
                  '--out', str(tmp_path / 'out')], timeout=120)   # (a bound on a hang only)
    assert res.returncode not in (0, 2), res.stderr
    err = res.stderr.strip()
    assert err.startswith(f'biped-sweep: error: --scheduler {address}: ') and '\n' not in err
    assert not (tmp_path / 'out' / 'results.jsonl').exists()
