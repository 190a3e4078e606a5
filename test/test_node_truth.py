# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The node's ground truth (``odom``, ``joint_states``, ``tire/loads``) against the model's states.

The node runs a full car on a flat road, driven over DDS by a road step at one corner and a force
at another, with its displacement sensors on and noise off. The model's states are then known
from other topics of the same sample: the body corner heights (``displacement/sprung``) give
heave, roll and pitch by the corner geometry, the wheel heights (``displacement/unsprung``) and
the applied road give the tire deflections, the body IMU gives the angular rates. Each
ground-truth topic must agree with them sample by sample; the rates also agree with the
derivatives of the positions.
"""

from __future__ import annotations

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from test_node import NO_SKIP, Node, ns, publish_for  # noqa: E402
from test_node import peer  # noqa: E402, F401 - the fixture

from ride7dof_ros.core.sensors import orientation_quaternion  # noqa: E402
from ride7dof_ros.core.vehicle import VehicleParams  # noqa: E402
from ride7dof_ros.io.cdr import parse_applied_label  # noqa: E402

pytestmark = pytest.mark.ros

FLAT = 'name: flat\nspeed: 0.0\nduration: 1.0\nroad: {type: flat}\n'
CORNERS = ('fl', 'fr', 'rl', 'rr')


def _by_stamp(msgs: list) -> dict[int, object]:
    return {ns(m.header.stamp): m for m in msgs}


def _arrays(msgs: list) -> dict[int, np.ndarray]:
    return {parse_applied_label(m.layout.dim[0].label): np.array(m.data) for m in msgs}


def test_odometry_joint_states_and_tire_loads_are_the_models_states(
        ros_env, tmp_path, peer):  # noqa: F811 - the fixture
    p = VehicleParams()
    flat = tmp_path / 'flat.yaml'
    flat.write_text(FLAT)
    peer.collect(Odometry, 'odom')
    peer.collect(JointState, 'joint_states')
    peer.collect(Float64MultiArray, 'tire/loads')
    peer.collect(Float64MultiArray, 'applied/road_heights')
    peer.collect(Imu, 'imu/body')
    for topic in ('displacement/sprung', 'displacement/unsprung', 'suspension/travel'):
        peer.collect(JointState, topic)
    road = peer.node.create_publisher(Float64MultiArray, 'road/wheel_heights', 10)
    forces = peer.node.create_publisher(Float64MultiArray, 'actuator/forces', 10)
    node = Node(ros_env, tmp_path, f'scenario:={flat}', 'noise:=false', 'rate_hz:=200',
                'duration:=3.0', 'sensors.displacement:=true', 'wait_for_subscribers:=10.0',
                'actuator_timeout:=0.3', 'ground_truth.odom:=true',
                'ground_truth.joint_states:=true', 'ground_truth.tire_loads:=true', NO_SKIP)
    try:
        peer.wait_for('imu/body', 40)
        publish_for(road, [0.01, 0.0, 0.0, 0.0], 0.2)
        publish_for(forces, [0.0, 0.0, 0.0, 800.0], 0.3)
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    odom = _by_stamp(peer.got('odom'))
    joints = _by_stamp(peer.got('joint_states'))
    sprung = _by_stamp(peer.got('displacement/sprung'))
    unsprung = _by_stamp(peer.got('displacement/unsprung'))
    travel = _by_stamp(peer.got('suspension/travel'))
    imu = _by_stamp(peer.got('imu/body'))
    loads = _arrays(peer.got('tire/loads'))
    applied = _arrays(peer.got('applied/road_heights'))
    stamps = sorted(set(odom) & set(joints) & set(sprung) & set(unsprung) & set(imu)
                    & set(loads) & set(applied))
    assert len(stamps) > 400, len(stamps)
    first = odom[stamps[0]]
    assert first.header.frame_id == 'odom' and first.child_frame_id == 'base_link'
    assert list(joints[stamps[0]].name) == [f'suspension_{c}' for c in CORNERS]
    x, y, track = p.corner_x, p.corner_y, p.track
    z_b, rates, heave_rate, moved = [], [], [], 0.0
    for stamp in stamps:
        o, j = odom[stamp], joints[stamp]
        zs = np.array(sprung[stamp].position)
        zu = np.array(unsprung[stamp].position)
        # z_s = z_b + y phi - x theta at the four corners, solved for the body coordinates
        # (the run starts at rest on a flat road: the sensors' origin is the static state)
        body = np.linalg.lstsq(np.column_stack([np.ones(4), y, -x]), zs, rcond=None)[0]
        assert o.pose.pose.position.z == pytest.approx(body[0], abs=1e-12)
        q = o.pose.pose.orientation
        np.testing.assert_allclose([q.x, q.y, q.z, q.w],
                                   orientation_quaternion(body[1], body[2]), atol=1e-12)
        assert np.isclose(body[1], (zs[0] - zs[1]) / track, atol=1e-12)
        # the body rates in base_link, as the IMU at the CG measures them
        w, v = imu[stamp].angular_velocity, o.twist.twist.angular
        assert (v.x, v.y, v.z) == pytest.approx((w.x, w.y, w.z), rel=1e-9, abs=1e-13)
        np.testing.assert_allclose(j.position, travel[stamp].position, atol=1e-12)
        np.testing.assert_allclose(j.position, zu - zs, atol=1e-12)
        # static plus the tire's deflection (no tire damping on the nominal car)
        static = np.array([p.mass * p.l_r / p.wheelbase / 2 + p.mu_front] * 2
                          + [p.mass * p.l_f / p.wheelbase / 2 + p.mu_rear] * 2) * p.gravity
        np.testing.assert_allclose(loads[stamp], static + p.kt * (applied[stamp] - zu),
                                   rtol=0, atol=1e-7)
        z_b.append(body[0])
        heave_rate.append(o.twist.twist.linear.z)  # R^T (0, 0, dz): dz to 1e-6 here
        rates.append((j.position, j.velocity))
        moved = max(moved, abs(body[0]))
    assert moved > 1e-4  # the inputs moved the body
    # At rest first: the static loads, the whole weight.
    assert loads[stamps[0]].sum() == pytest.approx((p.mass + 4 * p.mu_front) * p.gravity)
    # The rates integrate to the positions (trapezoids at 200 Hz: O(dt^2) off, and the road
    # step's kink in the wheel's rate).
    t = (np.array(stamps) - stamps[0]) * 1e-9
    for values, derivative in ((np.array(z_b), np.array(heave_rate)),
                               (np.array([r[0] for r in rates]),
                                np.array([r[1] for r in rates]))):
        steps = 0.5 * (derivative[1:] + derivative[:-1]) * np.diff(t)[:, None].reshape(
            (-1,) + (1,) * (derivative.ndim - 1))
        integral = values[0] + np.concatenate([np.zeros((1,) + values.shape[1:]),
                                               np.cumsum(steps, axis=0)])
        scale = np.abs(values - values[0]).max()
        assert scale > 1e-4
        print(f'rate integrated vs position: {np.abs(integral - values).max() / scale:.2e}')
        assert np.abs(integral - values).max() < 0.01 * scale


@pytest.mark.parametrize('on', ['', 'joint_states'])
def test_each_ground_truth_topic_is_off_unless_switched_on(
        ros_env, tmp_path, peer, on):  # noqa: F811 - the fixture
    topics = {'odom': Odometry, 'joint_states': JointState, 'tire/loads': Float64MultiArray}
    peer.collect(Imu, 'imu/body')
    for topic, msg_type in topics.items():
        peer.collect(msg_type, topic)
    node = Node(ros_env, tmp_path, 'rate_hz:=200', 'duration:=2.0', 'wait_for_subscribers:=10.0',
                *([f'ground_truth.{on}:=true'] if on else []))
    try:
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    assert len(peer.got('imu/body')) > 100
    for topic in topics:
        if topic == on:
            assert len(peer.got(topic)) > 100, topic
        else:
            assert not peer.got(topic), topic


def test_the_recording_holds_the_ground_truth_at_the_sample_stamps(ros_env, tmp_path):
    from ride7dof_ros.io.recording import read_messages, read_recording

    out = tmp_path / 'rec'
    node = Node(ros_env, tmp_path, 'scenario:=step', 'noise:=false', 'rate_hz:=200',
                'duration:=2.0', f'record_path:={out}', 'ground_truth.odom:=true',
                'ground_truth.joint_states:=true', 'ground_truth.tire_loads:=true', NO_SKIP)
    try:
        assert node.wait(90) == 0, node.stderr()
    finally:
        node.stop()
    trace = read_recording(out)  # the ground truth does not disturb the reader
    assert len(trace.time) == 401
    got: dict[str, list] = {}
    for topic, msgtype, log_ns, msg in read_messages(out, {'odom', 'joint_states',
                                                           'tire/loads'}):
        stamp = (parse_applied_label(msg.layout.dim[0].label) if topic == 'tire/loads'
                 else msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        assert stamp == log_ns, topic  # logged at the sample's stamp
        got.setdefault(topic, []).append((log_ns, msg))
    assert set(got) == {'odom', 'joint_states', 'tire/loads'}
    for topic, rows in got.items():
        np.testing.assert_array_equal([ns for ns, _ in rows], trace.stamps_ns, err_msg=topic)
    # the scenario's step moved the body: the recorded heave is not flat
    heave = np.array([msg.pose.pose.position.z for _, msg in got['odom']])
    assert np.abs(trace.road).max() > 0.0 and np.ptp(heave) > 1e-3


@pytest.mark.parametrize('layout', ['full', 'half_pitch', 'half_roll', 'quarter'])
def test_the_ground_truth_of_any_layout_follows_its_state(ros_env, layout):
    """In one process: a random state of each layout through the node's own serialisation."""
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message

    from ride7dof_ros.ros.node import SimNode

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = SimNode(context=context, parameter_overrides=[
            Parameter('vehicle.layout', value=layout), Parameter('noise', value=False),
            *(Parameter(f'ground_truth.{n}', value=True)
              for n in ('odom', 'joint_states', 'tire_loads'))])
        stepper = node._prepare_run().stepper
        p = node.config.vehicle
        body = p.layout_spec.body
        nb, nc = len(body), len(p.corners)
        rng = np.random.default_rng(7)
        stepper.road = rng.uniform(-0.02, 0.02, nc)
        stepper.road_rate = rng.uniform(-0.1, 0.1, nc)
        frames = {}
        for name, x in (('zero', np.zeros(2 * (nb + nc))),
                        ('state', rng.uniform(-0.01, 0.01, 2 * (nb + nc)))):
            stepper.x = x
            frames[name] = node._truth_frames(1_798_000_000_123_456_789, stepper)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    odom, joints, loads = (deserialize_message(data, msg_type) for (_, data), msg_type in
                           zip(frames['state'], (Odometry, JointState, Float64MultiArray)))
    zero_loads = deserialize_message(frames['zero'][2][1], Float64MultiArray)
    q = dict(zip(body, x[:nb]))
    dq = dict(zip(body, x[nb + nc:2 * nb + nc]))
    z_u, dz_u = x[nb:nb + nc], x[2 * nb + nc:]
    # z_s = z_b + y phi - x theta at the layout's corners (INTERFACE.md), a missing coordinate 0
    zs = q['z_b'] + p.corner_y * q.get('phi', 0.0) - p.corner_x * q.get('theta', 0.0)
    dzs = dq['z_b'] + p.corner_y * dq.get('phi', 0.0) - p.corner_x * dq.get('theta', 0.0)
    assert (odom.header.stamp.sec, odom.header.stamp.nanosec) == (1_798_000_000, 123_456_789)
    assert odom.pose.pose.position.z == q['z_b']
    np.testing.assert_allclose([odom.pose.pose.orientation.x, odom.pose.pose.orientation.y,
                                odom.pose.pose.orientation.z, odom.pose.pose.orientation.w],
                               orientation_quaternion(q.get('phi', 0.0), q.get('theta', 0.0)),
                               atol=1e-15)
    assert odom.twist.twist.angular.x == dq.get('phi', 0.0)
    assert list(joints.name) == [f'suspension_{c}' for c in p.corners]
    np.testing.assert_allclose(joints.position, z_u - zs, rtol=0, atol=1e-15)
    np.testing.assert_allclose(joints.velocity, dz_u - dzs, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.array(loads.data) - np.array(zero_loads.data),
                               -p.kt * z_u - p.ct * dz_u, rtol=1e-12, atol=1e-9)
