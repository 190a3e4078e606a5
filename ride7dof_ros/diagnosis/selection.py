# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The gap estimator: fit candidate effects on train recordings, score them on holdout ones.

Method (the numbers are the :class:`GapDiagnosis` keyword defaults):

1. Every recording is compared with the nominal model replayed on its own inputs. Residuals,
   channel scales, noise floors and active channels are those of
   :mod:`ride7dof_ros.diagnosis.metrics`. A recording's *energy* ``E`` is the mean over its
   samples and active channels of the squared normalised residual ``(r_c / s_c)^2``; its
   *noise energy* ``E_n`` the mean of ``(n_c / s_c)^2``, plus what the quantisation of
   measured inputs (a rig's base encoder) moves the prediction by
   (:meth:`GapDiagnosis._input_noise`).
2. Gap beyond noise, by any of three tests. *Energy*: over all recordings the excess
   ``sum E - sum E_n`` beyond what the noise would give, against two uncertainties: the spread
   ``sum E`` has when the residual is noise (robust, from 0.25 s blocks) and the standard error
   of ``sum E_n`` itself, an estimate from short quiet windows whose coloured noise leaves few
   independent samples (Bartlett's variance of a correlated sample's variance,
   :func:`noise_energy_sd`); one-sided at :data:`GAP_ALPHA` (:meth:`GapDiagnosis._gap`).
   *Structure*, when the energy test does not show a gap: an effect confined to a few channels
   or a short event hardly moves the mean energy, but a candidate fitted on the train
   recordings removes holdout energy that noise, independent of the inputs, cannot. Every
   identifiable candidate is fitted (the first round's fits, reused) and its removed holdout
   energy is tested against its block-bootstrap spread (``z = removed / sd``; one-sided at
   :data:`GAP_ALPHA`, Bonferroni-corrected over the candidates). When one is significant the gap
   is real; the noise floor, an estimate, is then lowered where needed so that the excess holds
   at least what the significant ones remove. *Inputs*, when neither shows a gap: the
   residual's block energies rise with the excitation's, against circular shifts of one
   against the other (:meth:`GapDiagnosis._follows_inputs`, one-sided at :data:`GAP_ALPHA`):
   noise, however coloured, does not know where the bumps are, and this test does not rest on
   the noise estimate. The noise floor is then capped at the holdout energy minus what the
   structure test's most significant candidate removes. Otherwise the verdict is ``[]``.
3. Identifiability: each candidate at its ``strong`` value (and, when that is not visible, with
   one parameter at a time at a quarter, three quarters and either end of its range) is
   simulated on every recording; when no such change of the outputs has more energy than
   ``ident_ratio`` times the noise energy the recordings cannot reveal it: it is reported in
   ``unidentifiable_`` and not fitted.
4. Fit: the candidate's bounded parameters (physical ranges, searched in a unit cube,
   log-scaled where they span decades, :mod:`~ride7dof_ros.diagnosis.candidates`) minimise
   the train energy, from the best points of a coarse grid refined by
   ``scipy.optimize.least_squares`` (trust region reflective, finite differences); discrete
   choices (a filter order) are fitted one by one. A fit at the edge of its physical range
   (not at a natural limit such as zero friction) that the data hold there (moving it back
   inside raises the train energy by more than ``ident_ratio`` times the noise energy) is
   marked ``at_bound`` and never accepted: the family or its range does not describe the gap.
5. Score: the *gain* is the share of the holdout excess energy (``E - E_n`` of the current
   model) the candidate removes; its uncertainty is a 5-95 % interval from a block bootstrap
   over 0.25 s windows of the holdout recordings (resampled within each recording; the same
   resamples for every candidate of a round, so that two can be compared pair-wise).
6. Rank by gain minus ``param_penalty`` per parameter; a candidate with fewer parameters
   whose gain ties with the best (within its bootstrap interval and :data:`TIE_GAIN`) goes
   first, and so does a family nested in the best one (a mass change in a payload) when the
   best's advantage over it is not certain (parsimony). Accept the first when its bootstrap
   lower bound exceeds ``min_gain_lo``, its gain exceeds ``min_gain``, it lowers the train
   energy and it is not at a bound. Another acceptable candidate whose paired-bootstrap
   difference of gain to the accepted one has a 5 % quantile at or below 0 removes the same
   holdout error within the uncertainty: the two are an *ambiguity* (``ambiguities_``, with
   the test that would separate them); the model goes on with the best, the verdict holds
   neither. Then, with it included at its fitted values, repeat 2-6 (the energy test of
   what is left at :data:`REMAINING_ALPHA`) for the parameter errors,
   the candidates that helped with what the accepted one leaves (:data:`MIN_POOL_GAIN`), those
   that made the holdout significantly worse alone (they interact with the gap), those never
   tried, and those the recordings reveal only on top of the model so far (identifiability
   checked again: a stiffer tire lifts off), never a family nested in an accepted one (an
   inertia beside a payload, a rear damping rate beside a damper asymmetry: the accepted
   effect's re-fit moves it already); in these later rounds the effects already in are
   re-fitted jointly with the :data:`JOINT_TOP` most promising candidates (one least-squares
   over all their parameters). At the end the accepted effects are refined together once more.
7. Pairs: when in a round no single candidate is accepted (and ``max_effects`` leaves room for
   two more), two effects of like size may each explain about half of what is left, or one
   may show only once the other is in (a bump stop that a payload's sag brings into reach; a
   damped tire's lift-off where its damper would pull). Each of the most promising candidates is
   then taken as the first of a pair and every other candidate is fitted on top of it
   (:meth:`GapDiagnosis._pair`; when the best fits only at a bound, two of the families nested
   in it first); the pairs that remove the most are re-fitted jointly, and one that passes the
   acceptance rule together, each of its two significantly needed on top of the other, is
   accepted as two effects.
8. Backward: with two or more effects accepted, each is tested as a pair's two are, against
   the others re-fitted without it; one not significantly needed (a tire damping at its bound
   that stood in for part of a much stiffer tire before the tire rate came in) is dropped, the
   least needed first, until every effect left is needed (:meth:`GapDiagnosis._backward`).
   Then an accepted effect with nested families gives way to one of them that, fitted in its
   place with the others re-fitted, explains as much (the paired-bootstrap advantage of the
   larger family has a 5 % bound at or below 0): a damper asymmetry that, once an actuator
   gain is in, fits both rear ratios alike is a rear damping rate (:meth:`GapDiagnosis._reduce`).
9. A gap and no accepted candidate: ``['unexplained']``; a gap explained only by ambiguous
   candidates: ``[]`` with the ambiguities. An unexplained gap that only the energy test
   showed rests on the noise estimate alone, so it must also follow the inputs: the residual's
   block energies must rise with the excitation's, against circular shifts of one against the
   other (:meth:`GapDiagnosis._follows_inputs`, one-sided at :data:`ALPHA`); an excess spread
   evenly in time is a noise floor misestimated (a wandering bias), and the verdict is ``[]``.
   One that only the inputs test showed has no certain size: with no candidate beyond its
   rating's tolerance accepted, the verdict is ``[]`` as well.
"""

from __future__ import annotations

import dataclasses
import itertools
import multiprocessing
import os
import time as _time
from collections.abc import Callable, Sequence

import numpy as np
import scipy.optimize
import scipy.stats

from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.sensors import SensorLayout, layout_channels
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import PARAMETER_FIELDS, VehicleParams
from ride7dof_ros.diagnosis import metrics, plant
from ride7dof_ros.diagnosis.candidates import UNITS, Candidate, build, get_candidates
from ride7dof_ros.diagnosis.plant import PlantConfig
from ride7dof_ros.errors import DiagnosisError

#: Length of a bootstrap window (s).
BLOCK_SECONDS = 0.25
#: Level of the one-sided tests (the 5 % bound of every bootstrap interval).
ALPHA = 0.05
#: Level of each of the three tests for a gap (step 2), a third of ALPHA, so that together
#: they claim a gap in pure noise at most ALPHA of the time (Bonferroni); the structure test
#: divides it further by the number of candidates.
GAP_ALPHA = ALPHA / 3
#: Level of the energy test on what the accepted effects leave, once in each later round (a
#: test of its own, not one of step 2's three): the 2.5 % these rounds were measured at.
REMAINING_ALPHA = 0.025
#: The damper families whose force is not proportional to the strut speed at low speed, which
#: Coulomb strut friction can stand in for (:meth:`GapDiagnosis._friction_or_damper`).
DAMPER_NONLINEAR = ('damper_asymmetry', 'damper_digressive')
#: Bootstrap resamples.
BOOTSTRAP = 400
#: Random circular shifts of the excitation in the test that an unexplained excess follows
#: the inputs (:meth:`GapDiagnosis._follows_inputs`).
SHIFTS = 2000
#: Largest gain deficit (share of the excess) at which a simpler candidate ties with the best.
TIE_GAIN = 0.03
#: In rounds after the first, the effects already in are re-fitted jointly with this many of
#: the candidates of highest gain.
JOINT_TOP = 3
#: A parameter combination uncertain by more than this (1 sigma; relative for a log-scaled
#: parameter, else a share of its range) is not determined by the recordings: issue 12's
#: accuracy target for a fitted magnitude.
UNDETERMINED = 0.15
#: Step of the sensitivity's forward differences, in the unit cube of the search.
UNIT_STEP = 1e-3
#: How far back inside its range a parameter at a bound is moved to see whether the data hold
#: it there (share of the search's unit range).
INWARD = 0.05
#: The accuracy a rated value is known to (a weighed mass 1-2 %, a spring's rate 5-10 % by its
#: specification, an actuator's force constant 5 %). After the first effect, a parameter error
#: or actuator gain within it of the nominal is what the accepted effects' forms leave (a 2 %
#: mass change mopping up a friction law), not another difference, and is not accepted.
NOMINAL_TOLERANCE = 0.05


def relative_change(fit: Fit, params: VehicleParams) -> float | None:
    """
    Return how far a fitted parameter error, payload or actuator gain is from the nominal.

    ``|value / nominal - 1|`` for ``parameter:<name>``, ``|gain - 1|`` for the actuator gain,
    the payload's share of the nominal sprung mass (``params``) for a payload; None for other
    families.
    """
    cand = fit.candidate
    if cand.name.startswith('parameter:') and cand.neutral[0] > 0.0:
        return abs(fit.values[0] / cand.neutral[0] - 1.0)
    if cand.name == 'actuator_gain':
        return abs(fit.values[0] - 1.0)
    if cand.name == 'payload':
        return abs(fit.values[0]) / params.mass
    return None


def near_nominal(fit: Fit, params: VehicleParams) -> bool:
    """Return whether a fitted error, payload or gain is within NOMINAL_TOLERANCE of its rating."""
    change = relative_change(fit, params)
    return change is not None and change < NOMINAL_TOLERANCE


#: A candidate whose gain in a round stays below this share of what the accepted one leaves
#: (and did not make the holdout significantly worse) is not fitted again in the next round.
MIN_POOL_GAIN = 0.02
#: Most pairs of candidates fitted together when no single one explains the gap.
MAX_PAIRS = 4
#: Common factor on every mass, stiffness, damping and force of the scale-ambiguity probe.
SCALE_PROBE = 1.3
#: Vehicle fields a common scale leaves: lengths and gravity.
UNSCALED_FIELDS = ('l_f', 'track', 'wheelbase', 'gravity')
#: Units of the fitted values a common scale changes (the others are lengths, times, ratios).
SCALED_UNITS = ('kg', 'kg m^2', 'N/m', 'N s/m', 'N')


def scaled_config(config: PlantConfig, factor: float, gain: bool = False) -> PlantConfig:
    """
    Return ``config`` with every mass, inertia, stiffness, damping and force times ``factor``.

    Gravity, lengths and times stay; the actuator gain is scaled too when ``gain`` (it is then
    an unknown of the model rather than a known force reference).
    """
    p = config.params
    params = dataclasses.replace(p, **{f: getattr(p, f) * factor for f in PARAMETER_FIELDS
                                       if f not in UNSCALED_FIELDS})
    bump = config.bump_stop
    body, wheel, presliding = config.guide_friction
    return config.replace(
        params=params, tire_damping=config.tire_damping * factor,
        tire_relaxation=config.tire_relaxation * factor,
        arb=tuple(v * factor for v in config.arb),
        friction=(config.friction[0] * factor, config.friction[1]),
        bump_stop=None if bump is None else (bump[0], bump[1] * factor, bump[2]),
        guide_friction=(body * factor, wheel * factor, presliding),
        actuator_gain=config.actuator_gain * (factor if gain else 1.0))


def determined_combinations(params: VehicleParams) -> str:
    """
    Return what a scale-free test determines of a vehicle, in words with the numbers.

    The natural frequencies (Hz) and damping ratios of the linear model's modes, the unsprung
    to sprung mass ratio and the tire to suspension stiffness ratio.
    """
    model = RideModel(params)
    eig = np.linalg.eigvals(model.a)
    eig = eig[np.imag(eig) > 1e-9]
    order = np.argsort(np.abs(eig))
    modes = ', '.join(f'{abs(e) / (2 * np.pi):.3g} Hz (damping ratio '
                      f'{-np.real(e) / abs(e):.2f})' for e in eig[order])
    per_corner = params.mass / params.layout_spec.n_corners
    return (f'the modes {modes}; mu / (mass per corner) = '
            f'{float(np.mean(params.unsprung_mass)) / per_corner:.3g}; kt / ks = '
            f'{float(np.mean(params.kt)) / float(np.mean(params.ks)):.3g}')


_WORKER: dict = {}


def _worker_fit(task):
    """Fit one candidate in a forked worker (the recordings come from the parent's memory)."""
    name, config = task
    diag, train = _WORKER['diag'], _WORKER['train']
    fit = diag._fit(_WORKER['pool'][name], config, train)
    # A candidate's build function may be a closure, which does not pickle: send the numbers.
    return name, fit.values, fit.choice, fit.cost, fit.seconds


@dataclasses.dataclass(frozen=True)
class Fit:
    """
    A candidate fitted on the train recordings.

    Attributes
    ----------
    candidate : Candidate
        The effect family.
    values : tuple of float
        Fitted parameters (the family's units).
    choice : dict
        The discrete choice made (``{'order': 2}``), empty for none.
    cost : float
        Train cost at the fit (sum of squared weighted normalised residuals).
    seconds : float
        Time the fit took (s).
    """

    candidate: Candidate
    values: tuple[float, ...]
    choice: dict
    cost: float
    seconds: float = 0.0

    def build(self, config: PlantConfig) -> PlantConfig:
        """Return ``config`` with this effect added at its fitted values."""
        return build(self.candidate, config, self.values, self.choice)

    @property
    def at_bounds(self) -> dict[str, str]:
        """Parameters fitted at the edge of their physical range (name -> description)."""
        return self.candidate.at_bounds(self.values)


@dataclasses.dataclass(frozen=True, eq=False)
class Trial:
    """
    A fitted candidate scored in one round of the forward selection.

    Attributes
    ----------
    fit : Fit
        The fit on the train recordings.
    round : int
        Selection round (1-based).
    outputs : tuple of ndarray
        Model outputs (N, 14) on every recording, train first.
    energies : ndarray
        Energy of every recording with the candidate included.
    gain : float
        Share of the holdout excess energy removed (module notes, step 5).
    gain_ci : tuple of float
        Its 5-95 % block-bootstrap interval.
    train_gain : float
        Share of the train energy removed.
    holdout_energy_gain : float
        Share of the holdout energy removed.
    nrmse : dict of str to float
        ``train_nrmse_before``, ``train_nrmse_after``, ``holdout_nrmse_before``,
        ``holdout_nrmse_after`` (means over the recordings of a role).
    holdout_after : tuple of ndarray
        Per-sample holdout energies with the candidate.
    gain_draws : ndarray
        The gain on every bootstrap resample (the same resamples for every trial of a round,
        so that two trials can be compared pair-wise).
    config : PlantConfig
        The model scored: nominal, the effects already in (``accepted``) and this one.
    accepted : tuple of Fit
        The effects already in, as in ``config`` (re-fitted jointly with this one in later
        rounds).
    bounds : dict of str to str
        Parameters fitted at the edge of their physical range that the data hold there
        (:meth:`GapDiagnosis._binding`), described.
    """

    fit: Fit
    round: int
    outputs: tuple
    energies: np.ndarray
    gain: float
    gain_ci: tuple[float, float]
    train_gain: float
    holdout_energy_gain: float
    nrmse: dict
    holdout_after: tuple
    gain_draws: np.ndarray
    config: PlantConfig
    accepted: tuple = ()
    bounds: dict = dataclasses.field(default_factory=dict)

    @property
    def name(self) -> str:
        """The effect name."""
        return self.fit.candidate.name

    @property
    def n_params(self) -> int:
        """Number of fitted parameters (a discrete choice counts as one)."""
        return self.fit.candidate.n_params

    def entry(self, base: PlantConfig, accepted: bool = False) -> dict:
        """Return the public ranking entry (see :attr:`GapDiagnosis.ranking_`)."""
        cand = self.fit.candidate
        return {'effect': self.name,
                'params': cand.describe(base, self.fit.values, self.fit.choice),
                **self.nrmse,
                'gain': self.gain, 'gain_ci': list(self.gain_ci), 'train_gain': self.train_gain,
                'holdout_energy_gain': self.holdout_energy_gain, 'identifiable': True,
                'accepted': accepted, 'n_params': self.n_params, 'round': self.round,
                'seconds': self.fit.seconds, 'at_bound': list(self.bounds.values()),
                'outside_range': list(cand.outside_range(self.fit.values).values()),
                'units': cand.units(), 'nominal': cand.nominal(base)}


@dataclasses.dataclass(frozen=True)
class Step:
    """
    One round of the forward selection.

    Attributes
    ----------
    round : int
        1-based.
    base : tuple of str
        Effects already in the model.
    gap_beyond_noise : bool
        Whether the residual at the start of the round exceeds the noise.
    excess : float
        Normalised RMS beyond the noise at the start of the round.
    tried : dict
        Effect name -> ``{'gain', 'gain_ci'}``.
    accepted : str or None
        The effect accepted in this round (into the model; into the verdict only when it is
        not ambiguous).
    reason : str
        Why, in words.
    ambiguous : tuple of str
        The candidates that tie with the accepted one (empty when it is certain).
    """

    round: int
    base: tuple[str, ...]
    gap_beyond_noise: bool
    excess: float
    tried: dict
    accepted: str | None
    reason: str
    ambiguous: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """Return the step as a mapping (``steps`` of the report)."""
        return dataclasses.asdict(self) | {'base': list(self.base),
                                           'ambiguous': list(self.ambiguous)}


class _Recording:
    """A measured trace prepared for fast scoring."""

    def __init__(self, trace: Trace, role: str, index: int,
                 peers: Sequence[Trace] = ()) -> None:
        self.trace = trace
        self.role = role
        self.index = index
        self.label = str(trace.meta.get('scenario', f'{role} {index}'))
        known = layout_channels(trace.layout)
        names = tuple(c for c in known if c in trace.channels)
        if not names:
            raise DiagnosisError(f'{role} recording {index} has no sensor channel of its '
                                 f'layout {trace.layout}: {", ".join(known)}')
        self.names = names
        self.y = trace.matrix(names)
        self.noise, self.noise_error, self.noise_sources = metrics.noise_estimate(
            trace, names, peers)
        self.scale = metrics.scale_from(self.y, self.noise, names)
        self.active = metrics.shared_active(trace, names, peers, self.noise)
        # What each channel's noise variance adds to the noise energy (its weight in a change).
        self.noise_weight = np.where(self.active, (self.noise / self.scale) ** 2, 0.0) / max(
            int(self.active.sum()), 1)
        self.noise_energy = float(self.noise_weight.sum())
        self.block = max(int(round(BLOCK_SECONDS / trace.dt)), 1)

    def residual(self, out: np.ndarray) -> np.ndarray:
        """Bias-free residual of model outputs of :attr:`names` against the measurement."""
        return metrics.residual_matrix(self.y, out)

    def normalised(self, out: np.ndarray) -> np.ndarray:
        """Normalised residual on active channels, NaN set to 0, (N, C_active)."""
        z = self.residual(out)[:, self.active] / self.scale[self.active]
        return np.nan_to_num(z, nan=0.0)

    def sample_energy(self, out: np.ndarray) -> np.ndarray:
        """Per-sample energy: mean over active channels of the squared normalised residual."""
        return np.mean(self.normalised(out) ** 2, axis=1)

    def response_energy(self, out: np.ndarray) -> np.ndarray:
        """Per-sample energy of the model outputs themselves (bias-free, normalised, active)."""
        z = metrics.residual_matrix(out, np.zeros_like(out))[:, self.active] / self.scale[
            self.active]
        return np.mean(np.nan_to_num(z, nan=0.0) ** 2, axis=1)

    def nrmse(self, out: np.ndarray) -> tuple[float, dict[str, float]]:
        """Overall and per-channel NRMSE (metrics definition) of model outputs."""
        overall, per = metrics.nrmse_matrix(self.residual(out), self.scale, self.active)
        return overall, {name: float(v) for name, v in zip(self.names, per)}


def _contained(state: _State) -> set[str]:
    """
    Return the families nested in an accepted effect (a mass change in a payload).

    They add no freedom on top of it: what they would move, the joint re-fit of the accepted
    effect moves, and one accepted beside it would name a part of the same change twice.
    """
    return {name for fit in state.accepted for name in fit.candidate.nests}


def noise_energy_sd(recs: Sequence[_Recording]) -> float:
    """
    Return the standard error of ``sum E_n`` over ``recs``, the noise energy as estimated.

    Each channel's noise variance is an estimate with a relative standard error
    (:func:`~ride7dof_ros.diagnosis.metrics.noise_estimate`); channels and quiet windows are
    independent, but a recording without a quiet window borrows its peers' colour (their
    median ratio, taken as their mean here), so its error is theirs: its weight is shared out
    among the recordings it borrowed from. ``recs`` must be the peers of that estimate, in
    their order.
    """
    variance = 0.0
    names = sorted({name for rec in recs for name in rec.names})
    for name in names:
        coef = {}
        for k, rec in enumerate(recs):
            if name not in rec.names:
                continue
            j = rec.names.index(name)
            weight = float(rec.noise_weight[j])
            sources = [i for i in rec.noise_sources if name in recs[i].names]
            if not sources:
                coef[k] = coef.get(k, 0.0) + weight
                continue
            for i in sources:
                coef[i] = coef.get(i, 0.0) + weight / len(sources)
        for k, c in coef.items():
            error = float(recs[k].noise_error[recs[k].names.index(name)])
            variance += (c * error) ** 2
    return float(np.sqrt(variance))


class GapDiagnosis:
    """
    Find which unmodelled effects explain the gap between recordings and the nominal model.

    The estimator follows the scikit-learn / PySINDy contract: the constructor only stores
    settings, :meth:`fit` returns ``self`` and sets the attributes ending in ``_``.

    Parameters
    ----------
    params : VehicleParams, optional
        The nominal vehicle.
    layout : SensorLayout, optional
        Nominal sensor positions.
    candidates : sequence of str, optional
        Effect names to try (every INTERFACE effect by default).
    max_effects : int
        Most effects accepted together.
    progress : callable, optional
        ``progress(message, fraction)`` called as the work advances (fraction 0-1).
    ident_ratio : float
        Identifiability threshold (step 3).
    min_gain, min_gain_lo, param_penalty : float
        Acceptance rule (step 6).
    seed : int
        Seed of the bootstrap.
    n_jobs : int, optional
        Worker processes for the candidate fits (forked; by default 2 or the core count if
        lower; 1 fits in this process).
    actuator_gain : float
        The nominal model's factor on the recorded force commands (a calibrated gain,
        :mod:`~ride7dof_ros.diagnosis.calibration`); the ``actuator_gain`` family is relative
        to it.
    floor_nrmse : float, optional
        The recordings' repeatability (:mod:`~ride7dof_ros.diagnosis.repeats`): an effect is
        accepted only while the mean holdout NRMSE it starts from exceeds it.
    calibrated : bool
        Whether ``params`` is a calibrated model (:mod:`~ride7dof_ros.diagnosis.calibration`):
        a parameter error within :data:`NOMINAL_TOLERANCE` of it is then never an effect, as on
        top of accepted effects.

    Attributes
    ----------
    verdict_ : list of str
        Accepted effect names, best first; ``[]`` for no gap beyond noise; ``['unexplained']``.
    ranking_ : list of dict
        Every candidate of the first round, best first: ``effect``, ``params``,
        ``train_nrmse_before/after``, ``holdout_nrmse_before/after``, ``gain``, ``gain_ci``,
        ``identifiable``, ``accepted`` (in any round), ``n_params``, ``seconds``.
    steps_ : list of Step
        Forward-selection rounds.
    errors_ : dict
        ``train`` and ``holdout``: per recording ``label``, ``nrmse_before``, ``nrmse_after``,
        ``excess_before``, ``excess_after`` (the normalised RMS beyond the noise,
        ``sqrt(max(E - E_n, 0))``), ``energy_before``, ``energy_after``, ``noise_energy``,
        ``noise_nrmse`` (``sqrt(E_n)``), ``channels_before``, ``channels_after``,
        ``noise`` and ``scale`` (channel -> value, channel units); ``overall``: means over
        the recordings of a role, ``train_before``, ``train_after``, ``holdout_before``,
        ``holdout_after`` (NRMSE) and ``train_excess_before`` ... ``holdout_excess_after``.
    candidates_ : list of Candidate
        The candidates tried: those named (all by default) that the vehicle's layout can show,
        ``guide_friction`` only for recordings at standstill (a rig).
    unidentifiable_ : dict of str to str
        Effect -> why these recordings cannot reveal it.
    gap_beyond_noise_ : bool
        Whether the nominal model's residual exceeds the noise (either test of step 2).
    gap_test_ : dict
        How step 2 decided: ``test`` (``'energy'``, ``'structure'``, ``'inputs'`` or
        ``'none'``), the energy
        ``ratio`` ``sum E / sum E_n``, its ``z_energy`` and ``noise_error``, the relative
        standard error of ``sum E_n`` (:func:`noise_energy_sd`), ``inputs_p``, the p-value of
        the test that the nominal residual follows the inputs (:meth:`_follows_inputs`; None
        with too few blocks), the third test for a gap at :data:`GAP_ALPHA` and one an
        unexplained energy gap must pass at :data:`ALPHA` (step 9); for the
        structure test the ``candidate`` of largest ``z``, ``z`` and ``z_critical``.
    config_ : PlantConfig
        The final model (nominal plus accepted effects at their fitted values).
    accepted_ : tuple of Fit
        The accepted effects of that model, in the order they were accepted.
    effect_params_ : dict of str to dict
        Fitted parameters of each accepted effect (None where the recordings do not determine
        them).
    fitted_params_ : dict of str to dict
        Every effect of the final model, an effect accepted as one of an ambiguity too, with
        its values as the model has them, every value a number but a named choice such as a
        filter's ``prototype`` (what a model file runs).
    ambiguities_ : list of dict
        What the recordings cannot tell apart: ``candidates`` (tuple of names), ``reason``,
        ``separating_test``.
    at_bounds_ : dict of str to list of str
        Accepted effects fitted at the edge of a range (effect -> descriptions), which
        :func:`~ride7dof_ros.diagnosis.pipeline.diagnose` takes as evidence for a calibration.
    remaining_gap_ : bool
        Whether the final model's residual still exceeds the noise (the energy test at
        :data:`REMAINING_ALPHA`).
    seconds_ : float
        Time :meth:`fit` took (s).
    """

    def __init__(self, params: VehicleParams | None = None, layout: SensorLayout | None = None,
                 candidates: Sequence[str] | None = None, max_effects: int = 3,
                 progress: Callable[[str, float], None] | None = None, *,
                 ident_ratio: float = 0.05,
                 min_gain: float = 0.5, min_gain_lo: float = 0.35,
                 param_penalty: float = 0.01, seed: int = 0, n_jobs: int | None = None,
                 actuator_gain: float = 1.0, floor_nrmse: float | None = None,
                 calibrated: bool = False) -> None:
        self.params = params if params is not None else VehicleParams()
        self.actuator_gain = float(actuator_gain)
        self.floor_nrmse = floor_nrmse
        self.calibrated = calibrated
        self.layout = layout if layout is not None else SensorLayout()
        # Validated now; the candidates for the recordings' context are chosen in fit().
        get_candidates(candidates, self.params)
        self.candidates = None if candidates is None else tuple(candidates)
        if isinstance(max_effects, bool) or not isinstance(max_effects, int) or max_effects < 1:
            raise DiagnosisError(f'max_effects must be a positive integer, got {max_effects!r}')
        self.max_effects = max_effects
        self.progress = progress
        self.ident_ratio = ident_ratio
        self.min_gain = min_gain
        self.min_gain_lo = min_gain_lo
        self.param_penalty = param_penalty
        self.seed = seed
        self.n_jobs = n_jobs if n_jobs is not None else min(2, os.cpu_count() or 1)
        self._fraction = 0.0

    # -- helpers ---------------------------------------------------------------------------
    def _report(self, message: str, fraction: float | None) -> None:
        """Report progress; a fraction of None keeps the last one (work of unknown size)."""
        if fraction is None:
            fraction = self._fraction
        self._fraction = float(min(max(fraction, 0.0), 1.0))
        if self.progress is not None:
            self.progress(message, self._fraction)

    @property
    def nominal_config(self) -> PlantConfig:
        """The nominal model (no effect) as a plant configuration."""
        return PlantConfig(params=self.params, imu_position=self.layout.imu_position,
                           actuator_gain=self.actuator_gain)

    def _outputs(self, config: PlantConfig, recs: Sequence[_Recording]) -> list[np.ndarray]:
        return [plant.simulate(rec.trace, config, self.layout, channels=rec.names)
                for rec in recs]

    @staticmethod
    def _energy(recs, outs) -> np.ndarray:
        return np.array([float(np.mean(rec.sample_energy(out))) for rec, out in zip(recs, outs)])

    def _gap(self, state: _State, alpha: float = GAP_ALPHA) -> tuple[bool, float, float, float]:
        """
        Return the energy test of step 2: whether it shows a gap, the excess, ratio and z.

        ``z``, the excess energy ``sum E - sum E_n`` over its standard deviation when the
        residual is noise, must exceed the one-sided ``alpha`` quantile. Two
        independent parts make that deviation. The spread of ``sum E`` about the true noise
        energy: that of the recordings' 0.25 s block energies, estimated robustly (1.4826
        median absolute deviations) so that the few blocks an impact's excess fills do not count
        as noise, while a noise misestimated in slow stretches (an encoder's quantisation while
        a rig's plate creeps) spreads every block and is not a gap. And the error of
        ``sum E_n``, estimated from the recordings' quiet windows (:func:`noise_energy_sd`): a
        coloured noise gives them few independent samples, so it is less certain than white
        noise of the same size.
        """
        recs = state.train + state.holdout
        noise = float(sum(rec.noise_energy for rec in recs))
        total = float(state.energies.sum())
        excess = float(np.sqrt(max(float(np.mean(state.energies - [r.noise_energy
                                                                   for r in recs])), 0.0)))
        blocks = self._blocks(recs, [rec.sample_energy(o) for rec, o in zip(recs, state.outputs)])
        spread = float(np.sqrt(sum(len(b) * (1.4826 * np.median(np.abs(b - np.median(b)))) ** 2
                                   for b in blocks)))
        spread = float(np.hypot(spread, state.noise_sd))
        z = (total - noise) / spread if spread > 0.0 else np.inf * np.sign(total - noise)
        beyond = z > float(scipy.stats.norm.ppf(1.0 - alpha))
        return bool(beyond), excess, total / max(noise, 1e-300), float(z)

    def _follows_inputs(self, state: _State, rng) -> float | None:
        """
        Return the p-value of the test that the residual energy follows the excitation.

        A model gap is driven by the inputs: its residual is large where the vehicle responds
        (a bump's impact and ring-down) and small where it rests, while sensor noise, however
        coloured, is the same whatever the inputs. So the statistic is, summed over the
        recordings, the covariance of the 0.25 s block energies of the residual with the rank
        of the block energies of the excitation (the current model's outputs, normalised and
        bias-free like the residual). Its distribution when the residual is independent of the
        inputs comes from shifting each recording's excitation circularly against its residual
        by a random number of blocks (:data:`SHIFTS` draws): a shift keeps both series'
        autocorrelation, which a permutation of blocks would break. It does not rest on the
        noise estimate, which the energy test does. None when the recordings have too few
        blocks to reach :data:`GAP_ALPHA`.
        """
        recs = state.train + state.holdout
        energy = self._blocks(recs, [rec.sample_energy(o) for rec, o in zip(recs, state.outputs)])
        excitation = self._blocks(recs, [rec.response_energy(o)
                                         for rec, o in zip(recs, state.outputs)])
        sizes = [len(e) for e in energy]
        if np.prod([max(n - 1, 1) for n in sizes], dtype=float) < 1.0 / GAP_ALPHA:
            return None
        # Per recording, the statistic's term at every circular shift of the excitation.
        terms = []
        for e, x in zip(energy, excitation):
            rank = (scipy.stats.rankdata(x) - 0.5) / len(x) - 0.5
            centred = e - e.mean()
            terms.append(np.array([float(centred @ np.roll(rank, k)) for k in range(len(x))]))
        observed = sum(t[0] for t in terms)
        null = sum(t[rng.integers(1, len(t), SHIFTS)] if len(t) > 1 else np.full(SHIFTS, t[0])
                   for t in terms)
        return float((1 + np.sum(null >= observed)) / (1 + SHIFTS))

    # -- fitting one candidate -------------------------------------------------------------
    def _train_vector(self, train: Sequence[_Recording]) -> Callable[[PlantConfig], np.ndarray]:
        """Return ``config -> weighted normalised train residuals`` (one vector)."""
        weights = [1.0 / np.sqrt(len(rec.y) * max(int(rec.active.sum()), 1)) for rec in train]

        def vector(config: PlantConfig) -> np.ndarray:
            return np.concatenate([
                rec.normalised(plant.simulate(rec.trace, config, self.layout,
                                              channels=rec.names)).ravel() * w
                for rec, w in zip(train, weights)])
        vector.noise = float(sum(rec.noise_energy for rec in train))
        return vector

    @staticmethod
    def _starts(cand: Candidate) -> list[np.ndarray]:
        """Return the coarse grid of the unit cube plus the neutral and strong points."""
        p = len(cand.names)
        # Four levels for three parameters: three (0, 1/2, 1) step over a basin as narrow as a
        # bump stop's clearance; four or more parameters keep three (81 points already).
        levels = {1: 9, 2: 5, 3: 4}.get(p, 3)
        axis = np.linspace(0.0, 1.0, levels)
        starts = [np.array(u) for u in itertools.product(axis, repeat=p)]
        starts.append(cand.to_unit(cand.neutral))
        starts.append(cand.to_unit(cand.strong))
        return starts

    @staticmethod
    def _refine(fun, start: np.ndarray, start_cost: float, p: int) -> tuple[np.ndarray, float]:
        """Refine a start in the unit cube with bounded least squares; never worse."""
        try:
            sol = scipy.optimize.least_squares(
                fun, np.clip(start, 0.0, 1.0), bounds=(0.0, 1.0), diff_step=1e-3,
                max_nfev=10 + 5 * p, x_scale=1.0, ftol=1e-4, xtol=1e-4, gtol=1e-8)
            unit, cost = sol.x, 2.0 * float(sol.cost)
        except (ValueError, np.linalg.LinAlgError):
            return start, start_cost
        if cost > start_cost:
            return start, start_cost
        return unit, cost

    def _fit_choice(self, cand: Candidate, base: PlantConfig, vector, choice: dict,
                    start: Sequence[float] | None) -> tuple[np.ndarray, float]:
        """Return (values, cost) of one discrete choice: grid, then local refinement."""
        p = len(cand.names)
        if p == 0:
            return np.array([]), float(np.sum(vector(build(cand, base, (), choice)) ** 2))

        # A prior towards no effect, as weak as the identifiability test's visibility: moving
        # across a whole range costs ident_ratio times the train noise energy. Directions the
        # train recordings do not see stay at the neutral value instead of wandering to a
        # bound (an IMU's lateral offset without roll), where they would mislead the holdout.
        prior = np.sqrt(self.ident_ratio * vector.noise)
        neutral = cand.to_unit(cand.neutral)

        def fun(unit):
            return np.concatenate([vector(build(cand, base, cand.from_unit(unit), choice)),
                                   prior * (np.asarray(unit) - neutral)])

        starts = [cand.to_unit(start)] if start is not None else self._starts(cand)
        costs = [float(np.sum(fun(u) ** 2)) for u in starts]
        best_unit, best_cost = None, np.inf
        for idx in np.argsort(costs)[:1 if p == 1 else 2]:
            unit, cost = self._refine(fun, starts[idx], costs[idx], p)
            if cost < best_cost:
                best_unit, best_cost = unit, cost
        return cand.from_unit(best_unit), best_cost

    def _fit(self, cand: Candidate, base: PlantConfig, train: Sequence[_Recording],
             start: Fit | None = None) -> Fit:
        """
        Return the fit of ``cand`` on top of ``base`` minimising the train energy.

        From ``start`` only the local refinement runs (no grid, its discrete choice kept).
        """
        t0 = _time.perf_counter()
        vector = self._train_vector(train)
        keys = list(cand.choices)
        combos = [dict(zip(keys, vals))
                  for vals in itertools.product(*(cand.choices[k] for k in keys))] or [{}]
        if start is not None:
            combos = [dict(start.choice)]
        best = None
        for choice in combos:
            values, cost = self._fit_choice(cand, base, vector, choice,
                                            start.values if start is not None else None)
            if best is None or cost < best[2]:
                best = (values, choice, cost)
        return Fit(cand, tuple(float(v) for v in best[0]), best[1], best[2],
                   _time.perf_counter() - t0)

    def _fit_pool(self, pool, config, train, rnd, done, n_work) -> dict[str, Fit]:
        """Fit every candidate of ``pool`` on top of ``config``, in worker processes if asked."""
        fits = {}
        if (self.n_jobs > 1 and len(pool) > 1
                and 'fork' in multiprocessing.get_all_start_methods()):
            _WORKER.update(diag=self, train=train, pool={c.name: c for c in pool})
            try:
                with multiprocessing.get_context('fork').Pool(self.n_jobs) as workers:
                    tasks = [(c.name, config) for c in pool]
                    by_name = {c.name: c for c in pool}
                    for i, (name, *numbers) in enumerate(
                            workers.imap_unordered(_worker_fit, tasks)):
                        fits[name] = Fit(by_name[name], *numbers)
                        self._report(f'round {rnd + 1}: fitted {name}',
                                     (done + i + 1) / n_work if n_work else None)
            finally:
                _WORKER.clear()
            return fits
        for i, cand in enumerate(pool):
            self._report(f'round {rnd + 1}: fitting {cand.name}',
                         (done + i) / n_work if n_work else None)
            fits[cand.name] = self._fit(cand, config, train)
        return fits

    # -- scoring ---------------------------------------------------------------------------
    @staticmethod
    def _blocks(holdout, energies) -> list[np.ndarray]:
        """Return per-recording block sums of per-sample energies (each over its length)."""
        out = []
        for rec, e in zip(holdout, energies):
            n = len(e)
            edges = np.linspace(0, n, max(n // rec.block, 1) + 1).astype(int)
            out.append(np.add.reduceat(e, edges[:-1]) / n)
        return out

    def _resamples(self, holdout, rng) -> list[list[np.ndarray]]:
        """Return the block-bootstrap indices, per draw and recording."""
        sizes = [len(b) for b in self._blocks(holdout, [np.zeros(len(r.y)) for r in holdout])]
        return [[rng.integers(0, n, n) for n in sizes] for _ in range(BOOTSTRAP)]

    def _bootstrap(self, holdout, e_before, e_after, noise_energy,
                   draws) -> tuple[float, tuple[float, float], np.ndarray]:
        """
        Return the gain on the holdout excess, its 5-95 % interval and every draw's gain.

        Each draw's gain is its own removed energy over its own excess (a ratio estimator). A
        resample whose excess is not positive (it missed the few blocks that hold an impact's
        excess) has no share to estimate: it is left out of the interval (NaN in the draws),
        rather than counted as a gain of 0; with fewer than half the draws defined the interval
        is undefined (-inf, inf).
        """
        before = self._blocks(holdout, e_before)
        after = self._blocks(holdout, e_after)

        def gain(b, a):
            excess = b - noise_energy
            return (b - a) / excess if excess > 0 else np.nan

        point = gain(sum(b.sum() for b in before), sum(a.sum() for a in after))
        values = np.array([gain(sum(b[i].sum() for b, i in zip(before, idx)),
                                sum(a[i].sum() for a, i in zip(after, idx))) for idx in draws])
        if np.isnan(point) or np.isfinite(values).sum() < 0.5 * len(values):
            return (0.0 if np.isnan(point) else float(point)), (-np.inf, np.inf), values
        lo, hi = np.nanpercentile(values, [5.0, 95.0])
        return float(point), (float(lo), float(hi)), values

    def _score(self, fit: Fit, state: _State, rnd: int, draws,
               accepted: tuple | None = None) -> Trial:
        """
        Score a fitted candidate on every recording against the current model.

        ``accepted`` replaces the state's accepted effects (re-fitted with the candidate).
        """
        tr, ho = state.train, state.holdout
        accepted = state.accepted if accepted is None else tuple(accepted)
        config = state.nominal
        for other in accepted:
            config = other.build(config)
        config = fit.build(config)
        outs = self._outputs(config, tr + ho)
        energies = self._energy(tr + ho, outs)
        ho_after = tuple(rec.sample_energy(o) for rec, o in zip(ho, outs[len(tr):]))
        gain, ci, gain_draws = self._bootstrap(ho, state.holdout_before, ho_after,
                                               state.holdout_noise, draws)
        n = len(tr)
        cur = state.outputs

        def mean_nrmse(recs, outputs):
            return float(np.mean([r.nrmse(o)[0] for r, o in zip(recs, outputs)]))

        nrmse = {'train_nrmse_before': mean_nrmse(tr, cur[:n]),
                 'train_nrmse_after': mean_nrmse(tr, outs[:n]),
                 'holdout_nrmse_before': mean_nrmse(ho, cur[n:]),
                 'holdout_nrmse_after': mean_nrmse(ho, outs[n:])}
        base = state.nominal
        for other in accepted:
            base = other.build(base)
        return Trial(fit=fit, round=rnd + 1, outputs=tuple(outs), energies=energies, gain=gain,
                     gain_ci=ci,
                     train_gain=float(1.0 - energies[:n].sum() / state.energies[:n].sum()),
                     holdout_energy_gain=float(1.0 - energies[n:].sum()
                                               / state.energies[n:].sum()),
                     nrmse=nrmse, holdout_after=ho_after, gain_draws=gain_draws, config=config,
                     accepted=accepted, bounds=self._binding(fit, base, state, energies[:n]))

    def _binding(self, fit: Fit, base: PlantConfig, state: _State,
                 train_energies: np.ndarray) -> dict[str, str]:
        """
        Return the parameters at a range edge that the train recordings hold there.

        A parameter the recordings barely determine may stop at a bound by chance; it binds
        when moving it back inside (by :data:`INWARD` of the search's unit range) raises the
        train energy by more than ``ident_ratio`` times the train noise energy, the same
        visibility as the identifiability test.
        """
        edges = fit.at_bounds
        if not edges:
            return {}
        cand = fit.candidate
        noise = sum(rec.noise_energy for rec in state.train)
        out = {}
        for name, text in edges.items():
            i = cand.names.index(name)
            unit = cand.to_unit(fit.values)
            unit[i] += INWARD if unit[i] < 0.5 else -INWARD
            config = build(cand, base, cand.from_unit(unit), fit.choice)
            inside = self._energy(state.train, self._outputs(config, state.train))
            if inside.sum() - train_energies.sum() > self.ident_ratio * noise:
                out[name] = text
        return out

    def _rank(self, trials: list[Trial]) -> tuple[list[Trial], list[Trial]]:
        """
        Order trials best first and return them with the ones the recordings cannot separate.

        Trials are sorted by gain minus the parameter penalty; a candidate with fewer
        parameters whose gain ties with the best (within the best's bootstrap interval and
        :data:`TIE_GAIN`) goes first, and so does a family nested in the best one (a mass
        change in a payload) when it ties: the larger family's extra freedom is not supported.
        Another acceptable trial *ties* with the best when the best's advantage is not
        certain: the 5 % quantile of the paired bootstrap difference of their gains (the same
        holdout resamples) is not above 0. Tied trials that are not nested in one another are
        distinct explanations the recordings cannot tell apart (the second list, best first).
        """
        ranked = sorted(trials, key=lambda t: t.gain - self.param_penalty * t.n_params,
                        reverse=True)

        def ties_with(best: Trial, other: Trial) -> bool:
            return (self._acceptable(other)
                    and float(np.nanpercentile(best.gain_draws - other.gain_draws, 5.0)) <= 0.0)

        def related(a: Trial, b: Trial) -> bool:
            return a.name in b.fit.candidate.nests or b.name in a.fit.candidate.nests

        top = ranked[0]
        simpler = [t for t in ranked if t.n_params < top.n_params
                   and t.gain >= max(top.gain_ci[0], top.gain - TIE_GAIN)]
        simpler += [t for t in ranked if t.name in top.fit.candidate.nests and ties_with(top, t)]
        if simpler:
            best = min(simpler, key=lambda t: (t.n_params, -t.gain))
            ranked.remove(best)
            ranked.insert(0, best)
        best = ranked[0]
        tied = [best] + [t for t in ranked[1:] if ties_with(best, t) and not related(best, t)
                         and not any(related(t, u) for u in simpler)]
        return ranked, tied

    def _acceptable(self, trial: Trial) -> bool:
        """Return whether a trial passes the acceptance rule of step 6."""
        return (trial.gain_ci[0] > self.min_gain_lo and trial.gain > self.min_gain
                and trial.train_gain > 0.0 and not trial.bounds
                and (self.floor_nrmse is None
                     or trial.nrmse['holdout_nrmse_before'] > self.floor_nrmse))

    # -- the steps of fit ------------------------------------------------------------------
    def _prepare(self, train: Sequence[Trace], holdout: Sequence[Trace]) -> _State:
        """Prepare the recordings and replay the nominal model on them."""
        if not train or not holdout:
            raise DiagnosisError('the diagnosis needs at least one train and one holdout '
                                 'recording')
        peers = list(train) + list(holdout)
        tr = [_Recording(t, 'train', i, peers) for i, t in enumerate(train)]
        ho = [_Recording(t, 'holdout', i, peers) for i, t in enumerate(holdout)]
        self._report('replaying the nominal model', 0.0)
        outs = self._outputs(self.nominal_config, tr + ho)
        for rec, out, step in zip(tr + ho, outs, self._input_steps(tr + ho)):
            rec.noise_energy += self._input_noise(rec, out, step)
        return _State(tr, ho, self.nominal_config, outs, self._energy(tr + ho, outs),
                      noise_sd=noise_energy_sd(tr + ho))

    @staticmethod
    def _input_steps(recs: Sequence[_Recording]) -> list[np.ndarray]:
        """
        Return per recording the quantisation step of each road column (0: not quantised).

        The step is the sensor's: the finest lattice any recording of the column lies on (a
        run of base steps lies on the encoder's lattice too, with far fewer levels). Forces are
        commands (INTERFACE), exact as given.
        """
        own = np.array([[metrics.quantum(column) for column in np.atleast_2d(
            np.asarray(r.trace.road, dtype=float).T)] for r in recs])
        if own.size == 0:
            return [np.zeros(0) for _ in recs]
        finest = np.where(own > 0.0, own, np.inf).min(axis=0)
        return [np.where(row > 0.0, finest, 0.0) for row in own]

    def _input_noise(self, rec: _Recording, out: np.ndarray, step: np.ndarray) -> float:
        """
        Return the noise energy a recording's quantised inputs add to the nominal prediction.

        A measured input is noisy too: a rig's base encoder reads its height in counts, and the
        model replayed on those counts (a road rate of steps) differs from the response to the
        true motion by the quantisation error propagated through the vehicle. Each quantised
        road column (``step``, :meth:`_input_steps`) is perturbed by a uniform error of one
        step, the quantisation error's distribution, and the energy by
        which that moves the outputs (the residual's definition: normalised, bias-free,
        active channels) joins the recording's noise energy: independent of the true error,
        the perturbation moves the outputs by as much on average.
        """
        if not step.any():
            return 0.0
        trace = rec.trace
        rng = np.random.default_rng([self.seed, rec.index, rec.role == 'holdout'])
        road = np.asarray(trace.road, dtype=float)
        road = road + rng.uniform(-0.5, 0.5, road.shape) * step
        moved = plant.simulate(dataclasses.replace(trace, road=road), self.nominal_config,
                               self.layout, channels=rec.names)
        return float(np.mean(rec.sample_energy(out - moved + rec.y)))

    def _identifiability(self, state: _State,
                         candidates: Sequence[Candidate]) -> dict[str, bool]:
        """Return which candidates the recordings can reveal on top of the current model."""
        noise = self._mean_noise(state)
        identifiable = {}
        for cand in candidates:
            choice = {k: v[len(v) // 2] for k, v in cand.choices.items()}
            change = 0.0
            for values in self._probes(cand):
                change = max(change, self._change(build(cand, state.config, values, choice),
                                                  state))
                if self._visible(change, noise):
                    break
            identifiable[cand.name] = ok = self._visible(change, noise)
            if not ok:
                self.unidentifiable_[cand.name] = (
                    f'{cand.name}: the recordings lack {cand.needs}; at clearly present '
                    f'values it would change the outputs by at most {np.sqrt(change):.2g} of '
                    f'their scale, below the noise ({np.sqrt(noise):.2g})')
        return identifiable

    @staticmethod
    def _mean_noise(state: _State) -> float:
        """Return the mean noise energy of every recording."""
        return float(np.mean([rec.noise_energy for rec in state.train + state.holdout]))

    def _change(self, config: PlantConfig, state: _State) -> float:
        """Return the mean energy by which ``config`` changes the current outputs."""
        return self._change_of(self._outputs(config, state.train + state.holdout), state)

    @staticmethod
    def _change_of(outputs: Sequence[np.ndarray], state: _State) -> float:
        """Return the mean energy by which ``outputs`` differ from the current outputs."""
        every = state.train + state.holdout
        return float(np.mean([np.mean(((o - n) / rec.scale)[:, rec.active] ** 2)
                              for rec, o, n in zip(every, outputs, state.outputs)]))

    def _visible(self, change: float, noise: float) -> bool:
        """Return whether a change of the outputs shows beyond ``ident_ratio`` of the noise."""
        return bool(change > self.ident_ratio * max(noise, 1e-12))

    @staticmethod
    def _probes(cand: Candidate) -> list[np.ndarray]:
        """
        Return the values at which a candidate's visibility is tested, ``strong`` first.

        Then ``strong`` with one parameter at each end, a quarter and three quarters of its
        search range: a family whose visibility hinges on one parameter (a bump stop's
        clearance, a blow-off knee) is not declared invisible because its one ``strong`` value
        happens not to engage in these recordings (a stop 1 mm from static, under a strong
        clearance of 1.5 cm).
        """
        strong = np.asarray(cand.strong, dtype=float)
        probes = [strong]
        for i in range(len(cand.names)):
            for u in (0.25, 0.75, 0.0, 1.0):
                unit = cand.to_unit(strong)
                unit[i] = u
                probes.append(cand.from_unit(unit))
        return probes

    def _rating_tolerance_counts(self, state: _State) -> bool:
        """
        Return whether a parameter error within its rating's tolerance is refused here.

        On top of accepted effects it is what their forms leave. Without them, a gap of certain
        size (the energy test) may be a rating's small error; one shown only by its dependence
        on the inputs is not sized and, as in the structure test, such an error does not make
        it one. On a calibrated model the ratings were just re-identified together: what a
        rating changes by less than its tolerance is what the effects' forms leave.
        """
        return bool(state.accepted) or self.calibrated or self.gap_test_['test'] == 'inputs'

    def _round(self, rnd: int, state: _State, pool: list[Candidate], rng,
               progress: tuple[int, int]) -> tuple[Step, list[Trial], list[Trial]]:
        """Fit and score the pool on the current model; return the step, trials and ties."""
        gap_now, excess_now, _, _ = self._gap(state, GAP_ALPHA if rnd == 0 else REMAINING_ALPHA)
        cached = self._structure_fits if rnd == 0 else None
        gap_now = gap_now or cached is not None
        base = tuple(f.candidate.name for f in state.accepted)
        if not gap_now:
            return Step(rnd + 1, base, gap_now, excess_now, {}, None,
                        'the remaining residual is within the noise'), [], []
        if not pool:
            return Step(rnd + 1, base, gap_now, excess_now, {}, None,
                        'no identifiable candidate left'), [], []
        fits = cached or self._fit_pool(pool, state.config, state.train, rnd, *progress)
        draws = self._resamples(state.holdout, rng)
        trials = [self._score(fits[c.name], state, rnd, draws) for c in pool]
        if state.accepted:
            trials = self._joint(trials, state, rnd, draws)
        trials, tied = self._rank(trials)
        tried = {t.name: {'gain': t.gain, 'gain_ci': list(t.gain_ci),
                          'at_bound': list(t.bounds.values())} for t in trials}
        best = trials[0]
        if best.bounds and best.gain > self.min_gain:
            return Step(rnd + 1, base, gap_now, excess_now, tried, None,
                        f'best candidate {best.name} removes {best.gain:.0%} of the holdout '
                        f'excess but its fit lands on a bound ('
                        f'{"; ".join(best.bounds.values())}): the family or its range '
                        f'does not describe the gap, so it is not accepted'), trials, []
        if not self._acceptable(best):
            return Step(rnd + 1, base, gap_now, excess_now, tried, None,
                        f'best candidate {best.name} removes {best.gain:.0%} of the holdout '
                        f'excess (5 % bound {best.gain_ci[0]:.0%}), not enough'), trials, []
        if self._rating_tolerance_counts(state) and near_nominal(best.fit, self.params):
            change = relative_change(best.fit, self.params)
            left = ('what the forms of the accepted effects leave' if state.accepted else
                    'a gap shown only by its dependence on the inputs is no larger')
            return Step(rnd + 1, base, gap_now, excess_now, tried, None,
                        f'best candidate {best.name} removes {best.gain:.0%} of what is left, '
                        f'but changes its value by only {change:.1%}, within the '
                        f'{NOMINAL_TOLERANCE:.0%} a rated value is known to: {left}, not '
                        f'another difference'), trials, []
        named = ', '.join(str(v) for v in best.fit.choice.values() if isinstance(v, str))
        reason = (f'{best.name}{f" ({named})" if named else ""} removes {best.gain:.0%} of the '
                  f'holdout excess (5-95 %: {best.gain_ci[0]:.0%}-{best.gain_ci[1]:.0%})')
        if len(tied) > 1:
            reason += ('; as well within the uncertainty: '
                       + ', '.join(f'{t.name} ({t.gain:.0%})' for t in tied[1:])
                       + ', so the recordings cannot tell them apart (an ambiguity; the model '
                         f'goes on with {best.name})')
        return Step(rnd + 1, base, gap_now, excess_now, tried, best.name, reason,
                    tuple(t.name for t in tied) if len(tied) > 1 else ()), trials, tied

    def _structure(self, state: _State, pool: list[Candidate], rng) -> _State:
        """
        Run the structure test of step 2 on the nominal model; return the state to go on with.

        Sets ``gap_beyond_noise_`` and ``gap_test_``; when no candidate is significant, the
        inputs test decides (:meth:`_inputs_gap`, given its fits). A candidate counts when it
        lowers the train energy, is not held at a bound and, for a parameter error, payload or
        gain, is further from the nominal than :data:`NOMINAL_TOLERANCE` (a tire damping fitted
        0.1 % off its rating that takes up the quantisation error a repeated rig run shares with
        its train twin is not a gap). Its removed holdout energy ``R`` (summed over the holdout
        recordings) is compared with the spread of ``R`` over the block-bootstrap resamples.
        On a significant one the fits are kept for the first round, and the holdout noise floor
        is capped at the holdout energy minus the largest significant ``R``: the excess is at
        least what the significant candidates remove, which a noise floor estimated a little
        high would otherwise hide.
        """
        self.gap_test_['test'] = 'none'
        if not pool:
            return self._inputs_gap(state, None, 0.0)
        fits = self._fit_pool(pool, state.config, state.train, 0, 0, len(pool))
        draws = self._resamples(state.holdout, rng)
        before = self._blocks(state.holdout, state.holdout_before)
        critical = float(scipy.stats.norm.ppf(1.0 - GAP_ALPHA / len(pool)))
        best, most, best_removed = ('', -np.inf), 0.0, 0.0
        for cand in pool:
            trial = self._score(fits[cand.name], state, 0, draws)
            if trial.train_gain <= 0.0 or trial.bounds or near_nominal(trial.fit, self.params):
                continue
            after = self._blocks(state.holdout, trial.holdout_after)
            removed = float(sum(b.sum() - a.sum() for b, a in zip(before, after)))
            spread = np.std([sum(b[i].sum() - a[i].sum() for b, a, i in zip(before, after, idx))
                             for idx in draws])
            z = removed / spread if spread > 0.0 else 0.0
            if z > best[1]:
                best, best_removed = (cand.name, z), removed
            if z > critical:
                most = max(most, removed)
        self.gap_test_.update(candidate=best[0] or None,
                              z=float(best[1]) if np.isfinite(best[1]) else None,
                              z_critical=critical)
        if not best[1] > critical:
            return self._inputs_gap(state, fits, best_removed)
        self.gap_test_['test'] = 'structure'
        self.gap_beyond_noise_ = True
        self._structure_fits = fits
        return self._noise_capped(state, most)

    def _inputs_gap(self, state: _State, fits: dict | None, removed: float) -> _State:
        """
        Run the inputs test of step 2 after the other two; return the state to go on with.

        A residual whose block energies follow the excitation (``gap_test_['inputs_p']`` at or
        below :data:`GAP_ALPHA`) is not noise, whatever the noise estimate says: a small rate
        error spreads a little energy over the bumps of every recording, too little to clear the
        estimate's own error. The candidate fits of the structure test (``fits``) are kept for
        the first round, and the holdout noise floor is capped as there, at the holdout energy
        minus what its most significant candidate removed (``removed``): the gap is at least
        that. Whether that candidate explains the gap is for the acceptance rule of step 6, on
        its bootstrap interval.
        """
        p = self.gap_test_['inputs_p']
        if p is None or p > GAP_ALPHA:
            return state
        self.gap_test_['test'] = 'inputs'
        self.gap_beyond_noise_ = True
        self._structure_fits = fits
        if removed <= 0.0:
            return state
        return self._noise_capped(state, removed)

    def _noise_capped(self, state: _State, removed: float) -> _State:
        """Return the state with the holdout noise floor capped at its energy minus ``removed``."""
        total = float(sum(b.sum() for b in self._blocks(state.holdout, state.holdout_before)))
        return dataclasses.replace(state, noise_cap=total - removed)

    def _describe_gap_test(self) -> None:
        """Say in the first step how step 2 decided (a step of its own when there is no gap)."""
        test = self.gap_test_
        energy = (f'the residual energy is {test["ratio"]:.3g} times the noise energy, '
                  f'z = {test["z_energy"]:.2f} over its spread as noise and the error of the '
                  f'noise estimate (a gap from {scipy.stats.norm.ppf(1.0 - GAP_ALPHA):.2f})')
        if test['test'] == 'energy':
            return
        if test.get('z') is None:
            structure = 'no candidate could be tested for structure'
        else:
            structure = (f'{test["candidate"]} removes holdout energy at z = {test["z"]:.2f} '
                         f'against {test["z_critical"]:.2f} for a one-sided '
                         f'{GAP_ALPHA:.1%} test over the candidates')
        p = test['inputs_p']
        inputs = ('too few blocks to test' if p is None else
                  f'p = {p:.2g} over {SHIFTS} circular shifts, a gap from {GAP_ALPHA:.3g}')
        if test['test'] == 'none':
            self.steps_ = [Step(1, (), False, self._nominal_excess, {}, None,
                                f'within the noise: {energy}, no structure: {structure}, and '
                                f'no dependence on the inputs ({inputs})')]
        elif self.steps_:
            kind = ('by its structure' if test['test'] == 'structure' else
                    f'by its dependence on the inputs (its blocks follow the excitation: '
                    f'{inputs})')
            first = self.steps_[0]
            self.steps_[0] = dataclasses.replace(
                first, reason=f'a gap {kind} ({energy}, but {structure}); ' + first.reason)

    def _joint(self, trials: list[Trial], state: _State, rnd: int, draws) -> list[Trial]:
        """
        Re-fit the effects already in together with each of the most promising candidates.

        An effect fitted alone absorbs what a second one explains (a tire rate fitted without
        lift-off comes out too soft), so for the :data:`JOINT_TOP` candidates of highest gain
        (and the :data:`JOINT_TOP` that removed the most alone in the first round) the accepted
        effects and the candidate are re-fitted together (:meth:`_fit_together`); the joint
        model replaces the trial when it lowers the train energy.
        """
        n = len(state.train)
        out = list(trials)
        # The most promising now, and those that explained the most alone in the first round
        # (a tire rate whose gap a mass fitted alone took up shows only when fitted with it).
        first = self._first_gains
        pick = sorted(trials, key=lambda t: -t.gain)[:JOINT_TOP]
        pick += [t for t in sorted(trials, key=lambda t: -first.get(t.name, -np.inf))[:JOINT_TOP]
                 if t not in pick and t.name in first]
        for trial in pick:
            fits = self._fit_together(list(state.accepted) + [trial.fit], state.nominal,
                                      state.train)
            joint = self._score(fits[-1], state, rnd, draws, accepted=tuple(fits[:-1]))
            if joint.energies[:n].sum() < trial.energies[:n].sum():
                out[out.index(trial)] = joint
        return out

    def _fit_together(self, fits: list[Fit], nominal: PlantConfig,
                      train: Sequence[_Recording]) -> list[Fit]:
        """
        Re-fit several effects at once: one bounded least-squares over all their parameters.

        From their current values, with the prior of :meth:`_fit_choice` on each, discrete
        choices kept. Two parameter errors fitted one after the other stop in a coupled valley
        (a mass fitted alone takes up part of a tire rate); together they do not. Never worse
        than the start on the train cost.
        """
        t0 = _time.perf_counter()
        vector = self._train_vector(train)
        prior = np.sqrt(self.ident_ratio * vector.noise)
        sizes = [len(f.candidate.names) for f in fits]
        edges = np.cumsum([0] + sizes)
        neutral = np.concatenate([f.candidate.to_unit(f.candidate.neutral) for f in fits])
        start = np.concatenate([f.candidate.to_unit(f.values) for f in fits])

        def split(unit):
            return [f.candidate.from_unit(unit[a:b]) for f, a, b in zip(fits, edges, edges[1:])]

        def fun(unit):
            config = nominal
            for fit, values in zip(fits, split(unit)):
                config = build(fit.candidate, config, values, fit.choice)
            return np.concatenate([vector(config), prior * (np.asarray(unit) - neutral)])

        if start.size == 0:
            return fits
        cost0 = float(np.sum(fun(start) ** 2))
        unit, cost = self._refine(fun, start, cost0, int(start.size))
        seconds = _time.perf_counter() - t0
        return [dataclasses.replace(f, values=tuple(float(v) for v in values), cost=cost,
                                    seconds=f.seconds + seconds)
                for f, values in zip(fits, split(unit))]

    def _pair(self, state: _State, trials: list[Trial], rnd: int, draws,
              hidden: Sequence[Candidate] = ()) -> tuple[Trial, Trial, float,
                                                         tuple[float, float]] | None:
        """
        Return the best pair of two effects that explains the gap together, or None.

        When no single candidate removes enough of the excess (of the nominal model, or of what
        the accepted effects leave), each of the most promising candidates (the two of highest
        gain that help significantly alone and, in the first round, the two that fit the train
        recordings best; :data:`JOINT_TOP` at most) is taken as the first of a pair, and every
        other candidate is fitted on top of it, together with the ``hidden`` candidates
        the first makes visible (a stiffer tire lifts off): a second effect may explain the
        rest only once the first is in (a bump stop that a payload's sag brings into reach
        does nothing alone). The :data:`MAX_PAIRS` pairs that remove the most this way are
        re-fitted jointly. A pair is acceptable when together it passes the acceptance rule on
        the holdout excess of ``state`` and each of the two is needed: its paired-bootstrap
        gain on top of the other alone has a 5 % bound above 0. Of the acceptable pairs the one
        of highest gain is taken, unless one with a family nested in one of its two in that
        one's place ties with it (parsimony, as in :meth:`_rank`). Returns the trial of the
        first (alone), the joint trial (the second with the first re-fitted in ``accepted``),
        the pair's gain and its interval.
        """
        # The most promising firsts: those that help the holdout significantly alone, and those
        # that fit the train recordings best (a tire rate whose lift-off only the holdout's
        # ledge shows fits the train well and the holdout not at all). A fit alone at a bound
        # may come inside with the other in (a tire damping that takes up a stiffer tire's
        # gap): the pair's own fit is checked for bounds instead.
        top = [t for t in trials if t.gain_ci[0] > 0.0][:2]
        if not state.accepted:
            # In the first round only: on top of accepted effects a first must help the
            # holdout significantly by itself, since each first costs a fit of every other
            # candidate on top of it (an engine that leaves a residual after every accepted
            # effect would search pairs from the best train fits in every round).
            top += [t for t in sorted(trials, key=lambda t: -t.train_gain)[:2] if t not in top]
        top = top[:JOINT_TOP]
        alone = {t.name: t for t in trials}
        pool = [t.fit.candidate for t in trials]
        found: dict[frozenset, tuple[float, Trial, Trial]] = {}
        saved = dict(self.unidentifiable_)
        for first in top:
            on_top = state.with_effect(first)
            shown = self._identifiability(on_top, hidden) if hidden else {}
            seconds = [c for c in pool + [c for c in hidden if shown[c.name]]
                       if c.name != first.name and c.name not in first.fit.candidate.nests
                       and first.name not in c.nests]
            fits = self._fit_pool(seconds, first.config, state.train, rnd, 0, 0)
            for cand in seconds:
                trial = self._score(fits[cand.name], on_top, rnd, draws)
                total = self._bootstrap(state.holdout, state.holdout_before,
                                        trial.holdout_after, state.holdout_noise, draws)[0]
                key = frozenset((first.name, cand.name))
                if key not in found or total > found[key][0]:
                    found[key] = (total, first, trial)
        self.unidentifiable_ = saved
        pairs = [(first, trial) for _, first, trial in
                 sorted(found.values(), key=lambda p: -p[0])]
        # A family that explains the most but only at a bound of its range points at its
        # directions, not its shape: two of the families nested in it (two inertias, not a
        # payload's mass, spread and position together) go first.
        lead = trials[0]
        if lead.bounds and lead.fit.candidate.nests:
            inner = sorted((t for t in trials if t.name in lead.fit.candidate.nests
                            and t.gain_ci[0] > 0.0), key=lambda t: -t.gain)
            nested = []
            for a, b in itertools.combinations(inner, 2):
                on_top = state.with_effect(a)
                fit = self._fit(b.fit.candidate, a.config, state.train)
                nested.append((a, self._score(fit, on_top, rnd, draws)))
            pairs = nested + pairs
        passed = []
        for first, second in pairs[:MAX_PAIRS]:
            on_top = state.with_effect(first)
            joint = self._joint([second], on_top, rnd, draws)[0]
            gain, ci, gains = self._bootstrap(state.holdout, state.holdout_before,
                                              joint.holdout_after, state.holdout_noise, draws)
            # Each needed on top of the other alone (one the recordings cannot show alone is
            # nothing alone: the pair's own gain says the first is needed).
            needed = all(
                self._bootstrap(state.holdout, t.holdout_after, joint.holdout_after,
                                state.holdout_noise, draws)[1][0] > 0.0
                for t in (first, alone.get(second.name)) if t is not None)
            train_gain = 1.0 - joint.energies[:len(state.train)].sum() / state.energies[
                :len(state.train)].sum()
            # As for a single candidate (step 6).
            small = self._rating_tolerance_counts(state) and any(
                near_nominal(f, self.params) for f in (joint.accepted[-1], joint.fit))
            ok = (needed and ci[0] > self.min_gain_lo and gain > self.min_gain
                  and train_gain > 0.0 and not joint.bounds and not small)
            if ok:
                passed.append(((first, joint, gain, ci), gains))
        if not passed:
            return None
        best, best_gains = max(passed, key=lambda p: p[0][2])
        # Parsimony, as for one candidate (step 6): a pair with a family nested in one of the
        # best pair's in its place (a rear damping rate for a damper asymmetry that fits both
        # rear ratios alike) goes first unless the best's advantage over it is certain.
        names = {best[0].name, best[1].name}

        def nested_in_best(pair) -> bool:
            other = {pair[0].name, pair[1].name}
            if len(other & names) != 1:
                return False
            (inner,), (outer,) = other - names, names - other
            member = best[0] if best[0].name == outer else best[1]
            return inner in member.fit.candidate.nests

        simpler = [(pair, gains) for pair, gains in passed if nested_in_best(pair)
                   and float(np.nanpercentile(best_gains - gains, 5.0)) <= 0.0]
        if simpler:
            return max(simpler, key=lambda p: p[0][2])[0]
        return best

    @staticmethod
    def _ambiguity(tied: list[Trial]) -> dict:
        """Describe tied trials as an ambiguity (INTERFACE ``ambiguities`` entry)."""
        best = tied[0]
        gaps = []
        for t in tied[1:]:
            lo, hi = np.nanpercentile(best.gain_draws - t.gain_draws, [5.0, 95.0])
            gaps.append(f'{best.name} {best.gain:.0%} vs {t.name} {t.gain:.0%} '
                        f'(difference 5-95 %: {lo:+.0%} to {hi:+.0%})')
        tests = [f'for {t.name}: {t.fit.candidate.reveals}' for t in tied
                 if t.fit.candidate.reveals]
        return {'candidates': tuple(t.name for t in tied),
                'reason': ('each removes the same share of the holdout error beyond noise '
                           'within its bootstrap uncertainty: ' + '; '.join(gaps)),
                'separating_test': ('; '.join(tests) if tests
                                    else 'recordings of other tests (speeds, obstacles)')}

    def _forward_selection(self, state: _State, identifiable: dict[str, bool],
                           rng) -> tuple[_State, dict[str, Trial], set[str]]:
        """
        Accept effects round by round (steps 4-6).

        Returns the final state, the trial of every candidate in the round it was last tried
        (round 1 for most) and the names of the effects accepted only as an ambiguity.
        """
        self.steps_ = []
        self.ambiguities_ = []
        self._first_gains = {}
        last: dict[str, Trial] = {}
        uncertain: set[str] = set()
        pool = [c for c in self.candidates_ if identifiable[c.name]]
        rounds = self.max_effects if self.gap_beyond_noise_ else 0
        n_work = max(len(pool), 1) * max(rounds, 1)
        done = 0
        for rnd in range(rounds):
            if len(state.accepted) >= self.max_effects:
                break
            if rnd > 0:
                # An effect may show only once another is in (a stiffer tire lifts off).
                hidden = [c for c in self.candidates_ if not identifiable[c.name]]
                for name, ok in self._identifiability(state, hidden).items():
                    if ok:
                        identifiable[name] = True
                        self.unidentifiable_.pop(name, None)
                        pool.append(next(c for c in hidden if c.name == name))
            step, trials, tied = self._round(rnd, state, pool, rng, (done, n_work))
            if rnd == 0:
                self._first_gains = {t.name: t.gain for t in trials}
            self.steps_.append(step)
            done += len(trials)
            for trial in trials:
                last.setdefault(trial.name, trial)
            # Pairs in any round with room for two more: a damped tire on a unilateral contact
            # needs its damping and its lift-off together, on top of the tire rate.
            if (step.accepted is None and trials
                    and len(state.accepted) + 2 <= self.max_effects and step.gap_beyond_noise):
                hidden = [c for c in self.candidates_ if not identifiable[c.name]]
                pair = self._pair(state, trials, rnd, self._resamples(state.holdout, rng),
                                  hidden)
                if pair is not None:
                    state = self._accept_pair(state, pair, trials, rnd)
                    if not identifiable.get(pair[1].name, True):
                        identifiable[pair[1].name] = True
                        self.unidentifiable_.pop(pair[1].name, None)
                    pool = [c for c in self.candidates_ if identifiable[c.name]
                            and c.name not in {f.candidate.name for f in state.accepted}
                            and c.name not in _contained(state)]
                    continue
            if step.accepted is None:
                break
            if len(tied) > 1:
                self.ambiguities_.append(self._ambiguity(tied))
                uncertain.update(t.name for t in tied)
            best = trials[0]
            state = state.with_effect(best)
            out = {t.name for t in tied}
            # Tried again on top of the accepted effects: parameter errors (cheap one-parameter
            # fits; a spring rate behind a friction), candidates that helped with what the
            # accepted one leaves (their gain a share of it) and those that made the holdout
            # significantly worse alone (5-95 % below 0: they interact with the gap, such as a
            # lag that only hurts while a damper is wrong). One that did nothing either way is
            # not fitted again (an enveloping filter on a rig's recordings).
            left = max(1.0 - best.gain, 0.0)
            pool = [t.fit.candidate for t in trials[1:] if t.name not in out and (
                t.name.startswith('parameter:') or t.gain > MIN_POOL_GAIN * left
                or t.gain_ci[1] < 0.0)]
            pool += [c for c in self.candidates_ if identifiable[c.name]
                     and c.name not in {t.name for t in trials} and c.name not in out
                     and c.name not in {f.candidate.name for f in state.accepted}]
            pool = [c for c in pool if c.name not in _contained(state)]
            n_work = done + len(pool) * (rounds - rnd - 1)
        return state, last, uncertain

    def _accept_pair(self, state: _State, pair, trials: list[Trial], rnd: int) -> _State:
        """Accept a pair of :meth:`_pair` into the model and record it as a step."""
        first, joint, gain, ci = pair
        second = joint.name
        last = self.steps_[-1]
        self.steps_.append(Step(
            rnd + 1, last.base, last.gap_beyond_noise, last.excess, last.tried,
            f'{first.name} + {second}',
            f'no single candidate removes enough of the holdout excess; {first.name} and '
            f'{second} together remove {gain:.0%} (5-95 %: {ci[0]:.0%}-{ci[1]:.0%}), each '
            f'needed (its gain on top of the other has a 5 % bound above 0)'))
        return state.with_effect(joint)

    def _refit(self, state: _State) -> _State:
        """Re-fit the accepted effects together once (:meth:`_fit_together`; none: nominal)."""
        accepted = (self._fit_together(list(state.accepted), state.nominal, state.train)
                    if state.accepted else [])
        config = state.nominal
        for fit in accepted:
            config = fit.build(config)
        outs = self._outputs(config, state.train + state.holdout)
        return dataclasses.replace(state, config=config, accepted=tuple(accepted),
                                   outputs=outs,
                                   energies=self._energy(state.train + state.holdout, outs))

    def _backward(self, state: _State, rng) -> _State:
        """
        Drop accepted effects that the later ones made unnecessary (step 8).

        An effect accepted early may stand in for part of a gap that a later one explains in
        full (a tire damping at its bound taking up some of a much stiffer tire's gap before the
        tire rate comes in). Each accepted effect is tested as a pair's two are: the others are
        re-fitted without it, and it is needed when its paired-bootstrap gain on top of them has
        a 5 % bound above 0. The least needed one that is not needed goes, and the test repeats
        until every effect left is needed.
        """
        draws = self._resamples(state.holdout, rng)
        while len(state.accepted) > 1:
            weakest = None
            for fit in state.accepted:
                without = self._refit(dataclasses.replace(
                    state, accepted=tuple(f for f in state.accepted if f is not fit)))
                gain, ci, _ = self._bootstrap(state.holdout, without.holdout_before,
                                              state.holdout_before, state.holdout_noise, draws)
                if ci[0] <= 0.0 and (weakest is None or gain < weakest[1]):
                    weakest = (fit, gain, ci, without)
            if weakest is None:
                break
            fit, gain, ci, without = weakest
            name = fit.candidate.name
            self.steps_.append(Step(
                len(self.steps_) + 1, tuple(f.candidate.name for f in state.accepted),
                True, self._gap(state)[1], {}, None,
                f'{name} dropped: on top of the other accepted effects (re-fitted without it) '
                f'it removes {gain:.0%} of what they leave (5-95 %: {ci[0]:.0%}-{ci[1]:.0%}), '
                f'not significantly more than nothing; they explain what it did'))
            state = without
            # An ambiguity of the dropped effect no longer stands for anything in the model.
            self.ambiguities_ = [a for a in self.ambiguities_ if name not in a['candidates']]
        return state

    def _reduce(self, state: _State, rng, uncertain: set[str]) -> _State:
        """
        Replace an accepted effect by a family nested in it that explains as much (step 8).

        The parsimony of step 6 at the end, when every effect is in: a damper asymmetry
        accepted while another gap was still unexplained may use its freedom for that gap, and
        once the other effect is in, fit both rear ratios alike, a rear damping rate. For each
        certain accepted effect with nested families, the others are re-fitted without it (as
        in :meth:`_backward`) and each nested family is fitted in its place, then all together;
        when the larger family's paired-bootstrap advantage in holdout gain over the nested
        one on top of the others has a 5 % bound at or below 0, and no re-fitted parameter is
        at a bound of its range, the nested family (the best of such) takes its place.
        """
        by_name = {c.name: c for c in self.candidates_}
        draws = self._resamples(state.holdout, rng)
        for fit in list(state.accepted):
            inner = [by_name[n] for n in fit.candidate.nests if n in by_name]
            if not inner or fit.candidate.name in uncertain:
                continue
            others = tuple(f for f in state.accepted if f is not fit)
            without = self._refit(dataclasses.replace(state, accepted=others))
            _, _, full = self._bootstrap(state.holdout, without.holdout_before,
                                         state.holdout_before, state.holdout_noise, draws)
            best = None
            for cand in inner:
                place = self._fit(cand, without.config, state.train)
                accepted = tuple(place if f is fit else f for f in state.accepted)
                reduced = self._refit(dataclasses.replace(state, accepted=accepted))
                if any(f.at_bounds for f in reduced.accepted):
                    continue
                gain, ci, draws_in = self._bootstrap(state.holdout, without.holdout_before,
                                                     reduced.holdout_before,
                                                     state.holdout_noise, draws)
                if float(np.nanpercentile(full - draws_in, 5.0)) <= 0.0 and ci[0] > 0.0 and (
                        best is None or gain > best[1]):
                    best = (reduced, gain, ci, cand.name)
            if best is None:
                continue
            reduced, gain, ci, name = best
            self.steps_.append(Step(
                len(self.steps_) + 1, tuple(f.candidate.name for f in state.accepted), True,
                self._gap(state)[1], {}, name,
                f'{fit.candidate.name} replaced by {name}, a family nested in it: on top of '
                f'the other accepted effects {name} removes {gain:.0%} of what they leave '
                f'(5-95 %: {ci[0]:.0%}-{ci[1]:.0%}), and the extra freedom of '
                f'{fit.candidate.name} is not significantly better'))
            state = reduced
        return state

    def _without_no_ops(self, state: _State) -> _State:
        """
        Drop accepted effects that the joint re-fits brought to their no-effect value.

        A pair accepted together and re-fitted with the rest may leave one of its two where
        it changes nothing (a tire damping of 0 beside the friction that took its place): the
        model without it gives the same outputs to round-off, so it is no effect.
        """
        for fit in list(state.accepted):
            others = tuple(f for f in state.accepted if f is not fit)
            config = state.nominal
            for other in others:
                config = other.build(config)
            # Round-off of the exact discretisation aside (1e-12 of the noise energy).
            if self._change(config, state) > 1e-12 * self._mean_noise(state):
                continue
            self.steps_.append(Step(
                len(self.steps_) + 1, tuple(f.candidate.name for f in others), True,
                self._gap(state)[1], {}, None,
                f'{fit.candidate.name} dropped: re-fitted with the others it is at its '
                f'no-effect value ({fit.candidate.describe(state.nominal, fit.values)}), the '
                f'model without it gives the same outputs'))
            state = dataclasses.replace(state, accepted=others, config=config)
        return state

    def _friction_or_damper(self, state: _State, rng, uncertain: set[str]) -> _State:
        """
        Tell strut friction from a low-speed damper nonlinearity, or say that they tie.

        Coulomb friction in a strut and a damper whose force is not proportional to its speed
        (:data:`DAMPER_NONLINEAR`) both make a force that is large for the slow motions of a
        ring-down; bumps crossed at speed and drops rarely show whether it keeps its size as
        the speed falls to zero (friction) or falls with it (a damper). When certain accepted
        effects include a damper nonlinearity and ``strut_friction`` is a candidate, the
        others are re-fitted without them (as in :meth:`_backward`) and the friction fitted in
        their place, then all together. The paired bootstrap of their holdout gains on top of
        the others decides: friction takes their place when its advantage has a 5 % bound
        above 0; the damper stays when its advantage does; otherwise the recordings cannot
        separate them, and the verdict names neither: an ambiguity gives both with the test
        that separates them (a slow, small-amplitude sine), and the model keeps the damper.
        """
        by_name = {c.name: c for c in self.candidates_}
        damper = [f for f in state.accepted if f.candidate.name in DAMPER_NONLINEAR
                  and f.candidate.name not in uncertain]
        if not damper or 'strut_friction' not in by_name:
            return state
        others = tuple(f for f in state.accepted
                       if f not in damper and f.candidate.name != 'strut_friction')
        draws = self._resamples(state.holdout, rng)
        without = self._refit(dataclasses.replace(state, accepted=others))
        _, _, full = self._bootstrap(state.holdout, without.holdout_before,
                                     state.holdout_before, state.holdout_noise, draws)
        place = self._fit(by_name['strut_friction'], without.config, state.train)
        alt = self._refit(dataclasses.replace(state, accepted=others + (place,)))
        if any(f.at_bounds for f in alt.accepted):
            return state
        gain, ci, friction = self._bootstrap(state.holdout, without.holdout_before,
                                             alt.holdout_before, state.holdout_noise, draws)
        names = tuple(f.candidate.name for f in damper)
        base = tuple(f.candidate.name for f in others)
        excess = self._gap(state)[1]
        if float(np.nanpercentile(friction - full, 100 * ALPHA)) > 0.0:
            self.steps_.append(Step(
                len(self.steps_) + 1, base, True, excess, {}, 'strut_friction',
                f'{" and ".join(names)} replaced by strut_friction: on top of the other '
                f'accepted effects it removes {gain:.0%} of what they leave (5-95 %: '
                f'{ci[0]:.0%}-{ci[1]:.0%}), significantly more'))
            return alt
        if float(np.nanpercentile(full - friction, 100 * ALPHA)) > 0.0:
            return state
        uncertain.update(names)
        tied = ('strut_friction',) + names
        self.ambiguities_.append({
            'candidates': tied,
            'reason': (f'strut friction removes {gain:.0%} of what the other accepted effects '
                       f'leave (5-95 %: {ci[0]:.0%}-{ci[1]:.0%}), as much as {" and ".join(names)}'
                       f' within the bootstrap: these recordings do not show whether the force '
                       f'keeps its size as the strut speed falls to zero (Coulomb friction) or '
                       f'falls with it (a damper)'),
            'separating_test': ('a slow, small-amplitude sine of the road or the actuator (a '
                                'few mm at 0.2-0.5 Hz, strut speeds of a few mm/s): friction '
                                'gives a force of the same size as in fast motion and a '
                                'stick-slip in the response, a damper almost none')})
        self.steps_.append(Step(len(self.steps_) + 1, base, True, excess, {}, None,
                                f'{" and ".join(names)} or strut_friction: not separable '
                                f'on these recordings, named in neither (see ambiguities)',
                                ambiguous=tied))
        return state

    def _ranking(self, last: dict[str, Trial], identifiable: dict[str, bool]) -> list[dict]:
        """Return the public ranking: the fitted candidates, then the unidentifiable ones."""
        first = [t for t in last.values() if t.round == 1]
        later = [t for t in last.values() if t.round > 1]
        ranking = []
        for trial in first + later:
            entry = trial.entry(self.nominal_config, trial.name in self.verdict_)
            if trial.name in self.effect_params_:
                entry['params'] = self.effect_params_[trial.name]
            ranking.append(entry)
        for cand in self.candidates_:
            if not identifiable[cand.name]:
                ranking.append({'effect': cand.name, 'params': {}, 'identifiable': False,
                                'accepted': False, 'gain': None, 'gain_ci': None,
                                'n_params': cand.n_params, 'round': 1,
                                'reason': self.unidentifiable_[cand.name],
                                'units': cand.units(),
                                'nominal': cand.nominal(self.nominal_config)})
        return ranking

    def _undetermined(self, state: _State, certain: Sequence[Fit]) -> None:
        """
        Report parameter combinations of the accepted effects that the recordings cannot fix.

        The sensitivity ``J`` of the normalised residuals of every recording to the fitted
        parameters (forward differences in the search's unit cube, all accepted effects
        together) gives, with the residual left after the fit as the per-sample noise, the
        Fisher information ``J^T J / E``. Along each of its singular directions the 1-sigma
        uncertainty is converted to the parameters: a relative change for a log-scaled one, a
        share of the range for a linear one. A direction uncertain by more than
        :data:`UNDETERMINED` (the accuracy a parameter diagnosis must reach) is a combination
        the recordings do not determine (a common scale of masses and stiffnesses, a payload's
        radius of gyration without roll): it becomes an ambiguity naming what is determined,
        and the parameters that dominate it are reported as None in ``effect_params_``.
        """
        columns = [(f, i) for f in certain for i in range(len(f.candidate.names))]
        if not columns:
            return
        recs = state.train + state.holdout

        def residuals(fits):
            config = state.nominal
            for fit in fits:
                config = fit.build(config)
            return np.concatenate([rec.normalised(out).ravel()
                                   for rec, out in zip(recs, self._outputs(config, recs))])

        fits = list(state.accepted)
        r0 = residuals(fits)
        energy = float(np.mean(r0 ** 2))
        jac = np.empty((len(r0), len(columns)))
        for k, (fit, i) in enumerate(columns):
            unit = fit.candidate.to_unit(fit.values)
            step = UNIT_STEP if unit[i] + UNIT_STEP <= 1.0 else -UNIT_STEP
            unit[i] += step
            moved = dataclasses.replace(fit, values=tuple(fit.candidate.from_unit(unit)))
            trial = [moved if f is fit else f for f in fits]
            jac[:, k] = (residuals(trial) - r0) / step
        _, sv, vt = np.linalg.svd(jac, full_matrices=False)
        scales = []
        for fit, i in columns:
            cand = fit.candidate
            lo, hi = cand.lower[i], cand.upper[i]
            # d(parameter) per unit step, relative (log) or as a share of the range (linear).
            scales.append(float(np.log((hi + cand._offsets[i]) / (lo + cand._offsets[i])))
                          if cand.log[i] else 1.0)
        spreads = [np.sqrt(energy) / max(v, 1e-300) * np.abs(vt[k]) * np.array(scales)
                   for k, v in enumerate(sv)]
        loose = [k for k, spread in enumerate(spreads) if spread.max() > UNDETERMINED]
        for k in loose:
            spread = spreads[k]
            major = [j for j in range(len(columns)) if np.abs(vt[k, j]) >= 0.3]
            names = [f'{columns[j][0].candidate.name}.'
                     f'{columns[j][0].candidate.names[columns[j][1]]}' for j in major]
            combo = ' '.join(f'{vt[k, j]:+.2f} {names[n]}' for n, j in enumerate(major))
            effects = tuple(dict.fromkeys(columns[j][0].candidate.name for j in major))
            reveals = [c.reveals for c in (columns[j][0].candidate for j in major) if c.reveals]
            self.ambiguities_.append({
                'candidates': tuple(names),
                'reason': (f'the recordings do not determine the combination {combo} (search '
                           f'coordinates) of {", ".join(effects)}: its 1-sigma uncertainty '
                           f'from the Fisher information of the residuals is '
                           f'{100 * spread.max():.0f} % (relative, or of the range), beyond '
                           f'{100 * UNDETERMINED:.0f} %; {len(sv) - len(loose)} of the '
                           f'{len(sv)} combinations are determined'),
                'separating_test': '; '.join(dict.fromkeys(reveals)) or
                                   'recordings of other tests (speeds, obstacles)'})
            for j in major:
                fit, i = columns[j]
                params = self.effect_params_.get(fit.candidate.name)
                if params is not None:
                    params[fit.candidate.names[i]] = None
                    if 'scale' in params and i == 0:
                        # The scale derives from the first parameter (the value, the mass).
                        params['scale'] = None

    def _scale_ambiguity(self, state: _State) -> None:
        """
        Report when the recordings carry no absolute force or mass reference.

        Scaling every mass, inertia, stiffness and damping of the final model by a common
        factor, with every force of its effects (friction, stops, bars) and, when the actuator
        gain is fitted, the gain, leaves the accelerations, rates and displacements unchanged
        unless a known force (an actuator command at a known gain) drives the vehicle. The
        scaled model (:data:`SCALE_PROBE`) is replayed on every recording; when its outputs
        move by less than the identifiability threshold (``ident_ratio`` times the noise
        energy), only ratios are determined: an ambiguity names the scaled parameters and the
        combinations that are determined (natural frequencies, damping ratios, mass and
        stiffness ratios), and every fitted value in a scaled unit (:data:`SCALED_UNITS`: an
        absolute mass, stiffness, damping or force) is given under the normalisation of the
        nominal masses (INTERFACE.md), also listed in the ambiguity's ``given_nominal_masses``.
        """
        gain_fitted = any(f.candidate.name == 'actuator_gain' for f in state.accepted)
        noise = self._mean_noise(state)
        change = self._change(scaled_config(state.config, SCALE_PROBE, gain=gain_fitted), state)
        if self._visible(change, noise):
            return
        params = state.config.params
        scaled = [n for n in ('mass', 'ixx', 'iyy', 'mu', 'ks', 'cs', 'kt', 'ct')
                  if n in params.layout_spec.parameters]
        if gain_fitted:
            scaled.append('actuator_gain.gain')
        values, given = [], {}
        for name, fields in self.effect_params_.items():
            for field, value in fields.items():
                unit = UNITS.get(field, '')
                # Ratios to the nominal (a parameter's scale, the actuator gain) are determined.
                if field != 'scale' and unit in SCALED_UNITS and value is not None:
                    shown = f' {unit}' if unit not in ('', '1') else ''
                    values.append(f'{name}.{field} {value:.6g}{shown}')
                    given[f'{name}.{field}'] = float(value)
        reason = (f'the recordings carry no absolute force or mass reference: scaling '
                  f'{", ".join(scaled)} and the forces of the effects together by '
                  f'{SCALE_PROBE:g} changes the outputs by {np.sqrt(change):.2g} of their '
                  f'scale, below the noise visibility ({np.sqrt(self.ident_ratio * noise):.2g})'
                  f'; determined are {determined_combinations(params)}')
        if values:
            reason += (f'. Given the nominal masses (the normalisation of effect_params) the '
                       f'fitted values are {", ".join(values)}; only their ratios to one '
                       f'another and to the nominal (scale) are determined')
        self.ambiguities_.append({
            'candidates': tuple(f'scale:{n}' for n in scaled),
            'reason': reason,
            'separating_test': ('a recording with a known force: actuator force commands at '
                                'a known gain (a force step or chirp), or a static test with '
                                'a known added mass'),
            'given_nominal_masses': given})

    # -- main ------------------------------------------------------------------------------
    def fit(self, train: Sequence[Trace], holdout: Sequence[Trace]) -> GapDiagnosis:
        """
        Diagnose the gap; return ``self`` with the fitted attributes set.

        Raises
        ------
        DiagnosisError
            Without at least one train and one holdout recording.
        """
        t_start = _time.perf_counter()
        rng = np.random.default_rng(self.seed)
        state = nominal = self._prepare(train, holdout)
        self.gap_beyond_noise_, excess, ratio, z = self._gap(state)
        self.unidentifiable_ = {}
        # guide_friction (a rig's plates on their guides) only for recordings at standstill.
        stationary = all(float(np.max(np.abs(np.nan_to_num(t.speed)), initial=0.0)) < 1e-6
                         for t in list(train) + list(holdout))
        self.candidates_ = get_candidates(self.candidates, self.params, stationary)
        identifiable = self._identifiability(state, self.candidates_)
        noise = sum(r.noise_energy for r in state.train + state.holdout)
        self.gap_test_ = {'test': 'energy', 'ratio': ratio, 'z_energy': z,
                          'noise_error': state.noise_sd / max(noise, 1e-300),
                          # Its own random stream: the bootstrap's draws stay as they were.
                          'inputs_p': self._follows_inputs(
                              state, np.random.default_rng([self.seed, 1]))}
        self._nominal_excess = excess
        self._structure_fits = None
        if not self.gap_beyond_noise_:
            self._report('testing the residual for structure', 0.0)
            state = self._structure(
                state, [c for c in self.candidates_ if identifiable[c.name]], rng)
        state, last, uncertain = self._forward_selection(state, identifiable, rng)
        self._structure_fits = None
        self._describe_gap_test()
        if len(state.accepted) > 1:
            self._report('re-fitting the accepted effects together', 0.97)
            state = self._backward(self._refit(state), rng)
        state = self._reduce(state, rng, uncertain)
        state = self._friction_or_damper(state, rng, uncertain)
        state = self._without_no_ops(state)
        self.config_ = state.config
        self.accepted_ = tuple(state.accepted)
        self.remaining_gap_ = self._gap(state, REMAINING_ALPHA)[0]
        self.at_bounds_ = {f.candidate.name: list(f.at_bounds.values())
                           for f in state.accepted if f.at_bounds}
        # The verdict holds what is certain: effects accepted as one of an ambiguity stay in
        # the model (its predictions) but not in the verdict.
        certain = [f for f in state.accepted if f.candidate.name not in uncertain]
        self.effect_params_ = {
            f.candidate.name: f.candidate.describe(self.nominal_config, f.values, f.choice)
            for f in certain}
        if not self.gap_beyond_noise_:
            self.verdict_ = []
        elif certain:
            self.verdict_ = [f.candidate.name for f in certain]
        elif uncertain:
            self.verdict_ = []
        else:
            self.verdict_ = self._unexplained()
        # Every fitted value as the final model has it (an effect accepted as one of an
        # ambiguity too: the held-out errors are that model's), before the undetermined are
        # blanked.
        # A named choice (a filter's prototype) too: the model file runs what was fitted.
        self.fitted_params_ = {
            f.candidate.name: dict(
                f.candidate.describe(self.nominal_config, f.values, f.choice),
                **{k: v for k, v in f.choice.items() if isinstance(v, str)})
            for f in state.accepted}
        self._undetermined(state, certain)
        self._scale_ambiguity(state)
        self.ranking_ = self._ranking(last, identifiable)
        self.errors_ = self._errors(nominal, state)
        self.seconds_ = _time.perf_counter() - t_start
        self._report('done', 1.0)
        return self

    def _unexplained(self) -> list[str]:
        """
        Return the verdict for a gap that no candidate explains: ``['unexplained']`` or ``[]``.

        Shown by the structure test, the gap is one a candidate's fit removes from the holdout
        recordings, a dependence on the inputs. Shown by the energy test alone, it rests on the
        noise floor, an estimate: a coloured noise misestimated by a few per cent exceeds it as
        an unmodelled effect would. Such an excess must also follow the excitation
        (:meth:`_follows_inputs` on the nominal model, ``gap_test_['inputs_p']``, one-sided at
        :data:`ALPHA`) to be called a gap; otherwise the verdict is ``[]``,
        ``gap_beyond_noise_`` is False and a last step says why. Shown by the inputs test
        alone, the gap is a dependence on the inputs of no certain size: it lets a candidate
        explain a gap too small for the other two tests, but with none accepted there is no
        evidence of an unmodelled effect beyond the noise (a parameter off its rating by less
        than :data:`NOMINAL_TOLERANCE` makes such a residual), and the verdict is ``[]``.
        """
        test = self.gap_test_
        p = test['inputs_p']
        if test['test'] == 'inputs':
            reason = (f'the residual follows the excitation (p = {p:.2g} over {SHIFTS} circular '
                      f'shifts, against {GAP_ALPHA:.3g}) but its energy is within the noise '
                      f'(z = {test["z_energy"]:.2f}) and no candidate explains it: a '
                      f'dependence on the inputs of no certain size, such as a parameter off '
                      f'its rating by less than {NOMINAL_TOLERANCE:.0%}, is not an unmodelled '
                      f'effect')
        elif test['test'] != 'energy' or p is None or p <= ALPHA:
            return ['unexplained']
        else:
            reason = (f'no candidate explains the residual energy ({test["ratio"]:.3g} times '
                      f'the noise energy, z = {test["z_energy"]:.2f}), and its blocks do not '
                      f'follow the excitation (p = {p:.2g} over {SHIFTS} circular shifts, '
                      f'against {ALPHA:g}): an excess spread evenly in time is a misestimated '
                      f'noise floor, not an unmodelled effect')
        self.gap_beyond_noise_ = False
        test['test'] = 'none'
        self.steps_.append(Step(len(self.steps_) + 1, (), False, self._nominal_excess, {}, None,
                                f'no gap: {reason}'))
        return []

    @staticmethod
    def _errors(nominal: _State, final: _State) -> dict:
        """Return the per-recording and overall errors of the nominal and the final model."""
        out: dict = {'train': [], 'holdout': []}
        every = nominal.train + nominal.holdout
        for rec, nom, fin in zip(every, nominal.outputs, final.outputs):
            before, ch_before = rec.nrmse(nom)
            after, ch_after = rec.nrmse(fin)
            energy = [float(np.mean(rec.sample_energy(o))) for o in (nom, fin)]
            excess = [float(np.sqrt(max(e - rec.noise_energy, 0.0))) for e in energy]
            out[rec.role].append({'index': rec.index, 'label': rec.label,
                                  'nrmse_before': before, 'nrmse_after': after,
                                  'excess_before': excess[0], 'excess_after': excess[1],
                                  'energy_before': energy[0], 'energy_after': energy[1],
                                  'noise_energy': rec.noise_energy,
                                  'noise_nrmse': float(np.sqrt(rec.noise_energy)),
                                  'channels_before': ch_before, 'channels_after': ch_after,
                                  'active': [n for n, a in zip(rec.names, rec.active) if a],
                                  'noise': dict(zip(rec.names, map(float, rec.noise))),
                                  'scale': dict(zip(rec.names, map(float, rec.scale)))})
        overall = {}
        for role in ('train', 'holdout'):
            for key in ('nrmse', 'excess'):
                name = role if key == 'nrmse' else f'{role}_excess'
                overall[f'{name}_before'] = float(np.mean([e[f'{key}_before']
                                                           for e in out[role]]))
                overall[f'{name}_after'] = float(np.mean([e[f'{key}_after']
                                                          for e in out[role]]))
        out['overall'] = overall
        return out

    def predict(self, trace: Trace) -> Trace:
        """Return the final model's prediction (nominal plus accepted effects) on ``trace``."""
        if not hasattr(self, 'config_'):
            raise DiagnosisError('call fit() before predict()')
        return plant.predict(trace, self.config_, self.layout)

    def predict_nominal(self, trace: Trace) -> Trace:
        """Return the nominal model's prediction on ``trace``."""
        return plant.predict(trace, self.nominal_config, self.layout)


@dataclasses.dataclass(frozen=True, eq=False)
class _State:
    """The model during the selection: recordings, the current config and its outputs."""

    train: list
    holdout: list
    config: PlantConfig
    outputs: list
    energies: np.ndarray
    accepted: tuple = ()
    nominal: PlantConfig | None = None
    #: Upper bound of the holdout noise energy set by the structure test (None: the estimate).
    noise_cap: float | None = None
    #: Standard error of the recordings' summed noise energy (:func:`noise_energy_sd`).
    noise_sd: float = 0.0

    def __post_init__(self) -> None:
        """Remember the nominal configuration."""
        if self.nominal is None:
            object.__setattr__(self, 'nominal', self.config)

    @property
    def holdout_before(self) -> tuple:
        """Per-sample holdout energies of the current model."""
        n = len(self.train)
        return tuple(rec.sample_energy(o) for rec, o in zip(self.holdout, self.outputs[n:]))

    @property
    def holdout_noise(self) -> float:
        """Sum of the holdout noise energies (at most ``noise_cap``)."""
        noise = float(sum(rec.noise_energy for rec in self.holdout))
        return noise if self.noise_cap is None else min(noise, self.noise_cap)

    def with_effect(self, trial: Trial) -> _State:
        """Return the state with the trial's model (its effect and the ones before) accepted."""
        return dataclasses.replace(self, config=trial.config, outputs=list(trial.outputs),
                                   energies=trial.energies,
                                   accepted=tuple(trial.accepted) + (trial.fit,))


__all__ = ['ALPHA', 'GAP_ALPHA', 'MAX_PAIRS', 'MIN_POOL_GAIN', 'NOMINAL_TOLERANCE',
           'REMAINING_ALPHA', 'SCALED_UNITS', 'SCALE_PROBE', 'SHIFTS', 'Fit', 'GapDiagnosis',
           'Step', 'Trial', 'determined_combinations', 'near_nominal', 'noise_energy_sd',
           'relative_change', 'scaled_config']
