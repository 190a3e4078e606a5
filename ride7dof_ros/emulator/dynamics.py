# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The test vehicle's equations of motion, jitted with numba: a right-hand side and an RK4 loop.

State ``y`` (:data:`N_STATE` values): the :data:`N_GEN` generalised coordinates ``[z_b, phi,
theta, z_u_fl, z_u_fr, z_u_rl, z_u_rr, z_e, eta]`` (body, wheels, engine on its mounts, body
bending mode), their rates, then 4 strut-friction bristle deflections (LuGre), 4 tire-carcass
dashpot deflections and 4 actuator forces (the lagged force, used with an actuator lag); the
offsets are :data:`I_BRISTLE`, :data:`I_CARCASS` and :data:`I_ACTUATOR`.

Inputs: the road heights under the four tires and their rate (tire damping ``ct`` acts on
``dz_r - dz_u``), and the actuator force commands in force at each RK4 stage (a pure delay of
the command is applied by the caller when it samples the commands at the stages).

The coefficients come in two arrays so that numba sees plain floats:

- ``cp`` (4 corners x :data:`NCP`), per corner, columns named ``C_*``: position (``C_X``,
  ``C_Y``) and bending-mode shape (``C_PSI``); spring, damper, tire, unsprung mass and static
  tire load (``C_KS``, ``C_CS``, ``C_KT``, ``C_MU``, ``C_F0``); damper rebound and compression
  ratios, blow-off knee speed and slope ratio beyond it (``C_REB``, ``C_COMP``, ``C_KNEE``,
  ``C_DRATIO``); LuGre bristle stiffness, Coulomb and static friction, Stribeck speed
  (``C_SIGMA0``, ``C_FC``, ``C_FS``, ``C_VS``); bump-stop clearance, progression, stroke to
  solid and rebound-stop clearance (``C_BSC``, ``C_BSK``, ``C_BSS``, ``C_RBC``); least tire
  load, carcass stiffness and relaxation rate, contact softness (``C_FMIN``, ``C_K2``,
  ``C_ZRATE``, ``C_TSOFT``); tire damping and the wheel's guide friction (``C_CT``, ``C_GUIDE``).
- ``gp`` (:data:`NGP`), global, columns named ``G_*``: front and rear anti-roll bar rates and
  their free play (``G_ARB_F``, ``G_ARB_R``, ``G_PLAY``); engine mass, position, mount stiffness
  and damping (``G_ME``, ``G_XE``, ``G_KE``, ``G_CE``); bending modal mass, stiffness, damping
  (``G_MMODE``, ``G_KETA``, ``G_CETA``); actuator gain and lag time constant (``G_GAIN``,
  ``G_TAU``); the body's guide friction and the speed that smooths both guide frictions
  (``G_GUIDE_B``, ``G_GUIDE_V``).

``minv`` is the inverse of the body's 3x3 mass matrix (heave, roll, pitch).
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Per-corner coefficient columns of ``cp`` (see the module docstring).
C_X, C_Y, C_PSI, C_KS, C_CS, C_KT, C_MU, C_F0 = range(8)
C_REB, C_COMP, C_KNEE, C_DRATIO = range(8, 12)
C_SIGMA0, C_FC, C_FS, C_VS = range(12, 16)
C_BSC, C_BSK, C_BSS, C_RBC = range(16, 20)
C_FMIN, C_K2, C_ZRATE, C_TSOFT = range(20, 24)
C_CT, C_GUIDE = range(24, 26)
NCP = 26
#: Global coefficient columns of ``gp``.
G_ARB_F, G_ARB_R, G_PLAY, G_ME, G_XE, G_KE, G_CE, G_MMODE, G_KETA, G_CETA = range(10)
G_GAIN, G_TAU, G_GUIDE_B, G_GUIDE_V = range(10, 14)
NGP = 14
#: Solid stiffness of a bump stop beyond its stroke (N/m).
SOLID = 1e6

#: Layout of the emulator's state vector.
N_GEN = 9          # z_b, phi, theta, z_u x4, z_e, eta
I_BRISTLE = 2 * N_GEN     # 4 friction bristles
I_CARCASS = I_BRISTLE + 4  # 4 carcass dashpots
I_ACTUATOR = I_CARCASS + 4  # 4 lagged actuator forces
N_STATE = I_ACTUATOR + 4


@numba.njit(cache=True)
def stop_force(pen, k, stroke):  # pragma: no cover - jitted
    if pen <= stroke:
        return k * pen * pen
    over = pen - stroke
    return k * stroke * stroke + (2.0 * k * stroke + SOLID) * over


@numba.njit(cache=True)
def rhs(y, zr, dzr, u, cp, gp, minv, out):  # pragma: no cover - jitted
    zb, ph, th, ze, eta = y[0], y[1], y[2], y[7], y[8]
    dzb, dph, dth, dze, deta = y[9], y[10], y[11], y[16], y[17]
    force = np.empty(4)
    travel = np.empty(4)
    for i in range(4):
        zs = zb + cp[i, C_Y] * ph - cp[i, C_X] * th + cp[i, C_PSI] * eta
        dzs = dzb + cp[i, C_Y] * dph - cp[i, C_X] * dth + cp[i, C_PSI] * deta
        d = y[3 + i] - zs
        v = y[12 + i] - dzs
        travel[i] = d
        f = cp[i, C_KS] * d
        # Damper: blow-off knee, then compression/rebound ratios.
        av = abs(v)
        knee = cp[i, C_KNEE]
        if av > knee:
            fd = cp[i, C_CS] * (knee + cp[i, C_DRATIO] * (av - knee))
            if v < 0.0:
                fd = -fd
        else:
            fd = cp[i, C_CS] * v
        if v > 0.0:
            fd *= cp[i, C_COMP]
        else:
            fd *= cp[i, C_REB]
        f += fd
        # LuGre strut friction (bristle deflection y[I_BRISTLE + i]).
        s0 = cp[i, C_SIGMA0]
        if s0 > 0.0:
            ratio = v / cp[i, C_VS]
            g = cp[i, C_FC] + (cp[i, C_FS] - cp[i, C_FC]) * math.exp(-ratio * ratio)
            bristle = y[I_BRISTLE + i]
            out[I_BRISTLE + i] = v - s0 * av * bristle / g
            f += s0 * bristle
        else:
            out[I_BRISTLE + i] = 0.0
        # Bump stops.
        if cp[i, C_BSK] > 0.0:
            pen = d - cp[i, C_BSC]
            if pen > 0.0:
                f += stop_force(pen, cp[i, C_BSK], cp[i, C_BSS])
            pen = -d - cp[i, C_RBC]
            if pen > 0.0:
                f -= stop_force(pen, cp[i, C_BSK], cp[i, C_BSS])
        # Actuator: the command scaled by the gain, through a first-order lag if any.
        tau = gp[G_TAU]
        if tau > 0.0:
            fa = y[I_ACTUATOR + i]
            out[I_ACTUATOR + i] = (gp[G_GAIN] * u[i] - fa) / tau
        else:
            fa = gp[G_GAIN] * u[i]
            out[I_ACTUATOR + i] = 0.0
        force[i] = f + fa
    # Anti-roll bars on the differential travel, with bushing free play.
    play = gp[G_PLAY]
    for axle in range(2):
        k = gp[G_ARB_F + axle]
        if k > 0.0:
            e = travel[2 * axle] - travel[2 * axle + 1]
            if play > 0.0:
                e = e - play * math.tanh(e / play)
            force[2 * axle] += k * e
            force[2 * axle + 1] -= k * e
    qz = 0.0
    # Roll moment summed per axle and pitch moment per side: mirrored corners (a left-right or
    # front-rear symmetric motion, as a reduced layout runs) then cancel exactly.
    qphi = (cp[0, C_Y] * force[0] + cp[1, C_Y] * force[1]) + (
        cp[2, C_Y] * force[2] + cp[3, C_Y] * force[3])
    qth = -((cp[0, C_X] * force[0] + cp[2, C_X] * force[2]) + (
        cp[1, C_X] * force[1] + cp[3, C_X] * force[3]))
    qeta = 0.0
    for i in range(4):
        qz += force[i]
        qeta += cp[i, C_PSI] * force[i]
        deflection = zr[i] - y[3 + i]
        tire = cp[i, C_KT] * deflection
        if cp[i, C_CT] > 0.0:
            tire += cp[i, C_CT] * (dzr[i] - y[12 + i])
        k2 = cp[i, C_K2]
        if k2 > 0.0:
            stretch = deflection - y[I_CARCASS + i]
            tire += k2 * stretch
            out[I_CARCASS + i] = cp[i, C_ZRATE] * stretch
        else:
            out[I_CARCASS + i] = 0.0
        fmin = cp[i, C_FMIN]
        if fmin > -1e300:
            # Unilateral contact: total load fades to fmin over the softness band.
            excess = tire + cp[i, C_F0] - fmin
            band = cp[i, C_TSOFT]
            load = max(excess, 0.0)
            if band > 0.0:
                load += band * math.log1p(math.exp(-abs(excess) / band))
            tire = fmin + load - cp[i, C_F0]
        wheel = tire - force[i]
        if cp[i, C_GUIDE] > 0.0:
            # Smoothed Coulomb friction of the wheel (plate) on its guide: absolute velocity.
            wheel -= cp[i, C_GUIDE] * math.tanh(y[12 + i] / gp[G_GUIDE_V])
        out[12 + i] = wheel / cp[i, C_MU]
    # Engine on mounts at (x_e, 0).
    if gp[G_ME] > 0.0:
        xe = gp[G_XE]
        mount = gp[G_KE] * (ze - zb + xe * th) + gp[G_CE] * (dze - dzb + xe * dth)
        qz += mount
        qth -= xe * mount
        out[16] = -mount / gp[G_ME]
    else:
        out[16] = 0.0
    if gp[G_GUIDE_B] > 0.0:
        # The body (plate) on its guide at the CG: heave only, absolute velocity.
        qz -= gp[G_GUIDE_B] * math.tanh(dzb / gp[G_GUIDE_V])
    if gp[G_MMODE] > 0.0:
        out[17] = (qeta - gp[G_KETA] * eta - gp[G_CETA] * deta) / gp[G_MMODE]
    else:
        out[17] = 0.0
    for r in range(3):
        out[9 + r] = minv[r, 0] * qz + minv[r, 1] * qphi + minv[r, 2] * qth
    for r in range(N_GEN):
        out[r] = y[N_GEN + r]


@numba.njit(cache=True)
def integrate(y0, road, f_start, f_mid, f_end, nsub, store_every, step, cp, gp,
              minv):  # pragma: no cover - jitted
    # road: (2 * nfine + 1, 4) on the half-substep grid, linear in time over each substep (its
    # rate is the substep's slope); forces in force at each substep's start (right limit,
    # nfine + 1 rows: the last is just after the end), middle and end (left limit), (nfine, 4).
    nfine = f_mid.shape[0]
    nout = nfine // store_every + 1
    ny = y0.shape[0]
    nc = road.shape[1]
    states = np.empty((nout, ny))
    rates = np.empty((nout, ny))
    y = y0.copy()
    k1 = np.empty(ny)
    k2 = np.empty(ny)
    k3 = np.empty(ny)
    k4 = np.empty(ny)
    tmp = np.empty(ny)
    slope = np.zeros(nc)
    rhs(y, road[0], slope, f_start[0], cp, gp, minv, k1)
    states[0] = y
    rates[0] = k1
    slot = 1
    for j in range(nfine):
        for c in range(nc):
            slope[c] = (road[2 * j + 2, c] - road[2 * j, c]) / step
        rhs(y, road[2 * j], slope, f_start[j], cp, gp, minv, k1)
        for m in range(ny):
            tmp[m] = y[m] + 0.5 * step * k1[m]
        rhs(tmp, road[2 * j + 1], slope, f_mid[j], cp, gp, minv, k2)
        for m in range(ny):
            tmp[m] = y[m] + 0.5 * step * k2[m]
        rhs(tmp, road[2 * j + 1], slope, f_mid[j], cp, gp, minv, k3)
        for m in range(ny):
            tmp[m] = y[m] + step * k3[m]
        rhs(tmp, road[2 * j + 2], slope, f_end[j], cp, gp, minv, k4)
        for m in range(ny):
            y[m] += step / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
        if (j + 1) % store_every == 0:
            # Rates just after the stored instant; the road rate is the slope of the substep
            # that ends there (the convention of the core's Stepper).
            rhs(y, road[2 * j + 2], slope, f_start[j + 1], cp, gp, minv, k1)
            states[slot] = y
            rates[slot] = k1
            slot += 1
    return states, rates


__all__ = ['C_BSC', 'C_BSK', 'C_BSS', 'C_COMP', 'C_CS', 'C_CT', 'C_DRATIO', 'C_F0', 'C_FC',
           'C_FMIN', 'C_FS', 'C_GUIDE', 'C_K2', 'C_KNEE', 'C_KS', 'C_KT', 'C_MU', 'C_PSI',
           'C_RBC', 'C_REB', 'C_SIGMA0', 'C_TSOFT', 'C_VS', 'C_X', 'C_Y', 'C_ZRATE', 'G_ARB_F',
           'G_ARB_R', 'G_CE', 'G_CETA', 'G_GAIN', 'G_GUIDE_B', 'G_GUIDE_V', 'G_KE', 'G_KETA',
           'G_ME', 'G_MMODE', 'G_PLAY', 'G_TAU', 'G_XE', 'I_ACTUATOR', 'I_BRISTLE', 'I_CARCASS',
           'NCP', 'NGP', 'N_GEN', 'N_STATE', 'SOLID', 'integrate', 'rhs', 'stop_force']
