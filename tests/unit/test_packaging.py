"""Every package is a proper ament_python package: `colcon build` + `ros2 run` find it."""

from __future__ import annotations

import configparser
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / 'src'
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / 'package.xml').is_file())


def test_all_packages_found():
    assert {'biped_model', 'biped_common', 'biped_sim', 'biped_gait_phase',
            'biped_impedance_controller', 'biped_bringup'} <= set(PACKAGES)


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_format3_ament_python(pkg):
    root = ET.parse(SRC / pkg / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == pkg
    assert root.find('export').findtext('build_type') == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    local = {p for p in PACKAGES if p != pkg}
    for other in local:  # every sibling package it imports is an exec_depend
        imports = any(f'from {other}' in f.read_text() or f'import {other}' in f.read_text()
                      for f in (SRC / pkg / pkg).rglob('*.py'))
        if imports:
            assert other in deps, f'{pkg} imports {other} but does not exec_depend on it'


@pytest.mark.parametrize('pkg', PACKAGES)
def test_resource_marker_and_setup_cfg(pkg):
    assert (SRC / pkg / 'resource' / pkg).is_file()
    cfg = configparser.ConfigParser()
    cfg.read(SRC / pkg / 'setup.cfg')
    assert cfg['develop']['script_dir'] == f'$base/lib/{pkg}'
    assert cfg['install']['install_scripts'] == f'$base/lib/{pkg}'


def test_wheel_installs_ament_index_marker_package_xml_and_config(tmp_path):
    """A pip install (not colcon) still registers the package in the ament index."""
    proc = subprocess.run([sys.executable, '-m', 'pip', 'wheel', '--no-deps', '-q',
                           '-w', str(tmp_path),
                           str(SRC / 'biped_sim')], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    wheel = next(tmp_path.glob('biped_sim-*.whl'))
    names = zipfile.ZipFile(wheel).namelist()
    data = [n.split('.data/data/', 1)[1] for n in names if '.data/data/' in n]
    assert 'share/ament_index/resource_index/packages/biped_sim' in data
    assert 'share/biped_sim/package.xml' in data
    assert 'share/biped_sim/config/biped_sim.yaml' in data
    entry_points = next(n for n in names if n.endswith('entry_points.txt'))
    assert 'biped_sim_node = biped_sim.sim_node:main' in \
        zipfile.ZipFile(wheel).read(entry_points).decode()


@pytest.mark.parametrize('pkg, missing', [
    ('biped_sim', 'config/biped_sim.yaml'),
    ('biped_gait_phase', 'config/biped_gait_phase.yaml'),
    ('biped_impedance_controller', 'config/biped_impedance_controller.yaml'),
    ('biped_bringup', 'config/*.yaml')])
def test_a_workspace_without_the_config_directory_fails_to_build_naming_it(
        tmp_path, pkg, missing):
    """A workspace of ``src/`` alone (vendored packages): the build stops with one line naming
    the missing file, instead of installing a package with no parameter files. With the
    repository's config/ beside src/ the same setup.py runs."""
    shutil.copytree(SRC / pkg, tmp_path / 'src' / pkg,
                    ignore=shutil.ignore_patterns('build', '*.egg-info', '__pycache__'))
    proc = subprocess.run([sys.executable, 'setup.py', '--name'], cwd=tmp_path / 'src' / pkg,
                          capture_output=True, text=True)
    assert proc.returncode != 0
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f'error: {pkg}: no {tmp_path / missing}: ')
    assert 'copy config/ next to src/' in line
    shutil.copytree(SRC.parent / 'config', tmp_path / 'config')
    proc = subprocess.run([sys.executable, 'setup.py', '--name'], cwd=tmp_path / 'src' / pkg,
                          capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.split()[-1] == pkg, proc.stderr
