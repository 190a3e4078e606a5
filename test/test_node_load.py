# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The simulator node under load (issue 10): input floods, per-sensor rates, real-time priority.

Each test runs the real node (``python -m ride7dof_ros.ros.node``) with its recorder, in an
isolated ROS domain (``ros_env``), and judges it from the recording it wrote:

* a 5 kHz flood of bad input messages from another process (``bench/fuzz_load.py flood``,
  paced with ``time.sleep``): every message is accounted for on ``/diagnostics`` (rejected by
  reason or dropped: one publisher per topic, so the sequence-number count is exact), every
  sample the node published is in the recording, and the node's skipped steps are all that is
  missing; with ``RIDE7DOF_STRICT_TIMING=1`` (``.ci/run``, which runs the timing tests alone on
  its quiet machine) no step may be skipped and no sample be missing;
* sensor groups at their own rates: stamps on the integration grid, read back by
  ``read_recording`` with NaN between a slower group's samples, and every recorded value equal
  to what the offline model gives for the recorded inputs;
* ``realtime_priority``: the node says whether the system permits it and runs either way.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')

from test_node import FLAT, NO_SKIP, Node  # noqa: E402

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
STRICT = os.environ.get('RIDE7DOF_STRICT_TIMING') == '1'
CORNERS = ('fl', 'fr', 'rl', 'rr')


def recorded(bag: Path) -> tuple[dict[str, int], dict[str, str]]:
    """Return the messages per topic of a recording and its last /diagnostics key/values."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    last: dict[str, str] = {}
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == '/diagnostics':
                last = {kv.key: kv.value for status in msg.status for kv in status.values}
    return counts, last


@pytest.mark.slow
def test_a_5khz_flood_of_bad_inputs_loses_no_sample_and_every_message_is_counted(
        ros_env, tmp_path):
    scenario = tmp_path / 'flat.yaml'
    scenario.write_text(FLAT)
    out = tmp_path / 'rec'
    duration = 8.0
    node = Node(ros_env, tmp_path, f'scenario:={scenario}', 'noise:=false',
                f'duration:={duration}', f'record_path:={out}', 'record_diagnostics:=true',
                'diagnostics_period:=0.5', 'warn_period:=1.0')
    flood = subprocess.Popen(
        [sys.executable, str(ROOT / 'bench' / 'fuzz_load.py'), 'flood', '--rate', '5000',
         '--pacing', 'sleep', '--seconds', '4', '--subscribers', '1', '--delay', '1.0'],
        env=ros_env, stdout=subprocess.PIPE, text=True)
    try:
        sent = json.loads(flood.communicate(timeout=90)[0].strip().splitlines()[-1])
        running = node.proc.poll() is None
        assert node.wait(90) == 0, node.stderr()
    finally:
        flood.kill()
        node.stop()
    assert running, 'the node ended before the flood: raise its duration'
    log = node.stderr() + node.out.read_text()
    assert 'Traceback' not in log, log[-3000:]
    print(f'\nflood: {sent["sent"]} messages at {sent["rate_hz"]:.0f} /s')
    assert sent['rate_hz'] > 4000
    counts, diag = recorded(out)
    steps, skipped = int(diag['steps']), int(diag['skipped_steps'])
    assert steps == int(round(duration * 1000)) + 1, diag
    # Every message of the flood is accounted for: rejected (NaN or 3 values) or dropped. (It
    # starts 1 s after the node subscribed, once the loop runs: a publisher's
    # messages before the first one the node takes are not counted, see SequenceGaps.)
    for topic, n in sent['by_topic'].items():
        rejected = int(diag[f'{topic}.nan']) + int(diag[f'{topic}.wrong_length'])
        dropped = int(diag[f'{topic}.dropped'])
        print(f'{topic}: sent {n}, rejected {rejected}, dropped {dropped}, accepted '
              f'{diag[f"{topic}.accepted"]}')
        assert int(diag[f'{topic}.accepted']) == 0
        assert rejected + dropped == n, (topic, rejected, dropped, n)
    # Every published sample of every sensor topic is in the recording.
    sensors = ['/imu/body'] + [f'/accel/{part}/{c}' for part in ('sprung', 'unsprung')
                               for c in CORNERS]
    missing = {topic: steps - counts.get(topic, 0) for topic in sensors}
    print(f'skipped {skipped}, late {diag["late_steps"]} of {steps} steps; missing from the '
          f'recording {missing}; node cpu {diag["cpu_percent"]} %; load average '
          f'{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores')
    assert all(value == skipped for value in missing.values()), (missing, skipped)
    assert f'recorder: closed {out}' in log
    if STRICT:
        assert skipped == 0 and not any(missing.values()), (skipped, missing)


def test_sensor_groups_publish_at_their_own_rates_on_the_integration_grid(ros_env, tmp_path):
    from ride7dof_ros.core.simulation import replay
    from ride7dof_ros.io.recording import read_recording

    out = tmp_path / 'rec'
    node = Node(ros_env, tmp_path, 'scenario:=step', 'noise:=false', 'rate_hz:=1000',
                'imu_rate_hz:=200', 'unsprung_rate_hz:=500', 'duration:=1.5',
                f'record_path:={out}', NO_SKIP)
    try:
        assert node.wait(90) == 0, node.stderr()
    finally:
        node.stop()
    assert 'publishing imu at 200 Hz, sprung at 1000 Hz, unsprung at 500 Hz' in node.stderr()
    counts, _ = recorded(out)
    assert counts['/imu/body'] == 301  # steps 0, 5, ..., 1500
    assert all(counts[f'/accel/sprung/{c}'] == 1501 for c in CORNERS)
    assert all(counts[f'/accel/unsprung/{c}'] == 751 for c in CORNERS)
    assert counts['/applied/road_heights'] == 1501  # the applied inputs, every step
    assert '/road/wheel_heights' not in counts  # nobody sent a road
    trace = read_recording(out)
    assert trace.meta['sample_every'] == {'/imu/body': 5, **{f'/accel/unsprung/{c}': 2
                                                             for c in CORNERS}}
    assert len(trace.time) == 1501 and not trace.meta['gaps'] and not trace.meta['missing']
    np.testing.assert_allclose(np.diff(trace.time), 0.001, atol=1e-9)
    index = np.arange(len(trace.time))
    for name, every in (('imu_az', 5), ('imu_wy', 5), ('sprung_fl', 1), ('unsprung_rr', 2)):
        values = trace.channels[name]
        np.testing.assert_array_equal(np.isfinite(values), index % every == 0, err_msg=name)
    # The values are the model's at those stamps: replaying the recorded inputs gives them back.
    again = replay(trace)
    assert np.abs(trace.road).max() > 0.0
    for name, values in trace.channels.items():
        keep = np.isfinite(values)
        np.testing.assert_allclose(again.channels[name][keep], values[keep], rtol=0, atol=1e-9,
                                   err_msg=name)


def test_realtime_priority_is_taken_where_permitted_and_said_either_way(ros_env, tmp_path):
    node = Node(ros_env, tmp_path, 'scenario:=step', 'duration:=0.3', 'realtime_priority:=10')
    try:
        assert node.wait(60) == 0, node.stderr()
    finally:
        node.stop()
    err = node.stderr()
    granted = 'the loop thread runs with SCHED_FIFO priority 10' in err
    refused = 'realtime_priority 10: this system does not permit SCHED_FIFO' in err
    print(f'\nSCHED_FIFO {"granted" if granted else "refused"}')
    assert granted != refused, err
