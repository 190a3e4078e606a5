# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Topic names, message types and frame ids of INTERFACE.md, and how channels map onto them.

Names are relative, so a node's namespace or a remap moves them; recordings store them absolute.

Sensor topics, for the corners ``<c>`` of the vehicle's layout:

* ``imu/body`` (``sensor_msgs/msg/Imu``, frame ``imu_link``): channels ``imu_*``;
* ``accel/sprung/<c>``, ``accel/unsprung/<c>`` (``sensor_msgs/msg/Imu``, frame
  ``accel_sprung_<c>`` / ``accel_unsprung_<c>``): one single-axis accelerometer each, in
  ``linear_acceleration.z`` (REP-145: orientation and angular velocity marked unavailable);
* ``displacement/sprung``, ``displacement/unsprung`` and ``suspension/travel``
  (``sensor_msgs/msg/JointState``, empty frame id): the displacement sensors as prismatic
  joints, the way ``joint_state_broadcaster`` publishes a rig's linear encoders. Each message
  holds the channels of its kind that are fitted, ``name[i]`` the channel name
  (``disp_sprung_<c>``, ``disp_unsprung_<c>``, ``travel_<c>``) and ``position[i]`` its value
  (m; absolute vertical displacement up +, or travel ``z_u - z_s`` with compression +, from
  where the recording starts); ``velocity`` and ``effort`` are empty.

Inputs: ``road/wheel_heights`` and ``actuator/forces`` (``std_msgs/msg/Float64MultiArray``,
one value per corner of the layout, corner order), ``vehicle/speed`` (``std_msgs/msg/Float64``).
The simulator node only subscribes to the two arrays; what a step applied (after validation,
limits and hold) it publishes on topics of their own, ``applied/road_heights`` and
``applied/actuator_forces`` (:data:`APPLIED`), of the same type and order.
"""

from __future__ import annotations

from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.vehicle import CORNERS

IMU = 'imu/body'
IMU_FRAME = 'imu_link'
SPRUNG = tuple(f'accel/sprung/{c}' for c in CORNERS)
UNSPRUNG = tuple(f'accel/unsprung/{c}' for c in CORNERS)
SPRUNG_FRAMES = tuple(f'accel_sprung_{c}' for c in CORNERS)
UNSPRUNG_FRAMES = tuple(f'accel_unsprung_{c}' for c in CORNERS)
DISP_SPRUNG = 'displacement/sprung'
DISP_UNSPRUNG = 'displacement/unsprung'
TRAVEL = 'suspension/travel'
ROAD = 'road/wheel_heights'
FORCES = 'actuator/forces'
SPEED = 'vehicle/speed'
APPLIED_ROAD = 'applied/road_heights'
APPLIED_FORCES = 'applied/actuator_forces'
#: The input topics and the topic on which the node publishes what it applied of each.
APPLIED = {ROAD: APPLIED_ROAD, FORCES: APPLIED_FORCES}
#: Ground truth of the node (INTERFACE.md): the body's odometry, the suspension joints, the
#: tire loads.
ODOM = 'odom'
JOINT_STATES = 'joint_states'
TIRE_LOADS = 'tire/loads'
ODOM_FRAME = 'odom'
BASE_FRAME = 'base_link'
ODOM_TYPE = 'nav_msgs/msg/Odometry'


def suspension_joint(corner: str) -> str:
    """Return the name of a corner's prismatic suspension joint on ``joint_states``."""
    return f'suspension_{corner}'


DIAGNOSTICS = '/diagnostics'
CLOCK = '/clock'

IMU_TYPE = 'sensor_msgs/msg/Imu'
JOINT_TYPE = 'sensor_msgs/msg/JointState'
ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'
SPEED_TYPE = 'std_msgs/msg/Float64'

#: Variance ((m/s^2)^2) in ``linear_acceleration_covariance`` of the x and y axes of a
#: single-axis accelerometer, which it does not measure (their values are 0): a standard
#: deviation of 1000 m/s^2 (about 100 g), so that a fusion filter gives them no weight. REP-145's
#: -1 in element 0 would mark the whole vector unavailable, the measured z axis with it.
UNMEASURED_VARIANCE = 1.0e6

#: Every topic a recording of a full-car test of accelerometers and gyro holds, with its type.
RECORDING_TYPES = {IMU: IMU_TYPE, **{t: IMU_TYPE for t in SPRUNG + UNSPRUNG},
                   ROAD: ARRAY_TYPE, FORCES: ARRAY_TYPE, SPEED: SPEED_TYPE}

#: The node's ground-truth topics and their types (recorded when the node publishes them).
GROUND_TRUTH_TYPES = {ODOM: ODOM_TYPE, JOINT_STATES: JOINT_TYPE, TIRE_LOADS: ARRAY_TYPE}

#: Single-axis accelerometer topics and their frames, in the order of their channels.
SINGLE_AXIS = tuple(zip(SPRUNG + UNSPRUNG, SPRUNG_FRAMES + UNSPRUNG_FRAMES))

#: Displacement topics (JointState) and the channel kind each carries.
JOINT_TOPICS = ((DISP_SPRUNG, 'disp_sprung'), (DISP_UNSPRUNG, 'disp_unsprung'),
                (TRAVEL, 'travel'))

#: Corner names of every layout (``r`` is the half-pitch car's rear and the half-roll car's
#: right wheel: a recording's layout tells them apart).
ALL_CORNERS = tuple(dict.fromkeys(c for layout in LAYOUTS.values() for c in layout.corners))


def single_axis(layout: str = 'full') -> tuple[tuple[str, str, str], ...]:
    """Return ``(topic, frame, channel)`` of a layout's accelerometers, in channel order."""
    corners = LAYOUTS[layout].corners
    return tuple((f'accel/{part}/{c}', f'accel_{part}_{c}', f'{part}_{c}')
                 for part in ('sprung', 'unsprung') for c in corners)


def recording_types(layout: str = 'full') -> dict[str, str]:
    """
    Return every topic a recording of ``layout`` may hold, with its type, in write order.

    The sensor topics, the inputs (``road/wheel_heights``, ``actuator/forces``, the commands as
    sent), the speed, and the inputs the node applied (``applied/*``).
    """
    return {IMU: IMU_TYPE, **{topic: IMU_TYPE for topic, _, _ in single_axis(layout)},
            **{topic: JOINT_TYPE for topic, _ in JOINT_TOPICS},
            ROAD: ARRAY_TYPE, FORCES: ARRAY_TYPE, SPEED: SPEED_TYPE,
            APPLIED_ROAD: ARRAY_TYPE, APPLIED_FORCES: ARRAY_TYPE}


def sensor_topics(layout: str, channels: tuple[str, ...]) -> tuple[tuple[str, str, str,
                                                                         tuple[str, ...]], ...]:
    """
    Return the topics that carry ``channels`` of ``layout``, in publication order.

    Each entry is ``(topic, message type, frame id, channels in message order)``: ``imu/body``
    when all six ``imu_*`` channels are there, one single-axis accelerometer topic per
    ``sprung_<c>`` / ``unsprung_<c>`` channel, one JointState topic per displacement kind with
    its channels in corner order. Channels of other layouts are ignored.
    """
    have = set(channels)
    imu = ('imu_ax', 'imu_ay', 'imu_az', 'imu_wx', 'imu_wy', 'imu_wz')
    out: list[tuple[str, str, str, tuple[str, ...]]] = []
    if have.issuperset(imu):
        out.append((IMU, IMU_TYPE, IMU_FRAME, imu))
    out += [(topic, IMU_TYPE, frame, (channel,)) for topic, frame, channel in single_axis(layout)
            if channel in have]
    for topic, kind in JOINT_TOPICS:
        names = tuple(f'{kind}_{c}' for c in LAYOUTS[layout].corners if f'{kind}_{c}' in have)
        if names:
            out.append((topic, JOINT_TYPE, '', names))
    return tuple(out)


#: Sensor groups, each with a publication rate of its own in the node: the body IMU, the body
#: and the wheel accelerometers, the displacement sensors.
SENSOR_GROUPS = ('imu', 'sprung', 'unsprung', 'displacement')


def sensor_group(topic: str) -> str:
    """Return the :data:`SENSOR_GROUPS` entry of a sensor topic (relative or absolute name)."""
    name = relative(topic)
    if name == IMU:
        return 'imu'
    if name in (DISP_SPRUNG, DISP_UNSPRUNG, TRAVEL):
        return 'displacement'
    for group in ('sprung', 'unsprung'):
        if name.startswith(f'accel/{group}/'):
            return group
    raise ValueError(f'{topic!r} is not a sensor topic')


#: Every topic a recording of any layout may hold, with its type (what readers look for).
READABLE_TYPES = {topic: msgtype for layout in LAYOUTS
                  for topic, msgtype in recording_types(layout).items()}


def absolute(topic: str) -> str:
    """Return ``topic`` with a leading slash, as recordings store it."""
    return topic if topic.startswith('/') else '/' + topic


def relative(topic: str) -> str:
    """Return ``topic`` without its leading slash."""
    return topic.lstrip('/')
