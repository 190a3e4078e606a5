# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Drawn cases of the gap benchmark: effects, magnitudes and tests from physical ranges, seeded.

A *case* is a hidden truth (one or two effects, a parameter error, a payload, an effect outside
the catalogue, or a control with none) and the four recordings a user would make of it: the
same bump at two speeds, a bump under one track and an ISO 8608 road, two for training and two
held out. Everything is drawn from a seed: which family each case belongs to (:func:`plan`),
and each case's magnitudes and tests (:func:`draw_case`). Magnitudes come from the physical
ranges of :data:`RANGES` (real passenger cars, with the reasoning beside each), drawn
log-uniformly where a range spans a factor of three or more; nothing is picked by hand.

*Visible*: a magnitude the recordings cannot show is not a fair case. The visibility of a truth
item in a recording is the emulator's measure (:func:`ride7dof_ros.emulator.visibility`): the
largest over the channels of ``rms(with the item - without it) / noise std``, both noise-free,
with the other hidden effects of the case present on both sides (so a lift-off that only a
stiff tire makes possible is measured on the stiff tire). A case is visible when every item
reaches :data:`VISIBLE` in at least one train and one holdout recording: it must be fittable
and checkable. 1 is the emulator's own scale (its labels say "well below 1 this scenario can
hardly reveal the effect"): the effect is then as large as the sensor noise of one sample in
the channel it moves most, plain in a plot. :func:`draw_visible_case` redraws an invisible case
(magnitudes and tests) up to :data:`REDRAWS` times and otherwise returns it marked invisible;
the benchmark scores invisible cases apart. Redrawing conditions the physical distributions on
visibility (it favours the larger magnitudes of a range), which is the point.

Scoring (:func:`score`) compares a ``report.json`` with the truth: exact, half (an honest
ambiguity that contains the truth, no false name), false claims, fitted magnitudes.

*Datasheet cases* (issue 21; :func:`draw_datasheet_case`, families ``datasheet:<layout>``,
planned apart by :func:`plan_datasheet` so that the families above and their plans stay as they
were): the nominal vehicle is a datasheet off in three to five springs, dampers, tire rates
and unsprung masses at once, by 1.5-4 times either way (the sprung mass weighed right), drawn
until the vehicle is physically sane (:func:`datasheet_problems`); in some cases the actuator
acts with the opposite sign, in some friction or a bump stop comes on top. The quarter and
half cars are tested as on a rig (base plates and actuator force steps at standstill), the
full car on the road with force pulses. :func:`score_datasheet` judges the names (exact: the
truth's and no other), every parameter a datasheet can get wrong as a ratio to the sprung mass
(the scale the recordings determine) within 15 %, and the held-out error against the noise
floor within 1.2 times.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import Ride7dofError

#: The nominal vehicle of INTERFACE.md (Table 1).
NOMINAL = VehicleParams()

#: Effect names of INTERFACE.md a diagnosis can report, besides ``parameter:<name>`` and
#: ``unexplained`` (the table "Names of unmodelled effects in a diagnosis").
INTERFACE_EFFECTS = ('damper_asymmetry', 'damper_digressive', 'strut_friction', 'bump_stop',
                     'tire_liftoff', 'tire_enveloping', 'tire_damping', 'anti_roll_bar',
                     'imu_offset', 'sensor_lowpass', 'sensor_delay', 'actuator_gain',
                     'actuator_lag', 'guide_friction', 'sensor_drift')

#: Visibility a truth item must reach in a train and in a holdout recording (see the module
#: notes: the emulator's scale, an effect as large as one sample's sensor noise).
VISIBLE = 1.0

#: Redraws of an invisible case before it is kept and marked invisible.
REDRAWS = 8

#: Number of recordings per case and how many of them are trained on.
N_RECORDINGS, N_TRAIN = 4, 2


@dataclasses.dataclass(frozen=True)
class Range:
    """
    A physical range of one magnitude.

    Attributes
    ----------
    low, high : float
        Bounds, inclusive, in ``unit``.
    unit : str
        SI unit, or ``'1'`` for a ratio or a factor on the nominal value.
    log : bool
        Draw log-uniformly (for a range spanning a factor of three or more); needs ``low > 0``.
    """

    low: float
    high: float
    unit: str
    log: bool = False

    def __post_init__(self) -> None:
        """Check that the bounds are ordered finite numbers (positive on a log scale)."""
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low <= self.high):
            raise ValueError(f'range bounds must be finite and ordered, got [{self.low!r}, '
                             f'{self.high!r}]')
        if self.log and self.low <= 0:
            raise ValueError(f'a log range needs a positive low bound, got {self.low!r}')

    def draw(self, rng: np.random.Generator) -> float:
        """Return one value drawn from the range, to four significant digits."""
        if self.log:
            value = math.exp(rng.uniform(math.log(self.low), math.log(self.high)))
        else:
            value = rng.uniform(self.low, self.high)
        # Four digits keep the effect texts readable; the rounding stays inside the bounds.
        return min(max(float(f'{value:.4g}'), self.low), self.high)

    def __contains__(self, value: float) -> bool:
        """Whether ``value`` lies in the range (with round-off slack)."""
        slack = 1e-9 * max(abs(self.low), abs(self.high), 1.0)
        return self.low - slack <= value <= self.high + slack


def _r(low: float, high: float, unit: str) -> Range:
    # Log-uniform when the range spans a factor of three or more.
    return Range(low, high, unit, log=low > 0 and high / low >= 3.0)


#: Physical ranges by family and parameter (emulator parameter names, SI units). Scale factors
#: are on the nominal value of INTERFACE.md.
RANGES: dict[str, dict[str, Range]] = {
    # Rebound (extension) damping of road dampers is 1.5-4 times the compression damping;
    # about a nominal mean rate, rebound 1.1-2x and compression 0.35-0.9x (ratios 1.2-5.7).
    'damper_asymmetry': {'rebound': _r(1.1, 2.0, '1'), 'compression': _r(0.35, 0.9, '1'),
                         'rear_rebound': _r(1.1, 2.0, '1'),
                         'rear_compression': _r(0.35, 0.9, '1')},
    # Blow-off valves open at 0.05-0.3 m/s piston speed; beyond it the slope drops to 10-60 %.
    'damper_digressive': {'knee': _r(0.05, 0.3, 'm/s'), 'ratio': _r(0.1, 0.6, '1')},
    # Coulomb friction of passenger-car struts (MacPherson, seals and bushings): 30-400 N;
    # pre-sliding travel 0.1-2 mm; static/sliding ratio 1-2; Stribeck speed 5-50 mm/s.
    'strut_friction': {'force': _r(30.0, 400.0, 'N'), 'presliding': _r(1e-4, 2e-3, 'm'),
                       'breakaway': _r(1.0, 2.0, '1'), 'width': _r(0.005, 0.05, 'm/s')},
    # Jounce bumpers engage from 0 to the full compression travel of about 80 mm; a
    # polyurethane bumper gives 0.5-10 kN at 1 cm of penetration (k p^2: 5e6-1e8 N/m^2) and goes
    # solid after 20-50 mm; rebound stops sit 40-120 mm below static.
    'bump_stop': {'clearance': _r(0.0, 0.08, 'm'), 'stiffness': _r(5e6, 1e8, 'N/m^2'),
                  'stroke': _r(0.02, 0.05, 'm'), 'rebound_clearance': _r(0.04, 0.12, 'm')},
    # A tire carries no tension: the lowest load is 0-100 N; the contact fades over 1-10 mm.
    'tire_liftoff': {'min_force': _r(0.0, 100.0, 'N'), 'softness': _r(0.001, 0.01, 'm')},
    # Tandem cams of Schmeitz's model for 0.6-0.7 m passenger tires: half length 0.1-0.3 m,
    # half height 0.05-0.2 m, shape exponent 1.5-3, cams 0.05-0.15 m apart (contact patch).
    'tire_enveloping': {'half_length': _r(0.1, 0.3, 'm'), 'height': _r(0.05, 0.2, 'm'),
                        'exponent': _r(1.5, 3.0, '1'), 'spacing': _r(0.05, 0.15, 'm')},
    # Carcass damping of radial tires 100-1500 N s/m, in series with 50 kN/m - 1 MN/m.
    'tire_damping': {'damping': _r(100.0, 1500.0, 'N s/m'), 'stiffness': _r(5e4, 1e6, 'N/m')},
    # Anti-roll bars at the wheels: front 5-40 kN/m, rear 0-20 kN/m; bushing play 0-2 mm.
    'anti_roll_bar': {'front': _r(5e3, 4e4, 'N/m'), 'rear': _r(0.0, 2e4, 'N/m'),
                      'play': _r(0.0, 0.002, 'm')},
    # An IMU on the tunnel, under a seat or in the boot: up to 1 m fore-aft, 0.5 m sideways,
    # -0.3 to +0.5 m in height from the CG.
    'imu_offset': {'x': _r(-1.0, 1.0, 'm'), 'y': _r(-0.5, 0.5, 'm'), 'z': _r(-0.3, 0.5, 'm')},
    # Anti-alias filters of 1 kHz loggers: -3 dB at 10-200 Hz, orders 1-8.
    'sensor_lowpass': {'cutoff': _r(10.0, 200.0, 'Hz'), 'order': _r(1.0, 8.0, '1')},
    # Active-suspension actuators: a miscalibrated force constant 0.5-1.5, the sign reversed in a
    # quarter of the draws (a crossed wire is a real commissioning mistake).
    'actuator_gain': {'gain': _r(0.5, 1.5, '1')},
    # Actuator bandwidth 3-80 Hz (first-order lag 2-50 ms) after a controller and bus delay of
    # 0-20 ms.
    'actuator_lag': {'tau': _r(0.002, 0.05, 's'), 'delay': _r(0.0, 0.02, 's')},
    # Logger and bus latencies: up to 100 ms (from 0.5 ms, log-uniform); an IMU on its own
    # digital pipeline lags 0-5 ms more.
    'sensor_delay': {'delay': _r(5e-4, 0.1, 's'), 'imu_extra': _r(0.0, 0.005, 's')},
    # The engine-gearbox (120-250 kg) over or ahead of the front axle (1.0-1.6 m ahead of the
    # CG) on mounts of 8-15 Hz (engine bounce), damping ratio 0.05-0.2.
    'unlisted:engine_mount': {'mass': _r(120.0, 250.0, 'kg'), 'x': _r(1.0, 1.6, 'm'),
                              'frequency': _r(8.0, 15.0, 'Hz'),
                              'damping_ratio': _r(0.05, 0.2, '1')},
    # First vertical bending of passenger-car bodies at 18-35 Hz, modal mass 50-300 kg, damping
    # ratio 1-5 %, the middle (IMU) moving -0.3 to -1 times the corners.
    'unlisted:body_bending': {'frequency': _r(18.0, 35.0, 'Hz'),
                              'modal_mass': _r(50.0, 300.0, 'kg'),
                              'damping_ratio': _r(0.01, 0.05, '1'),
                              'centre': _r(-1.0, -0.3, '1')},
    # Parameter errors (value in SI units unless the key is 'scale'):
    # a sprung mass off by -20/+35 % (a spec-sheet curb mass against the test mass).
    'parameter:mass': {'scale': _r(0.8, 1.35, '1')},
    # Inertias estimated from formulas, not a swing test: -40/+60 %.
    'parameter:ixx': {'scale': _r(0.6, 1.6, '1')},
    'parameter:iyy': {'scale': _r(0.6, 1.6, '1')},
    # 45-65 % of the weight on the front axle: l_f = L (1 - share), 0.91-1.43 m.
    'parameter:l_f': {'value': _r(0.35 * NOMINAL.wheelbase, 0.55 * NOMINAL.wheelbase, 'm')},
    # Wheel rates of passenger cars from comfort to sport: 12-45 kN/m (log-uniform).
    'parameter:ks_front': {'value': _r(1.2e4, 4.5e4, 'N/m')},
    'parameter:ks_rear': {'value': _r(1.2e4, 4.5e4, 'N/m')},
    # From a worn damper (0.5) to a sport one (2).
    'parameter:cs_front': {'scale': _r(0.5, 2.0, '1')},
    'parameter:cs_rear': {'scale': _r(0.5, 2.0, '1')},
    # Radial passenger-car tires are 100-300 kN/m: 4-12 times Table 1's 23 kN/m.
    'parameter:kt': {'scale': _r(4.0, 12.0, '1')},
    # Unsprung mass per corner: wheel and tire 15-25 kg, hub, brake and knuckle 10-20 kg, half
    # the links, strut and drive shaft 5-15 kg: 30-65 kg.
    'parameter:mu': {'value': _r(30.0, 65.0, 'kg')},
    # Tire carcass damping as the model's own ct parameter: 100-1500 N s/m per corner.
    'parameter:ct': {'value': _r(100.0, 1500.0, 'N s/m')},
    # A payload from one passenger (50 kg) to fully laden (450 kg; payload ratings are
    # 400-550 kg and the nominal sprung mass carries the driver), anywhere from the front seats
    # (0.3 m ahead of the CG) to the boot (2 m behind it); its lateral and vertical spread about
    # the CG gives r_x^2 = y^2 + z^2 of 0.05-0.25 m^2 (seats at +-0.4 m, 0-0.3 m up), its own
    # pitch radius of gyration squared 0.05-0.3 m^2 (a load 0.8-1.9 m long).
    'payload': {'mass': _r(50.0, 450.0, 'kg'), 'x': _r(-2.0, 0.3, 'm'),
                'rx2': _r(0.05, 0.25, 'm^2'), 'ky2': _r(0.05, 0.3, 'm^2')},
    # Coloured sensor noise added to the white noise (a control): the acquisition filter at
    # 10-60 Hz colours noise of 0.5-1.5 times the white level, and the bias wanders as a random
    # walk of 0.1-0.4 % of that level per sample (a few times the noise over 5 s).
    'coloured_noise': {'cutoff': _r(10.0, 60.0, 'Hz'), 'level': _r(0.5, 1.5, '1'),
                       'walk': _r(0.001, 0.004, '1')},
    # Tests: the same bump (50-100 mm speed humps and potholes' edges, 0.4 m long as the
    # paper's) crossed slowly (10-25 km/h) and briskly (30-45 km/h); a bump under one track at
    # 15-35 km/h; an ISO 8608 class A-C road (what public roads are) at 10-25 m/s for 5-8 s.
    'tests': {'bump_height': _r(0.05, 0.1, 'm'), 'slow': _r(10 / 3.6, 25 / 3.6, 'm/s'),
              'brisk': _r(30 / 3.6, 45 / 3.6, 'm/s'), 'one_track': _r(15 / 3.6, 35 / 3.6, 'm/s'),
              'iso_speed': _r(10.0, 25.0, 'm/s'), 'iso_duration': _r(5.0, 8.0, 's'),
              # Lift-off with Table 1's soft tire needs a drop deeper than its static
              # deflection (0.18 m): ledge drops of 0.2-0.3 m replace the bumps then.
              'ledge_depth': _r(0.2, 0.3, 'm'),
              # Force pulses of an active suspension (2-5 kN actuators): 0.5-2 kN for 0.2-0.5 s
              # at one drawn corner, in every test of a case with an actuator effect, after the
              # bump has passed (the quiet second before it stays quiet).
              'pulse_force': _r(500.0, 2000.0, 'N'), 'pulse_duration': _r(0.2, 0.5, 's')},
}

#: INTERFACE effects drawn at the emulator's defaults: no range above (filled from RANGES).
UNRANGED = tuple(name for name in INTERFACE_EFFECTS if name not in RANGES)

#: INTERFACE effects of a rig, not of a car on the road with accelerometers (issue 9): friction
#: of a rig's plates on their guides, drift of displacement channels. Not drawn here.
RIG_ONLY = ('guide_friction', 'sensor_drift')

#: Families with an extra weight when the plan fills a full run (the two misses the issue
#: reports come up more often).
WEIGHTS = {'parameter:kt': 2.0, 'payload': 2.0, 'pair:random': 4.0}

#: Groups of families, and the order in which a short run (fewer cases than families) takes
#: one family of each group in turn.
GROUPS = ('control', 'unlisted', 'effect', 'parameter', 'pair')
SHORT_SEQUENCE = ('control', 'unlisted', 'effect', 'parameter', 'pair', 'effect', 'control',
                  'unlisted', 'parameter', 'effect', 'pair', 'effect')

#: Share of each group in the cases a full run adds after one case of every family.
FILL_SHARES = {'effect': 0.35, 'parameter': 0.2, 'pair': 0.25, 'control': 0.1,
               'unlisted': 0.1}

#: Parameter families: (vehicle fields changed, INTERFACE name).
PARAMETER_FIELDS = {
    'parameter:mass': ('mass',), 'parameter:ixx': ('ixx',), 'parameter:iyy': ('iyy',),
    'parameter:l_f': ('l_f',), 'parameter:ks_front': ('ks_front',),
    'parameter:ks_rear': ('ks_rear',), 'parameter:cs_front': ('cs_front',),
    'parameter:cs_rear': ('cs_rear',), 'parameter:kt': ('kt_front', 'kt_rear'),
    'parameter:mu': ('mu_front', 'mu_rear'), 'parameter:ct': ('ct_front', 'ct_rear'),
    'payload': ('mass', 'ixx', 'iyy', 'l_f'),
}

#: Pairs of families one of which can stand for the other (a tire dashpot and the model's
#: ct; a damper scale and asymmetric damping factors): never drawn together, since no
#: recording could say which of the two a car has.
EXCLUSIVE = (frozenset({'parameter:ct', 'tire_damping'}),
             frozenset({'parameter:cs_front', 'damper_asymmetry'}),
             frozenset({'parameter:cs_rear', 'damper_asymmetry'}))

#: Pairs named by the issue (a stiff tire that leaves the ground, a stiff tire beside a
#: damping one, a laden car on its bump stops), drawn as families of their own.
NAMED_PAIRS = {'pair:kt+tire_liftoff': ('parameter:kt', 'tire_liftoff'),
               'pair:kt+tire_damping': ('parameter:kt', 'tire_damping'),
               'pair:payload+bump_stop': ('payload', 'bump_stop')}


@dataclasses.dataclass(frozen=True)
class Truth:
    """
    One hidden item of a case and what a correct diagnosis calls it.

    Attributes
    ----------
    label : str
        The family (``'bump_stop'``, ``'parameter:kt'``, ``'payload'``, ``'unlisted:...'``).
    effects : tuple of str
        The emulator effects (text form) that make it.
    names : tuple of str
        Verdict names that identify it (any one suffices).
    extras : tuple of str
        Further names that describe part of the same change and are no false claim (the
        inertia and CG of a payload).
    values : mapping of str to float
        The drawn magnitudes (emulator parameter names; for a parameter error the vehicle
        fields it sets, SI units).
    """

    label: str
    effects: tuple[str, ...]
    names: tuple[str, ...]
    extras: tuple[str, ...] = ()
    values: Mapping[str, float] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Recording:
    """
    One drawn test of a case.

    Attributes
    ----------
    role : str
        ``'train'`` or ``'holdout'``.
    kind : str
        ``'bump_slow'``, ``'bump_brisk'``, ``'ledge_slow'``, ``'ledge_brisk'``,
        ``'one_track'`` or ``'iso8608'``.
    scenario : mapping
        The scenario for :func:`ride7dof_ros.core.scenario.scenario_from_mapping`.
    seed : int
        Seed of the sensor noise and bias.
    """

    role: str
    kind: str
    scenario: Mapping[str, Any]
    seed: int


@dataclasses.dataclass(frozen=True)
class Case:
    """
    A drawn case: its hidden truth, its tests and whether the tests can show it.

    Attributes
    ----------
    index : int
        Position in the run (the case's own random stream derives from the seed and it).
    family : str
        The family it was drawn from (see :func:`families`).
    group : str
        One of :data:`GROUPS`.
    truths : tuple of Truth
        The hidden items (empty for a control).
    recordings : tuple of Recording
        Two train and two holdout tests.
    noise : mapping
        Extra sensor noise on top of the emulator's: ``{}`` or the coloured-noise draw
        (``cutoff`` Hz, ``level`` times the white noise, ``walk`` per sample, ``seed``).
    visibility : tuple of tuple of float
        Per truth item, its visibility in each recording (empty before it is measured).
    visible : bool or None
        Whether every item reaches :data:`VISIBLE` in a train and a holdout recording (None
        before it is measured; True for a control).
    draws : int
        How many draws it took (1 + redraws).
    layout : str
        The vehicle's layout (``full`` but for a datasheet case of a reduced layout): the
        nominal vehicle is :meth:`VehicleParams.nominal` of it.
    """

    index: int
    family: str
    group: str
    truths: tuple[Truth, ...]
    recordings: tuple[Recording, ...]
    noise: Mapping[str, float] = dataclasses.field(default_factory=dict)
    visibility: tuple[tuple[float, ...], ...] = ()
    visible: bool | None = None
    draws: int = 1
    layout: str = 'full'

    @property
    def name(self) -> str:
        """Short name: index and family."""
        return f'c{self.index:02d}_{self.family}'

    @property
    def effects(self) -> tuple[str, ...]:
        """Every emulator effect of the case, text form."""
        return tuple(text for truth in self.truths for text in truth.effects)

    @property
    def expected(self) -> list[str]:
        """The expected verdict, one name per truth item (``[]`` for a control)."""
        return [truth.names[0] for truth in self.truths]

    def to_dict(self) -> dict[str, Any]:
        """Return the case as JSON-able data."""
        out = dataclasses.asdict(self)
        out['name'], out['effects'], out['expected'] = self.name, list(self.effects), \
            self.expected
        return out


# ----------------------------------------------------------------------------------------------
# Families and the plan of a run


def families(supported: Callable[[str], bool] | None = None) -> dict[str, str]:
    """
    Return every family by name with its group, optionally only those an engine can emulate.

    ``supported(effect_name)`` tells whether an emulator effect name (``'bump_stop'``,
    ``'parameter:kt_front'``) can be emulated; a family is kept when all its effects can.
    """
    out = {'control:none': 'control', 'control:coloured': 'control',
           'unlisted:engine_mount': 'unlisted', 'unlisted:body_bending': 'unlisted'}
    out.update({name: 'effect' for name in INTERFACE_EFFECTS})
    out.update({name: 'parameter' for name in PARAMETER_FIELDS})
    out.update({name: 'pair' for name in NAMED_PAIRS})
    out['pair:random'] = 'pair'
    if supported is None:
        return out
    return {name: group for name, group in out.items() if name not in RIG_ONLY
            and all(supported(effect) for effect in _family_effect_names(name))}


def _family_effect_names(family: str) -> tuple[str, ...]:
    """Return the emulator effect names a family needs."""
    if family.startswith('control:') or family == 'pair:random':
        return ()
    if family in NAMED_PAIRS:
        return tuple(n for part in NAMED_PAIRS[family] for n in _family_effect_names(part))
    if family in PARAMETER_FIELDS:
        return tuple(f'parameter:{field}' for field in PARAMETER_FIELDS[family])
    return (family,)


def plan(seed: int, count: int, available: Mapping[str, str]) -> list[str]:
    """
    Return the families of the ``count`` cases of a run, drawn from ``seed``.

    With at least as many cases as families, every family comes once (in a random order) and
    the rest are drawn by :data:`FILL_SHARES` of the groups (and :data:`WEIGHTS` within a
    group); with fewer, the groups take turns in :data:`SHORT_SEQUENCE` order, each family at
    most once while its group has unused ones.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f'the number of cases must be a positive integer, got {count!r}')
    if not available:
        raise ValueError('no family can be emulated')
    rng = np.random.default_rng([int(seed), 0])
    by_group = {g: sorted(n for n, grp in available.items() if grp == g) for g in GROUPS}
    by_group = {g: names for g, names in by_group.items() if names}

    def weighted(names: Sequence[str]) -> str:
        w = np.array([WEIGHTS.get(n, 1.0) for n in names])
        return str(names[int(rng.choice(len(names), p=w / w.sum()))])

    if count >= len(available):
        out = [str(n) for n in rng.permutation(sorted(available))]
        groups = sorted(by_group)
        shares = np.array([FILL_SHARES[g] for g in groups])
        for _ in range(count - len(out)):
            group = groups[int(rng.choice(len(groups), p=shares / shares.sum()))]
            out.append(weighted(by_group[group]))
        return out
    unused = {g: list(rng.permutation(names)) for g, names in by_group.items()}
    sequence = [g for g in SHORT_SEQUENCE if g in by_group] or sorted(by_group)
    out = []
    while len(out) < count:
        group = sequence[len(out) % len(sequence)]
        if not unused[group]:
            unused[group] = list(rng.permutation(by_group[group]))
        out.append(str(unused[group].pop()))
    return out


# ----------------------------------------------------------------------------------------------
# Drawing one case


def _text(name: str, values: Mapping[str, float]) -> str:
    return name + ':' + ','.join(f'{k}={v!r}' for k, v in values.items())


def _draw_params(rng: np.random.Generator, family: str) -> dict[str, float]:
    values = {key: rng_range.draw(rng) for key, rng_range in RANGES[family].items()}
    if family == 'sensor_lowpass':
        values['order'] = float(rng.integers(1, 9))
    if family == 'actuator_gain' and rng.random() < 0.25:
        values['gain'] = -values['gain']
    return values


def payload_params(mass: float, x: float, rx2: float, ky2: float) -> dict[str, float]:
    """
    Return the sprung mass, CG and inertias with a payload added to the nominal vehicle.

    ``mass`` (kg) at ``x`` (m ahead of the CG), ``rx2`` its squared roll-axis distance from
    the CG plus its own roll radius of gyration squared (m^2), ``ky2`` its own pitch radius of
    gyration squared (m^2). The CG moves towards the payload by ``d = mass x / (M + mass)``;
    the inertias follow from parallel axes about the new CG (the height change of the CG is
    left out: the model has no CG height).
    """
    total = NOMINAL.mass + mass
    shift = mass * x / total
    return {'mass': total, 'l_f': NOMINAL.l_f - shift, 'ixx': NOMINAL.ixx + mass * rx2,
            'iyy': NOMINAL.iyy + NOMINAL.mass * shift ** 2 + mass * ((x - shift) ** 2 + ky2)}


def _draw_parameter(rng: np.random.Generator, family: str) -> Truth:
    """Draw a parameter error or a payload."""
    if family == 'payload':
        p = {key: r.draw(rng) for key, r in RANGES['payload'].items()}
        values = payload_params(p['mass'], p['x'], p['rx2'], p['ky2'])
        effects = tuple(f'parameter:{k}={v:.6g}' for k, v in values.items())
        values = {k: float(f'{v:.6g}') for k, v in values.items()}
        return Truth('payload', effects,
                     names=('payload', 'parameter:payload', 'parameter:mass'),
                     extras=('parameter:ixx', 'parameter:iyy', 'parameter:l_f'),
                     values=dict(values, payload_mass=p['mass'], payload_x=p['x']))
    (key, r), = RANGES[family].items()
    drawn = r.draw(rng)
    fields = PARAMETER_FIELDS[family]
    values = {f: float(f'{drawn * getattr(NOMINAL, f) if key == "scale" else drawn:.6g}')
              for f in fields}
    effects = tuple(f'parameter:{f}={v!r}' for f, v in values.items())
    short = family.split(':', 1)[1]
    extras = tuple(f'parameter:{f}' for f in fields if f != short)
    names = (family,) + (('tire_damping',) if family == 'parameter:ct' else ())
    return Truth(family, effects, names=names, extras=extras, values=values)


def _draw_item(rng: np.random.Generator, family: str) -> Truth:
    if family in PARAMETER_FIELDS:
        return _draw_parameter(rng, family)
    if family in RANGES:
        values = _draw_params(rng, family)
    else:
        # An INTERFACE effect without a range here (an engine emulates it, this file does not
        # know its parameters yet): the emulator's own defaults, which its author chose as
        # typical; the benchmark lists such families (see UNRANGED).
        values = {}
    expected = 'unexplained' if family.startswith('unlisted:') else family
    effect = _text(family, values) if values else family
    return Truth(family, (effect,), names=(expected,), values=values)


def _random_pair(rng: np.random.Generator, available: Mapping[str, str]) -> tuple[str, str]:
    """Two families of effects or parameter errors that change different things."""
    pool = sorted(n for n, g in available.items() if g in ('effect', 'parameter'))
    if len(pool) < 2:
        raise ValueError('a pair needs two effect or parameter families')
    while True:
        a, b = (str(x) for x in rng.choice(pool, size=2, replace=False))
        if not set(PARAMETER_FIELDS.get(a, (a,))) & set(PARAMETER_FIELDS.get(b, (b,))) \
                and frozenset({a, b}) not in EXCLUSIVE:
            return a, b


def _bump(height: float, speed: float, tracks: str = 'both') -> dict[str, Any]:
    # The bump starts 1 s of travel after the start (a quiet second at rest), the run lasts
    # until the rear wheels have passed it and 3 s more.
    duration = round(max(5.0, 1.0 + (NOMINAL.wheelbase + 0.4) / speed + 3.0), 3)
    side = '' if tracks == 'both' else f'_{tracks}'
    return {'name': f'bump{side}_{1000 * height:.0f}mm_{3.6 * speed:.0f}kmh', 'speed': speed,
            'duration': duration,
            'road': {'type': 'bump', 'height': height, 'length': 0.4, 'ramp': 0.02,
                     'start': speed * 1.0, 'tracks': tracks}}


def _ledge(depth: float, speed: float) -> dict[str, Any]:
    # As the emulator's LEDGE_DROP: down a 5 cm ramp 1 s after the start, a 30 m long dip.
    return {'name': f'ledge_{1000 * depth:.0f}mm_{3.6 * speed:.0f}kmh', 'speed': speed,
            'duration': 4.0,
            'road': {'type': 'bump', 'height': -depth, 'length': 30.0, 'ramp': 0.05,
                     'start': speed * 1.0}}


def _iso(road_class: str, speed: float, duration: float, seed: int) -> dict[str, Any]:
    return {'name': f'iso8608_{road_class}_{speed:.0f}mps_seed{seed}', 'speed': speed,
            'duration': round(duration, 3),
            'road': {'type': 'iso8608', 'road_class': road_class,
                     'length': round(speed * duration + 20.0, 3), 'seed': seed}}


def _with_pulse(rng: np.random.Generator, spec: dict[str, Any]) -> dict[str, Any]:
    t = RANGES['tests']
    start = round(spec['duration'] - 2.0, 3)  # the bump has passed; 1.5 s left to settle
    pulse = {'corner': str(rng.choice(['fl', 'fr', 'rl', 'rr'])), 'start': start,
             'duration': t['pulse_duration'].draw(rng), 'force': t['pulse_force'].draw(rng)}
    return dict(spec, actuator=[pulse])


def _draw_tests(rng: np.random.Generator, ledges: bool,
                actuated: bool = False) -> tuple[Recording, ...]:
    t = RANGES['tests']
    height, slow, brisk = t['bump_height'].draw(rng), t['slow'].draw(rng), t['brisk'].draw(rng)
    if ledges:
        depth = t['ledge_depth'].draw(rng)
        pair = [('ledge_slow', _ledge(depth, slow)), ('ledge_brisk', _ledge(depth, brisk))]
    else:
        pair = [('bump_slow', _bump(height, slow)), ('bump_brisk', _bump(height, brisk))]
    side = 'left' if rng.random() < 0.5 else 'right'
    road_class = str(rng.choice(['A', 'B', 'C']))
    others = [('one_track', _bump(height, t['one_track'].draw(rng), side)),
              ('iso8608', _iso(road_class, t['iso_speed'].draw(rng),
                               t['iso_duration'].draw(rng), int(rng.integers(1, 2 ** 31))))]
    # Which speed and which of the other two tests are trained on is drawn too.
    first, second = (0, 1) if rng.random() < 0.5 else (1, 0)
    third, fourth = (0, 1) if rng.random() < 0.5 else (1, 0)
    chosen = [('train', pair[first]), ('train', others[third]),
              ('holdout', pair[second]), ('holdout', others[fourth])]
    if actuated:
        chosen = [(role, (kind, _with_pulse(rng, spec))) for role, (kind, spec) in chosen]
    return tuple(Recording(role, kind, spec, int(rng.integers(1, 2 ** 31)))
                 for role, (kind, spec) in chosen)


def draw_case(seed: int, index: int, family: str, available: Mapping[str, str],
              attempt: int = 0) -> Case:
    """
    Draw case ``index`` of family ``family`` from ``seed`` (``attempt`` > 0 for a redraw).

    Pure: the same arguments give the same case. ``available`` (family -> group, from
    :func:`families`) limits what a random pair may combine; a ``datasheet:<layout>`` family
    (:func:`draw_datasheet_case`) ignores it.
    """
    if family.startswith(DATASHEET_PREFIX):
        return draw_datasheet_case(seed, index, family[len(DATASHEET_PREFIX):], attempt)
    groups = families()
    if family not in groups:
        raise ValueError(f'unknown family {family!r}; known: {", ".join(groups)}')
    rng = np.random.default_rng([int(seed), 1, int(index), int(attempt)])
    noise: dict[str, float] = {}
    if family.startswith('control:'):
        truths: tuple[Truth, ...] = ()
        if family == 'control:coloured':
            noise = {key: r.draw(rng) for key, r in RANGES['coloured_noise'].items()}
            noise['seed'] = int(rng.integers(1, 2 ** 31))
    elif groups[family] == 'pair':
        parts = NAMED_PAIRS.get(family) or _random_pair(rng, available)
        truths = tuple(_draw_item(rng, part) for part in parts)
    else:
        truths = (_draw_item(rng, family),)
    labels = [t.label for t in truths]
    # Lift-off needs ledge drops unless a stiffer tire is hidden too (then bumps lift it).
    ledges = 'tire_liftoff' in labels and 'parameter:kt' not in labels
    actuated = any(label.startswith('actuator_') for label in labels)
    return Case(index, family, groups[family], truths, _draw_tests(rng, ledges, actuated),
                noise, draws=attempt + 1)


def is_visible(case: Case, visibility: Sequence[Sequence[float]]) -> bool:
    """Whether every truth item reaches :data:`VISIBLE` in a train and a holdout recording."""
    roles = [r.role for r in case.recordings]
    for per_recording in visibility:
        for role in ('train', 'holdout'):
            if not any(v >= VISIBLE for v, r in zip(per_recording, roles) if r == role):
                return False
    return True


def draw_visible_case(seed: int, index: int, family: str, available: Mapping[str, str],
                      measure: Callable[[Case], Sequence[Sequence[float]]],
                      redraws: int = REDRAWS) -> Case:
    """
    Draw a case and redraw it until ``measure`` finds it visible, at most ``redraws`` times.

    ``measure(case)`` returns per truth item its visibility in each recording. A control is
    visible by definition (nothing is hidden). The returned case carries the visibility of its
    last draw, ``visible`` and the number of draws.
    """
    for attempt in range(redraws + 1):
        case = draw_case(seed, index, family, available, attempt)
        if not case.truths:
            return dataclasses.replace(case, visible=True)
        try:
            vis = tuple(tuple(float(v) for v in item) for item in measure(case))
        except Ride7dofError as err:  # an emulator that refuses this draw: redraw it
            if attempt == redraws:
                raise RuntimeError(f'case {case.name}: the emulator failed on every draw, '
                                   f'last: {err}') from err
            continue
        case = dataclasses.replace(case, visibility=vis, visible=is_visible(case, vis))
        if case.visible:
            return case
    return case


# ----------------------------------------------------------------------------------------------
# Coloured noise of a control


def coloured_noise(n: int, rate_hz: float, channels: Sequence[str], spec: Mapping[str, float],
                   accel_std: float, gyro_std: float) -> dict[str, np.ndarray]:
    """
    Return coloured noise and a wandering bias per channel (the ``control:coloured`` case).

    White noise low-passed by a 2nd-order Butterworth at ``spec['cutoff']`` Hz, scaled to
    ``spec['level']`` times the white level of the channel (``accel_std``, or ``gyro_std``
    for ``imu_w*``), plus a random walk of ``spec['walk']`` times that level per sample.
    """
    import scipy.signal

    rng = np.random.default_rng(int(spec['seed']))
    b, a = scipy.signal.butter(2, min(spec['cutoff'] / (0.5 * rate_hz), 0.99))
    out = {}
    for name in channels:
        level = spec['level'] * (gyro_std if name.startswith('imu_w') else accel_std)
        tone = scipy.signal.lfilter(b, a, rng.standard_normal(n))
        walk = np.cumsum(rng.standard_normal(n)) * spec['walk'] * level
        out[name] = tone * level / tone.std() + walk
    return out


# ----------------------------------------------------------------------------------------------
# Scoring a report


#: Fields whose fitted value is compared with the truth, per parameter family; the first is
#: the item's primary magnitude (the one issue 12's 15 % target is counted on). A payload's
#: primary is the payload mass itself, not the total (which would dilute its error).
MAGNITUDE_FIELDS = {name: tuple(f for f in fields if not f.endswith('_rear')
                                or name in ('parameter:ks_rear', 'parameter:cs_rear'))
                    for name, fields in PARAMETER_FIELDS.items()}
MAGNITUDE_FIELDS['payload'] = ('payload_mass', 'mass', 'ixx', 'iyy', 'l_f')


def score(case: Case, report: Mapping[str, Any], also: Sequence[str] = (),
          with_magnitudes: bool = True) -> dict[str, Any]:
    """
    Score a diagnosis report (``report.json`` content) against a case's truth.

    ``also`` lists names that are true of the recordings though not drawn (what an engine did
    by itself, such as MuJoCo's native lift-off): naming them is no false claim, leaving them
    out no miss.

    Returns
    -------
    dict
        ``exact`` (every item named by one of its names, no other name but a payload's
        extras), ``half`` (not exact, but every item is named or lies in an ambiguity's
        candidates and the verdict names nothing false), ``points`` (1, 0.5 or 0),
        ``false_claims`` (verdict names that are no truth item's name or extra, ``unexplained``
        included when nothing unlisted is hidden), ``found`` (labels of the items named),
        ``ambiguities`` (the report's) and ``magnitudes`` (:func:`magnitudes` of every item).
    """
    verdict = [str(v) for v in report.get('verdict') or []]
    ambiguities = [a for a in report.get('ambiguities') or [] if isinstance(a, Mapping)]
    ambiguous = {str(c) for a in ambiguities for c in a.get('candidates') or []}
    allowed = {n for t in case.truths for n in t.names + t.extras} | set(also)
    false = [v for v in verdict if v not in allowed]
    found = [t.label for t in case.truths if set(verdict) & set(t.names)]
    exact = not false and len(found) == len(case.truths)
    covered = all(set(verdict) & set(t.names) or ambiguous & set(t.names) for t in case.truths)
    half = bool(not exact and case.truths and not false and covered)
    return {'verdict': verdict, 'exact': exact, 'half': half,
            'points': 1.0 if exact else 0.5 if half else 0.0, 'false_claims': false,
            'found': found, 'ambiguities': ambiguities,
            'magnitudes': [m for t in case.truths for m in magnitudes(t, report)]
            if with_magnitudes else []}


def _fitted_params(report: Mapping[str, Any], name: str,
                   ranking: bool = True) -> tuple[str, Mapping[str, Any]] | None:
    accepted = (report.get('effect_params') or {}).get(name)
    if isinstance(accepted, Mapping) and accepted:
        # Without an absolute force or mass reference the report gives absolute values only
        # as they are given the nominal masses (the scale ambiguity); a case whose truth keeps
        # the nominal masses compares those.
        given = {key.split('.', 1)[1]: value
                 for amb in report.get('ambiguities') or [] if isinstance(amb, Mapping)
                 for key, value in (amb.get('given_nominal_masses') or {}).items()
                 if key.split('.', 1)[0] == name}
        missing = {k: given[k] for k, v in accepted.items() if v is None and k in given}
        if missing:
            return 'effect_params given the nominal masses', {**accepted, **missing}
        return 'effect_params', accepted
    for entry in (report.get('ranking') or []) if ranking else ():
        if isinstance(entry, Mapping) and entry.get('effect') == name \
                and isinstance(entry.get('params'), Mapping):
            return 'ranking', entry['params']
    return None


def _number(params: Mapping[str, Any], key: str) -> float | None:
    value = params.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


def fitted_fields(name: str, params: Mapping[str, Any]) -> dict[str, float]:
    """
    Return the vehicle fields (or effect parameters) a fitted effect sets, SI units.

    A payload (``mass``, or its ``scale`` of the sprung mass, ``x``, ``radius_x``,
    ``radius_y``) gives the payload mass and the new mass, CG and inertias
    (:func:`payload_params`); ``parameter:<name>`` its value (read as
    ``<name>`` or from a ``scale`` on the nominal value, both axles for ``kt``, ``mu``,
    ``ct``); any other effect its numeric parameters as they are.
    """
    if name in ('payload', 'parameter:payload'):
        p = {k: _number(params, k) for k in ('mass', 'x', 'radius_x', 'radius_y')}
        scale = _number(params, 'scale')
        if p['mass'] is None and scale is not None:
            # No absolute mass reference: the payload as a share of the nominal sprung mass.
            p['mass'] = (scale - 1.0) * NOMINAL.mass
        if p['mass'] is None:
            return {}
        out = {'payload_mass': p['mass']}
        if None not in p.values():
            out.update(payload_params(p['mass'], p['x'], p['radius_x'] ** 2,
                                      p['radius_y'] ** 2))
        return out
    if name.startswith('parameter:'):
        target = name.split(':', 1)[1]
        fields = ((f'{target}_front', f'{target}_rear') if target in ('kt', 'ks', 'cs', 'mu', 'ct')
                  else (target,))
        value = _number(params, target)
        if value is None and fields[0] in params:
            value = _number(params, fields[0])
        scale = _number(params, 'scale')
        if value is None and scale is not None and hasattr(NOMINAL, fields[0]):
            value = scale * getattr(NOMINAL, fields[0])
        if value is None:
            return {}
        out = {field: value for field in fields}
        if target == 'mass':
            out['payload_mass'] = value - NOMINAL.mass
        return out
    out = {k: v for k in params if (v := _number(params, k)) is not None}
    if name == 'tire_damping' and 'damping' in out:
        # The carcass dashpot is the tire damping a parameter:ct truth sets, both axles.
        out.update(ct_front=out['damping'], ct_rear=out['damping'])
    return out


def magnitudes(truth: Truth, report: Mapping[str, Any]) -> list[dict[str, Any]]:
    """
    Return the fitted against the true value of every field of a parameter item.

    Each field of :data:`MAGNITUDE_FIELDS` is read from the first of the item's names (and
    extras) that has it, verdict names first: from ``effect_params`` when the effect was
    accepted, else from its ``ranking`` entry (``source`` says which). ``error`` is
    ``fitted / true - 1``. Other items give the parameters whose names the emulator and the
    diagnosis share, marked ``informational`` (their laws differ, so the values need not).
    """
    verdict = [str(v) for v in report.get('verdict') or []]
    order = sorted(truth.names + truth.extras, key=lambda n: (n not in verdict, n))
    fitted = []
    for name in order:
        found = _fitted_params(report, name)
        if found is not None:
            fitted.append((f'{found[0]}[{name}]', fitted_fields(name, found[1])))
    parameter = truth.label in MAGNITUDE_FIELDS
    fields = MAGNITUDE_FIELDS.get(truth.label) or tuple(
        k for k in truth.values if any(k in values for _, values in fitted))
    out = []
    for i, field in enumerate(fields):
        true = float(truth.values[field])
        entry = {'item': truth.label, 'field': field, 'true': true, 'fitted': None,
                 'source': None, 'error': None, 'primary': parameter and i == 0,
                 'informational': not parameter}
        for source, values in fitted:
            if field in values:
                value = values[field]
                entry.update(fitted=value, source=source,
                             error=value / true - 1.0 if true else None)
                break
        out.append(entry)
    return out


# ----------------------------------------------------------------------------------------------
# Datasheet cases (issue 21): the nominal off in several parameters at once


#: Family prefix of a datasheet case: ``datasheet:<layout>``.
DATASHEET_PREFIX = 'datasheet:'

#: Layouts a datasheet case is drawn on: the nominal car's quarter and half shares (on a rig:
#: base plates and actuators) and the full car (on the road).
DATASHEET_LAYOUTS = ('quarter', 'half_pitch', 'half_roll', 'full')

#: Parameters a datasheet may get wrong, by layout (INTERFACE names, as a verdict names them:
#: ``kt``, ``mu`` and ``ct`` set both axles). The sprung mass is not among them: it is weighed
#: (a scale reads it to a per cent), and without a known force scaling every mass, stiffness
#: and damping together is invisible, so a truth with a wrong sprung mass would have no
#: determined set of names; the magnitudes are scored as ratios to the sprung mass all the
#: same (:func:`datasheet_fits`). ``ct`` only where the nominal has tire damping.
DATASHEET_POOL = {
    'quarter': ('ks', 'cs', 'kt', 'ct', 'mu'),
    'half_roll': ('ks', 'cs', 'kt', 'ct', 'mu'),
    'half_pitch': ('ks_front', 'ks_rear', 'cs_front', 'cs_rear', 'kt', 'ct', 'mu'),
    'full': ('ks_front', 'ks_rear', 'cs_front', 'cs_rear', 'kt', 'ct', 'mu'),
}

#: How many parameters a datasheet case gets wrong (inclusive; at most the layout's pool).
DATASHEET_COUNT = (3, 5)

#: Factor of each wrong parameter on its datasheet value: 1.5-4, log-uniform, times or divided
#: by with equal odds (a spring set, damper or tire of another part number; wrong units).
DATASHEET_FACTOR = Range(1.5, 4.0, '1', log=True)

#: Share of datasheet cases whose actuator acts with the opposite sign (a crossed lead, a sign
#: convention), its force constant drawn from RANGES['actuator_gain'].
INVERTED_SIGN_RATE = 0.3

#: Shares of datasheet cases with an effect on top of the wrong parameters (at most one):
#: friction (``strut_friction`` on the road, ``guide_friction`` on a rig) or a bump stop.
ADDED_EFFECT_RATES = {'friction': 0.25, 'bump_stop': 0.25}

#: A drawn datasheet vehicle is sane when its linear model is stable, its undamped mode
#: frequencies lie in this band (Hz: a 8 s test at 1 kHz resolves them; real bodies and
#: wheels are 0.8-20 Hz) and no static deflection (spring sag, tire deflection) exceeds
#: :data:`DATASHEET_MAX_SAG` (m; Table 1's soft tire already deflects 0.18 m).
DATASHEET_MODE_HZ = (0.3, 50.0)
DATASHEET_MAX_SAG = 0.5

#: Draws of the wrong parameters before a datasheet case gives up on a sane vehicle.
DATASHEET_TRIES = 100

#: Issue 21's targets for datasheet cases: a fitted parameter within 15 % (as a ratio to the
#: sprung mass), held-out error within 1.2 times the noise floor, 90 % exact verdicts.
DATASHEET_TOLERANCE, DATASHEET_NOISE_RATIO, DATASHEET_EXACT = 0.15, 1.2, 0.90

#: Length of a rig test (s): a quiet second, the base excitation, force steps, settling.
RIG_DURATION = 8.0

#: Physical ranges of what a datasheet case draws besides its wrong parameters.
DATASHEET_RANGES: dict[str, dict[str, Range]] = {
    # Guide friction of a rig's plates: linear ball bushings give 0.1-2 % of the carried load,
    # plain bushings or a preloaded guide up to ~10 %: 0.5-5 % of the body's weight on its
    # guide, of the wheel plate's (with its share of the body) on its own; a stick-slip zone of
    # 1-10 mm/s.
    'guide_friction': {'body': _r(0.005, 0.05, '1'), 'wheel': _r(0.005, 0.05, '1'),
                       'width': _r(0.001, 0.01, 'm/s')},
    # Rig tests of a car-sized quarter or half car (a four- or two-post rig with an active
    # suspension), scaled by the vehicle's static spring sag and its body weight per corner:
    # a base sweep of 3-10 % of the sag (5-17 mm for Table 1's car) from 0.5 Hz up to 8-20 Hz
    # over 3 s; a base bump of 10-30 % of the sag lasting 0.1-0.4 s; a slow small sine of the
    # base (1-3 % of the sag at 0.3-1 Hz, where friction shows); actuator force steps of 15-60 %
    # of the body weight per corner (0.5-1.8 kN for Table 1's car), +F then -F, 0.5-1.2 s
    # each.
    'rig_tests': {'sweep_amplitude': _r(0.03, 0.1, '1'), 'sweep_top': _r(8.0, 20.0, 'Hz'),
                  'bump_height': _r(0.1, 0.3, '1'), 'bump_length': _r(0.1, 0.4, 's'),
                  'sine_amplitude': _r(0.01, 0.03, '1'), 'sine_frequency': _r(0.3, 1.0, 'Hz'),
                  'force': _r(0.15, 0.6, '1'), 'force_duration': _r(0.5, 1.2, 's')},
}


def datasheet_families() -> dict[str, str]:
    """Return the datasheet families (``datasheet:<layout>``) with their group."""
    return {f'{DATASHEET_PREFIX}{layout}': 'datasheet' for layout in DATASHEET_LAYOUTS}


def datasheet_pool(nominal: VehicleParams) -> tuple[str, ...]:
    """Return the parameters a datasheet of ``nominal`` may get wrong (``ct`` where set)."""
    return tuple(n for n in DATASHEET_POOL[nominal.layout]
                 if n != 'ct' or float(np.max(nominal.ct)) > 0.0)


def parameter_value(params: VehicleParams, name: str) -> float:
    """Return a parameter by INTERFACE name (``kt``, ``mu``, ``ct``: the front axle's)."""
    field = f'{name}_front' if name in ('mu', 'ks', 'cs', 'kt', 'ct') else name
    return float(getattr(params, field))


def datasheet_problems(params: VehicleParams) -> list[str]:
    """
    Return what makes a drawn vehicle physically unsound (``[]`` when it is sane).

    Every parameter of its layout positive and finite (tire damping may be 0), its linear
    model stable (every eigenvalue in the left half plane), its undamped modes within
    :data:`DATASHEET_MODE_HZ` and its static deflections at most :data:`DATASHEET_MAX_SAG`.
    """
    from ride7dof_ros.core.model import RideModel

    problems = []
    for name in params.layout_spec.parameters:
        value = parameter_value(params, name)
        if not math.isfinite(value) or value < 0.0 or (value == 0.0 and name != 'ct'
                                                       and not name.startswith('ct_')):
            problems.append(f'{name} = {value!r} is not positive')
    if problems:
        return problems
    model = RideModel(params)
    worst = float(np.max(np.linalg.eigvals(model.a).real))
    if not worst < 0.0:
        problems.append(f'unstable: an eigenvalue has real part {worst:.3g} >= 0')
    low, high = DATASHEET_MODE_HZ
    for f in model.modes()[0]:
        if not low <= f <= high:
            problems.append(f'a mode at {f:.3g} Hz, outside {low:g}-{high:g} Hz')
    for key, values in model.static_loads().items():
        if key.endswith('_sag') and float(np.max(values)) > DATASHEET_MAX_SAG:
            problems.append(f'{key} {float(np.max(values)):.3g} m > {DATASHEET_MAX_SAG:g} m')
    return problems


def plan_datasheet(seed: int, count: int,
                   layouts: Sequence[str] = DATASHEET_LAYOUTS) -> list[str]:
    """
    Return the families of the ``count`` datasheet cases of a run, drawn from ``seed``.

    The layouts take turns in a random order per round, so every layout comes equally often
    (within one) and ``count = len(layouts)`` gives one case of each.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f'the number of cases must be a positive integer, got {count!r}')
    unknown = [layout for layout in layouts if layout not in DATASHEET_LAYOUTS]
    if unknown or not layouts:
        raise ValueError(f'datasheet layouts must be some of {", ".join(DATASHEET_LAYOUTS)}, '
                         f'got {list(layouts)!r}')
    rng = np.random.default_rng([int(seed), 3])
    out: list[str] = []
    while len(out) < count:
        out += [f'{DATASHEET_PREFIX}{layouts[int(i)]}' for i in rng.permutation(len(layouts))]
    return out[:count]


def _steps(rng: np.random.Generator, corners: Sequence[str], start: float,
           weight: float) -> list[dict[str, Any]]:
    # A force step to +F, then to -F, then back to 0, at one drawn corner.
    t = DATASHEET_RANGES['rig_tests']
    corner = str(corners[int(rng.integers(len(corners)))])
    force = round(t['force'].draw(rng) * weight, 1)
    duration = t['force_duration'].draw(rng)
    return [{'corner': corner, 'start': start, 'duration': duration, 'force': force},
            {'corner': corner, 'start': round(start + duration, 4), 'duration': duration,
             'force': -force}]


def _rig_tests(rng: np.random.Generator, nominal: VehicleParams) -> tuple[Recording, ...]:
    """
    Draw the four rig tests of a quarter or half car: base motion and actuator force steps.

    A quiet second, then the base plates move (a sweep, a bump, a slow small sine; or stand
    still) and the actuator steps its force at a drawn corner; the road is a function of time
    (``road_in_time``, the rig stands still). One of the sweep and the bump is trained on, one
    of the force steps alone and the sine: every role has force steps, base motion and both
    slow and fast content.
    """
    t = DATASHEET_RANGES['rig_tests']
    corners = nominal.corners
    weight = nominal.mass * nominal.gravity / nominal.layout_spec.n_corners
    sag = weight / float(np.mean(nominal.ks))
    roll = nominal.layout == 'half_roll'

    def rig(name: str, road: dict[str, Any], pulses: list[dict[str, Any]]) -> dict[str, Any]:
        return {'name': name, 'speed': 0.0, 'road_in_time': True, 'duration': RIG_DURATION,
                'road': road, 'actuator': pulses}

    amplitude, top = t['sweep_amplitude'].draw(rng) * sag, t['sweep_top'].draw(rng)
    sweep = rig(f'rig_sweep_{1000 * amplitude:.0f}mm_{top:.0f}hz',
                {'type': 'swept_sine', 'amplitude': round(amplitude, 5),
                 'wavelength_start': 2.0, 'wavelength_end': round(1.0 / top, 5),
                 'length': 3.0, 'start': 1.0}, _steps(rng, corners, 4.5, weight))
    height, length = t['bump_height'].draw(rng) * sag, t['bump_length'].draw(rng)
    tracks = str(rng.choice(['left', 'right', 'both'])) if roll else 'both'
    bump = rig(f'rig_bump_{1000 * height:.0f}mm_{tracks}',
               {'type': 'bump', 'height': round(height, 5), 'length': length,
                'ramp': round(min(0.02, 0.25 * length), 4), 'start': 1.0, 'tracks': tracks},
               _steps(rng, corners, 4.5, weight))
    steps = rig('rig_force_steps', {'type': 'flat'},
                _steps(rng, corners, 1.0, weight) + _steps(rng, corners, 4.5, weight))
    amplitude, frequency = t['sine_amplitude'].draw(rng) * sag, t['sine_frequency'].draw(rng)
    sine = rig(f'rig_sine_{1000 * amplitude:.1f}mm_{frequency:.2f}hz',
               {'type': 'sine', 'amplitude': round(amplitude, 5),
                'wavelength': round(1.0 / frequency, 5), 'start': 1.0,
                'antiphase': bool(roll and rng.random() < 0.5)},
               _steps(rng, corners, 4.5, weight))
    pair = [('rig_sweep', sweep), ('rig_bump', bump)]
    others = [('rig_steps', steps), ('rig_sine', sine)]
    first, second = (0, 1) if rng.random() < 0.5 else (1, 0)
    third, fourth = (0, 1) if rng.random() < 0.5 else (1, 0)
    chosen = [('train', pair[first]), ('train', others[third]),
              ('holdout', pair[second]), ('holdout', others[fourth])]
    return tuple(Recording(role, kind, spec, int(rng.integers(1, 2 ** 31)))
                 for role, (kind, spec) in chosen)


def _added_effect(rng: np.random.Generator, kind: str, real: VehicleParams) -> Truth:
    """Draw the friction or bump stop on top of a datasheet case's wrong parameters."""
    if kind == 'bump_stop':
        values = _draw_params(rng, 'bump_stop')
        return Truth('bump_stop', (_text('bump_stop', values),), names=('bump_stop',),
                     values=values)
    if real.layout == 'full':
        values = _draw_params(rng, 'strut_friction')
        return Truth('strut_friction', (_text('strut_friction', values),),
                     names=('strut_friction',), values=values)
    shares = {k: r.draw(rng) for k, r in DATASHEET_RANGES['guide_friction'].items()}
    g = real.gravity
    body_weight = real.mass * g
    wheel_weight = (real.mass / real.layout_spec.n_corners
                    + float(np.mean(real.unsprung_mass))) * g
    values = {'body': round(shares['body'] * body_weight, 3),
              'wheel': round(shares['wheel'] * wheel_weight, 3), 'width': shares['width']}
    return Truth('guide_friction', (_text('guide_friction', values),), names=('guide_friction',),
                 values=values)


def draw_datasheet_case(seed: int, index: int, layout: str, attempt: int = 0) -> Case:
    """
    Draw datasheet case ``index`` on ``layout`` from ``seed`` (``attempt`` > 0 for a redraw).

    The nominal vehicle (:meth:`VehicleParams.nominal` of the layout) is the datasheet; the
    truth has :data:`DATASHEET_COUNT` of its :func:`datasheet_pool` parameters off by
    :data:`DATASHEET_FACTOR` (times or divided by), redrawn until :func:`datasheet_problems`
    finds the vehicle sane; in :data:`INVERTED_SIGN_RATE` of the cases the actuator acts with
    the opposite sign; in :data:`ADDED_EFFECT_RATES` friction or a bump stop on top. The
    tests carry actuator force commands: rig tests (:func:`_rig_tests`) for a quarter or half
    car, the road tests of the other families with force pulses for the full car. Pure: the
    same arguments give the same case.
    """
    if layout not in DATASHEET_LAYOUTS:
        raise ValueError(f'unknown datasheet layout {layout!r}; known: '
                         f'{", ".join(DATASHEET_LAYOUTS)}')
    rng = np.random.default_rng([int(seed), 2, int(index), int(attempt),
                                 DATASHEET_LAYOUTS.index(layout)])
    nominal = VehicleParams.nominal(layout)
    pool = datasheet_pool(nominal)
    low, high = DATASHEET_COUNT[0], min(DATASHEET_COUNT[1], len(pool))
    for _ in range(DATASHEET_TRIES):
        count = int(rng.integers(low, high + 1))
        chosen = [pool[int(i)] for i in np.sort(rng.choice(len(pool), size=count,
                                                           replace=False))]
        values = {}
        for name in chosen:
            factor = DATASHEET_FACTOR.draw(rng)
            factor = factor if rng.random() < 0.5 else 1.0 / factor
            values[name] = float(f'{parameter_value(nominal, name) * factor:.6g}')
        real = nominal.with_changes(**values)
        if not datasheet_problems(real):
            break
    else:
        raise RuntimeError(f'datasheet case {index} on {layout}: no sane vehicle in '
                           f'{DATASHEET_TRIES} draws')
    truths = [Truth(f'parameter:{name}', (f'parameter:{name}={value!r}',),
                    names=(f'parameter:{name}',),
                    values={name: value, 'nominal': parameter_value(nominal, name),
                            'factor': value / parameter_value(nominal, name)})
              for name, value in values.items()]
    if rng.random() < INVERTED_SIGN_RATE:
        gain = -RANGES['actuator_gain']['gain'].draw(rng)
        truths.append(Truth('actuator_gain', (f'actuator_gain:gain={gain!r}',),
                            names=('actuator_gain',), values={'gain': gain}))
    u = rng.random()
    added = 'friction' if u < ADDED_EFFECT_RATES['friction'] else (
        'bump_stop' if u < ADDED_EFFECT_RATES['friction'] + ADDED_EFFECT_RATES['bump_stop']
        else None)
    if added is not None:
        truths.append(_added_effect(rng, added, real))
    tests = (_draw_tests(rng, False, actuated=True) if layout == 'full'
             else _rig_tests(rng, nominal))
    return Case(index, f'{DATASHEET_PREFIX}{layout}', 'datasheet', tuple(truths), tests,
                draws=attempt + 1, layout=layout)


def _cal_value(calibration: Mapping[str, Any], keys: Sequence[str]) -> float | None:
    for key in keys:
        entry = calibration.get(key)
        value = _number(entry, 'value') if isinstance(entry, Mapping) else None
        if value is not None:
            return value
    return None


def fitted_value(report: Mapping[str, Any], name: str,
                 nominal: VehicleParams) -> tuple[float, str]:
    """
    Return the value of a parameter in the diagnosed model, and where it was read.

    From ``calibration.params`` (``name``, or the mean of ``name_front`` and ``name_rear``),
    else from ``effect_params['parameter:<name>']`` (its value, given the nominal masses
    under a scale ambiguity, or its ``scale`` on the nominal), else the nominal value (the
    diagnosis kept it). ``actuator_gain`` reads ``gain``; its nominal is 1.
    """
    calibration = (report.get('calibration') or {}).get('params') or {}
    if not isinstance(calibration, Mapping):
        calibration = {}
    if name == 'actuator_gain':
        value = _cal_value(calibration, ('actuator_gain', 'gain', 'actuator_gain.gain'))
        if value is not None:
            return value, 'calibration'
        params = (report.get('effect_params') or {}).get('actuator_gain') or {}
        value = _number(params, 'gain') if isinstance(params, Mapping) else None
        return (value, 'effect_params') if value is not None else (1.0, 'nominal')
    value = _cal_value(calibration, (name, f'parameter:{name}'))
    if value is None and name in ('mu', 'ks', 'cs', 'kt', 'ct'):
        axles = [_cal_value(calibration, (f'{name}_{axle}',)) for axle in ('front', 'rear')]
        axles = [v for v in axles if v is not None]
        value = sum(axles) / len(axles) if axles else None
    if value is not None:
        return value, 'calibration'
    found = _fitted_params(report, f'parameter:{name}', ranking=False)
    if found is not None:
        source, params = found
        value = _number(params, name)
        if value is None and name in ('mu', 'ks', 'cs', 'kt', 'ct'):
            value = _number(params, f'{name}_front')
        scale = _number(params, 'scale')
        if value is None and scale is not None:
            value = scale * parameter_value(nominal, name)
        if value is not None:
            return value, source
    return parameter_value(nominal, name), 'nominal'


#: Parameters whose unit scales with the masses (the rest, lengths, are compared as they are).
MASS_SCALED = ('mass', 'ixx', 'iyy', 'mu', 'ks', 'cs', 'kt', 'ct', 'actuator_gain')


def datasheet_fits(case: Case, report: Mapping[str, Any]) -> list[dict[str, Any]]:
    """
    Return the diagnosed against the true value of every parameter a datasheet can get wrong.

    Every parameter of the layout's :func:`datasheet_pool` (those the truth changed and those
    it kept), the actuator gain, and any other parameter of the layout the report fitted
    (``calibration.params`` or a ``parameter:<name>`` of the verdict: an inertia, the CG; its
    truth is the nominal), each as a ratio to the sprung mass (the scale the recordings
    determine when no force is known): ``error = (fitted / fitted mass) / (true / true mass) -
    1``, the true sprung mass being the nominal one; a length (``l_f``) as it is. ``wrong``
    marks the parameters the truth changed.
    """
    nominal = VehicleParams.nominal(case.layout)
    true = {name: parameter_value(nominal, name) for name in datasheet_pool(nominal)}
    true['actuator_gain'] = 1.0
    calibration = (report.get('calibration') or {}).get('params') or {}
    named = [str(v).split(':', 1)[1] for v in report.get('verdict') or []
             if str(v).startswith('parameter:')]
    for name in list(calibration if isinstance(calibration, Mapping) else ()) + named:
        if name not in true and name != 'mass' and name in nominal.layout_spec.parameters:
            true[name] = parameter_value(nominal, name)
    wrong = set()
    for truth in case.truths:
        if truth.label.startswith('parameter:'):
            name = truth.label.split(':', 1)[1]
            true[name] = truth.values[name]
            wrong.add(name)
        elif truth.label == 'actuator_gain':
            true['actuator_gain'] = truth.values['gain']
            wrong.add('actuator_gain')
    mass, mass_source = fitted_value(report, 'mass', nominal)
    scale = mass / nominal.mass
    out = []
    for name, value in true.items():
        fitted, source = fitted_value(report, name, nominal)
        base = name.split('_')[0] if name != 'actuator_gain' else name
        ratio = fitted / scale if base in MASS_SCALED and scale > 0.0 else fitted
        out.append({'parameter': name, 'true': value,
                    'nominal': 1.0 if name == 'actuator_gain' else parameter_value(nominal,
                                                                                   name),
                    'fitted': fitted, 'source': source, 'mass_scale': scale,
                    'mass_source': mass_source, 'wrong': name in wrong,
                    'error': ratio / value - 1.0 if value else None})
    return out


def holdout_noise_ratio(report: Mapping[str, Any]) -> dict[str, Any]:
    """
    Return the held-out error of the diagnosed model against the noise floor.

    From ``errors.holdout`` of the report: with the energies (``energy_after``,
    ``energy_before`` and ``noise_energy``, as ``report.json`` gives them) ``pooled`` is
    ``sqrt(sum energy_after / sum noise_energy)`` over the holdout recordings, the RMS error
    over the RMS noise in the same normalisation; else from ``nrmse_after`` and
    ``noise_nrmse``, ``sqrt(sum nrmse_after^2 / sum noise_nrmse^2)``. ``worst`` is the largest
    per-recording ratio, ``before`` the pooled ratio of the nominal model, ``basis`` which keys
    were read; None where the report lacks them.
    """
    rows = [r for r in (report.get('errors') or {}).get('holdout') or []
            if isinstance(r, Mapping)]
    none = {'pooled': None, 'worst': None, 'before': None, 'basis': None}
    if not rows:
        return none
    if all(_number(r, 'noise_energy') is not None for r in rows):
        basis = 'energy'
        noise = [_number(r, 'noise_energy') for r in rows]
        after = [_number(r, 'energy_after') for r in rows]
        before = [_number(r, 'energy_before') for r in rows]
    else:
        basis = 'nrmse'

        def squared(key: str) -> list[float | None]:
            values = [_number(r, key) for r in rows]
            return [None if v is None else v * v for v in values]

        noise, after, before = (squared('noise_nrmse'), squared('nrmse_after'),
                                squared('nrmse_before'))
    if None in noise or any(n <= 0.0 for n in noise):
        return none
    floor = sum(noise)

    def pooled(values: list[float | None]) -> float | None:
        return None if None in values else math.sqrt(sum(values) / floor)

    return {'pooled': pooled(after), 'before': pooled(before), 'basis': basis,
            'worst': None if None in after else max(math.sqrt(a / n)
                                                    for a, n in zip(after, noise))}


def score_datasheet(case: Case, report: Mapping[str, Any],
                    also: Sequence[str] = ()) -> dict[str, Any]:
    """
    Score a diagnosis report of a datasheet case: names, fitted values, held-out error.

    Besides :func:`score` (``exact``: the verdict's names are the truth's, every wrong
    parameter, ``actuator_gain`` when the sign is inverted and the added effect; ``also`` as
    there), ``missing`` (truth names the verdict lacks), ``fits`` (:func:`datasheet_fits`),
    ``fits_ok`` (every fit within :data:`DATASHEET_TOLERANCE`), ``worst_fit`` (the largest
    ``|error|``), ``holdout_noise`` (:func:`holdout_noise_ratio`) and ``holdout_ok`` (its
    pooled ratio at most :data:`DATASHEET_NOISE_RATIO`).
    """
    out = score(case, report, also, with_magnitudes=False)
    names = [t.names[0] for t in case.truths]
    out['missing'] = [n for n in names if n not in out['verdict']]
    fits = datasheet_fits(case, report)
    errors = [abs(f['error']) for f in fits if f['error'] is not None]
    ratio = holdout_noise_ratio(report)
    fits_ok = len(errors) == len(fits) and all(e <= DATASHEET_TOLERANCE for e in errors)
    out.update(fits=fits, worst_fit=max(errors) if errors else None, fits_ok=fits_ok,
               holdout_noise=ratio,
               holdout_ok=ratio['pooled'] is not None
               and ratio['pooled'] <= DATASHEET_NOISE_RATIO)
    return out


__all__ = ['ADDED_EFFECT_RATES', 'Case', 'DATASHEET_COUNT', 'DATASHEET_EXACT', 'DATASHEET_FACTOR',
           'DATASHEET_LAYOUTS', 'DATASHEET_MAX_SAG', 'DATASHEET_MODE_HZ', 'DATASHEET_NOISE_RATIO',
           'DATASHEET_POOL', 'DATASHEET_PREFIX', 'DATASHEET_RANGES', 'DATASHEET_TOLERANCE',
           'DATASHEET_TRIES', 'EXCLUSIVE', 'FILL_SHARES', 'GROUPS', 'INTERFACE_EFFECTS',
           'INVERTED_SIGN_RATE', 'MAGNITUDE_FIELDS', 'MASS_SCALED', 'NAMED_PAIRS', 'NOMINAL',
           'N_RECORDINGS', 'N_TRAIN', 'PARAMETER_FIELDS', 'RANGES', 'REDRAWS', 'RIG_DURATION',
           'RIG_ONLY', 'Range', 'Recording', 'Truth', 'UNRANGED', 'VISIBLE', 'WEIGHTS',
           'coloured_noise', 'datasheet_families', 'datasheet_fits', 'datasheet_pool',
           'datasheet_problems', 'draw_case', 'draw_datasheet_case', 'draw_visible_case',
           'families', 'fitted_fields', 'fitted_value', 'holdout_noise_ratio', 'is_visible',
           'magnitudes', 'parameter_value', 'payload_params', 'plan', 'plan_datasheet', 'score',
           'score_datasheet']
