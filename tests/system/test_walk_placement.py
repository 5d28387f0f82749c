"""biped-walk --placement: which CPU each process of the 3-process layout runs on."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from biped_bringup import walk
from biped_bringup.walk import PAIR_BATCH, PAIR_SLOTS, node_cpus
from walk_helpers import running_walk

PAIRED = {'sim': {4}, 'controller': {4}, 'recorder': {4}, 'gait_phase': {6}}


def test_pair_puts_the_hand_over_partners_on_one_cpu_and_the_gait_phase_on_another():
    assert node_cpus('pair', {6, 4}, composed=False, low_latency=False) == PAIRED
    # the first two allowed CPUs, whatever else is allowed; and also with the latency bound
    assert node_cpus('pair', {9, 6, 4}, composed=False, low_latency=True) == PAIRED


@pytest.mark.parametrize('allowed, low_latency, paired', [
    ({0, 1}, False, True),        # a 2-core machine, or --cpus 0,1
    ({0, 1}, True, False),        # idle cores poll: two CPUs in parallel are faster
    ({0, 1, 2, 3}, False, False),  # walks side by side would all pair onto CPUs 0 and 1
    ({3}, False, False),          # --cpus 3: one CPU, nothing to place
])
def test_auto_pairs_only_on_exactly_two_cpus_without_the_latency_bound(
        allowed, low_latency, paired):
    got = node_cpus('auto', allowed, composed=False, low_latency=low_latency)
    assert bool(got) == paired
    if paired:
        assert set(got) == set(PAIR_SLOTS)


def test_none_one_cpu_and_composed_place_nothing():
    assert node_cpus('none', {0, 1}, composed=False, low_latency=False) == {}
    assert node_cpus('pair', {2}, composed=False, low_latency=False) == {}
    assert node_cpus('pair', {0, 1}, composed=True, low_latency=False) == {}


def test_bad_placement_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        walk.build_parser().parse_args(['--placement', 'spread'])
    assert exc.value.code == 2
    assert "--placement: invalid choice: 'spread'" in capsys.readouterr().err


def test_batch_leaves_a_policy_the_user_chose_alone():
    """A thread already SCHED_IDLE (or real-time) is moved but keeps its policy; the others of
    the process become SCHED_BATCH. A child process, so that this test's own threads are
    left alone."""
    import subprocess
    import sys
    code = ('import os, threading, time\n'
            'os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))\n'
            'ev = threading.Event()\n'
            'def other():\n'
            '    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))\n'
            '    ev.wait()\n'
            't = threading.Thread(target=other); t.start(); print("up", flush=True)\n'
            'time.sleep(30)\n')
    proc = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'up'
        time.sleep(0.2)   # the second thread has set its policy
        cpu = min(os.sched_getaffinity(0))
        walk.set_process_affinity(proc.pid, frozenset({cpu}), batch=True)
        threads = _thread_cpus(proc.pid)
        (main,) = [k for k in threads if k.endswith(f'/{proc.pid}')]
        assert threads[main] == ({cpu}, os.SCHED_IDLE), threads
        others = [v for k, v in threads.items() if k != main]
        assert others and all(v == ({cpu}, os.SCHED_BATCH) for v in others), threads
    finally:
        proc.kill()
        proc.wait()


def _thread_cpus(pid: int) -> dict[str, tuple[set[int], int]]:
    """CPU affinity and scheduling policy of every thread of ``pid`` (name -> (CPUs,
    policy)), from /proc."""
    out = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            name = (task / 'comm').read_text().strip()
            tid = int(task.name)
            out[f'{name}/{task.name}'] = (os.sched_getaffinity(tid), os.sched_getscheduler(tid))
        except (OSError, ProcessLookupError):
            continue   # a thread that ended meanwhile
    return out


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason='needs two CPUs')
def test_a_paired_walk_runs_every_thread_of_each_node_on_its_cpu(tmp_path):
    """Walk.wait moves each process to its CPU once it has started, every thread of it (the
    DDS threads the node created included), and makes the simulator's CPU partners
    SCHED_BATCH. Checked on every thread once the loop runs."""
    cpus = sorted(os.sched_getaffinity(0))[:2]
    argv = ['--placement', 'pair', '--duration', '30', '--bag', str(tmp_path / 'bag'), '--quiet']
    with running_walk(argv) as w:   # the loop runs: every node is up
        assert w.cpus == {k: {cpus[slot]} for k, slot in PAIR_SLOTS.items()}
        assert set(w.procs) == set(PAIR_SLOTS)
        for key, proc in w.procs.items():
            threads = _thread_cpus(proc.pid)
            assert len(threads) > 3, (key, threads)   # the DDS threads are there
            policy = os.SCHED_BATCH if key in PAIR_BATCH else os.SCHED_OTHER
            assert all(c == ({cpus[PAIR_SLOTS[key]]}, policy) for c in threads.values()), (
                key, threads)
