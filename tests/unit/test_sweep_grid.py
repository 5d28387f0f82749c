"""biped-sweep without walks: the grid, the walk command line of a cell, bad options."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from biped_bringup import sweep
from biped_bringup.sweep import default_step_x
from biped_bringup.sweep_cell import walk_argv
from biped_bringup.sweep_spec import Spec, SpecError, build_axes, grid


def _cells(controllers, offsets, k_vs, alphas):
    axes = build_axes({'controller': controllers, 'ground_offset_m': offsets,
                       'pad_k_v': k_vs, 'pad_alpha': alphas})
    return grid(Spec(axes), 0.18, 'test')


def _cell_spec(cell, **extra):
    return {'overrides': cell.overrides, 'scenario': 'uneven', 'duration_s': 2.0, **extra}


def test_grid_is_the_full_product_with_unique_names():
    cells = _cells(['impedance', 'computed_torque'], [-0.01, 0.0, 0.01], [2e4, 4e4], [0.5])
    assert len(cells) == 12
    assert len({c.name for c in cells}) == 12 and len({c.key for c in cells}) == 12
    assert cells[0].values == {'controller': 'impedance', 'ground_offset_m': -0.01,
                               'pad_k_v': 2e4, 'pad_alpha': 0.5}
    # the directory names of the sweeps before the axis registry
    assert cells[0].name == 'impedance_off-0.010_kv20000_a0.5'


def test_bad_cells_are_rejected_with_the_value():
    with pytest.raises(SpecError, match='walking'):
        _cells(['walking'], [0.0], [2e4], [0.5])
    with pytest.raises(SpecError, match='-1'):
        _cells(['impedance'], [0.0], [-1.0], [0.5])


def test_step_lies_in_the_gap_between_first_and_second_foothold():
    # uneven gait: feet 0.12 m apart, 0.1 m soles -> gap [0.17, 0.19] m
    assert default_step_x('uneven') == pytest.approx(0.18)


def test_walk_argv_sets_pad_and_ground_of_the_simulator(tmp_path):
    cell, = _cells(['impedance'], [-0.01], [3e4], [0.4])
    argv = walk_argv(_cell_spec(cell), tmp_path / 'b')
    assert argv[argv.index('--controller') + 1] == 'impedance'
    sets = [argv[i + 1] for i, a in enumerate(argv) if a == '--set']
    assert 'sim:pad.k_v:=30000.0' in sets and 'sim:pad.alpha:=0.4' in sets
    assert 'sim:ground_step_x:=[0.18]' in sets and 'sim:ground_step_height:=[-0.01]' in sets


def test_walk_argv_pins_a_cell_to_its_cpu(tmp_path):
    cell, = _cells(['impedance'], [0.0], [2e4], [0.5])
    argv = walk_argv(_cell_spec(cell, cpu=1), tmp_path / 'b')
    assert argv[argv.index('--cpus') + 1] == '1'
    side_by_side = walk_argv(_cell_spec(cell), tmp_path / 'b')
    assert '--cpus' not in side_by_side
    # unpinned walks running side by side must not all pair onto the same two CPUs
    assert side_by_side[side_by_side.index('--placement') + 1] == 'none'
    alone = walk_argv(_cell_spec(cell, alone=True), tmp_path / 'b')
    assert '--placement' not in alone and '--cpus' not in alone
    assert '--placement' not in argv   # one CPU: nothing to place


@pytest.fixture
def no_walks(monkeypatch):
    """biped-sweep.main with the sweep itself replaced: a check that fails to stop the run
    fails the test at once instead of starting walks."""
    def refuse(*_args, **_kwargs):
        pytest.fail('the sweep started although an option was bad')
    monkeypatch.setattr(sweep, 'run_sweep', refuse)
    return sweep.main


@pytest.mark.parametrize('options, words', [
    (['--backend', 'ros', '--set', 'bogus'], ["--set 'bogus'", 'NODE:PARAM:=VALUE']),
    (['--backend', 'ros', '--set', 'nobody:x:=1'], ["unknown node 'nobody'"]),
    (['--backend', 'ros', '--set', 'sim:pad:=3'], ["'pad' is a group"]),
    (['--set', 'sim:pad.k_v:=3'], ['--set applies to the ros backend']),
    (['--controllers', 'impedance', 'impedance'], ['--controllers', "'impedance' given twice"]),
    (['--ground-offsets', '0.0', '-0.0'], ['--ground-offsets', 'given twice']),
    (['--pad-k-v', '20000', '20000.0000001'], ['pad_k_v', 'cells/impedance_off+0.000']),
    (['--plot-map', 'pad_k_v', 'nope', 'steps'],
     ["--plot-map pad_k_v nope steps: 'nope' is not an axis"]),
    (['--plot-map', 'pad_k_v', 'pad_k_v', 'steps'], ['two different axes needed']),
    (['--plot-map', 'pad_k_v', 'pad_alpha', 'nope'], ["unknown metric 'nope'"]),
    (['--plot-footing', 'pad_k_v', 'nope'], ["--plot-footing pad_k_v nope: 'nope' is not"]),
    (['--plot-footing', 'pad_k_v', 'pad_k_v'], ['two different axes needed']),
    (['--plot-curve', 'nope'], ["--plot-curve nope: 'nope' is not an axis"]),
], ids=['set-syntax', 'set-node', 'set-group', 'set-core', 'dup-controller', 'dup-offset',
        'same-name', 'map-axis', 'map-same', 'map-metric', 'footing-axis', 'footing-same',
        'curve-axis'])
def test_bad_options_fail_before_anything_is_created(no_walks, tmp_path, capsys, options,
                                                     words):
    out = tmp_path / 'sweep'
    argv = ['--controllers', 'impedance', '--duration', '0.5', *options, '--out', str(out)]
    assert no_walks(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('biped-sweep: error: ') and '\n' not in err
    for word in words:
        assert word in err
    assert not out.exists()


def test_pin_with_more_workers_than_cpus_is_a_usage_error(no_walks, tmp_path, capsys):
    n = len(os.sched_getaffinity(0))
    out = tmp_path / 'sweep'
    assert no_walks(['--controllers', 'impedance', '--pin', '--workers', str(n + 1),
                     '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f'biped-sweep: error: --pin with --workers {n + 1}: only {n} ')
    assert '\n' not in err and not out.exists()


def test_unusable_out_is_a_usage_error(no_walks, tmp_path, capsys):
    a_file = tmp_path / 'file'
    a_file.write_text('x')
    for out, word in ((a_file, 'not a directory'), (Path('/proc/x'), 'cannot create'),
                      (a_file / 'sub', 'is not a directory')):
        assert no_walks(['--controllers', 'impedance', '--out', str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f'biped-sweep: error: --out {out}: ') and word in err, err
        assert '\n' not in err
    assert a_file.read_text() == 'x'
