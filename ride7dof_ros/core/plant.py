# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The ride model with effects, in batch and one sample at a time.

The model is a :class:`~ride7dof_ros.core.effects.PlantConfig`. One implementation for the
diagnosis (which fits it, :mod:`ride7dof_ros.diagnosis.plant`), ``ride7dof simulate --model``
and the node: :func:`simulate` runs whole sampled inputs,
:class:`EffectStepper` the same model a sample at a time, through the same compiled force and
step functions, and gives the same samples (to round-off, ``test/test_effect_model.py``).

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
  dynamic tire force would turn negative (a tire cannot pull); guide friction of a rig's
  plates against the ground frame (Dahl, as the strut's).

Road pre-filter: tire enveloping, an elliptical cam envelope of the road followed by a footprint
average, in distance (the recorded speed maps time to distance; no speed, no filter). It looks
ahead of the contact point, so the stepper refuses it
(:func:`~ride7dof_ros.core.effects.realtime_problem`).

Actuator side, before the model: a pure delay, a first-order lag and a gain on the commands.
Sensor side, after it: IMU position (:class:`SensorLayout`), drift of the displacement channels,
a Butterworth or Bessel low-pass of the acquisition chain (every channel, causal, initial
conditions at rest on the first reading) and a delay by a fractional number of samples (linear
interpolation, the first value held before the start).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import numba
import numpy as np
import scipy.signal

from ride7dof_ros.core.effects import BUMP_REF, PlantConfig, realtime_problem
from ride7dof_ros.core.layout import FULL_CORNERS
from ride7dof_ros.core.model import N_Q, DiscreteModel, RideModel
from ride7dof_ros.core.sensors import (
    CHANNELS,
    IMU_CHANNELS,
    SensorLayout,
    corner_displacements,
    default_channels,
    fast_sensor_outputs,
    full_sensor_layout,
    layout_channels,
    readings_kernel,
)
from ride7dof_ros.core.simulation import road_rate as sim_road_rate
from ride7dof_ros.core.timebase import check_rate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError

#: Steps either side of the centre that resolve the enveloping cam (its half length / step).
CAM_POINTS = 64
#: Inputs of the linear part: road (4), strut forces (4), wheel forces (4), road rate (4) and
#: a heave force on the body.
N_IN = 17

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
def _run_into(phi, gam, x, road, forces, road_rate, tmap, cs, kt, tire_static, ct, flags, sp,
              dt, mem, states, strut, wheel, body):  # pragma: no cover - jitted
    """
    Step the model over the samples of ``road``: the one loop of batch runs and the stepper.

    ``x`` (in and out) is the state at the first sample, then at the last; ``mem`` (in and
    out) the friction states (strut bristles 0-3, guide bristles of the wheels 4-7 and the
    body 8). Per sample ``k`` it writes ``states[k]`` and the nonlinear forces held over the
    step from it, ``strut[k]``, ``wheel[k]`` and ``body[k]``, from the state and the road rate
    ``road_rate[k]`` (the lift-off check of a damped tire uses it), then steps on.
    """
    n = road.shape[0]
    nx = x.shape[0]
    w = np.zeros(gam.shape[1])
    new = np.zeros(nx)
    bristle = mem[0:4]
    guide_w = mem[4:8]
    guide_b = mem[8]
    asym, digr, fric, bump, lift = flags[0], flags[1], flags[2], flags[3], flags[4]
    bar, guide = flags[5], flags[6]
    defl = np.zeros(4)
    for k in range(n):
        states[k] = x
        for i in range(4):
            strut[k, i] = 0.0
            wheel[k, i] = 0.0
        body[k] = 0.0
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
    mem[8] = guide_b


@numba.njit(cache=True)
def _run(phi, gam, x0, road, forces, road_rate, tmap, cs, kt, tire_static, ct,
         flags, sp, dt):  # pragma: no cover - jitted
    """Return the states and the nonlinear forces of a whole run from rest (friction 0)."""
    n = road.shape[0]
    nx = x0.shape[0]
    states = np.empty((n, nx))
    strut = np.empty((n, 4))
    wheel = np.empty((n, 4))
    body = np.empty(n)
    x = x0.copy()
    _run_into(phi, gam, x, road, forces, road_rate, tmap, cs, kt, tire_static, ct, flags, sp,
              dt, np.zeros(9), states, strut, wheel, body)
    return states, strut, wheel, body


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


def lowpass_sos(rate_hz: float, cutoff: float, order: float,
                prototype: str = 'butterworth') -> np.ndarray:
    """
    Return the second-order sections of the acquisition low-pass (-3 dB at ``cutoff``).

    Designed once per filter (a fit runs the same filter often); each call gets its own copy.
    """
    nyq = 0.5 * rate_hz
    return _sos(float(rate_hz), float(min(max(cutoff, 1e-3), 0.95 * nyq)), int(round(order)),
                prototype).copy()


@functools.lru_cache(maxsize=256)
def _sos(rate_hz: float, cutoff: float, order: int, prototype: str) -> np.ndarray:
    if prototype == 'bessel':
        sos = scipy.signal.bessel(order, cutoff, norm='mag', fs=rate_hz, output='sos')
    else:
        sos = scipy.signal.butter(order, cutoff, fs=rate_hz, output='sos')
    return sos


def lowpass(values: np.ndarray, rate_hz: float, cutoff: float, order: float,
            prototype: str = 'butterworth') -> np.ndarray:
    """Return the columns of ``values`` through a low-pass (-3 dB at ``cutoff``) at rest."""
    sos = lowpass_sos(rate_hz, cutoff, order, prototype)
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


@dataclasses.dataclass(frozen=True)
class _Prepared:
    """The arrays of a config at a step, shared by :func:`simulate` and the stepper."""

    a: np.ndarray
    b: np.ndarray
    phi: np.ndarray
    gam: np.ndarray
    eq: np.ndarray
    model: RideModel
    full: VehicleParams
    ct: np.ndarray
    flags: np.ndarray
    sp: np.ndarray
    tire_static: np.ndarray
    tmap: np.ndarray


def _prepare(config: PlantConfig, dt: float) -> _Prepared:
    """Return the matrices and the packed effect parameters of ``config`` at step ``dt``."""
    params = config.params
    spec = params.layout_spec
    full = params.full_car()
    relax = float(config.tire_relaxation)
    play = float(config.arb_play)
    a, b, phi, gam, eq, model = _matrices(full, float(config.tire_damping), relax,
                                          tuple(float(v) for v in config.arb), dt)
    ct = np.asarray(full.ct, dtype=float)
    if not is_maxwell(float(config.tire_damping), relax, dt):
        ct = ct + float(config.tire_damping)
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
    return _Prepared(a, b, phi, gam, eq, model, full, ct, flags, sp,
                     np.ascontiguousarray(model.static_loads()['tire_force'], dtype=float),
                     np.ascontiguousarray(model.corner_map))


def _check_channels(params: VehicleParams, channels: Sequence[str] | None) -> tuple[str, ...]:
    """Return the channels to read (the layout's default ones by default), checked."""
    names = default_channels(params.layout) if channels is None else tuple(channels)
    known = layout_channels(params.layout)
    unknown = [c for c in names if c not in known]
    if unknown:
        raise ParameterError(f'layout {params.layout} has no sensor channel '
                             f'{", ".join(map(repr, unknown))}')
    return names


def simulate(config: PlantConfig, dt: float, road: np.ndarray, forces: np.ndarray,
             speed: np.ndarray | None = None, *, x0: np.ndarray | None = None,
             layout: SensorLayout | None = None, channels: Sequence[str] | None = None,
             time: np.ndarray | None = None, return_states: bool = False):
    """
    Return the sensor readings (N, C) of the model ``config`` on sampled inputs.

    Parameters
    ----------
    config : PlantConfig
        The model with effects (its vehicle of any layout).
    dt : float
        Sample interval (s).
    road, forces : ndarray, shape (N, n_corners)
        Road heights (m, linear between samples) and actuator force commands (N, held) at the
        layout's corners, finite.
    speed : ndarray, shape (N,), optional
        Forward speed (m/s), for the tire enveloping only (zero by default).
    x0 : ndarray, shape (7,), optional
        The full car's initial coordinates (at rest); by default the static equilibrium on
        the first (enveloped) road heights.
    layout : SensorLayout, optional
        Sensor positions (``config.imu_position`` replaces the IMU's when not zero).
    channels : sequence of str, optional
        The channels read (by default the layout's default ones).
    time : ndarray, shape (N,), optional
        Sample times (s) for the drift (``k dt`` by default).
    return_states : bool
        Also return the full car's states (N, 14).

    A reduced layout is simulated as the full car it is the exact restriction of
    (:meth:`~ride7dof_ros.core.vehicle.VehicleParams.full_car`), every full corner driven by
    its layout corner's road and force, and read at the layout's corners. Displacement
    channels read from the first sample, plus ``config.drift`` times the time.

    Raises
    ------
    ParameterError
        For a bad step or input shape, or a channel the layout does not have.
    """
    layout = layout if layout is not None else SensorLayout()
    params = config.params
    names = _check_channels(params, channels)
    if not np.isfinite(dt) or dt <= 0.0:
        raise ParameterError(f'the sample interval must be a positive number, got {dt!r} s')
    spec = params.layout_spec
    road = np.asarray(road, dtype=float)
    forces = np.asarray(forces, dtype=float)
    n = len(road)
    for name, values in (('road', road), ('forces', forces)):
        if values.ndim != 2 or values.shape != (n, spec.n_corners):
            raise ParameterError(f'{name} has shape {values.shape}; layout {params.layout} '
                                 f'needs ({n}, {spec.n_corners})')
    speed = np.zeros(n) if speed is None else np.asarray(speed, dtype=float)
    time = np.arange(n) * dt if time is None else np.asarray(time, dtype=float)
    select = spec.corner_selection
    road, forces = road @ select.T, forces @ select.T
    road = envelope_road(road, speed, dt, config.envelope)
    forces = actuator_forces(forces, dt, config.actuator_gain, config.actuator_lag)
    prep = _prepare(config, dt)
    road_rate = np.zeros_like(road)
    road_rate[:-1] = np.diff(road, axis=0) / dt
    road_rate[-1] = road_rate[-2] if n > 1 else 0.0
    x_start = np.zeros(prep.a.shape[0])
    x_start[:N_Q] = prep.eq @ road[0] if x0 is None else np.asarray(x0, dtype=float)[:N_Q]
    states, strut, wheel, body = _run(
        prep.phi, prep.gam, x_start, np.ascontiguousarray(road), np.ascontiguousarray(forces),
        np.ascontiguousarray(road_rate), prep.tmap, prep.full.cs, prep.full.kt,
        prep.tire_static, prep.ct, prep.flags, prep.sp, dt)
    # The readings at a sample feel the road rate of the step that ends there (the convention
    # of the core simulation, :func:`ride7dof_ros.core.simulation.road_rate`).
    inputs = np.hstack([road, forces + strut, wheel, sim_road_rate(road, dt), body[:, None]])
    # einsum, not a BLAS product: a multi-threaded dgemm on these tall, thin matrices costs
    # more in thread hand-over than it computes (4x slower per replay on a loaded machine).
    qdd = (np.einsum('nj,ij->ni', states, prep.a[N_Q:2 * N_Q])
           + np.einsum('nj,ij->ni', inputs, prep.b[N_Q:2 * N_Q]))
    states = states[:, :2 * N_Q]
    if config.imu_position != (0.0, 0.0, 0.0):
        layout = dataclasses.replace(layout, imu_position=tuple(config.imu_position))
    out = readings(params, layout, states, qdd, names, time, config.drift)
    if config.lowpass is not None:
        out = lowpass(out, 1.0 / dt, *config.lowpass)
    if config.delay > 0.0:
        out = delay(out, dt, config.delay)
    if return_states:
        return out, states
    return out


def readings(params: VehicleParams, layout: SensorLayout, states: np.ndarray, qdd: np.ndarray,
             names: Sequence[str], time: np.ndarray, drift: float,
             origin: np.ndarray | None = None) -> np.ndarray:
    """
    Return the named channels of a layout from the full car's states and accelerations.

    Displacement channels read from ``origin`` (the full car's states at the first sample;
    by default ``states[0]``) plus ``drift`` times ``time - time[0]`` (``time`` the samples'
    times from the first sample's when ``origin`` is given).
    """
    full = params.full_car()
    if params.layout == 'full' and tuple(names) == CHANNELS:
        return fast_sensor_outputs(full, layout, states, qdd)
    spec = params.layout_spec
    rep = spec.representatives
    out = np.empty((len(states), len(names)))
    accel = disp = disp0 = None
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
                if origin is not None:
                    disp0 = corner_displacements(params, np.asarray(origin)[None, :])
            values = disp[kind][:, j]
            if origin is None:
                out[:, i] = values - values[0] + drift * (time - time[0])
            else:
                out[:, i] = values - disp0[kind][0, j] + drift * time
    return out


@numba.njit(cache=True)
def _stepper_step(phi, gam, qa, qb, x, road, forces, rate, tmap, cs, kt, tire_static, ct,
                  flags, sp, dt, mem, states, strut, wheel, body, inp,
                  qdd):  # pragma: no cover - jitted
    """
    One step of :class:`EffectStepper` (``road`` rows 0-1: or only row 0 at the start).

    ``road`` and ``forces`` rows: the current and the next sample's road heights and applied
    forces. The step's road rate is known once the next road height is: it is the rate of
    the step (the batch's too) and, at the new sample, the rate of the step that ended there.
    Then the accelerations at the new sample, into ``qdd``.
    """
    n = road.shape[0]
    if n == 2:
        for i in range(4):
            rate[0, i] = (road[1, i] - road[0, i]) / dt
            rate[1, i] = rate[0, i]
    _run_into(phi, gam, x, road, forces, rate, tmap, cs, kt, tire_static, ct, flags, sp, dt,
              mem, states, strut, wheel, body)
    last = n - 1
    for i in range(4):
        inp[i] = road[last, i]
        inp[4 + i] = forces[last, i] + strut[last, i]
        inp[8 + i] = wheel[last, i]
        inp[12 + i] = rate[last, i]
    inp[16] = body[last]
    nx = x.shape[0]
    for r in range(qdd.shape[0]):
        acc = 0.0
        for j in range(nx):
            acc += qa[r, j] * x[j]
        for j in range(inp.shape[0]):
            acc += qb[r, j] * inp[j]
        qdd[r] = acc
    if n == 2:
        for i in range(4):
            road[0, i] = road[1, i]
            forces[0, i] = forces[1, i]


@numba.njit(cache=True)
def _stepper_sample(phi, gam, qa, qb, x, road, forces, rate, tmap, cs, kt, tire_static, ct,
                    flags, sp, dt, mem, states, strut, wheel, body, inp, qdd, fast, g, imu,
                    sprung, raw, sos, zi, ring, count, whole, frac, out, filt,
                    late):  # pragma: no cover - jitted
    """
    :func:`_stepper_step`, then (``fast``: the full car's default channels) its readings.

    The readings by :func:`~ride7dof_ros.core.sensors.readings_kernel` into ``raw``, then
    through the acquisition chain (:func:`_chain`) into ``out``: one call per step.
    """
    _stepper_step(phi, gam, qa, qb, x, road, forces, rate, tmap, cs, kt, tire_static, ct,
                  flags, sp, dt, mem, states, strut, wheel, body, inp, qdd)
    if fast:
        reading = readings_kernel(states[road.shape[0] - 1:, :14], qdd.reshape(1, qdd.shape[0]),
                                  g, imu, sprung)
        for c in range(raw.shape[0]):
            raw[c] = reading[0, c]
        _chain(raw, sos, zi, ring, count, whole, frac, out, filt, late)


@numba.njit(cache=True)
def _actuator_step(cmd, ring, count, whole, frac, late, lag, lagged, prev, first_cmd, gain,
                   out, first):  # pragma: no cover - jitted
    """Write into ``out`` the force applied for the command ``cmd`` (delay, lag, gain)."""
    size = ring.shape[0]
    if late:
        slot = count % size
        for i in range(4):
            if first:
                for j in range(size):
                    ring[j, i] = cmd[i]
            ring[slot, i] = cmd[i]
        a = max(count - whole, 0) % size
        b = max(count - whole - 1, 0) % size
        for i in range(4):
            out[i] = (1.0 - frac) * ring[a, i] + frac * ring[b, i]
    else:
        for i in range(4):
            out[i] = cmd[i]
    if lag > 0.0:
        for i in range(4):
            delayed = out[i]
            if first:
                first_cmd[i] = delayed
                lagged[i] = 0.0
            else:
                # y[k] = a y[k-1] + (1 - a) (u[k-1] - u[0]): the last delayed command.
                lagged[i] = lag * lagged[i] + (1.0 - lag) * (prev[i] - first_cmd[i])
            prev[i] = delayed
            out[i] = lagged[i] + first_cmd[i]
    if gain != 1.0:
        for i in range(4):
            out[i] *= gain


@numba.njit(cache=True)
def _chain(raw, sos, zi, ring, count, whole, frac, out, filt, late):  # pragma: no cover
    """Run one sample through the acquisition chain: low-pass (state ``zi``), delay ring."""
    nc = raw.shape[0]
    if filt:
        if count == 0:
            # At rest on the first reading: zi holds the unit steady state per section.
            for c in range(nc):
                for s in range(sos.shape[0]):
                    zi[s, 2 + 2 * c] = zi[s, 0] * raw[c]
                    zi[s, 3 + 2 * c] = zi[s, 1] * raw[c]
        for c in range(nc):
            cur = raw[c]
            for s in range(sos.shape[0]):
                z0, z1 = zi[s, 2 + 2 * c], zi[s, 3 + 2 * c]
                new = sos[s, 0] * cur + z0
                zi[s, 2 + 2 * c] = sos[s, 1] * cur - sos[s, 4] * new + z1
                zi[s, 3 + 2 * c] = sos[s, 2] * cur - sos[s, 5] * new
                cur = new
            out[c] = cur
    else:
        for c in range(nc):
            out[c] = raw[c]
    if late:
        size = ring.shape[0]
        slot = count % size
        for c in range(nc):
            ring[slot, c] = out[c]
        # out[k] = (1 - frac) v[k - whole] + frac v[k - whole - 1], v[j < 0] = v[0].
        a = max(count - whole, 0) % size
        b = max(count - whole - 1, 0) % size
        for c in range(nc):
            out[c] = (1.0 - frac) * ring[a, c] + frac * ring[b, c]


class EffectStepper:
    """
    The model with effects advanced one fixed step at a time, for a real-time loop.

    The same model and the same compiled force and step code as :func:`simulate`: fed the same
    inputs, :attr:`x` and :meth:`outputs` at every sample equal the batch run's (to round-off),
    with one exception: with tire lift-off *and* a tire damping, the readings at a sample take
    the road rate of the step that ended there (the batch's lift-off check takes the step that
    starts there, which a real-time loop does not know yet); the states are the same.

    Parameters
    ----------
    config : PlantConfig
        The model with effects (any layout); a model that cannot run causally
        (:func:`~ride7dof_ros.core.effects.realtime_problem`) is refused.
    rate_hz : float
        Step rate (Hz).
    layout : SensorLayout, optional
        Sensor positions and channels (by default the layout's default channels);
        ``config.imu_position`` replaces the IMU's when not zero.
    road0, forces0 : ndarray, shape (n_corners,), optional
        Road heights (m) and actuator force commands (N) at the first sample; the model
        starts at rest on the road.

    Attributes
    ----------
    x : ndarray
        The full car's state (14, plus 4 Maxwell tire forces), current sample.
    channels : tuple of str
        The channels of :meth:`outputs`, in order.
    sample : int
        Index of the current sample (0 at the start and after :meth:`reset`).
    """

    def __init__(self, config: PlantConfig, rate_hz: float, layout: SensorLayout | None = None,
                 road0: np.ndarray | None = None, forces0: np.ndarray | None = None) -> None:
        problem = realtime_problem(config)
        if problem is not None:
            raise ParameterError(f'the model cannot run in real time: {problem}')
        self.config = config
        self.params = config.params
        self.dt = 1.0 / check_rate(rate_hz)
        layout = layout if layout is not None else SensorLayout()
        if config.imu_position != (0.0, 0.0, 0.0):
            layout = dataclasses.replace(layout, imu_position=tuple(config.imu_position))
        self.layout = layout
        self.channels = layout.channel_names(self.params.layout)
        spec = self.params.layout_spec
        self._nc = spec.n_corners
        self._select = None if self.params.layout == 'full' else np.ascontiguousarray(
            spec.corner_selection)
        prep = _prepare(config, self.dt)
        self._prep = prep
        self._qa = np.ascontiguousarray(prep.a[N_Q:2 * N_Q])
        self._qb = np.ascontiguousarray(prep.b[N_Q:2 * N_Q])
        self._cs = np.ascontiguousarray(prep.full.cs, dtype=float)
        self._kt = np.ascontiguousarray(prep.full.kt, dtype=float)
        self._ct = np.ascontiguousarray(prep.ct, dtype=float)
        nx = prep.a.shape[0]
        self.x = np.zeros(nx)
        # Rows: the current and the next sample (the kernel's window of a step); views of the
        # rows by name.
        self._road2 = np.zeros((2, 4))
        self._force2 = np.zeros((2, 4))
        self._road, self._road_next = self._road2[0], self._road2[1]
        self._force, self._force_next = self._force2[0], self._force2[1]
        self._rate2 = np.zeros((2, 4))
        self._mem = np.zeros(9)
        self._states2 = np.zeros((2, nx))
        self._strut2 = np.zeros((2, 4))
        self._wheel2 = np.zeros((2, 4))
        self._body2 = np.zeros(2)
        self._inp = np.zeros(N_IN)
        self._qdd = np.zeros(N_Q)
        nch = len(self.channels)
        self._raw = np.zeros(nch)
        self._out = np.zeros(nch)
        # Actuator chain: gain, first-order lag after a pure delay.
        tau, late = (float(v) for v in config.actuator_lag)
        self._gain = float(config.actuator_gain)
        self._lag = float(np.exp(-self.dt / tau)) if tau > 0.0 else 0.0
        shift = late / self.dt if late > 0.0 else 0.0
        self._cmd_whole = int(np.floor(shift))
        self._cmd_frac = shift - self._cmd_whole
        self._cmd_late = late > 0.0
        self._cmd_ring = np.zeros((self._cmd_whole + 2, 4))
        self._cmd = np.zeros(4)
        self._cmd_first = np.zeros(4)
        self._lagged = np.zeros(4)
        self._prev_cmd = np.zeros(4)
        self._cmd_count = 0
        self._road_in = np.zeros(self._nc)
        self._plain_actuator = not self._cmd_late and tau <= 0.0 and self._gain == 1.0
        # Sensor chain: low-pass sections with the unit steady state in columns 0-1 and each
        # channel's two states after them; the delay's ring of filtered readings.
        if config.lowpass is not None:
            sos = lowpass_sos(1.0 / self.dt, *config.lowpass)
            self._sos = np.ascontiguousarray(sos)
            self._zi = np.zeros((len(sos), 2 + 2 * nch))
            self._zi[:, :2] = scipy.signal.sosfilt_zi(sos)
        else:
            self._sos = np.zeros((1, 6))
            self._zi = np.zeros((1, 2 + 2 * nch))
        if config.delay > 0.0:
            shift = config.delay / self.dt
            self._whole = int(np.floor(shift))
            self._frac = shift - self._whole
        else:
            self._whole, self._frac = 0, 0.0
        self._ring = np.zeros((self._whole + 2, nch))
        self._fast = None
        if self.params.layout == 'full' and self.channels == CHANNELS:
            self._fast = (float(self.params.gravity),
                          np.asarray(layout.imu_position, dtype=float),
                          np.ascontiguousarray(layout.sprung_array(self.params), dtype=float))
        self._no_imu, self._no_sprung = np.zeros(3), np.zeros((4, 3))
        self._filt, self._late = config.lowpass is not None, config.delay > 0.0
        self._origin = np.zeros(2 * N_Q)
        self._start(np.zeros(self._nc) if road0 is None else road0,
                    np.zeros(self._nc) if forces0 is None else forces0)

    # -- inputs ----------------------------------------------------------------------------

    def _full(self, values: np.ndarray, out: np.ndarray) -> None:
        """Write a layout's corner values onto the full car's four corners."""
        values = np.asarray(values, dtype=float)
        if values.shape != (self._nc,):
            raise ParameterError(f'an input has shape {values.shape}; layout '
                                 f'{self.params.layout} needs ({self._nc},)')
        if self._select is None:
            out[:] = values
        else:
            np.dot(self._select, values, out=out)

    def _applied(self, first: bool) -> None:
        """Write into ``_force_next`` the force applied for the command in ``_cmd``."""
        if self._plain_actuator:
            self._force_next[:] = self._cmd
            return
        self._cmd_count = 0 if first else self._cmd_count + 1
        _actuator_step(self._cmd, self._cmd_ring, self._cmd_count, self._cmd_whole,
                       self._cmd_frac, self._cmd_late, self._lag, self._lagged, self._prev_cmd,
                       self._cmd_first, self._gain, self._force_next, first)

    def _start(self, road0: np.ndarray, forces0: np.ndarray) -> None:
        """Start at rest on ``road0`` under the commands ``forces0`` (sample 0)."""
        self._full(road0, self._road)
        self._road_in[:] = road0
        self._full(forces0, self._cmd)
        self.sample = 0
        self._mem[:] = 0.0
        self._rate2[:] = 0.0
        self.x[:] = 0.0
        self.x[:N_Q] = self._prep.eq @ self._road
        self._origin[:] = self.x[:2 * N_Q]
        self._applied(first=True)
        self._force[:] = self._force_next
        self._kernel(1)

    def _kernel(self, rows: int) -> None:
        """Run the kernel on the first ``rows`` rows (1 at the start, 2 for a step), read."""
        p = self._prep
        fast = self._fast is not None
        g, imu, sprung = self._fast if fast else (0.0, self._no_imu, self._no_sprung)
        _stepper_sample(p.phi, p.gam, self._qa, self._qb, self.x, self._road2[:rows],
                        self._force2[:rows], self._rate2[:rows], p.tmap, self._cs, self._kt,
                        p.tire_static, self._ct, p.flags, p.sp, self.dt, self._mem,
                        self._states2[:rows], self._strut2[:rows], self._wheel2[:rows],
                        self._body2[:rows], self._inp, self._qdd, fast, g, imu, sprung,
                        self._raw, self._sos, self._zi, self._ring, self.sample, self._whole,
                        self._frac, self._out, self._filt, self._late)
        if not fast:
            self._read()

    def _read(self) -> None:
        """Read the sensors at the current sample (any layout), through the chain."""
        self._raw[:] = readings(self.params, self.layout, self.x[None, :2 * N_Q],
                                self._qdd[None, :], self.channels,
                                np.array([self.sample * self.dt]), self.config.drift,
                                origin=self._origin)[0]
        _chain(self._raw, self._sos, self._zi, self._ring, self.sample, self._whole,
               self._frac, self._out, self._filt, self._late)

    # -- the loop --------------------------------------------------------------------------

    def step(self, road_next: np.ndarray, forces_next: np.ndarray | None = None) -> None:
        """
        Advance one step, to the next sample, and read the sensors there.

        Over the step the actuator force in force at the current sample is held and the road
        moves linearly from the current heights to ``road_next``; ``road_next`` and
        ``forces_next`` (force commands, by default the current ones) are the inputs at the
        new sample (layout corners), as in :func:`simulate`.
        """
        self._full(road_next, self._road_next)
        self._road_in[:] = road_next
        if forces_next is not None:
            self._full(forces_next, self._cmd)
        self._applied(first=False)
        self.sample += 1
        self._kernel(2)

    def outputs(self) -> np.ndarray:
        """Return the readings of :attr:`channels` at the current sample (read-only view)."""
        view = self._out.view()
        view.flags.writeable = False
        return view

    def accelerations(self) -> np.ndarray:
        """Return the full car's coordinate accelerations at the current sample (7,)."""
        return self._qdd.copy()

    @property
    def road(self) -> np.ndarray:
        """The full car's road heights at the current sample (m)."""
        return self._road.copy()

    @property
    def forces(self) -> np.ndarray:
        """The full car's applied actuator forces at the current sample (N)."""
        return self._force.copy()

    def reset(self) -> None:
        """
        Start again at rest on the current road with no force.

        Every state starts over as at construction: friction bristles, filters, delays, the
        displacement origin and :attr:`sample`.
        """
        self._start(self._road_in.copy(), np.zeros(self._nc))


__all__ = ['BUMP_REF', 'CAM_POINTS', 'EffectStepper', 'MAXWELL_MIN_STEPS', 'N_IN',
           'PlantConfig', 'actuator_forces', 'delay', 'envelope_road', 'is_maxwell', 'lowpass',
           'lowpass_sos', 'readings', 'simulate']
