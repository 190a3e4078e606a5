# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Measured channels as time series (:class:`Series`), read from their files and put on one grid.

:func:`read_series` reads the mapped channels of one source of an import map
(:mod:`ride7dof_ros.io.importmap`) with :mod:`ride7dof_ros.io.readers`, scales them and checks
their time; :func:`resample_series` puts one of them on the recording's grid, as
:func:`ride7dof_ros.io.importer.import_map` chooses it.

Bringing the sources onto one grid
----------------------------------
The grid runs at the map's ``rate`` (else the fastest channel's, from its median sample
interval, to six significant digits) over the span every channel covers; it is anchored on the
first channel sampled at that rate, whose samples are then copied unchanged. Each channel is cut
into *segments* at its gaps (a sample interval over 1.5 times its median) and at its NaN
samples, and each segment is resampled on its own, so nothing is ever interpolated across a gap
or a NaN: grid points between two segments stay NaN and are reported.

* **Faster than the grid (decimation).** An anti-alias low-pass comes first, else content above
  the grid's Nyquist frequency would fold onto the band the model is fitted in: a linear-phase
  Kaiser FIR designed at the channel's rate, flat to 0.1 % up to 0.8 times the grid's Nyquist
  frequency and about 60 dB down from the Nyquist frequency on (measured: 59.3 dB for 1 kHz to
  500 Hz, 60.4 dB for 2 kHz to 500 Hz), so what folds back is attenuated about 1000-fold. It
  is applied forwards with its delay removed (zero phase), the segment extended past its ends
  by its odd reflection (as :func:`scipy.signal.filtfilt` pads), which keeps value and slope
  continuous, so offsets and ramps (displacements) do not ring at the ends (measured: a 4 mm,
  1.3 Hz sine on a 3 mm offset, 1 kHz to 500 Hz, off by 1e-9 m in its first five samples);
  a fast tone is distorted there, within half the filter's length of the end (37 ms at 1 kHz
  to 500 Hz; measured: a 100 Hz sine 2.7 % off next to a NaN, 0.005 % beyond).
  The filtered signal, still at the channel's rate, is then placed on the grid as below: copied
  where the grid points are its samples, interpolated on the channel's own time stamps
  otherwise (a slightly fast or drifting DAQ clock, a segment that starts between grid points
  after a gap). Why not :func:`scipy.signal.resample_poly`: it computes the same outputs when
  the grid falls on the channel's samples, but after a gap at an odd sample, or with a clock a
  little off, its outputs lie between grid points and must be interpolated again at the grid's
  rate, where a cubic spline is no longer accurate near the band edge (measured: a 100 Hz sine
  from 1 kHz onto 500 Hz after a NaN at an odd sample, 0.9 % off; filtered at the source rate
  and interpolated there, 0.005 %).
* **At the grid rate or slower, or off the grid.** Interpolation, which cannot alias: a sensor
  channel with a not-a-knot cubic spline (measured: shifting a sine at a tenth of the sample
  rate by half a sample errs by 0.045 % of its amplitude, linear interpolation by 4.9 %);
  inputs (road, force, speed) linearly, as a recording's road is first-order hold between
  samples (INTERFACE.md). Samples already on the grid (within 0.1 % of a period) are copied.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ride7dof_ros.errors import ImportDataError
from ride7dof_ros.io.importmap import ChannelMap, SourceMap, channel_unit, is_input
from ride7dof_ros.io.readers import (
    Column,
    MeasuredFile,
    TextFile,
    open_measured,
    shown,
    split_unit,
)

#: Largest ratio of a channel's rate to the recording's (the anti-alias FIR grows with it).
MAX_DECIMATION = 1000

#: A sample interval longer than this many median intervals is a gap.
GAP_FACTOR = 1.5

#: Relative tolerance of "the same rate" and "on the grid" (share of a period).
RATE_TOLERANCE = 1e-3

#: Attenuation (dB) of the anti-alias filter's stopband and its passband edge (share of Nyquist).
STOPBAND_DB = 60.0
PASSBAND_EDGE = 0.8

#: Time units a header may state, and their factor to seconds.
TIME_UNITS = {'s': 1.0, 'sec': 1.0, 'secs': 1.0, 'seconds': 1.0, 'ms': 1e-3, 'msec': 1e-3,
              'us': 1e-6, 'µs': 1e-6, 'μs': 1e-6, 'ns': 1e-9, 'min': 60.0}

#: Units a value column may state, per SI unit of a channel, and their factor to it.
VALUE_UNITS = {'m': {'m': 1.0, 'mm': 1e-3, 'cm': 1e-2, 'um': 1e-6, 'µm': 1e-6, 'in': 0.0254},
               'm/s^2': {'m/s^2': 1.0, 'm/s²': 1.0, 'm/s2': 1.0, 'g': 9.80665,
                         'mm/s^2': 1e-3},
               'rad/s': {'rad/s': 1.0, 'deg/s': math.pi / 180, '°/s': math.pi / 180,
                         'dps': math.pi / 180},
               'N': {'n': 1.0, 'kn': 1e3}, 'm/s': {'m/s': 1.0, 'km/h': 1 / 3.6}}


@dataclasses.dataclass
class Series:
    """
    One channel as measured: time stamps and values, before the grid.

    Attributes
    ----------
    name : str
        The channel.
    where : str
        ``file: column 'key'``, for messages.
    time : ndarray
        Time stamps (s), finite and strictly increasing.
    values : ndarray
        Values in the channel's SI unit, NaN kept.

    """

    name: str
    where: str
    time: np.ndarray
    values: np.ndarray

    @property
    def period(self) -> float:
        """Median sample interval (s)."""
        return float(np.median(np.diff(self.time)))


def _time_scale(source: SourceMap, unit: str, where: str, warnings: list[str]) -> float:
    if source.time_scale is not None:
        return source.time_scale
    if unit and unit.strip().lower() in TIME_UNITS:
        return TIME_UNITS[unit.strip().lower()]
    if unit:
        warnings.append(f'{where}: time unit {unit!r} not known; taken as seconds (set '
                        f'time_scale)')
    return 1.0


def _unit_check(chan: ChannelMap, column: Column, where: str, warnings: list[str]) -> None:
    unit = (column.unit or split_unit(column.name)[1]).strip()
    si = channel_unit(chan.name)
    factors = VALUE_UNITS[si]
    factor = factors.get(unit.lower()) if unit else None
    if factor is not None and factor != 1.0 and not chan.scale_given:
        warnings.append(f'{where}: column is in {unit} but {chan.name} is in {si} and no scale '
                        f'is given; set scale: {factor:.6g}')


#: Header names (case-insensitive, without the unit) of a time column.
TIME_NAMES = frozenset({'t', 'time', 'times', 'timestamp', 'zeit', 'x_value', 'sec', 'seconds'})


def _pair_check(measured: MeasuredFile, chan: ChannelMap, key: int | str | None,
                time: np.ndarray, where: str, warnings: list[str]) -> None:
    """
    Warn when a text column follows a time column other than the one it is given.

    Files of time/value pairs (a rig's scopes) give each value column its own time; when the
    column just before ``chan``'s is a time column that differs from ``key``'s by more than 1 %
    of a sample interval, the map likely needs ``time:`` on this channel.
    """
    if not isinstance(measured, TextFile) or key is None:
        return
    j, k = measured.find(chan.column), measured.find(key)
    if j == 0 or j - 1 == k:
        return
    left = measured.column(j - 1)
    name, unit = split_unit(left.name)
    if name.casefold() not in TIME_NAMES and unit.lower() not in TIME_UNITS:
        return
    both = np.isfinite(left.values) & np.isfinite(time)
    if np.sum(both) < 2:
        return
    period = float(np.median(np.abs(np.diff(time[both])))) or 1.0
    off = float(np.max(np.abs(left.values[both] - time[both])))
    if off > 0.01 * period:
        warnings.append(f'{where}: follows time column {j - 1} ({shown(left.name)}), which '
                        f'differs from the time column {key!r} it is given by up to {off:.6g} '
                        f'(file units); if that is the time of these values, set time: '
                        f'{j - 1} on {chan.name}')


def read_series(source: SourceMap, warnings: list[str]) -> list[Series]:
    """
    Read the channels of one source as time stamps and scaled values.

    Drops samples without a finite time (reported), refuses time that goes backwards or
    repeats.
    """
    options = {k: v for k, v in (('delimiter', source.delimiter),
                                 ('decimal', source.decimal)) if v is not None}
    with open_measured(source.file, source.format, **options) as measured:
        return [_read_channel(source, measured, chan, warnings) for chan in source.channels]


def _read_channel(source: SourceMap, measured: MeasuredFile, chan: ChannelMap,
                  warnings: list[str]) -> Series:
    """Return one mapped channel of an open file as a :class:`Series`."""
    column = measured.column(chan.column)
    where = f'{source.file}: column {chan.column!r}'
    key = chan.time if chan.time is not None else source.time
    time_raw = measured.time_of(column, key)
    scale = _time_scale(source, measured.time_unit(column, key),
                        f'{source.file}: time column {key!r}', warnings)
    time = np.asarray(time_raw, dtype=float) * scale + source.time_offset
    values = chan.scale * np.asarray(column.values, dtype=float) + chan.offset
    _unit_check(chan, column, where, warnings)
    _pair_check(measured, chan, key, np.asarray(time_raw, dtype=float), where, warnings)
    values[~np.isfinite(values)] = np.nan
    good = np.isfinite(time)
    if not np.all(good):
        lost = int(np.sum(~good & np.isfinite(values)))
        if lost:
            warnings.append(f'{where}: {lost} values without a time stamp (time column '
                            f'{key!r} empty or NaN) dropped')
        time, values = time[good], values[good]
    if len(time) < 2:
        raise ImportDataError(f'{where}: fewer than two samples with a time stamp')
    step = np.diff(time)
    bad = np.flatnonzero(step <= 0)
    if len(bad):
        k = int(bad[0])
        problem = 'repeats' if step[k] == 0 else 'goes backwards'
        raise ImportDataError(f'{where}: time ({key!r}) {problem} at sample {k + 1} '
                              f'({time[k]:.9g} s then {time[k + 1]:.9g} s)')
    if not np.any(np.isfinite(values)):
        raise ImportDataError(f'{where}: holds no finite value')
    return Series(name=chan.name, where=where, time=time, values=values)


def round_rate(rate: float) -> float:
    """Return a rate (Hz) to six significant digits."""
    return float(f'{rate:.6g}')


def antialias_filter(ratio: float) -> np.ndarray:
    """
    Return the anti-alias FIR for a grid at ``ratio`` times a channel's rate (< 1).

    Designed at the channel's rate (unit DC gain, odd length, linear phase): passband to
    :data:`PASSBAND_EDGE` of the grid's Nyquist frequency, :data:`STOPBAND_DB` dB down from it
    on, Kaiser window.
    """
    from scipy.signal import firwin, kaiserord

    nyquist = ratio  # the grid's Nyquist frequency, as a share of the channel's
    numtaps, beta = kaiserord(STOPBAND_DB, (1.0 - PASSBAND_EDGE) * nyquist)
    numtaps |= 1
    return firwin(numtaps, 0.5 * (1.0 + PASSBAND_EDGE) * nyquist, window=('kaiser', beta))


def _lowpass(values: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """Filter ``values`` with ``taps``, zero phase, the ends extended by odd reflection."""
    from scipy.signal import oaconvolve

    if len(values) < 2:
        return values
    pad = len(taps) // 2
    padded = np.pad(values, pad, mode='reflect', reflect_type='odd')
    return oaconvolve(padded, taps, mode='valid')


def _segments(series: Series) -> list[tuple[int, int]]:
    """Return (first, last) index of each run of finite values without a gap in time."""
    finite = np.isfinite(series.values)
    link = finite[1:] & finite[:-1] & (np.diff(series.time) <= GAP_FACTOR * series.period)
    starts = np.flatnonzero(finite & ~np.concatenate([[False], link]))
    ends = np.flatnonzero(finite & ~np.concatenate([link, [False]]))
    return [(int(a), int(b)) for a, b in zip(starts, ends)]


def _place(t: np.ndarray, v: np.ndarray, grid: np.ndarray, out: np.ndarray, kind: str,
           dt: float) -> str:
    """Put the gap-free samples ``(t, v)`` on the grid points they span; return how."""
    from scipy.interpolate import CubicSpline

    inside = np.flatnonzero((grid >= t[0] - RATE_TOLERANCE * dt)
                            & (grid <= t[-1] + RATE_TOLERANCE * dt))
    if len(inside) == 0:
        return 'none'
    if len(t) == 1:
        out[inside] = v[0]
        return 'copied'
    tg = grid[inside]
    near = np.clip(np.searchsorted(t, tg), 1, len(t) - 1)
    near = np.where(np.abs(t[near - 1] - tg) <= np.abs(t[near] - tg), near - 1, near)
    if np.all(np.abs(t[near] - tg) < RATE_TOLERANCE * dt):  # every grid point is a sample
        out[inside] = v[near]
        return 'copied'
    tq = np.clip(grid[inside], t[0], t[-1])
    if kind == 'cubic' and len(t) >= 4 and np.all(np.diff(t) > 0):
        out[inside] = CubicSpline(t, v)(tq)
        return 'cubic spline'
    out[inside] = np.interp(tq, t, v)
    return 'linear'


def resample_series(series: Series, grid: np.ndarray, rate: float) -> tuple[np.ndarray, str]:
    """
    Return ``series`` on ``grid`` (NaN where it has no samples) and how it was resampled.

    See the module docstring: an anti-alias low-pass at the channel's rate when it is faster
    than the grid, then the samples at the grid points copied, or cubic (sensors) or linear
    (inputs) interpolation, segment by segment.
    """
    dt = 1.0 / rate
    out = np.full(len(grid), np.nan)
    kind = 'linear' if is_input(series.name) else 'cubic'
    src_rate = 1.0 / series.period
    how = set()
    taps = None
    if src_rate > rate * (1.0 + RATE_TOLERANCE):
        if src_rate > MAX_DECIMATION * rate:
            raise ImportDataError(f'{series.where}: sampled at {src_rate:.6g} Hz, more than '
                                  f'{MAX_DECIMATION} times the {rate:.6g} Hz of the '
                                  f'recording; check its time column (time_scale) or set the '
                                  f'rate in the map')
        taps = antialias_filter(rate / src_rate)
        how.add('anti-alias FIR')
    for first, last in _segments(series):
        t = series.time[first:last + 1]
        v = series.values[first:last + 1]
        if taps is not None:
            v = _lowpass(v, taps)
        how.add(_place(t, v, grid, out, kind, dt))
    how.discard('none')
    return out, ' + '.join(sorted(how)) or 'none'


__all__ = ['GAP_FACTOR', 'MAX_DECIMATION', 'PASSBAND_EDGE', 'RATE_TOLERANCE', 'STOPBAND_DB',
           'TIME_NAMES', 'TIME_UNITS', 'VALUE_UNITS', 'Series', 'antialias_filter',
           'read_series', 'resample_series', 'round_rate']
