"""
The test vehicle's equations of motion, jitted with numba: a right-hand side and an RK4 loop.

State ``y`` (:data:`N_STATE` values): the :data:`N_GEN` generalised coordinates ``[z_b, phi,
theta, z_u_fl, z_u_fr, z_u_rl, z_u_rr, z_e, eta]`` (body, wheels, engine on its mounts, body
bending mode), their rates, then 4 strut-friction bristle deflections (LuGre) and 4 tire-carcass
dashpot deflections.

The coefficients come in two arrays so that numba sees plain floats:

- ``cp`` (4 corners x :data:`NCP`), per corner, columns named ``C_*``: position (``C_X``,
  ``C_Y``) and bending-mode shape (``C_PSI``); spring, damper, tire, unsprung mass and static
  tire load (``C_KS``, ``C_CS``, ``C_KT``, ``C_MU``, ``C_F0``); damper rebound and compression
  ratios, blow-off knee speed and slope ratio beyond it (``C_REB``, ``C_COMP``, ``C_KNEE``,
  ``C_DRATIO``); LuGre bristle stiffness, Coulomb and static friction, Stribeck speed
  (``C_SIGMA0``, ``C_FC``, ``C_FS``, ``C_VS``); bump-stop clearance, progression, stroke to
  solid and rebound-stop clearance (``C_BSC``, ``C_BSK``, ``C_BSS``, ``C_RBC``); least tire
  load, carcass stiffness and relaxation rate, contact softness (``C_FMIN``, ``C_K2``,
  ``C_ZRATE``, ``C_TSOFT``).
- ``gp`` (:data:`NGP`), global, columns named ``G_*``: front and rear anti-roll bar rates and
  their free play (``G_ARB_F``, ``G_ARB_R``, ``G_PLAY``); engine mass, position, mount stiffness
  and damping (``G_ME``, ``G_XE``, ``G_KE``, ``G_CE``); bending modal mass, stiffness, damping
  (``G_MMODE``, ``G_KETA``, ``G_CETA``).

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
NCP = 24
#: Global coefficient columns of ``gp``.
G_ARB_F, G_ARB_R, G_PLAY, G_ME, G_XE, G_KE, G_CE, G_MMODE, G_KETA, G_CETA = range(10)
NGP = 10
#: Solid stiffness of a bump stop beyond its stroke (N/m).
SOLID = 1e6

#: Layout of the emulator's state vector.
N_GEN = 9          # z_b, phi, theta, z_u x4, z_e, eta
N_STATE = 2 * N_GEN + 8   # + 4 friction bristles + 4 carcass dashpots


@numba.njit(cache=True)
def stop_force(pen, k, stroke):  # pragma: no cover - jitted
    if pen <= stroke:
        return k * pen * pen
    over = pen - stroke
    return k * stroke * stroke + (2.0 * k * stroke + SOLID) * over


@numba.njit(cache=True)
def rhs(y, zr, u, cp, gp, minv, out):  # pragma: no cover - jitted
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
        # LuGre strut friction (bristle deflection y[18 + i]).
        s0 = cp[i, C_SIGMA0]
        if s0 > 0.0:
            ratio = v / cp[i, C_VS]
            g = cp[i, C_FC] + (cp[i, C_FS] - cp[i, C_FC]) * math.exp(-ratio * ratio)
            bristle = y[18 + i]
            out[18 + i] = v - s0 * av * bristle / g
            f += s0 * bristle
        else:
            out[18 + i] = 0.0
        # Bump stops.
        if cp[i, C_BSK] > 0.0:
            pen = d - cp[i, C_BSC]
            if pen > 0.0:
                f += stop_force(pen, cp[i, C_BSK], cp[i, C_BSS])
            pen = -d - cp[i, C_RBC]
            if pen > 0.0:
                f -= stop_force(pen, cp[i, C_BSK], cp[i, C_BSS])
        force[i] = f + u[i]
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
    qphi = 0.0
    qth = 0.0
    qeta = 0.0
    for i in range(4):
        qz += force[i]
        qphi += cp[i, C_Y] * force[i]
        qth -= cp[i, C_X] * force[i]
        qeta += cp[i, C_PSI] * force[i]
        deflection = zr[i] - y[3 + i]
        tire = cp[i, C_KT] * deflection
        k2 = cp[i, C_K2]
        if k2 > 0.0:
            stretch = deflection - y[22 + i]
            tire += k2 * stretch
            out[22 + i] = cp[i, C_ZRATE] * stretch
        else:
            out[22 + i] = 0.0
        fmin = cp[i, C_FMIN]
        if fmin > -1e300:
            # Unilateral contact: total load fades to fmin over the softness band.
            excess = tire + cp[i, C_F0] - fmin
            band = cp[i, C_TSOFT]
            load = max(excess, 0.0)
            if band > 0.0:
                load += band * math.log1p(math.exp(-abs(excess) / band))
            tire = fmin + load - cp[i, C_F0]
        out[12 + i] = (tire - force[i]) / cp[i, C_MU]
    # Engine on mounts at (x_e, 0).
    if gp[G_ME] > 0.0:
        xe = gp[G_XE]
        mount = gp[G_KE] * (ze - zb + xe * th) + gp[G_CE] * (dze - dzb + xe * dth)
        qz += mount
        qth -= xe * mount
        out[16] = -mount / gp[G_ME]
    else:
        out[16] = 0.0
    if gp[G_MMODE] > 0.0:
        out[17] = (qeta - gp[G_KETA] * eta - gp[G_CETA] * deta) / gp[G_MMODE]
    else:
        out[17] = 0.0
    for r in range(3):
        out[9 + r] = minv[r, 0] * qz + minv[r, 1] * qphi + minv[r, 2] * qth
    for r in range(N_GEN):
        out[r] = y[N_GEN + r]


@numba.njit(cache=True)
def integrate(y0, road, forces, dt, nsub, store_every, cp, gp, minv):  # pragma: no cover
    # road: (2 * nsub * (n - 1) + 1, 4) on the half-substep grid; forces: (n, 4), held.
    n = forces.shape[0]
    nfine = (n - 1) * nsub
    nout = nfine // store_every + 1
    ny = y0.shape[0]
    states = np.empty((nout, ny))
    rates = np.empty((nout, ny))
    y = y0.copy()
    k1 = np.empty(ny)
    k2 = np.empty(ny)
    k3 = np.empty(ny)
    k4 = np.empty(ny)
    tmp = np.empty(ny)
    step = dt / nsub
    rhs(y, road[0], forces[0], cp, gp, minv, k1)
    states[0] = y
    rates[0] = k1
    slot = 1
    for j in range(nfine):
        k = j // nsub
        u = forces[k]
        rhs(y, road[2 * j], u, cp, gp, minv, k1)
        for m in range(ny):
            tmp[m] = y[m] + 0.5 * step * k1[m]
        rhs(tmp, road[2 * j + 1], u, cp, gp, minv, k2)
        for m in range(ny):
            tmp[m] = y[m] + 0.5 * step * k2[m]
        rhs(tmp, road[2 * j + 1], u, cp, gp, minv, k3)
        for m in range(ny):
            tmp[m] = y[m] + step * k3[m]
        rhs(tmp, road[2 * j + 2], u, cp, gp, minv, k4)
        for m in range(ny):
            y[m] += step / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
        if (j + 1) % store_every == 0:
            knext = (j + 1) // nsub
            rhs(y, road[2 * j + 2], forces[min(knext, n - 1)], cp, gp, minv, k1)
            states[slot] = y
            rates[slot] = k1
            slot += 1
    return states, rates


__all__ = ['C_BSC', 'C_BSK', 'C_BSS', 'C_COMP', 'C_CS', 'C_DRATIO', 'C_F0', 'C_FC', 'C_FMIN',
           'C_FS', 'C_K2', 'C_KNEE', 'C_KS', 'C_KT', 'C_MU', 'C_PSI', 'C_RBC', 'C_REB',
           'C_SIGMA0', 'C_TSOFT', 'C_VS', 'C_X', 'C_Y', 'C_ZRATE', 'G_ARB_F', 'G_ARB_R', 'G_CE',
           'G_CETA', 'G_KE', 'G_KETA', 'G_ME', 'G_MMODE', 'G_PLAY', 'G_XE', 'NCP', 'NGP',
           'N_GEN', 'N_STATE', 'SOLID', 'integrate', 'rhs', 'stop_force']
