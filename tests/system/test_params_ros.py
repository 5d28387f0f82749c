"""biped_common.params_ros: declaration from dataclasses, ranges, arrays, enums, one-line errors.

In-process: each test makes a node in its own rclpy Context with parameter overrides (what a
YAML file or ``-p`` would give), no subprocess.
"""

from __future__ import annotations

from dataclasses import dataclass

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from biped_common.params_ros import (ParameterError, ParamSpec, build_dataclass,
                                     declare_parameters, default_use_sim_time,
                                     exit_on_parameter_error, specs_for_dataclass)


@dataclass(frozen=True)
class Demo:
    gain: float = 2.0
    count: int = 3

    def __post_init__(self) -> None:
        if self.gain > 10.0 * self.count:
            raise ValueError(f'Demo.gain ({self.gain}) must not exceed 10 * count')


TABLE = {'gain': dict(description='a gain [1]', low=0.0, high=100.0),
         'count': dict(description='a count', low=1, high=50)}
EXTRA = [
    ParamSpec('mode', 'lockstep', 'mode', choices=('lockstep', 'realtime')),
    ParamSpec('pair', (0.0, 0.0), 'two numbers [m]', low=-1.0, high=1.0, length=2),
    ParamSpec('steps', (), 'free list [m]', element=float, low=-5.0, high=5.0),
]


@pytest.fixture
def make_node():
    made = []

    def factory(**overrides):
        ctx = Context()
        rclpy.init(context=ctx)
        params = [Parameter(k, value=v) for k, v in overrides.items()]
        node = Node('params_test', context=ctx, parameter_overrides=params)
        made.append((ctx, node))
        return node

    yield factory
    for ctx, node in made:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def specs():
    return specs_for_dataclass(Demo, TABLE, prefix='demo.') + EXTRA


def test_defaults_come_from_the_dataclass_and_descriptors_carry_ranges(make_node):
    node = make_node()
    values = declare_parameters(node, specs())
    assert values == {'demo.gain': 2.0, 'demo.count': 3, 'mode': 'lockstep',
                      'pair': (0.0, 0.0), 'steps': ()}
    desc = node.describe_parameter('demo.gain')
    assert desc.read_only
    assert desc.floating_point_range[0].from_value == 0.0
    assert desc.floating_point_range[0].to_value == 100.0
    assert node.describe_parameter('demo.count').integer_range[0].to_value == 50
    assert 'one of lockstep, realtime' in node.describe_parameter('mode').additional_constraints
    demo = build_dataclass(Demo, specs()[:2], values)
    assert demo == Demo()


def test_overrides_are_read_back(make_node):
    node = make_node(**{'demo.gain': 5.0, 'mode': 'realtime', 'pair': [0.5, -0.5],
                        'steps': [1.0, 2.0, 3.0]})
    values = declare_parameters(node, specs())
    assert values['demo.gain'] == 5.0 and values['mode'] == 'realtime'
    assert values['pair'] == (0.5, -0.5) and values['steps'] == (1.0, 2.0, 3.0)


@pytest.mark.parametrize('overrides, name, shown, reason', [
    ({'demo.gain': -1.0}, 'demo.gain', '-1.0', 'out of range'),
    ({'demo.gain': float('nan')}, 'demo.gain', 'nan', ''),
    ({'demo.count': 0}, 'demo.count', '0', 'out of range'),
    ({'demo.gain': 3}, 'demo.gain', '3', 'expected a double'),
    ({'mode': 'fast'}, 'mode', "'fast'", 'expected one of lockstep, realtime'),
    ({'pair': [0.1]}, 'pair', '[0.1]', 'expected exactly 2 elements, got 1'),
    ({'pair': [0.1, 7.0]}, 'pair', '[0.1, 7.0]', 'out of range'),
    ({'steps': [1.0, float('inf')]}, 'steps', '[1.0, inf]', 'must be finite'),
])
def test_invalid_values_raise_one_clear_error(make_node, overrides, name, shown, reason):
    node = make_node(**overrides)
    with pytest.raises(ParameterError) as err:
        declare_parameters(node, specs())
    line = str(err.value)
    assert line.startswith(f"error: parameter '{name}' = {shown}: ")
    assert reason in line
    assert '\n' not in line


def test_dataclass_rule_names_the_parameter(make_node):
    node = make_node(**{'demo.gain': 40.0, 'demo.count': 2})
    values = declare_parameters(node, specs())
    with pytest.raises(ParameterError) as err:
        build_dataclass(Demo, specs()[:2], values)
    assert str(err.value).startswith("error: parameter 'demo.gain' = 40.0: Demo.gain (40.0)")


def test_table_must_cover_the_dataclass():
    with pytest.raises(ValueError, match='missing'):
        specs_for_dataclass(Demo, {'gain': TABLE['gain']})
    with pytest.raises(ValueError, match='unknown'):
        specs_for_dataclass(Demo, dict(TABLE, bogus={'description': 'x'}))


def test_exit_on_parameter_error_prints_one_line_and_exits_2(capsys):
    with pytest.raises(SystemExit) as err:
        exit_on_parameter_error(ParameterError('pad.k_v', -1.0, 'out of range: in [1.0, 1e8]'))
    assert err.value.code == 2
    assert capsys.readouterr().err == "error: parameter 'pad.k_v' = -1.0: out of range: " \
                                      'in [1.0, 1e8]\n'


def test_use_sim_time_default_respects_an_override(make_node):
    node = make_node()
    default_use_sim_time(node, True)
    assert node.get_parameter('use_sim_time').value is True
    node = make_node(use_sim_time=False)
    default_use_sim_time(node, True)
    assert node.get_parameter('use_sim_time').value is False


def _bound_cases():
    import dataclasses
    from biped_gait_phase.detector import DetectorParams
    from biped_gait_phase.gait_phase_params import DETECTOR_TABLE
    from biped_impedance_controller.controller import ControllerParams
    from biped_impedance_controller.controller_params import CONTROLLER_TABLE
    from biped_sim.contact import PadParams
    from biped_sim.sensors import SensorParams
    from biped_sim.sim_node_params import PAD_TABLE, SENSOR_TABLE, SIM_TABLE
    from biped_sim.simulator import SimParams
    # hysteresis pairs: a bound of one is fine, both at once are not the point here
    cross = {'make_threshold_n', 'break_threshold_n'}
    for cls, table in ((ControllerParams, CONTROLLER_TABLE), (SimParams, SIM_TABLE),
                       (PadParams, PAD_TABLE), (DetectorParams, DETECTOR_TABLE),
                       (SensorParams, SENSOR_TABLE)):
        fields = {f.name for f in dataclasses.fields(cls)}
        for name, spec in table.items():
            if name in fields and name not in cross:
                for bound in ('low', 'high'):
                    if bound in spec:
                        yield cls, name, bound, spec


@pytest.mark.parametrize('cls, name, bound, spec', list(_bound_cases()),
                         ids=[f'{c.__name__}.{n}.{b}' for c, n, b, _ in _bound_cases()])
def test_every_declared_range_bound_is_a_valid_value(cls, name, bound, spec):
    """``ros2 param describe`` shows each range; its ends must be values the node accepts
    (a descriptor of [0, 1] for a parameter that must be > 0 misled)."""
    value = spec[bound]
    cls(**{name: (value,) * spec['length'] if 'length' in spec else value})
