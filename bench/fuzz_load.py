# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Load benchmark of the ``ride7dof_sim`` node: input floods and CPU contention (issue 10).

Each run starts the node as its own process (1 kHz, the default ``hybrid`` wait or ``sleep``,
recording on, noise off) in a ROS domain of its own, and, in another process, one of these
loads for ``--seconds``:

``none``
    nothing (the baseline);
``sleep:<rate>``
    bad ``actuator/forces`` and ``road/wheel_heights`` messages (NaN values and wrong lengths,
    the topics alternating) at ``<rate>`` messages per second in all, paced with ``time.sleep``;
``busy:<rate>``
    the same, paced by busy-waiting (the publisher takes a core);
``unpaced``
    the same, as fast as rclpy publishes (a core taken);
``contention``
    no input, but a process that busy-loops on CPU 0 for the whole run.

Per run it prints: the load's achieved rate, the node's skipped and late steps (its own summary
line), the ``/imu/body`` samples missing from the recording (steps the node ran minus the
messages in the MCAP, counted with the ``mcap`` reader) and the recording's missing samples of
every other sensor topic, the input messages the node dropped (its last ``/diagnostics``
report, recorded with ``--diagnostics``), the external input messages the recorder did not
record (beyond ``--max-input-rate``) and, when there are any, the sensor samples that never
reached it (the recorder starved: they are then part of the missing ones), and the CPU of each
process (``/proc/<pid>/stat``, % of one core over the run) with the node's busiest threads
(``/proc/<pid>/task``: ``loop`` is the main thread, ``python`` the executor thread,
``dds.*`` Fast DDS's threads, a participant's numbered ones summed: ``dds.shm`` receives from
shared memory, ``dds.ev`` runs its timers), ``drain``: the share of the loop's wall time spent
taking input messages (``input_time_s`` of its last ``/diagnostics`` report), and the
1-minute load average before the run.

Usage::

    .venv/bin/python bench/fuzz_load.py [--quick] [--seconds 10] [--strategies hybrid sleep]
                                        [--loads none sleep:2000 ...] [--domain 200]

``--quick`` runs every load once for 10 s with both strategies (about 5 minutes). Timing
numbers depend on the machine's load; run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_LOADS = ('none', 'sleep:2000', 'sleep:5000', 'sleep:10000', 'sleep:20000', 'busy:2000',
                 'unpaced', 'contention')
SENSOR_TOPICS = ('/imu/body', *(f'/accel/{part}/{c}' for part in ('sprung', 'unsprung')
                                for c in ('fl', 'fr', 'rl', 'rr')))
SUMMARY = re.compile(r'stopped after (\d+) steps .*late (\d+), skipped (\d+)')
TICKS = os.sysconf('SC_CLK_TCK')


def flood(args: argparse.Namespace) -> int:
    """Publish bad input messages at ``--rate`` (paced by ``--pacing``) for ``--seconds``."""
    import rclpy
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node('ride7dof_flood')
    names = ('actuator/forces', 'road/wheel_heights')
    pubs = [node.create_publisher(Float64MultiArray, topic, 10) for topic in names]
    bad = [Float64MultiArray(data=[float('nan')] * 4), Float64MultiArray(data=[1.0, 2.0, 3.0])]
    end = time.monotonic() + 30.0
    while any(p.get_subscription_count() < args.subscribers for p in pubs):
        if time.monotonic() > end:
            print(json.dumps({'error': 'no subscriber'}), flush=True)
            return 1
        time.sleep(0.01)
    time.sleep(args.delay)
    n = 0
    t0 = time.monotonic()
    stop = t0 + args.seconds
    period = 1.0 / args.rate if args.rate > 0 else 0.0
    now = t0
    while now < stop:
        pubs[n % 2].publish(bad[(n // 2) % 2])
        n += 1
        if period:
            due = t0 + n * period
            if args.pacing == 'sleep':
                while True:
                    now = time.monotonic()
                    if now >= due:
                        break
                    time.sleep(min(due - now, 0.001))
            else:
                now = time.monotonic()
                while now < due:
                    now = time.monotonic()
        else:
            now = time.monotonic()
    elapsed = time.monotonic() - t0
    from rclpy.duration import Duration
    acked = all(pub.wait_for_all_acked(Duration(seconds=10)) for pub in pubs)
    by_topic = {names[0]: (n + 1) // 2, names[1]: n // 2}
    print(json.dumps({'sent': n, 'seconds': elapsed, 'rate_hz': n / elapsed,
                      'by_topic': by_topic, 'acked': acked}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def busy(args: argparse.Namespace) -> int:
    """Busy-loop on CPU 0 for ``--seconds``."""
    os.sched_setaffinity(0, {0})
    end = time.monotonic() + args.seconds
    while time.monotonic() < end:
        pass
    return 0


def cpu_ticks(pid: int) -> int | None:
    """Return the user + system CPU ticks of ``pid``, or None when it is gone."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return int(fields[11]) + int(fields[12])


def thread_ticks(pid: int) -> dict[str, int]:
    """Return CPU ticks per thread name of ``pid`` (one name summed; the main thread: loop)."""
    out: dict[str, int] = {}
    try:
        tasks = os.listdir(f'/proc/{pid}/task')
    except OSError:
        return out
    for tid in tasks:
        try:
            text = Path(f'/proc/{pid}/task/{tid}/stat').read_text()
        except OSError:
            continue
        name = 'loop' if tid == str(pid) else text[text.index('(') + 1:text.rindex(')')]
        name = name.rstrip('0123456789.') if name.startswith('dds.') else name
        fields = text.rsplit(')', 1)[1].split()
        out[name] = out.get(name, 0) + int(fields[11]) + int(fields[12])
    return out


def children(pid: int) -> list[int]:
    """Return the child pids of ``pid``."""
    try:
        return [int(c) for c in Path(f'/proc/{pid}/task/{pid}/children').read_text().split()]
    except OSError:
        return []


def count_messages(bag: Path) -> dict[str, int]:
    """Return the messages per topic of the MCAP file in ``bag`` (read with ``mcap``)."""
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    files = sorted(bag.glob('*.mcap'))
    if not files:
        return counts
    with open(files[0], 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is not None and summary.statistics is not None:
            for cid, n in summary.statistics.channel_message_counts.items():
                counts[summary.channels[cid].topic] = n
            return counts
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def last_diagnostics(bag: Path) -> dict[str, str]:
    """Return the key/values of the last ``/diagnostics`` report in the recording."""
    from mcap_ros2.decoder import DecoderFactory
    from mcap.reader import make_reader

    values: dict[str, str] = {}
    files = sorted(bag.glob('*.mcap'))
    if not files:
        return values
    with open(files[0], 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, _, msg in reader.iter_decoded_messages(topics=['/diagnostics']):
            values = {kv.key: kv.value for status in msg.status for kv in status.values}
    return values


def run_one(load: str, strategy: str, seconds: float, domain: int, tmp: Path,
            extra: list[str]) -> dict:
    """Run the node under ``load`` and return the row's numbers."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    bag = tmp / f'{domain}_{load.replace(":", "_")}_{strategy}'
    duration = seconds + 4.0
    load_avg = os.getloadavg()[0]
    node_err = open(tmp / f'{domain}.err', 'w+')
    node = subprocess.Popen(
        [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args', '-p', 'noise:=false',
         '-p', f'duration:={duration}', '-p', f'wait_strategy:={strategy}',
         '-p', f'record_path:={bag}', '-p', 'record_diagnostics:=true', *extra],
        env=env, stdout=node_err, stderr=subprocess.STDOUT, cwd=ROOT)
    other = None
    if load == 'contention':
        other = subprocess.Popen([sys.executable, __file__, 'busy', '--seconds',
                                  str(duration + 3.0)], env=env)
    elif load != 'none':
        kind, _, rate = load.partition(':')
        pacing = 'none' if kind == 'unpaced' else kind
        other = subprocess.Popen([sys.executable, __file__, 'flood', '--rate', rate or '0',
                                  '--pacing', pacing, '--seconds', str(seconds)],
                                 env=env, stdout=subprocess.PIPE, text=True)
    recorder = None
    ticks = {}
    threads: dict[str, int] = {}
    t_start = time.monotonic()
    while node.poll() is None:
        if recorder is None:
            kids = children(node.pid)
            recorder = kids[0] if kids else None
        for name, pid in (('node', node.pid), ('recorder', recorder),
                          ('load', other.pid if other else None)):
            value = cpu_ticks(pid) if pid else None
            if value is not None:
                ticks[name] = value
        for name, value in thread_ticks(node.pid).items():  # the DDS threads end first
            threads[name] = max(threads.get(name, 0), value)
        time.sleep(0.2)
        if time.monotonic() - t_start > duration + 60.0:
            node.send_signal(signal.SIGINT)
    wall = time.monotonic() - t_start
    sent = {}
    if other is not None:
        if load == 'contention':
            other.kill()
            other.wait()
        else:
            out, _ = other.communicate(timeout=60)
            sent = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    node_err.seek(0)
    log = node_err.read()
    match = SUMMARY.search(log)
    steps, late, skipped = (int(g) for g in match.groups()) if match else (-1, -1, -1)
    counts = count_messages(bag)
    diag = last_diagnostics(bag)
    rec_drop = re.search(r'(\d+) external input messages beyond', log)
    rec_lost = re.search(r'(\d+) sensor samples lost before they reached the recorder', log)
    missing = {t: steps - counts.get(t, 0) for t in SENSOR_TOPICS}
    cpu = {name: 100.0 * value / TICKS / wall for name, value in ticks.items()}
    busiest = sorted(threads.items(), key=lambda item: -item[1])[:5]
    return {
        'load': load, 'strategy': strategy, 'load_avg': load_avg, 'steps': steps,
        'late': late, 'skipped': skipped, 'imu_missing': missing['/imu/body'],
        'other_missing': sum(v for t, v in missing.items() if t != '/imu/body'),
        'sent_rate_hz': sent.get('rate_hz', 0.0),
        'dropped_inputs': sum(int(v) for k, v in diag.items() if k.endswith('.dropped')),
        'drain': 100.0 * float(diag.get('input_time_s', 'nan')) / float(
            diag.get('wall_time_s', 'nan')),
        'recorder_dropped': int(rec_drop.group(1)) if rec_drop else 0,
        'recorder_lost': int(rec_lost.group(1)) if rec_lost else 0,
        'cpu': cpu,
        'threads': {name: 100.0 * value / TICKS / wall for name, value in busiest},
        'exit': node.returncode,
        'unacked': 'not every subscriber acknowledged' in log,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='mode')
    p_flood = sub.add_parser('flood')
    p_flood.add_argument('--rate', type=float, default=0.0)
    p_flood.add_argument('--pacing', choices=('sleep', 'busy', 'none'), default='sleep')
    p_flood.add_argument('--seconds', type=float, default=10.0)
    p_flood.add_argument('--subscribers', type=int, default=1,
                         help='wait until the inputs have this many subscribers (the node; its '
                              'recorder takes what the node took)')
    p_flood.add_argument('--delay', type=float, default=0.0,
                         help='wait this long (s) after the subscribers matched')
    p_busy = sub.add_parser('busy')
    p_busy.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--quick', action='store_true', help='every load once, 10 s each')
    parser.add_argument('--seconds', type=float, default=10.0, help='load duration (s)')
    parser.add_argument('--repeat', type=int, default=1, help='runs per load and strategy')
    parser.add_argument('--strategies', nargs='+', default=['hybrid', 'sleep'])
    parser.add_argument('--loads', nargs='+', default=list(DEFAULT_LOADS))
    parser.add_argument('--domain', type=int, default=200)
    parser.add_argument('--node-args', nargs='*', default=[],
                        help='extra -p NAME:=VALUE pairs for the node')
    args = parser.parse_args()
    if args.mode == 'flood':
        return flood(args)
    if args.mode == 'busy':
        return busy(args)
    if args.quick:
        args.repeat, args.seconds = 1, 10.0
    extra = [item for pair in args.node_args for item in ('-p', pair)]
    print(f'# {time.strftime("%Y-%m-%d %H:%M:%S %Z")}, {os.cpu_count()} cores, node 1 kHz, '
          f'recording on, loads for {args.seconds:g} s')
    print(f'{"load":<12} {"wait":<7} {"load avg":>8} {"sent/s":>7} {"skipped":>7} '
          f'{"late":>6} {"imu miss":>8} {"oth miss":>8} {"in drop":>8} {"rec drop":>8} '
          f'{"cpu node":>8} {"cpu rec":>7} {"cpu load":>8} {"drain":>5}  busiest node threads '
          f'(%)')
    domain = args.domain
    rows = []
    with tempfile.TemporaryDirectory(prefix='ride7dof_fuzz_load_') as tmp:
        for strategy in args.strategies:
            for load in args.loads:
                for _ in range(args.repeat):
                    row = run_one(load, strategy, args.seconds, domain, Path(tmp), extra)
                    domain = args.domain + (domain - args.domain + 1) % 32
                    rows.append(row)
                    cpu = row['cpu']
                    threads = ', '.join(f'{n} {v:.0f}' for n, v in row['threads'].items())
                    print(f'{load:<12} {strategy:<7} {row["load_avg"]:>8.2f} '
                          f'{row["sent_rate_hz"]:>7.0f} {row["skipped"]:>7} {row["late"]:>6} '
                          f'{row["imu_missing"]:>8} {row["other_missing"]:>8} '
                          f'{row["dropped_inputs"]:>8} {row["recorder_dropped"]:>8} '
                          f'{cpu.get("node", 0):>8.0f} {cpu.get("recorder", 0):>7.0f} '
                          f'{cpu.get("load", 0):>8.0f} {row["drain"]:>5.1f}  {threads}'
                          + ('' if row['exit'] == 0 else f'  EXIT {row["exit"]}')
                          + ('  UNACKED at exit' if row['unacked'] else '')
                          + (f'  recorder lost {row["recorder_lost"]} sensor samples'
                             if row['recorder_lost'] else ''), flush=True)
    worst = max(rows, key=lambda r: r['imu_missing'])
    print(f'# worst: {worst["imu_missing"]} /imu/body samples missing ({worst["load"]}, '
          f'{worst["strategy"]})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
