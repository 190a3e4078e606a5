"""
An independent reference of the 7-DOF ride model, derived with Lagrange's equations.

The tests compare :mod:`ride7dof_ros.core.model` against the matrices derived here from the kinetic
energy, the potential energy of the springs and tires and Rayleigh's dissipation function,
with the body corner heights taken from the exact rotation ``R = Ry(theta) Rx(phi)`` (x
forward, y left, z up; theta nose down +) and linearised by differentiation at rest. Nothing
here uses the package's matrices.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

CORNER_SIGNS = ((1, 1), (1, -1), (-1, 1), (-1, -1))  # (front +1 / rear -1, left +1 / right -1)


@functools.lru_cache(maxsize=1)
def _derivation():
    mb, ixx, iyy, lf, lr, half = sp.symbols('m_b I_xx I_yy l_f l_r h', positive=True)
    mu = sp.symbols('mu_1:5', positive=True)
    ks = sp.symbols('k_s1:5', positive=True)
    cs = sp.symbols('c_s1:5', nonnegative=True)
    kt = sp.symbols('k_t1:5', positive=True)
    q = sp.symbols('z_b phi theta z_u1:5')
    qd = sp.symbols('dz_b dphi dtheta dz_u1:5')
    zr = sp.symbols('z_r1:5')
    u = sp.symbols('u_1:5')
    zb, phi, theta = q[:3]
    dzb, dphi, dtheta = qd[:3]
    # Exact height of the body point (x, y, 0) after R = Ry(theta) Rx(phi), plus heave.
    corners = [(lf if fx > 0 else -lr, half * sy) for fx, sy in CORNER_SIGNS]
    z_s = [zb - x * sp.sin(theta) + y * sp.sin(phi) * sp.cos(theta) for x, y in corners]
    # Velocities by the chain rule along q(t).
    dz_s = [sum(sp.diff(z, qi) * dqi for qi, dqi in zip(q, qd)) for z in z_s]
    z_u, dz_u = q[3:], qd[3:]
    kinetic = (mb * dzb ** 2 + ixx * dphi ** 2 + iyy * dtheta ** 2
               + sum(m * v ** 2 for m, v in zip(mu, dz_u))) / 2
    potential = sum(k * (zu - zs) ** 2 for k, zu, zs in zip(ks, z_u, z_s)) / 2 \
        + sum(k * (r - zu) ** 2 for k, r, zu in zip(kt, zr, z_u)) / 2
    dissipation = sum(c * (v - w) ** 2 for c, v, w in zip(cs, dz_u, dz_s)) / 2
    # Virtual work of the actuators: u pushes the body point up and the wheel down.
    work = sum(f * (zs - zu) for f, zs, zu in zip(u, z_s, z_u))
    rest = {s: 0 for s in q + qd + zr + u}
    mass = sp.Matrix(7, 7, lambda i, j: sp.diff(kinetic, qd[i], qd[j]).subs(rest))
    stiff = sp.Matrix(7, 7, lambda i, j: sp.diff(potential, q[i], q[j]).subs(rest))
    damp = sp.Matrix(7, 7, lambda i, j: sp.diff(dissipation, qd[i], qd[j]).subs(rest))
    road = sp.Matrix(7, 4, lambda i, j: -sp.diff(potential, q[i], zr[j]).subs(rest))
    act = sp.Matrix(7, 4, lambda i, j: sp.diff(work, q[i], u[j]).subs(rest))
    symbols = (mb, ixx, iyy, lf, lr, half) + mu + ks + cs + kt
    return {name: sp.lambdify(symbols, matrix, 'numpy')
            for name, matrix in (('M', mass), ('K', stiff), ('C', damp), ('Br', road),
                                 ('Bu', act))}


def matrices(p) -> dict[str, np.ndarray]:
    """
    Return ``M, K, C, Br, Bu`` of ``M qdd + C qd + K q = Br z_r + Bu u`` for vehicle ``p``.

    ``p`` is a :class:`ride7dof_ros.core.vehicle.VehicleParams`; only its scalar fields are read.
    """
    front = (p.mu_front, p.mu_front, p.mu_rear, p.mu_rear)
    values = ((p.mass, p.ixx, p.iyy, p.l_f, p.wheelbase - p.l_f, p.track / 2) + front
              + (p.ks_front, p.ks_front, p.ks_rear, p.ks_rear)
              + (p.cs_front, p.cs_front, p.cs_rear, p.cs_rear)
              + (p.kt_front, p.kt_front, p.kt_rear, p.kt_rear))
    return {name: np.array(f(*values), dtype=float) for name, f in _derivation().items()}


def state_space(p) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(A, B)`` of ``dx/dt = A x + B [z_r, u]`` with ``x = [q, qd]``."""
    m = matrices(p)
    m_inv = np.linalg.inv(m['M'])
    a = np.block([[np.zeros((7, 7)), np.eye(7)], [-m_inv @ m['K'], -m_inv @ m['C']]])
    b = np.vstack([np.zeros((7, 8)), m_inv @ np.hstack([m['Br'], m['Bu']])])
    return a, b


def energy(p, x: np.ndarray) -> np.ndarray:
    """
    Return the mechanical energy (J) of states ``x`` (..., 14) on a flat road at zero.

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
