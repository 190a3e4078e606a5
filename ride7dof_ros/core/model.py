# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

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

Tire damping ``ct`` adds ``ct_i (dz_r_i - dz_u_i)`` to the tire force: ``Ct`` joins the wheel
block of ``C`` and the road rate enters through ``B_d = [0; Ct]``, so that ``dx/dt = a x + b w
+ e dw/dt`` with ``e = [0; M^-1 B_d | 0]``. With ``ct = 0`` (the default) ``e`` is zero and
nothing changes.

Reduced layouts (:mod:`ride7dof_ros.core.layout`) are the same equations restricted to a
subspace: with ``q_full = S q`` and the corner selection ``P`` (inputs ``z_r_full = P z_r``,
``u_full = P u``), Galerkin projection of the full car :meth:`VehicleParams.full_car` gives
``M = S' M_full S / n``, likewise ``C`` and ``K``, and ``B = S' B_full P / n`` for the ``n``
copies of the layout in the full car. The full car's subspace is invariant under inputs equal
at every member corner, so the reduced model is exact there, not an approximation.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from ride7dof_ros.core.sensors import (
    SensorLayout,
    full_sensor_layout,
    layout_channels,
)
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
#: Outputs of :meth:`RideModel.state_space` besides the sensor channels, per corner ``<c>``:
#: the body corner's vertical velocity ``dz_s`` (m/s), the travel rate ``dz_u - dz_s`` (m/s)
#: and the dynamic tire force ``K_t (z_r - z_u)`` (N).
EXTRA_OUTPUT_KINDS = ('vel_sprung', 'vel_travel', 'tire')


class RideModel:
    """
    Continuous-time linear ride model built from :class:`VehicleParams`, in its layout.

    Parameters
    ----------
    params : VehicleParams
        The vehicle; its ``layout`` fixes the coordinates and corners.

    Attributes
    ----------
    coordinates, states, inputs, corners : tuple of str
        Names, in order (:data:`COORDINATES`, :data:`STATES`, :data:`INPUTS` for the full car).
    n_q, n_x, n_w : int
        Numbers of coordinates, states and inputs (7, 14, 8 for the full car).
    mass_matrix, damping_matrix, stiffness_matrix : ndarray, shape (n_q, n_q)
        ``M``, ``C`` and ``K`` of ``M qdd + C qd + K q = B_r z_r + B_d dz_r + B_u u``.
    road_matrix, road_rate_matrix, actuator_matrix : ndarray, shape (n_q, n_corners)
        ``B_r``, ``B_d`` (tire damping) and ``B_u``.
    corner_map : ndarray, shape (n_corners, n_body)
        ``T``: body corner heights ``z_s = T q_body`` (``[1, y, -x]`` for the full car).
    a, b, e : ndarray
        State-space matrices of ``dx/dt = a x + b w + e dw/dt`` (n_x x n_x, n_x x n_w twice).
    """

    def __init__(self, params: VehicleParams | None = None) -> None:
        self.params = params if params is not None else VehicleParams()
        spec = self.params.layout_spec
        full = self.params.full_car()
        t_map = np.column_stack([np.ones(4), full.corner_y, -full.corner_x])
        ks, cs, kt, ct = (np.diag(full.ks), np.diag(full.cs), np.diag(full.kt),
                          np.diag(full.ct))
        mass = np.diag(np.concatenate([[full.mass, full.ixx, full.iyy], full.unsprung_mass]))
        stiffness = np.block([[t_map.T @ ks @ t_map, -t_map.T @ ks], [-ks @ t_map, ks + kt]])
        damping = np.block([[t_map.T @ cs @ t_map, -t_map.T @ cs], [-cs @ t_map, cs + ct]])
        road = np.vstack([np.zeros((3, 4)), kt])
        road_rate = np.vstack([np.zeros((3, 4)), ct])
        actuator = np.vstack([t_map.T, -np.eye(4)])
        if spec.name != 'full':
            sel, corners, n = spec.selection, spec.corner_selection, spec.copies
            mass, stiffness, damping = (sel.T @ m @ sel / n for m in (mass, stiffness, damping))
            road, road_rate, actuator = (sel.T @ m @ corners / n
                                         for m in (road, road_rate, actuator))
            t_map = t_map[list(spec.representatives)] @ spec.body_selection
        self.layout = spec
        self.coordinates, self.states, self.inputs = spec.coordinates, spec.states, spec.inputs
        self.corners = spec.corners
        self.n_q, self.n_x, self.n_w = len(spec.coordinates), len(spec.states), len(spec.inputs)
        self.corner_map = t_map
        self.mass_matrix = mass
        self.stiffness_matrix = stiffness
        self.damping_matrix = damping
        self.road_matrix = road
        self.road_rate_matrix = road_rate
        self.actuator_matrix = actuator
        n_q, n_w = self.n_q, self.n_w
        m_inv = np.diag(1.0 / np.diag(self.mass_matrix))
        self.a = np.block([[np.zeros((n_q, n_q)), np.eye(n_q)],
                           [-m_inv @ self.stiffness_matrix, -m_inv @ self.damping_matrix]])
        self.b = np.vstack([np.zeros((n_q, n_w)),
                            m_inv @ np.hstack([self.road_matrix, self.actuator_matrix])])
        self.e = np.zeros((self.n_x, n_w))
        self.e[n_q:, :n_w // 2] = m_inv @ self.road_rate_matrix
        # qdd = acc_x @ x + acc_w @ w (+ acc_dw @ dw/dt): the lower halves of a, b and e.
        self.acc_x = self.a[n_q:]
        self.acc_w = self.b[n_q:]
        self.acc_dw = self.e[n_q:]
        #: Whether any tire damping ``ct`` is set (the road rate then acts).
        self.has_tire_damping = bool(np.any(self.e))

    def update(self, x: np.ndarray, w: np.ndarray, dw: np.ndarray | None = None) -> np.ndarray:
        """Return ``dx/dt`` for states ``x`` (..., n_x), inputs ``w`` and their rates ``dw``."""
        out = x @ self.a.T + w @ self.b.T
        return out if dw is None or not self.has_tire_damping else out + dw @ self.e.T

    def accelerations(self, x: np.ndarray, w: np.ndarray,
                      dw: np.ndarray | None = None) -> np.ndarray:
        """
        Return ``qdd`` (..., n_q) for states ``x``, inputs ``w`` and input rates ``dw``.

        ``dw`` (the inputs' rate of change: the road's acts through tire damping) may be omitted,
        and is then taken as zero.
        """
        out = x @ self.acc_x.T + w @ self.acc_w.T
        return out if dw is None or not self.has_tire_damping else out + dw @ self.acc_dw.T

    def equilibrium(self, road: np.ndarray, forces: np.ndarray | None = None) -> np.ndarray:
        """
        Return the state at rest on constant road heights and actuator forces.

        With a flat road at zero and no force this is the zero state (states are deviations from
        static equilibrium under gravity).
        """
        forces = (np.zeros(len(self.corners)) if forces is None
                  else np.asarray(forces, dtype=float))
        rhs = self.road_matrix @ np.asarray(road, dtype=float) + self.actuator_matrix @ forces
        q = np.linalg.solve(self.stiffness_matrix, rhs)
        return np.concatenate([q, np.zeros(self.n_q)])

    def static_loads(self) -> dict[str, np.ndarray]:
        """
        Return the static loads and deflections under gravity, per corner.

        Keys: ``spring_force`` (N, on each suspension spring), ``tire_force`` (N),
        ``spring_sag`` and ``tire_sag`` (m, compression from the unloaded length). A reduced
        layout's corner carries what each of its member corners carries in
        :meth:`VehicleParams.full_car`.
        """
        p = self.params.full_car()
        g = p.gravity
        # Static axle loads from the moment balance about the CG (60/40 for the nominal car).
        front = p.mass * g * p.l_r / p.wheelbase / 2.0
        rear = p.mass * g * p.l_f / p.wheelbase / 2.0
        spring = np.array([front, front, rear, rear])
        tire = spring + p.unsprung_mass * g
        if self.layout.name != 'full':
            rep = list(self.layout.representatives)
            spring, tire = spring[rep], tire[rep]
        return {'spring_force': spring, 'tire_force': tire,
                'spring_sag': spring / self.params.ks, 'tire_sag': tire / self.params.kt}

    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the undamped natural frequencies (Hz, ascending) and mode shapes (columns).

        Solves the generalised symmetric eigenproblem ``K v = w^2 M v``.
        """
        eigvals, vectors = scipy.linalg.eigh(self.stiffness_matrix, self.mass_matrix)
        return np.sqrt(np.maximum(eigvals, 0.0)) / (2.0 * np.pi), vectors

    def state_space(self, sensors: SensorLayout | None = None,
                    outputs: tuple[str, ...] | None = None) -> StateSpace:
        """
        Return the model as ``dx/dt = A x + B w``, ``y = C x + D w`` with named signals.

        The states and inputs are :attr:`states` and :attr:`inputs` (``A`` = :attr:`a`, ``B`` =
        :attr:`b`). The outputs are the layout's sensor channels linearised about the static
        equilibrium, as deviations from their reading at rest (an accelerometer's ``+g`` taken
        off): for the sensor positions ``r`` of ``sensors`` (by default the IMU at the CG and the
        body accelerometers at the corner points), ``imu_ax = -g theta + r_z ddtheta``, ``imu_ay
        = g phi - r_z ddphi``, ``imu_az = ddz_b + r_y ddphi - r_x ddtheta``, ``imu_wx = dphi``,
        ``imu_wy = dtheta``, ``imu_wz = 0``, ``sprung_<c>`` as ``imu_az`` at the accelerometer,
        ``unsprung_<c> = ddz_u``, the displacements from the zero state; then the outputs of
        :data:`EXTRA_OUTPUT_KINDS`. ``outputs`` picks some of them, in the order given.
        Accelerations depend on the inputs, so ``D`` is not zero.

        Raises
        ------
        ParameterError
            With tire damping (the road's rate is then an input of its own, which this form
            has not), or for an output name the layout has not.
        """
        if self.has_tire_damping:
            raise ParameterError('the state space needs ct = 0: with tire damping the road '
                                 'rate acts as an input of its own')
        sensors = sensors if sensors is not None else SensorLayout()
        params = self.params
        full = params.full_car()
        spec = self.layout
        n_q = self.n_q
        sel = spec.selection if spec.name != 'full' else np.eye(N_Q)
        rep = list(spec.representatives)
        g = params.gravity
        # Each output as a row over the full car's [q, dq, qdd] (21), plus a tire's road term.

        def full_row(pos=None, vel=None, acc=None):
            out = np.zeros(3 * N_Q)
            for k, v in enumerate((pos, vel, acc)):
                if v is not None:
                    out[k * N_Q:(k + 1) * N_Q] = v
            return out

        def unit(i, scale=1.0):
            v = np.zeros(N_Q)
            v[i] = scale
            return v

        def point(r):  # vertical acceleration of a body point (rx, ry, rz): qdd row
            return unit(0) + unit(1, r[1]) + unit(2, -r[0])

        imu = np.asarray(full_sensor_layout(params, sensors).imu_position, dtype=float)
        sprung = full_sensor_layout(params, sensors).sprung_array(full)
        corner = np.column_stack([np.ones(4), full.corner_y, -full.corner_x])
        rows = {
            'imu_ax': full_row(pos=unit(2, -g), acc=unit(2, imu[2])),
            'imu_ay': full_row(pos=unit(1, g), acc=unit(1, -imu[2])),
            'imu_az': full_row(acc=point(imu)),
            'imu_wx': full_row(vel=unit(1)),
            'imu_wy': full_row(vel=unit(2)),
            'imu_wz': full_row(),
        }
        tire_w = {}
        for j, c in enumerate(self.corners):
            i = rep[j]
            zs = np.concatenate([corner[i], np.zeros(4)])
            zu = unit(3 + i)
            rows[f'sprung_{c}'] = full_row(acc=point(sprung[i]))
            rows[f'unsprung_{c}'] = full_row(acc=zu)
            rows[f'disp_sprung_{c}'] = full_row(pos=zs)
            rows[f'disp_unsprung_{c}'] = full_row(pos=zu)
            rows[f'travel_{c}'] = full_row(pos=zu - zs)
            rows[f'vel_sprung_{c}'] = full_row(vel=zs)
            rows[f'vel_travel_{c}'] = full_row(vel=zu - zs)
            rows[f'tire_{c}'] = full_row(pos=-full.kt[i] * zu)
            w = np.zeros(self.n_w)
            w[j] = full.kt[i]
            tire_w[f'tire_{c}'] = w
        known = (tuple(n for n in layout_channels(spec.name) if n in rows)
                 + tuple(f'{kind}_{c}' for kind in EXTRA_OUTPUT_KINDS for c in self.corners))
        names = known if outputs is None else tuple(outputs)
        unknown = [n for n in names if n not in rows]
        if unknown:
            raise ParameterError(f'layout {spec.name} has no output {", ".join(unknown)}; '
                                 f'known: {", ".join(known)}')
        # Reduced coordinates: q_full = S q, and qdd = acc_x x + acc_w w.
        big = np.zeros((3 * N_Q, 3 * n_q))
        for k in range(3):
            big[k * N_Q:(k + 1) * N_Q, k * n_q:(k + 1) * n_q] = sel
        to_x = np.vstack([np.eye(2 * n_q), self.acc_x])
        to_w = np.vstack([np.zeros((2 * n_q, self.n_w)), self.acc_w])
        c_mat = np.array([rows[n] @ big @ to_x for n in names]).reshape(len(names), self.n_x)
        d_mat = np.array([rows[n] @ big @ to_w + tire_w.get(n, 0.0)
                          for n in names]).reshape(len(names), self.n_w)
        return StateSpace(self.a.copy(), self.b.copy(), c_mat, d_mat, tuple(self.states),
                          tuple(self.inputs), names)

    def discretize(self, dt: float) -> DiscreteModel:
        """Return the exact discretisation for a step ``dt`` (s), see :class:`DiscreteModel`."""
        return DiscreteModel.from_continuous(self.a, self.b, dt,
                                             self.e if self.has_tire_damping else None)


@dataclasses.dataclass(frozen=True)
class StateSpace:
    """
    A linear model ``dx/dt = a x + b w``, ``y = c x + d w`` with named signals.

    For python-control: ``control.ss(s.a, s.b, s.c, s.d, states=s.states, inputs=s.inputs,
    outputs=s.outputs)``.

    Attributes
    ----------
    a, b, c, d : ndarray
        Shapes (n_x, n_x), (n_x, n_w), (n_y, n_x), (n_y, n_w); SI units of the signals.
    states, inputs, outputs : tuple of str
        Names, in order.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def __post_init__(self) -> None:
        n_x, n_w, n_y = len(self.states), len(self.inputs), len(self.outputs)
        for name, value, shape in (('a', self.a, (n_x, n_x)), ('b', self.b, (n_x, n_w)),
                                   ('c', self.c, (n_y, n_x)), ('d', self.d, (n_y, n_w))):
            if np.shape(value) != shape or not np.all(np.isfinite(value)):
                raise ParameterError(f'state space: {name} must be finite of shape {shape}, '
                                     f'got {np.shape(value)}')

    def index(self, kind: str, names: tuple[str, ...]) -> list[int]:
        """Return the positions of ``names`` among the ``kind`` (states/inputs/outputs)."""
        have = getattr(self, kind)
        try:
            return [have.index(n) for n in names]
        except ValueError as err:
            raise ParameterError(f'no {kind[:-1]} {err}') from err


@dataclasses.dataclass(frozen=True)
class DiscreteModel:
    """
    Exact discretisation of ``dx/dt = a x + b w`` for inputs linear in time over a step.

    ``x[k+1] = phi x[k] + gamma0 w[k] + gamma1 w[k+1]`` is exact when ``w`` varies linearly
    from ``w[k]`` to ``w[k+1]`` over the step (first-order hold: the road of INTERFACE.md); an
    input held constant over the step (zero-order hold: an actuator command) is the special case
    ``w[k+1] = w[k]``. The only error is the round-off of the matrix exponential.

    With an input-rate term (``dx/dt = a x + b w + e dw/dt``, tire damping) the state ``xi = x
    - e w`` obeys ``dxi/dt = a xi + (b + a e) w``; discretising that and substituting back keeps
    the same recursion in ``x`` with ``gamma0 = G0 - phi e`` and ``gamma1 = G1 + e``, exact for
    the same piecewise-linear inputs.

    Attributes
    ----------
    dt : float
        Step (s).
    phi : ndarray, shape (n_x, n_x)
    gamma0, gamma1 : ndarray, shape (n_x, n_w)
    """

    dt: float
    phi: np.ndarray
    gamma0: np.ndarray
    gamma1: np.ndarray

    @classmethod
    def from_continuous(cls, a: np.ndarray, b: np.ndarray, dt: float,
                        e: np.ndarray | None = None) -> DiscreteModel:
        """
        Discretise with the block matrix exponential of ``[[a, b, 0], [0, 0, I/dt], 0]``.

        ``e`` is the input-rate matrix (``dx/dt = a x + b w + e dw/dt``), none by default.
        """
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0.0):
            raise ParameterError(f'time step must be a positive number of seconds, got {dt!r}')
        if e is not None:
            plain = cls.from_continuous(a, b + a @ e, dt)
            return cls(plain.dt, plain.phi, plain.gamma0 - plain.phi @ e, plain.gamma1 + e)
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
