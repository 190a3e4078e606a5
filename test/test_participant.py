# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The simulator's Fast DDS profile: its participant does not hear its own publications.

:func:`~ride7dof_ros.ros.participant.use_node_profile` is checked on environments it is given,
and its effect on the real Fast DDS of the ROS wheels: a child process publishes on a topic that
the same node also subscribes to, and a second process subscribes too.
"""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from ride7dof_ros.ros.participant import PROFILES_VARIABLE, node_profile, use_node_profile

#: Publishes 20 messages on one topic that its own node also subscribes to, with a second
#: process's subscriber matched; prints how many each subscription received.
CHILD = """
import json, subprocess, sys, time
import rclpy
from std_msgs.msg import Int32
from ride7dof_ros.ros.participant import use_node_profile
if sys.argv[1] == 'listen':
    rclpy.init()
    node = rclpy.create_node('listener')
    got = []
    node.create_subscription(Int32, 'probe', got.append, 100)
    end = time.monotonic() + 15.0
    print('ready', flush=True)
    while time.monotonic() < end and len(got) < 20:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(len(got), flush=True)
    raise SystemExit(0)
if sys.argv[1] == 'profile':
    use_node_profile()
rclpy.init()
node = rclpy.create_node('talker')
own = []
node.create_subscription(Int32, 'probe', own.append, 100)
pub = node.create_publisher(Int32, 'probe', 100)
listener = subprocess.Popen([sys.executable, '-c', sys.argv[2], 'listen'],
                            stdout=subprocess.PIPE, text=True)
assert listener.stdout.readline().strip() == 'ready'
end = time.monotonic() + 15.0
matched = 1 if sys.argv[1] == 'profile' else 2  # without the profile its own one counts
while pub.get_subscription_count() < matched and time.monotonic() < end:
    time.sleep(0.02)
for i in range(20):
    pub.publish(Int32(data=i))
end = time.monotonic() + 1.0
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
other = int(listener.stdout.readline())
print(json.dumps({'own': len(own), 'other': other}))
"""


def test_the_profile_is_a_fast_dds_profile_that_ignores_local_endpoints():
    root = ET.parse(node_profile()).getroot()
    namespace = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
    participant = root.find(f'{namespace}participant')
    assert participant is not None and participant.get('is_default_profile') == 'true'
    properties = {p.findtext(f'{namespace}name'): p.findtext(f'{namespace}value')
                  for p in participant.iter(f'{namespace}property')}
    assert properties == {'fastdds.ignore_local_endpoints': 'true'}


def test_a_users_profile_or_another_rmw_is_left_alone(tmp_path):
    environ = {}
    assert 'ignores its own endpoints' in use_node_profile(environ, tmp_path)
    assert environ[PROFILES_VARIABLE] == str(node_profile())
    mine = {PROFILES_VARIABLE: '/etc/my_profile.xml'}
    assert "user's" in use_node_profile(mine, tmp_path)
    assert mine == {PROFILES_VARIABLE: '/etc/my_profile.xml'}
    cyclone = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    assert 'rmw_cyclonedds_cpp' in use_node_profile(cyclone, tmp_path)
    assert PROFILES_VARIABLE not in cyclone
    (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<profiles/>')
    here = {}
    assert "user's" in use_node_profile(here, tmp_path) and here == {}


@pytest.mark.parametrize('profile', [True, False], ids=['profile', 'default'])
def test_with_the_profile_the_process_no_longer_hears_itself(profile, ros_env, tmp_path):
    ros_env.pop(PROFILES_VARIABLE, None)
    result = subprocess.run(
        [sys.executable, '-c', CHILD, 'profile' if profile else 'default', CHILD],
        env=ros_env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    counts = json.loads(result.stdout.strip().splitlines()[-1])
    # The other process hears every message either way; the publisher's own node only
    # without the profile.
    assert counts == {'own': 0 if profile else 20, 'other': 20}
