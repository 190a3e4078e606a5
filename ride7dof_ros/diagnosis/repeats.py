# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Repeatability: how far repeated runs of the same test differ, the floor of a real rig's error.

A model can be no closer to a measurement than a second run of the same test is: a rig's
friction settles the body a little differently each time, a hand-set drop height varies, the
mounts creep. When the recordings of a diagnosis repeat a test, their run-to-run spread is the
real-data form of the sensor noise: a held-out error within it is "within the rig's
repeatability", and an effect is accepted only while the held-out error it starts from is
beyond it (:class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis`, ``floor_nrmse``).

Which recordings repeat a test (:func:`same_test`):

- Driven recordings (a road or actuator forces): the same layout and sensor channels, lengths
  within one sample in a hundred, and inputs equal within their noise: the RMS difference of
  every road and force column below three standard deviations of the difference of two noisy
  copies (``3 sqrt(2)`` times the column's noise,
  :func:`~ride7dof_ros.diagnosis.metrics.noise_std`; a command given exactly has none, so it
  must match exactly).
- Free responses (``initial_state: measured``, a drop test): the same layout and channels and
  the same initial state within :data:`SAME_DROP` of its size (a drop set by hand to a mark).
  Each run is then scaled by the ratio of the initial states' sizes before the comparison (a
  linear response is proportional to its initial state, which the model replays run by run).

The spread of a pair is the NRMSE of the metrics module (bias-free residual over the channel
scale, mean over the active channels) of one run against the other on their common samples,
averaged over both directions; ``repeatability.nrmse`` is the mean over the pairs.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from ride7dof_ros.core.sensors import layout_channels
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.diagnosis import metrics

#: Two drops are the same test when their initial states differ by at most this share of the
#: larger one: a drop height set by hand to a mark (tens of mm, set to a few mm).
SAME_DROP = 0.2
#: Lengths of two repeats may differ by this share (a run stopped by hand).
LENGTH_SLACK = 0.01


@dataclasses.dataclass(frozen=True)
class Repeatability:
    """
    The run-to-run spread of the repeated tests among some recordings.

    Attributes
    ----------
    nrmse : float
        Mean spread over the pairs (NRMSE).
    pairs : tuple of (str, str, float)
        Every pair of repeats: both names and their spread.
    """

    nrmse: float
    pairs: tuple[tuple[str, str, float], ...]

    def to_dict(self) -> dict[str, Any]:
        """Return the ``repeatability`` key of ``report.json`` (INTERFACE.md)."""
        return {'nrmse': self.nrmse, 'pairs': [[a, b, v] for a, b, v in self.pairs]}


def _channels(trace: Trace) -> tuple[str, ...]:
    return tuple(c for c in layout_channels(trace.layout) if c in trace.channels)


def _free(trace: Trace) -> bool:
    return trace.meta.get('initial_state') == 'measured'


def initial_positions(trace: Trace) -> np.ndarray:
    """Return a free response's initial positions (``initial_<channel>``, m), sorted by name."""
    keys = sorted(k for k in trace.meta if k.startswith('initial_') and k != 'initial_state')
    return np.array([float(trace.meta[k]) for k in keys])


def _inputs_match(a: Trace, b: Trace, n: int) -> bool:
    for x, y in ((a.road, b.road), (a.forces, b.forces)):
        x = np.atleast_2d(np.asarray(x, dtype=float).T).T[:n]
        y = np.atleast_2d(np.asarray(y, dtype=float).T).T[:n]
        if x.shape != y.shape:
            return False
        if x.size == 0:
            continue
        noise = np.hypot(metrics.noise_std(x), metrics.noise_std(y))
        diff = np.sqrt(np.nanmean((x - y) ** 2, axis=0))
        if np.any(diff > 3.0 * noise + 1e-12 * (1.0 + np.nanmax(np.abs(x), axis=0))):
            return False
    return True


def same_test(a: Trace, b: Trace) -> bool:
    """Return whether two recordings repeat the same test (module notes)."""
    if a.layout != b.layout or _channels(a) != _channels(b) or _free(a) != _free(b):
        return False
    n_a, n_b = len(a.time), len(b.time)
    if abs(n_a - n_b) > LENGTH_SLACK * max(n_a, n_b) or abs(a.dt - b.dt) > 1e-9 * a.dt:
        return False
    if _free(a):
        x, y = initial_positions(a), initial_positions(b)
        if x.shape != y.shape or not x.size:
            return False
        size = max(float(np.linalg.norm(x)), float(np.linalg.norm(y)))
        return size > 0.0 and float(np.linalg.norm(x - y)) <= SAME_DROP * size
    return _inputs_match(a, b, min(n_a, n_b))


def spread(a: Trace, b: Trace) -> float:
    """Return the run-to-run spread of two repeats (NRMSE, both directions averaged)."""
    names = _channels(a)
    n = min(len(a.time), len(b.time))
    ya, yb = a.matrix(names)[:n], b.matrix(names)[:n]
    if _free(a):
        ratio = float(np.linalg.norm(initial_positions(a)) / np.linalg.norm(initial_positions(b)))
        yb = yb * ratio
    out = []
    for y, other, trace in ((ya, yb, a), (yb, ya, b)):
        noise = metrics.noise_std(y)
        scale = metrics.scale_from(y, noise, names)
        active = metrics.active_mask(y, noise, names)
        value, _ = metrics.nrmse_matrix(metrics.residual_matrix(y, other), scale, active)
        out.append(value)
    return float(np.mean(out))


def repeatability(traces: Sequence[Trace], names: Sequence[str]) -> Repeatability | None:
    """Return the spread of the repeats among ``traces`` (named ``names``), None without any."""
    pairs = []
    for (i, a), (j, b) in itertools.combinations(enumerate(traces), 2):
        if same_test(a, b):
            pairs.append((str(names[i]), str(names[j]), spread(a, b)))
    if not pairs:
        return None
    return Repeatability(float(np.mean([p[2] for p in pairs])), tuple(pairs))


__all__ = ['LENGTH_SLACK', 'Repeatability', 'SAME_DROP', 'initial_positions', 'repeatability',
           'same_test', 'spread']
