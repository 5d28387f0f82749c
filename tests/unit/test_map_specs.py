"""Every map spec in config/sweeps/ is a valid biped-sweep spec whose cells all pass the nodes'
parameter checks, and its header names the command that makes the map."""

from pathlib import Path

import pytest

from biped_bringup import sweep
from biped_bringup.sweep_spec import grid

SPECS = sorted((Path(__file__).resolve().parents[2] / 'config' / 'sweeps').glob('*.yaml'))


def test_the_maps_are_there():
    assert {p.stem for p in SPECS} >= {'step_speed', 'zeta', 'pad', 'ct_gains', 'sensor',
                                       'mass'}


@pytest.mark.parametrize('path', SPECS, ids=lambda p: p.stem)
def test_a_map_spec_is_valid_and_documents_its_command(path):
    args = sweep.build_parser().parse_args(['--spec', str(path)])
    spec = sweep.make_spec(args)
    assert spec.backend == 'core'
    cells = grid(spec, sweep.default_step_x(spec.scenario), 'test')
    sweep.check_cells(cells, spec)            # ValueError naming a bad cell
    assert f'--out docs/results/{path.stem}' in path.read_text()


def test_the_step_map_is_the_issues_grid():
    spec = sweep.make_spec(sweep.build_parser().parse_args(
        ['--spec', str(next(p for p in SPECS if p.stem == 'step_speed'))]))
    heights = spec.axes['step_height_m']
    assert min(heights) <= -0.04 and max(heights) >= 0.04 and len(heights) >= 17
    assert len(spec.axes['touchdown_speed_m_s']) >= 5 and 0.25 in spec.axes['touchdown_speed_m_s']
    assert set(spec.axes['controller']) == {
        'impedance', 'paper_literal', 'impedance_no_modulation', 'computed_torque'}
