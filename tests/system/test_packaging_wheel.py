"""A pip wheel of a package (not colcon) carries what the ament index and ``ros2 run`` need.

An end-to-end build, in tests/system rather than tests/unit: ``pip wheel`` starts pip and a
setuptools build in subprocesses (~3 CPU s), nothing of it can be made cheap without no longer
building the wheel; the unit tests check package.xml, setup.cfg and the resource markers.
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / 'src'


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
