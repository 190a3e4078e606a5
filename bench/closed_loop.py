# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Closed-loop benchmark: the simulator and ``ride7dof_controller`` as two processes at 1 kHz.

For each scenario (the paper's pitch test and an ISO 8608 class C road at 20 m/s) and each law
(passive, skyhook, LQR) it starts the controller, then the node ``ride7dof_sim`` with
``record_path`` (noise on, the defaults), in a ROS domain of its own, and meanwhile takes every
command on ``actuator/forces`` in this process (a polled subscription, so that none is missed
as the recorder's own reader may shed them). From the commands, labelled with the stamp of the
sensor sample they reacted to, and the recording's ``applied/actuator_forces``, stamped per
step, it gives:

* the loop delay: for each step at which a new command took effect, the applied step's stamp
  minus the stamp of the sample that command reacted to, in steps and ms (a command is found
  by its four values, exactly as sent: the latest command with those values sent for a sample
  before the step); its distribution (median, p90, p99, max);
* lost commands: commands sent (all of them, as this process took them) that the node did not
  accept (its last ``/diagnostics`` report, recorded with ``record_diagnostics``: counts of
  ``actuator/forces`` accepted, dropped from a full queue, rejected), less those for the last
  two samples, which come after the node stopped taking input; apart from them, *overtaken*:
  commands accepted but never applied, because a newer one came before their step (the node
  applies the newest command per step); the controller's own counts (samples, commands,
  superseded, watchdog) from its last words on stderr;
* from the recording: ISO 2631-1 ``a_wz`` and ``VDV_z`` of the recorded body IMU
  (``core.comfort``), and the peak suspension travel and r.m.s. dynamic tire load of the model
  replayed on the recorded road and applied forces (``core.simulation.replay``: the node's own
  model, so its states at the samples).

The pitch test's bump comes 3 s after the start (:data:`PITCH_YAML`) instead of 1 s, so that
the controller has discovered the new node's publishers before it (1-1.5 s, measured here).
The baseline, in the same run: the same law with the same estimator in the loop offline with
zero delay (``core.control.closed_loop`` stepping ``core.simulation.Stepper``, sensor noise of
the same levels), and once more with the median delay the ROS run measured, so that the cost
of running over ROS 2 is a ratio. Passive commands are all zero: their delay has no
meaning, and the node publishes no applied force for them.

Writes ``closed_loop.json``, the comfort table ``closed_loop.md`` and the plot
``closed_loop.png`` (body acceleration on the ISO road, passive against skyhook and LQR, from
the ROS recordings) into ``--out``.

Usage::

    .venv/bin/python bench/closed_loop.py --out DIR [--laws passive skyhook lqr]
                                          [--scenarios pitch iso] [--domain N]

Targets (issue 24): delay median <= 2 steps, 0 lost commands, skyhook and LQR each cut ``a_wz``
on the ISO road by >= 25 % against passive within :data:`TRAVEL_LIMIT`, the ROS run within
10 % of the zero-delay offline run. Timing depends on the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ride7dof_ros.core import control
from ride7dof_ros.core.comfort import comfort_summary
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import SensorNoise
from ride7dof_ros.core.simulation import replay
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io.recording import read_recording

RATE_HZ = 1000.0
#: Suspension travel both controlled laws must stay within (m): half of a passenger car's
#: usual +-0.08-0.1 m, two and a half times what the passive car uses on the ISO road.
TRAVEL_LIMIT = 0.05
ISO_YAML = """name: iso8608_c_20
speed: 20.0
duration: 11.0
road: {type: iso8608, road_class: C, length: 220.0, seed: 8608}
"""
#: The paper's pitch test (INTERFACE.md: 75 mm, 0.4 m, 20 km/h), its front wheels on the bump 3 s
#: after the start instead of 1 s: a new node's publishers reach a running controller 1-1.5 s
#: after its first step (DDS discovery, measured here), and the bump must find it working.
PITCH_YAML = """name: paper_pitch_test_3s
speed: 5.556
duration: 7.0
road: {type: bump, height: 0.075, length: 0.4, ramp: 0.02, start: 16.667, tracks: both}
"""
SCENARIOS = {'pitch': ('paper_pitch_test_3s.yaml', PITCH_YAML),
             'iso': ('iso8608_c_20.yaml', ISO_YAML)}


def metrics(trace, params: VehicleParams) -> dict:
    """Return a_wz, VDV_z, peak travel and r.m.s. dynamic tire load of a trace with states."""
    model = RideModel(params)
    comfort = comfort_summary(trace)
    x = trace.states
    zs = x[:, :3] @ model.corner_map.T
    zu = x[:, 3:7]
    travel = zu - zs
    tire = params.kt * (trace.road - zu)
    return {'a_wz': comfort['a_wz'], 'vdv_z': comfort['vdv_z'],
            'travel_peak': float(np.abs(travel).max()),
            'tire_rms': float(np.sqrt(np.mean(tire ** 2))),
            'force_peak': float(np.abs(trace.forces).max())}


class Collector:
    """Every ``actuator/forces`` message of a domain, taken by this process (label, values)."""

    def __init__(self, domain: int) -> None:
        import rclpy
        from rclpy.callback_groups import CallbackGroup
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray

        class Polled(CallbackGroup):
            def can_execute(self, entity) -> bool:
                return False

            def beginning_execution(self, entity) -> bool:
                return False

        self.rclpy, self.type = rclpy, Float64MultiArray
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('closed_loop_collector', context=self.context)
        qos = QoSProfile(depth=100000, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
        self.sub = self.node.create_subscription(Float64MultiArray, 'actuator/forces',
                                                 lambda msg: None, qos, callback_group=Polled())
        self.messages: list[tuple[str, tuple[float, ...]]] = []

    def drain(self) -> None:
        """Take every queued command."""
        handle = self.sub.handle
        while True:
            with handle:
                taken = handle.take_message(self.type, False)
            if taken is None:
                return
            msg = taken[0]
            label = msg.layout.dim[0].label if msg.layout.dim else ''
            self.messages.append((label, tuple(float(v) for v in msg.data)))

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def applied_forces(path: Path) -> tuple[list[tuple[int, tuple[float, ...]]], dict]:
    """
    Return the recorded ``applied/actuator_forces`` as ``(stamp ns, forces)``, and its inputs.

    The second value: the ``actuator/forces.*`` counts of the node's last ``/diagnostics``
    report (``accepted``, ``dropped``, the rejections by reason).
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from ride7dof_ros.io.cdr import parse_applied_label

    out, counts = [], {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections
                 if c.topic in ('/applied/actuator_forces', '/diagnostics')]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/diagnostics':
                for status in msg.status:
                    found = {kv.key.split('.', 1)[1]: int(kv.value) for kv in status.values
                             if kv.key.startswith('actuator/forces.')}
                    if found:
                        counts = found
                continue
            stamp = parse_applied_label(msg.layout.dim[0].label)
            out.append((stamp, tuple(float(v) for v in msg.data)))
    return sorted(out), counts


def loop_delay(commands, applied, dt_ns: int, node_counts: dict) -> dict:
    """Return the delay distribution (steps, ms) and the lost commands (see the module doc)."""
    from ride7dof_ros.ros.controller import parse_command_label

    sent: dict[tuple[float, ...], list[int]] = {}
    labels = []
    for label, values in commands:
        parsed = parse_command_label(label)
        if parsed is not None:
            labels.append(parsed[1])
        if parsed is not None and parsed[0] == 'sample':
            sent.setdefault(values, []).append(parsed[1])
    delays, used = [], set()
    previous = None
    for stamp, values in applied:
        if values != previous and values in sent:
            samples = [s for s in sent[values] if s < stamp]
            if samples:
                delays.append((stamp - max(samples)) / dt_ns)
                used.add(values)
        previous = values
    sent_count = sum(len(v) for v in sent.values())
    applied_values = {values for _, values in applied}
    overtaken = sum(len(s) for values, s in sent.items() if values not in applied_values)
    accepted = node_counts.get('accepted', 0)
    refused = sum(v for k, v in node_counts.items() if k not in ('accepted', 'timeouts'))
    # Every command on the topic (the watchdog's zeros too) counts; those labelled with one of
    # the last two samples come after the node stopped taking input (the watchdog's once the
    # node has stopped among them), so they cannot be applied.
    last = applied[-1][0] if applied else 0
    tail = sum(1 for stamp in labels if stamp >= last - 2 * dt_ns)
    lost = len(labels) - tail - accepted
    out = {'commands': sent_count, 'published': len(labels), 'accepted': accepted,
           'dropped_or_rejected': refused, 'after_the_end': tail, 'lost': lost,
           'not_applied': overtaken, 'delays': len(delays)}
    if not delays:
        return out
    steps = np.round(np.asarray(delays)).astype(int)
    hist = {int(k): int(v) for k, v in zip(*np.unique(steps, return_counts=True))}
    pct = {p: float(np.percentile(delays, p)) for p in (50, 90, 99)}
    return out | {'median_steps': pct[50], 'p90_steps': pct[90], 'p99_steps': pct[99],
                  'max_steps': float(np.max(delays)), 'median_ms': pct[50] * dt_ns / 1e6,
                  'p99_ms': pct[99] * dt_ns / 1e6, 'histogram_steps': hist}


def _wait_for(path: Path, text: str, proc: subprocess.Popen, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and text in path.read_text():
            return
        if proc.poll() is not None:
            raise RuntimeError(f'{proc.args[2]} ended: {path.read_text()[-2000:]}')
        time.sleep(0.1)
    raise RuntimeError(f'{text!r} not in {path} after {timeout} s')


def ros_run(scenario: str, duration: float, law: str, out: Path, domain: int) -> dict:
    """Run node and controller over ROS 2; return the measured figures and the recording."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    record = out / f'ros_{Path(scenario).stem}_{law}'
    ctl_err = out / f'{record.name}.controller.err'
    node_err = out / f'{record.name}.node.err'
    collector = Collector(domain)
    with open(ctl_err, 'w') as err:
        ctl = subprocess.Popen([sys.executable, '-m', 'ride7dof_ros.ros.controller',
                                '--ros-args', '-p', f'law:={law}', '-p', f'rate_hz:={RATE_HZ}'],
                               env=env, stdout=subprocess.DEVNULL, stderr=err)
    try:
        _wait_for(ctl_err, 'subscribed to', ctl, 120.0)
        with open(node_err, 'w') as err:
            node = subprocess.Popen([sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args',
                                     '-p', f'scenario:={scenario}', '-p', f'duration:={duration}',
                                     '-p', f'rate_hz:={RATE_HZ}', '-p',
                                     f'record_path:={record}', '-p',
                                     'record_diagnostics:=true'],
                                    env=env, stdout=subprocess.DEVNULL, stderr=err)
        while node.poll() is None:
            collector.drain()
            time.sleep(0.05)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            collector.drain()
            time.sleep(0.05)
        if node.returncode != 0:
            raise RuntimeError(f'the node exited with {node.returncode}: '
                               f'{node_err.read_text()[-2000:]}')
    finally:
        if ctl.poll() is None:
            ctl.send_signal(signal.SIGINT)
            try:
                ctl.wait(20)
            except subprocess.TimeoutExpired:
                ctl.kill()
                ctl.wait()
        collector.close()
    words = [line for line in ctl_err.read_text().splitlines()
             if line.startswith('ride7dof_controller: samples')]
    counts = {}
    if words:
        for item in words[-1].split(': ', 1)[1].split(', '):
            key, value = item.rsplit(' ', 1)
            counts[key] = int(value)
    late = [line for line in node_err.read_text().splitlines() if 'stopped after' in line]
    node_words = late[-1].split('] ', 2)[-1] if late else ''
    try:
        trace = read_recording(record)
    except RecordingError as err:  # the recorder missed samples: no figures from this run
        return {'error': str(err), 'controller': counts, 'node': node_words,
                'recording': str(record)}
    params = VehicleParams()
    figures = metrics(replay(trace, params), params) | {
        'a_wz': comfort_summary(trace)['a_wz'], 'vdv_z': comfort_summary(trace)['vdv_z']}
    applied, node_counts = applied_forces(record)
    delay = (loop_delay(collector.messages, applied, int(1e9 / RATE_HZ), node_counts)
             if law != 'passive' else {'commands': len(collector.messages)} | node_counts)
    return {'figures': figures, 'delay': delay, 'controller': counts, 'node': node_words,
            'recording': str(record), 'trace': trace}


def _ratio(a: float, b: float) -> float | None:
    return a / b if b else None


def write_table(results: dict, path: Path) -> None:
    """Write the comfort and delay table as markdown."""
    rows = ['| scenario | law | run | a_wz (m/s²) | VDV_z (m/s^1.75) | peak travel (m) | '
            'tire load r.m.s. (N) | delay median / p99 / max (steps) | lost / sent (overtaken) |',
            '|---|---|---|---|---|---|---|---|---|']
    for scen, laws in results.items():
        for law, runs in laws.items():
            for run in ('offline', 'offline_delayed', 'ros'):
                if run not in runs or 'figures' not in runs[run]:
                    continue
                f = runs[run]['figures']
                d = runs[run].get('delay', {})
                delay = (f'{d["median_steps"]:.1f} / {d["p99_steps"]:.1f} / {d["max_steps"]:.0f}'
                         if 'median_steps' in d else '-')
                lost = (f'{d["lost"]} / {d["published"]} ({d["not_applied"]})' if 'lost' in d
                        else '-')
                label = ('offline, no delay' if run == 'offline' else 'ROS 2' if run == 'ros'
                         else f'offline, {runs[run]["delay_steps"]} steps of delay')
                rows.append(f'| {scen} | {law} | {label} | {f["a_wz"]:.4f} | {f["vdv_z"]:.4f} | '
                            f'{f["travel_peak"]:.4f} | {f["tire_rms"]:.1f} | {delay} | {lost} |')
    path.write_text('\n'.join(rows) + '\n')


def plot(results: dict, path: Path) -> None:
    """Plot the body IMU's vertical acceleration on the ISO road: passive against the laws."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    runs = results.get('iso', {})
    fig, ax = plt.subplots(figsize=(9, 4))
    for law, style in (('passive', dict(color='0.6', lw=1.0)), ('skyhook', dict(lw=0.8)),
                       ('lqr', dict(lw=0.8))):
        if law in runs and 'trace' in runs[law]['ros']:
            trace = runs[law]['ros']['trace']
            a = trace.channels['imu_az'] - np.nanmean(trace.channels['imu_az'])
            ax.plot(trace.time, a, label=f'{law} (a_wz {runs[law]["ros"]["figures"]["a_wz"]:.3f})',
                    **style)
    ax.set_xlabel('time (s)')
    ax.set_ylabel('body vertical acceleration (m/s²)')
    ax.set_title('ISO 8608 class C road at 20 m/s, node and controller over ROS 2 at 1 kHz')
    ax.legend(loc='upper right')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    """Run the benchmark; print and write its results."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, required=True, help='new or empty output folder')
    parser.add_argument('--laws', nargs='+', default=list(control.LAWS), choices=control.LAWS)
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument('--domain', type=int, default=120 + os.getpid() % 60,
                        help='ROS_DOMAIN_ID of the first run (the next runs take the next ones)')
    args = parser.parse_args()
    out = args.out.absolute()
    out.mkdir(parents=True, exist_ok=True)
    for file, text in SCENARIOS.values():
        (out / file).write_text(text)
    params = VehicleParams()
    git = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                         text=True, cwd=Path(__file__).resolve().parents[1]).stdout.strip()
    print(f'closed loop at {RATE_HZ:g} Hz, commit {git}, {os.cpu_count()} CPUs, load '
          f'{os.getloadavg()[0]:.2f}', flush=True)
    results: dict = {}
    domain = args.domain
    for key in args.scenarios:
        name = str(out / SCENARIOS[key][0])
        scenario = load_scenario(name)
        results[key] = {}
        for law in args.laws:
            settings = control.ControllerSettings(law=law, rate_hz=RATE_HZ)
            t0 = time.monotonic()
            offline = control.closed_loop(scenario, settings, params, noise=SensorNoise())
            runs = {'offline': {'figures': metrics(offline, params)}}
            ros = ros_run(name, scenario.duration, law, out, domain)
            domain += 1
            runs['ros'] = ros
            if 'error' in ros:
                results[key][law] = runs
                print(f'{key:5s} {law:8s} ROS run without figures: {ros["error"]}; controller '
                      f'{ros["controller"]}; node: {ros["node"]}', flush=True)
                continue
            median = ros['delay'].get('median_steps')
            if median is not None:
                steps = int(round(median))
                delayed = control.closed_loop(scenario, settings, params, noise=SensorNoise(),
                                              delay_steps=steps)
                runs['offline_delayed'] = {'figures': metrics(delayed, params),
                                           'delay_steps': steps}
            ratio = {k: _ratio(ros['figures'][k], runs['offline']['figures'][k])
                     for k in ('a_wz', 'vdv_z', 'travel_peak', 'tire_rms')}
            runs['ros_over_offline'] = ratio
            results[key][law] = runs
            d = ros['delay']
            print(f'{key:5s} {law:8s} a_wz offline {runs["offline"]["figures"]["a_wz"]:.4f} '
                  f'ROS {ros["figures"]["a_wz"]:.4f} (x{ratio["a_wz"]:.3f}), travel '
                  f'{ros["figures"]["travel_peak"]:.4f} m, tire {ros["figures"]["tire_rms"]:.0f} N'
                  + (f', delay median {d["median_steps"]:.1f} p99 {d["p99_steps"]:.1f} max '
                     f'{d["max_steps"]:.0f} steps, lost {d["lost"]}/{d["published"]}, '
                     f'not applied {d["not_applied"]}'
                     if 'median_steps' in d else '')
                  + f'; controller {ros["controller"]}; node: {ros["node"]} '
                  f'({time.monotonic() - t0:.0f} s)', flush=True)
    for key, laws in results.items():
        if 'passive' in laws:
            base = laws['passive']
            for law in laws:
                for run in ('offline', 'ros'):
                    if 'figures' in laws[law][run] and 'figures' in base[run]:
                        laws[law][run]['figures']['a_wz_vs_passive'] = (
                            laws[law][run]['figures']['a_wz'] / base[run]['figures']['a_wz'])
    write_table(results, out / 'closed_loop.md')
    plot(results, out / 'closed_loop.png')

    def plain(data):
        return ({key: value for key, value in data.items() if key != 'trace'}
                if isinstance(data, dict) else data)

    summary = {'commit': git, 'rate_hz': RATE_HZ, 'travel_limit': TRAVEL_LIMIT,
               'cpus': os.cpu_count(), 'load': os.getloadavg()[0],
               'date': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
               'results': {k: {law: {run: plain(data) for run, data in runs.items()}
                               for law, runs in laws.items()} for k, laws in results.items()}}
    (out / 'closed_loop.json').write_text(json.dumps(summary, indent=1, default=float))
    print((out / 'closed_loop.md').read_text())
    for key, laws in results.items():
        for law in ('skyhook', 'lqr'):
            if law in laws and 'a_wz_vs_passive' in laws[law]['ros'].get('figures', {}):
                f = laws[law]['ros']['figures']
                print(f'{key} {law}: a_wz {100 * (1 - f["a_wz_vs_passive"]):.1f} % below passive '
                      f'over ROS, peak travel {f["travel_peak"]:.4f} m (limit {TRAVEL_LIMIT} m)')
    print(f'wrote {out}/closed_loop.md, closed_loop.json, closed_loop.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
