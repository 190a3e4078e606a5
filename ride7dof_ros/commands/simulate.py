"""
``ride7dof simulate SCENARIO --out DIR``: the recording the node would make, faster than real time.

Uses the same model, road and sensor code as the node, without DDS.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import SensorNoise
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
    parser.add_argument('--vehicle', type=Path, help='vehicle YAML (nominal by default)')


def run(args: argparse.Namespace) -> int:
    """Simulate and write the recording."""
    scenario = load_scenario(args.scenario)
    params = VehicleParams.from_yaml(args.vehicle) if args.vehicle else VehicleParams()
    noise = SensorNoise.off() if args.no_noise else SensorNoise(seed=args.seed)
    trace = simulate(scenario, params, rate_hz=args.rate, noise=noise)
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RecordingError(f'cannot create the folder of {args.out}: {err}') from err
    write_recording(trace, args.out, accel_var=noise.accel_std ** 2,
                    gyro_var=noise.gyro_std ** 2)
    print(f'wrote {args.out} ({scenario.name}, {trace.time[-1]:.2f} s at {trace.rate_hz:.0f} Hz)')
    return 0
