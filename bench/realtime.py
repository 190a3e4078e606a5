# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Real-time benchmark of the ``ride7dof_sim`` node.

For each rate (500, 1000, 2000 Hz) and wait strategy (sleep, hybrid, spin) it runs the node as its
own process for ``--seconds`` (20 by default) with a subscriber process that counts the samples
of every topic, and prints one table row: achieved rate, samples per second of every topic
(the lowest of them, and what was lost), drift of simulated time behind wall time at the end,
lag p50/p99/max of a step's publication behind its deadline, late and skipped steps (all from
the node's own ``/diagnostics``), and the node's CPU (``os.wait4`` of the child).

Each rate also runs a *bare* loop first, as the baseline of the platform: a process with the
node's ten per-step publishers (same topics, QoS and message bytes) and nothing else, paced by
the same :class:`~ride7dof_ros.ros.pacing.Pacer` with ``spin``, publishing to the same counting
subscriber. The ``/bare`` column divides each run's p99 lag by the bare loop's, measured in the
same benchmark run: what the simulator adds over what rclpy and DDS alone cost here.

``--wait-baseline`` runs, in every round, a second bare loop that waits as the node does by
default (its default ``wait_strategy`` and ``realtime_priority``: at SCHED_FIFO where permitted,
it sleeps to :data:`~ride7dof_ros.ros.pacing.FIFO_SPIN_MARGIN` before each deadline and spins the
rest), and a ``/wait`` column with each node run's p99 over that loop's. The spinning bare loop
keeps its core awake all the time; on a VM, code that runs after a sleep runs slower (the
publication of the same ten messages too), so ``/bare`` also holds what not spinning a core
costs, and ``/wait`` only what the simulator adds to the same wait.

Usage::

    .venv/bin/python bench/realtime.py [--seconds 20] [--rates 500 1000 2000]
                                       [--strategies sleep hybrid spin] [--fuzz]
                                       [--node-args NAME:=VALUE ...] [--repeat N]
                                       [--wait-baseline]

``--node-args`` passes more parameters to the node (e.g. ``spin_margin:=0.0005``). A strategy
may carry parameters of its own run, joined with ``+`` (``hybrid+spin_margin:=0.001``), to
compare variants of the node in one benchmark run.

``--repeat N`` interleaves the runs: bare loop, every strategy, bare loop, every strategy, ...
(N times), and ends with a summary per rate and strategy of the per-pair ratio (each run's p99
over the bare loop's run of the same round): median, lowest and highest, and the same over the
*quiet* pairs only, those in which neither run saw more than :data:`QUIET_FOREIGN` % of a core
used by processes other than the benchmark's own (``foreign`` column: the machine's busy time,
its cores times the wall time less their idle time in ``/proc/stat``, minus the CPU time of the
benchmark and its children), such as another user's job. Single runs of 20 s vary too much for a
ratio of one pair to mean anything (the bare loop alone gave 332-481 µs p99 in three runs).

``--fuzz`` adds a process that publishes seeded bad and good commands on both input topics in
bursts of 100 per topic at tens of kHz (issue 4: the rate must hold within 1 %), and a column
with the rejections the node counted.

Timing numbers depend on the machine's load; run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import signal
import statistics
import struct
import subprocess
import sys
import time

#: Clock ticks per second of /proc/stat, and the machine's cores.
TICKS = os.sysconf('SC_CLK_TCK')
CPUS = os.cpu_count()
#: Topics the node publishes every step (the default scenario has no actuator forces).
STEP_TOPICS = ('imu/body', *(f'accel/sprung/{c}' for c in ('fl', 'fr', 'rl', 'rr')),
               *(f'accel/unsprung/{c}' for c in ('fl', 'fr', 'rl', 'rr')), 'applied/road_heights')
#: Most CPU (% of one core) that other processes may use during a run of a *quiet* pair.
QUIET_FOREIGN = 5.0
TYPES = {'imu/body': 'sensor_msgs.msg.Imu',
         'applied/road_heights': 'std_msgs.msg.Float64MultiArray',
         'vehicle/speed': 'std_msgs.msg.Float64'}


def subscriber(args: argparse.Namespace) -> int:
    """
    Count raw samples per topic until the node has been silent for 2 s; print JSON.

    No executor: a loop takes the messages straight from the subscriptions (~1-2 us each), as
    the node does with its inputs, so that counting 20 000 messages per second at 2 kHz does
    not itself need a core (an executor pass costs ~100 us per message). Should it hang, it
    prints every thread's traceback and exits 30 s after ``--timeout``.
    """
    import faulthandler
    import importlib

    faulthandler.dump_traceback_later(args.timeout + 30.0, exit=True)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node('ride7dof_bench_counter')
    counts: dict[str, int] = {}
    first_last: dict[str, list[int]] = {}
    reports: list[dict[str, str]] = []
    qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    subs = []
    for topic in (*STEP_TOPICS, 'vehicle/speed'):
        module, name = TYPES.get(topic, TYPES['imu/body']).rsplit('.', 1)
        msg_type = getattr(importlib.import_module(module), name)
        subs.append((topic, msg_type, node.create_subscription(msg_type, topic, print, qos,
                                                               raw=True)))
    diag_sub = node.create_subscription(DiagnosticArray, '/diagnostics', print, 100)
    print('ready', flush=True)
    start = last_seen = time.monotonic()
    while time.monotonic() - start < args.timeout:
        taken = 0
        for topic, msg_type, sub in subs:
            handle = sub.handle
            while True:
                with handle:
                    got = handle.take_message(msg_type, True)
                if got is None:
                    break
                taken += 1
                raw = got[0]
                counts[topic] = counts.get(topic, 0) + 1
                if topic.startswith(('imu/', 'accel/')):
                    sec, nanosec = struct.unpack_from('<iI', raw, 4)
                    stamp = sec * 1_000_000_000 + nanosec
                    span = first_last.setdefault(topic, [stamp, stamp])
                    span[1] = stamp
        with diag_sub.handle:
            got = diag_sub.handle.take_message(DiagnosticArray, False)
        if got is not None:
            values = {}
            for status in got[0].status:
                values.update({kv.key: kv.value for kv in status.values})
            reports.append(values)
        now = time.monotonic()
        if taken:
            last_seen = now
        elif counts and now - last_seen > 2.0:
            break
        else:
            time.sleep(0.001)
    json.dump({'counts': counts, 'spans': first_last, 'reports': reports}, sys.stdout)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def fuzzer(args: argparse.Namespace) -> int:
    """Publish seeded bad and good commands on both input topics in bursts, until killed."""
    import numpy as np
    import rclpy
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node('ride7dof_bench_fuzzer')
    pubs = [node.create_publisher(Float64MultiArray, topic, 100)
            for topic in ('road/wheel_heights', 'actuator/forces')]
    rng = np.random.default_rng(0)
    palette = [math.nan, math.inf, -math.inf, 1e300, -0.0]
    msgs = []
    for _ in range(1000):
        values = rng.uniform(-0.01, 0.01, int(rng.choice([0, 3, 4, 4, 5])))
        if values.size and rng.random() < 0.5:
            values[0] = palette[rng.integers(len(palette))]
        msgs.append(Float64MultiArray(data=values.tolist()))
    print('ready', flush=True)
    k = 0
    try:
        while True:
            # 100 messages per topic as fast as possible (tens of kHz), then 50 ms of quiet.
            for _ in range(100):
                for pub in pubs:
                    pub.publish(msgs[k % len(msgs)])
                    k += 1
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def bare_loop(args: argparse.Namespace) -> int:
    """
    Publish template samples on the node's per-step topics at ``--rate``; print the lags as JSON.

    The baseline: the node's publishers and QoS and its message bytes (patched stamps, applied
    road labels), serialised before each deadline as the node does, without the model, inputs,
    diagnostics or executor. With ``--realtime-priority`` above 0 it runs at SCHED_FIFO where
    permitted and waits as the node then does (``fifo`` in its figures says whether it was
    permitted). Like the counter, it exits with its threads' tracebacks should it hang (60 s
    after the run should have ended).
    """
    import faulthandler

    faulthandler.dump_traceback_later(args.seconds + 60.0, exit=True)

    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64MultiArray

    from ride7dof_ros.io import topics
    from ride7dof_ros.io.cdr import ImuBytes, applied_label, array_bytes
    from ride7dof_ros.ros.pacing import Pacer

    rclpy.init()
    node = rclpy.create_node('ride7dof_bench_bare')
    qos = QoSProfile(depth=max(10, int(args.rate)), reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST)
    imu_pubs = [node.create_publisher(Imu, topic, qos)
                for topic in (topics.IMU, *(name for name, _ in topics.SINGLE_AXIS))]
    road_pub = node.create_publisher(Float64MultiArray, topics.APPLIED_ROAD, qos)
    template = Imu()
    template.orientation.w = 1.0
    packers = [ImuBytes(serialize_message(template)) for _ in imu_pubs]
    end = time.monotonic() + 20.0
    while time.monotonic() < end and not all(
            pub.get_subscription_count() > 0 for pub in (*imu_pubs, road_pub)):
        time.sleep(0.02)
    pacer = Pacer(args.rate, strategy=args.strategy)
    fifo = False
    if args.realtime_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.realtime_priority))
            fifo = True
            pacer.use_realtime_priority()
        except OSError:
            pass  # as the node does: the normal scheduler
    steps = int(round(args.seconds * args.rate)) + 1
    step_ns = 1e9 / args.rate
    start_ns = time.time_ns()
    pacer.start()
    for k in range(steps):
        stamp_ns = start_ns + int(round(k * step_ns))
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        frames = [(imu_pubs[0], packers[0].imu(sec, nanosec, (0.0, 0.0, 0.0, 1.0),
                                               (0.0, 0.0, 0.0), (0.0, 0.0, 9.81)))]
        frames.extend((pub, packer.single_axis(sec, nanosec, 9.81))
                      for pub, packer in zip(imu_pubs[1:], packers[1:]))
        frames.append((road_pub, array_bytes(applied_label(stamp_ns), [0.0] * 4)))
        pacer.wait(k)
        for pub, data in frames:
            pub.publish(data)
        pacer.done(k)
    wall = (time.monotonic_ns() - pacer.t0) * 1e-9
    drift = (steps - 1) / args.rate - wall
    for pub in (*imu_pubs, road_pub):
        pub.wait_for_all_acked(Duration(seconds=5))
    total, wake = pacer.total, pacer.wake_total
    json.dump({'published_steps': pacer.published, 'late_steps': pacer.late,
               'skipped_steps': pacer.skipped, 'wall_time_s': wall, 'drift_ms': drift * 1e3,
               'lag_p50_total_us': total.percentile(50.0),
               'lag_p99_total_us': total.percentile(99.0),
               'lag_max_total_us': total.max_ns / 1e3,
               'wake_lag_p99_total_us': wake.percentile(99.0), 'fifo': fifo}, sys.stdout)
    print(flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def idle_seconds() -> float:
    """
    Return the time (s) the machine's cores have been idle so far (``/proc/stat``, every core).

    Idle and iowait time are measured at each entry to and exit from the idle loop, whereas the
    busy fields (user, system, ...) are sampled at the scheduler tick: a thread that wakes with
    the tick, as a 1 kHz loop does, is counted busy at nearly every tick however little it runs.
    So busy time is the cores' wall time less this.
    """
    with open('/proc/stat') as stat:
        fields = [int(v) for v in stat.readline().split()[1:]]
    return (fields[3] + fields[4]) / TICKS


def children_seconds() -> float:
    """Return the CPU time (s) of this process's children that have been waited for."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_one(rate: float, strategy: str, seconds: float, env: dict, fuzz: bool = False,
            bare: bool = False, node_args: tuple[str, ...] = (),
            realtime_priority: int = 0) -> dict:
    """
    Run the node (or the bare loop) and the counter once; return the measured figures.

    ``foreign`` is the CPU (% of one core over the run) that the machine spent outside this
    benchmark and its processes: another user's job that disturbed the run.
    ``realtime_priority`` is the bare loop's (the node takes its own from ``node_args``).
    """
    idle0, own0, self0 = idle_seconds(), children_seconds(), time.process_time()
    wall_start = time.monotonic()
    counter = subprocess.Popen([sys.executable, __file__, '--subscriber',
                                '--timeout', str(seconds + 60)], env=env,
                               stdout=subprocess.PIPE, text=True)
    counter.stdout.readline()  # 'ready'
    fuzzing = None
    if fuzz:
        fuzzing = subprocess.Popen([sys.executable, __file__, '--fuzzer'], env=env,
                                   stdout=subprocess.PIPE, text=True)
        fuzzing.stdout.readline()
    wall0 = time.monotonic()
    if bare:
        cmd = [sys.executable, __file__, '--bare', '--rate', str(rate), '--strategy', strategy,
               '--seconds', str(seconds), '--realtime-priority', str(realtime_priority)]
    else:
        cmd = [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args',
               '-p', f'rate_hz:={rate}', '-p', f'wait_strategy:={strategy}',
               '-p', f'duration:={seconds}',
               # the normal scheduler, so that the strategies differ (at SCHED_FIFO, the
               # default where permitted, hybrid and spin both spin only FIFO_SPIN_MARGIN);
               # --node-args or a strategy's own parameters may say otherwise
               '-p', 'realtime_priority:=0',
               '-p', 'wait_for_subscribers:=20.0', '-p', 'diagnostics_period:=1.0']
        for arg in node_args:
            cmd += ['-p', arg]
    node = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE if bare else subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, text=True)
    bare_out = node.stdout.readline() if bare else ''
    _, status, usage = os.wait4(node.pid, 0)
    node.returncode = os.waitstatus_to_exitcode(status)
    wall = time.monotonic() - wall0
    if fuzzing is not None:
        fuzzing.send_signal(signal.SIGINT)
        fuzzing.wait(30)
    try:
        out, _ = counter.communicate(timeout=seconds + 120)
    except subprocess.TimeoutExpired:
        counter.kill()
        out, _ = counter.communicate()
    span = time.monotonic() - wall_start
    own = children_seconds() - own0 + time.process_time() - self0
    busy = CPUS * span - (idle_seconds() - idle0)
    foreign = 100.0 * max(busy - own, 0.0) / span
    data = json.loads(out) if out.strip() else {'counts': {}, 'spans': {}, 'reports': []}
    if bare:
        final = json.loads(bare_out) if bare_out else {}
    else:
        final = data['reports'][-1] if data['reports'] else {}
    expected = int(round(seconds * rate)) + 1
    spans = data['spans'].values()
    if spans:  # samples a topic missed at the start, before its subscription matched
        first = min(span[0] for span in spans)
        late_start = max(round((span[0] - first) * rate / 1e9) for span in spans)
    else:
        late_start = -1
    counts = [data['counts'].get(topic, 0) for topic in STEP_TOPICS]
    speed = data['counts'].get('vehicle/speed', 0)
    return {
        'rate': rate, 'strategy': f'bare {strategy}' if bare else strategy,
        'exit': node.returncode,
        'achieved': float(final.get('published_steps', 0)) / float(final.get('wall_time_s', 1)),
        'per_topic_min': min(counts) / seconds, 'per_topic_max': max(counts) / seconds,
        'lost': expected - min(counts), 'speed_hz': speed / seconds,
        'late_start': late_start,
        'drift_ms': float(final.get('drift_ms', 'nan')),
        'p50': float(final.get('lag_p50_total_us', 'nan')),
        'p99': float(final.get('lag_p99_total_us', 'nan')),
        'max': float(final.get('lag_max_total_us', 'nan')),
        'wake99': float(final.get('wake_lag_p99_total_us', 'nan')),
        'fifo': bool(final.get('fifo', False)),
        'late': int(final.get('late_steps', -1)), 'skipped': int(final.get('skipped_steps', -1)),
        'cpu': 100.0 * (usage.ru_utime + usage.ru_stime) / wall,
        'foreign': foreign,
        'calm': int(final.get('calm_waits', 0)),
        'diag_cpu': float(final.get('cpu_percent', 'nan')),
        'rejected': sum(int(v) for key, v in final.items()
                        if key.startswith(('road/', 'actuator/')) and key.split('.')[-1]
                        in ('empty', 'wrong_length', 'nan', 'inf', 'too_large',
                            'undecodable')),
    }


def summarise(values: list[float]) -> str:
    """Return the median, the range and the count of ``values`` as text."""
    values = [v for v in values if not math.isnan(v)]
    if not values:
        return 'no pair'
    return (f'median {statistics.median(values):.2f} (range {min(values):.2f}-{max(values):.2f}, '
            f'{len(values)} pairs)')


def main() -> int:
    from ride7dof_ros.ros.config import defaults

    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--seconds', type=float, default=20.0, help='length of each run (s)')
    parser.add_argument('--rates', type=float, nargs='+', default=[500.0, 1000.0, 2000.0])
    parser.add_argument('--strategies', nargs='+', default=['sleep', 'hybrid', 'spin'])
    parser.add_argument('--domain', type=int, default=87,
                        help='ROS_DOMAIN_ID of the first run (the next runs take the next ones)')
    parser.add_argument('--fuzz', action='store_true',
                        help='also run a process that fuzzes both input topics in bursts')
    parser.add_argument('--node-args', nargs='+', default=[], metavar='NAME:=VALUE',
                        help='more parameters of the node')
    parser.add_argument('--repeat', type=int, default=1, help='run everything this many times')
    parser.add_argument('--wait-baseline', action='store_true',
                        help="also run a bare loop that waits as the node's default does")
    parser.add_argument('--subscriber', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--fuzzer', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--timeout', type=float, default=120.0, help=argparse.SUPPRESS)
    parser.add_argument('--bare', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--rate', type=float, default=1000.0, help=argparse.SUPPRESS)
    parser.add_argument('--strategy', default='spin', help=argparse.SUPPRESS)
    parser.add_argument('--realtime-priority', type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.subscriber:
        return subscriber(args)
    if args.bare:
        return bare_loop(args)
    if args.fuzzer:
        return fuzzer(args)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    # A domain of its own for every run, so a process left over from one cannot disturb the next.
    bares = ['bare', 'bare wait'] if args.wait_baseline else ['bare']
    domains = [args.domain + i for i in range(
        args.repeat * len(args.rates) * (len(args.strategies) + len(bares)))]
    wait = defaults()  # the node's default wait, for the bare loop of --wait-baseline
    wait_strategy, wait_priority = wait['wait_strategy'], wait['realtime_priority']
    header = (f'{"rate":>6} {"wait":>11} {"achieved":>9} {"topic/s":>15} {"lost":>5} '
              f'{"@start":>6} {"speed/s":>7} {"drift ms":>8} {"p50 us":>7} {"p99 us":>7} '
              f'{"max us":>8} {"/bare":>5} ' + (f'{"/wait":>5} ' if args.wait_baseline else '')
              + f'{"wake99":>7} '
              f'{"late":>6} {"skip":>5} {"calm":>5} {"cpu %":>6} {"exit":>4} {"load":>5} '
              f'{"foreign":>7}'
              + (f' {"rejected":>8}' if args.fuzz else ''))
    print(f'ride7dof_sim real-time benchmark, {args.seconds:g} s per run, {os.cpu_count()} CPUs, '
          f'load {os.getloadavg()[0]:.2f}')
    print('topic/s: samples per second of the least and the most received per-step topic '
          '(9 sensors + road); lost: samples of the least received one missing (@start: of '
          'them, before its subscription matched); lag: end '
          "of a step's publication (all its messages sent) behind its deadline, wake99: p99 of "
          "its start (node's /diagnostics); /bare: p99 lag over the bare loop's at the same "
          'rate (rclpy publishers alone, spin wait); '
          + (f"/wait: over the bare loop's that waits as the node's default ({wait_strategy}, "
             f'realtime_priority {wait_priority}); ' if args.wait_baseline else '')
          + 'drift: simulated minus wall time at the '
          'end; calm: waits of hybrid that only slept (held back); cpu: the node process; '
          'load: 1-minute load average after the run; foreign: CPU of other processes during '
          'the run (% of one core)'
          + (f'; node parameters: {" ".join(args.node_args)}' if args.node_args else ''))
    print(header)
    ratios: dict[tuple[float, str, str], list[tuple[float, bool]]] = {}
    for rate in [rate for _ in range(args.repeat) for rate in args.rates]:
        baselines: dict[str, dict] = {}
        for strategy in (*bares, *args.strategies):
            env['ROS_DOMAIN_ID'] = str(domains.pop(0))
            if strategy == 'bare':
                r = run_one(rate, 'spin', args.seconds, env, args.fuzz, bare=True)
            elif strategy == 'bare wait':
                r = run_one(rate, wait_strategy, args.seconds, env, args.fuzz, bare=True,
                            realtime_priority=wait_priority)
                r['strategy'] = 'bare wait'
            else:
                wait_name, *own = strategy.split('+')
                r = run_one(rate, wait_name, args.seconds, env, args.fuzz,
                            node_args=(*args.node_args, *own))
                r['strategy'] = strategy
            if strategy in bares:
                baselines[strategy] = r
            if strategy == 'bare wait' and wait_priority and not r['fifo']:
                print('(SCHED_FIFO not permitted: the bare wait loop below waited at the normal '
                      'scheduler)')
            cells = {}
            for base in bares:
                ref = baselines.get(base)
                cells[base] = (r['p99'] / ref['p99'] if ref is not None and ref['p99'] > 0
                               else math.nan)
                if strategy not in bares:
                    quiet = max(r['foreign'], ref['foreign']) <= QUIET_FOREIGN
                    ratios.setdefault((rate, strategy, base), []).append((cells[base], quiet))
            print(f'{r["rate"]:>6g} {r["strategy"]:>11} {r["achieved"]:>9.2f} '
                  f'{r["per_topic_min"]:>7.1f}-{r["per_topic_max"]:<7.1f} {r["lost"]:>5d} '
                  f'{r["late_start"]:>6d} '
                  f'{r["speed_hz"]:>7.2f} {r["drift_ms"]:>8.3f} {r["p50"]:>7.0f} '
                  f'{r["p99"]:>7.0f} {r["max"]:>8.0f} '
                  + ''.join(f'{cells[base]:>5.2f} ' for base in bares)
                  + f'{r["wake99"]:>7.0f} '
                  f'{r["late"]:>6d} {r["skipped"]:>5d} {r["calm"]:>5d} '
                  f'{r["cpu"]:>6.1f} {r["exit"]:>4d} {os.getloadavg()[0]:>5.2f} '
                  f'{r["foreign"]:>7.1f}'
                  + (f' {r["rejected"]:>8d}' if args.fuzz else ''), flush=True)
    if args.repeat > 1:
        print(f"p99 over the p99 of the same round's bare loop ({args.repeat} pairs; quiet: "
              f'neither run with more than {QUIET_FOREIGN:g} % of a core foreign)')
        for (rate, strategy, base), values in ratios.items():
            print(f'{rate:>6g} {strategy:>11} /{base.split()[-1]:<4} '
                  f'{summarise([v for v, _ in values])}; quiet '
                  f'{summarise([v for v, quiet in values if quiet])}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
