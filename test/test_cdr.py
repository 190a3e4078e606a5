# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The CDR bytes the node writes in place decode, with an independent reader, to the values written.

The reference is rosbags' CDR (de)serialiser, which shares no code with
:mod:`ride7dof_ros.io.cdr`; the node's template comes from rclpy in the node, from rosbags here.
"""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from ride7dof_ros.io.cdr import ImuBytes, array_bytes

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
Imu = 'sensor_msgs/msg/Imu'
Float64MultiArray = 'std_msgs/msg/Float64MultiArray'


def deserialize_message(raw: bytes, msgtype: str):
    return TYPESTORE.deserialize_cdr(raw, msgtype)


def _imu_template(frame_id: str) -> bytes:
    types = TYPESTORE.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id=frame_id)
    vector = types['geometry_msgs/msg/Vector3']
    orientation_cov = np.zeros(9)
    orientation_cov[0] = -1.0
    accel_cov = np.zeros(9)
    accel_cov[8] = 0.0025
    quaternion = types['geometry_msgs/msg/Quaternion']
    msg = types[Imu](
        header=header, orientation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=orientation_cov, angular_velocity=vector(x=0.0, y=0.0, z=0.0),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=vector(x=0.0, y=0.0, z=0.0),
        linear_acceleration_covariance=accel_cov)
    return bytes(TYPESTORE.serialize_cdr(msg, Imu))


@pytest.mark.parametrize('frame_id', ['', 'imu_link', 'accel_sprung_fl', 'accel_unsprung_rr'])
def test_imu_bytes_find_the_vectors_after_any_frame_id(frame_id):
    packer = ImuBytes(_imu_template(frame_id))
    msg = deserialize_message(packer.imu(5, 6, [0.5, 0.5, 0.5, 0.5], [7.0, 8.0, 9.0],
                                         [1.0, 2.0, 3.0]), Imu)
    assert msg.header.frame_id == frame_id and msg.header.stamp.nanosec == 6
    assert [msg.linear_acceleration.x, msg.linear_acceleration.y,
            msg.linear_acceleration.z] == [1.0, 2.0, 3.0]
    assert msg.linear_acceleration_covariance[8] == 0.0025


def test_imu_bytes_refuse_what_is_not_a_little_endian_imu():
    with pytest.raises(ValueError, match='not a little-endian CDR Imu'):
        ImuBytes(b'\x00\x00' + _imu_template('x')[2:])
    with pytest.raises(ValueError, match='cannot be'):
        ImuBytes(_imu_template('imu_link')[:100])


def test_imu_bytes_decode_to_the_values_written():
    template = _imu_template('accel_sprung_fl')
    packer = ImuBytes(template)
    msg = deserialize_message(packer.imu(1_797_000_000, 999_999_999, [0.1, 0.2, 0.3, 0.9],
                                         [1.0, 2.0, 3.0], [4.0, 5.0, 9.81]), Imu)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_797_000_000, 999_999_999)
    assert msg.header.frame_id == 'accel_sprung_fl'
    assert [msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w] == \
        [0.1, 0.2, 0.3, 0.9]
    assert [msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z] == \
        [1.0, 2.0, 3.0]
    assert [msg.linear_acceleration.x, msg.linear_acceleration.y,
            msg.linear_acceleration.z] == [4.0, 5.0, 9.81]
    assert msg.orientation_covariance[0] == -1.0
    assert msg.linear_acceleration_covariance[8] == 0.0025
    single = deserialize_message(ImuBytes(template).single_axis(3, 4, 7.5), Imu)
    assert single.linear_acceleration.z == 7.5 and single.header.stamp.nanosec == 4
    assert single.orientation.x == 0.0 and single.linear_acceleration.x == 0.0


@pytest.mark.parametrize('label', ['', 'a', 'abc', 'abcd',
                                   'ride7dof_sim/applied@1797134449467609305'])
def test_array_bytes_decode_to_the_values_written(label):
    msg = deserialize_message(array_bytes(label, [0.1, -0.0, 2.5, -1e-3]), Float64MultiArray)
    assert list(msg.data) == [0.1, -0.0, 2.5, -1e-3]
    assert len(msg.layout.dim) == 1 and msg.layout.dim[0].label == label
    assert (msg.layout.dim[0].size, msg.layout.dim[0].stride, msg.layout.data_offset) == (4, 4, 0)
