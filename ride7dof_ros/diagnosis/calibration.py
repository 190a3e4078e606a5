# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Calibration: the joint re-identification of the linear model, before any effect is named.

A datasheet is often off in several ratings at once (springs several times stiffer, a damper
several times stronger, an actuator wired with the opposite sign). No single effect added to
such a nominal explains the recordings, so a search that adds one effect at a time from the
nominal stops at the bounds of its families. This stage fits every linear rating of the layout
together instead, then names the ones that are off; the effect search runs on top of the
calibrated model (:func:`ride7dof_ros.diagnosis.pipeline.diagnose`).

Method (the constants are this module's):

1. Free parameters: every rating of the layout (:data:`CALIBRATED`: the unsprung mass and the
   inertias, springs, dampers, tire rates, the tire damping where the nominal has one, the CG
   position where the layout has two axles) and, when the recordings carry actuator force
   commands, the actuator gain with its sign. The sprung mass is the scale reference
   (``normalisation: nominal_masses``): with the gain free no force is known, and scaling every
   mass, stiffness, damping and the gain together changes nothing the sensors see, so every
   fitted value is a ratio to the weighed sprung mass, stated in absolute units under that
   normalisation.
2. Search: ``log(value / nominal)`` within a decade either way (:data:`DECADES`, a documented
   hard limit: a spring or a mass ten times off is a wrong part, not a calibration), two for
   a damper (:data:`DAMPER_DECADES`: adjustable, and rarely measured), the CG share and
   the gain linearly; a weak prior towards the datasheet, as weak as the identifiability test's
   visibility (crossing the whole search range costs ``ident_ratio`` times the train noise
   energy), keeps directions the recordings do not see at the datasheet value. Bounded least
   squares on the train recordings from the datasheet with either sign of the gain and from
   :data:`STARTS` quasi-random points of the prior's central region, the :data:`REFINED` of
   lowest train energy refined; the best end point wins.
3. Uncertainty: the cluster-robust (sandwich) covariance of the estimate over the 0.25 s blocks
   of the train recordings: ``B^-1 (sum_b g_b g_b^T) B^-1`` with ``B = J^T J`` (plus the prior)
   and ``g_b`` block ``b``'s share of the gradient. It needs no noise model and holds for
   residuals correlated within a block and for model error (what is left for the effects).
   A parameter whose 1-sigma exceeds :data:`~ride7dof_ros.diagnosis.selection.UNDETERMINED` is
   reported as undetermined.
4. Which ratings are off: a Wald test of each against its rating, one-sided at
   :data:`~ride7dof_ros.diagnosis.selection.ALPHA`, and beyond the tolerance a rated value is
   known to (:data:`~ride7dof_ros.diagnosis.selection.NOMINAL_TOLERANCE`). The model keeps
   every rating the recordings determine (and every one that is off, but one at a hard limit
   of the search the recordings do not determine: an estimate at a bound is not an interior
   optimum, and its sandwich says nothing) at its re-fitted value, the undetermined rest at
   the datasheet; the verdict names only those off after the re-fit
   (a spring 4 % soft is in the model, not an error of its rating).
5. Whether that many parameters are warranted, on recordings the fit never saw: the reduced
   model is one more candidate of the selection and passes its one acceptance rule: the share
   of the holdout excess energy it removes (the block-bootstrap gain of
   :class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis`, a held-out likelihood ratio for
   Gaussian residuals) must exceed ``min_gain`` with its 5 % bound above ``min_gain_lo``. Many
   ratings moved a little to mop up an effect outside the catalogue remove little of it and are
   refused. A named rating at the hard limit is never accepted: the calibration is then refused
   and the report says which rating bound.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import scipy.optimize
import scipy.stats

from ride7dof_ros.core.sensors import SensorLayout
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis.candidates import LAYOUT_PARAMETERS, UNITS, build, rating
from ride7dof_ros.diagnosis.plant import PlantConfig
from ride7dof_ros.diagnosis.selection import (ALPHA, NOMINAL_TOLERANCE, UNDETERMINED, Fit,
                                              GapDiagnosis)
from ride7dof_ros.errors import DiagnosisError

#: Ratings re-identified per layout: the layout's ``parameter:<name>`` names but the sprung
#: mass (the scale reference) and a tire damping the nominal lacks (``tire_damping`` is then
#: an effect of its own).
CALIBRATED = {layout: tuple(n for n in names if n != 'mass')
              for layout, names in LAYOUT_PARAMETERS.items()}
#: The hard limit of the search: a decade either way of the datasheet value.
DECADES = 1.0
#: The hard limit of a damping rating: two decades (dampers are adjustable, their rating is
#: rarely measured, and a rig's "damped" setting may be one of several).
DAMPER_DECADES = 2.0
#: The damping ratings.
DAMPERS = ('cs', 'cs_front', 'cs_rear', 'ct')
#: A tire damping the datasheet gives as 0 is searched from 0 up to this many times the
#: critical damping of the wheel on its tire (log-spaced above :data:`ZERO_OFFSET` of that top).
ZERO_TOP = 2.0
#: Where the log spacing of a range from zero starts, a share of its top (as the candidates').
ZERO_OFFSET = 0.02
#: Search range of the actuator gain (the ``actuator_gain`` family's).
GAIN_RANGE = (-3.0, 3.0)
#: Search range of the CG position, as a share of the wheelbase.
CG_RANGE = (0.2, 0.8)
#: Quasi-random starts besides the datasheet, within a factor of :data:`START_FACTOR`.
STARTS = 6
#: Starts refined by least squares: those of lowest train energy.
REFINED = 3
#: The central region of the starts: a factor either way of the datasheet value.
START_FACTOR = 3.0
#: Function evaluations of one least-squares refinement, per free parameter.
NFEV_PER_PARAM = 12
#: A fitted value within this share of the search's unit range of a hard limit is at it.
AT_LIMIT = 2e-3


@dataclasses.dataclass(frozen=True)
class CalibratedParameter:
    """
    One rating re-identified.

    Attributes
    ----------
    name : str
        ``parameter:<name>``'s name (``ks``, ``kt_front`` ...) or ``actuator_gain``.
    value : float
        Fitted value, SI units (absolute under the stated normalisation).
    nominal : float
        The datasheet value.
    sigma : float
        1-sigma uncertainty of ``value`` (SI units), cluster-robust.
    unit : str
        SI unit.
    off : bool
        Whether the rating is off: beyond its tolerance and its uncertainty.
    at_limit : bool
        Whether the full fit ended at the hard limit of the search.
    determined : bool
        Whether the recordings determine it (relative 1-sigma at most ``UNDETERMINED``).
    """

    name: str
    value: float
    nominal: float
    sigma: float
    unit: str
    off: bool
    at_limit: bool
    determined: bool

    @property
    def verdict_name(self) -> str:
        """The name in a verdict: ``parameter:<name>``, ``actuator_gain`` or ``tire_damping``."""
        return _name(self.name, self.nominal)

    def to_dict(self) -> dict[str, Any]:
        """Return the ``calibration.params`` entry of ``report.json``."""
        return {'value': self.value, 'nominal': self.nominal, 'sigma': self.sigma,
                'unit': self.unit, 'off': self.off, 'at_limit': self.at_limit,
                'determined': self.determined}


@dataclasses.dataclass(frozen=True)
class CalibrationResult:
    """
    The joint re-identification of the linear model (``calibration`` in ``report.json``).

    Attributes
    ----------
    params : tuple of CalibratedParameter
        Every free rating of the full fit, with its value in the reduced model when it is off.
    vehicle : VehicleParams
        The calibrated vehicle (the ratings that are off at their fitted values).
    actuator_gain : float
        The calibrated actuator gain (1 when it is not off or not fitted).
    normalisation : str
        ``nominal_masses``: the sprung mass is the scale reference.
    undetermined : tuple of str
        Ratings the recordings do not determine.
    named : tuple of str
        The verdict names of the ratings that are off, largest error first.
    warranted : bool
        Whether the calibrated model is kept (step 5 of the module notes).
    criterion : mapping
        How that was decided: ``name``, ``holdout_gain``, ``holdout_gain_lo``, ``at_limit``,
        ``train_energy_nominal``, ``train_energy_full``, ``train_energy_reduced``,
        ``noise_energy``, ``free``, ``starts``.
    reason : str
        The step's sentence.
    seconds : float
        Time the calibration took (s).
    """

    params: tuple[CalibratedParameter, ...]
    vehicle: VehicleParams
    actuator_gain: float
    normalisation: str
    undetermined: tuple[str, ...]
    named: tuple[str, ...]
    warranted: bool
    criterion: Mapping[str, Any]
    reason: str
    seconds: float

    @property
    def config(self) -> PlantConfig:
        """The calibrated model as a plant configuration (no effect)."""
        return PlantConfig(params=self.vehicle, actuator_gain=self.actuator_gain)

    def to_dict(self) -> dict[str, Any]:
        """Return the ``calibration`` key of ``report.json`` (INTERFACE.md)."""
        return {'params': {p.name: p.to_dict() for p in self.params},
                'undetermined': list(self.undetermined), 'named': list(self.named),
                'warranted': self.warranted, 'normalisation': self.normalisation,
                'criterion': dict(self.criterion), 'reason': self.reason,
                'seconds': self.seconds}


@dataclasses.dataclass(frozen=True)
class _Space:
    """The search space: free names, how each maps from the unit cube, the datasheet point."""

    names: tuple[str, ...]
    nominal: tuple[float, ...]
    kinds: tuple[str, ...]   # 'log', 'log0' (from a zero rating), 'share' or 'gain'
    wheelbase: float
    tops: tuple[float, ...] = ()   # per name, the top of a 'log0' range (else 0)

    def bounds(self, i: int) -> tuple[float, float]:
        if self.kinds[i] == 'log':
            decades = DAMPER_DECADES if self.names[i] in DAMPERS else DECADES
            return -decades * math.log(10.0), decades * math.log(10.0)
        if self.kinds[i] == 'log0':
            return 0.0, math.log(1.0 / ZERO_OFFSET + 1.0)
        if self.kinds[i] == 'share':
            return CG_RANGE
        return GAIN_RANGE

    def to_unit(self, values: Sequence[float]) -> np.ndarray:
        out = []
        for i, v in enumerate(values):
            lo, hi = self.bounds(i)
            if self.kinds[i] == 'log':
                x = math.log(v / self.nominal[i])
            elif self.kinds[i] == 'log0':
                x = math.log(max(v, 0.0) / (ZERO_OFFSET * self.tops[i]) + 1.0)
            elif self.kinds[i] == 'share':
                x = v / self.wheelbase
            else:
                x = v
            out.append((x - lo) / (hi - lo))
        return np.clip(np.array(out), 0.0, 1.0)

    def from_unit(self, unit: Sequence[float]) -> np.ndarray:
        out = []
        for i, u in enumerate(unit):
            lo, hi = self.bounds(i)
            x = lo + (hi - lo) * float(u)
            if self.kinds[i] == 'log':
                out.append(self.nominal[i] * math.exp(x))
            elif self.kinds[i] == 'log0':
                out.append(ZERO_OFFSET * self.tops[i] * (math.exp(x) - 1.0))
            elif self.kinds[i] == 'share':
                out.append(x * self.wheelbase)
            else:
                out.append(x)
        return np.array(out)

    def jacobian_scale(self, values: Sequence[float]) -> np.ndarray:
        """Return d value / d unit at ``values`` (to map covariances to SI units)."""
        out = []
        for i, v in enumerate(values):
            lo, hi = self.bounds(i)
            if self.kinds[i] == 'log':
                out.append(float(v) * (hi - lo))
            elif self.kinds[i] == 'log0':
                out.append((float(v) + ZERO_OFFSET * self.tops[i]) * (hi - lo))
            elif self.kinds[i] == 'share':
                out.append(self.wheelbase * (hi - lo))
            else:
                out.append(hi - lo)
        return np.array(out)

    def config(self, base: PlantConfig, values: Sequence[float]) -> PlantConfig:
        changes = {n: float(v) for n, v in zip(self.names, values) if n != 'actuator_gain'}
        params = base.params.with_changes(**changes) if changes else base.params
        gain = (float(values[self.names.index('actuator_gain')])
                if 'actuator_gain' in self.names else base.actuator_gain)
        return base.replace(params=params, actuator_gain=gain)


def free_parameters(params: VehicleParams, forces: bool) -> _Space:
    """Return the search space of a calibration (step 1 of the module notes)."""
    names, nominal, kinds, tops = [], [], [], []
    for name in CALIBRATED[params.layout]:
        value = rating(params, name)
        names.append(name)
        nominal.append(value)
        top = 0.0
        if name == 'ct' and value <= 0.0:
            kind = 'log0'
            # Twice the critical damping of the wheel on its tire: the wheel then follows the
            # body as if glued to it; nothing a tire (or a rig's pad) does lies beyond.
            kt, mu = rating(params, 'kt'), rating(params, 'mu')
            top = ZERO_TOP * 2.0 * math.sqrt(kt * mu)
        else:
            kind = 'share' if name == 'l_f' else 'log'
        kinds.append(kind)
        tops.append(top)
    if forces:
        names.append('actuator_gain')
        nominal.append(1.0)
        kinds.append('gain')
        tops.append(0.0)
    return _Space(tuple(names), tuple(nominal), tuple(kinds), params.wheelbase, tuple(tops))


def has_forces(traces: Sequence[Trace]) -> bool:
    """Return whether any recording carries a non-zero actuator force command."""
    for trace in traces:
        forces = np.nan_to_num(np.asarray(trace.forces, dtype=float))
        if forces.size and float(np.max(np.abs(forces))) > 0.0:
            return True
    return False


class Calibration:
    """
    Re-identify the linear model jointly (module notes); ``fit`` returns ``self``.

    Parameters
    ----------
    params : VehicleParams
        The datasheet vehicle.
    layout : SensorLayout, optional
        Nominal sensor positions.
    effects : sequence of Fit, optional
        Effect families fitted jointly with the ratings, from their values (the search from
        the datasheet's first round): a rig whose friction a viscous damper cannot stand for
        is calibrated with the friction in (module notes, step 6). Only the ratings are
        reported; the effect search on top of them names the effects.
    start : sequence of float, optional
        Rating values (the free names' order) to start from besides the datasheet.
    seed : int
        Seed of the starts and the bootstrap.
    ident_ratio : float
        Weight of the prior (as :class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis`).
    progress : callable, optional
        ``progress(message, fraction)``.

    Attributes
    ----------
    result_ : CalibrationResult
        What the calibration found.
    """

    def __init__(self, params: VehicleParams, layout: SensorLayout | None = None, *,
                 effects: Sequence[Fit] = (), start: Sequence[float] | None = None,
                 seed: int = 0, ident_ratio: float = 0.05,
                 progress: Callable[[str, float], None] | None = None) -> None:
        self.params = params
        self.layout = layout if layout is not None else SensorLayout()
        self.effects = tuple(effects)
        self.start = None if start is None else tuple(float(v) for v in start)
        self.seed = seed
        self.ident_ratio = ident_ratio
        self.progress = progress

    def _say(self, message: str, fraction: float) -> None:
        if self.progress is not None:
            self.progress(message, fraction)

    def fit(self, train: Sequence[Trace], holdout: Sequence[Trace]) -> Calibration:
        """
        Calibrate on ``train``, decide on ``holdout``; return ``self``.

        Raises
        ------
        DiagnosisError
            Without at least one train and one holdout recording.
        """
        t0 = _time.perf_counter()
        engine = GapDiagnosis(self.params, self.layout, seed=self.seed, n_jobs=1,
                              ident_ratio=self.ident_ratio)
        state = engine._prepare(train, holdout)
        space = free_parameters(self.params, has_forces(list(train) + list(holdout)))
        if not space.names:
            raise DiagnosisError(f'layout {self.params.layout} has no rating to calibrate')
        problem = _Problem(space, self.effects, engine.nominal_config,
                           engine._train_vector(state.train),
                           math.sqrt(self.ident_ratio * float(
                               sum(rec.noise_energy for rec in state.train))))
        label = ('the linear model' if not self.effects else
                 'the linear model with ' + ', '.join(f.candidate.name for f in self.effects))
        self._say(f'calibrating {label}', 0.0)
        starts = problem.starts(self.seed, self.start)
        costs = [problem.cost(u) for u in starts]
        chosen = [starts[i] for i in np.argsort(costs, kind='stable')[:REFINED]]
        best = None
        for k, start in enumerate(chosen):
            sol = _least_squares(problem.residuals, start, problem.size)
            if best is None or sol.cost < best.cost:
                best = sol
            self._say(f'calibrating {label} (start {k + 1} of {len(chosen)})',
                      0.8 * (k + 1) / len(chosen))
        unit = np.clip(best.x, 0.0, 1.0)
        n_r = len(space.names)
        cov = _sandwich(problem.residuals, unit, state.train)
        params = _ratings(space, unit[:n_r], cov[:n_r, :n_r])
        # The model: the ratings the recordings determine and those that are off (and the
        # effects) re-fitted together, the undetermined rest at the datasheet. The verdict
        # names those still off after the re-fit: beyond their tolerance and uncertainty.
        # An estimate at a hard limit of the search has no valid sandwich (it is not an
        # interior optimum): undetermined there, it says nothing and stays at the datasheet.
        kept = [i for i, p in enumerate(params)
                if p.determined or (p.off and not p.at_limit)]
        free = np.array(kept + list(range(n_r, problem.size)), dtype=int)
        reduced = problem.neutral.copy()
        reduced[n_r:] = unit[n_r:]
        cost_reduced = problem.cost(reduced)
        if free.size:
            sol = _least_squares(lambda u: problem.residuals(u, free), unit[free], free.size)
            reduced[free] = np.clip(sol.x, 0.0, 1.0)
            cost_reduced = 2.0 * float(sol.cost)
        values = space.from_unit(reduced[:n_r])
        z_crit = float(scipy.stats.norm.ppf(1.0 - ALPHA))
        params = [_refitted(space, i, p, float(values[i]), z_crit) if i in kept
                  else dataclasses.replace(p, value=p.nominal, off=False)
                  for i, p in enumerate(params)]
        off = [i for i, p in enumerate(params) if p.off]
        self._say('scoring the calibrated model on the holdout recordings', 0.9)
        gain, lo = _holdout_gain(engine, state, problem.config(reduced), self.seed)
        limit = [p.name for p in params if p.off and p.at_limit]
        warranted = bool(off and gain > engine.min_gain and lo > engine.min_gain_lo
                         and not limit)
        ranked = sorted(off, key=lambda i: -_size(space, i, params[i].value))
        named = tuple(params[i].verdict_name for i in ranked)
        undetermined = tuple(p.name for p in params if not p.determined)
        ratings = space.config(problem.base, values)
        criterion = {'name': 'holdout_gain', 'holdout_gain': gain, 'holdout_gain_lo': lo,
                     'at_limit': limit, 'wald_alpha': ALPHA, 'tolerance': NOMINAL_TOLERANCE,
                     'train_energy_nominal': problem.cost(problem.neutral),
                     'train_energy_full': 2.0 * float(best.cost),
                     'train_energy_reduced': cost_reduced,
                     'noise_energy': float(sum(rec.noise_energy for rec in state.train)),
                     'free': list(space.names), 'starts': len(starts),
                     'with_effects': problem.describe(reduced)}
        self.result_ = CalibrationResult(
            params=tuple(params), vehicle=ratings.params,
            actuator_gain=float(ratings.actuator_gain), normalisation='nominal_masses',
            undetermined=undetermined, named=named if warranted else (), warranted=warranted,
            criterion=criterion,
            reason=_reason(params, named, gain, lo, limit, undetermined, warranted,
                           problem.describe(reduced)),
            seconds=_time.perf_counter() - t0)
        self._say('calibrated', 1.0)
        return self


class _Problem:
    """The least-squares problem of a calibration: ratings, then any effects, in a unit cube."""

    def __init__(self, space: _Space, effects: Sequence[Fit], base: PlantConfig, vector,
                 prior: float) -> None:
        self.space, self.effects, self.base, self.vector, self.prior = (
            space, tuple(effects), base, vector, prior)
        sizes = [len(space.names)] + [len(f.candidate.names) for f in self.effects]
        self.edges = np.cumsum([0] + sizes)
        self.size = int(self.edges[-1])
        self.neutral = np.concatenate(
            [space.to_unit(space.nominal)]
            + [f.candidate.to_unit(f.candidate.neutral) for f in self.effects])
        self.effect_start = np.concatenate(
            [np.zeros(0)] + [f.candidate.to_unit(f.values) for f in self.effects])

    def config(self, unit: np.ndarray) -> PlantConfig:
        """Return the model at a point of the unit cube (ratings, then the effects)."""
        e = self.edges
        config = self.space.config(self.base, self.space.from_unit(unit[:e[1]]))
        for k, fit in enumerate(self.effects):
            config = build(fit.candidate, config, fit.candidate.from_unit(unit[e[k + 1]:e[k + 2]]),
                           fit.choice)
        return config

    def residuals(self, unit, mask=None) -> np.ndarray:
        """Return the weighted train residuals and the prior's rows (``mask``: the free ones)."""
        full = np.asarray(unit, dtype=float)
        if mask is not None:
            full = self.neutral.copy()
            full[mask] = unit
        rows = slice(None) if mask is None else mask
        return np.concatenate([self.vector(self.config(full)),
                               self.prior * (full - self.neutral)[rows]])

    def cost(self, unit) -> float:
        """Return the train cost (with the prior) at a full point of the unit cube."""
        return float(np.sum(self.residuals(unit) ** 2))

    def starts(self, seed: int, start: Sequence[float] | None) -> list[np.ndarray]:
        """
        Return the starts, each with the effects' values.

        Those of :func:`_starts` (and ``start``); with effects ``start`` and the datasheet.
        """
        if self.effects and start is not None:
            # The linear calibration's ratings and the datasheet, each with the effects.
            ratings = [self.space.to_unit(start), self.neutral[:self.edges[1]]]
        else:
            ratings = _starts(self.space, seed)
            if start is not None:
                ratings.insert(0, self.space.to_unit(start))
        return [np.concatenate([r, self.effect_start]) for r in ratings]

    def describe(self, unit: np.ndarray) -> dict[str, dict[str, float]]:
        """Return the effects' fitted values at a point (``{effect: {name: value}}``)."""
        e = self.edges
        return {f.candidate.name: {n: float(v) for n, v in zip(
            f.candidate.names, f.candidate.from_unit(unit[e[k + 1]:e[k + 2]]))}
            for k, f in enumerate(self.effects)}


def _ratings(space: _Space, unit: np.ndarray, cov: np.ndarray) -> list[CalibratedParameter]:
    """Return every rating of the full fit with its uncertainty and whether it is off."""
    values = space.from_unit(unit)
    sigma = np.sqrt(np.maximum(np.diag(cov), 0.0)) * space.jacobian_scale(values)
    z_crit = float(scipy.stats.norm.ppf(1.0 - ALPHA))
    out = []
    for i, name in enumerate(space.names):
        nominal, value, kind = space.nominal[i], float(values[i]), space.kinds[i]
        at_limit = (unit[i] < AT_LIMIT and kind != 'log0') or unit[i] > 1.0 - AT_LIMIT
        if name == 'actuator_gain':
            relative = sigma[i]
        elif kind == 'log0':
            # A rating of zero is off when the damping exceeds where its log spacing starts.
            relative = sigma[i] / max(value, ZERO_OFFSET * space.tops[i])
        else:
            relative = sigma[i] / (nominal if kind == 'share' else max(value, 1e-300))
        out.append(CalibratedParameter(
            name, value, nominal, float(sigma[i]), UNITS.get(name, '1'),
            _is_off(space, i, value, float(sigma[i]), z_crit), bool(at_limit),
            bool(relative <= UNDETERMINED)))
    return out


def _name(name: str, nominal: float = 1.0) -> str:
    """Return a rating's verdict name; a tire damping from a datasheet zero is ``tire_damping``."""
    if name == 'actuator_gain':
        return name
    if name == 'ct' and nominal <= 0.0:
        return 'tire_damping'
    return f'parameter:{name}'


def _refitted(space: _Space, i: int, p: CalibratedParameter, value: float,
              z_crit: float) -> CalibratedParameter:
    """Return a rating at its re-fitted value, off when beyond its tolerance and sigma."""
    return dataclasses.replace(p, value=value, off=_is_off(space, i, value, p.sigma, z_crit))


def _is_off(space: _Space, i: int, value: float, sigma: float, z_crit: float) -> bool:
    """Return whether a rating is off: beyond its tolerance, and its Wald test rejects."""
    return bool(_beyond(space, i, value)
                and abs(value - space.nominal[i]) > z_crit * sigma)


def _beyond(space: _Space, i: int, value: float) -> bool:
    """Return whether a rating differs from the datasheet by more than its tolerance."""
    nominal, kind = space.nominal[i], space.kinds[i]
    if space.names[i] == 'actuator_gain':
        return abs(value - 1.0) > NOMINAL_TOLERANCE
    if kind == 'log0':
        return value > ZERO_OFFSET * space.tops[i]
    return abs(value / nominal - 1.0) > NOMINAL_TOLERANCE


def _size(space: _Space, i: int, value: float) -> float:
    """Return how far a fitted rating is from the datasheet (log ratio; a gain linearly)."""
    nominal = space.nominal[i]
    if space.kinds[i] in ('log', 'share') and value > 0.0 and nominal > 0.0:
        return abs(math.log(value / nominal))
    if space.kinds[i] == 'log0':
        return math.log(1.0 + value / (ZERO_OFFSET * space.tops[i]))
    return abs(value - nominal)


def _starts(space: _Space, seed: int) -> list[np.ndarray]:
    """Return the datasheet point (with either sign of the gain) and quasi-random points."""
    neutral = space.to_unit(space.nominal)
    starts = [neutral]
    if 'actuator_gain' in space.names:
        flipped = neutral.copy()
        i = space.names.index('actuator_gain')
        flipped[i] = space.to_unit([-1.0 if n == 'actuator_gain' else v
                                    for n, v in zip(space.names, space.nominal)])[i]
        starts.append(flipped)
    sampler = scipy.stats.qmc.Sobol(len(space.names), scramble=True, seed=seed)
    points = sampler.random(8)[:STARTS]
    span = math.log(START_FACTOR)
    for point in points:
        values = []
        for i, u in enumerate(point):
            if space.kinds[i] == 'log':
                values.append(space.nominal[i] * math.exp((2.0 * u - 1.0) * span))
            elif space.kinds[i] == 'share':
                values.append(space.nominal[i] * (0.9 + 0.2 * u))
            elif space.kinds[i] == 'log0':
                values.append(float(space.from_unit(
                    [u if k == i else 0.5 for k in range(len(point))])[i]))
            else:
                values.append(1.0 if u >= 0.5 else -1.0)
        starts.append(space.to_unit(values))
    return starts


def _least_squares(fun, start: np.ndarray, p: int):
    """Bounded least squares in the unit cube (trust region reflective, finite differences)."""
    return scipy.optimize.least_squares(
        fun, np.clip(start, 0.0, 1.0), bounds=(0.0, 1.0), diff_step=1e-4,
        max_nfev=NFEV_PER_PARAM * max(p, 1) + 10, x_scale=1.0, ftol=1e-6, xtol=1e-6,
        gtol=1e-10)


def _sandwich(residuals, unit: np.ndarray, train) -> np.ndarray:
    """
    Return the cluster-robust covariance of the estimate in the unit cube (step 3).

    Forward differences of the residual vector give the Jacobian; the train rows are grouped
    in the 0.25 s blocks of their recordings (the prior's rows belong to no block).
    """
    step = 1e-4
    r0 = residuals(unit)
    jac = np.empty((len(r0), len(unit)))
    for k in range(len(unit)):
        moved = unit.copy()
        h = step if unit[k] + step <= 1.0 else -step
        moved[k] += h
        jac[:, k] = (residuals(moved) - r0) / h
    blocks = []
    start = 0
    for rec in train:
        n, c = len(rec.y), int(rec.active.sum())
        rows = np.arange(n * c).reshape(n, c) + start
        for b in range(0, n, rec.block):
            blocks.append(rows[b:b + rec.block].ravel())
        start += n * c
    bread = jac.T @ jac
    try:
        inv = np.linalg.pinv(bread)
    except np.linalg.LinAlgError:
        return np.full((len(unit), len(unit)), np.inf)
    meat = np.zeros_like(bread)
    for rows in blocks:
        g = jac[rows].T @ r0[rows]
        meat += np.outer(g, g)
    return inv @ meat @ inv


def _holdout_gain(engine: GapDiagnosis, state, config: PlantConfig,
                  seed: int) -> tuple[float, float]:
    """
    Return the share of the holdout excess energy the calibrated model removes, and its 5 % bound.

    The block bootstrap of the selection's gain (``GapDiagnosis._bootstrap``).
    """
    ho = state.holdout
    outs = engine._outputs(config, ho)
    after = tuple(rec.sample_energy(o) for rec, o in zip(ho, outs))
    draws = engine._resamples(ho, np.random.default_rng([seed, 7]))
    gain, ci, _ = engine._bootstrap(ho, state.holdout_before, after, state.holdout_noise, draws)
    return float(gain), float(ci[0])


def _reason(params, named, gain, lo, limit, undetermined, warranted, effects) -> str:
    """Return the calibration step's sentence."""
    by_name = {p.verdict_name: p for p in params}
    if named:
        fitted = '; '.join(f'{n}: {by_name[n].value:.4g} (datasheet {by_name[n].nominal:.4g}, '
                           f'+-{by_name[n].sigma:.2g})' for n in named)
    else:
        fitted = 'no rating is off beyond its tolerance and uncertainty'
    text = f'linear model re-identified: {fitted}'
    if effects:
        text += ' (fitted jointly with ' + ', '.join(effects) + ')'
    text += f'; on the holdout recordings it removes {gain:.0%} of the excess (5 % bound {lo:.0%})'
    if undetermined:
        text += f'; undetermined: {", ".join(undetermined)}'
    if limit:
        text += (f'; refused: {", ".join(limit)} ended at the hard limit of the search (a decade '
                 f'from the datasheet, two for a damper), so the linear model does not describe '
                 f'it')
    elif not warranted:
        text += ('; not kept (no rating off, or less held-out gain than the acceptance rule of '
                 'every candidate asks)')
    return text


__all__ = ['CALIBRATED', 'DAMPERS', 'DAMPER_DECADES', 'CalibratedParameter', 'Calibration',
           'CalibrationResult', 'DECADES',
           'free_parameters', 'has_forces']
