# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The diagnosis plant before and after a change: the same outputs, and its speed, in one run.

Runs :func:`ride7dof_ros.diagnosis.plant.simulate` (readings and states) and
:func:`~ride7dof_ros.diagnosis.plant.predict` on the recordings' inputs of a few drawn cases of
``bench/cases.py`` (the full car's bumps, one-track bump, ISO 8608 road and ledge, and a quarter
and a half-pitch rig's datasheet tests), each with every candidate effect switched on alone at
its ``strong`` value (and a few variants: a Bessel filter, a Maxwell tire, a free play, a
per-axle asymmetry) and in combinations, and saves everything (``--save FILE.npz``).

``--against OLD`` is the comparison: ``OLD`` is a checkout of the code before the change (``git
worktree add /tmp/old HEAD``); this script runs the package of that checkout and this one's, in
turns (the same drawn cases and measurement for both), ``--rounds`` times each, compares every
array to ``--rtol`` relative (to the largest magnitude of its column) and prints the CPU time
of one pass over all runs, best of the rounds, old and new and their ratio. Exit 1 when an
output differs.

Usage::

    git worktree add --detach /tmp/old HEAD     # before the change
    .venv/bin/python bench/plant_equivalence.py --against /tmp/old [--rounds 3]
    git worktree remove /tmp/old
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
#: The checkout whose ``ride7dof_ros`` runs (this one's, or ``--against``'s for the old side).
ROOT = Path(os.environ.get('PLANT_EQUIVALENCE_ROOT', HERE.parent))
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

import cases  # noqa: E402  (bench/cases.py, next to this script)

from ride7dof_ros.core.scenario import scenario_from_mapping  # noqa: E402
from ride7dof_ros.core.simulation import simulate as linear_simulate  # noqa: E402
from ride7dof_ros.core.vehicle import VehicleParams  # noqa: E402
from ride7dof_ros.diagnosis import plant  # noqa: E402
from ride7dof_ros.diagnosis.candidates import build, catalogue  # noqa: E402

#: Seed and indices of the drawn full-car cases whose recordings' inputs are used.
SEED, INDICES = 5, (0, 3)
#: Sample rate of the recordings (Hz).
RATE_HZ = 1000.0
#: At most this long a recording (s): the plant's cost is linear in it.
MAX_DURATION = 6.0


def traces() -> list[tuple[str, object]]:
    """Return named traces of drawn tests: inputs of real cases, nominal readings."""
    out = []
    available = cases.families()
    names = list(available)
    for index in INDICES:
        case = cases.draw_case(SEED, index, names[(7 * index) % len(names)], available)
        for j, rec in enumerate(case.recordings):
            spec = dict(rec.scenario)
            scenario = scenario_from_mapping(spec)
            if scenario.duration > MAX_DURATION:
                spec['duration'] = MAX_DURATION
                scenario = scenario_from_mapping(spec)
            out.append((f'c{index}_{j}_{rec.kind}', linear_simulate(scenario, rate_hz=RATE_HZ)))
    for layout in ('quarter', 'half_pitch'):
        case = cases.draw_datasheet_case(SEED, 1, layout)
        rec = case.recordings[0]
        scenario = scenario_from_mapping(rec.scenario)
        out.append((f'{layout}_{rec.kind}', linear_simulate(
            scenario, VehicleParams.nominal(layout), rate_hz=RATE_HZ)))
    return out


def configs(params: VehicleParams) -> list[tuple[str, plant.PlantConfig]]:
    """Return named plant configs: nominal, every effect alone, variants and combinations."""
    base = plant.PlantConfig(params=params)
    cands = catalogue(params, None)
    out = [('nominal', base)]
    for name, cand in cands.items():
        out.append((name, build(cand, base, cand.strong)))
    extra = []
    if 'sensor_lowpass' in cands:
        extra.append(('bessel4', build(cands['sensor_lowpass'], base, (25.0,),
                                       {'order': 4, 'prototype': 'bessel'})))
    extra.append(('tire_plain', base.replace(tire_damping=400.0, tire_relaxation=0.0)))
    extra.append(('tire_maxwell', base.replace(tire_damping=400.0, tire_relaxation=2e5)))
    extra.append(('asym4', base.replace(damper_asym=(0.6, 1.7, 0.8, 2.2))))
    if 'anti_roll_bar' in cands:
        extra.append(('arb_play', base.replace(arb=(2e4, 1e4), arb_play=0.002)))
    extra.append(('liftoff_ct', base.replace(params=params.with_changes(ct=300.0),
                                             liftoff=True)))
    struts = base.replace(friction=(150.0, 1e-3), bump_stop=(0.01, 2e4, 2.0),
                          tire_damping=300.0, lowpass=(40.0, 2.0, 'butterworth'))
    extra.append(('friction_stop_tire_lowpass', struts))
    causal = struts.replace(
        damper_asym=(0.7, 1.5), digressive=(0.1, 0.4), liftoff=True,
        arb=(1.5e4, 5e3), arb_play=0.001, imu_position=(0.2, -0.1, 0.3), delay=0.004,
        actuator_gain=0.8, actuator_lag=(0.01, 0.003), guide_friction=(20.0, 5.0, 1e-4),
        drift=1e-4, tire_relaxation=3e5)
    extra.append(('everything_causal', causal))
    extra.append(('everything', causal.replace(envelope=(0.15, 0.1, 0.1))))
    return out + extra


def runs() -> list[tuple[str, object, plant.PlantConfig]]:
    """Return every (name, trace, config) of the comparison."""
    out = []
    for tname, trace in traces():
        params = VehicleParams.nominal(trace.layout)
        for cname, config in configs(params):
            out.append((f'{tname}/{cname}', trace, config))
    return out


def outputs(every) -> dict[str, np.ndarray]:
    """Return the arrays of every run: readings, states and the predicted trace's channels."""
    arrays = {}
    for name, trace, config in every:
        readings, states = plant.simulate(trace, config, return_states=True)
        arrays[f'{name}|readings'] = readings
        arrays[f'{name}|states'] = states
        predicted = plant.predict(trace, config)
        arrays[f'{name}|predict'] = predicted.matrix(tuple(predicted.channels))
        arrays[f'{name}|predict_states'] = predicted.states
    return arrays


def one_pass(every) -> float:
    """
    Return the CPU time (s) of one pass of ``plant.simulate`` over every run.

    The process's CPU time, not the wall clock: on a machine shared with other work the wall
    time of a pass varies by a factor of two or more from run to run, its CPU time much less.
    """
    start = time.process_time()
    for _, trace, config in every:
        plant.simulate(trace, config)
    return time.process_time() - start


def save(path: Path, passes: int) -> None:
    """Save every output and the best time of ``passes`` passes to ``path``."""
    if not Path(plant.__file__).resolve().is_relative_to(ROOT.resolve()):
        raise SystemExit(f'{plant.__file__} is not the package of {ROOT}')
    every = runs()
    arrays = outputs(every)  # also compiles (or loads) the kernels before the timing
    best = min(one_pass(every) for _ in range(passes))
    np.savez(path, __seconds__=np.array(best), **arrays)


def compare(old: dict, new: dict, rtol: float) -> list[str]:
    """Return a line per array that differs beyond ``rtol`` (or is missing)."""
    bad = []
    for key in sorted(set(old) | set(new)):
        if key == '__seconds__':
            continue
        if key not in old or key not in new:
            bad.append(f'{key}: only in the {"new" if key in new else "old"} run')
            continue
        a, b = np.asarray(old[key]), np.asarray(new[key])
        if a.shape != b.shape:
            bad.append(f'{key}: shape {a.shape} before, {b.shape} after')
            continue
        scale = np.max(np.abs(a), axis=0) if a.ndim > 1 else np.max(np.abs(a))
        scale = np.maximum(scale, 1e-300)
        err = float(np.max(np.abs(a - b) / scale)) if a.size else 0.0
        if not err <= rtol:
            bad.append(f'{key}: relative difference {err:.3g}')
    return bad


def main(argv: list[str] | None = None) -> int:
    """Save, or compare against an old checkout."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--save', type=Path, help='write the outputs and timing to FILE.npz')
    parser.add_argument('--against', type=Path, help='checkout of the old code to compare')
    parser.add_argument('--rounds', type=int, default=3, help='runs of each side, in turns')
    parser.add_argument('--passes', type=int, default=3, help='timed passes per run')
    parser.add_argument('--rtol', type=float, default=1e-12)
    args = parser.parse_args(argv)
    if args.save is not None:
        save(args.save, args.passes)
        return 0
    if args.against is None:
        parser.error('give --save FILE or --against OLD')
    sides = {'old': args.against.resolve(), 'new': HERE.parent}
    times: dict[str, list[float]] = {'old': [], 'new': []}
    with tempfile.TemporaryDirectory() as tmp:
        files = {}
        for r in range(args.rounds):
            for side, root in sides.items():
                files[side] = Path(tmp) / f'{side}{r}.npz'
                env = dict(os.environ, PLANT_EQUIVALENCE_ROOT=str(root))
                subprocess.run([sys.executable, str(Path(__file__).resolve()),
                                '--save', str(files[side]), '--passes', str(args.passes)],
                               check=True, env=env, cwd=root)
                times[side].append(float(np.load(files[side])['__seconds__']))
        old, new = np.load(files['old']), np.load(files['new'])
        bad = compare(dict(old), dict(new), args.rtol)
        n = len([k for k in old.files if k.endswith('|readings')])
    best_old, best_new = min(times['old']), min(times['new'])
    print(f'{n} runs (recording x effect configuration), {len(old.files) - 1} arrays compared '
          f'to {args.rtol:g} relative: {"all equal" if not bad else f"{len(bad)} differ"}')
    for line in bad[:20]:
        print(f'  {line}')
    print(f'CPU time of one pass of plant.simulate over the runs, best of {args.rounds} x '
          f'{args.passes}: old {best_old:.3f} s, new {best_new:.3f} s, '
          f'new/old {best_new / best_old:.3f}')
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
