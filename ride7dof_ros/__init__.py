# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Real-time 7-DOF full-vehicle ride simulator for ROS 2 and a sim-to-real gap diagnosis.

Layers, lowest first (``test/test_architecture.py`` enforces the directions):

- :mod:`ride7dof_ros.core`: the model, roads, scenarios, sensors, offline simulation;
- :mod:`ride7dof_ros.io`: topics, CDR wire details, recordings (read, write, repair);
- :mod:`ride7dof_ros.ros`: the node, its configuration, pacing, inputs, the recorder (the only
  layer that imports rclpy);
- :mod:`ride7dof_ros.emulator`: independent test vehicles (never the model they test);
- :mod:`ride7dof_ros.diagnosis`: the sim-to-real gap diagnosis;
- :mod:`ride7dof_ros.cli`, :mod:`ride7dof_ros.commands`, :mod:`ride7dof_ros.demo`: the
  command line.
"""

__version__ = '0.1.0'
