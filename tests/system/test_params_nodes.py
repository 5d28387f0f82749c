"""Bad parameters make the real executables exit 2 with one line naming the parameter."""

from __future__ import annotations

import pytest

from ros_helpers import CONFIG, run_to_exit, ros_args

SIM_CASES = [
    ({'pad.k_v': -1.0}, "error: parameter 'pad.k_v' = -1.0: out of range"),
    ({'dt': 0.0}, "error: parameter 'dt' = 0.0: out of range"),
    ({'mode': 'turbo'}, "error: parameter 'mode' = 'turbo': unknown value, expected one of "
                        'lockstep, realtime'),
    ({'initial.foot_x': [0.0]}, "error: parameter 'initial.foot_x' = [0.0]: expected exactly 2 "
                                'elements, got 1'),
    ({'ground_step_x': [0.1, 0.2], 'ground_step_height': [0.01]},
     "error: parameter 'ground_step_height' = [0.01]: expected 2 elements"),
    ({'torque_limit': 100}, "error: parameter 'torque_limit' = 100: expected a double"),
    ({'timeout_fallback': 'panic'}, "error: parameter 'timeout_fallback' = 'panic': unknown"),
    # out of reach: named with the other values that decide it (was blamed on the height alone)
    ({'initial.foot_x': [-0.3, 0.3]},
     "error: parameter 'initial.hip_height' = 0.58: no standing pose with initial.foot_x = "
     '[-0.3, 0.3] and initial.center_com = true: '),
]


def check_one_line(proc, expected: str) -> None:
    assert proc.returncode == 2, proc.stderr
    # Fast DDS may print shared-memory port warnings of its own; everything else is ours
    lines = [ln for ln in proc.stderr.splitlines()
             if ln.strip() and 'RTPS_TRANSPORT_SHM' not in ln]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(expected), lines[0]
    assert 'Traceback' not in proc.stderr


@pytest.mark.parametrize('params, expected', SIM_CASES, ids=[next(iter(c[0])) for c in SIM_CASES])
def test_sim_node_rejects_bad_parameter(ros_env, params, expected):
    proc = run_to_exit('biped_sim_node', ros_args(params, CONFIG / 'biped_sim.yaml'), ros_env)
    check_one_line(proc, expected)


def test_sim_node_rejects_bad_yaml_file(ros_env, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('biped_sim:\n  ros__parameters:\n    pad:\n      alpha: -0.5\n')
    proc = run_to_exit('biped_sim_node', ros_args(params_file=bad), ros_env)
    check_one_line(proc, "error: parameter 'pad.alpha' = -0.5: out of range")


@pytest.mark.parametrize('params, expected', [
    ({'make_threshold_n': 2.0}, "error: parameter 'make_threshold_n' = 2.0: "
                                'DetectorParams.make_threshold_n (2.0) must exceed'),
    ({'min_hold_s': -0.1}, "error: parameter 'min_hold_s' = -0.1: out of range"),
])
def test_gait_phase_node_rejects_bad_parameter(ros_env, params, expected):
    proc = run_to_exit('biped_gait_phase_node',
                       ros_args(params, CONFIG / 'biped_gait_phase.yaml'), ros_env)
    check_one_line(proc, expected)


@pytest.mark.parametrize('exe, params, expected', [
    ('biped_gait_phase_node', {'make_threshlod_n': 10.0},
     "error: parameter 'make_threshlod_n' = 10.0: unknown parameter of node 'biped_gait_phase'; "
     "did you mean 'make_threshold_n'"),
    ('biped_impedance_controller_node', {'ct_natural_frequncy': 30.0},
     "error: parameter 'ct_natural_frequncy' = 30.0: unknown parameter of node "
     "'biped_impedance_controller'; did you mean 'ct_natural_frequency'"),
    ('biped_sim_node', {'pad.kv': 1.0e5},
     "error: parameter 'pad.kv' = 100000.0: unknown parameter of node 'biped_sim'; "
     "did you mean 'pad.k_v'"),
])
def test_a_misspelt_parameter_is_an_error_not_ignored(ros_env, exe, params, expected):
    """rclpy ignores a parameter the node does not declare: the default would stand silently."""
    proc = run_to_exit(exe, ros_args(params), ros_env)
    check_one_line(proc, expected)


def test_rclpy_s_own_parameters_are_not_unknown(ros_env):
    proc = run_to_exit('biped_sim_node', ros_args({'use_sim_time': False,
                                                   'qos_overrides./clock.publisher.depth': 5,
                                                   'dt': 0.0}), ros_env)
    check_one_line(proc, "error: parameter 'dt' = 0.0: out of range")   # reached the values


@pytest.mark.parametrize('exe', ['biped_sim_node', 'biped_gait_phase_node',
                                 'biped_impedance_controller_node', 'biped-system'])
@pytest.mark.parametrize('bad, expected', [
    (['--bogus'], 'error: unknown ROS argument(s) after --ros-args: --bogus'),
    (['-p'], "error: invalid ROS arguments: Couldn't parse trailing -p flag"),
])
def test_bad_ros_arguments_are_one_line_not_a_traceback(ros_env, exe, bad, expected):
    proc = run_to_exit(exe, ['--ros-args', *bad], ros_env)
    check_one_line(proc, f'{exe}: {expected}')


@pytest.mark.parametrize('exe, args, expected', [
    # rclpy's Node checks use_sim_time itself (it raised out of the node's constructor)
    ('biped_sim_node', ['--ros-args', '-p', 'use_sim_time:=1'],
     "error: parameter 'use_sim_time': Trying to set parameter 'use_sim_time' to '1'"),
    ('biped-system', ['--ros-args', '-p', 'use_sim_time:=abc'],
     "error: parameter 'use_sim_time': Trying to set parameter 'use_sim_time' to 'abc'"),
    # every value in range, together a plan too large to make (it was ~0.1e9 samples)
    ('biped_impedance_controller_node', ['--ros-args', '-p', 'gait.plan_dt_s:=0.0001', '-p',
                                         'gait.n_steps:=10000'],
     "error: parameter 'gait.plan_dt_s' = 0.0001: GaitParams.plan_dt_s = 0.0001 s samples the "
     '9001.1 s walk'),
    # a bare -p reaches every node of biped-system: the first node without it says how to aim it
    ('biped-system', ['--ros-args', '-p', 'duration:=5.0'],
     "error: parameter 'duration' = 5.0: unknown parameter of node 'biped_gait_phase' "
     '(biped-system gives a bare -p to every node: address it to the one that has it, '
     '-p <node>:duration:=VALUE with <node> one of biped_gait_phase, '
     'biped_impedance_controller, biped_sim)'),
    # each gait value in range, together out of the legs' reach (was an UnreachableError)
    ('biped_impedance_controller_node', ['--ros-args', '-p', 'gait.hip_height_m:=0.66'],
     "error: parameter 'gait.hip_height_m' = 0.66: the planned gait is out of the legs' reach"),
    # a node takes ROS arguments only (a simulator given --duration 1 ran for ever)
    ('biped_sim_node', ['--duration', '1'],
     'biped_sim_node: error: unexpected argument(s) --duration 1: a node takes ROS arguments'),
])
def test_what_rclpy_or_the_plan_rejects_is_one_line_too(ros_env, exe, args, expected):
    check_one_line(run_to_exit(exe, args, ros_env), expected)


def test_a_node_s_help_says_how_to_set_its_parameters(ros_env):
    proc = run_to_exit('biped_gait_phase_node', ['--help'], ros_env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith('usage: biped_gait_phase_node [--ros-args')


def test_bare_parameter_names_are_those_without_a_node_prefix():
    from biped_bringup.composed import bare_parameter_names
    args = ['biped-system', '--record', 'x', '--ros-args', '-p', 'duration:=1.0', '--param',
            'biped_sim:dt:=0.001', '-p', 'a.b:=[1, 2]', '--params-file', 'f.yaml', '-p']
    assert bare_parameter_names(args) == {'duration', 'a.b'}
    assert bare_parameter_names(['x', '-p', 'duration:=1.0']) == set()   # not a ROS argument


def test_a_misspelling_addressed_to_one_node_of_biped_system_gets_no_bare_p_hint(ros_env):
    proc = run_to_exit('biped-system', ['--ros-args', '-p', 'biped_sim:durat:=5.0'], ros_env)
    assert proc.returncode == 2, proc.stderr
    # the other two nodes were created first and logged; the error is the last line
    assert proc.stderr.strip().splitlines()[-1] == (
        "error: parameter 'durat' = 5.0: unknown parameter of node 'biped_sim'; did you mean "
        "'duration'?")


@pytest.mark.parametrize('layout', [[], ['--composed']], ids=['processes', 'composed'])
def test_controller_stops_when_the_simulator_steps_at_another_period(ros_env, layout):
    """A simulator at 2 ms (dt x steps_per_control) and a controller told 1 ms: the law would
    run with the wrong T. The controller reads the period off the state stamps and stops the
    walk: one line, exit 2 (biped-walk itself keeps them equal when only the simulator's
    period is set)."""
    import subprocess
    import sys
    from pathlib import Path
    walk = Path(sys.executable).parent / 'biped-walk'
    proc = subprocess.run(
        [str(walk), *layout, '--duration', '2', '--no-record', '--quiet',
         '--set', 'sim:steps_per_control:=4', '--set', 'controller:control_period_s:=0.001'],
        env=ros_env, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    who = 'biped-system' if layout else 'controller'
    check_one_line(proc, f"biped-walk: error: {who}: parameter 'control_period_s' = 0.001: "
                         "the simulator's states come every 0.002 s: set it to the "
                         "simulator's dt x steps_per_control")
