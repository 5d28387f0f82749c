"""The URDF generated from RobotParams carries the same masses, lengths and frames."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from biped_model.params import JOINT_NAMES, RobotParams
from biped_model.urdf import main as urdf_main
from biped_model.urdf import robot_urdf


def _xyz(elem) -> list[float]:
    return [float(x) for x in elem.find('origin').get('xyz').split()]


@pytest.mark.parametrize('params', [RobotParams(), RobotParams(thigh_length=0.35, foot_mass=1.5)])
def test_urdf_matches_params(params):
    root = ET.fromstring(robot_urdf(params))
    links = {link.get('name'): link for link in root.findall('link')}
    joints = {j.get('name'): j for j in root.findall('joint')}
    masses = {n: float(link.find('inertial/mass').get('value'))
              for n, link in links.items() if link.find('inertial') is not None}
    assert sum(masses.values()) == pytest.approx(params.total_mass)
    assert masses['base_link'] == pytest.approx(params.base_mass)
    for prefix in ('l', 'r'):
        assert masses[f'{prefix}_thigh'] == pytest.approx(params.thigh_mass)
        assert masses[f'{prefix}_foot'] == pytest.approx(params.foot_mass)
        iyy = float(links[f'{prefix}_foot'].find('inertial/inertia').get('iyy'))
        assert iyy == pytest.approx(params.foot_inertia, rel=1e-5)
        assert _xyz(joints[f'{prefix}_knee_pitch'])[2] == pytest.approx(-params.thigh_length)
        assert _xyz(joints[f'{prefix}_ankle_pitch'])[2] == pytest.approx(-params.shank_length)
        toe, heel = _xyz(joints[f'{prefix}_toe_fixed']), _xyz(joints[f'{prefix}_heel_fixed'])
        assert toe[0] - heel[0] == pytest.approx(params.foot_length)
        assert toe[2] == heel[2] == pytest.approx(-params.ankle_height)
        assert _xyz(joints[f'{prefix}_sole_fixed']) == pytest.approx([0, 0, -params.ankle_height])
    revolute = [n for n, j in joints.items() if j.get('type') == 'revolute']
    assert sorted(revolute) == sorted(JOINT_NAMES)
    for name in revolute:
        assert joints[name].find('axis').get('xyz') == '0 1 0'
        limit = joints[name].find('limit')
        assert float(limit.get('lower')) < float(limit.get('upper'))
    for frame in ('l_sole', 'r_sole', 'l_toe', 'r_toe', 'l_heel', 'r_heel', 'base_link'):
        assert frame in links
    # a tree: every link but the root is the child of exactly one joint
    children = [j.find('child').get('link') for j in joints.values()]
    assert sorted(children) == sorted(n for n in links if n != 'base_link')


def test_console_script_prints_urdf():
    out = subprocess.run([sys.executable, '-m', 'biped_model.urdf'], check=True,
                         capture_output=True, text=True, timeout=60).stdout
    assert ET.fromstring(out.split('\n', 1)[1]).get('name') == 'biped'


@pytest.fixture
def urdf_cli(capsys):
    """``urdf.main(argv)`` in this process, as a finished process: what the console script
    does but its start-up (test_console_script_prints_urdf runs the script itself)."""
    def run(*args: str) -> subprocess.CompletedProcess:
        capsys.readouterr()
        try:
            code = urdf_main(list(args))
        except SystemExit as exc:   # argparse's usage errors
            code = exc.code
        out = capsys.readouterr()
        return subprocess.CompletedProcess(['biped_urdf', *args], code, out.out, out.err)
    return run


@pytest.mark.parametrize('pad', ['nan', '-1', 'inf', '0', '0.5', 'abc'])
def test_bad_pad_is_a_usage_error(pad, urdf_cli):
    res = urdf_cli('--pad', pad)
    assert res.returncode == 2 and res.stdout == ''
    assert f"biped_urdf: error: argument --pad: '{pad}'" in res.stderr
    assert 'Traceback' not in res.stderr
    with pytest.raises(ValueError, match='pad thickness'):
        robot_urdf(pad_thickness=float(pad) if pad != 'abc' else -1.0)


def test_pad_is_documented_and_output_written(tmp_path, urdf_cli):
    path = tmp_path / 'u.urdf'
    res = urdf_cli('--pad', '0.01', '-o', str(path))
    assert res.returncode == 0, res.stderr
    assert 'pads of 0.01 m' in path.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ['u.urdf']   # no temporary left


def test_unwritable_output_is_one_line(tmp_path, urdf_cli):
    res = urdf_cli('-o', str(tmp_path))
    assert res.returncode == 2 and 'Traceback' not in res.stderr
    assert 'biped_urdf: error: -o' in res.stderr and 'directory' in res.stderr
    res = urdf_cli('-o', str(tmp_path / 'missing' / 'u.urdf'))
    assert res.returncode == 1 and 'Traceback' not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('biped_urdf: error: cannot write ')
    assert list(tmp_path.iterdir()) == []


def test_a_full_standard_output_is_one_line_not_a_traceback():
    import subprocess
    import sys
    from pathlib import Path
    exe = Path(sys.executable).parent / 'biped_urdf'
    with open('/dev/full', 'w') as full:
        res = subprocess.run([str(exe)], stdout=full, stderr=subprocess.PIPE, text=True,
                             timeout=60)
    assert res.returncode == 1
    assert res.stderr.strip() == ('biped_urdf: error: cannot write to standard output: '
                                  'No space left on device')


def test_installed_urdf_file_is_the_generated_one():
    """src/biped_model/urdf/biped.urdf (installed to share/biped_model/urdf for
    robot_state_publisher) must not drift from the model: regenerate it with
    ``biped_urdf -o src/biped_model/urdf/biped.urdf``."""
    from pathlib import Path
    from biped_model.urdf import robot_urdf
    path = Path(__file__).resolve().parents[2] / 'src' / 'biped_model' / 'urdf' / 'biped.urdf'
    assert path.read_text() == robot_urdf(), f'{path} is stale: regenerate it'
