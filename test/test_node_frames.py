# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The node's frames: the URDF of every layout, and the TF chain of a recording against the model.

The URDF files under ``urdf/`` must be what :func:`ride7dof_ros.ros.frames.urdf` writes for each
layout's nominal vehicle, parse as XML, and name the joints and frames the node uses. A recorded
run (ground truth and displacement sensors on, noise off, a road that rolls and pitches the
body) is read back with the independent ``mcap`` reader and its ROS 2 decoder: ``/tf_static``
places every sensor frame at the layout's offsets, and composing ``/tf`` (``odom`` ->
``base_link`` -> ``wheel_<c>``) with it puts each body accelerometer at the body corner height
and each wheel accelerometer at the wheel height that the displacement sensors (the model's
states, exactly) give, up to the second-order terms that the linear model leaves out.
"""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from ride7dof_ros.core.layout import LAYOUT_NAMES
from ride7dof_ros.core.sensors import SensorLayout, default_channels
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.io import topics
from ride7dof_ros.ros import frames

ROOT = Path(__file__).resolve().parents[1]
#: A bump under the left wheels (roll and pitch) and an actuator pulse at the front left.
SCENARIO = ('name: left_bump_pulse\nspeed: 5.556\nduration: 2.0\n'
            'road: {type: bump, height: 0.075, length: 0.4, ramp: 0.02, start: 5.556, '
            'tracks: left}\nactuator:\n  - {corner: fl, start: 0.3, duration: 0.3, '
            'force: 800.0}\n')


@pytest.mark.parametrize('layout', LAYOUT_NAMES)
def test_the_urdf_of_each_layout_names_its_joints_and_sensor_frames(layout):
    params = VehicleParams.nominal(layout)
    text = (ROOT / 'urdf' / f'ride7dof_{layout}.urdf').read_text()
    assert text == frames.urdf(params), 'regenerate urdf/ with ride7dof_ros.ros.frames.urdf'
    robot = ET.fromstring(text)
    links = {link.get('name') for link in robot.iter('link')}
    joints = {joint.get('name'): joint for joint in robot.iter('joint')}
    prismatic = [name for name, j in joints.items() if j.get('type') == 'prismatic']
    # the joints of joint_states, one per corner, along the body's z axis at the corner points
    assert prismatic == [topics.suspension_joint(c) for c in params.corners]
    for corner, x, y in zip(params.corners, params.corner_x, params.corner_y):
        joint = joints[topics.suspension_joint(corner)]
        assert joint.find('parent').get('link') == 'base_link'
        assert joint.find('child').get('link') == frames.wheel_link(corner)
        assert joint.find('axis').get('xyz') == '0 0 1'
        xyz = [float(v) for v in joint.find('origin').get('xyz').split()]
        assert xyz == pytest.approx([x, y, -frames.WHEEL_DROP], abs=1e-12)
    # every frame the node stamps a sensor message with hangs off the tree
    stamped = {frame for _, _, frame, _ in topics.sensor_topics(layout, default_channels(layout))
               if frame}
    assert stamped and stamped <= links
    parents = {j.find('child').get('link'): j.find('parent').get('link')
               for j in joints.values()}
    for frame in stamped:
        while frame != 'base_link':
            frame = parents[frame]
    assert ('imu_link' in links) == (layout != 'quarter')
    assert "glob('urdf/*.urdf')" in (ROOT / 'setup.py').read_text()  # installed under share/


def _decoded(folder: Path, wanted: set[str]) -> dict[str, list]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    got: dict[str, list] = {}
    (path,) = folder.glob('*.mcap')
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=sorted(wanted)):
            got.setdefault(channel.topic, []).append((message.log_time, decoded))
    return got


def _stamp(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _rotation(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _foxglove_paths() -> list[str]:
    """Return every topic and message path that config/foxglove_layout.json names."""
    layout = json.loads((ROOT / 'config' / 'foxglove_layout.json').read_text())
    paths = []
    for panel, config in layout['configById'].items():
        paths += [p['value'] for p in config.get('paths', ())]
        if 'topicPath' in config:
            paths.append(config['topicPath'])
        paths += list(config.get('topics', {}))
        if panel.startswith('3D!'):
            urdf = config['layers']['urdf']['url']
            assert urdf.startswith('package://ride7dof_ros/urdf/')
            assert (ROOT / 'urdf' / urdf.rsplit('/', 1)[1]).is_file()
    # every panel named in the layout tree has its configuration
    tree = json.dumps(layout['layout'])
    assert set(re.findall(r'"([A-Za-z0-9]+![a-z_]+)"', tree)) == set(layout['configById'])
    return paths


def _field(message, path: str):
    """Return the field ``a.b[2].c`` of a decoded message."""
    for name, index in re.findall(r'\.?([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?', path):
        message = getattr(message, name)
        if index:
            message = message[int(index)]
    return message


@pytest.mark.ros
def test_the_recorded_tf_chain_follows_the_models_states(ros_env, tmp_path):
    """And every topic and field path of the Foxglove layout is in the same recording."""
    pytest.importorskip('rclpy')
    from test_node import NO_SKIP, Node

    out, scenario = tmp_path / 'rec', tmp_path / 'scenario.yaml'
    scenario.write_text(SCENARIO)
    node = Node(ros_env, tmp_path, f'scenario:={scenario}', 'noise:=false', 'rate_hz:=200',
                'duration:=2.0', f'record_path:={out}', 'sensors.displacement:=true',
                'ground_truth.odom:=true', 'ground_truth.joint_states:=true',
                'ground_truth.tire_loads:=true', NO_SKIP)
    try:
        assert node.wait(90) == 0, node.stderr()
    finally:
        node.stop()
    paths = _foxglove_paths()
    wanted = {path.split('.', 1)[0] for path in paths}
    got = _decoded(out, wanted | {'/tf', '/tf_static', '/odom', '/joint_states',
                                  '/displacement/sprung', '/displacement/unsprung'})
    assert wanted <= set(got), wanted - set(got)
    for path in paths:
        topic, _, field = path.partition('.')
        if field:
            value = _field(got[topic][-1][1], field)
            assert value is not None, path
    p, corners = VehicleParams(), ('fl', 'fr', 'rl', 'rr')
    # /tf_static: once, every sensor frame at the layout's offsets
    (static,) = [msg for _, msg in got['/tf_static']]
    fixed = {t.child_frame_id: (t.header.frame_id, t.transform.translation)
             for t in static.transforms}
    sprung = SensorLayout().sprung_array(p)
    assert fixed['imu_link'][0] == 'base_link'
    for i, c in enumerate(corners):
        parent, xyz = fixed[f'accel_sprung_{c}']
        assert parent == 'base_link' and [xyz.x, xyz.y, xyz.z] == pytest.approx(sprung[i])
        parent, xyz = fixed[f'accel_unsprung_{c}']
        assert parent == f'wheel_{c}' and (xyz.x, xyz.y, xyz.z) == (0.0, 0.0, 0.0)
    body, wheels = {}, {}
    for log_ns, msg in got['/tf']:
        for t in msg.transforms:
            assert log_ns - _stamp(t.header) in (0, 1)  # logged at its sample's stamp
            target = body if t.child_frame_id == 'base_link' else wheels
            target.setdefault(_stamp(t.header), {})[t.child_frame_id] = t
    odom = {_stamp(m.header): m for _, m in got['/odom']}
    joints = {_stamp(m.header): m for _, m in got['/joint_states']}
    zs = {_stamp(m.header): np.array(m.position) for _, m in got['/displacement/sprung']}
    zu = {_stamp(m.header): np.array(m.position) for _, m in got['/displacement/unsprung']}
    assert set(body) == set(odom) == set(wheels) == set(joints) == set(zs)
    assert len(body) == 401
    rolled = pitched = 0.0
    for stamp, tf in body.items():
        t = tf['base_link']
        assert t.header.frame_id == 'odom'
        pose = odom[stamp].pose.pose
        assert t.transform.translation.z == pose.position.z
        assert t.transform.rotation.w == pose.orientation.w
        rot, origin = _rotation(t.transform.rotation), np.array(
            [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z])
        angles = np.arctan2(rot[2, 1], rot[2, 2]), -np.arcsin(rot[2, 0])
        rolled, pitched = max(rolled, abs(angles[0])), max(pitched, abs(angles[1]))
        for i, c in enumerate(corners):
            wheel = wheels[stamp][f'wheel_{c}'].transform.translation
            assert wheel.z == -frames.WHEEL_DROP + joints[stamp].position[i]
            reach = abs(p.corner_x[i]) + abs(p.corner_y[i]) + frames.WHEEL_DROP + 0.1
            second_order = 0.5 * (angles[0] ** 2 + angles[1] ** 2) * reach + 1e-12
            corner = origin + rot @ sprung[i]
            assert abs(corner[2] - zs[stamp][i]) <= second_order, (stamp, c)
            hub = origin + rot @ np.array([wheel.x, wheel.y, wheel.z])
            assert abs(hub[2] + frames.WHEEL_DROP - zu[stamp][i]) <= second_order, (stamp, c)
    assert rolled > 1e-3 and pitched > 1e-4  # the left bump rolled and pitched the body


def _table(text: str, header: str) -> dict[str, list[str]]:
    """Return the rows of the markdown table under ``header``: each topic its other cells."""
    lines = text[text.index(header):].splitlines()[2:]
    rows = {}
    for line in lines:
        if not line.startswith('|'):
            break
        cells = [cell.strip() for cell in line.strip('|').split('|')]
        for name in re.findall(r'`([^`]+)`', cells[0]):
            rows[name] = cells[1:]
    return rows


def test_the_topic_tables_name_every_topic_with_its_type():
    def generic(topic: str) -> str:
        return re.sub(r'/(fl|fr|rl|rr)$', '/<c>', topic)

    expected = {generic(t): msgtype for t, msgtype in topics.recording_types('full').items()}
    expected.update({generic(t): msgtype for t, msgtype in topics.GROUND_TRUTH_TYPES.items()})
    expected.update({topics.DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
                     topics.CLOCK: 'rosgraph_msgs/msg/Clock', frames.TF: frames.TF_TYPE,
                     frames.TF_STATIC: frames.TF_TYPE})
    readme = _table((ROOT / 'README.md').read_text(), '| topic | type | frame | QoS | rate |')
    assert set(readme) == set(expected)
    for topic, msgtype in expected.items():
        assert readme[topic][0] == f'`{msgtype}`', topic
    node = (ROOT / 'docs' / 'node.md').read_text()
    assert set(_table(node, '| topic | frame | QoS | rate |')) == set(expected)
    assert set(_table(node, '| topic | type | direction | content |')) == set(expected)
