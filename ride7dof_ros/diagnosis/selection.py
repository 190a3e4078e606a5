"""
The gap estimator: fit candidate effects on train recordings, score them on holdout ones.

Method (the numbers are the :class:`GapDiagnosis` keyword defaults):

1. Every recording is compared with the nominal model replayed on its own inputs. Residuals,
   channel scales, noise floors and active channels are those of
   :mod:`ride7dof_ros.diagnosis.metrics`. A recording's *energy* ``E`` is the mean over its
   samples and active channels of the squared normalised residual ``(r_c / s_c)^2``; its
   *noise energy* ``E_n`` the mean of ``(n_c / s_c)^2``.
2. Gap beyond noise: over all recordings, ``sum E > (1 + gap_margin) sum E_n`` and the excess
   ``sqrt(mean(E - E_n))`` (an NRMSE of what noise cannot explain) above ``gap_floor``.
   Otherwise the verdict is ``[]``.
3. Identifiability: each candidate at its ``strong`` value is simulated on every recording;
   when the change of the outputs has less energy than ``ident_ratio`` times the noise energy
   the recordings cannot reveal it: it is reported in ``unidentifiable_`` and not fitted.
4. Fit: the candidate's bounded parameters (searched in a unit cube, log-scaled where the
   family says so) minimise the train energy, from the best points of a coarse grid refined by
   ``scipy.optimize.least_squares`` (trust region reflective, finite differences); discrete
   choices (a filter order) are fitted one by one.
5. Score: the *gain* is the share of the holdout excess energy (``E - E_n`` of the current
   model) the candidate removes; its uncertainty is a 5-95 % interval from a block bootstrap
   over 0.25 s windows of the holdout recordings (resampled within each recording).
6. Rank by gain minus ``param_penalty`` per parameter; a candidate with fewer parameters
   whose gain ties with the best (within its bootstrap interval and :data:`TIE_GAIN`) goes
   first (a delay and a high-cutoff low-pass explain the same data). Accept the first when its
   bootstrap lower bound exceeds ``min_gain_lo``, its gain exceeds ``min_gain`` and it also
   lowers the train energy. Then, with it included at its fitted values, repeat 2-6 for the
   remaining candidates that had a gain above :data:`MIN_POOL_GAIN`, up to ``max_effects``;
   accepted effects are refined once in turn (local search from their values) with the
   others in place at the end.
7. A gap and no accepted candidate: ``['unexplained']``.
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import time as _time
from collections.abc import Callable, Sequence

import numpy as np
import scipy.optimize

from ride7dof_ros.core.sensors import CHANNELS, SensorLayout
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis import metrics, plant
from ride7dof_ros.diagnosis.candidates import Candidate, build, get_candidates
from ride7dof_ros.diagnosis.plant import PlantConfig
from ride7dof_ros.errors import DiagnosisError

#: Length of a bootstrap window (s).
BLOCK_SECONDS = 0.25
#: Bootstrap resamples.
BOOTSTRAP = 400
#: Largest gain deficit (share of the excess) at which a simpler candidate ties with the best.
TIE_GAIN = 0.03
#: Candidates whose gain in a round stays below this are not tried again in the next round.
MIN_POOL_GAIN = 0.02


_WORKER: dict = {}


def _worker_fit(task):
    """Fit one candidate in a forked worker (the recordings come from the parent's memory)."""
    name, config = task
    diag, train = _WORKER['diag'], _WORKER['train']
    t0 = _time.perf_counter()
    values, choice, _ = diag._fit(_WORKER['pool'][name], config, train)
    return name, values, choice, _time.perf_counter() - t0


class _Recording:
    """A measured trace prepared for fast scoring."""

    def __init__(self, trace: Trace, role: str, index: int,
                 peers: Sequence[Trace] = ()) -> None:
        self.trace = trace
        self.role = role
        self.index = index
        self.label = str(trace.meta.get('scenario', f'{role} {index}'))
        names = tuple(c for c in CHANNELS if c in trace.channels)
        if not names:
            raise DiagnosisError(f'{role} recording {index} has no sensor channel of '
                                 f'{", ".join(CHANNELS)}')
        self.names = names
        self.cols = np.array([CHANNELS.index(c) for c in names])
        self.y = trace.matrix(names)
        self.noise = metrics.trace_noise(trace, names, peers)
        self.scale = metrics.scale_from(self.y, self.noise)
        self.active = metrics.active_mask(self.y, self.noise)
        self.noise_energy = float(np.mean((self.noise / self.scale)[self.active] ** 2))
        self.block = max(int(round(BLOCK_SECONDS / trace.dt)), 1)

    def residual(self, out: np.ndarray) -> np.ndarray:
        """Bias-free residual of model outputs (N, 14) against the measurement, (N, C)."""
        return metrics.residual_matrix(self.y, out[:, self.cols])

    def normalised(self, out: np.ndarray) -> np.ndarray:
        """Normalised residual on active channels, NaN set to 0, (N, C_active)."""
        z = self.residual(out)[:, self.active] / self.scale[self.active]
        return np.nan_to_num(z, nan=0.0)

    def sample_energy(self, out: np.ndarray) -> np.ndarray:
        """Per-sample energy: mean over active channels of the squared normalised residual."""
        return np.mean(self.normalised(out) ** 2, axis=1)

    def nrmse(self, out: np.ndarray) -> tuple[float, dict[str, float]]:
        """Overall and per-channel NRMSE (metrics definition) of model outputs."""
        overall, per = metrics.nrmse_matrix(self.residual(out), self.scale, self.active)
        return overall, {name: float(v) for name, v in zip(self.names, per)}


class GapDiagnosis:
    """
    Find which unmodelled effects explain the gap between recordings and the nominal model.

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
    gap_margin, gap_floor : float
        Gap-beyond-noise test (module notes, step 2).
    ident_ratio : float
        Identifiability threshold (step 3).
    min_gain, min_gain_lo, param_penalty : float
        Acceptance rule (step 6).
    seed : int
        Seed of the bootstrap.
    n_jobs : int, optional
        Worker processes for the candidate fits (forked; by default 2 or the core count if
        lower; 1 fits in this process).

    Attributes
    ----------
    verdict_ : list of str
        Accepted effect names, best first; ``[]`` for no gap beyond noise; ``['unexplained']``.
    ranking_ : list of dict
        Every candidate of the first round, best first: ``effect``, ``params``,
        ``train_nrmse_before/after``, ``holdout_nrmse_before/after``, ``gain``, ``gain_ci``,
        ``identifiable``, ``accepted`` (in any round), ``n_params``, ``seconds``.
    steps_ : list of dict
        Forward-selection rounds: ``round``, ``base`` (effects in), ``gap_beyond_noise``,
        ``excess`` , ``tried`` (name -> gain, gain_ci), ``accepted`` (name or None), ``reason``.
    errors_ : dict
        ``train`` and ``holdout``: per recording ``label``, ``nrmse_before``, ``nrmse_after``,
        ``excess_before``, ``excess_after`` (the normalised RMS beyond the noise,
        ``sqrt(max(E - E_n, 0))``), ``noise_nrmse`` (``sqrt(E_n)``), ``channels_before``,
        ``channels_after``; ``overall``: means over the recordings of a role,
        ``train_before``, ``train_after``, ``holdout_before``, ``holdout_after`` (NRMSE) and
        ``train_excess_before`` ... ``holdout_excess_after``.
    unidentifiable_ : dict of str to str
        Effect -> why these recordings cannot reveal it.
    gap_beyond_noise_ : bool
        Whether the nominal model's residual exceeds the noise.
    config_ : PlantConfig
        The final model (nominal plus accepted effects at their fitted values).
    effect_params_ : dict of str to dict
        Fitted parameters of each accepted effect.
    """

    def __init__(self, params: VehicleParams | None = None, layout: SensorLayout | None = None,
                 candidates: Sequence[str] | None = None, max_effects: int = 3,
                 progress: Callable[[str, float], None] | None = None, *,
                 gap_margin: float = 0.08, gap_floor: float = 0.02, ident_ratio: float = 0.05,
                 min_gain: float = 0.5, min_gain_lo: float = 0.35,
                 param_penalty: float = 0.01, seed: int = 0, n_jobs: int | None = None) -> None:
        self.params = params if params is not None else VehicleParams()
        self.layout = layout if layout is not None else SensorLayout()
        self.candidates = get_candidates(candidates)
        if not isinstance(max_effects, int) or max_effects < 1:
            raise DiagnosisError(f'max_effects must be a positive integer, got {max_effects!r}')
        self.max_effects = max_effects
        self.progress = progress
        self.gap_margin = gap_margin
        self.gap_floor = gap_floor
        self.ident_ratio = ident_ratio
        self.min_gain = min_gain
        self.min_gain_lo = min_gain_lo
        self.param_penalty = param_penalty
        self.seed = seed
        self.n_jobs = n_jobs if n_jobs is not None else min(2, os.cpu_count() or 1)

    # -- helpers ---------------------------------------------------------------------------
    def _report(self, message: str, fraction: float) -> None:
        if self.progress is not None:
            self.progress(message, float(min(max(fraction, 0.0), 1.0)))

    def _outputs(self, config: PlantConfig, recs: Sequence[_Recording]) -> list[np.ndarray]:
        return [plant.simulate(rec.trace, config, self.layout) for rec in recs]

    @staticmethod
    def _energy(recs, outs) -> np.ndarray:
        return np.array([float(np.mean(rec.sample_energy(out))) for rec, out in zip(recs, outs)])

    def _gap(self, recs, energies) -> tuple[bool, float]:
        noise = np.array([rec.noise_energy for rec in recs])
        excess = float(np.sqrt(max(float(np.mean(energies - noise)), 0.0)))
        beyond = (energies.sum() > (1.0 + self.gap_margin) * noise.sum()
                  and excess > self.gap_floor)
        return bool(beyond), excess

    def _fit(self, cand: Candidate, base: PlantConfig, train: Sequence[_Recording],
             start: tuple | None = None):
        """
        Return (values, choice, train_energy) minimising the train energy.

        ``start = (values, choice)`` refines from there only (no grid, the choice kept).
        """
        weights = [1.0 / np.sqrt(len(rec.y) * max(int(rec.active.sum()), 1)) for rec in train]

        def vector(config: PlantConfig) -> np.ndarray:
            parts = [rec.normalised(plant.simulate(rec.trace, config, self.layout)).ravel() * w
                     for rec, w in zip(train, weights)]
            return np.concatenate(parts)

        best = None
        choice_keys = list(cand.choices)
        combos = [dict(zip(choice_keys, vals))
                  for vals in itertools.product(*(cand.choices[k] for k in choice_keys))]
        if start is not None:
            combos = [dict(start[1])]
        for choice in combos or [{}]:
            p = len(cand.names)
            if p == 0:
                cost = float(np.sum(vector(build(cand, base, (), choice)) ** 2))
                cand_best = (np.array([]), choice, cost)
            else:
                def fun(unit, choice=choice):
                    return vector(build(cand, base, cand.from_unit(unit), choice))

                if start is not None:
                    starts = [cand.to_unit(start[0])]
                else:
                    levels = {1: 9, 2: 5}.get(p, 3)
                    axis = np.linspace(0.0, 1.0, levels)
                    starts = [np.array(u) for u in itertools.product(axis, repeat=p)]
                    starts.append(cand.to_unit(cand.neutral))
                    starts.append(cand.to_unit(cand.strong))
                costs = [float(np.sum(fun(u) ** 2)) for u in starts]
                order = np.argsort(costs)
                cand_best = None
                for idx in order[:1 if p == 1 else 2]:
                    try:
                        sol = scipy.optimize.least_squares(
                            fun, np.clip(starts[idx], 0.0, 1.0), bounds=(0.0, 1.0),
                            diff_step=1e-3, max_nfev=10 + 5 * p, x_scale=1.0, ftol=1e-4,
                            xtol=1e-4, gtol=1e-8)
                        unit, cost = sol.x, 2.0 * float(sol.cost)
                    except (ValueError, np.linalg.LinAlgError):
                        unit, cost = starts[idx], costs[idx]
                    if cost > costs[idx]:
                        unit, cost = starts[idx], costs[idx]
                    if cand_best is None or cost < cand_best[2]:
                        cand_best = (cand.from_unit(unit), choice, cost)
            if best is None or cand_best[2] < best[2]:
                best = cand_best
        return best

    def _fit_pool(self, pool, config, train, rnd, done, n_work) -> dict:
        """Fit every candidate of ``pool`` on top of ``config``, in worker processes if asked."""
        fits = {}
        jobs = self.n_jobs
        if jobs > 1 and len(pool) > 1 and 'fork' in multiprocessing.get_all_start_methods():
            _WORKER.update(diag=self, train=train, pool={c.name: c for c in pool})
            try:
                with multiprocessing.get_context('fork').Pool(jobs) as workers:
                    tasks = [(c.name, config) for c in pool]
                    for i, (name, values, choice, seconds) in enumerate(
                            workers.imap_unordered(_worker_fit, tasks)):
                        fits[name] = (values, choice, seconds)
                        self._report(f'round {rnd + 1}: fitted {name}',
                                     (done + i + 1) / n_work)
            finally:
                _WORKER.clear()
            return fits
        for i, cand in enumerate(pool):
            self._report(f'round {rnd + 1}: fitting {cand.name}', (done + i) / n_work)
            t0 = _time.perf_counter()
            values, choice, _ = self._fit(cand, config, train)
            fits[cand.name] = (values, choice, _time.perf_counter() - t0)
        return fits

    def _bootstrap(self, holdout, e_before, e_after, noise_energy, rng) -> tuple[float, list]:
        """Gain on the holdout excess energy and its 5-95 % block-bootstrap interval."""
        blocks = []
        for rec, eb, ea in zip(holdout, e_before, e_after):
            n = len(eb)
            nb = max(n // rec.block, 1)
            edges = np.linspace(0, n, nb + 1).astype(int)
            sb = np.add.reduceat(eb, edges[:-1]) / n
            sa = np.add.reduceat(ea, edges[:-1]) / n
            blocks.append((sb, sa))

        def gain(parts):
            before = sum(p[0].sum() for p in parts)
            after = sum(p[1].sum() for p in parts)
            excess = before - noise_energy
            return (before - after) / excess if excess > 0 else 0.0

        point = gain(blocks)
        draws = []
        for _ in range(BOOTSTRAP):
            parts = []
            for sb, sa in blocks:
                idx = rng.integers(0, len(sb), len(sb))
                parts.append((sb[idx], sa[idx]))
            draws.append(gain(parts))
        lo, hi = np.percentile(draws, [5.0, 95.0])
        return float(point), [float(lo), float(hi)]

    # -- main ------------------------------------------------------------------------------
    def fit(self, train: Sequence[Trace], holdout: Sequence[Trace]) -> GapDiagnosis:
        """
        Diagnose the gap; return ``self`` with the fitted attributes set.

        Raises
        ------
        DiagnosisError
            Without at least one train and one holdout recording.
        """
        if not train or not holdout:
            raise DiagnosisError('the diagnosis needs at least one train and one holdout '
                                 'recording')
        t_start = _time.perf_counter()
        rng = np.random.default_rng(self.seed)
        peers = list(train) + list(holdout)
        tr = [_Recording(t, 'train', i, peers) for i, t in enumerate(train)]
        ho = [_Recording(t, 'holdout', i, peers) for i, t in enumerate(holdout)]
        every = tr + ho
        nominal = PlantConfig(params=self.params, imu_position=self.layout.imu_position)
        self._report('replaying the nominal model', 0.0)
        out_nom = self._outputs(nominal, every)
        e_nom = self._energy(every, out_nom)
        gap, excess = self._gap(every, e_nom)
        self.gap_beyond_noise_ = gap

        # Identifiability at the strong value, on every recording.
        self.unidentifiable_ = {}
        identifiable = {}
        for cand in self.candidates:
            choice = {k: v[len(v) // 2] for k, v in cand.choices.items()}
            outs = self._outputs(build(cand, nominal, cand.strong, choice), every)
            change = np.mean([
                np.mean(((o[:, rec.cols] - n[:, rec.cols]) / rec.scale)[:, rec.active] ** 2)
                for rec, o, n in zip(every, outs, out_nom)])
            noise = float(np.mean([rec.noise_energy for rec in every]))
            ok = bool(change > self.ident_ratio * max(noise, 1e-12))
            identifiable[cand.name] = ok
            if not ok:
                self.unidentifiable_[cand.name] = (
                    f'{cand.name}: the recordings lack {cand.needs}; at a clearly present '
                    f'value it would change the outputs by {np.sqrt(change):.2g} of their '
                    f'scale, below the noise ({np.sqrt(noise):.2g})')

        config = nominal
        accepted: list[tuple[Candidate, np.ndarray, dict]] = []
        self.steps_ = []
        ranking: list[dict] = []
        pool = [c for c in self.candidates if identifiable[c.name]]
        out_cur = out_nom
        e_cur = e_nom
        rounds = self.max_effects if gap else 0
        n_work = max(len(pool), 1) * max(rounds, 1)
        done = 0
        for rnd in range(rounds):
            gap_now, excess_now = self._gap(every, e_cur)
            step = {'round': rnd + 1, 'base': [c.name for c, _, _ in accepted],
                    'gap_beyond_noise': gap_now, 'excess': excess_now, 'tried': {},
                    'accepted': None, 'reason': ''}
            self.steps_.append(step)
            if not gap_now:
                step['reason'] = 'the remaining residual is within the noise'
                break
            if not pool:
                step['reason'] = 'no identifiable candidate left'
                break
            results = []
            train_e_cur = e_cur[:len(tr)]
            ho_e_cur = e_cur[len(tr):]
            ho_noise = float(sum(rec.noise_energy for rec in ho))
            ho_before = [rec.sample_energy(o) for rec, o in zip(ho, out_cur[len(tr):])]
            fits = self._fit_pool(pool, config, tr, rnd, done, n_work)
            for cand in pool:
                values, choice, seconds = fits[cand.name]
                t0 = _time.perf_counter() - seconds
                trial = build(cand, config, values, choice)
                outs = self._outputs(trial, every)
                energies = self._energy(every, outs)
                ho_after = [rec.sample_energy(o) for rec, o in zip(ho, outs[len(tr):])]
                g, ci = self._bootstrap(ho, ho_before, ho_after, ho_noise, rng)
                train_gain = float(1.0 - energies[:len(tr)].sum() / train_e_cur.sum())
                res = {
                    'effect': cand.name, 'params': cand.describe(config, values, choice),
                    'train_nrmse_before': float(np.mean([r.nrmse(o)[0] for r, o in
                                                         zip(tr, out_cur[:len(tr)])])),
                    'train_nrmse_after': float(np.mean([r.nrmse(o)[0] for r, o in
                                                        zip(tr, outs[:len(tr)])])),
                    'holdout_nrmse_before': float(np.mean([r.nrmse(o)[0] for r, o in
                                                           zip(ho, out_cur[len(tr):])])),
                    'holdout_nrmse_after': float(np.mean([r.nrmse(o)[0] for r, o in
                                                          zip(ho, outs[len(tr):])])),
                    'gain': g, 'gain_ci': ci, 'train_gain': train_gain,
                    'holdout_energy_gain': float(1.0 - energies[len(tr):].sum()
                                                 / ho_e_cur.sum()),
                    'identifiable': True, 'accepted': False, 'n_params': cand.n_params,
                    'round': rnd + 1, 'seconds': _time.perf_counter() - t0,
                    '_cand': cand, '_values': values, '_choice': choice, '_outs': outs,
                    '_energies': energies}
                results.append(res)
                step['tried'][cand.name] = {'gain': g, 'gain_ci': ci}
                done += 1
            results.sort(key=lambda r: r['gain'] - self.param_penalty * r['n_params'],
                         reverse=True)
            # Parsimony: a candidate with fewer parameters that ties with the best (its gain
            # within the best's bootstrap interval and within TIE_GAIN) goes first.
            top = results[0]
            ties = [r for r in results if r['n_params'] < top['n_params']
                    and r['gain'] >= max(top['gain_ci'][0], top['gain'] - TIE_GAIN)]
            if ties:
                simplest = min(ties, key=lambda r: (r['n_params'], -r['gain']))
                results.remove(simplest)
                results.insert(0, simplest)
            if rnd == 0:
                ranking = results
            best = results[0]
            ok = (best['gain_ci'][0] > self.min_gain_lo and best['gain'] > self.min_gain
                  and best['train_gain'] > 0.0)
            if not ok:
                step['reason'] = (f'best candidate {best["effect"]} removes {best["gain"]:.0%} '
                                  f'of the holdout excess (5 % bound {best["gain_ci"][0]:.0%}),'
                                  f' not enough')
                break
            step['accepted'] = best['effect']
            step['reason'] = (f'{best["effect"]} removes {best["gain"]:.0%} of the holdout '
                              f'excess (5-95 %: {best["gain_ci"][0]:.0%}-'
                              f'{best["gain_ci"][1]:.0%})')
            accepted.append((best['_cand'], best['_values'], best['_choice']))
            config = build(best['_cand'], config, best['_values'], best['_choice'])
            out_cur, e_cur = best['_outs'], best['_energies']
            pool = [r['_cand'] for r in results[1:] if r['gain'] > MIN_POOL_GAIN]
            n_work = done + len(pool) * (rounds - rnd - 1)

        if len(accepted) > 1:
            self._report('re-fitting the accepted effects together', 0.97)
            accepted, config = self._refit(accepted, nominal, tr)
            out_cur = self._outputs(config, every)
        self.config_ = config
        self.effect_params_ = {c.name: c.describe(nominal, v, ch) for c, v, ch in accepted}
        if not gap:
            self.verdict_ = []
        elif accepted:
            self.verdict_ = [c.name for c, _, _ in accepted]
        else:
            self.verdict_ = ['unexplained']
        for res in ranking:
            res['accepted'] = res['effect'] in self.verdict_
            if res['effect'] in self.effect_params_:
                res['params'] = self.effect_params_[res['effect']]
        for cand in self.candidates:
            if not identifiable[cand.name]:
                ranking.append({'effect': cand.name, 'params': {}, 'identifiable': False,
                                'accepted': False, 'gain': None, 'gain_ci': None,
                                'n_params': cand.n_params, 'round': 1,
                                'reason': self.unidentifiable_[cand.name]})
        self.ranking_ = [{k: v for k, v in r.items() if not k.startswith('_')}
                         for r in ranking]
        self.errors_ = self._errors(tr, ho, out_nom, out_cur)
        self.seconds_ = _time.perf_counter() - t_start
        self._report('done', 1.0)
        return self

    def _refit(self, accepted, nominal, train):
        """Re-fit each accepted effect once with the others in place."""
        accepted = list(accepted)
        for i, (cand, values, choice) in enumerate(accepted):
            base = nominal
            for j, (c, v, ch) in enumerate(accepted):
                if j != i:
                    base = build(c, base, v, ch)
            values, choice, _ = self._fit(cand, base, train, start=(values, choice))
            accepted[i] = (cand, values, choice)
        config = nominal
        for c, v, ch in accepted:
            config = build(c, config, v, ch)
        return accepted, config

    @staticmethod
    def _errors(tr, ho, out_nom, out_fin) -> dict:
        out: dict = {'train': [], 'holdout': []}
        for rec, nom, fin in zip(tr + ho, out_nom, out_fin):
            before, ch_before = rec.nrmse(nom)
            after, ch_after = rec.nrmse(fin)
            excess = [float(np.sqrt(max(float(np.mean(rec.sample_energy(o))) - rec.noise_energy,
                                        0.0))) for o in (nom, fin)]
            out[rec.role].append({'index': rec.index, 'label': rec.label,
                                  'nrmse_before': before, 'nrmse_after': after,
                                  'excess_before': excess[0], 'excess_after': excess[1],
                                  'noise_nrmse': float(np.sqrt(rec.noise_energy)),
                                  'channels_before': ch_before, 'channels_after': ch_after})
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
        return plant.predict(trace, PlantConfig(params=self.params,
                                                imu_position=self.layout.imu_position),
                             self.layout)


__all__ = ['GapDiagnosis']
