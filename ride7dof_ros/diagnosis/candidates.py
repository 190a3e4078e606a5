# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The candidate effects of the gap diagnosis: physical families with a few bounded parameters.

Every effect name of ``shared/INTERFACE.md`` except ``unexplained`` is a :class:`Candidate`
that maps a parameter vector onto a :class:`~ride7dof_ros.diagnosis.plant.PlantConfig`. Each
family contains the nominal model at its ``neutral`` value; ``strong`` is a clearly present but
plausible value used to test whether the recordings can reveal the effect at all.

Every bound is physical (what passenger cars have, with the reason beside it in the code), not
a factor around the nominal; parameters that span decades are searched on a log scale. A fit at
the edge of a physical range (not at a natural limit such as zero friction) is reported by
:meth:`Candidate.at_bounds` and the selection never accepts it silently. Families:

- ``parameter:<name>`` for mass, ixx, iyy, l_f, ks_front, ks_rear, cs_front, cs_rear, kt, mu:
  the value itself (SI) in :data:`PHYSICAL_RANGES` (kt 50-500 kN/m, cs 0.5-8 kN s/m, ks 10-80
  kN/m, mu 20-80 kg, mass 0.75-1.6 and inertias 0.6-1.8 of nominal, l_f 30-70 % of the
  wheelbase), widened to half-to-twice the nominal where that lies outside
  (:func:`physical_bounds`).
- ``payload``: a mass added (or removed) at a position ahead of the CG with its own radii of
  gyration: mass, both inertias and the CG position change together (:func:`apply_payload`).
- ``damper_asymmetry``: compression and rebound damping factors, each [0.2, 4], per axle where
  the layout has two.
- ``damper_digressive``: knee speed [0.02, 1] m/s and slope ratio beyond it [0, 1].
- ``strut_friction``: Coulomb force [0, 1000] N, Dahl pre-sliding travel [1e-4, 0.01] m.
- ``bump_stop``: clearance [0, 0.12] m, force at 1 cm penetration [10, 1e5] N, exponent [1, 5].
- ``tire_liftoff``: no parameter.
- ``tire_enveloping``: elliptical cam half length [0, 0.5] m and half height [0.02, 0.5] m,
  footprint average length [0, 0.4] m.
- ``tire_damping``: carcass dashpot [0, 3000] N s/m in series with a stiffness [1e4, 1e7] N/m
  (a Maxwell element; a plain dashpot when the stiffness is high).
- ``anti_roll_bar``: front and rear rates [0, 80 000] N/m, free play [0, 0.01] m.
- ``imu_offset``: IMU position x, y, z from the CG, [-1.5, 1.5] x [-0.8, 0.8]^2 m.
- ``sensor_lowpass``: cutoff (-3 dB) [1, 300] Hz of a Butterworth or a Bessel low-pass of order
  1-8 (discrete choices): the anti-alias filters of acquisition chains, maximally flat in
  amplitude or in group delay.
- ``sensor_delay``: delay [1e-5, 0.1] s.
- ``actuator_gain``: factor on the commanded force [-3, 3].
- ``actuator_lag``: first-order lag of the force, time constant [1e-4, 0.5] s, after a pure
  delay [0, 0.2] s.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis.plant import BUMP_REF, PlantConfig
from ride7dof_ros.errors import DiagnosisError

#: Vehicle parameters offered as ``parameter:<name>`` candidates, per layout (INTERFACE.md
#: "Layouts" names; ``ct`` only where the nominal vehicle has tire damping: without it,
#: ``tire_damping`` is that family).
LAYOUT_PARAMETERS = {
    'full': ('mass', 'ixx', 'iyy', 'l_f', 'ks_front', 'ks_rear', 'cs_front', 'cs_rear', 'kt',
             'mu', 'ct'),
    'half_pitch': ('mass', 'iyy', 'l_f', 'ks_front', 'ks_rear', 'cs_front', 'cs_rear', 'kt',
                   'mu', 'ct'),
    'half_roll': ('mass', 'ixx', 'ks', 'cs', 'kt', 'mu', 'ct'),
    'quarter': ('mass', 'ks', 'cs', 'kt', 'mu', 'ct'),
}
#: The full car's ``parameter:<name>`` candidates.
FITTED_PARAMETERS = LAYOUT_PARAMETERS['full']

#: Physical ranges of the parameters of passenger cars (SI units), and why. A range is either
#: absolute (``'abs'``) or a factor of the nominal vehicle's own value (``'rel'``) where the
#: physics is about the vehicle itself (a payload relative to its mass).
PHYSICAL_RANGES: dict[str, tuple[str, float, float, str]] = {
    # Sprung mass from empty (no driver, little fuel: about -20 % of a kerb-plus-driver mass)
    # to fully laden (the payload of a passenger car is 35-50 % of its kerb mass).
    'mass': ('rel', 0.75, 1.6, 'empty to fully laden'),
    # Roll and pitch inertias: a full cabin and boot add up to ~+50 % (roof load more); the
    # empirical formulas a nominal inertia usually comes from are off by up to ~+-30 %.
    'ixx': ('rel', 0.6, 1.8, 'empty to laden, with the uncertainty of inertia estimates'),
    'iyy': ('rel', 0.6, 1.8, 'empty to laden, with the uncertainty of inertia estimates'),
    # CG from 30 % (rear-engined, laden boot) to 70 % (front-heavy) of the wheelbase behind the
    # front axle; front axle load shares of passenger cars are 40-70 %.
    'l_f': ('rel_wheelbase', 0.3, 0.7, 'front axle load share 70 % to 30 %'),
    # Suspension rate at the wheel: 10 kN/m (soft limousine) to 80 kN/m (sports car); body
    # bounce frequencies of ~0.8-2.5 Hz.
    'ks_front': ('abs', 1e4, 8e4, 'soft limousine to sports car wheel rate'),
    'ks_rear': ('abs', 1e4, 8e4, 'soft limousine to sports car wheel rate'),
    'ks': ('abs', 1e4, 8e4, 'soft limousine to sports car wheel rate'),
    # Damping at the wheel from a worn damper (~10 % of critical for the body mode) to a sport
    # damper (~70 % with sport springs): 500-8000 N s/m.
    'cs_front': ('abs', 500.0, 8000.0, 'worn to sport damper'),
    'cs_rear': ('abs', 500.0, 8000.0, 'worn to sport damper'),
    'cs': ('abs', 500.0, 8000.0, 'worn to sport damper'),
    # Radial tire stiffness of passenger-car tires: 50-500 kN/m (150-300 kN/m typical).
    'kt': ('abs', 5e4, 5e5, 'passenger-car tire radial stiffness'),
    # Unsprung mass per corner: a small car's steel wheel, tire and hub (20 kg) to an SUV's
    # wheel, brake, knuckle, strut and drive shaft share (80 kg).
    'mu': ('abs', 20.0, 80.0, 'small car to SUV unsprung mass per corner'),
    # Carcass damping of passenger-car tires: none to 3 kN s/m (real tires 100-500 N s/m).
    'ct': ('abs', 0.0, 3000.0, 'no carcass damping to a very lossy tire'),
}

#: Ranges of lab rigs (quarter- and half-car rigs, a sprung mass of a few kilograms per
#: corner), as factors of the rig's own rated values: a rig is built from catalogue parts whose
#: rating is the reference, not a population of cars.
RIG_RANGES: dict[str, tuple[str, float, float, str]] = {
    # A plate's mass with or without its added weights, and the moving parts of a motor, a
    # capstan or a sensor that ride with it: half to twice the rated mass.
    'mass': ('rel', 0.5, 2.0, 'plate with or without added weights and riding parts'),
    'ixx': ('rel', 0.5, 2.0, 'plate with or without added weights and riding parts'),
    'iyy': ('rel', 0.5, 2.0, 'plate with or without added weights and riding parts'),
    'l_f': ('rel_wheelbase', 0.3, 0.7, 'load share 70 % to 30 %'),
    'mu': ('rel', 0.5, 2.0, 'plate with or without added weights and riding parts'),
    # Coil springs are sold within +-10 % of their rate; a rig's spring set spans ~2x, and the
    # mounts in series soften it.
    'ks_front': ('rel', 0.5, 2.0, 'spring set of a rig, mounts in series'),
    'ks_rear': ('rel', 0.5, 2.0, 'spring set of a rig, mounts in series'),
    'ks': ('rel', 0.5, 2.0, 'spring set of a rig, mounts in series'),
    'kt': ('rel', 0.5, 2.0, 'spring set of a rig, mounts in series'),
    # A rig's damping (a motor's back-EMF, an air, oil or eddy-current damper, the bearings'
    # viscous share) is rarely measured: a decade either way of its rating.
    'cs_front': ('rel', 0.1, 10.0, 'a rarely measured damper: a decade either way'),
    'cs_rear': ('rel', 0.1, 10.0, 'a rarely measured damper: a decade either way'),
    'cs': ('rel', 0.1, 10.0, 'a rarely measured damper: a decade either way'),
    'ct': ('rel', 0.0, 10.0, 'a rarely measured damper: none to ten times its rating'),
}

#: Factor by which a ``parameter:<name>`` search reaches beyond the physical range (log-scaled;
#: the same share of the range for a linear one): issue 12's accuracy for a fitted magnitude.
SEARCH_MARGIN = 1.15

#: Both-axle parameters and the field their nominal value is read from.
_BOTH_AXLES = {'kt': 'kt_front', 'mu': 'mu_front', 'ks': 'ks_front', 'cs': 'cs_front',
               'ct': 'ct_front'}

#: Sprung mass per corner (kg) from which a vehicle is a passenger car, not a lab rig: a light
#: city car has ~200 kg per corner, a laden SUV ~700 kg; lab rigs have a few kilograms.
CAR_CORNER_MASS = (100.0, 1500.0)


def vehicle_class(params: VehicleParams) -> str:
    """
    Return ``'passenger_car'`` or ``'rig'``: which physical ranges describe the vehicle.

    By the sprung mass per corner of its layout (:data:`CAR_CORNER_MASS`).
    """
    per_corner = params.mass / params.layout_spec.n_corners
    lo, hi = CAR_CORNER_MASS
    return 'passenger_car' if lo <= per_corner <= hi else 'rig'


def parameter_ranges(params: VehicleParams) -> dict[str, tuple[str, float, float, str]]:
    """Return :data:`PHYSICAL_RANGES` or :data:`RIG_RANGES`, by :func:`vehicle_class`."""
    return PHYSICAL_RANGES if vehicle_class(params) == 'passenger_car' else RIG_RANGES


#: SI unit of every candidate parameter, by name (``'1'`` for a ratio).
UNITS = {'mass': 'kg', 'ixx': 'kg m^2', 'iyy': 'kg m^2', 'l_f': 'm', 'ks_front': 'N/m',
         'ks_rear': 'N/m', 'cs_front': 'N s/m', 'cs_rear': 'N s/m', 'kt': 'N/m', 'mu': 'kg',
         'scale': '1',
         'x': 'm', 'y': 'm', 'z': 'm', 'radius_x': 'm', 'radius_y': 'm',
         'compression_factor': '1', 'rebound_factor': '1', 'compression_front': '1',
         'rebound_front': '1', 'compression_rear': '1', 'rebound_rear': '1', 'knee_speed': 'm/s',
         'slope_ratio': '1', 'force': 'N', 'presliding': 'm', 'clearance': 'm',
         'force_at_1cm': 'N', 'exponent': '1', 'cam_half_length': 'm', 'cam_half_height': 'm',
         'footprint': 'm', 'damping': 'N s/m', 'series_stiffness': 'N/m', 'rate_front': 'N/m',
         'rate_rear': 'N/m', 'play': 'm', 'cutoff': 'Hz', 'order': '1', 'delay': 's',
         'gain': '1', 'tau': 's', 'ks': 'N/m', 'cs': 'N s/m', 'ct': 'N s/m', 'body': 'N',
         'wheel': 'N', 'rate': 'm/s'}


def physical_bounds(name: str, params: VehicleParams) -> tuple[float, float]:
    """
    Return the searched range of a ``parameter:<name>`` candidate for a nominal vehicle.

    The range of :func:`parameter_ranges` (a passenger car's or a rig's). A passenger car's
    absolute range is widened to reach from half to twice the nominal value when that lies
    outside it (Table 1's tire rate, 23 kN/m, is below what real tires have, yet the search
    must be able to confirm it).
    """
    kind, lo, hi, _ = parameter_ranges(params)[name]
    nominal = rating(params, name)
    if name == 'ct' and kind == 'rel':
        # A rig's tire damping relative to its rating, or to the suspension damper's without one.
        nominal = nominal if nominal > 0.0 else rating(params, 'cs')
    if kind == 'rel':
        return lo * nominal, hi * nominal
    if kind == 'rel_wheelbase':
        return lo * params.wheelbase, hi * params.wheelbase
    return min(lo, 0.5 * nominal), max(hi, 2.0 * nominal)


def rating(params: VehicleParams, name: str) -> float:
    """Return the nominal value of a rating by its layout name (``ks`` is ``ks_front``)."""
    return float(getattr(params, _BOTH_AXLES.get(name, name)))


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
    natural : tuple of tuple of bool
        Per parameter, whether its lower and upper bound is a natural limit (no friction, no
        free play, a stop engaged from static) rather than the edge of a physical range: only
        a fit at a range edge is reported as a fit at a bound.
    reveals : str
        The test that shows this family most distinctly (for separating ambiguities).
    nests : tuple of str
        Families this one contains as special cases (a payload contains a mass change): when
        a nested family explains the data as well, the extra freedom is not supported and the
        nested one is preferred (parsimony), rather than reported as an ambiguity.
    offset : tuple of float
        Per parameter, ``v0`` of a log-scaled one's search on ``log(v + v0)``: log-like spacing
        above ``v0`` that still reaches a lower bound of exactly 0 (no damping, no bar); ignored
        for a linearly scaled one.
    physical : tuple of tuple of float
        Per parameter, the physical range when the search reaches beyond it
        (:data:`SEARCH_MARGIN`); empty when the search bounds are the physical range.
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
    natural: tuple[tuple[bool, bool], ...] = ()
    reveals: str = ''
    nests: tuple[str, ...] = ()
    offset: tuple[float, ...] = ()
    physical: tuple[tuple[float, float], ...] = ()

    @property
    def n_params(self) -> int:
        """Number of fitted parameters, a discrete choice counting as one."""
        return len(self.names) + len(self.choices)

    def to_unit(self, values: Sequence[float]) -> np.ndarray:
        """Map parameter values to the unit cube of the search."""
        out = []
        for v, lo, hi, lg, off in zip(values, self.lower, self.upper, self.log, self._offsets):
            v = min(max(float(v), lo), hi)
            out.append((np.log((v + off) / (lo + off)) / np.log((hi + off) / (lo + off)))
                       if lg else (v - lo) / (hi - lo))
        return np.array(out)

    def from_unit(self, unit: Sequence[float]) -> np.ndarray:
        """Map unit-cube coordinates to parameter values."""
        out = []
        for u, lo, hi, lg, off in zip(unit, self.lower, self.upper, self.log, self._offsets):
            u = min(max(float(u), 0.0), 1.0)
            out.append(min(max((lo + off) * ((hi + off) / (lo + off)) ** u - off, lo), hi)
                       if lg else lo + u * (hi - lo))
        return np.array(out)

    @property
    def _offsets(self) -> tuple[float, ...]:
        return self.offset or tuple(0.0 for _ in self.names)

    def at_bounds(self, values: Sequence[float], tol: float = 2e-3) -> dict[str, str]:
        """
        Return the parameters fitted at the edge of their search range: name -> description.

        A parameter within ``tol`` (of the unit-cube search) of a bound that is not a natural
        limit counts. The search is the physical range, or for a ``parameter:<name>`` the
        physical range widened by :data:`SEARCH_MARGIN`.
        """
        out = {}
        natural = self.natural or tuple((False, False) for _ in self.names)
        rows = zip(self.names, self.to_unit(values), natural, self.lower, self.upper)
        what = ('search range, beyond its physical range' if self.physical
                else 'physical range')
        for name, u, (lo_nat, hi_nat), lo, hi in rows:
            if u <= tol and not lo_nat:
                out[name] = f'{name} at the lower bound {lo:.4g} of its {what}'
            elif u >= 1.0 - tol and not hi_nat:
                out[name] = f'{name} at the upper bound {hi:.4g} of its {what}'
        return out

    def outside_range(self, values: Sequence[float]) -> dict[str, str]:
        """Return the parameters fitted beyond their physical range (inside the search)."""
        out = {}
        for name, v, (lo, hi) in zip(self.names, values, self.physical):
            if v < lo or v > hi:
                out[name] = (f'{name} = {v:.4g} lies beyond its physical range '
                             f'{lo:.4g}-{hi:.4g}')
        return out

    def nominal(self, config: PlantConfig) -> dict[str, float]:
        """
        Return the no-effect value of every parameter, named as :meth:`describe` names them.

        For a ``parameter:<name>`` that is the nominal vehicle's value; None for a choice.
        """
        out = self.describe(config, self.neutral)
        out.update({k: None for k in self.choices})
        return out

    def units(self) -> dict[str, str]:
        """Return the SI unit of every parameter :meth:`describe` names."""
        names = list(self.names) + list(self.choices)
        if self.name.startswith('parameter:') or self.name == 'payload':
            names.append('scale')
        return {n: UNITS.get(n, '') for n in names}

    def describe(self, config: PlantConfig, values: Sequence[float],
                 choice: dict | None = None) -> dict[str, float]:
        """
        Return the fitted parameters as a name -> value mapping (SI units).

        A ``parameter:<name>`` also gives ``scale``, its ratio to the nominal value; a payload
        ``scale``, the sprung mass with it over the nominal sprung mass.
        """
        out = {name: float(v) for name, v in zip(self.names, values)}
        if self.name.startswith('parameter:'):
            field = self.name.split(':', 1)[1]
            out['scale'] = float(values[0]) / rating(config.params, field)
        elif self.name == 'payload':
            out['scale'] = 1.0 + float(values[0]) / config.params.mass
        # Numbers only (INTERFACE: values in SI units); a named choice (a filter's prototype)
        # is given in the accepted step's reason.
        out.update({k: float(v) for k, v in (choice or {}).items() if not isinstance(v, str)})
        return out


def _parameter(name: str, params: VehicleParams) -> Candidate:
    phys_lo, phys_hi = physical_bounds(name, params)
    nominal = rating(params, name)
    log = PHYSICAL_RANGES[name][0] != 'rel_wheelbase'
    # The search reaches SEARCH_MARGIN beyond the physical range (a vehicle at the edge of
    # what exists must not be fitted at a search bound by its noise); a fit at the search
    # bound is then beyond the physical range by more than the accuracy a parameter diagnosis
    # must reach, which is what at_bounds reports. A zero lower bound is kept.
    if log:
        lo = phys_lo / SEARCH_MARGIN if phys_lo > 0.0 else 0.0
        hi = phys_hi * SEARCH_MARGIN
    else:
        spread = (SEARCH_MARGIN - 1.0) * (phys_hi - phys_lo)
        lo, hi = max(phys_lo - spread, 0.05 * params.wheelbase), min(
            phys_hi + spread, 0.95 * params.wheelbase)
    # A range that starts at zero (no tire damping) is log-spaced above 2 % of its top.
    offset = (0.02 * hi,) if lo <= 0.0 else ()

    def build(config: PlantConfig, values: Sequence[float]) -> PlantConfig:
        # kt, mu, ks, cs and ct set both axles (VehicleParams.with_changes).
        return config.replace(params=config.params.with_changes(**{name: float(values[0])}))

    strong = min(max(nominal * (1.1 if name == 'l_f' else 1.3), lo), hi)
    natural = ((lo <= 0.0, False),) if offset else ()
    return Candidate(f'parameter:{name}', (name,), (lo,), (hi,), (nominal,), (strong,), (log,),
                     build, needs=f'motion that depends on {name}',
                     reveals=_PARAMETER_REVEALS.get(name, ''), offset=offset, natural=natural,
                     physical=((phys_lo, phys_hi),))


_PARAMETER_REVEALS = {
    'mass': 'bumps crossed at two or more speeds (mass shifts every body frequency alike)',
    'ixx': 'a one-track (left or right) bump or a roll excitation',
    'iyy': 'a full-width bump at two speeds (pitch response against heave)',
    'l_f': 'a full-width bump at two speeds (front and rear responses)',
    'ks_front': 'a slow full-width bump (static-like front travel)',
    'ks_rear': 'a slow full-width bump (static-like rear travel)',
    'cs_front': 'a bump crossed at a higher speed (damper speeds)',
    'cs_rear': 'a bump crossed at a higher speed (damper speeds)',
    'kt': 'a recording that excites wheel hop (10-20 Hz), such as an ISO 8608 road at 15 m/s '
          'or more, or a short sharp bump',
    'mu': 'a recording that excites wheel hop (10-20 Hz), such as an ISO 8608 road at 15 m/s '
          'or more, with the wheel accelerometers',
    'ks': 'a slow excitation (static-like travel) and a force step on the body',
    'cs': 'an excitation near the body resonance at two amplitudes',
    'ct': 'an excitation of the wheel (tire plate) resonance, with the wheel sensor',
}


def _payload(params: VehicleParams) -> Candidate:
    # A payload of mass m at x (m ahead of the CG) with radii of gyration k_x, k_y about its
    # own centre: the CG moves forward by d = m x / (M + m); parallel axes give the new
    # inertias. Range: from unloading a quarter of the sprung mass (the nominal was laden) to
    # the payload limit of passenger cars (~half the kerb mass); anywhere from the rear
    # overhang (0.3 wheelbase behind the rear axle) to the front axle; radii of gyration from
    # 0 (a compact load) to a load at both sides of the body (0.6 track) and at both ends of
    # it (0.85 wheelbase: a car is ~1.7 wheelbases long). A load spread like the body itself
    # has the body's own radii, sqrt(I / M) (1.6 m in pitch for the nominal car).
    mass, lr = params.mass, params.wheelbase - params.l_f

    def build(config: PlantConfig, values: Sequence[float]) -> PlantConfig:
        return config.replace(params=apply_payload(config.params, *values))

    return Candidate(
        'payload', ('mass', 'x', 'radius_x', 'radius_y'),
        (-0.25 * mass, -lr - 0.3 * params.wheelbase, 0.0, 0.0),
        (0.5 * mass, params.l_f, 0.6 * params.track, 0.85 * params.wheelbase),
        (0.0, 0.0, 0.0, 0.0), (0.15 * mass, -0.3 * lr, 0.3 * params.track,
                               0.4 * params.wheelbase),
        (False, False, False, False), build,
        needs='body motion (heave, pitch and roll all depend on a payload)',
        natural=((False, False), (False, False), (True, False), (True, False)),
        nests=('parameter:mass', 'parameter:ixx', 'parameter:iyy'),
        reveals='bumps at two speeds and a one-track bump (mass, pitch and roll inertia '
                'shift the body frequencies differently)')


def apply_payload(params: VehicleParams, mass: float, x: float, radius_x: float,
                  radius_y: float) -> VehicleParams:
    """
    Return ``params`` with a payload added (or removed, for a negative mass).

    Parameters
    ----------
    mass : float
        Payload mass (kg).
    x : float
        Its position ahead of the sprung-mass CG (m).
    radius_x, radius_y : float
        Its radii of gyration about its own centre, roll and pitch axes (m).
    """
    total = params.mass + mass
    shift = mass * x / total
    ixx = params.ixx + mass * radius_x ** 2
    iyy = params.iyy + params.mass * shift ** 2 + mass * ((x - shift) ** 2 + radius_y ** 2)
    l_f = min(max(params.l_f - shift, 0.05 * params.wheelbase), 0.95 * params.wheelbase)
    return params.with_changes(mass=total, ixx=max(ixx, 1e-3 * params.ixx),
                               iyy=max(iyy, 1e-3 * params.iyy), l_f=l_f)


def _asym(config, v):
    return config.replace(damper_asym=tuple(float(x) for x in v))


def _asymmetry(axles: bool) -> Candidate:
    """Return the damper asymmetry candidate: one pair of factors, or one per axle."""
    names = (('compression_front', 'rebound_front', 'compression_rear', 'rebound_rear')
             if axles else ('compression_factor', 'rebound_factor'))
    n = len(names)
    # Equal factors on an axle scale its damping rate: the asymmetry contains that parameter.
    nests = ('parameter:cs_front', 'parameter:cs_rear') if axles else ('parameter:cs',)
    return Candidate('damper_asymmetry', names, (0.2,) * n, (4.0,) * n, (1.0,) * n,
                     (0.6, 1.6) * (n // 2), (True,) * n, _asym,
                     needs='damper speeds of both signs',
                     reveals='a bump and a pothole (or a step down): compression and rebound',
                     nests=nests)


def _digressive(config, v):
    return config.replace(digressive=(float(v[0]), float(v[1])))


def _friction(config, v):
    return config.replace(friction=(float(v[0]), float(v[1])))


def _bump(config, v):
    # The plant's law takes the rate at the reference penetration: force / BUMP_REF.
    return config.replace(bump_stop=(float(v[0]), float(v[1]) / BUMP_REF, float(v[2])))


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


def _lowpass(config, v, order=2, prototype='butterworth'):
    return config.replace(lowpass=(float(v[0]), float(order), prototype))


def _delay(config, v):
    return config.replace(delay=float(v[0]))


def _actuator_gain(config, v):
    # Relative to the model's own gain (1, or a calibrated one): the family contains it at 1.
    return config.replace(actuator_gain=config.actuator_gain * float(v[0]))


def _actuator_lag(config, v):
    return config.replace(actuator_lag=(float(v[0]), float(v[1])))


def _drift(config, v):
    return config.replace(drift=float(v[0]))


def _guide(config, v):
    return config.replace(guide_friction=(float(v[0]), float(v[1]), float(v[2])))


def _arb_one(config, v):
    return config.replace(arb=(float(v[0]), float(v[0])), arb_play=float(v[1]))


def catalogue(params: VehicleParams | None = None,
              stationary: bool | None = None) -> dict[str, Candidate]:
    """
    Return every candidate by effect name, with the ranges for the nominal vehicle ``params``.

    Ranges (SI) and their physical reasons are in the comments; log-scaled where they span
    decades. A passenger car's ranges are what cars have; a rig's (:func:`vehicle_class`)
    scale with its own weight per corner ``W`` (friction and stop forces) and its rated parts.
    Families a layout cannot show are left out: ``payload`` needs the full car's roll and
    pitch, ``anti_roll_bar`` left and right wheels, ``imu_offset`` a rotating body.
    ``guide_friction`` (a rig's plates against the ground frame) is offered only for
    ``stationary`` recordings (no forward speed: a rig; ``None`` offers it too).
    """
    params = params if params is not None else VehicleParams()
    layout = params.layout
    rig = vehicle_class(params) == 'rig'
    g = params.gravity
    # Weight of the body per corner and of a wheel with its share of the body (N).
    weight = params.mass * g / params.layout_spec.n_corners
    wheel_weight = weight + float(np.mean(params.unsprung_mass)) * g
    names = [n for n in LAYOUT_PARAMETERS[layout]
             if n != 'ct' or float(np.max(params.ct)) > 0.0]
    cands = [_parameter(name, params) for name in names]
    if layout == 'full':
        cands.append(_payload(params))
    edge = (False, False)
    # Passenger-car values, or a rig's scaled by its weight per corner and rated parts.
    friction_top = weight / 3.0 if rig else 1000.0
    stop_travel = 0.7 * weight / float(np.max(params.ks)) if rig else 0.12
    stop_force = (weight / 300.0, 30.0 * weight) if rig else (10.0, 1e5)
    knee = (0.002, 0.2) if rig else (0.02, 1.0)
    carcass = 10.0 * max(float(np.max(params.cs)), float(np.max(params.ct))) if rig else 3000.0
    kt = float(np.max(params.kt))
    series = (0.5 * kt, 500.0 * kt) if rig else (1e4, 1e7)
    cands += [
        # Compression and rebound rates of real dampers: 0.2-4 times an average rate
        # (rebound/compression ratios of 1-4 are usual); front and rear dampers are different
        # parts, tuned apart, so a layout with two axles has a pair per axle.
        _asymmetry(layout in ('full', 'half_pitch')),
        # Blow-off knees of passenger-car dampers lie at 0.05-0.5 m/s; 0.02-1 m/s covers rigs
        # and race dampers. Slope ratio 0 (the valve passes everything) to 1 (no blow-off).
        # A rig's plates move a tenth as fast: 2 mm/s to 0.2 m/s.
        Candidate('damper_digressive', ('knee_speed', 'slope_ratio'), (knee[0], 0.0),
                  (knee[1], 1.0), (knee[1], 1.0), (0.1 * knee[1], 0.3), (True, False),
                  _digressive,
                  needs='damper speeds beyond a plausible knee (0.1 m/s)',
                  natural=((False, False), (True, True)),
                  reveals='the same bump at two speeds (damping that levels off with speed)'),
        # Strut friction: 0 (a good damper) to ~1 kN (a MacPherson strut under side load is
        # 100-400 N; a rig: a third of its weight per corner); Dahl pre-sliding travel up to
        # 1 cm (a car's struts in soft rubber mounts) and down to 1 um: ideal Coulomb friction,
        # a natural limit (as a guide's), where a stiff mount or a rig's slider puts it.
        Candidate('strut_friction', ('force', 'presliding'), (0.0, 1e-6),
                  (friction_top, 0.01), (0.0, 1e-3), (0.2 * friction_top, 1e-3), (True, True),
                  _friction, offset=(0.02 * friction_top, 0.0),
                  needs='strut motion', natural=((True, False), (True, False)),
                  reveals='a small-amplitude excitation (a smooth road or a slow ramp), where '
                          'friction is a large part of the strut force'),
        # Bump stops: clearance from 0 (in contact at static) to the full compression travel of
        # passenger cars (~12 cm; a rig: 0.7 of its static sag, as a car's 12 cm of its 17),
        # searched log-like above a twentieth of it (6 mm): a test compresses the suspension by
        # a few centimetres, so whether and how long a stop engages changes most at small
        # clearances, where an even grid (0, 6, 12 cm) steps over every stop a bump reaches;
        # force at 1 cm penetration 10 N (a soft foam helper) to 100 kN (a metal stop; a rig:
        # 1/300 to 30 times its weight per corner, as a car's); progression exponent 1
        # (linear) to 5 (going solid).
        Candidate('bump_stop', ('clearance', 'force_at_1cm', 'exponent'),
                  (0.0, stop_force[0], 1.0), (stop_travel, stop_force[1], 5.0),
                  (stop_travel, stop_force[0], 1.0),
                  (0.125 * stop_travel, 100.0 * stop_force[0], 2.0),
                  (True, True, False), _bump, offset=(0.05 * stop_travel, 0.0, 0.0),
                  needs='suspension compression beyond a plausible clearance (1.5 cm)',
                  natural=((True, False), edge, edge),
                  reveals='a larger bump (more compression travel)'),
        Candidate('tire_liftoff', (), (), (), (), (), (), _liftoff,
                  needs='a tire load falling to zero in the nominal model',
                  reveals='a drop off a ledge or a large bump at speed (unloaded tires)'),
        # Enveloping of a passenger-car tire (radius ~0.3 m): cam half length up to 0.5 m,
        # half height 2-50 cm, footprint 0-40 cm (a footprint is 10-20 cm long). A taller cam
        # is a more pointed one: its upper bound is the way to point contact (no effect), a
        # natural limit.
        Candidate('tire_enveloping', ('cam_half_length', 'cam_half_height', 'footprint'),
                  (0.0, 0.02, 0.0), (0.5, 0.5, 0.4), (0.0, 0.1, 0.0), (0.15, 0.1, 0.1),
                  (False, True, False), _envelope,
                  needs='road features shorter than a tire footprint',
                  natural=((True, False), (False, True), (True, False)),
                  reveals='short obstacles (a cleat or a step shorter than the footprint)'),
        # Carcass damping of passenger-car tires: 0 (none) to 3 kN s/m (some 50 % of
        # wheel-hop critical damping; real tires have 100-500 N s/m), searched on a log scale
        # above 10 N s/m; the series stiffness that makes it fade at high frequency 10 kN/m to
        # 10 MN/m (log).
        # A rig: up to ten times its rated suspension or tire damping, a series stiffness of
        # half to 500 times the tire rate.
        Candidate('tire_damping', ('damping', 'series_stiffness'), (0.0, series[0]),
                  (carcass, series[1]), (0.0, series[1]), (0.1 * carcass, 0.1 * series[1]),
                  (True, True), _tire_damping,
                  needs='wheel-hop motion', natural=((True, False), (False, True)),
                  offset=(carcass / 300.0, 0.0), nests=('parameter:ct',),
                  reveals='a recording that excites wheel hop (10-20 Hz), such as an ISO 8608 '
                          'road at 15 m/s or more'),
        # Anti-roll bars at the wheel: 0 (none) to 80 kN/m (sports cars; sedans 5-30 kN/m),
        # log-spaced above 1 kN/m; bushing free play up to 1 cm.
        Candidate('anti_roll_bar', ('rate_front', 'rate_rear', 'play'), (0.0, 0.0, 0.0),
                  (8e4, 8e4, 0.01), (0.0, 0.0, 0.0), (2e4, 1e4, 0.0), (True, True, False),
                  _arb, offset=(1e3, 1e3, 0.0),
                  needs='roll: left and right wheels moving differently',
                  natural=((True, False), (True, False), (True, False)),
                  reveals='a one-track bump (left and right wheels apart)'),
        # The IMU is somewhere in the body: within the wheelbase and overhangs, the width and
        # the height of a passenger car.
        Candidate('imu_offset', ('x', 'y', 'z'), (-1.5, -0.8, -0.8), (1.5, 0.8, 0.8),
                  (0.0, 0.0, 0.0), (0.3, 0.2, 0.2), (False, False, False), _imu,
                  needs='body angular acceleration',
                  reveals='a one-track bump and a full-width bump (roll and pitch '
                          'accelerations at the IMU)'),
        # Acquisition filters: 1 Hz (a heavily filtered logger) to 300 Hz (none at 1 kHz); anti-
        # alias filters are Butterworth (flat amplitude) or Bessel (flat group delay, nearly a
        # pure delay below the cutoff, which a Butterworth plus a delay would mimic), 1-8 poles.
        Candidate('sensor_lowpass', ('cutoff',), (1.0,), (300.0,), (300.0,), (30.0,),
                  (True,), _lowpass, choices={'order': (1, 2, 3, 4, 5, 6, 7, 8),
                                              'prototype': ('butterworth', 'bessel')},
                  needs='signal content near or above a plausible cutoff (30 Hz)',
                  natural=((False, True),),
                  reveals='a short sharp bump (a filter rolls off the content above 20 Hz, '
                          'a delay keeps it)'),
        # Delays of acquisition chains: 10 us to 100 ms (a slow bus), on a log scale.
        Candidate('sensor_delay', ('delay',), (1e-5,), (0.1,), (1e-5,), (0.005,), (True,),
                  _delay, needs='signals that change within a few milliseconds',
                  natural=((True, False),),
                  reveals='a short sharp bump (a delay shifts every frequency alike)'),
        # Actuator force reaching the plant: from reversed and doubled (a swapped lead and
        # wrong units, -3) to 3 times the command; 0 is a disconnected actuator.
        Candidate('actuator_gain', ('gain',), (-3.0,), (3.0,), (1.0,), (0.7,), (False,),
                  _actuator_gain, needs='actuator forces commanded during the recording',
                  reveals='a recording with actuator force commands on a flat road'),
        # A current loop 1-20 ms, a hydraulic servo-valve 5-50 ms, a badly tuned loop up to
        # 0.5 s (log-scaled from 0.1 ms, none); a controller's cycle and bus delay 0-0.2 s.
        Candidate('actuator_lag', ('tau', 'delay'), (1e-4, 0.0), (0.5, 0.2), (1e-4, 0.0),
                  (0.02, 0.005), (True, False), _actuator_lag,
                  needs='actuator forces that change within the lag',
                  natural=((True, False), (True, False)),
                  reveals='a recording with a step or a chirp of actuator force'),
        # Sensor drift of the displacement channels (their offset is the bias every channel's
        # residual already removes): a thermal drift of an LVDT or string pot, or lost encoder
        # counts, up to ~1 mm/s either way.
        Candidate('sensor_drift', ('rate',), (-1e-3,), (1e-3,), (0.0,), (2e-4,), (False,),
                  _drift, needs='displacement channels (disp_*, travel_*)',
                  reveals='a long recording that ends at rest (a drift keeps growing, a motion '
                          'settles)'),
    ]
    if stationary is not False:
        # Linear ball bushings on a rig's plates give 0.1-2 % of the carried load, plain
        # bushings or a preloaded guide up to ~10 %: up to a third of the weight (as strut
        # friction) bounds both; Dahl pre-sliding from 1 um (ideal Coulomb friction, a natural
        # limit) to 1 cm (rubber).
        cands.append(Candidate(
            'guide_friction', ('body', 'wheel', 'presliding'), (0.0, 0.0, 1e-6),
            (params.mass * g / 3.0, wheel_weight / 3.0, 0.01), (0.0, 0.0, 1e-3),
            (0.03 * params.mass * g, 0.03 * wheel_weight, 1e-4), (True, True, True), _guide,
            offset=(0.006 * params.mass * g, 0.006 * wheel_weight, 0.0),
            needs='motion of the body or the wheels against the ground frame',
            natural=((True, False), (True, False), (True, False)),
            reveals='a small-amplitude excitation (a slow sine of the base or the actuator), '
                    'where friction is a large part of the force'))
    if layout in ('quarter', 'half_pitch'):
        cands = [c for c in cands if c.name != 'anti_roll_bar']
    elif layout == 'half_roll':
        # One bar between the left and right wheel: the same rate on both of the full car's
        # axles that this layout stands for.
        cands = [c for c in cands if c.name != 'anti_roll_bar'] + [Candidate(
            'anti_roll_bar', ('rate', 'play'), (0.0, 0.0), (8e4 if not rig else 4.0 * kt, 0.01),
            (0.0, 0.0), (2e4 if not rig else kt, 0.0), (True, False), _arb_one,
            offset=(1e3 if not rig else 0.05 * kt, 0.0),
            needs='roll: left and right wheels moving differently',
            natural=((True, False), (True, False)),
            reveals='a one-track excitation (left and right wheels apart)')]
    if layout == 'quarter':
        cands = [c for c in cands if c.name != 'imu_offset']
    return {c.name: c for c in cands}


#: Every candidate by effect name, for the nominal vehicle of INTERFACE.md.
CATALOGUE = catalogue()


def get_candidates(names: Sequence[str] | None = None,
                   params: VehicleParams | None = None,
                   stationary: bool | None = None) -> list[Candidate]:
    """
    Return the candidates with the given effect names (all by default) for ``params``.

    ``stationary`` is passed to :func:`catalogue`; a name it leaves out for these recordings
    (``guide_friction`` on a moving car) or that the layout cannot show is an error only when
    asked for by name.

    Raises
    ------
    DiagnosisError
        For a name not in the catalogue of the vehicle's layout.
    """
    every = catalogue(params, stationary)
    if names is None:
        return list(every.values())
    known = catalogue(params, None)
    unknown = [n for n in names if n not in known]
    if unknown:
        layout = params.layout if params is not None else 'full'
        raise DiagnosisError(f'unknown candidate effect(s) {", ".join(map(repr, unknown))} for '
                             f'a {layout} vehicle; known: {", ".join(known)}')
    return [known[n] for n in names]


def build(candidate: Candidate, config: PlantConfig, values: Sequence[float],
          choice: dict | None = None) -> PlantConfig:
    """Return ``config`` with ``candidate`` added at ``values`` (and a discrete choice)."""
    return candidate.build(config, values, **(choice or {}))


__all__ = ['CAR_CORNER_MASS', 'CATALOGUE', 'SEARCH_MARGIN', 'Candidate', 'FITTED_PARAMETERS',
           'LAYOUT_PARAMETERS', 'PHYSICAL_RANGES', 'RIG_RANGES', 'UNITS', 'apply_payload',
           'build', 'catalogue', 'get_candidates', 'parameter_ranges', 'physical_bounds', 'rating',
           'vehicle_class']
