# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The simulator node under bad input and load (issue 4): fuzzed inputs from another process.

Three processes per test, in an isolated ROS domain (``ros_env``): the node at 1 kHz
(``python -m ride7dof_ros.ros.node``), the fuzzer (``test/fuzz_publisher.py``, seeded), and this
test process, which watches every sensor topic and ``/diagnostics`` through raw subscriptions
that a thread of its own polls (:class:`Monitor`), so that no executor has to keep up with
9 kHz of samples. What the node must do, checked here:

* keep its rate: every step is published or counted as skipped on ``/diagnostics``, every
  published sample reaches this process on ``imu/body`` (the node waited for it) stamped on
  the 1 ms grid, the other sensor topics carry the same samples; the wall-clock rate, from the
  DDS source timestamps of the samples (robust to this process's own delays) and from
  ``/diagnostics``, is printed, and asserted (no skipped step, within 1 % of nominal) only with
  ``RIDE7DOF_STRICT_TIMING=1``: on this shared 2-core machine the node skips steps even
  without inputs when other processes take the CPU;
* never raise: exit code 0 at the end of its ``duration``, no ``Traceback`` on stderr;
* never publish NaN or Inf on any sensor topic (every sample decoded);
* count each rejection by reason on ``/diagnostics``: the node's inputs are reliable
  subscriptions (keep last 500), so every message the fuzzer sent at a sustainable pace and saw
  acknowledged must be counted under the reason the fuzzer computed independently (bytes that
  do not decode under ``undecodable``) or, when the loop was held back longer than its queue
  lasts, as dropped (``<topic>.dropped``, from the publishers' sequence numbers); no reason may
  count more than was sent, and with ``RIDE7DOF_STRICT_TIMING=1`` nothing paced may be dropped;
* log a throttled warning that names the topic and the reason: one at least for each topic and
  reason counted, never two for the same topic and reason closer than ``warn_period``.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import threading
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from waiting import until_quiet  # noqa: E402

from ride7dof_ros.ros.node import INPUT_DEPTH as QUEUE_DEPTH  # noqa: E402

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
RATE = 1000.0
PERIOD_NS = 1_000_000
SENSORS = ('imu/body',) + tuple(f'accel/{part}/{c}' for part in ('sprung', 'unsprung')
                                for c in ('fl', 'fr', 'rl', 'rr'))
INPUTS = ('road/wheel_heights', 'actuator/forces')
REASONS = ('empty', 'wrong_length', 'nan', 'inf', 'too_large', 'undecodable')
MAX_ROAD = 0.5
MAX_FORCE = 20000.0
WARN_PERIOD = 1.0
FLAT = 'name: flat\nspeed: 0.0\nduration: 1.0\nroad: {type: flat}\n'
WARNING = re.compile(r'\[WARN\] \[(\d+\.\d+)\] \[[^\]]*\]: rejected a message on (\S+): '
                     r'(\w+):.*?(?:\((\d+) more since the last warning\))?$')


class Monitor:
    """Raw subscriptions on every sensor topic and /diagnostics, polled by a thread."""

    def __init__(self, env: dict) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('ride7dof_fuzz_monitor', context=self.context)
        qos = QoSProfile(depth=20000, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.subs = [(topic, Imu, True, self.node.create_subscription(
            Imu, topic, _unused, qos, raw=True)) for topic in SENSORS]
        self.subs.append(('/diagnostics', DiagnosticArray, False, self.node.create_subscription(
            DiagnosticArray, '/diagnostics', _unused, 100)))
        self.messages: dict[str, list] = defaultdict(list)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        while not self._stop.is_set():
            for topic, msg_type, raw, sub in self.subs:
                while True:
                    with sub.handle:
                        taken = sub.handle.take_message(msg_type, raw)
                    if taken is None:
                        break
                    self.messages[topic].append(taken)
            time.sleep(0.002)

    def count(self, topic: str) -> int:
        return len(self.messages[topic])

    def wait_for(self, topic: str, count: int, timeout: float) -> None:
        end = time.monotonic() + timeout
        while self.count(topic) < count:
            assert time.monotonic() < end, f'fewer than {count} messages on {topic}'
            time.sleep(0.02)

    def wait_quiet(self, quiet: float = 0.3, timeout: float = 10.0) -> None:
        """Wait until nothing arrived for ``quiet`` s."""
        until_quiet(lambda: sum(len(v) for v in self.messages.values()), quiet, timeout)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _unused(msg) -> None:  # pragma: no cover - the subscriptions are polled, never spun
    pass


@pytest.fixture
def monitor(ros_env, monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', ros_env['ROS_AUTOMATIC_DISCOVERY_RANGE'])
    mon = Monitor(ros_env)
    yield mon
    mon.close()


def start(args: list[str], env: dict, out: Path, err: Path, **kwargs) -> subprocess.Popen:
    with open(out, 'w') as fout, open(err, 'w') as ferr:
        return subprocess.Popen(args, env=env, stdout=kwargs.pop('stdout', fout), stderr=ferr,
                                **kwargs)


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=10)


def read_line(proc: subprocess.Popen, timeout: float) -> str:
    """Return the next line of ``proc``'s stdout, waiting at most ``timeout`` s."""
    box: list[str] = []
    reader = threading.Thread(target=lambda: box.append(proc.stdout.readline()), daemon=True)
    reader.start()
    reader.join(timeout)
    return box[0].strip() if box else ''


def diagnostics(reports: list) -> list[dict[str, str]]:
    """Return the key/values of every report, its statuses merged, and its ``_stamp`` (s)."""
    out = []
    for msg, _ in reports:
        values = {'_stamp': msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9}
        for status in msg.status:
            values.update({kv.key: kv.value for kv in status.values})
        out.append(values)
    return out


def run_fuzz(ros_env, tmp_path, monitor, duration: float, phases: str,
             *extra: str) -> dict:
    """Run the node for ``duration`` s while the fuzzer runs ``phases``; return the evidence."""
    scenario = tmp_path / 'flat.yaml'
    scenario.write_text(FLAT)
    summary = tmp_path / 'fuzz.json'
    node = start([sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args',
                  '-p', f'scenario:={scenario}', '-p', 'rate_hz:=1000', '-p', 'noise:=false',
                  '-p', f'duration:={duration}', '-p', 'diagnostics_period:=0.5',
                  '-p', f'max_road_height:={MAX_ROAD}', '-p', f'max_force:={MAX_FORCE}',
                  '-p', f'warn_period:={WARN_PERIOD}', '-p', 'wait_for_subscribers:=20.0'],
                 ros_env, tmp_path / 'node.out', tmp_path / 'node.err')
    fuzzer = start([sys.executable, str(HERE / 'fuzz_publisher.py'), '--out', str(summary),
                    '--domain-id', ros_env['ROS_DOMAIN_ID'], '--phases', phases,
                    '--max-road-height', str(MAX_ROAD), '--max-force', str(MAX_FORCE),
                    *extra], ros_env, tmp_path / 'fuzz.out', tmp_path / 'fuzz.err',
                   stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        monitor.wait_for('imu/body', 20, timeout=40.0)
        # Exact counts are owed because the node's input subscriptions are reliable.
        for topic in INPUTS:
            end = time.monotonic() + 20.0  # the graph may lag the data on a loaded machine
            while True:
                infos = [info for info in monitor.node.get_subscriptions_info_by_topic(topic)
                         if info.node_name == 'ride7dof_sim']
                if infos or time.monotonic() > end:
                    break
                time.sleep(0.05)
            assert [info.qos_profile.reliability for info in infos] == \
                [ReliabilityPolicy.RELIABLE], (topic, infos)
        assert read_line(fuzzer, 30.0) == 'ready', (tmp_path / 'fuzz.err').read_text()
        fuzzer.stdin.write('go\n')
        fuzzer.stdin.flush()
        assert fuzzer.wait(timeout=duration + 30.0) == 0, (tmp_path / 'fuzz.err').read_text()
        fuzzer_end = time.time()
        assert node.poll() is None, 'the node ended before the fuzzer: raise its duration'
        code = node.wait(timeout=duration + 30.0)
    finally:
        stop(fuzzer)
        stop(node)
    monitor.wait_quiet()
    err = (tmp_path / 'node.err').read_text()
    assert code == 0, err[-3000:]
    assert 'Traceback' not in err, err[-3000:]
    reports = diagnostics(monitor.messages['/diagnostics'])
    final = max(reports, key=lambda r: int(r['steps']))
    # The counts must be complete: a report from well after the fuzzer ended. (The node waits
    # for this process to acknowledge its last report, at exit, but ACK_TIMEOUT at most.)
    assert final['_stamp'] > fuzzer_end + 0.5, (
        f'no report from the node after the fuzzer ended ({final["_stamp"] - fuzzer_end:.2f} '
        f's): the fuzzer took too long for a node running {duration} s')
    return {'summary': json.loads(summary.read_text()), 'stderr': err,
            'log': err + (tmp_path / 'node.out').read_text(), 'reports': reports,
            'final': final, 'duration': duration}


def decode_samples(monitor: Monitor) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Decode every sensor sample, check it is finite; return (stamps, source times) (ns)."""
    out = {}
    for topic in SENSORS:
        taken = monitor.messages[topic]
        stamps = np.empty(len(taken), dtype=np.int64)
        sources = np.empty(len(taken), dtype=np.int64)
        for i, (raw, info) in enumerate(taken):
            msg = deserialize_message(raw, Imu)
            values = (msg.orientation.x, msg.orientation.y, msg.orientation.z,
                      msg.orientation.w, msg.angular_velocity.x, msg.angular_velocity.y,
                      msg.angular_velocity.z, msg.linear_acceleration.x,
                      msg.linear_acceleration.y, msg.linear_acceleration.z)
            assert all(math.isfinite(v) for v in values), (topic, i, values)
            stamps[i] = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            sources[i] = info['source_timestamp']
        out[topic] = stamps, sources
    return out


def check_samples(evidence: dict, samples: dict) -> dict[str, float]:
    """
    Check the samples against the node's own account of its steps; return measured rates.

    Always: every step is published or counted as skipped; the samples published are on the
    1 ms grid, none twice, all of them here on ``imu/body`` (the node waited for this
    subscription) up to the node's newest report, and the other sensor topics carry the same
    samples from their first on.
    """
    final = evidence['final']
    n_steps = int(round(evidence['duration'] * RATE)) + 1
    steps, skipped = int(final['steps']), int(final['skipped_steps'])
    assert int(final['published_steps']) + skipped == steps <= n_steps, final
    stamps, sources = samples['imu/body']
    index = (stamps - stamps[0]) // PERIOD_NS
    assert np.all((stamps - stamps[0]) % PERIOD_NS == 0) and np.all(np.diff(index) > 0)
    # Every sample the node published up to its newest report is here, none twice.
    assert np.count_nonzero(index < steps) == steps - skipped, (len(stamps), final)
    assert index[-1] < n_steps
    if steps == n_steps:  # the report at exit arrived
        assert len(stamps) == n_steps - skipped, (len(stamps), n_steps, skipped)
    else:
        print(f'\nthe report at exit did not arrive; the newest is at step {steps}')
    for topic in SENSORS[1:]:
        other = samples[topic][0]
        assert len(other) > 0.5 * len(stamps), (topic, len(other))
        inside = stamps[(stamps >= other[0]) & (stamps <= other[-1])]
        np.testing.assert_array_equal(other, inside, err_msg=topic)
    rates = {'stamp_rate_hz': index[-1] / ((stamps[-1] - stamps[0]) * 1e-9)}
    # Publication times: the rate of the wall clock from the median lag behind the stamps in
    # the first and the last third of the run (robust to single stalls), and end to end.
    lag = (sources - stamps).astype(float)
    third = len(lag) // 3
    span = (np.median(stamps[-third:]) - np.median(stamps[:third])) * 1e-9
    growth = (np.median(lag[-third:]) - np.median(lag[:third])) * 1e-9
    rates['publication_rate_hz'] = RATE / (1.0 + growth / span)
    rates['end_to_end_rate_hz'] = index[-1] / ((sources[-1] - sources[0]) * 1e-9)
    rates['lag_p50_ms'] = float(np.percentile(lag, 50)) * 1e-6
    rates['lag_p99_ms'] = float(np.percentile(lag, 99)) * 1e-6
    rates['lag_max_ms'] = float(lag.max()) * 1e-6
    return rates


def check_timing(evidence: dict, rates: dict[str, float], catch_up: bool = False) -> None:
    """
    Print the achieved rates; assert them (no skipped step, 1 %) only when asked to.

    On this shared 2-core machine the node skips steps even without any input when other
    processes take the CPU, so the timing holds only with ``RIDE7DOF_STRICT_TIMING=1`` (a
    quiet machine); ``bench/`` measures it properly. With ``catch_up`` (a flood: issue 10
    allows late samples as long as the loop catches up) the publication may fall behind for a
    while; no step may be skipped and the node's own rate over the run and over its median
    window must still hold.
    """
    reports = evidence['reports']
    final = evidence['final']
    window_rates = [float(r['achieved_rate_hz']) for r in reports[1:-1]]
    overall = int(final['published_steps']) / float(final['wall_time_s'])
    load = os.getloadavg()[0]
    print(f'\nrates (nominal {RATE:g} Hz): from stamps {rates["stamp_rate_hz"]:.3f}, '
          f'publication (median lag) {rates["publication_rate_hz"]:.3f}, end to end '
          f'{rates["end_to_end_rate_hz"]:.3f}, diagnostics overall {overall:.3f}, windows '
          f'min {min(window_rates):.1f} median {np.median(window_rates):.1f} max '
          f'{max(window_rates):.1f}; late steps {final["late_steps"]}, skipped '
          f'{final["skipped_steps"]} of {final["steps"]}, drift {final["drift_ms"]} ms; lag '
          f'p50/p99/max {rates["lag_p50_ms"]:.3f}/{rates["lag_p99_ms"]:.3f}/'
          f'{rates["lag_max_ms"]:.1f} ms; node cpu (median of reports) '
          f'{np.median([float(r["cpu_percent"]) for r in reports[1:-1]]):.0f} %; load average '
          f'{load:.1f} on {os.cpu_count()} cores')
    assert rates['stamp_rate_hz'] == pytest.approx(RATE, rel=1e-9)
    if os.environ.get('RIDE7DOF_STRICT_TIMING') == '1':
        assert int(final['skipped_steps']) == 0, final
        if not catch_up:
            assert rates['publication_rate_hz'] == pytest.approx(RATE, rel=0.01)
        assert overall == pytest.approx(RATE, rel=0.01)
        assert np.median(window_rates) == pytest.approx(RATE, rel=0.01)


def check_counts(evidence: dict) -> dict[str, dict[str, int]]:
    """Check the node's counts against what the fuzzer sent; return the counts."""
    summary = evidence['summary']
    final = evidence['final']
    counted = {}
    for topic in INPUTS:
        exact = Counter(summary['exact'][topic])
        lossy = Counter(summary['lossy'][topic])
        # Undecodable bytes sent at a sustainable pace: all of them once acknowledged.
        garbage = summary.get('garbage', {}).get(topic, 0)
        (exact if summary.get('garbage_acked') else lossy)['undecodable'] += garbage
        counted[topic] = {}
        dropped = int(final[f'{topic}.dropped'])
        # The drops are counted from sequence numbers, exact for one publisher; with the
        # flapping ones they are an estimate, which a queue that overflowed makes visible: the
        # lower bound holds only when the loop was never held back longer than its queue lasts.
        held_ms = float(final['lag_max_total_us']) * 1e-3
        queue_ms = 1e3 * QUEUE_DEPTH / summary['rate']
        for outcome in ('accepted',) + REASONS:
            got = int(final[f'{topic}.{outcome}'])
            counted[topic][outcome] = got
            assert got <= exact[outcome] + lossy[outcome], (
                topic, outcome, got, exact[outcome], lossy[outcome])
            if held_ms < queue_ms:
                assert exact[outcome] - dropped <= got, (topic, outcome, got, exact[outcome],
                                                         dropped)
        if held_ms >= queue_ms:
            print(f'{topic}: the loop was held back {held_ms:.0f} ms, longer than its input '
                  f'queue lasts ({queue_ms:.0f} ms): every count is checked against what was '
                  f'sent from above only')
        sent = exact + lossy
        # what was counted and what was dropped never exceeds what was sent
        assert sum(counted[topic].values()) + dropped <= sum(sent.values()), (topic, dropped)
        if not summary['bursts'] and os.environ.get('RIDE7DOF_STRICT_TIMING') == '1':
            assert dropped == 0, (topic, dropped)  # a paced stream never overflows the queue
        print(f'{topic}: counted {counted[topic]}, dropped {dropped}; sent {dict(sent)} '
              f'({sum(counted[topic].values())} of {sum(sent.values())} received)')
    return counted


def check_warnings(evidence: dict, counted: dict[str, dict[str, int]]) -> int:
    """Check the throttled warnings; return how many there are."""
    lines = defaultdict(list)
    for line in evidence['log'].splitlines():
        match = WARNING.search(line)
        if match:
            stamp, topic, reason, held = match.groups()
            lines[(topic, reason)].append((float(stamp), int(held or 0)))
    total_bad = 0
    for topic, counts in counted.items():
        for reason in REASONS:
            total_bad += counts[reason]
            warnings = lines.pop((topic, reason), [])
            if counts[reason]:
                assert warnings, f'no warning for {reason} on {topic}'
            # Throttled per topic and reason; each warning tells how many it held back.
            times = np.array([t for t, _ in warnings])
            assert np.all(np.diff(times) > 0.75 * WARN_PERIOD), (topic, reason, np.diff(times))
            assert sum(1 + held for _, held in warnings) <= counts[reason]
    assert not lines, f'warnings with another topic or reason: {sorted(lines)}'
    n = sum(1 for line in evidence['log'].splitlines() if 'rejected a message on' in line)
    print(f'{n} rejection warnings for {total_bad} rejected messages')
    assert n < 0.1 * total_bad
    return n


def test_fuzzed_inputs_flapping_publishers_and_garbage_at_1khz(ros_env, tmp_path, monitor):
    evidence = run_fuzz(ros_env, tmp_path, monitor, 15.0, 'paced,flap,garbage', '--seed', '7')
    rates = check_samples(evidence, decode_samples(monitor))
    check_timing(evidence, rates)
    counted = check_counts(evidence)
    summary = evidence['summary']
    assert summary['flaps'] == {'publisher': 2, 'node': 2, 'context': 1, 'hit_and_run': 1}
    for topic in INPUTS:  # every outcome was exercised, on every topic
        assert all(counted[topic][outcome] > 0 for outcome in ('accepted',) + REASONS)
    check_warnings(evidence, counted)
    # Undecodable bytes: the node goes on and counts each of them under 'undecodable' (exact,
    # above), with throttled warnings per topic (check_warnings); their lengths are checked
    # before the type support sees them, so it prints nothing on stderr.
    print(f'garbage: {summary["garbage"]} sent, acknowledged {summary["garbage_acked"]}')
    assert sum(summary['garbage'].values()) > 0 and summary['garbage_acked']
    assert 'sequence size exceeds remaining buffer' not in evidence['stderr']


def test_20khz_bursts_of_fuzzed_inputs_at_1khz(ros_env, tmp_path, monitor):
    evidence = run_fuzz(ros_env, tmp_path, monitor, 9.0, 'burst', '--seed', '11',
                        '--bursts', '2', '--burst-seconds', '1.0', '--burst-rate', '20000',
                        '--pause', '0.5')
    bursts = evidence['summary']['bursts']
    print('bursts: ' + ', '.join(f'{b["topic"]} {b["rate_hz"]:.0f} msg/s for '
                                 f'{b["seconds"]:.2f} s' for b in bursts))
    assert [b['topic'] for b in bursts] == list(INPUTS)
    rates = check_samples(evidence, decode_samples(monitor))
    check_timing(evidence, rates, catch_up=True)
    counted = check_counts(evidence)
    for topic in INPUTS:
        assert counted[topic]['accepted'] > 0 and counted[topic]['nan'] > 0
    check_warnings(evidence, counted)
