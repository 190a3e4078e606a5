# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof import``: measured files in, one recording of the INTERFACE layout out.

An import map (YAML, schema in INTERFACE.md "Import map") names the vehicle (its layout names
the corners), the sources (files, each with a time column and channel columns, ``value = scale *
column + offset``) and optionally the rate. :func:`load_map` validates it, :func:`import_map`
reads every source with :mod:`ride7dof_ros.io.readers` and brings every channel onto one sample
grid, :func:`to_trace` and :func:`write_import` turn the result into a recording.

The map and its keys beyond INTERFACE.md's example are described in
:mod:`ride7dof_ros.io.importmap`, the channels as measured and how they are brought onto the
grid (anti-alias FIR, interpolation, gaps) in :mod:`ride7dof_ros.io.series`; this module makes
the grid, starts the recording where the map says and turns the result into a recording.

Positions
---------
``disp_*``, ``travel_*`` and ``road_*`` are measured from where the recording starts
(INTERFACE.md), so their first finite value is subtracted (a channel's ``zero: false`` keeps
the mapped value as is); the subtracted value, in the map's frame (``scale * column + offset``),
is kept in the recording's metadata as ``initial_<channel>`` (m).

A free response
---------------
With ``no_road: true`` the map has no ``road_*`` channel: the road (rig base) is zero (no
``road/wheel_heights`` topic) and the recording's metadata says so: custom data
``ride7dof.no_road: 'True'`` (:func:`~ride7dof_ros.io.recording.read_recording` then sets
``trace.meta['no_road'] = True``) and ``ride7dof.initial_state: measured`` (``rest``
otherwise): the model is to start from the state the measured channels show at the first
sample, not from rest. With each position's map offset put at static equilibrium,
``initial_<channel>`` is that position's deviation from equilibrium, which is what
:func:`ride7dof_ros.core.simulation.replay` starts from.

Where the recording starts: ``start``
------------------------------------
By default the recording starts at the first point of the span every source covers. A map's
``start`` drops the samples before a later point and re-bases time at 0 there: the recording
starts at the last grid point at or before it (a drop test is better started an instant before
its release, still at rest, than after, already moving), and everything that is measured "from
where the recording starts" (the ``initial_<channel>`` positions above, the gaps) is measured
from that point. ``start`` is

* a number: seconds on the sources' clock (the time columns as read, after ``time_scale`` and
  ``time_offset``), inside the span every source covers; or
* ``release``: the release of a drop test (:func:`detect_release`), found from the mapped
  position sensors (``disp_*``, ``travel_*``) at their own sample rate, before resampling. For
  each channel the *held value* and its *noise floor* are the median and the scaled median
  absolute deviation (1.4826 MAD, the standard deviation of Gaussian noise; a hum of amplitude
  a gives 0.71 a, so the hum stays within 1.4 noise floors) of the samples before the
  channel first leaves them for good, its *departure*: the
  last sample within :data:`RELEASE_NOISE_FLOORS` noise floors of the held value before the
  channel first reaches half its largest excursion from its first value. The held samples
  are found by iterating from all samples before that half-excursion point until the
  departure no longer moves. A channel counts when it moves (its half-excursion lies beyond the
  noise band); the release is the earliest departure among them, so nothing had moved before
  it. The detection lags the true onset by the time the fall takes to reach the noise band:
  from rest with acceleration ``a`` it is ``sqrt(2 k sigma / a)``, where ``k`` is
  :data:`RELEASE_NOISE_FLOORS` (measured on the twelve drop tests of the half-car rig,
  ``examples/halfcar_rig``: at 500 Hz the recording's first sample lies -3.1 to +2.0 ms from
  the onset that a quadratic fit of the sprung LVDTs' fall extrapolates to; the quiet unsprung
  LVDTs often leave first). The result is kept in the metadata (``release``, ``start_s``,
  ``dropped_s``).

Equilibrium: ``equilibrium: settled``
-------------------------------------
A free response starts from ``initial_<channel>``, the deviation from static equilibrium, so
each position's map frame must have its zero at equilibrium. Where that is not known
beforehand (absolute transducer readings whose offsets differ run to run), ``equilibrium:
settled`` takes it from the run's own end, where a drop test has settled: for every mapped
position sensor (``disp_*``, ``travel_*``) the mean of the last :data:`SETTLED_SHARE` of the
(trimmed) recording, taken over whole periods of what still oscillates there (from its first
to its last upward crossing of that mean, when it crosses it at least twice; a settled channel
crosses it at its noise, so that is nearly the whole tail). The value is subtracted from the
channel (it is the map-frame value recorded as ``equilibrium_<channel>``, m) before the first
value is; a channel's own ``offset`` is then refused as contradictory. A run that is still
ringing at its end gives an equilibrium off by the decay over a period (measured: 0.15 mm, a
tenth of a 1.3 mm tail ringing with damping ratio 0.12, test/test_halfcar_import.py), a rig
with friction one anywhere in its sticking band: the settled value is an estimate, as any
equilibrium from a single run is.

Bad maps and files raise :class:`~ride7dof_ros.errors.ImportDataError`, one line naming the map
key or the file and column, and the problem.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from ride7dof_ros.errors import ImportDataError
from ride7dof_ros.io.importmap import (
    IMU_CHANNELS,
    ChannelMap,
    ImportMap,
    SourceMap,
    channel_unit,
    is_held,
    is_input,
    is_position,
    layout_channels,
    load_map,
)
from ride7dof_ros.io.series import (
    GAP_FACTOR,
    MAX_DECIMATION,
    PASSBAND_EDGE,
    RATE_TOLERANCE,
    STOPBAND_DB,
    TIME_NAMES,
    TIME_UNITS,
    VALUE_UNITS,
    Series,
    antialias_filter,
    read_series,
    resample_series,
    round_rate,
)

#: Most samples a recording's grid may hold (10 kHz for 2 hours).
MAX_SAMPLES = 72_000_000

#: A channel has left its held value when it is this many noise floors away (``start: release``):
#: well above a hum (1.4 noise floors at its peak) and Gaussian noise (beyond 5 sigma once in
#: 1.7 million samples), yet only sqrt(5) times the lag of a one-floor threshold.
RELEASE_NOISE_FLOORS = 5.0

#: Median absolute deviation to standard deviation, for Gaussian noise.
MAD_TO_SIGMA = 1.4826

#: Share of the recording, at its end, whose mean is the settled value (``equilibrium: settled``).
SETTLED_SHARE = 0.25


@dataclasses.dataclass
class Imported:
    """
    Every channel on one grid.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Grid times from its first point (s).
    origin : float
        Time of the first grid point in the sources' clock (s).
    rate : float
        Grid rate (Hz).
    channels : dict of str to ndarray
        Channel values on the grid, NaN where none was measured.
    warnings : list of str
        What was found and kept visible (gaps, NaN, cut spans, units).
    gaps : list of dict
        ``{'channel', 'start', 'end', 'samples'}`` of each run of NaN grid points (s from the
        first grid point).
    initial : dict of str to float
        The value subtracted from each zeroed position channel (m), after the equilibrium.
    resampling : dict of str to str
        How each channel came onto the grid.
    dropped : float
        Seconds dropped before the recording's start (the map's ``start``).
    release : dict or None
        With ``start: release``, :func:`detect_release`'s result.
    equilibrium : dict of str to float
        With ``equilibrium: settled``, each position sensor's settled value (m, map frame).

    """

    time: np.ndarray
    origin: float
    rate: float
    channels: dict[str, np.ndarray]
    warnings: list[str]
    gaps: list[dict]
    initial: dict[str, float]
    resampling: dict[str, str]
    dropped: float = 0.0
    release: dict | None = None
    equilibrium: dict[str, float] = dataclasses.field(default_factory=dict)


def _held_departure(values: np.ndarray, floors: float) -> tuple[int, float, float] | None:
    """
    Return ``(departure, held, noise)`` of one position channel, or None when it stays held.

    ``values`` are its finite samples. ``departure`` is the index of the last held sample
    (-1 when the channel moves from its first sample), see :func:`detect_release`.
    """
    excursion = np.abs(values - values[0])
    largest = float(np.max(excursion))
    half = int(np.argmax(excursion >= 0.5 * largest)) if largest > 0.0 else 0
    if half == 0:
        return None
    end, held, noise = half, 0.0, 0.0
    for _ in range(50):  # converges in a few steps: the held samples shrink or stay
        window = values[:end]
        held = float(np.median(window))
        noise = MAD_TO_SIGMA * float(np.median(np.abs(window - held)))
        if noise == 0.0:  # quantised and constant: the resolution is the floor
            steps = np.abs(np.diff(values[:half]))
            noise = float(np.min(steps[steps > 0])) if np.any(steps > 0) else 0.0
        inside = np.flatnonzero(np.abs(values[:half] - held) <= floors * noise)
        new_end = int(inside[-1]) + 1 if len(inside) else 0
        if new_end == end or new_end == 0:
            end = new_end
            break
        end = new_end
    if abs(values[half] - held) <= floors * noise:
        return None  # its largest excursion is within its noise: it does not move
    return end - 1, held, noise


def detect_release(series: list[Series], floors: float = RELEASE_NOISE_FLOORS) -> dict:
    """
    Return when a drop test's body was released: the last sample before anything moved.

    Parameters
    ----------
    series : list of Series
        The channels as measured; the position sensors (``disp_*``, ``travel_*``) are used.
    floors : float
        How many noise floors away from its held value a channel has left it.

    Returns
    -------
    dict
        ``time`` (s, the sources' clock: the last held sample of the earliest channel to
        move), ``channel`` (that channel) and per channel ``channels[name] = {'time', 'held',
        'noise'}`` (s, m, m) for every position sensor that moves.

    Raises
    ------
    ImportDataError
        When no position sensor is mapped, none moves beyond its noise, or one moves from the
        first sample on (no held part to start from).

    Notes
    -----
    The rule of the module docstring ("Where the recording starts"): each channel's held value
    and noise floor are the median and 1.4826 MAD of its samples before its departure, the
    departure the last sample within ``floors`` noise floors of the held value before the
    channel first reaches half its largest excursion, found by iteration.

    """
    found: dict[str, dict] = {}
    used = [s for s in series if is_held(s.name)]
    if not used:
        raise ImportDataError('start: release needs a position sensor (disp_*, travel_*)')
    for s in used:
        finite = np.isfinite(s.values)
        result = _held_departure(s.values[finite], floors)
        if result is None:
            continue
        index, held, noise = result
        if index < 0:
            raise ImportDataError(f'{s.where}: start: release: {s.name} moves from its first '
                                  f'sample on ({held:.6g} m held, noise {noise:.3g} m); the '
                                  f'file holds no held part before a release')
        found[s.name] = {'time': float(s.time[finite][index]), 'held': held, 'noise': noise}
    if not found:
        names = ', '.join(s.name for s in used)
        raise ImportDataError(f'start: release: none of {names} leaves its held value by more '
                              f'than {floors:g} noise floors; no release to start from')
    first = min(found, key=lambda name: found[name]['time'])
    return {'time': found[first]['time'], 'channel': first, 'channels': found}


def settled_value(values: np.ndarray, share: float = SETTLED_SHARE) -> float:
    """
    Return the settled value of a position at the end of a free response.

    The mean of the last ``share`` of ``values`` (finite samples only), taken from the first to
    the last upward crossing of that mean when there are two or more (whole periods of what
    still oscillates), else over the whole tail. NaN when the tail holds no finite sample.
    """
    tail = values[int(math.floor(len(values) * (1.0 - share))):]
    tail = tail[np.isfinite(tail)]
    if len(tail) == 0:
        return math.nan
    mean = float(np.mean(tail))
    above = tail >= mean
    ups = np.flatnonzero(~above[:-1] & above[1:]) + 1
    if len(ups) >= 2:
        mean = float(np.mean(tail[ups[0]:ups[-1]]))
    return mean


def _start_index(spec: ImportMap, series: list[Series], grid: np.ndarray,
                 rate: float) -> tuple[int, dict | None]:
    """Return the grid index the recording starts at (the map's ``start``) and the release."""
    if spec.start is None:
        return 0, None
    release = None
    if spec.start == 'release':
        try:
            release = detect_release(series)
        except ImportDataError as err:
            raise ImportDataError(f'{spec.path}: {err}') from err
        at, what = release['time'], f'the release ({release["channel"]} leaves its held value)'
    else:
        at, what = float(spec.start), f'start {spec.start:g} s'
    dt = 1.0 / rate
    if not grid[0] - RATE_TOLERANCE * dt <= at < grid[-1]:
        raise ImportDataError(f'{spec.path}: {what} at {at:.6g} s lies outside the span every '
                              f'source covers ({grid[0]:.6g} to {grid[-1]:.6g} s)')
    index = int(math.floor((at - grid[0]) * rate + RATE_TOLERANCE))
    return max(0, min(index, len(grid) - 2)), release


def _runs(missing: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], missing.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def _grid(spec: ImportMap, series: list[Series]) -> tuple[np.ndarray, float]:
    """Return the grid every channel goes onto (s, the sources' clock) and its rate (Hz)."""
    rate = spec.rate or round_rate(max(1.0 / s.period for s in series))
    start = max(float(s.time[0]) for s in series)
    end = min(float(s.time[-1]) for s in series)
    if end <= start:
        spans = ', '.join(f'{s.where} {s.time[0]:.6g}..{s.time[-1]:.6g} s' for s in series)
        raise ImportDataError(f'{spec.path}: the sources do not overlap in time ({spans}); '
                              f'is every time in seconds from a common start (time_offset, '
                              f'time_scale)?')
    if not math.isfinite(rate):
        raise ImportDataError(f'{spec.path}: the fastest channel has a sample rate of {rate} '
                              f'Hz; set the rate in the map')
    if (end - start) * rate > MAX_SAMPLES:
        raise ImportDataError(f'{spec.path}: {end - start:.6g} s at {rate:.6g} Hz would be '
                              f'{(end - start) * rate:.3g} samples, more than {MAX_SAMPLES}; '
                              f'check the time columns (time_scale) or set the rate in the map')
    dt = 1.0 / rate
    anchor = next((s for s in series if abs(s.period * rate - 1.0) < RATE_TOLERANCE), None)
    origin = start
    if anchor is not None:
        origin = float(anchor.time[np.searchsorted(anchor.time, start - RATE_TOLERANCE * dt)])
    n = int(math.floor((end - origin) * rate + RATE_TOLERANCE)) + 1
    if n < 2:
        raise ImportDataError(f'{spec.path}: the span every source covers ({start:.6g} to '
                              f'{end:.6g} s) holds fewer than two samples at {rate:.6g} Hz')
    return origin + np.arange(n) * dt, rate


def import_map(spec: ImportMap | str | Path) -> Imported:
    """
    Read every source of an import map and bring its channels onto one grid.

    Parameters
    ----------
    spec : ImportMap or str or Path
        A validated map or the path of its YAML.

    Returns
    -------
    Imported
        The channels on the grid, with what was reported.

    Raises
    ------
    ImportDataError
        Naming the file, column and problem.

    """
    if not isinstance(spec, ImportMap):
        spec = load_map(spec)
    warnings: list[str] = []
    series = [s for source in spec.sources for s in read_series(source, warnings)]
    grid, rate = _grid(spec, series)
    origin, dt = float(grid[0]), 1.0 / rate
    first_index, release = _start_index(spec, series, grid, rate)
    for s in series:
        cut = [what for what, amount in (('start', origin - s.time[0]),
                                         ('end', s.time[-1] - grid[-1])) if amount > 1.5 * dt]
        if cut:
            warnings.append(f'{s.where}: {" and ".join(cut)} outside the span every source '
                            f'covers ({origin:.6g} to {grid[-1]:.6g} s) dropped')
    out = Imported(time=grid[first_index:] - float(grid[first_index]),
                   origin=float(grid[first_index]), rate=rate, channels={}, warnings=warnings,
                   gaps=[], initial={}, resampling={},
                   dropped=float(grid[first_index]) - origin, release=release)
    zero = {c.name: c.zero for source in spec.sources for c in source.channels}
    for s in series:
        values, how = resample_series(s, grid, rate)
        out.resampling[s.name] = how
        out.channels[s.name] = _on_grid(spec, s, values[first_index:], grid, zero[s.name], out)
    return out


def _on_grid(spec: ImportMap, s: Series, values: np.ndarray, grid: np.ndarray, zero: bool,
             out: Imported) -> np.ndarray:
    """Return a resampled channel from the start, its gaps reported and its zero subtracted."""
    time, start = out.time, out.origin
    n = len(time)
    missing = ~np.isfinite(values)
    if np.all(missing):
        raise ImportDataError(f'{s.where}: no finite value inside the span every source '
                              f'covers from the start ({start:.6g} to {grid[-1]:.6g} s)')
    runs = _runs(missing)
    for first, last in runs:
        out.gaps.append({'channel': s.name, 'start': float(time[first]),
                         'end': float(time[last]), 'samples': int(last - first + 1)})
    if runs:
        out.warnings.append(f'{s.where}: {s.name} has {int(np.sum(missing))} of {n} grid '
                            f'samples without data in {len(runs)} run(s), the first at '
                            f'{time[runs[0][0]]:.4f} s (gaps or NaN); kept as NaN')
    if spec.equilibrium == 'settled' and is_held(s.name):
        out.equilibrium[s.name] = settled_value(values)
        if not math.isfinite(out.equilibrium[s.name]):
            raise ImportDataError(f'{s.where}: equilibrium: settled: {s.name} has no '
                                  f'finite value in the last {SETTLED_SHARE:g} of the '
                                  f'recording')
        values = values - out.equilibrium[s.name]
    if zero:
        first = float(values[np.flatnonzero(~missing)[0]])
        out.initial[s.name] = first
        values = values - first
    return values


def to_trace(spec: ImportMap, data: Imported):
    """
    Return the :class:`~ride7dof_ros.core.trace.Trace` of an import, in the map's layout.

    Unmapped forces are zero, an unmapped speed is the map's constant; with ``no_road`` the road
    is zero. ``meta`` holds what :func:`write_recording` stores as ``ride7dof.*`` custom data
    (module docstring: ``no_road``, ``initial_state``, ``initial_<channel>``) and the lists
    ``warnings`` and ``gaps``.
    """
    from ride7dof_ros.core.trace import Trace

    n = len(data.time)
    zeros = np.zeros(n)
    corners = spec.corners
    road = np.column_stack([data.channels.get(f'road_{c}', zeros) for c in corners])
    forces = np.column_stack([data.channels.get(f'force_{c}', zeros) for c in corners])
    speed = data.channels.get('speed', np.full(n, spec.speed))
    order = layout_channels(spec.layout)
    sensors = {name: data.channels[name] for name in order
               if name in data.channels and not is_input(name)}
    meta: dict[str, Any] = {
        'scenario': f'import of {spec.path.name}', 'source': f'ride7dof import {spec.path}',
        'import_map': str(spec.path), 'rate_hz': data.rate,
        'vehicle': str(spec.vehicle) if spec.vehicle else 'nominal',
        'initial_state': 'measured' if spec.no_road else 'rest',
        'source_start_s': data.origin,
        'resampling': '; '.join(f'{k}: {v}' for k, v in data.resampling.items()),
        'import_warnings': ' | '.join(data.warnings) if data.warnings else 'none',
        'warnings': list(data.warnings), 'gaps': list(data.gaps)}
    if spec.no_road:  # only then: the custom data string 'False' would read as true
        meta['no_road'] = True
    for name, value in data.initial.items():
        meta[f'initial_{name}'] = value
    if spec.start is not None:
        meta['start'] = str(spec.start)
        meta['start_s'] = data.origin
        meta['dropped_s'] = data.dropped
    if data.release is not None:
        meta['release'] = ('; '.join(
            f'{name} held {v["held"]:.6g} m (noise {v["noise"]:.3g} m) until {v["time"]:.6g} s'
            for name, v in data.release['channels'].items())
            + f'; released after {data.release["time"]:.6g} s ({data.release["channel"]})')
    for name, value in data.equilibrium.items():
        meta[f'equilibrium_{name}'] = value
    return Trace(time=data.time, start_ns=0, channels=sensors, road=road, speed=speed,
                 forces=forces, meta=meta, layout=spec.layout)


def write_import(map_path: str | Path, out: str | Path):
    """
    Import the files of the map at ``map_path`` and write the recording ``out``.

    Returns ``(trace, imported)``. Raises :class:`ImportDataError` for a bad map or file and
    :class:`~ride7dof_ros.errors.RecordingError` when the recording cannot be written.
    """
    from ride7dof_ros.io.recording import write_recording

    spec = load_map(map_path)
    data = import_map(spec)
    trace = to_trace(spec, data)
    write_recording(trace, out)
    return trace, data


__all__ = ['GAP_FACTOR', 'IMU_CHANNELS', 'MAD_TO_SIGMA', 'MAX_DECIMATION', 'MAX_SAMPLES',
           'PASSBAND_EDGE', 'RATE_TOLERANCE', 'RELEASE_NOISE_FLOORS', 'SETTLED_SHARE',
           'STOPBAND_DB', 'TIME_NAMES', 'TIME_UNITS', 'VALUE_UNITS', 'ChannelMap', 'ImportMap',
           'Imported', 'Series', 'SourceMap', 'antialias_filter', 'channel_unit',
           'detect_release', 'import_map', 'is_input', 'is_position', 'layout_channels',
           'load_map', 'read_series', 'resample_series', 'settled_value', 'to_trace',
           'write_import']
