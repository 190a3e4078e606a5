# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Test scenarios: a road, a constant speed, a duration and optional actuator force pulses.

Built-in scenarios are listed in :data:`BUILTIN`; any other is read from a YAML file such as::

    name: my_test
    speed: 5.556          # m/s
    duration: 5.0         # s
    road: {type: bump, height: 0.075, length: 0.4, ramp: 0.02, start: 5.556, tracks: both}
    actuator:             # optional force pulses
      - {corner: fl, start: 1.0, duration: 0.5, force: 500.0}

Road types: ``flat``, ``bump``, ``step``, ``sine``, ``swept_sine``, ``iso8608`` (keys
``road_class``, ``length``, ``seed``) and ``csv`` (key ``path``, relative to the YAML file).

A rig drives its base plates (the "road") in time, standing still: ``road_in_time: true``
reads the road profile's distance axis as time (its metres as seconds: a bump of length 0.2
lasts 0.2 s, a sine of wavelength 0.5 has 2 Hz), with speed 0 (leave ``speed`` out)::

    name: rig_sweep
    road_in_time: true
    duration: 8.0
    road: {type: swept_sine, amplitude: 0.004, wavelength_start: 2.0, wavelength_end: 0.1,
           length: 8.0, start: 0.5}
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.layout import LAYOUTS, get_layout
from ride7dof_ros.core.vehicle import CORNERS
from ride7dof_ros.errors import ScenarioError

#: 20 km/h, the seed paper's test speed (m/s).
PAPER_SPEED = 20.0 / 3.6

#: Corner names of every layout, as an actuator pulse may name them.
PULSE_CORNERS = tuple(dict.fromkeys(c for layout in LAYOUTS.values() for c in layout.corners))


@dataclasses.dataclass(frozen=True)
class ForcePulse:
    """
    A rectangular actuator force pulse at one corner.

    Attributes
    ----------
    corner : str
        A corner of the vehicle's layout: ``fl``, ``fr``, ``rl``, ``rr`` (full), ``f``, ``r``
        (half_pitch), ``l``, ``r`` (half_roll) or ``q`` (quarter).
    start : float
        Start time (s).
    duration : float
        Length of the pulse (s).
    force : float
        Actuator force (N), positive pushes the body up and the wheel down.
    """

    corner: str
    start: float
    duration: float
    force: float

    def __post_init__(self) -> None:
        if self.corner not in PULSE_CORNERS:
            raise ScenarioError(f'actuator pulse: corner must be one of {PULSE_CORNERS}, '
                                f'got {self.corner!r}')
        for name in ('start', 'duration', 'force'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ScenarioError(f'actuator pulse: {name} must be a finite number, '
                                    f'got {value!r}')
        if self.duration <= 0:
            raise ScenarioError(f'actuator pulse: duration must be positive, '
                                f'got {self.duration!r}')


@dataclasses.dataclass(frozen=True)
class Scenario:
    """
    A test: the vehicle drives over ``road`` at constant ``speed`` for ``duration`` seconds.

    Attributes
    ----------
    name : str
        Name used in recordings and reports.
    road : Road
        The road profile.
    speed : float
        Forward speed (m/s).
    duration : float
        Length of the test (s).
    start : float
        Distance of the front axle along the road at time zero (m).
    actuator : tuple of ForcePulse
        Actuator force pulses (empty for a passive test).
    road_in_time : bool
        A rig's test: the road profile is a function of time (its distance axis in seconds)
        and the vehicle stands still (``speed`` must be 0).
    """

    name: str
    road: roads.Road
    speed: float = PAPER_SPEED
    duration: float = 5.0
    start: float = 0.0
    actuator: tuple[ForcePulse, ...] = ()
    road_in_time: bool = False

    def __post_init__(self) -> None:
        for name in ('speed', 'duration', 'start'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ScenarioError(f'scenario {self.name!r}: {name} must be a finite number, '
                                    f'got {value!r}')
        if self.speed < 0:
            raise ScenarioError(f'scenario {self.name!r}: speed must not be negative, '
                                f'got {self.speed!r}')
        if self.duration <= 0:
            raise ScenarioError(f'scenario {self.name!r}: duration must be positive, '
                                f'got {self.duration!r}')
        if not isinstance(self.road_in_time, bool):
            raise ScenarioError(f'scenario {self.name!r}: road_in_time must be true or false, '
                                f'got {self.road_in_time!r}')
        if self.road_in_time and self.speed != 0:
            raise ScenarioError(f'scenario {self.name!r}: a road in time is a rig standing '
                                f'still; speed must be 0, got {self.speed!r}')

    def distance(self, t: np.ndarray) -> np.ndarray:
        """Return the front axle's distance along the road at times ``t`` (m; s in time)."""
        if self.road_in_time:
            return self.start + np.asarray(t, dtype=float)
        return self.start + self.speed * np.asarray(t, dtype=float)

    def wheel_heights(self, t: np.ndarray, wheelbase: float,
                      layout: str = 'full') -> np.ndarray:
        """
        Return road heights under the tires at times ``t``, shape ``(..., n_corners)`` (m).

        A reduced layout's corner sees the road under its first member corner: the quarter car
        the front-left track, the half-roll car the front axle's two tracks, the half-pitch car
        the left track at both axles.
        """
        heights = self.road.wheel_heights(self.distance(t), wheelbase)
        if layout == 'full':
            return heights
        return np.ascontiguousarray(heights[..., list(get_layout(layout).representatives)])

    def forces(self, t: np.ndarray, layout: str = 'full') -> np.ndarray:
        """
        Return actuator forces at times ``t``, shape ``(..., n_corners)`` (N).

        Columns are the corners of the vehicle's ``layout``; a pulse at a corner the layout
        does not have is refused.
        """
        corners = get_layout(layout).corners if layout != 'full' else CORNERS
        t = np.asarray(t, dtype=float)
        out = np.zeros(t.shape + (len(corners),))
        for pulse in self.actuator:
            if pulse.corner not in corners:
                raise ScenarioError(f'scenario {self.name!r}: actuator pulse at corner '
                                    f'{pulse.corner!r}, but a {layout} vehicle has corners '
                                    f'{", ".join(corners)}')
            on = (t >= pulse.start) & (t < pulse.start + pulse.duration)
            out[..., corners.index(pulse.corner)] += np.where(on, pulse.force, 0.0)
        return out

    def events(self, wheelbase: float) -> dict[str, float]:
        """
        Return the times (s) of the scenario's events.

        ``front_impact`` and ``rear_impact`` are when the front and rear wheels reach the
        obstacle (rear = front + wheelbase / speed); ``obstacle_end_rear`` when the rear wheels
        leave it.
        """
        marks = self.road.events()
        if 'obstacle_start' not in marks or self.speed <= 0:
            return {}
        front = (marks['obstacle_start'] - self.start) / self.speed
        out = {'front_impact': front, 'rear_impact': front + wheelbase / self.speed}
        if 'obstacle_end' in marks:
            out['obstacle_end_rear'] = ((marks['obstacle_end'] - self.start + wheelbase)
                                        / self.speed)
        return out


def _paper_pitch_test() -> Scenario:
    # Front wheels reach the bump 1 s after the start, rear wheels 0.468 s later.
    return Scenario('paper_pitch_test', roads.Bump(start=PAPER_SPEED * 1.0),
                    speed=PAPER_SPEED, duration=5.0)


def _left_bump() -> Scenario:
    return Scenario('left_bump', roads.Bump(start=PAPER_SPEED * 1.0, tracks='left'),
                    speed=PAPER_SPEED, duration=5.0)


def _iso8608_c() -> Scenario:
    return Scenario('iso8608_c', roads.Iso8608Road('C', length=220.0, seed=8608),
                    speed=10.0, duration=20.0)


def _sine() -> Scenario:
    return Scenario('sine_1hz', roads.Sine(amplitude=0.01, wavelength=10.0), speed=10.0,
                    duration=10.0)


def _swept_sine() -> Scenario:
    # 0.5 Hz to 20 Hz at 10 m/s over 20 s.
    return Scenario('swept_sine', roads.SweptSine(amplitude=0.004, wavelength_start=20.0,
                                                  wavelength_end=0.5, length=200.0, start=5.0),
                    speed=10.0, duration=21.0)


def _step() -> Scenario:
    return Scenario('step', roads.Step(height=0.02, start=PAPER_SPEED * 1.0),
                    speed=PAPER_SPEED, duration=5.0)


def _actuator_pulse() -> Scenario:
    return Scenario('actuator_pulse', roads.Flat(), speed=0.0, duration=4.0,
                    actuator=(ForcePulse('fl', 1.0, 1.0, 800.0),))


#: Built-in scenarios by name.
BUILTIN = {
    'paper_pitch_test': _paper_pitch_test,
    'left_bump': _left_bump,
    'iso8608_c': _iso8608_c,
    'sine': _sine,
    'swept_sine': _swept_sine,
    'step': _step,
    'actuator_pulse': _actuator_pulse,
}

_ROAD_TYPES = {
    'flat': roads.Flat,
    'bump': roads.Bump,
    'step': roads.Step,
    'sine': roads.Sine,
    'swept_sine': roads.SweptSine,
    'iso8608': roads.Iso8608Road,
}


def road_from_mapping(spec: Mapping[str, Any], base: Path | None = None) -> roads.Road:
    """Build a road from a mapping with a ``type`` key and that road's parameters."""
    if not isinstance(spec, Mapping) or 'type' not in spec:
        raise ScenarioError(f'a road needs a mapping with a type, got {spec!r}')
    kwargs = {key: value for key, value in spec.items() if key != 'type'}
    kind = spec['type']
    if kind == 'csv':
        if 'path' not in kwargs:
            raise ScenarioError('a csv road needs a path')
        path = Path(kwargs['path'])
        if base is not None and not path.is_absolute():
            path = base / path
        return roads.CsvRoad(path)
    if kind not in _ROAD_TYPES:
        raise ScenarioError(f'unknown road type {kind!r}; known: '
                            f'{", ".join(sorted(_ROAD_TYPES) + ["csv"])}')
    try:
        return _ROAD_TYPES[kind](**kwargs)
    except TypeError as err:
        raise ScenarioError(f'road type {kind!r}: {err}') from err


def scenario_from_mapping(spec: Mapping[str, Any], base: Path | None = None) -> Scenario:
    """Build a scenario from a mapping (the YAML layout in this module's docstring)."""
    if not isinstance(spec, Mapping):
        raise ScenarioError(f'a scenario must be a mapping, got {spec!r}')
    known = {'name', 'road', 'speed', 'duration', 'start', 'actuator', 'road_in_time'}
    unknown = set(spec) - known
    if unknown:
        raise ScenarioError(f'unknown scenario keys: {", ".join(sorted(unknown))}')
    if 'road' not in spec:
        raise ScenarioError('a scenario needs a road')
    pulses = spec.get('actuator') or ()
    if not isinstance(pulses, (list, tuple)):
        raise ScenarioError(f'scenario actuator must be a list of pulses, got {pulses!r}')
    try:
        actuator = tuple(ForcePulse(**pulse) for pulse in pulses)
    except TypeError as err:
        raise ScenarioError(f'actuator pulse: {err}') from err
    in_time = spec.get('road_in_time', False)
    return Scenario(name=str(spec.get('name', 'custom')),
                    road=road_from_mapping(spec['road'], base),
                    speed=spec.get('speed', 0.0 if in_time is True else PAPER_SPEED),
                    duration=spec.get('duration', 5.0),
                    start=spec.get('start', 0.0),
                    actuator=actuator, road_in_time=in_time)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Return a built-in scenario by name, or read one from a YAML file."""
    key = str(name_or_path)
    if key in BUILTIN:
        return BUILTIN[key]()
    path = Path(key)
    if path.suffix not in ('.yaml', '.yml') and not path.exists():
        raise ScenarioError(f'unknown scenario {key!r}: not a built-in '
                            f'({", ".join(BUILTIN)}) and not a YAML file')
    try:
        spec = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ScenarioError(f'cannot read scenario file {path}: {err}') from err
    return scenario_from_mapping(spec, base=path.parent)
