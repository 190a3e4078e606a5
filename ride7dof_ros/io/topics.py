"""
Topic names, message types and frame ids of INTERFACE.md, and how channels map onto them.

Names are relative, so a node's namespace or a remap moves them; recordings store them absolute.
"""

from __future__ import annotations

from ride7dof_ros.core.vehicle import CORNERS

IMU = 'imu/body'
IMU_FRAME = 'imu_link'
SPRUNG = tuple(f'accel/sprung/{c}' for c in CORNERS)
UNSPRUNG = tuple(f'accel/unsprung/{c}' for c in CORNERS)
SPRUNG_FRAMES = tuple(f'accel_sprung_{c}' for c in CORNERS)
UNSPRUNG_FRAMES = tuple(f'accel_unsprung_{c}' for c in CORNERS)
ROAD = 'road/wheel_heights'
FORCES = 'actuator/forces'
SPEED = 'vehicle/speed'
DIAGNOSTICS = '/diagnostics'
CLOCK = '/clock'

IMU_TYPE = 'sensor_msgs/msg/Imu'
ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'
SPEED_TYPE = 'std_msgs/msg/Float64'

#: Every topic a recording of a test may hold, with its message type.
RECORDING_TYPES = {IMU: IMU_TYPE, **{t: IMU_TYPE for t in SPRUNG + UNSPRUNG},
                   ROAD: ARRAY_TYPE, FORCES: ARRAY_TYPE, SPEED: SPEED_TYPE}

#: Single-axis accelerometer topics and their frames, in the order of their channels.
SINGLE_AXIS = tuple(zip(SPRUNG + UNSPRUNG, SPRUNG_FRAMES + UNSPRUNG_FRAMES))


def absolute(topic: str) -> str:
    """Return ``topic`` with a leading slash, as recordings store it."""
    return topic if topic.startswith('/') else '/' + topic


def relative(topic: str) -> str:
    """Return ``topic`` without its leading slash."""
    return topic.lstrip('/')
