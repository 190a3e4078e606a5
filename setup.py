# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Setup script of the ride7dof_ros ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ride7dof_ros'
#: The core the node and the offline tools need (requirements.txt less the ROS 2 packages, which
#: come from ROS 2 itself or its wheels; package.xml names their rosdep keys).
INSTALL_REQUIRES = ['setuptools', 'numpy', 'scipy', 'numba', 'pyyaml', 'rosbags', 'mcap', 'tqdm']
#: The optional extras (docs/packaging.md): ``pip install .[mujoco,mdf,plots]``.
EXTRAS_REQUIRE = {
    'mujoco': ['mujoco==3.14.0'],  # the second emulator, as requirements-test.txt pins it
    'mdf': ['asammdf', 'h5py'],  # ride7dof import of ASAM MDF4 and MAT v7.3 (HDF5) files
    'plots': ['matplotlib'],  # ride7dof figures, the report.html of ride7dof gap
    'study': ['dask[distributed]', 'pyarrow'],  # ride7dof sweep and fleet on Dask, parquet
    'control': ['control'],  # python-control: the LQR law of ride7dof_controller
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.json')),
        (f'share/{PACKAGE}/urdf', glob('urdf/*.urdf')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.py')),
    ],
    install_requires=INSTALL_REQUIRES,
    extras_require=EXTRAS_REQUIRE,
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
            'ride7dof_controller = ride7dof_ros.ros.controller:main',
        ],
    },
)
