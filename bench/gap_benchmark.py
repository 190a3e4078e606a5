"""
Benchmark of the gap diagnosis on emulated test vehicles with hidden effects.

Run ``python bench/gap_benchmark.py [--quick] [--keep DIR] [--case NAME ...]``. For every case
the test vehicle of :mod:`ride7dof_ros.emulator.testvehicle` (its own physical forms, not the
diagnosis') records 2 train and 2 holdout tests with sensor noise and bias, written as real
recordings (MCAP) to a temporary folder with stamps at an arbitrary epoch and read back with
:func:`ride7dof_ros.io.recording.read_recording`. What was hidden goes to a separate
``labels.json``; the diagnosis sees only the recordings, and the score is computed from the
labels file. Prints one row per case (truth, verdict, top-1 correct, holdout NRMSE before >
after and its shrink, the shrink of the part beyond the noise floor ``sqrt(max(E - E_n, 0))``
(see :mod:`ride7dof_ros.diagnosis.selection`), seconds) and then top-1 accuracy, false claims
on the control, the median holdout shrinks over the cases with a listed effect and the seconds
per case.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.scenario import Scenario, load_scenario, scenario_from_mapping
from ride7dof_ros.diagnosis.selection import GapDiagnosis
from ride7dof_ros.emulator import LEDGE_DROP, emulate, parse_effect
from ride7dof_ros.io.recording import read_recording, write_recording

#: An arbitrary epoch for the first stamp (ns), as a real logger would give.
EPOCH_NS = 1_700_000_000_123_456_789


def _iso(seed: int, speed: float = 10.0, duration: float = 5.0) -> Scenario:
    road = roads.Iso8608Road('C', length=speed * duration + 20.0, seed=seed)
    return Scenario(f'iso8608_c_seed{seed}', road, speed=speed, duration=duration)


def _ledge(height: float, speed: float) -> Scenario:
    spec = dict(LEDGE_DROP)
    spec.update(name=f'ledge_drop_{-height:.2f}m_{speed:.1f}mps', speed=speed,
                road={'type': 'step', 'height': height, 'start': speed})
    return scenario_from_mapping(spec)


def scenarios(kind: str) -> tuple[list[Scenario], list[Scenario]]:
    """Return the (train, holdout) scenarios of a case kind."""
    if kind == 'liftoff':
        return ([_ledge(-0.25, 20.0 / 3.6), load_scenario('paper_pitch_test')],
                [_ledge(-0.22, 4.0), load_scenario('left_bump')])
    return ([load_scenario('paper_pitch_test'), _iso(1)],
            [load_scenario('left_bump'), _iso(2)])


#: Cases: name -> (effects as emulator text, expected verdict names, scenario kind).
CASES = {
    'control': ([], [], 'default'),
    'damper_asymmetry': (['damper_asymmetry'], ['damper_asymmetry'], 'default'),
    'damper_digressive': (['damper_digressive'], ['damper_digressive'], 'default'),
    'strut_friction': (['strut_friction'], ['strut_friction'], 'default'),
    'bump_stop': (['bump_stop'], ['bump_stop'], 'default'),
    'tire_liftoff': (['tire_liftoff'], ['tire_liftoff'], 'liftoff'),
    'tire_enveloping': (['tire_enveloping'], ['tire_enveloping'], 'default'),
    'tire_damping': (['tire_damping'], ['tire_damping'], 'default'),
    'anti_roll_bar': (['anti_roll_bar'], ['anti_roll_bar'], 'default'),
    'imu_offset': (['imu_offset'], ['imu_offset'], 'default'),
    'sensor_lowpass': (['sensor_lowpass'], ['sensor_lowpass'], 'default'),
    'sensor_delay': (['sensor_delay'], ['sensor_delay'], 'default'),
    'iyy+30%': (['parameter:iyy:scale=1.3'], ['parameter:iyy'], 'default'),
    'ks_rear-20%': (['parameter:ks_rear:scale=0.8'], ['parameter:ks_rear'], 'default'),
    'mass+15%': (['parameter:mass:scale=1.15'], ['parameter:mass'], 'default'),
    'cs_front-30%': (['parameter:cs_front:scale=0.7'], ['parameter:cs_front'], 'default'),
    'friction+lowpass': (['strut_friction', 'sensor_lowpass'],
                         ['strut_friction', 'sensor_lowpass'], 'default'),
    'asymmetry+imu_offset': (['damper_asymmetry', 'imu_offset'],
                             ['damper_asymmetry', 'imu_offset'], 'default'),
    'iyy+bump_stop': (['parameter:iyy:scale=1.3', 'bump_stop'],
                      ['parameter:iyy', 'bump_stop'], 'default'),
    'unlisted:engine_mount': (['unlisted:engine_mount'], ['unexplained'], 'default'),
    'unlisted:body_bending': (['unlisted:body_bending'], ['unexplained'], 'default'),
}
QUICK = ('control', 'strut_friction', 'sensor_lowpass', 'iyy+30%', 'anti_roll_bar',
         'friction+lowpass', 'unlisted:engine_mount')


def make_case(folder: Path, name: str, index: int) -> dict:
    """Write a case's recordings under ``folder`` and return its labels entry."""
    effects, truth, kind = CASES[name]
    parsed = [parse_effect(text) for text in effects]
    train, holdout = scenarios(kind)
    entry = {'effects': [e.text() for e in parsed], 'truth': truth, 'train': [],
             'holdout': []}
    for role, group in (('train', train), ('holdout', holdout)):
        for j, scenario in enumerate(group):
            seed = 1000 * index + (0 if role == 'train' else 10) + j
            trace = emulate(scenario, parsed, seed=seed)
            trace.start_ns = EPOCH_NS + seed * 1_000_000_000
            path = folder / f'case{index:02d}_{role}{j}'
            write_recording(trace, path)
            entry[role].append(str(path))
    return entry


def score(truth: list[str], verdict: list[str]) -> bool:
    """Top-1 correct: the first verdict name is a true one (or both are empty)."""
    if not truth:
        return verdict == []
    return bool(verdict) and verdict[0] in truth


def main() -> None:
    """Build the cases, diagnose them from the recordings, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help=f'only {", ".join(QUICK)}')
    parser.add_argument('--case', action='append', help='run only these cases')
    parser.add_argument('--keep', type=Path, help='keep recordings and labels in this folder')
    args = parser.parse_args()
    names = args.case or (list(QUICK) if args.quick else list(CASES))
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep if args.keep else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        labels = {name: make_case(folder, name, i) for i, name in enumerate(names)}
        label_file = folder / 'labels.json'
        label_file.write_text(json.dumps(labels, indent=2))
        print(f'{len(names)} cases, 2 train + 2 holdout recordings each, labels in {label_file}')
        # Warm the compiled code so that the first case's time is comparable.
        GapDiagnosis(candidates=['tire_damping']).fit(
            [read_recording(labels[names[0]]['train'][0])],
            [read_recording(labels[names[0]]['holdout'][0])])
        recordings = {name: entry for name, entry in labels.items()}
        results = []
        header = (f'{"case":22s} {"truth":30s} {"verdict":34s} {"top1":>4s} '
                  f'{"nrmse":>13s} {"shrink":>7s} {"gap":>6s} {"s":>6s}')
        print(header)
        print('-' * len(header))
        for name in names:
            entry = recordings[name]
            train = [read_recording(p) for p in entry['train']]
            holdout = [read_recording(p) for p in entry['holdout']]
            t0 = time.perf_counter()
            diag = GapDiagnosis().fit(train, holdout)
            seconds = time.perf_counter() - t0
            truth = json.loads(label_file.read_text())[name]['truth']
            ok = score(truth, diag.verdict_)
            overall = diag.errors_['overall']
            shrink = 1.0 - overall['holdout_after'] / overall['holdout_before']
            gap_shrink = (1.0 - overall['holdout_excess_after'] / overall['holdout_excess_before']
                          if overall['holdout_excess_before'] > 0 else 0.0)
            results.append({'case': name, 'truth': truth, 'verdict': diag.verdict_, 'ok': ok,
                            'shrink': shrink, 'gap_shrink': gap_shrink, 'seconds': seconds,
                            'all_found': set(truth) == set(diag.verdict_)})
            print(f'{name:22s} {",".join(truth) or "[]":30s} '
                  f'{",".join(diag.verdict_) or "[]":34s} {"yes" if ok else "NO":>4s} '
                  f'{overall["holdout_before"]:6.3f}>{overall["holdout_after"]:6.3f} '
                  f'{100 * shrink:6.1f}% {100 * gap_shrink:5.1f}% {seconds:6.1f}', flush=True)
    listed = [r for r in results if r['truth'] and r['truth'] != ['unexplained']]
    controls = [r for r in results if not r['truth']]
    print('-' * len(header))
    print(f'top-1 accuracy: {sum(r["ok"] for r in results)}/{len(results)} '
          f'({100 * sum(r["ok"] for r in results) / len(results):.0f} %)')
    print(f'every true effect named, nothing else: '
          f'{sum(r["all_found"] for r in results)}/{len(results)}')
    print(f'false claims on the control: {sum(bool(r["verdict"]) for r in controls)}'
          f'/{len(controls)}')
    if listed:
        print(f'median holdout NRMSE shrink (listed effects): '
              f'{100 * statistics.median(r["shrink"] for r in listed):.1f} %')
        print(f'median holdout gap-beyond-noise shrink (listed effects): '
              f'{100 * statistics.median(r["gap_shrink"] for r in listed):.1f} %')
    print(f'seconds per case: median {statistics.median(r["seconds"] for r in results):.1f}, '
          f'max {max(r["seconds"] for r in results):.1f}')


if __name__ == '__main__':
    main()
