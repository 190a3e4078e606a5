"""
The linear 7-DOF full-vehicle ride model, as matrices and update/output functions.

Equations (1)-(9) of the seed paper, written with the signs of ``shared/INTERFACE.md``.
Generalised coordinates are deviations from static equilibrium::

    q = [z_b, phi, theta, z_u_fl, z_u_fr, z_u_rl, z_u_rr]

The body point above corner i (at x_i, y_i from the CG) moves by ``z_s_i = z_b + y_i phi -
x_i theta`` (``theta`` nose down +), so ``z_s = T q_b`` with the corner map ``T = [1, y_i,
-x_i]``. The suspension force on the body at corner i is ``F_i = ks_i (z_u_i - z_s_i) + cs_i
(dz_u_i - dz_s_i) + u_i`` and the wheel feels ``-F_i`` plus the tire force ``kt_i (z_r_i -
z_u_i)``. By virtual work the body's generalised forces are ``T^T F`` (heave: sum F_i, eq. 1;
roll: sum y_i F_i, eq. 2; pitch: -sum x_i F_i, eq. 3) and the wheels' are ``-F + Kt (z_r -
z_u)`` (eqs. 4-7), so::

    M qdd + C qd + K q = B_r z_r + B_u u

with ``M = diag(M_b, I_xx, I_yy, m_u)``, ``K = [[T' Ks T, -T' Ks], [-Ks T, Ks + Kt]]``, ``C``
of the same shape with ``Cs`` and no tire term, ``B_r = [0; Kt]`` and ``B_u = [T'; -I]``.
The state is ``x = [q, qd]`` (14 states) and the input ``w = [z_r (4), u (4)]``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from ride7dof_ros.core.vehicle import CORNERS, VehicleParams
from ride7dof_ros.errors import ParameterError

#: Names of the generalised coordinates, in state order.
COORDINATES = ('z_b', 'phi', 'theta') + tuple(f'z_u_{c}' for c in CORNERS)
#: Names of the 14 states: coordinates, then their rates.
STATES = COORDINATES + tuple(f'd{name}' for name in COORDINATES)
#: Names of the 8 inputs: road heights under the tires, then actuator forces.
INPUTS = tuple(f'z_r_{c}' for c in CORNERS) + tuple(f'u_{c}' for c in CORNERS)
N_Q = len(COORDINATES)
N_X = len(STATES)
N_W = len(INPUTS)


class RideModel:
    """
    Continuous-time linear 7-DOF ride model built from :class:`VehicleParams`.

    Parameters
    ----------
    params : VehicleParams
        The vehicle.

    Attributes
    ----------
    mass_matrix, damping_matrix, stiffness_matrix : ndarray, shape (7, 7)
        ``M``, ``C`` and ``K`` of ``M qdd + C qd + K q = B_r z_r + B_u u``.
    road_matrix, actuator_matrix : ndarray, shape (7, 4)
        ``B_r`` and ``B_u``.
    corner_map : ndarray, shape (4, 3)
        ``T``: body corner heights ``z_s = T [z_b, phi, theta]``.
    a, b : ndarray
        State-space matrices of ``dx/dt = a x + b w`` (14 x 14, 14 x 8).
    """

    def __init__(self, params: VehicleParams | None = None) -> None:
        self.params = params if params is not None else VehicleParams()
        p = self.params
        t_map = np.column_stack([np.ones(4), p.corner_y, -p.corner_x])
        ks, cs, kt = np.diag(p.ks), np.diag(p.cs), np.diag(p.kt)
        self.corner_map = t_map
        self.mass_matrix = np.diag(np.concatenate([[p.mass, p.ixx, p.iyy], p.unsprung_mass]))
        self.stiffness_matrix = np.block([[t_map.T @ ks @ t_map, -t_map.T @ ks],
                                          [-ks @ t_map, ks + kt]])
        self.damping_matrix = np.block([[t_map.T @ cs @ t_map, -t_map.T @ cs],
                                        [-cs @ t_map, cs]])
        self.road_matrix = np.vstack([np.zeros((3, 4)), kt])
        self.actuator_matrix = np.vstack([t_map.T, -np.eye(4)])
        m_inv = np.diag(1.0 / np.diag(self.mass_matrix))
        self.a = np.block([[np.zeros((N_Q, N_Q)), np.eye(N_Q)],
                           [-m_inv @ self.stiffness_matrix, -m_inv @ self.damping_matrix]])
        self.b = np.vstack([np.zeros((N_Q, N_W)),
                            m_inv @ np.hstack([self.road_matrix, self.actuator_matrix])])
        # Accelerations qdd = acc_x @ x + acc_w @ w, the lower half of a and b.
        self.acc_x = self.a[N_Q:]
        self.acc_w = self.b[N_Q:]

    def update(self, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Return ``dx/dt`` for states ``x`` (..., 14) and inputs ``w`` (..., 8)."""
        return x @ self.a.T + w @ self.b.T

    def accelerations(self, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Return ``qdd`` (..., 7) for states ``x`` (..., 14) and inputs ``w`` (..., 8)."""
        return x @ self.acc_x.T + w @ self.acc_w.T

    def equilibrium(self, road: np.ndarray, forces: np.ndarray | None = None) -> np.ndarray:
        """
        Return the state at rest on constant road heights and actuator forces.

        With a flat road at zero and no force this is the zero state (states are deviations from
        static equilibrium under gravity).
        """
        forces = np.zeros(4) if forces is None else np.asarray(forces, dtype=float)
        rhs = self.road_matrix @ np.asarray(road, dtype=float) + self.actuator_matrix @ forces
        q = np.linalg.solve(self.stiffness_matrix, rhs)
        return np.concatenate([q, np.zeros(N_Q)])

    def static_loads(self) -> dict[str, np.ndarray]:
        """
        Return the static loads and deflections under gravity, per corner.

        Keys: ``spring_force`` (N, on each suspension spring), ``tire_force`` (N),
        ``spring_sag`` and ``tire_sag`` (m, compression from the unloaded length).
        """
        p = self.params
        g = p.gravity
        # Static axle loads from the moment balance about the CG (60/40 for the nominal car).
        front = p.mass * g * p.l_r / p.wheelbase / 2.0
        rear = p.mass * g * p.l_f / p.wheelbase / 2.0
        spring = np.array([front, front, rear, rear])
        tire = spring + p.unsprung_mass * g
        return {'spring_force': spring, 'tire_force': tire,
                'spring_sag': spring / p.ks, 'tire_sag': tire / p.kt}

    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the undamped natural frequencies (Hz, ascending) and mode shapes (columns).

        Solves the generalised symmetric eigenproblem ``K v = w^2 M v``.
        """
        eigvals, vectors = scipy.linalg.eigh(self.stiffness_matrix, self.mass_matrix)
        return np.sqrt(np.maximum(eigvals, 0.0)) / (2.0 * np.pi), vectors

    def discretize(self, dt: float) -> DiscreteModel:
        """Return the exact discretisation for a step ``dt`` (s), see :class:`DiscreteModel`."""
        return DiscreteModel.from_continuous(self.a, self.b, dt)


@dataclasses.dataclass(frozen=True)
class DiscreteModel:
    """
    Exact discretisation of ``dx/dt = a x + b w`` for inputs linear in time over a step.

    ``x[k+1] = phi x[k] + gamma0 w[k] + gamma1 w[k+1]`` is exact when ``w`` varies linearly
    from ``w[k]`` to ``w[k+1]`` over the step (first-order hold: the road of INTERFACE.md); an
    input held constant over the step (zero-order hold: an actuator command) is the special case
    ``w[k+1] = w[k]``. The only error is the round-off of the matrix exponential.

    Attributes
    ----------
    dt : float
        Step (s).
    phi : ndarray, shape (14, 14)
    gamma0, gamma1 : ndarray, shape (14, 8)
    """

    dt: float
    phi: np.ndarray
    gamma0: np.ndarray
    gamma1: np.ndarray

    @classmethod
    def from_continuous(cls, a: np.ndarray, b: np.ndarray, dt: float) -> DiscreteModel:
        """Discretise with the block matrix exponential of ``[[a, b, 0], [0, 0, I/dt], 0]``."""
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0.0):
            raise ParameterError(f'time step must be a positive number of seconds, got {dt!r}')
        n, m = b.shape
        block = np.zeros((n + 2 * m, n + 2 * m))
        block[:n, :n] = a
        block[:n, n:n + m] = b
        block[n:n + m, n + m:] = np.eye(m) / dt
        expm = scipy.linalg.expm(block * dt)
        phi = expm[:n, :n]
        g1 = expm[:n, n:n + m]
        g2 = expm[:n, n + m:]
        return cls(float(dt), phi, g1 - g2, g2)

    def step(self, x: np.ndarray, w_now: np.ndarray, w_next: np.ndarray) -> np.ndarray:
        """Advance ``x`` by one step, inputs ``w_now`` at its start and ``w_next`` at its end."""
        return self.phi @ x + self.gamma0 @ w_now + self.gamma1 @ w_next
