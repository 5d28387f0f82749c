"""ament_python package biped_sim: colcon build + ros2 run, or pip install into a venv."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'biped_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # the node's parameter file lives in the workspace-level config/
        ('share/' + package_name + '/config', glob('../../config/biped_sim.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='biped_impedance maintainers',
    maintainer_email='maintainers@biped-impedance.invalid',
    description=("Simulator node: floating-base planar biped dynamics on the p"
                 "aper's compliant pad model."),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'biped_sim_node = biped_sim.sim_node:main'
        ],
    },
)
