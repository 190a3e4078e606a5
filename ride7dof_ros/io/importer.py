# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof import``: measured files in, one recording of the INTERFACE layout out.

An import map (YAML, schema in INTERFACE.md "Import map") names the vehicle (its layout names
the corners), the sources (files, each with a time column and channel columns, ``value = scale *
column + offset``) and optionally the rate. :func:`load_map` validates it, :func:`import_map`
reads every source with :mod:`ride7dof_ros.io.readers` and brings every channel onto one sample
grid, :func:`to_trace` and :func:`write_import` turn the result into a recording.

Map keys beyond INTERFACE.md's example
--------------------------------------
A source may also give ``format`` (``text``, ``lvm``, ``mat``, ``mdf``; else from the suffix),
``delimiter`` and ``decimal`` (text; else found from the data), ``time_scale`` (factor to
seconds; else from the time header's unit, ``(ms)``, ``[s]``..., else 1) and ``time_offset``
(s, added, to put the sources on a common start). A channel may be just its column, or give
``column``, ``scale``, ``offset``, its own ``time`` column (one of several time/value pairs in
a file) and ``zero`` (positions only, default true, see below). ``time`` may be left out where
the format gives each column its time (LVM, MDF). A value column whose header states a unit
other than the channel's SI unit (``(mm)``, ``[g]``...) with no ``scale`` given, and a text
column that follows a time column other than the one it is given, are warned about.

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
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ride7dof_ros.errors import ImportDataError, Ride7dofError
from ride7dof_ros.io.readers import (
    FORMATS,
    Column,
    MeasuredFile,
    TextFile,
    open_measured,
    shown,
    split_unit,
)

#: The body IMU's channels (INTERFACE.md "Channels"), recorded together.
IMU_CHANNELS = ('imu_ax', 'imu_ay', 'imu_az', 'imu_wx', 'imu_wy', 'imu_wz')

#: Largest ratio of a channel's rate to the recording's (the anti-alias FIR grows with it).
MAX_DECIMATION = 1000

#: Most samples a recording's grid may hold (10 kHz for 2 hours).
MAX_SAMPLES = 72_000_000

#: A sample interval longer than this many median intervals is a gap.
GAP_FACTOR = 1.5

#: Relative tolerance of "the same rate" and "on the grid" (share of a period).
RATE_TOLERANCE = 1e-3

#: Attenuation (dB) of the anti-alias filter's stopband and its passband edge (share of Nyquist).
STOPBAND_DB = 60.0
PASSBAND_EDGE = 0.8

#: A channel has left its held value when it is this many noise floors away (``start: release``):
#: well above a hum (1.4 noise floors at its peak) and Gaussian noise (beyond 5 sigma once in
#: 1.7 million samples), yet only sqrt(5) times the lag of a one-floor threshold.
RELEASE_NOISE_FLOORS = 5.0

#: Median absolute deviation to standard deviation, for Gaussian noise.
MAD_TO_SIGMA = 1.4826

#: Share of the recording, at its end, whose mean is the settled value (``equilibrium: settled``).
SETTLED_SHARE = 0.25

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

_SOURCE_KEYS = {'file', 'time', 'channels', 'format', 'delimiter', 'decimal', 'time_scale',
                'time_offset'}
_CHANNEL_KEYS = {'column', 'scale', 'offset', 'time', 'zero'}
_MAP_KEYS = {'vehicle', 'rate', 'no_road', 'speed', 'sources', 'start', 'equilibrium'}


def channel_unit(name: str) -> str:
    """Return the SI unit of channel ``name`` (INTERFACE.md "Channels")."""
    if name.startswith('imu_w'):
        return 'rad/s'
    if name.startswith(('imu_a', 'sprung_', 'unsprung_')):
        return 'm/s^2'
    if name.startswith(('disp_', 'travel_', 'road_')):
        return 'm'
    return 'N' if name.startswith('force_') else 'm/s'


def is_input(name: str) -> bool:
    """Whether channel ``name`` is an input (road, force, speed) rather than a sensor."""
    return name.startswith(('road_', 'force_')) or name == 'speed'


def is_position(name: str) -> bool:
    """Whether channel ``name`` is a position measured from where the recording starts."""
    return name.startswith(('disp_', 'travel_', 'road_'))


def layout_channels(layout: str) -> tuple[str, ...]:
    """Return every channel an import map may name for ``layout``: sensors, then inputs."""
    from ride7dof_ros.core.layout import LAYOUTS
    from ride7dof_ros.core.sensors import layout_channels as sensor_channels

    corners = LAYOUTS[layout].corners
    return (sensor_channels(layout) + tuple(f'{kind}_{c}' for kind in ('road', 'force')
                                            for c in corners) + ('speed',))


@dataclasses.dataclass(frozen=True)
class ChannelMap:
    """
    One mapped channel: ``value = scale * column + offset``.

    Attributes
    ----------
    name : str
        The channel (INTERFACE.md "Channels").
    column : int or str
        0-based column index or exact header / variable / signal name.
    scale : float
        Factor to the channel's SI unit (e.g. 0.001 for mm to m).
    offset : float
        Added after scaling, in the channel's SI unit.
    time : int or str or None
        This channel's own time column, instead of its source's.
    zero : bool
        Subtract the first finite value (positions: default True).
    """

    name: str
    column: int | str
    scale: float = 1.0
    offset: float = 0.0
    time: int | str | None = None
    zero: bool = False
    scale_given: bool = False


@dataclasses.dataclass(frozen=True)
class SourceMap:
    """
    One measured file and its channels.

    Attributes
    ----------
    file : Path
        The file (resolved against the map's folder).
    time : int or str or None
        Its time column (s); None where the format gives each column its time (LVM, MDF).
    channels : tuple of ChannelMap
        The channels it provides.
    format : str or None
        ``text``, ``lvm``, ``mat`` or ``mdf``; None: from the suffix.
    delimiter, decimal : str or None
        Of delimited text; None: found from the data.
    time_scale : float or None
        Factor of the time column to seconds; None: from the header's unit, else 1.
    time_offset : float
        Added to the scaled time (s), to put the sources on a common start.
    """

    file: Path
    time: int | str | None
    channels: tuple[ChannelMap, ...]
    format: str | None = None
    delimiter: str | None = None
    decimal: str | None = None
    time_scale: float | None = None
    time_offset: float = 0.0


@dataclasses.dataclass(frozen=True)
class ImportMap:
    """
    A validated import map.

    Attributes
    ----------
    path : Path
        The map file.
    vehicle : Path or None
        The vehicle YAML (None: the nominal full car).
    layout : str
        The vehicle's layout.
    corners : tuple of str
        Its corners.
    rate : float or None
        Sample rate of the recording (Hz); None: the fastest channel's.
    no_road : bool
        A free response: no road channel, the model starts from the measured state.
    speed : float
        Constant forward speed (m/s) unless a ``speed`` channel is mapped.
    sources : tuple of SourceMap
        The measured files.
    start : float or str or None
        Where the recording starts: seconds on the sources' clock, ``'release'`` (a drop test's
        release, :func:`detect_release`) or None (the start of the span every source covers).
    equilibrium : str or None
        ``'settled'``: each position sensor's zero at its settled value (module docstring);
        None: the map's offsets.
    """

    path: Path
    vehicle: Path | None
    layout: str
    corners: tuple[str, ...]
    rate: float | None
    no_road: bool
    speed: float
    sources: tuple[SourceMap, ...]
    start: float | str | None = None
    equilibrium: str | None = None


def _fail(where: str, problem: str) -> ImportDataError:
    return ImportDataError(f'{where}: {" ".join(problem.split())}')


def _number(where: str, value: Any, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value) or (positive and value <= 0):
        kind = 'a positive number' if positive else 'a finite number'
        raise _fail(where, f'must be {kind}, got {value!r}')
    return float(value)


def _column_key(where: str, value: Any) -> int | str:
    if isinstance(value, bool) or not isinstance(value, (int, str)) or (
            isinstance(value, int) and value < 0) or (isinstance(value, str)
                                                      and not value.strip()):
        raise _fail(where, f'must be a 0-based column index or a column name, got {value!r}')
    return value


def _keys(where: str, mapping: Any, allowed: set[str]) -> Mapping:
    if not isinstance(mapping, Mapping):
        raise _fail(where, f'must be a mapping, got {mapping!r}')
    unknown = sorted(str(k) for k in mapping if k not in allowed)
    if unknown:
        raise _fail(where, f'unknown key(s) {", ".join(unknown)}; known: '
                           f'{", ".join(sorted(allowed))}')
    return mapping


def _vehicle_layout(where: str, path: Path) -> tuple[str, tuple[str, ...]]:
    """Return the layout name and corners of the vehicle YAML at ``path`` (validated)."""
    from ride7dof_ros.core.vehicle import VehicleParams

    try:
        params = VehicleParams.from_yaml(path)
    except Ride7dofError as err:
        message = ' '.join(str(err).split())
        raise _fail(where, message if str(path) in message else f'{path}: {message}') from err
    return params.layout, tuple(params.corners)


def load_map(path: str | Path) -> ImportMap:
    """
    Read and validate an import map.

    Parameters
    ----------
    path : str or Path
        The map YAML; the files it names are relative to its folder.

    Returns
    -------
    ImportMap
        The validated map (the files themselves are read by :func:`import_map`).

    Raises
    ------
    ImportDataError
        Naming the map, the key and the problem.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as err:
        raise _fail(str(path), f'cannot read the import map: {err.strerror or err}') from err
    except yaml.YAMLError as err:
        raise _fail(str(path), f'not valid YAML: {" ".join(str(err).split())}') from err
    where = str(path)
    data = _keys(where, data, _MAP_KEYS)
    base = path.parent
    vehicle = None
    layout, corners = 'full', ('fl', 'fr', 'rl', 'rr')
    if data.get('vehicle') is not None:
        if not isinstance(data['vehicle'], str):
            raise _fail(f'{where}: vehicle', f'must be a file name, got {data["vehicle"]!r}')
        vehicle = base / data['vehicle']
        layout, corners = _vehicle_layout(f'{where}: vehicle', vehicle)
    rate = data.get('rate')
    if rate is not None:
        rate = _number(f'{where}: rate', rate, positive=True)
    no_road = data.get('no_road', False)
    if not isinstance(no_road, bool):
        raise _fail(f'{where}: no_road', f'must be true or false, got {no_road!r}')
    speed = _number(f'{where}: speed', data.get('speed', 0.0))
    start = data.get('start')
    if start is not None and start != 'release':
        if isinstance(start, str):
            raise _fail(f'{where}: start', f"must be a time (s) or 'release', got {start!r}")
        start = _number(f'{where}: start', start)
    equilibrium = data.get('equilibrium')
    if equilibrium not in (None, 'settled'):
        raise _fail(f'{where}: equilibrium', f"must be 'settled' (or left out), got "
                                             f'{equilibrium!r}')
    raw_sources = data.get('sources')
    if not isinstance(raw_sources, list) or not raw_sources:
        raise _fail(f'{where}: sources', f'must be a non-empty list of files, got '
                                         f'{raw_sources!r}')
    known = layout_channels(layout)
    sources, seen = [], {}
    for i, raw in enumerate(raw_sources):
        at = f'{where}: sources[{i}]'
        raw = _keys(at, raw, _SOURCE_KEYS)
        if not isinstance(raw.get('file'), str) or not raw['file'].strip():
            raise _fail(f'{at}.file', f'must be a file name, got {raw.get("file")!r}')
        fmt = raw.get('format')
        if fmt is not None and fmt not in set(FORMATS.values()):
            names = ', '.join(sorted(set(FORMATS.values())))
            raise _fail(f'{at}.format', f'must be one of {names}, got {fmt!r}')
        time = raw.get('time')
        if time is not None:
            time = _column_key(f'{at}.time', time)
        chans = _keys(f'{at}.channels', raw.get('channels'), set(known))
        if not chans:
            raise _fail(f'{at}.channels', 'maps no channel')
        channels = []
        for name, spec in chans.items():
            cat = f'{at}.channels.{name}'
            if name in seen:
                raise _fail(cat, f'is mapped twice (also in sources[{seen[name]}])')
            seen[name] = i
            if isinstance(spec, (int, str)) and not isinstance(spec, bool):
                spec = {'column': spec}
            spec = _keys(cat, spec, _CHANNEL_KEYS)
            if 'column' not in spec:
                raise _fail(cat, 'lacks its column')
            zero = spec.get('zero', is_position(name))
            if not isinstance(zero, bool):
                raise _fail(f'{cat}.zero', f'must be true or false, got {zero!r}')
            if zero and not is_position(name):
                raise _fail(f'{cat}.zero', 'applies to positions only (disp_*, travel_*, '
                                           'road_*)')
            channel_time = spec.get('time')
            if channel_time is not None:
                channel_time = _column_key(f'{cat}.time', channel_time)
            channels.append(ChannelMap(
                name=name, column=_column_key(f'{cat}.column', spec['column']),
                scale=_number(f'{cat}.scale', spec.get('scale', 1.0)),
                offset=_number(f'{cat}.offset', spec.get('offset', 0.0)),
                time=channel_time, zero=zero, scale_given='scale' in spec))
        time_scale = raw.get('time_scale')
        if time_scale is not None:
            time_scale = _number(f'{at}.time_scale', time_scale, positive=True)
        for key in ('delimiter', 'decimal'):
            if raw.get(key) is not None and not isinstance(raw[key], str):
                raise _fail(f'{at}.{key}', f'must be a string, got {raw[key]!r}')
        sources.append(SourceMap(
            file=base / raw['file'], time=time, channels=tuple(channels), format=fmt,
            delimiter=raw.get('delimiter'), decimal=raw.get('decimal'),
            time_scale=time_scale,
            time_offset=_number(f'{at}.time_offset', raw.get('time_offset', 0.0))))
    roads = [f'road_{c}' for c in corners]
    mapped_roads = [r for r in roads if r in seen]
    if no_road and mapped_roads:
        raise _fail(f'{where}: no_road', f'is true but the map gives {", ".join(mapped_roads)}')
    if not no_road and len(mapped_roads) < len(roads):
        missing = [r for r in roads if r not in seen]
        raise _fail(f'{where}: sources', f'map no {", ".join(missing)}: the road under every '
                                         f'tire is needed (set no_road: true for a free '
                                         f'response such as a drop test)')
    imu = [name for name in IMU_CHANNELS if name in seen]
    if imu and len(imu) < len(IMU_CHANNELS):
        missing = [name for name in IMU_CHANNELS if name not in seen]
        raise _fail(f'{where}: sources', f'map {", ".join(imu)} but not {", ".join(missing)}: '
                                         f'the body IMU is recorded as one sensor_msgs/Imu, so '
                                         f'map all six imu_* channels or none')
    if not any(not is_input(name) for name in seen):
        raise _fail(f'{where}: sources', 'map no sensor channel (only inputs)')
    if 'speed' in seen and 'speed' in data:
        raise _fail(f'{where}: speed', 'is given as a constant and mapped as a channel')
    positions = [c for source in sources for c in source.channels if _is_held(c.name)]
    if start == 'release' and not positions:
        raise _fail(f'{where}: start', "is 'release' but the map gives no position sensor "
                                       '(disp_*, travel_*) to find it from')
    if equilibrium is not None:
        if not positions:
            raise _fail(f'{where}: equilibrium', 'is settled but the map gives no position '
                                                 'sensor (disp_*, travel_*)')
        given = [c.name for c in positions if c.offset != 0.0]
        if given:
            raise _fail(f'{where}: equilibrium', f'is settled, which sets the offsets of the '
                                                 f'positions, but {", ".join(given)} give an '
                                                 f'offset of their own; remove one or the other')
    return ImportMap(path=path, vehicle=vehicle, layout=layout, corners=corners, rate=rate,
                     no_road=no_road, speed=speed, sources=tuple(sources), start=start,
                     equilibrium=equilibrium)


def _is_held(name: str) -> bool:
    """Whether channel ``name`` is a position sensor (what release and equilibrium use)."""
    return name.startswith(('disp_', 'travel_'))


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


def _round_rate(rate: float) -> float:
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
    used = [s for s in series if _is_held(s.name)]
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
    rate = spec.rate or _round_rate(max(1.0 / s.period for s in series))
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
    grid = origin + np.arange(n) * dt
    first_index, release = _start_index(spec, series, grid, rate)
    for s in series:
        cut = [what for what, amount in (('start', origin - s.time[0]),
                                         ('end', s.time[-1] - grid[-1])) if amount > 1.5 * dt]
        if cut:
            warnings.append(f'{s.where}: {" and ".join(cut)} outside the span every source '
                            f'covers ({origin:.6g} to {grid[-1]:.6g} s) dropped')
    channels, resampling, gaps, initial, settled = {}, {}, [], {}, {}
    start = float(grid[first_index])
    time = grid[first_index:] - start
    n = len(time)
    zero = {c.name: c.zero for source in spec.sources for c in source.channels}
    for s in series:
        values, how = resample_series(s, grid, rate)
        values = values[first_index:]
        resampling[s.name] = how
        missing = ~np.isfinite(values)
        if np.all(missing):
            raise ImportDataError(f'{s.where}: no finite value inside the span every source '
                                  f'covers from the start ({start:.6g} to {grid[-1]:.6g} s)')
        runs = _runs(missing)
        for first, last in runs:
            gaps.append({'channel': s.name, 'start': float(time[first]),
                         'end': float(time[last]), 'samples': int(last - first + 1)})
        if runs:
            warnings.append(f'{s.where}: {s.name} has {int(np.sum(missing))} of {n} grid '
                            f'samples without data in {len(runs)} run(s), the first at '
                            f'{time[runs[0][0]]:.4f} s (gaps or NaN); kept as NaN')
        if spec.equilibrium == 'settled' and _is_held(s.name):
            settled[s.name] = settled_value(values)
            if not math.isfinite(settled[s.name]):
                raise ImportDataError(f'{s.where}: equilibrium: settled: {s.name} has no '
                                      f'finite value in the last {SETTLED_SHARE:g} of the '
                                      f'recording')
            values = values - settled[s.name]
        if zero[s.name]:
            first = float(values[np.flatnonzero(~missing)[0]])
            initial[s.name] = first
            values = values - first
        channels[s.name] = values
    return Imported(time=time, origin=start, rate=rate, channels=channels, warnings=warnings,
                    gaps=gaps, initial=initial, resampling=resampling,
                    dropped=start - origin, release=release, equilibrium=settled)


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
