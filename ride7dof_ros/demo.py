# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``make demo``: the seed's own figures through the real ROS 2 node, then its own sim-to-real gap.

1. Runs the simulator node ``ride7dof_ros.ros.node`` as a child process on an isolated ROS
   domain (localhost discovery only) for 6 s of the paper's pitch test (75 mm bump at
   20 km/h), twice: with the published vehicle (Table 1, ``config/vehicle_nominal.yaml``) and
   with the paper-figures vehicle (``config/vehicle_paper_figures.yaml``: K_t 230 kN/m), each
   recording to ``out/demo-<time>/pitch_test_<vehicle>``. Reads the recordings back, prints
   the peaks, impact times and ISO 2631-1 comfort figures, and draws the seed's Figs. 2-5 from
   both (``paper_figures.png``) with the peaks beside the paper's axis ranges
   (docs/paper_figures.md).
2. The headline gap case: a car with the realistic tire (K_t 230 kN/m, emulated, two train and
   two holdout tests) diagnosed against the published nominal (``ride7dof gap``); prints the
   verdict and the fitted K_t, and draws the figures of the recording against the nominal
   model (``gap_before.png``) and against the model with the accepted effects
   (``gap_after.png``).
3. A test vehicle with a hidden effect (``--effect``), diagnosed the same way; prints the
   verdict and only then what the hidden effect was.

Run as ``python -m ride7dof_ros.demo [--out DIR] [--effect TEXT] [--skip-node]
[--skip-hidden]``. The demo itself never imports rclpy; only the child node does.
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
from ride7dof_ros.commands.figures import draw_paper_figures
from ride7dof_ros.core.comfort import comfort_summary
from ride7dof_ros.core.paper import PaperSignals, paper_signals, peak_table, plausibility
from ride7dof_ros.core.sensors import SPRUNG_CHANNELS, UNSPRUNG_CHANNELS
from ride7dof_ros.core.simulation import replay
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import FIELD_NAMES, VehicleParams
from ride7dof_ros.diagnosis.candidates import build, get_candidates
from ride7dof_ros.diagnosis.localization import detect_events
from ride7dof_ros.diagnosis.metrics import body_channels
from ride7dof_ros.diagnosis.plant import PlantConfig, predict
from ride7dof_ros.emulator import parse_effect
from ride7dof_ros.errors import DiagnosisError, Ride7dofError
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
#: The package's config folder (source tree or installed share).
CONFIG = Path(__file__).resolve().parents[1] / 'config'
#: The two vehicles of the paper's figures: label, YAML file name.
PAPER_VEHICLES = (('published', 'Table 1 as published (K_t 23 kN/m)', 'vehicle_nominal.yaml'),
                  ('kt230', 'K_t 230 kN/m, all else Table 1', 'vehicle_paper_figures.yaml'))
#: The realistic tire of the headline gap case, as a hidden parameter error.
KT_EFFECT = 'parameter:kt=230000'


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


def config_file(name: str) -> Path:
    """
    Return a file of the package's config folder (the source tree's, else the installed one).

    Raises
    ------
    Ride7dofError
        When neither has it.
    """
    if (CONFIG / name).is_file():
        return CONFIG / name
    looked = [str(CONFIG)]
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('ride7dof_ros')) / 'config'
        if (share / name).is_file():
            return share / name
        looked.append(str(share))
    except (ImportError, LookupError, OSError, ValueError) as err:
        # Not installed through colcon (PackageNotFoundError is a KeyError, a missing
        # AMENT_PREFIX_PATH an EnvironmentError).
        looked.append(f'no installed share folder: {err}')
    raise Ride7dofError(f'cannot find config/{name} (looked in {"; ".join(looked)})')


def vehicle_arguments(params: VehicleParams) -> list[str]:
    """Return the node's ``-p vehicle.<name>:=<value>`` arguments for a vehicle."""
    out = []
    for name in FIELD_NAMES:
        out += ['-p', f'vehicle.{name}:={float(getattr(params, name))!r}']
    return out


def run_node(recording: Path, log: Path, params: VehicleParams | None = None, *,
             duration: float = NODE_DURATION, env: dict[str, str] | None = None) -> float:
    """
    Run the pitch test through the ROS 2 node into ``recording``; return the wall time (s).

    ``params`` (nominal by default) go to the node as its ``vehicle.*`` parameters; the node
    runs ``duration`` simulated seconds in ``env`` (by default :func:`ros_environment`).

    Raises
    ------
    Ride7dofError
        When the node fails, hangs or leaves no recording (its log is in ``log``).
    """
    # max_lag: on a busy machine publish late steps rather than skip them (a complete
    # recording matters more here than strict real time; the node reports the late count).
    # Ground truth on: the recording then holds /tf, the travel and the tire loads that
    # config/foxglove_layout.json shows.
    cmd = [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args',
           '-p', 'scenario:=paper_pitch_test', '-p', f'duration:={float(duration)}',
           '-p', f'max_lag:={MAX_LAG}', '-p', f'record_path:={recording}',
           *(arg for name in ('odom', 'joint_states', 'tire_loads')
             for arg in ('-p', f'ground_truth.{name}:=true')),
           *vehicle_arguments(params if params is not None else VehicleParams())]
    start = time.monotonic()
    with open(log, 'w') as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                env=env if env is not None else ros_environment())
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


def emulate_and_diagnose(out: Path, effect: str,
                         vehicle: Path | None = None) -> tuple[dict, dict[str, list[str]]]:
    """
    Emulate the recordings of a test vehicle with ``effect``, run ``ride7dof gap`` on them.

    Returns the report and the recording folders by role (``train``, ``holdout``).
    """
    out.mkdir(parents=True, exist_ok=True)
    (out / 'bump_30kmh.yaml').write_text(BUMP_30_YAML)
    dirs: dict[str, list[str]] = {'train': [], 'holdout': []}
    extra = ['--vehicle', str(vehicle)] if vehicle is not None else []
    for i, (role, scenario, seed) in enumerate(EMULATED):
        scenario_arg = str(out / scenario) if scenario.endswith('.yaml') else scenario
        target = out / 'test_vehicle' / f'{role}{i + 1}_{Path(scenario).stem}'
        target.parent.mkdir(parents=True, exist_ok=True)
        labels = out / 'labels' / f'{target.name}.labels.json'
        labels.parent.mkdir(parents=True, exist_ok=True)
        code = cli.main(['emulate', scenario_arg, '--effect', effect, '--seed', str(seed),
                         '--out', str(target), '--labels', str(labels), *extra])
        if code != 0:
            raise Ride7dofError(f'ride7dof emulate {scenario} failed (exit {code})')
        dirs[role].append(str(target))
    report_dir = out / 'gap_report'
    print(f'diagnosing: ride7dof gap --train {" ".join(dirs["train"])} --holdout '
          f'{" ".join(dirs["holdout"])} --out {report_dir}', flush=True)
    code = cli.main(['gap', '--train', *dirs['train'], '--holdout', *dirs['holdout'],
                     '--out', str(report_dir), *extra])
    if code != 0:
        raise Ride7dofError(f'ride7dof gap failed (exit {code})')
    return json.loads((report_dir / 'report.json').read_text()), dirs


def accepted_model(report: dict, params: VehicleParams) -> PlantConfig:
    """
    Return the nominal model with the report's accepted effects at their fitted values.

    Raises
    ------
    DiagnosisError
        When an accepted effect or one of its parameters is unknown to this version.
    """
    config = PlantConfig(params=params)
    for name in report['verdict']:
        if name == 'unexplained':
            continue
        fitted = dict(report['effect_params'].get(name, {}))
        candidate = get_candidates([name], params)[0]
        if name.startswith('parameter:') and fitted.get(candidate.names[0]) is None \
                and fitted.get('scale') is not None:
            # Only the ratio is determined (no force reference): the value given the nominal.
            fitted[candidate.names[0]] = fitted['scale'] * candidate.neutral[0]
        try:
            values = [float(fitted[key]) for key in candidate.names]
            choice = {key: _number(fitted[key]) for key in candidate.choices}
        except KeyError as err:
            raise DiagnosisError(f'the report gives no fitted {err} for {name}') from err
        except TypeError as err:
            raise DiagnosisError(f'the report gives {name} only as a ratio (no absolute '
                                 f'value: {fitted})') from err
        config = build(candidate, config, values, choice)
    return config


def _number(value: float) -> float | int:
    """Return an integral float as an int (a discrete choice such as a filter order)."""
    return int(value) if float(value).is_integer() else float(value)


def kt_finding(report: dict, nominal: VehicleParams) -> str:
    """Say what the diagnosis made of the tire: accepted or not, the fitted K_t and its rank."""
    ranking = report['ranking']
    rows = [(i, row) for i, row in enumerate(ranking) if row['effect'] == 'parameter:kt']
    accepted = 'parameter:kt' in report['verdict']
    if accepted:
        fitted = report['effect_params']['parameter:kt']
    elif rows:
        fitted = rows[0][1]['params']
    else:
        return 'parameter:kt was not among the candidates tried'
    value = fitted.get('kt')
    rank = f'ranked {rows[0][0] + 1} of {len(ranking)}' if rows else 'not ranked'
    state = 'ACCEPTED' if accepted else 'not accepted'
    given = ''
    if value is None and fitted.get('scale') is not None:
        # Bumps carry no absolute force reference: only K_t relative to the masses is fitted.
        value = fitted['scale'] * nominal.kt_front
        given = ' given the nominal masses (the tests fix only the ratio)'
    if value is None:
        return f'parameter:kt {state} ({rank}): {fitted}'
    return (f'parameter:kt {state} ({rank}): fitted K_t {value:.0f} N/m{given} = '
            f'{value / nominal.kt_front:.2f} x Table 1 (the emulated car has 230000 N/m)')


def paper_vehicle_figures(out: Path, skip_node: bool) -> tuple[int, dict[str, PaperSignals]]:
    """
    Part 1: the pitch test of both paper vehicles, through the node, and the seed's Figs. 2-5.

    Returns an exit code (1 when a node run failed) and the panels by vehicle label.
    """
    code = 0
    rows: dict[str, PaperSignals] = {}
    for key, label, yaml_name in PAPER_VEHICLES:
        params = VehicleParams.from_yaml(config_file(yaml_name))
        recording = out / f'pitch_test_{key}'
        try:
            if skip_node:
                if cli.main(['simulate', 'paper_pitch_test', '--vehicle',
                             str(config_file(yaml_name)), '--out', str(recording)]) != 0:
                    raise Ride7dofError('ride7dof simulate failed')
            else:
                log = out / f'node_{key}.log'
                print(f'-- {label}: ride7dof_ros.ros.node, {yaml_name}', flush=True)
                wall = run_node(recording, log, params)
                print(f'node finished in {wall:.1f} s{node_counts(log)} (log: {log})')
            trace = read_recording(recording)
            print_summary(recording, trace, pitch_test_figures(trace, params))
            check = plausibility(params)
            print(f'  plausibility (front corner): static tire deflection '
                  f'{1000 * check["tire_sag_m"]:.0f} mm, wheel hop {check["wheel_hop_hz"]:.1f} '
                  f'Hz, body {check["body_hz"]:.2f} Hz with damping ratio '
                  f'{check["body_damping_ratio"]:.2f}; pitch dynamic index '
                  f'{check["dynamic_index"]:.2f}')
            rows[label] = paper_signals(trace, params)
        except (Ride7dofError, OSError) as err:
            print(f'demo: error with the {label} vehicle: {err}', file=sys.stderr)
            code = 1
    if rows:
        png = out / 'paper_figures.png'
        source = 'offline simulator' if skip_node else 'ROS 2 node'
        draw_paper_figures(list(rows.items()), png,
                           title=f"The seed's Figs. 2-5 (pitch test, 75 mm bump at 20 km/h) "
                                 f"from the {source}'s recordings")
        print("\npeaks beside the paper's axis ranges (Figs. 2-5):")
        print(peak_table(rows))
        print(f'figures: {png}')
    return code, rows


def kt_gap_case(out: Path) -> int:
    """Part 2: the realistic tire diagnosed against the published nominal; before and after."""
    nominal = VehicleParams.from_yaml(config_file('vehicle_nominal.yaml'))
    report, dirs = emulate_and_diagnose(out, KT_EFFECT, config_file('vehicle_nominal.yaml'))
    print(f'verdict: {json.dumps(report["verdict"])}; fitted: '
          f'{json.dumps(report["effect_params"])}')
    print(kt_finding(report, nominal))
    trace = read_recording(dirs['train'][0])
    measured = 'recording: the K_t 230 kN/m car (emulated)'
    rows = {measured: paper_signals(trace, nominal),
            'nominal model (Table 1, K_t 23 kN/m)':
                paper_signals(replay(trace, nominal), nominal)}
    draw_paper_figures(list(rows.items()), out / 'gap_before.png', dashed=list(rows)[1:],
                       title='Before: the recording against the published nominal model')
    print(peak_table(rows))
    try:
        config = accepted_model(report, nominal)
    except (Ride7dofError, IndexError) as err:
        print(f'demo: cannot rebuild the accepted model ({err}); no after figure',
              file=sys.stderr)
        return 1
    verdict = ', '.join(report['verdict']) or 'no effect'
    after = f'model + verdict ({verdict}), K_t {config.params.kt_front:.0f} N/m'
    nominal_label = list(rows)[1]
    rows = {measured: rows[measured], nominal_label: rows[nominal_label],
            after: paper_signals(predict(trace, config), config.params)}
    draw_paper_figures(list(rows.items()), out / 'gap_after.png', dashed=list(rows)[1:],
                       title='After: the recording against the nominal and the model with the '
                             'accepted effects')
    print(peak_table(rows))
    print(f'figures: {out / "gap_before.png"}, {out / "gap_after.png"}; report: '
          f'{out / "gap_report"}')
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the demo; return the exit code."""
    parser = argparse.ArgumentParser(prog='python -m ride7dof_ros.demo',
                                     description=__doc__.split('\n')[1])
    parser.add_argument('--out', type=Path, help='output folder (default out/demo-<time>)')
    parser.add_argument('--effect', default=DEFAULT_EFFECT,
                        help=f'hidden effect of the test vehicle (default {DEFAULT_EFFECT})')
    parser.add_argument('--skip-node', action='store_true',
                        help='record the pitch tests with the offline simulator instead of the '
                             'ROS 2 node (no ROS needed)')
    parser.add_argument('--skip-hidden', action='store_true',
                        help='skip part 3, the hidden-effect diagnosis')
    args = parser.parse_args(argv)
    out = args.out or Path('out') / f'demo-{time.strftime("%Y%m%d-%H%M%S")}'
    started = time.monotonic()
    try:
        hidden = parse_effect(args.effect).name
        out.mkdir(parents=True, exist_ok=False)
    except (Ride7dofError, OSError) as err:
        print(f'demo: error: {err}', file=sys.stderr)
        return 2
    how = ('offline simulator' if args.skip_node
           else f'ROS 2 node, {NODE_DURATION:g} s real time each')
    print(f"== 1. the seed's Figs. 2-5: the pitch test of the published and the K_t 230 kN/m "
          f'vehicle ({how})', flush=True)
    code = 0
    try:
        code, _ = paper_vehicle_figures(out, args.skip_node)
    except (Ride7dofError, OSError) as err:
        print(f'demo: error in part 1: {err}', file=sys.stderr)
        code = 1
    print("\n== 2. the seed's own sim-to-real gap: a car with K_t 230 kN/m against the "
          'published nominal (2 train + 2 holdout recordings)', flush=True)
    try:
        code = max(code, kt_gap_case(out / 'kt_gap'))
    except (Ride7dofError, OSError) as err:
        print(f'demo: error in part 2: {err}', file=sys.stderr)
        code = 1
    if not args.skip_hidden:
        print('\n== 3. a test vehicle with a hidden effect: 2 train + 2 holdout recordings, '
              'gap diagnosis', flush=True)
        try:
            report, _ = emulate_and_diagnose(out / 'hidden', args.effect)
            found = hidden in report['verdict']
            print(f'hidden effect (labels in {out / "hidden" / "labels"}): {hidden} -> '
                  f'{"found" if found else "NOT found"} '
                  f'(verdict {json.dumps(report["verdict"])})')
        except (Ride7dofError, OSError) as err:
            print(f'demo: error: {err}', file=sys.stderr)
            return 2
    print(f'\ndemo done in {time.monotonic() - started:.0f} s; everything is in {out}')
    return code


if __name__ == '__main__':
    sys.exit(main())
