# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Tests of the recorder process: clean stops, SIGKILL and repair, refusals, write errors.

The recorder runs as its own process (``python -m ride7dof_ros.ros.recorder``) in an isolated
ROS domain; this test process publishes INTERFACE messages to it with rclpy, under a namespace
of its own so that no other program's messages can land in the recording. Recordings are
checked with the independent ``mcap`` reader, then with ``rosbags`` and :func:`read_recording`.
"""

from __future__ import annotations

import contextlib
import os
import queue
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import NonSeekingReader, make_reader

from ride7dof_ros import cli
from ride7dof_ros.io import topics
from ride7dof_ros.io.recording import read_recording

SENSORS = (topics.IMU,) + topics.SPRUNG + topics.UNSPRUNG
RATE = 1000.0
EPOCH = 1_765_000_000_000_000_000
PERIOD_NS = int(1e9 / RATE)


class RecorderProcess:
    """The recorder as a child process, with its stdout lines in a queue."""

    def __init__(self, env: dict[str, str], out: Path, *extra: str, preexec_fn=None) -> None:
        """Start the recorder writing to ``out`` with the arguments ``extra``."""
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'ride7dof_ros.ros.recorder', '--out', str(out), *extra],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=preexec_fn)
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.rstrip('\n'))

    def wait_for(self, prefix: str, timeout: float = 30.0) -> str:
        """Return the first stdout line starting with ``prefix``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
                continue
            if line.startswith(prefix):
                return line
        raise AssertionError(f'recorder never printed {prefix!r}; exit {self.proc.poll()}, '
                             f'stderr {self.proc.stderr.read() if self.proc.poll() else ""}')

    def stop(self, signum: int, timeout: float = 30.0) -> int:
        """Send ``signum`` and return the exit code."""
        self.proc.send_signal(signum)
        return self.proc.wait(timeout=timeout)

    def kill(self) -> None:
        """End the process if it still runs (cleanup)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)


@pytest.fixture
def namespace() -> str:
    """Return a namespace no other program uses."""
    return f'/t{uuid.uuid4().hex[:10]}'


@contextlib.contextmanager
def ros_publishers(env: dict[str, str], namespace: str, monkeypatch):
    """Yield (node, publishers by relative topic) in a context on the domain of ``env``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64MultiArray

    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('recorder_test_publisher', namespace=namespace, context=context)
    qos = QoSProfile(depth=1000)
    pubs = {topic: node.create_publisher(Imu, topic, qos) for topic in SENSORS}
    pubs[topics.ROAD] = node.create_publisher(Float64MultiArray, topics.ROAD, qos)
    pubs[topics.FORCES] = node.create_publisher(Float64MultiArray, topics.FORCES, qos)
    try:
        deadline = time.monotonic() + 20.0
        while any(p.get_subscription_count() == 0 for p in pubs.values()):
            assert time.monotonic() < deadline, 'the recorder never matched the publishers'
            time.sleep(0.02)
        yield node, pubs
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def _publish(pubs, count: int, on_sample=None) -> int:
    """Publish ``count`` samples at RATE to absolute deadlines; return the samples published."""
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64MultiArray

    start = time.monotonic()
    for k in range(count):
        ns = EPOCH + k * PERIOD_NS
        for i, topic in enumerate(SENSORS):
            msg = Imu()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            msg.header.frame_id = 'f'
            msg.linear_acceleration.z = 9.81 + 1e-3 * k + i
            pubs[topic].publish(msg)
        pubs[topics.ROAD].publish(Float64MultiArray(data=[1e-4 * k] * 4))
        pubs[topics.FORCES].publish(Float64MultiArray(data=[float(k)] * 4))
        if on_sample is not None and on_sample(k):
            return k + 1
        delay = start + (k + 1) / RATE - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    return count


def _mcap_counts_complete(folder: Path) -> dict[str, int]:
    """Messages per topic of a complete MCAP file, from its summary and by reading them."""
    (mcap_file,) = folder.glob('*.mcap')
    with mcap_file.open('rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        by_id = summary.statistics.channel_message_counts
        from_summary = {summary.channels[cid].topic: n for cid, n in by_id.items()}
        counted: dict[str, int] = {}
        for _, channel, _ in reader.iter_messages():
            counted[channel.topic] = counted.get(channel.topic, 0) + 1
    assert from_summary == counted
    return counted


def _metadata_counts(folder: Path) -> dict[str, int]:
    info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert info['message_count'] == sum(counts.values())
    return counts


def _check_trace(folder: Path, samples: int) -> None:
    """Check that the recording reads back as published, inputs at their sample."""
    trace = read_recording(folder)
    assert trace.start_ns == EPOCH and len(trace.time) == samples
    assert trace.meta['gaps'] == []
    k = np.arange(samples)
    assert np.allclose(trace.channels['imu_az'], 9.81 + 1e-3 * k)
    assert np.allclose(trace.channels['unsprung_rr'], 9.81 + 1e-3 * k + 8)
    # inputs are logged at the sample published just before them
    assert np.allclose(trace.road[:, 0], 1e-4 * k)
    assert np.allclose(trace.forces[:, 3], k)


@pytest.mark.ros
@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_clean_stop_gives_a_complete_recording(ros_env, namespace, monkeypatch, tmp_path,
                                               signum):
    out = tmp_path / 'rec'
    recorder = RecorderProcess(ros_env, out, '--namespace', namespace)
    try:
        recorder.wait_for('recorder: ready')
        with ros_publishers(ros_env, namespace, monkeypatch) as (_, pubs):
            published = _publish(pubs, 1000)
            # every message is in the recorder's queue (DDS acknowledged it) before the signal
            from rclpy.duration import Duration
            assert all(p.wait_for_all_acked(Duration(seconds=30)) for p in pubs.values())
            code = recorder.stop(signum)
    finally:
        recorder.kill()
    assert code == 0, recorder.proc.stderr.read()
    closed = recorder.wait_for('recorder: closed')
    counts = _mcap_counts_complete(out)
    assert counts == _metadata_counts(out)
    expected = {f'{namespace}/{t}': published for t in SENSORS + (topics.ROAD, topics.FORCES)}
    assert counts == expected, closed
    _check_trace(out, published)


@pytest.mark.ros
def test_sigkill_loses_at_most_a_second_and_repair_restores(ros_env, namespace, monkeypatch,
                                                            tmp_path):
    out = tmp_path / 'rec'
    recorder = RecorderProcess(ros_env, out, '--namespace', namespace)
    killed_at = {}

    def kill_at(k: int) -> bool:
        if k == 1500:
            recorder.proc.kill()
            killed_at['ns'] = EPOCH + k * PERIOD_NS
            return True
        return False

    try:
        recorder.wait_for('recorder: ready')
        with ros_publishers(ros_env, namespace, monkeypatch) as (_, pubs):
            _publish(pubs, 3000, kill_at)
        recorder.proc.wait(timeout=10)
    finally:
        recorder.kill()
    assert not (out / 'metadata.yaml').exists()
    (mcap_file,) = out.glob('*.mcap')
    counts: dict[str, int] = {}
    last_imu = 0
    with mcap_file.open('rb') as stream:
        reader = NonSeekingReader(stream)
        with contextlib.suppress(Exception):  # the cut-off end of the file
            for _, channel, message in reader.iter_messages(log_time_order=False):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic == f'{namespace}/{topics.IMU}':
                    last_imu = max(last_imu, message.log_time)
    lost = (killed_at['ns'] - last_imu) * 1e-9
    print(f'SIGKILL: {lost:.3f} s of data lost, {sum(counts.values())} messages survive')
    assert counts and lost <= 1.0
    assert cli.main(['repair', str(out)]) == 0
    assert (out / f'{mcap_file.name}.orig').exists()
    assert _mcap_counts_complete(out) == counts == _metadata_counts(out)
    from rosbags.highlevel import AnyReader
    with AnyReader([out]) as bag:
        assert sum(1 for _ in bag.messages()) == sum(counts.values())
    trace = read_recording(out)
    # trailing samples that not every sensor topic holds are dropped by read_recording
    assert trace.start_ns == EPOCH
    assert len(trace.time) == min(counts[f'{namespace}/{t}'] for t in SENSORS)


def _run_recorder(env, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ride7dof_ros.ros.recorder', *args], env=env,
                          capture_output=True, text=True, timeout=60)


def test_refuses_to_overwrite(tmp_path):
    existing = tmp_path / 'rec'
    existing.mkdir()
    (existing / 'keep.txt').write_text('evidence')
    done = _run_recorder(dict(os.environ), '--out', str(existing))
    assert done.returncode == 2
    assert done.stderr.strip().count('\n') == 0 and 'refusing to overwrite' in done.stderr
    assert sorted(p.name for p in existing.iterdir()) == ['keep.txt']


@pytest.mark.parametrize('where', ['missing_parent', 'proc'])
def test_unwritable_path(tmp_path, where):
    out = tmp_path / 'no' / 'rec' if where == 'missing_parent' else Path('/proc/ride7dof_rec')
    done = _run_recorder(dict(os.environ), '--out', str(out))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('ride7dof_recorder: error:')
    assert str(out) in lines[0]


def _limit_file_size() -> None:  # pragma: no cover - runs in the child
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes fail with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (1_000_000, 1_000_000))


@pytest.mark.ros
def test_write_error_is_reported_and_the_rest_repairable(ros_env, namespace, monkeypatch,
                                                         tmp_path):
    out = tmp_path / 'rec'
    recorder = RecorderProcess(ros_env, out, '--namespace', namespace, '--no-compress',
                               '--flush-period', '0.1',
                               preexec_fn=_limit_file_size)
    try:
        recorder.wait_for('recorder: ready')
        with ros_publishers(ros_env, namespace, monkeypatch) as (_, pubs):
            _publish(pubs, 5000, lambda k: recorder.proc.poll() is not None)
        code = recorder.proc.wait(timeout=20)
    finally:
        recorder.kill()
    assert code == 1
    lines = recorder.proc.stderr.read().strip().splitlines()
    assert len(lines) == 1 and 'failed' in lines[0] and 'ride7dof repair' in lines[0]
    assert cli.main(['repair', str(out), '--out', str(tmp_path / 'fixed')]) == 0
    trace = read_recording(tmp_path / 'fixed')
    assert trace.start_ns == EPOCH and len(trace.time) > 10


@pytest.mark.ros
def test_node_with_record_path(ros_env, namespace, tmp_path):
    from ride7dof_ros.core.scenario import load_scenario
    from ride7dof_ros.core.vehicle import VehicleParams

    out = tmp_path / 'rec'
    done = subprocess.run(
        [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args', '-r', f'__ns:={namespace}',
         '-p', 'rate_hz:=200', '-p', 'duration:=1.5', '-p', f'record_path:={out}'],
        env=ros_env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    counts = _mcap_counts_complete(out)
    assert counts == _metadata_counts(out)
    sensors = {counts[f'{namespace}/{t}'] for t in SENSORS}
    assert len(sensors) == 1  # every published sample of every sensor
    assert counts[f'{namespace}/{topics.APPLIED_ROAD}'] == sensors.pop()
    assert f'{namespace}/{topics.ROAD}' not in counts  # the node never publishes its inputs
    trace = read_recording(out, max_missing=0.99)  # a loaded machine may skip steps
    present = np.isfinite(trace.channels['imu_az'])
    scenario = load_scenario('paper_pitch_test')
    road = scenario.wheel_heights(trace.time, VehicleParams().wheelbase)
    assert np.max(road) > 0.07  # the bump is in the recording
    assert np.allclose(trace.road[present], road[present], atol=1e-9)
    assert np.allclose(trace.speed, scenario.speed)


def _children(pid: int) -> list[int]:
    found = []
    for task in Path(f'/proc/{pid}/task').glob('*'):
        with contextlib.suppress(OSError):
            found += [int(p) for p in (task / 'children').read_text().split()]
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f'/proc/{pid}/status').read_text().find('State:\tZ') < 0
    except OSError:
        return False


@pytest.mark.ros
def test_recorder_closes_when_the_node_is_killed(ros_env, namespace, tmp_path):
    out = tmp_path / 'rec'
    node = subprocess.Popen(
        [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args', '-r', f'__ns:={namespace}',
         '-p', 'rate_hz:=200', '-p', f'record_path:={out}'],
        env=ros_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    recorder = None
    try:
        deadline = time.monotonic() + 60
        while not (out.is_dir() and any(out.glob('*.mcap'))
                   and next(out.glob('*.mcap')).stat().st_size > 50_000):
            assert time.monotonic() < deadline and node.poll() is None
            time.sleep(0.1)
        (recorder,) = _children(node.pid)
        node.kill()
        node.wait(timeout=10)
        deadline = time.monotonic() + 20
        while _alive(recorder):
            assert time.monotonic() < deadline, 'the recorder outlived the node'
            time.sleep(0.1)
    finally:
        if node.poll() is None:
            node.kill()
        if recorder is not None and _alive(recorder):
            os.kill(recorder, signal.SIGKILL)
    counts = _mcap_counts_complete(out)
    assert counts == _metadata_counts(out)
    assert counts[f'{namespace}/{topics.IMU}'] > 100


def test_full_disk_refused_at_start(tmp_path, monkeypatch, capsys):
    from ride7dof_ros.ros import recorder

    usage = shutil.disk_usage(tmp_path)._replace(free=1_000_000)
    monkeypatch.setattr(recorder.shutil, 'disk_usage', lambda path: usage)
    assert recorder.main(['--out', str(tmp_path / 'rec')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'MiB free on its disk' in err[0]
    assert not (tmp_path / 'rec').exists()


def test_input_shedder_records_up_to_its_rate_and_counts_the_rest():
    from ride7dof_ros.ros.recorder import InputShedder
    shedder = InputShedder(rate=100.0, burst=0.5)
    # 10 000 messages in 1 s on one topic: the burst (50) plus 100 per second pass
    kept = sum(shedder.allow('/actuator/forces', i * 1e-4) for i in range(10_000))
    assert kept == pytest.approx(150, abs=2)
    assert shedder.dropped == {'/actuator/forces': 10_000 - kept}
    # another topic has a bucket of its own; a quiet second refills one
    assert shedder.allow('/road/wheel_heights', 1.0)
    assert all(shedder.allow('/actuator/forces', 3.0 + i * 0.02) for i in range(40))
    assert shedder.total == 10_000 - kept
    assert not any(InputShedder(rate=0.0).allow('/x', t) for t in (0.0, 1.0, 2.0))


@pytest.mark.ros
def test_samples_that_never_reached_the_recorder_are_counted(ros_env, namespace, monkeypatch,
                                                             tmp_path):
    import rclpy
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Imu

    out = tmp_path / 'rec'
    recorder = RecorderProcess(ros_env, out, '--namespace', namespace, '--topics', topics.IMU)
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = Context()
    try:
        recorder.wait_for('recorder: ready')
        rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
        node = rclpy.create_node('recorder_loss_test', namespace=namespace, context=context)
        pub = node.create_publisher(Imu, topics.IMU, QoSProfile(depth=10))  # a short history
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, 'the recorder never matched the publisher'
            time.sleep(0.02)
        msg = Imu()
        published = 0

        def send(count: int) -> None:
            nonlocal published
            for _ in range(count):
                ns = EPOCH + published * PERIOD_NS
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
                pub.publish(msg)
                published += 1
                time.sleep(0.0005)

        send(50)
        recorder.proc.send_signal(signal.SIGSTOP)  # the recorder held back by other processes
        try:
            send(2000)  # far beyond what the publisher keeps
        finally:
            recorder.proc.send_signal(signal.SIGCONT)
        send(50)
        assert pub.wait_for_all_acked(Duration(seconds=30))
        node.destroy_node()
        assert recorder.stop(signal.SIGINT) == 0, recorder.proc.stderr.read()
    finally:
        rclpy.try_shutdown(context=context)
        recorder.kill()
    closed = recorder.wait_for('recorder: closed')
    recorded = _mcap_counts_complete(out)[f'{namespace}/{topics.IMU}']
    print(f'\n{closed}')
    assert recorded < published
    assert (f'{published - recorded} sensor samples lost before they reached the recorder '
            f'({namespace}/{topics.IMU} {published - recorded})') in closed
    assert 'samples never reached the recorder' in recorder.proc.stderr.read()


def test_the_sink_stores_a_layout_as_write_recording_does(tmp_path):
    """A quarter car's topics through the recorder's sink read back as a quarter car (no ROS)."""
    from ride7dof_ros.errors import RecordingError
    from ride7dof_ros.io.cdr import applied_label, array_bytes
    from ride7dof_ros.io.recording import TYPESTORE, joint_message, single_axis_message
    from ride7dof_ros.ros import recorder

    args = recorder.build_parser().parse_args(['--out', str(tmp_path / 'x'),
                                               '--layout', 'quarter'])
    wanted = recorder._topic_types(args)
    assert {'accel/sprung/q', 'accel/unsprung/q', topics.TRAVEL} <= set(wanted)
    assert not any(t.endswith(('/fl', '/rr')) for t in wanted)
    assert wanted[topics.TRAVEL] == topics.JOINT_TYPE
    sink = recorder.RecordingSink(tmp_path / 'rec', layout='quarter')
    ser = TYPESTORE.serialize_cdr
    for k in range(50):
        ns = EPOCH + k * PERIOD_NS
        for part in ('sprung', 'unsprung'):
            msg = single_axis_message(ns, f'accel_{part}_q', 9.81 + 1e-3 * k)
            sink.write(f'/accel/{part}/q', topics.IMU_TYPE, ser(msg, topics.IMU_TYPE), ns)
        msg = joint_message(ns, ('travel_q',), np.array([1e-4 * k]))
        sink.write('/' + topics.TRAVEL, topics.JOINT_TYPE, ser(msg, topics.JOINT_TYPE), ns)
        sink.write('/' + topics.APPLIED_ROAD, topics.ARRAY_TYPE,
                   array_bytes(applied_label(ns), [0.001 * k]), ns)
    sink.close()
    meta = yaml.safe_load((tmp_path / 'rec' / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['custom_data'] == {'ride7dof.layout': 'quarter'}
    trace = read_recording(tmp_path / 'rec')
    assert trace.layout == 'quarter' and len(trace.time) == 50
    assert list(trace.channels) == ['sprung_q', 'unsprung_q', 'travel_q']
    np.testing.assert_allclose(trace.road[:, 0], 0.001 * np.arange(50))
    with pytest.raises(RecordingError, match='unknown layout'):
        recorder.RecordingSink(tmp_path / 'rec2', layout='semi')
