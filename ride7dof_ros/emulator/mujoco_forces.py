# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The MuJoCo car's effect forces: what MuJoCo has no native form for, on the suspension joints.

:class:`Forces` is MuJoCo's passive-force callback (``mjcb_passive``, evaluated at every
Runge-Kutta stage) of :mod:`ride7dof_ros.emulator.mujoco_car`: the piecewise-linear and
digressive dampers, the bump stops, the elasto-plastic strut friction (its bristles advanced at
the end of every step, :meth:`Forces.end_step`), the anti-roll bar with backlash, the soft
tire lift-off, and a bilateral tire that measures how much the engine's own lift-off changes a
recording. Their forms are listed in :data:`~ride7dof_ros.emulator.mujoco_car.ENGINE_FORMS`. The
callback is MuJoCo's process-wide one: run emulations in parallel processes, not threads.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numba
import numpy as np

from ride7dof_ros.emulator.effects import Effect
from ride7dof_ros.emulator.mujoco_model import WHEEL_RADIUS, Car
from ride7dof_ros.errors import missing_extra

try:  # the optional 'mujoco' extra; labels imports mujoco_car for the mujoco engine only
    import mujoco
except ModuleNotFoundError as err:
    raise missing_extra('mujoco', 'mujoco', 'the mujoco engine') from err

#: Solid stiffness of a bump stop beyond its stroke (N/m).
SOLID = 1e6

# Columns of the effect configuration vector of _effect_forces.
(_ASYM, _DIG, _KNEE, _RATIO, _STOP, _BSC, _BSK, _BSS, _RBC, _FRIC, _SIGMA, _FC, _BREAK, _VS,
 _ARB, _ARB_F, _ARB_R, _PLAY) = range(18)
_NCFG = 18


@numba.njit(cache=True)
def _friction_limit(v, cfg):  # pragma: no cover - jitted
    ratio = v / cfg[_VS]
    return cfg[_FC] * (1.0 + (cfg[_BREAK] - 1.0) * math.exp(-ratio * ratio)) / cfg[_SIGMA]


@numba.njit(cache=True)
def _stop_force(pen, k, stroke):  # pragma: no cover - jitted
    if pen <= 0.0:
        return 0.0
    if pen <= stroke:
        return k * pen * pen
    return k * stroke * stroke + (2.0 * k * stroke + SOLID) * (pen - stroke)


@numba.njit(cache=True)
def _effect_forces(d, v, bristle, d0, cs, reb, comp, cfg, out):  # pragma: no cover - jitted
    for i in range(4):
        f = 0.0
        if cfg[_ASYM] > 0.0:
            f += cs[i] * v[i] * (comp[i] if v[i] > 0.0 else reb[i])
        elif cfg[_DIG] > 0.0:
            knee, ratio = cfg[_KNEE], cfg[_RATIO]
            u = v[i] / knee
            f += cs[i] * knee * (ratio * u + (1.0 - ratio) * math.tanh(u))
        if cfg[_STOP] > 0.0:
            f += _stop_force(d[i] - cfg[_BSC], cfg[_BSK], cfg[_BSS])
            f -= _stop_force(-d[i] - cfg[_RBC], cfg[_BSK], cfg[_BSS])
        if cfg[_FRIC] > 0.0:
            limit = _friction_limit(v[i], cfg)
            f += cfg[_SIGMA] * min(max(bristle[i] + d[i] - d0[i], -limit), limit)
        out[i] = f
    if cfg[_ARB] > 0.0:
        play = cfg[_PLAY]
        for axle in range(2):
            e = d[2 * axle] - d[2 * axle + 1]
            e = math.copysign(max(abs(e) - play, 0.0), e)
            k = cfg[_ARB_F + axle]
            out[2 * axle] += k * e
            out[2 * axle + 1] -= k * e


@numba.njit(cache=True)
def _advance_bristles(d, v, bristle, d0, cfg):  # pragma: no cover - jitted
    for i in range(4):
        limit = _friction_limit(v[i], cfg)
        bristle[i] = min(max(bristle[i] + d[i] - d0[i], -limit), limit)
        d0[i] = d[i]


class Forces:
    """
    The effect forces on the suspension joints, for MuJoCo's passive-force callback.

    Travel ``d`` is the joint position from the static equilibrium (compression +), ``v`` its
    rate; a force ``F`` on the body (up +) is a generalised force ``-F`` on the joint.
    """

    def __init__(self, car: Car, effects: Mapping[str, Effect], glued: bool = False) -> None:
        p = car.params
        self.car = car
        # A bilateral tire (it pulls a wheel that leaves the road back with kt * deflection), to
        # measure how much the engine's own lift-off changes a recording.
        self.glued = glued and 'tire_liftoff' not in effects
        self.d_eq = np.zeros(4)
        self.cs = np.ascontiguousarray(p.cs)
        self.reb = np.ones(4)
        self.comp = np.ones(4)
        cfg = np.zeros(_NCFG)
        cfg[_VS] = cfg[_SIGMA] = 1.0
        if 'damper_asymmetry' in effects:
            q = effects['damper_asymmetry'].params
            cfg[_ASYM] = 1.0
            self.reb = np.array([q['rebound']] * 2 + [q['rear_rebound']] * 2)
            self.comp = np.array([q['compression']] * 2 + [q['rear_compression']] * 2)
        if 'damper_digressive' in effects:
            q = effects['damper_digressive'].params
            cfg[_DIG], cfg[_KNEE], cfg[_RATIO] = 1.0, q['knee'], q['ratio']
        if 'bump_stop' in effects:
            q = effects['bump_stop'].params
            cfg[_STOP], cfg[_BSC], cfg[_BSK] = 1.0, q['clearance'], q['stiffness']
            cfg[_BSS], cfg[_RBC] = q['stroke'], q['rebound_clearance']
        if 'strut_friction' in effects and effects['strut_friction'].params['force'] > 0:
            q = effects['strut_friction'].params
            cfg[_FRIC], cfg[_SIGMA], cfg[_FC] = 1.0, q['force'] / q['presliding'], q['force']
            cfg[_BREAK], cfg[_VS] = q['breakaway'], q['width']
        if 'anti_roll_bar' in effects:
            q = effects['anti_roll_bar'].params
            cfg[_ARB], cfg[_ARB_F], cfg[_ARB_R], cfg[_PLAY] = 1.0, q['front'], q['rear'], q['play']
        self.cfg = cfg
        self.liftoff = None
        if 'tire_liftoff' in effects:
            q = effects['tire_liftoff'].params
            self.liftoff = (q['min_force'], q['softness'])
        self.native_damping = not (cfg[_ASYM] or cfg[_DIG])
        self.friction = bool(cfg[_FRIC])
        self.bristle = np.zeros(4)
        self.d0 = np.zeros(4)
        self.out = np.zeros(4)
        self.active = bool(cfg[_ASYM] or cfg[_DIG] or cfg[_STOP] or cfg[_FRIC] or cfg[_ARB]
                           or self.liftoff is not None or self.glued)

    def body_forces(self, d: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return the effect forces on the body at the four corners (N, up +)."""
        _effect_forces(d, v, self.bristle, self.d0, self.cs, self.reb, self.comp, self.cfg,
                       self.out)
        return self.out

    def end_step(self) -> None:
        """Advance the friction bristles to the state at the end of a step."""
        if not self.friction:
            return
        data, car = self.car.data, self.car
        _advance_bristles(data.qpos[car.susp_qadr] - self.d_eq, data.qvel[car.susp_dadr],
                          self.bristle, self.d0, self.cfg)

    def __call__(self, m: Any, data: Any) -> None:
        """Add the effect forces to ``qfrc_passive`` (MuJoCo's ``mjcb_passive``)."""
        if data is not self.car.data:
            return
        car = self.car
        d = data.qpos[car.susp_qadr] - self.d_eq
        v = data.qvel[car.susp_dadr]
        data.qfrc_passive[car.susp_dadr] -= self.body_forces(d, v)
        if self.liftoff is not None:
            fmin, softness = self.liftoff
            for i, wheel in enumerate(car.wheel_bodies):
                # The load fades over the signed deflection, as the catalogue's form has it:
                # a wheel above its road carries min_force alone (the engine's contact, 0).
                spring = car.kt[i] * penetration(car, i)
                contact = max(spring, 0.0)
                excess = spring - fmin
                band = softness * car.kt[i]
                load = max(excess, 0.0)
                if band > 0.0:
                    load += band * math.log1p(math.exp(-abs(excess) / band))
                extra = fmin + load - contact
                if abs(extra) > 1e-9:
                    mujoco.mj_applyFT(m, data, np.array([0.0, 0.0, extra]), np.zeros(3),
                                      data.xpos[wheel], wheel, data.qfrc_passive)
        elif self.glued:
            # A bilateral tire: the spring and the contact damping pull where the unilateral
            # contact gives no force (the wheel above its road, or a damper that would pull).
            velocity = np.zeros(6)
            for i, wheel in enumerate(car.wheel_bodies):
                gap = penetration(car, i)
                mujoco.mj_objectVelocity(m, data, mujoco.mjtObj.mjOBJ_BODY, wheel, velocity, 0)
                rate = data.qvel[car.plate_dadr[i]] - velocity[5]
                pull = car.kt[i] * gap + car.ct[i] * rate
                if gap < 0.0 or pull < 0.0:
                    mujoco.mj_applyFT(m, data, np.array([0.0, 0.0, pull]),
                                      np.zeros(3), data.xpos[wheel], wheel, data.qfrc_passive)


def penetration(car: Car, corner: int) -> float:
    """Return how deep a wheel sphere reaches into its road plate (m, > 0 in contact)."""
    data = car.data
    top = data.xpos[car.plate_bodies[corner]][2] + 0.5
    return float(top - (data.xpos[car.wheel_bodies[corner]][2] - WHEEL_RADIUS))


__all__ = ['SOLID', 'Forces', 'penetration']
