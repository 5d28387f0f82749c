"""The CPU wake-up latency request (Linux PM QoS): the pure module on a plain file, the
simulator holding it while it runs, and ``biped-walk --low-latency``."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from biped_bringup import walk
from biped_common import cpu_latency
from biped_common.cpu_latency import (CpuLatencyError, CpuLatencyRequest, current_latency_us)
from ros_helpers import CONFIG, NodeProcess, ros_args


def _fds_on(path: Path | str) -> int:
    """Descriptors of this process open on ``path`` (not all of them: DDS threads of other
    tests may open and close files meanwhile)."""
    n = 0
    for fd in os.listdir('/proc/self/fd'):
        try:
            n += os.readlink(f'/proc/self/fd/{fd}') == str(path)
        except OSError:
            pass
    return n


def _device_usable() -> bool:
    try:
        CpuLatencyRequest(0).release()
    except CpuLatencyError:
        return False
    return True


needs_device = pytest.mark.skipif(not _device_usable(),
                                  reason=f'{cpu_latency.DEVICE} cannot be written here')


# ---------------------------------------------------------------- the pure module
@pytest.mark.parametrize('bound', [0, 250, cpu_latency.MAX_LATENCY_US])
def test_the_bound_is_written_as_a_native_int32_and_held_until_release(tmp_path, bound):
    dev = tmp_path / 'dev'
    dev.write_bytes(b'')
    req = CpuLatencyRequest(bound, str(dev))
    assert req.held and _fds_on(dev) == 1   # the request lives in an open fd
    assert dev.read_bytes() == struct.pack('=i', bound)
    req.release()
    req.release()   # idempotent
    assert not req.held and _fds_on(dev) == 0


def test_a_context_manager_releases_on_exit(tmp_path):
    dev = tmp_path / 'dev'
    dev.write_bytes(b'')
    with CpuLatencyRequest(0, str(dev)) as req:
        assert req.held and _fds_on(dev) == 1
    assert not req.held and _fds_on(dev) == 0


@pytest.mark.parametrize('bound', [-1, cpu_latency.MAX_LATENCY_US + 1, True, 1.5, '0'])
def test_a_bound_out_of_range_or_not_an_integer_is_refused_before_the_device(tmp_path, bound):
    dev = tmp_path / 'dev'   # never created: the value is checked first
    with pytest.raises(CpuLatencyError, match=repr(bound) if not isinstance(bound, int)
                       or isinstance(bound, bool) else str(bound)):
        CpuLatencyRequest(bound, str(dev))
    assert not dev.exists()


def test_a_missing_device_is_one_line_naming_it(tmp_path):
    dev = tmp_path / 'nothing'
    with pytest.raises(CpuLatencyError) as info:
        CpuLatencyRequest(0, str(dev))
    text = str(info.value)
    assert '\n' not in text and str(dev) in text and 'No such file' in text
    assert 'no PM QoS device' in text


def test_a_device_we_may_not_write_says_what_is_needed(tmp_path, monkeypatch):
    def refuse(path, flags, *args):
        raise PermissionError(13, 'Permission denied', path)
    monkeypatch.setattr(cpu_latency.os, 'open', refuse)
    with pytest.raises(CpuLatencyError, match='Permission denied .needs root, or write access'):
        CpuLatencyRequest(0, str(tmp_path / 'dev'))


def test_a_failed_write_leaves_no_descriptor_open(tmp_path):
    with pytest.raises(CpuLatencyError, match='cannot write the CPU latency bound'):
        CpuLatencyRequest(0, '/dev/full')   # opens, every write fails with ENOSPC
    assert _fds_on('/dev/full') == 0


def test_current_latency_reads_one_int32(tmp_path):
    dev = tmp_path / 'dev'
    dev.write_bytes(struct.pack('=i', 123))
    assert current_latency_us(str(dev)) == 123
    dev.write_bytes(b'\x01')
    with pytest.raises(OSError, match='expected 4'):
        current_latency_us(str(dev))


@needs_device
def test_the_kernel_applies_a_held_bound():
    # whatever other processes hold, the bound in force is at most ours while we hold it
    with CpuLatencyRequest(0):
        assert current_latency_us() == 0


# ---------------------------------------------------------------- the simulator node
def _device_fds(pid: int) -> int:
    n = 0
    for fd in Path(f'/proc/{pid}/fd').iterdir():
        try:
            n += os.readlink(fd) == cpu_latency.DEVICE
        except OSError:
            pass
    return n


def _wait_for_log(proc: NodeProcess, text: str, timeout: float = 20.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if text in proc.stderr() + proc.stdout():
            return
        assert proc.poll() is None, proc.stderr()
        time.sleep(0.05)
    raise AssertionError(f'{text!r} not logged within {timeout} s:\n{proc.stderr()}')


@needs_device
def test_the_simulator_holds_the_bound_while_it_runs_and_only_when_asked(ros_env, tmp_path):
    with NodeProcess('biped_sim_node', ros_args({'cpu_latency_us': 0},
                                                CONFIG / 'biped_sim.yaml'),
                     ros_env, tmp_path / 'held') as sim:
        _wait_for_log(sim, 'holding a CPU wake-up latency bound of 0 us')
        assert _device_fds(sim.pid) == 1
        assert current_latency_us() == 0
    with NodeProcess('biped_sim_node', ros_args(None, CONFIG / 'biped_sim.yaml'), ros_env,
                     tmp_path / 'default') as sim:
        _wait_for_log(sim, 'lockstep simulator: dt')
        assert _device_fds(sim.pid) == 0   # the shipped default (-1) requests nothing


def test_a_bound_the_system_refuses_is_a_one_line_parameter_error(ros_env, tmp_path):
    missing = tmp_path / 'no_device'
    code = ('import sys; from biped_common import cpu_latency; '
            f'cpu_latency.DEVICE = {str(missing)!r}; '
            'from biped_sim.sim_node import main; sys.exit(main())')
    proc = subprocess.run([sys.executable, '-c', code, '--ros-args', '--params-file',
                           str(CONFIG / 'biped_sim.yaml'), '-p', 'cpu_latency_us:=0'],
                          env=ros_env, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()
             and 'RTPS_TRANSPORT_SHM' not in ln]
    assert lines == [f"error: parameter 'cpu_latency_us' = 0: cannot request a CPU wake-up "
                     f'latency bound: {missing}: No such file or directory (no PM QoS device: '
                     'not Linux, or a container without /dev access)'], proc.stderr


# ---------------------------------------------------------------- biped-walk --low-latency
def test_low_latency_sets_the_simulator_s_bound_and_an_explicit_set_wins():
    parser = walk.build_parser()
    sim = walk.walk_params(parser.parse_args(['--low-latency']))['biped_sim']['ros__parameters']
    assert sim['cpu_latency_us'] == 0
    args = parser.parse_args(['--low-latency', '--set', 'sim:cpu_latency_us:=50'])
    assert walk.walk_params(args)['biped_sim']['ros__parameters']['cpu_latency_us'] == 50
    plain = walk.walk_params(parser.parse_args([]))['biped_sim']['ros__parameters']
    assert 'cpu_latency_us' not in plain   # the shipped -1: no request


def test_low_latency_that_cannot_be_had_stops_before_anything_starts(tmp_path, monkeypatch,
                                                                     capsys):
    monkeypatch.setattr(cpu_latency, 'DEVICE', str(tmp_path / 'no_device'))
    bag = tmp_path / 'bag'
    assert walk.main(['--low-latency', '--duration', '1', '--bag', str(bag)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        'biped-walk: error: --low-latency: cannot request a CPU wake-up latency bound: '), err
    assert not bag.exists()
