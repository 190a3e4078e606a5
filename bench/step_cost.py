# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
CPU of the node's per-step model work, against the numpy reference, in one process.

Times the pieces of a step the node computes before it waits for the step's deadline (no ROS:
the publishing is ``bench/realtime.py``'s): the exact-discretisation step, the readings of the
full car (:meth:`~ride7dof_ros.core.simulation.Stepper.outputs`, the compiled kinematics of
:func:`~ride7dof_ros.core.sensors.readings_kernel`), the same readings from the numpy
reference :func:`~ride7dof_ros.core.sensors.sensor_outputs` as the baseline, the noise draw,
the state check and the IMU quaternion. Each figure is the best of ``--repeat`` runs of
``--calls`` calls (µs per call); the ratio compiled / numpy is the one to compare across
machines, the absolute figures depend on this one's load.

``--truth`` times, in one process with rclpy and no subscriber, the node's whole work for one
full-car sample (the model's step, the readings, building every message and handing each to
DDS, as :meth:`~ride7dof_ros.ros.node.SimNode._publish_sample` does, without the wait) with the
ground truth off (the baseline, measured in the same run), with each of ``ground_truth.odom``,
``ground_truth.joint_states`` and ``ground_truth.tire_loads`` alone and with all three, and
prints each as a ratio to the baseline: the issue's budget for the extra topics is 1.10.

Usage::

    .venv/bin/python bench/step_cost.py [--calls 20000] [--repeat 5] [--truth]
"""

from __future__ import annotations

import argparse
import sys
import timeit
from collections.abc import Callable

import numpy as np

from ride7dof_ros.core.limits import state_limits, state_problem
from ride7dof_ros.core.sensors import SensorNoise, orientation_quaternion, sensor_outputs
from ride7dof_ros.core.simulation import Stepper
from ride7dof_ros.core.vehicle import VehicleParams


def _per_call(func: Callable[[], object], calls: int, repeat: int) -> float:
    """Return the best time of one call over ``repeat`` runs of ``calls`` calls (µs)."""
    return min(timeit.repeat(func, number=calls, repeat=repeat)) / calls * 1e6


def main(argv: list[str] | None = None) -> int:
    """Time the per-step pieces and print one line each, then the ratio to the reference."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--calls', type=int, default=20000, help='calls per run')
    parser.add_argument('--repeat', type=int, default=5, help='runs; the best is kept')
    parser.add_argument('--truth', action='store_true',
                        help="time the node's sample with and without the ground truth")
    args = parser.parse_args(argv)
    if args.truth:
        return _truth_cost(args.calls, args.repeat)
    params = VehicleParams.nominal('full')
    stepper = Stepper(params, 1000.0)  # compiles (or loads) the kinematics once
    road = np.full(len(params.corners), 0.01)
    stepper.step(road)
    noise = SensorNoise().generator(stepper.channels)
    limits = state_limits(params, 0.1)
    x = stepper.x
    pieces = {
        'step (exact discretisation)': lambda: stepper.step(road),
        'outputs, compiled (the node)': stepper.outputs,
        'outputs, numpy reference': lambda: sensor_outputs(stepper.params, stepper.layout,
                                                           stepper.x, stepper.accelerations()),
        'noise draw': noise.sample,
        'state check': lambda: state_problem(stepper.x, stepper.road, limits),
        'IMU quaternion': lambda: orientation_quaternion(x[1], x[2]),
    }
    times = {}
    for name, func in pieces.items():
        times[name] = _per_call(func, args.calls, args.repeat)
        print(f'{name:32s} {times[name]:8.1f} us', flush=True)
    np.testing.assert_allclose(stepper.outputs(),
                               sensor_outputs(stepper.params, stepper.layout, stepper.x,
                                              stepper.accelerations()), rtol=0, atol=1e-9)
    ratio = times['outputs, compiled (the node)'] / times['outputs, numpy reference']
    print(f'outputs compiled / numpy reference: {ratio:.3f} (same readings within 1e-9)')
    return 0


def _sample_work(truth: tuple[str, ...], calls: int, repeat: int) -> float:
    """Return the best time (µs) of one sample's work of a node with these ground truths."""
    import rclpy
    from rclpy.parameter import Parameter

    from ride7dof_ros.ros.node import SimNode

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = SimNode(context=context, parameter_overrides=[
            Parameter('noise', value=False),
            *(Parameter(f'ground_truth.{name}', value=True) for name in truth)])
        run = node._prepare_run()
        stepper, messages = run.stepper, node._messages
        road = np.full(len(run.zero), 0.01)
        due = run.due(0)

        def sample() -> None:
            y = stepper.outputs()
            quat = orientation_quaternion(stepper.x[1], stepper.x[2])
            frames = messages.sample(1_798_000_000_000_000_000, due, y, quat, stepper.road,
                                     run.zero, True)
            if messages.has_truth:
                frames += messages.truth(1_798_000_000_000_000_000, stepper)
            for pub, data in frames:
                pub.publish(data)
            stepper.step(road)

        best = _per_call(sample, calls, repeat)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return best


def _truth_cost(calls: int, repeat: int) -> int:
    """Print the sample's work with each ground truth and all, as ratios to none."""
    cases = {'none (baseline)': (), 'odom': ('odom',), 'joint_states': ('joint_states',),
             'tire_loads': ('tire_loads',), 'all three': ('odom', 'joint_states', 'tire_loads')}
    times = {}
    for _ in range(2):  # interleaved twice, the best of both, so that load hits every case
        for name, truth in cases.items():
            took = _sample_work(truth, max(1, calls // 10), repeat)
            times[name] = min(times.get(name, took), took)
    base = times['none (baseline)']
    for name, took in times.items():
        print(f'sample with ground truth {name:16s} {took:8.1f} us  {took / base:6.3f}x',
              flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
