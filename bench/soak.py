# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Soak test of the ``ride7dof_sim`` node with its recorder and an external actuator publisher.

Runs the node at ``--rate`` Hz (1000) for ``--minutes`` (10) with ``record_path`` set (the node
spawns :mod:`ride7dof_ros.ros.recorder`), while a publisher process sends small actuator commands
on ``actuator/forces`` at ``--actuator-rate`` Hz. Everything runs in a fresh namespace and ROS
domain. It prints:

* drift of simulated time behind wall time at the end, late and skipped steps, achieved rate
  (from the node's own ``/diagnostics``); a report's drift includes the lag of the step just
  published, so the drift target is judged on its trend: the median over the last 30 reports
  minus the median over the first 30 after the warm-up, which a loop falling behind its
  schedule would make grow and a single late step does not;
* resident memory (``VmRSS`` of ``/proc/PID/status``) of the node and of the recorder at the
  first and at the last diagnostics report, and the growth;
* the recording's size, and whether every sample is in the bag: per topic the messages in the
  MCAP file (its summary, checked against ``metadata.yaml``) against the steps the node
  published, the IMU stamps checked for holes (``start + k / rate``), and the messages on
  ``applied/actuator_forces`` (applied) and on ``actuator/forces`` (the commands sent).

Usage::

    .venv/bin/python bench/soak.py [--minutes 10] [--rate 1000] [--out DIR] [--keep]

Targets (issue 4): zero drift, memory growth under 10 MB, every sample in the bag. Timing
depends on the machine's load; run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

STEP_TOPICS = ('imu/body', *(f'accel/sprung/{c}' for c in ('fl', 'fr', 'rl', 'rr')),
               *(f'accel/unsprung/{c}' for c in ('fl', 'fr', 'rl', 'rr')), 'road/wheel_heights')


def rss_kib(pid: int) -> int | None:
    """Return the resident memory (KiB) of process ``pid``, or None when it is gone."""
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def children(pid: int) -> list[int]:
    """Return the child process ids of ``pid`` (Linux ``/proc``), or [] when unknown."""
    try:
        return [int(p) for p in Path(f'/proc/{pid}/task/{pid}/children').read_text().split()]
    except OSError:
        return []


def publisher(args: argparse.Namespace) -> int:
    """Publish actuator commands until SIGINT/SIGTERM; print how many as JSON."""
    import rclpy
    from rclpy.qos import QoSProfile
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64MultiArray

    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('ride7dof_soak_actuator', namespace=args.namespace)
    pub = node.create_publisher(Float64MultiArray, 'actuator/forces', QoSProfile(depth=100))
    print('ready', flush=True)
    count, start = 0, time.monotonic()
    while not stop:
        t = time.monotonic() - start
        force = 50.0 * math.sin(2 * math.pi * 1.5 * t)
        pub.publish(Float64MultiArray(data=[force, -force, force, -force]))
        count += 1
        delay = start + count / args.actuator_rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    json.dump({'published': count}, sys.stdout)
    sys.stdout.flush()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _diagnostics_values(msg) -> dict[str, str]:
    values = {}
    for status in msg.status:
        values.update({kv.key: kv.value for kv in status.values})
    return values


def check_bag(folder: Path, namespace: str, rate: float) -> dict:
    """Count the recording's messages per topic and look for holes in the IMU stamps."""
    import yaml
    from mcap.reader import make_reader

    info = yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    meta_counts = {t['topic_metadata']['name']: t['message_count']
                   for t in info['topics_with_message_count']}
    (mcap_file,) = folder.glob('*.mcap')
    imu_topic = f'{namespace}/imu/body'
    forces_topic = f'{namespace}/actuator/forces'
    applied_topic = f'{namespace}/applied/actuator_forces'
    with mcap_file.open('rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        counts = {summary.channels[cid].topic: n
                  for cid, n in summary.statistics.channel_message_counts.items()}
        stamps = []
        applied = external = 0
        for _, channel, message in reader.iter_messages(
                topics=[imu_topic, forces_topic, applied_topic], log_time_order=False):
            if channel.topic == imu_topic:
                stamps.append(message.log_time)
            elif channel.topic == forces_topic:
                external += 1
            else:
                applied += 1
    stamps.sort()
    holes = 0
    if stamps:
        step = 1e9 / rate
        k = [round((s - stamps[0]) / step) for s in stamps]
        holes = (k[-1] + 1) - len(set(k))
    return {'size': sum(p.stat().st_size for p in folder.iterdir()),
            'counts': counts, 'metadata_matches': counts == meta_counts,
            'imu_holes': holes, 'imu_span_s': (stamps[-1] - stamps[0]) * 1e-9 if stamps else 0.0,
            'forces_applied': applied, 'forces_external': external}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--minutes', type=float, default=10.0, help='length of the run (min)')
    parser.add_argument('--rate', type=float, default=1000.0, help='node rate_hz')
    parser.add_argument('--actuator-rate', type=float, default=100.0,
                        help='rate of the external actuator commands (Hz)')
    parser.add_argument('--wait-strategy', default='hybrid', help='node wait_strategy')
    parser.add_argument('--out', type=Path, help='recording folder (new; a temporary one by '
                                                 'default, removed unless --keep)')
    parser.add_argument('--keep', action='store_true', help='keep the recording')
    parser.add_argument('--domain', type=int, default=150 + os.getpid() % 80,
                        help='ROS_DOMAIN_ID to use')
    parser.add_argument('--publisher', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--namespace', default='', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.publisher:
        return publisher(args)

    seconds = args.minutes * 60.0
    namespace = f'/soak{uuid.uuid4().hex[:8]}'
    tmp = None
    if args.out is None:
        tmp = Path(tempfile.mkdtemp(prefix='ride7dof_soak_'))
        out = tmp / 'soak'
    else:
        out = args.out.absolute()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    os.environ.update(ROS_DOMAIN_ID=str(args.domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    print(f'ride7dof_sim soak: {args.minutes:g} min at {args.rate:g} Hz, wait '
          f'{args.wait_strategy}, actuator commands at {args.actuator_rate:g} Hz, recording to '
          f'{out}; {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}', flush=True)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    monitor = rclpy.create_node('ride7dof_soak_monitor', namespace=namespace)
    reports: list[tuple[float, dict, int | None, int | None]] = []
    node_pid = [0]

    def on_diagnostics(msg) -> None:
        rec = children(node_pid[0])
        reports.append((time.monotonic(), _diagnostics_values(msg), rss_kib(node_pid[0]),
                        rss_kib(rec[0]) if rec else None))

    monitor.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)
    executor = SingleThreadedExecutor()
    executor.add_node(monitor)

    pub = subprocess.Popen([sys.executable, __file__, '--publisher', '--namespace', namespace,
                            '--actuator-rate', str(args.actuator_rate)], env=env,
                           stdout=subprocess.PIPE, text=True)
    pub.stdout.readline()  # 'ready'
    wall0 = time.monotonic()
    node = subprocess.Popen(
        [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args', '-r', f'__ns:={namespace}',
         '-p', f'rate_hz:={args.rate}', '-p', f'duration:={seconds}',
         '-p', f'record_path:={out}', '-p', f'wait_strategy:={args.wait_strategy}',
         '-p', 'diagnostics_period:=1.0'],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    node_pid[0] = node.pid
    try:
        while node.poll() is None:
            executor.spin_once(timeout_sec=0.2)
        for _ in range(10):  # the last report
            executor.spin_once(timeout_sec=0.05)
    finally:
        pub.send_signal(signal.SIGINT)
        pub_out, _ = pub.communicate(timeout=30)
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
            node.wait(timeout=60)
    wall = time.monotonic() - wall0
    stderr = node.stderr.read()
    monitor.destroy_node()
    rclpy.try_shutdown()
    published_commands = json.loads(pub_out or '{}').get('published', 0)

    if not reports:
        print(f'no /diagnostics received; node exit {node.returncode}\n{stderr[-2000:]}')
        return 1
    first, last = reports[0], reports[-1]
    final = last[1]
    published = int(final.get('published_steps', 0))
    bag = check_bag(out, namespace, args.rate)
    missing = {t: published - bag['counts'].get(f'{namespace}/{t}', 0) for t in STEP_TOPICS}

    def mib(kib):
        return f'{kib / 1024:.1f} MiB' if kib is not None else 'n/a'

    def growth(a, b):
        return f'{(b - a) / 1024:+.1f} MiB' if a is not None and b is not None else 'n/a'

    rss = [r[2] for r in reports if r[2] is not None]
    # after the warm-up (numba, DDS buffers): a steady growth from here on would be a leak
    warm_at = first[0] + min(60.0, 0.25 * seconds)
    warm = next((r for r in reports if r[0] >= warm_at), last)
    print(f'node exit code           {node.returncode} after {wall:.1f} s wall')
    print(f'simulated                {final.get("sim_time_s")} s in {final.get("wall_time_s")} s '
          f'of loop wall time')
    drifts = [float(r[1].get('drift_ms', 'nan')) for r in reports if r[0] >= warm[0]]
    drift_growth = statistics.median(drifts[-30:]) - statistics.median(drifts[:30])
    print(f'drift (sim - wall)       {final.get("drift_ms")} ms at the end; median of the last '
          f'30 reports minus the first 30 after the warm-up {drift_growth:+.3f} ms')
    loop_wall = float(final.get('wall_time_s', 'nan'))
    print(f'achieved rate            {published / loop_wall:.3f} Hz published over the run '
          f'({final.get("achieved_rate_hz")} Hz in the last, partial report window)')
    print(f'steps                    {final.get("steps")} steps, {published} published, late '
          f'{final.get("late_steps")}, skipped {final.get("skipped_steps")}')
    print(f'lag p50/p99/max          {final.get("lag_p50_total_us")} / '
          f'{final.get("lag_p99_total_us")} / {final.get("lag_max_total_us")} us (whole run)')
    print(f'node VmRSS               {mib(first[2])} at start, {mib(last[2])} at end '
          f'({growth(first[2], last[2])}; max {mib(max(rss) if rss else None)})')
    print(f'node VmRSS after warm-up {mib(warm[2])} at {warm[0] - first[0]:.0f} s, growth to the '
          f'end {growth(warm[2], last[2])}')
    print(f'recorder VmRSS           {mib(first[3])} at start, {mib(last[3])} at end '
          f'({growth(first[3], last[3])}; after warm-up {growth(warm[3], last[3])})')
    print(f'recording                {bag["size"] / 2**20:.1f} MiB, '
          f'{sum(bag["counts"].values())} messages, metadata.yaml matches the MCAP summary: '
          f'{bag["metadata_matches"]}')
    print(f'samples missing per topic {json.dumps(missing)} (of {published} published)')
    skipped = int(final.get('skipped_steps', 0))
    print(f'imu stamps               {bag["imu_holes"]} holes over {bag["imu_span_s"]:.3f} s '
          f'({skipped} steps skipped by the node, never published)')
    print(f'actuator/forces          {bag["forces_applied"]} applied samples, '
          f'{bag["forces_external"]} external commands (of {published_commands} sent over the '
          f'whole run, also before the recorder started and after it stopped)')
    ok_drift = abs(drift_growth) < 1.0
    ok_mem = first[2] is not None and last[2] is not None and last[2] - first[2] < 10 * 1024
    # every published sample is in the bag; the only holes are the steps the node skipped
    ok_bag = all(v == 0 for v in missing.values()) and bag['imu_holes'] == skipped \
        and bag['metadata_matches']
    print(f'targets                  drift {"ok" if ok_drift else "MISSED"}, memory growth '
          f'{"ok" if ok_mem else "MISSED"}, every published sample in the bag '
          f'{"ok" if ok_bag else "MISSED"}, no skipped step {"ok" if not skipped else "MISSED"}')
    if node.returncode != 0:
        print(stderr[-2000:])
    if tmp is not None and not args.keep:
        shutil.rmtree(tmp)
    return 0 if ok_drift and ok_mem and ok_bag and not skipped and node.returncode == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
