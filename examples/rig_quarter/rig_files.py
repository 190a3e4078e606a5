# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Write emulated runs of a quarter-car rig the way the rig's own software writes them.

The rig is a Quanser-style active suspension: a body plate on a suspension spring and damper
above a tire plate, the tire plate on a tire spring and damper above a moving base plate (the
"road"), and an actuator between body and tire plate, sampled at 500 Hz. The plates move on
guides and each carries an encoder. Its nominal parameters are ``config/rig_quarter.yaml``.

The "real" rig is the package's emulator (:func:`ride7dof_ros.emulator.emulate`, its own
equations, not the model's) with whatever hidden effects are asked for (``--effect``, e.g.
``guide_friction:body=0.8,wheel=0.4``), so a diagnosis of the files can be checked against
what was hidden; ``labels.json`` beside the runs says what it was and is not read by anything
else.

What the rig's software writes for one run, in a folder of its own:

``positions.csv``
    Three time/value column pairs, one per encoder: the road (base) plate, the tire plate and
    the body plate, their absolute positions in mm (up +) as the encoders count them from the
    rig's zero: a home reading (``HOME_MM``, shifted by a few counts from run to run as the
    plates settle on their guides) plus the motion, in whole counts of ``COUNT_MM`` (floored,
    as an incremental encoder counts). Quoted headers with commas and units (``"Road plate,
    absolute position (mm)"``), the time in s with three decimals, CRLF line ends.
``force.csv``
    The commanded actuator force: ``"Time (s)","Actuator force command (N)"``.

Next to the runs it copies the rig's nominal vehicle YAML (``rig_quarter.yaml``, which the
map names) and into each run folder the import map ``map.yaml`` of this folder.

Excitation, as a rig lab would run it (``RUNS``; the rig's "road" is a profile over time, here
over distance driven at ``SPEED`` = 1.0 m/s):

``sweep``
    The base plate follows a sine sweep (2 mm, 0.5 Hz rising linearly to 10 Hz); the actuator
    is idle.
``steps``
    The base plate stands still; the actuator force steps to +3 N, back to 0, to -3 N and back.
``bumps``
    Three half-cosine bumps of the base plate (5 mm, 0.2 s), then a 2 N force step.
``square``
    A square wave of the base plate (+-2 mm at 0.5 Hz, 20 ms ramps); the actuator is idle.
``chirp``
    The base plate stands still; the actuator force is a chirp (2 N, 0.5 Hz rising linearly to
    10 Hz), held between samples as a DAC holds it.

The default runs are ``RUNS``; ``--run NAME:EXCITATION:SEED`` (repeatable) chooses others.

Run it as ``.venv/bin/python examples/rig_quarter/rig_files.py --out DIR [--effect ...]``;
then ``ride7dof import DIR/<run>/map.yaml --out REC`` per run and ``ride7dof gap`` on the
recordings (README.md, docs/rig.md).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.scenario import ForcePulse, Scenario
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator import emulate, labels, parse_effect

HERE = Path(__file__).resolve().parent

#: The import map of one run's files, copied into every run folder.
MAP = HERE / 'map.yaml'

#: The rig's nominal parameters (its manufacturer's values).
VEHICLE = HERE.parents[1] / 'config' / 'rig_quarter.yaml'

#: Sample rate of the rig's software (Hz).
RATE_HZ = 500.0

#: One encoder count (mm).
COUNT_MM = 0.01

#: Encoder readings of the plates at rest in their home position (mm).
HOME_MM = {'road': 12.0, 'tire': 40.0, 'body': 95.0}

#: Largest run-to-run change of a home reading (counts).
HOME_SPREAD = 20

#: Speed the rig's road profile is driven at (m/s): distance along it is time.
SPEED = 1.0

#: Length of a run (s).
DURATION = 8.0

#: The excitations of :func:`rig_scenario`.
EXCITATIONS = ('sweep', 'steps', 'bumps', 'square', 'chirp')

#: The runs written by default: (folder name, excitation, seed of the home readings).
RUNS = (('sweep_1', 'sweep', 1), ('steps_1', 'steps', 2), ('bumps_1', 'bumps', 3),
        ('sweep_2', 'sweep', 4))

#: Headers of the positions file and of the force file.
POSITION_HEADERS = ('Time (s)', 'Road plate, absolute position (mm)', 'Time (s)',
                    'Tire plate, absolute position (mm)', 'Time (s)',
                    'Body plate, absolute position (mm)')
FORCE_HEADERS = ('Time (s)', 'Actuator force command (N)')


def _profile(name: str, t: np.ndarray, z: np.ndarray) -> roads.SampledRoad:
    """Return the base plate's motion ``z(t)`` as a road over distance ``SPEED t``."""
    return roads.SampledRoad(SPEED * t, z, z, source=f'rig base plate, {name}')


def rig_scenario(kind: str, duration: float = DURATION) -> Scenario:
    """
    Return the test of one run: the base plate's motion and the actuator's force steps.

    Parameters
    ----------
    kind : str
        ``sweep``, ``steps``, ``bumps`` or ``square`` (this module's docstring).
    duration : float
        Length of the run (s).

    Returns
    -------
    Scenario
        Driven at :data:`SPEED`, the actuator pulses at the quarter car's corner ``q``.
    """
    t = np.arange(0.0, duration + 0.5, 0.001)
    if kind == 'sweep':
        # 0.5 Hz to 10 Hz over the run, linear in frequency; the sweep covers the whole run.
        road = roads.SweptSine(amplitude=0.002, wavelength_start=SPEED / 0.5,
                               wavelength_end=SPEED / 10.0, length=SPEED * duration)
        return Scenario('rig_sweep', road, speed=SPEED, duration=duration)
    if kind == 'steps':
        pulses = (ForcePulse('q', 1.0, 2.0, 3.0), ForcePulse('q', 4.5, 2.0, -3.0))
        return Scenario('rig_force_steps', roads.Flat(), speed=SPEED, duration=duration,
                        actuator=pulses)
    if kind == 'bumps':
        z = np.zeros_like(t)
        for start in (0.8, 2.0, 3.2):
            inside = (t >= start) & (t <= start + 0.2)
            z[inside] += 0.0025 * (1.0 - np.cos(2 * np.pi * (t[inside] - start) / 0.2))
        pulses = (ForcePulse('q', 4.5, 2.0, 2.0),)
        return Scenario('rig_bumps', _profile(kind, t, z), speed=SPEED, duration=duration,
                        actuator=pulses)
    if kind == 'square':
        # from rest, edges every second from t = 0.5 s, each a 20 ms ramp
        edges = np.arange(0.5, duration + 0.5, 1.0)
        levels = 0.002 * np.where(np.arange(edges.size) % 2 == 0, 1.0, -1.0)
        times = np.concatenate([[0.0], np.ravel(np.column_stack([edges, edges + 0.02]))])
        values = np.concatenate([[0.0], np.ravel(np.column_stack([np.r_[0.0, levels[:-1]],
                                                                  levels]))])
        return Scenario('rig_square', _profile(kind, t, np.interp(t, times, values)),
                        speed=SPEED, duration=duration)
    if kind == 'chirp':
        # A DAC holds each sample's command (the emulator's forces are zero-order hold), so
        # one pulse per sample, centred on it, is the sampled chirp the controller sends.
        n = int(round(duration * RATE_HZ)) + 1
        tk = np.arange(n) / RATE_HZ
        f0, f1 = 0.5, 10.0
        force = 2.0 * np.sin(2 * np.pi * (f0 * tk + 0.5 * (f1 - f0) * tk ** 2 / duration))
        dt = 1.0 / RATE_HZ
        pulses = tuple(ForcePulse('q', float(tj - 0.5 * dt), dt, float(fj))
                       for tj, fj in zip(tk, force) if fj != 0.0)
        return Scenario('rig_force_chirp', roads.Flat(), speed=SPEED, duration=duration,
                        actuator=pulses)
    raise ValueError(f'unknown rig excitation {kind!r}; known: {", ".join(EXCITATIONS)}')


def emulate_run(kind: str, effects: Sequence[str] = (), *, duration: float = DURATION,
                vehicle: Path = VEHICLE) -> Trace:
    """Return the emulated rig's run (exact sensors: the encoders quantise them later)."""
    params = VehicleParams.from_yaml(vehicle)
    return emulate(rig_scenario(kind, duration), [parse_effect(e) for e in effects], params,
                   rate_hz=RATE_HZ, noise=None,
                   channels=('disp_sprung_q', 'disp_unsprung_q'))


def encoder_mm(position_m: np.ndarray, home_mm: float) -> np.ndarray:
    """Return what an encoder reads (mm, whole counts) for positions from home (m)."""
    counts = np.floor((home_mm + 1e3 * np.asarray(position_m)) / COUNT_MM + 1e-9)
    return counts * COUNT_MM


def _write_csv(path: Path, headers: Sequence[str], columns: Sequence[np.ndarray],
               formats: Sequence[str]) -> None:
    head = ','.join(f'"{name}"' for name in headers)
    rows = np.column_stack(columns)
    fmt = ','.join(formats)
    body = [fmt % tuple(row) for row in rows]
    path.write_bytes(('\r\n'.join([head, *body]) + '\r\n').encode())


def write_run(folder: Path, trace: Trace, seed: int) -> None:
    """
    Write one run's files (``positions.csv``, ``force.csv``) and its map into ``folder``.

    Parameters
    ----------
    folder : Path
        A new folder.
    trace : Trace
        The emulated run (:func:`emulate_run`): its road, tire and body positions (m, from
        rest) and its actuator force.
    seed : int
        Seed of the run's home readings (a few counts off :data:`HOME_MM`).
    """
    rng = np.random.default_rng(seed)
    home = {part: value + COUNT_MM * int(rng.integers(-HOME_SPREAD, HOME_SPREAD + 1))
            for part, value in HOME_MM.items()}
    folder.mkdir(parents=True)
    t = trace.time
    road = encoder_mm(trace.road[:, 0], home['road'])
    tire = encoder_mm(trace.channels['disp_unsprung_q'], home['tire'])
    body = encoder_mm(trace.channels['disp_sprung_q'], home['body'])
    _write_csv(folder / 'positions.csv', POSITION_HEADERS, (t, road, t, tire, t, body),
               ('%.3f', '%.2f') * 3)
    _write_csv(folder / 'force.csv', FORCE_HEADERS, (t, trace.forces[:, 0]),
               ('%.3f', '%.4f'))
    shutil.copyfile(MAP, folder / 'map.yaml')


def write_runs(out: Path, effects: Sequence[str] = (), runs: Sequence[tuple] = RUNS, *,
               duration: float = DURATION, vehicle: Path = VEHICLE) -> list[Path]:
    """
    Emulate the rig and write every run's files into ``out``, with ``labels.json``.

    Parameters
    ----------
    out : Path
        A new folder: ``rig_quarter.yaml`` (the nominal rig), one folder per run and
        ``labels.json`` (what the emulated rig hid; a diagnosis must not read it).
    effects : sequence of str
        Hidden effects of the emulated rig (``ride7dof emulate --effect`` syntax).
    runs : sequence of (str, str, int)
        Folder name, excitation (:func:`rig_scenario`) and seed of each run.
    duration : float
        Length of each run (s).
    vehicle : Path
        The rig's nominal vehicle YAML.

    Returns
    -------
    list of Path
        The run folders, each with its ``map.yaml``.
    """
    out = Path(out)
    if out.exists():
        raise FileExistsError(f'{out} already exists; refusing to overwrite it')
    out.mkdir(parents=True)
    shutil.copyfile(vehicle, out / 'rig_quarter.yaml')
    params = VehicleParams.from_yaml(vehicle)
    folders, info = [], {}
    for name, kind, seed in runs:
        trace = emulate_run(kind, effects, duration=duration, vehicle=vehicle)
        write_run(out / name, trace, seed)
        folders.append(out / name)
        info[name] = labels([parse_effect(e) for e in effects], rig_scenario(kind, duration),
                            seed, params=params, rate_hz=RATE_HZ, noise=None,
                            recording=str(out / name))
    (out / 'labels.json').write_text(json.dumps(info, indent=2) + '\n')
    return folders


def main(argv: Sequence[str] | None = None) -> int:
    """Write the rig's runs (command line: ``--out DIR [--effect NAME:k=v ...]``)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', required=True, type=Path, help='new folder for the runs')
    parser.add_argument('--effect', action='append', default=[], metavar='NAME[:k=v,...]',
                        help='hidden effect of the emulated rig, repeatable')
    parser.add_argument('--run', action='append', default=[], metavar='NAME:EXCITATION:SEED',
                        help=f'a run to write, repeatable (excitations: '
                             f'{", ".join(EXCITATIONS)}); default: '
                             f'{" ".join(":".join(map(str, run)) for run in RUNS)}')
    parser.add_argument('--duration', type=float, default=DURATION, help='seconds per run')
    parser.add_argument('--vehicle', type=Path, default=VEHICLE, help='nominal rig YAML')
    args = parser.parse_args(argv)
    runs = []
    for text in args.run:
        parts = text.split(':')
        if len(parts) != 3 or parts[1] not in EXCITATIONS or not parts[2].isdigit():
            parser.error(f'--run {text!r}: expected NAME:EXCITATION:SEED with an excitation of '
                         f'{", ".join(EXCITATIONS)} and a whole seed')
        runs.append((parts[0], parts[1], int(parts[2])))
    folders = write_runs(args.out, args.effect, runs or RUNS, duration=args.duration,
                         vehicle=args.vehicle)
    hidden = ', '.join(args.effect) or 'no effect'
    print(f'wrote {len(folders)} runs of the quarter-car rig ({hidden}) to {args.out}: '
          f'{", ".join(folder.name for folder in folders)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
