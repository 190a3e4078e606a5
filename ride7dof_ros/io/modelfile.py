# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The model file (``model.yaml``, INTERFACE.md "Model file"): a vehicle plus fitted effects.

``ride7dof gap`` writes one; ``ride7dof simulate --model``, ``ride7dof validate`` (and later
the node's ``model_file``) read it, and :meth:`ModelFile.plant_config` is the model with its
effects they run (:mod:`ride7dof_ros.core.plant`). The schema::

    vehicle: {layout: full, mass: 1250.0, kt_front: 230014.0, ...}
    effects:
      - name: bump_stop
        params: {clearance: 0.0158, force_at_1cm: 800.0, exponent: 2.0}
    normalisation: nominal_masses
    provenance: {created: ..., version: ..., nominal: {...}, verdict: [...], ...}

A vehicle YAML (``config/vehicle_nominal.yaml``) is a model file with no effects, and reads as
one. Everything is validated when a :class:`ModelFile` is built: an effect name outside the
INTERFACE table, a ``parameter:<name>`` among the effects (those belong in ``vehicle``), an
unknown, missing or out-of-range effect parameter, a bad vehicle parameter, a missing field or
a bad ``normalisation`` is one :class:`~ride7dof_ros.errors.ModelFileError` line naming the
field.
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import math
import types
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from ride7dof_ros.core.effects import PlantConfig, from_effects, realtime_problem
from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.plant import EffectStepper
from ride7dof_ros.core.sensors import SensorLayout
from ride7dof_ros.core.vehicle import PARAMETER_FIELDS, VehicleParams
from ride7dof_ros.errors import ModelFileError, Ride7dofError

#: How absolute values were fixed where the recordings determine only ratios.
NORMALISATIONS = ('nominal_masses', 'known_force', 'none')

#: Top-level keys of a model file.
MODEL_KEYS = ('vehicle', 'effects', 'normalisation', 'provenance')

# Physical ranges of effect parameters: (low, high, low inclusive). None: unbounded.
_FREE = (-math.inf, math.inf, True)
_NONNEG = (0.0, math.inf, True)
_POS = (0.0, math.inf, False)
_UNIT = (0.0, 1.0, True)

#: Every effect of the INTERFACE table a model file may hold (``parameter:<name>`` goes into
#: ``vehicle``, ``unexplained`` is no effect): its parameter sets (one of them, complete) and
#: optional parameters, each with its physical range.
EFFECTS: dict[str, tuple[tuple[dict[str, tuple], ...], dict[str, tuple]]] = {
    'damper_asymmetry': (({'compression_factor': _POS, 'rebound_factor': _POS},
                          {'compression_front': _POS, 'rebound_front': _POS,
                           'compression_rear': _POS, 'rebound_rear': _POS}), {}),
    'damper_digressive': (({'knee_speed': _POS, 'slope_ratio': _UNIT},), {}),
    'strut_friction': (({'force': _NONNEG, 'presliding': _POS},), {}),
    'bump_stop': (({'clearance': _NONNEG, 'force_at_1cm': _POS, 'exponent': _POS},), {}),
    'tire_liftoff': (({},), {}),
    'tire_enveloping': (({'cam_half_length': _NONNEG, 'cam_half_height': _POS,
                          'footprint': _NONNEG},), {}),
    'tire_damping': (({'damping': _NONNEG},), {'series_stiffness': _POS}),
    'anti_roll_bar': (({'rate_front': _NONNEG, 'rate_rear': _NONNEG, 'play': _NONNEG},
                       {'rate': _NONNEG, 'play': _NONNEG}), {}),
    'imu_offset': (({'x': _FREE, 'y': _FREE, 'z': _FREE},), {}),
    'sensor_lowpass': (({'cutoff': _POS},), {'order': (1.0, math.inf, True)}),
    'sensor_delay': (({'delay': _NONNEG},), {}),
    'actuator_gain': (({'gain': _FREE},), {}),
    'actuator_lag': (({'tau': _NONNEG, 'delay': _NONNEG},), {}),
    'guide_friction': (({'body': _NONNEG, 'wheel': _NONNEG, 'presliding': _POS},), {}),
    'sensor_drift': (({'rate': _FREE},), {}),
}
#: Effect names, in the order of the INTERFACE table.
EFFECT_NAMES = tuple(EFFECTS)
#: Effects a layout cannot have (it lacks the motion they act on).
_LAYOUT_EXCLUDES = {'quarter': ('anti_roll_bar', 'imu_offset'), 'half_pitch': ('anti_roll_bar',)}
#: A named choice an effect may carry besides its numbers, with its allowed values.
_CHOICES = {'sensor_lowpass': {'prototype': ('butterworth', 'bessel')}}


class Effect(NamedTuple):
    """One effect of a model file: its INTERFACE name and its parameters (SI units)."""

    name: str
    params: Mapping[str, Any]


def _check_number(field: str, value: Any, limits: tuple) -> float:
    """Return ``value`` as a float in ``limits`` or raise naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelFileError(f'{field} must be a number, got {value!r}')
    value = float(value)
    lo, hi, inclusive = limits
    if not math.isfinite(value):
        raise ModelFileError(f'{field} must be finite, got {value!r}')
    below = value < lo if inclusive else value <= lo
    if below or value > hi:
        where = ('non-negative' if (lo, inclusive) == (0.0, True) else 'positive'
                 if (lo, inclusive) == (0.0, False) else f'within [{lo:g}, {hi:g}]')
        raise ModelFileError(f'{field} must be {where}, got {value!r}')
    return value


def check_effect(index: int, name: Any, params: Any, layout: str) -> Effect:
    """
    Return a validated :class:`Effect`, the ``index``-th of a model file of ``layout``.

    Raises
    ------
    ModelFileError
        One line naming the field (``effects[i].name``, ``effects[i].params.<key>``).
    """
    where = f'effects[{index}]'
    if not isinstance(name, str):
        raise ModelFileError(f'{where}.name must be an effect name, got {name!r}')
    if name.startswith('parameter:'):
        raise ModelFileError(f'{where}.name {name!r} is a parameter: it belongs in the vehicle '
                             f'block ({name.split(":", 1)[1]}: value), not under effects')
    if name not in EFFECTS:
        raise ModelFileError(f'{where}.name: unknown effect {name!r}; known: '
                             f'{", ".join(EFFECT_NAMES)}')
    if name in _LAYOUT_EXCLUDES.get(layout, ()):
        raise ModelFileError(f'{where}.name: a {layout} vehicle cannot have {name!r}')
    if params is None:
        params = {}
    if not isinstance(params, Mapping):
        raise ModelFileError(f'{where}.params must be a mapping, got {params!r}')
    variants, optional = EFFECTS[name]
    choices = _CHOICES.get(name, {})
    keys = set(params)
    variant = next((v for v in variants if set(v) <= keys
                    and keys <= set(v) | set(optional) | set(choices)), None)
    if variant is None:
        known = set().union(*variants) | set(optional) | set(choices)
        unknown = sorted(str(k) for k in keys - known)
        if unknown:
            raise ModelFileError(f'{where}.params.{unknown[0]}: unknown parameter of {name}; '
                                 f'known: {", ".join(sorted(known))}')
        best = min(variants, key=lambda v: len(set(v) - keys))
        missing = sorted(set(best) - keys)
        mixed = f' (or {", ".join(sorted(set().union(*variants) - set(best)))})' if len(
            variants) > 1 and not missing else ''
        raise ModelFileError(f'{where}.params.{missing[0] if missing else sorted(keys)[0]}: '
                             f'{name} needs exactly {", ".join(sorted(best))}{mixed}')
    out: dict[str, Any] = {}
    for key, value in params.items():
        if key in choices:
            if value not in choices[key]:
                raise ModelFileError(f'{where}.params.{key} must be one of '
                                     f'{", ".join(choices[key])}, got {value!r}')
            out[key] = value
            continue
        limits = variant.get(key, optional.get(key))
        out[key] = _check_number(f'{where}.params.{key}', value, limits)
    return Effect(name, types.MappingProxyType(out))


def _plain(value: Any) -> Any:
    """Return ``value`` with tuples as lists and numpy scalars as Python numbers (for YAML)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, 'item') and callable(value.item):
        return value.item()
    return value


def vehicle_block(params: VehicleParams) -> dict[str, Any]:
    """
    Return the ``vehicle`` block: ``layout`` and every parameter of the layout, and ``gravity``.

    The full and half-pitch layouts give per-axle names (``kt_front``, ``kt_rear``), the
    half-roll and quarter layouts the axle-free ones (``kt``); reading the block back gives
    ``params`` exactly.
    """
    spec = LAYOUTS[params.layout]
    out: dict[str, Any] = {'layout': params.layout}
    for name in spec.parameters + ('gravity',):
        if name in PARAMETER_FIELDS:
            out[name] = float(getattr(params, name))
        elif f'{name}_front' not in spec.parameters:
            out[name] = float(getattr(params, f'{name}_front'))
    return out


@dataclasses.dataclass(frozen=True)
class ModelFile:
    """
    A vehicle and the effects fitted on top of it (INTERFACE.md "Model file").

    Attributes
    ----------
    vehicle : VehicleParams
        The linear model's parameters, fitted values in place of the nominal ones.
    effects : tuple of Effect
        Accepted effects in the order of the verdict, ``(name, params)``; an actuator gain is
        the ``actuator_gain`` effect (INTERFACE lists it as one), see :attr:`actuator_gain`.
    normalisation : str
        ``nominal_masses``, ``known_force`` or ``none`` (:data:`NORMALISATIONS`).
    provenance : mapping
        Where the model comes from: ``created``, ``version``, ``nominal``, ``verdict``,
        ``train``, ``holdout`` (free-form for a hand-written file).
    """

    vehicle: VehicleParams
    effects: tuple[Effect, ...] = ()
    normalisation: str = 'none'
    provenance: Mapping[str, Any] = dataclasses.field(
        default_factory=lambda: types.MappingProxyType({}))

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, VehicleParams):
            raise ModelFileError(f'vehicle must be VehicleParams, got {self.vehicle!r}')
        if isinstance(self.effects, (str, Mapping)) or not isinstance(self.effects, Sequence):
            raise ModelFileError(f'effects must be a list of effects, got {self.effects!r}')
        effects = []
        for i, effect in enumerate(self.effects):
            if isinstance(effect, Mapping):
                name, params = effect.get('name'), effect.get('params')
            elif isinstance(effect, (tuple, list)) and len(effect) == 2:
                name, params = effect
            else:
                raise ModelFileError(f'effects[{i}] must be a (name, params) pair, got '
                                     f'{effect!r}')
            effects.append(check_effect(i, name, params, self.vehicle.layout))
        names = [e.name for e in effects]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ModelFileError(f'effects[{names.index(twice[0], names.index(twice[0]) + 1)}]'
                                 f'.name: {twice[0]!r} appears twice')
        object.__setattr__(self, 'effects', tuple(effects))
        if self.normalisation not in NORMALISATIONS:
            raise ModelFileError(f'normalisation must be one of {", ".join(NORMALISATIONS)}, '
                                 f'got {self.normalisation!r}')
        if not isinstance(self.provenance, Mapping):
            raise ModelFileError(f'provenance must be a mapping, got {self.provenance!r}')
        object.__setattr__(self, 'provenance',
                           types.MappingProxyType(_plain(dict(self.provenance))))

    @property
    def effect_names(self) -> tuple[str, ...]:
        """The names of the effects, in order."""
        return tuple(e.name for e in self.effects)

    @property
    def actuator_gain(self) -> float:
        """The factor on the actuator force commands: the ``actuator_gain`` effect's, else 1."""
        for effect in self.effects:
            if effect.name == 'actuator_gain':
                return float(effect.params['gain'])
        return 1.0

    def plant_config(self, imu_position: Sequence[float] = (0.0, 0.0, 0.0)) -> PlantConfig:
        """
        Return the model with its effects (:func:`ride7dof_ros.core.effects.from_effects`).

        ``imu_position`` is the sensor layout's IMU position (m), which an ``imu_offset``
        moves; the vehicle alone (a model with no effects) is the linear model.

        Raises
        ------
        ModelFileError
            For an effect the model cannot build (one line naming it).
        """
        try:
            return from_effects(self.vehicle, [(e.name, e.params) for e in self.effects],
                                tuple(float(v) for v in imu_position))
        except Ride7dofError as err:
            raise ModelFileError(f'effects: {err}') from err

    def stepper(self, rate_hz: float, layout: SensorLayout | None = None,
                road0: Sequence[float] | None = None,
                forces0: Sequence[float] | None = None) -> EffectStepper:
        """
        Return the model with its effects, stepped one sample at a time (a real-time loop).

        :class:`~ride7dof_ros.core.plant.EffectStepper` at ``rate_hz`` with the sensor
        ``layout`` (its IMU moved by an ``imu_offset``), at rest on ``road0``.

        Raises
        ------
        ModelFileError
            For a model that cannot run in real time (one line saying why) or a bad rate.
        """
        layout = layout if layout is not None else SensorLayout()
        try:
            return EffectStepper(self.plant_config(layout.imu_position), rate_hz, layout,
                                 None if road0 is None else np.asarray(road0, dtype=float),
                                 None if forces0 is None else np.asarray(forces0, dtype=float))
        except Ride7dofError as err:
            raise ModelFileError(str(err)) from err

    def realtime_problem(self) -> str | None:
        """Return why the model cannot run one sample at a time in real time, or None."""
        return realtime_problem(self.plant_config())

    def to_dict(self) -> dict[str, Any]:
        """Return the file's content, plain Python types in the INTERFACE schema."""
        out: dict[str, Any] = {'vehicle': vehicle_block(self.vehicle),
                               'effects': [{'name': e.name, 'params': _plain(dict(e.params))}
                                           for e in self.effects],
                               'normalisation': self.normalisation}
        out['provenance'] = _plain(dict(self.provenance))
        return out

    @classmethod
    def from_mapping(cls, data: Any) -> ModelFile:
        """
        Build a model from a file's content.

        A mapping with a ``vehicle`` key is a model file (``effects``, ``normalisation``
        and ``provenance`` optional without effects; ``normalisation`` required with them); a
        mapping of parameter names at the top level is a vehicle file.

        Raises
        ------
        ModelFileError
            One line naming the bad or missing field.
        """
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ModelFileError(f'a model file holds a mapping, got {data!r}')
        if 'vehicle' not in data:
            extra = [k for k in MODEL_KEYS if k in data]
            if extra:
                raise ModelFileError(f'vehicle: missing (the file has {", ".join(extra)})')
            data = {'vehicle': data}
        unknown = sorted(str(k) for k in data if k not in MODEL_KEYS)
        if unknown:
            raise ModelFileError(f'{unknown[0]}: unknown key of a model file; known: '
                                 f'{", ".join(MODEL_KEYS)}')
        try:
            vehicle = VehicleParams.from_mapping(data['vehicle'] or {})
        except Ride7dofError as err:
            raise ModelFileError(f'vehicle: {err}') from err
        effects = data.get('effects') or []
        if isinstance(effects, (str, Mapping)) or not isinstance(effects, Sequence):
            raise ModelFileError(f'effects must be a list of {{name, params}}, got {effects!r}')
        for i, effect in enumerate(effects):
            if not isinstance(effect, Mapping):
                raise ModelFileError(f'effects[{i}] must be a mapping {{name, params}}, got '
                                     f'{effect!r}')
            for key in ('name', 'params'):
                if key not in effect:
                    raise ModelFileError(f'effects[{i}].{key}: missing')
            extra = sorted(str(k) for k in effect if k not in ('name', 'params'))
            if extra:
                raise ModelFileError(f'effects[{i}].{extra[0]}: unknown key (name, params)')
        if effects and 'normalisation' not in data:
            raise ModelFileError('normalisation: missing (a model with effects states it: '
                                 f'{", ".join(NORMALISATIONS)})')
        provenance = data.get('provenance')
        return cls(vehicle=vehicle, effects=tuple(effects),
                   normalisation=data.get('normalisation', 'none'),
                   provenance=provenance if provenance is not None else {})


def file_sha256(path: str | Path) -> str:
    """Return the sha256 of a file's bytes, hex (how a recording names the model it ran)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as err:
        raise ModelFileError(f'cannot read model file {path}: {err}') from err


def load_model(path: str | Path) -> ModelFile:
    """
    Read a model file (or a vehicle YAML, a model with no effects).

    Raises
    ------
    ModelFileError
        ``model file PATH: <field>: ...`` for an unreadable file or a bad or missing field.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise ModelFileError(f'cannot read model file {path}: {err}') from err
    try:
        return ModelFile.from_mapping(data)
    except ModelFileError as err:
        raise ModelFileError(f'model file {path}: {err}') from err


def write_model(path: str | Path, model: ModelFile, *, force: bool = False) -> Path:
    """
    Write ``model`` to ``path`` in the INTERFACE schema; return the path.

    Raises
    ------
    ModelFileError
        When ``path`` exists (unless ``force``) or cannot be written.
    """
    path = Path(path)
    if not isinstance(model, ModelFile):
        raise ModelFileError(f'write_model needs a ModelFile, got {model!r}')
    if path.exists() and not force:
        raise ModelFileError(f'model file {path} exists; pass force to overwrite it')
    content = model.to_dict()
    # The vehicle one parameter a line, as in a vehicle YAML; the rest compact.
    text = ('# ride7dof_ros model file (docs/INTERFACE.md "Model file"), SI units\n'
            + yaml.safe_dump({'vehicle': content.pop('vehicle')}, sort_keys=False,
                             default_flow_style=False)
            + yaml.safe_dump(content, sort_keys=False, default_flow_style=None, width=99))
    try:
        path.write_text(text)
    except OSError as err:
        raise ModelFileError(f'cannot write model file {path}: {err}') from err
    return path


def utc_now() -> str:
    """Return the current UTC time as ``YYYY-MM-DDTHH:MM:SSZ`` (``provenance.created``)."""
    return datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')


__all__ = ['EFFECTS', 'EFFECT_NAMES', 'Effect', 'ModelFile', 'NORMALISATIONS', 'check_effect',
           'file_sha256', 'load_model', 'utc_now', 'vehicle_block', 'write_model']
