"""ament_python package biped_analysis: colcon build + ros2 run, or pip install into a venv."""

from setuptools import find_packages, setup

package_name = 'biped_analysis'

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
    description=("Analysis of recorded walks: strike metrics, the paper's fig"
                 'ures, animation, RViz markers node.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'biped-analyze = biped_analysis.analyze:main',
            'biped-plot = biped_analysis.plot:main',
            'biped_markers_node = biped_analysis.markers_node:main',
        ],
    },
)
