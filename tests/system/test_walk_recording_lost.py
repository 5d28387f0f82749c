"""A walk whose recording is lost half way (the recorder killed, its file hitting a size limit)
still ends with run.yaml, one line naming the recovery command, and a bag that recovers and
analyses as the run it was (scenario and controller, not ``run ? / ?``).

The size limit stands for a full disk: RLIMIT_FSIZE on biped-walk (inherited by its nodes)
makes the recorder's write fail with EFBIG once its bag file would pass the limit, the same
path through the recorder as ENOSPC (tests/unit/test_bag_disk_full.py has ENOSPC itself, and a
real full tmpfs where the test may mount one). Node logs and run.yaml stay far below it.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from biped_bag import bagio
from biped_common.dds import allocate_domain_id, isolated_env

BIN = Path(sys.executable).parent
LIMIT_BYTES = 3_000_000


def _walk(tmp_path: Path, bag: Path, duration: float, preexec=None) -> subprocess.Popen:
    temp = tmp_path / 'tmp'
    temp.mkdir(exist_ok=True)
    env = {**isolated_env(allocate_domain_id()), 'TMPDIR': str(temp)}
    return subprocess.Popen(
        [str(BIN / 'biped-walk'), '--duration', str(duration), '--quiet', '--bag', str(bag)],
        env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        stdin=subprocess.DEVNULL, preexec_fn=preexec)


def _recorder_pid(temp: Path) -> int | None:
    """The walk's biped-record (its --stats file lies in the walk's directory under TMPDIR)."""
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / 'cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        if any(c.endswith(b'biped-record') for c in cmd[:2]) and str(temp).encode() in b' '.join(
                cmd):
            return int(entry.name)
    return None


def _analyze(bag: Path) -> str:
    done = subprocess.run([str(BIN / 'biped-analyze'), str(bag)], capture_output=True,
                          text=True, timeout=300)
    assert 'Traceback' not in done.stderr, done.stderr
    return done.stdout


def _recover(command: str, bag: Path) -> None:
    argv = command.split()
    assert argv[:2] == ['biped-bag-recover', str(bag)], command
    done = subprocess.run([str(BIN / argv[0]), *argv[1:]], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr


def test_recorder_killed_mid_walk_run_yaml_recovery_and_analysis(tmp_path):
    bag = tmp_path / 'bag'
    proc = _walk(tmp_path, bag, 60.0)
    temp = tmp_path / 'tmp'
    try:
        deadline = time.monotonic() + 120
        # the walk runs once the recorder has written a chunk (closed every second)
        while not (bag / 'bag.mcap').is_file() or (bag / 'bag.mcap').stat().st_size < 20_000:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, 'the walk did not start recording'
            time.sleep(0.2)
        pid = _recorder_pid(temp)
        assert pid is not None
        os.kill(pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    assert err.count('\n') == 1 and 'Traceback' not in err, err
    assert 'recorder exited early with code -9' in err
    assert f'recover the bag with: biped-bag-recover {bag}' in err
    run = yaml.safe_load((bag / 'run.yaml').read_text())
    assert run['scenario'] == 'flat' and run['controller'] == 'impedance'
    assert run['end']['reason'] == 'recorder_lost'
    assert run['end']['recover'] == f'biped-bag-recover {bag}'
    _recover(run['end']['recover'], bag)
    assert bagio.open_bag(bag).message_count > 0
    assert 'run        flat / impedance' in _analyze(bag)


def _file_size_limit() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT_BYTES, LIMIT_BYTES))


def test_bag_that_cannot_grow_stops_the_walk_with_one_line_and_run_yaml(tmp_path):
    bag = tmp_path / 'bag'
    proc = _walk(tmp_path, bag, 20.0, preexec=_file_size_limit)
    try:
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    assert err.count('\n') == 1 and 'Traceback' not in err, err
    assert 'recording failed: write failed (File too large) after t = ' in err, err
    assert f'run.yaml written in {bag}; recover the bag with: biped-bag-recover {bag}' in err
    assert (bag / 'bag.mcap').stat().st_size <= LIMIT_BYTES
    run = yaml.safe_load((bag / 'run.yaml').read_text())
    assert run['end']['reason'] == 'write_failed'
    assert 'File too large' in run['end']['detail']
    # what the bag holds, as data: the recorder's stats, which run.yaml carries
    held = run['recorder']['write_error']
    assert held['disk_full'] is False and held['start_ns'] == 0, held
    t_end = held['end_ns'] * 1e-9
    assert 0.0 < t_end < 20.0
    assert f'after t = {t_end:.3f} s; the bag holds 0..{t_end:.3f} s' in err, err
    out = tmp_path / 'elsewhere'
    _recover(f"{run['end']['recover']} --output {out}", bag)
    info = bagio.open_bag(out)
    # the bag holds 0..X: every clock message from the start up to X, none missing
    assert abs(info.end_ns * 1e-9 - t_end) < 1e-3
    clocks = [t for topic, t, _raw, _type in bagio.read_raw(out, ['/clock'])]
    steps = {b - a for a, b in zip(clocks, clocks[1:])}
    assert len(steps) == 1 and clocks[0] <= min(steps), (clocks[:3], steps)
    assert 0 <= info.end_ns - clocks[-1] < 2 * min(steps)
    assert 'run        flat / impedance' in _analyze(out)   # run.yaml came along
