"""The launch file, built against stand-ins of launch / launch_ros (neither is on PyPI, so a real
``ros2 launch`` cannot run here): it must build, start the three nodes with the shipped
configuration, make them wait for the recorder only with ``record:=true``, and end the launch
when any of its processes exits, naming it and failing when it failed.

The stand-ins keep the rule of the oldest Jazzy ``launch`` (3.4.0 to 3.4.4): every argument
that is a substitution list (``SomeSubstitutionsType``) holds only ``str`` and ``Substitution``
items, else ``normalize_to_list_of_substitutions`` raises ``TypeError: Failed to normalize given
item of type '<class 'list'>' ...`` and the launch file does not load. Where the real ``launch``
and the installed package are importable, the last test loads the file with it as well.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LAUNCH_FILE = REPO / 'src' / 'biped_bringup' / 'launch' / 'biped_walk.launch.py'


class _Substitution:
    """Stand-in of ``launch.Substitution``."""


def normalize_to_list_of_substitutions(subs) -> list:
    """``launch.utilities.normalize_to_list_of_substitutions`` of launch 3.4.3: a str, a
    Substitution, or an iterable of those (no list inside the list)."""
    def normalize(x):
        if isinstance(x, (_Substitution, str)):
            return x
        raise TypeError(f"Failed to normalize given item of type '{type(x)}', when only "
                        "'str' or 'launch.Substitution' were expected.")
    if isinstance(subs, (str, _Substitution)):
        return [subs]
    return [normalize(y) for y in subs]


#: each stand-in's arguments in order, and which of them are substitution lists (launch 3.4.3,
#: launch_ros 0.26.6 signatures); ``cmd`` of ExecuteProcess is a list of substitution lists
_SIGNATURES = {
    'LaunchConfiguration': (('variable_name', 'default'), {'variable_name', 'default'}),
    'PathJoinSubstitution': (('substitutions',), {'substitutions'}),
    'PythonExpression': (('expression',), {'expression'}),
    'DeclareLaunchArgument': (('name',), {'default_value'}),
    'IfCondition': (('predicate_expression',), {'predicate_expression'}),
    'SetEnvironmentVariable': (('name', 'value'), {'name', 'value'}),
    'LogInfo': ((), {'msg'}),
    'ParameterFile': (('param_file', 'allow_substs'), {'param_file'}),
    'Node': ((), {'package', 'executable', 'name', 'namespace'}),
}
_SUBSTITUTIONS = ('LaunchConfiguration', 'PathJoinSubstitution', 'PythonExpression')


class _Recorded:
    """Any launch entity: keeps its arguments, and normalises its substitution lists as the
    real one would."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs
        order, substitution_lists = _SIGNATURES.get(type(self).__name__, ((), set()))
        named = dict(zip(order, args)) | kwargs
        for key in substitution_lists:
            if named.get(key) is not None:
                normalize_to_list_of_substitutions(named[key])
        for item in named.get('cmd', ()) if type(self).__name__ == 'ExecuteProcess' else ():
            normalize_to_list_of_substitutions(item)
        for param in named.get('parameters', ()):
            if not isinstance(param, (dict, _Recorded)):   # a path: launch_ros' ParameterFile
                normalize_to_list_of_substitutions(param)


def _module(name: str, **attrs) -> types.ModuleType:
    mod = types.ModuleType(name)
    mod.__dict__.update(attrs)
    return mod


@pytest.fixture
def description(monkeypatch):
    entities = {name: type(name, (_Recorded,) + ((_Substitution,) if name in _SUBSTITUTIONS
                                                 else ()), {}) for name in (
        'LaunchDescription', 'DeclareLaunchArgument', 'EmitEvent', 'ExecuteProcess', 'LogInfo',
        'OpaqueFunction', 'RegisterEventHandler', 'SetEnvironmentVariable', 'IfCondition',
        'OnProcessExit', 'Shutdown', 'LaunchConfiguration', 'PathJoinSubstitution',
        'PythonExpression', 'Node', 'ParameterFile', 'ParameterValue')}
    shares = {'biped_bringup': REPO, 'biped_model': REPO / 'src' / 'biped_model'}
    fakes = {
        'launch': _module('launch', LaunchDescription=entities['LaunchDescription']),
        'launch.actions': _module('launch.actions', **{k: entities[k] for k in (
            'DeclareLaunchArgument', 'EmitEvent', 'ExecuteProcess', 'LogInfo', 'OpaqueFunction',
            'RegisterEventHandler', 'SetEnvironmentVariable')}),
        'launch.conditions': _module('launch.conditions', IfCondition=entities['IfCondition']),
        'launch.event_handlers': _module('launch.event_handlers',
                                         OnProcessExit=entities['OnProcessExit']),
        'launch.events': _module('launch.events', Shutdown=entities['Shutdown']),
        'launch.substitutions': _module('launch.substitutions',
                                        **{k: entities[k] for k in _SUBSTITUTIONS}),
        'launch_ros': _module('launch_ros'),
        'launch_ros.actions': _module('launch_ros.actions', Node=entities['Node']),
        'launch_ros.parameter_descriptions': _module(
            'launch_ros.parameter_descriptions', ParameterFile=entities['ParameterFile'],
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
    entities['module'] = module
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
        for p in node.kwargs['parameters']:   # the scenario file: <config>/scenarios/<arg>.yaml
            if type(p).__name__ == 'ParameterFile':
                head, arg, tail = p.args[0]
                assert arg.args == ('scenario',) and tail == '.yaml'
                assert (Path(head) / 'flat.yaml').is_file()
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
                       'Node:biped_impedance_controller_node', 'ExecuteProcess:record',
                       'Node:robot_state_publisher'}
    for h in handlers:
        assert callable(h.args[0].kwargs['on_exit'])


class _Exited:
    def __init__(self, returncode):
        self.returncode = returncode


class _Context:
    def __init__(self, is_shutdown):
        self.is_shutdown = is_shutdown


def _on_exit_of(desc, executable):
    for h in _items(desc, 'RegisterEventHandler'):
        if h.args[0].kwargs['target_action'].kwargs.get('executable', 'record') == executable:
            return h.args[0].kwargs['on_exit']
    raise AssertionError(executable)


def test_a_node_that_fails_stops_the_launch_names_itself_and_fails_it(description):
    """``controller:=bogus`` (exit 2): a log line and a Shutdown naming the node and its code,
    then the exception that makes launch's run() return 1."""
    desc, entities = description
    actions = _on_exit_of(desc, 'biped_impedance_controller_node')(_Exited(2), _Context(False))
    log, emit, fail = actions
    reason = 'biped_impedance_controller exited with code 2'
    assert log.kwargs['msg'] == reason + ': stopping the launch'
    assert emit.kwargs['event'].kwargs['reason'] == reason
    with pytest.raises(entities['module'].ProcessFailed, match='exited with code 2'):
        fail.kwargs['function'](None, *fail.kwargs['args'])


def test_a_finished_simulator_ends_the_launch_cleanly_and_stopped_nodes_change_nothing(
        description):
    desc, _ = description
    on_exit = _on_exit_of(desc, 'biped_sim_node')
    (emit,) = on_exit(_Exited(0), _Context(False))
    assert emit.kwargs['event'].kwargs['reason'] == 'biped_sim finished'
    # SIGINT'ed by the launch's own shutdown: exit codes then are not failures
    assert on_exit(_Exited(-2), _Context(True)) is None
    assert _on_exit_of(desc, 'biped_gait_phase_node')(_Exited(1), _Context(True)) is None


def test_an_unknown_scenario_stops_the_launch_before_any_process(description, monkeypatch):
    """launch_ros only warns about a parameter file that is not there, and the walk would run
    on the nodes' defaults; the check comes before every process in the description."""
    desc, entities = description
    module = entities['module']
    entries = list(desc.args[0])
    check = next(e for e in entries if type(e).__name__ == 'OpaqueFunction')
    first_process = min(entries.index(e) for e in entries
                        if type(e).__name__ in ('Node', 'ExecuteProcess'))
    assert entries.index(check) < first_process
    function, (scenarios,) = check.kwargs['function'], check.kwargs['args']

    def chosen(name):
        monkeypatch.setattr(module, 'LaunchConfiguration', lambda _arg: types.SimpleNamespace(
            perform=lambda _context: name))

    chosen('uneven')
    assert function(None, scenarios) is None
    chosen('rough')
    with pytest.raises(module.ProcessFailed, match=r"scenario:=rough: no .*rough\.yaml "
                                                   r"\(scenarios: flat, spaced, uneven\)"):
        function(None, scenarios)


def test_every_launch_argument_has_a_description(description):
    """``ros2 launch --show-args`` prints 'no description given' for one without."""
    desc, _ = description
    for arg in _items(desc, 'DeclareLaunchArgument'):
        assert arg.kwargs.get('description', '').strip(), arg.args[0]


def test_the_stand_ins_refuse_a_list_nested_in_a_substitution_list():
    """What launch < 3.4.5 does with the scenario path as it was written once:
    ``PathJoinSubstitution([config, 'scenarios', [LaunchConfiguration('scenario'), '.yaml']])``."""
    sub = type('LaunchConfiguration', (_Recorded, _Substitution), {})('scenario')
    assert normalize_to_list_of_substitutions(['config', 'scenarios', sub]) == [
        'config', 'scenarios', sub]
    with pytest.raises(TypeError, match="Failed to normalize given item of type '<class 'list'>'"):
        normalize_to_list_of_substitutions(['config', 'scenarios', [sub, '.yaml']])
    path_join = type('PathJoinSubstitution', (_Recorded, _Substitution), {})
    with pytest.raises(TypeError, match='Failed to normalize'):
        path_join(['config', 'scenarios', [sub, '.yaml']])


def test_the_real_launch_loads_the_file_and_its_arguments():
    """With upstream ``launch`` and ``launch_ros`` importable and the packages installed in an
    ament prefix (not the case in this repo's venv: skipped there)."""
    launch_sources = pytest.importorskip('launch.launch_description_sources')
    pytest.importorskip('launch_ros')
    from ament_index_python.packages import (PackageNotFoundError,
                                             get_package_share_directory)
    try:
        get_package_share_directory('biped_bringup')
        get_package_share_directory('biped_model')
    except PackageNotFoundError as exc:
        pytest.skip(f'no installed package: {exc}')
    desc = launch_sources.get_launch_description_from_python_launch_file(str(LAUNCH_FILE))
    arguments = {a.name: a.description for a in desc.get_launch_arguments()}
    assert {'scenario', 'controller', 'duration', 'record', 'bag'} <= set(arguments)
    assert 'no description given' not in arguments.values()
