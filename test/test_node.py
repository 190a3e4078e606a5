# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Integration tests of the ``ride7dof_sim`` node: it runs as its own process, driven over DDS.

Each test starts the node with a short ``duration`` in an isolated ROS domain (``ros_env``) and
talks to it from this process through its own rclpy context on the same domain. Expected values
come from the equations of motion at rest (the jump of an accelerometer when a force or a road
step appears), not from the node's code.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
import types
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from waiting import until_quiet  # noqa: E402

from ride7dof_ros.core.vehicle import VehicleParams  # noqa: E402
from ride7dof_ros.io import topics  # noqa: E402
from ride7dof_ros.io.cdr import parse_applied_label  # noqa: E402
from ride7dof_ros.ros import node as sim_node  # noqa: E402
from ride7dof_ros.ros.inputs import InputChannel, SequenceGaps  # noqa: E402

pytestmark = pytest.mark.ros

G = 9.81
#: Tests that compare consecutive samples must get every one, even on a loaded machine where
#: the loop may fall far behind: catch up instead of skipping.
NO_SKIP = 'max_lag:=1000.0'
FLAT = 'name: flat\nspeed: 0.0\nduration: 1.0\nroad: {type: flat}\n'


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Node:
    """The simulator as a child process."""

    def __init__(self, env: dict, tmp_path: Path, *params: str,
                 params_file: Path | None = None) -> None:
        self.out = tmp_path / 'node.out'
        self.err = tmp_path / 'node.err'
        args = [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args']
        if params_file is not None:
            args += ['--params-file', str(params_file)]
        for param in params:
            args += ['-p', param]
        with open(self.out, 'w') as out, open(self.err, 'w') as err:
            self.proc = subprocess.Popen(args, env=env, stdout=out, stderr=err)

    def wait(self, timeout: float = 30.0) -> int:
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise

    def stderr(self) -> str:
        return self.err.read_text()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


class Peer:
    """This process's side: an rclpy context on the node's domain, spinning in a thread."""

    def __init__(self, env: dict) -> None:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env['ROS_AUTOMATIC_DISCOVERY_RANGE']
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('ride7dof_test_peer', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.messages: dict[str, list] = {}
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - shutting down
            pass

    def collect(self, msg_type, topic: str, depth: int = 5000) -> None:
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)

        def store(msg):
            with self.lock:
                self.messages.setdefault(topic, []).append(msg)

        self.node.create_subscription(msg_type, topic, store, qos)

    def got(self, topic: str) -> list:
        with self.lock:
            return list(self.messages.get(topic, []))

    def wait_for(self, topic: str, count: int = 1, timeout: float = 20.0) -> list:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msgs = self.got(topic)
            if len(msgs) >= count:
                return msgs
            time.sleep(0.02)
        raise AssertionError(f'fewer than {count} messages on {topic} within {timeout} s')

    def settle(self, quiet: float = 1.0, timeout: float = 30.0) -> None:
        """Wait, once the node has exited, until this side has collected all it sent."""
        def count() -> int:
            with self.lock:
                return sum(len(msgs) for msgs in self.messages.values())

        if not until_quiet(count, quiet, timeout):
            raise AssertionError(f'messages still arriving {timeout} s after the node exited')

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)


@pytest.fixture
def peer(ros_env):
    peer = Peer(ros_env)
    yield peer
    peer.close()


@pytest.fixture
def flat(tmp_path):
    path = tmp_path / 'flat.yaml'
    path.write_text(FLAT)
    return str(path)


def applied(msgs: list) -> list[tuple[int, np.ndarray]]:
    """Return (stamp ns, values) of the node's applied-input messages."""
    out = []
    for msg in msgs:
        stamp = parse_applied_label(msg.layout.dim[0].label) if msg.layout.dim else None
        if stamp is not None:
            out.append((stamp, np.array(msg.data)))
    return out


def series(msgs: list, field=lambda m: m.linear_acceleration.z) -> dict[int, float]:
    return {ns(m.header.stamp): field(m) for m in msgs}


def diagnostics_values(msgs: list) -> dict[str, str]:
    """Return the key/values of the newest report, all statuses merged, with their levels."""
    values = {}
    for status in msgs[-1].status:
        values[f'{status.name}.level'] = int.from_bytes(status.level, 'little') \
            if isinstance(status.level, bytes) else int(status.level)
        values.update({kv.key: kv.value for kv in status.values})
    return values


def publish_for(pub, data: list[float], seconds: float, period: float = 0.01) -> int:
    """Publish ``data`` every ``period`` for ``seconds``; return how many were sent."""
    end = time.monotonic() + seconds
    msg = Float64MultiArray(data=[float(v) for v in data])
    sent = 0
    while time.monotonic() < end:
        pub.publish(msg)
        sent += 1
        time.sleep(period)
    return sent


class _Queue:
    """A subscription's handle holding ``n`` NaN commands, each take costing ``cost_ns``."""

    def __init__(self, clock: list[int], n: int, cost_ns: int) -> None:
        self.clock, self.left, self.cost_ns, self.taken = clock, n, cost_ns, 0
        self.raw = serialize_message(Float64MultiArray(data=[math.nan] * 4))

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None

    def take_message(self, msg_type, raw: bool):
        self.clock[0] += self.cost_ns
        if not self.left:
            return None
        self.left -= 1
        self.taken += 1
        return self.raw, {'publication_sequence_number': self.taken}


def _drain(monkeypatch, cost_us: float, budget: float, n: int = 100) -> list[int]:
    """Run the loop's input drain once over two flooded topics; return the messages taken."""
    clock = [0]
    monkeypatch.setattr(sim_node, 'time', types.SimpleNamespace(monotonic_ns=lambda: clock[0]))
    queues = [_Queue(clock, n, int(cost_us * 1000)) for _ in range(2)]
    inputs = [(types.SimpleNamespace(handle=q), InputChannel(f'in{i}', 1.0, 1.0), SequenceGaps())
              for i, q in enumerate(queues)]
    owner = types.SimpleNamespace(
        input_ns=0, _inputs=inputs, _feed=None,
        get_logger=lambda: types.SimpleNamespace(warning=lambda text: None))
    sim_node.SimNode._poll_inputs(owner, budget)
    assert owner.input_ns == clock[0]  # the drain's time is accounted for
    assert all(channel.rejected['nan'] == q.taken for q, (_, channel, _) in
               zip(queues, owner._inputs))
    return [q.taken for q in queues]


def test_the_input_drain_is_bounded_by_count_and_by_time(monkeypatch):
    # Free messages: the count bounds the drain, per topic.
    assert _drain(monkeypatch, 0.0, sim_node.INPUT_BUDGET) == [sim_node.INPUT_BATCH] * 2
    # Costly ones (a loaded machine): the time does, and the first topic's flood leaves the
    # second its share.
    share_us = sim_node.INPUT_BUDGET * 1e6 / 2
    taken = _drain(monkeypatch, 40.0, sim_node.INPUT_BUDGET)
    assert all(1 < k <= share_us / 40.0 + 1 for k in taken), taken
    # A step already due (catching up) takes at least one message per topic, and little more.
    assert _drain(monkeypatch, 40.0, sim_node.INPUT_BUDGET_LATE) == [1, 1]
    assert sim_node.INPUT_BUDGET_LATE < sim_node.INPUT_BUDGET


def test_force_at_one_corner_moves_the_right_channels_with_the_right_signs(
        ros_env, tmp_path, peer, flat):
    p = VehicleParams()
    force = 1000.0
    for topic in ('accel/sprung/fl', 'accel/sprung/rr', 'accel/unsprung/fl',
                  'accel/unsprung/fr', 'imu/body'):
        peer.collect(Imu, topic)
    peer.collect(Float64MultiArray, 'applied/actuator_forces')
    pub = peer.node.create_publisher(Float64MultiArray, 'actuator/forces', 10)
    peer.collect(DiagnosticArray, '/diagnostics', depth=100)
    node = Node(ros_env, tmp_path, f'scenario:={flat}', 'noise:=false', 'rate_hz:=500',
                'duration:=4.0', 'wait_for_subscribers:=10.0', 'actuator_timeout:=0.3',
                NO_SKIP)
    try:
        peer.wait_for('imu/body', 100)
        publish_for(pub, [force, 0.0, 0.0, 0.0], 0.6)  # then silence: the command times out
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    all_forces = applied(peer.got('applied/actuator_forces'))
    forces = [(t, v) for t, v in all_forces if v[0] != 0.0]
    assert forces, 'the node never applied the force'
    # Without commands the force dropped to zero (after the timeout) and stayed there.
    assert np.all(all_forces[-1][1] == 0.0)
    values = diagnostics_values(peer.wait_for('/diagnostics'))
    assert values['actuator_state'] == 'timed_out'
    assert values['actuator/forces.timeouts'] == '1'
    assert 'actuator forces drop to zero' in node.stderr() + node.out.read_text()
    onset = forces[0][0]
    np.testing.assert_array_equal(forces[0][1], [force, 0.0, 0.0, 0.0])
    sprung_fl = series(peer.got('accel/sprung/fl'))
    # REP-145: a single-axis accelerometer's orientation and rates unavailable, and its x and y
    # axes marked unmeasured by a huge variance (z, noise-free, has 0: not known).
    msg = peer.got('accel/sprung/fl')[-1]
    assert msg.orientation_covariance[0] == -1.0 and msg.angular_velocity_covariance[0] == -1.0
    np.testing.assert_array_equal(msg.linear_acceleration_covariance,
                                  np.diag([topics.UNMEASURED_VARIANCE] * 2 + [0.0]).ravel())
    assert msg.linear_acceleration.x == 0.0 and msg.linear_acceleration.y == 0.0
    sprung_rr = series(peer.got('accel/sprung/rr'))
    unsprung_fl = series(peer.got('accel/unsprung/fl'))
    unsprung_fr = series(peer.got('accel/unsprung/fr'))
    before = max(t for t in sprung_fl if t < onset)
    # At rest before the force: exactly gravity everywhere.
    assert sprung_fl[before] == pytest.approx(G, abs=1e-9)
    # At the onset the state is still at rest, so the readings jump by the force over the
    # effective masses: body corner F (1/M + y^2/Ixx + x^2/Iyy) up, wheel F/m_u down.
    x, y = p.l_f, p.track / 2
    body_jump = force * (1 / p.mass + y * y / p.ixx + x * x / p.iyy)
    assert sprung_fl[onset] - G == pytest.approx(body_jump, rel=1e-6)
    assert unsprung_fl[onset] - G == pytest.approx(-force / p.mu_front, rel=1e-6)
    assert unsprung_fr[onset] == pytest.approx(G, abs=1e-9)
    # The diagonal corner sees the roll and pitch accelerations against it: (-y)(+y), (+x)(-x).
    rr_jump = force * (1 / p.mass - y * y / p.ixx - x * p.l_r / p.iyy)
    assert sprung_rr[onset] - G == pytest.approx(rr_jump, rel=1e-6)
    # 0.2 s on the body has rolled left side up (+) and pitched nose up (-).
    imu = {ns(m.header.stamp): m for m in peer.got('imu/body')}
    later = imu[min(t for t in imu if t >= onset + 200_000_000)]
    roll = 2 * math.atan2(later.orientation.x, later.orientation.w)
    pitch = 2 * math.asin(later.orientation.y)
    assert roll > 1e-4 and pitch < -1e-5


def test_front_road_step_moves_the_front_wheels_first(ros_env, tmp_path, peer, flat):
    p = VehicleParams()
    step = 0.02
    for topic in ('imu/body', 'accel/unsprung/fl', 'accel/unsprung/fr', 'accel/unsprung/rl',
                  'accel/unsprung/rr'):
        peer.collect(Imu, topic)
    peer.collect(Float64MultiArray, 'applied/road_heights')
    pub = peer.node.create_publisher(Float64MultiArray, 'road/wheel_heights', 10)
    node = Node(ros_env, tmp_path, f'scenario:={flat}', 'noise:=false', 'rate_hz:=500',
                'duration:=3.0', 'wait_for_subscribers:=10.0', NO_SKIP)
    try:
        peer.wait_for('accel/unsprung/fl', 100)
        publish_for(pub, [step, step, 0.0, 0.0], 0.3)
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    road = applied(peer.got('applied/road_heights'))
    onset = next(t for t, v in road if v[0] != 0.0)
    np.testing.assert_array_equal(dict(road)[onset], [step, step, 0.0, 0.0])
    acc = {c: series(peer.got(f'accel/unsprung/{c}')) for c in ('fl', 'fr', 'rl', 'rr')}
    # Over the one step in which the road rose, the wheel barely moved: the front tires push
    # it up with nearly K_t * step / m_u; the rear wheels feel only the body, much later.
    expected = p.kt_front * step / p.mu_front
    for c in ('fl', 'fr'):
        assert acc[c][onset] - G == pytest.approx(expected, rel=0.1)
    for c in ('rl', 'rr'):
        assert abs(acc[c][onset] - G) < 1e-3 * expected
    # Left and right stay equal: the input is symmetric.
    assert acc['fl'][onset] == pytest.approx(acc['fr'][onset], abs=1e-12)


def test_bad_messages_are_counted_and_the_node_keeps_its_rate(ros_env, tmp_path, peer):
    peer.collect(Imu, 'imu/body')
    peer.collect(DiagnosticArray, '/diagnostics', depth=100)
    road = peer.node.create_publisher(Float64MultiArray, 'road/wheel_heights', 100)
    forces = peer.node.create_publisher(Float64MultiArray, 'actuator/forces', 100)
    node = Node(ros_env, tmp_path, 'rate_hz:=500', 'duration:=4.0', 'diagnostics_period:=0.5',
                'wait_for_subscribers:=10.0')
    bad = {'empty': [], 'wrong_length': [0.0, 0.0, 0.0], 'nan': [0.0, math.nan, 0.0, 0.0],
           'inf': [math.inf, 0.0, 0.0, 0.0], 'too_large': [1e300, 0.0, 0.0, 0.0]}
    try:
        peer.wait_for('imu/body', 50)
        for _ in range(20):
            for values in bad.values():
                road.publish(Float64MultiArray(data=values))
                forces.publish(Float64MultiArray(data=values))
                time.sleep(0.002)
        code = node.wait()
        assert code == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    values = diagnostics_values(peer.wait_for('/diagnostics'))
    for topic in ('road/wheel_heights', 'actuator/forces'):
        for reason in bad:
            count = int(values[f'{topic}.{reason}'])
            assert 0 < count <= 20, (topic, reason, count)
        assert values[f'{topic}.accepted'] == '0'
    assert values['road_source'] == 'scenario'
    log = node.stderr() + node.out.read_text()
    assert 'rejected a message on road/wheel_heights: nan' in log
    assert 'rejected a message on actuator/forces: too_large' in log
    # The loop went on: every sample is on the 500 Hz grid, and samples came to the end.
    stamps = np.array(sorted(ns(m.header.stamp) for m in peer.got('imu/body')))
    steps = np.diff(stamps)
    assert np.all(steps % 2_000_000 == 0) and np.all(steps > 0)
    assert (stamps[-1] - stamps[0]) / 1e9 > 3.0
    assert int(values['steps']) == 2001
    assert values['rate_hz'] == '500'


def test_params_file_and_an_integer_rate_override(ros_env, tmp_path):
    params = Path(__file__).resolve().parents[1] / 'config' / 'ride7dof_sim.yaml'
    node = Node(ros_env, tmp_path, 'rate_hz:=500', 'duration:=0.5', params_file=params)
    assert node.wait() == 0, node.stderr()
    log = node.stderr() + node.out.read_text()
    assert 'running paper_pitch_test at 500 Hz' in log
    assert 'stopped after 251 steps' in log


def test_a_params_file_still_applies_in_a_namespace(ros_env, tmp_path):
    params = Path(__file__).resolve().parents[1] / 'config' / 'ride7dof_rig_quarter.yaml'
    err = tmp_path / 'node.err'
    with open(err, 'w') as out:
        code = subprocess.run([sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args',
                               '-r', '__ns:=/rig1', '--params-file', str(params),
                               '-p', 'duration:=0.2', '-p', 'rate_hz:=200'],
                              env=ros_env, stdout=out, stderr=out, timeout=60).returncode
    log = err.read_text()
    assert code == 0, log
    assert 'layout quarter' in log and '[rig1.ride7dof_sim]' in log, log


@pytest.mark.parametrize('param, words', [
    ('vehicle.mass:=-1250.0', 'mass'),
    ('rate_hz:=0', 'rate_hz'),
    ('scenario:=no_such_test', 'no_such_test'),
    ('vehicle.layout:=semi_trailer', 'vehicle.layout'),
    ('vehicle.kt:=180000.0', 'vehicle.kt'),  # the full car takes it per axle
])
def test_invalid_parameter_gives_one_line_and_a_non_zero_exit(ros_env, tmp_path, param, words):
    node = Node(ros_env, tmp_path, param)
    assert node.wait() == 2
    err = node.stderr().strip()
    assert len(err.splitlines()) == 1 and words in err and 'Traceback' not in err


def test_unreadable_scenario_yaml_gives_one_line(ros_env, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(':\n  - [\n')
    node = Node(ros_env, tmp_path, f'scenario:={bad}')
    assert node.wait() == 2
    err = node.stderr().strip()
    assert len(err.splitlines()) == 1 and 'bad.yaml' in err


def test_a_parameter_change_at_run_time_is_refused_with_a_reason(ros_env, tmp_path, peer):
    peer.collect(Imu, 'imu/body')
    node = Node(ros_env, tmp_path, 'rate_hz:=200', 'duration:=20.0')
    try:
        peer.wait_for('imu/body', 10)
        client = peer.node.create_client(SetParameters, '/ride7dof_sim/set_parameters')
        assert client.wait_for_service(timeout_sec=10.0)
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=100.0)
        future = client.call_async(SetParameters.Request(
            parameters=[ParameterMsg(name='rate_hz', value=value)]))
        end = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < end:
            time.sleep(0.02)
        result = future.result().results[0]
        assert not result.successful
        assert 'rate_hz' in result.reason
    finally:
        node.stop()


def test_parameters_are_described_with_their_types_and_ranges(ros_env, tmp_path, peer):
    from rcl_interfaces.srv import DescribeParameters

    from ride7dof_ros.ros.config import PARAMETERS

    peer.collect(Imu, 'imu/body')
    node = Node(ros_env, tmp_path, 'rate_hz:=200', 'duration:=20.0', 'imu_rate_hz:=100')
    try:
        peer.wait_for('imu/body', 5)
        client = peer.node.create_client(DescribeParameters,
                                         '/ride7dof_sim/describe_parameters')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(DescribeParameters.Request(
            names=[spec.name for spec in PARAMETERS]))
        end = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < end:
            time.sleep(0.02)
        described = {d.name: d for d in future.result().descriptors}
    finally:
        node.stop()
    types = {'bool': ParameterType.PARAMETER_BOOL, 'integer': ParameterType.PARAMETER_INTEGER,
             'double': ParameterType.PARAMETER_DOUBLE, 'string': ParameterType.PARAMETER_STRING,
             'double_array': ParameterType.PARAMETER_DOUBLE_ARRAY}
    for spec in PARAMETERS:
        d = described[spec.name]
        assert d.type == types[spec.kind], spec.name
        assert d.read_only and not d.dynamic_typing and d.description == spec.description
        ranges = list(d.integer_range) + list(d.floating_point_range)
        if spec.range is None:
            assert not ranges, spec.name
        else:
            assert [(r.from_value, r.to_value) for r in ranges] == [spec.range], spec.name
    assert (described['rate_hz'].floating_point_range[0].from_value,
            described['rate_hz'].floating_point_range[0].to_value) == (1.0, 100_000.0)
    assert described['realtime_priority'].integer_range[0].to_value == 99


def test_fast_mode_publishes_clock_and_duration_ends_it(ros_env, tmp_path, peer):
    peer.collect(Clock, '/clock', depth=100000)
    peer.collect(Imu, 'imu/body')
    node = Node(ros_env, tmp_path, 'real_time_factor:=0', 'rate_hz:=200', 'duration:=2',
                'wait_for_subscribers:=10.0')
    try:
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    clocks = np.array([ns(m.clock) for m in peer.got('/clock')])
    assert len(clocks) > 10
    assert np.all(np.diff(clocks) > 0) and np.all(np.diff(clocks) % 5_000_000 == 0)


def test_absurd_force_is_caught_reset_and_never_published_as_nan(
        ros_env, tmp_path, peer, flat):
    for topic in ('imu/body', 'accel/unsprung/fl'):
        peer.collect(Imu, topic)
    peer.collect(DiagnosticArray, '/diagnostics', depth=100)
    pub = peer.node.create_publisher(Float64MultiArray, 'actuator/forces', 10)
    # A rig's road range: the physical range follows it, and 99 kN at a corner leaves it.
    node = Node(ros_env, tmp_path, f'scenario:={flat}', 'rate_hz:=200', 'duration:=3.0',
                'diagnostics_period:=0.5', 'wait_for_subscribers:=10.0',
                'max_road_height:=0.1')
    try:
        peer.wait_for('imu/body', 20)
        publish_for(pub, [9.9e4, 0.0, 0.0, 0.0], 0.5)
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    reports = peer.wait_for('/diagnostics')
    levels = [max(int.from_bytes(s.level, 'little') for s in r.status) for r in reports]
    assert 2 in levels  # an ERROR report
    values = diagnostics_values(reports)
    assert int(values['divergences']) > 0
    readings = [m.linear_acceleration.z for m in peer.got('accel/unsprung/fl')]
    assert all(math.isfinite(v) for v in readings)
    assert 'model left its physical range' in node.stderr() + node.out.read_text()


def test_divergence_policy_stop_exits_non_zero(ros_env, tmp_path, peer, flat):
    peer.collect(Imu, 'imu/body')
    pub = peer.node.create_publisher(Float64MultiArray, 'actuator/forces', 10)
    node = Node(ros_env, tmp_path, f'scenario:={flat}', 'rate_hz:=200', 'duration:=10.0',
                'on_divergence:=stop', 'wait_for_subscribers:=10.0', 'max_road_height:=0.1')
    try:
        peer.wait_for('imu/body', 20)
        publish_for(pub, [9.9e4, 0.0, 0.0, 0.0], 0.3)
        assert node.wait() == 3
    finally:
        node.stop()


BLAS_THREADS = """
import ctypes, glob, os, sys
{first}
import numpy
libs = glob.glob(os.path.join(os.path.dirname(numpy.__file__), '..', 'numpy.libs', '*openblas*'))
get = [getattr(ctypes.CDLL(lib), name, None) for lib in libs
       for name in ('scipy_openblas_get_num_threads64_', 'openblas_get_num_threads64_',
                    'openblas_get_num_threads')]
get = [f for f in get if f is not None]
print(get[0]() if get else 'none')
"""


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason='OpenBLAS uses one thread anyway')
def test_the_node_process_runs_openblas_on_one_thread():
    env = {k: v for k, v in os.environ.items() if k != 'OPENBLAS_NUM_THREADS'}

    def threads(first: str) -> str:
        return subprocess.run([sys.executable, '-c', BLAS_THREADS.format(first=first)],
                              env=env, capture_output=True, text=True,
                              check=True).stdout.split()[-1]

    default = threads('')
    if default == 'none':
        pytest.skip('numpy is not linked with a bundled OpenBLAS')
    assert int(default) > 1  # without the node: one thread per core
    assert threads('import ride7dof_ros.ros.node') == '1'


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_a_signal_stops_cleanly_with_a_last_report_and_every_sample_recorded(
        ros_env, tmp_path, peer, flat, signum):
    from ride7dof_ros.io.recording import read_recording

    out = tmp_path / 'rec'
    peer.collect(Imu, 'imu/body')
    peer.collect(DiagnosticArray, '/diagnostics', depth=100)
    node = Node(ros_env, tmp_path, f'scenario:={flat}', 'noise:=false', 'rate_hz:=200',
                f'record_path:={out}', 'diagnostics_period:=100.0', NO_SKIP)
    try:
        peer.wait_for('imu/body', 100, timeout=30.0)
        assert not peer.got('/diagnostics')  # the first periodic report is 100 s away
        node.proc.send_signal(signum)
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    assert 'Traceback' not in node.stderr(), node.stderr()
    # The report at exit arrived, and so did every sample it counts, here and in the bag.
    values = diagnostics_values(peer.wait_for('/diagnostics', timeout=1.0))
    published = int(values['published_steps'])
    assert published == int(values['steps']) >= 100
    trace = read_recording(out)
    assert len(trace.time) == published
    # This process may have subscribed later than the recorder and missed the first samples;
    # from its first on it has every one, to the last.
    stamps = np.array([ns(m.header.stamp) for m in peer.got('imu/body')])
    assert stamps[-1] == trace.stamps_ns[-1], (len(stamps), published)
    assert np.all(np.diff(stamps) == 5_000_000), (len(stamps), published)


def test_recording_holds_every_sample_and_the_inputs_that_replay_it(ros_env, tmp_path, peer):
    from ride7dof_ros.core.simulation import replay
    from ride7dof_ros.io.recording import read_recording

    out = tmp_path / 'rec'
    peer.collect(Imu, 'imu/body')
    pub = peer.node.create_publisher(Float64MultiArray, 'actuator/forces', 10)
    node = Node(ros_env, tmp_path, 'scenario:=step', 'noise:=false', 'rate_hz:=200',
                'duration:=3.0', f'record_path:={out}', NO_SKIP)
    try:
        peer.wait_for('imu/body', 40, timeout=30.0)
        publish_for(pub, [300.0, 0.0, 0.0, -200.0], 0.4)
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    trace = read_recording(out)
    assert len(trace.time) == 601  # every sample, from the first
    np.testing.assert_allclose(np.diff(trace.time), 0.005, atol=1e-9)
    assert np.abs(trace.road).max() > 0.0  # the scenario's step is in the recording
    assert trace.forces[:, 0].max() == 300.0 and trace.forces[:, 3].min() == -200.0
    # Replaying the recorded inputs offline gives back every recorded reading: the stamps,
    # the road and the forces are those the node applied, sample by sample.
    again = replay(trace)
    for name, values in trace.channels.items():
        np.testing.assert_allclose(again.channels[name], values, rtol=0, atol=1e-9,
                                   err_msg=name)


def _run_recorded(ros_env, tmp_path: Path, peer, flat: str, name: str, play) -> tuple[Path, int]:
    """
    Run the node on a flat road with a recording; ``play(pub)`` sends the road commands.

    Return the recording and what ``play`` returned (the commands it sent).

    6 s at 200 Hz: on a busy machine the commands' subscription has matched 2 s after the
    first sample (CI), and the comparison needs 300 samples after the onset.
    """
    out = tmp_path / name
    folder = tmp_path / f'{name}.log'
    folder.mkdir()
    pub = peer.node.create_publisher(Float64MultiArray, 'road/wheel_heights', 10)
    node = Node(ros_env, folder, f'scenario:={flat}', 'noise:=false',
                'rate_hz:=200', 'duration:=6.0', f'record_path:={out}', NO_SKIP)
    try:
        peer.wait_for('imu/body', 1, timeout=30.0)
        end = time.monotonic() + 20.0  # the node (its recorder takes what it took): no loss
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.05)
        assert pub.get_subscription_count() == 1
        sent = play(pub)
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
        peer.node.destroy_publisher(pub)
    return out, sent


def test_a_recordings_input_topic_played_back_re_drives_the_node_to_the_same_samples(
        ros_env, tmp_path, peer, flat):
    from ride7dof_ros.io.recording import read_messages, read_recording

    peer.collect(Imu, 'imu/body')
    first, sent_first = _run_recorded(ros_env, tmp_path, peer, flat, 'first',
                                      lambda pub: publish_for(pub, [0.01, 0.01, 0.0, 0.0], 0.3))
    # The commands as the recording holds them, played back at their recorded pace.
    sent = [(ns, np.array(msg.data, dtype=float)) for _, _, ns, msg
            in read_messages(first, {'road/wheel_heights'})]
    assert len(sent) > 10

    def play(pub) -> int:
        start, t0 = time.monotonic(), sent[0][0]
        for ns, data in sent:
            time.sleep(max(0.0, (ns - t0) * 1e-9 - (time.monotonic() - start)))
            pub.publish(Float64MultiArray(data=data.tolist()))
        return len(sent)

    with peer.lock:
        peer.messages.clear()
    again, sent_again = _run_recorded(ros_env, tmp_path, peer, flat, 'again', play)
    a, b = read_recording(first), read_recording(again)
    # Each recording holds every command sent: the node takes each from its reliable queue and
    # hands it to its recorder through the feed (no second DDS reader that could shed them).
    assert len(sent) == sent_first
    assert b.meta['external_commands']['/road/wheel_heights'] == sent_again == len(sent)
    assert a.meta['external_commands']['/road/wheel_heights'] == sent_first
    onsets = [int(np.flatnonzero(t.road[:, 0] != 0.0)[0]) for t in (a, b)]
    # At rest until the road rose, then the same samples from the onset on: the command
    # reached the second run at another step (DDS and the scheduler), not with other values.
    n = min(len(a.time) - onsets[0], len(b.time) - onsets[1])
    assert n > 300, (onsets, len(a.time), len(b.time))
    for name, values in a.channels.items():
        other = b.channels[name]
        np.testing.assert_allclose(values[:onsets[0]], values[0], rtol=0, atol=1e-12,
                                   err_msg=name)
        np.testing.assert_allclose(other[:onsets[1]], values[0], rtol=0, atol=1e-12,
                                   err_msg=name)
        np.testing.assert_allclose(other[onsets[1]:onsets[1] + n],
                                   values[onsets[0]:onsets[0] + n], rtol=0, atol=1e-12,
                                   err_msg=name)
    np.testing.assert_array_equal(b.road[onsets[1]:onsets[1] + n],
                                  a.road[onsets[0]:onsets[0] + n])
    assert np.ptp(a.channels['unsprung_fl'][onsets[0]:]) > 1.0  # the road moved the wheel
