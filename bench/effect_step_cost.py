# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
CPU of one real-time step of the model with effects against the linear model's, in one run.

The model with effects is :class:`~ride7dof_ros.core.plant.EffectStepper` with what a fitted
real case holds (strut friction, bump stops, tire damping and the acquisition low-pass); the
baseline is the linear :class:`~ride7dof_ros.core.simulation.Stepper` of the same vehicle, both
at 1 kHz on the same road (a 2 Hz, 3 cm sine under every wheel, so that friction slides and
the stops engage). The effect stepper computes its readings in its step (the low-pass and the
delay must see every sample), so two ratios are printed: its step against the linear
``Stepper.step`` (the issue's target, <= 3x) and its step plus ``outputs()`` against the linear
step plus ``outputs()`` (the same work on both sides). Each figure is the best of ``--repeat``
runs of ``--calls`` calls, the two models interleaved; the ratios are what to compare across
machines, the absolute figures depend on this one's load.

Usage::

    .venv/bin/python bench/effect_step_cost.py [--calls 20000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import sys
import timeit
from collections.abc import Callable

import numpy as np

from ride7dof_ros.core.effects import PlantConfig
from ride7dof_ros.core.plant import EffectStepper
from ride7dof_ros.core.simulation import Stepper
from ride7dof_ros.core.vehicle import VehicleParams

RATE_HZ = 1000.0


def _per_call(func: Callable[[], object], calls: int, repeat: int) -> float:
    """Return the best time of one call over ``repeat`` runs of ``calls`` calls (µs)."""
    return min(timeit.repeat(func, number=calls, repeat=repeat)) / calls * 1e6


def fitted_case() -> PlantConfig:
    """Return the model of a fitted case: strut friction, bump stops, tire damping, low-pass."""
    return PlantConfig(params=VehicleParams(), friction=(150.0, 1e-3),
                       bump_stop=(0.015, 2e4, 2.0), tire_damping=300.0,
                       lowpass=(40.0, 4.0, 'butterworth'))


def main(argv: list[str] | None = None) -> int:
    """Time both steppers, interleaved, and print the figures and their ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--calls', type=int, default=20000, help='calls per run')
    parser.add_argument('--repeat', type=int, default=5, help='runs; the best is kept')
    args = parser.parse_args(argv)
    n = 4096
    road = 0.03 * np.sin(2.0 * np.pi * 2.0 * np.arange(n) / RATE_HZ)[:, None] * np.ones(4)
    road = np.ascontiguousarray(road)
    zero = np.zeros(4)
    linear = Stepper(VehicleParams(), RATE_HZ, road0=road[0])
    effects = EffectStepper(fitted_case(), RATE_HZ, road0=road[0], forces0=zero)
    counter = {'linear': 0, 'effects': 0}

    def linear_step() -> None:
        k = counter['linear'] = (counter['linear'] + 1) % n
        linear.step(road[k])

    def linear_both() -> None:
        linear_step()
        linear.outputs()

    def effect_step() -> None:
        k = counter['effects'] = (counter['effects'] + 1) % n
        effects.step(road[k], zero)

    def effect_both() -> None:
        effect_step()
        effects.outputs()

    pieces = {'linear Stepper.step': linear_step,
              'EffectStepper.step': effect_step,
              'linear step + outputs': linear_both,
              'EffectStepper step + outputs': effect_both}
    times: dict[str, float] = {}
    for _ in range(2):  # interleaved twice, the best of both, so that load hits every piece
        for name, func in pieces.items():
            took = _per_call(func, args.calls, args.repeat)
            times[name] = min(times.get(name, took), took)
    for name, took in times.items():
        print(f'{name:30s} {took:8.2f} us', flush=True)
    step = times['EffectStepper.step'] / times['linear Stepper.step']
    both = times['EffectStepper step + outputs'] / times['linear step + outputs']
    print(f'EffectStepper.step / linear Stepper.step: {step:.2f}x (target <= 3x)')
    print(f'step + outputs, effects / linear: {both:.2f}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
