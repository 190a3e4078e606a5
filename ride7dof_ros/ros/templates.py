# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The node's message templates: every message of a sample serialised once, then filled in place.

Publishing bytes skips rclpy's conversion of a Python message (~6 us a message). Each template
is rclpy's serialisation of a message with distinct probe values in the fields to fill; the
probes are found by their bytes, once, so that no CDR offset is assumed, and each sample only
writes its stamp and values into the buffer (:class:`PatchedBytes`, :class:`JointBytes`,
:class:`~ride7dof_ros.io.cdr.ImuBytes`). :class:`SampleMessages` holds the templates of one
node's topics and returns the serialised messages of a sample with their publishers, in
publishing order.
"""

from __future__ import annotations

import math
import struct

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState

from ride7dof_ros.core.layout import BODY_COORDINATES
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.sensors import IMU_CHANNELS
from ride7dof_ros.core.simulation import Stepper
from ride7dof_ros.errors import Ride7dofError
from ride7dof_ros.io import topics
from ride7dof_ros.io.cdr import ImuBytes, applied_label, array_bytes
from ride7dof_ros.ros.config import SENSOR_GROUPS, SimConfig

#: Kinds of sensor message: the body IMU, a single-axis accelerometer, displacement joints.
IMU_KIND, AXIS_KIND, JOINTS_KIND = range(3)


def probe_values(n: int) -> list[float]:
    """Return ``n`` distinct doubles that no message field holds by chance."""
    return [0.123456789012345 + 0.0987654321 * i for i in range(n)]


class PatchedBytes:
    """
    A serialised message (with a header) whose stamp and chosen doubles are written in place.

    ``msg`` holds distinct probe values (:func:`probe_values`) in the fields to fill; each is found
    by its bytes in rclpy's serialisation, once, so that no CDR offset is assumed, and
    :meth:`fill` writes the values in the order of ``probes``. rclpy's buffer may end with
    padding of its own, which rosbags' deserialiser (the recordings') refuses: the template is
    cut to the length that ``msgtype`` decodes from in rosbags.
    """

    def __init__(self, msg, probes: tuple[float, ...] | list[float], msgtype: str) -> None:
        from ride7dof_ros.io.recording import TYPESTORE

        raw = serialize_message(msg)
        if raw[:2] != b'\x00\x01':
            raise Ride7dofError(f'{type(msg).__name__} is not serialised as little-endian CDR')
        for cut in range(9):
            try:
                TYPESTORE.deserialize_cdr(raw[:len(raw) - cut], msgtype)
            except Exception:  # noqa: BLE001 - rosbags' own errors: try a shorter one
                continue
            raw = raw[:len(raw) - cut]
            break
        else:
            raise Ride7dofError(f'rosbags cannot decode the {msgtype} template')
        self._offsets = []
        for probe in probes:
            packed = _DOUBLE.pack(probe)
            at = raw.find(packed)
            if at < 0 or raw.find(packed, at + 1) >= 0:
                raise Ride7dofError(f'cannot place field {probe!r} of a {type(msg).__name__} '
                                    f'template')
            self._offsets.append(at)
        self._buf = bytearray(raw)
        # runs of adjacent fields, each written by one struct: (offset, struct, first, end)
        self._runs: list[tuple[int, struct.Struct, int, int]] = []
        first = 0
        for i in range(1, len(self._offsets) + 1):
            if i == len(self._offsets) or self._offsets[i] != self._offsets[i - 1] + 8:
                self._runs.append((self._offsets[first], struct.Struct(f'<{i - first}d'),
                                   first, i))
                first = i

    def fill(self, sec: int, nanosec: int, values) -> bytes:
        """Return the message with this stamp and these values (in the order of the probes)."""
        buf = self._buf
        _STAMP.pack_into(buf, 4, sec, nanosec)
        for at, packer, first, end in self._runs:
            packer.pack_into(buf, at, *values[first:end])
        return bytes(buf)


class JointBytes:
    """
    A serialised ``sensor_msgs/msg/JointState`` whose stamp and positions are written in place.

    One prismatic joint per channel (``name``), ``position`` the readings, ``velocity`` and
    ``effort`` empty, frame id empty. The template is rclpy's serialisation of such a message,
    cut after its last field: rclpy's buffer ends with 8 bytes of its own allocation, which
    rosbags' deserialiser refuses. The positions are found in it by their values and the
    template is checked against rclpy's deserialiser, so that no CDR offset is assumed.
    """

    def __init__(self, names: tuple[str, ...]) -> None:
        n = len(names)
        probe = [1.0 / 3.0 + i for i in range(n)]
        msg = JointState()
        msg.name = list(names)
        msg.position = probe
        raw = serialize_message(msg)
        self._positions = struct.Struct(f'<{n}d')
        self._offset = raw.find(self._positions.pack(*probe))
        end = self._offset + 8 * n + 8  # the positions, then the empty velocity and effort
        if raw[:2] != b'\x00\x01' or self._offset < 0 or end > len(raw):
            raise Ride7dofError(f'cannot build a JointState template for {", ".join(names)}')
        self._buf = bytearray(raw[:end])
        back = deserialize_message(bytes(self._buf), JointState)
        if list(back.name) != list(names) or list(back.position) != probe:
            raise Ride7dofError(f'the JointState template for {", ".join(names)} does not '
                                f'decode to itself')

    def joints(self, sec: int, nanosec: int, values: list[float]) -> bytes:
        """Return the message with this stamp and these positions (channel order)."""
        buf = self._buf
        _STAMP.pack_into(buf, 4, sec, nanosec)
        self._positions.pack_into(buf, self._offset, *values)
        return bytes(buf)


_STAMP = struct.Struct('<iI')
_DOUBLE = struct.Struct('<d')


class SampleMessages:
    """
    The templates of one node's published topics and what fills them at each sample.

    Parameters
    ----------
    config : SimConfig
        The node's configuration (layout, noise, ground-truth switches).
    channels : tuple of str
        The sensor channels in canonical order
        (:func:`~ride7dof_ros.core.sensors.layout_channels`).
    sensor_topics : sequence
        ``(topic, message type, frame id, channels)`` of every sensor topic, in order.
    pubs : dict
        The publishers: ``'sensors'`` (a list, one per sensor topic), ``'road'``, ``'forces'``
        and the ground truth ``'odom'``, ``'joints'``, ``'loads'`` (None when switched off).

    """

    def __init__(self, config: SimConfig, channels: tuple[str, ...], sensor_topics,
                 pubs: dict) -> None:
        self.config = config
        self.channels = channels
        self.sensor_topics = sensor_topics
        self.pubs = pubs
        self._build_sensors()
        self._build_truth()
        #: Whether any ground-truth topic is published.
        self.has_truth = any(pubs.get(name) is not None for name in ('odom', 'joints', 'loads'))

    def _build_sensors(self) -> None:
        """
        Build the serialised template of every sensor topic and what fills it at each sample.

        ``self.outputs`` holds, per sensor topic in publication order, its group (index in
        :data:`SENSOR_GROUPS`), its kind (:data:`IMU_KIND`, :data:`AXIS_KIND`,
        :data:`JOINTS_KIND`), its publisher, its template and where its channels are in the
        readings: ``lo:hi``, as the readings are in canonical channel order, in which every
        topic's channels follow each other.
        """
        noise = self.config.noise
        accel_var = noise.accel_std ** 2 if noise is not None else 0.0
        gyro_var = noise.gyro_std ** 2 if noise is not None else 0.0
        unavailable = np.array([-1.0] + [0.0] * 8)
        self.outputs: list[tuple[int, int, object, object, int, int]] = []
        pairs = zip(self.sensor_topics, self.pubs['sensors'])
        for (topic, msgtype, frame, chans), pub in pairs:
            lo = self.channels.index(chans[0])
            hi = lo + len(chans)
            if self.channels[lo:hi] != chans:
                raise Ride7dofError(f'the channels of {topic} are not in canonical order: '
                                    f'{", ".join(self.channels)}')
            group = SENSOR_GROUPS.index(topics.sensor_group(topic))
            if msgtype == topics.JOINT_TYPE:
                kind, template = JOINTS_KIND, JointBytes(chans)
            elif topic == topics.IMU:
                imu = Imu()
                imu.header.frame_id = frame
                imu.linear_acceleration_covariance = np.diag([accel_var] * 3).ravel()
                imu.angular_velocity_covariance = np.diag([gyro_var] * 3).ravel()
                kind, template = IMU_KIND, ImuBytes(serialize_message(imu))
                if chans != IMU_CHANNELS:
                    raise Ride7dofError(f'{topic} carries {", ".join(IMU_CHANNELS)}, not '
                                        f'{", ".join(chans)}')
            else:
                msg = Imu()
                msg.header.frame_id = frame
                msg.orientation.w = 1.0
                msg.orientation_covariance = unavailable
                msg.angular_velocity_covariance = unavailable
                msg.linear_acceleration_covariance = np.diag(  # x, y: not measured
                    [topics.UNMEASURED_VARIANCE, topics.UNMEASURED_VARIANCE, accel_var]).ravel()
                kind, template = AXIS_KIND, ImuBytes(serialize_message(msg))
            self.outputs.append((group, kind, pub, template, lo, hi))

    def _build_truth(self) -> None:
        """
        Build the ground-truth templates and what fills them from the state.

        From the layout's model: the body coordinates (``z_b``, ``phi``, ``theta``, those the
        layout has) and the wheels' in the state, the corner map ``z_s = T q_body``, the static
        tire loads and the tire stiffness and damping.
        """
        cfg = self.config
        model = RideModel(cfg.vehicle)
        body = cfg.vehicle.layout_spec.body
        self._n_body, self._n_q = len(body), model.n_q
        self._body_index = tuple(body.index(name) if name in body else None
                                 for name in BODY_COORDINATES)
        corner_map = np.ascontiguousarray(model.corner_map)
        static_load = model.static_loads()['tire_force']
        # in Python floats for the loop (numpy costs ~1 us an operation on 4 values)
        self._corners_py = tuple(zip(corner_map.tolist(), static_load.tolist(),
                                     cfg.vehicle.kt.tolist(), cfg.vehicle.ct.tolist()))
        self._odom_bytes = self._joint_bytes = None
        if self.pubs.get('odom') is not None:
            msg = Odometry()
            msg.header.frame_id = topics.ODOM_FRAME
            msg.child_frame_id = topics.BASE_FRAME
            pose, twist = msg.pose.pose, msg.twist.twist
            probes = probe_values(11)
            (pose.position.z, pose.orientation.x, pose.orientation.y, pose.orientation.z,
             pose.orientation.w, twist.linear.x, twist.linear.y, twist.linear.z,
             twist.angular.x, twist.angular.y, twist.angular.z) = probes
            self._odom_bytes = PatchedBytes(msg, probes, topics.ODOM_TYPE)
        if self.pubs.get('joints') is not None:
            corners = cfg.vehicle.corners
            msg = JointState()
            msg.name = [topics.suspension_joint(c) for c in corners]
            probes = probe_values(2 * len(corners))
            msg.position = probes[:len(corners)]
            msg.velocity = probes[len(corners):]
            self._joint_bytes = PatchedBytes(msg, probes, topics.JOINT_TYPE)

    def truth(self, stamp_ns: int, stepper: Stepper) -> list[tuple[object, bytes]]:
        """
        Return the serialised ground-truth messages of the current sample.

        ``odom``: heave, roll, pitch (0 for a coordinate the layout lacks), the orientation
        quaternion (x, y, z, w) of ``R = R_y(pitch) R_x(roll)`` (as
        :func:`~ride7dof_ros.core.sensors.orientation_quaternion` has it), and the body's linear
        and angular velocity in ``base_link`` (the child frame, as nav_msgs/Odometry has it):
        ``R^T (0, 0, dz)`` and ``(droll, cos(roll) dpitch, -sin(roll) dpitch)``.
        ``joint_states``: the travel ``z_u - z_s`` from static (compression +) and its rate per
        corner. ``tire/loads``: the static load plus ``K_t (z_r - z_u) + C_t (dz_r - dz_u)`` per
        corner (N). In Python floats: numpy costs about a microsecond an operation on four
        values.
        """
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        x = stepper.x.tolist()
        nb, nq = self._n_body, self._n_q
        body, rates = x[:nb], x[nq:nq + nb]
        frames = []
        if self._odom_bytes is not None:
            (z, roll, pitch), (dz, droll, dpitch) = (
                [0.0 if i is None else values[i] for i in self._body_index]
                for values in (body, rates))
            cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
            hr, hp = 0.5 * roll, 0.5 * pitch
            chr_, shr, chp, shp = math.cos(hr), math.sin(hr), math.cos(hp), math.sin(hp)
            frames.append((self.pubs['odom'], self._odom_bytes.fill(sec, nanosec, (
                z, shr * chp, chr_ * shp, -shr * shp, chr_ * chp,
                -sp * dz, sr * cp * dz, cr * cp * dz, droll, cr * dpitch, -sr * dpitch))))
        loads_pub = self.pubs.get('loads')
        if self._joint_bytes is not None or loads_pub is not None:
            travel, travel_rate, loads = [], [], []
            road, road_rate = stepper.road.tolist(), stepper.road_rate.tolist()
            for i, (row, static, kt, ct) in enumerate(self._corners_py):
                z_u, dz_u = x[nb + i], x[nq + nb + i]
                travel.append(z_u - sum(t * q for t, q in zip(row, body)))
                travel_rate.append(dz_u - sum(t * q for t, q in zip(row, rates)))
                loads.append(static + kt * (road[i] - z_u) + ct * (road_rate[i] - dz_u))
            if self._joint_bytes is not None:
                frames.append((self.pubs['joints'],
                               self._joint_bytes.fill(sec, nanosec, travel + travel_rate)))
            if loads_pub is not None:
                frames.append((loads_pub, array_bytes(applied_label(stamp_ns), loads)))
        return frames

    def sample(self, stamp_ns: int, due: tuple[bool, ...], y: np.ndarray | None,
               quat: np.ndarray | None, road: np.ndarray, forces: np.ndarray,
               forces_active: bool) -> list[tuple[object, bytes]]:
        """
        Return the serialised messages of one sample, with their publishers, in publishing order.

        Built before the sample's deadline, so that at the deadline only the hand-over to DDS
        remains: the body IMU first, then the accelerometers, then the displacement sensors, then
        the applied inputs. ``due`` says which sensor groups (:data:`SENSOR_GROUPS`) publish at
        this step; ``y`` and ``quat`` may be None when none does.
        """
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        frames: list[tuple[object, bytes]] = []
        if y is not None:
            values = y.tolist()
            for group, kind, pub, template, lo, hi in self.outputs:
                if not due[group]:
                    continue
                if kind == AXIS_KIND:
                    frames.append((pub, template.single_axis(sec, nanosec, values[lo])))
                elif kind == IMU_KIND:
                    frames.append((pub, template.imu(sec, nanosec, quat.tolist(),
                                                     values[lo + 3:hi], values[lo:lo + 3])))
                else:
                    frames.append((pub, template.joints(sec, nanosec, values[lo:hi])))
        label = applied_label(stamp_ns)
        frames.append((self.pubs['road'], array_bytes(label, road.tolist())))
        if forces_active:
            frames.append((self.pubs['forces'], array_bytes(label, forces.tolist())))
        return frames
