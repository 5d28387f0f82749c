"""ament_python package biped_bringup: colcon build + ros2 run, or pip install into a venv."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'biped_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The workspace-level config/ is the one parameter source for every node.
        ('share/' + package_name + '/config', glob('../../config/*.yaml')
         + glob('../../config/*.json') + glob('../../config/*.xml')),
        ('share/' + package_name + '/config/scenarios', glob('../../config/scenarios/*.yaml')),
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
