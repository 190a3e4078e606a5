"""
Recordings: rosbag2 directories with one MCAP file, in the layout of INTERFACE.md.

:func:`write_recording` writes a :class:`~ride7dof_ros.trace.Trace` with the ``rosbags``
library (CDR serialisation, stamps equal to log times, topics stored absolute);
:func:`read_recording` reads any recording of that layout, whichever program wrote it. Neither
imports rclpy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ride7dof_ros import topics
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.sensors import CHANNELS, IMU_CHANNELS, SPRUNG_CHANNELS, UNSPRUNG_CHANNELS
from ride7dof_ros.trace import Trace

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

#: Sensor topics in channel order: (topic, frame id, channels it carries).
SENSOR_TOPICS = ((topics.IMU, topics.IMU_FRAME, IMU_CHANNELS),) + tuple(
    (topic, frame, (channel,)) for (topic, frame), channel in
    zip(topics.SINGLE_AXIS, SPRUNG_CHANNELS + UNSPRUNG_CHANNELS))

#: Period of ``vehicle/speed`` messages in a written recording (s); the latest value holds.
SPEED_PERIOD = 0.1

_T = TYPESTORE.types
_ZERO9 = np.zeros(9)
_UNAVAILABLE9 = np.array([-1.0] + [0.0] * 8)


def _stamp(ns: int):
    return _T['builtin_interfaces/msg/Time'](sec=int(ns // 1_000_000_000),
                                             nanosec=int(ns % 1_000_000_000))


def _header(ns: int, frame: str):
    return _T['std_msgs/msg/Header'](stamp=_stamp(ns), frame_id=frame)


def _vector(x: float, y: float, z: float):
    return _T['geometry_msgs/msg/Vector3'](x=float(x), y=float(y), z=float(z))


def _array(values: np.ndarray):
    layout = _T['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
    return _T['std_msgs/msg/Float64MultiArray'](layout=layout,
                                               data=np.asarray(values, dtype=np.float64))


def imu_message(ns: int, accel: np.ndarray, rate: np.ndarray, quaternion: np.ndarray | None,
                accel_var: float = 0.0, gyro_var: float = 0.0):
    """Return a rosbags ``sensor_msgs/msg/Imu`` for the body IMU."""
    imu = _T['sensor_msgs/msg/Imu']
    if quaternion is None:
        orientation = _T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)
        orientation_cov = _UNAVAILABLE9
    else:
        orientation = _T['geometry_msgs/msg/Quaternion'](*map(float, quaternion))
        orientation_cov = _ZERO9
    return imu(header=_header(ns, topics.IMU_FRAME), orientation=orientation,
               orientation_covariance=orientation_cov, angular_velocity=_vector(*rate),
               angular_velocity_covariance=np.diag([gyro_var] * 3).ravel(),
               linear_acceleration=_vector(*accel),
               linear_acceleration_covariance=np.diag([accel_var] * 3).ravel())


def single_axis_message(ns: int, frame: str, value: float, accel_var: float = 0.0):
    """Return a rosbags ``sensor_msgs/msg/Imu`` for a single-axis accelerometer (REP-145)."""
    imu = _T['sensor_msgs/msg/Imu']
    return imu(header=_header(ns, frame),
               orientation=_T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
               orientation_covariance=_UNAVAILABLE9, angular_velocity=_vector(0, 0, 0),
               angular_velocity_covariance=_UNAVAILABLE9, linear_acceleration=_vector(0, 0, value),
               linear_acceleration_covariance=np.diag([0.0, 0.0, accel_var]).ravel())


def _check_new(path: Path) -> None:
    if path.exists():
        raise RecordingError(f'recording {path} already exists; refusing to overwrite it')
    if not path.parent.is_dir():
        raise RecordingError(f'cannot write recording {path}: folder {path.parent} does not '
                             f'exist')


def write_recording(trace: Trace, path: str | Path, *, accel_var: float = 0.0,
                    gyro_var: float = 0.0) -> Path:
    """
    Write ``trace`` as a rosbag2/MCAP recording at ``path`` (a new directory).

    Writes every sensor channel the trace has, ``road/wheel_heights`` at every sample,
    ``vehicle/speed`` every :data:`SPEED_PERIOD` seconds and ``actuator/forces`` at every
    sample when any force is non-zero. Refuses to overwrite an existing path.
    """
    path = Path(path)
    _check_new(path)
    stamps = trace.stamps_ns
    active_forces = bool(np.any(trace.forces != 0.0))
    try:
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
    except Exception as err:  # rosbags raises its own and OS errors alike
        raise RecordingError(f'cannot create recording {path}: {err}') from err
    try:
        for key, value in trace.meta.items():
            if isinstance(value, (str, int, float)):
                writer.set_custom_data(f'ride7dof.{key}', str(value))
        conns = {}
        for topic, msgtype in topics.RECORDING_TYPES.items():
            if topic == topics.FORCES and not active_forces:
                continue
            conns[topic] = writer.add_connection(topics.absolute(topic), msgtype,
                                                 typestore=TYPESTORE)
        quats = trace.orientation
        have = {topic: all(c in trace.channels for c in chans)
                for topic, _, chans in SENSOR_TOPICS}
        data = {name: np.asarray(values) for name, values in trace.channels.items()}
        next_speed = -np.inf
        for k, ns in enumerate(stamps):
            ns = int(ns)
            ser = TYPESTORE.serialize_cdr
            if have[topics.IMU]:
                accel = [data[c][k] for c in IMU_CHANNELS[:3]]
                rate = [data[c][k] for c in IMU_CHANNELS[3:]]
                msg = imu_message(ns, accel, rate, None if quats is None else quats[k],
                                  accel_var, gyro_var)
                writer.write(conns[topics.IMU], ns, ser(msg, topics.IMU_TYPE))
            for topic, frame, (channel,) in SENSOR_TOPICS[1:]:
                if have[topic]:
                    msg = single_axis_message(ns, frame, data[channel][k], accel_var)
                    writer.write(conns[topic], ns, ser(msg, topics.IMU_TYPE))
            writer.write(conns[topics.ROAD], ns, ser(_array(trace.road[k]), topics.ARRAY_TYPE))
            if active_forces:
                writer.write(conns[topics.FORCES], ns,
                             ser(_array(trace.forces[k]), topics.ARRAY_TYPE))
            if trace.time[k] >= next_speed:
                speed = _T['std_msgs/msg/Float64'](data=float(trace.speed[k]))
                writer.write(conns[topics.SPEED], ns, ser(speed, topics.SPEED_TYPE))
                next_speed = trace.time[k] + SPEED_PERIOD - 1e-9
    finally:
        writer.close()
    return path


def read_messages(path: str | Path, wanted: set[str] | None = None):
    """
    Yield ``(relative topic, msgtype, log time ns, message)`` from a recording, in log order.

    ``wanted`` limits the topics (relative names). Raises :class:`RecordingError` naming the
    recording when it cannot be opened or read.
    """
    from rosbags.highlevel import AnyReader  # a heavier import, needed only to read

    path = Path(path)
    if not path.exists():
        raise RecordingError(f'recording {path} does not exist')
    try:
        with AnyReader([path], default_typestore=TYPESTORE) as reader:
            conns = [c for c in reader.connections
                     if wanted is None or topics.relative(c.topic) in wanted]
            for conn, ns, raw in reader.messages(connections=conns):
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except Exception as err:
                    raise RecordingError(f'recording {path}: topic {conn.topic}: cannot '
                                         f'decode a {conn.msgtype} message at {ns} ns: '
                                         f'{err}') from err
                yield topics.relative(conn.topic), conn.msgtype, ns, msg
    except RecordingError:
        raise
    except Exception as err:
        raise RecordingError(f'cannot read recording {path}: {err}') from err


def _hold(src_t: np.ndarray, src_v: np.ndarray, t: np.ndarray, default: np.ndarray):
    """Zero-order hold of samples ``src_v`` at ``src_t`` onto ``t``; ``default`` before them."""
    if len(src_t) == 0:
        return np.broadcast_to(default, (len(t),) + np.shape(default)).copy()
    index = np.searchsorted(src_t, t, side='right') - 1
    out = src_v[np.clip(index, 0, None)].astype(float)
    out[index < 0] = default
    return out


def read_recording(path: str | Path) -> Trace:
    """
    Read a recording of the INTERFACE layout into a :class:`Trace`.

    The time axis is the stamps of the first sensor topic present (the body IMU normally);
    other sensor topics must share those stamps. ``road/wheel_heights`` is required and is
    interpolated linearly in time onto the sensor stamps; ``vehicle/speed`` and
    ``actuator/forces`` hold their latest value (zero before the first).
    """
    path = Path(path)
    series: dict[str, list] = {}
    types: dict[str, str] = {}
    for topic, msgtype, ns, msg in read_messages(path, set(topics.RECORDING_TYPES)):
        expected = topics.RECORDING_TYPES[topic]
        if msgtype != expected:
            raise RecordingError(f'recording {path}: topic /{topic} has type {msgtype}, '
                                 f'expected {expected}')
        types[topic] = msgtype
        if expected == topics.IMU_TYPE:
            la, av, q = msg.linear_acceleration, msg.angular_velocity, msg.orientation
            row = (ns, la.x, la.y, la.z, av.x, av.y, av.z, q.x, q.y, q.z, q.w,
                   msg.orientation_covariance[0])
        elif expected == topics.ARRAY_TYPE:
            data = np.asarray(msg.data, dtype=float)
            if data.shape != (4,):
                raise RecordingError(f'recording {path}: topic /{topic} at {ns} ns holds '
                                     f'{data.size} values, expected 4 (corner order)')
            row = (ns, *data)
        else:
            row = (ns, float(msg.data))
        series.setdefault(topic, []).append(row)
    present = [(topic, chans) for topic, _, chans in SENSOR_TOPICS if topic in series]
    if not present:
        raise RecordingError(f'recording {path} holds no sensor topic (expected /{topics.IMU} '
                             f'or the accelerometers)')
    if topics.ROAD not in series:
        raise RecordingError(f'recording {path} lacks /{topics.ROAD}: the road that excited '
                             f'the test is needed to replay it')
    arrays = {topic: np.array(rows, dtype=float) for topic, rows in series.items()}
    stamps = np.array([row[0] for row in series[present[0][0]]], dtype=np.int64)
    if np.any(np.diff(stamps) <= 0):
        raise RecordingError(f'recording {path}: stamps of /{present[0][0]} do not increase')
    start_ns = int(stamps[0])
    time = (stamps - start_ns) * 1e-9
    channels: dict[str, np.ndarray] = {}
    orientation = None
    for topic, chans in present:
        arr = arrays[topic]
        own = np.array([row[0] for row in series[topic]], dtype=np.int64)
        if own.shape != stamps.shape or np.any(own != stamps):
            raise RecordingError(f'recording {path}: /{topic} has {len(own)} samples not '
                                 f'stamped like the {len(stamps)} of /{present[0][0]}')
        if topic == topics.IMU:
            for i, name in enumerate(IMU_CHANNELS):
                channels[name] = arr[:, 1 + i]
            if np.all(arr[:, 11] != -1.0):
                orientation = arr[:, 7:11]
        else:
            channels[chans[0]] = arr[:, 3]
    road_arr = arrays[topics.ROAD]
    road_t = (np.array([row[0] for row in series[topics.ROAD]], dtype=np.int64)
              - start_ns) * 1e-9
    road = np.column_stack([np.interp(time, road_t, road_arr[:, 1 + i]) for i in range(4)])
    speed_rows = arrays.get(topics.SPEED, np.zeros((0, 2)))
    speed_t = (speed_rows[:, 0] - start_ns) * 1e-9 if len(speed_rows) else speed_rows[:, 0]
    speed = _hold(speed_t, speed_rows[:, 1] if len(speed_rows) else speed_rows[:, 0], time,
                  np.array(speed_rows[0, 1] if len(speed_rows) else 0.0))
    force_rows = arrays.get(topics.FORCES, np.zeros((0, 5)))
    force_t = (force_rows[:, 0] - start_ns) * 1e-9 if len(force_rows) else force_rows[:, 0]
    forces = _hold(force_t, force_rows[:, 1:5], time, np.zeros(4))
    ordered = {name: channels[name] for name in CHANNELS if name in channels}
    return Trace(time=time, start_ns=start_ns, channels=ordered, road=road, speed=speed,
                 forces=forces, orientation=orientation, meta={'source': str(path)})
