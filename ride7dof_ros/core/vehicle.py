# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Vehicle parameters of the ride model, in any of its four layouts.

The nominal values are Table 1 of Abu Bakar, Mohd Samin & Abd Aziz (2014), completed by the
assumptions listed in ``shared/INTERFACE.md`` (60 % of the sprung weight on the front axle).
A reduced layout (:mod:`ride7dof_ros.core.layout`) describes a share of a car: a half car has
the body mass and inertia of its half and one wheel per axle (or side), a quarter car one
wheel under a quarter of the body; :meth:`VehicleParams.full_car` is the full car it is the
exact restriction of.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ride7dof_ros.core.layout import FULL_CORNERS, LAYOUTS, Layout, get_layout
from ride7dof_ros.errors import ParameterError

#: Corner order of the full car: front-left, front-right, rear-left, rear-right.
CORNERS = FULL_CORNERS

#: Per-axle parameters: ``<name>_front`` and ``<name>_rear``; ``<name>`` sets both.
AXLE_PARAMETERS = ('mu', 'ks', 'cs', 'kt', 'ct')


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    """
    Parameters of the ride model.

    For the ``half_roll`` and ``quarter`` layouts the front and rear values of each per-axle
    parameter must be equal (set them with the axle-free names ``mu``, ``ks``, ...); parameters
    a layout does not use (INTERFACE.md "Layouts") keep their values and have no effect.

    Attributes
    ----------
    mass : float
        Sprung mass M_b (kg).
    ixx : float
        Roll moment of inertia of the sprung mass about its CG (kg m^2).
    iyy : float
        Pitch moment of inertia of the sprung mass about its CG (kg m^2).
    l_f : float
        Distance from the sprung-mass CG to the front axle (m); ``l_r = wheelbase - l_f``.
    track : float
        Track width t, the same front and rear (m).
    wheelbase : float
        Wheelbase L (m).
    mu_front, mu_rear : float
        Unsprung mass per corner, front and rear axle (kg).
    ks_front, ks_rear : float
        Suspension spring rate per corner (N/m).
    cs_front, cs_rear : float
        Suspension damping per corner (N s/m).
    kt_front, kt_rear : float
        Tire vertical stiffness per corner (N/m).
    gravity : float
        Gravitational acceleration (m/s^2).
    ct_front, ct_rear : float
        Tire vertical damping per corner (N s/m); the tire force is ``kt (z_r - z_u) + ct
        (dz_r - dz_u)``.
    layout : str
        ``full`` (7 DOF), ``half_pitch``, ``half_roll`` or ``quarter``.
    """

    mass: float = 1250.0
    ixx: float = 289.0
    iyy: float = 3300.0
    l_f: float = 1.04
    track: float = 1.5
    wheelbase: float = 2.6
    mu_front: float = 50.0
    mu_rear: float = 50.0
    ks_front: float = 17900.0
    ks_rear: float = 17900.0
    cs_front: float = 3100.0
    cs_rear: float = 3100.0
    kt_front: float = 23000.0
    kt_rear: float = 23000.0
    gravity: float = 9.81
    ct_front: float = 0.0
    ct_rear: float = 0.0
    layout: str = 'full'

    def __post_init__(self) -> None:
        get_layout(self.layout)
        for field in dataclasses.fields(self):
            if field.name == 'layout':
                continue
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f'vehicle parameter {field.name!r} must be a number, '
                                     f'got {value!r}')
            if not math.isfinite(value) or value < 0.0:
                raise ParameterError(f'vehicle parameter {field.name!r} must be finite and '
                                     f'non-negative, got {value!r}')
            object.__setattr__(self, field.name, float(value))
        for name in ('mass', 'ixx', 'iyy', 'track', 'wheelbase', 'mu_front', 'mu_rear',
                     'kt_front', 'kt_rear'):
            if getattr(self, name) <= 0.0:
                raise ParameterError(f'vehicle parameter {name!r} must be positive, '
                                     f'got {getattr(self, name)!r}')
        if not 0.0 < self.l_f < self.wheelbase:
            raise ParameterError(f'vehicle parameter l_f must lie strictly between 0 and the '
                                 f'wheelbase {self.wheelbase} m, got {self.l_f!r}')
        if self.layout in ('half_roll', 'quarter'):
            for name in AXLE_PARAMETERS:
                front, rear = getattr(self, f'{name}_front'), getattr(self, f'{name}_rear')
                if front != rear:
                    raise ParameterError(f'layout {self.layout} has one {name}: {name}_front '
                                         f'{front!r} and {name}_rear {rear!r} differ; set '
                                         f'{name!r}')

    @property
    def layout_spec(self) -> Layout:
        """The :class:`~ride7dof_ros.core.layout.Layout` named by :attr:`layout`."""
        return LAYOUTS[self.layout]

    @property
    def corners(self) -> tuple[str, ...]:
        """The layout's corner names, in corner order."""
        return LAYOUTS[self.layout].corners

    def _per_corner(self, name: str) -> np.ndarray:
        front, rear = getattr(self, f'{name}_front'), getattr(self, f'{name}_rear')
        if self.layout == 'full':
            return np.array([front, front, rear, rear])
        if self.layout == 'half_pitch':
            return np.array([front, rear])
        return np.full(LAYOUTS[self.layout].n_corners, front)

    @property
    def l_r(self) -> float:
        """Distance from the sprung-mass CG to the rear axle (m)."""
        return self.wheelbase - self.l_f

    @property
    def corner_x(self) -> np.ndarray:
        """Longitudinal corner positions relative to the CG, corner order (m)."""
        if self.layout == 'full':
            return np.array([self.l_f, self.l_f, -self.l_r, -self.l_r])
        if self.layout == 'half_pitch':
            return np.array([self.l_f, -self.l_r])
        return np.zeros(LAYOUTS[self.layout].n_corners)

    @property
    def corner_y(self) -> np.ndarray:
        """Lateral corner positions relative to the CG, corner order, left + (m)."""
        half = 0.5 * self.track
        if self.layout == 'full':
            return np.array([half, -half, half, -half])
        if self.layout == 'half_roll':
            return np.array([half, -half])
        return np.zeros(LAYOUTS[self.layout].n_corners)

    @property
    def unsprung_mass(self) -> np.ndarray:
        """Unsprung mass per corner (kg)."""
        return self._per_corner('mu')

    @property
    def ks(self) -> np.ndarray:
        """Suspension spring rate per corner (N/m)."""
        return self._per_corner('ks')

    @property
    def cs(self) -> np.ndarray:
        """Suspension damping per corner (N s/m)."""
        return self._per_corner('cs')

    @property
    def kt(self) -> np.ndarray:
        """Tire stiffness per corner (N/m)."""
        return self._per_corner('kt')

    @property
    def ct(self) -> np.ndarray:
        """Tire damping per corner (N s/m)."""
        return self._per_corner('ct')

    def full_car(self) -> VehicleParams:
        """
        Return the full car this layout is the exact restriction of.

        Driven with the same road and force at every member corner (both wheels of an axle for
        ``half_pitch``, both of a side for ``half_roll``, all four for ``quarter``), the full
        car moves in the layout's subspace and its coordinates equal the layout's. It has
        ``copies`` (2 or 4) times the body mass and inertias and the layout's per-corner values
        at each member corner; for ``half_roll`` and ``quarter`` the CG sits mid-wheelbase
        (``l_f = wheelbase / 2``) so that heave and roll do not couple into pitch. The full
        layout returns itself.
        """
        if self.layout == 'full':
            return self
        n = LAYOUTS[self.layout].copies
        changes: dict[str, Any] = {'layout': 'full', 'mass': self.mass * n,
                                   'ixx': self.ixx * n, 'iyy': self.iyy * n}
        if self.layout in ('half_roll', 'quarter'):
            changes['l_f'] = 0.5 * self.wheelbase
        return dataclasses.replace(self, **changes)

    @classmethod
    def nominal(cls, layout: str = 'full') -> VehicleParams:
        """
        Return the nominal vehicle's share for ``layout``.

        The body mass and inertias divided by the layout's number of copies (a half car 625 kg,
        a quarter car 312.5 kg), the per-corner values of the nominal car; :meth:`full_car` of
        a nominal ``half_pitch`` is the nominal full car.
        """
        n = get_layout(layout).copies
        base = cls()
        return dataclasses.replace(base, layout=layout, mass=base.mass / n, ixx=base.ixx / n,
                                   iyy=base.iyy / n)

    def with_changes(self, **changes: float) -> VehicleParams:
        """
        Return a copy with some parameters changed.

        Besides the field names, ``kt`` sets both tire rates, ``ks``, ``cs`` and ``ct`` both
        axles' spring, damper and tire damping rates, and ``mu`` both unsprung masses; changing
        ``l_f`` moves the CG and keeps the wheelbase. A reduced layout accepts only the names
        it uses (INTERFACE.md "Layouts") and ``gravity``.
        """
        spec = LAYOUTS[self.layout]
        known = spec.parameters + ('gravity',)
        expanded: dict[str, float] = {}
        for name, value in changes.items():
            if name not in known:
                what = ('unknown vehicle parameter' if name not in PARAMETER_FIELDS
                        + AXLE_PARAMETERS else f'layout {self.layout} has no parameter')
                raise ParameterError(f'{what} {name!r}; known: {", ".join(known)}')
            if name in AXLE_PARAMETERS:
                expanded[f'{name}_front'] = value
                expanded[f'{name}_rear'] = value
            else:
                expanded[name] = value
        return dataclasses.replace(self, **expanded)

    def as_dict(self) -> dict[str, float | str]:
        """Return the parameters as a plain mapping of name to value, ``layout`` included."""
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> VehicleParams:
        """
        Build parameters from a mapping, starting from the nominal vehicle of its layout.

        ``layout`` (default ``full``) picks the layout and its nominal share
        (:meth:`nominal`); the other keys are parameter names of that layout.
        """
        if not isinstance(mapping, Mapping):
            raise ParameterError(f'vehicle description must be a mapping, got {mapping!r}')
        values = dict(mapping)
        layout = values.pop('layout', 'full')
        return cls.nominal(layout).with_changes(**values)

    @classmethod
    def from_yaml(cls, path: str | Path) -> VehicleParams:
        """
        Read parameters from a YAML file.

        The file holds a mapping of parameter names to values, either at the top level or under
        a ``vehicle`` key; parameters it leaves out keep their nominal values.
        """
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as err:
            raise ParameterError(f'cannot read vehicle file {path}: {err}') from err
        if data is None:
            data = {}
        if isinstance(data, Mapping) and 'vehicle' in data:
            data = data['vehicle']
        return cls.from_mapping(data)


#: Every numeric parameter field, tire damping included.
PARAMETER_FIELDS = tuple(field.name for field in dataclasses.fields(VehicleParams)
                         if field.name != 'layout')
#: The numeric fields of the original 7-DOF table (no tire damping): what the node's
#: ``vehicle.*`` parameters and the emulator's ``parameter:`` targets are built from today.
FIELD_NAMES = tuple(name for name in PARAMETER_FIELDS if name not in ('ct_front', 'ct_rear'))
