"""
The sensors of the seed's pitch test: a body IMU and eight single-axis accelerometers.

Accelerometers sense specific force (acceleration minus gravity) along their own axes, so at
rest the body IMU reads ``(0, 0, +g)`` and a pitched body (nose down, ``theta > 0``) reads
``-g sin(theta)`` along its x axis. For a sensor at ``r`` (body frame, from the CG) the body-frame
specific force is::

    f = R' (a_cg + g e_z) + alpha x r + omega x (omega x r)

with ``R = Ry(theta) Rx(phi)`` (yaw zero), ``a_cg = (0, 0, zdd_b)`` (the model's CG moves only
vertically), ``omega = (dphi, cos(phi) dtheta, -sin(phi) dtheta)`` and ``alpha`` its derivative.
The sprung accelerometers read the z component at their corner; the unsprung ones, on the wheel
hubs, read ``zdd_u + g``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ride7dof_ros.core.vehicle import CORNERS, VehicleParams
from ride7dof_ros.errors import ParameterError

IMU_CHANNELS = ('imu_ax', 'imu_ay', 'imu_az', 'imu_wx', 'imu_wy', 'imu_wz')
SPRUNG_CHANNELS = tuple(f'sprung_{c}' for c in CORNERS)
UNSPRUNG_CHANNELS = tuple(f'unsprung_{c}' for c in CORNERS)
#: Every sensor channel, in the order of :func:`sensor_outputs`' columns.
CHANNELS = IMU_CHANNELS + SPRUNG_CHANNELS + UNSPRUNG_CHANNELS
#: Channels that are specific forces (m/s^2); the others are angular rates (rad/s).
ACCEL_CHANNELS = tuple(c for c in CHANNELS if not c.startswith('imu_w'))


@dataclasses.dataclass(frozen=True)
class SensorLayout:
    """
    Where the sensors sit.

    Attributes
    ----------
    imu_position : tuple of float
        Body IMU position (x, y, z) from the sprung-mass CG, body frame (m).
    sprung_positions : tuple of tuple of float or None
        Positions (x, y, z) from the CG of the four body accelerometers, corner order (m);
        ``None`` puts them at the corner points of :class:`VehicleParams`.
    """

    imu_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sprung_positions: tuple[tuple[float, float, float], ...] | None = None

    def __post_init__(self) -> None:
        _check_vector('imu_position', self.imu_position)
        if self.sprung_positions is not None:
            if len(self.sprung_positions) != 4:
                raise ParameterError(f'sprung_positions needs four (x, y, z) positions, got '
                                     f'{self.sprung_positions!r}')
            for position in self.sprung_positions:
                _check_vector('sprung_positions', position)

    def sprung_array(self, params: VehicleParams) -> np.ndarray:
        """Return the four body accelerometer positions, shape (4, 3) (m)."""
        if self.sprung_positions is None:
            return np.column_stack([params.corner_x, params.corner_y, np.zeros(4)])
        return np.asarray(self.sprung_positions, dtype=float)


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
    """

    accel_std: float = 0.05
    gyro_std: float = 0.002
    accel_bias_std: float = 0.02
    gyro_bias_std: float = 0.001
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ('accel_std', 'gyro_std', 'accel_bias_std', 'gyro_bias_std'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(f'sensor noise {name} must be a non-negative number, '
                                     f'got {value!r}')

    @classmethod
    def off(cls) -> SensorNoise:
        """Return noise-free sensors."""
        return cls(0.0, 0.0, 0.0, 0.0)

    @property
    def is_off(self) -> bool:
        """Whether every noise and bias level is zero."""
        return not (self.accel_std or self.gyro_std or self.accel_bias_std
                    or self.gyro_bias_std)

    def _scales(self) -> tuple[np.ndarray, np.ndarray]:
        gyro = np.array([c.startswith('imu_w') for c in CHANNELS])
        std = np.where(gyro, self.gyro_std, self.accel_std)
        bias_std = np.where(gyro, self.gyro_bias_std, self.accel_bias_std)
        return std, bias_std

    def generator(self) -> NoiseGenerator:
        """Return a stateful generator of noise samples for :data:`CHANNELS`."""
        return NoiseGenerator(self)


class NoiseGenerator:
    """Draws the bias once and a fresh noise sample per call, for :data:`CHANNELS`."""

    def __init__(self, noise: SensorNoise) -> None:
        self._rng = np.random.default_rng(noise.seed)
        self._std, bias_std = noise._scales()
        self.bias = self._rng.standard_normal(len(CHANNELS)) * bias_std

    def sample(self, n: int | None = None) -> np.ndarray:
        """Return bias plus noise, shape ``(len(CHANNELS),)`` or ``(n, len(CHANNELS))``."""
        shape = (len(CHANNELS),) if n is None else (n, len(CHANNELS))
        return self.bias + self._rng.standard_normal(shape) * self._std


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


def orientation_quaternion(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Return the body orientation ``(x, y, z, w)`` for roll ``phi`` and pitch ``theta``, yaw 0."""
    cr, sr = np.cos(0.5 * np.asarray(phi)), np.sin(0.5 * np.asarray(phi))
    cq, sq = np.cos(0.5 * np.asarray(theta)), np.sin(0.5 * np.asarray(theta))
    return np.stack([sr * cq, cr * sq, -sr * sq, cr * cq], axis=-1)
