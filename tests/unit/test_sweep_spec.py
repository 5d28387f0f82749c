"""Sweep spec, axis registry, cell keys, seeds and the result store (pure, no process)."""

from __future__ import annotations

import json

import pytest
import yaml

from biped_bringup.sweep_axes import AXES, AxisContext, cell_overrides, overrides_as_sets
from biped_bringup.sweep_cell import cell_seed
from biped_bringup.sweep_plot import map_facets, plot_map
from biped_bringup.sweep_spec import (
    Spec, SpecError, build_axes, expand_values, grid, load_spec_file,
)
from biped_bringup.sweep_store import ResultStore, comparable


def test_ranges_include_both_ends_and_log_spacing_is_geometric():
    assert expand_values('ground_offset_m', {'start': -0.04, 'stop': 0.04, 'step': 0.005}) == \
        [round(-0.04 + 0.005 * i, 12) for i in range(17)]
    zeta = expand_values('modulation_damping_ratio', {'start': 1, 'stop': 100, 'num': 5,
                                                      'log': True})
    assert zeta[0] == 1.0 and zeta[-1] == pytest.approx(100.0)
    ratios = [b / a for a, b in zip(zeta, zeta[1:])]
    assert max(ratios) == pytest.approx(min(ratios))
    assert expand_values('pad_k_v', 20000) == [20000]


@pytest.mark.parametrize('axes, words', [
    ({'pad_stiffness': [1.0]}, ["unknown axis 'pad_stiffness'"]),
    ({'pad_k_v': []}, ['pad_k_v', 'empty']),
    ({'pad_k_v': {'start': 1.0, 'stop': 0.0, 'step': 0.5}}, ['pad_k_v', 'empty range']),
    ({'pad_k_v': {'start': 1.0, 'stop': 2.0, 'num': 0}}, ['pad_k_v', 'empty range']),
    ({'pad_alpha': [0.5, float('nan')]}, ['pad_alpha', 'nan', 'finite']),
    ({'pad_alpha': {'start': 0.1, 'stop': float('nan'), 'num': 3}}, ['pad_alpha', 'finite']),
    ({'controller': ['walking']}, ["'walking'", 'impedance']),
    ({'pad_k_v': [-1.0]}, ['pad_k_v', '-1.0', 'range']),
    ({'pad_k_v': [2e4, 2e4]}, ['given twice']),
])
def test_bad_axes_are_one_line_naming_the_value(axes, words):
    with pytest.raises(SpecError) as info:
        build_axes(axes)
    text = str(info.value)
    assert '\n' not in text
    for w in words:
        assert w in text


def test_spec_file_keys_are_checked(tmp_path):
    path = tmp_path / 'spec.yaml'
    path.write_text(yaml.safe_dump({'axes': {'pad_k_v': [1.0]}, 'durations': 2.0}))
    with pytest.raises(SpecError, match="unknown key 'durations'"):
        load_spec_file(path)
    path.write_text('axes: {pad_alpha: [.nan]}\n')
    with pytest.raises(SpecError, match='finite'):
        build_axes(load_spec_file(path)['axes'])


def test_axes_map_to_node_parameters_in_ros_names():
    assert cell_overrides({'controller': 'paper_literal'}, AxisContext(step_x=0.18)) == {
        'biped_impedance_controller': {'mode': 'impedance', 'modulation': 'paper_literal'}}
    assert cell_overrides({'ct_swing_wn': 25.0, 'step_height_m': 0.02, 'step_strike': 3},
                          AxisContext(step_x=0.18)) == {
        'biped_impedance_controller': {'ct_swing_natural_frequency': [25.0, 25.0, 400.0]},
        'footing': {'step_height_m': 0.02, 'step_strike': 3}}
    over = cell_overrides({'controller': 'computed_torque', 'ground_offset_m': -0.01,
                           'pad_k_v': 3e4, 'modulation_damping_ratio': 20.0,
                           'touchdown_speed_m_s': 0.3}, AxisContext(step_x=0.18))
    assert over == {
        'biped_impedance_controller': {'mode': 'computed_torque',
                                       'modulation_damping_ratio': 20.0,
                                       'gait.touchdown_speed_m_s': 0.3},
        'biped_sim': {'ground_step_x': [0.18], 'ground_step_height': [-0.01],
                      'pad.k_v': 30000.0}}
    sets = overrides_as_sets(over)
    assert 'sim:pad.k_v:=30000.0' in sets and 'sim:ground_step_height:=[-0.01]' in sets
    assert 'controller:gait.touchdown_speed_m_s:=0.3' in sets
    assert all(a.description for a in AXES.values())


def test_cell_keys_are_stable_and_change_with_what_decides_the_result():
    axes = build_axes({'pad_k_v': [2e4, 4e4]})
    a = [c.key for c in grid(Spec(axes), 0.18, 'v1')]
    assert a == [c.key for c in grid(Spec(dict(axes)), 0.18, 'v1')]
    for other in (grid(Spec(axes, duration=2.0), 0.18, 'v1'),
                  grid(Spec(axes, backend='ros'), 0.18, 'v1'),
                  grid(Spec(axes, seed=1), 0.18, 'v1'),
                  grid(Spec(axes, scenario='flat'), 0.18, 'v1'),
                  grid(Spec(axes), 0.18, 'v2')):
        assert not set(a) & {c.key for c in other}
    # the ground step's x changes only cells that have a ground step
    assert a == [c.key for c in grid(Spec(axes), 0.2, 'v1')]
    with_step = build_axes({'ground_offset_m': [0.01]})
    assert grid(Spec(with_step), 0.18, 'v1')[0].key != grid(Spec(with_step), 0.2, 'v1')[0].key


def test_cell_seeds_depend_only_on_sweep_seed_and_draw_key():
    assert cell_seed(0, 'abc') == cell_seed(0, 'abc')
    assert len({cell_seed(0, 'abc'), cell_seed(1, 'abc'), cell_seed(0, 'abd')}) == 3
    assert 0 <= cell_seed(7, 'x') < 2 ** 32


def test_a_cell_draws_the_same_noise_whatever_the_code_version_and_backend():
    axes = build_axes({'sensor_noise_n': [0.0, 2.0], 'sensor_delay_ms': [0.0]})
    cells = grid(Spec(axes), 0.18, 'v1')
    edited = grid(Spec(axes), 0.18, 'v2')
    on_ros = grid(Spec(axes, backend='ros'), 0.18, 'v1')
    for a, b, c in zip(cells, edited, on_ros):
        assert a.key != b.key and a.key != c.key   # other results: --resume runs them again
        assert a.draw == b.draw == c.draw           # the same draw of the noise
    assert len({c.draw for c in cells}) == 2
    longer = grid(Spec(axes, duration=9.0), 0.18, 'v1')
    assert all(a.draw != b.draw for a, b in zip(cells, longer))


def test_store_appends_rows_and_skips_a_torn_last_line(tmp_path):
    store = ResultStore(tmp_path)
    store.append({'key': 'a', 'metrics': {'x': float('nan'), 'wall_s': 1.0}, 'wall_s': 2.0})
    store.append({'key': 'b', 'metrics': None, 'error': 'boom'})
    with open(store.path, 'a') as fh:
        fh.write('{"key": "c", "metr')          # killed while writing
    rows = store.rows()
    assert [r['key'] for r in rows] == ['a', 'b']
    assert rows[0]['metrics']['x'] is None       # strict JSON: NaN stored as null
    for line in store.path.read_text().splitlines()[:2]:
        json.loads(line)
    assert comparable(rows)['a'] == {'key': 'a', 'metrics': {'x': None}}


def test_map_has_a_panel_per_other_axis_value(tmp_path):
    rows = [{'controller': c, 'ground_offset_m': h, 'pad_k_v': k, 'pad_alpha': 0.5,
             'liftoffs': i % 3 if i % 5 else None}
            for i, (c, h, k) in enumerate((c, h, k) for c in ('impedance', 'computed_torque')
                                          for h in (-0.01, 0.0, 0.01) for k in (2e4, 4e4))]
    axes = ['controller', 'ground_offset_m', 'pad_k_v', 'pad_alpha']
    facets = map_facets(rows, axes, 'ground_offset_m', 'pad_k_v')
    assert [f for f, _ in facets] == [(('controller', 'impedance'),),
                                      (('controller', 'computed_torque'),)]
    assert all(len(r) == 6 for _, r in facets)
    path = tmp_path / 'map.png'
    plot_map(rows, axes, 'ground_offset_m', 'pad_k_v', 'liftoffs', path)
    assert path.stat().st_size > 10_000


def test_a_failing_cell_is_recorded_with_its_error_and_the_sweep_goes_on(tmp_path,
                                                                         monkeypatch):
    """An in-process Dask cluster (threads), the core loop replaced: one cell raises."""
    from distributed import Client, LocalCluster

    from biped_bringup import sweep, sweep_cell

    def fake_core(overrides, scenario, duration, seed):
        if overrides['biped_sim']['pad.k_v'] == 30000.0:
            raise FloatingPointError('simulation diverged at t = 0.5 s')
        return {'steps': 2, 'fallen': False, 'liftoffs': 0, 'max_peak_force_n': 150.0,
                'strikes': [{'liftoffs': 0, 'peak_force_n': 150.0}] * 2}
    monkeypatch.setattr(sweep_cell, 'run_core', fake_core)
    spec = Spec(build_axes({'pad_k_v': [20000.0, 30000.0, 40000.0]}), duration=1.0)
    cells = grid(spec, 0.18, sweep_cell.code_version())
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address='127.0.0.1:0') as cluster, Client(cluster) as client:
        summary = sweep.run_sweep(cells, spec, tmp_path, 1, 0.18, progress=False,
                                  client_cluster=(client, cluster))
    rows = ResultStore(tmp_path).rows()
    assert len(rows) == 3
    bad, = [r for r in rows if r['error']]
    assert bad['axes'] == {'controller': 'impedance', 'pad_k_v': 30000.0}
    assert bad['error'] == 'FloatingPointError: simulation diverged at t = 0.5 s'
    assert bad['metrics'] is None
    assert [c['success'] for c in summary['cells']] == [True, False, True]
    assert 'simulation diverged' in (tmp_path / 'summary.md').read_text()


def test_progress_is_one_line_with_done_failed_elapsed_and_time_left(monkeypatch, capsys):
    from biped_bringup import sweep
    clock = iter([100.0, 110.0, 116.0])
    monkeypatch.setattr(sweep.time, 'monotonic', lambda: next(clock))
    prog = sweep.Progress(total=5, skipped=1, quiet=False)     # t0 = 100
    prog.submitted = 104.0
    prog.cell_done({'cell': 'a', 'error': ''})                 # at 110: 1 of 4 in 6 s
    prog.cell_done({'cell': 'b', 'error': 'RuntimeError: x'})  # at 116: 2 of 4 in 12 s
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        'biped-sweep: cells 2/5 done (1 from the store), 0 failed, elapsed 10 s, left ~18 s [a]',
        'biped-sweep: cell b failed: RuntimeError: x',
        'biped-sweep: cells 3/5 done (1 from the store), 1 failed, elapsed 16 s, left ~12 s [b]']


def test_a_worker_with_other_code_fails_the_cell_naming_both_versions(tmp_path):
    from biped_bringup.sweep_cell import code_version, run_cell
    spec = {'key': 'k', 'cell': 'c', 'axes': {'pad_k_v': 2e4}, 'scenario': 'flat',
            'overrides': {'biped_sim': {'pad.k_v': 2e4}}, 'duration_s': 1.0,
            'backend': 'core', 'seed': 1, 'code_version': '0.0.9+000000000000',
            'out': str(tmp_path)}
    row = run_cell(spec)
    assert row['metrics'] is None
    assert row['error'] == (f'RuntimeError: the worker runs code {code_version()}, the sweep '
                            '0.0.9+000000000000: install the same source on every worker')
