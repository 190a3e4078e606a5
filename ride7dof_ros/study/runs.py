# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
One run of a study: the offline simulation of its case and the figures of its trace.

:func:`run_figures` works on a trace's channels and inputs only (the body IMU's specific
forces, each corner's suspension travel and unsprung displacement, the road heights), so it
gives the same figures for a run of the sweep and for the recording ``ride7dof simulate
--channels all --no-noise`` writes of the same case (``test/test_sweep.py`` checks it):

- ``a_wz``, ``a_v``, ``vdv_z``, ``vdv_total``, ``comfort``: ISO 2631-1 at the body IMU
  (:func:`ride7dof_ros.core.comfort.comfort_summary`; m/s^2, m/s^1.75, Annex C label);
- ``travel_peak``, ``travel_rms``: the largest |suspension travel| from the static position at
  any corner, and the largest r.m.s. travel of a corner (m);
- ``tire_load_rms``: the largest r.m.s. dynamic tire load of a corner, relative to its static
  load (-); the dynamic load is ``kt (dz_r - dz_u) + ct (rate of dz_r - dz_u)``, deviations from
  the start at rest, rates as the slope of the step that ends at a sample (the convention of
  :func:`ride7dof_ros.core.simulation.road_rate`);
- ``tire_unloaded``: the share of samples at which the load of some tire is below zero (the
  linear model keeps the tire on the road, so this is when a real tire would lift off, -).

A run whose states leave their physical range (:mod:`ride7dof_ros.core.limits`) or whose figures
are not finite is a failed row with the reason; so is one whose vehicle is invalid.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ride7dof_ros.core.comfort import comfort_summary
from ride7dof_ros.core.limits import MAX_ANGLE, MAX_TRAVEL
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.road import Iso8608Road
from ride7dof_ros.core.scenario import Scenario
from ride7dof_ros.core.sensors import SensorLayout, corner_channels, layout_channels
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import Ride7dofError
from ride7dof_ros.study.spec import Run, Study

#: The figures of a run (columns of the results table), numbers first.
METRICS = ('a_wz', 'a_v', 'vdv_z', 'vdv_total', 'travel_peak', 'travel_rms', 'tire_load_rms',
           'tire_unloaded')
#: Columns every row has besides the inputs and :data:`METRICS`.
STATUS_COLUMNS = ('status', 'reason', 'comfort', 'seconds')


def study_channels(layout: str) -> tuple[str, ...]:
    """Return the channels a run simulates: the IMU's specific forces, travel, wheel motion."""
    wanted = (('imu_ax', 'imu_ay', 'imu_az') + corner_channels('travel', layout)
              + corner_channels('disp_unsprung', layout))
    return tuple(name for name in layout_channels(layout) if name in wanted)


def _backward_rate(values: np.ndarray, dt: float) -> np.ndarray:
    out = np.zeros_like(values)
    out[1:] = np.diff(values, axis=0) / dt
    return out


def run_figures(trace: Trace, params: VehicleParams) -> dict[str, Any]:
    """
    Return the figures of one run from its trace (see the module's docstring).

    Parameters
    ----------
    trace : Trace
        A simulated run or a recording of it, with the channels of :func:`study_channels`.
    params : VehicleParams
        The vehicle that ran (its tire rates and static loads).

    Returns
    -------
    dict
        :data:`METRICS` (floats) and ``comfort`` (the ISO 2631-1 Annex C label).

    """
    comfort = comfort_summary(trace)
    corners = params.corners
    travel = np.column_stack([trace.channels[f'travel_{c}'] for c in corners])
    wheel = np.column_stack([trace.channels[f'disp_unsprung_{c}'] for c in corners])
    deflection = (trace.road - trace.road[0]) - wheel
    load = params.kt * deflection
    if np.any(params.ct > 0):
        load = load + params.ct * _backward_rate(deflection, trace.dt)
    static = RideModel(params).static_loads()['tire_force']
    relative = load / static
    return {'a_wz': comfort['a_wz'], 'a_v': comfort['a_v'], 'vdv_z': comfort['vdv_z'],
            'vdv_total': comfort['vdv_total'],
            'travel_peak': float(np.max(np.abs(travel))),
            'travel_rms': float(np.max(np.sqrt(np.mean(travel ** 2, axis=0)))),
            'tire_load_rms': float(np.max(np.sqrt(np.mean(relative ** 2, axis=0)))),
            'tire_unloaded': float(np.mean(np.any(relative < -1.0, axis=1))),
            'comfort': comfort['comfort']}


@functools.lru_cache(maxsize=64)
def iso_road(road_class: str, seed: int, length: float) -> Iso8608Road:
    """Return an ISO 8608 road, built once per process (a worker reuses it for every speed)."""
    return Iso8608Road(road_class, length=length, seed=seed)


def run_scenario(study: Study, run: Run) -> Scenario:
    """Return a run's scenario, its ISO 8608 road from the process's cache."""
    entry = study.scenarios[run.entry]
    if not entry.is_iso:
        return study.scenario(run)
    spec = study.iso_mapping(run)
    road = iso_road(run.road_class, run.road_seed, study.road_length)
    return Scenario(spec['name'], road, speed=run.speed, duration=study.duration,
                    start=spec['start'])


def _problem(trace: Trace, params: VehicleParams) -> str | None:
    """
    Return why a run diverged, or None.

    Its states are not finite, or a coordinate left the margins of :mod:`ride7dof_ros.core.limits`
    beyond the road: heave from the mean road or a wheel from its road by more than
    :data:`~ride7dof_ros.core.limits.MAX_TRAVEL` plus the highest road, roll or pitch by more
    than :data:`~ride7dof_ros.core.limits.MAX_ANGLE` (the exact limits of
    :func:`~ride7dof_ros.core.limits.state_limits` cost 0.2 s a vehicle, ten runs' time).
    """
    states = trace.states
    if not np.all(np.isfinite(states)):
        return 'diverged: state is not finite'
    spec = params.layout_spec
    nb = len(spec.body)
    height = float(np.max(np.abs(trace.road))) if trace.road.size else 0.0
    checks = [('heave', states[:, 0] - trace.road.mean(axis=1), MAX_TRAVEL + height, 'm')]
    checks += [({'phi': 'roll', 'theta': 'pitch'}.get(name, name), states[:, i], MAX_ANGLE,
                'rad') for i, name in enumerate(spec.body[1:], start=1)]
    checks += [(f'wheel travel {c}', states[:, nb + j] - trace.road[:, j], MAX_TRAVEL + height,
                'm') for j, c in enumerate(spec.corners)]
    for name, values, limit, unit in checks:
        worst = int(np.argmax(np.abs(values)))
        if abs(values[worst]) > limit:
            return (f'diverged at {trace.time[worst]:.3f} s: {name} {values[worst]:.3g} {unit} '
                    f'beyond +-{limit:.3g} {unit}')
    return None


def run_one(study: Study, run: Run) -> dict[str, Any]:
    """
    Simulate one run and return its row: the inputs, :data:`METRICS` and the status.

    A run that fails (an invalid vehicle, a scenario error, divergence, figures that are not
    finite) is a row with ``status`` ``failed``, the ``reason`` and NaN figures; nothing is
    raised.
    """
    start = time.perf_counter()
    row: dict[str, Any] = run.inputs()
    row.update({name: float('nan') for name in METRICS})
    row.update(status='ok', reason='', comfort='')
    try:
        params = study.params(run)
        scenario = run_scenario(study, run)
        layout = SensorLayout(channels=study_channels(params.layout))
        with np.errstate(all='ignore'):
            trace = simulate(scenario, params, rate_hz=study.rate_hz, layout=layout)
        problem = _problem(trace, params)
        if problem is None:
            figures = run_figures(trace, params)
            bad = [k for k in METRICS if not np.isfinite(figures[k])]
            problem = f'diverged: {", ".join(bad)} not finite' if bad else None
            row.update(figures)
        if problem is not None:
            row.update({name: float('nan') for name in METRICS})
            row.update(status='failed', reason=problem, comfort='')
    except Ride7dofError as err:
        row.update(status='failed', reason=f'{type(err).__name__}: {" ".join(str(err).split())}')
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as err:
        row.update(status='failed', reason=f'{type(err).__name__}: {err}')
    row['seconds'] = time.perf_counter() - start
    return row


def run_batch(study: Study, runs: Sequence[Run]) -> list[dict[str, Any]]:
    """Return the rows of a batch of runs, in order (one Dask task)."""
    return [run_one(study, run) for run in runs]


def warm_up() -> float:
    """
    Compile (or load from numba's cache) the simulation's kernels in this process.

    Returns the seconds it took; a worker calls it once before its first batch.
    """
    start = time.perf_counter()
    params = VehicleParams()
    scenario = Scenario('warm_up', Iso8608Road('C', length=20.0, seed=0), speed=10.0,
                        duration=0.5)
    trace = simulate(scenario, params, rate_hz=200.0,
                     layout=SensorLayout(channels=study_channels('full')))
    run_figures(trace, params)
    return time.perf_counter() - start


__all__ = ['METRICS', 'STATUS_COLUMNS', 'iso_road', 'run_batch', 'run_figures', 'run_one',
           'run_scenario', 'study_channels', 'warm_up']
