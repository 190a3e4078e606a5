"""
The candidate effects of the gap diagnosis: physical families with a few bounded parameters.

Every effect name of ``shared/INTERFACE.md`` except ``unexplained`` is a :class:`Candidate`
that maps a parameter vector onto a :class:`~ride7dof_ros.diagnosis.plant.PlantConfig`. Each
family contains the nominal model at its ``neutral`` value; ``strong`` is a clearly present but
plausible value used to test whether the recordings can reveal the effect at all.

Families (parameters, bounds):

- ``parameter:<name>`` for mass, ixx, iyy, l_f, ks_front, ks_rear, cs_front, cs_rear, kt: a
  scale factor on the current value, [0.5, 2] ([0.7, 1.4] for l_f).
- ``damper_asymmetry``: compression and rebound damping factors, each [0.3, 3].
- ``damper_digressive``: knee speed [0.02, 1] m/s and slope ratio beyond it [0, 1].
- ``strut_friction``: Coulomb force [0, 800] N, Dahl pre-sliding travel [1e-4, 0.01] m.
- ``bump_stop``: clearance [0, 0.08] m, rate at 1 cm [1e3, 1e6] N/m, exponent [1, 4].
- ``tire_liftoff``: no parameter.
- ``tire_enveloping``: elliptical cam half length [0, 0.5] m and half height [0.02, 0.5] m,
  footprint average length [0, 0.4] m.
- ``tire_damping``: carcass dashpot [0, 3000] N s/m in series with a stiffness [1e4, 1e7] N/m
  (a Maxwell element; a plain dashpot when the stiffness is high).
- ``anti_roll_bar``: front and rear rates [0, 80 000] N/m, free play [0, 0.01] m.
- ``imu_offset``: IMU position x, y, z from the CG, [-1.5, 1.5] x [-0.8, 0.8]^2 m.
- ``sensor_lowpass``: Butterworth cutoff [1, 300] Hz and order 1-4 (a discrete choice).
- ``sensor_delay``: delay [1e-5, 0.1] s (searched on a log scale).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from ride7dof_ros.diagnosis.plant import PlantConfig
from ride7dof_ros.errors import DiagnosisError

#: Vehicle parameters offered as ``parameter:<name>`` candidates.
PARAMETER_NAMES = ('mass', 'ixx', 'iyy', 'l_f', 'ks_front', 'ks_rear', 'cs_front', 'cs_rear',
                   'kt')


@dataclasses.dataclass(frozen=True)
class Candidate:
    """
    One effect family.

    Attributes
    ----------
    name : str
        INTERFACE effect name.
    names : tuple of str
        Parameter names (units in the module notes).
    lower, upper, neutral, strong : tuple of float
        Bounds, the no-effect value and a clearly present plausible value.
    log : tuple of bool
        Which parameters are searched on a log scale.
    build : callable
        ``build(config, values) -> PlantConfig``: the config with the effect added.
    choices : dict
        Discrete options tried one by one (``{'order': (1, 2, 3, 4)}``), passed to ``build``.
    needs : str
        What the recordings must show for the effect to be visible (for the report).
    """

    name: str
    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    neutral: tuple[float, ...]
    strong: tuple[float, ...]
    log: tuple[bool, ...]
    build: Callable[..., PlantConfig]
    choices: dict = dataclasses.field(default_factory=dict)
    needs: str = ''

    @property
    def n_params(self) -> int:
        """Number of fitted parameters, a discrete choice counting as one."""
        return len(self.names) + len(self.choices)

    def to_unit(self, values: Sequence[float]) -> np.ndarray:
        """Map parameter values to the unit cube of the search."""
        out = []
        for v, lo, hi, lg in zip(values, self.lower, self.upper, self.log):
            v = min(max(float(v), lo), hi)
            out.append((np.log(v / lo) / np.log(hi / lo)) if lg else (v - lo) / (hi - lo))
        return np.array(out)

    def from_unit(self, unit: Sequence[float]) -> np.ndarray:
        """Map unit-cube coordinates to parameter values."""
        out = []
        for u, lo, hi, lg in zip(unit, self.lower, self.upper, self.log):
            u = min(max(float(u), 0.0), 1.0)
            out.append(lo * (hi / lo) ** u if lg else lo + u * (hi - lo))
        return np.array(out)

    def describe(self, config: PlantConfig, values: Sequence[float],
                 choice: dict | None = None) -> dict[str, float]:
        """Return the fitted parameters as a name -> value mapping (physical units)."""
        out = {name: float(v) for name, v in zip(self.names, values)}
        if self.name.startswith('parameter:'):
            field = self.name.split(':', 1)[1]
            base = getattr(config.params, 'kt_front' if field == 'kt' else field)
            out[field] = float(values[0]) * base
        out.update({k: float(v) for k, v in (choice or {}).items()})
        return out


def _parameter(name: str) -> Candidate:
    bounds = (0.7, 1.4) if name == 'l_f' else (0.5, 2.0)

    def build(config: PlantConfig, values: Sequence[float]) -> PlantConfig:
        p = config.params
        if name == 'kt':
            return config.replace(params=p.with_changes(kt_front=p.kt_front * values[0],
                                                        kt_rear=p.kt_rear * values[0]))
        value = getattr(p, name) * values[0]
        if name == 'l_f':
            value = min(max(value, 0.05 * p.wheelbase), 0.95 * p.wheelbase)
        return config.replace(params=p.with_changes(**{name: value}))

    return Candidate(f'parameter:{name}', ('scale',), (bounds[0],), (bounds[1],), (1.0,),
                     (1.3,), (True,), build, needs=f'motion that depends on {name}')


def _asym(config, v):
    return config.replace(damper_asym=(float(v[0]), float(v[1])))


def _digressive(config, v):
    return config.replace(digressive=(float(v[0]), float(v[1])))


def _friction(config, v):
    return config.replace(friction=(float(v[0]), float(v[1])))


def _bump(config, v):
    return config.replace(bump_stop=(float(v[0]), float(v[1]), float(v[2])))


def _liftoff(config, v):
    return config.replace(liftoff=True)


def _envelope(config, v):
    return config.replace(envelope=(float(v[0]), float(v[1]), float(v[2])))


def _tire_damping(config, v):
    return config.replace(tire_damping=float(v[0]), tire_relaxation=float(v[1]))


def _arb(config, v):
    return config.replace(arb=(float(v[0]), float(v[1])), arb_play=float(v[2]))


def _imu(config, v):
    base = config.imu_position
    return config.replace(imu_position=tuple(float(b + d) for b, d in zip(base, v[:3])))


def _lowpass(config, v, order=2):
    return config.replace(lowpass=(float(v[0]), float(order)))


def _delay(config, v):
    return config.replace(delay=float(v[0]))


def _catalogue() -> dict[str, Candidate]:
    cands = [_parameter(name) for name in PARAMETER_NAMES]
    cands += [
        Candidate('damper_asymmetry', ('compression_factor', 'rebound_factor'), (0.3, 0.3),
                  (3.0, 3.0), (1.0, 1.0), (0.6, 1.6), (True, True), _asym,
                  needs='damper speeds of both signs'),
        Candidate('damper_digressive', ('knee_speed', 'slope_ratio'), (0.02, 0.0), (1.0, 1.0),
                  (1.0, 1.0), (0.1, 0.3), (True, False), _digressive,
                  needs='damper speeds beyond a plausible knee (0.1 m/s)'),
        Candidate('strut_friction', ('force', 'presliding'), (0.0, 1e-4), (800.0, 0.01),
                  (0.0, 1e-3), (200.0, 1e-3), (False, True), _friction,
                  needs='strut motion'),
        Candidate('bump_stop', ('clearance', 'rate_at_1cm', 'exponent'), (0.0, 1e3, 1.0),
                  (0.08, 1e6, 4.0), (0.08, 1e3, 1.0), (0.015, 1e5, 2.0),
                  (False, True, False), _bump,
                  needs='suspension compression beyond a plausible clearance (1.5 cm)'),
        Candidate('tire_liftoff', (), (), (), (), (), (), _liftoff,
                  needs='a tire load falling to zero in the nominal model'),
        Candidate('tire_enveloping', ('cam_half_length', 'cam_half_height', 'footprint'),
                  (0.0, 0.02, 0.0), (0.5, 0.5, 0.4), (0.0, 0.1, 0.0), (0.15, 0.1, 0.1),
                  (False, True, False), _envelope,
                  needs='road features shorter than a tire footprint'),
        Candidate('tire_damping', ('damping', 'series_stiffness'), (0.0, 1e4), (3000.0, 1e7),
                  (0.0, 1e7), (300.0, 1e6), (False, True), _tire_damping,
                  needs='wheel-hop motion'),
        Candidate('anti_roll_bar', ('rate_front', 'rate_rear', 'play'), (0.0, 0.0, 0.0),
                  (8e4, 8e4, 0.01), (0.0, 0.0, 0.0), (2e4, 1e4, 0.0), (False, False, False),
                  _arb,
                  needs='roll: left and right wheels moving differently'),
        Candidate('imu_offset', ('x', 'y', 'z'), (-1.5, -0.8, -0.8), (1.5, 0.8, 0.8),
                  (0.0, 0.0, 0.0), (0.3, 0.2, 0.2), (False, False, False), _imu,
                  needs='body angular acceleration'),
        Candidate('sensor_lowpass', ('cutoff',), (1.0,), (300.0,), (300.0,), (30.0,),
                  (True,), _lowpass, choices={'order': (1, 2, 3, 4)},
                  needs='signal content near or above a plausible cutoff (30 Hz)'),
        Candidate('sensor_delay', ('delay',), (1e-5,), (0.1,), (1e-5,), (0.005,), (True,),
                  _delay, needs='signals that change within a few milliseconds'),
    ]
    return {c.name: c for c in cands}


#: Every candidate by effect name.
CATALOGUE = _catalogue()


def get_candidates(names: Sequence[str] | None = None) -> list[Candidate]:
    """
    Return the candidates with the given effect names (all by default).

    Raises
    ------
    DiagnosisError
        For a name not in :data:`CATALOGUE`.
    """
    if names is None:
        return list(CATALOGUE.values())
    unknown = [n for n in names if n not in CATALOGUE]
    if unknown:
        raise DiagnosisError(f'unknown candidate effect(s) {", ".join(map(repr, unknown))}; '
                             f'known: {", ".join(CATALOGUE)}')
    return [CATALOGUE[n] for n in names]


def build(candidate: Candidate, config: PlantConfig, values: Sequence[float],
          choice: dict | None = None) -> PlantConfig:
    """Return ``config`` with ``candidate`` added at ``values`` (and a discrete choice)."""
    return candidate.build(config, values, **(choice or {}))


__all__ = ['CATALOGUE', 'Candidate', 'PARAMETER_NAMES', 'build', 'get_candidates']
