# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A second test vehicle on an independent physics engine: a multibody car in MuJoCo.

The car is a MuJoCo model built from :class:`~ride7dof_ros.core.vehicle.VehicleParams`: a free
sprung body (6 DOF, its inertia about its CG), four wheels on prismatic suspension joints along
the body's z axis with MuJoCo's joint springs (``stiffness``, ``springref`` set so the static
equilibrium is the built geometry) and dampers, and each wheel a sphere of finite radius
(:data:`WHEEL_RADIUS`) touching its own road plate through MuJoCo's compliant frictionless
contact (``condim 1``), which is the tire: ``solref = (-stiffness, -damping)`` with a constant
impedance (``solimp``) makes the contact force linear in the penetration, and the stiffness is
scaled by MuJoCo's own approximation of the contact's inverse inertia so that it equals ``K_t``
in N/m. So the engine, not our equations, gives the multibody dynamics with large-angle
kinematics (strut axes tilting with the body, the wheels' horizontal motion, gyroscopic
coupling, the body free in surge, sway and yaw), the unilateral contact (a tire that unloads
leaves the road), the contact compliance and damping, and the sensors (MuJoCo's accelerometer
and gyro sites read specific force including gravity and angular rate in their own frames).

Why road plates and not one shared road surface: the nominal tire rate (23 kN/m) deflects
0.18 m under the static load, more than the paper's 0.075 m bump is high. A penetration-based
contact of a wheel with one road surface then also touches the ground beside a bump (and a
height field, made of narrow prisms, gives one contact per prism: 10 to 50 contacts, with sideways
normals once the sphere is buried), so the total force would not be the tire's linear law. Each
wheel therefore has its own road plate, a body on a vertical slide joint whose height and vertical
velocity are set at every step to the road under the wheel's actual horizontal position (the
engine's kinematics move it), as a four-post rig moves its posts; the plate's velocity enters the
contact damping. The road under a plate is the surveyed point road joined linearly between
samples, as INTERFACE.md defines it; with ``tire_enveloping`` it is the road seen through the
tire's cams.

Effects MuJoCo has no native form for are forces added in a passive-force callback
(``mjcb_passive``, evaluated at every Runge-Kutta stage) on the suspension joints, with forms of
their own where the catalogue leaves room (:data:`ENGINE_FORMS`); the native ones change the
model (masses, inertias, springs, dampers, tire stiffness and contact damping, the IMU site, an
engine body on mounts, a body shell on an elastic mode). The sensor chain effects act on the
signals, sampled on the internal grid. The callback is MuJoCo's process-wide one: run
emulations in parallel processes, not threads.

The car's MJCF and compiled model are :mod:`ride7dof_ros.emulator.mujoco_model`'s, the effect
forces :mod:`ride7dof_ros.emulator.mujoco_forces`' and the road under the plates
:mod:`ride7dof_ros.emulator.mujoco_road`'s; this module runs the car through a scenario.

This module must not use the model it tests (``.importlinter``): nothing here comes from
:mod:`ride7dof_ros.core.model` or :mod:`ride7dof_ros.core.simulation`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.signal

from ride7dof_ros.core.scenario import Scenario
from ride7dof_ros.core.sensors import CHANNELS, IMU_CHANNELS, SensorNoise
from ride7dof_ros.core.timebase import check_rate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator.effects import EFFECTS, Effect, as_effects, true_params
from ride7dof_ros.emulator.mujoco_forces import SOLID, Forces
from ride7dof_ros.emulator.mujoco_model import (
    CONTACT_IMPEDANCE,
    CORNERS,
    WHEEL_RADIUS,
    Car,
    build_car,
    joint_address,
)
from ride7dof_ros.emulator.mujoco_road import Road
from ride7dof_ros.emulator.testvehicle import DEFAULT_NOISE
from ride7dof_ros.errors import ParameterError, ScenarioError, missing_extra

try:  # the optional 'mujoco' extra; labels imports this module for the mujoco engine only
    import mujoco
except ModuleNotFoundError as err:
    raise missing_extra('mujoco', 'mujoco', 'the mujoco engine') from err

#: Internal steps per recording sample without stiff effects (MuJoCo's RK4 at 2 kHz for 1 kHz).
NOMINAL_SUBSTEPS = 1
#: Least internal rate the sensor chain effects are computed at (Hz), for the analog chain they
#: stand for; a low-pass gets at least four times its cutoff.
SENSOR_CHAIN_RATE_HZ = 2000.0
#: Highest internal rate a stiff effect may ask for (Hz).
MAX_INTERNAL_RATE_HZ = 100000.0

#: How this emulator realises each effect it supports (the forms differ from the first test
#: vehicle's where the catalogue's words leave room).
ENGINE_FORMS: dict[str, str] = {
    'damper_asymmetry': 'piecewise-linear damper force on the suspension joint (passive '
                        'callback): rebound and compression rates per axle',
    'damper_digressive': 'smooth blow-off: F = c knee (ratio u + (1 - ratio) tanh u), '
                         'u = v / knee (nominal slope below the knee, ratio * nominal above)',
    'strut_friction': 'elasto-plastic (Dahl-limit) strut friction: a bristle of stiffness '
                      'force/presliding, clipped at the Stribeck limit '
                      'force (1 + (breakaway - 1) exp(-(v/width)^2)), updated every step',
    'bump_stop': 'quadratic jounce and rebound bumpers beyond their clearances, going solid '
                 '(1 MN/m more) after the stroke, as forces on the suspension joint',
    'tire_liftoff': 'MuJoCo contact, unilateral in every run; with this effect the tire load '
                    'also cannot fall below min_force and fades to it over softness * kt '
                    '(softplus of kt times the signed penetration, so that a wheel above its '
                    'road carries min_force alone; added on the wheel)',
    'tire_enveloping': 'tandem elliptical cams: the road plate under each wheel follows the mean '
                       'of two cams spacing apart, each |u/a|^c + (w/b)^c = 1 swept over the '
                       'road, at the wheel position the engine gives',
    'tire_damping': 'MuJoCo contact damping (Kelvin-Voigt, in parallel with the tire spring, '
                    'rate damping; the series stiffness of the catalogue form is not used); '
                    'the unilateral contact gives no force where the damper would pull (a '
                    'native lift-off of the load, labelled as such), and a sample at a kink '
                    'of the road reads the slope before it, as the core model does',
    'anti_roll_bar': 'torsion bar on the left-right travel difference with a hard backlash of '
                     '+-play (no force inside it)',
    'imu_offset': 'the IMU site of the MuJoCo body moved to (x, y, z)',
    'sensor_lowpass': 'Butterworth low-pass of the given order and -3 dB cutoff on every '
                      'channel, at the internal rate, starting at rest',
    'sensor_delay': 'every channel lags by delay, the body IMU by delay + imu_extra (linear '
                    'interpolation on the internal grid)',
    'unlisted:engine_mount': 'an engine body (out of the sprung mass) on a vertical slide joint '
                             'with MuJoCo joint spring and damper, ahead of the CG',
    'unlisted:body_bending': 'a two-mass body: a shell of modal_mass carrying the suspension '
                             'mounts and the corner accelerometers, on a vertical elastic mode '
                             '(MuJoCo joint spring and damper, free-free frequency and damping '
                             'ratio as given) against the core with the IMU; the mode shape '
                             'follows from the two masses (centre is not used)',
}
#: Names of the effects this emulator supports (besides ``parameter:<name>``).
ENGINE_EFFECTS = tuple(name for name in EFFECTS if name in ENGINE_FORMS)

#: What the engine adds by itself, in every recording (it goes to the labels).
ENGINE_NATIVE = {
    'engine': f'MuJoCo {mujoco.__version__}',
    'integrator': 'RK4',
    'tire': 'compliant frictionless MuJoCo contact (condim 1), linear: '
            f'solref=(-kt*invweight, -ct*invweight), constant solimp d={CONTACT_IMPEDANCE}',
    'tire_liftoff': 'native: the contact is unilateral, a tire that unloads leaves the road '
                    '(only when the dynamic load exceeds the static one) or, with contact '
                    'damping, gives no force where the damper would pull',
    'wheel': f'sphere of radius {WHEEL_RADIUS} m on a level plate at the point road height '
             'under its centre: no enveloping, a point contact',
    'kinematics': 'large angles: strut axes along the body z axis (wheel centres at the CG '
                  'height), the wheel position on the road from the engine (on a steep ramp a '
                  'sub-millimetre shift changes the road height the tire sees), the body free '
                  'in surge, sway and yaw',
    'sensors': 'MuJoCo accelerometer and gyro sites; unsprung accelerometers along the strut '
               '(body z) axis',
}


def _internal_rate(p: VehicleParams, effects: Mapping[str, Effect], rate_hz: float) -> float:
    """Return the internal rate that keeps RK4 accurate on the stiffest element (Hz)."""
    rates = [NOMINAL_SUBSTEPS * rate_hz]
    if 'sensor_lowpass' in effects or 'sensor_delay' in effects:
        rates.append(SENSOR_CHAIN_RATE_HZ)
    if 'sensor_lowpass' in effects:
        rates.append(4.0 * effects['sensor_lowpass'].params['cutoff'])
    spring = p.ks + p.kt
    if 'bump_stop' in effects:
        q = effects['bump_stop'].params
        spring = spring + 2 * q['stiffness'] * q['stroke'] + SOLID
    if 'strut_friction' in effects and effects['strut_friction'].params['force'] > 0:
        q = effects['strut_friction'].params
        spring = spring + q['force'] * q['breakaway'] / q['presliding']
    if 'anti_roll_bar' in effects:
        q = effects['anti_roll_bar'].params
        spring = spring + 2 * max(q['front'], q['rear'])
    omega = float(np.max(np.sqrt(spring / p.unsprung_mass)))
    if 'unlisted:engine_mount' in effects:
        q = effects['unlisted:engine_mount'].params
        omega = max(omega, 2 * math.pi * q['frequency']
                    * math.sqrt(1 + q['mass'] / max(p.mass - q['mass'], 1e-9)))
    if 'unlisted:body_bending' in effects:
        q = effects['unlisted:body_bending'].params
        omega = max(omega, 2 * math.pi * q['frequency'])
    damping = p.cs.max() + (effects['tire_damping'].params['damping']
                            if 'tire_damping' in effects else 0.0)
    omega = max(omega, 2 * damping / p.unsprung_mass.min())
    rates.append(omega / 0.3)
    rate = max(rates)
    if rate > MAX_INTERNAL_RATE_HZ:
        raise ParameterError(f'the effects are too stiff to emulate: they need an internal rate '
                             f'of {rate:.3g} Hz, above {MAX_INTERNAL_RATE_HZ:.3g} Hz (raise '
                             f'presliding or lower stiffness or damping)')
    return rate


def _rest(car: Car, road: np.ndarray, forces: np.ndarray) -> None:
    """Move the car (in place) to rest on plates at ``road`` under ``forces`` (effects on)."""
    m, data = car.model, car.data
    data.qvel[:] = 0.0
    data.qpos[car.plate_qadr] = road
    data.qfrc_applied[:] = 0.0
    data.qfrc_applied[car.susp_dadr] = -forces
    # Unknowns: heave, roll and pitch of the body (dofs 2..4 of the free joint), the joints.
    start = joint_address(m, 'body')[1]
    free = [start + 2, start + 3, start + 4]
    dofs = free + [int(m.jnt_dofadr[j]) for j in range(m.njnt)
                   if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE
                   and int(m.jnt_dofadr[j]) not in car.plate_dadr]

    def residual(step: np.ndarray | None = None) -> np.ndarray:
        if step is not None:
            dq = np.zeros(m.nv)
            dq[dofs] = step
            mujoco.mj_integratePos(m, data.qpos, dq, 1.0)
        mujoco.mj_forward(m, data)
        return data.qacc[dofs].copy()

    r = residual()
    for _ in range(30):
        if np.max(np.abs(r)) < 1e-9:
            return
        base = data.qpos.copy()
        jac = np.empty((len(dofs), len(dofs)))
        for j in range(len(dofs)):
            e = np.zeros(len(dofs))
            e[j] = 1e-6
            data.qpos[:] = base
            jac[:, j] = (residual(e) - r) / 1e-6
        data.qpos[:] = base
        r = residual(-np.linalg.solve(jac, r))
    raise ParameterError(f'the MuJoCo car finds no rest state on the road '
                         f'{np.round(road, 4).tolist()} m (residual {np.max(np.abs(r)):.3g} '
                         f'm/s^2)')


def _euler(quat: np.ndarray, omega_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return roll and pitch (yaw-pitch-roll order) and their rates, from MuJoCo's body state."""
    w, x, y, z = quat.T
    phi = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    # Body-frame angular velocity, then the Euler angle rates.
    rot = np.empty((len(w), 3, 3))
    for k in range(len(w)):
        mujoco.mju_quat2Mat(rot[k].reshape(9), quat[k])
    body = np.einsum('kji,kj->ki', rot, omega_world)
    sp, cp = np.sin(phi), np.cos(phi)
    dtheta = body[:, 1] * cp - body[:, 2] * sp
    dphi = body[:, 0] + (body[:, 1] * sp + body[:, 2] * cp) * np.tan(theta)
    return np.column_stack([phi, theta]), np.column_stack([dphi, dtheta])


def _sensor_chain(signals: np.ndarray, fs: float, effects: Mapping[str, Effect]) -> np.ndarray:
    """Apply the low-pass and the delay to signals sampled at ``fs`` (columns)."""
    out = signals
    if 'sensor_lowpass' in effects:
        q = effects['sensor_lowpass'].params
        cutoff, order = q['cutoff'], int(round(q['order']))
        if cutoff >= 0.5 * fs:
            raise ParameterError(f'effect sensor_lowpass: cutoff {cutoff} Hz must lie below '
                                 f'half the internal rate ({0.5 * fs:.0f} Hz)')
        sos = scipy.signal.butter(order, cutoff, btype='low', fs=fs, output='sos')
        zi = scipy.signal.sosfilt_zi(sos)
        out = np.column_stack([scipy.signal.sosfilt(sos, out[:, i], zi=zi * out[0, i])[0]
                               for i in range(out.shape[1])])
    if 'sensor_delay' in effects:
        q = effects['sensor_delay'].params
        t = np.arange(out.shape[0]) / fs
        lags = [q['delay'] + (q['imu_extra'] if i < len(IMU_CHANNELS) or i >= len(CHANNELS)
                              else 0.0) for i in range(out.shape[1])]
        out = np.column_stack([np.interp(t - lag, t, out[:, i]) for i, lag in enumerate(lags)])
    return out


@dataclasses.dataclass
class _Run:
    """What one emulation produced, besides the trace: the truth the labels need."""

    trace: Trace
    penetration: np.ndarray   # (N, 4) tire deflection at the samples (m); <= 0: airborne
    kt: np.ndarray            # (4,) tire rates (N/m)
    ct: np.ndarray            # (4,) contact damping (N s/m)


def _check(effects: list[Effect]) -> dict[str, Effect]:
    out = {}
    for effect in effects:
        if not effect.name.startswith('parameter:') and effect.name not in ENGINE_FORMS:
            raise ParameterError(f'the MuJoCo car has no form for effect {effect.name!r}; it '
                                 f'supports {", ".join(ENGINE_EFFECTS)} and parameter:<name>')
        out[effect.name] = effect
    return out


def _run(scenario: Scenario, effects: Sequence[Effect | str], params: VehicleParams | None,
         rate_hz: float, noise: SensorNoise | None, seed: int, start_ns: int,
         glued: bool = False) -> _Run:
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f'emulate needs a Scenario, got {scenario!r}')
    for label, value in (('seed', seed), ('start_ns', start_ns)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ParameterError(f'{label} must be a non-negative integer, got {value!r}')
    listed = as_effects(effects)
    chosen = _check(listed)
    nominal = params if params is not None else VehicleParams()
    real = true_params(listed, nominal)
    layout = getattr(real, 'layout', 'full')
    if layout != 'full':
        raise ParameterError(f'the MuJoCo car is a full car; it cannot emulate the layout '
                             f'{layout!r}')
    rate_hz = check_rate(rate_hz)
    n = int(round(scenario.duration * rate_hz)) + 1
    dt = 1.0 / rate_hz
    nsub = max(1, int(math.ceil(_internal_rate(real, chosen, rate_hz) / rate_hz - 1e-9)))
    h = dt / nsub
    car = build_car(chosen, real, h)
    passive = Forces(car, chosen, glued)
    time = np.arange(n) / rate_hz
    samples = scenario.wheel_heights(time, real.wheelbase)
    forces = np.ascontiguousarray(scenario.forces(time), dtype=float)
    road = Road(scenario, real, time, samples,
                chosen['tire_enveloping'].params if 'tire_enveloping' in chosen else None)
    previous = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(passive if passive.active else None)
    try:
        body_ref, wheel_ref = _settle(car, passive, road, forces)
        chain = 'sensor_lowpass' in chosen or 'sensor_delay' in chosen
        keep = 1 if chain else nsub
        record, pen = _drive(car, passive, road, forces, wheel_ref, n, nsub, keep, h)
    finally:
        mujoco.set_mjcb_passive(previous)
    return _assemble(car, scenario, real, chosen, time, samples, forces, record, pen, keep,
                     nsub, rate_hz, body_ref, wheel_ref, noise, seed, start_ns)


def _settle(car: Car, passive: Forces, road: Road,
            forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Put the car at rest where the run starts; return the body's and wheels' reference."""
    data = car.data
    # The static equilibrium on a level road is the reference of the states and travel.
    _rest(car, np.zeros(4), np.zeros(4))
    passive.d_eq = data.qpos[car.susp_qadr].copy()
    passive.d0 = np.zeros(4)
    body_ref = data.xpos[car.body_id].copy()
    wheel_ref = np.array([data.xpos[w] for w in car.wheel_bodies])
    first = road.heights(0.0, np.zeros(4))
    if np.any(first != 0.0) or np.any(forces[0] != 0.0):
        _rest(car, first, forces[0])
        passive.d0 = data.qpos[car.susp_qadr] - passive.d_eq
    return body_ref, wheel_ref


def _drive(car: Car, passive: Forces, road: Road, forces: np.ndarray, wheel_ref: np.ndarray,
           n: int, nsub: int, keep: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Step the car over the road; return the sensor data and plate heights every ``keep``."""
    m, data = car.model, car.data
    total = (n - 1) * nsub + 1
    stored = (total - 1) // keep + 1
    record = np.empty((stored, m.nsensordata))
    pen = np.empty((stored, 4))
    plate_q, plate_d = car.plate_qadr, car.plate_dadr
    susp_d = car.susp_dadr
    wheels = car.wheel_bodies
    slot = 0
    # A reading at a kink of the road (a sample of its first-order hold) is the left limit,
    # the core model's causal convention: the contact damping sees the slope of the step
    # that ended there. MuJoCo evaluates a step's sensors with the plate velocity of the
    # step to come, so with contact damping a sample's sensors are evaluated first with the
    # slope before it (mj_forward: the passive forces depend on the state only).
    damped = bool(np.any(car.model.pair_solref[:, 1] != 0.0))
    left = np.zeros(4)
    for step in range(total):
        t = step * h
        shift = data.xpos[wheels, 0] - wheel_ref[:, 0]
        now = road.heights(t, shift)
        right = (road.heights(t + h, shift) - now) / h
        data.qpos[plate_q] = now
        data.qfrc_applied[susp_d] = -forces[min(step // nsub, n - 1)]
        reading = step % keep == 0
        if reading and damped:
            data.qvel[plate_d] = left
            mujoco.mj_forward(m, data)
            record[slot] = data.sensordata
        data.qvel[plate_d] = right
        mujoco.mj_step(m, data)
        if reading:
            if not damped:  # the step's first stage evaluated the sensors at time t
                record[slot] = data.sensordata
            pen[slot] = now
            slot += 1
        left = right
        passive.end_step()
    return record, pen


def _assemble(car: Car, scenario: Scenario, real: VehicleParams,
              chosen: Mapping[str, Effect], time: np.ndarray, samples: np.ndarray,
              forces: np.ndarray, record: np.ndarray, plates: np.ndarray, keep: int, nsub: int,
              rate_hz: float, body_ref: np.ndarray, wheel_ref: np.ndarray,
              noise: SensorNoise | None, seed: int, start_ns: int) -> _Run:
    sl = car.sensor_slices
    corners = CORNERS
    readings = np.column_stack(
        [record[:, sl['imu_acc']], record[:, sl['imu_gyro']]]
        + [record[:, sl[f'sprung_{c}']][:, 2] for c in corners]
        + [record[:, sl[f'unsprung_{c}']][:, 2] for c in corners])
    angles, rates = _euler(record[:, sl['body_quat']], record[:, sl['body_angvel']])
    wheel_z = np.column_stack([record[:, sl[f'pos_{c}']][:, 2] for c in corners])
    wheel_dz = np.column_stack([record[:, sl[f'vel_{c}']][:, 2] for c in corners])
    states = np.column_stack([record[:, sl['body_pos']][:, 2] - body_ref[2], angles,
                              wheel_z - wheel_ref[:, 2], record[:, sl['body_vel']][:, 2], rates,
                              wheel_dz])
    top0 = np.array([car.model.body_pos[b][2] + 0.5 for b in car.plate_bodies])
    penetration = top0 + plates - (wheel_z - WHEEL_RADIUS)
    quat = record[:, sl['body_quat']]
    if keep == 1 and nsub > 1:
        chained = _sensor_chain(np.hstack([readings, quat]), rate_hz * nsub, chosen)
        readings, quat = chained[::nsub, :len(CHANNELS)], chained[::nsub, len(CHANNELS):]
        quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        states, penetration = states[::nsub], penetration[::nsub]
    elif 'sensor_lowpass' in chosen or 'sensor_delay' in chosen:
        chained = _sensor_chain(np.hstack([readings, quat]), rate_hz, chosen)
        readings, quat = chained[:, :len(CHANNELS)], chained[:, len(CHANNELS):]
        quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    n = len(time)
    if noise is not None:
        noise = dataclasses.replace(noise, seed=int(seed))
        if not noise.is_off:
            readings = readings + noise.generator().sample(n)
    channels = {name: np.ascontiguousarray(readings[:, i]) for i, name in enumerate(CHANNELS)}
    meta: dict[str, Any] = {'scenario': scenario.name, 'rate_hz': rate_hz,
                            'events': scenario.events(real.wheelbase)}
    trace = Trace(time=time, start_ns=int(start_ns), channels=channels, road=samples,
                  speed=np.full(n, float(scenario.speed)), forces=forces,
                  orientation=np.ascontiguousarray(quat[:, [1, 2, 3, 0]]), states=states,
                  meta=meta)
    return _Run(trace=trace, penetration=penetration, kt=car.kt, ct=car.ct)


def emulate(scenario: Scenario, effects: Sequence[Effect | str] = (),
            params: VehicleParams | None = None, *, rate_hz: float = 1000.0,
            noise: SensorNoise | None = DEFAULT_NOISE, seed: int = 0,
            start_ns: int = 0) -> Trace:
    """
    Drive the MuJoCo car through a scenario and return what its sensors recorded.

    The same meaning as :func:`ride7dof_ros.emulator.testvehicle.emulate` (the tires roll over
    the surveyed road samples joined linearly, INTERFACE.md's road between samples).

    Parameters
    ----------
    scenario : Scenario
        The test (road, speed, duration, actuator pulses).
    effects : sequence of Effect or str
        Hidden effects, among :data:`ENGINE_EFFECTS` and ``parameter:<name>``.
    params : VehicleParams, optional
        The nominal vehicle the parameter effects start from; the INTERFACE nominal by default.
    rate_hz : float
        Recording sample rate (Hz).
    noise : SensorNoise or None
        Sensor noise and bias levels (:data:`DEFAULT_NOISE` by default), ``None`` for exact
        sensors; its own seed is replaced by ``seed``.
    seed : int
        Seed of the noise and bias.
    start_ns : int
        Absolute stamp of the first sample (ns).

    Returns
    -------
    Trace
        Sensor channels, the surveyed point road under the tires at the samples, speed and
        actuator forces; ``states`` holds the true heave, roll, pitch and wheel heights from the
        static equilibrium and their rates (the order of the 7-DOF model's states); ``meta``
        only what a real recording would carry (scenario name, rate, events).

    Raises
    ------
    ParameterError
        For an effect this emulator has no form for, or parameters it cannot build a car from.
    ScenarioError
        When ``scenario`` is not a Scenario.

    """
    return _run(scenario, effects, params, rate_hz, noise, seed, start_ns).trace


def native_events(scenario: Scenario, effects: Sequence[Effect | str] = (),
                  params: VehicleParams | None = None, *, rate_hz: float = 1000.0
                  ) -> dict[str, Any]:
    """
    Return what the engine did by itself in a noise-free run: least tire deflection, lift-off.

    Returns
    -------
    dict
        ``min_deflection`` per corner (m; negative: the wheel was that far above its road),
        ``airborne_s`` per corner (time without contact, s), ``liftoff`` (whether any
        wheel left the road) and ``liftoff_visibility``: when a wheel left the road and
        ``tire_liftoff`` is not among the effects, how much that changed the recording, the
        largest over the channels of ``rms(run - the same car with a bilateral tire) / noise
        std`` (:data:`DEFAULT_NOISE` levels), else ``None``.

    """
    run = _run(scenario, effects, params, rate_hz, None, 0, 0)
    corners = CORNERS
    dt = 1.0 / run.trace.rate_hz
    # Without load: above the road, or where the contact damping would pull (the unilateral
    # contact gives no force then: the tire_liftoff family's form).
    pen = run.penetration
    load = run.kt * pen + run.ct * np.gradient(pen, dt, axis=0)
    unloaded = (pen <= 0.0) | (load <= 0.0)
    airborne = {c: float(np.sum(unloaded[:, i]) * dt) for i, c in enumerate(corners)}
    liftoff = any(value > 0 for value in airborne.values())
    seen = None
    names = {effect.name for effect in as_effects(effects)}
    if liftoff and 'tire_liftoff' not in names:
        glued = _run(scenario, effects, params, rate_hz, None, 0, 0, glued=True).trace
        std = np.array([DEFAULT_NOISE.gyro_std if name.startswith('imu_w')
                        else DEFAULT_NOISE.accel_std for name in CHANNELS])
        gap = np.sqrt(np.mean((run.trace.matrix() - glued.matrix()) ** 2, axis=0))
        seen = float(np.max(gap / std))
    return {'min_deflection': {c: float(run.penetration[:, i].min())
                               for i, c in enumerate(corners)},
            'airborne_s': airborne, 'liftoff': liftoff, 'liftoff_visibility': seen}


__all__ = ['CONTACT_IMPEDANCE', 'DEFAULT_NOISE', 'ENGINE_EFFECTS', 'ENGINE_FORMS', 'ENGINE_NATIVE',
           'MAX_INTERNAL_RATE_HZ', 'WHEEL_RADIUS', 'emulate', 'native_events']
