"""
``make demo``: the paper's pitch test through the real ROS 2 node, then a gap diagnosis.

1. Starts the simulator node ``ride7dof_ros.ros.node`` as a child process on an isolated ROS
   domain (localhost discovery only) for 6 s of the paper's pitch test (75 mm bump at
   20 km/h), recording to ``out/demo-<time>/pitch_test``; reads the recording back and prints
   the peaks, the impact times found from the recorded road and the ISO 2631-1 comfort figures
   at the body IMU.
2. Emulates a test vehicle with a hidden effect (``ride7dof emulate``) on two train and two
   holdout tests, diagnoses it (``ride7dof gap``) and prints the verdict, where the report is,
   and only then what the hidden effect was.

Run as ``python -m ride7dof_ros.demo [--out DIR] [--effect TEXT] [--skip-node]``. The demo
itself never imports rclpy; only the child node does.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.integrate

from ride7dof_ros import cli
from ride7dof_ros.core.comfort import comfort_summary
from ride7dof_ros.core.sensors import SPRUNG_CHANNELS, UNSPRUNG_CHANNELS
from ride7dof_ros.core.simulation import replay
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis.localization import detect_events
from ride7dof_ros.diagnosis.metrics import body_channels
from ride7dof_ros.emulator import parse_effect
from ride7dof_ros.errors import Ride7dofError
from ride7dof_ros.io.recording import read_recording

#: Simulated seconds the node runs (the scenario lasts 5 s; the last second is at rest).
NODE_DURATION = 6.0
#: Lag (s) beyond which the node would skip publishing steps; large, to keep every sample.
MAX_LAG = 5.0
#: Wall-clock limit for the node process (s).
NODE_TIMEOUT = 90.0
#: Hidden effect of the emulated test vehicle, unless ``--effect`` says otherwise.
DEFAULT_EFFECT = 'damper_asymmetry'
#: A holdout test the train set does not contain: the bump at 30 km/h.
BUMP_30_YAML = """\
name: bump_30kmh
speed: 8.333
duration: 5.0
road: {type: bump, height: 0.075, length: 0.4, ramp: 0.02, start: 8.333, tracks: both}
"""
#: (role, scenario, noise seed) of the emulated recordings.
EMULATED = (('train', 'paper_pitch_test', 11), ('train', 'left_bump', 12),
            ('holdout', 'step', 13), ('holdout', 'bump_30kmh.yaml', 14))


def ros_environment() -> dict[str, str]:
    """
    Return the child node's environment: this one's plus an isolated domain.

    The ROS wheels' ``LD_LIBRARY_PATH`` and bootstrap flag are kept (a copy of
    ``os.environ``); ``ROS_DOMAIN_ID`` is 100 or 101 (outside the tests' 10-99) and discovery
    stays on this machine.
    """
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 2)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


def run_node(recording: Path, log: Path) -> float:
    """
    Run the pitch test through the ROS 2 node into ``recording``; return the wall time (s).

    Raises
    ------
    Ride7dofError
        When the node fails, hangs or leaves no recording (its log is in ``log``).
    """
    # max_lag: on a busy machine publish late steps rather than skip them (a complete
    # recording matters more here than strict real time; the node reports the late count).
    cmd = [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args',
           '-p', 'scenario:=paper_pitch_test', '-p', f'duration:={NODE_DURATION}',
           '-p', f'max_lag:={MAX_LAG}', '-p', f'record_path:={recording}']
    start = time.monotonic()
    with open(log, 'w') as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=ros_environment())
        try:
            code = proc.wait(timeout=NODE_TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            raise Ride7dofError(f'the node did not finish within {NODE_TIMEOUT:.0f} s; '
                                f'see {log}') from None
    if code != 0 or not recording.exists():
        tail = ' | '.join(log.read_text().strip().splitlines()[-3:])
        raise Ride7dofError(f'the node exited with code {code}'
                            f'{"" if recording.exists() else " and no recording"}: {tail} '
                            f'(full log: {log})')
    return time.monotonic() - start


def node_counts(log: Path) -> str:
    """Return the node's step counts from its log, like ``'; 6001 steps, 12 late'``."""
    found = re.search(r'stopped after (\d+) steps.*late (\d+), skipped (\d+)', log.read_text())
    if not found:
        return ''
    steps, late, skipped = found.groups()
    return f'; {steps} steps, {late} published late, {skipped} skipped'


def _quiet_mean(values: np.ndarray, time_s: np.ndarray, until: float) -> float:
    """Return the mean of ``values`` before ``until`` (the rest level), else the first 0.2 s."""
    before = time_s < until
    if before.sum() < 10:
        before = time_s < 0.2
    return float(np.mean(values[before]))


def pitch_test_figures(trace: Trace, params: VehicleParams | None = None) -> dict[str, float]:
    """
    Return the headline figures of a recording of a bump test.

    Heave is reconstructed from the four corner accelerometers (least squares, minus the rest
    level before the front impact) integrated twice, and compared with the nominal model
    replayed on the recorded road; peaks are taken about the rest level before the front
    impact. Comfort figures are those of :func:`ride7dof_ros.core.comfort.comfort_summary`.
    """
    params = params if params is not None else VehicleParams()
    events = detect_events(trace)
    t = trace.time
    front = events.get('front_impact', 0.0)
    rear = events.get('rear_impact', front)
    out = {'front_impact': events.get('front_impact', float('nan')),
           'rear_impact': events.get('rear_impact', float('nan'))}

    def peak(name: str) -> float:
        values = trace.channels[name]
        return float(np.max(np.abs(values - _quiet_mean(values, t, front - 0.05))))

    heave_acc = body_channels(trace, params).channels['body_heave']
    heave_acc = heave_acc - _quiet_mean(heave_acc, t, front - 0.05)
    velocity = scipy.integrate.cumulative_trapezoid(heave_acc, t, initial=0.0)
    heave = scipy.integrate.cumulative_trapezoid(velocity, t, initial=0.0)
    near = (t >= front) & (t <= min(t[-1], rear + 1.5))
    out['peak_heave'] = float(np.max(np.abs(heave[near]))) if near.any() else float('nan')
    out['peak_heave_model'] = float(np.max(np.abs(replay(trace, params).states[:, 0])))
    out['peak_pitch_rate'] = peak('imu_wy')
    out['peak_body_accel'] = peak('imu_az')
    out['peak_corner_accel'] = max(peak(c) for c in SPRUNG_CHANNELS)
    out['peak_wheel_accel'] = max(peak(c) for c in UNSPRUNG_CHANNELS)
    out.update({f'comfort_{k}': v for k, v in comfort_summary(trace).items()
                if k in ('a_wx', 'a_wz', 'a_v', 'vdv_z', 'vdv_total', 'comfort')})
    return out


def print_summary(recording: Path, trace: Trace, figures: dict) -> None:
    """Print the pitch-test figures."""
    print(f'recording: {recording} ({trace.time[-1]:.2f} s, {trace.rate_hz:.0f} Hz, '
          f'{len(trace.channels)} channels)')
    print(f'  impacts (from the recorded road): front {figures["front_impact"]:.3f} s, '
          f'rear {figures["rear_impact"]:.3f} s '
          f'(gap {figures["rear_impact"] - figures["front_impact"]:.3f} s)')
    print(f'  peak heave {1000 * figures["peak_heave"]:.1f} mm from the corner accelerometers '
          f'(model on the recorded road: {1000 * figures["peak_heave_model"]:.1f} mm)')
    print(f'  peak pitch rate {figures["peak_pitch_rate"]:.3f} rad/s; peak vertical '
          f'acceleration: body IMU {figures["peak_body_accel"]:.2f}, body corners '
          f'{figures["peak_corner_accel"]:.2f}, wheels {figures["peak_wheel_accel"]:.2f} m/s^2')
    print(f'  ISO 2631-1 at the body IMU: a_wz {figures["comfort_a_wz"]:.3f} m/s^2 (W_k), '
          f'a_wx {figures["comfort_a_wx"]:.3f} m/s^2 (W_d), a_v {figures["comfort_a_v"]:.3f} '
          f'm/s^2 ({figures["comfort_comfort"]}), VDV_z {figures["comfort_vdv_z"]:.3f} '
          f'm/s^1.75')


def emulate_and_diagnose(out: Path, effect: str) -> dict:
    """Emulate the hidden-effect recordings, run ``ride7dof gap`` and return the report."""
    (out / 'bump_30kmh.yaml').write_text(BUMP_30_YAML)
    dirs: dict[str, list[str]] = {'train': [], 'holdout': []}
    for i, (role, scenario, seed) in enumerate(EMULATED):
        scenario_arg = str(out / scenario) if scenario.endswith('.yaml') else scenario
        target = out / 'test_vehicle' / f'{role}{i + 1}_{Path(scenario).stem}'
        target.parent.mkdir(parents=True, exist_ok=True)
        labels = out / 'labels' / f'{target.name}.labels.json'
        labels.parent.mkdir(parents=True, exist_ok=True)
        code = cli.main(['emulate', scenario_arg, '--effect', effect, '--seed', str(seed),
                         '--out', str(target), '--labels', str(labels)])
        if code != 0:
            raise Ride7dofError(f'ride7dof emulate {scenario} failed (exit {code})')
        dirs[role].append(str(target))
    report_dir = out / 'gap_report'
    print(f'diagnosing: ride7dof gap --train {" ".join(dirs["train"])} --holdout '
          f'{" ".join(dirs["holdout"])} --out {report_dir}', flush=True)
    code = cli.main(['gap', '--train', *dirs['train'], '--holdout', *dirs['holdout'],
                     '--out', str(report_dir)])
    if code != 0:
        raise Ride7dofError(f'ride7dof gap failed (exit {code})')
    return json.loads((report_dir / 'report.json').read_text())


def main(argv: list[str] | None = None) -> int:
    """Run the demo; return the exit code."""
    parser = argparse.ArgumentParser(prog='python -m ride7dof_ros.demo',
                                     description=__doc__.split('\n')[1])
    parser.add_argument('--out', type=Path, help='output folder (default out/demo-<time>)')
    parser.add_argument('--effect', default=DEFAULT_EFFECT,
                        help=f'hidden effect of the test vehicle (default {DEFAULT_EFFECT})')
    parser.add_argument('--skip-node', action='store_true',
                        help='skip the ROS 2 node part (no ROS needed)')
    args = parser.parse_args(argv)
    out = args.out or Path('out') / f'demo-{time.strftime("%Y%m%d-%H%M%S")}'
    started = time.monotonic()
    code = 0
    try:
        hidden = parse_effect(args.effect).name
        out.mkdir(parents=True, exist_ok=False)
    except (Ride7dofError, OSError) as err:
        print(f'demo: error: {err}', file=sys.stderr)
        return 2
    if not args.skip_node:
        print(f"== 1. the paper's pitch test through the ROS 2 node ({NODE_DURATION:g} s, "
              f'real time)', flush=True)
        recording = out / 'pitch_test'
        try:
            wall = run_node(recording, out / 'node.log')
            trace = read_recording(recording)
            print(f'node finished in {wall:.1f} s{node_counts(out / "node.log")} '
                  f'(log: {out / "node.log"})')
            print_summary(recording, trace, pitch_test_figures(trace))
        except (Ride7dofError, OSError) as err:
            # Go on with the offline part, which needs no ROS.
            print(f'demo: error in the node part: {err}', file=sys.stderr)
            code = 1
    print('\n== 2. a test vehicle with a hidden effect: 2 train + 2 holdout recordings, '
          'gap diagnosis', flush=True)
    try:
        report = emulate_and_diagnose(out, args.effect)
        found = hidden in report['verdict']
        print(f'hidden effect (labels in {out / "labels"}): {hidden} -> '
              f'{"found" if found else "NOT found"} (verdict {json.dumps(report["verdict"])})')
    except (Ride7dofError, OSError) as err:
        print(f'demo: error: {err}', file=sys.stderr)
        return 2
    print(f'\ndemo done in {time.monotonic() - started:.0f} s; everything is in {out}')
    return code


if __name__ == '__main__':
    sys.exit(main())
