# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
An independent reference of the ride models, derived with Lagrange's equations.

The tests compare :mod:`ride7dof_ros.core.model` against the matrices derived here from the kinetic
energy, the potential energy of the springs and tires and Rayleigh's dissipation function (the
suspension dampers and the tire damping ``ct (dz_r - dz_u)``), with the body corner heights
taken from the exact rotation ``R = Ry(theta) Rx(phi)`` (x forward, y left, z up; theta nose
down +) and linearised by differentiation at rest. The reduced layouts (half-pitch, half-roll,
quarter car) are derived the same way from their own energies: a body of their own mass and
inertia on one wheel per corner, not from the full car. Nothing here uses the package's
matrices.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

CORNER_SIGNS = ((1, 1), (1, -1), (-1, 1), (-1, -1))  # (front +1 / rear -1, left +1 / right -1)


def _lagrange(body, corners, n_body_symbols):
    """
    Linearised ``M, K, C, Br, Bd, Bu`` of a body on wheels, by Lagrange's equations.

    ``body`` are the body coordinates (heave first), ``corners`` a function of them giving the
    exact body point heights above each wheel; every wheel has its own mass, spring, damper,
    tire spring and tire damper symbols.
    """
    n = len(corners)
    mu = sp.symbols(f'mu_1:{n + 1}', positive=True)
    ks = sp.symbols(f'k_s1:{n + 1}', positive=True)
    cs = sp.symbols(f'c_s1:{n + 1}', nonnegative=True)
    kt = sp.symbols(f'k_t1:{n + 1}', positive=True)
    ct = sp.symbols(f'c_t1:{n + 1}', nonnegative=True)
    q = tuple(body) + sp.symbols(f'z_u1:{n + 1}')
    qd = tuple(sp.Symbol(f'd{s}') for s in q)
    zr = sp.symbols(f'z_r1:{n + 1}')
    dzr = sp.symbols(f'dz_r1:{n + 1}')
    u = sp.symbols(f'u_1:{n + 1}')
    z_s = list(corners)
    # Velocities by the chain rule along q(t).
    dz_s = [sum(sp.diff(z, qi) * dqi for qi, dqi in zip(q, qd)) for z in z_s]
    z_u, dz_u = q[len(body):], qd[len(body):]
    inertia = n_body_symbols
    kinetic = (sum(i * v ** 2 for i, v in zip(inertia, qd[:len(body)]))
               + sum(m * v ** 2 for m, v in zip(mu, dz_u))) / 2
    potential = sum(k * (zu - zs) ** 2 for k, zu, zs in zip(ks, z_u, z_s)) / 2 \
        + sum(k * (r - zu) ** 2 for k, r, zu in zip(kt, zr, z_u)) / 2
    dissipation = sum(c * (v - w) ** 2 for c, v, w in zip(cs, dz_u, dz_s)) / 2 \
        + sum(c * (r - v) ** 2 for c, r, v in zip(ct, dzr, dz_u)) / 2
    # Virtual work of the actuators: u pushes the body point up and the wheel down.
    work = sum(f * (zs - zu) for f, zs, zu in zip(u, z_s, z_u))
    rest = {s: 0 for s in q + qd + zr + dzr + u}
    nq = len(q)
    mass = sp.Matrix(nq, nq, lambda i, j: sp.diff(kinetic, qd[i], qd[j]).subs(rest))
    stiff = sp.Matrix(nq, nq, lambda i, j: sp.diff(potential, q[i], q[j]).subs(rest))
    damp = sp.Matrix(nq, nq, lambda i, j: sp.diff(dissipation, qd[i], qd[j]).subs(rest))
    road = sp.Matrix(nq, n, lambda i, j: -sp.diff(potential, q[i], zr[j]).subs(rest))
    rate = sp.Matrix(nq, n, lambda i, j: -sp.diff(dissipation, qd[i], dzr[j]).subs(rest))
    act = sp.Matrix(nq, n, lambda i, j: sp.diff(work, q[i], u[j]).subs(rest))
    symbols = mu + ks + cs + kt + ct
    return symbols, (('M', mass), ('K', stiff), ('C', damp), ('Br', road), ('Bd', rate),
                     ('Bu', act))


@functools.lru_cache(maxsize=None)
def _derivation(layout='full'):
    mb, ixx, iyy, lf, lr, half = sp.symbols('m_b I_xx I_yy l_f l_r h', positive=True)
    zb, phi, theta = sp.symbols('z_b phi theta')
    if layout == 'full':
        body, inertia = (zb, phi, theta), (mb, ixx, iyy)
        # Exact height of the body point (x, y, 0) after R = Ry(theta) Rx(phi), plus heave.
        points = [(lf if fx > 0 else -lr, half * sy) for fx, sy in CORNER_SIGNS]
        corners = [zb - x * sp.sin(theta) + y * sp.sin(phi) * sp.cos(theta) for x, y in points]
    elif layout == 'half_pitch':  # a body pitching in the x-z plane, wheels at +l_f, -l_r
        body, inertia = (zb, theta), (mb, iyy)
        corners = [zb - lf * sp.sin(theta), zb + lr * sp.sin(theta)]
    elif layout == 'half_roll':  # a body rolling in the y-z plane, wheels at +h, -h
        body, inertia = (zb, phi), (mb, ixx)
        corners = [zb + half * sp.sin(phi), zb - half * sp.sin(phi)]
    else:  # quarter: a body on one wheel
        body, inertia, corners = (zb,), (mb,), [zb]
    wheel_symbols, matrices_ = _lagrange(body, corners, inertia)
    symbols = (mb, ixx, iyy, lf, lr, half) + wheel_symbols
    return {name: sp.lambdify(symbols, matrix, 'numpy') for name, matrix in matrices_}


def _values(p, per_corner):
    lead = (p.mass, p.ixx, p.iyy, p.l_f, p.wheelbase - p.l_f, p.track / 2)
    wheels = ()
    for name in ('mu', 'ks', 'cs', 'kt', 'ct'):
        front, rear = getattr(p, f'{name}_front'), getattr(p, f'{name}_rear')
        wheels += tuple(front if axle == 'f' else rear for axle in per_corner)
    return lead + wheels


def matrices(p) -> dict[str, np.ndarray]:
    """
    Return ``M, K, C, Br, Bd, Bu`` of ``M qdd + C qd + K q = Br z_r + Bd dz_r + Bu u``.

    ``p`` is a full-layout :class:`ride7dof_ros.core.vehicle.VehicleParams`; only its scalar
    fields are read.
    """
    values = _values(p, 'ffrr')
    return {name: np.array(f(*values), dtype=float) for name, f in _derivation().items()}


def layout_matrices(p) -> dict[str, np.ndarray]:
    """
    Return the matrices of :func:`matrices` for a reduced layout, from its own energies.

    A half-pitch car has the front and rear values at its wheels, a half-roll and a quarter car
    the (equal) front values.
    """
    per_corner = {'full': 'ffrr', 'half_pitch': 'fr', 'half_roll': 'ff', 'quarter': 'f'}
    values = _values(p, per_corner[p.layout])
    return {name: np.array(f(*values), dtype=float)
            for name, f in _derivation(p.layout).items()}


def state_space(p) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(A, B)`` of ``dx/dt = A x + B [z_r, u] + E d[z_r, u]/dt``, ``x = [q, qd]``."""
    return state_space_e(p)[:2]


def state_space_e(p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(A, B, E)`` of ``dx/dt = A x + B [z_r, u] + E d[z_r, u]/dt`` (any layout)."""
    m = matrices(p) if p.layout == 'full' else layout_matrices(p)
    n, nc = m['Br'].shape
    m_inv = np.linalg.inv(m['M'])
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-m_inv @ m['K'], -m_inv @ m['C']]])
    b = np.vstack([np.zeros((n, 2 * nc)), m_inv @ np.hstack([m['Br'], m['Bu']])])
    e = np.vstack([np.zeros((n, 2 * nc)), m_inv @ np.hstack([m['Bd'], np.zeros((n, nc))])])
    return a, b, e


def energy(p, x: np.ndarray) -> np.ndarray:
    """
    Return the mechanical energy, in J, of states ``x`` (..., 14) on a flat road at zero.

    Kinetic energy of the body and the wheels plus the potential energy of the suspension
    springs (``ks (z_u - z_s)^2 / 2``) and the tires (``kt z_u^2 / 2``), written out by hand;
    gravity's work is balanced by the static preload, as the states are deviations from it.
    """
    mu = np.array([p.mu_front, p.mu_front, p.mu_rear, p.mu_rear])
    ks = np.array([p.ks_front, p.ks_front, p.ks_rear, p.ks_rear])
    kt = np.array([p.kt_front, p.kt_front, p.kt_rear, p.kt_rear])
    q, qd = x[..., :7], x[..., 7:]
    kinetic = 0.5 * (p.mass * qd[..., 0] ** 2 + p.ixx * qd[..., 1] ** 2
                     + p.iyy * qd[..., 2] ** 2 + (mu * qd[..., 3:] ** 2).sum(axis=-1))
    travel = q[..., 3:] - corner_heights(p, q)
    potential = 0.5 * ((ks * travel ** 2).sum(axis=-1) + (kt * q[..., 3:] ** 2).sum(axis=-1))
    return kinetic + potential


def corner_heights(p, q: np.ndarray) -> np.ndarray:
    """Return the linearised body corner heights ``z_b + y phi - x theta`` (..., 4)."""
    out = []
    for fx, sy in CORNER_SIGNS:
        x = p.l_f if fx > 0 else -(p.wheelbase - p.l_f)
        y = sy * p.track / 2
        out.append(q[..., 0] + y * q[..., 1] - x * q[..., 2])
    return np.stack(out, axis=-1)
