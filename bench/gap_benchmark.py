# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Benchmark of the gap diagnosis on drawn cases: effects and magnitudes from physical ranges.

Run ``python bench/gap_benchmark.py [--suite drawn|datasheet] [--layout NAME ...] [--seed N]
[--quick | --cases N] [--engine NAME] [--jobs N | --scheduler local|ADDRESS]
[--out FILE.json] [--keep DIR] [--case INDEX ...]``. A new seed is drawn each run unless
``--seed`` is given, and printed first: the same seed gives the same cases. ``--suite drawn``
(the default) runs the families below, as before; ``--suite datasheet`` the datasheet cases of
issue 21 (see the end).

Every case (:mod:`cases` beside this file) hides one or two effects, a parameter error (kt at
4-12 times nominal, a payload changing mass, inertias and CG together, ...), an effect outside
the catalogue or nothing (controls: white noise only; coloured noise and a drifting bias), with
magnitudes drawn from physical ranges, and is recorded as a user would test a car: the same
bump at two speeds, a bump under one track and an ISO 8608 road, two of them for training and
two held out. A case is emulated on every engine that can emulate its effects: the test vehicle
(:mod:`ride7dof_ros.emulator.testvehicle`) and, when it exists, the MuJoCo car
(:mod:`ride7dof_ros.emulator.mujoco_car`). The recordings (MCAP, stamps at an arbitrary epoch)
are diagnosed by ``ride7dof gap`` (run in-process through :func:`ride7dof_ros.cli.main`,
exactly as a user runs it) from ``report.json`` alone; the truth stays in a separate labels file.

A case whose hidden items the recordings cannot show (visibility below
:data:`cases.VISIBLE` in every train or every holdout recording, after
:data:`cases.REDRAWS` redraws) is reported as invisible and not scored.

Per case and engine it prints the truth, the verdict, the points (1 exact, 0.5 for an honest
ambiguity that contains the truth and names nothing false, 0 otherwise), false claims, the
fitted magnitude of a parameter error against the truth, the holdout shrink of the error
beyond noise (``errors.holdout_pooled.excess_shrink`` of the report), the smallest visibility
and the seconds of the diagnosis; then per engine the totals against issue 12's targets. All of
it goes to the JSON file of ``--out``.

Datasheet suite (``--suite datasheet``, :func:`cases.draw_datasheet_case`): the nominal vehicle
is the datasheet, and the truth has three to five of its springs, dampers, tire rates and
unsprung masses off by 1.5-4 times (the sprung mass weighed right), in some cases an inverted
actuator sign and friction or a bump stop on top; 24 cases (4 with ``--quick``: one per
layout) over the quarter, half-pitch and half-roll shares of the nominal car, tested as on a
rig (base plates and actuator force steps at standstill, ``--vehicle`` given to the
diagnosis), and the full car on the road with force pulses, on both engines (MuJoCo has no
actuator gain of its own: it gets the delivered force, the recording the command). Per case it
prints the truth, the verdict, whether it is exact (its names are the truth's), how many
names are missing and false, the worst fitted parameter error as a ratio to the sprung mass
(:func:`cases.datasheet_fits`: every parameter a datasheet can get wrong and the actuator
gain, from ``calibration.params`` or ``effect_params``) and the held-out error over the noise
floor (:func:`cases.holdout_noise_ratio`); then per engine the totals against issue 21's
targets (90 % exact, fits within 15 %, held-out error within 1.2 times the noise).

``--scheduler local`` (a local Dask cluster of ``--jobs`` workers, one per core by default) or
``--scheduler tcp://host:8786`` runs the cases as Dask tasks (:mod:`ride7dof_ros.study.engine`,
the engine of ``ride7dof sweep`` and ``ride7dof fleet``) instead of ``--jobs`` processes. There
each case's diagnoses go through :func:`ride7dof_ros.commands.fleet.diagnose_recordings` with
the diagnosis's pool knob ``n_jobs=1`` (the same steps as ``ride7dof gap``, whose command line
does not expose the knob): the workers are the parallelism, not a fork pool of 2 per case. The
workers import this script from its folder, so a remote cluster needs this repository at the
same path.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import dataclasses
import datetime
import importlib
import io
import json
import math
import os
import secrets
import statistics
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cases as drawn  # noqa: E402 (beside this script, not a package)

from ride7dof_ros.core.scenario import scenario_from_mapping  # noqa: E402
from ride7dof_ros.core.sensors import CHANNELS, SensorNoise  # noqa: E402

#: An arbitrary epoch for the first stamp (ns), as a real logger would give.
EPOCH_NS = 1_700_000_000_123_456_789

#: Recording rate (Hz), as the emulators' default and a typical logger.
RATE_HZ = 1000.0

#: Engines in the order they run.
ENGINES = ('testvehicle', 'mujoco')

#: Issue 12's targets.
TARGET_POINTS, TARGET_MAGNITUDE, TARGET_SHRINK = 0.95, 0.15, 0.90
TARGET_MEDIAN_S, TARGET_MAX_S = 30.0, 120.0


@dataclasses.dataclass(frozen=True)
class Engine:
    """
    An emulator the benchmark drives.

    Attributes
    ----------
    name : str
        ``'testvehicle'`` or ``'mujoco'``.
    emulate : callable
        ``emulate(scenario, effects, *, rate_hz, noise, seed, start_ns) -> Trace``.
    noise : SensorNoise
        The engine's default sensor noise (the visibility's scale).
    supported : callable
        ``supported(effect_name) -> bool``.
    native_events : callable or None
        ``native_events(scenario, effects, *, rate_hz) -> dict`` of what the engine does by
        itself (a ``liftoff`` flag), when it has such.
    """

    name: str
    emulate: Callable[..., Any]
    noise: SensorNoise
    supported: Callable[[str], bool]
    native_events: Callable[..., dict] | None = None


def load_engine(name: str) -> tuple[Engine | None, str]:
    """Return an engine (None when it cannot be loaded) and a line saying what it is."""
    from ride7dof_ros.emulator import effects as catalogue

    def listed(effect: str) -> bool:
        if effect.startswith('parameter:'):
            return effect.split(':', 1)[1] in catalogue.PARAMETER_TARGETS
        return effect in catalogue.EFFECTS

    if name == 'testvehicle':
        from ride7dof_ros.emulator import testvehicle

        return (Engine(name, testvehicle.emulate, testvehicle.DEFAULT_NOISE, listed),
                'testvehicle: ride7dof_ros.emulator.testvehicle.emulate')
    try:
        module = importlib.import_module('ride7dof_ros.emulator.mujoco_car')
        effects = frozenset(module.ENGINE_EFFECTS)
        emulate = module.emulate
    except (ImportError, AttributeError) as err:
        return None, (f'mujoco: not available ({type(err).__name__}: {err}); running the '
                      f'testvehicle engine only')
    noise = getattr(module, 'DEFAULT_NOISE', None)
    if not isinstance(noise, SensorNoise):
        from ride7dof_ros.emulator.testvehicle import DEFAULT_NOISE as noise
    lists_parameters = any(e.startswith('parameter') for e in effects)

    def supported(effect: str) -> bool:
        if effect in effects:
            return True
        if effect.startswith('parameter:'):
            # Vehicle parameters are emulate's params: taken as supported unless the engine
            # lists parameter effects of its own.
            return listed(effect) and (not lists_parameters or 'parameter' in effects
                                       or 'parameter:*' in effects)
        return False

    return (Engine(name, emulate, noise, supported, getattr(module, 'native_events', None)),
            f'mujoco: ride7dof_ros.emulator.mujoco_car.emulate ({len(effects)} engine effects)')


# ----------------------------------------------------------------------------------------------
# Visibility, recordings, diagnosis


def effect_size(with_items: Any, without: Any, noise: SensorNoise) -> float:
    """
    Return the largest over the channels of ``rms(with - without) / noise std``.

    The formula of :func:`ride7dof_ros.emulator.visibility` (gyro channels on ``gyro_std``,
    the others on ``accel_std``), on two noise-free traces: the full car's channels, and the
    channels of a reduced layout's corners (``sprung_q``, ...) that the trace has.
    """
    out = 0.0
    for name in list(CHANNELS) + [c for c in with_items.channels if c not in CHANNELS]:
        if name not in with_items.channels or name not in without.channels:
            continue
        std = noise.gyro_std if name.startswith('imu_w') else noise.accel_std
        diff = np.asarray(with_items.channels[name]) - np.asarray(without.channels[name])
        out = max(out, float(np.sqrt(np.mean(diff ** 2)) / std) if std > 0 else math.inf)
    return out


def nominal_vehicle(case: drawn.Case) -> Any:
    """Return the nominal vehicle of a case of a reduced layout (None for the full car)."""
    from ride7dof_ros.core.vehicle import VehicleParams

    return None if case.layout == 'full' else VehicleParams.nominal(case.layout)


def emulate(engine: Engine, case: drawn.Case, scenario: Any, effects: Sequence[str],
            **kwargs: Any) -> Any:
    """
    Emulate one test of a case on an engine: ``engine.emulate`` with the case's vehicle.

    A datasheet case's actuator gain on an engine without that effect (MuJoCo) is emulated as
    what it is: the engine gets the delivered force (gain times the command) and the trace
    records the command. Other cases are emulated exactly as before.
    """
    params = nominal_vehicle(case)
    extra = {} if params is None else {'params': params}
    delivered, kept = delivered_test(engine, case, scenario, effects)
    trace = engine.emulate(delivered, kept, rate_hz=RATE_HZ, **extra, **kwargs)
    if delivered is not scenario:
        trace.forces = np.ascontiguousarray(scenario.forces(trace.time, case.layout),
                                            dtype=float)
    return trace


def delivered_test(engine: Engine, case: drawn.Case, scenario: Any,
                   effects: Sequence[str]) -> tuple[Any, list[str]]:
    """
    Return the test and effects an engine emulates for a case (see :func:`emulate`).

    The same scenario and effects, but for a datasheet case's ``actuator_gain`` on an engine
    without it: then the scenario's pulses scaled by the gain, and the effects without it.
    """
    if case.group != 'datasheet' or engine.supported('actuator_gain'):
        return scenario, list(effects)
    from ride7dof_ros.emulator.effects import parse_effect

    gain, kept = 1.0, []
    for text in effects:
        effect = parse_effect(text)
        if effect.name == 'actuator_gain':
            gain *= float(effect.params['gain'])
        else:
            kept.append(text)
    if gain == 1.0:
        return scenario, kept
    return dataclasses.replace(scenario, actuator=tuple(
        dataclasses.replace(pulse, force=gain * pulse.force) for pulse in scenario.actuator)), kept


def measure_visibility(engine: Engine, case: drawn.Case) -> list[list[float]]:
    """Return per truth item its visibility in each recording of the case on an engine."""
    out: list[list[float]] = [[] for _ in case.truths]
    for rec in case.recordings:
        scenario = scenario_from_mapping(rec.scenario)
        cache: dict[tuple[str, ...], Any] = {}

        def run(effects: tuple[str, ...]) -> Any:
            if effects not in cache:
                cache[effects] = emulate(engine, case, scenario, effects, noise=None)
            return cache[effects]

        every = run(case.effects)
        for i, _ in enumerate(case.truths):
            others = tuple(e for j, t in enumerate(case.truths) if j != i for e in t.effects)
            out[i].append(effect_size(every, run(others), engine.noise))
    return out


def native_names(engine: Engine, case: drawn.Case) -> list[str]:
    """
    Return effect names the engine produced by itself in the case's recordings.

    MuJoCo's contact is unilateral: a wheel that unloads leaves the road whatever the drawn
    effects (its ``native_events``). Then ``tire_liftoff`` is true of the recordings, and a
    diagnosis naming it makes no false claim.
    """
    if engine.native_events is None or 'tire_liftoff' in case.expected:
        return []
    for rec in case.recordings:
        scenario, effects = delivered_test(engine, case, scenario_from_mapping(rec.scenario),
                                           case.effects)
        events = engine.native_events(scenario, effects, rate_hz=RATE_HZ)
        if events.get('liftoff'):
            return ['tire_liftoff']
    return []


def write_recordings(engine: Engine, case: drawn.Case, folder: Path) -> dict[str, list[str]]:
    """Emulate and write the case's recordings under ``folder``; return train/holdout paths."""
    from ride7dof_ros.io.recording import write_recording

    paths: dict[str, list[str]] = {'train': [], 'holdout': []}
    noise = engine.noise
    for j, rec in enumerate(case.recordings):
        scenario = scenario_from_mapping(rec.scenario)
        trace = emulate(engine, case, scenario, case.effects, noise=noise, seed=rec.seed,
                        start_ns=EPOCH_NS + j * 600_000_000_000)
        if case.noise:
            spec = dict(case.noise, seed=int(case.noise['seed']) + j)
            names = [c for c in CHANNELS if c in trace.channels]
            extra = drawn.coloured_noise(len(trace.time), trace.rate_hz, names, spec,
                                         noise.accel_std, noise.gyro_std)
            for name in names:
                trace.channels[name] = np.asarray(trace.channels[name]) + extra[name]
        path = folder / f'{rec.role}{j}_{rec.kind}'
        write_recording(trace, path, accel_var=noise.accel_std ** 2,
                        gyro_var=noise.gyro_std ** 2)
        paths[rec.role].append(str(path))
    return paths


def diagnose(paths: dict[str, list[str]], out: Path,
             vehicle: Path | None = None) -> tuple[dict[str, Any] | None, str, float]:
    """
    Run ``ride7dof gap`` in-process; return the report (None on failure), its output, s.

    ``vehicle`` is the nominal vehicle YAML (``--vehicle``) of a reduced layout.
    """
    from ride7dof_ros.cli import main

    argv = ['gap', '--train', *paths['train'], '--holdout', *paths['holdout'],
            '--out', str(out), '--quiet']
    if vehicle is not None:
        argv += ['--vehicle', str(vehicle)]
    buffer = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
        try:
            if _STATE.get('n_jobs') is not None:
                # A Dask task: gap's steps with the diagnosis's own pool knob set from here.
                from ride7dof_ros.commands.fleet import diagnose_recordings

                diagnose_recordings(paths['train'], paths['holdout'], out, vehicle=vehicle,
                                    n_jobs=_STATE['n_jobs'])
                code = 0
            else:
                code = main(argv)
        except Exception as err:  # a crash of the diagnosis is a result, not the end of the run
            code = -1
            traceback.print_exc(file=buffer)
            print(f'{type(err).__name__}: {err}')
    seconds = time.perf_counter() - t0
    report_file = out / 'report.json'
    if code != 0 or not report_file.exists():
        return None, buffer.getvalue().strip(), seconds
    return json.loads(report_file.read_text()), buffer.getvalue().strip(), seconds


def run_case(case: drawn.Case, engine: Engine, folder: Path) -> dict[str, Any]:
    """Emulate a case on an engine, diagnose it and score the report."""
    result: dict[str, Any] = {'case': case.name, 'index': case.index, 'family': case.family,
                              'group': case.group, 'engine': engine.name,
                              'truth': [t.label for t in case.truths],
                              'expected': case.expected, 'effects': list(case.effects)}
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    try:
        if engine.name == 'testvehicle' or not case.truths:
            visibility = [list(v) for v in case.visibility]
        else:
            visibility = measure_visibility(engine, case)
        paths = write_recordings(engine, case, folder)
        native = native_names(engine, case)
    except Exception as err:  # the engine failed on this draw: reported, never dropped
        result.update(error=f'emulation: {type(err).__name__}: {err}', points=0.0,
                      visible=None, seconds=None)
        return result
    result['emulate_seconds'] = time.perf_counter() - t0
    result['native'] = native
    visible = drawn.is_visible(case, visibility)
    result.update(visibility=visibility, visible=visible,
                  min_visibility=(min(max(v) for v in visibility) if visibility else None))
    (folder / 'labels.json').write_text(json.dumps(dict(case.to_dict(), engine=engine.name),
                                                   indent=1) + '\n')
    vehicle = None
    if case.layout != 'full':
        vehicle = folder / 'nominal_vehicle.yaml'
        vehicle.write_text(f'vehicle:\n  layout: {case.layout}\n')
    report, output, seconds = diagnose(paths, folder / 'report', vehicle)
    result['seconds'] = seconds
    if report is None:
        result.update(error=f'diagnosis: {output.splitlines()[-1] if output else "failed"}',
                      diagnosis_output=output[-4000:], points=0.0, exact=False, half=False,
                      false_claims=[])
        return result
    if case.group == 'datasheet':
        result.update(drawn.score_datasheet(case, report, also=native),
                      layout=case.layout, calibrated='calibration' in report)
    else:
        result.update(drawn.score(case, report, also=native))
    pooled = (report.get('errors') or {}).get('holdout_pooled') or {}
    result.update(holdout_before=pooled.get('before'), holdout_after=pooled.get('after'),
                  excess_shrink=pooled.get('excess_shrink'),
                  gap_beyond_noise=report.get('gap_beyond_noise'),
                  diagnosis_seconds=report.get('diagnosis_seconds'))
    return result


# ----------------------------------------------------------------------------------------------
# Workers


_STATE: dict[str, Any] = {}


def _init_worker(engine_names: Sequence[str], warm: bool, n_jobs: int | None = None) -> None:
    """
    Load the engines in this process and compile the diagnosis once (not timed per case).

    ``n_jobs`` (a Dask worker: 1) is passed to the diagnosis instead of running ``ride7dof gap``.
    """
    _STATE['n_jobs'] = n_jobs
    _STATE['engines'] = {name: load_engine(name)[0] for name in engine_names}
    _STATE['reference'] = load_engine('testvehicle')[0]
    if warm:
        _warm_up(_STATE['reference'])


def _warm_up(engine: Engine) -> float:
    """Diagnose one short pair of recordings so that compiled code is ready; return s."""
    t0 = time.perf_counter()
    spec = {'name': 'warm_up', 'speed': 5.556, 'duration': 3.0,
            'road': {'type': 'bump', 'height': 0.075, 'length': 0.4, 'ramp': 0.02,
                     'start': 5.556}}
    recs = (drawn.Recording('train', 'bump', spec, 1), drawn.Recording('holdout', 'bump', spec, 2))
    case = drawn.Case(0, 'control:none', 'control', (), recs)
    with tempfile.TemporaryDirectory() as tmp:
        paths = write_recordings(engine, case, Path(tmp))
        diagnose(paths, Path(tmp) / 'report')
    return time.perf_counter() - t0


def _task(seed: int, index: int, family: str, available: dict[str, str],
          folder: str) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Draw case ``index`` (visible on the test vehicle) and run it on every engine it fits."""
    engines = _STATE['engines']
    reference = _STATE['reference']
    try:
        case = drawn.draw_visible_case(seed, index, family, available,
                                       lambda c: measure_visibility(reference, c))
    except Exception as err:  # no draw of this case could be emulated: a result, not a crash
        error = f'drawing: {type(err).__name__}: {err}'
        return ({'index': index, 'family': family, 'error': error},
                [{'case': f'c{index:02d}_{family}', 'index': index, 'family': family,
                  'group': available[family], 'engine': name, 'error': error, 'points': 0.0,
                  'visible': None} for name, engine in engines.items() if engine is not None])
    results = []
    for name, engine in engines.items():
        if engine is None:
            continue
        if case.layout != 'full' and name != 'testvehicle':
            results.append({'case': case.name, 'index': index, 'family': family,
                            'group': case.group, 'engine': name, 'skipped': f'the engine '
                            f'emulates the full car only, not {case.layout}',
                            'effects': list(case.effects)})
            continue
        if not all(engine.supported(_effect_name(e)) or (
                case.group == 'datasheet' and _effect_name(e) == 'actuator_gain')
                for e in case.effects):
            results.append({'case': case.name, 'index': index, 'family': family,
                            'group': case.group, 'engine': name, 'skipped': 'effects the '
                            'engine does not emulate', 'effects': list(case.effects)})
            continue
        results.append(run_case(case, engine, Path(folder) / case.name.replace(':', '-')
                                / name))
    return case.to_dict(), results


def _dask_task(task: tuple) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Run one case as a Dask task (the arguments of :func:`_task` as one tuple)."""
    return _task(*task)


def _add_path(folder: str) -> None:
    """Put this script's folder on a Dask worker's ``sys.path`` (it imports this module)."""
    if folder not in sys.path:
        sys.path.insert(0, folder)


def _dask_outcomes(stack: contextlib.ExitStack, scheduler: str, workers: int | None,
                   names: Sequence[str], tasks: Sequence[tuple]) -> Any:
    """Yield the cases' outcomes from Dask tasks, as they complete."""
    from ride7dof_ros.study import engine

    import gap_benchmark as module  # the importable copy of this script, not __main__

    client = stack.enter_context(engine.open_client(None if scheduler == 'local' else scheduler,
                                                    workers))
    print(f'dask: {engine.worker_count(client)} workers at {client.scheduler.address}; '
          f'dashboard: {engine.dashboard(client)}', flush=True)
    client.run(_add_path, str(Path(__file__).resolve().parent))
    client.run(module._init_worker, list(names), True, 1)
    for index, outcome, error in engine.stream(client, module._dask_task, list(tasks)):
        if error is not None:
            raise RuntimeError(f'case task {tasks[index][1]} failed on Dask: {error}')
        yield outcome


def _effect_name(text: str) -> str:
    from ride7dof_ros.emulator.effects import parse_effect

    return parse_effect(text).name


# ----------------------------------------------------------------------------------------------
# Output


def _short(values: Sequence[str], width: int) -> str:
    text = ','.join(v.replace('parameter:', 'p:') for v in values) or '[]'
    return text if len(text) <= width else text[:width - 1] + '~'


def _row(r: dict[str, Any]) -> str:
    if r.get('skipped'):
        return f'{r["case"]:30s} {r["engine"]:11s} skipped: {r["skipped"]}'
    mags = [m for m in r.get('magnitudes') or [] if m.get('primary')
            and m.get('error') is not None]
    mag = f'{100 * mags[0]["error"]:+6.1f}%' if mags else '      -'
    shrink = r.get('excess_shrink') if r.get('group') != 'control' else None
    shrink_text = f'{100 * shrink:5.0f}%' if shrink is not None else '     -'
    vis = r.get('min_visibility')
    vis_text = f'{vis:7.1f}' if vis is not None else '      -'
    points = r.get('points', 0.0)
    mark = '' if r.get('visible', True) else ' (invisible)'
    if r.get('error'):
        mark += f' ERROR {r["error"][:60]}'
    seconds = r.get('seconds')
    return (f'{r["case"]:30s} {r["engine"]:11s} {_short(r.get("expected", []), 26):26s} '
            f'{_short(r.get("verdict", []), 30):30s} {points:3.1f} '
            f'{len(r.get("false_claims") or []):2d} {mag} {shrink_text} {vis_text} '
            f'{seconds if seconds is not None else float("nan"):6.1f}{mark}')


HEADER = (f'{"case":30s} {"engine":11s} {"truth":26s} {"verdict":30s} pts fc '
          f'{"fit":>7s} {"shrink":>6s} {"min_vis":>7s} {"s":>6s}')


def summarize(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Return the totals of one engine's results against issue 12's targets."""
    ran = [r for r in results if not r.get('skipped')]
    scored = [r for r in ran if r.get('visible') is not False]
    invisible = [r['case'] for r in ran if r.get('visible') is False]
    controls = [r for r in scored if r['group'] == 'control']
    unlisted = [r for r in scored if r['group'] == 'unlisted']
    listed = [r for r in scored if r['group'] not in ('control', 'unlisted')]
    # The primary field of each parameter item (kt, the payload mass, ...).
    primary = [dict(m, case=r['case']) for r in scored for m in r.get('magnitudes') or []
               if m.get('primary')]
    fitted = [m for m in primary if m['error'] is not None]
    shrinks = [r['excess_shrink'] for r in listed if r.get('excess_shrink') is not None]
    seconds = [r['seconds'] for r in ran if r.get('seconds') is not None]
    groups = {}
    for group in drawn.GROUPS:
        members = [r for r in scored if r['group'] == group]
        if members:
            groups[group] = {'cases': len(members),
                             'points': sum(r.get('points', 0.0) for r in members)}
    n = len(scored)
    points = sum(r.get('points', 0.0) for r in scored)
    return {
        'cases_run': len(ran), 'cases_scored': n, 'invisible': invisible,
        'skipped': [r['case'] for r in results if r.get('skipped')],
        'errors': [f'{r["case"]}: {r["error"]}' for r in ran if r.get('error')],
        'points': points, 'score': points / n if n else None,
        'exact': sum(bool(r.get('exact')) for r in scored),
        'half': sum(bool(r.get('half')) for r in scored),
        'false_claims_total': sum(len(r.get('false_claims') or []) for r in scored),
        'cases_with_false_claims': sum(bool(r.get('false_claims')) for r in scored),
        'controls': len(controls),
        'false_claims_on_controls': sum(bool(r.get('verdict')) for r in controls),
        'unlisted': len(unlisted),
        'unlisted_unexplained': sum(r.get('verdict') == ['unexplained'] for r in unlisted),
        'parameter_items': len(primary), 'parameter_fitted': len(fitted),
        'parameter_within_15pct': sum(abs(m['error']) <= TARGET_MAGNITUDE for m in fitted),
        'parameter_median_abs_error': (statistics.median(abs(m['error']) for m in fitted)
                                       if fitted else None),
        'median_excess_shrink': statistics.median(shrinks) if shrinks else None,
        'excess_shrink_cases': len(shrinks), 'listed_cases': len(listed),
        'median_seconds': statistics.median(seconds) if seconds else None,
        'max_seconds': max(seconds) if seconds else None,
        'over_120s': sum(s > TARGET_MAX_S for s in seconds),
        'groups': groups,
    }


def _pct(value: float | None) -> str:
    return '-' if value is None else f'{100 * value:.1f} %'


def summary_lines(name: str, s: dict[str, Any]) -> list[str]:
    """Return the printed totals of one engine."""
    def target(ok: bool | None) -> str:
        return 'n/a:' if ok is None else 'meets' if ok else 'MISSES'

    n = s['cases_scored']
    magnitudes_ok = (s['parameter_within_15pct'] == s['parameter_items']
                     if s['parameter_items'] else None)
    shrink_ok = (None if s['median_excess_shrink'] is None
                 else s['median_excess_shrink'] >= TARGET_SHRINK)
    lines = [f'== {name}: {s["cases_run"]} cases run, {n} scored '
             f'({len(s["invisible"])} invisible, {len(s["skipped"])} skipped, '
             f'{len(s["errors"])} errors)']
    if not n:
        return lines
    lines += [
        f'verdict points: {s["points"]:.1f}/{n} = {_pct(s["score"])} ({s["exact"]} exact, '
        f'{s["half"]} half) -- {target(s["score"] >= TARGET_POINTS)} >= 95 %',
        f'false claims on controls: {s["false_claims_on_controls"]}/{s["controls"]} -- '
        f'{target(s["false_claims_on_controls"] == 0)} 0; false names in all verdicts: '
        f'{s["false_claims_total"]} in {s["cases_with_false_claims"]} cases',
        f'unlisted -> ["unexplained"]: {s["unlisted_unexplained"]}/{s["unlisted"]} -- '
        f'{target(s["unlisted_unexplained"] == s["unlisted"])} all',
        f'parameter magnitudes within 15 %: {s["parameter_within_15pct"]}/'
        f'{s["parameter_items"]} ({s["parameter_fitted"]} fitted; median |error| '
        f'{_pct(s["parameter_median_abs_error"])}) -- '
        f'{target(magnitudes_ok)} all',
        f'median holdout shrink beyond noise: {_pct(s["median_excess_shrink"])} over '
        f'{s["excess_shrink_cases"]}/{s["listed_cases"]} listed cases -- '
        f'{target(shrink_ok)} >= 90 %',
        f'seconds per diagnosis: median {s["median_seconds"]:.1f}, max {s["max_seconds"]:.1f}, '
        f'{s["over_120s"]} over 120 -- '
        f'{target(s["median_seconds"] < TARGET_MEDIAN_S and s["over_120s"] == 0)} '
        f'< 30 median, none > 120',
        'per group: ' + ', '.join(f'{g} {v["points"]:.1f}/{v["cases"]}'
                                  for g, v in s['groups'].items()),
    ]
    if s['invisible']:
        lines.append(f'invisible (not scored): {", ".join(s["invisible"])}')
    lines += [f'error: {e}' for e in s['errors']]
    return lines


# ----------------------------------------------------------------------------------------------
# Output of the datasheet suite


DATASHEET_HEADER = (f'{"case":24s} {"engine":11s} {"truth":40s} {"verdict":40s} ex '
                    f'{"miss":>4s} fc {"worst fit":>9s} {"ho/noise":>8s} {"s":>6s}')


def _datasheet_row(r: dict[str, Any]) -> str:
    if r.get('skipped'):
        return f'{r["case"]:24s} {r["engine"]:11s} skipped: {r["skipped"]}'
    worst = r.get('worst_fit')
    ratio = (r.get('holdout_noise') or {}).get('pooled')
    seconds = r.get('seconds')
    mark = '' if r.get('visible', True) else ' (invisible)'
    if r.get('error'):
        mark += f' ERROR {r["error"][:60]}'
    return (f'{r["case"]:24s} {r["engine"]:11s} {_short(r.get("expected", []), 40):40s} '
            f'{_short(r.get("verdict", []), 40):40s} {"x" if r.get("exact") else "-":>2s} '
            f'{len(r.get("missing") or []):4d} {len(r.get("false_claims") or []):2d} '
            f'{_pct(worst) if worst is not None else "-":>9s} '
            f'{f"{ratio:.2f}" if ratio is not None else "-":>8s} '
            f'{seconds if seconds is not None else float("nan"):6.1f}{mark}')


def summarize_datasheet(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """
    Return the totals of one engine's datasheet results against issue 21's targets.

    ``exact`` verdicts (the names equal the truth's), ``fits_ok`` (every parameter of the
    layout and the actuator gain within 15 % as a ratio to the sprung mass), ``holdout_ok``
    (held-out error at most 1.2 times the noise floor), each as a count and a share of the
    scored cases, per layout too.
    """
    ran = [r for r in results if not r.get('skipped')]
    scored = [r for r in ran if r.get('visible') is not False]
    seconds = [r['seconds'] for r in ran if r.get('seconds') is not None]
    ratios = [(r.get('holdout_noise') or {}).get('pooled') for r in scored]
    ratios = [v for v in ratios if v is not None]
    worst = [r['worst_fit'] for r in scored if r.get('worst_fit') is not None]

    def counts(members: Sequence[dict[str, Any]]) -> dict[str, Any]:
        n = len(members)
        out: dict[str, Any] = {'cases': n}
        for key in ('exact', 'fits_ok', 'holdout_ok'):
            k = sum(bool(r.get(key)) for r in members)
            out[key] = k
            out[f'{key}_share'] = k / n if n else None
        return out

    layouts = {}
    for layout in drawn.DATASHEET_LAYOUTS:
        members = [r for r in scored if r.get('layout', r['family'].split(':')[-1]) == layout]
        if members:
            layouts[layout] = counts(members)
    return dict(counts(scored), cases_run=len(ran), cases_scored=len(scored),
                invisible=[r['case'] for r in ran if r.get('visible') is False],
                skipped=[r['case'] for r in results if r.get('skipped')],
                errors=[f'{r["case"]}: {r["error"]}' for r in ran if r.get('error')],
                calibrated=sum(bool(r.get('calibrated')) for r in scored),
                missing_total=sum(len(r.get('missing') or []) for r in scored),
                false_claims_total=sum(len(r.get('false_claims') or []) for r in scored),
                median_worst_fit=statistics.median(worst) if worst else None,
                median_holdout_noise=statistics.median(ratios) if ratios else None,
                median_seconds=statistics.median(seconds) if seconds else None,
                max_seconds=max(seconds) if seconds else None, layouts=layouts)


def datasheet_summary_lines(name: str, s: dict[str, Any]) -> list[str]:
    """Return the printed totals of one engine's datasheet cases."""
    n = s['cases_scored']
    lines = [f'== {name} (datasheet): {s["cases_run"]} cases run, {n} scored '
             f'({len(s["invisible"])} invisible, {len(s["skipped"])} skipped, '
             f'{len(s["errors"])} errors; {s["calibrated"]} reports with a calibration)']
    if not n:
        return lines
    median = '-' if s['median_holdout_noise'] is None else f'{s["median_holdout_noise"]:.2f}'

    def verdict(share: float | None, target: float) -> str:
        return 'n/a' if share is None else 'meets' if share >= target else 'MISSES'

    lines += [
        f'exact verdicts: {s["exact"]}/{n} = {_pct(s["exact_share"])} -- '
        f'{verdict(s["exact_share"], drawn.DATASHEET_EXACT)} >= 90 %; '
        f'{s["missing_total"]} names missing, {s["false_claims_total"]} false',
        f'every fitted parameter within 15 % (ratios to the sprung mass): {s["fits_ok"]}/{n} '
        f'= {_pct(s["fits_ok_share"])}; median worst |error| {_pct(s["median_worst_fit"])}',
        f'held-out error within 1.2x the noise floor: {s["holdout_ok"]}/{n} = '
        f'{_pct(s["holdout_ok_share"])}; median ratio {median}',
        'per layout: ' + ', '.join(
            f'{layout} {v["exact"]}/{v["cases"]} exact, {v["fits_ok"]} fits, '
            f'{v["holdout_ok"]} held-out' for layout, v in s['layouts'].items()),
    ]
    if s['median_seconds'] is not None:
        lines.append(f'seconds per diagnosis: median {s["median_seconds"]:.1f}, max '
                     f'{s["max_seconds"]:.1f}')
    lines += [f'error: {e}' for e in s['errors']]
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Draw the cases, emulate, diagnose and score them; print the table and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seed', type=int, help='seed of the draw (default: a new one)')
    parser.add_argument('--suite', choices=('drawn', 'datasheet'), default='drawn',
                        help='drawn (default): the effect, parameter, pair, control and '
                             'unlisted families; datasheet: the nominal off in 3-5 '
                             'parameters at once on the quarter, half and full car (issue 21)')
    parser.add_argument('--layout', action='append', choices=drawn.DATASHEET_LAYOUTS,
                        help='datasheet suite: only these layouts (default: all four)')
    parser.add_argument('--quick', action='store_true',
                        help='12 cases instead of 60 (datasheet: 4, one per layout, '
                             'instead of 24)')
    parser.add_argument('--cases', type=int,
                        help='number of cases (default 60, 12 quick; datasheet 24, 4 quick)')
    parser.add_argument('--case', type=int, action='append', metavar='INDEX',
                        help='run only these case indices of the drawn plan')
    parser.add_argument('--engine', action='append', choices=ENGINES,
                        help='engines to run (default: every one that loads)')
    parser.add_argument('--jobs', type=int, default=1, help='cases in parallel (default 1)')
    parser.add_argument('--scheduler', metavar='local|ADDRESS',
                        help='run the cases as Dask tasks: on a local cluster of --jobs workers '
                             '(one per core if --jobs is 1) or on a running scheduler')
    parser.add_argument('--out', type=Path, help='JSON of all results (default: in the '
                        'temporary folder, path printed)')
    parser.add_argument('--keep', type=Path, help='keep recordings, labels, reports here')
    args = parser.parse_args(argv)
    seed = args.seed if args.seed is not None else secrets.randbelow(2 ** 31)
    datasheet = args.suite == 'datasheet'
    if args.layout and not datasheet:
        parser.error('--layout is an option of --suite datasheet')
    layouts = tuple(dict.fromkeys(args.layout or drawn.DATASHEET_LAYOUTS))
    count = args.cases or ((len(layouts) if args.quick else 24) if datasheet
                           else (12 if args.quick else 60))
    started = datetime.datetime.now(datetime.timezone.utc)
    load_start = os.getloadavg()
    suite = (' --suite datasheet' + ''.join(f' --layout {la}' for la in args.layout or ())
             if datasheet else '')
    print(f'seed {seed} (rerun: --seed {seed}{suite}{" --quick" if args.quick else ""}'
          f'{f" --cases {count}" if args.cases else ""}); {started:%Y-%m-%d %H:%M} UTC, '
          f'load average {load_start[0]:.2f} {load_start[1]:.2f} {load_start[2]:.2f}, '
          f'{os.cpu_count()} CPUs', flush=True)
    # The plan is drawn from what every loadable engine can emulate, whichever of them run:
    # ``--engine mujoco --case 11`` reruns the case 11 of the full run.
    wanted = args.engine or ENGINES
    loaded: dict[str, Engine] = {}
    for name in ENGINES:
        engine, line = load_engine(name)
        if name in wanted:
            print(line)
        if engine is not None:
            loaded[name] = engine
    engines = {name: e for name, e in loaded.items() if name in wanted}
    if not engines:
        parser.error('no engine can run')
    if 'testvehicle' not in engines:
        print('testvehicle: the reference of the visibility when drawing (not run)')

    def supported(effect: str) -> bool:
        return any(e.supported(effect) for e in loaded.values())

    available = drawn.families(supported)
    missing = sorted(set(drawn.families()) - set(available))
    if missing:
        print(f'families no engine emulates (not drawn): {", ".join(missing)}')
    unranged = [f for f in drawn.UNRANGED if f in available]
    if unranged:
        print(f'drawn at the emulator defaults (no physical range in cases.py): '
              f'{", ".join(unranged)}')
    if datasheet:
        available = dict(available, **drawn.datasheet_families())
        families = drawn.plan_datasheet(seed, count, layouts)
    else:
        families = drawn.plan(seed, count, available)
    indices = args.case or list(range(count))
    bad = [i for i in indices if not 0 <= i < count]
    if bad:
        parser.error(f'--case {bad[0]} is outside 0..{count - 1}')
    print(f'{len(indices)} cases, each 2 train + 2 holdout recordings, visible when every '
          f'hidden item reaches {drawn.VISIBLE:g} x noise in a train and a holdout recording '
          f'(up to {drawn.REDRAWS} redraws)', flush=True)
    with contextlib.ExitStack() as stack:
        if args.keep:
            folder = args.keep
            folder.mkdir(parents=True, exist_ok=True)
        else:
            folder = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        out_file = args.out or Path(tempfile.gettempdir()) / f'gap_benchmark_seed{seed}.json'
        names = [n for n in ENGINES if engines.get(n) is not None]
        jobs = max(1, int(args.jobs))
        t0 = time.perf_counter()
        tasks = [(seed, i, families[i], available, str(folder)) for i in indices]
        case_dicts, results = [], []
        head = DATASHEET_HEADER if datasheet else HEADER
        row = _datasheet_row if datasheet else _row
        print(head)
        print('-' * len(head), flush=True)
        if args.scheduler:
            outcomes = _dask_outcomes(stack, args.scheduler, jobs if jobs > 1 else None, names,
                                      tasks)
        elif jobs == 1:
            _init_worker(names, warm=False)
            print(f'warm-up (compiling the diagnosis once): '
                  f'{_warm_up(_STATE["reference"]):.1f} s', flush=True)
            outcomes = (_task(*task) for task in tasks)
        else:
            pool = stack.enter_context(concurrent.futures.ProcessPoolExecutor(
                jobs, initializer=_init_worker, initargs=(names, True)))
            futures = [pool.submit(_task, *task) for task in tasks]
            outcomes = (f.result() for f in concurrent.futures.as_completed(futures))
        header = {'seed': seed, 'started': started.isoformat(timespec='seconds'),
                  'load_average_start': load_start, 'cpus': os.cpu_count(), 'jobs': jobs,
                  'scheduler': args.scheduler,
                  'suite': args.suite, 'count': count, 'indices': indices, 'engines': names,
                  'plan': families,
                  'visible_threshold': drawn.VISIBLE, 'redraws': drawn.REDRAWS,
                  'not_drawn': missing,
                  'ranges': {f: {k: dataclasses.asdict(r) for k, r in rs.items()}
                             for f, rs in drawn.RANGES.items()}}
        if datasheet:
            header['datasheet'] = {
                'layouts': layouts, 'count': drawn.DATASHEET_COUNT,
                'factor': dataclasses.asdict(drawn.DATASHEET_FACTOR),
                'inverted_sign_rate': drawn.INVERTED_SIGN_RATE,
                'added_effect_rates': drawn.ADDED_EFFECT_RATES,
                'ranges': {f: {k: dataclasses.asdict(r) for k, r in rs.items()}
                           for f, rs in drawn.DATASHEET_RANGES.items()}}
        out_file.parent.mkdir(parents=True, exist_ok=True)

        def write(final: dict[str, Any]) -> None:
            # After every case, so that an interrupted run keeps what it measured.
            data = dict(header, complete=bool(final), **final,
                        cases=sorted(case_dicts, key=lambda c: c['index']),
                        results=sorted(results, key=lambda r: (r['index'], r['engine'])))
            out_file.write_text(json.dumps(data, indent=1, default=_jsonable) + '\n')

        for case_dict, case_results in outcomes:
            case_dicts.append(case_dict)
            for r in case_results:
                results.append(r)
                print(row(r), flush=True)
            write({})
        wall = time.perf_counter() - t0
        print('-' * len(head))
        summaries = {}
        for name in names:
            mine = [r for r in results if r['engine'] == name]
            if datasheet:
                summaries[name] = summarize_datasheet(mine)
                print('\n'.join(datasheet_summary_lines(name, summaries[name])))
            else:
                summaries[name] = summarize(mine)
                print('\n'.join(summary_lines(name, summaries[name])))
        load_end = os.getloadavg()
        how = f'Dask ({args.scheduler})' if args.scheduler else f'{jobs} job(s)'
        print(f'wall time {wall:.0f} s with {how}; load average at the end '
              f'{load_end[0]:.2f} {load_end[1]:.2f} {load_end[2]:.2f}')
        write({'load_average_end': load_end, 'wall_seconds': wall, 'summary': summaries})
        print(f'results: {out_file}')
    return 0


def _jsonable(value: Any) -> Any:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return str(value)


if __name__ == '__main__':
    sys.exit(main())
