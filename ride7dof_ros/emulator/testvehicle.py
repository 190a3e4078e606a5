# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A 'test vehicle': an independent nonlinear 7-DOF model that makes measured-like recordings.

It stands in for a real car on the road: its recordings differ from the nominal model
(:mod:`ride7dof_ros.core.model`) by known unmodelled effects that the caller chooses and keeps
secret (labels go to a separate file), plus realistic sensor noise and bias. The diagnosis
(``ride7dof gap``) has to find them without being told.

The dynamics are written here from scratch, per corner, and do not reuse the linear model:
generalised coordinates ``[z_b, phi, theta, z_u_fl..rr, z_e, eta]`` (body, wheels, an optional
engine on mounts and an optional body bending mode) plus internal states (strut friction
bristles, tire carcass dashpots). At each corner the body point moves by ``z_s = z_b + y phi -
x theta + psi eta``, the suspension force on the body is the spring ``ks d`` on the travel
``d = z_u - z_s`` (compression +) plus the damper law of the travel rate, friction, bump stops,
anti-roll bar share and the actuator force, and the wheel feels the tire force minus it (signs
of INTERFACE.md). The equations are integrated with the classic fourth-order Runge-Kutta method
at about 8 kHz (:data:`INTERNAL_RATE_HZ`), jitted with numba. Without effects and sensor noise
the result matches :func:`ride7dof_ros.core.simulation.simulate` to round-off level, which checks
both models.

Every layout of :mod:`ride7dof_ros.core.layout` runs on the same equations: a reduced vehicle
(half-pitch, half-roll, quarter car) is integrated as its :meth:`VehicleParams.full_car
<ride7dof_ros.core.vehicle.VehicleParams.full_car>` with the same road and force at every
member corner. That is exact, not an approximation, for the nonlinear equations too: the full
car and every effect are mirror-symmetric (left-right for a half-pitch car; front-rear too, with
the CG mid-wheelbase, for the others), so a symmetric start and input keep the motion in the
layout's subspace (a roll or pitch moment is a sum of mirrored terms that cancel exactly, even
in floating point), and the layout's coordinates are read off the member corners. An effect
whose parameters differ front and rear acts with its front values on a layout with one axle
(half_roll, quarter); see :func:`_build`.

Sensors are computed on the internal time grid with the shared kinematics of
:func:`ride7dof_ros.core.sensors.sensor_readings` (any channel of the layout, displacements
from the first sample), then pass through the acquisition effects (analog
low-pass, delay) before being sampled at the recording rate and getting noise and bias.

Effects (:data:`~ride7dof_ros.emulator.effects.EFFECTS`, and ``parameter:<name>``) are chosen
as text, see :func:`~ride7dof_ros.emulator.effects.parse_effect`; the equations are in
:mod:`~ride7dof_ros.emulator.dynamics`, the labels in :mod:`~ride7dof_ros.emulator.labels`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.signal

from ride7dof_ros.core.scenario import Scenario
from ride7dof_ros.core.layout import BODY_COORDINATES, Layout
from ride7dof_ros.core.sensors import (
    IMU_CHANNELS,
    SensorLayout,
    SensorNoise,
    channel_kind,
    check_channels,
    default_channels,
    orientation_quaternion,
    sensor_readings,
)
from ride7dof_ros.core.timebase import check_rate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator.dynamics import (
    C_BSC,
    C_BSK,
    C_BSS,
    C_COMP,
    C_CS,
    C_CT,
    C_DRATIO,
    C_F0,
    C_FC,
    C_FMIN,
    C_FS,
    C_GUIDE,
    C_K2,
    C_KNEE,
    C_KS,
    C_KT,
    C_MU,
    C_PSI,
    C_RBC,
    C_REB,
    C_SIGMA0,
    C_TSOFT,
    C_VS,
    C_X,
    C_Y,
    C_ZRATE,
    G_ARB_F,
    G_ARB_R,
    G_CE,
    G_CETA,
    G_GAIN,
    G_GUIDE_B,
    G_GUIDE_V,
    G_KE,
    G_KETA,
    G_ME,
    G_MMODE,
    G_PLAY,
    G_TAU,
    G_XE,
    I_ACTUATOR,
    I_CARCASS,
    N_GEN,
    N_STATE,
    NCP,
    NGP,
    SOLID,
    integrate,
    rhs,
)
from ride7dof_ros.emulator.effects import Effect, as_effects, true_params
from ride7dof_ros.errors import ParameterError, ScenarioError

_INF = math.inf

#: Target internal integration rate (Hz); the step is the sample interval over a whole number.
INTERNAL_RATE_HZ = 8000.0


@dataclasses.dataclass
class _Build:
    cp: np.ndarray
    gp: np.ndarray
    minv: np.ndarray
    psi0: float
    layout: SensorLayout
    lowpass: tuple[float, int] | None
    delay: tuple[float, float]
    enveloping: Mapping[str, float] | None
    actuator_delay: float = 0.0
    drift: tuple[float, float] = (0.0, 0.0)


#: Highest internal rate the stiff effects may ask for (Hz).
MAX_INTERNAL_RATE_HZ = 400000.0


def _internal_rate(build: _Build) -> float:
    """Return the internal rate that keeps RK4 accurate on the stiffest element (Hz)."""
    cp, gp = build.cp, build.gp
    rates = [INTERNAL_RATE_HZ]
    # Friction bristles relax at |v| / presliding: allow 4 m/s with h * rate <= 1.
    rates += list(4.0 * cp[:, C_SIGMA0] / np.maximum(cp[:, C_FC], 1e-300))
    # Carcass dashpots relax at stiffness / damping.
    rates += list(cp[:, C_ZRATE])
    # Stiffest spring on a wheel: h * omega <= 0.3.
    stop = np.where(cp[:, C_BSK] > 0, 2 * cp[:, C_BSK] * cp[:, C_BSS] + SOLID, 0.0)
    spring = cp[:, C_KS] + cp[:, C_KT] + cp[:, C_K2] + stop + 2 * max(gp[G_ARB_F], gp[G_ARB_R])
    rates += list(np.sqrt(spring / cp[:, C_MU]) / 0.3)
    # Smoothed guide friction acts as a damper force/width near rest, an actuator lag as a
    # relaxation at 1/tau: h * rate <= 0.5 on each.
    if gp[G_GUIDE_V] > 0:
        rates += list(2.0 * cp[:, C_GUIDE] / gp[G_GUIDE_V] / cp[:, C_MU])
        rates.append(2.0 * gp[G_GUIDE_B] / gp[G_GUIDE_V] / (1.0 / build.minv[0, 0]))
    if gp[G_TAU] > 0:
        rates.append(2.0 / gp[G_TAU])
    rate = max(rates)
    if rate > MAX_INTERNAL_RATE_HZ:
        raise ParameterError(f'the effects are too stiff to emulate: they need an internal rate '
                             f'of {rate:.3g} Hz, above {MAX_INTERNAL_RATE_HZ:.3g} Hz (raise '
                             f'presliding or damping, lower stiffness)')
    return rate


def _build(effects: list[Effect], params: VehicleParams) -> _Build:
    """
    Return the coefficients of the full car that moves as ``params`` (any layout) does.

    A reduced layout runs as :meth:`VehicleParams.full_car` driven equally at every member
    corner: the full car then stays in the layout's subspace (every effect acts alike at the
    members, and a mirror-symmetric force has no roll or pitch moment), so its coordinates are
    the layout's. What the layout's car carries in total (the body's guide friction, an engine,
    a bending mode's modal mass) the full car carries ``copies`` times.
    """
    spec = params.layout_spec
    copies = spec.copies
    tied = params.layout in ('half_roll', 'quarter')
    p = params.full_car()
    g = p.gravity
    front = p.mass * g * p.l_r / p.wheelbase / 2.0
    rear = p.mass * g * p.l_f / p.wheelbase / 2.0
    static_tire = np.array([front, front, rear, rear]) + p.unsprung_mass * g
    cp = np.zeros((4, NCP))
    cp[:, C_X], cp[:, C_Y] = p.corner_x, p.corner_y
    cp[:, C_KS], cp[:, C_CS], cp[:, C_KT], cp[:, C_MU] = p.ks, p.cs, p.kt, p.unsprung_mass
    cp[:, C_CT] = p.ct
    cp[:, C_F0] = static_tire
    cp[:, C_REB] = cp[:, C_COMP] = 1.0
    cp[:, C_KNEE] = _INF
    cp[:, C_VS] = 1.0
    cp[:, C_FMIN] = -_INF
    cp[:, C_RBC] = _INF
    gp = np.zeros(NGP)
    gp[G_GAIN] = 1.0
    mass = np.diag([p.mass, p.ixx, p.iyy])
    psi0 = 0.0
    layout = SensorLayout()
    lowpass = None
    delay = (0.0, 0.0)
    enveloping = None
    actuator_delay = 0.0
    drift = (0.0, 0.0)
    for effect in effects:
        q = effect.params
        name = effect.name
        if name == 'damper_asymmetry':
            # A layout with one wheel per side (half_roll) or one wheel (quarter) has one
            # damper law: the front ratios.
            prefix = '' if tied else 'rear_'
            cp[:2, C_REB], cp[:2, C_COMP] = q['rebound'], q['compression']
            cp[2:, C_REB], cp[2:, C_COMP] = q[prefix + 'rebound'], q[prefix + 'compression']
        elif name == 'damper_digressive':
            cp[:, C_KNEE], cp[:, C_DRATIO] = q['knee'], q['ratio']
        elif name == 'strut_friction':
            if q['force'] > 0:
                cp[:, C_SIGMA0] = q['force'] / q['presliding']
                cp[:, C_FC] = q['force']
                cp[:, C_FS] = q['force'] * q['breakaway']
                cp[:, C_VS] = q['width']
        elif name == 'bump_stop':
            cp[:, C_BSC], cp[:, C_BSK] = q['clearance'], q['stiffness']
            cp[:, C_BSS], cp[:, C_RBC] = q['stroke'], q['rebound_clearance']
        elif name == 'tire_liftoff':
            cp[:, C_FMIN] = q['min_force']
            cp[:, C_TSOFT] = q['softness'] * cp[:, C_KT]
        elif name == 'tire_damping':
            if q['damping'] > 0:
                cp[:, C_K2] = q['stiffness']
                cp[:, C_ZRATE] = q['stiffness'] / q['damping']
        elif name == 'anti_roll_bar':
            gp[G_ARB_F], gp[G_ARB_R], gp[G_PLAY] = q['front'], q['rear'], q['play']
            if tied:
                # One axle: the half_roll wheel has the bars' mean rate (front-rear symmetric,
                # so its full car does not pitch).
                gp[G_ARB_F] = gp[G_ARB_R] = 0.5 * (q['front'] + q['rear'])
        elif name == 'imu_offset':
            layout = SensorLayout(imu_position=(q['x'], q['y'], q['z']))
        elif name == 'sensor_lowpass':
            lowpass = (q['cutoff'], int(round(q['order'])))
        elif name == 'sensor_delay':
            delay = (q['delay'], q['delay'] + q['imu_extra'])
        elif name == 'tire_enveloping':
            enveloping = q
        elif name == 'actuator_gain':
            gp[G_GAIN] = q['gain']
        elif name == 'actuator_lag':
            gp[G_TAU] = q['tau']
            actuator_delay = q['delay']
        elif name == 'guide_friction':
            gp[G_GUIDE_B] = copies * q['body']
            cp[:, C_GUIDE] = q['wheel']
            gp[G_GUIDE_V] = q['width']
        elif name == 'sensor_drift':
            drift = (q['offset'], q['rate'])
        elif name == 'unlisted:engine_mount':
            # A layout without pitch (half_roll, quarter) has its engine above the CG.
            me, xe = copies * q['mass'], (q['x'] if 'theta' in spec.body else 0.0)
            if me >= p.mass or me * xe ** 2 >= p.iyy:
                raise ParameterError(f'effect unlisted:engine_mount: an engine of {q["mass"]} '
                                     f'kg at x={xe} m does not fit in the sprung mass and I_yy')
            omega = 2 * math.pi * q['frequency']
            gp[G_ME], gp[G_XE] = me, xe
            gp[G_KE] = me * omega ** 2
            gp[G_CE] = 2 * q['damping_ratio'] * me * omega
            # The rest of the body about the combined CG: mass M - m_e, CG behind the origin.
            mass = np.array([[p.mass - me, 0.0, me * xe],
                             [0.0, p.ixx, 0.0],
                             [me * xe, 0.0, p.iyy - me * xe ** 2]])
        elif name == 'unlisted:body_bending':
            omega = 2 * math.pi * q['frequency']
            cp[:, C_PSI] = 1.0
            gp[G_MMODE] = copies * q['modal_mass']
            gp[G_KETA] = gp[G_MMODE] * omega ** 2
            gp[G_CETA] = 2 * q['damping_ratio'] * gp[G_MMODE] * omega
            psi0 = q['centre']
    return _Build(cp, gp, np.linalg.inv(mass), psi0, layout, lowpass, delay, enveloping,
                  actuator_delay, drift)


def _cam_envelope(s: np.ndarray, z: np.ndarray, q: Mapping[str, float]) -> np.ndarray:
    """Return the tandem elliptical cam effective road on the uniform grid ``s``."""
    ds = s[1] - s[0]
    a, b, c = q['half_length'], q['height'], q['exponent']
    reach = int(math.ceil(a / ds))
    offsets = np.arange(-reach, reach + 1)
    u = np.clip(np.abs(offsets * ds) / a, 0.0, 1.0)
    shape = b * (1.0 - (1.0 - u ** c) ** (1.0 / c))
    padded = np.pad(z, reach, mode='edge')
    env = np.full(z.shape, -np.inf)
    for offset, drop in zip(offsets, shape):
        start = reach + offset
        np.maximum(env, padded[start:start + z.size] - drop, out=env)
    half = int(round(0.5 * q['spacing'] / ds))
    if half == 0:
        return env
    env_pad = np.pad(env, half, mode='edge')
    return 0.5 * (env_pad[:z.size] + env_pad[2 * half:])


def _road_on_grid(scenario: Scenario, params: VehicleParams, time: np.ndarray,
                  fine_time: np.ndarray, road_samples: np.ndarray, road_input: str,
                  enveloping: Mapping[str, float] | None) -> np.ndarray:
    """Return the road under the layout's tires on ``fine_time``, shape (m, n_corners)."""
    if enveloping is None:
        if road_input == 'sampled':
            return np.column_stack([np.interp(fine_time, time, road_samples[:, i])
                                    for i in range(road_samples.shape[1])])
        return scenario.wheel_heights(fine_time, params.wheelbase, params.layout)
    # The tire filters the road in space: sample the true profile finely in distance.
    s_front = scenario.distance(fine_time)
    margin = enveloping['half_length'] + enveloping['spacing'] + 0.1
    lo = float(np.min(s_front)) - params.wheelbase - margin
    hi = float(np.max(s_front)) + margin
    ds = 0.002
    grid = lo + ds * np.arange(int(math.ceil((hi - lo) / ds)) + 1)
    left, right = scenario.road.heights(grid)
    left = _cam_envelope(grid, np.asarray(left, dtype=float), enveloping)
    right = _cam_envelope(grid, np.asarray(right, dtype=float), enveloping)
    s_rear = s_front - params.wheelbase
    full = np.column_stack([np.interp(s_front, grid, left), np.interp(s_front, grid, right),
                            np.interp(s_rear, grid, left), np.interp(s_rear, grid, right)])
    # A reduced layout's corner sees the road under its first member (as the scenario's).
    return full[:, list(params.layout_spec.representatives)]


def _to_full(values: np.ndarray, spec: Layout) -> np.ndarray:
    """Return per-corner values of a layout at every member corner of the full car (m, 4)."""
    if spec.name == 'full':
        return np.ascontiguousarray(values, dtype=float)
    member_of = np.argmax(spec.corner_selection, axis=1)
    return np.ascontiguousarray(np.asarray(values, dtype=float)[:, member_of])


def _coordinate_index(spec: Layout) -> list[int]:
    """Return, for each coordinate of the layout, its index among the full car's 7."""
    body = [BODY_COORDINATES.index(name) for name in spec.body]
    return body + [len(BODY_COORDINATES) + i for i in spec.representatives]


def _stage_forces(forces: np.ndarray, nsub: int, delay: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the force commands in force at each substep's start, middle and end.

    The commands are held from their sample on (zero-order hold) and arrive ``delay`` sample
    intervals later (before the first sample the first command holds). Returned at the start
    (right limit; one row more, the last just after the end), middle and end (left limit) of
    each of the ``(n - 1) nsub`` substeps, as the RK4 stages evaluate them.
    """
    n = forces.shape[0]
    nfine = (n - 1) * nsub
    if delay == 0.0:
        rows = np.arange(nfine) // nsub
        start = forces[np.minimum(np.arange(nfine + 1) // nsub, n - 1)]
        return (np.ascontiguousarray(start), np.ascontiguousarray(forces[rows]),
                np.ascontiguousarray(forces[rows]))
    # Positions, in sample intervals, of the delayed command at the substep boundaries.
    edges = np.arange(nfine + 1) / nsub - delay
    mid = (np.arange(nfine) + 0.5) / nsub - delay
    eps = 1e-9
    start = np.clip(np.floor(edges + eps).astype(int), 0, n - 1)
    middle = np.clip(np.floor(mid).astype(int), 0, n - 1)
    end = np.clip(np.ceil(edges[1:] - eps).astype(int) - 1, 0, n - 1)
    return (np.ascontiguousarray(forces[start]), np.ascontiguousarray(forces[middle]),
            np.ascontiguousarray(forces[end]))


def _sensor_chain(signals: np.ndarray, fs: float, build: _Build,
                  imu: Sequence[bool]) -> np.ndarray:
    """
    Apply the low-pass and the delay to signals sampled at ``fs`` (columns).

    ``imu`` marks the body IMU's columns, which lag by its extra delay too.
    """
    out = signals
    if build.lowpass is not None:
        cutoff, order = build.lowpass
        if cutoff >= 0.5 * fs:
            raise ParameterError(f'effect sensor_lowpass: cutoff {cutoff} Hz must lie below '
                                 f'half the internal rate ({0.5 * fs:.0f} Hz)')
        sos = scipy.signal.bessel(order, cutoff, btype='low', norm='mag', fs=fs, output='sos')
        zi = scipy.signal.sosfilt_zi(sos)
        out = np.column_stack([scipy.signal.sosfilt(sos, out[:, i], zi=zi * out[0, i])[0]
                               for i in range(out.shape[1])])
    if max(build.delay) > 0.0:
        t = np.arange(out.shape[0]) / fs
        out = np.column_stack([np.interp(t - build.delay[imu[i]], t, out[:, i])
                               for i in range(out.shape[1])])
    return out


def _default_noise() -> SensorNoise:
    return SensorNoise(accel_std=0.05, gyro_std=0.002, accel_bias_std=0.02,
                       gyro_bias_std=0.001)


#: Realistic MEMS noise: white 0.05 m/s^2 and 0.002 rad/s per sample, constant biases of
#: 0.02 m/s^2 and 0.001 rad/s standard deviation (seeded by ``emulate``'s ``seed``).
DEFAULT_NOISE = _default_noise()


def _initial_state(build: _Build, road0: np.ndarray, forces0: np.ndarray) -> np.ndarray:
    """
    Return the state at rest on ``road0`` under ``forces0``.

    Zero on a level road at zero without force, unless an effect's law is not at rest there (a
    smoothed tire lift-off on a light rig's small static tire load adds a little force).
    """

    def state(q: np.ndarray) -> np.ndarray:
        trial = np.zeros(N_STATE)
        trial[:N_GEN] = q
        # Friction bristles unstressed, carcass dashpots relaxed at the static deflection.
        trial[I_CARCASS:I_CARCASS + 4] = road0 - q[3:7]
        # A lagging actuator delivers the held first command.
        if build.gp[G_TAU] > 0.0:
            trial[I_ACTUATOR:I_ACTUATOR + 4] = build.gp[G_GAIN] * forces0
        return trial

    def residual(q: np.ndarray) -> np.ndarray:
        rate = np.empty(N_STATE)
        rhs(state(q), road0, np.zeros(4), forces0, build.cp, build.gp, build.minv, rate)
        return rate[N_GEN:2 * N_GEN]

    if not (np.any(road0 != 0.0) or np.any(forces0 != 0.0)):
        if np.max(np.abs(residual(np.zeros(N_GEN)))) < 1e-10:
            return np.zeros(N_STATE)
    # Newton's method with a finite-difference Jacobian (unused coordinates give zero rows).
    q = np.zeros(N_GEN)
    q[:7] = [np.mean(road0), 0.0, 0.0, *road0]
    step = 1e-7
    for _ in range(50):
        r = residual(q)
        if np.max(np.abs(r)) < 1e-10:
            return state(q)
        jac = np.column_stack([(residual(q + step * e) - r) / step for e in np.eye(N_GEN)])
        q = q - np.linalg.lstsq(jac, r, rcond=1e-12)[0]
    raise ParameterError(f'the test vehicle finds no rest state on the initial road '
                         f'{np.round(road0, 4).tolist()} m (residual {np.max(np.abs(r)):.3g})')


def emulate(scenario: Scenario, effects: Sequence[Effect | str] = (),
            params: VehicleParams | None = None, *, rate_hz: float = 1000.0,
            noise: SensorNoise | None = DEFAULT_NOISE, seed: int = 0,
            road_input: str = 'sampled', start_ns: int = 0,
            channels: Sequence[str] | None = None) -> Trace:
    """
    Drive the test vehicle through a scenario and return what its sensors recorded.

    Parameters
    ----------
    scenario : Scenario
        The test (road, speed, duration, actuator pulses).
    effects : sequence of Effect or str
        The unmodelled effects the test vehicle has (see :data:`EFFECTS`, :func:`parse_effect`).
    params : VehicleParams, optional
        The nominal vehicle the parameter effects start from, of any layout (the trace is of
        that layout and drives on the road under its corners' first members, as
        :func:`ride7dof_ros.core.simulation.simulate` does); the INTERFACE nominal by default.
    rate_hz : float
        Recording sample rate (Hz).
    noise : SensorNoise or None
        Sensor noise and bias levels (:data:`DEFAULT_NOISE` by default); ``None`` for exact
        sensors. Its own seed is replaced by ``seed``.
    seed : int
        Seed of the noise and bias.
    road_input : str
        ``'sampled'`` (default): the tires roll over the recorded road samples joined linearly
        in time, as INTERFACE.md defines the road between samples, so that a gap comes only
        from the effects; ``'continuous'``: over the true road profile between samples (an
        under-sampled road, e.g. a step or the bump's 3.6 ms ramps at 1 kHz, then makes a small
        gap of its own). ``tire_enveloping`` always works on the true spatial profile.
    start_ns : int
        Absolute stamp of the first sample (ns), e.g. a wall-clock epoch as a logger writes.
    channels : sequence of str, optional
        The channels to record, any of :func:`ride7dof_ros.core.sensors.layout_channels` of the
        vehicle's layout (displacement and travel channels read from the first sample); by
        default its :func:`~ride7dof_ros.core.sensors.default_channels`.

    Returns
    -------
    Trace
        Sensor channels, the surveyed point road under the tires at the samples, speed and
        actuator forces, like :func:`ride7dof_ros.core.simulation.simulate`; ``states`` holds the
        layout's true states (for the full car the 14 of :data:`ride7dof_ros.core.model.STATES`)
        and ``meta`` only what a real recording would carry (scenario name, rate, events),
        never the effects.

    Raises
    ------
    ParameterError
        For a bad effect, a parameter the layout does not have, a channel it does not carry,
        or effects too stiff to integrate.
    """
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f'emulate needs a Scenario, got {scenario!r}')
    if road_input not in ('continuous', 'sampled'):
        raise ParameterError(f"road_input must be 'continuous' or 'sampled', got {road_input!r}")
    for label, value in (('seed', seed), ('start_ns', start_ns)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ParameterError(f'{label} must be a non-negative integer, got {value!r}')
    effects = as_effects(effects)
    nominal = params if params is not None else VehicleParams()
    if not isinstance(nominal, VehicleParams):
        raise ParameterError(f'params must be VehicleParams, got {nominal!r}')
    real = true_params(effects, nominal)
    spec = real.layout_spec
    names = default_channels(real.layout) if channels is None else check_channels(
        channels, real.layout)
    rate_hz = check_rate(rate_hz)
    n = int(round(scenario.duration * rate_hz)) + 1
    dt = 1.0 / rate_hz
    build = _build(effects, real)
    nsub = max(1, int(math.ceil(_internal_rate(build) / rate_hz - 1e-9)))
    sensor_chain = build.lowpass is not None or max(build.delay) > 0.0
    store_every = 1 if sensor_chain else nsub
    time = np.arange(n) / rate_hz
    # The surveyed road: point heights under the real tires at the samples (a parameter
    # effect may change the real wheelbase).
    road_samples = scenario.wheel_heights(time, real.wheelbase, real.layout)
    forces = np.ascontiguousarray(scenario.forces(time, real.layout), dtype=float)
    half_time = np.arange(2 * nsub * (n - 1) + 1) * (dt / (2 * nsub))
    road_fine = _to_full(_road_on_grid(scenario, real, time, half_time, road_samples,
                                       road_input, build.enveloping), spec)
    forces_full = _to_full(forces, spec)
    y0 = _initial_state(build, road_fine[0], forces_full[0])
    stages = _stage_forces(forces_full, nsub, build.actuator_delay * rate_hz)
    states, rates = integrate(y0, road_fine, *stages, nsub, store_every, dt / nsub, build.cp,
                              build.gp, build.minv)
    index = _coordinate_index(spec)
    x = np.hstack([states[:, index], states[:, [N_GEN + i for i in index]]])
    qdd = rates[:, [N_GEN + i for i in index]]
    readings = sensor_readings(real, build.layout, x, qdd, names, origin=x[0])
    if build.gp[G_MMODE] > 0.0:
        # The bending mode moves the body's corners by eta (the IMU by psi0 eta).
        eta, eta_dd = states[:, N_GEN - 1], rates[:, 2 * N_GEN - 1]
        for i, name in enumerate(names):
            if name == 'imu_az':
                readings[:, i] += build.psi0 * eta_dd
            elif name.startswith('sprung_'):
                readings[:, i] += eta_dd
            elif name.startswith('disp_sprung_'):
                readings[:, i] += eta - eta[0]
            elif name.startswith('travel_'):
                readings[:, i] -= eta - eta[0]
    if build.drift != (0.0, 0.0):
        # In the transducer, before the acquisition chain.
        t_rows = np.arange(readings.shape[0]) * (dt / nsub if sensor_chain else dt)
        for i, name in enumerate(names):
            if channel_kind(name) == 'displacement':
                readings[:, i] += build.drift[0] + build.drift[1] * t_rows
    angles = states[:, 1:3]
    if sensor_chain:
        fs = rate_hz * nsub
        imu = [name in IMU_CHANNELS for name in names] + [True, True]
        chained = _sensor_chain(np.hstack([readings, angles]), fs, build, imu)
        readings, angles = chained[::nsub, :len(names)], chained[::nsub, len(names):]
        x = x[::nsub]
    if noise is not None:
        noise = dataclasses.replace(noise, seed=int(seed))
        if not noise.is_off:
            readings = readings + noise.generator(names).sample(n)
    out = {name: np.ascontiguousarray(readings[:, i]) for i, name in enumerate(names)}
    meta: dict[str, Any] = {'scenario': scenario.name, 'rate_hz': rate_hz,
                            'events': scenario.events(real.wheelbase)}
    return Trace(time=time, start_ns=int(start_ns), channels=out, road=road_samples,
                 speed=np.full(n, float(scenario.speed)), forces=forces,
                 orientation=orientation_quaternion(angles[:, 0], angles[:, 1]),
                 states=x, meta=meta, layout=real.layout)


__all__ = ['DEFAULT_NOISE', 'INTERNAL_RATE_HZ', 'MAX_INTERNAL_RATE_HZ', 'emulate']
