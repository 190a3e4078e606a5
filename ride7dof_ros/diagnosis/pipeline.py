# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The whole gap diagnosis as one call that returns one typed result.

:func:`diagnose` measures the repeatability of repeated tests
(:mod:`~ride7dof_ros.diagnosis.repeats`), fits the estimator
(:class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis`) on train and holdout traces from the
datasheet and, when that search ends at a bound, calibrates the linear model jointly
(:mod:`~ride7dof_ros.diagnosis.calibration`) and searches again on top of it, predicts with
the nominal and the final model, localises the residuals
(:func:`~ride7dof_ros.diagnosis.localization.localize`) and returns a
:class:`DiagnosisResult`: frozen dataclasses holding the verdict, the ranking, the selection
steps, the localisation, the per-recording errors, the fitted effect parameters and the
ambiguities. Every error in it is the one definition of :mod:`ride7dof_ros.diagnosis.metrics`
as the estimator computes it; :mod:`ride7dof_ros.diagnosis.report` only renders the result and
``ride7dof gap`` only reads the recordings, calls :func:`diagnose` and prints.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis.calibration import Calibration, CalibrationResult
from ride7dof_ros.diagnosis.candidates import rating
from ride7dof_ros.diagnosis.localization import Localization, localize
from ride7dof_ros.diagnosis.repeats import Repeatability, repeatability
from ride7dof_ros.diagnosis.selection import JOINT_TOP, Fit, GapDiagnosis, Step
from ride7dof_ros.errors import DiagnosisError


@dataclasses.dataclass(frozen=True, eq=False)
class RecordingResult:
    """
    One recording's errors before and after the accepted effects.

    Attributes
    ----------
    name : str
        The recording's name (its path for the CLI).
    role : str
        ``'train'`` or ``'holdout'``.
    before, after : float
        NRMSE (mean over the active channels) of the nominal and of the final model.
    excess_before, excess_after : float
        Normalised RMS beyond the noise, ``sqrt(max(E - E_n, 0))``.
    energy_before, energy_after, noise_energy : float
        Mean squared normalised residual over the active channels (``E``) and what the
        sensor noise gives (``E_n``).
    channels : dict of str to tuple of float
        Per channel NRMSE ``(before, after)``.
    noise, scale : dict of str to float
        Per channel noise std and scale (channel units) the errors use.
    localization : dict
        Where this recording's nominal residual lies (``per_recording`` entry of
        :func:`~ride7dof_ros.diagnosis.localization.localize`).
    measured, nominal, fitted : Trace
        The recording and the two models' predictions of it.
    """

    name: str
    role: str
    before: float
    after: float
    excess_before: float
    excess_after: float
    energy_before: float
    energy_after: float
    noise_energy: float
    channels: Mapping[str, tuple[float, float]]
    noise: Mapping[str, float]
    scale: Mapping[str, float]
    localization: Mapping[str, Any]
    measured: Trace
    nominal: Trace
    fitted: Trace

    @property
    def shrink(self) -> float:
        """Return ``1 - after / before`` (0 when the nominal error is 0)."""
        return 1.0 - self.after / self.before if self.before > 0 else 0.0

    @property
    def excess_shrink(self) -> float | None:
        """Return the share of the energy beyond noise removed, None when none is beyond it."""
        return excess_shrink(self.energy_before, self.energy_after, self.noise_energy)

    def to_dict(self) -> dict[str, Any]:
        """Return the ``errors`` entry of ``report.json`` (INTERFACE keys and more)."""
        return {'name': self.name, 'before': self.before, 'after': self.after,
                'shrink': self.shrink, 'energy_before': self.energy_before,
                'energy_after': self.energy_after, 'noise_energy': self.noise_energy,
                'excess_before': self.excess_before, 'excess_after': self.excess_after,
                'excess_shrink': self.excess_shrink,
                'channels': {c: {'before': b, 'after': a} for c, (b, a) in self.channels.items()},
                'samples': len(self.measured.time), 'duration_s': float(self.measured.time[-1]),
                'rate_hz': float(self.measured.rate_hz), 'start_ns': int(self.measured.start_ns)}


def excess_shrink(before: float, after: float, noise: float) -> float | None:
    """Return the share of the energy beyond noise removed, None when none is beyond noise."""
    if before <= noise:
        return None
    return 1.0 - max(after - noise, 0.0) / (before - noise)


@dataclasses.dataclass(frozen=True)
class PooledErrors:
    """
    Errors over the recordings of one role.

    Attributes
    ----------
    before, after : float
        Mean NRMSE over the recordings.
    excess_shrink : float or None
        Share of the summed energy beyond noise removed.
    channels : dict of str to tuple of float
        Mean per-channel NRMSE ``(before, after)``.
    """

    before: float
    after: float
    excess_shrink: float | None
    channels: Mapping[str, tuple[float, float]]

    @property
    def shrink(self) -> float:
        """Return ``1 - after / before`` (0 when the nominal error is 0)."""
        return 1.0 - self.after / self.before if self.before > 0 else 0.0

    @classmethod
    def of(cls, recordings: Sequence[RecordingResult]) -> PooledErrors:
        """Pool recordings (means of NRMSE, sums of energies)."""
        channels = {}
        for c in recordings[0].channels:
            values = [r.channels[c] for r in recordings if c in r.channels]
            channels[c] = (float(np.mean([v[0] for v in values])),
                           float(np.mean([v[1] for v in values])))
        return cls(before=float(np.mean([r.before for r in recordings])),
                   after=float(np.mean([r.after for r in recordings])),
                   excess_shrink=excess_shrink(sum(r.energy_before for r in recordings),
                                               sum(r.energy_after for r in recordings),
                                               sum(r.noise_energy for r in recordings)),
                   channels=channels)

    def to_dict(self) -> dict[str, Any]:
        """Return the ``<role>_pooled`` entry of ``report.json``."""
        return {'before': self.before, 'after': self.after, 'shrink': self.shrink,
                'excess_shrink': self.excess_shrink,
                'channels': {c: {'before': b, 'after': a} for c, (b, a) in self.channels.items()}}


@dataclasses.dataclass(frozen=True)
class CandidateResult:
    """
    One candidate as tried in the first selection round (a ``ranking`` entry).

    Attributes
    ----------
    effect : str
        INTERFACE effect name.
    params : dict of str to float
        Fitted parameters in SI units (see the candidate's notes).
    train_nrmse_before, train_nrmse_after, holdout_nrmse_before, holdout_nrmse_after : float
        Mean NRMSE of the current and the candidate model; None when not fitted.
    gain : float or None
        Share of the holdout excess energy the candidate removes.
    gain_ci : tuple of float or None
        Its 5-95 % bootstrap interval.
    identifiable : bool
        Whether the recordings could reveal it at all.
    accepted : bool
        Whether the verdict holds it.
    n_params : int
        Fitted parameters (a discrete choice counts as one).
    round : int
        Selection round.
    seconds : float or None
        Time its fit took (s).
    reason : str
        Why it was not fitted (unidentifiable), else empty.
    at_bound : tuple of str
        Parameters fitted at the edge of their search range, described.
    outside_range : tuple of str
        Parameters fitted beyond their physical range but inside the search, described.
    units : dict of str to str
        SI unit of each parameter.
    nominal : dict of str to float
        Each parameter's no-effect value (the nominal vehicle's for ``parameter:<name>``).
    """

    effect: str
    params: Mapping[str, float]
    train_nrmse_before: float | None = None
    train_nrmse_after: float | None = None
    holdout_nrmse_before: float | None = None
    holdout_nrmse_after: float | None = None
    gain: float | None = None
    gain_ci: tuple[float, float] | None = None
    identifiable: bool = True
    accepted: bool = False
    n_params: int = 0
    round: int = 1
    seconds: float | None = None
    reason: str = ''
    at_bound: tuple[str, ...] = ()
    outside_range: tuple[str, ...] = ()
    units: Mapping[str, str] = dataclasses.field(default_factory=dict)
    nominal: Mapping[str, float | None] = dataclasses.field(default_factory=dict)

    @classmethod
    def from_entry(cls, entry: Mapping[str, Any]) -> CandidateResult:
        """Build from an estimator ranking entry (:attr:`GapDiagnosis.ranking_`)."""
        names = {f.name for f in dataclasses.fields(cls)}
        values = {k: v for k, v in entry.items() if k in names}
        for key in ('gain_ci', 'at_bound', 'outside_range'):
            if values.get(key) is not None:
                values[key] = tuple(values[key])
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """Return the ``ranking`` entry of ``report.json``."""
        out = dataclasses.asdict(self)
        out['gain_ci'] = list(self.gain_ci) if self.gain_ci is not None else None
        out['at_bound'] = list(self.at_bound)
        out['outside_range'] = list(self.outside_range)
        return out


@dataclasses.dataclass(frozen=True)
class Ambiguity:
    """
    Candidates these recordings cannot tell apart.

    Attributes
    ----------
    candidates : tuple of str
        Effect names (or parameter combinations).
    reason : str
        Why they are indistinguishable, with the numbers.
    separating_test : str
        A recording that would separate them.
    given_nominal_masses : dict
        For the scale ambiguity, the absolute fitted values that ``effect_params`` gives
        under the normalisation of the nominal masses (``{'effect.parameter': value}``, SI units);
        empty otherwise (and then left out of ``report.json``).
    """

    candidates: tuple[str, ...]
    reason: str
    separating_test: str
    given_nominal_masses: dict = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Return the ``ambiguities`` entry of ``report.json``."""
        out = {'candidates': list(self.candidates), 'reason': self.reason,
               'separating_test': self.separating_test}
        if self.given_nominal_masses:
            out['given_nominal_masses'] = dict(self.given_nominal_masses)
        return out


@dataclasses.dataclass(frozen=True, eq=False)
class DiagnosisResult:
    """
    Everything a gap diagnosis found; :mod:`~ride7dof_ros.diagnosis.report` renders it.

    Attributes
    ----------
    verdict : tuple of str
        Accepted effects, best first; ``()`` for no gap beyond noise; ``('unexplained',)``.
    gap_beyond_noise : bool
        Whether the nominal model's residual exceeds the sensor noise.
    gap_test : dict
        How that was decided (:attr:`GapDiagnosis.gap_test_`).
    ranking : tuple of CandidateResult
        Every candidate, best first.
    steps : tuple of Step
        The forward-selection rounds.
    localization : Localization
        Where the nominal residual lies on the train recordings (``per_recording`` covers the
        holdout recordings too, with a ``set`` key).
    remaining_localization : Localization or None
        The same for the final model when an effect is accepted.
    recordings : tuple of RecordingResult
        Train recordings first, then holdout.
    effect_params : dict
        ``{effect: {name: value}}`` of every accepted effect, SI units.
    ambiguities : tuple of Ambiguity
        What these recordings cannot tell apart.
    unidentifiable : dict of str to str
        Effect -> why the recordings cannot reveal it.
    noise_floor : dict of str to float
        Per channel noise std, median over the train recordings (channel units).
    vehicle : VehicleParams
        The nominal vehicle.
    seconds : float
        Time the estimator's fit took (s).
    inputs : dict
        What the diagnosis was asked (names, candidates, max_effects).
    calibration : CalibrationResult or None
        The joint re-identification of the linear model, when it ran (:func:`diagnose`).
    repeatability : Repeatability or None
        The run-to-run spread of repeated tests among the recordings.
    fitted_params : dict
        ``effect_params`` with every value a number, as the final model has it (the model
        file's), also where the recordings do not determine it.
    """

    verdict: tuple[str, ...]
    gap_beyond_noise: bool
    gap_test: Mapping[str, Any]
    ranking: tuple[CandidateResult, ...]
    steps: tuple[Step, ...]
    localization: Localization
    remaining_localization: Localization | None
    recordings: tuple[RecordingResult, ...]
    effect_params: Mapping[str, Mapping[str, float]]
    ambiguities: tuple[Ambiguity, ...]
    unidentifiable: Mapping[str, str]
    noise_floor: Mapping[str, float]
    vehicle: VehicleParams
    seconds: float
    inputs: Mapping[str, Any]
    calibration: CalibrationResult | None = None
    repeatability: Repeatability | None = None
    fitted_params: Mapping[str, Mapping[str, float]] = dataclasses.field(default_factory=dict)

    def role(self, role: str) -> tuple[RecordingResult, ...]:
        """Return the recordings of ``'train'`` or ``'holdout'``."""
        return tuple(r for r in self.recordings if r.role == role)

    def pooled(self, role: str) -> PooledErrors | None:
        """Return the pooled errors of a role (None without recordings)."""
        recs = self.role(role)
        return PooledErrors.of(recs) if recs else None

    def errors(self) -> dict[str, Any]:
        """Return the ``errors`` key of ``report.json``."""
        out: dict[str, Any] = {}
        for role in ('train', 'holdout'):
            out[role] = [r.to_dict() for r in self.role(role)]
            pooled = self.pooled(role)
            out[f'{role}_pooled'] = pooled.to_dict() if pooled is not None else {}
        return out


def _recording_results(diagnosis: GapDiagnosis, train: Sequence[Trace],
                       holdout: Sequence[Trace], names: Sequence[str],
                       localization: Sequence[Mapping[str, Any]],
                       datasheet: GapDiagnosis | None = None) -> tuple[RecordingResult, ...]:
    """
    Return every recording's errors and traces; ``before`` is ``datasheet``'s nominal model.

    ``datasheet`` is the search from the datasheet when ``diagnosis`` ran from a calibrated
    model: its errors before (and its nominal prediction) are the datasheet's.
    """
    errors = _errors_from(diagnosis, datasheet)
    errors = errors['train'] + errors['holdout']
    nominal_of = datasheet if datasheet is not None else diagnosis
    out = []
    for trace, name, err, loc in zip(list(train) + list(holdout), names, errors, localization):
        channels = {c: (float(b), float(err['channels_after'][c]))
                    for c, b in err['channels_before'].items()}
        out.append(RecordingResult(
            name=name, role='train' if len(out) < len(train) else 'holdout',
            before=err['nrmse_before'], after=err['nrmse_after'],
            excess_before=err['excess_before'], excess_after=err['excess_after'],
            energy_before=err['energy_before'], energy_after=err['energy_after'],
            noise_energy=err['noise_energy'], channels=channels, noise=dict(err['noise']),
            scale=dict(err['scale']), localization=dict(loc), measured=trace,
            nominal=nominal_of.predict_nominal(trace), fitted=diagnosis.predict(trace)))
    return tuple(out)


def _errors_from(diagnosis: GapDiagnosis, datasheet: GapDiagnosis | None) -> dict:
    """Return ``diagnosis.errors_`` with the ``*_before`` figures of ``datasheet``'s nominal."""
    if datasheet is None:
        return diagnosis.errors_
    out: dict = {}
    for role in ('train', 'holdout'):
        out[role] = [{**after, **{k: v for k, v in before.items() if k.endswith('_before')}}
                     for after, before in zip(diagnosis.errors_[role], datasheet.errors_[role])]
    out['overall'] = {**diagnosis.errors_['overall'],
                      **{k: v for k, v in datasheet.errors_['overall'].items()
                         if k.endswith('_before')}}
    return out


def needs_calibration(diagnosis: GapDiagnosis, floor: Repeatability | None) -> list[str]:
    """
    Return why the search from the datasheet calls for a joint calibration (empty: it does not).

    A bound is evidence, not an answer: the first round's best candidate, or an accepted effect,
    fitted at the edge of its range says that no one family added to the datasheet describes
    the gap. So does a gap no candidate explains, and, on recordings whose repeats differ by
    more than their sensor noise (a real rig), a held-out error still beyond that spread with
    a residual beyond the noise; repeats alike within their noise (an emulator's) leave that to
    the noise tests.
    """
    if not diagnosis.gap_beyond_noise_:
        return []
    why = []
    first = [e for e in diagnosis.ranking_ if e.get('round') == 1 and e.get('identifiable')]
    if first and first[0].get('at_bound'):
        why.append(f'the best single candidate, {first[0]["effect"]}, fits at a bound '
                   f'({"; ".join(first[0]["at_bound"])})')
    for name, bounds in diagnosis.at_bounds_.items():
        why.append(f'{name} was accepted at a bound ({"; ".join(bounds)})')
    if list(diagnosis.verdict_) == ['unexplained']:
        why.append('no candidate explains the gap')
    after = diagnosis.errors_['overall']['holdout_after']
    noise = float(np.mean([e['noise_nrmse'] for e in diagnosis.errors_['holdout']]))
    if (floor is not None and floor.nrmse > noise and diagnosis.remaining_gap_
            and after > floor.nrmse):
        why.append(f'the held-out error {after:.3g} is beyond the repeatability '
                   f'{floor.nrmse:.3g}')
    return why


def is_rating(name: str) -> bool:
    """
    Return whether a family is one of the calibration's own ratings, not an effect beside them.

    Parameter errors, the payload (a mass change) and the tire damping.
    """
    return name.startswith('parameter:') or name in ('payload', 'tire_damping')


def joint_effects(diagnosis: GapDiagnosis) -> list[Fit]:
    """
    Return the effects a calibration tries jointly with the ratings: the first round's best.

    The :data:`~ride7dof_ros.diagnosis.selection.JOINT_TOP` families of highest holdout gain in
    the first round of the search from the datasheet, at their fitted values, but parameter
    errors and payloads (the calibration's own ratings), families with a discrete choice and
    the tire damping (a rating of the calibration).
    """
    by_name = {c.name: c for c in diagnosis.candidates_}
    first = sorted((e for e in diagnosis.ranking_ if e.get('round') == 1
                    and e.get('identifiable') and e['effect'] in by_name),
                   key=lambda e: -e['gain'])
    out = []
    for entry in first:
        cand = by_name[entry['effect']]
        if is_rating(cand.name) or cand.choices:
            continue
        try:
            values = tuple(float(entry['params'][n]) for n in cand.names)
        except (KeyError, TypeError):
            continue
        out.append(Fit(cand, values, {}, 0.0))
        if len(out) == JOINT_TOP:
            break
    return out


def calibrate(diagnosis: GapDiagnosis, train: Sequence[Trace], holdout: Sequence[Trace],
              params: VehicleParams, *, seed: int = 0, n_jobs: int | None = None,
              progress: Callable[[str, float], None] | None = None) -> CalibrationResult:
    """
    Return the best calibration: the linear model alone or with one of the first round's best.

    A viscous damper fitted where the rig has friction takes the wrong value, and no friction
    fitted on top of it then helps: so the ratings are also re-identified jointly with each of
    :func:`joint_effects` (from the linear calibration's ratings; in ``n_jobs`` forked worker
    processes, the estimator's default), and the calibration of largest held-out gain among
    those that are kept (warranted) wins; none kept: the linear one, which says why.
    """
    linear = Calibration(params, seed=seed, progress=progress).fit(train, holdout).result_
    start = [p.value for p in linear.params]
    jobs = [Calibration(params, effects=[fit], start=start, seed=seed)
            for fit in joint_effects(diagnosis)]
    if progress is not None and jobs:
        progress('calibrating the linear model with '
                 + ', '.join(job.effects[0].candidate.name for job in jobs), 0.5)
    workers = min(n_jobs if n_jobs is not None else diagnosis.n_jobs, len(jobs))
    best = linear
    for other in _fit_all(jobs, train, holdout, workers):
        if other.warranted and (not best.warranted or other.criterion['holdout_gain']
                                > best.criterion['holdout_gain']):
            best = other
    return best


_JOBS: dict = {}


def _fit_one(index: int) -> CalibrationResult:
    """Fit one calibration in a forked worker (its effects' build functions do not pickle)."""
    job = _JOBS['jobs'][index]
    return job.fit(_JOBS['train'], _JOBS['holdout']).result_


def _fit_all(jobs: Sequence[Calibration], train, holdout, workers: int) -> list:
    """Return the results of ``jobs``, in forked worker processes when there are two or more."""
    if workers > 1 and 'fork' in multiprocessing.get_all_start_methods():
        _JOBS.update(jobs=list(jobs), train=list(train), holdout=list(holdout))
        try:
            with multiprocessing.get_context('fork').Pool(workers) as pool:
                return pool.map(_fit_one, range(len(jobs)))
        finally:
            _JOBS.clear()
    return [job.fit(train, holdout).result_ for job in jobs]


def _polish(calibration: CalibrationResult, on_top: GapDiagnosis, train: Sequence[Trace],
            holdout: Sequence[Trace], params: VehicleParams, *, seed: int,
            n_jobs: int | None, progress: Callable[[str, float], None] | None,
            ) -> tuple[CalibrationResult, GapDiagnosis]:
    """
    Return the calibration and the search on top of it, re-fitted with the effects it found.

    The ratings were re-identified without the effects found on top of them (or with another
    family, since dropped): an effect the calibration lacked pulls its ratings (a damper
    stands in for friction), so they are re-identified once more jointly with the accepted
    effects, from the calibrated values, and those effects searched for again on top. The
    polished pair is kept when it predicts the holdout recordings better.
    """
    effects = [f for f in on_top.accepted_ if not is_rating(f.candidate.name)]
    if not effects:
        return calibration, on_top
    if progress is not None:
        progress('re-identifying the ratings with '
                 + ', '.join(f.candidate.name for f in effects), 0.9)
    polished = Calibration(params, effects=effects, start=[p.value for p in calibration.params],
                           seed=seed).fit(train, holdout).result_
    if not polished.warranted:
        return calibration, on_top
    again = GapDiagnosis(params=polished.vehicle, actuator_gain=polished.actuator_gain,
                         candidates=[f.candidate.name for f in on_top.accepted_],
                         max_effects=on_top.max_effects, seed=seed, n_jobs=n_jobs,
                         floor_nrmse=on_top.floor_nrmse, calibrated=True).fit(train, holdout)
    if (again.errors_['overall']['holdout_after']
            < on_top.errors_['overall']['holdout_after']):
        return polished, again
    return calibration, on_top


def _verdict_on_top(calibration: CalibrationResult, on_top: GapDiagnosis) -> tuple[str, ...]:
    """Return the verdict of a calibrated model: its ratings that are off, then the effects."""
    names = list(calibration.named)
    names += [v for v in on_top.verdict_ if v not in names]
    return tuple(names)


def _effect_params_on_top(calibration: CalibrationResult, on_top: GapDiagnosis,
                          params: VehicleParams, fitted: bool = False) -> dict:
    """Return ``effect_params`` of a calibrated model: absolute values, ratios to the datasheet."""
    out: dict = {}
    for p in calibration.params:
        if p.verdict_name not in calibration.named:
            continue
        if p.name == 'actuator_gain':
            out['actuator_gain'] = {'gain': p.value}
        elif p.verdict_name == 'tire_damping':
            out['tire_damping'] = {'damping': p.value}
        else:
            out[p.verdict_name] = {p.name: p.value, 'scale': p.value / p.nominal}
    for name, values in (on_top.fitted_params_ if fitted else on_top.effect_params_).items():
        entry = dict(values)
        if name == 'actuator_gain' and entry.get('gain') is not None:
            entry['gain'] = entry['gain'] * calibration.actuator_gain
        elif name.startswith('parameter:') and entry.get('scale') is not None:
            field = name.split(':', 1)[1]
            value = entry.get(field)
            nominal = rating(params, field)
            if value is not None and nominal:
                entry['scale'] = value / nominal
        out[name] = entry
    return out


def diagnose(train: Sequence[Trace], holdout: Sequence[Trace], *,
             train_names: Sequence[str] | None = None,
             holdout_names: Sequence[str] | None = None,
             params: VehicleParams | None = None, candidates: Sequence[str] | None = None,
             max_effects: int = 3, progress: Callable[[str, float], None] | None = None,
             seed: int = 0, n_jobs: int | None = None,
             inputs: Mapping[str, Any] | None = None) -> DiagnosisResult:
    """
    Diagnose the gap between recordings and the nominal model.

    Parameters
    ----------
    train, holdout : sequence of Trace
        Recordings the candidates are fitted on, and scored on.
    train_names, holdout_names : sequence of str, optional
        Names for the report (``train 1`` ... by default).
    params : VehicleParams, optional
        The nominal vehicle.
    candidates : sequence of str, optional
        Effect names to try (all by default). With all of them, a search from the datasheet
        that calls for it (:func:`needs_calibration`) is followed by a joint calibration of the
        linear model (:func:`calibrate`) and the search on top of it; the better on the
        holdout recordings is the result.
    max_effects : int
        Most effects accepted together.
    progress : callable, optional
        ``progress(message, fraction)``.
    seed, n_jobs : int
        Bootstrap seed and worker processes of the estimator.
    inputs : mapping, optional
        Extra entries for :attr:`DiagnosisResult.inputs`.

    Raises
    ------
    DiagnosisError
        Without train or holdout recordings, for a name count that does not match, an
        unknown candidate or a bad ``max_effects``.
    """
    params = params if params is not None else VehicleParams()
    train, holdout = list(train), list(holdout)
    train_names = (list(train_names) if train_names is not None
                   else [f'train {i + 1}' for i in range(len(train))])
    holdout_names = (list(holdout_names) if holdout_names is not None
                     else [f'holdout {i + 1}' for i in range(len(holdout))])
    if len(train_names) != len(train) or len(holdout_names) != len(holdout):
        raise DiagnosisError(f'{len(train_names)} train and {len(holdout_names)} holdout names '
                             f'for {len(train)} and {len(holdout)} recordings')

    def stage(message: str, fraction: float) -> None:
        if progress is not None:
            progress(message, 0.9 * fraction)

    floor = repeatability(train + holdout, train_names + holdout_names)
    floor_nrmse = floor.nrmse if floor is not None else None
    diagnosis = GapDiagnosis(params=params, candidates=candidates, max_effects=max_effects,
                             progress=stage, seed=seed, n_jobs=n_jobs, floor_nrmse=floor_nrmse)
    diagnosis.fit(train, holdout)
    datasheet, calibration = None, None
    # A search restricted to some candidates is the user's question: no rating beyond them.
    why = needs_calibration(diagnosis, floor) if candidates is None else []
    if why:
        calibration = calibrate(diagnosis, train, holdout, params, seed=seed, n_jobs=n_jobs,
                                progress=stage)
        chosen = False
        if calibration.warranted:
            on_top = GapDiagnosis(params=calibration.vehicle,
                                  actuator_gain=calibration.actuator_gain,
                                  candidates=candidates, max_effects=max_effects,
                                  progress=stage, seed=seed, n_jobs=n_jobs,
                                  floor_nrmse=floor_nrmse, calibrated=True).fit(train, holdout)
            calibration, on_top = _polish(calibration, on_top, train, holdout, params,
                                          seed=seed, n_jobs=n_jobs, progress=stage)
            greedy = diagnosis.errors_['overall']['holdout_after']
            calibrated = on_top.errors_['overall']['holdout_after']
            chosen = calibrated < greedy
            note = (f'kept: held-out NRMSE {calibrated:.3g} against {greedy:.3g} for the search '
                    f'from the datasheet' if chosen else
                    f'not kept: the search from the datasheet reaches a held-out NRMSE of '
                    f'{greedy:.3g}, the calibrated model and its effects {calibrated:.3g}')
        else:
            note = 'not kept'
        calibration = dataclasses.replace(
            calibration, warranted=chosen, named=calibration.named if chosen else (),
            reason=f'{calibration.reason} (why: {"; ".join(why)}); {note}')
        if chosen:
            datasheet, diagnosis = diagnosis, on_top
    if progress is not None:
        progress('predicting and localising', 0.9)
    nominal_of = datasheet if datasheet is not None else diagnosis
    nominal_train = [nominal_of.predict_nominal(t) for t in train]
    nominal_holdout = [nominal_of.predict_nominal(t) for t in holdout]
    localization = localize(train, nominal_train, params, names=train_names,
                            beyond_noise=nominal_of.gap_beyond_noise_)
    held = localize(holdout, nominal_holdout, params, names=holdout_names)
    per = ([dict(e, set='train') for e in localization.per_recording]
           + [dict(e, set='holdout') for e in held.per_recording])
    localization = dataclasses.replace(localization, per_recording=per)
    recordings = _recording_results(diagnosis, train, holdout, train_names + holdout_names, per,
                                    datasheet)
    verdict = tuple(diagnosis.verdict_)
    steps = tuple(diagnosis.steps_)
    effect_params = {k: dict(v) for k, v in diagnosis.effect_params_.items()}
    fitted_params = {k: dict(v) for k, v in diagnosis.fitted_params_.items()}
    if datasheet is not None:
        verdict = _verdict_on_top(calibration, diagnosis)
        effect_params = _effect_params_on_top(calibration, diagnosis, params)
        fitted_params = _effect_params_on_top(calibration, diagnosis, params, fitted=True)
        excess = datasheet.errors_['overall']['holdout_excess_before']
        steps = (Step(0, (), True, excess, {}, 'calibration', calibration.reason),) + steps
    elif calibration is not None:
        steps = steps + (Step(len(steps) + 1, tuple(verdict), True, 0.0, {}, None,
                              calibration.reason),)
    remaining = None
    if verdict and verdict != ('unexplained',):
        remaining = localize(train, [r.fitted for r in recordings[:len(train)]], params,
                             names=train_names)
    noise = {}
    for r in recordings[:len(train)]:
        for c, v in r.noise.items():
            noise.setdefault(c, []).append(v)
    every_inputs = {'train': train_names, 'holdout': holdout_names,
                    'candidates': list(candidates) if candidates else 'all',
                    'max_effects': max_effects}
    every_inputs.update(inputs or {})
    return DiagnosisResult(
        verdict=verdict, gap_beyond_noise=bool(nominal_of.gap_beyond_noise_),
        gap_test=dict(nominal_of.gap_test_),
        ranking=tuple(CandidateResult.from_entry(e) for e in diagnosis.ranking_),
        steps=steps, localization=localization,
        remaining_localization=remaining, recordings=recordings,
        effect_params=effect_params,
        ambiguities=tuple(Ambiguity(**a) for a in diagnosis.ambiguities_),
        unidentifiable=dict(diagnosis.unidentifiable_),
        noise_floor={c: float(np.median(v)) for c, v in noise.items()},
        vehicle=params, seconds=float(diagnosis.seconds_) + float(
            datasheet.seconds_ if datasheet is not None else 0.0) + float(
            calibration.seconds if calibration is not None else 0.0), inputs=every_inputs,
        calibration=calibration, repeatability=floor, fitted_params=fitted_params)


__all__ = ['Ambiguity', 'CandidateResult', 'DiagnosisResult', 'PooledErrors', 'RecordingResult',
           'is_rating',
           'diagnose', 'excess_shrink']
