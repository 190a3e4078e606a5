# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Launch the simulator with a controller in the loop: hardware in the loop without the hardware.

``ros2 launch ride7dof_ros hil.launch.py [argument:=value ...]`` starts ``sim.launch.py``
(every argument of it passes through) and the controller executable :data:`CONTROLLER` in the
same namespace: it subscribes to the sensor topics and publishes ``actuator/forces``, which the
node applies from its next step (``applied/actuator_forces`` shows what it applied).
``law:=passive|skyhook|lqr`` chooses its control law (docs/control.md; ``skyhook`` by
default), and ``layout`` sets its ``vehicle.layout`` as the simulator's. ``controller:=false``
leaves it out, so that another controller (a ros2_control chain, one's own node) can take its
place. Where the package is not installed (no ament index entry for :data:`CONTROLLER`), the
launch says so and runs the simulator alone.
"""

from __future__ import annotations

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription, LogInfo, OpaqueFunction
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'ride7dof_ros'
#: The controller's executable (``ride7dof_ros.ros.controller``).
CONTROLLER = 'ride7dof_controller'
#: The simulator's launch file, under the package's share folder, and its arguments.
SIM_LAUNCH = ('launch', 'sim.launch.py')
SIM_ARGUMENTS = ('params_file', 'namespace', 'use_sim_time', 'layout', 'record_path',
                 'duration', 'ground_truth')
#: Launch arguments of this file: name -> (default, description).
ARGUMENTS = {
    'controller': ('true', f'start {CONTROLLER} (false: bring your own controller)'),
    'law': ('skyhook', f'control law of {CONTROLLER}: passive, skyhook or lqr'),
}
#: Controller parameters set from launch arguments: parameter -> argument (empty: not set).
CONTROLLER_PARAMETERS = {'law': 'law', 'vehicle.layout': 'layout'}


def _true(text: str) -> bool:
    return text.strip().lower() in ('true', '1', 'yes')


def installed(executable: str) -> bool:
    """Return whether the package installs ``executable`` (``lib/<package>/<executable>``)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(PACKAGE)
    except (PackageNotFoundError, OSError):  # OSError: no AMENT_PREFIX_PATH at all
        return False
    return os.access(os.path.join(prefix, 'lib', PACKAGE, executable), os.X_OK)


def controller_node(context) -> list:
    """Return the controller node, or a note when it is not wanted or not installed."""
    if not _true(LaunchConfiguration('controller').perform(context)):
        return []
    if not installed(CONTROLLER):
        return [LogInfo(msg=f'{CONTROLLER} is not installed by {PACKAGE}; the simulator runs '
                            f'without a controller (publish actuator/forces yourself)')]
    parameters = {'use_sim_time': _true(LaunchConfiguration('use_sim_time').perform(context))}
    for name, argument in CONTROLLER_PARAMETERS.items():
        value = LaunchConfiguration(argument).perform(context).strip()
        if value:
            parameters[name] = value
    return [Node(package=PACKAGE, executable=CONTROLLER, name=CONTROLLER,
                 namespace=LaunchConfiguration('namespace').perform(context),
                 parameters=[parameters],
                 output='screen', emulate_tty=True)]


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: the simulator's launch file and the controller."""
    share = FindPackageShare(PACKAGE)
    sim = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(PathJoinSubstitution([share, *SIM_LAUNCH])),
        launch_arguments={name: LaunchConfiguration(name) for name in SIM_ARGUMENTS}.items())
    return LaunchDescription([
        DeclareLaunchArgument('params_file',
                              default_value=PathJoinSubstitution([share, 'config',
                                                                  'ride7dof_sim.yaml']),
                              description='parameters file of the simulator (keyed /**)'),
        DeclareLaunchArgument('namespace', default_value='', description='namespace of both'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='use_sim_time of both nodes'),
        *(DeclareLaunchArgument(name, default_value='', description='see sim.launch.py')
          for name in ('layout', 'record_path', 'duration', 'ground_truth')),
        *(DeclareLaunchArgument(name, default_value=default, description=description)
          for name, (default, description) in ARGUMENTS.items()),
        sim,
        OpaqueFunction(function=controller_node),
    ])
