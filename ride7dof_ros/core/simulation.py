"""
Running the ride model at a fixed step: one step at a time (the node) or a whole test (offline).

Both paths use the exact discretisation of :class:`ride7dof_ros.core.model.DiscreteModel`: road
heights are linear in time between samples (first-order hold, INTERFACE.md) and actuator forces
are held over a step (zero-order hold, as a forward-command controller sends them). For the
linear model the discrete states at the sample instants are therefore exact up to the round-off
of the matrix exponential, whatever the step; accelerations at a sample are evaluated from the
state and the inputs in force just after it.
"""

from __future__ import annotations

import numba
import numpy as np

from ride7dof_ros.core.model import N_Q, N_X, RideModel
from ride7dof_ros.core.scenario import Scenario
from ride7dof_ros.core.sensors import (
    CHANNELS,
    SensorLayout,
    SensorNoise,
    orientation_quaternion,
    sensor_outputs,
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
        Sensor positions.
    road0 : ndarray, shape (4,), optional
        Road heights at the start; the model starts at rest on them.

    Attributes
    ----------
    x : ndarray, shape (14,)
        Current state.
    road, forces : ndarray, shape (4,)
        Road heights and actuator forces in force at the current sample.
    """

    def __init__(self, params: VehicleParams, rate_hz: float,
                 layout: SensorLayout | None = None, road0: np.ndarray | None = None) -> None:
        self.params = params
        self.model = RideModel(params)
        self.layout = layout if layout is not None else SensorLayout()
        self.dt = 1.0 / check_rate(rate_hz)
        disc = self.model.discretize(self.dt)
        self._phi = disc.phi
        self._g_road0 = disc.gamma0[:, :4]
        self._g_road1 = disc.gamma1[:, :4]
        self._g_force = disc.gamma0[:, 4:] + disc.gamma1[:, 4:]
        self.road = np.zeros(4) if road0 is None else np.asarray(road0, dtype=float)
        self.forces = np.zeros(4)
        self.x = self.model.equilibrium(self.road)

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
        self.road = road_next
        if forces_next is not None:
            self.forces = np.asarray(forces_next, dtype=float)

    def set_forces(self, forces: np.ndarray) -> None:
        """Set the actuator forces in force from the current sample on (N, corner order)."""
        self.forces = np.asarray(forces, dtype=float)

    def accelerations(self) -> np.ndarray:
        """Return the coordinates' accelerations at the current sample."""
        return self.model.accelerations(self.x, np.concatenate([self.road, self.forces]))

    def outputs(self) -> np.ndarray:
        """Return the noise-free sensor readings at the current sample (:data:`CHANNELS`)."""
        return sensor_outputs(self.params, self.layout, self.x, self.accelerations())

    def reset(self) -> None:
        """Put the model back at rest on the current road with no force."""
        self.forces = np.zeros(4)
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
    Return the states at every sample for sampled inputs, shape ``(N, 14)``.

    Parameters
    ----------
    params : VehicleParams
        The vehicle.
    dt : float
        Sample interval (s).
    road : ndarray, shape (N, 4)
        Road heights at the samples, linear in between (m).
    forces : ndarray, shape (N, 4)
        Actuator forces at the samples, held until the next one (N).
    x0 : ndarray, shape (14,), optional
        Initial state; by default at rest on ``road[0]`` under ``forces[0]``.
    """
    model = RideModel(params)
    disc = model.discretize(dt)
    road = np.ascontiguousarray(road, dtype=float)
    forces = np.ascontiguousarray(forces, dtype=float)
    if x0 is None:
        x0 = model.equilibrium(road[0], forces[0])
    g_force = np.ascontiguousarray(disc.gamma0[:, 4:] + disc.gamma1[:, 4:])
    return _propagate(np.ascontiguousarray(disc.phi), np.ascontiguousarray(disc.gamma0[:, :4]),
                      np.ascontiguousarray(disc.gamma1[:, :4]), g_force,
                      np.asarray(x0, dtype=float), road, forces)


def simulate_inputs(params: VehicleParams, time: np.ndarray, road: np.ndarray,
                    forces: np.ndarray, speed: np.ndarray | None = None, *,
                    layout: SensorLayout | None = None, noise: SensorNoise | None = None,
                    start_ns: int = 0, meta: dict | None = None) -> Trace:
    """
    Simulate the model on sampled inputs at a fixed rate and return the sensor trace.

    ``time`` must be evenly spaced; ``noise=None`` gives noise-free sensors.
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
    model = RideModel(params)
    states = propagate(params, dt, road, forces)
    qdd = model.accelerations(states, np.hstack([road, forces]))
    readings = sensor_outputs(params, layout, states, qdd)
    if noise is not None and not noise.is_off:
        readings = readings + noise.generator().sample(len(time))
    channels = {name: readings[:, i] for i, name in enumerate(CHANNELS)}
    return Trace(time=time - time[0], start_ns=int(start_ns), channels=channels,
                 road=np.asarray(road, dtype=float), forces=np.asarray(forces, dtype=float),
                 speed=np.zeros(len(time)) if speed is None else np.asarray(speed, float),
                 orientation=orientation_quaternion(states[:, 1], states[:, 2]),
                 states=states, meta=dict(meta or {}))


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
        Sensor positions.
    noise : SensorNoise, optional
        Sensor noise and bias; none by default.
    """
    params = params if params is not None else VehicleParams()
    rate_hz = check_rate(rate_hz)
    n = int(round(scenario.duration * rate_hz)) + 1
    time = np.arange(n) / rate_hz
    road = scenario.wheel_heights(time, params.wheelbase)
    forces = scenario.forces(time)
    speed = np.full(n, scenario.speed)
    meta = {'scenario': scenario.name, 'rate_hz': rate_hz,
            'events': scenario.events(params.wheelbase)}
    return simulate_inputs(params, time, road, forces, speed, layout=layout, noise=noise,
                           meta=meta)


def replay(trace: Trace, params: VehicleParams | None = None, *,
           layout: SensorLayout | None = None) -> Trace:
    """Simulate the model, noise-free, on the inputs recorded in ``trace``."""
    params = params if params is not None else VehicleParams()
    return simulate_inputs(params, trace.time, trace.road, trace.forces, trace.speed,
                           layout=layout, start_ns=trace.start_ns, meta=trace.meta)


__all__ = ['N_Q', 'N_X', 'Stepper', 'propagate', 'replay', 'simulate',
           'simulate_inputs']
