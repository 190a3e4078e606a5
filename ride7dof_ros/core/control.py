# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Example active-suspension control laws, pure (no ROS): passive, skyhook and LQR.

Every law sees only what a car's own sensors give, in the node's channels: the body
accelerometers ``sprung_<c>`` and the wheel accelerometers ``unsprung_<c>`` (specific force,
``+g`` at rest) and the body IMU's rates ``imu_wx``, ``imu_wy``; never the ground truth
(``odom``, ``joint_states``, ``tire/loads``). Forces are per corner, positive pushing the body up
and the wheel down (INTERFACE.md).

* ``passive``: zero force (the car's own springs and dampers).
* ``skyhook``: ``u_c = -c_sky v_c`` with ``v_c`` the body's vertical velocity above corner ``c``,
  estimated by integrating the corner accelerometer less gravity with a leak: the first-order
  filter ``V(s) = A(s) / (s + w_c)``, ``w_c = 2 pi f_c`` (``f_c`` = ``leak_hz``), an integrator
  above ``f_c`` and a high-pass below it, so that the accelerometer's bias and the gravity
  left in it do not make the estimate drift. Discretised exactly for a sample held over the
  step: ``v[k] = exp(-w_c dt) v[k-1] + (1 - exp(-w_c dt)) / w_c a[k]``.
* ``lqr``: ``u = -K x_hat``, ``K`` from ``control.lqr`` (python-control, the ``control`` extra)
  on the model's state space (:meth:`ride7dof_ros.core.model.RideModel.state_space`) augmented
  with the road height under each tire as a state, ``dz_r/dt = -w_r z_r + n`` (white road
  velocity ``n`` of an ISO 8608 road at the design speed, with a leak ``w_r`` so that the
  vehicle's heave with its road stays detectable). The cost weighs the body corners'
  accelerations (comfort), the suspension travel, the dynamic tire load and the force, each by
  its scale (:class:`LqrWeights`). ``x_hat`` comes from a steady-state Kalman filter
  (``control.dlqe`` on the exact discretisation) of the eight accelerometers and the two gyro
  rates, with the sensors' noise levels and the road's white velocity as process noise.

Each law clips its forces to ``force_limit`` (counted) and has a watchdog
(:class:`Watchdog`): no fresh sensor sample within ``watchdog_steps`` steps and the command
becomes zero, counted. :func:`closed_loop` runs a law offline with zero delay, stepping
:class:`ride7dof_ros.core.simulation.Stepper`, for the benchmarks' baseline.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg

from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.road import ISO8608_CLASSES
from ride7dof_ros.core.scenario import Scenario
from ride7dof_ros.core.sensors import SensorNoise
from ride7dof_ros.core.simulation import Stepper
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError, missing_extra

#: The control laws, by name.
LAWS = ('passive', 'skyhook', 'lqr')
#: Corner frequency of the skyhook's leaky integrator (Hz), well below the body mode (~1.2 Hz).
LEAK_HZ = 0.1
#: Corner frequency of the road model's leak in the Kalman filter (Hz).
ROAD_LEAK_HZ = 0.05
#: Corner frequency of the high-pass that takes each sensor's bias off before the Kalman filter
#: (Hz): a first-order tracker of the channel's mean, subtracted.
BIAS_HZ = 0.05
#: The same in the LQR design (Hz): small, so that the gain all but ignores a rigid heave, roll
#: or pitch of the car with its road, which accelerometers cannot see.
LQR_ROAD_LEAK_HZ = 0.001


def _positive(name: str, value: object, *, zero: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not zero):
        bound = 'non-negative' if zero else 'positive'
        raise ParameterError(f'controller: {name} must be a {bound} number, got {value!r}')
    return float(value)


@dataclasses.dataclass(frozen=True)
class LqrWeights:
    """
    Scales of the LQR cost: each signal is weighed by one over its scale squared.

    Attributes
    ----------
    accel : float
        Body corner vertical acceleration (m/s^2): comfort.
    travel : float
        Suspension travel (m).
    tire : float
        Dynamic tire load (N): road holding.
    force : float
        Actuator force (N).
    """

    accel: float = 1.0
    travel: float = 0.04
    tire: float = 1500.0
    force: float = 1500.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            _positive(f'lqr weight {field.name}', getattr(self, field.name))


@dataclasses.dataclass(frozen=True)
class ControllerSettings:
    """
    What a controller does, validated.

    Attributes
    ----------
    law : str
        One of :data:`LAWS`.
    rate_hz : float
        Sample rate of the sensors (Hz): the step of the filters.
    force_limit : float
        Largest force magnitude per corner (N); beyond it the command is clipped.
    watchdog_steps : int
        Steps without a fresh sensor sample after which the force is zero.
    skyhook_gain : float
        ``c_sky`` (N s/m per corner).
    leak_hz : float
        Corner frequency of the skyhook's leaky integrator (Hz).
    lqr : LqrWeights
        The LQR cost's scales.
    design_speed : float
        Forward speed of the ISO 8608 road the LQR's filter expects (m/s).
    road_class : str
        ISO 8608 class of that road (A-H).
    noise : SensorNoise
        Sensor noise levels the filter expects (its white noise; the bias is left to the
        filter's road and leak states).
    """

    law: str = 'skyhook'
    rate_hz: float = 1000.0
    force_limit: float = 3000.0
    watchdog_steps: int = 10
    skyhook_gain: float = 3000.0
    leak_hz: float = LEAK_HZ
    lqr: LqrWeights = LqrWeights()
    design_speed: float = 20.0
    road_class: str = 'C'
    noise: SensorNoise = SensorNoise()

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ParameterError(f'controller: law must be one of {", ".join(LAWS)}, got '
                                 f'{self.law!r}')
        _positive('rate_hz', self.rate_hz)
        _positive('force_limit', self.force_limit)
        _positive('skyhook_gain', self.skyhook_gain, zero=True)
        _positive('leak_hz', self.leak_hz)
        _positive('design_speed', self.design_speed)
        if (not isinstance(self.watchdog_steps, int) or isinstance(self.watchdog_steps, bool)
                or self.watchdog_steps < 1):
            raise ParameterError(f'controller: watchdog_steps must be a whole number >= 1, '
                                 f'got {self.watchdog_steps!r}')
        if str(self.road_class).upper() not in ISO8608_CLASSES:
            raise ParameterError(f'controller: road_class must be an ISO 8608 class A-H, got '
                                 f'{self.road_class!r}')


def sensor_channels(params: VehicleParams, law: str) -> tuple[str, ...]:
    """
    Return the sensor channels a law reads, in the order :meth:`Controller.update` takes them.

    ``passive`` none, ``skyhook`` the body accelerometers, ``lqr`` both accelerometers per
    corner and (except for a quarter car, which has no IMU) the roll and pitch rates the layout
    has.
    """
    corners = params.corners
    if law == 'passive':
        return ()
    sprung = tuple(f'sprung_{c}' for c in corners)
    if law == 'skyhook':
        return sprung
    gyros = tuple(name for name, coordinate in (('imu_wx', 'phi'), ('imu_wy', 'theta'))
                  if coordinate in params.layout_spec.body)
    return sprung + tuple(f'unsprung_{c}' for c in corners) + gyros


def road_velocity_psd(road_class: str, speed: float) -> float:
    """
    Return the one-sided PSD of the road's vertical velocity under a tire ((m/s)^2/Hz).

    ISO 8608: ``Gd(n) = Gd(n0) (n / n0)^-2`` in space; in time at speed ``v`` the height PSD
    is ``Gd(n0) n0^2 v / f^2``, so its rate has the white PSD ``4 pi^2 Gd(n0) n0^2 v``.
    """
    return 4.0 * math.pi ** 2 * ISO8608_CLASSES[str(road_class).upper()] * 0.1 ** 2 * speed


@dataclasses.dataclass(frozen=True)
class LqrDesign:
    """
    An LQR design on the augmented model (the ride model's states, then the road heights).

    Attributes
    ----------
    gain : ndarray, shape (n_corners, n_x + n_corners)
        ``K`` of ``u = -K x``.
    a, b : ndarray
        The augmented ``dx/dt = a x + b u`` (the road's leak in ``a``).
    q, r, n : ndarray
        The cost ``int x' q x + u' r u + 2 x' n u dt``.
    states : tuple of str
        Names of the augmented states.
    """

    gain: np.ndarray
    a: np.ndarray
    b: np.ndarray
    q: np.ndarray
    r: np.ndarray
    n: np.ndarray
    states: tuple[str, ...]


def augmented_model(params: VehicleParams, outputs: tuple[str, ...],
                    leak_hz: float = ROAD_LEAK_HZ) -> tuple[np.ndarray, ...]:
    """
    Return ``a, b_u, g, c, d_u`` of the model with the road heights as states.

    ``x_a = [x, z_r]``: ``dx/dt = A x + B_r z_r + B_u u``, ``dz_r/dt = -w_r z_r + n`` (``w_r
    = 2 pi`` :data:`ROAD_LEAK_HZ`); ``g`` maps the road's white velocity ``n`` in; ``y = c x_a
    + d_u u`` for the ``outputs`` of :meth:`RideModel.state_space`.
    """
    model = RideModel(params)
    ss = model.state_space(outputs=outputs)
    nc = len(model.corners)
    nx = model.n_x
    wr = 2.0 * math.pi * leak_hz
    a = np.zeros((nx + nc, nx + nc))
    a[:nx, :nx] = ss.a
    a[:nx, nx:] = ss.b[:, :nc]
    a[nx:, nx:] = -wr * np.eye(nc)
    b = np.vstack([ss.b[:, nc:], np.zeros((nc, nc))])
    g = np.vstack([np.zeros((nx, nc)), np.eye(nc)])
    c = np.hstack([ss.c, ss.d[:, :nc]])
    return a, b, g, c, ss.d[:, nc:]


def _control():
    try:
        import control
    except ModuleNotFoundError as err:
        raise missing_extra('control', 'control', 'the LQR controller') from err
    return control


def design_lqr(params: VehicleParams, weights: LqrWeights | None = None) -> LqrDesign:
    """
    Return the LQR gain for comfort, travel and tire load, designed with ``control.lqr``.

    The cost is ``sum_c (a_c / accel)^2 + (travel_c / travel)^2 + (tire_c / tire)^2 + (u_c /
    force)^2`` with ``a_c`` the body corner acceleration (``sprung_<c>`` less ``g``), which
    depends on ``u`` too: ``q = C' W C``, ``n = C' W D``, ``r = D' W D + I / force^2``.
    """
    control = _control()
    weights = weights if weights is not None else LqrWeights()
    corners = params.corners
    outputs = (tuple(f'sprung_{c}' for c in corners) + tuple(f'travel_{c}' for c in corners)
               + tuple(f'tire_{c}' for c in corners))
    a, b, _, c, d = augmented_model(params, outputs, LQR_ROAD_LEAK_HZ)
    nc = len(corners)
    w = np.diag(np.repeat([weights.accel ** -2, weights.travel ** -2, weights.tire ** -2], nc))
    q = c.T @ w @ c
    q = 0.5 * (q + q.T)  # symmetric to the last bit, as lqr checks
    n = c.T @ w @ d
    r = d.T @ w @ d + np.eye(nc) * weights.force ** -2
    r = 0.5 * (r + r.T)
    gain, _, _ = control.lqr(a, b, q, r, n)
    states = RideModel(params).states + tuple(f'z_r_{c}' for c in corners)
    return LqrDesign(np.asarray(gain), a, b, q, r, n, states)


@dataclasses.dataclass(frozen=True)
class KalmanFilter:
    """
    A steady-state Kalman filter of the augmented model, in filtered form.

    ``x_pred`` is the prediction for the current sample; on a reading ``y`` (channels less their
    rest value) with the force ``u_in`` in force: ``x = x_pred + m (y - c x_pred - d u_in)``,
    then ``x_pred = phi x + gamma u`` for the force ``u`` held over the step.
    """

    phi: np.ndarray
    gamma: np.ndarray
    c: np.ndarray
    d: np.ndarray
    m: np.ndarray


def design_kalman(params: VehicleParams, settings: ControllerSettings) -> KalmanFilter:
    """
    Return the steady-state Kalman filter from ``control.dlqe`` for the LQR's sensors.

    Process noise: the road's white velocity (:func:`road_velocity_psd` of
    ``settings.road_class`` at ``settings.design_speed``), each tire's independent. Measurement
    noise: ``settings.noise.accel_std`` and ``gyro_std`` per sample (a floor of 1e-3 of the
    usual levels keeps the filter defined with noise off).
    """
    control = _control()
    channels = sensor_channels(params, 'lqr')
    outputs = tuple(name for name in channels)
    a, b, g, c, d = augmented_model(params, outputs)
    dt = 1.0 / settings.rate_hz
    n = a.shape[0]
    nu = b.shape[1]
    block = np.zeros((n + nu, n + nu))
    block[:n, :n] = a
    block[:n, n:] = b
    expm = scipy.linalg.expm(block * dt)
    phi, gamma = expm[:n, :n], expm[:n, n:]
    # White road velocity of one-sided PSD S: two-sided intensity S / 2, over a step
    # ~ g (S / 2) g' dt (the road states integrate it).
    intensity = road_velocity_psd(settings.road_class, settings.design_speed) / 2.0
    qn = np.eye(g.shape[1]) * intensity * dt
    std = [max(settings.noise.gyro_std, 2e-6) if name.startswith('imu_')
           else max(settings.noise.accel_std, 5e-5) for name in channels]
    rn = np.diag(np.square(std))
    _, p, _ = control.dlqe(phi, g, c, qn, rn)
    p = np.asarray(p)
    m = p @ c.T @ np.linalg.inv(c @ p @ c.T + rn)
    return KalmanFilter(phi, gamma, c, d, m)


class Watchdog:
    """
    Counts the steps since the last fresh sensor sample; beyond ``steps`` the force is zero.

    Attributes
    ----------
    trips : int
        How often it went from fresh to stale.
    zeroed : int
        Commands it replaced by zero force.
    """

    def __init__(self, steps: int) -> None:
        self.steps = int(steps)
        self.since = 0
        self.stale = False
        self.trips = 0
        self.zeroed = 0

    def fresh(self) -> None:
        """Note a fresh sample."""
        self.since = 0
        self.stale = False

    def check(self, steps: int) -> bool:
        """Return whether the force must be zero ``steps`` steps after the last fresh sample."""
        self.since = int(steps)
        if self.since > self.steps:
            if not self.stale:
                self.trips += 1
                self.stale = True
            self.zeroed += 1
            return True
        return False

    def tick(self) -> bool:
        """Advance one step without a sample; return whether the force must be zero now."""
        return self.check(self.since + 1)


class Controller:
    """
    One control law with its estimator, force limit and watchdog.

    Parameters
    ----------
    settings : ControllerSettings
        The law and its parameters.
    params : VehicleParams
        The vehicle it controls (its layout names the corners).

    Attributes
    ----------
    channels : tuple of str
        The sensor channels :meth:`update` takes, in order (:func:`sensor_channels`).
    saturated : int
        Commands clipped to the force limit.
    forces : ndarray
        The last command (N, corner order).
    """

    def __init__(self, settings: ControllerSettings, params: VehicleParams) -> None:
        self.settings = settings
        self.params = params
        self.law = settings.law
        self.channels = sensor_channels(params, settings.law)
        self.nc = len(params.corners)
        self.dt = 1.0 / settings.rate_hz
        self.watchdog = Watchdog(settings.watchdog_steps)
        self.saturated = 0
        self.forces = np.zeros(self.nc)
        self._rest = np.array([0.0 if name.startswith('imu_') else params.gravity
                               for name in self.channels])
        wc = 2.0 * math.pi * settings.leak_hz
        self._leak = math.exp(-wc * self.dt)
        self._leak_in = (1.0 - self._leak) / wc
        self.velocity = np.zeros(self.nc)
        self.gain = None
        self.kalman = None
        if self.law == 'lqr':
            self.gain = design_lqr(params, settings.lqr).gain
            self.kalman = design_kalman(params, settings)
            self.estimate = np.zeros(self.kalman.phi.shape[0])
            self._pred = np.zeros(self.kalman.phi.shape[0])
            self._mean = np.zeros(len(self.channels))
            self._mean_in = 1.0 - math.exp(-2.0 * math.pi * BIAS_HZ * self.dt)

    def update(self, readings: np.ndarray) -> np.ndarray:
        """
        Return the forces for one fresh sample of :attr:`channels` (raw readings, with ``g``).

        The force in force while the sample was taken is taken to be the last command.
        """
        self.watchdog.fresh()
        if self.law == 'passive':
            return self._command(np.zeros(self.nc))
        y = np.asarray(readings, dtype=float) - self._rest
        if self.law == 'skyhook':
            self.velocity = self._leak * self.velocity + self._leak_in * y
            return self._command(-self.settings.skyhook_gain * self.velocity)
        self._mean += self._mean_in * (y - self._mean)
        y = y - self._mean
        kf = self.kalman
        self.estimate = self._pred + kf.m @ (y - kf.c @ self._pred - kf.d @ self.forces)
        forces = self._command(-self.gain @ self.estimate)
        self._pred = kf.phi @ self.estimate + kf.gamma @ self.forces
        return forces

    def tick(self) -> np.ndarray | None:
        """Note a step without a sample; return zero forces when the watchdog says so."""
        if self.watchdog.tick():
            self.forces = np.zeros(self.nc)
            return self.forces.copy()
        return None

    def _command(self, forces: np.ndarray) -> np.ndarray:
        limit = self.settings.force_limit
        if np.any(np.abs(forces) > limit):
            self.saturated += 1
            forces = np.clip(forces, -limit, limit)
        self.forces = np.asarray(forces, dtype=float)
        return self.forces.copy()


def closed_loop(scenario: Scenario, settings: ControllerSettings,
                params: VehicleParams | None = None, *, noise: SensorNoise | None = None,
                delay_steps: int = 0) -> Trace:
    """
    Run a law in the loop offline and return the trace, its forces as applied.

    Each step ``k``: the sensors read sample ``k`` (with the force in force before it, and
    ``noise`` when given), the law computes a command, which applies from sample ``k +
    delay_steps`` on (0: the same sample, a controller without delay); the trace's sample ``k``
    is read again with the force applied over the step ``[k, k+1]``, as the node publishes it.
    """
    params = params if params is not None else VehicleParams()
    if not isinstance(delay_steps, int) or delay_steps < 0:
        raise ParameterError(f'delay_steps must be a whole number >= 0, got {delay_steps!r}')
    rate = settings.rate_hz
    n = int(round(scenario.duration * rate)) + 1
    time = np.arange(n) / rate
    road = scenario.wheel_heights(time, params.wheelbase, params.layout)
    stepper = Stepper(params, rate, road0=road[0])
    names = stepper.channels
    controller = Controller(settings, params)
    pick = [names.index(c) for c in controller.channels]
    draws = (noise.generator(names).sample(n) if noise is not None and not noise.is_off
             else np.zeros((n, len(names))))
    readings = np.empty((n, len(names)))
    forces = np.zeros((n, len(params.corners)))
    states = np.empty((n, stepper.model.n_x))
    pending = [np.zeros(len(params.corners))] * delay_steps
    for k in range(n):
        sample = stepper.outputs() + draws[k]
        command = controller.update(sample[pick])
        pending.append(command)
        stepper.set_forces(pending.pop(0))
        forces[k] = stepper.forces
        readings[k] = stepper.outputs() + draws[k]
        states[k] = stepper.x
        if k + 1 < n:
            stepper.step(road[k + 1])
    channels = {name: readings[:, i] for i, name in enumerate(names)}
    return Trace(time=time, start_ns=0, channels=channels, road=road, forces=forces,
                 speed=np.full(n, scenario.speed), orientation=None, states=states,
                 meta={'scenario': scenario.name, 'rate_hz': rate, 'law': settings.law,
                       'delay_steps': delay_steps}, layout=params.layout)


__all__ = ['LAWS', 'LEAK_HZ', 'ROAD_LEAK_HZ', 'Controller', 'ControllerSettings', 'KalmanFilter',
           'LqrDesign', 'LqrWeights', 'Watchdog', 'augmented_model', 'closed_loop',
           'design_kalman', 'design_lqr', 'road_velocity_psd', 'sensor_channels']
