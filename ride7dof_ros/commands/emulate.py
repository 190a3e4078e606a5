# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof emulate SCENARIO --effect NAME[:key=value,...] --out DIR``: a test car's recording.

The recording (INTERFACE layout) carries no trace of the effects; what was hidden goes to a
separate labels JSON file, by default ``DIR.labels.json`` beside the recording directory.
``--engine`` chooses the emulator: ``testvehicle`` (default, the nonlinear model of
:mod:`ride7dof_ros.emulator.testvehicle`) or ``mujoco`` (the multibody car of
:mod:`ride7dof_ros.emulator.mujoco_car`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator import DEFAULT_NOISE, EFFECTS, labels, parse_effect
from ride7dof_ros.emulator.labels import ENGINES, emulator
from ride7dof_ros.errors import ParameterError, RecordingError
from ride7dof_ros.io.recording import write_recording


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``emulate``."""
    parser.add_argument('scenario', help='built-in scenario name or scenario YAML file')
    parser.add_argument('--effect', action='append', default=[], metavar='NAME[:k=v,...]',
                        help=f'hidden effect, repeatable: {", ".join(EFFECTS)}, '
                             f'parameter:<name>=<value> or parameter:<name>:scale=<factor>')
    parser.add_argument('--out', required=True, type=Path, help='new recording directory')
    parser.add_argument('--seed', type=int, default=0, help='seed of the sensor noise and bias')
    parser.add_argument('--no-noise', action='store_true', help='exact sensors')
    parser.add_argument('--labels', type=Path,
                        help='labels JSON file (default: DIR.labels.json beside DIR)')
    parser.add_argument('--vehicle', type=Path, help='nominal vehicle YAML (INTERFACE default)')
    parser.add_argument('--rate', type=float, default=1000.0, help='sample rate (Hz)')
    parser.add_argument('--continuous-road', action='store_true',
                        help='tires roll over the true road between samples, not over the '
                             'recorded samples joined linearly')
    parser.add_argument('--start-ns', type=int, default=0,
                        help='stamp of the first sample (ns since the epoch; default 0)')
    parser.add_argument('--channels', metavar='NAME,NAME,...',
                        help='sensor channels to record, comma-separated, e.g. disp_sprung_q,'
                             "travel_q for a rig (testvehicle engine; default: the layout's "
                             'accelerometers and gyro)')
    parser.add_argument('--engine', choices=ENGINES, default='testvehicle',
                        help='emulator: testvehicle (default) or mujoco (a multibody car on the '
                             'MuJoCo physics engine)')


def run(args: argparse.Namespace) -> int:
    """Emulate the test vehicle, write the recording and the labels."""
    effects = [parse_effect(text) for text in args.effect]
    scenario = load_scenario(args.scenario)
    params = VehicleParams.from_yaml(args.vehicle) if args.vehicle else VehicleParams()
    noise = None if args.no_noise else DEFAULT_NOISE
    out = Path(args.out)
    label_path = args.labels if args.labels else out.parent / f'{out.name}.labels.json'
    if label_path.resolve().is_relative_to(out.resolve()):
        raise RecordingError(f'labels file {label_path} must not lie inside the recording {out}')
    if out.exists():
        raise RecordingError(f'recording {out} already exists; refusing to overwrite it')
    engine = getattr(args, 'engine', 'testvehicle')
    options = {}
    if engine == 'testvehicle':
        options['road_input'] = 'continuous' if args.continuous_road else 'sampled'
        if getattr(args, 'channels', None):
            options['channels'] = tuple(name.strip() for name in args.channels.split(','))
    elif getattr(args, 'channels', None):
        raise ParameterError('--channels is an option of the testvehicle engine')
    elif args.continuous_road:
        raise ParameterError('--continuous-road is an option of the testvehicle engine; the '
                             'mujoco car rolls over the recorded road samples')
    trace = emulator(engine)(scenario, effects, params, rate_hz=args.rate, noise=noise,
                             seed=args.seed, start_ns=args.start_ns, **options)
    info = labels(effects, scenario, args.seed, params=params, rate_hz=args.rate, noise=noise,
                  recording=str(out), measure=True, engine=engine)
    accel_var = 0.0 if noise is None else noise.accel_std ** 2
    gyro_var = 0.0 if noise is None else noise.gyro_std ** 2
    for folder in (out.parent, label_path.parent):
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise RecordingError(f'cannot create the folder {folder}: {err}') from err
    write_recording(trace, out, accel_var=accel_var, gyro_var=gyro_var)
    try:
        label_path.write_text(json.dumps(info, indent=2) + '\n')
    except OSError as err:
        raise RecordingError(f'cannot write labels file {label_path}: {err}') from err
    names = ', '.join(effect.name for effect in effects) or 'no effect'
    print(f'wrote {out} ({scenario.name}, {trace.time[-1]:.2f} s at {trace.rate_hz:.0f} Hz, '
          f'{engine}) and its labels {label_path} ({names})')
    return 0
