# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Running the ride model at a fixed step: one step at a time (the node) or a whole test (offline).

Both paths use the exact discretisation of :class:`ride7dof_ros.core.model.DiscreteModel`: road
heights are linear in time between samples (first-order hold, INTERFACE.md) and actuator forces
are held over a step (zero-order hold, as a forward-command controller sends them). For the
linear model the discrete states at the sample instants are therefore exact up to the round-off
of the matrix exponential, whatever the step; accelerations at a sample are evaluated from the
state and the inputs in force just after it.

Tire damping makes the accelerations depend on the road's rate too; at a sample it is the slope
of the step that ends there (zero at the first sample), the only one a real-time loop knows.

Every layout runs through the same code: the model, its inputs and states have the layout's
size (:class:`ride7dof_ros.core.model.RideModel`) and the sensors read any of the layout's
channels (:func:`ride7dof_ros.core.sensors.sensor_readings`).
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np

from ride7dof_ros.core.model import N_Q, N_X, RideModel
from ride7dof_ros.core.scenario import Scenario
from ride7dof_ros.core.sensors import (
    CHANNELS,
    DISPLACEMENT_KINDS,
    SensorLayout,
    SensorNoise,
    default_channels,
    full_coordinates,
    layout_channels,
    orientation_quaternion,
    readings_kernel,
    sensor_outputs,
    sensor_readings,
)
from ride7dof_ros.core.timebase import check_rate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError


class Stepper:
    """
    The model advanced one fixed step at a time, for a real-time loop.

    Parameters
    ----------
    params : VehicleParams
        The vehicle.
    rate_hz : float
        Step rate (Hz).
    layout : SensorLayout, optional
        Sensor positions and the channels :meth:`outputs` reads (by default those of
        :func:`ride7dof_ros.core.sensors.default_channels`: :data:`CHANNELS` for the full car).
    road0 : ndarray, shape (n_corners,), optional
        Road heights at the start; the model starts at rest on them.

    Attributes
    ----------
    x : ndarray, shape (n_x,)
        Current state (14 for the full car).
    road, forces : ndarray, shape (n_corners,)
        Road heights and actuator forces in force at the current sample.
    road_rate : ndarray, shape (n_corners,)
        The road's slope over the step that ended at the current sample (m/s).
    channels : tuple of str
        The channels of :meth:`outputs`, in order.
    origin : ndarray, shape (n_x,)
        The state at the start: displacement channels read from there.
    """

    def __init__(self, params: VehicleParams, rate_hz: float,
                 layout: SensorLayout | None = None, road0: np.ndarray | None = None) -> None:
        self.params = params
        self.model = RideModel(params)
        self.layout = layout if layout is not None else SensorLayout()
        self.dt = 1.0 / check_rate(rate_hz)
        self.channels = self.layout.channel_names(params.layout)
        disc = self.model.discretize(self.dt)
        nc = len(self.model.corners)
        self._phi = disc.phi
        self._g_road0 = disc.gamma0[:, :nc]
        self._g_road1 = disc.gamma1[:, :nc]
        self._g_force = disc.gamma0[:, nc:] + disc.gamma1[:, nc:]
        self.road = np.zeros(nc) if road0 is None else np.asarray(road0, dtype=float)
        self.forces = np.zeros(nc)
        self.road_rate = np.zeros(nc)
        self.x = self.model.equilibrium(self.road)
        self.origin = self.x.copy()
        # The full car's readings per sample come from the compiled kinematics (sensor_outputs
        # costs ~100 us a call in numpy scalars), its geometry fixed here; one call compiles
        # it (or loads it from numba's cache) now, not at a real-time loop's first step.
        self._kinematics = None
        if params.layout == 'full' and self.channels == CHANNELS:
            self._kinematics = (float(params.gravity),
                                np.asarray(self.layout.imu_position, dtype=float),
                                np.ascontiguousarray(self.layout.sprung_array(params),
                                                     dtype=float))
            self.outputs()

    def step(self, road_next: np.ndarray, forces_next: np.ndarray | None = None) -> None:
        """
        Advance one step, to the next sample.

        Over the step the actuator forces in force at the current sample are held and the road
        moves linearly from the current heights to ``road_next``. ``road_next`` and
        ``forces_next`` (by default the current forces) are the inputs in force at the new
        sample, so a force command read at a sample acts from that sample on, exactly as in
        :func:`simulate`.
        """
        road_next = np.asarray(road_next, dtype=float)
        self.x = (self._phi @ self.x + self._g_road0 @ self.road + self._g_road1 @ road_next
                  + self._g_force @ self.forces)
        if self.model.has_tire_damping:
            self.road_rate = (road_next - self.road) / self.dt
        self.road = road_next
        if forces_next is not None:
            self.forces = np.asarray(forces_next, dtype=float)

    def set_forces(self, forces: np.ndarray) -> None:
        """Set the actuator forces in force from the current sample on (N, corner order)."""
        self.forces = np.asarray(forces, dtype=float)

    def accelerations(self) -> np.ndarray:
        """Return the coordinates' accelerations at the current sample."""
        w = np.concatenate([self.road, self.forces])
        if not self.model.has_tire_damping:
            return self.model.accelerations(self.x, w)
        rate = np.concatenate([self.road_rate, np.zeros(len(self.forces))])
        return self.model.accelerations(self.x, w, rate)

    def outputs(self) -> np.ndarray:
        """Return the noise-free readings of :attr:`channels` at the current sample."""
        if self._kinematics is not None:
            return readings_kernel(self.x[None, :], self.accelerations()[None, :],
                                   *self._kinematics)[0]
        return sensor_readings(self.params, self.layout, self.x, self.accelerations(),
                               self.channels, self.origin)

    def reset(self) -> None:
        """Put the model back at rest on the current road with no force."""
        self.forces = np.zeros(len(self.forces))
        self.x = self.model.equilibrium(self.road)


@numba.njit(cache=True)
def _propagate(phi, g_road0, g_road1, g_force, x0, road, forces):  # pragma: no cover - jitted
    # Explicit loops: for 14 states numba's small matrix products (BLAS calls) cost several
    # times more than the arithmetic.
    n = road.shape[0]
    nx = x0.shape[0]
    nr = road.shape[1]
    nf = forces.shape[1]
    out = np.empty((n, nx))
    out[0] = x0
    for k in range(n - 1):
        for i in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += phi[i, j] * out[k, j]
            for j in range(nr):
                acc += g_road0[i, j] * road[k, j] + g_road1[i, j] * road[k + 1, j]
            for j in range(nf):
                acc += g_force[i, j] * forces[k, j]
            out[k + 1, i] = acc
    return out


def propagate(params: VehicleParams, dt: float, road: np.ndarray, forces: np.ndarray,
              x0: np.ndarray | None = None) -> np.ndarray:
    """
    Return the states at every sample for sampled inputs, shape ``(N, n_x)``.

    Parameters
    ----------
    params : VehicleParams
        The vehicle (any layout; the full car has 14 states and 4 corners).
    dt : float
        Sample interval (s).
    road : ndarray, shape (N, n_corners)
        Road heights at the samples, linear in between (m).
    forces : ndarray, shape (N, n_corners)
        Actuator forces at the samples, held until the next one (N).
    x0 : ndarray, shape (n_x,), optional
        Initial state; by default at rest on ``road[0]`` under ``forces[0]``.
    """
    model = RideModel(params)
    disc = model.discretize(dt)
    nc = len(model.corners)
    road = np.ascontiguousarray(road, dtype=float)
    forces = np.ascontiguousarray(forces, dtype=float)
    for name, values in (('road', road), ('forces', forces)):
        if values.ndim != 2 or values.shape[1] != nc:
            raise ParameterError(f'{name} has shape {values.shape}; layout {params.layout} '
                                 f'needs (N, {nc})')
    if x0 is None:
        x0 = model.equilibrium(road[0], forces[0])
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (model.n_x,):
        raise ParameterError(f'initial state has shape {x0.shape}; layout {params.layout} '
                             f'has {model.n_x} states')
    g_force = np.ascontiguousarray(disc.gamma0[:, nc:] + disc.gamma1[:, nc:])
    return _propagate(np.ascontiguousarray(disc.phi), np.ascontiguousarray(disc.gamma0[:, :nc]),
                      np.ascontiguousarray(disc.gamma1[:, :nc]), g_force, x0, road, forces)


def road_rate(road: np.ndarray, dt: float) -> np.ndarray:
    """
    Return the road's rate at each sample: the slope of the step that ends there, 0 at first.

    The convention of :class:`Stepper` (a real-time loop knows only the step it has taken).
    """
    road = np.asarray(road, dtype=float)
    out = np.zeros_like(road)
    out[1:] = np.diff(road, axis=0) / dt
    return out


def simulate_inputs(params: VehicleParams, time: np.ndarray, road: np.ndarray,
                    forces: np.ndarray, speed: np.ndarray | None = None, *,
                    layout: SensorLayout | None = None, noise: SensorNoise | None = None,
                    start_ns: int = 0, meta: dict | None = None,
                    x0: np.ndarray | None = None) -> Trace:
    """
    Simulate the model on sampled inputs at a fixed rate and return the sensor trace.

    ``time`` must be evenly spaced; ``noise=None`` gives noise-free sensors. ``road`` and
    ``forces`` have one column per corner of the vehicle's layout; the trace holds the channels
    of ``layout`` (by default :func:`~ride7dof_ros.core.sensors.default_channels`), its
    displacements from the first sample. ``x0`` is the initial state (by default at rest on
    the first road heights).
    """
    time = np.asarray(time, dtype=float)
    steps = np.diff(time)
    if time.ndim != 1 or time.size < 2 or np.any(steps <= 0):
        raise ParameterError('simulation times must increase, with at least two samples')
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) > 1e-3 * dt:
        raise ParameterError(f'simulation times must be evenly spaced; steps range from '
                             f'{steps.min():.6g} s to {steps.max():.6g} s')
    layout = layout if layout is not None else SensorLayout()
    names = layout.channel_names(params.layout)
    model = RideModel(params)
    states = propagate(params, dt, road, forces, x0)
    w = np.hstack([road, forces])
    if model.has_tire_damping:
        rate = np.hstack([road_rate(road, dt), np.zeros(np.shape(forces))])
        qdd = model.accelerations(states, w, rate)
    else:
        qdd = model.accelerations(states, w)
    if params.layout == 'full' and names == CHANNELS:
        readings = sensor_outputs(params, layout, states, qdd)
    else:
        readings = sensor_readings(params, layout, states, qdd, names, origin=states[0])
    if noise is not None and not noise.is_off:
        readings = readings + noise.generator(names).sample(len(time))
    channels = {name: readings[:, i] for i, name in enumerate(names)}
    angles = full_coordinates(params, states)[0]
    return Trace(time=time - time[0], start_ns=int(start_ns), channels=channels,
                 road=np.asarray(road, dtype=float), forces=np.asarray(forces, dtype=float),
                 speed=np.zeros(len(time)) if speed is None else np.asarray(speed, float),
                 orientation=orientation_quaternion(angles[:, 1], angles[:, 2]),
                 states=states, meta=dict(meta or {}), layout=params.layout)


def simulate(scenario: Scenario, params: VehicleParams | None = None, *,
             rate_hz: float = 1000.0, layout: SensorLayout | None = None,
             noise: SensorNoise | None = None) -> Trace:
    """
    Simulate a scenario offline and return the trace a recording of it would hold.

    Parameters
    ----------
    scenario : Scenario
        The test.
    params : VehicleParams, optional
        The vehicle; nominal by default.
    rate_hz : float
        Sample rate (Hz).
    layout : SensorLayout, optional
        Sensor positions and channels.
    noise : SensorNoise, optional
        Sensor noise and bias; none by default.

    A reduced layout drives on the road under its corners' first members (the quarter car and
    the half-roll car at the front axle, the half-pitch car on the left track); its force
    pulses name its own corners.
    """
    params = params if params is not None else VehicleParams()
    rate_hz = check_rate(rate_hz)
    n = int(round(scenario.duration * rate_hz)) + 1
    time = np.arange(n) / rate_hz
    road = scenario.wheel_heights(time, params.wheelbase, params.layout)
    forces = scenario.forces(time, params.layout)
    speed = np.full(n, scenario.speed)
    meta = {'scenario': scenario.name, 'rate_hz': rate_hz,
            'events': scenario.events(params.wheelbase)}
    return simulate_inputs(params, time, road, forces, speed, layout=layout, noise=noise,
                           meta=meta)


def initial_state(params: VehicleParams, positions: dict[str, float]) -> np.ndarray:
    """
    Return the state at rest in the positions that displacement sensors show.

    Parameters
    ----------
    params : VehicleParams
        The vehicle (any layout).
    positions : dict of str to float
        Values of ``disp_sprung_<c>``, ``disp_unsprung_<c>`` and ``travel_<c>`` channels,
        as deviations from the static equilibrium on a road at zero (m).

    Returns
    -------
    ndarray, shape (n_x,)
        The coordinates that fit the positions (least squares), zero velocities.

    Raises
    ------
    ParameterError
        When a name is not a displacement channel of the layout, or the positions leave a
        coordinate undetermined (too few sensors).
    """
    model = RideModel(params)
    nb, corners = len(model.layout.body), model.corners
    rows, values = [], []
    for name, value in positions.items():
        kind, _, corner = name.rpartition('_')
        if kind not in DISPLACEMENT_KINDS or corner not in corners:
            raise ParameterError(f'{name!r} is not a displacement channel of layout '
                                 f'{params.layout}')
        j = corners.index(corner)
        row = np.zeros(model.n_q)
        if kind in ('disp_sprung', 'travel'):
            row[:nb] = -model.corner_map[j] if kind == 'travel' else model.corner_map[j]
        if kind in ('disp_unsprung', 'travel'):
            row[nb + j] = 1.0
        rows.append(row)
        values.append(float(value))
    a = np.array(rows).reshape(-1, model.n_q)
    if np.linalg.matrix_rank(a) < model.n_q:
        raise ParameterError(f'the positions {", ".join(positions) or "(none)"} do not fix '
                             f'the coordinates of layout {params.layout}: '
                             f'{", ".join(model.coordinates)}')
    q = np.linalg.lstsq(a, np.array(values), rcond=None)[0]
    return np.concatenate([q, np.zeros(model.n_q)])


def measured_initial_state(trace: Trace, params: VehicleParams) -> np.ndarray | None:
    """
    Return the state a free response starts from, or None when the trace starts at rest.

    When ``trace.meta['initial_state']`` is ``measured`` (``ride7dof import`` with
    ``no_road``): :func:`initial_state` of the positions ``trace.meta['initial_<channel>']``.

    Raises
    ------
    ParameterError
        When a position is not a number or the positions do not fix the coordinates.
    """
    if trace.meta.get('initial_state') != 'measured':
        return None
    prefix = 'initial_'
    try:
        measured = {key[len(prefix):]: float(value) for key, value in trace.meta.items()
                    if key.startswith(prefix) and key != 'initial_state'}
    except (TypeError, ValueError) as err:
        raise ParameterError(f'initial positions of the trace are not numbers: {err}') from err
    return initial_state(params, measured)


def replay(trace: Trace, params: VehicleParams | None = None, *,
           layout: SensorLayout | None = None, x0: np.ndarray | None = None) -> Trace:
    """
    Simulate the model, noise-free, on the inputs recorded in ``trace``.

    ``params`` defaults to the nominal vehicle of the trace's layout and must have that layout.
    Unless ``layout`` names the channels, the replay holds the layout's default channels and
    the displacement channels the trace has. ``x0`` is the initial state: by default at rest on
    the first road heights or, when ``trace.meta['initial_state']`` is ``measured`` (a free
    response, ``ride7dof import``), at rest in the positions ``trace.meta['initial_<channel>']``
    (:func:`initial_state`).
    """
    params = params if params is not None else VehicleParams.nominal(trace.layout)
    if params.layout != trace.layout:
        raise ParameterError(f'the trace is of layout {trace.layout}, the vehicle of layout '
                             f'{params.layout}')
    layout = layout if layout is not None else SensorLayout()
    if layout.channels is None:
        known = layout_channels(params.layout)
        extra = tuple(c for c in known if c in trace.channels and c.startswith(DISPLACEMENT_KINDS))
        if extra:
            names = tuple(c for c in known if c in default_channels(params.layout) + extra)
            layout = dataclasses.replace(layout, channels=names)
    if x0 is None:
        x0 = measured_initial_state(trace, params)
    return simulate_inputs(params, trace.time, trace.road, trace.forces, trace.speed,
                           layout=layout, start_ns=trace.start_ns, meta=trace.meta, x0=x0)


__all__ = ['N_Q', 'N_X', 'Stepper', 'initial_state', 'measured_initial_state', 'propagate',
           'replay', 'road_rate',
           'simulate', 'simulate_inputs']
