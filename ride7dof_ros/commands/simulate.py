# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof simulate SCENARIO --out DIR``: the recording the node would make, faster than real time.

Uses the same model, road and sensor code as the node, without DDS. The vehicle YAML names the
layout (``full``, ``half_pitch``, ``half_roll``, ``quarter``); ``--channels`` picks the sensors:
``default`` (the accelerometers and the gyro), ``all`` (also the displacement and travel
sensors) or a comma-separated list of channel names of the layout.

``--model`` runs a model file (INTERFACE.md "Model file", ``ride7dof gap``'s ``model.yaml``)
with its effects: the model with effects of :mod:`ride7dof_ros.core.plant`, stepped one sample
at a time by :class:`~ride7dof_ros.core.plant.EffectStepper` as a real-time loop would (the
same model the diagnosis fitted). Actuator-side effects (gain, lag, delay) act on the scenario's
force commands, which the recording keeps; sensor-side effects (IMU position, drift, the
acquisition low-pass and delay) shape the readings as the acquisition chain would, and the
sensor noise is added to what the chain delivers (the noise of the recorded channels). An
effect that cannot run causally (the tire enveloping looks at the road ahead) is refused in one
line that says why; ``--linear-only`` runs the vehicle block alone and warns on stderr which
effects it drops. A model file without effects is a vehicle file (the linear model).
``--vehicle`` takes a vehicle YAML or a model file without effects. The recording's metadata
names the file that ran (``ride7dof.model``), the sha256 of its bytes
(``ride7dof.model_sha256``) and the effects that ran (``ride7dof.model_effects``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from ride7dof_ros.core.model import N_Q
from ride7dof_ros.core.scenario import Scenario, load_scenario
from ride7dof_ros.core.sensors import (
    SensorLayout,
    SensorNoise,
    check_channels,
    layout_channels,
    orientation_quaternion,
)
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.timebase import check_rate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ModelFileError, RecordingError
from ride7dof_ros.io.modelfile import ModelFile, file_sha256, load_model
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
                        help='model file (model.yaml of ride7dof gap): runs its vehicle with its '
                             'effects')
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
                  linear_only: bool = False) -> tuple[ModelFile, tuple[str, ...]]:
    """
    Return the model of a model file and the effects it drops (``--linear-only``).

    Raises
    ------
    ModelFileError
        For a bad file; for ``--vehicle`` with a model that has effects; for an effect that
        cannot run in real time, unless ``linear_only``.
    """
    model = load_model(path)
    if model.effects and option != '--model':
        raise ModelFileError(f'{option} {path}: the model has effects '
                             f'({", ".join(model.effect_names)}); give it with --model')
    if linear_only:
        return dataclasses.replace(model, effects=()), model.effect_names
    problem = model.realtime_problem()
    if problem is not None:
        raise ModelFileError(f'{option} {path}: cannot run in real time: {problem}; pass '
                             f'--linear-only to run its vehicle block without its effects')
    return model, ()


def simulate_model(scenario: Scenario, model: ModelFile, rate_hz: float,
                   sensors: SensorLayout, noise: SensorNoise) -> Trace:
    """
    Return the recording of ``scenario`` on ``model`` with its effects, stepped in real time.

    The scenario's inputs as :func:`ride7dof_ros.core.simulation.simulate` samples them, run
    one step at a time by :class:`~ride7dof_ros.core.plant.EffectStepper`
    (:meth:`~ride7dof_ros.io.modelfile.ModelFile.stepper`); the noise is added
    to the readings the acquisition chain delivers. The trace records the force commands and
    the layout's states (the full car's coordinates, averaged over each corner's members).
    """
    params = model.vehicle
    rate_hz = check_rate(rate_hz)
    n = int(round(scenario.duration * rate_hz)) + 1
    time = np.arange(n) / rate_hz
    road = np.ascontiguousarray(scenario.wheel_heights(time, params.wheelbase, params.layout))
    forces = np.ascontiguousarray(scenario.forces(time, params.layout), dtype=float)
    stepper = model.stepper(rate_hz, sensors, road[0], forces[0])
    names = stepper.channels
    readings = np.empty((n, len(names)))
    states = np.empty((n, 2 * N_Q))
    readings[0], states[0] = stepper.outputs(), stepper.x[:2 * N_Q]
    for k in range(1, n):
        stepper.step(road[k], forces[k])
        readings[k], states[k] = stepper.outputs(), stepper.x[:2 * N_Q]
    if not noise.is_off:
        readings = readings + noise.generator(names).sample(n)
    if params.layout != 'full':
        back = np.linalg.pinv(params.layout_spec.selection)
        layout_states = np.hstack([states[:, :N_Q] @ back.T, states[:, N_Q:] @ back.T])
    else:
        layout_states = states
    meta = {'scenario': scenario.name, 'rate_hz': rate_hz,
            'events': scenario.events(params.wheelbase)}
    return Trace(time=time, start_ns=0,
                 channels={name: readings[:, i] for i, name in enumerate(names)},
                 road=road, forces=forces, speed=np.full(n, scenario.speed),
                 orientation=orientation_quaternion(states[:, 1], states[:, 2]),
                 states=layout_states, meta=meta, layout=params.layout)


def run(args: argparse.Namespace) -> int:
    """Simulate and write the recording."""
    model_path = getattr(args, 'model', None)
    if model_path is not None and args.vehicle is not None:
        raise ModelFileError('--model and --vehicle: give one of them')
    if getattr(args, 'linear_only', False) and model_path is None:
        raise ModelFileError('--linear-only applies to --model only')
    scenario = load_scenario(args.scenario)
    model, dropped = ModelFile(VehicleParams()), ()
    source = model_path if model_path is not None else args.vehicle
    if source is not None:
        model, dropped = model_vehicle(source, '--model' if model_path is not None
                                       else '--vehicle', getattr(args, 'linear_only', False))
        digest = file_sha256(source)
    params = model.vehicle
    if dropped:
        print(f'ride7dof simulate: warning: --linear-only drops the effects of {source}: '
              f'{", ".join(dropped)}', file=sys.stderr)
    sensors = SensorLayout(channels=_channels(args.channels, params.layout))
    noise = SensorNoise.off() if args.no_noise else SensorNoise(seed=args.seed)
    if model.effects:
        trace = simulate_model(scenario, model, args.rate, sensors, noise)
    else:
        trace = simulate(scenario, params, rate_hz=args.rate, layout=sensors, noise=noise)
    if source is not None:
        # Custom data of metadata.yaml (ride7dof.model, ride7dof.model_sha256).
        meta = dict(trace.meta, model=str(source), model_sha256=digest)
        if model.effects:
            meta['model_effects'] = ','.join(model.effect_names)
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
