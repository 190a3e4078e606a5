# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The study YAML of ``ride7dof sweep`` and the runs it expands into.

A study names a vehicle, scenarios and a sweep::

    name: damping_vs_speed
    vehicle: vehicle_nominal.yaml   # a vehicle YAML or model file (its vehicle block), relative
                                    # to the study file, or an inline mapping {layout: ..., ...}
    rate_hz: 200                    # sample rate of every run (Hz)
    duration: 20.0                  # length of each ISO 8608 run (s)
    batch_size: 50                  # runs per Dask task
    scenarios:
      - iso8608: {seeds: [1, 2, 3]} # random roads, one per seed, of the sweep's road_class
      - name: paper_pitch_test      # a built-in scenario or a scenario YAML (no road_class axis)
    sweep:
      mode: grid                    # grid (every combination) or random (samples points)
      speed: [10, 30, 5]            # m/s: low, high, count (linear)
      road_class: [B, C, D]         # ISO 8608 classes
      cs_front: [1500, 6000, 10, log]

An axis is ``[low, high, count]`` (``linear``) or ``[low, high, count, log]`` (geometric), a
list of names (``road_class``), ``{values: [...]}`` for given values or a single number. In
``mode: random`` (with ``samples: N`` and ``seed``), a numeric axis is drawn uniformly between
its bounds (log-uniformly for ``log``; ``[low, high]`` without a count is enough) and a list of
values uniformly among them. Axes: ``speed`` (m/s), ``road_class`` (``A`` ... ``H``, for
``iso8608`` scenarios, which then give no class of their own) and any parameter
:meth:`~ride7dof_ros.core.vehicle.VehicleParams.with_changes` takes for the vehicle's layout
(``cs_front``, ``kt``, ``mass``, ...).

Every run is one point of the sweep on one scenario (and one road seed); its id is a hash of
its inputs, so that a resumed study recognises the runs it has finished. A bad study (unknown
key or parameter, empty grid, a range whose bounds are reversed) is one
:class:`~ride7dof_ros.errors.StudyError` line.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ride7dof_ros.core.road import ISO8608_CLASSES
from ride7dof_ros.core.scenario import Scenario, load_scenario, scenario_from_mapping
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import Ride7dofError, StudyError
from ride7dof_ros.io.modelfile import load_model

#: Top-level keys of a study file.
STUDY_KEYS = ('name', 'vehicle', 'rate_hz', 'duration', 'batch_size', 'scenarios', 'sweep')
#: Keys of the sweep that are not axes.
SWEEP_OPTIONS = ('mode', 'samples', 'seed')
#: Axes that are not vehicle parameters.
INPUT_AXES = ('speed', 'road_class')
#: The most runs a study may expand into.
MAX_RUNS = 10_000_000
#: Extra ISO 8608 road beyond the distance the fastest run covers (m).
ROAD_MARGIN = 10.0


@dataclasses.dataclass(frozen=True)
class Axis:
    """
    One swept input.

    Attributes
    ----------
    name : str
        ``speed`` (m/s), ``road_class`` or a vehicle parameter name (SI units).
    values : tuple
        The grid values (numbers, or road class names).
    low, high : float or None
        Bounds of a numeric range (random mode draws between them); None for given values.
    scale : str
        ``linear``, ``log`` or ``values``.

    """

    name: str
    values: tuple
    low: float | None = None
    high: float | None = None
    scale: str = 'values'

    def draw(self, rng: np.random.Generator) -> Any:
        """Return one value drawn for a random sample."""
        if self.scale == 'values':
            return self.values[int(rng.integers(len(self.values)))]
        if self.scale == 'log':
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))


@dataclasses.dataclass(frozen=True)
class ScenarioEntry:
    """
    One scenario of a study: a random ISO 8608 road per seed, or a fixed scenario.

    Attributes
    ----------
    label : str
        Name in the results (``iso8608`` or the scenario's name).
    seeds : tuple of int
        Road seeds (ISO 8608); ``(None,)`` for a fixed scenario.
    road_class : str or None
        The class of an ISO 8608 entry without a ``road_class`` axis.
    scenario : Scenario or None
        The fixed scenario (None for ISO 8608).

    """

    label: str
    seeds: tuple = (None,)
    road_class: str | None = None
    scenario: Scenario | None = None

    @property
    def is_iso(self) -> bool:
        """Whether the entry is an ISO 8608 random road."""
        return self.scenario is None


@dataclasses.dataclass(frozen=True)
class Run:
    """
    One run of a study: a point of the sweep on one scenario.

    Attributes
    ----------
    run_id : str
        Hash of the inputs (16 hex digits): the same run has the same id in a resumed study.
    index : int
        Position in the study's run list.
    scenario : str
        The scenario's label.
    road_seed : int or None
        The ISO 8608 road's seed.
    road_class : str or None
        The ISO 8608 road's class.
    speed : float
        Forward speed (m/s).
    params : tuple of (str, float)
        The swept vehicle parameters and their values.
    entry : int
        Index of the scenario entry in the study.

    """

    run_id: str
    index: int
    scenario: str
    road_seed: int | None
    road_class: str | None
    speed: float
    params: tuple
    entry: int

    def inputs(self) -> dict[str, Any]:
        """Return the run's inputs as the columns of the results table."""
        out = {'run_id': self.run_id, 'scenario': self.scenario, 'road_class': self.road_class,
               'road_seed': self.road_seed, 'speed': self.speed}
        out.update(dict(self.params))
        return out


@dataclasses.dataclass(frozen=True)
class Study:
    """
    A study read from its YAML file.

    Attributes
    ----------
    name : str
        Name of the study.
    vehicle : VehicleParams
        The base vehicle (any layout); the swept parameters change it per run.
    vehicle_source : str
        Where the vehicle comes from (a path or ``inline``).
    scenarios : tuple of ScenarioEntry
        The scenarios.
    axes : tuple of Axis
        The swept inputs, in file order.
    mode : str
        ``grid`` or ``random``.
    samples : int
        Points drawn in random mode.
    seed : int
        Seed of the random draw.
    rate_hz : float
        Sample rate of every run (Hz).
    duration : float
        Length of each ISO 8608 run (s).
    batch_size : int
        Runs per task.
    road_length : float
        Length of every ISO 8608 road (m), the same for every speed so that a seed is one road.

    """

    name: str
    vehicle: VehicleParams
    vehicle_source: str
    scenarios: tuple
    axes: tuple
    mode: str = 'grid'
    samples: int = 0
    seed: int = 0
    rate_hz: float = 200.0
    duration: float = 20.0
    batch_size: int = 50
    road_length: float = 0.0

    @property
    def param_names(self) -> tuple[str, ...]:
        """The swept vehicle parameters, in file order."""
        return tuple(a.name for a in self.axes if a.name not in INPUT_AXES)

    def points(self) -> list[dict[str, Any]]:
        """Return the sweep's points: every combination (grid) or the drawn samples (random)."""
        if self.mode == 'grid':
            names = [a.name for a in self.axes]
            return [dict(zip(names, combo))
                    for combo in itertools.product(*(a.values for a in self.axes))]
        rng = np.random.default_rng(self.seed)
        return [{a.name: a.draw(rng) for a in self.axes} for _ in range(self.samples)]

    def runs(self) -> list[Run]:
        """Return every run of the study, in a fixed order."""
        out: list[Run] = []
        for number, point in enumerate(self.points()):
            params = tuple((name, float(point[name])) for name in self.param_names)
            for e, entry in enumerate(self.scenarios):
                for seed in entry.seeds:
                    road_class = (point.get('road_class', entry.road_class) if entry.is_iso
                                  else None)
                    speed = float(point['speed'] if 'speed' in point else
                                  (entry.scenario.speed if entry.scenario is not None
                                   else 20.0 / 3.6))
                    key = {'scenario': entry.label, 'entry': e, 'seed': seed,
                           'road_class': road_class, 'speed': repr(speed),
                           'params': [[n, repr(v)] for n, v in params],
                           'rate_hz': self.rate_hz,
                           'duration': self.duration if entry.is_iso else None}
                    if self.mode == 'random':
                        key['sample'] = number
                    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode())
                    out.append(Run(digest.hexdigest()[:16], len(out), entry.label, seed,
                                   road_class, speed, params, e))
        return out

    def iso_mapping(self, run: Run) -> dict[str, Any]:
        """
        Return the scenario of an ISO 8608 run as a scenario mapping (a scenario YAML's content).

        ``ride7dof simulate`` of that YAML is the same run.
        """
        if not self.scenarios[run.entry].is_iso:
            raise StudyError(f'run {run.run_id} is not on an ISO 8608 road')
        return {'name': f'iso8608_{run.road_class}_{run.road_seed}', 'speed': run.speed,
                'duration': self.duration, 'start': 0.0,
                'road': {'type': 'iso8608', 'road_class': run.road_class,
                         'length': self.road_length, 'seed': run.road_seed}}

    def scenario(self, run: Run) -> Scenario:
        """Return the scenario of a run."""
        entry = self.scenarios[run.entry]
        if entry.is_iso:
            return scenario_from_mapping(self.iso_mapping(run))
        return dataclasses.replace(entry.scenario, speed=run.speed)

    def params(self, run: Run) -> VehicleParams:
        """
        Return the vehicle of a run.

        Raises
        ------
        ParameterError
            When the swept values make an invalid vehicle (the run is then marked failed).

        """
        return self.vehicle.with_changes(**dict(run.params))

    def fingerprint(self) -> str:
        """Return a hash of everything that defines the runs' results (resume checks it)."""
        text = json.dumps({'vehicle': self.vehicle.as_dict(), 'rate_hz': self.rate_hz,
                           'duration': self.duration, 'road_length': self.road_length,
                           'scenarios': [repr(e) for e in self.scenarios]}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(f'{where}: expected a finite number, got {value!r}')
    return float(value)


def parse_axis(name: str, spec: Any, mode: str) -> Axis:
    """
    Return the axis of one sweep entry.

    Raises
    ------
    StudyError
        For an empty axis, a range whose low bound is not below its high bound, a count below
        2, a log range that does not stay positive or an unknown form.

    """
    where = f'sweep.{name}'
    if name == 'road_class':
        values = spec if isinstance(spec, (list, tuple)) else [spec]
        if not values:
            raise StudyError(f'{where}: empty axis, the grid has no point')
        classes = tuple(str(v).upper() for v in values)
        bad = [c for c in classes if c not in ISO8608_CLASSES]
        if bad:
            raise StudyError(f'{where}: unknown ISO 8608 class {bad[0]!r}; known: '
                             f'{", ".join(ISO8608_CLASSES)}')
        return Axis(name, classes)
    if isinstance(spec, Mapping):
        if set(spec) != {'values'}:
            raise StudyError(f'{where}: a mapping axis has one key, values; got '
                             f'{", ".join(map(str, spec))}')
        values = spec['values']
        if not isinstance(values, (list, tuple)) or not values:
            raise StudyError(f'{where}: empty axis, the grid has no point')
        return Axis(name, tuple(_number(where, v) for v in values))
    if not isinstance(spec, (list, tuple)):
        return Axis(name, (_number(where, spec),))
    items = list(spec)
    if not items:
        raise StudyError(f'{where}: empty axis, the grid has no point')
    scale = 'linear'
    if isinstance(items[-1], str):
        scale = items.pop().lower()
        if scale not in ('linear', 'log'):
            raise StudyError(f'{where}: scale must be linear or log, got {scale!r}')
    if len(items) == 2 and mode == 'random':
        items.append(2)
    if len(items) != 3:
        raise StudyError(f'{where}: a range is [low, high, count] or [low, high, count, log] '
                         f'(given values: {{values: [...]}}), got {list(spec)!r}')
    low, high = _number(where, items[0]), _number(where, items[1])
    count = items[2]
    if isinstance(count, bool) or not isinstance(count, int) or count < 2:
        raise StudyError(f'{where}: the count of a range must be an integer of at least 2, '
                         f'got {count!r}')
    if not low < high:
        raise StudyError(f'{where}: bad range, low {low:g} must be below high {high:g}')
    if scale == 'log' and low <= 0:
        raise StudyError(f'{where}: a log range needs a positive low bound, got {low:g}')
    grid = np.geomspace(low, high, count) if scale == 'log' else np.linspace(low, high, count)
    return Axis(name, tuple(float(v) for v in grid), low, high, scale)


def _vehicle(spec: Any, base: Path) -> tuple[VehicleParams, str]:
    if spec is None:
        return VehicleParams(), 'nominal'
    try:
        if isinstance(spec, Mapping):
            return VehicleParams.from_mapping(spec), 'inline'
        path = Path(str(spec))
        path = path if path.is_absolute() else base / path
        model = load_model(path)
    except Ride7dofError as err:
        raise StudyError(f'vehicle: {err}') from err
    if model.effects:
        raise StudyError(f'vehicle: {path} has effects ({", ".join(model.effect_names)}); a '
                         f'study runs the linear model: give its vehicle block only')
    return model.vehicle, str(path)


def _scenarios(spec: Any, base: Path, axis_names: Sequence[str]) -> tuple[ScenarioEntry, ...]:
    if not isinstance(spec, (list, tuple)) or not spec:
        raise StudyError('scenarios: a non-empty list of scenarios is needed')
    out = []
    for i, item in enumerate(spec):
        where = f'scenarios[{i}]'
        if isinstance(item, str):
            item = {'name': item}
        if not isinstance(item, Mapping) or len(item) != 1 or next(iter(item)) not in (
                'iso8608', 'name'):
            raise StudyError(f'{where}: one of {{iso8608: {{seeds: [...]}}}} or {{name: '
                             f'SCENARIO}}, got {item!r}')
        if 'name' in item:
            if 'road_class' in axis_names:
                raise StudyError(f'{where}: the road_class axis sweeps ISO 8608 roads; '
                                 f'{item["name"]!r} is not one')
            name = str(item['name'])
            path = Path(name)
            if not path.is_absolute() and (base / path).exists():
                name = str(base / path)
            try:
                scenario = load_scenario(name)
            except Ride7dofError as err:
                raise StudyError(f'{where}: {err}') from err
            if scenario.road_in_time and 'speed' in axis_names:
                raise StudyError(f'{where}: {scenario.name!r} is a rig test standing still; '
                                 f'the speed axis does not apply')
            out.append(ScenarioEntry(scenario.name, scenario=scenario))
            continue
        options = item['iso8608'] or {}
        if not isinstance(options, Mapping):
            raise StudyError(f'{where}.iso8608: a mapping {{seeds, road_class}}, got '
                             f'{options!r}')
        unknown = sorted(set(options) - {'seeds', 'road_class'})
        if unknown:
            raise StudyError(f'{where}.iso8608: unknown key {unknown[0]!r} (seeds, road_class)')
        seeds = options.get('seeds', [0])
        seeds = seeds if isinstance(seeds, (list, tuple)) else [seeds]
        if not seeds or any(isinstance(s, bool) or not isinstance(s, int) for s in seeds):
            raise StudyError(f'{where}.iso8608.seeds: a non-empty list of integers, got '
                             f'{seeds!r}')
        road_class = options.get('road_class')
        if (road_class is None) == ('road_class' not in axis_names):
            raise StudyError(f'{where}.iso8608: give the road class either here (road_class) '
                             f'or as the sweep axis road_class, once')
        if road_class is not None:
            road_class = str(road_class).upper()
            if road_class not in ISO8608_CLASSES:
                raise StudyError(f'{where}.iso8608.road_class: unknown class {road_class!r}; '
                                 f'known: {", ".join(ISO8608_CLASSES)}')
        out.append(ScenarioEntry('iso8608', tuple(int(s) for s in seeds), road_class))
    return tuple(out)


def study_from_mapping(data: Any, base: Path | None = None) -> Study:
    """
    Build a study from a study file's content (paths relative to ``base``).

    Raises
    ------
    StudyError
        One line naming the bad key or value.

    """
    base = Path(base) if base is not None else Path.cwd()
    if not isinstance(data, Mapping):
        raise StudyError(f'a study file holds a mapping, got {data!r}')
    unknown = sorted(str(k) for k in data if k not in STUDY_KEYS)
    if unknown:
        raise StudyError(f'{unknown[0]}: unknown key of a study; known: {", ".join(STUDY_KEYS)}')
    vehicle, source = _vehicle(data.get('vehicle'), base)
    sweep = data.get('sweep') or {}
    if not isinstance(sweep, Mapping):
        raise StudyError(f'sweep: a mapping of axes, got {sweep!r}')
    mode = sweep.get('mode', 'grid')
    if mode not in ('grid', 'random'):
        raise StudyError(f'sweep.mode: grid or random, got {mode!r}')
    samples, seed = sweep.get('samples'), sweep.get('seed', 0)
    if mode == 'random':
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise StudyError(f'sweep.samples: random mode needs a positive integer, got '
                             f'{samples!r}')
    elif samples is not None:
        raise StudyError('sweep.samples: applies to mode random only')
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise StudyError(f'sweep.seed: an integer, got {seed!r}')
    known = vehicle.layout_spec.parameters + ('gravity',)
    axes = []
    for name, spec in sweep.items():
        if name in SWEEP_OPTIONS:
            continue
        name = str(name)
        if name not in INPUT_AXES and name not in known:
            raise StudyError(f'sweep.{name}: unknown parameter for a {vehicle.layout} vehicle; '
                             f'known: {", ".join(INPUT_AXES + known)}')
        axis = parse_axis(name, spec, mode)
        if name not in INPUT_AXES:
            try:
                for value in (axis.values[0], axis.values[-1]):
                    vehicle.with_changes(**{name: value})
            except Ride7dofError as err:
                raise StudyError(f'sweep.{name}: {err}') from err
        elif name == 'speed' and min(axis.values) < 0:
            raise StudyError('sweep.speed: speeds must not be negative (m/s)')
        axes.append(axis)
    names = [a.name for a in axes]
    scenarios = _scenarios(data.get('scenarios'), base, names)
    rate = data.get('rate_hz', 200.0)
    duration = data.get('duration', 20.0)
    batch = data.get('batch_size', 50)
    rate, duration = _number('rate_hz', rate), _number('duration', duration)
    if rate <= 0 or duration <= 0:
        raise StudyError(f'rate_hz and duration must be positive, got {rate:g} and '
                         f'{duration:g}')
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise StudyError(f'batch_size: a positive integer, got {batch!r}')
    speed_axis = next((a for a in axes if a.name == 'speed'), None)
    top = (max(speed_axis.high or 0.0, max(speed_axis.values)) if speed_axis is not None
           else 20.0 / 3.6)
    study = Study(name=str(data.get('name', 'study')), vehicle=vehicle, vehicle_source=source,
                  scenarios=scenarios, axes=tuple(axes), mode=mode, samples=samples or 0,
                  seed=seed, rate_hz=rate, duration=duration, batch_size=batch,
                  road_length=float(math.ceil(top * duration + vehicle.wheelbase
                                              + ROAD_MARGIN)))
    points = samples if mode == 'random' else math.prod(len(a.values) for a in axes)
    count = points * sum(len(e.seeds) for e in scenarios)
    if count == 0:
        raise StudyError('the study has no run (empty grid)')
    if count > MAX_RUNS:
        raise StudyError(f'the study has {count} runs, more than {MAX_RUNS}')
    return study


def load_study(path: str | Path) -> Study:
    """
    Read a study file.

    Raises
    ------
    StudyError
        ``study PATH: ...`` for an unreadable file or a bad key or value.

    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise StudyError(f'cannot read study file {path}: {err}') from err
    try:
        return study_from_mapping(data, base=path.parent)
    except StudyError as err:
        raise StudyError(f'study {path}: {err}') from err


__all__ = ['Axis', 'INPUT_AXES', 'MAX_RUNS', 'Run', 'STUDY_KEYS', 'ScenarioEntry', 'Study',
           'load_study', 'parse_axis', 'study_from_mapping']
