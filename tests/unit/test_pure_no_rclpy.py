"""Pure modules must not import rclpy (each checked in a fresh interpreter).

Every package is covered. Only the nodes (``*_node.py``), the rclpy adapters (``*_ros.py``) and
the ROS executables listed in :data:`ROS_TOOLS` may import it.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
#: executables that are ROS processes themselves (a recorder, a player, the composed system)
ROS_TOOLS = {'biped_bag.recorder', 'biped_bag.player', 'biped_bringup.composed'}


def pure_modules() -> list[str]:
    names = []
    for path in sorted(REPO.glob('src/*/*/**/*.py')):
        pkg_dir = path.relative_to(REPO / 'src').parts[0]
        rel = path.relative_to(REPO / 'src' / pkg_dir)
        if rel.parts[0] != pkg_dir or 'egg-info' in str(rel):
            continue
        if path.name.endswith(('_node.py', '_ros.py')):   # the nodes and their rclpy helpers
            continue
        if path.name in ('setup.py',):
            continue
        parts = list(rel.with_suffix('').parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        if '.'.join(parts) not in ROS_TOOLS:
            names.append('.'.join(parts))
    return names


def test_there_are_pure_modules():
    mods = pure_modules()
    for expected in ('biped_model.dynamics', 'biped_sim.simulator', 'biped_sim.contact',
                     'biped_sim.ground', 'biped_sim.integrator', 'biped_model.urdf',
                     'biped_bag.bagio', 'biped_analysis.analyze', 'biped_bringup.walk',
                     'biped_bringup.sweep', 'biped_bringup.core_loop'):
        assert expected in mods


@pytest.mark.parametrize('module', pure_modules())
def test_module_does_not_import_rclpy(module):
    code = (f'import sys, importlib; importlib.import_module({module!r}); '
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'False', f'{module} imports rclpy'
