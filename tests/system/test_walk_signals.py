"""SIGTERM to biped-walk or biped-sweep (kill, timeout) stops every node they started.

The nodes run in sessions of their own, so nothing but the tool itself can stop them: before,
a terminated biped-walk left its controller and gait-phase node running for ever.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from biped_common.dds import allocate_domain_id, isolated_env

BIN = Path(sys.executable).parent


def _processes_mentioning(text: str) -> list[int]:
    """Pids whose command line contains ``text`` (the walk's temporary directory is in every
    node's --params-file, so a private TMPDIR marks the run's processes)."""
    pids = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / 'cmdline').read_bytes()
        except OSError:
            continue
        if text.encode() in cmdline:
            pids.append(int(entry.name))
    return pids


def _wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, what
        time.sleep(0.1)


def _start(argv: list[str], tmp_path: Path) -> tuple[subprocess.Popen, Path]:
    temp = tmp_path / 'tmp'
    temp.mkdir()
    env = {**isolated_env(allocate_domain_id()), 'TMPDIR': str(temp)}
    proc = subprocess.Popen(argv, env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    return proc, temp


def _terminate_and_check(proc: subprocess.Popen, temp: Path, processes: int) -> str:
    # the nodes are up (their --params-file lies in the walk's directory under TMPDIR)
    _wait_for(lambda: len(_processes_mentioning(str(temp))) >= processes
              or proc.poll() is not None, 60.0, 'the nodes did not start')
    time.sleep(1.0)   # and walking
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=90)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    try:
        _wait_for(lambda: not _processes_mentioning(str(temp)), 10.0,
                  f'nodes left running: {_processes_mentioning(str(temp))}')
    finally:
        for pid in _processes_mentioning(str(temp)):
            os.kill(pid, signal.SIGKILL)
    assert 'Traceback' not in err, err
    return err


def test_sigterm_to_biped_walk_stops_its_nodes(tmp_path):
    proc, temp = _start([str(BIN / 'biped-walk'), '--duration', '60', '--quiet',
                         '--bag', str(tmp_path / 'bag')], tmp_path)
    err = _terminate_and_check(proc, temp, 4)   # recorder, gait phase, controller, sim
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert 'interrupted (SIGTERM), stopping the nodes' in err
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file(), err   # the bag is closed
    end = yaml.safe_load((tmp_path / 'bag' / 'run.yaml').read_text())['end']
    assert end == {'reason': 'interrupted', 'detail': 'SIGTERM', 'recover': None}
    assert list(temp.glob('biped_walk_*')) == []


def test_sigterm_to_biped_sweep_stops_its_walks(tmp_path):
    out = tmp_path / 'sweep'
    proc, temp = _start([str(BIN / 'biped-sweep'), '--backend', 'ros', '--controllers',
                         'impedance', 'computed_torque', '--duration', '60', '--workers', '1',
                         '--quiet',
                         '--out', str(out)], tmp_path)
    err = _terminate_and_check(proc, temp, 4)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert 'biped-sweep: stopped (SIGTERM)' in err
    summary = (out / 'summary.md').read_text()
    assert 'not run: the sweep was stopped' in summary      # the second cell never started
