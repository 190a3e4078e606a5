# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Offline simulator against scipy's ``solve_ivp`` on the same ISO 8608 road.

Runs the exact-discretisation simulator (:func:`ride7dof_ros.core.simulation.propagate` and the
whole :func:`ride7dof_ros.core.simulation.simulate_inputs`, states plus sensors) and scipy's RK45
(rtol 1e-9) on the same sampled road, linear between samples (first-order hold), in the same
process, and prints the real-time factor, the speed ratio and the largest differences of the
states and the sensor outputs. numba's compile (or cache load) time is measured on a first
small call and excluded from the timings. BLAS runs single-threaded (``OPENBLAS_NUM_THREADS=1``
unless set): for 14-state matrices its threads only add overhead, badly so on a busy machine.

Usage::

    .venv/bin/python bench/offline.py [--duration 60] [--speed 15] [--rate 1000] [--class C]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

for _name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_name, '1')

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from ride7dof_ros.core.model import RideModel  # noqa: E402
from ride7dof_ros.core.road import Iso8608Road  # noqa: E402
from ride7dof_ros.core.sensors import CHANNELS, SensorLayout, sensor_outputs  # noqa: E402
from ride7dof_ros.core.simulation import propagate, simulate_inputs  # noqa: E402
from ride7dof_ros.core.vehicle import VehicleParams  # noqa: E402


def _best_of(repeats: int, func) -> tuple[float, object]:
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = func()
        best = min(best, time.perf_counter() - start)
    return best, result


def _solve_ivp_run(model: RideModel, time_s: np.ndarray, road: np.ndarray, x0: np.ndarray,
                   rtol: float) -> np.ndarray:
    a, b_road = model.a, model.b[:, :4]
    dt = time_s[1] - time_s[0]
    slope = np.diff(road, axis=0) / dt
    last = len(time_s) - 2

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        k = min(int(t / dt), last)
        return a @ x + b_road @ (road[k] + (t - time_s[k]) * slope[k])

    sol = solve_ivp(rhs, (time_s[0], time_s[-1]), x0, method='RK45', rtol=rtol, atol=1e-12,
                    t_eval=time_s)
    if not sol.success:
        raise RuntimeError(f'solve_ivp failed: {sol.message}')
    return sol.y.T, sol.nfev


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--duration', type=float, default=60.0, help='simulated time (s)')
    parser.add_argument('--speed', type=float, default=15.0, help='speed (m/s)')
    parser.add_argument('--rate', type=float, default=1000.0, help='sample rate (Hz)')
    parser.add_argument('--class', dest='road_class', default='C', help='ISO 8608 class')
    parser.add_argument('--rtol', type=float, default=1e-9, help='solve_ivp rtol')
    parser.add_argument('--repeats', type=int, default=5, help='repeats of the fast runs')
    args = parser.parse_args(argv)

    params = VehicleParams()
    model = RideModel(params)
    length = args.speed * args.duration + params.wheelbase + 10.0
    start = time.perf_counter()
    road_profile = Iso8608Road(args.road_class, length=length, seed=8608)
    t_road = time.perf_counter() - start
    n = int(round(args.duration * args.rate)) + 1
    time_s = np.arange(n) / args.rate
    road = road_profile.wheel_heights(args.speed * time_s, params.wheelbase)
    forces = np.zeros_like(road)
    x0 = np.zeros(14)
    dt = 1.0 / args.rate

    start = time.perf_counter()
    propagate(params, dt, road[:10], forces[:10], x0)
    t_jit = time.perf_counter() - start
    t_prop, states = _best_of(args.repeats, lambda: propagate(params, dt, road, forces, x0))
    t_sim, trace = _best_of(args.repeats,
                            lambda: simulate_inputs(params, time_s, road, forces))
    start = time.perf_counter()
    states_ivp, nfev = _solve_ivp_run(model, time_s, road, x0, args.rtol)
    t_ivp = time.perf_counter() - start

    w = np.hstack([road, forces])
    outputs_ivp = sensor_outputs(params, SensorLayout(), states_ivp,
                                 model.accelerations(states_ivp, w))
    outputs = trace.matrix(CHANNELS)
    state_diff = np.abs(states - states_ivp).max(axis=0)
    state_scale = np.abs(states).max(axis=0)
    out_diff = np.abs(outputs - outputs_ivp).max(axis=0)
    accel = [i for i, name in enumerate(CHANNELS) if not name.startswith('imu_w')]

    print(f'offline benchmark: {args.duration:g} s of ISO 8608 class {args.road_class} at '
          f'{args.speed:g} m/s, {args.rate:g} Hz ({n} samples), nominal vehicle, '
          f'OPENBLAS_NUM_THREADS={os.environ["OPENBLAS_NUM_THREADS"]}')
    print(f'  road generation (not timed below)  {t_road:8.3f} s')
    print(f'  numba first call (compile/cache)   {t_jit:8.3f} s (excluded)')
    print(f'  propagate (states)                 {t_prop * 1e3:8.2f} ms  '
          f'real-time factor {args.duration / t_prop:10.0f}x')
    print(f'  simulate_inputs (states+sensors)   {t_sim * 1e3:8.2f} ms  '
          f'real-time factor {args.duration / t_sim:10.0f}x')
    print(f'  solve_ivp RK45 rtol {args.rtol:g}         {t_ivp * 1e3:8.0f} ms  '
          f'real-time factor {args.duration / t_ivp:10.1f}x  ({nfev} rhs calls)')
    print(f'  speed ratio vs solve_ivp: propagate {t_ivp / t_prop:8.0f}x, '
          f'simulate_inputs {t_ivp / t_sim:8.0f}x')
    print(f'  max |state difference| / max |state|: {np.max(state_diff / state_scale):.2e} '
          f'(worst {np.argmax(state_diff / state_scale)}: heave {state_diff[0]:.2e} m, '
          f'pitch {state_diff[2]:.2e} rad)')
    print(f'  max |sensor difference|: accelerometers {out_diff[accel].max():.2e} m/s^2 '
          f'(signal peak {np.abs(outputs[:, accel] - 9.81).max():.2f}), gyros '
          f'{out_diff[3:6].max():.2e} rad/s')
    print('  (the exact discretisation has only round-off error; the differences are the '
          'RK45 error)')
    targets = (args.duration / t_sim >= 1000, t_ivp / t_sim >= 50)
    print(f'  targets: >= 1000x real time {"met" if targets[0] else "NOT met"}, '
          f'>= 50x faster than solve_ivp {"met" if targets[1] else "NOT met"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
