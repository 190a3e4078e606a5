# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof simulate SCENARIO --out DIR``: the recording the node would make, faster than real time.

Uses the same model, road and sensor code as the node, without DDS. The vehicle YAML names the
layout (``full``, ``half_pitch``, ``half_roll``, ``quarter``); ``--channels`` picks the sensors:
``default`` (the accelerometers and the gyro), ``all`` (also the displacement and travel
sensors) or a comma-separated list of channel names of the layout.

``--model`` runs a model file (INTERFACE.md "Model file", ``ride7dof gap``'s ``model.yaml``):
its vehicle block. A model with effects is refused, since the simulator runs only the linear
model with its parameters for now; ``--linear-only`` runs the vehicle block anyway and warns
on stderr which effects it drops. ``--vehicle`` takes a vehicle YAML or a model file without
effects. The recording's metadata names the file that ran (``ride7dof.model``) and the sha256
of its bytes (``ride7dof.model_sha256``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import SensorLayout, SensorNoise, check_channels, layout_channels
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ModelFileError, RecordingError
from ride7dof_ros.io.modelfile import file_sha256, load_model
from ride7dof_ros.io.recording import write_recording


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``simulate``."""
    parser.add_argument('scenario', help='built-in scenario name or scenario YAML file')
    parser.add_argument('--out', required=True, type=Path, help='new recording directory')
    parser.add_argument('--seed', type=int, default=0, help='seed of the sensor noise')
    parser.add_argument('--no-noise', action='store_true', help='noise-free sensors')
    parser.add_argument('--rate', type=float, default=1000.0, help='sample rate (Hz)')
    parser.add_argument('--vehicle', type=Path,
                        help='vehicle YAML (or model file without effects), any layout (the '
                             'nominal full car by default)')
    parser.add_argument('--model', type=Path,
                        help='model file (model.yaml of ride7dof gap): runs its vehicle; a model '
                             'with effects needs --linear-only')
    parser.add_argument('--linear-only', action='store_true',
                        help="run a model's vehicle block and drop its effects (with a warning)")
    parser.add_argument('--channels', default='default',
                        help='sensor channels: default (accelerometers and gyro), all (also '
                             'displacements and travel) or a comma-separated list')


def _channels(spec: str, layout: str) -> tuple[str, ...] | None:
    """Return the channels ``--channels`` names for ``layout`` (None: the default set)."""
    if spec == 'default':
        return None
    if spec == 'all':
        return layout_channels(layout)
    return check_channels([name.strip() for name in spec.split(',') if name.strip()], layout)


def model_vehicle(path: Path, option: str = '--model',
                  linear_only: bool = False) -> tuple[VehicleParams, tuple[str, ...]]:
    """
    Return the vehicle of a model file and the effects it drops (``--linear-only``).

    Raises
    ------
    ModelFileError
        For a bad file; for a model with effects, unless ``linear_only`` (and never for
        ``--vehicle``, which takes a model without effects only).
    """
    model = load_model(path)
    if model.effects and (option != '--model' or not linear_only):
        hint = ('pass --linear-only to run its vehicle block without them' if option == '--model'
                else 'give it with --model')
        raise ModelFileError(f'{option} {path}: the model has effects '
                             f'({", ".join(model.effect_names)}) and the simulator runs only '
                             f'the linear model with its parameters for now; {hint}')
    return model.vehicle, model.effect_names


def run(args: argparse.Namespace) -> int:
    """Simulate and write the recording."""
    model_path = getattr(args, 'model', None)
    if model_path is not None and args.vehicle is not None:
        raise ModelFileError('--model and --vehicle: give one of them')
    if getattr(args, 'linear_only', False) and model_path is None:
        raise ModelFileError('--linear-only applies to --model only')
    scenario = load_scenario(args.scenario)
    params, dropped = VehicleParams(), ()
    source = model_path if model_path is not None else args.vehicle
    if source is not None:
        params, dropped = model_vehicle(source, '--model' if model_path is not None
                                        else '--vehicle', getattr(args, 'linear_only', False))
        digest = file_sha256(source)
    if dropped:
        print(f'ride7dof simulate: warning: --linear-only drops the effects of {source}: '
              f'{", ".join(dropped)}', file=sys.stderr)
    sensors = SensorLayout(channels=_channels(args.channels, params.layout))
    noise = SensorNoise.off() if args.no_noise else SensorNoise(seed=args.seed)
    trace = simulate(scenario, params, rate_hz=args.rate, layout=sensors, noise=noise)
    if source is not None:
        # Custom data of metadata.yaml (ride7dof.model, ride7dof.model_sha256).
        meta = dict(trace.meta, model=str(source), model_sha256=digest)
        if dropped:
            meta['model_dropped_effects'] = ','.join(dropped)
        trace = dataclasses.replace(trace, meta=meta)
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RecordingError(f'cannot create the folder of {args.out}: {err}') from err
    write_recording(trace, args.out, accel_var=noise.accel_std ** 2,
                    gyro_var=noise.gyro_std ** 2)
    print(f'wrote {args.out} ({scenario.name}, {params.layout} layout, {len(trace.channels)} '
          f'channels, {trace.time[-1]:.2f} s at {trace.rate_hz:.0f} Hz)')
    return 0
