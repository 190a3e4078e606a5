# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The MuJoCo car's model: its MJCF text, compiled, with the tire contacts set in N/m and N s/m.

:func:`build_car` writes the car of :mod:`ride7dof_ros.emulator.mujoco_car` as MJCF from
:class:`~ride7dof_ros.core.vehicle.VehicleParams` and the effects with a native MuJoCo form
(masses, inertias, springs, dampers, tire stiffness and contact damping, the IMU site, an
engine body on mounts, a body shell on an elastic mode): a free sprung body, four wheels on
prismatic suspension joints along the body's z axis, each wheel a sphere of
:data:`WHEEL_RADIUS` on a road plate of its own (a body on a vertical slide joint), the contacts
frictionless (``condim 1``) with a constant impedance :data:`CONTACT_IMPEDANCE`, and the
sensors. It then compiles the model and returns it as a :class:`Car` with the addresses the
stepping loop needs.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator.effects import Effect
from ride7dof_ros.errors import ParameterError, missing_extra

try:  # the optional 'mujoco' extra; labels imports mujoco_car for the mujoco engine only
    import mujoco
except ModuleNotFoundError as err:
    raise missing_extra('mujoco', 'mujoco', 'the mujoco engine') from err

#: Radius of the wheel spheres (m): a passenger-car tire. On a level plate the contact point lies
#: straight below the wheel centre whatever the radius.
WHEEL_RADIUS = 0.3
#: Constant contact impedance (MuJoCo's ``solimp`` d): small, so that the contact behaves as a
#: spring and damper on the wheel rather than a constraint that also cancels a share ``d`` of the
#: other forces on it (the share is the relative error of the tire force).
CONTACT_IMPEDANCE = 1e-4
_PLATE_MASS = 1e6   # kg, with gravity compensated: the contact barely moves it within a step.
#: The corners, in the order of the model's wheels, plates, joints and sensors.
CORNERS = ('fl', 'fr', 'rl', 'rr')


@dataclasses.dataclass
class Car:
    """The compiled model and what the stepping loop needs."""

    model: Any
    data: Any
    params: VehicleParams
    plate_qadr: np.ndarray
    plate_dadr: np.ndarray
    susp_qadr: np.ndarray
    susp_dadr: np.ndarray
    plate_bodies: list[int]
    kt: np.ndarray
    ct: np.ndarray
    sensor_slices: dict[str, slice]
    wheel_bodies: list[int]
    body_id: int


@dataclasses.dataclass
class _Body:
    """The sprung body as the MJCF gives it: mass, CG, inertia and the bodies inside it."""

    mass: float
    cg: float
    ixx: float
    iyy: float
    engine: str = ''
    shell_open: str = ''
    shell_close: str = ''


def _engine(p: VehicleParams, effects: Mapping[str, Effect], body: _Body) -> None:
    """Take an engine body on its mounts out of the sprung body (``unlisted:engine_mount``)."""
    if 'unlisted:engine_mount' not in effects:
        return
    g = p.gravity
    q = effects['unlisted:engine_mount'].params
    me, xe = q['mass'], q['x']
    rest = p.mass - me
    body.cg = -me * xe / rest if rest > 0 else 0.0
    body.iyy = p.iyy - me * xe ** 2 - rest * body.cg ** 2
    if rest <= 0 or body.iyy <= 0:
        raise ParameterError(f'effect unlisted:engine_mount: an engine of {me} kg at x={xe} m '
                             f'does not fit in the sprung mass {p.mass} kg and I_yy {p.iyy}')
    body.mass = rest
    omega = 2 * math.pi * q['frequency']
    stiffness = me * omega ** 2
    damping = 2 * q['damping_ratio'] * me * omega
    body.engine = (f'<body name="engine" pos="{_f(xe)} 0 0"><joint name="mount" type="slide" '
                   f'axis="0 0 1" stiffness="{_f(stiffness)}" damping="{_f(damping)}" '
                   f'springref="{_f(me * g / stiffness)}"/><inertial pos="0 0 0" mass="{_f(me)}" '
                   f'diaginertia="1e-3 1e-3 1e-3"/></body>')


def _shell(p: VehicleParams, effects: Mapping[str, Effect], body: _Body) -> None:
    """Split a body shell on an elastic mode off the sprung body (``unlisted:body_bending``)."""
    if 'unlisted:body_bending' not in effects:
        return
    g = p.gravity
    q = effects['unlisted:body_bending'].params
    shell = q['modal_mass']
    core = body.mass - shell
    if core <= 0:
        raise ParameterError(f'effect unlisted:body_bending: a modal mass of {shell} kg '
                             f'does not fit in the sprung mass {body.mass} kg')
    # The free-free frequency of shell and core on the mode spring, with its damping ratio.
    reduced = shell * core / (shell + core)
    omega = 2 * math.pi * q['frequency']
    stiffness = reduced * omega ** 2
    damping = 2 * q['damping_ratio'] * reduced * omega
    body.mass = core
    body.shell_open = (f'<body name="shell" pos="0 0 0"><joint name="bending" type="slide" '
                       f'axis="0 0 1" stiffness="{_f(stiffness)}" damping="{_f(damping)}" '
                       f'springref="{_f(-core * g / stiffness)}"/><inertial pos="0 0 0" '
                       f'mass="{_f(shell)}" diaginertia="1e-3 1e-3 1e-3"/>')
    body.shell_close = '</body>'


def _corners(p: VehicleParams, effects: Mapping[str, Effect],
             height: float) -> tuple[list[str], list[str], list[str], list[str]]:
    """Return the MJCF of the wheels, road plates, contact pairs and corner sensors."""
    g = p.gravity
    x, y = p.corner_x, p.corner_y
    mu = p.unsprung_mass
    front = p.mass * g * p.l_r / p.wheelbase / 2.0
    rear = p.mass * g * p.l_f / p.wheelbase / 2.0
    spring_load = np.array([front, front, rear, rear])
    tire_load = spring_load + mu * g
    deflection = tire_load / p.kt
    native_damping = not ({'damper_asymmetry', 'damper_digressive'} & set(effects))
    cs = p.cs if native_damping else np.zeros(4)
    wheels, plates, pairs, sensors = [], [], [], []
    for i, c in enumerate(CORNERS):
        ks = p.ks[i]
        ref = -spring_load[i] / ks if ks > 0 else 0.0
        wheels.append(
            f'<body name="wheel_{c}" pos="{_f(x[i])} {_f(y[i])} 0">'
            f'<joint name="susp_{c}" type="slide" axis="0 0 1" stiffness="{_f(ks)}" '
            f'damping="{_f(cs[i])}" springref="{_f(ref)}"/>'
            f'<inertial pos="0 0 0" mass="{_f(mu[i])}" diaginertia="1e-4 1e-4 1e-4"/>'
            f'<geom name="tire_{c}" type="sphere" size="{_f(WHEEL_RADIUS)}" contype="0" '
            f'conaffinity="0" mass="0"/>'
            f'<site name="hub_{c}" pos="0 0 0"/></body>')
        top = height - WHEEL_RADIUS + deflection[i]
        plates.append(
            f'<body name="plate_{c}" pos="{_f(x[i])} {_f(y[i])} {_f(top - 0.5)}" gravcomp="1">'
            f'<joint name="plate_{c}" type="slide" axis="0 0 1"/>'
            f'<geom name="road_{c}" type="box" size="1 0.4 0.5" contype="0" conaffinity="0" '
            f'mass="{_f(_PLATE_MASS)}"/></body>')
        pairs.append(f'<pair name="contact_{c}" geom1="tire_{c}" geom2="road_{c}" condim="1" '
                     f'solref="-1 0" solimp="{_f(CONTACT_IMPEDANCE)} '
                     f'{_f(CONTACT_IMPEDANCE)} 0.001 0.5 2"/>')
        sensors.append(f'<accelerometer name="sprung_{c}" site="sprung_{c}"/>'
                       f'<accelerometer name="unsprung_{c}" site="hub_{c}"/>'
                       f'<framepos name="pos_{c}" objtype="body" objname="wheel_{c}"/>'
                       f'<framelinvel name="vel_{c}" objtype="body" objname="wheel_{c}"/>')
    return wheels, plates, pairs, sensors


def car_xml(p: VehicleParams, effects: Mapping[str, Effect], timestep: float) -> str:
    """Return the MJCF of the car for ``p`` and ``effects`` at the internal step ``timestep``."""
    g = p.gravity
    x, y = p.corner_x, p.corner_y
    # The body CG at height H, the wheel centres at the CG height, so the road plates' tops sit
    # at H - R + static tire deflection.
    height = 1.0
    body = _Body(mass=p.mass, cg=0.0, ixx=p.ixx, iyy=p.iyy)
    _engine(p, effects, body)
    _shell(p, effects, body)
    imu = (0.0, 0.0, 0.0)
    if 'imu_offset' in effects:
        q = effects['imu_offset'].params
        imu = (q['x'], q['y'], q['z'])
    izz = body.ixx + body.iyy
    wheels, plates, pairs, sensors = _corners(p, effects, height)
    corner_sites = ''.join(f'<site name="sprung_{c}" pos="{_f(x[i])} {_f(y[i])} 0"/>'
                           for i, c in enumerate(CORNERS))
    xml = f"""<mujoco model="ride7dof_car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(timestep)}" integrator="RK4" gravity="0 0 {_f(-g)}"/>
  <worldbody>
    {''.join(plates)}
    <body name="body" pos="0 0 {_f(height)}">
      <freejoint name="body"/>
      <inertial pos="{_f(body.cg)} 0 0" mass="{_f(body.mass)}"
                diaginertia="{_f(body.ixx)} {_f(body.iyy)} {_f(izz)}"/>
      <site name="imu" pos="{_f(imu[0])} {_f(imu[1])} {_f(imu[2])}"/>
      {body.shell_open}
      {corner_sites}
      {''.join(wheels)}
      {body.shell_close}
      {body.engine}
    </body>
  </worldbody>
  <contact>{''.join(pairs)}</contact>
  <sensor>
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    {''.join(sensors)}
    <framepos name="body_pos" objtype="body" objname="body"/>
    <framequat name="body_quat" objtype="body" objname="body"/>
    <framelinvel name="body_vel" objtype="body" objname="body"/>
    <frameangvel name="body_angvel" objtype="body" objname="body"/>
  </sensor>
</mujoco>"""
    return xml


def _f(value: float) -> str:
    """Return a number as MuJoCo XML text, exactly."""
    return f'{float(value):.17g}'


def tire_damping(p: VehicleParams, corner: int) -> float:
    """Return the nominal tire damping of a corner (N s/m; 0 when the vehicle has none)."""
    name = 'ct_front' if corner < 2 else 'ct_rear'
    return float(getattr(p, name, 0.0))


def _body(m: Any, name: str) -> int:
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)


def joint_address(m: Any, name: str) -> tuple[int, int]:
    """Return the ``qpos`` and ``qvel`` addresses of joint ``name``."""
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    return int(m.jnt_qposadr[jid]), int(m.jnt_dofadr[jid])


def build_car(effects: Mapping[str, Effect], p: VehicleParams, timestep: float) -> Car:
    """Compile the car and set the tire contacts' stiffness and damping in N/m and N s/m."""
    try:
        model = mujoco.MjModel.from_xml_string(car_xml(p, effects, timestep))
    except ValueError as err:
        raise ParameterError(f'MuJoCo rejects the car built from these parameters: {err}') \
            from err
    wheels = [_body(model, f'wheel_{c}') for c in CORNERS]
    plates = [_body(model, f'plate_{c}') for c in CORNERS]
    # MuJoCo's soft contact force is (stiffness * penetration + damping * rate) over its
    # approximation of the contact's inverse inertia (the bodies' translational invweight0),
    # less a share d of the other forces; dividing that out leaves the tire rate in N/m.
    inverse = np.array([model.body_invweight0[w][0] + model.body_invweight0[q][0]
                        for w, q in zip(wheels, plates)]) * (1.0 - CONTACT_IMPEDANCE)
    kt = p.kt
    ct = np.array([tire_damping(p, i) for i in range(4)])
    if 'tire_damping' in effects:
        ct = ct + effects['tire_damping'].params['damping']
    for i, c in enumerate(CORNERS):
        pair = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PAIR, f'contact_{c}')
        model.pair_solref[pair] = (-kt[i] * inverse[i], -ct[i] * inverse[i])
    plate = [joint_address(model, f'plate_{c}') for c in CORNERS]
    susp = [joint_address(model, f'susp_{c}') for c in CORNERS]
    slices = {}
    for sid in range(model.nsensor):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, sid)
        adr, dim = int(model.sensor_adr[sid]), int(model.sensor_dim[sid])
        slices[name] = slice(adr, adr + dim)
    return Car(model=model, data=mujoco.MjData(model), params=p,
               plate_qadr=np.array([a for a, _ in plate]),
               plate_dadr=np.array([b for _, b in plate]),
               susp_qadr=np.array([a for a, _ in susp]), susp_dadr=np.array([b for _, b in susp]),
               plate_bodies=plates, kt=kt, ct=ct, sensor_slices=slices, wheel_bodies=wheels,
               body_id=_body(model, 'body'))


__all__ = ['CONTACT_IMPEDANCE', 'CORNERS', 'WHEEL_RADIUS', 'Car', 'build_car', 'car_xml',
           'joint_address', 'tire_damping']
