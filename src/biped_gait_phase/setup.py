"""ament_python package biped_gait_phase: colcon build + ros2 run, or pip install into a venv."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'biped_gait_phase'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # the node's parameter file lives in the workspace-level config/
        ('share/' + package_name + '/config', glob('../../config/biped_gait_phase.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='biped_impedance maintainers',
    maintainer_email='maintainers@biped-impedance.invalid',
    description=("Gait-phase node: heel strike and per-leg phase from the foot"
                 " force sensors."),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'biped_gait_phase_node = biped_gait_phase.gait_phase_node:main'
        ],
    },
)
