# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Tests of recordings: round trip and the policy for bad recordings.

The round trip reads with the independent ``mcap`` + ``mcap_ros2`` readers; the policy of
:func:`read_recording` is: errors name file, topic and problem; gaps and NaN are reported, not
interpolated over.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import StoragePlugin, Writer

from ride7dof_ros import cli
from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import DISPLACEMENT_CHANNELS, IMU_CHANNELS
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io import topics
from ride7dof_ros.io.recording import (
    SENSOR_TOPICS,
    TYPESTORE,
    imu_message,
    read_recording,
    single_axis_message,
    write_recording,
)

RATE = 500.0
EPOCH = 1_765_000_000_123_456_789  # an arbitrary epoch, not a whole second


@pytest.fixture(scope='module')
def trace():
    """Return a short active-suspension test (every topic is written), stamped at an epoch."""
    scenario = dataclasses.replace(load_scenario('actuator_pulse'), duration=2.0)
    out = simulate(scenario, rate_hz=RATE)
    assert np.any(out.forces != 0.0)
    return dataclasses.replace(out, start_ns=EPOCH)


@pytest.fixture(scope='module')
def recording(trace, tmp_path_factory):
    return write_recording(trace, tmp_path_factory.mktemp('rec') / 'test_drive')


def _mcap_messages(folder: Path):
    """Every message of the recording's MCAP file, decoded by mcap_ros2 (not rosbags)."""
    (mcap_file,) = folder.glob('*.mcap')
    out = {}
    with mcap_file.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def test_round_trip_with_independent_reader(trace, recording):
    messages = _mcap_messages(recording)
    expected_topics = {topics.absolute(t) for t in topics.RECORDING_TYPES}
    assert set(messages) == expected_topics
    n = len(trace.time)
    stamps = trace.stamps_ns
    imu = messages['/imu/body']
    assert [t for t, _ in imu] == list(stamps)
    for k, (log_time, msg) in enumerate(imu):
        assert msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec == log_time
        assert msg.header.frame_id == topics.IMU_FRAME
        got = [msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z,
               msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z]
        assert got == [trace.channels[c][k] for c in IMU_CHANNELS]
        q = msg.orientation
        assert [q.x, q.y, q.z, q.w] == list(trace.orientation[k])
    for topic, frame, (channel,) in SENSOR_TOPICS[1:]:
        rows = messages[topics.absolute(topic)]
        assert len(rows) == n
        assert all(m.header.frame_id == frame for _, m in rows)
        assert all(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t for t, m in rows)
        assert np.array_equal([m.linear_acceleration.z for _, m in rows],
                              trace.channels[channel])
        assert all(m.orientation_covariance[0] == -1.0 for _, m in rows)
    road = messages['/road/wheel_heights']
    assert [t for t, _ in road] == list(stamps)
    assert np.array_equal([list(m.data) for _, m in road], trace.road)
    forces = messages['/actuator/forces']
    assert np.array_equal([list(m.data) for _, m in forces], trace.forces)
    speed = messages['/vehicle/speed']
    assert speed[0][0] == stamps[0] and all(m.data == trace.speed[0] for _, m in speed)


def test_metadata_matches_mcap(recording):
    messages = _mcap_messages(recording)
    info = yaml.safe_load((recording / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts == {topic: len(rows) for topic, rows in messages.items()}
    assert info['message_count'] == sum(counts.values())
    times = [t for rows in messages.values() for t, _ in rows]
    assert info['starting_time']['nanoseconds_since_epoch'] == min(times)
    assert info['duration']['nanoseconds'] == max(times) - min(times)
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == [f'{recording.name}.mcap']
    types = {t['topic_metadata']['name']: t['topic_metadata']['type']
             for t in info['topics_with_message_count']}
    assert types == {topics.absolute(t): m for t, m in topics.RECORDING_TYPES.items()}


def test_read_recording_gives_the_trace_back(trace, recording):
    back = read_recording(recording)
    assert back.start_ns == EPOCH
    assert np.array_equal(back.stamps_ns, trace.stamps_ns)
    assert set(back.channels) == set(trace.channels)
    for name, values in trace.channels.items():
        assert np.array_equal(back.channels[name], values), name
    assert np.array_equal(back.road, trace.road)
    assert np.array_equal(back.forces, trace.forces)
    assert np.allclose(back.speed, trace.speed)
    assert np.array_equal(back.orientation, trace.orientation)
    assert back.meta['warnings'] == [] and back.meta['gaps'] == []
    assert back.meta['scenario'] == trace.meta['scenario'] == 'actuator_pulse'


def test_refuses_to_overwrite(trace, recording):
    before = {p.name: p.stat().st_mtime_ns for p in recording.iterdir()}
    with pytest.raises(RecordingError, match='refusing to overwrite'):
        write_recording(trace, recording)
    assert {p.name: p.stat().st_mtime_ns for p in recording.iterdir()} == before
    code = cli.main(['simulate', 'paper_pitch_test', '--out', str(recording), '--rate', '100'])
    assert code == 2
    assert {p.name: p.stat().st_mtime_ns for p in recording.iterdir()} == before


def test_missing_parent_folder(trace, tmp_path):
    with pytest.raises(RecordingError, match='does not exist'):
        write_recording(trace, tmp_path / 'no' / 'such' / 'rec')


# --- bad recordings, written message by message ---------------------------------------------

def _write(path: Path, rows) -> Path:
    """Write ``(topic, msgtype, log_ns, message)`` rows as a recording, as they come."""
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = {}
    for topic, msgtype, ns, msg in rows:
        if topic not in conns:
            conns[topic] = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
        writer.write(conns[topic], ns, TYPESTORE.serialize_cdr(msg, msgtype))
    writer.close()
    return path


def _array(values):
    t = TYPESTORE.types
    return t['std_msgs/msg/Float64MultiArray'](
        layout=t['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
        data=np.asarray(values, dtype=np.float64))


def _rows(stamps, *, accel_topics=('/accel/sprung/fl',), accel_stamps=None, values=None,
          road=True, road_stamps=None):
    """Imu, accelerometer and road rows at the given stamps."""
    values = np.full(len(stamps), 9.81) if values is None else values
    rows = []
    for k, ns in enumerate(stamps):
        rows.append(('/imu/body', topics.IMU_TYPE, int(ns),
                     imu_message(int(ns), [0.0, 0.0, values[k]], [0.0, 0.0, 0.0], None)))
    for topic in accel_topics:
        for ns in (stamps if accel_stamps is None else accel_stamps):
            rows.append((topic, topics.IMU_TYPE, int(ns),
                         single_axis_message(int(ns), 'accel_sprung_fl', 9.81)))
    if road:
        for k, ns in enumerate(stamps if road_stamps is None else road_stamps):
            rows.append(('/road/wheel_heights', topics.ARRAY_TYPE, int(ns), _array([k] * 4)))
    return rows


MS = 1_000_000
GOOD = EPOCH + np.arange(200) * MS


def test_missing_and_empty(tmp_path):
    with pytest.raises(RecordingError, match='does not exist'):
        read_recording(tmp_path / 'nothing')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(RecordingError, match='empty folder'):
        read_recording(tmp_path / 'empty')


def test_killed_writer_points_to_repair(tmp_path):
    folder = _write(tmp_path / 'rec', _rows(GOOD))
    (folder / 'metadata.yaml').unlink()
    with pytest.raises(RecordingError, match='ride7dof repair'):
        read_recording(folder)


def test_truncated_file_names_the_recording(tmp_path):
    folder = _write(tmp_path / 'rec', _rows(GOOD))
    (mcap_file,) = folder.glob('*.mcap')
    mcap_file.write_bytes(mcap_file.read_bytes()[:mcap_file.stat().st_size // 2])
    with pytest.raises(RecordingError, match=str(folder)):
        read_recording(folder)


def test_missing_road(tmp_path):
    with pytest.raises(RecordingError, match='lacks /road/wheel_heights'):
        read_recording(_write(tmp_path / 'rec', _rows(GOOD, road=False)))


def test_no_sensor_topic(tmp_path):
    rows = [r for r in _rows(GOOD, accel_topics=()) if r[0] != '/imu/body']
    with pytest.raises(RecordingError, match='no sensor topic'):
        read_recording(_write(tmp_path / 'rec', rows))


def test_wrong_message_type(tmp_path):
    speed = TYPESTORE.types['std_msgs/msg/Float64'](data=1.0)
    rows = _rows(GOOD) + [('/accel/sprung/fr', topics.SPEED_TYPE, int(GOOD[0]), speed)]
    with pytest.raises(RecordingError, match=r'/accel/sprung/fr has type std_msgs/msg/Float64'):
        read_recording(_write(tmp_path / 'rec', rows))


def test_wrong_array_length(tmp_path):
    rows = _rows(GOOD) + [('/actuator/forces', topics.ARRAY_TYPE, int(GOOD[3]), _array([1, 2]))]
    with pytest.raises(RecordingError, match='actuator/forces .* holds 2 values'):
        read_recording(_write(tmp_path / 'rec', rows))


def test_stamps_backwards(tmp_path):
    stamps = GOOD.copy()
    stamps[50], stamps[51] = stamps[51], stamps[50]
    rows = _rows(GOOD)
    # header stamps swapped while the log order stays: the sensor went backwards
    rows[50] = ('/imu/body', topics.IMU_TYPE, int(GOOD[50]),
                imu_message(int(stamps[50]), [0, 0, 9.81], [0, 0, 0], None))
    rows[51] = ('/imu/body', topics.IMU_TYPE, int(GOOD[51]),
                imu_message(int(stamps[51]), [0, 0, 9.81], [0, 0, 0], None))
    with pytest.raises(RecordingError, match='imu/body: header stamps go backwards'):
        read_recording(_write(tmp_path / 'rec', rows))


def test_duplicated_stamps(tmp_path):
    stamps = np.insert(GOOD, 20, GOOD[20])
    with pytest.raises(RecordingError, match='imu/body: header stamps repeat'):
        read_recording(_write(tmp_path / 'rec', _rows(stamps, accel_stamps=GOOD,
                                                      road_stamps=GOOD)))


def test_mismatched_rate(tmp_path):
    # 1.5 periods: not a whole multiple (a topic at every m-th grid point is read, see below)
    rows = _rows(GOOD, accel_stamps=EPOCH + np.arange(130) * (3 * MS // 2))
    with pytest.raises(RecordingError, match='accel/sprung/fl is sampled at 666.667 Hz.*1000 Hz'):
        read_recording(_write(tmp_path / 'rec', rows))


def test_topic_at_a_whole_fraction_of_the_rate(tmp_path):
    # accelerometer at every 5th grid point (200 Hz beside a 1 kHz IMU), one of its samples lost
    accel = np.delete(GOOD[::5], 10)
    trace = read_recording(_write(tmp_path / 'rec', _rows(GOOD, accel_stamps=accel,
                                                          road_stamps=GOOD)))
    assert len(trace.time) == len(GOOD) - 4  # up to the slow topic's last sample
    assert trace.meta['sample_every'] == {'/accel/sprung/fl': 5}
    values = trace.channels['sprung_fl']
    assert np.all(np.isfinite(values[::5][:10])) and np.all(np.isfinite(values[::5][11:]))
    assert np.all(np.isnan(np.delete(values, np.arange(0, len(values), 5))))
    assert trace.meta['gaps'] == [{'topic': '/accel/sprung/fl', 'start': 0.05, 'end': 0.05,
                                   'samples': 1}]
    assert trace.meta['missing'] == {'sprung_fl': 1}
    assert np.all(np.isfinite(trace.channels['imu_az']))


def test_off_grid_stamps(tmp_path):
    rows = _rows(GOOD, accel_stamps=GOOD + MS // 2)
    with pytest.raises(RecordingError, match='not sampled on one regular grid'):
        read_recording(_write(tmp_path / 'rec', rows))


def test_gap_is_reported_and_kept_as_nan(tmp_path):
    keep = np.ones(len(GOOD), dtype=bool)
    keep[100:110] = False
    values = 9.81 + np.arange(len(GOOD)) * 1e-3
    rows = _rows(GOOD[keep], accel_stamps=GOOD, values=values[keep], road_stamps=GOOD)
    trace = read_recording(_write(tmp_path / 'rec', rows))
    assert len(trace.time) == len(GOOD)
    assert np.array_equal(trace.stamps_ns, GOOD)
    az = trace.channels['imu_az']
    assert np.all(np.isnan(az[100:110])) and np.array_equal(az[keep], values[keep])
    assert np.all(np.isfinite(trace.channels['sprung_fl']))
    assert trace.meta['gaps'] == [{'topic': '/imu/body', 'start': pytest.approx(0.1),
                                   'end': pytest.approx(0.109), 'samples': 10}]
    assert any('10 samples missing' in w for w in trace.meta['warnings'])
    assert trace.meta['missing']['imu_az'] == 10


def test_few_nan_reported_many_refused(tmp_path):
    values = np.full(len(GOOD), 9.81)
    values[[5, 77]] = np.nan
    trace = read_recording(_write(tmp_path / 'few', _rows(GOOD, values=values)))
    assert np.array_equal(np.flatnonzero(np.isnan(trace.channels['imu_az'])), [5, 77])
    assert any('imu_az has 2 NaN' in w for w in trace.meta['warnings'])
    values[:100] = np.nan
    with pytest.raises(RecordingError, match='/imu/body: channel imu_az lacks 100 of 200'):
        read_recording(_write(tmp_path / 'many', _rows(GOOD, values=values)))


def test_late_topic_trimmed(tmp_path):
    rows = _rows(GOOD, accel_stamps=GOOD[30:])
    trace = read_recording(_write(tmp_path / 'rec', rows))
    assert trace.start_ns == GOOD[30] and len(trace.time) == len(GOOD) - 30
    assert any('30 samples outside' in w for w in trace.meta['warnings'])


def test_namespaced_recording(tmp_path):
    rows = [('/rig1' + topic, msgtype, ns, msg) for topic, msgtype, ns, msg in _rows(GOOD)]
    trace = read_recording(_write(tmp_path / 'rec', rows))
    assert set(trace.channels) == set(IMU_CHANNELS) | {'sprung_fl'}


def _applied(values, ns=None):
    """Return the node's applied-input array, stamped by its label when ``ns`` is given."""
    msg = _array(values)
    if ns is not None:
        msg.layout.dim = [TYPESTORE.types['std_msgs/msg/MultiArrayDimension'](
            label=f'ride7dof_sim/applied@{ns}', size=len(values), stride=len(values))]
    return msg


def test_applied_inputs_win_over_the_commands_on_the_input_topics(tmp_path):
    rows = [r for r in _rows(GOOD) if r[0] != '/road/wheel_heights']
    for k, ns in enumerate(GOOD):
        # logged late, as ros2 bag record would log it at its receive time: the label holds
        # the sample stamp
        rows.append(('/applied/road_heights', topics.ARRAY_TYPE, int(ns) + 3 * MS,
                     _applied([k * 1e-3] * 4, int(ns))))
        rows.append(('/applied/actuator_forces', topics.ARRAY_TYPE, int(ns) + 3 * MS,
                     _applied([float(k)] * 4, int(ns))))
        if k % 10 == 0:  # a rig's and a controller's commands, which the node then applied
            rows.append(('/road/wheel_heights', topics.ARRAY_TYPE, int(ns) + 1,
                         _array([9.0] * 4)))
            rows.append(('/actuator/forces', topics.ARRAY_TYPE, int(ns) + 1,
                         _array([-5.0] * 4)))
    trace = read_recording(_write(tmp_path / 'rec', sorted(rows, key=lambda r: r[2])))
    assert np.allclose(trace.road[:, 2], np.arange(len(GOOD)) * 1e-3)
    np.testing.assert_array_equal(trace.forces[:, 1], np.arange(len(GOOD)))
    assert trace.meta['external_commands'] == {'/road/wheel_heights': 20,
                                               '/actuator/forces': 20}


def test_applied_inputs_without_a_label_are_taken_at_their_log_time(tmp_path):
    rows = [r for r in _rows(GOOD) if r[0] != '/road/wheel_heights']
    rows += [('/applied/road_heights', topics.ARRAY_TYPE, int(ns), _applied([k * 1e-3] * 4))
             for k, ns in enumerate(GOOD)]
    trace = read_recording(_write(tmp_path / 'rec', sorted(rows, key=lambda r: r[2])))
    assert np.allclose(trace.road[:, 0], np.arange(len(GOOD)) * 1e-3)
    assert trace.meta['external_commands'] == {}


def test_a_refused_command_of_another_width_is_counted_not_read(tmp_path):
    """The node refused a 3-value command; what it applied is on applied/*: no error."""
    rows = [r for r in _rows(GOOD) if r[0] != '/road/wheel_heights']
    rows.append(('/road/wheel_heights', topics.ARRAY_TYPE, int(GOOD[0]) - 1,
                 _array([1.0, 2.0, 3.0])))
    rows += [('/applied/road_heights', topics.ARRAY_TYPE, int(ns) + 3 * MS,
              _applied([0.0] * 4, int(ns))) for ns in GOOD]
    # (Without the applied topic the same message is wrong data: test_wrong_array_length.)
    trace = read_recording(_write(tmp_path / 'rec', sorted(rows, key=lambda r: r[2])))
    assert trace.layout == 'full'
    assert trace.meta['external_commands'] == {'/road/wheel_heights': 1}


def test_a_wrong_width_on_an_applied_topic_is_refused_naming_it(tmp_path):
    rows = [r for r in _rows(GOOD) if r[0] != '/road/wheel_heights']
    rows += [('/applied/road_heights', topics.ARRAY_TYPE, int(ns),
              _applied([0.0] * (3 if k == 50 else 4), int(ns))) for k, ns in enumerate(GOOD)]
    with pytest.raises(RecordingError, match='/applied/road_heights at .* holds 3 values'):
        read_recording(_write(tmp_path / 'rec', rows), layout='full')


# --- displacement sensors, reduced layouts and subsets of channels --------------------------

def _with_displacements(trace):
    """Return the fixture's trace plus every displacement channel (distinct values each)."""
    channels = dict(trace.channels)
    for i, name in enumerate(DISPLACEMENT_CHANNELS):
        channels[name] = 1e-3 * (i + 1) * np.sin(2 * np.pi * (i + 1) * trace.time)
    return dataclasses.replace(trace, channels=channels)


def test_displacements_are_joint_states_an_independent_reader_decodes(trace, tmp_path):
    full = _with_displacements(trace)
    folder = write_recording(full, tmp_path / 'rec')
    messages = _mcap_messages(folder)
    assert set(messages) == ({topics.absolute(t) for t in topics.RECORDING_TYPES}
                             | {'/displacement/sprung', '/displacement/unsprung',
                                '/suspension/travel'})
    for topic, kind in topics.JOINT_TOPICS:
        rows = messages[topics.absolute(topic)]
        names = [f'{kind}_{c}' for c in ('fl', 'fr', 'rl', 'rr')]
        assert [t for t, _ in rows] == list(full.stamps_ns)
        assert all(list(m.name) == names for _, m in rows)
        assert all(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t for t, m in rows)
        assert np.array_equal([list(m.position) for _, m in rows],
                              np.column_stack([full.channels[n] for n in names]))
    back = read_recording(folder)
    assert set(back.channels) == set(full.channels)
    for name, values in full.channels.items():
        assert np.array_equal(back.channels[name], values), name
    assert back.meta['warnings'] == []


def test_any_subset_of_channels_is_written_and_read(trace, tmp_path):
    keep = ('sprung_rr', 'travel_fl', 'disp_unsprung_rl')
    full = _with_displacements(trace)
    subset = dataclasses.replace(full, channels={c: full.channels[c] for c in keep},
                                 orientation=None)
    folder = write_recording(subset, tmp_path / 'rec')
    assert set(_mcap_messages(folder)) == {'/accel/sprung/rr', '/suspension/travel',
                                           '/displacement/unsprung', '/road/wheel_heights',
                                           '/actuator/forces', '/vehicle/speed'}
    back = read_recording(folder)
    assert tuple(back.channels) == ('sprung_rr', 'disp_unsprung_rl', 'travel_fl')
    for name in keep:
        assert np.array_equal(back.channels[name], subset.channels[name])
    assert back.layout == 'full' and back.road.shape == (len(trace.time), 4)
    assert back.matrix().shape == (len(trace.time), 3)


def _reduced_trace(layout, n=300, channels=None):
    corners = LAYOUTS[layout].corners
    t = np.arange(n) / RATE
    names = channels or [f'{k}_{c}' for k in ('sprung', 'disp_sprung', 'travel')
                         for c in corners]
    data = {name: np.cos((i + 1) * t) for i, name in enumerate(names)}
    road = 1e-3 * np.outer(t, np.arange(1, len(corners) + 1))
    return Trace(time=t, start_ns=EPOCH, channels=data, road=road, speed=np.zeros(n),
                 forces=np.zeros((n, len(corners))), layout=layout)


@pytest.mark.parametrize('layout', ['quarter', 'half_pitch', 'half_roll'])
def test_reduced_layout_round_trip(layout, tmp_path):
    trace = _reduced_trace(layout)
    folder = write_recording(trace, tmp_path / 'rec')
    info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['custom_data']['ride7dof.layout'] == layout
    corner = LAYOUTS[layout].corners[0]
    assert f'/accel/sprung/{corner}' in _mcap_messages(folder)
    back = read_recording(folder)
    assert back.layout == layout and back.corners == LAYOUTS[layout].corners
    assert np.array_equal(back.road, trace.road)
    assert set(back.channels) == set(trace.channels)
    for name, values in trace.channels.items():
        assert np.array_equal(back.channels[name], values), name


def _joint_rows(stamps, kind, corners, width):
    t = TYPESTORE.types
    rows = []
    for k, ns in enumerate(stamps):
        header = t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=int(ns // 10**9), nanosec=int(ns % 10**9)), frame_id='')
        msg = t['sensor_msgs/msg/JointState'](
            header=header, name=[f'{kind}_{c}' for c in corners],
            position=np.full(len(corners), 1e-3 * k), velocity=np.zeros(0), effort=np.zeros(0))
        rows.append(('/suspension/travel', topics.JOINT_TYPE, int(ns), msg))
        rows.append(('/road/wheel_heights', topics.ARRAY_TYPE, int(ns), _array([0.0] * width)))
    return rows


def test_layout_is_told_by_corner_names_or_named(tmp_path):
    # written by another program, without the custom data: the corners tell quarter and the
    # half-pitch car; "r" alone fits both half cars
    back = read_recording(_write(tmp_path / 'q', _joint_rows(GOOD, 'travel', ('q',), 1)))
    assert back.layout == 'quarter' and np.allclose(back.channels['travel_q'],
                                                    1e-3 * np.arange(len(GOOD)))
    back = read_recording(_write(tmp_path / 'hp', _joint_rows(GOOD, 'travel', ('f', 'r'), 2)))
    assert back.layout == 'half_pitch'
    ambiguous = _write(tmp_path / 'r', _joint_rows(GOOD, 'travel', ('r',), 2))
    with pytest.raises(RecordingError, match='cannot tell its layout.*half_pitch, half_roll'):
        read_recording(ambiguous)
    assert read_recording(ambiguous, layout='half_roll').layout == 'half_roll'
    with pytest.raises(RecordingError, match='corner layout half_pitch does not have'):
        read_recording(_write(tmp_path / 'l', _joint_rows(GOOD, 'travel', ('l',), 2)),
                       layout='half_pitch')


def test_bad_joint_names_and_widths_are_refused(tmp_path):
    rows = _joint_rows(GOOD, 'disp', ('q',), 1)
    with pytest.raises(RecordingError, match='suspension/travel names joints disp_q'):
        read_recording(_write(tmp_path / 'names', rows))
    rows = _joint_rows(GOOD, 'travel', ('q',), 1)
    rows[-1] = ('/road/wheel_heights', topics.ARRAY_TYPE, int(GOOD[-1]), _array([0.0] * 4))
    with pytest.raises(RecordingError, match=r'wheel_heights .* holds 4 values, expected 1'):
        read_recording(_write(tmp_path / 'width', rows))


def test_free_response_without_road(tmp_path):
    trace = _reduced_trace('quarter', channels=['disp_sprung_q', 'disp_unsprung_q'])
    trace.meta['no_road'] = True
    folder = write_recording(trace, tmp_path / 'rec')
    assert '/road/wheel_heights' not in _mcap_messages(folder)
    back = read_recording(folder)
    assert back.meta['no_road'] is True and np.array_equal(back.road, np.zeros((300, 1)))
    rows = [r for r in _joint_rows(GOOD, 'travel', ('q',), 1) if r[0] != '/road/wheel_heights']
    with pytest.raises(RecordingError, match='lacks /road/wheel_heights'):
        read_recording(_write(tmp_path / 'unmarked', rows))


def test_sensor_topics_of_a_channel_set():
    got = topics.sensor_topics('half_roll', ('travel_r', 'sprung_l', 'imu_az', 'travel_l',
                                             'disp_sprung_r', 'sprung_fl'))
    assert got == (('accel/sprung/l', topics.IMU_TYPE, 'accel_sprung_l', ('sprung_l',)),
                   ('displacement/sprung', topics.JOINT_TYPE, '', ('disp_sprung_r',)),
                   ('suspension/travel', topics.JOINT_TYPE, '', ('travel_l', 'travel_r')))
    full = topics.sensor_topics('full', IMU_CHANNELS + ('unsprung_rr',))
    assert [t[0] for t in full] == ['imu/body', 'accel/unsprung/rr']
