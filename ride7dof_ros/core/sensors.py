# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The sensors: a body IMU, single-axis accelerometers, displacement and suspension travel sensors.

Accelerometers sense specific force (acceleration minus gravity) along their own axes, so at
rest the body IMU reads ``(0, 0, +g)`` and a pitched body (nose down, ``theta > 0``) reads
``-g sin(theta)`` along its x axis. For a sensor at ``r`` (body frame, from the CG) the body-frame
specific force is::

    f = R' (a_cg + g e_z) + alpha x r + omega x (omega x r)

with ``R = Ry(theta) Rx(phi)`` (yaw zero), ``a_cg = (0, 0, zdd_b)`` (the model's CG moves only
vertically), ``omega = (dphi, cos(phi) dtheta, -sin(phi) dtheta)`` and ``alpha`` its derivative.
The sprung accelerometers read the z component at their corner; the unsprung ones, on the wheel
hubs, read ``zdd_u + g``.

Displacement sensors (rig plate encoders, LVDTs, string pots) read the absolute vertical
displacement of the body point above a corner (``disp_sprung_<c>``, the model's linear corner
height ``z_s = z_b + y phi - x theta``) and of a wheel (``disp_unsprung_<c>``, ``z_u``), and
the suspension travel ``travel_<c> = z_u - z_s`` (compression +); all in metres, up +, from
where the recording starts (the value at its first sample is subtracted).

Every layout (:mod:`ride7dof_ros.core.layout`) has the same sensors at its own corners: a
reduced state is expanded to the full car's coordinates (``q_full = S q``) and read with the
full kinematics, so a half car's IMU is the full car's IMU in the half car's motion.
:data:`CHANNELS` are the full car's accelerometer and gyro channels, the default set of
:func:`sensor_outputs` and of the full layout; :func:`layout_channels` lists what a layout can
carry and :func:`sensor_readings` reads any subset of it.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from ride7dof_ros.core.layout import LAYOUT_NAMES, LAYOUTS
from ride7dof_ros.core.vehicle import CORNERS, VehicleParams
from ride7dof_ros.errors import ParameterError

IMU_CHANNELS = ('imu_ax', 'imu_ay', 'imu_az', 'imu_wx', 'imu_wy', 'imu_wz')
SPRUNG_CHANNELS = tuple(f'sprung_{c}' for c in CORNERS)
UNSPRUNG_CHANNELS = tuple(f'unsprung_{c}' for c in CORNERS)
#: The full car's accelerometer and gyro channels, in the order of :func:`sensor_outputs`.
CHANNELS = IMU_CHANNELS + SPRUNG_CHANNELS + UNSPRUNG_CHANNELS

#: Per-corner channel kinds, in canonical order: ``<kind>_<corner>``.
CORNER_KINDS = ('sprung', 'unsprung', 'disp_sprung', 'disp_unsprung', 'travel')
#: Kinds that are displacements (m).
DISPLACEMENT_KINDS = ('disp_sprung', 'disp_unsprung', 'travel')
DISP_SPRUNG_CHANNELS = tuple(f'disp_sprung_{c}' for c in CORNERS)
DISP_UNSPRUNG_CHANNELS = tuple(f'disp_unsprung_{c}' for c in CORNERS)
TRAVEL_CHANNELS = tuple(f'travel_{c}' for c in CORNERS)
#: The full car's displacement channels (m).
DISPLACEMENT_CHANNELS = DISP_SPRUNG_CHANNELS + DISP_UNSPRUNG_CHANNELS + TRAVEL_CHANNELS


def corner_channels(kind: str, layout: str = 'full') -> tuple[str, ...]:
    """Return the channels of one kind (``sprung``, ``travel``, ...) at a layout's corners."""
    if kind not in CORNER_KINDS:
        raise ParameterError(f'unknown channel kind {kind!r}; known: {", ".join(CORNER_KINDS)}')
    return tuple(f'{kind}_{c}' for c in LAYOUTS[layout].corners)


def layout_channels(layout: str = 'full') -> tuple[str, ...]:
    """
    Return every channel a layout can carry, in canonical order.

    The IMU, then per kind of :data:`CORNER_KINDS` one channel per corner.
    """
    return IMU_CHANNELS + tuple(name for kind in CORNER_KINDS
                                for name in corner_channels(kind, layout))


def default_channels(layout: str = 'full') -> tuple[str, ...]:
    """
    Return the channels simulated unless others are asked for: the accelerometers and gyro.

    :data:`CHANNELS` for the full car; the IMU and both accelerometers per corner for a half
    car; the two accelerometers for a quarter car (its body does not rotate).
    """
    if layout == 'full':
        return CHANNELS
    imu = () if layout == 'quarter' else IMU_CHANNELS
    return imu + corner_channels('sprung', layout) + corner_channels('unsprung', layout)


#: Every channel name of any layout (readers accept them all).
ALL_CHANNELS = tuple(dict.fromkeys(name for layout in LAYOUT_NAMES
                                   for name in layout_channels(layout)))


def channel_kind(name: str) -> str:
    """Return ``accel`` (m/s^2), ``gyro`` (rad/s) or ``displacement`` (m) for a channel."""
    if name.startswith('imu_w'):
        return 'gyro'
    if name.startswith(DISPLACEMENT_KINDS):
        return 'displacement'
    if name in ALL_CHANNELS:
        return 'accel'
    raise ParameterError(f'unknown sensor channel {name!r}')


def check_channels(names: object, layout: str = 'full') -> tuple[str, ...]:
    """
    Return ``names`` as a tuple of channels of ``layout``, in canonical order.

    Raises :class:`ParameterError` naming a channel the layout does not have or a repeated one.
    """
    if isinstance(names, str):
        names = (names,)
    try:
        names = tuple(names)  # type: ignore[arg-type]
    except TypeError as err:
        raise ParameterError(f'sensor channels must be a list of names, got {names!r}') from err
    known = layout_channels(layout)
    for name in names:
        if name not in known:
            raise ParameterError(f'layout {layout} has no sensor channel {name!r}; known: '
                                 f'{", ".join(known)}')
    if len(set(names)) != len(names):
        raise ParameterError(f'sensor channels repeat a name: {", ".join(names)}')
    return tuple(name for name in known if name in names)


@dataclasses.dataclass(frozen=True)
class SensorLayout:
    """
    Where the sensors sit.

    Attributes
    ----------
    imu_position : tuple of float
        Body IMU position (x, y, z) from the sprung-mass CG, body frame (m).
    sprung_positions : tuple of tuple of float or None
        Positions (x, y, z) from the CG of the body accelerometers, one per corner of the
        vehicle's layout, corner order (m); ``None`` puts them at the corner points of
        :class:`VehicleParams`.
    channels : tuple of str or None
        The channels to simulate (:func:`layout_channels`); ``None`` gives
        :func:`default_channels` of the vehicle's layout.
    """

    imu_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sprung_positions: tuple[tuple[float, float, float], ...] | None = None
    channels: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        _check_vector('imu_position', self.imu_position)
        if self.sprung_positions is not None:
            if not 1 <= len(self.sprung_positions) <= 4:
                raise ParameterError(f'sprung_positions needs one (x, y, z) position per '
                                     f'corner, got {self.sprung_positions!r}')
            for position in self.sprung_positions:
                _check_vector('sprung_positions', position)
        if self.channels is not None:
            if isinstance(self.channels, str):
                raise ParameterError(f'sensor channels must be a list of names, got '
                                     f'{self.channels!r}')
            unknown = [name for name in self.channels if name not in ALL_CHANNELS]
            if unknown:
                raise ParameterError(f'unknown sensor channels {", ".join(map(repr, unknown))}')
            object.__setattr__(self, 'channels', tuple(self.channels))

    def sprung_array(self, params: VehicleParams) -> np.ndarray:
        """Return the body accelerometer positions, shape (n_corners, 3) (m)."""
        n = len(params.corners)
        if self.sprung_positions is None:
            return np.column_stack([params.corner_x, params.corner_y, np.zeros(n)])
        if len(self.sprung_positions) != n:
            raise ParameterError(f'sprung_positions holds {len(self.sprung_positions)} '
                                 f'positions; layout {params.layout} has {n} corners')
        return np.asarray(self.sprung_positions, dtype=float)

    def channel_names(self, layout: str = 'full') -> tuple[str, ...]:
        """Return the channels to simulate for ``layout``, in canonical order."""
        if self.channels is None:
            return default_channels(layout)
        return check_channels(self.channels, layout)


def _check_vector(name: str, value: object) -> None:
    try:
        vector = [float(v) for v in value]  # type: ignore[union-attr]
    except (TypeError, ValueError) as err:
        raise ParameterError(f'{name} must be three numbers (x, y, z), got {value!r}') from err
    if len(vector) != 3 or not all(math.isfinite(v) for v in vector):
        raise ParameterError(f'{name} must be three finite numbers (x, y, z), got {value!r}')


@dataclasses.dataclass(frozen=True)
class SensorNoise:
    """
    White noise and constant bias of the sensors, drawn from a seeded generator.

    Attributes
    ----------
    accel_std : float
        Standard deviation of accelerometer noise per sample (m/s^2).
    gyro_std : float
        Standard deviation of gyro noise per sample (rad/s).
    accel_bias_std : float
        Standard deviation of the constant accelerometer bias, drawn once per channel (m/s^2).
    gyro_bias_std : float
        Standard deviation of the constant gyro bias, drawn once per channel (rad/s).
    seed : int
        Seed of the generator.
    disp_std : float
        Standard deviation of displacement and travel noise per sample (m).
    disp_bias_std : float
        Standard deviation of the constant displacement offset, drawn once per channel (m).
    """

    accel_std: float = 0.05
    gyro_std: float = 0.002
    accel_bias_std: float = 0.02
    gyro_bias_std: float = 0.001
    seed: int = 0
    disp_std: float = 1e-4
    disp_bias_std: float = 2e-4

    def __post_init__(self) -> None:
        for name in ('accel_std', 'gyro_std', 'accel_bias_std', 'gyro_bias_std', 'disp_std',
                     'disp_bias_std'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(f'sensor noise {name} must be a non-negative number, '
                                     f'got {value!r}')

    @classmethod
    def off(cls) -> SensorNoise:
        """Return noise-free sensors."""
        return cls(0.0, 0.0, 0.0, 0.0, disp_std=0.0, disp_bias_std=0.0)

    @property
    def is_off(self) -> bool:
        """Whether every noise and bias level is zero."""
        return not (self.accel_std or self.gyro_std or self.accel_bias_std
                    or self.gyro_bias_std or self.disp_std or self.disp_bias_std)

    def _scales(self, channels: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        std = {'accel': self.accel_std, 'gyro': self.gyro_std, 'displacement': self.disp_std}
        bias = {'accel': self.accel_bias_std, 'gyro': self.gyro_bias_std,
                'displacement': self.disp_bias_std}
        kinds = [channel_kind(c) for c in channels]
        return (np.array([std[k] for k in kinds], dtype=float),
                np.array([bias[k] for k in kinds], dtype=float))

    def generator(self, channels: tuple[str, ...] = CHANNELS) -> NoiseGenerator:
        """Return a stateful generator of noise samples for ``channels``."""
        return NoiseGenerator(self, channels)


class NoiseGenerator:
    """
    Draws the bias once and a fresh noise sample per call, for a tuple of channels.

    Accelerometer and gyro channels draw from one generator seeded with ``seed`` and
    displacement channels from a second one seeded with ``(seed, 1)``, so adding displacement
    sensors leaves the accelerometers' noise as it was; for :data:`CHANNELS` the draws are
    those of a single ``numpy.random.default_rng(seed)``.
    """

    def __init__(self, noise: SensorNoise, channels: tuple[str, ...] = CHANNELS) -> None:
        self.channels = tuple(channels)
        std, bias_std = noise._scales(self.channels)
        disp = np.array([channel_kind(c) == 'displacement' for c in self.channels], dtype=bool)
        self._groups = [(np.flatnonzero(~disp), np.random.default_rng(noise.seed)),
                        (np.flatnonzero(disp), np.random.default_rng([noise.seed, 1]))]
        self._groups = [(index, rng) for index, rng in self._groups if len(index)]
        self._std = std
        self.bias = np.zeros(len(self.channels))
        for index, rng in self._groups:
            self.bias[index] = rng.standard_normal(len(index)) * bias_std[index]

    def sample(self, n: int | None = None) -> np.ndarray:
        """Return bias plus noise, shape ``(len(channels),)`` or ``(n, len(channels))``."""
        shape = (len(self.channels),) if n is None else (n, len(self.channels))
        if len(self._groups) == 1 and len(self._groups[0][0]) == shape[-1]:
            return self.bias + self._groups[0][1].standard_normal(shape) * self._std
        draw = np.empty(shape)
        for index, rng in self._groups:
            draw[..., index] = rng.standard_normal(shape[:-1] + (len(index),))
        return self.bias + draw * self._std


def sensor_outputs(params: VehicleParams, layout: SensorLayout, x: np.ndarray,
                   qdd: np.ndarray) -> np.ndarray:
    """
    Return the noise-free sensor readings for states ``x`` and accelerations ``qdd``.

    Parameters
    ----------
    params : VehicleParams
        The vehicle (for the gravity and the default corner positions).
    layout : SensorLayout
        Where the sensors sit.
    x : ndarray, shape (..., 14)
        States, as in :data:`ride7dof_ros.core.model.STATES`.
    qdd : ndarray, shape (..., 7)
        Accelerations of the coordinates.

    Returns
    -------
    ndarray, shape (..., 14)
        Readings in the order of :data:`CHANNELS`: IMU specific force (m/s^2) and angular rate
        (rad/s) in the IMU frame, then the sprung and unsprung accelerometers (m/s^2).
    """
    x = np.asarray(x, dtype=float)
    qdd = np.asarray(qdd, dtype=float)
    g = params.gravity
    phi, theta = x[..., 1], x[..., 2]
    dphi, dtheta = x[..., 8], x[..., 9]
    zdd, ddphi, ddtheta = qdd[..., 0], qdd[..., 1], qdd[..., 2]
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    # R' (0, 0, zdd + g): the third column of R = Ry(theta) Rx(phi), transposed.
    vertical = zdd + g
    f0, f1, f2 = -st * vertical, sp * ct * vertical, cp * ct * vertical
    w0, w1, w2 = dphi, cp * dtheta, -sp * dtheta
    a0, a1, a2 = ddphi, cp * ddtheta - sp * dphi * dtheta, -sp * ddtheta - cp * dphi * dtheta
    # By components (no (..., 3) temporaries, ~3x faster on whole traces and per step):
    # alpha x r + omega x (omega x r) = alpha x r + omega (omega . r) - r |omega|^2.
    ww = w0 * w0 + w1 * w1 + w2 * w2
    out = np.empty(np.shape(phi) + (len(CHANNELS),))
    rx, ry, rz = (float(v) for v in layout.imu_position)
    wr = w0 * rx + w1 * ry + w2 * rz
    out[..., 0] = f0 + a1 * rz - a2 * ry + w0 * wr - rx * ww
    out[..., 1] = f1 + a2 * rx - a0 * rz + w1 * wr - ry * ww
    out[..., 2] = f2 + a0 * ry - a1 * rx + w2 * wr - rz * ww
    out[..., 3], out[..., 4], out[..., 5] = w0, w1, w2
    for i, (rx, ry, rz) in enumerate(layout.sprung_array(params)):
        wr = w0 * rx + w1 * ry + w2 * rz
        out[..., 6 + i] = f2 + a0 * ry - a1 * rx + w2 * wr - rz * ww
    out[..., 10:14] = qdd[..., 3:7] + g
    return out


@numba.njit(cache=True)
def readings_kernel(x, qdd, g, imu, sprung):  # pragma: no cover - jitted
    """
    Compute the kinematics of :func:`sensor_outputs`, compiled (the same formulas per sample).

    ``x`` (N, 14) and ``qdd`` (N, 7) C-contiguous float arrays, ``g`` the gravity (m/s^2),
    ``imu`` the IMU position (3,) and ``sprung`` the body accelerometers' (4, 3) (m); returns
    (N, 14) readings in the order of :data:`CHANNELS`.
    """
    n = x.shape[0]
    out = np.empty((n, 14))
    pos = np.empty((5, 3))
    pos[0] = imu
    pos[1:] = sprung
    res = np.empty((5, 3))
    for k in range(n):
        phi, theta, dphi, dtheta = x[k, 1], x[k, 2], x[k, 8], x[k, 9]
        zdd, ddphi, ddtheta = qdd[k, 0], qdd[k, 1], qdd[k, 2]
        sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
        vert = zdd + g
        f0, f1, f2 = -st * vert, sp * ct * vert, cp * ct * vert
        w0, w1, w2 = dphi, cp * dtheta, -sp * dtheta
        a0 = ddphi
        a1 = cp * ddtheta - sp * dphi * dtheta
        a2 = -sp * ddtheta - cp * dphi * dtheta
        for j in range(5):
            r0, r1, r2 = pos[j, 0], pos[j, 1], pos[j, 2]
            c0 = w1 * r2 - w2 * r1
            c1 = w2 * r0 - w0 * r2
            c2 = w0 * r1 - w1 * r0
            res[j, 0] = f0 + (a1 * r2 - a2 * r1) + (w1 * c2 - w2 * c1)
            res[j, 1] = f1 + (a2 * r0 - a0 * r2) + (w2 * c0 - w0 * c2)
            res[j, 2] = f2 + (a0 * r1 - a1 * r0) + (w0 * c1 - w1 * c0)
        out[k, 0], out[k, 1], out[k, 2] = res[0, 0], res[0, 1], res[0, 2]
        out[k, 3], out[k, 4], out[k, 5] = w0, w1, w2
        for j in range(4):
            out[k, 6 + j] = res[1 + j, 2]
            out[k, 10 + j] = qdd[k, 3 + j] + g
    return out


def fast_sensor_outputs(params: VehicleParams, layout: SensorLayout, x: np.ndarray,
                        qdd: np.ndarray) -> np.ndarray:
    """
    Return :func:`sensor_outputs` for (N, 14) states ``x`` and (N, 7) ``qdd``, compiled.

    The same readings (to rounding) at a fraction of the cost, for whole traces (the
    diagnosis); :func:`sensor_outputs` is the reference it is tested against. The full car's
    :class:`~ride7dof_ros.core.simulation.Stepper` calls :func:`readings_kernel` per sample.
    """
    return readings_kernel(np.ascontiguousarray(x, dtype=float),
                           np.ascontiguousarray(qdd, dtype=float), float(params.gravity),
                           np.asarray(layout.imu_position, dtype=float),
                           np.ascontiguousarray(layout.sprung_array(params), dtype=float))


def full_coordinates(params: VehicleParams, x: np.ndarray,
                     qdd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """
    Return the full car's states (..., 14) and accelerations (..., 7) of a layout's ones.

    ``q_full = S q`` (:attr:`ride7dof_ros.core.layout.Layout.selection`); the full layout's are
    returned as they are.
    """
    x = np.asarray(x, dtype=float)
    if params.layout == 'full':
        return x, None if qdd is None else np.asarray(qdd, dtype=float)
    sel = params.layout_spec.selection
    n = sel.shape[1]
    full = np.concatenate([x[..., :n] @ sel.T, x[..., n:2 * n] @ sel.T], axis=-1)
    return full, None if qdd is None else np.asarray(qdd, dtype=float) @ sel.T


def full_sensor_layout(params: VehicleParams, layout: SensorLayout) -> SensorLayout:
    """Return the sensor layout of :meth:`VehicleParams.full_car` (one at every member)."""
    if params.layout == 'full':
        return layout
    if layout.sprung_positions is None:
        return SensorLayout(imu_position=layout.imu_position)
    positions = layout.sprung_array(params)
    full = [None] * len(CORNERS)
    for position, members in zip(positions, params.layout_spec.members):
        for corner in members:
            full[CORNERS.index(corner)] = tuple(position)
    return SensorLayout(imu_position=layout.imu_position, sprung_positions=tuple(full))


def corner_displacements(params: VehicleParams, x_full: np.ndarray) -> dict[str, np.ndarray]:
    """
    Return the corner heights ``z_s``, wheel heights ``z_u`` and travel at a layout's corners.

    ``x_full`` holds full-car states (..., >= 7) of the layout's motion
    (:func:`full_coordinates`); the result maps each kind of :data:`DISPLACEMENT_KINDS` to an
    array (..., n_corners) in metres.
    """
    full = params.full_car()
    rep = list(params.layout_spec.representatives)
    zs = (x_full[..., :1] + full.corner_y[rep] * x_full[..., 1:2]
          - full.corner_x[rep] * x_full[..., 2:3])
    zu = x_full[..., 3:7][..., rep]
    return {'disp_sprung': zs, 'disp_unsprung': zu, 'travel': zu - zs}


def sensor_readings(params: VehicleParams, layout: SensorLayout, x: np.ndarray,
                    qdd: np.ndarray, channels: tuple[str, ...] | None = None,
                    origin: np.ndarray | None = None) -> np.ndarray:
    """
    Return the noise-free readings of any channels of any layout.

    Parameters
    ----------
    params : VehicleParams
        The vehicle; its layout fixes the corners and the state size.
    layout : SensorLayout
        Where the sensors sit.
    x : ndarray, shape (..., n_x)
        States of the layout (:attr:`ride7dof_ros.core.layout.Layout.states`).
    qdd : ndarray, shape (..., n_q)
        Accelerations of the coordinates.
    channels : tuple of str, optional
        Channels of :func:`layout_channels`; by default ``layout.channel_names``.
    origin : ndarray, shape (n_x,), optional
        The state at the start of the recording: displacement and travel channels read from
        there. By default from the static equilibrium on a road at zero (the zero state).

    Returns
    -------
    ndarray, shape (..., len(channels))
        Readings in the order of ``channels``: specific forces (m/s^2), angular rates (rad/s),
        displacements (m).
    """
    names = layout.channel_names(params.layout) if channels is None else tuple(channels)
    known = layout_channels(params.layout)
    for name in names:
        if name not in known:
            raise ParameterError(f'layout {params.layout} has no sensor channel {name!r}; '
                                 f'known: {", ".join(known)}')
    if params.layout == 'full' and names == CHANNELS:
        return sensor_outputs(params, layout, x, qdd)
    x_full, qdd_full = full_coordinates(params, x, qdd)
    corners = params.layout_spec.corners
    rep = params.layout_spec.representatives
    out = np.empty(np.shape(x_full)[:-1] + (len(names),))
    if any(name in IMU_CHANNELS or name.startswith(('sprung_', 'unsprung_')) for name in names):
        accel = sensor_outputs(params.full_car(), full_sensor_layout(params, layout), x_full,
                               qdd_full)
    if any(channel_kind(name) == 'displacement' for name in names):
        disp = corner_displacements(params, x_full)
        if origin is not None:
            zero = corner_displacements(params, full_coordinates(params, origin)[0])
            disp = {kind: values - zero[kind] for kind, values in disp.items()}
    for i, name in enumerate(names):
        if name in IMU_CHANNELS:
            out[..., i] = accel[..., IMU_CHANNELS.index(name)]
            continue
        kind, corner = name.rsplit('_', 1)
        j = corners.index(corner)
        if kind == 'sprung':
            out[..., i] = accel[..., len(IMU_CHANNELS) + rep[j]]
        elif kind == 'unsprung':
            out[..., i] = accel[..., len(IMU_CHANNELS) + len(CORNERS) + rep[j]]
        else:
            out[..., i] = disp[kind][..., j]
    return out


def orientation_quaternion(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Return the body orientation ``(x, y, z, w)`` for roll ``phi`` and pitch ``theta``, yaw 0."""
    if np.ndim(phi) == 0 and np.ndim(theta) == 0:  # one sample (a node's step): ~5x cheaper
        cr, sr = math.cos(0.5 * float(phi)), math.sin(0.5 * float(phi))
        cq, sq = math.cos(0.5 * float(theta)), math.sin(0.5 * float(theta))
        return np.array([sr * cq, cr * sq, -sr * sq, cr * cq])
    cr, sr = np.cos(0.5 * np.asarray(phi)), np.sin(0.5 * np.asarray(phi))
    cq, sq = np.cos(0.5 * np.asarray(theta)), np.sin(0.5 * np.asarray(theta))
    return np.stack([sr * cq, cr * sq, -sr * sq, cr * cq], axis=-1)
