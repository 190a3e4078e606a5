# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Road profiles: heights of the left and right wheel tracks along the distance travelled.

A profile is a function of the distance ``s`` (m) of a wheel along its track; the front wheels
are at ``s`` and the rear wheels at ``s - wheelbase``, so at constant speed the rear wheels see
the front profile exactly ``wheelbase / speed`` later. All heights are in metres, up positive,
and are point values under the tire contact (no enveloping).
"""

from __future__ import annotations

import abc
import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from ride7dof_ros.errors import ScenarioError

#: ISO 8608 road classes and the geometric mean of their displacement PSD at n0 = 0.1 cycle/m
#: (m^3): 16e-6 for class A, times 4 for each class after it.
ISO8608_CLASSES = {name: 16e-6 * 4.0 ** index for index, name in enumerate('ABCDEFGH')}


class Road(abc.ABC):
    """A road: left and right track heights as functions of distance."""

    @abc.abstractmethod
    def heights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(left, right)`` heights (m) at distances ``s`` (m)."""

    def events(self) -> dict[str, float]:
        """Return named distances (m) where something happens, such as an obstacle's start."""
        return {}

    def wheel_heights(self, s_front: np.ndarray, wheelbase: float) -> np.ndarray:
        """
        Return road heights under the four tires, shape ``(..., 4)`` in corner order.

        Parameters
        ----------
        s_front : ndarray
            Distance of the front axle along the road (m).
        wheelbase : float
            Distance from front to rear axle (m).
        """
        s_front = np.asarray(s_front, dtype=float)
        front_left, front_right = self.heights(s_front)
        rear_left, rear_right = self.heights(s_front - wheelbase)
        return np.stack(np.broadcast_arrays(front_left, front_right, rear_left, rear_right),
                        axis=-1)


def _check_positive(kind: str, **values: float) -> None:
    for name, value in values.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ScenarioError(f'{kind} road: {name} must be a positive number, got {value!r}')


def _check_finite(kind: str, **values: float) -> None:
    for name, value in values.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ScenarioError(f'{kind} road: {name} must be a finite number, got {value!r}')


@dataclasses.dataclass(frozen=True)
class Flat(Road):
    """A flat road at height zero."""

    def heights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return zero heights."""
        zero = np.zeros_like(np.asarray(s, dtype=float))
        return zero, zero


@dataclasses.dataclass(frozen=True)
class Bump(Road):
    """
    A trapezoidal bump across one or both tracks (the seed paper's pitch-test obstacle).

    Attributes
    ----------
    height : float
        Bump height (m); 0.075 in the paper.
    length : float
        Length in the direction of travel, ramps included (m); 0.4 in the paper.
    ramp : float
        Length of each linear ramp, inside ``length`` (m); 0.02 in the paper.
    start : float
        Distance at which the bump begins (m).
    tracks : str
        ``'both'``, ``'left'`` or ``'right'``.
    """

    height: float = 0.075
    length: float = 0.4
    ramp: float = 0.02
    start: float = 5.0
    tracks: str = 'both'

    def __post_init__(self) -> None:
        _check_finite('bump', height=self.height, start=self.start)
        _check_positive('bump', length=self.length, ramp=self.ramp)
        if 2 * self.ramp > self.length:
            raise ScenarioError(f'bump road: two ramps of {self.ramp} m do not fit in a length '
                                f'of {self.length} m')
        if self.tracks not in ('both', 'left', 'right'):
            raise ScenarioError(f"bump road: tracks must be 'both', 'left' or 'right', "
                                f'got {self.tracks!r}')

    def _profile(self, s: np.ndarray) -> np.ndarray:
        u = np.asarray(s, dtype=float) - self.start
        rise = np.clip(u / self.ramp, 0.0, 1.0)
        fall = np.clip((self.length - u) / self.ramp, 0.0, 1.0)
        return self.height * np.minimum(rise, fall)

    def heights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the bump heights on each track."""
        profile = self._profile(s)
        zero = np.zeros_like(profile)
        left = profile if self.tracks in ('both', 'left') else zero
        right = profile if self.tracks in ('both', 'right') else zero
        return left, right

    def events(self) -> dict[str, float]:
        """Return the bump's start and end distances."""
        return {'obstacle_start': self.start, 'obstacle_end': self.start + self.length}


@dataclasses.dataclass(frozen=True)
class Step(Road):
    """A step of ``height`` (m) on both tracks at distance ``start`` (m)."""

    height: float = 0.02
    start: float = 5.0

    def __post_init__(self) -> None:
        _check_finite('step', height=self.height, start=self.start)

    def heights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the step heights, the same on both tracks."""
        h = np.where(np.asarray(s, dtype=float) >= self.start, self.height, 0.0)
        return h, h

    def events(self) -> dict[str, float]:
        """Return the step's distance."""
        return {'obstacle_start': self.start, 'obstacle_end': self.start}


@dataclasses.dataclass(frozen=True)
class Sine(Road):
    """
    A sinusoidal road from distance ``start`` on, in phase or in antiphase between the tracks.

    Attributes
    ----------
    amplitude : float
        Amplitude (m).
    wavelength : float
        Wavelength (m); at speed v the excitation frequency is v / wavelength.
    start : float
        Distance at which the sine begins (m), starting at zero height.
    antiphase : bool
        When true the right track is the negative of the left (roll excitation).
    """

    amplitude: float = 0.01
    wavelength: float = 5.0
    start: float = 0.0
    antiphase: bool = False

    def __post_init__(self) -> None:
        _check_finite('sine', amplitude=self.amplitude, start=self.start)
        _check_positive('sine', wavelength=self.wavelength)

    def heights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the sine heights."""
        u = np.asarray(s, dtype=float) - self.start
        left = np.where(u >= 0.0, self.amplitude * np.sin(2 * np.pi * u / self.wavelength), 0.0)
        return left, -left if self.antiphase else left

    def events(self) -> dict[str, float]:
        """Return where the sine begins."""
        return {'obstacle_start': self.start}


@dataclasses.dataclass(frozen=True)
class SweptSine(Road):
    """
    A road whose wavelength falls linearly in spatial frequency over ``length`` metres.

    Attributes
    ----------
    amplitude : float
        Amplitude (m).
    wavelength_start, wavelength_end : float
        Wavelengths at the start and the end of the sweep (m).
    length : float
        Length of the sweep (m); the road is flat before ``start`` and after the sweep.
    start : float
        Distance at which the sweep begins (m).
    """

    amplitude: float = 0.005
    wavelength_start: float = 20.0
    wavelength_end: float = 0.5
    length: float = 200.0
    start: float = 0.0

    def __post_init__(self) -> None:
        _check_finite('swept sine', amplitude=self.amplitude, start=self.start)
        _check_positive('swept sine', wavelength_start=self.wavelength_start,
                        wavelength_end=self.wavelength_end, length=self.length)

    def heights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the sweep heights, the same on both tracks."""
        u = np.asarray(s, dtype=float) - self.start
        n0, n1 = 1.0 / self.wavelength_start, 1.0 / self.wavelength_end
        phase = 2 * np.pi * (n0 * u + 0.5 * (n1 - n0) * u ** 2 / self.length)
        inside = (u >= 0.0) & (u <= self.length)
        h = np.where(inside, self.amplitude * np.sin(phase), 0.0)
        return h, h

    def events(self) -> dict[str, float]:
        """Return where the sweep begins and ends."""
        return {'obstacle_start': self.start, 'obstacle_end': self.start + self.length}


class SampledRoad(Road):
    """
    A road given by samples of both tracks on a distance grid, linear between samples.

    Outside the grid the first and last heights hold.
    """

    def __init__(self, distance: np.ndarray, left: np.ndarray, right: np.ndarray,
                 source: str = 'samples') -> None:
        distance = np.asarray(distance, dtype=float)
        left = np.asarray(left, dtype=float)
        right = np.asarray(right, dtype=float)
        if distance.ndim != 1 or distance.size < 2 or left.shape != distance.shape \
                or right.shape != distance.shape:
            raise ScenarioError(f'{source}: a road needs at least two samples of distance, '
                                f'left and right of equal length')
        if not (np.all(np.isfinite(distance)) and np.all(np.isfinite(left))
                and np.all(np.isfinite(right))):
            raise ScenarioError(f'{source}: the road holds NaN or infinite values')
        if np.any(np.diff(distance) <= 0.0):
            raise ScenarioError(f'{source}: distances must increase strictly')
        self.distance, self.left, self.right, self.source = distance, left, right, source

    def heights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the interpolated heights."""
        s = np.asarray(s, dtype=float)
        return (np.interp(s, self.distance, self.left), np.interp(s, self.distance, self.right))


class CsvRoad(SampledRoad):
    """A measured road profile from a CSV file with columns distance, left, right (m)."""

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        try:
            with path.open(newline='') as stream:
                rows = [row for row in csv.reader(stream) if row and not row[0].startswith('#')]
        except OSError as err:
            raise ScenarioError(f'cannot read road profile {path}: {err}') from err
        if rows and not _is_number(rows[0][0]):
            rows = rows[1:]
        try:
            data = np.array([[float(value) for value in row[:3]] for row in rows])
        except (ValueError, IndexError) as err:
            raise ScenarioError(f'road profile {path}: every row needs three numbers '
                                f'(distance, left, right): {err}') from err
        if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != 3:
            raise ScenarioError(f'road profile {path}: needs at least two rows of distance, '
                                f'left, right')
        super().__init__(data[:, 0], data[:, 1], data[:, 2], source=f'road profile {path}')


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


class Iso8608Road(SampledRoad):
    """
    A random road of an ISO 8608 class, left and right tracks independent.

    The displacement PSD is ``Gd(n) = Gd(n0) (n / n0)^-2`` with ``n0 = 0.1`` cycle/m and
    ``Gd(n0)`` the class's geometric mean; each track is a sum of cosines on a uniform grid of
    spatial frequencies from ``n_min`` to ``n_max`` with amplitudes ``sqrt(2 Gd(n) dn)`` and
    seeded random phases, sampled every ``resolution`` metres over ``length`` metres.
    """

    def __init__(self, road_class: str = 'C', length: float = 500.0, seed: int = 0,
                 start: float = 0.0, n_min: float = 0.01, n_max: float = 10.0,
                 resolution: float = 0.02) -> None:
        road_class = str(road_class).upper()
        if road_class not in ISO8608_CLASSES:
            raise ScenarioError(f'ISO 8608 road: class must be one of A-H, got {road_class!r}')
        _check_positive('ISO 8608', length=length, n_min=n_min, n_max=n_max,
                        resolution=resolution)
        if n_min >= n_max:
            raise ScenarioError(f'ISO 8608 road: n_min {n_min} must be below n_max {n_max}')
        self.road_class, self.seed, self.start = road_class, int(seed), float(start)
        gd0 = ISO8608_CLASSES[road_class]
        n_count = max(int(round((n_max - n_min) / 0.005)), 16)
        n = np.linspace(n_min, n_max, n_count)
        dn = n[1] - n[0]
        amplitude = np.sqrt(2.0 * gd0 * (n / 0.1) ** -2 * dn)
        distance = np.arange(0.0, length + resolution, resolution)
        import scipy.signal  # here: ~1 s of start-up the real-time node need not pay

        rng = np.random.default_rng(self.seed)
        tracks = []
        for _ in range(2):
            phase = rng.uniform(0.0, 2 * np.pi, n.size)
            # The fade-in over the first 5 m starts the vehicle at rest on a level road.
            fade = np.clip(distance / 5.0, 0.0, 1.0)
            # sum_k a_k cos(2 pi n_k s_j + phase_k) on the uniform grids n_k = n_min + k dn,
            # s_j = j resolution, as one chirp z-transform (same values to ~1e-10 relative,
            # hundreds of times faster than the direct sum).
            spectrum = scipy.signal.czt(amplitude * np.exp(1j * phase), m=distance.size,
                                        w=np.exp(2j * np.pi * dn * resolution), a=1.0)
            profile = np.real(np.exp(2j * np.pi * n_min * distance) * spectrum)
            tracks.append(profile * fade)
        super().__init__(distance + self.start, tracks[0], tracks[1],
                         source=f'ISO 8608 class {road_class} road')
        # Outside the generated length the road is flat, not held at its last height.
        self.left[-1] = self.right[-1] = 0.0

    def heights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the interpolated heights, zero before the road's start."""
        s = np.asarray(s, dtype=float)
        return (np.interp(s, self.distance, self.left, left=0.0, right=0.0),
                np.interp(s, self.distance, self.right, left=0.0, right=0.0))

    def events(self) -> dict[str, float]:
        """Return where the random road begins."""
        return {'obstacle_start': self.start}
