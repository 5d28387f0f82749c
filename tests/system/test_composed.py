"""The composed system (``biped-system``): three nodes, one process, same parameters and topics.

The strongest check of "same parameters and topics" is behavioural: a composed lockstep run
records exactly the messages of the 3-process run of the same scenario (canonical bytes, see
test_determinism.py). The same holds for the nodes' two message paths: a composed run with
``fast_cdr: false`` (rclpy message objects) records exactly the messages of the default runs
(raw subscriptions decoded by ``biped_common.fastcdr``, messages published as CDR bytes), and
for the loop topics delivered inside the process (``biped_common.intra_ros``, the default) or
over DDS (``--no-intra-process``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from biped_bringup.composed import NODE_ORDER, parse_nodes
from ros_helpers import patient_sets
from test_determinism import bag_records, differences

BENCHMARKS = Path(__file__).resolve().parents[2] / 'benchmarks'
sys.path.insert(0, str(BENCHMARKS))   # pipeline_bench: the benchmarks' walk driver
from pipeline_bench import RCLPY_MESSAGES  # noqa: E402

VENV_BIN = Path(sys.executable).parent
CONFIG = Path(__file__).resolve().parents[2] / 'config'
NODE_FILES = [str(CONFIG / f) for f in ('biped_sim.yaml', 'biped_gait_phase.yaml',
                                        'biped_impedance_controller.yaml')]


def _system(overrides: Path, env: dict[str, str], timeout: float = 90.0
            ) -> subprocess.CompletedProcess:
    argv = [str(VENV_BIN / 'biped-system'), '--ros-args']
    for f in [*NODE_FILES, str(overrides)]:
        argv += ['--params-file', f]
    try:
        return subprocess.run(argv, env=env, capture_output=True, text=True, timeout=timeout,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:  # run() has killed it
        raise AssertionError(f'biped-system did not finish: {exc.stderr}') from None


def test_parse_nodes_keeps_start_order_and_rejects_unknown():
    assert parse_nodes('sim,controller') == ['controller', 'sim']
    assert parse_nodes(','.join(reversed(NODE_ORDER))) == list(NODE_ORDER)
    with pytest.raises(ValueError, match='planner'):
        parse_nodes('sim,planner')


def test_each_node_takes_its_own_block_of_the_parameter_files(tmp_path, ros_env):
    # One value per node that differs from config/: each must reach its node and only it.
    overrides = tmp_path / 'overrides.yaml'
    overrides.write_text(yaml.safe_dump({
        'biped_sim': {'ros__parameters': {'duration': 0.25}},
        'biped_gait_phase': {'ros__parameters': {'make_threshold_n': 21.5}},
        'biped_impedance_controller': {'ros__parameters': {'mode': 'computed_torque'}},
    }))
    res = _system(overrides, ros_env)
    assert res.returncode == 0, res.stderr[-2000:]
    log = res.stderr
    assert 'make 21.5 N' in log                          # gait phase
    assert 'mode=computed_torque' in log                 # controller
    assert 'duration reached at t = 0.25 s' in log       # simulator ran lockstep to the end
    assert 'gait_phase+controller+sim ran' in log


def test_invalid_parameter_exits_2_with_one_line(tmp_path, ros_env):
    overrides = tmp_path / 'bad.yaml'
    overrides.write_text(yaml.safe_dump({'biped_sim': {'ros__parameters': {
        'pad': {'k_v': -5.0}}}}))
    res = _system(overrides, ros_env, timeout=60.0)
    assert res.returncode == 2, res.stderr[-2000:]
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith('error: parameter')]
    assert len(errors) == 1 and "'pad.k_v'" in errors[0], res.stderr[-2000:]
    assert 'Traceback' not in res.stderr


def run_together(commands: dict[str, list[str]], timeout: float = 240.0) -> dict[str, str]:
    """Run the commands side by side (each walk takes its own domain); their stdout by name.
    Every one must exit 0."""
    procs = {k: subprocess.Popen(cmd, env=dict(os.environ), stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, start_new_session=True)
             for k, cmd in commands.items()}
    try:
        outputs = {k: p.communicate(timeout=timeout) for k, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    for k, p in procs.items():
        assert p.returncode == 0, f'{k}: {outputs[k][1][-2000:]}'
    return {k: out for k, (out, _err) in outputs.items()}


def test_composed_run_records_the_same_messages_as_three_processes(tmp_path):
    duration = '1.0'
    common = ['--scenario', 'flat', '--controller', 'impedance', '--duration', duration,
              '--quiet', *patient_sets()]
    commands = {
        'processes': [str(VENV_BIN / 'biped-walk'), *common, '--bag', str(tmp_path / 'processes'),
                      '--json'],
        **{name: [sys.executable, str(BENCHMARKS / 'pipeline_bench.py'), 'walk', '--layout',
                  'composed', '--', *common, *sets, '--bag', str(tmp_path / name)]
           for name, sets in (('composed', []), ('composed_rclpy', RCLPY_MESSAGES),
                              ('composed_dds', ['--no-intra-process']))},
    }
    # Two walks at a time, a separate recorder process beside one that records in its own
    # process: four at once can starve a separate recorder on 2 cores for longer than the nodes
    # wait for acknowledgements at their end (the likely cause of a bag that once ended early
    # on two topics).
    outputs = {}
    for batch in (('processes', 'composed'), ('composed_dds', 'composed_rclpy')):
        outputs.update(run_together({k: commands[k] for k in batch}))
    result = json.loads(outputs['composed'])
    assert result['layout'] == 'composed'
    nodes = ('sim', 'gait_phase', 'controller')
    assert result['fast_cdr'] == dict.fromkeys(nodes, True)
    assert json.loads(outputs['composed_rclpy'])['fast_cdr'] == dict.fromkeys(nodes, False)
    run_yaml = yaml.safe_load((tmp_path / 'composed_rclpy' / 'run.yaml').read_text())
    assert run_yaml['parameters']['biped_sim']['ros__parameters']['fast_cdr'] is False
    a = bag_records(tmp_path / 'processes')
    b = bag_records(tmp_path / 'composed')
    assert len(b['/joint_commands']) >= 800
    assert differences(a, b, max_missing=2) == []
    # the nodes' two message paths (CDR bytes by default, rclpy objects) record the same
    c = bag_records(tmp_path / 'composed_rclpy')
    assert len(c['/joint_commands']) >= 800
    assert differences(a, c, max_missing=2) == []
    # and so do the intra-process shortcut (default) and the loop over DDS in one process
    d = bag_records(tmp_path / 'composed_dds')
    assert len(d['/joint_commands']) >= 800
    assert differences(a, d, max_missing=2) == []


def test_realtime_composed_answers_every_state_even_when_catching_up(tmp_path, ros_env):
    """Realtime pacing composed: when the wall clock runs ahead the simulator steps several
    times in one timer call, and between those steps the queued intra-process deliveries run,
    so the controller answers every state (over DDS those steps would hold the last command)."""
    overrides = tmp_path / 'realtime.yaml'
    summary_file = tmp_path / 'summary.json'
    overrides.write_text(yaml.safe_dump({'biped_sim': {'ros__parameters': {
        'mode': 'realtime', 'duration': 1.5, 'summary_file': str(summary_file)}}}))
    res = _system(overrides, ros_env)
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads(summary_file.read_text())
    assert summary['steps'] == 1500 and summary['end'] == 'finished', summary
    assert summary['missed_deadlines'] == 0 and summary['held_steps'] == 0, summary


def test_record_into_an_existing_directory_is_refused_with_one_line(tmp_path, ros_env):
    # (an empty directory is a reservation, which the recorder takes)
    (tmp_path / 'metadata.yaml').write_text('a bag was here\n')
    res = subprocess.run([str(VENV_BIN / 'biped-system'), '--record', str(tmp_path),
                          '--ros-args', '--params-file', NODE_FILES[0]], env=ros_env,
                         capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert res.returncode == 2, res.stderr[-2000:]
    assert 'exists already' in res.stderr and 'Traceback' not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
