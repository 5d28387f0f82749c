"""The launch file, built against stand-ins of launch / launch_ros (neither is on PyPI, so a real
``ros2 launch`` cannot run here): it must build, start the three nodes with the shipped
configuration, make them wait for the recorder only with ``record:=true``, and end the launch
when any of its processes exits. What the real launch does with the description is not tested.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LAUNCH_FILE = REPO / 'src' / 'biped_bringup' / 'launch' / 'biped_walk.launch.py'


class _Recorded:
    """Any launch entity: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _module(name: str, **attrs) -> types.ModuleType:
    mod = types.ModuleType(name)
    mod.__dict__.update(attrs)
    return mod


@pytest.fixture
def description(monkeypatch):
    entities = {name: type(name, (_Recorded,), {}) for name in (
        'LaunchDescription', 'DeclareLaunchArgument', 'EmitEvent', 'ExecuteProcess',
        'RegisterEventHandler', 'SetEnvironmentVariable', 'IfCondition', 'OnProcessExit',
        'Shutdown', 'LaunchConfiguration', 'PathJoinSubstitution', 'PythonExpression', 'Node',
        'ParameterValue')}
    shares = {'biped_bringup': REPO, 'biped_model': REPO / 'src' / 'biped_model'}
    fakes = {
        'launch': _module('launch', LaunchDescription=entities['LaunchDescription']),
        'launch.actions': _module('launch.actions', **{k: entities[k] for k in (
            'DeclareLaunchArgument', 'EmitEvent', 'ExecuteProcess', 'RegisterEventHandler',
            'SetEnvironmentVariable')}),
        'launch.conditions': _module('launch.conditions', IfCondition=entities['IfCondition']),
        'launch.event_handlers': _module('launch.event_handlers',
                                         OnProcessExit=entities['OnProcessExit']),
        'launch.events': _module('launch.events', Shutdown=entities['Shutdown']),
        'launch.substitutions': _module('launch.substitutions', **{k: entities[k] for k in (
            'LaunchConfiguration', 'PathJoinSubstitution', 'PythonExpression')}),
        'launch_ros': _module('launch_ros'),
        'launch_ros.actions': _module('launch_ros.actions', Node=entities['Node']),
        'launch_ros.parameter_descriptions': _module('launch_ros.parameter_descriptions',
                                                     ParameterValue=entities['ParameterValue']),
        'ament_index_python': _module('ament_index_python'),
        'ament_index_python.packages': _module(
            'ament_index_python.packages',
            get_package_share_directory=lambda pkg: str(shares[pkg])),
    }
    for name, mod in fakes.items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location('biped_walk_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description(), entities


def _items(desc, kind):
    return [e for e in desc.args[0] if type(e).__name__ == kind]


def _params(node) -> dict:
    out = {}
    for p in node.kwargs['parameters']:
        if isinstance(p, dict):
            out.update(p)
    return out


def test_launch_starts_the_three_nodes_with_the_shipped_configuration(description):
    desc, _ = description
    nodes = {n.kwargs['executable']: n for n in _items(desc, 'Node')}
    assert set(nodes) == {'biped_sim_node', 'biped_gait_phase_node',
                          'biped_impedance_controller_node', 'robot_state_publisher'}
    for exe, node in nodes.items():
        if exe == 'robot_state_publisher':
            continue
        files = [p for p in node.kwargs['parameters'] if isinstance(p, str)]
        assert files and all(Path(f).is_file() for f in files), files
        assert node.kwargs['name'] == exe.removesuffix('_node')
    rsp = _params(nodes['robot_state_publisher'])
    assert rsp['robot_description'].startswith('<?xml') and rsp['use_sim_time'] is True
    args = {a.args[0] for a in _items(desc, 'DeclareLaunchArgument')}
    assert {'scenario', 'controller', 'duration', 'record', 'bag',
            'robot_state_publisher'} <= args


def test_nodes_wait_for_the_recorder_only_when_recording(description):
    """Each reader count is ``2 if record else <default>``, typed int."""
    desc, _ = description
    nodes = {n.kwargs['executable']: n for n in _items(desc, 'Node')}
    for exe, name, default in (('biped_sim_node', 'min_subscribers', '0'),
                               ('biped_gait_phase_node', 'min_phase_readers', '1'),
                               ('biped_impedance_controller_node', 'min_command_readers', '1')):
        value = _params(nodes[exe])[name]
        assert value.kwargs['value_type'] is int
        expression = value.args[0].args[0]
        assert expression[0] == '2 if \'' and expression[-1] == default
        assert type(expression[1]).__name__ == 'LaunchConfiguration'
        assert expression[1].args == ('record',)
    duration = _params(nodes['biped_sim_node'])['duration']
    assert duration.kwargs['value_type'] is float


def test_loop_qos_is_every_loop_nodes_subscription_reliability(description):
    """loop_qos:= (default best_effort, as biped-walk's --loop-qos) goes to each node's
    qos_reliability."""
    desc, _ = description
    nodes = {n.kwargs['executable']: n for n in _items(desc, 'Node')}
    for exe in ('biped_sim_node', 'biped_gait_phase_node', 'biped_impedance_controller_node'):
        value = _params(nodes[exe])['qos_reliability']
        assert type(value).__name__ == 'LaunchConfiguration' and value.args == ('loop_qos',)
    declared = {a.args[0]: a.kwargs for a in _items(desc, 'DeclareLaunchArgument')}
    assert declared['loop_qos']['default_value'] == 'best_effort'


def test_any_process_exiting_ends_the_launch(description):
    desc, _ = description
    handlers = _items(desc, 'RegisterEventHandler')
    targets = {type(h.args[0].kwargs['target_action']).__name__ + ':' +
               h.args[0].kwargs['target_action'].kwargs.get('executable', 'record')
               for h in handlers}
    assert targets == {'Node:biped_sim_node', 'Node:biped_gait_phase_node',
                       'Node:biped_impedance_controller_node', 'ExecuteProcess:record'}
    for h in handlers:
        (event,) = h.args[0].kwargs['on_exit']
        assert type(event.kwargs['event']).__name__ == 'Shutdown'
