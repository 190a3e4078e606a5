# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A time series of one test: sensor channels and the inputs that excited them.

A :class:`Trace` is what a recording holds (see :mod:`ride7dof_ros.io.recording`) and what the
offline simulator and the gap diagnosis work on.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.errors import RecordingError


@dataclasses.dataclass
class Trace:
    """
    Samples of one test at a fixed rate.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample times from the first sample (s).
    start_ns : int
        Absolute stamp of the first sample (ns since the epoch the source used).
    channels : dict of str to ndarray
        Sensor readings by channel name, each (N,): any subset of the layout's channels
        (:func:`ride7dof_ros.core.sensors.layout_channels`), in canonical order, and channels a
        consumer derives from them.
    road : ndarray, shape (N, n_corners)
        Road heights under the tires, corner order of the layout (m).
    speed : ndarray, shape (N,)
        Forward speed (m/s).
    forces : ndarray, shape (N, n_corners)
        Actuator forces, corner order (N); zeros for a passive test.
    orientation : ndarray, shape (N, 4) or None
        Body orientation quaternion (x, y, z, w) when the IMU gave one.
    states : ndarray, shape (N, n_x) or None
        Model states when the trace was simulated (14 for the full car).
    meta : dict
        Free-form description (scenario name, events, rate).
    layout : str
        The vehicle layout whose corners the channels and inputs name (``full`` ...).
    """

    time: np.ndarray
    start_ns: int
    channels: dict[str, np.ndarray]
    road: np.ndarray
    speed: np.ndarray
    forces: np.ndarray
    orientation: np.ndarray | None = None
    states: np.ndarray | None = None
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)
    layout: str = 'full'

    def __post_init__(self) -> None:
        n = len(self.time)
        if n < 2:
            raise RecordingError(f'a trace needs at least two samples, got {n}')
        if self.layout not in LAYOUTS:
            raise RecordingError(f'unknown trace layout {self.layout!r}; known: '
                                 f'{", ".join(LAYOUTS)}')
        for name, values in self.channels.items():
            if np.shape(values) != (n,):
                raise RecordingError(f'channel {name!r} has shape {np.shape(values)}, '
                                     f'expected ({n},)')
        nc = LAYOUTS[self.layout].n_corners
        for name in ('road', 'forces'):
            if np.shape(getattr(self, name)) != (n, nc):
                raise RecordingError(f'{name} has shape {np.shape(getattr(self, name))}, '
                                     f'expected ({n}, {nc}) for layout {self.layout}')
        if np.shape(self.speed) != (n,):
            raise RecordingError(f'speed has shape {np.shape(self.speed)}, expected ({n},)')

    @property
    def dt(self) -> float:
        """Median sample interval (s)."""
        return float(np.median(np.diff(self.time)))

    @property
    def rate_hz(self) -> float:
        """Sample rate (Hz)."""
        return 1.0 / self.dt

    @property
    def stamps_ns(self) -> np.ndarray:
        """Absolute sample stamps (ns)."""
        return self.start_ns + np.round(self.time * 1e9).astype(np.int64)

    @property
    def corners(self) -> tuple[str, ...]:
        """Corner names of the layout, in the order of the road and force columns."""
        return LAYOUTS[self.layout].corners

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Names of the channels the trace holds."""
        return tuple(self.channels)

    def matrix(self, names: tuple[str, ...] | None = None) -> np.ndarray:
        """Return the named channels (by default all the trace holds) as columns (N, k)."""
        names = self.channel_names if names is None else names
        missing = [name for name in names if name not in self.channels]
        if missing:
            raise RecordingError(f'trace lacks channels {", ".join(missing)}')
        return np.column_stack([self.channels[name] for name in names])
