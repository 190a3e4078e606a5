# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Recordings: rosbag2 directories with one MCAP file, in the layout of INTERFACE.md.

:func:`write_recording` writes a :class:`~ride7dof_ros.core.trace.Trace` with the ``rosbags``
library (CDR serialisation, zstd-compressed MCAP chunks, stamps equal to log times, topics
stored absolute); :func:`read_recording` reads any recording of that layout, whichever program
wrote it. Neither imports rclpy.

Any vehicle layout (``full``, ``half_pitch``, ``half_roll``, ``quarter``) and any subset of its
channels: topics and message types are those of :mod:`ride7dof_ros.io.topics` (displacement
and travel sensors as ``sensor_msgs/msg/JointState``, joint names = channel names). A reduced
layout is named by the custom data ``ride7dof.layout`` (written by :func:`write_recording`);
without it the reader tells the layout from the corner names and the input width, and refuses
an ambiguous recording (``r`` alone fits both half cars) unless the caller names it. A free
response (a drop test) has no road: the custom data ``ride7dof.no_road`` says so.

Policy for bad recordings (:func:`read_recording`)
--------------------------------------------------
A problem that makes the recording unusable raises :class:`RecordingError` with a message that
names the recording, the topic and the problem: a missing path, an empty folder, a folder
without ``metadata.yaml`` (a killed writer: ``ride7dof repair`` rebuilds it), a truncated or
corrupt MCAP file, no sensor topic, no ``road/wheel_heights``, a wrong message type or array
length, a layout that cannot be told or a corner or joint name the layout does not have,
sensor stamps that go backwards or repeat, sensor topics at different sample rates or off a
common regular grid, or a channel with more than :data:`MAX_MISSING_FRACTION` of its
samples missing or not finite.

A recoverable problem is reported and kept visible, never interpolated over:

* a gap in the sensor samples (stamps a whole number of periods apart) leaves NaN in the
  affected channels at the missing sample times; the time axis stays regular;
* NaN or infinite sensor values are kept as NaN;
* leading or trailing samples where not every sensor topic has data yet (a recorder that
  discovered some publishers later) are dropped;
* non-finite ``road/wheel_heights``, ``vehicle/speed`` or ``actuator/forces`` messages are
  dropped (the road is linear in time between the remaining samples, the others hold).

Each of these adds a line to ``trace.meta['warnings']``; the gaps are listed in
``trace.meta['gaps']`` (``{'topic', 'start', 'end', 'samples'}``, times in s from the first
sample) and ``trace.meta['missing']`` maps each channel to its count of NaN samples. Consumers
mask the NaN samples (``numpy.isfinite``).

Inputs the node applied: the simulator node publishes the road and forces it applied at each
sample on ``applied/road_heights`` and ``applied/actuator_forces``, stamped by the label of their
first layout dimension (:func:`ride7dof_ros.io.cdr.applied_label`); the commands it took on
``road/wheel_heights`` and ``actuator/forces`` (a controller's, a rig's) are recorded too. The
reader takes the road and the forces from ``applied/*`` where present (at the stamp of the label,
else at the log time) and counts the messages on the input topic in
``trace.meta['external_commands']``; else from ``road/wheel_heights`` and ``actuator/forces``
(files written by :func:`write_recording`, other tools, emulators and importers).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.sensors import (
    IMU_CHANNELS,
    SPRUNG_CHANNELS,
    UNSPRUNG_CHANNELS,
    layout_channels,
)
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io import topics
from ride7dof_ros.io.cdr import parse_applied_label

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

#: Sensor topics in channel order: (topic, frame id, channels it carries).
SENSOR_TOPICS = ((topics.IMU, topics.IMU_FRAME, IMU_CHANNELS),) + tuple(
    (topic, frame, (channel,)) for (topic, frame), channel in
    zip(topics.SINGLE_AXIS, SPRUNG_CHANNELS + UNSPRUNG_CHANNELS))

#: Largest share of a channel's samples that may be missing or not finite (gaps, NaN).
MAX_MISSING_FRACTION = 0.2

#: Relative tolerance on a sample interval, as a share of the sample period.
GRID_TOLERANCE = 0.25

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
    array = _T['std_msgs/msg/Float64MultiArray']
    return array(layout=layout, data=np.ascontiguousarray(values, dtype=np.float64))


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
               linear_acceleration_covariance=np.diag(  # x, y: not measured
                   [topics.UNMEASURED_VARIANCE, topics.UNMEASURED_VARIANCE, accel_var]).ravel())


def joint_message(ns: int, names: tuple[str, ...], positions: np.ndarray):
    """Return a rosbags ``sensor_msgs/msg/JointState`` of displacement channels (m)."""
    state = _T['sensor_msgs/msg/JointState']
    return state(header=_header(ns, ''), name=list(names),
                 position=np.ascontiguousarray(positions, dtype=np.float64),
                 velocity=np.zeros(0), effort=np.zeros(0))


def _sensor_topics(layout: str) -> tuple[tuple[str, str, tuple[str, ...]], ...]:
    """Return ``(topic, frame, channels it may carry)`` of every sensor topic of ``layout``."""
    corners = LAYOUTS[layout].corners
    return (((topics.IMU, topics.IMU_FRAME, IMU_CHANNELS),)
            + tuple((topic, frame, (channel,))
                    for topic, frame, channel in topics.single_axis(layout))
            + tuple((topic, '', tuple(f'{kind}_{c}' for c in corners))
                    for topic, kind in topics.JOINT_TOPICS))


def check_new(path: str | Path) -> Path:
    """
    Return ``path`` if a new recording can be created there, else raise :class:`RecordingError`.

    Refuses an existing path (never overwrites), a missing parent folder and a parent folder
    this process cannot write to.
    """
    import os

    path = Path(path)
    if path.exists() or path.is_symlink():
        raise RecordingError(f'recording {path} already exists; refusing to overwrite it')
    parent = path.parent
    if not parent.is_dir():
        raise RecordingError(f'cannot write recording {path}: folder {parent} does not exist')
    if not os.access(parent, os.W_OK | os.X_OK):
        raise RecordingError(f'cannot write recording {path}: folder {parent} is not writable')
    return path


def open_writer(path: str | Path, compress: bool = True) -> Writer:
    """
    Create and open a rosbags rosbag2 writer (version 9, MCAP storage) for a new recording.

    ``compress`` enables zstd compression of the MCAP chunks (storage compression: readers
    decompress transparently; ``metadata.yaml`` shows no file or message compression). Raises
    :class:`RecordingError` when the path exists or cannot be created.
    """
    path = check_new(path)
    try:
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
    except Exception as err:  # rosbags raises its own and OS errors alike
        raise RecordingError(f'cannot create recording {path}: {err}') from err
    return writer


def write_recording(trace: Trace, path: str | Path, *, accel_var: float = 0.0,
                    gyro_var: float = 0.0, compress: bool = True) -> Path:
    """
    Write ``trace`` as a rosbag2/MCAP recording at ``path`` (a new directory).

    Writes every sensor channel of the trace's layout that the trace has (the IMU when it has
    all six ``imu_*`` channels, a JointState topic per displacement kind with the channels of
    that kind it has), ``road/wheel_heights`` at every sample (unless ``trace.meta['no_road']``
    is true: a free response), ``vehicle/speed`` every :data:`SPEED_PERIOD` seconds and
    ``actuator/forces`` at every sample when any force is non-zero. A layout other than
    ``full`` is stored as the custom data ``ride7dof.layout``. Refuses to overwrite an existing
    path.

    Parameters
    ----------
    trace : Trace
        The samples to write.
    path : str or Path
        New recording directory.
    accel_var, gyro_var : float
        Noise variances written into the Imu covariances ((m/s^2)^2, (rad/s)^2).
    compress : bool
        zstd-compress the MCAP chunks (about ten times smaller).

    Returns
    -------
    Path
        The recording directory.

    Raises
    ------
    RecordingError
        When the path exists or cannot be written (the part written so far is left in place).
    """
    path = Path(path)
    stamps = trace.stamps_ns
    active_forces = bool(np.any(trace.forces != 0.0))
    writer = open_writer(path, compress)
    try:
        for key, value in trace.meta.items():
            if isinstance(value, (str, int, float)):
                writer.set_custom_data(f'ride7dof.{key}', str(value))
        if trace.layout != 'full':
            writer.set_custom_data('ride7dof.layout', trace.layout)
        no_road = bool(trace.meta.get('no_road', False))
        sensors = topics.sensor_topics(trace.layout, tuple(trace.channels))
        have = {topic: chans for topic, _, _, chans in sensors}
        conns = {}
        own_topics = set(topics.APPLIED.values())  # the node's, not an offline run's
        for topic, msgtype in topics.recording_types(trace.layout).items():
            if (topic in own_topics or (topic == topics.FORCES and not active_forces)
                    or (topic == topics.ROAD and no_road)
                    or (msgtype != topics.ARRAY_TYPE and topic != topics.SPEED
                        and topic not in have)):
                continue
            conns[topic] = writer.add_connection(topics.absolute(topic), msgtype,
                                                 typestore=TYPESTORE)
        quats = trace.orientation
        data = {name: np.asarray(values) for name, values in trace.channels.items()}
        single = [(topic, frame, data[chans[0]]) for topic, msgtype, frame, chans in sensors
                  if msgtype == topics.IMU_TYPE and topic != topics.IMU]
        joints = [(topic, chans, np.column_stack([data[c] for c in chans]))
                  for topic, msgtype, _, chans in sensors if msgtype == topics.JOINT_TYPE]
        next_speed = -np.inf
        for k, ns in enumerate(stamps):
            ns = int(ns)
            ser = TYPESTORE.serialize_cdr
            if topics.IMU in have:
                accel = [data[c][k] for c in IMU_CHANNELS[:3]]
                rate = [data[c][k] for c in IMU_CHANNELS[3:]]
                msg = imu_message(ns, accel, rate, None if quats is None else quats[k],
                                  accel_var, gyro_var)
                writer.write(conns[topics.IMU], ns, ser(msg, topics.IMU_TYPE))
            for topic, frame, values in single:
                msg = single_axis_message(ns, frame, values[k], accel_var)
                writer.write(conns[topic], ns, ser(msg, topics.IMU_TYPE))
            for topic, names, values in joints:
                writer.write(conns[topic], ns,
                             ser(joint_message(ns, names, values[k]), topics.JOINT_TYPE))
            if not no_road:
                writer.write(conns[topics.ROAD], ns,
                             ser(_array(trace.road[k]), topics.ARRAY_TYPE))
            if active_forces:
                writer.write(conns[topics.FORCES], ns,
                             ser(_array(trace.forces[k]), topics.ARRAY_TYPE))
            if trace.time[k] >= next_speed:
                speed = _T['std_msgs/msg/Float64'](data=float(trace.speed[k]))
                writer.write(conns[topics.SPEED], ns, ser(speed, topics.SPEED_TYPE))
                next_speed = trace.time[k] + SPEED_PERIOD - 1e-9
        writer.close()
    except Exception as err:
        try:
            writer.abort()
        except Exception:  # noqa: BLE001 - the first error is the one to report
            pass
        raise RecordingError(f'cannot write recording {path}: {err} (the part written so far '
                             f'is left in place)') from err
    return path


def _open_path(path: Path) -> Path:
    """Return the rosbag2 directory of ``path``, or raise a RecordingError saying what is off."""
    if not path.exists():
        raise RecordingError(f'recording {path} does not exist')
    if path.is_file():
        if path.suffix == '.mcap' and (path.parent / 'metadata.yaml').is_file():
            return path.parent
        raise RecordingError(f'recording {path} is a file; a recording is a rosbag2 directory '
                             f'(metadata.yaml and one .mcap file)')
    try:
        entries = sorted(p.name for p in path.iterdir())
    except OSError as err:
        raise RecordingError(f'cannot read recording {path}: {err}') from err
    if not entries:
        raise RecordingError(f'recording {path} is an empty folder')
    if 'metadata.yaml' not in entries:
        if any(name.endswith('.mcap') for name in entries):
            raise RecordingError(f'recording {path} has no metadata.yaml (was its writer '
                                 f'killed?); `ride7dof repair {path}` rebuilds it')
        raise RecordingError(f'recording {path} has no metadata.yaml and no .mcap file')
    return path


def _match_topics(names: list[str], wanted: set[str] | None) -> dict[str, str]:
    """
    Map stored topic names to the relative names of ``wanted``.

    A name matches when it equals a wanted name (with or without its leading slash) or, when no
    stored name matches that way, when all matching names share one namespace prefix (a
    recording of a node in a namespace, such as ``/rig1/imu/body``).
    """
    rel = {name: topics.relative(name) for name in names}
    if wanted is None:
        return rel
    exact = {name: r for name, r in rel.items() if r in wanted}
    if exact:
        return exact
    prefixed: dict[str, dict[str, str]] = {}
    for name, r in rel.items():
        for w in wanted:
            if r.endswith('/' + w):
                prefixed.setdefault(r[:-len(w) - 1], {})[name] = w
    return next(iter(prefixed.values())) if len(prefixed) == 1 else {}


def read_messages(path: str | Path, wanted: set[str] | None = None):
    """
    Yield ``(relative topic, msgtype, log time ns, message)`` from a recording, in log order.

    ``wanted`` limits the topics (relative names); a recording made in one namespace
    (``/ns/imu/body``) matches too, and its topics are yielded without the namespace. Raises
    :class:`RecordingError` naming the recording, and the topic when known, when it cannot be
    opened, read or decoded.
    """
    from rosbags.highlevel import AnyReader  # a heavier import, needed only to read

    path = _open_path(Path(path))
    try:
        with AnyReader([path], default_typestore=TYPESTORE) as reader:
            names = _match_topics(sorted({c.topic for c in reader.connections}), wanted)
            conns = [c for c in reader.connections if c.topic in names]
            if not conns:  # rosbags reads every connection when given none
                return
            for conn, ns, raw in reader.messages(connections=conns):
                try:
                    msg = reader.deserialize(raw, conn.msgtype)
                except Exception as err:
                    raise RecordingError(f'recording {path}: topic {conn.topic}: cannot '
                                         f'decode a {conn.msgtype} message at {ns} ns: '
                                         f'{err}') from err
                yield names[conn.topic], conn.msgtype, ns, msg
    except RecordingError:
        raise
    except Exception as err:  # rosbags, OS and decoding errors of a corrupt file alike
        raise RecordingError(f'cannot read recording {path}: {type(err).__name__}: '
                             f'{err}') from err


def _hold(src_t: np.ndarray, src_v: np.ndarray, t: np.ndarray, default: np.ndarray):
    """Zero-order hold of samples ``src_v`` at ``src_t`` onto ``t``; ``default`` before them."""
    if len(src_t) == 0:
        return np.broadcast_to(default, (len(t),) + np.shape(default)).copy()
    index = np.searchsorted(src_t, t, side='right') - 1
    out = src_v[np.clip(index, 0, None)].astype(float)
    out[index < 0] = default
    return out


def _stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _check_stamps(path: Path, topic: str, stamps: np.ndarray, what: str = 'stamps') -> None:
    """Raise if ``stamps`` (ns, in log order) go backwards or repeat."""
    step = np.diff(stamps)
    bad = np.flatnonzero(step <= 0)
    if len(bad):
        i = int(bad[0])
        problem = 'repeat' if step[i] == 0 else 'go backwards'
        raise RecordingError(f'recording {path}: topic /{topic}: {what} {problem} at message '
                             f'{i + 1} ({stamps[i]} ns then {stamps[i + 1]} ns; '
                             f'{int(np.sum(step <= 0))} such messages)')


def _runs(missing: np.ndarray) -> list[tuple[int, int]]:
    """Return (first, last) index of each run of True in ``missing``."""
    edges = np.diff(np.concatenate([[0], missing.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def _grid(path: Path, stamps: dict[str, np.ndarray], warnings: list[str],
          max_missing: float):
    """
    Put the sensor topics' stamps on one regular grid.

    Returns ``(grid_ns, positions)``: the grid's stamps (ns; missing ones placed a whole number
    of periods after the last present one) and, per topic, the grid index of each of its
    samples, or -1 for a sample outside the span every topic covers.
    """
    first = max(int(s[0]) for s in stamps.values())
    last = min(int(s[-1]) for s in stamps.values())
    if last <= first:
        raise RecordingError(f'recording {path}: the sensor topics do not overlap in time '
                             f'(' + ', '.join(f'/{t}: {s[0]}..{s[-1]} ns'
                                              for t, s in stamps.items()) + ')')
    union = np.unique(np.concatenate(list(stamps.values())))
    union = union[(union >= first) & (union <= last)]
    if len(union) < 2:
        raise RecordingError(f'recording {path}: fewer than two sensor samples')
    periods = {topic: float(np.median(np.diff(own))) for topic, own in stamps.items()}
    # the grid is the fastest topic's; a slower one must sample every m-th of its points
    ref = min(periods, key=periods.get)
    period = periods[ref]
    for topic, own_period in periods.items():
        every = max(round(own_period / period), 1)
        if abs(own_period / (every * period) - 1.0) > 0.01:
            raise RecordingError(f'recording {path}: topic /{topic} is sampled at '
                                 f'{1e9 / own_period:.6g} Hz, /{ref} at {1e9 / period:.6g} Hz '
                                 f'(mismatched sample rates: not a whole multiple)')
    step = np.diff(union)
    ratio = step / period
    whole = np.rint(ratio)
    bad = np.flatnonzero((np.abs(ratio - whole) > GRID_TOLERANCE) | (whole < 1))
    if len(bad):
        i = int(bad[0])
        owner = [next(t for t, s in stamps.items() if np.isin(union[j], s)) for j in (i, i + 1)]
        raise RecordingError(f'recording {path}: topic /{owner[1]}: stamp {union[i + 1]} ns is '
                             f'{step[i] / period:.2f} sample periods after stamp {union[i]} ns '
                             f'of /{owner[0]}; the sensor topics are not sampled on one regular '
                             f'grid of {period * 1e-6:.4g} ms')
    index = np.concatenate([[0], np.cumsum(whole.astype(np.int64))])
    n = int(index[-1]) + 1
    if len(union) < (1.0 - max_missing) * n:
        i = int(np.argmax(whole))
        raise RecordingError(f'recording {path}: the sensor stamps span {n} sample periods of '
                             f'{period * 1e-6:.4g} ms but hold only {len(union)} samples (the '
                             f'longest gap: {int(whole[i]) - 1} samples after {union[i]} ns); '
                             f'more than {max_missing:.0%} missing')
    # relative to the first stamp: float64 cannot hold epoch stamps (~1.7e18 ns) to the ns
    grid = union[0] + np.rint(np.interp(np.arange(n), index, union - union[0])).astype(np.int64)
    positions = {}
    for topic, own in stamps.items():
        inside = (own >= first) & (own <= last)
        pos = np.full(len(own), -1, dtype=np.int64)
        pos[inside] = index[np.searchsorted(union, own[inside])]
        positions[topic] = pos
        dropped = int(np.sum(~inside))
        if dropped:
            warnings.append(f'/{topic}: {dropped} samples outside the span every sensor topic '
                            f'covers dropped')
    return grid, positions


def _input_series(path: Path, topic: str, rows: list, width: int, warnings: list[str],
                  strict: bool):
    """Return (stamps ns, values (n, width)) of an input topic, non-finite rows dropped."""
    arr = np.array(rows, dtype=float).reshape(-1, 1 + width)
    stamps = np.array([row[0] for row in rows], dtype=np.int64)
    if strict:
        _check_stamps(path, topic, stamps, 'log times')
    good = np.all(np.isfinite(arr[:, 1:]), axis=1)
    if not np.all(good):
        warnings.append(f'/{topic}: {int(np.sum(~good))} of {len(good)} messages hold NaN or '
                        f'Inf values and were dropped')
    return stamps[good], arr[good, 1:]


def read_recording(path: str | Path, *,
                   max_missing: float = MAX_MISSING_FRACTION,
                   layout: str | None = None) -> Trace:
    """
    Read a recording of the INTERFACE layout into a :class:`Trace`.

    The time axis is the sensor topics' header stamps, on one regular grid (see the module
    docstring for gaps, NaN and the other problems that are reported rather than refused).
    ``road/wheel_heights`` is required (unless the custom data ``ride7dof.no_road`` is true: a
    free response, read with a road at zero) and is interpolated linearly in time (by log time)
    onto the sensor stamps; ``vehicle/speed`` and ``actuator/forces`` hold their latest value
    (``vehicle/speed`` its first value before it, the forces zero). Any subset of the layout's
    sensor channels may be present.

    Parameters
    ----------
    path : str or Path
        The rosbag2 directory (or its ``.mcap`` file).
    max_missing : float
        Largest share of a channel's samples that may be missing or not finite.
    layout : str, optional
        The vehicle layout; by default the custom data ``ride7dof.layout``, else the one the
        corner names and the input width tell (four corners: ``full``).

    Returns
    -------
    Trace
        With ``meta`` keys ``source``, ``warnings``, ``gaps``, ``missing`` and
        ``external_commands``, and the recording's ``ride7dof.*`` custom data (``scenario``,
        ``rate_hz`` as written by :func:`write_recording`, ``repaired_from`` ...) as strings.

    Raises
    ------
    RecordingError
        When the recording cannot be used; the message names the file, topic and problem.
    """
    path = Path(path)
    custom = _custom_data(path)
    layout = layout if layout is not None else custom.get('layout')
    if layout is not None and layout not in LAYOUTS:
        raise RecordingError(f'recording {path}: unknown layout {layout!r}; known: '
                             f'{", ".join(LAYOUTS)}')
    width = None if layout is None else LAYOUTS[layout].n_corners
    series: dict[str, list] = {}
    joint_names: dict[str, tuple[str, ...]] = {}
    arrays: dict[str, list[tuple[int, int, np.ndarray]]] = {}
    own_topics = set(topics.APPLIED.values())
    external: dict[str, int] = {}
    for topic, msgtype, ns, msg in read_messages(path, set(topics.READABLE_TYPES)):
        expected = topics.READABLE_TYPES[topic]
        if msgtype != expected:
            raise RecordingError(f'recording {path}: topic /{topic} has type {msgtype}, '
                                 f'expected {expected}')
        try:
            if expected == topics.IMU_TYPE:
                la, av, q = msg.linear_acceleration, msg.angular_velocity, msg.orientation
                row = (_stamp_ns(msg.header.stamp), la.x, la.y, la.z, av.x, av.y, av.z,
                       q.x, q.y, q.z, q.w, msg.orientation_covariance[0])
            elif expected == topics.JOINT_TYPE:
                names = tuple(str(name) for name in msg.name)
                known = joint_names.setdefault(topic, _joint_channels(path, topic, names))
                if names != known:
                    raise RecordingError(f'recording {path}: topic /{topic} at {ns} ns names '
                                         f'{", ".join(names) or "no joint"}, its first message '
                                         f'{", ".join(known)}')
                position = np.asarray(msg.position, dtype=float)
                if position.shape != (len(names),):
                    raise RecordingError(f'recording {path}: topic /{topic} at {ns} ns holds '
                                         f'{position.size} positions for {len(names)} names')
                row = (_stamp_ns(msg.header.stamp), *position)
            elif expected == topics.ARRAY_TYPE:
                data = np.asarray(msg.data, dtype=float)
                stamp = ns
                if topic in own_topics:  # the node's: its sample stamp is in the label
                    dims = msg.layout.dim
                    label = parse_applied_label(dims[0].label) if len(dims) else None
                    stamp = ns if label is None else label
                arrays.setdefault(topic, []).append((stamp, ns, data))
                continue
            else:
                row = (ns, float(msg.data))
        except RecordingError:
            raise
        except Exception as err:  # a decoded message with absurd content
            raise RecordingError(f'recording {path}: topic /{topic}: unusable message at {ns} '
                                 f'ns: {err}') from err
        series.setdefault(topic, []).append(row)
    sources, width = _inputs(path, arrays, series, external, width)
    if layout is None:
        layout = _infer_layout(path, series, width, joint_names)
    no_road = custom.get('no_road', '').lower() in ('true', '1', 'yes')
    trace = _assemble(path, series, max_missing, layout, joint_names, no_road, sources)
    trace.meta['external_commands'] = {topics.absolute(t): n for t, n in external.items()}
    for key, value in custom.items():
        trace.meta.setdefault(key, value)
    if no_road:
        trace.meta['no_road'] = True
    return trace


def _inputs(path: Path, arrays: dict[str, list[tuple[int, int, np.ndarray]]],
            series: dict[str, list], external: dict[str, int],
            width: int | None) -> tuple[dict[str, str], int | None]:
    """
    Put the road and the forces into ``series``, from ``applied/*`` where present.

    ``arrays`` holds ``(stamp, log time, values)`` per array topic. For each input, the node's
    ``applied/*`` topic wins when the recording has it (the commands on the input topic are
    then only counted in ``external``: some may have been refused); else the input topic itself
    is read. ``width`` (None when not known) is taken from the first source message of 1, 2 or
    4 values. Returns the topic each input was read from and the width.
    """
    names: dict[str, str] = {}
    for plain, own in topics.APPLIED.items():
        if own in arrays:
            names[plain] = own
            if plain in arrays:
                external[plain] = len(arrays.pop(plain))
        elif plain in arrays:
            names[plain] = plain
    if width is None:  # the layout, unless named, follows the first input
        firsts = [arrays[names[plain]][0][2] for plain in topics.APPLIED if plain in names]
        width = next((first.size for first in firsts if first.size in (1, 2, 4)), None)
    for plain, source in names.items():
        rows = arrays[source]
        for _, ns, data in rows:
            if data.shape != (width,):
                raise RecordingError(f'recording {path}: topic /{source} at {ns} ns holds '
                                     f'{data.size} values, expected {width or 4} (corner '
                                     f'order)')
        if source != plain:  # stamps from the labels: sort them, as log times are
            rows = sorted(rows, key=lambda row: row[0])
        series[plain] = [(stamp, *data) for stamp, _, data in rows]
    return names, width


def _joint_channels(path: Path, topic: str, names: tuple[str, ...]) -> tuple[str, ...]:
    """Check the joint names of a displacement topic's first message: its channel names."""
    kind = dict(topics.JOINT_TOPICS)[topic]
    allowed = {f'{kind}_{c}' for c in topics.ALL_CORNERS}
    bad = [name for name in names if name not in allowed]
    if bad or not names or len(set(names)) != len(names):
        raise RecordingError(f'recording {path}: topic /{topic} names joints '
                             f'{", ".join(names) or "(none)"}; expected distinct channel names '
                             f'{kind}_<corner>')
    return names


def _infer_layout(path: Path, series: dict[str, list], width: int | None,
                  joint_names: dict[str, tuple[str, ...]]) -> str:
    """Return the layout the recording's corner names and input width tell."""
    corners = {topic.rsplit('/', 1)[1] for topic in series if topic.startswith('accel/')}
    corners |= {name.rsplit('_', 1)[1] for names in joint_names.values() for name in names}
    fits = [name for name, spec in LAYOUTS.items()
            if corners <= set(spec.corners) and width in (None, spec.n_corners)]
    if len(fits) > 1 and width is None and not corners:
        fits = ['full']  # only the IMU and no input: the full car, as before layouts
    if len(fits) != 1:
        raise RecordingError(f'recording {path}: cannot tell its layout from the corners '
                             f'{", ".join(sorted(corners)) or "(none)"} and inputs of '
                             f'{width} values ({", ".join(fits) or "no layout"} fit); name it '
                             f'(custom data ride7dof.layout or read_recording(layout=...))')
    return fits[0]


def _custom_data(path: Path) -> dict[str, str]:
    """Return the ``ride7dof.*`` custom data of ``metadata.yaml`` (without the prefix)."""
    import yaml

    folder = path.parent if path.is_file() else path
    try:
        info = yaml.safe_load((folder / 'metadata.yaml').read_text())
        custom = info['rosbag2_bagfile_information'].get('custom_data') or {}
        return {str(k)[len('ride7dof.'):]: str(v) for k, v in custom.items()
                if str(k).startswith('ride7dof.')}
    except Exception:  # noqa: BLE001 - optional descriptions only; the data were read fine
        return {}


def _assemble(path: Path, series: dict[str, list], max_missing: float, layout: str = 'full',
              joint_names: dict[str, tuple[str, ...]] | None = None,
              no_road: bool = False, sources: dict[str, str] | None = None) -> Trace:
    """
    Build the Trace of :func:`read_recording` from the rows of each topic.

    ``sources`` maps each input (``road/wheel_heights``, ``actuator/forces``) to the topic its
    rows were read from, for the messages.
    """
    sources = sources or {}
    road_name = sources.get(topics.ROAD, topics.ROAD)
    warnings: list[str] = []
    joint_names = joint_names or {}
    spec = LAYOUTS[layout]
    for topic in series:
        corner = topic.rsplit('/', 1)[1]
        if topic.startswith('accel/') and corner not in spec.corners:
            raise RecordingError(f'recording {path}: topic /{topic} names corner {corner!r}; '
                                 f'layout {layout} has corners {", ".join(spec.corners)}')
    for topic, names in joint_names.items():
        for name in names:
            if name.rsplit('_', 1)[1] not in spec.corners:
                raise RecordingError(f'recording {path}: topic /{topic}: joint {name} names a '
                                     f'corner layout {layout} does not have '
                                     f'({", ".join(spec.corners)})')
    present = [(topic, joint_names[topic] if topic in joint_names else chans)
               for topic, _, chans in _sensor_topics(layout) if topic in series]
    if not present:
        raise RecordingError(f'recording {path} holds no sensor topic (expected /{topics.IMU} '
                             f'or the accelerometers)')
    if topics.ROAD not in series and not no_road:
        raise RecordingError(f'recording {path} lacks /{topics.ROAD}: the road that excited '
                             f'the test is needed to replay it')
    stamps = {}
    for topic, _ in present:
        own = np.array([row[0] for row in series[topic]], dtype=np.int64)
        if len(own) < 2:
            raise RecordingError(f'recording {path}: topic /{topic} holds {len(own)} message(s), '
                                 f'a trace needs at least two')
        _check_stamps(path, topic, own, 'header stamps')
        stamps[topic] = own
    grid, positions = _grid(path, stamps, warnings, max_missing)
    n = len(grid)
    start_ns = int(grid[0])
    time = (grid - start_ns) * 1e-9
    channels: dict[str, np.ndarray] = {}
    orientation = None
    gaps = []
    sample_every: dict[str, int] = {}
    grid_period = float(np.median(np.diff(grid)))
    expected: dict[str, np.ndarray] = {}  # per topic, the grid points it samples
    for topic, chans in present:
        arr = np.array(series[topic], dtype=float)
        pos = positions[topic]
        keep = pos >= 0
        every = max(int(np.rint(np.median(np.diff(stamps[topic])) / grid_period)), 1)
        own = np.zeros(n, dtype=bool)
        own[int(pos[keep][0]) % every::every] = True
        expected[topic] = own
        if every > 1:
            sample_every[topics.absolute(topic)] = every
        have = np.zeros(n, dtype=bool)
        have[pos[keep]] = True
        runs = [(int(np.flatnonzero(own)[a]), int(np.flatnonzero(own)[b]))
                for a, b in _runs(~have[own])]
        for first, last in runs:
            gaps.append({'topic': topics.absolute(topic), 'start': float(time[first]),
                         'end': float(time[last]), 'samples': int((last - first) // every + 1)})
        if runs:
            warnings.append(f'/{topic}: {int(np.sum(own & ~have))} samples missing in '
                            f'{len(runs)} gap(s), the first at {time[runs[0][0]]:.4f} s; kept '
                            f'as NaN')
        if topic in joint_names:
            columns: range | tuple[int, ...] = range(1, 1 + len(chans))
        else:
            columns = range(1, 7) if topic == topics.IMU else (3,)
        names = IMU_CHANNELS if topic == topics.IMU else chans
        for col, name in zip(columns, names):
            values = np.full(n, np.nan)
            values[pos[keep]] = arr[keep, col]
            values[~np.isfinite(values)] = np.nan
            channels[name] = values
        if topic == topics.IMU and np.all(arr[keep, 11] != -1.0):
            orientation = np.full((n, 4), np.nan)
            orientation[pos[keep]] = arr[keep, 7:11]
    own_points = {name: expected[topic] for topic, chans in present
                  for name in (IMU_CHANNELS if topic == topics.IMU else chans)}
    missing = {name: int(np.sum(np.isnan(values[own_points[name]])))
               for name, values in channels.items()}
    gap_count = {}
    for gap in gaps:
        gap_count[gap['topic']] = gap_count.get(gap['topic'], 0) + gap['samples']
    for topic, chans in present:
        names = IMU_CHANNELS if topic == topics.IMU else chans
        for name in names:
            bad = missing[name] - gap_count.get(topics.absolute(topic), 0)
            if bad:
                warnings.append(f'/{topic}: channel {name} has {bad} NaN or Inf samples; '
                                f'kept as NaN')
            if missing[name] > max_missing * int(np.sum(own_points[name])):
                raise RecordingError(f'recording {path}: topic /{topic}: channel {name} lacks '
                                     f'{missing[name]} of {int(np.sum(own_points[name]))} '
                                     f'samples (gaps, NaN or Inf), more '
                                     f'than {max_missing:.0%}')
    nc = spec.n_corners
    if no_road and topics.ROAD not in series:
        road = np.zeros((n, nc))
    else:
        road_t, road_v = _input_series(path, road_name, series[topics.ROAD], nc, warnings, True)
        if len(road_t) == 0:
            raise RecordingError(f'recording {path}: topic /{road_name} holds no finite sample')
        if road_t[0] > grid[-1] or road_t[-1] < grid[0]:
            raise RecordingError(f'recording {path}: topic /{road_name} ({road_t[0]}..'
                                 f'{road_t[-1]} ns) does not overlap the sensor samples '
                                 f'({grid[0]}..{grid[-1]} ns); were they stamped by different '
                                 f'clocks?')
        period = (grid[-1] - grid[0]) / max(n - 1, 1)
        if road_t[0] > grid[0] + 2 * period or road_t[-1] < grid[-1] - 2 * period:
            warnings.append(f'/{road_name}: covers {(road_t[0] - start_ns) * 1e-9:.4f} to '
                            f'{(road_t[-1] - start_ns) * 1e-9:.4f} s of the sensor span '
                            f'0 to {time[-1]:.4f} s; held at its end values outside')
        road_s = (road_t - start_ns) * 1e-9
        road = np.column_stack([np.interp(time, road_s, road_v[:, i]) for i in range(nc)])
    if topics.SPEED in series:
        speed_t, speed_v = _input_series(path, topics.SPEED, series[topics.SPEED], 1, warnings,
                                         False)
    else:
        speed_t, speed_v = np.zeros(0, np.int64), np.zeros((0, 1))
        warnings.append(f'/{topics.SPEED}: absent; speed taken as 0')
    speed = _hold((speed_t - start_ns) * 1e-9, speed_v[:, 0], time,
                  np.array(speed_v[0, 0] if len(speed_v) else 0.0))
    if topics.FORCES in series:
        force_t, force_v = _input_series(path, sources.get(topics.FORCES, topics.FORCES),
                                         series[topics.FORCES], nc,
                                         warnings, False)
    else:
        force_t, force_v = np.zeros(0, np.int64), np.zeros((0, nc))
    forces = _hold((force_t - start_ns) * 1e-9, force_v, time, np.zeros(nc))
    ordered = {name: channels[name] for name in layout_channels(layout) if name in channels}
    meta = {'source': str(path), 'warnings': warnings, 'gaps': gaps,
            'missing': {name: count for name, count in missing.items() if count}}
    if sample_every:  # topics sampled at every m-th grid point only (NaN in between)
        meta['sample_every'] = sample_every
    return Trace(time=time, start_ns=start_ns, channels=ordered, road=road, speed=speed,
                 forces=forces, orientation=orientation, meta=meta, layout=layout)
