"""The shipped YAML files and the dataclass defaults are one source of truth: they agree."""

from __future__ import annotations

import dataclasses

import pytest
import yaml

from biped_gait_phase import gait_phase_params
from biped_gait_phase.detector import DetectorParams
from biped_impedance_controller import controller_params
from biped_impedance_controller.controller import ControllerParams
from biped_impedance_controller.gait import GaitParams
from biped_sim import sim_node_params
from biped_sim.contact import PadParams
from biped_sim.sensors import SensorParams
from biped_sim.simulator import SimParams


def _same(a, b) -> bool:
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def _check(cls, values: dict) -> None:
    default = cls()
    for f in dataclasses.fields(cls):
        assert f.name in values, f'{cls.__name__}.{f.name} missing from the YAML'
        assert _same(values[f.name], getattr(default, f.name)), \
            f'{cls.__name__}.{f.name}: YAML {values[f.name]!r} != default ' \
            f'{getattr(default, f.name)!r}'


@pytest.fixture
def load(config_dir):
    def _load(name: str, node: str) -> dict:
        return yaml.safe_load((config_dir / name).read_text())[node]['ros__parameters']
    return _load


def test_controller_yaml_matches_defaults(load):
    values = load('biped_impedance_controller.yaml', 'biped_impedance_controller')
    _check(ControllerParams, values)
    _check(GaitParams, values['gait'])


def test_sim_yaml_matches_defaults(load):
    values = load('biped_sim.yaml', 'biped_sim')
    _check(PadParams, values['pad'])
    _check(SensorParams, values['sensor'])
    _check(SimParams, values)


def test_gait_phase_yaml_matches_defaults(load):
    values = load('biped_gait_phase.yaml', 'biped_gait_phase')
    _check(DetectorParams, values)


#: node-level parameters whose shipped value is deliberately not the ParamSpec default
YAML_CHOICES = {('biped_sim', 'initial.center_com')}   # the shipped robot starts balanced


@pytest.mark.parametrize('yaml_name, node', [
    ('biped_sim.yaml', 'biped_sim'), ('biped_gait_phase.yaml', 'biped_gait_phase'),
    ('biped_impedance_controller.yaml', 'biped_impedance_controller')])
def test_node_parameters_in_the_yaml_match_their_param_specs(load, yaml_name, node):
    specs = {'biped_sim': sim_node_params.NODE_SPECS + sim_node_params.SUPERVISOR_SPECS,
             'biped_gait_phase': gait_phase_params.SUPERVISOR_SPECS + gait_phase_params.NODE_SPECS,
             'biped_impedance_controller': (controller_params.SUPERVISOR_SPECS
                                            + controller_params.NODE_SPECS)}[node]
    values = load(yaml_name, node)
    assert values.get('fast_cdr') is True, f'{yaml_name}: fast_cdr missing or not true'
    for spec in specs:
        value = values
        for part in spec.name.split('.'):
            value = value.get(part, {}) if isinstance(value, dict) else {}
        if value == {} or (node, spec.name) in YAML_CHOICES:
            continue   # not in the YAML: the node uses the default
        assert _same(value, spec.default), \
            f'{yaml_name}: {spec.name} = {value!r} != ParamSpec default {spec.default!r}'
