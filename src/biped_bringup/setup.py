"""ament_python package biped_bringup: colcon build + ros2 run, or pip install into a venv."""

import os
import sys
from glob import glob

from setuptools import find_packages, setup

package_name = 'biped_bringup'


def workspace_config(*patterns: str) -> list:
    """The files of the workspace-level ``config/`` (beside ``src/``) this package installs.

    A pattern that matches nothing stops the build with one line naming the missing path: a
    workspace holding only ``src/`` would otherwise build a package without its parameter files.
    """
    config = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'config')
    files = []
    for pattern in patterns:
        found = sorted(glob(os.path.join(config, pattern)))
        if not found:
            # printed, not only SystemExit's text: colcon reads setup.py through
            # distutils' run_setup, which swallows SystemExit and its message
            print(f'error: {package_name}: no '
                  f'{os.path.normpath(os.path.join(config, pattern))}: the package installs '
                  'the config/ directory that sits beside src/ in the repository; copy '
                  'config/ next to src/ in the workspace', file=sys.stderr, flush=True)
            raise SystemExit(1)
        files += [os.path.relpath(f) for f in found]
    return files


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The workspace-level config/ is the one parameter source for every node.
        ('share/' + package_name + '/config', workspace_config('*.yaml', '*.json')),
        ('share/' + package_name + '/config/scenarios', workspace_config('scenarios/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='biped_impedance maintainers',
    maintainer_email='maintainers@biped-impedance.invalid',
    description="Bringup: biped-walk, biped-sweep, the composed system, scenarios, launch file.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'biped-walk = biped_bringup.walk:main',
            'biped-system = biped_bringup.composed:main',
            'biped-sweep = biped_bringup.sweep:main',
        ],
    },
)
