"""Bad input to biped-analyze (and biped-plot, which reads the same bags and run.yaml): one
clear line on stderr naming the topic or run.yaml key, exit 1, no traceback, nothing written.

The bags are tiny and written here with the rosbags type store (no rclpy, no ROS graph): half a
second of /foot_contacts, /ground_truth/odom and /joint_states, then one defect per test.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from biped_analysis import analyze
from biped_bag import bagio
from biped_common import topics
from biped_model.params import JOINT_NAMES

TS = bagio.jazzy_typestore()
Time = TS.types['builtin_interfaces/msg/Time']
Header = TS.types['std_msgs/msg/Header']
JointState = TS.types['sensor_msgs/msg/JointState']
String = TS.types['std_msgs/msg/String']
DiagnosticArray = TS.types['diagnostic_msgs/msg/DiagnosticArray']
DiagnosticStatus = TS.types['diagnostic_msgs/msg/DiagnosticStatus']
KeyValue = TS.types['diagnostic_msgs/msg/KeyValue']
RELIABLE = bagio.make_qos(reliability=1, durability=2, history=1, depth=100)
DT_NS = 10_000_000   # 100 Hz: enough samples, a small bag
N = 50
RUN_YAML = {'scenario': 'flat', 'controller': 'impedance', 'duration_s': N * DT_NS * 1e-9,
            'parameters': {'biped_impedance_controller': {'ros__parameters': {
                'gait': {'hip_height_m': 0.58}}}}}


def _header(ns: int) -> object:
    return Header(Time(ns // 10**9, ns % 10**9), 'odom')


def _cdr(msg: object) -> bytes:
    return bytes(TS.serialize_cdr(msg, msg.__msgtype__))


def _contacts(ns: int, names: list[str] | None = None) -> object:
    names = list(topics.CONTACT_POINT_NAMES) if names is None else names
    n = len(names)
    return JointState(_header(ns), names, np.full(n, 0.004), np.zeros(n), np.full(n, 78.0))


def _odom(ns: int) -> object:
    from biped_analysis.plot import default_message
    msg = default_message(TS, 'nav_msgs/msg/Odometry')
    msg.header = _header(ns)
    msg.pose.pose.position.x = 0.1 * ns * 1e-9
    msg.pose.pose.position.z = 0.58
    msg.pose.pose.orientation.w = 1.0
    return msg


def _strike(ns: int, t_strike: str) -> object:
    status = DiagnosticStatus(0, topics.LEG_STATUS_NAME['left'], 'heel_strike', '',
                              [KeyValue('t_strike_s', t_strike), KeyValue('load_n', '40.0')])
    return DiagnosticArray(_header(ns), [status])


def _phases(ns: int, t_strike: float) -> object:
    """/gait_phase: the left leg in weight acceptance for 0.1 s from ``t_strike``."""
    wa = t_strike <= ns * 1e-9 < t_strike + 0.1
    return DiagnosticArray(_header(ns), [
        DiagnosticStatus(0, topics.LEG_STATUS_NAME['left'],
                         'weight_acceptance' if wa else 'single_support', '', []),
        DiagnosticStatus(0, topics.LEG_STATUS_NAME['right'], 'single_support', '', [])])


def write_bag(path: Path, *, contacts_type: str = 'sensor_msgs/msg/JointState',
              contact_names: list[str] | None = None, t_strike: str | None = None,
              run_yaml: object = RUN_YAML, command_effort=None, phases: bool = False) -> Path:
    """A small run bag; the keyword arguments plant one defect each (``phases``, with
    ``t_strike`` and ``command_effort``: a complete bag)."""
    writer = bagio.BagWriter(path)
    if phases:
        writer.add_topic(topics.GAIT_PHASE, DiagnosticArray.__msgtype__, [RELIABLE])
    writer.add_topic(topics.FOOT_CONTACTS, contacts_type, [RELIABLE])
    writer.add_topic(topics.GROUND_TRUTH_ODOM, 'nav_msgs/msg/Odometry', [RELIABLE])
    writer.add_topic(topics.JOINT_STATES, JointState.__msgtype__, [RELIABLE])
    if t_strike is not None:
        writer.add_topic(topics.HEEL_STRIKE, DiagnosticArray.__msgtype__, [RELIABLE])
    if command_effort is not None:
        writer.add_topic(topics.JOINT_COMMANDS, JointState.__msgtype__, [RELIABLE])
    for k in range(N):
        ns = (k + 1) * DT_NS
        if contacts_type == String.__msgtype__:
            writer.write(topics.FOOT_CONTACTS, ns, _cdr(String('l_heel')))
        else:
            writer.write(topics.FOOT_CONTACTS, ns, _cdr(_contacts(ns, contact_names)))
        writer.write(topics.GROUND_TRUTH_ODOM, ns, _cdr(_odom(ns)))
        writer.write(topics.JOINT_STATES, ns, _cdr(JointState(
            _header(ns), list(JOINT_NAMES), np.zeros(6), np.zeros(6), np.zeros(6))))
        if command_effort is not None:
            writer.write(topics.JOINT_COMMANDS, ns, _cdr(JointState(
                _header(ns), list(JOINT_NAMES), np.zeros(0), np.zeros(0),
                np.array(command_effort(k), dtype=float))))
        if phases:
            t_wa = float(t_strike) if t_strike is not None else float('inf')
            writer.write(topics.GAIT_PHASE, ns, _cdr(_phases(ns, t_wa)))
        if t_strike is not None and k == N // 2:
            writer.write(topics.HEEL_STRIKE, ns, _cdr(_strike(ns, t_strike)))
    writer.close()
    if isinstance(run_yaml, bytes):
        (path / 'run.yaml').write_bytes(run_yaml)
    elif isinstance(run_yaml, str):
        (path / 'run.yaml').write_text(run_yaml)
    elif run_yaml is not None:
        (path / 'run.yaml').write_text(yaml.safe_dump(run_yaml))
    return path


def _gait(**values: object) -> dict:
    info = copy.deepcopy(RUN_YAML)
    info['parameters']['biped_impedance_controller']['ros__parameters']['gait'].update(values)
    return info


def _one_line(capsys: pytest.CaptureFixture, tool: str) -> str:
    err = capsys.readouterr().err
    # warnings (biped-plot: a bag without /gait_phase) may precede the error
    lines = [ln for ln in err.splitlines() if ln.strip() and ': warning: ' not in ln]
    assert 'Traceback' not in err
    assert len(lines) == 1, err
    assert lines[0].startswith(f'{tool}: error: ')
    return lines[0]


def test_a_good_small_bag_is_analysed(tmp_path, capsys):
    bag = write_bag(tmp_path / 'good', t_strike='0.25', phases=True,
                    command_effort=lambda k: [0.0] * 6)
    assert analyze.main([str(bag), '--json']) == 0
    out, err = capsys.readouterr()
    assert '"scenario": "flat"' in out and '"complete": true' in out and err == ''


def test_a_bag_without_strikes_needs_no_heel_strike_topic(tmp_path, capsys):
    """No strike, no /heel_strike message: a bag listing only the topics with messages is
    complete (the detector over /foot_contacts finds no strike either)."""
    bag = write_bag(tmp_path / 'standing', phases=True, command_effort=lambda k: [0.0] * 6)
    assert analyze.main([str(bag)]) == 0
    out, err = capsys.readouterr()
    assert 'steps      0' in out and err == ''
    from biped_analysis import plot
    assert plot.load_run(bag, warn=pytest.fail).complete


@pytest.mark.parametrize('defect, words', [
    ({'contact_names': []}, ['/foot_contacts', "'l_heel'", 'names []']),
    ({'contacts_type': 'std_msgs/msg/String'}, ['/foot_contacts', 'std_msgs/msg/String']),
    ({'t_strike': 'abc'}, ['/heel_strike', 'not numbers']),
    ({'t_strike': 'nan'}, ['/heel_strike', 'nan']),
], ids=['no-names', 'wrong-type', 'strike-abc', 'strike-nan'])
def test_bad_message_content_is_one_line_naming_the_topic(tmp_path, capsys, defect, words):
    bag = write_bag(tmp_path / 'bad', **defect)
    assert analyze.main([str(bag)]) == 1
    line = _one_line(capsys, 'biped-analyze')
    for word in words:
        assert word in line


@pytest.mark.parametrize('run_yaml, words', [
    ('- a\n', ['run.yaml', "['a']", 'not a mapping']),
    (_gait(bogus=1), ['run.yaml', 'gait.bogus', 'unknown']),
    ({**RUN_YAML, 'scenario': [1, 2]}, ['run.yaml', 'scenario', '[1, 2]']),
    (_gait(hip_height_m='abc'), ['run.yaml', 'hip_height_m', "'abc'", 'not a number']),
    (_gait(hip_height_m=-1.0), ['run.yaml', 'hip_height_m', '-1.0']),
    ({**RUN_YAML, 'parameters': [1]}, ['run.yaml', 'parameters', '[1]']),
    (b'\xff\xfe\x00binary', ['run.yaml', 'not UTF-8']),
    ('scenario: [flat\n', ['run.yaml', 'not valid YAML']),
], ids=['list', 'unknown-key', 'scenario-list', 'hip-abc', 'hip-negative', 'parameters-list',
        'binary', 'yaml-syntax'])
def test_bad_run_yaml_is_one_line_naming_the_key(tmp_path, capsys, run_yaml, words):
    bag = write_bag(tmp_path / 'bad', run_yaml=run_yaml)
    assert analyze.main([str(bag)]) == 1
    line = _one_line(capsys, 'biped-analyze')
    for word in words:
        assert word in line


@pytest.mark.parametrize('defect, word', [
    ({'run_yaml': b'\xff\xfe\x00binary'}, 'run.yaml: not UTF-8'),
    ({'run_yaml': _gait(hip_height_m='abc')}, 'hip_height_m'),
    ({'contact_names': []}, '/foot_contacts'),
    ({'t_strike': 'abc'}, '/heel_strike'),
], ids=['binary-run-yaml', 'hip-abc', 'no-names', 'strike-abc'])
def test_plot_reports_the_same_defects_and_writes_nothing(tmp_path, capsys, defect, word):
    from biped_analysis import plot
    bag = write_bag(tmp_path / 'bad', **defect)
    out = tmp_path / 'figs'
    assert plot.main([str(bag), '--out', str(out)]) == 1
    assert word in _one_line(capsys, 'biped-plot')
    assert not out.exists()


def test_output_into_a_closed_pipe_ends_quietly(tmp_path):
    """``biped-analyze BAG --json | head -1``: the reader is gone when the metrics are
    written (closed here right after the start, before the interpreter has even imported the
    tool); no BrokenPipeError traceback, exit 141 as a C tool killed by SIGPIPE. A real process:
    the pipe and the exit status are what is tested. A small good bag suffices: the reader is
    gone before any output whatever the bag (a reference bag cost 1-2 CPU s more)."""
    import subprocess
    import sys
    bag = write_bag(tmp_path / 'small', t_strike='0.25', phases=True,
                    command_effort=lambda k: [0.0] * 6)   # complete: no warning either
    exe = Path(sys.executable).parent / 'biped-analyze'
    proc = subprocess.Popen([str(exe), str(bag), '--json'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()                 # the reader goes away before the output comes
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 141 and err == b'', err.decode()


def test_fall_is_judged_by_the_hip_height_above_the_run_s_ground(tmp_path):
    """The hip stays at z = 0.58 m; over a ground raised 0.3 m (a sweep's ground offset, in
    run.yaml's simulator parameters) it is 0.28 m above the ground: fallen. It was compared
    with z = 0, and a walk over raised ground never fell, one over lowered ground always did."""
    flat = analyze.analyze_bag(write_bag(tmp_path / 'flat'))
    raised = copy.deepcopy(RUN_YAML)
    raised['parameters']['biped_sim'] = {'ros__parameters': {
        'ground_step_x': [-10.0], 'ground_step_height': [0.3]}}
    high = analyze.analyze_bag(write_bag(tmp_path / 'raised', run_yaml=raised))
    assert flat['fallen'] is False
    assert high['fallen'] is True and high['fall_time_s'] == pytest.approx(0.01)
    # biped-plot marks the same fall (one rule: analyze.fall_time)
    from biped_analysis.plot import load_run
    assert load_run(tmp_path / 'flat', warn=lambda _m: None).fall_time_s is None
    assert load_run(tmp_path / 'raised', warn=lambda _m: None).fall_time_s == \
        pytest.approx(0.01)


def test_commands_at_the_torque_limit_are_counted(tmp_path):
    """Every other command has a joint clipped at the controller's 300 N m (the default) or at
    the limit run.yaml gives: the share is reported; a bag without commands reports None."""
    def chatter(k):
        return [0.0, 300.0 if k % 2 else -12.0, 0.0, 0.0, 0.0, -5.0]
    m = analyze.analyze_bag(write_bag(tmp_path / 'ct', command_effort=chatter))
    assert m['torque_at_limit_fraction'] == pytest.approx(0.5, abs=0.02)
    assert 'clipped    50.0 % of the commands' in analyze.format_table(m)
    low = _gait()
    low['parameters']['biped_impedance_controller']['ros__parameters']['torque_limit'] = 12.0
    m = analyze.analyze_bag(write_bag(tmp_path / 'low', command_effort=chatter, run_yaml=low))
    assert m['torque_at_limit_fraction'] == 1.0
    assert analyze.analyze_bag(write_bag(tmp_path / 'none'))['torque_at_limit_fraction'] is None
