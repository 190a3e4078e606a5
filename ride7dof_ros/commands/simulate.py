# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof simulate SCENARIO --out DIR``: the recording the node would make, faster than real time.

Uses the same model, road and sensor code as the node, without DDS. The vehicle YAML names the
layout (``full``, ``half_pitch``, ``half_roll``, ``quarter``); ``--channels`` picks the sensors:
``default`` (the accelerometers and the gyro), ``all`` (also the displacement and travel
sensors) or a comma-separated list of channel names of the layout.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import SensorLayout, SensorNoise, check_channels, layout_channels
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io.recording import write_recording


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``simulate``."""
    parser.add_argument('scenario', help='built-in scenario name or scenario YAML file')
    parser.add_argument('--out', required=True, type=Path, help='new recording directory')
    parser.add_argument('--seed', type=int, default=0, help='seed of the sensor noise')
    parser.add_argument('--no-noise', action='store_true', help='noise-free sensors')
    parser.add_argument('--rate', type=float, default=1000.0, help='sample rate (Hz)')
    parser.add_argument('--vehicle', type=Path,
                        help='vehicle YAML, any layout (the nominal full car by default)')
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


def run(args: argparse.Namespace) -> int:
    """Simulate and write the recording."""
    scenario = load_scenario(args.scenario)
    params = VehicleParams.from_yaml(args.vehicle) if args.vehicle else VehicleParams()
    sensors = SensorLayout(channels=_channels(args.channels, params.layout))
    noise = SensorNoise.off() if args.no_noise else SensorNoise(seed=args.seed)
    trace = simulate(scenario, params, rate_hz=args.rate, layout=sensors, noise=noise)
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RecordingError(f'cannot create the folder of {args.out}: {err}') from err
    write_recording(trace, args.out, accel_var=noise.accel_std ** 2,
                    gyro_var=noise.gyro_std ** 2)
    print(f'wrote {args.out} ({scenario.name}, {params.layout} layout, {len(trace.channels)} '
          f'channels, {trace.time[-1]:.2f} s at {trace.rate_hz:.0f} Hz)')
    return 0
