# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The node in the reduced layouts: a quarter car and a half-pitch car, driven over DDS.

The node runs as its own process (``test_node.Node``) with ``vehicle.layout`` set, the quarter
car from the rig's params file ``config/ride7dof_rig_quarter.yaml``. These tests check from the
ROS graph that it publishes only the topics of its layout's corners, that its inputs take one
value per corner (other lengths are rejected and counted), and that its recording, read back by
``read_recording``, is of that layout and equals the offline model replayed on the recorded
inputs (noise off).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from test_node import NO_SKIP, Node, diagnostics_values, publish_for  # noqa: E402
from test_node import peer  # noqa: E402, F401 - the fixture

from ride7dof_ros.core.layout import LAYOUTS  # noqa: E402
from ride7dof_ros.core.simulation import replay  # noqa: E402
from ride7dof_ros.core.vehicle import VehicleParams  # noqa: E402
from ride7dof_ros.io import topics  # noqa: E402
from ride7dof_ros.io.recording import read_recording  # noqa: E402

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
RIG_PARAMS = ROOT / 'config' / 'ride7dof_rig_quarter.yaml'
RIG_VEHICLE = ROOT / 'config' / 'rig_quarter.yaml'

#: Per layout: node arguments, the vehicle they describe, a valid force command.
CASES = {
    'quarter': ((), VehicleParams.from_yaml(RIG_VEHICLE), [20.0]),
    'half_pitch': (('vehicle.layout:=half_pitch', 'vehicle.ct_front:=150.0',
                    'vehicle.mass:=700.0'),
                   VehicleParams.nominal('half_pitch').with_changes(ct_front=150.0, mass=700.0),
                   [300.0, -200.0]),
}


def _node_topics(peer_node, name: str = 'ride7dof_sim') -> set[str]:
    """Return the topics that node ``name`` publishes, from the ROS graph (relative names)."""
    out = set()
    for topic, _ in peer_node.get_topic_names_and_types():
        if any(info.node_name == name for info in peer_node.get_publishers_info_by_topic(topic)):
            out.add(topics.relative(topic))
    return out


def _expected_sensor_topics(layout: str) -> set[str]:
    corners = LAYOUTS[layout].corners
    out = {f'accel/{part}/{c}' for part in ('sprung', 'unsprung') for c in corners}
    out |= {topics.DISP_SPRUNG, topics.DISP_UNSPRUNG, topics.TRAVEL}
    return out | ({topics.IMU} if layout != 'quarter' else set())


@pytest.mark.slow
@pytest.mark.parametrize('layout', list(CASES))
def test_the_node_publishes_its_layout_and_records_what_replays_offline(
        ros_env, tmp_path, peer, layout):  # noqa: F811 - the fixture
    args, params, force = CASES[layout]
    n = len(force)
    out = tmp_path / 'rec'
    first = 'imu/body' if layout != 'quarter' else f'accel/sprung/{params.corners[0]}'
    peer.collect(Imu, first)
    peer.collect(JointState, topics.TRAVEL)
    peer.collect(DiagnosticArray, '/diagnostics', depth=100)
    pub = peer.node.create_publisher(Float64MultiArray, 'actuator/forces', 10)
    node = Node(ros_env, tmp_path, *args, 'scenario:=step', 'noise:=false', 'rate_hz:=200',
                'duration:=4.0', f'record_path:={out}', 'sensors.displacement:=true',
                'diagnostics_period:=0.5', NO_SKIP,
                params_file=RIG_PARAMS if layout == 'quarter' else None)
    try:
        peer.wait_for(first, 20, timeout=30.0)
        # The inputs first, while the node surely runs (a busy machine may take seconds to
        # announce the graph below; the node's 4 s leave room for both).
        publish_for(pub, force, 0.3)
        # then n + 2 values, a wrong length for this layout (refused by the node, counted by
        # read_recording, which takes the forces from applied/actuator_forces)
        for _ in range(5):
            pub.publish(Float64MultiArray(data=[1.0, 0.0, 0.0, 0.0][:n + 2]))
            time.sleep(0.01)
        expected = _expected_sensor_topics(layout)
        end = time.monotonic() + 3.0  # discovery may still be announcing the last publishers
        published = _node_topics(peer.node)
        while not expected <= published and time.monotonic() < end:
            time.sleep(0.1)
            published = _node_topics(peer.node)
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    # Only the layout's sensor topics, with the inputs the node applied.
    sensors = {t for t in published if t.startswith(('imu/', 'accel/', 'displacement/',
                                                     'suspension/'))}
    assert sensors == expected, published
    assert {topics.APPLIED_ROAD, topics.APPLIED_FORCES, topics.SPEED} <= published
    assert not {topics.ROAD, topics.FORCES} & published  # it only subscribes to its inputs
    joints = peer.got(topics.TRAVEL)
    assert list(joints[-1].name) == [f'travel_{c}' for c in params.corners]
    values = diagnostics_values(peer.wait_for('/diagnostics'))
    assert values['actuator/forces.wrong_length'] == '5'
    assert int(values['actuator/forces.accepted']) > 0
    log = node.stderr() + node.out.read_text()
    assert f'{n + 2} values, expected {n} (corner order {", ".join(params.corners)})' in log
    # The recording is of the layout and holds every sample; the offline model replayed on
    # its inputs gives back every channel.
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['custom_data']['ride7dof.layout'] == layout  # as write_recording stores it
    trace = read_recording(out)
    assert trace.layout == layout
    assert set(trace.channels) == {name for name in replay(trace, params).channels}
    assert len(trace.time) == 801
    assert trace.road.shape == (801, n) and np.abs(trace.road).max() == pytest.approx(0.02)
    assert trace.forces.shape == (801, n)
    np.testing.assert_array_equal(trace.forces[np.abs(trace.forces).sum(axis=1) > 0][0], force)
    again = replay(trace, params)
    for name, recorded in trace.channels.items():
        scale = max(1.0, float(np.abs(recorded).max()))
        np.testing.assert_allclose(again.channels[name], recorded, rtol=0, atol=1e-9 * scale,
                                   err_msg=name)
    # The model moved: a displacement channel is not zero throughout.
    assert np.abs(trace.channels[f'travel_{params.corners[0]}']).max() > 1e-4


@pytest.mark.slow
def test_a_quarter_car_that_leaves_its_range_is_reset_and_goes_on(ros_env, tmp_path,
                                                                  peer):  # noqa: F811
    flat = tmp_path / 'flat.yaml'
    flat.write_text('name: flat\nspeed: 0.0\nduration: 1.0\nroad: {type: flat}\n')
    peer.collect(Imu, 'accel/unsprung/q')
    peer.collect(DiagnosticArray, '/diagnostics', depth=100)
    pub = peer.node.create_publisher(Float64MultiArray, 'actuator/forces', 10)
    # 90 kN on the 2.45 kg body plate: far beyond the rig's range of wheel travel
    node = Node(ros_env, tmp_path, f'scenario:={flat}', 'rate_hz:=200', 'duration:=2.5',
                'max_force:=1e5', 'diagnostics_period:=0.5', 'wait_for_subscribers:=10.0',
                NO_SKIP, params_file=RIG_PARAMS)
    try:
        peer.wait_for('accel/unsprung/q', 20)
        publish_for(pub, [9.0e4], 0.3)
        assert node.wait() == 0, node.stderr()
    finally:
        node.stop()
    peer.settle()
    values = diagnostics_values(peer.wait_for('/diagnostics'))
    assert int(values['divergences']) > 0
    assert values['limits'].startswith('heave ') and 'wheel travel q ' in values['limits']
    assert 'wheel travel q' in node.stderr() + node.out.read_text()
    readings = [m.linear_acceleration.z for m in peer.got('accel/unsprung/q')]
    assert len(readings) > 400 and all(np.isfinite(readings))


@pytest.mark.parametrize('names', [('travel_q',), ('disp_sprung_f', 'disp_sprung_r'),
                                   tuple(f'travel_{c}' for c in ('fl', 'fr', 'rl', 'rr'))])
def test_joint_state_bytes_decode_with_an_independent_deserialiser(names):
    from ride7dof_ros.io.recording import TYPESTORE
    from ride7dof_ros.ros.node import JointBytes

    template = JointBytes(names)
    values = [0.25 * (i + 1) - 1e-3 for i in range(len(names))]
    raw = template.joints(1_765_000_123, 456_000_789, values)
    msg = TYPESTORE.deserialize_cdr(raw, topics.JOINT_TYPE)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_765_000_123, 456_000_789)
    assert list(msg.name) == list(names) and msg.header.frame_id == ''
    assert msg.position.tolist() == values
    assert len(msg.velocity) == 0 and len(msg.effort) == 0
