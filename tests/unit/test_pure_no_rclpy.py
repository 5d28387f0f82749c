"""Pure modules must not import rclpy, nor pyplot (each checked in a fresh interpreter).

One interpreter is started for all modules; it imports nothing of the project and forks one
child per module, which imports that module alone and reports whether rclpy came with it. A
forked child is as fresh as a new interpreter for this question (the parent holds no project
module and no rclpy, which it checks), and it saves an interpreter start-up per module. The
parent also imports the third-party libraries that many modules share (:data:`SHARED`; none of
them brings rclpy, which it checks too), so that each child imports only the project's code:
scipy.linalg alone came with fifteen of the modules.

Every package is covered. Only the nodes (``*_node.py``), the rclpy adapters (``*_ros.py``) and
the ROS executables listed in :data:`ROS_TOOLS` may import rclpy. No module imports
``matplotlib.pyplot`` when it is imported (pyplot picks a GUI backend; the figures are drawn on
the Agg canvas, and the sweep plots import pyplot inside the functions that draw).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
#: executables that are ROS processes themselves (a recorder, a player, the composed system)
ROS_TOOLS = {'biped_bag.recorder', 'biped_bag.player', 'biped_bringup.composed'}
#: third-party modules that the parent imports before the forks (each without rclpy, checked)
SHARED = ('numpy', 'yaml', 'scipy.linalg', 'matplotlib.figure', 'matplotlib.animation',
          'rosbags.highlevel', 'mcap.reader', 'mcap.writer')
#: run by the one interpreter: argv[1:] are the modules; prints {module: [exit code, rclpy
#: imported, pyplot imported, stderr tail]}. The SHARED modules are imported before the forks.
#: Every SHARED module is imported without either (checked).
FORK_EACH = f'SHARED = {SHARED!r}\n' + r"""
import importlib, json, os, sys, traceback
for shared in SHARED:
    importlib.import_module(shared)
assert 'rclpy' not in sys.modules and 'matplotlib.pyplot' not in sys.modules
assert not any(m.startswith('biped_') for m in sys.modules)
out = {}
for module in sys.argv[1:]:
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            importlib.import_module(module)
            msg, code = ['rclpy' in sys.modules, 'matplotlib.pyplot' in sys.modules], 0
        except BaseException:
            msg, code = traceback.format_exc()[-2000:], 1
        os.write(w, json.dumps(msg).encode())
        os.close(w)
        os._exit(code)
    os.close(w)
    with os.fdopen(r, 'rb') as f:
        msg = json.loads(f.read() or b'null')
    code = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    flags = msg if isinstance(msg, list) else [False, False]
    out[module] = [code, *flags, '' if isinstance(msg, list) else str(msg)]
print(json.dumps(out))
"""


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


@pytest.fixture(scope='module')
def imports() -> dict[str, list]:
    """For every pure module: [exit code of its child, rclpy imported, pyplot imported, error
    text]."""
    proc = subprocess.run([sys.executable, '-c', FORK_EACH, *pure_modules()],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.mark.xdist_group('pure_no_rclpy')
@pytest.mark.parametrize('module', pure_modules())
def test_module_does_not_import_rclpy(module, imports):
    code, has_rclpy, has_pyplot, error = imports[module]
    assert code == 0, error
    assert not has_rclpy, f'{module} imports rclpy'
    assert not has_pyplot, f'{module} imports matplotlib.pyplot'


def test_the_check_fails_for_a_module_that_imports_rclpy():
    proc = subprocess.run([sys.executable, '-c', FORK_EACH, 'biped_bag.recorder',
                           'matplotlib.pyplot', 'no_such_mod'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out['biped_bag.recorder'][:3] == [0, True, False]
    assert out['matplotlib.pyplot'][:3] == [0, False, True]
    assert out['no_such_mod'][0] == 1 and 'No module named' in out['no_such_mod'][3]
