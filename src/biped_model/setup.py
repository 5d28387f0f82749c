"""ament_python package biped_model: colcon build + ros2 run, or pip install into a venv."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'biped_model'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
        # the generated URDF (biped_urdf), for robot_state_publisher / RViz / Foxglove
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='biped_impedance maintainers',
    maintainer_email='maintainers@biped-impedance.invalid',
    description=("Planar biped model: parameters, kinematics, dynamics and URD"
                 "F (pure Python, no ROS)."),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'biped_urdf = biped_model.urdf:main'
        ],
    },
)
