# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Setup script of the ride7dof_ros ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ride7dof_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={f'{PACKAGE}.ros': ['fastdds_profile.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ride7dof_ros maintainers',
    maintainer_email='ride7dof@example.com',
    description='Real-time 7-DOF ride simulator for ROS 2 and a sim-to-real gap diagnosis.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'ride7dof_sim = ride7dof_ros.ros.node:main',
            'ride7dof_recorder = ride7dof_ros.ros.recorder:main',
            'ride7dof = ride7dof_ros.cli:main',
        ],
    },
)
