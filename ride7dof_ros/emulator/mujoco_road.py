# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The road under the MuJoCo car's plates, as a function of time and of each wheel's position.

Each wheel of :mod:`ride7dof_ros.emulator.mujoco_car` has its own road plate, whose height is
set at every step to the road under the wheel's actual horizontal position (the engine's
kinematics move it), as a four-post rig moves its posts. :class:`Road` gives those heights: the
surveyed point road joined linearly between samples, as INTERFACE.md defines it, or, with
``tire_enveloping``, the road seen through the tire's tandem cams (:func:`cam_road`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numba
import numpy as np

from ride7dof_ros.core.scenario import Scenario
from ride7dof_ros.core.vehicle import VehicleParams


def cam_road(s: np.ndarray, z: np.ndarray, q: Mapping[str, float]) -> np.ndarray:
    """Return the road seen through tandem superelliptic cams, on the uniform grid ``s``."""
    ds = s[1] - s[0]
    a, b, c = q['half_length'], q['height'], q['exponent']
    offsets = np.arange(-int(math.ceil(a / ds)), int(math.ceil(a / ds)) + 1) * ds
    u = np.minimum(np.abs(offsets) / a, 1.0)
    drop = b * (1.0 - (1.0 - u ** c) ** (1.0 / c))
    cam = np.max(np.stack([np.interp(s + off, s, z) - dz for off, dz in zip(offsets, drop)]),
                 axis=0)
    half = 0.5 * q['spacing']
    return 0.5 * (np.interp(s - half, s, cam) + np.interp(s + half, s, cam))


@numba.njit(cache=True)
def _lerp_columns(start, step, values, where, out):  # pragma: no cover - jitted
    last = values.shape[0] - 1
    for i in range(where.shape[0]):
        u = min(max((where[i] - start) / step, 0.0), float(last))
        k = min(int(u), last - 1)
        w = u - k
        out[i] = values[k, i] + w * (values[k + 1, i] - values[k, i])


class _Uniform:
    """Linear interpolation of columns given on a uniform grid, held beyond its ends."""

    def __init__(self, start: float, step: float, values: np.ndarray) -> None:
        self.start, self.step = float(start), float(step)
        self.values = np.ascontiguousarray(values, dtype=float)
        if self.values.shape[0] < 2:
            self.values = np.vstack([self.values, self.values])

    def __call__(self, where: np.ndarray) -> np.ndarray:
        """Return column ``i`` at ``where[i]``."""
        out = np.empty(4)
        _lerp_columns(self.start, self.step, self.values, np.asarray(where, dtype=float), out)
        return out


class Road:
    """The road under each plate as a function of time and the wheel's shift along the road."""

    def __init__(self, scenario: Scenario, p: VehicleParams, time: np.ndarray,
                 samples: np.ndarray, enveloping: Mapping[str, float] | None) -> None:
        self.speed = float(scenario.speed)
        self.s0 = float(scenario.distance(0.0))
        self.offsets = np.array([0.0, 0.0, -p.wheelbase, -p.wheelbase])
        dt = float(time[1] - time[0])
        if enveloping is not None:
            # The cams sweep the true profile, sampled finely in distance.
            margin = enveloping['half_length'] + enveloping['spacing'] + 0.2
            lo = self.s0 - p.wheelbase - margin
            hi = float(scenario.distance(time[-1])) + margin
            ds = 0.002
            grid = lo + ds * np.arange(int(math.ceil((hi - lo) / ds)) + 1)
            left, right = scenario.road.heights(grid)
            left, right = (cam_road(grid, np.asarray(side, dtype=float), enveloping)
                           for side in (left, right))
            self.mode = 'space'
            self.table = _Uniform(lo, ds, np.column_stack([left, right, left, right]))
        elif self.speed > 0:
            # The surveyed samples lie speed * dt apart along the road under each wheel.
            self.mode = 'samples'
            self.offsets = np.zeros(4)
            self.table = _Uniform(self.s0, self.speed * dt, samples)
        else:
            self.mode = 'time'
            self.table = _Uniform(0.0, dt, samples)

    def heights(self, t: float, shift: np.ndarray) -> np.ndarray:
        """Return the plate heights at time ``t`` for wheels shifted by ``shift`` (m)."""
        if self.mode == 'time':
            return self.table(np.full(4, t))
        return self.table(self.s0 + self.speed * t + self.offsets + shift)


__all__ = ['Road', 'cam_road']
