# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Repeat-to-repeat spread of drop tests: the NRMSE between repeats of the same test.

``python examples/halfcar_rig/repeatability.py REC_1 REC_2 [REC_3 ...]`` takes imported
recordings of one test (``ride7dof import`` with ``start: release`` and ``equilibrium:
settled``, as the maps here do), each channel as its deviation from the run's settled value
(the recording's values plus ``initial_<channel>``) from the release on, cut to the shortest,
and prints the NRMSE of every ordered pair (``nrmse(measured=a, predicted=b)`` of
:mod:`ride7dof_ros.diagnosis.metrics`, the diagnosis's own normalisation: per channel the RMS of
the difference over the measured channel's dynamic RMS, floored, averaged over the active
channels, with every repeat as a peer), then their mean and range. A second line per pair
scales ``b`` per channel by its least-squares factor onto ``a`` first: the share of the spread
that differing drop heights alone explain is the difference.
"""

from __future__ import annotations

import dataclasses
import itertools
import sys

import numpy as np

from ride7dof_ros.core.trace import Trace
from ride7dof_ros.diagnosis.metrics import nrmse
from ride7dof_ros.io.recording import read_recording


def deviations(trace: Trace, n: int) -> Trace:
    """Return the first ``n`` samples of ``trace``, each position as its deviation (m)."""
    channels = {name: values[:n] + float(trace.meta.get(f'initial_{name}', 0.0))
                for name, values in trace.channels.items()}
    return dataclasses.replace(trace, time=trace.time[:n], channels=channels,
                               road=trace.road[:n], speed=trace.speed[:n],
                               forces=trace.forces[:n])


def fitted(measured: Trace, other: Trace) -> Trace:
    """Return ``other`` with each channel scaled by its least-squares factor onto ``measured``."""
    channels = {}
    for name, values in other.channels.items():
        target = measured.channels[name]
        both = np.isfinite(values) & np.isfinite(target)
        gain = float(np.dot(values[both], target[both]) / np.dot(values[both], values[both]))
        channels[name] = gain * values
    return dataclasses.replace(other, channels=channels)


def main(paths: list[str]) -> int:
    """Print the pairwise spread of the recordings ``paths``; return the exit code."""
    if len(paths) < 2:
        print(__doc__.strip().split('\n\n')[1], file=sys.stderr)
        return 2
    traces = [read_recording(p) for p in paths]
    n = min(len(t.time) for t in traces)
    runs = [deviations(t, n) for t in traces]
    plain, scaled = [], []
    for (i, a), (j, b) in itertools.permutations(enumerate(runs), 2):
        overall, per = nrmse(a, b, peers=runs)
        plain.append(overall)
        matched, _ = nrmse(a, fitted(a, b), peers=runs)
        scaled.append(matched)
        print(f'{paths[i]} <- {paths[j]}: NRMSE {overall:.3f} ('
              + ', '.join(f'{k} {v:.3f}' for k, v in per.items())
              + f'); heights matched {matched:.3f}')
    print(f'{len(runs)} repeats, {n} samples ({runs[0].time[-1]:.3f} s) each: NRMSE mean '
          f'{np.mean(plain):.3f} (range {min(plain):.3f} to {max(plain):.3f}); with the '
          f'heights matched {np.mean(scaled):.3f} ({min(scaled):.3f} to {max(scaled):.3f})')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
