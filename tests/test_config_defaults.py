"""The shipped YAML files and the dataclass defaults are one source of truth: they agree."""

from __future__ import annotations

import dataclasses

import pytest
import yaml

from biped_gait_phase.detector import DetectorParams
from biped_impedance_controller.controller import ControllerParams
from biped_impedance_controller.gait import GaitParams
from biped_sim.contact import PadParams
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
    _check(SimParams, values)


def test_gait_phase_yaml_matches_defaults(load):
    values = load('biped_gait_phase.yaml', 'biped_gait_phase')
    _check(DetectorParams, values)
