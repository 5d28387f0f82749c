"""Scenario files for `ros2 launch` equal what biped-walk derives from biped_bringup.scenarios."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from biped_bringup.scenarios import SCENARIOS, get_scenario, scenario_params
from biped_bringup.walk import WalkError, apply_sets, build_parser, walk_params


@pytest.mark.parametrize('name', sorted(SCENARIOS))
def test_launch_scenario_file_matches_walk(name, config_dir):
    expected = scenario_params(get_scenario(name), 'impedance', 1.0, 'lockstep')
    expected['biped_sim']['ros__parameters'].pop('duration')
    expected['biped_sim']['ros__parameters'].pop('mode')
    expected['biped_impedance_controller']['ros__parameters'].pop('mode')
    assert yaml.safe_load((config_dir / 'scenarios' / f'{name}.yaml').read_text()) == expected


def test_uneven_ground_edges_fall_between_the_soles():
    sc = get_scenario('uneven')
    spacing, half_foot = sc.gait.first_step_length_m, 0.05
    feet = [spacing * k for k in range(6)]
    for x in feet:  # no sole straddles an edge
        heel, toe = x - half_foot, x + half_foot
        assert sc.ground.height(heel + 1e-9) == sc.ground.height(toe - 1e-9)
    heights = [sc.ground.height(x) for x in feet[:4]]
    assert heights == [0.0, 0.0, -0.01, 0.01]  # 2nd gait 1 cm lower, 3rd 2 cm above that


def test_unknown_scenario_and_bad_set():
    with pytest.raises(ValueError, match="unknown scenario 'moon'"):
        get_scenario('moon')
    with pytest.raises(WalkError, match='NODE:PARAM:=VALUE'):
        apply_sets({}, ['sim.pad.k_v=3'])
    with pytest.raises(WalkError, match="unknown node 'robot'"):
        apply_sets({}, ['robot:x:=1.0'])
    params = {}
    apply_sets(params, ['sim:pad.k_v:=30000.0'])
    assert params['biped_sim']['ros__parameters']['pad']['k_v'] == 30000.0


@pytest.mark.parametrize('item, message', [
    ('controller:x:=[unclosed', "value '[unclosed' is not valid YAML"),
    ('controller:x:={a: 1}', 'is a mapping; set each parameter on its own'),
    ('controller:gait..swing_s:=1.0', "empty name in 'gait..swing_s'"),
])
def test_set_values_that_are_no_parameter_value(item, message):
    with pytest.raises(WalkError, match=re.escape(message)):
        apply_sets({}, [item])


def test_set_cannot_turn_a_parameter_into_a_group_or_back():
    params: dict = {}
    apply_sets(params, ['controller:a:=1'])
    with pytest.raises(WalkError, match="'a' is a parameter, not a group"):
        apply_sets(params, ['controller:a.b:=2'])
    apply_sets(params, ['controller:g.b:=2'])
    with pytest.raises(WalkError, match="'g' is a group of parameters"):
        apply_sets(params, ['controller:g:=3'])
    assert params['biped_impedance_controller']['ros__parameters'] == {'a': 1, 'g': {'b': 2}}


@pytest.mark.parametrize('argv, message', [
    # the scenario's own parameters are what --set is checked against, before anything starts
    (['--set', 'controller:gait.swing_s.x:=1'], "'gait.swing_s' is a parameter, not a group"),
    (['--set', 'controller:x:=[unclosed'], 'is not valid YAML'),
    (['--bag', '/proc/x/bag'], '--bag /proc/x/bag: cannot create a directory in /proc'),
    (['--no-record', '--compress'], '--compress has no effect with --no-record'),
    (['--no-record', '--bag', 'b'], '--bag has no effect with --no-record'),
])
def test_walk_usage_errors_are_one_line_before_anything_starts(capsys, tmp_path, argv,
                                                               message):
    from biped_bringup import walk
    assert walk.main(['--duration', '0.5', *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith('biped-walk: error: ') and message in err, err
    assert err.count('\n') == 1, err


def test_bad_set_is_a_usage_error_before_anything_starts(capsys):
    from biped_bringup import walk
    assert walk.main(['--set', 'robot:x:=1.0', '--no-record']) == 2
    err = capsys.readouterr().err
    assert err == "biped-walk: error: --set 'robot:x:=1.0': unknown node 'robot' " \
                  "(expected sim, controller, gait_phase)\n"


@pytest.mark.parametrize('item, line', [
    ('controller:mode:=bogus', "controller: parameter 'mode' = 'bogus': "),
    # a value of another type than the shipped YAML's: rcl silently kept the shipped value
    # when it came in a second params file, so each node gets one merged file
    ('sim:torque_limit:=abc', "sim: parameter 'torque_limit' = 'abc': expected a double"),
])
def test_a_value_a_node_rejects_is_a_usage_error_too(tmp_path, item, line):
    """The node finds the bad value (it owns the parameter's range); biped-walk passes its
    one line on and exits 2, like a bad option."""
    import subprocess
    import sys
    from pathlib import Path

    from biped_common.dds import allocate_domain_id, isolated_env
    walk = Path(sys.executable).parent / 'biped-walk'
    res = subprocess.run([str(walk), '--no-record', '--quiet', '--duration', '0.2', '--set',
                          item], env=isolated_env(allocate_domain_id()),
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "biped-walk: error: " + line), res.stderr
    assert 'Traceback' not in res.stderr and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('sets, period', [
    ([], None),                                                  # the shipped 1 ms throughout
    (['sim:steps_per_control:=4'], 0.002),
    (['sim:dt:=0.001'], 0.002),
    (['sim:dt:=1e-3'], 0.002),                  # YAML 1.2 / rcl float (PyYAML: a string)
    (['sim:dt:=0.00025', 'sim:steps_per_control:=4'], 0.001),
    (['sim:steps_per_control:=4', 'controller:control_period_s:=0.004'], 0.004),  # as given
    (['sim:steps_per_control:=four'], None),              # the simulator rejects it, not us
])
def test_walk_gives_the_controller_the_simulators_control_period(sets, period):
    args = build_parser().parse_args([arg for s in sets for arg in ('--set', s)])
    ctl = walk_params(args).get('biped_impedance_controller', {}).get('ros__parameters', {})
    assert ctl.get('control_period_s') == (pytest.approx(period) if period else None)


def test_default_bags_of_runs_in_the_same_second_do_not_collide(tmp_path, monkeypatch):
    from biped_bringup.walk import default_bag
    monkeypatch.chdir(tmp_path)
    first = default_bag('flat', 'impedance')
    assert first.parent == Path('bags') and first.name.startswith('flat_impedance_')
    assert first.is_dir()   # reserved: created, empty
    second = default_bag('flat', 'impedance')
    if second.name[:-2] == first.name:     # (unless the second ticked over meanwhile)
        assert second.name == first.name + '_2'
    assert second.is_dir() and second != first and not any(second.iterdir())


def test_set_values_are_read_as_rcl_reads_them():
    """rcl's parameter parser takes 1e-3 for a double; PyYAML (YAML 1.1) kept it a string,
    which then escaped biped-walk's own checks. Quoted, it stays a string."""
    args = build_parser().parse_args(['--set', 'sim:dt:=1e-3', '--set', 'sim:pad.k_v:=2E4',
                                      '--set', 'sim:initial.foot_x:=[1e-2, -1e-2]',
                                      '--set', "sim:mode:='1e3'"])
    sim = walk_params(args)['biped_sim']['ros__parameters']
    assert sim['dt'] == 0.001 and sim['pad']['k_v'] == 20000.0
    assert sim['initial']['foot_x'] == [0.01, -0.01] and sim['mode'] == '1e3'
