"""Which ``--params-file`` sections apply to a node (rclpy's matching), and the files that set
nothing for it: empty, no section for it, a misspelt node key (biped_common.params_files)."""

from __future__ import annotations

import pytest
import yaml

from biped_common.params_files import (ParamsFileError, check_params_file, check_params_files,
                                       params_file_arguments, section_applies, sections)

SIM = '/biped_sim'


def test_params_files_are_those_of_the_ros_arguments_in_order():
    argv = ['node', '--params-file', 'not_ros.yaml', '--ros-args', '-p', 'a:=1',
            '--params-file', 'a.yaml', '--', '--params-file', 'app.yaml', '--ros-args',
            '--params-file', 'b.yaml', '--params-file']
    assert params_file_arguments(argv) == ['a.yaml', 'b.yaml']
    assert params_file_arguments(['node']) == []


@pytest.mark.parametrize('section, fqn, applies', [
    ('biped_sim', SIM, True), ('/biped_sim', SIM, True), ('/**', SIM, True),
    ('/*', SIM, True), ('/**', '/ns/biped_sim', True), ('/*', '/ns/biped_sim', False),
    ('/**/biped_sim', '/ns/a/biped_sim', True), ('/**/biped_sim', SIM, True),
    ('/*/biped_sim', '/ns/biped_sim', True), ('/*/biped_sim', SIM, False),
    ('ns/biped_sim', '/ns/biped_sim', True), ('biped_sim', '/ns/biped_sim', False),
    ('biped_simm', SIM, False), ('biped_si', SIM, False), ('biped_sim_2', SIM, False),
    ('/**/x', SIM, False), ('bad[', SIM, False),
])
def test_a_section_applies_as_rclpy_matches_it(section, fqn, applies):
    """rclpy: a leading '/', then '/*' -> '(/\\w+)' (so '/**' -> '(/\\w+)*'), whole match."""
    assert section_applies(section, fqn) is applies


def test_sections_are_the_mappings_holding_ros__parameters_nested_keys_joined():
    data = yaml.safe_load('''
biped_sim: {ros__parameters: {dt: 0.001}}
ns:
  inner: {ros__parameters: {a: 1}}
/**: {ros__parameters: {}}
stray: 3
''')
    assert sections(data) == [('biped_sim', {'dt': 0.001}), ('ns/inner', {'a': 1}),
                              ('/**', {})]
    assert sections(None) == [] and sections([1, 2]) == []


@pytest.mark.parametrize('text', [
    'biped_sim: {ros__parameters: {dt: 0.001}}',
    '/**: {ros__parameters: {use_sim_time: true}}',
    'other: {ros__parameters: {x: 1}}\nbiped_sim: {ros__parameters: {dt: 0.001}}',
])
def test_a_file_with_a_section_for_the_node_passes(text):
    check_params_file('f.yaml', yaml.safe_load(text), [SIM])


@pytest.mark.parametrize('text, message', [
    ('', "error: --params-file f.yaml: the file is empty: it sets no parameter of node "
         "'biped_sim'"),
    ('# only a comment\n', "error: --params-file f.yaml: the file is empty"),
    ('{}', "error: --params-file f.yaml: the file is empty"),
    ('biped_sim: {dt: 0.001}', "error: --params-file f.yaml: it has no 'ros__parameters' "
                               "section: it sets no parameter of node 'biped_sim'"),
    ('biped_simm: {ros__parameters: {dt: 0.001}}',
     "error: --params-file f.yaml: no section for node 'biped_sim' (nor '/**'), only "
     "'biped_simm': did you mean 'biped_sim'?"),
    ('biped_impedance_controller: {ros__parameters: {mode: impedance}}',
     "error: --params-file f.yaml: no section for node 'biped_sim' (nor '/**'), only "
     "'biped_impedance_controller'"),
    ('biped_sim: {ros__parameters: {}}',
     "error: --params-file f.yaml: its section for node 'biped_sim' sets no parameter"),
])
def test_a_file_that_sets_nothing_for_the_node_is_one_line(text, message):
    with pytest.raises(ParamsFileError) as err:
        check_params_file('f.yaml', yaml.safe_load(text), [SIM])
    assert str(err.value).startswith(message)
    assert '\n' not in str(err.value)
    if 'only' in message and 'did you mean' not in message:
        assert 'did you mean' not in str(err.value)


def test_a_file_of_a_process_of_several_nodes_must_apply_to_one_of_them():
    data = yaml.safe_load('biped_gait_phase: {ros__parameters: {min_hold_s: 0.002}}')
    check_params_file('f.yaml', data, [SIM, '/biped_gait_phase'])
    misspelt = yaml.safe_load('biped_gait_phas: {ros__parameters: {min_hold_s: 0.002}}')
    with pytest.raises(ParamsFileError, match="node 'biped_sim' or 'biped_gait_phase' .*"
                                              "did you mean 'biped_gait_phase'"):
        check_params_file('f.yaml', misspelt, [SIM, '/biped_gait_phase'])


def test_check_params_files_reads_each_file_and_leaves_unreadable_ones_to_rcl(tmp_path):
    good = tmp_path / 'good.yaml'
    good.write_text('biped_sim:\n  ros__parameters:\n    dt: 0.001\n')
    empty = tmp_path / 'empty.yaml'
    empty.write_text('')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('biped_sim: [\n')
    check_params_files(['x', '--ros-args', '--params-file', str(good), '--params-file',
                        str(broken), '--params-file', str(tmp_path / 'missing.yaml')], [SIM])
    with pytest.raises(ParamsFileError, match=f'--params-file {empty}: the file is empty'):
        check_params_files(['x', '--ros-args', '--params-file', str(good),
                            '--params-file', str(empty)], [SIM])
