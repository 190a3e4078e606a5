# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The controller ``ride7dof_controller`` as its own process, driven over DDS by a test publisher.

This process publishes sensor samples as the simulator would (``sensor_msgs/Imu`` on the
sensor topics, one stamp per sample) and reads ``actuator/forces`` and ``/diagnostics``: the
force pushes the body down while the samples say it moves up, each command carries the stamp
of the sample it reacted to, the skyhook's force equals the closed form of its leaky integrator,
and without samples the watchdog zeroes the force and counts it.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from ride7dof_ros.core.model import RideModel  # noqa: E402
from ride7dof_ros.core.simulation import Stepper  # noqa: E402
from ride7dof_ros.core.vehicle import VehicleParams  # noqa: E402
from ride7dof_ros.ros.controller import parse_command_label  # noqa: E402

pytestmark = pytest.mark.ros

G = 9.81
CORNERS = ('fl', 'fr', 'rl', 'rr')
T0 = 1_000_000_000_000  # stamp of sample 0 (ns)
DT = 1_000_000  # 1 kHz


class Peer:
    """Publishers of the sensor topics and collectors of the controller's output."""

    def __init__(self, env: dict) -> None:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env['ROS_AUTOMATIC_DISCOVERY_RANGE']
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('controller_test_peer', context=self.context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {topic: self.node.create_publisher(Imu, topic, qos)
                     for topic in ['imu/body'] + [f'accel/{part}/{c}' for part in
                                                  ('sprung', 'unsprung') for c in CORNERS]}
        self.lock = threading.Lock()
        self.commands: list[tuple[str, tuple[float, ...]]] = []
        self.diagnostics: list[dict] = []
        self.node.create_subscription(Float64MultiArray, 'actuator/forces', self._on_command,
                                      qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - shutting down
            pass

    def _on_command(self, msg) -> None:
        with self.lock:
            self.commands.append((msg.layout.dim[0].label if msg.layout.dim else '',
                                  tuple(msg.data)))

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.name == 'ride7dof_controller':
                with self.lock:
                    self.diagnostics.append({kv.key: kv.value for kv in status.values})

    def wait_matched(self, topics: list[str], timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(self.pubs[t].get_subscription_count() > 0 for t in topics):
                return
            time.sleep(0.05)
        raise AssertionError(f'the controller did not subscribe to {topics}')

    def publish(self, stamp: int, values: dict[str, float]) -> None:
        """Publish one sample: ``accel/...`` topics' z values, ``imu/body`` as (wx, wy)."""
        for topic, value in values.items():
            msg = Imu()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            if topic == 'imu/body':
                msg.angular_velocity.x, msg.angular_velocity.y = value
                msg.linear_acceleration.z = G
            else:
                msg.linear_acceleration.z = value
            self.pubs[topic].publish(msg)

    def sample_commands(self) -> dict[int, tuple[float, ...]]:
        with self.lock:
            out = {}
            for label, values in self.commands:
                parsed = parse_command_label(label)
                if parsed is not None and parsed[0] == 'sample':
                    out[parsed[1]] = values
            return out

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _start(env: dict, tmp_path, *params: str) -> tuple[subprocess.Popen, object]:
    err = tmp_path / 'controller.err'
    args = [sys.executable, '-m', 'ride7dof_ros.ros.controller', '--ros-args']
    for param in params:
        args += ['-p', param]
    with open(err, 'w') as stream:
        proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=stream)
    return proc, err


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _wait_commands(peer: Peer, stamps: list[int], timeout: float = 20.0) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = peer.sample_commands()
        if stamps[-1] in got:
            return got
        time.sleep(0.05)
    return peer.sample_commands()


def test_skyhook_pushes_the_body_down_as_its_integrator_says_and_the_watchdog_zeroes(
        ros_env, tmp_path):
    gain, leak_hz, rate = 3000.0, 0.1, 1000.0
    proc, err = _start(ros_env, tmp_path, 'law:=skyhook', f'skyhook_gain:={gain}',
                       f'leak_hz:={leak_hz}', 'watchdog_steps:=200', 'diagnostics_period:=0.2')
    peer = Peer(ros_env)
    try:
        topics = [f'accel/sprung/{c}' for c in CORNERS]
        peer.wait_matched(topics)
        # The body accelerates up at 2 m/s^2 (the accelerometers read g + 2): it moves up.
        stamps = [T0 + k * DT for k in range(80)]
        for stamp in stamps:
            peer.publish(stamp, {t: G + 2.0 for t in topics})
            time.sleep(0.002)
        got = _wait_commands(peer, stamps)
        # A controller held back answers only the newest of the samples it took at once (the
        # others step its filter, counted as superseded), so not every sample has a command;
        # the last one always has.
        assert stamps[-1] in got and len(got) >= 10, (len(got), err.read_text())
        assert set(got) <= set(stamps)  # each command names a sample it reacted to
        wc = 2 * math.pi * leak_hz
        leak = math.exp(-wc / rate)
        for stamp, forces in got.items():
            k = (stamp - T0) // DT
            # v_k = sum_j leak^(k-j) (1 - leak) / wc * 2.0, the exact leaky integral
            velocity = 2.0 * (1 - leak) / wc * sum(leak ** j for j in range(k + 1))
            np.testing.assert_allclose(forces, [-gain * velocity] * 4, rtol=1e-9)
            assert all(f < 0 for f in forces)
        # No more samples: within 200 steps (0.2 s) of wall time the force is zero, counted.
        end = time.monotonic() + 10.0
        while time.monotonic() < end:
            with peer.lock:
                zeroed = [v for label, v in peer.commands
                          if (parse_command_label(label) or ('',))[0] == 'watchdog']
                diag = peer.diagnostics[-1] if peer.diagnostics else {}
            if zeroed and int(diag.get('watchdog_trips', 0)) >= 1:
                break
            time.sleep(0.05)
        assert zeroed and all(v == (0.0,) * 4 for v in zeroed)
        with peer.lock:
            label = next(label for label, _ in peer.commands if 'watchdog' in label)
        kind, stamp = parse_command_label(label)  # the last sample it had acted on
        assert kind == 'watchdog' and stamp in stamps and stamp >= max(got)
        assert int(diag['watchdog_trips']) == 1 and int(diag['watchdog_zeroed']) >= 1
        assert diag['law'] == 'skyhook'
    finally:
        peer.close()
        _stop(proc)
    assert proc.returncode == 0, err.read_text()
    assert 'watchdog_trips 1' in err.read_text()


@pytest.mark.slow
def test_lqr_pushes_the_body_down_while_it_moves_up(ros_env, tmp_path):
    proc, err = _start(ros_env, tmp_path, 'law:=lqr', 'watchdog_steps:=1000')
    peer = Peer(ros_env)
    try:
        topics = list(peer.pubs)
        peer.wait_matched(topics, timeout=120.0)
        # The car released with its body moving up at 0.1 m/s, as its sensors see it.
        params = VehicleParams()
        stepper = Stepper(params, 1000.0)
        index = RideModel(params).states.index('dz_b')
        stepper.x[index] = 0.1
        names = stepper.channels
        stamps, heave_rate = [], []
        for k in range(80):
            y = dict(zip(names, stepper.outputs()))
            sample = {'imu/body': (y['imu_wx'], y['imu_wy'])}
            sample.update({f'accel/{part}/{c}': y[f'{part}_{c}'] for part in
                           ('sprung', 'unsprung') for c in CORNERS})
            stamps.append(T0 + k * DT)
            heave_rate.append(stepper.x[index])
            peer.publish(stamps[-1], sample)
            stepper.step(np.zeros(4))
            time.sleep(0.002)
        got = _wait_commands(peer, stamps)
        assert stamps[-1] in got and len(got) >= 10, (len(got), err.read_text())
        assert set(got) <= set(stamps)
        late = {s: f for s, f in got.items() if (s - T0) // DT >= 15}
        assert len(late) >= 5
        assert min(heave_rate[15:]) > 0.05  # still moving up fast
        for stamp, forces in late.items():
            assert all(f < 0 for f in forces), (stamp, forces)
    finally:
        peer.close()
        _stop(proc)
    assert proc.returncode == 0, err.read_text()


def test_a_bad_parameter_ends_it_with_one_line(ros_env, tmp_path):
    proc, err = _start(ros_env, tmp_path, 'law:=bang_bang')
    assert proc.wait(60) == 2
    lines = err.read_text().strip().splitlines()
    assert lines[-1].startswith('ride7dof_controller: error:') and 'bang_bang' in lines[-1]
