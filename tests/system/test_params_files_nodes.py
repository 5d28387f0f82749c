"""A ``--params-file`` that sets nothing for the node is one line and exit 2, in the real
executables (a misspelt node key, an empty file, another node's file); the rules themselves are
tested in tests/unit/test_params_files.py."""

from __future__ import annotations

import pytest

from ros_helpers import CONFIG, run_to_exit, ros_args
from test_params_nodes import check_one_line


@pytest.mark.parametrize('exe, text, expected', [
    ('biped_sim_node', 'biped_simm:\n  ros__parameters:\n    duration: 1.0\n',
     "no section for node 'biped_sim' (nor '/**'), only 'biped_simm': "
     "did you mean 'biped_sim'?"),
    ('biped_gait_phase_node', '', "the file is empty: it sets no parameter of node "
                                  "'biped_gait_phase'"),
    ('biped_impedance_controller_node', (CONFIG / 'biped_sim.yaml').read_text(),
     "no section for node 'biped_impedance_controller' (nor '/**'), only 'biped_sim'"),
], ids=['misspelt-node-key', 'empty', 'another-nodes-file'])
def test_a_params_file_that_sets_nothing_for_the_node_is_an_error(
        ros_env, tmp_path, exe, text, expected):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    proc = run_to_exit(exe, ros_args(params_file=path), ros_env)
    check_one_line(proc, f'error: --params-file {path}: {expected}')


def test_biped_system_needs_each_file_to_apply_to_one_of_its_nodes(ros_env, tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text('biped_gait_phse:\n  ros__parameters:\n    min_hold_s: 0.002\n')
    proc = run_to_exit('biped-system', ['--ros-args', '--params-file',
                                        str(CONFIG / 'biped_sim.yaml'), '--params-file',
                                        str(path)], ros_env)
    assert proc.returncode == 2, proc.stderr
    # the nodes were created (and logged) before the files could be checked against all three
    assert proc.stderr.strip().splitlines()[-1] == (
        f"error: --params-file {path}: no section for node 'biped_gait_phase' or "
        "'biped_impedance_controller' or 'biped_sim' (nor '/**'), only 'biped_gait_phse': "
        "did you mean 'biped_gait_phase'?")
