"""ament_python package biped_common: colcon build + ros2 run, or pip install into a venv."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'biped_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the Fast DDS profile every biped process loads (biped_common.dds.use_fastdds_profiles)
    package_data={package_name: ['fastdds_profiles.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='biped_impedance maintainers',
    maintainer_email='maintainers@biped-impedance.invalid',
    description=("Shared ROS 2 plumbing of the biped nodes: topic names, QoS, parameter "
                 "declaration, message conversion."),
    license='Apache-2.0',
)
