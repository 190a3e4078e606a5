# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Launch the ride simulator ``ride7dof_sim``, optionally recording.

``ros2 launch ride7dof_ros sim.launch.py [argument:=value ...]``; ``ros2 launch ride7dof_ros
sim.launch.py --show-args`` lists the arguments (:data:`ARGUMENTS`):

* ``namespace``: the node's namespace, which moves every relative topic (``/car1/imu/body``);
* ``params_file``: a parameters file, by default the package's ``config/ride7dof_sim.yaml``;
  the package's files are keyed ``/**`` so that they apply in any namespace;
* ``use_sim_time``, ``layout`` (``vehicle.layout``), ``record_path`` (a new rosbag2/MCAP
  directory: the node starts its recorder, which takes the samples through a pipe and loses
  none), ``duration`` and ``ground_truth`` (the three ``ground_truth.*`` switches): node
  parameters, set on top of the file when not empty (:data:`NODE_PARAMETERS`).

A layout other than the full car needs its own ``vehicle.*`` values: ``params_file:=`` the
package's ``config/ride7dof_rig_quarter.yaml`` for the quarter-car rig.
"""

from __future__ import annotations

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'ride7dof_ros'
EXECUTABLE = 'ride7dof_sim'
#: The default parameters file, under the package's share folder.
PARAMS_FILE = ('config', 'ride7dof_sim.yaml')
#: Launch arguments other than ``params_file``: name -> (default, description).
ARGUMENTS = {
    'namespace': ('', 'namespace of the node and of its topics (empty: none)'),
    'use_sim_time': ('false', 'use_sim_time of the node (its stamps are its own either way)'),
    'layout': ('', 'vehicle.layout: full, half_pitch, half_roll or quarter (empty: that of '
                   'the params file)'),
    'record_path': ('', 'record to this new rosbag2/MCAP directory (empty: no recording)'),
    'duration': ('', "simulated seconds to run, 0 = until stopped (empty: the params file's)"),
    'ground_truth': ('', 'true: publish odom, joint_states and tire/loads (ground_truth.*); '
                         "empty: the params file's"),
}
#: Launch arguments that set node parameters when they are not empty: argument -> parameters.
NODE_PARAMETERS = {'use_sim_time': ('use_sim_time',), 'layout': ('vehicle.layout',),
                   'record_path': ('record_path',), 'duration': ('duration',),
                   'ground_truth': ('ground_truth.odom', 'ground_truth.joint_states',
                                    'ground_truth.tire_loads')}


def _flag(text: str) -> bool:
    return text.strip().lower() in ('true', '1', 'yes')


#: How the text of a launch argument becomes the parameters' value.
_TYPES = {'use_sim_time': _flag, 'ground_truth': _flag, 'duration': float}


def node_parameters(values: dict[str, str]) -> dict[str, object]:
    """Return the node parameters that the launch arguments' texts ``values`` set."""
    return {param: _TYPES.get(arg, str)(values[arg])
            for arg, params in NODE_PARAMETERS.items() if values.get(arg, '')
            for param in params}


def sim_node(context) -> list:
    """Return the node, its parameters taken from the launch arguments."""
    values = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    return [Node(package=PACKAGE, executable=EXECUTABLE, name=EXECUTABLE,
                 namespace=values['namespace'],
                 parameters=[LaunchConfiguration('params_file'), node_parameters(values)],
                 output='screen', emulate_tty=True)]


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: the arguments and the node."""
    default_file = PathJoinSubstitution([FindPackageShare(PACKAGE), *PARAMS_FILE])
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_file,
                              description='parameters file of the node (keyed /**)'),
        *(DeclareLaunchArgument(name, default_value=default, description=description)
          for name, (default, description) in ARGUMENTS.items()),
        OpaqueFunction(function=sim_node),
    ])
