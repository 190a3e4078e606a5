"""
Vehicle parameters of the 7-DOF ride model.

The nominal values are Table 1 of Abu Bakar, Mohd Samin & Abd Aziz (2014), completed by the
assumptions listed in ``shared/INTERFACE.md`` (60 % of the sprung weight on the front axle).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ride7dof_ros.errors import ParameterError

#: Corner order used everywhere: front-left, front-right, rear-left, rear-right.
CORNERS = ('fl', 'fr', 'rl', 'rr')


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    """
    Parameters of the 7-DOF full-vehicle ride model.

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

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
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

    @property
    def l_r(self) -> float:
        """Distance from the sprung-mass CG to the rear axle (m)."""
        return self.wheelbase - self.l_f

    @property
    def corner_x(self) -> np.ndarray:
        """Longitudinal corner positions relative to the CG, corner order (m)."""
        return np.array([self.l_f, self.l_f, -self.l_r, -self.l_r])

    @property
    def corner_y(self) -> np.ndarray:
        """Lateral corner positions relative to the CG, corner order, left + (m)."""
        half = 0.5 * self.track
        return np.array([half, -half, half, -half])

    @property
    def unsprung_mass(self) -> np.ndarray:
        """Unsprung mass per corner (kg)."""
        return np.array([self.mu_front, self.mu_front, self.mu_rear, self.mu_rear])

    @property
    def ks(self) -> np.ndarray:
        """Suspension spring rate per corner (N/m)."""
        return np.array([self.ks_front, self.ks_front, self.ks_rear, self.ks_rear])

    @property
    def cs(self) -> np.ndarray:
        """Suspension damping per corner (N s/m)."""
        return np.array([self.cs_front, self.cs_front, self.cs_rear, self.cs_rear])

    @property
    def kt(self) -> np.ndarray:
        """Tire stiffness per corner (N/m)."""
        return np.array([self.kt_front, self.kt_front, self.kt_rear, self.kt_rear])

    def with_changes(self, **changes: float) -> VehicleParams:
        """
        Return a copy with some parameters changed.

        Besides the field names, ``kt`` sets both tire rates, ``ks`` and ``cs`` both axles'
        spring and damper rates, and ``mu`` both unsprung masses; changing ``l_f`` moves the
        CG and keeps the wheelbase.
        """
        expanded: dict[str, float] = {}
        for name, value in changes.items():
            if name in ('kt', 'ks', 'cs', 'mu'):
                expanded[f'{name}_front'] = value
                expanded[f'{name}_rear'] = value
            elif name in FIELD_NAMES:
                expanded[name] = value
            else:
                raise ParameterError(f'unknown vehicle parameter {name!r}; known: '
                                     f'{", ".join(FIELD_NAMES)}, kt, ks, cs, mu')
        return dataclasses.replace(self, **expanded)

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as a plain mapping of name to value."""
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> VehicleParams:
        """Build parameters from a mapping, starting from the nominal vehicle."""
        if not isinstance(mapping, Mapping):
            raise ParameterError(f'vehicle description must be a mapping, got {mapping!r}')
        return cls().with_changes(**dict(mapping))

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


FIELD_NAMES = tuple(field.name for field in dataclasses.fields(VehicleParams))
