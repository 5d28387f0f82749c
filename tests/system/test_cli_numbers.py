"""Numeric options of the biped-* tools: NaN, infinity and out-of-range values are usage errors
(one line naming the value, exit 2, nothing written), never a traceback, a hang or a run."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from biped_bag import player, recorder
from biped_analysis import plot
from biped_bringup import sweep, walk
from biped_common.cli import cpu_list, finite_float

REPO = Path(__file__).resolve().parents[2]
BAG = str(REPO / 'bags' / 'reference' / 'flat_impedance')


def test_finite_float_takes_numbers_only():
    assert finite_float('2.5') == 2.5 and finite_float('-1e-3') == -1e-3
    for text in ('nan', 'inf', '-inf', '1e400', 'fast'):
        with pytest.raises(argparse.ArgumentTypeError, match=repr(text)):
            finite_float(text)


def test_cpu_list_takes_available_cpus_only():
    import os
    allowed = sorted(os.sched_getaffinity(0))
    first, last = allowed[0], allowed[-1]
    assert cpu_list(str(first)) == {first}
    assert cpu_list(f'{first}-{last}') >= {first, last}
    assert cpu_list(f' {first} , {last}') == {first, last}
    for text, words in (('x', 'is not a CPU list'), ('1-0', 'bad CPU range'),
                        ('-1', 'is not a CPU list'), ('', 'is not a CPU list'),
                        (str(last + 1), f'CPU {last + 1} is not available')):
        with pytest.raises(argparse.ArgumentTypeError, match=words):
            cpu_list(text)


def test_walk_cpus_bind_the_walk_before_anything_starts():
    """biped-walk --cpus sets its own affinity before the nodes start (they inherit it): a
    subprocess, so this test's own affinity is left alone."""
    import os
    import subprocess
    import sys
    cpu = min(os.sched_getaffinity(0))
    code = ('import os, sys\n'
            'from biped_bringup import walk\n'
            'walk._run = lambda args: print(sorted(os.sched_getaffinity(0))) or 0\n'
            f'sys.exit(walk.main(["--cpus", "{cpu}", "--no-record", "--duration", "1"]))\n')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == f'[{cpu}]'


def _run(main, argv):
    try:
        return main(argv)
    except SystemExit as exc:    # argparse's own usage errors
        return exc.code


CASES = [
    ('biped-play', player.main, ['biped-play', BAG, '--rate', 'nan'], "--rate: 'nan'"),
    ('biped-play', player.main, ['biped-play', BAG, '--start', 'nan'], "--start: 'nan'"),
    ('biped-play', player.main, ['biped-play', BAG, '--delay', 'inf'], "--delay: 'inf'"),
    ('biped-play', player.main, ['biped-play', BAG, '--wait-subscribers', '-1'],
     '--wait-subscribers -1.0'),
    ('biped-plot', plot.main, [BAG, '--fps', 'nan', '--out', '{out}'], "--fps: 'nan'"),
    ('biped-plot', plot.main, [BAG, '--speed', '0', '--out', '{out}'],
     '--speed 0: must be in [0.01, 100]'),
    ('biped-record', recorder.main, ['biped-record', '--output', '{out}', '--duration', 'nan'],
     "--duration: 'nan'"),
    ('biped-record', recorder.main, ['biped-record', '--output', '{out}', '--duration', '-1'],
     '--duration -1.0'),
    ('biped-record', recorder.main,
     ['biped-record', '--output', '{out}', '--chunk-interval', 'nan'], "--chunk-interval: 'nan'"),
    # beyond what rclpy / time.sleep take: these failed only once ROS (and the bag) existed
    ('biped-play', player.main, ['biped-play', BAG, '--delay', '1e20'], '--delay 1e+20'),
    ('biped-play', player.main, ['biped-play', BAG, '--depth', '4294967296'],
     '--depth 4294967296'),
    ('biped-play', player.main, ['biped-play', BAG, '--depth', '0'], '--depth 0'),
    ('biped-record', recorder.main,
     ['biped-record', '--output', '{out}', '--chunk-interval', '1e12'],
     '--chunk-interval 1000000000000.0'),
    ('biped-record', recorder.main,
     ['biped-record', '--output', '{out}', '--discovery-interval', '1e12'],
     '--discovery-interval 1000000000000.0'),
    ('biped-record', recorder.main, ['biped-record', '--output', '{out}', '--depth', '1e3'],
     "--depth: invalid int value: '1e3'"),
    ('biped-record', recorder.main,
     ['biped-record', '--output', '{out}', '--depth', '99999999999'], '--depth 99999999999'),
    ('biped-sweep', sweep.main, ['--step-x', 'nan', '--out', '{out}'], "--step-x: 'nan'"),
    ('biped-sweep', sweep.main, ['--pad-k-v', 'inf', '--out', '{out}'], "--pad-k-v: 'inf'"),
    ('biped-walk', walk.main, ['--timeout', 'nan', '--no-record'], "--timeout: 'nan'"),
    ('biped-walk', walk.main, ['--timeout', '-1', '--no-record'], '--timeout -1.0'),
    ('biped-walk', walk.main, ['--duration', 'inf', '--no-record'], "--duration: 'inf'"),
    ('biped-walk', walk.main, ['--cpus', '4096', '--no-record'],
     "--cpus: '4096': CPU 4096 is not available"),
]


@pytest.mark.parametrize('tool, main, argv, named', CASES,
                         ids=[f'{c[0]} {" ".join(c[2][-2:])}' for c in CASES])
def test_bad_number_is_one_line_exit_2_nothing_written(
        tool, main, argv, named, tmp_path, capsys):
    out = tmp_path / 'out'
    code = _run(main, [a.replace('{out}', str(out)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f'{tool}: error: ') and named in last, err
    assert 'Traceback' not in err
    assert not out.exists()
