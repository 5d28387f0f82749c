"""ament_python package biped_bag: colcon build + ros2 run, or pip install into a venv."""

from setuptools import find_packages, setup

package_name = 'biped_bag'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='biped_impedance maintainers',
    maintainer_email='maintainers@biped-impedance.invalid',
    description=('Bags: MCAP recorder and player (rosbag2 layout), bag I/O, re'
                 'covery of killed recordings.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'biped-record = biped_bag.recorder:main',
            'biped-play = biped_bag.player:main',
            'biped-bag-recover = biped_bag.bag_recover:main',
        ],
    },
)
