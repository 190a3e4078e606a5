# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Property tests of the readers under bad files: nothing but RecordingError, no traceback.

Hypothesis truncates and flips bytes of real recordings and builds recordings with random
stamp and value faults; :func:`read_recording`, :func:`repair` and the ``ride7dof`` command
line must either work or refuse with :class:`RecordingError` (exit code 2, one line).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.rosbag2 import StoragePlugin, Writer

from ride7dof_ros import cli
from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io import topics
from ride7dof_ros.io.recording import (
    TYPESTORE,
    imu_message,
    read_recording,
    single_axis_message,
    write_recording,
)
from ride7dof_ros.io.repair import repair

SETTINGS = settings(max_examples=30, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@functools.lru_cache(maxsize=None)
def _original(compress: bool, duration: float = 0.4,
              rate: float = 200.0) -> tuple[bytes, bytes, str]:
    """Return (mcap bytes, metadata.yaml bytes, name) of a small recording."""
    scenario = dataclasses.replace(load_scenario('paper_pitch_test'), duration=duration)
    trace = simulate(scenario, rate_hz=rate)
    folder = Path(tempfile.mkdtemp(prefix='ride7dof_bad_')) / 'rec'
    write_recording(trace, folder, compress=compress)
    data = ((folder / 'rec.mcap').read_bytes(), (folder / 'metadata.yaml').read_bytes(), 'rec')
    shutil.rmtree(folder.parent)
    return data


def _check_readers(folder: Path) -> None:
    """Every reader either works or raises RecordingError; the CLI exits 0 or 2, one line."""
    try:
        trace = read_recording(folder)
    except RecordingError as err:
        assert str(folder) in str(err)
    else:
        assert np.all(np.diff(trace.time) > 0)
    out = folder.parent / 'repaired'
    try:
        repair(folder, out)
    except RecordingError:
        pass
    else:
        try:
            read_recording(out)
        except RecordingError:
            pass
        shutil.rmtree(out)
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(['repair', str(folder), '--out', str(out)])
    assert code in (0, 2)
    if code == 2:
        lines = stderr.getvalue().splitlines()
        assert len(lines) == 1 and lines[0].startswith('ride7dof repair: error: ')


def _materialise(tmp: str, mcap: bytes, metadata: bytes | None) -> Path:
    folder = Path(tmp) / 'rec'
    folder.mkdir()
    (folder / 'rec.mcap').write_bytes(mcap)
    if metadata is not None:
        (folder / 'metadata.yaml').write_bytes(metadata)
    return folder


@SETTINGS
@given(compress=st.booleans(), fraction=st.floats(0.0, 1.0), keep_metadata=st.booleans())
def test_truncated(compress, fraction, keep_metadata):
    mcap, metadata, _ = _original(compress)
    cut = mcap[:int(len(mcap) * fraction)]
    with tempfile.TemporaryDirectory() as tmp:
        _check_readers(_materialise(tmp, cut, metadata if keep_metadata else None))


@SETTINGS
@given(compress=st.booleans(),
       flips=st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True),
                                st.integers(1, 255)), min_size=1, max_size=8))
def test_byte_flips(compress, flips):
    mcap, metadata, _ = _original(compress)
    data = bytearray(mcap)
    for where, xor in flips:
        data[int(where * len(data))] ^= xor
    with tempfile.TemporaryDirectory() as tmp:
        _check_readers(_materialise(tmp, bytes(data), metadata))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(compress=st.booleans(), fraction=st.floats(0.0, 1.0))
def test_repair_recovers_what_the_mcap_reader_reads(compress, fraction):
    mcap, _, _ = _original(compress, 1.5, 1000.0)  # several chunks
    cut = mcap[:int(len(mcap) * fraction)]
    expected = _surviving_counts(cut)
    with tempfile.TemporaryDirectory() as tmp:
        folder = _materialise(tmp, cut, None)
        try:
            result = repair(folder)
        except RecordingError:
            assert not expected
            return
        assert result.counts == expected
        # the original is kept byte for byte
        assert (folder / 'rec.mcap.orig').read_bytes() == cut
        with contextlib.suppress(RecordingError):  # trailing part may be a single sample
            read_recording(folder)


# --- random faults in the stamps and values of a recording ----------------------------------

MS = 1_000_000


def _array(values):
    t = TYPESTORE.types
    return t['std_msgs/msg/Float64MultiArray'](
        layout=t['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0),
        data=np.asarray(values, dtype=np.float64))


faults = st.fixed_dictionaries({
    'n': st.integers(2, 60),
    'epoch': st.integers(0, 2_000_000_000 * 10 ** 9),  # header sec is an int32
    'drop': st.sets(st.integers(0, 59), max_size=15),
    'repeat': st.sets(st.integers(0, 59), max_size=2),
    'swap': st.sets(st.integers(0, 58), max_size=2),
    'nan': st.sets(st.integers(0, 59), max_size=10),
    'inf': st.sets(st.integers(0, 59), max_size=3),
    'accel_step': st.sampled_from([1, 1, 1, 2]),
    'accel_offset': st.sampled_from([0, 0, 0, MS // 2]),
    'road': st.sampled_from(['ok', 'ok', 'missing', 'nan', 'short']),
    'speed': st.booleans(),
})


def _faulty_recording(folder: Path, f: dict) -> np.ndarray:
    """Write a recording with the faults ``f``; return the IMU's intended values."""
    n, epoch = f['n'], f['epoch']
    stamps = [epoch + k * MS for k in range(n) if k not in f['drop']]
    for k in sorted(f['repeat']):
        if k < len(stamps):
            stamps.insert(k, stamps[k])
    for k in sorted(f['swap']):
        if k + 1 < len(stamps):
            stamps[k], stamps[k + 1] = stamps[k + 1], stamps[k]
    values = 9.81 + np.arange(n) * 1e-3
    for k in f['nan']:
        if k < n:
            values[k] = np.nan
    for k in f['inf']:
        if k < n:
            values[k] = np.inf
    writer = Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conns = {}

    def put(topic, msgtype, ns, msg):
        if topic not in conns:
            conns[topic] = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
        writer.write(conns[topic], ns, TYPESTORE.serialize_cdr(msg, msgtype))

    for i, ns in enumerate(stamps):
        k = (ns - epoch) // MS
        # logged in write order, so that swapped header stamps go backwards in log order
        put('/imu/body', topics.IMU_TYPE, epoch + i * MS,
            imu_message(ns, [0.0, 0.0, values[k]], [0.0, 0.0, 0.0], None))
    for k in range(0, n, f['accel_step']):
        ns = epoch + k * MS + f['accel_offset']
        put('/accel/unsprung/rr', topics.IMU_TYPE, ns,
            single_axis_message(ns, 'accel_unsprung_rr', 9.81))
    if f['road'] != 'missing':
        for k in range(n):
            road = [np.nan] * 4 if f['road'] == 'nan' and k % 3 == 0 else [k * 1e-3] * 4
            put('/road/wheel_heights', topics.ARRAY_TYPE, epoch + k * MS,
                _array(road[:2] if f['road'] == 'short' else road))
    if f['speed']:
        put('/vehicle/speed', topics.SPEED_TYPE, epoch,
            TYPESTORE.types['std_msgs/msg/Float64'](data=5.0))
    writer.close()
    return values


@SETTINGS
@given(f=faults)
def test_random_faults(f):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / 'rec'
        values = _faulty_recording(folder, f)
        try:
            trace = read_recording(folder)
        except RecordingError as err:
            assert str(folder) in str(err)
            return
    # a trace came back: regular time axis, every gap and bad value kept as NaN, and reported
    dt = np.diff(trace.stamps_ns)
    assert np.all(dt == dt[0]) or np.max(np.abs(dt - MS)) <= 1
    if 'imu_az' not in trace.channels:  # every IMU sample dropped: the accelerometer alone
        assert len(f['drop'] & set(range(f['n']))) == f['n']
        return
    k = (trace.stamps_ns - f['epoch']) // MS
    expected = values[k].copy()
    expected[np.isin(k, list(f['drop']))] = np.nan
    expected[~np.isfinite(expected)] = np.nan
    assert np.array_equal(trace.channels['imu_az'], expected, equal_nan=True)
    every = trace.meta.get('sample_every', {}).get('/imu/body', 1)
    if every > 1:
        # drops that leave every other stamp look like an IMU at half the rate (per-topic
        # publication rates): NaN between its own points, counted missing only on them
        assert trace.meta.get('missing', {}).get('imu_az', 0) <= int(np.sum(np.isnan(expected)))
    elif np.any(np.isnan(expected)):
        assert trace.meta['warnings']
        assert trace.meta['missing']['imu_az'] == int(np.sum(np.isnan(expected)))
    assert np.all(np.isfinite(trace.road))


# --- random faults in displacement (JointState) topics of any layout ------------------------

@st.composite
def joint_faults(draw):
    """Mostly a well-formed displacement recording of some layout, with faults sprinkled in."""
    layout = draw(st.sampled_from(list(LAYOUTS)))
    corners = LAYOUTS[layout].corners
    good = [f'travel_{c}' for c in corners]
    names = draw(st.lists(st.sampled_from(good), min_size=1, max_size=len(good), unique=True))
    if draw(st.integers(0, 9)) == 0:  # a name of another layout, a bad one or a repeat
        names.append(draw(st.sampled_from(['travel_q', 'travel_fl', 'bogus', names[0]])))
    return {
        'n': draw(st.integers(2, 40)),
        'layout': layout if draw(st.integers(0, 3)) else None,  # named, or to be told
        'names': names,
        'width': len(corners) if draw(st.integers(0, 9)) else draw(st.sampled_from([1, 2, 3])),
        'short': draw(st.sets(st.integers(0, 39), max_size=1)) if draw(st.booleans()) else set(),
        'rename': draw(st.sets(st.integers(0, 39), max_size=1)) if draw(st.booleans()) else set(),
        'nan': draw(st.sets(st.integers(0, 39), max_size=8)),
        'drop': draw(st.sets(st.integers(0, 39), max_size=8)),
    }


@SETTINGS
@given(f=joint_faults())
def test_random_displacement_faults(f):
    t = TYPESTORE.types
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / 'rec'
        writer = Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP)
        if f['layout'] is not None:
            writer.set_custom_data('ride7dof.layout', f['layout'])
        writer.open()
        joint = writer.add_connection('/suspension/travel', topics.JOINT_TYPE,
                                      typestore=TYPESTORE)
        road = writer.add_connection('/road/wheel_heights', topics.ARRAY_TYPE,
                                     typestore=TYPESTORE)
        values = np.arange(f['n']) * 1e-4
        for k in range(f['n']):
            ns = k * MS
            names = list(f['names']) + (['travel_l'] if k in f['rename'] else [])
            position = np.full(max(len(names) - (k in f['short']), 0), values[k])
            if k in f['nan']:
                position[:] = np.nan
            if k not in f['drop']:
                header = t['std_msgs/msg/Header'](
                    stamp=t['builtin_interfaces/msg/Time'](sec=0, nanosec=ns), frame_id='')
                msg = t['sensor_msgs/msg/JointState'](header=header, name=names,
                                                      position=position, velocity=np.zeros(0),
                                                      effort=np.zeros(0))
                writer.write(joint, ns, TYPESTORE.serialize_cdr(msg, topics.JOINT_TYPE))
            writer.write(road, ns, TYPESTORE.serialize_cdr(_array([0.0] * f['width']),
                                                           topics.ARRAY_TYPE))
        writer.close()
        try:
            trace = read_recording(folder)
        except RecordingError as err:
            assert str(folder) in str(err)
            return
    assert trace.road.shape == (len(trace.time), len(trace.corners))
    assert set(trace.channels) == set(f['names'])
    k = np.rint(trace.time / 1e-3).astype(int) + (trace.start_ns // MS)
    for name, got in trace.channels.items():
        expected = values[k].copy()
        expected[np.isin(k, list(f['nan'] | f['drop']))] = np.nan
        assert np.array_equal(got, expected, equal_nan=True), name


# --- the command line: exit code 2 and one line, never a traceback --------------------------

def _bad_recording(kind: str, tmp: Path) -> Path:
    mcap, metadata, _ = _original(True)
    if kind == 'missing':
        return tmp / 'nothing'
    if kind == 'empty':
        (tmp / 'empty').mkdir()
        return tmp / 'empty'
    if kind == 'killed':
        return _materialise(str(tmp), mcap[:len(mcap) // 2], None)
    if kind == 'corrupt':
        return _materialise(str(tmp), b'\0' * 64 + mcap[64:], metadata)
    if kind == 'no_road':
        folder = tmp / 'rec'
        writer = Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        conn = writer.add_connection('/imu/body', topics.IMU_TYPE, typestore=TYPESTORE)
        for k in range(10):
            writer.write(conn, k * MS, TYPESTORE.serialize_cdr(
                imu_message(k * MS, [0, 0, 9.81], [0, 0, 0], None), topics.IMU_TYPE))
        writer.close()
        return folder
    raise ValueError(kind)


@pytest.mark.parametrize('kind', ['missing', 'empty', 'killed', 'corrupt', 'no_road'])
def test_gap_cli_refuses_bad_recordings(kind, tmp_path, capsys):
    bad = _bad_recording(kind, tmp_path)
    good = tmp_path / 'good'
    mcap, metadata, _ = _original(True)
    good.mkdir()
    (good / 'good.mcap').write_bytes(mcap)
    (good / 'metadata.yaml').write_bytes(metadata.replace(b'rec.mcap', b'good.mcap'))
    code = cli.main(['gap', '--train', str(bad), '--holdout', str(good), '--out',
                     str(tmp_path / 'report'), '--quiet'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith('ride7dof gap: error: ') and str(bad) in err[0]


def test_simulate_cli_refuses_an_existing_recording(tmp_path, capsys):
    (tmp_path / 'rec').mkdir()
    code = cli.main(['simulate', 'paper_pitch_test', '--out', str(tmp_path / 'rec')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and 'refusing to overwrite' in err[0]


def _surviving_counts(data: bytes) -> dict[str, int]:
    """Messages per topic the independent mcap reader gets from a cut-off MCAP file."""
    from mcap.reader import NonSeekingReader

    counts: dict[str, int] = {}
    with contextlib.suppress(Exception):  # the cut-off end
        for _, channel, _ in NonSeekingReader(io.BytesIO(data)).iter_messages(
                log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def test_repair_in_place_and_to_a_new_folder(tmp_path):
    mcap, _, _ = _original(False, 1.5, 1000.0)  # about 5 MiB: several 1 MiB chunks
    cut = mcap[:int(len(mcap) * 0.6)]
    expected = _surviving_counts(cut)
    assert expected and sum(expected.values()) < sum(_surviving_counts(mcap).values())
    # to a new folder: the original is left as it is
    folder = _materialise(str(tmp_path), cut, None)
    result = repair(folder, tmp_path / 'fixed')
    assert result.counts == expected
    assert sorted(p.name for p in folder.iterdir()) == ['rec.mcap']
    assert read_recording(tmp_path / 'fixed').meta['source'] == str(tmp_path / 'fixed')
    # in place: the original is kept byte for byte as .orig
    result = repair(folder)
    assert result.counts == expected and result.path == folder
    names = sorted(p.name for p in folder.iterdir())
    assert names == ['metadata.yaml', 'rec.mcap', 'rec.mcap.orig']
    assert (folder / 'rec.mcap.orig').read_bytes() == cut
    from rosbags.highlevel import AnyReader
    with AnyReader([folder]) as bag:
        got: dict[str, int] = {}
        for conn, _, _ in bag.messages():
            got[conn.topic] = got.get(conn.topic, 0) + 1
    assert got == expected
    with pytest.raises(RecordingError, match='nothing to repair'):
        repair(folder)
