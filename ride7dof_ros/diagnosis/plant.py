# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A fast simulator of the nominal model plus candidate effects, on a recording's own inputs.

The linear part is the exact discretisation of :mod:`ride7dof_ros.core.model` (road first-order
hold, forces zero-order hold), built from continuous matrices that linear effects modify:

- parameter errors: a different :class:`VehicleParams`;
- tire damping ``c_t (dz_r - dz_u)`` on each wheel: ``c_t`` joins the wheel damping and
  ``c_t dz_r`` (the road rate, constant over a first-order-hold step) is a held wheel force;
  with a series stiffness ``k_2`` (a Maxwell element: the carcass damping fades above
  ``k_2 / c_t`` rad/s) its force is four extra states ``dF/dt = k_2 (dz_r - dz_u) - k_2 F / c_t``;
- an anti-roll bar per axle: corner forces ``F_l = -F_r = k_a (d_l - d_r)`` on the body (and
  the opposite on the wheels), ``d = z_u - z_s`` the suspension compression, moved into the
  stiffness matrix; with a free play ``p`` the bar acts only beyond it (``k_a sign(e)
  max(|e| - p, 0)`` for ``e = d_l - d_r``): the bounded correction ``-k_a clip(e, -p, p)`` is
  a nonlinear strut force of the stepping loop.

Nonlinear forces are evaluated from the state at each sample and held over the step (at 1 kHz
their explicit treatment is accurate for the bounded parameters of the candidates):

- strut forces, entering exactly like the actuator force ``u`` (body up, wheel down): the
  damper's deviation from ``c_s v`` (asymmetry: ``c_s (k_c - 1) v`` in compression ``v > 0``
  and ``c_s (k_r - 1) v`` in rebound; digressive: beyond the knee speed ``v_k`` the slope drops
  to ``r c_s``), friction (a Dahl bristle model: ``F = F_c z / z_max`` with ``z' = v - |v| z /
  z_max``, stiff as ``F_c / z_max`` before sliding, Coulomb ``F_c`` once sliding) and a bump stop
  ``F = k_b e_0 (e / e_0)^n`` for a compression ``e`` beyond the clearance (``e_0`` = 1 cm);
- wheel forces: tire lift-off, cancelling the tire force where the static tire load plus the
  dynamic tire force would turn negative (a tire cannot pull).

Road pre-filter: tire enveloping, an elliptical cam envelope of the road followed by a footprint
average, in distance (the recorded speed maps time to distance; no speed, no filter).

Sensor side, after the simulation: IMU position (:class:`SensorLayout`), a Butterworth
low-pass of the acquisition chain (every channel, initial conditions at rest) and a delay by a
fractional number of samples (linear interpolation, the first value held before the start).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import numba
import numpy as np
import scipy.signal

from ride7dof_ros.core.layout import FULL_CORNERS, LAYOUTS
from ride7dof_ros.core.model import N_Q, DiscreteModel, RideModel
from ride7dof_ros.core.sensors import (
    CHANNELS,
    IMU_CHANNELS,
    SensorLayout,
    channel_kind,
    corner_displacements,
    default_channels,
    fast_sensor_outputs,
    full_coordinates,
    full_sensor_layout,
    layout_channels,
)
from ride7dof_ros.core.simulation import measured_initial_state
from ride7dof_ros.core.simulation import road_rate as sim_road_rate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import DiagnosisError, ParameterError

#: Reference compression of the bump-stop law (m).
BUMP_REF = 0.01
#: Steps either side of the centre that resolve the enveloping cam (its half length / step).
CAM_POINTS = 64
#: Inputs of the linear part: road (4), strut forces (4), wheel forces (4), road rate (4) and
#: a heave force on the body.
N_IN = 17


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """
    The nominal model plus effects; every default is the nominal (no-effect) value.

    Attributes
    ----------
    params : VehicleParams
        Vehicle parameters.
    tire_damping : float
        Tire carcass damping per corner (N s/m).
    tire_relaxation : float
        Stiffness in series with the carcass dashpot (N/m); 0 for a plain dashpot.
    arb : tuple of float
        Anti-roll bar rate, front and rear axle (N/m of left-right compression difference).
    arb_play : float
        Free play of the anti-roll bars (m of left-right compression difference).
    damper_asym : tuple of float
        Compression and rebound damping factors ``(k_c, k_r)`` of every damper, or of the front
        and the rear axle's ``(k_c_front, k_r_front, k_c_rear, k_r_rear)``.
    digressive : tuple of float or None
        Knee speed (m/s) and slope ratio beyond it.
    friction : tuple of float
        Coulomb force (N) and pre-sliding displacement of the Dahl bristles (m).
    bump_stop : tuple of float or None
        Clearance (m), stiffness at 1 cm penetration (N/m) and exponent.
    liftoff : bool
        Whether tires lose contact instead of pulling.
    envelope : tuple of float
        Tire enveloping: cam half length, cam half height and footprint length (m), see
        :func:`envelope_road`; zeros for point contact.
    imu_position : tuple of float
        IMU position from the CG (m).
    lowpass : tuple or None
        The acquisition chain's low-pass: cutoff (-3 dB, Hz), order and, optionally, its
        prototype (``'butterworth'``, the default, or ``'bessel'``).
    delay : float
        Sensor delay (s).
    actuator_gain : float
        Factor on the recorded actuator force commands (negative: the opposite sign).
    actuator_lag : tuple of float
        Time constant of a first-order lag between command and force and a pure delay
        before it (s); zeros for none.
    guide_friction : tuple of float
        Coulomb friction against the ground frame (a rig's plates on their guides): force on
        the body's heave (N, the layout's body), force on each wheel (N) and the Dahl
        pre-sliding displacement of both (m; at least ``F dt^2 / m``, the shortest a force held
        over a step follows without chatter).
    drift : float
        Drift of every displacement channel (m/s from the recording's start).
    """

    params: VehicleParams = VehicleParams()
    tire_damping: float = 0.0
    tire_relaxation: float = 0.0
    arb: tuple[float, float] = (0.0, 0.0)
    arb_play: float = 0.0
    damper_asym: tuple[float, ...] = (1.0, 1.0)
    digressive: tuple[float, float] | None = None
    friction: tuple[float, float] = (0.0, 1e-3)
    bump_stop: tuple[float, float, float] | None = None
    liftoff: bool = False
    envelope: tuple[float, float, float] = (0.0, 0.0, 0.0)
    imu_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lowpass: tuple | None = None
    delay: float = 0.0
    actuator_gain: float = 1.0
    actuator_lag: tuple[float, float] = (0.0, 0.0)
    guide_friction: tuple[float, float, float] = (0.0, 0.0, 1e-3)
    drift: float = 0.0

    def replace(self, **changes) -> PlantConfig:
        """Return a copy with some fields changed."""
        return dataclasses.replace(self, **changes)


#: A carcass dashpot in series with a spring whose time constant ``c / k`` is below this share
#: of the step is a plain dashpot: its spring settles within the step. (Kept as a Maxwell state,
#: an eigenvalue of ``-k / c`` far beyond ``1 / dt`` only costs the matrix exponential its
#: precision: 3e-9 N s/m on 1e7 N/m moved a rig's body by 0.2 mm.)
MAXWELL_MIN_STEPS = 1e-3


def is_maxwell(tire_damping: float, tire_relax: float, dt: float) -> bool:
    """Return whether the tire damping is a Maxwell element (dashpot and spring in series)."""
    return (tire_relax > 0.0 and tire_damping > 0.0
            and tire_damping / tire_relax > MAXWELL_MIN_STEPS * dt)


@functools.lru_cache(maxsize=64)
def _matrices(params: VehicleParams, tire_damping: float, tire_relax: float,
              arb: tuple[float, float], dt: float):
    """Return the continuous (a, b) and discrete matrices of the linear part."""
    # The vehicle's own tire damping ct (a model parameter) is a plain carcass dashpot: it is
    # built here with the effect's, road-rate forcing included.
    ct = np.asarray(params.ct, dtype=float)
    model = RideModel(params.with_changes(ct=0.0) if np.any(ct > 0.0) else params)
    t_map = model.corner_map
    k = model.stiffness_matrix.copy()
    c = model.damping_matrix.copy()
    maxwell = is_maxwell(tire_damping, tire_relax, dt)
    plain = ct + (0.0 if maxwell else tire_damping)
    c[3:, 3:] += np.diag(plain)
    b_u = model.actuator_matrix
    # Anti-roll bar: strut forces F = Ka d, d = D q with D = [-T, I].
    ka = np.zeros((4, 4))
    for axle, rate in enumerate(arb):
        i, j = 2 * axle, 2 * axle + 1
        ka[np.ix_([i, j], [i, j])] = rate * np.array([[1.0, -1.0], [-1.0, 1.0]])
    d_map = np.hstack([-t_map, np.eye(4)])
    k = k - b_u @ ka @ d_map
    m_inv = np.diag(1.0 / np.diag(model.mass_matrix))
    b_w = np.vstack([np.zeros((3, 4)), np.eye(4)])
    # Inputs: road (4), strut forces (4), wheel forces (4), road rate (4), body heave force.
    b_rate = b_w * plain
    b_heave = np.zeros((N_Q, 1))
    b_heave[0, 0] = 1.0
    a = np.block([[np.zeros((N_Q, N_Q)), np.eye(N_Q)], [-m_inv @ k, -m_inv @ c]])
    b = np.vstack([np.zeros((N_Q, N_IN)),
                   m_inv @ np.hstack([model.road_matrix, b_u, b_w, b_rate, b_heave])])
    if maxwell:
        # Carcass dashpot in series with a spring: states F (4), on the wheels,
        # dF/dt = k2 (dz_r - dz_u) - (k2 / c) F.
        n = 2 * N_Q
        a_big = np.zeros((n + 4, n + 4))
        a_big[:n, :n] = a
        a_big[N_Q + 3:n, n:] = m_inv[3:, 3:]
        a_big[n:, N_Q + 3:n] = -tire_relax * np.eye(4)
        a_big[n:, n:] = -tire_relax / tire_damping * np.eye(4)
        b_big = np.zeros((n + 4, N_IN))
        b_big[:n] = b
        b_big[n:, 12:16] = tire_relax * np.eye(4)
        a, b = a_big, b_big
    disc = DiscreteModel.from_continuous(a, b, dt)
    # Step inputs: road at k (g0), road at k+1 (g1), held strut, wheel forces, road rate and
    # body heave force.
    gam = np.ascontiguousarray(np.hstack([disc.gamma0[:, :4], disc.gamma1[:, :4],
                                          disc.gamma0[:, 4:] + disc.gamma1[:, 4:]]))
    eq = np.linalg.solve(k, model.road_matrix)
    return a, b, np.ascontiguousarray(disc.phi), gam, eq, model


@numba.njit(cache=True)
def _run(phi, gam, x0, road, forces, road_rate, tmap, cs, kt, tire_static, ct,
         flags, sp, dt):  # pragma: no cover - jitted
    n = road.shape[0]
    nx = x0.shape[0]
    states = np.empty((n, nx))
    strut = np.zeros((n, 4))
    wheel = np.zeros((n, 4))
    body = np.zeros(n)
    x = x0.copy()
    w = np.zeros(gam.shape[1])
    new = np.zeros(nx)
    bristle = np.zeros(4)
    guide_w = np.zeros(4)
    guide_b = 0.0
    asym, digr, fric, bump, lift = flags[0], flags[1], flags[2], flags[3], flags[4]
    bar, guide = flags[5], flags[6]
    defl = np.zeros(4)
    for k in range(n):
        states[k] = x
        if bar:
            # Free play of the anti-roll bars: the linear bar (in the matrices) minus
            # k_a clip(e, -play, play), so that F_l = -F_r = k_a sign(e) max(|e| - play, 0).
            for i in range(4):
                defl[i] = x[3 + i] - (tmap[i, 0] * x[0] + tmap[i, 1] * x[1]
                                      + tmap[i, 2] * x[2])
            for axle in range(2):
                e = defl[2 * axle] - defl[2 * axle + 1]
                g = min(max(e, -sp[12]), sp[12])
                strut[k, 2 * axle] -= sp[10 + axle] * g
                strut[k, 2 * axle + 1] += sp[10 + axle] * g
        if guide:
            # Dahl friction of the body's heave and of each wheel against the ground frame.
            body[k] = -sp[13] * guide_b / sp[15]
            for i in range(4):
                wheel[k, i] -= sp[14] * guide_w[i] / sp[16]
        for i in range(4):
            zs = tmap[i, 0] * x[0] + tmap[i, 1] * x[1] + tmap[i, 2] * x[2]
            vs = tmap[i, 0] * x[7] + tmap[i, 1] * x[8] + tmap[i, 2] * x[9]
            d = x[3 + i] - zs
            v = x[10 + i] - vs
            f = strut[k, i]
            if asym:
                axle = 0 if i < 2 else 17  # the front factors, or the rear ones
                if v > 0.0:
                    f += cs[i] * (sp[axle] - 1.0) * v
                else:
                    f += cs[i] * (sp[axle + 1] - 1.0) * v
            if digr:
                av = abs(v)
                if av > sp[2]:
                    excess = cs[i] * (1.0 - sp[3]) * (av - sp[2])
                    f -= excess if v > 0.0 else -excess
            if fric:
                f += sp[4] * bristle[i] / sp[5]
            if bump:
                e = d - sp[6]
                if e > 0.0:
                    f += sp[7] * sp[9] * (e / sp[9]) ** sp[8]
            strut[k, i] = f
            if lift:
                total = (tire_static[i] + kt[i] * (road[k, i] - x[3 + i])
                         + ct[i] * (road_rate[k, i] - x[10 + i]))
                if nx > 14:
                    total += x[14 + i]
                if total < 0.0:
                    wheel[k, i] -= total
        if k == n - 1:
            break
        if fric:
            # Dahl bristles over the step at the held rate: z' = v - |v| z / z_max, exactly.
            for i in range(4):
                vs = tmap[i, 0] * x[7] + tmap[i, 1] * x[8] + tmap[i, 2] * x[9]
                v = x[10 + i] - vs
                target = sp[5] if v > 0.0 else -sp[5]
                bristle[i] = target + (bristle[i] - target) * np.exp(-abs(v) * dt / sp[5])
        if guide:
            target = sp[15] if x[7] > 0.0 else -sp[15]
            guide_b = target + (guide_b - target) * np.exp(-abs(x[7]) * dt / sp[15])
            for i in range(4):
                v = x[10 + i]
                target = sp[16] if v > 0.0 else -sp[16]
                guide_w[i] = target + (guide_w[i] - target) * np.exp(-abs(v) * dt / sp[16])
        for i in range(4):
            w[i] = road[k, i]
            w[4 + i] = road[k + 1, i]
            w[8 + i] = forces[k, i] + strut[k, i]
            w[12 + i] = wheel[k, i]
            w[16 + i] = road_rate[k, i]
        w[20] = body[k]
        for r in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += phi[r, j] * x[j]
            for j in range(w.shape[0]):
                acc += gam[r, j] * w[j]
            new[r] = acc
        for r in range(nx):
            x[r] = new[r]
    return states, strut, wheel, body


def clean_inputs(trace: Trace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the trace's road, forces and speed with NaN samples filled (interpolated/0)."""
    def fill(values: np.ndarray, default: float) -> np.ndarray:
        values = np.array(values, dtype=float)
        flat = values.reshape(len(values), -1)
        idx = np.arange(len(values))
        for j in range(flat.shape[1]):
            good = np.isfinite(flat[:, j])
            if not good.any():
                flat[:, j] = default
            elif not good.all():
                flat[:, j] = np.interp(idx, idx[good], flat[good, j])
        return flat.reshape(values.shape)
    return fill(trace.road, 0.0), fill(trace.forces, 0.0), fill(trace.speed, 0.0)


def envelope_road(road: np.ndarray, speed: np.ndarray, dt: float,
                  envelope: tuple[float, float, float]) -> np.ndarray:
    """
    Return the road a tire of finite size feels: an elliptical cam envelope, then an average.

    ``envelope = (a, b, l)``: a rigid elliptical cam of half length ``a`` and half height ``b``
    (m) rests on the road (the effective height is the highest position of its lowest point,
    ``max_u z(s + u) - b (1 - sqrt(1 - (u / a)^2))`` over ``|u| <= a``), and its height is then
    averaged over a footprint of length ``l`` (m). Both are taken in distance (travelled
    distance from the recorded speed) on the samples' own spacing; ``a = 0`` or ``l = 0`` skips
    that part; samples at standstill keep their point value.
    """
    a, b, length = (float(v) for v in envelope)
    if a <= 0.0 and length <= 0.0:
        return road
    dist = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * dt)])
    if dist[-1] <= 0.0:
        return road
    step = max(float(np.median(np.abs(speed))) * dt, 1e-4)
    step = min(step, max(min(a if a > 0 else np.inf, length if length > 0 else np.inf), 1e-3)
               / 4.0)
    if a > 0.0:
        # The cam is resolved by at most CAM_POINTS steps either side: a long cam over a short
        # footprint would otherwise take thousands of passes over the whole road per replay.
        step = max(step, a / CAM_POINTS)
    grid = np.arange(dist[0] - 1.0, dist[-1] + 1.0 + step, step)
    out = np.empty_like(road)
    order = np.argsort(dist, kind='stable')
    if a > 0.0:
        reach = int(np.ceil(a / step))
        offsets = np.arange(-reach, reach + 1)
        u = np.clip(np.abs(offsets * step) / a, 0.0, 1.0)
        drop = b * (1.0 - np.sqrt(1.0 - u ** 2))
    m = int(round(length / step)) if length > 0.0 else 0
    for j in range(road.shape[1]):
        z = np.interp(grid, dist[order], road[order, j])
        if a > 0.0:
            padded = np.pad(z, reach, mode='edge')
            env = np.full(z.shape, -np.inf)
            for offset, d in zip(offsets, drop):
                begin = reach + offset
                np.maximum(env, padded[begin:begin + z.size] - d, out=env)
            z = env
        if m > 1:
            padded = np.pad(z, (m // 2, m - 1 - m // 2), mode='edge')
            cum = np.concatenate([[0.0], np.cumsum(padded)])
            z = (cum[m:] - cum[:-m]) / m
        out[:, j] = np.interp(dist, grid, z)
    still = np.abs(speed) <= 1e-6
    out[still] = road[still]
    return out


def actuator_forces(commands: np.ndarray, dt: float, gain: float,
                    lag: tuple[float, float]) -> np.ndarray:
    """
    Return the forces an actuator applies for recorded commands (N, 4).

    ``lag = (tau, delay)``: the commands delayed by ``delay`` (s, :func:`delay`), then a
    first-order lag of time constant ``tau`` (s), exact for commands held over each step
    (``f[k+1] = a f[k] + (1 - a) u[k]``, ``a = exp(-dt / tau)``, starting at the first
    command), then the factor ``gain``.
    """
    tau, late = (float(v) for v in lag)
    if late > 0.0:
        commands = delay(commands, dt, late)
    if tau > 0.0:
        a = float(np.exp(-dt / tau))
        commands = scipy.signal.lfilter([0.0, 1.0 - a], [1.0, -a], commands - commands[0],
                                        axis=0) + commands[0]
    return commands * gain if gain != 1.0 else commands


def lowpass(values: np.ndarray, rate_hz: float, cutoff: float, order: float,
            prototype: str = 'butterworth') -> np.ndarray:
    """Return the columns of ``values`` through a low-pass (-3 dB at ``cutoff``) at rest."""
    nyq = 0.5 * rate_hz
    cutoff = float(min(max(cutoff, 1e-3), 0.95 * nyq))
    if prototype == 'bessel':
        sos = scipy.signal.bessel(int(round(order)), cutoff, norm='mag', fs=rate_hz,
                                  output='sos')
    else:
        sos = scipy.signal.butter(int(round(order)), cutoff, fs=rate_hz, output='sos')
    zi = scipy.signal.sosfilt_zi(sos)
    init = zi[:, :, None] * values[0][None, None, :]
    out, _ = scipy.signal.sosfilt(sos, values, axis=0, zi=init)
    return out


def delay(values: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """Return the columns of ``values`` delayed by ``tau`` (s), holding the first value."""
    if tau <= 0.0:
        return values
    shift = tau / dt
    whole = int(np.floor(shift))
    frac = shift - whole
    padded = np.concatenate([np.repeat(values[:1], whole + 1, axis=0), values], axis=0)
    n = len(values)
    late = padded[1:n + 1]
    early = padded[0:n]
    return (1.0 - frac) * late + frac * early


def output_channels(trace: Trace) -> tuple[str, ...]:
    """
    Return the channels the plant predicts for a trace, in canonical order.

    The accelerometer and gyro channels of the trace's layout
    (:func:`~ride7dof_ros.core.sensors.default_channels`) and every displacement channel the
    trace holds.
    """
    known = layout_channels(trace.layout)
    default = default_channels(trace.layout)
    return tuple(c for c in known if c in default
                 or (c in trace.channels and channel_kind(c) == 'displacement'))


def _initial_state(trace: Trace, params: VehicleParams, eq: np.ndarray,
                   road: np.ndarray) -> np.ndarray:
    """Return the full car's initial coordinates (7) for a trace of any layout."""
    try:
        x0 = measured_initial_state(trace, params)
    except ParameterError as err:
        raise DiagnosisError(f'cannot start the model from the measured state of the trace '
                             f'at its first sample: {err}') from err
    if x0 is None:
        return eq @ road[0]
    return full_coordinates(params, x0)[0][:N_Q]


def simulate(trace: Trace, config: PlantConfig | None = None,
             layout: SensorLayout | None = None, return_states: bool = False,
             channels: Sequence[str] | None = None):
    """
    Return the sensor readings (N, C) of the model ``config`` on the inputs of ``trace``.

    The trace may be of any layout (``config.params`` must be of the same one): a reduced
    layout is simulated as the full car it is the exact restriction of
    (:meth:`~ride7dof_ros.core.vehicle.VehicleParams.full_car`), every full corner driven by
    its layout corner's road and force, and read at the layout's corners. Columns follow
    ``channels`` (by default :func:`output_channels`); displacement channels read from the
    first sample, plus ``config.drift`` times the time. The model starts at rest on the first
    road sample, or in the measured initial positions of a free response
    (``trace.meta['initial_state'] == 'measured'``). With ``return_states`` also return the
    full car's states (N, 14).

    Raises
    ------
    DiagnosisError
        For a trace without a usable sample interval, a vehicle of another layout, or a
        channel the layout does not have.
    """
    config = config if config is not None else PlantConfig()
    layout = layout if layout is not None else SensorLayout()
    params = config.params
    if params.layout != trace.layout:
        raise DiagnosisError(f'the recording is of layout {trace.layout}, the nominal vehicle '
                             f'of layout {params.layout}: give the vehicle of the recording')
    names = output_channels(trace) if channels is None else tuple(channels)
    known = layout_channels(trace.layout)
    unknown = [c for c in names if c not in known]
    if unknown:
        raise DiagnosisError(f'layout {trace.layout} has no sensor channel '
                             f'{", ".join(map(repr, unknown))}')
    n = len(trace.time)
    dt = trace.dt
    if not np.isfinite(dt) or dt <= 0.0:
        raise DiagnosisError(f'recording has no usable sample interval ({dt!r} s)')
    spec = params.layout_spec
    select = spec.corner_selection
    full = params.full_car()
    road, forces, speed = clean_inputs(trace)
    road, forces = road @ select.T, forces @ select.T
    road = envelope_road(road, speed, dt, config.envelope)
    forces = actuator_forces(forces, dt, config.actuator_gain, config.actuator_lag)
    relax = float(config.tire_relaxation)
    play = float(config.arb_play)
    a, b, phi, gam, eq, model = _matrices(full, float(config.tire_damping), relax,
                                          tuple(float(v) for v in config.arb), dt)
    ct = np.asarray(full.ct, dtype=float)
    if not is_maxwell(float(config.tire_damping), relax, dt):
        ct = ct + float(config.tire_damping)
    road_rate = np.zeros_like(road)
    road_rate[:-1] = np.diff(road, axis=0) / dt
    road_rate[-1] = road_rate[-2] if n > 1 else 0.0
    guide_body, guide_wheel, presliding = (float(v) for v in config.guide_friction)
    asym = tuple(float(v) for v in config.damper_asym)
    asym = asym * 2 if len(asym) == 2 else asym
    flags = np.array([any(v != 1.0 for v in asym), config.digressive is not None,
                      config.friction[0] > 0.0, config.bump_stop is not None, config.liftoff,
                      play > 0.0 and any(v > 0.0 for v in config.arb),
                      guide_body > 0.0 or guide_wheel > 0.0])
    sp = np.zeros(19)
    sp[10], sp[11] = config.arb
    sp[12] = play
    sp[0], sp[1], sp[17], sp[18] = asym
    if config.digressive is not None:
        sp[2], sp[3] = config.digressive
    sp[4], sp[5] = config.friction
    if config.bump_stop is not None:
        sp[6], sp[7], sp[8] = config.bump_stop
    sp[9] = BUMP_REF
    # The layout's body is one of `copies` alike in the full car: its guide force too. The
    # friction force is held over a step, so its pre-sliding stiffness F / z_max is kept below
    # m / dt^2 (else the held force would chatter): a shorter pre-sliding travel is ideal
    # Coulomb friction at this step.
    sp[13], sp[14] = spec.copies * guide_body, guide_wheel
    sp[15] = max(presliding, sp[13] * dt ** 2 / full.mass)
    sp[16] = max(presliding, sp[14] * dt ** 2 / float(np.min(full.unsprung_mass)))
    # Likewise the strut's, between the body and the lighter wheel (a rig's ideal Coulomb).
    sp[5] = max(sp[5], sp[4] * dt ** 2 / float(np.min(full.unsprung_mass)))
    x0 = np.zeros(a.shape[0])
    x0[:N_Q] = _initial_state(trace, params, eq, road)
    tire_static = model.static_loads()['tire_force']
    states, strut, wheel, body = _run(
        phi, gam, x0, np.ascontiguousarray(road), np.ascontiguousarray(forces),
        np.ascontiguousarray(road_rate), np.ascontiguousarray(model.corner_map), full.cs,
        full.kt, tire_static, ct, flags, sp, dt)
    # The readings at a sample feel the road rate of the step that ends there (the convention
    # of the core simulation, :func:`ride7dof_ros.core.simulation.road_rate`).
    inputs = np.hstack([road, forces + strut, wheel, sim_road_rate(road, dt), body[:, None]])
    # einsum, not a BLAS product: a multi-threaded dgemm on these tall, thin matrices costs
    # more in thread hand-over than it computes (4x slower per replay on a loaded machine).
    qdd = (np.einsum('nj,ij->ni', states, a[N_Q:2 * N_Q])
           + np.einsum('nj,ij->ni', inputs, b[N_Q:2 * N_Q]))
    states = states[:, :2 * N_Q]
    if config.imu_position != (0.0, 0.0, 0.0):
        layout = dataclasses.replace(layout, imu_position=tuple(config.imu_position))
    out = _readings(params, layout, states, qdd, names, trace.time, config.drift)
    if config.lowpass is not None:
        out = lowpass(out, 1.0 / dt, *config.lowpass)
    if config.delay > 0.0:
        out = delay(out, dt, config.delay)
    if return_states:
        return out, states
    return out


def _readings(params: VehicleParams, layout: SensorLayout, states: np.ndarray, qdd: np.ndarray,
              names: Sequence[str], time: np.ndarray, drift: float) -> np.ndarray:
    """Return the named channels of a layout from the full car's states and accelerations."""
    full = params.full_car()
    if params.layout == 'full' and tuple(names) == CHANNELS:
        return fast_sensor_outputs(full, layout, states, qdd)
    spec = params.layout_spec
    rep = spec.representatives
    out = np.empty((len(states), len(names)))
    accel = disp = None
    for i, name in enumerate(names):
        if name in IMU_CHANNELS:
            kind, column = 'imu', IMU_CHANNELS.index(name)
        else:
            kind, corner = name.rsplit('_', 1)
            j = spec.corners.index(corner)
            column = len(IMU_CHANNELS) + rep[j] + (len(FULL_CORNERS) if kind == 'unsprung' else 0)
        if kind in ('imu', 'sprung', 'unsprung'):
            if accel is None:
                accel = fast_sensor_outputs(full, full_sensor_layout(params, layout), states, qdd)
            out[:, i] = accel[:, column]
        else:
            if disp is None:
                disp = corner_displacements(params, states)
            values = disp[kind][:, j]
            out[:, i] = values - values[0] + drift * (time - time[0])
    return out


def predict(trace: Trace, config: PlantConfig | None = None,
            layout: SensorLayout | None = None) -> Trace:
    """Return the trace the model ``config`` predicts on the inputs of ``trace``."""
    names = output_channels(trace)
    out, states = simulate(trace, config, layout, return_states=True, channels=names)
    channels = {name: out[:, i] for i, name in enumerate(names)}
    if trace.layout != 'full':
        # The layout's own states: the full car's coordinates mean over each corner's members.
        sel = LAYOUTS[trace.layout].selection
        back = np.linalg.pinv(sel)
        states = np.hstack([states[:, :N_Q] @ back.T, states[:, N_Q:2 * N_Q] @ back.T])
    meta = dict(trace.meta)
    meta['predicted'] = True
    return Trace(time=trace.time, start_ns=trace.start_ns, channels=channels, road=trace.road,
                 speed=trace.speed, forces=trace.forces, states=states, meta=meta,
                 layout=trace.layout)


__all__ = ['BUMP_REF', 'CAM_POINTS', 'N_IN', 'PlantConfig', 'actuator_forces', 'clean_inputs',
           'delay', 'envelope_road', 'lowpass', 'output_channels',
           'predict', 'simulate']
