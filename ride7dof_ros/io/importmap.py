# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The import map of ``ride7dof import``: its schema, read and validated.

An import map (YAML, schema in INTERFACE.md "Import map") names the vehicle (its layout names
the corners), the sources (files, each with a time column and channel columns, ``value = scale *
column + offset``) and optionally the rate. :func:`load_map` validates it into an
:class:`ImportMap`; :mod:`ride7dof_ros.io.importer` reads the files it names.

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

Bad maps raise :class:`~ride7dof_ros.errors.ImportDataError`, one line naming the map and the
key, and the problem.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ride7dof_ros.errors import ImportDataError, Ride7dofError
from ride7dof_ros.io.readers import FORMATS

#: The body IMU's channels (INTERFACE.md "Channels"), recorded together.
IMU_CHANNELS = ('imu_ax', 'imu_ay', 'imu_az', 'imu_wx', 'imu_wy', 'imu_wz')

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


def is_held(name: str) -> bool:
    """Whether channel ``name`` is a position sensor (what release and equilibrium use)."""
    return name.startswith(('disp_', 'travel_'))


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
        The validated map (the files themselves are read by
        :func:`~ride7dof_ros.io.importer.import_map`).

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
    top = _top_level(where, data, base)
    raw_sources = data.get('sources')
    if not isinstance(raw_sources, list) or not raw_sources:
        raise _fail(f'{where}: sources', f'must be a non-empty list of files, got '
                                         f'{raw_sources!r}')
    known = layout_channels(top['layout'])
    seen: dict[str, int] = {}
    sources = [_source(f'{where}: sources[{i}]', i, raw, base, known, seen)
               for i, raw in enumerate(raw_sources)]
    _check_channels(where, data, top, sources, seen)
    return ImportMap(path=path, sources=tuple(sources), **top)


def _top_level(where: str, data: Mapping, base: Path) -> dict[str, Any]:
    """Return the map's keys other than ``sources``, validated, as :class:`ImportMap` fields."""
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
    return {'vehicle': vehicle, 'layout': layout, 'corners': corners, 'rate': rate,
            'no_road': no_road, 'speed': speed, 'start': start, 'equilibrium': equilibrium}


def _source(at: str, i: int, raw: Any, base: Path, known: tuple[str, ...],
            seen: dict[str, int]) -> SourceMap:
    """Return source ``i`` of a map, validated; ``seen`` collects its channels' names."""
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
        channels.append(_channel(cat, name, spec))
    time_scale = raw.get('time_scale')
    if time_scale is not None:
        time_scale = _number(f'{at}.time_scale', time_scale, positive=True)
    for key in ('delimiter', 'decimal'):
        if raw.get(key) is not None and not isinstance(raw[key], str):
            raise _fail(f'{at}.{key}', f'must be a string, got {raw[key]!r}')
    return SourceMap(
        file=base / raw['file'], time=time, channels=tuple(channels), format=fmt,
        delimiter=raw.get('delimiter'), decimal=raw.get('decimal'),
        time_scale=time_scale,
        time_offset=_number(f'{at}.time_offset', raw.get('time_offset', 0.0)))


def _channel(cat: str, name: str, spec: Any) -> ChannelMap:
    """Return the mapped channel ``name`` (its column, or a mapping of its keys), validated."""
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
    return ChannelMap(
        name=name, column=_column_key(f'{cat}.column', spec['column']),
        scale=_number(f'{cat}.scale', spec.get('scale', 1.0)),
        offset=_number(f'{cat}.offset', spec.get('offset', 0.0)),
        time=channel_time, zero=zero, scale_given='scale' in spec)


def _check_channels(where: str, data: Mapping, top: Mapping[str, Any],
                    sources: list[SourceMap], seen: Mapping[str, int]) -> None:
    """Refuse a map whose channels as a whole cannot make a recording of its layout."""
    no_road, start, equilibrium = top['no_road'], top['start'], top['equilibrium']
    roads = [f'road_{c}' for c in top['corners']]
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
    positions = [c for source in sources for c in source.channels if is_held(c.name)]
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


__all__ = ['IMU_CHANNELS', 'ChannelMap', 'ImportMap', 'SourceMap', 'channel_unit', 'is_held',
           'is_input', 'is_position', 'layout_channels', 'load_map']
