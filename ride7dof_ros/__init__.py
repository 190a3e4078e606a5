"""
Real-time 7-DOF full-vehicle ride simulator for ROS 2 and a sim-to-real gap diagnosis.

The model core (:mod:`ride7dof_ros.vehicle`, :mod:`ride7dof_ros.model`,
:mod:`ride7dof_ros.road`, :mod:`ride7dof_ros.sensors`, :mod:`ride7dof_ros.simulation`,
:mod:`ride7dof_ros.recording`) never imports rclpy; only :mod:`ride7dof_ros.node` and
:mod:`ride7dof_ros.recorder` do.
"""

__version__ = '0.1.0'
