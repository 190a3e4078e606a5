# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Tests of the gap estimator on recordings of the independent test vehicle (testvehicle.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.signal
import scipy.stats

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.scenario import PAPER_SPEED, ForcePulse, Scenario, scenario_from_mapping
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.diagnosis.candidates import get_candidates
from ride7dof_ros.diagnosis.selection import ALPHA, GAP_ALPHA, GapDiagnosis
from ride7dof_ros.emulator import LEDGE_DROP, emulate, parse_effect

RATE = 500.0
DURATION = 3.0


def _bump(tracks: str = 'both') -> Scenario:
    return Scenario(f'bump_{tracks}', roads.Bump(start=PAPER_SPEED * 1.0, tracks=tracks),
                    speed=PAPER_SPEED, duration=DURATION)


def _iso(seed: int) -> Scenario:
    return Scenario(f'iso_{seed}', roads.Iso8608Road('C', length=50.0, seed=seed), speed=10.0,
                    duration=DURATION)


def _ledge(height: float, speed: float) -> Scenario:
    spec = dict(LEDGE_DROP, name='ledge', speed=speed, duration=DURATION,
                road={'type': 'step', 'height': height, 'start': speed})
    return scenario_from_mapping(spec)


def _recordings(effects, kind='default', seed=0):
    if kind == 'liftoff':
        train = [_ledge(-0.25, PAPER_SPEED), _bump()]
        holdout = [_ledge(-0.22, 4.0), _bump('left')]
    elif kind == 'symmetric':
        train, holdout = [_bump(), _bump()], [_bump(), _bump()]
    else:
        train, holdout = [_bump(), _iso(1)], [_bump('left'), _iso(2)]
    make = [emulate(s, effects, rate_hz=RATE, seed=seed + i)
            for i, s in enumerate(train + holdout)]
    return make[:2], make[2:]


# Effects in the test vehicle's own forms, at values other than the candidates' strong ones.
EFFECTS = {
    'damper_asymmetry': ['damper_asymmetry:rebound=1.8,compression=0.7,rear_rebound=1.5'],
    'damper_digressive': ['damper_digressive:knee=0.08,ratio=0.4'],
    'strut_friction': ['strut_friction:force=180'],
    'bump_stop': ['bump_stop:clearance=0.012'],
    'tire_liftoff': ['tire_liftoff'],
    'tire_enveloping': ['tire_enveloping'],
    'tire_damping': ['tire_damping:damping=500'],
    'anti_roll_bar': ['anti_roll_bar:front=15000,rear=6000'],
    'imu_offset': ['imu_offset:x=0.4,y=-0.2,z=0.3'],
    'sensor_lowpass': ['sensor_lowpass:cutoff=35,order=4'],
    'sensor_delay': ['sensor_delay:delay=0.004'],
    'parameter:iyy': ['parameter:iyy:scale=1.3'],
    'parameter:cs_front': ['parameter:cs_front:scale=0.7'],
}


@pytest.mark.slow
@pytest.mark.parametrize('expected', sorted(EFFECTS))
def test_each_effect_is_named_first(expected):
    kind = 'liftoff' if expected == 'tire_liftoff' else 'default'
    train, holdout = _recordings(EFFECTS[expected], kind)
    diag = GapDiagnosis().fit(train, holdout)
    assert diag.gap_beyond_noise_
    assert diag.verdict_ and diag.verdict_[0] == expected, diag.steps_
    overall = diag.errors_['overall']
    assert overall['holdout_after'] < overall['holdout_before']
    assert diag.ranking_[0]['effect'] == expected
    assert diag.ranking_[0]['accepted']


def test_no_effect_control_gives_empty_verdict():
    train, holdout = _recordings([], seed=40)
    diag = GapDiagnosis().fit(train, holdout)
    assert diag.verdict_ == []
    assert not diag.gap_beyond_noise_
    # The final model is the nominal one: predict equals the nominal replay.
    np.testing.assert_allclose(diag.predict(holdout[0]).matrix(),
                               diag.predict_nominal(holdout[0]).matrix())


def _coloured(trace, rng, std=0.05):
    # Sensor noise no white-noise estimate sees in full: low-passed at 30 Hz plus a random walk
    # of the bias, as an acquisition chain gives; gyros at 4 % of the accelerometers' level.
    b, a = scipy.signal.butter(2, 30.0 / (0.5 * trace.rate_hz))
    for name, values in trace.channels.items():
        level = std * (0.04 if name.startswith('imu_w') else 1.0)
        tone = scipy.signal.lfilter(b, a, rng.standard_normal(len(values)))
        walk = np.cumsum(rng.standard_normal(len(values))) * 0.002 * level
        trace.channels[name] = values + tone * level / tone.std() + walk
    return trace


@pytest.mark.parametrize('effects, expected', [([], []),
                                               (['parameter:iyy:scale=1.3'], ['parameter:iyy'])])
def test_coloured_noise_is_noise_not_a_gap(effects, expected):
    # The first three recordings start at rest and show the noise's whole spectrum; the ISO
    # road (excited from its first sample) borrows their noise colour.
    rng = np.random.default_rng(7)
    scenarios = [_bump(), _bump('left'), _bump(), _iso(5)]
    traces = [_coloured(emulate(s, [parse_effect(e) for e in effects], rate_hz=RATE,
                                seed=60 + i), rng) for i, s in enumerate(scenarios)]
    diag = GapDiagnosis().fit(traces[:2], traces[2:])
    assert diag.verdict_ == expected, diag.steps_


def test_sim_vs_sim_gives_empty_verdict_at_any_epoch():
    scenarios = [_bump(), _iso(3), _bump('left'), _iso(4)]
    traces = [simulate(s, rate_hz=RATE) for s in scenarios]
    for trace in traces:
        trace.start_ns = 1_700_000_000_000_000_000
    diag = GapDiagnosis().fit(traces[:2], traces[2:])
    assert diag.verdict_ == []
    assert diag.errors_['overall']['holdout_before'] < 1e-6


def test_arbitrary_epoch_gives_the_same_result():
    train, holdout = _recordings(EFFECTS['sensor_delay'], seed=7)
    first = GapDiagnosis(candidates=['sensor_delay', 'sensor_lowpass']).fit(train, holdout)
    shifted = [dataclasses.replace(t, start_ns=1_700_000_000_000_000_000 + 17 * i)
               for i, t in enumerate(train + holdout)]
    second = GapDiagnosis(candidates=['sensor_delay', 'sensor_lowpass'])
    second.fit(shifted[:2], shifted[2:])
    assert first.verdict_ == second.verdict_ == ['sensor_delay']
    assert first.ranking_[0]['params'] == second.ranking_[0]['params']


@pytest.mark.slow
def test_error_too_small_for_the_energy_test_is_found_by_its_structure():
    """A 6 % softer rear damper hides in the mean energy; the fitted damper removes it."""
    train, holdout = _recordings(['parameter:cs_rear:scale=0.94'], seed=11)
    diag = GapDiagnosis(candidates=['parameter:cs_rear', 'parameter:cs_front', 'parameter:mass',
                                    'parameter:ks_rear', 'sensor_delay'])
    diag.fit(train, holdout)
    test = diag.gap_test_
    # The energy test alone says: within noise (else the test would be 'energy').
    assert test['test'] == 'structure' and test['z'] > test['z_critical'], test
    assert diag.verdict_ == ['parameter:cs_rear'], diag.steps_
    assert diag.effect_params_['parameter:cs_rear']['scale'] == pytest.approx(0.94, rel=0.05)
    assert 'a gap by its structure' in diag.steps_[0].reason


@pytest.mark.slow
def test_a_small_error_in_white_noise_passes_the_energy_test_without_a_margin():
    """
    A +3.5 % unsprung mass, 6 % of the noise energy: the noise floor's own error decides.

    (At +3 %, z = 2.07: a gap at the 2.5 % of each of two tests before the inputs test came,
    not at the 5/3 % of each of three; the inputs test then shows a gap that only the rating,
    3 % off, explains: within its tolerance, so no gap.)
    """
    train, holdout = _recordings(['parameter:mu:scale=1.035'], 'symmetric', seed=21)
    diag = GapDiagnosis(candidates=['parameter:mu', 'parameter:mass', 'parameter:kt',
                                    'tire_damping'])
    diag.fit(train, holdout)
    test = diag.gap_test_
    assert test['test'] == 'energy' and test['ratio'] < 1.08, test  # under the old 8 % margin
    assert diag.verdict_ == ['parameter:mu'], diag.steps_
    assert diag.effect_params_['parameter:mu']['scale'] == pytest.approx(1.035, rel=0.01)


def _inputs_p(effects: list[str], seed: int) -> float:
    train, holdout = _recordings(effects, seed=seed)
    diag = GapDiagnosis()
    return diag._follows_inputs(diag._prepare(train, holdout), np.random.default_rng(seed))


@pytest.mark.slow
def test_the_inputs_test_holds_its_level_on_noise_and_sees_an_input_driven_error():
    """
    Whether a residual follows the excitation, on 30 noise-only draws and 30 with an error.

    White noise is independent of the inputs: the test may reject at most as often as a
    binomial at its level allows (99.9 %). A 40 kg engine on its mounts, too small for the
    energy test on these 3 s recordings, rings after each bump: more than half reject.
    """
    seeds = range(100, 220, 4)
    noise = [_inputs_p([], seed) for seed in seeds]
    limit = scipy.stats.binom.ppf(0.999, len(noise), ALPHA)
    assert sum(p <= ALPHA for p in noise) <= limit, noise
    assert 0.3 < float(np.median(noise)) < 0.7, noise  # about uniform
    mount = [_inputs_p(['unlisted:engine_mount:mass=40'], seed) for seed in seeds]
    assert sum(p <= ALPHA for p in mount) > len(mount) / 2, mount


def test_a_dependence_on_the_inputs_within_a_rating_is_no_gap():
    """
    A front damper 4 % off its rating: its residual follows the bumps, but nothing more.

    Energy and structure tests see nothing (the damper's fit stays within the 5 % a rating is
    known to); the inputs test does (p <= GAP_ALPHA), which lets a candidate explain a gap.
    None beyond its tolerance does, so the verdict is no gap, not an unexplained one.
    """
    train, holdout = _recordings(['parameter:cs_front:scale=1.04'], seed=2)
    diag = GapDiagnosis(candidates=['parameter:cs_front', 'parameter:cs_rear', 'parameter:mass',
                                    'sensor_delay'])
    diag.fit(train, holdout)
    test = diag.gap_test_
    assert test['z_energy'] < scipy.stats.norm.ppf(1.0 - GAP_ALPHA), test
    assert test['inputs_p'] <= GAP_ALPHA, test
    assert 'a gap by its dependence on the inputs' in diag.steps_[0].reason
    assert diag.verdict_ == [] and not diag.gap_beyond_noise_ and test['test'] == 'none'
    assert 'a dependence on the inputs of no certain size' in diag.steps_[-1].reason


def test_an_excess_that_does_not_follow_the_inputs_is_no_unexplained_gap():
    """
    An excess that a wandering bias makes, not the inputs, is no unexplained gap.

    The bias wanders 15 times as fast as the coloured-noise test's: the quiet second misses
    part of its variance and the energy test fires, but nothing explains it and its blocks do
    not follow the bumps (a walk strays most at the ends, far from its mean): no gap, and the
    last step says why.
    """
    rng = np.random.default_rng(7)
    scenarios = [_bump(), _bump('left'), _bump(), _iso(5)]
    traces = []
    for i, s in enumerate(scenarios):
        trace = emulate(s, [], rate_hz=RATE, seed=60 + i)
        for name, values in trace.channels.items():
            level = 0.05 * (0.04 if name.startswith('imu_w') else 1.0)
            trace.channels[name] = values + np.cumsum(rng.standard_normal(len(values))) * (
                0.03 * level)
        traces.append(trace)
    diag = GapDiagnosis(candidates=['sensor_delay', 'parameter:mass'])
    diag.fit(traces[:2], traces[2:])
    test = diag.gap_test_
    assert test['z_energy'] > scipy.stats.norm.ppf(0.975), test
    assert test['inputs_p'] > ALPHA, test
    assert diag.verdict_ == [] and not diag.gap_beyond_noise_
    assert test['test'] == 'none'
    assert 'do not follow the excitation' in diag.steps_[-1].reason


@pytest.mark.slow
def test_a_bessel_filter_is_one_lowpass_not_a_lowpass_and_a_delay():
    """
    A 6-pole Bessel anti-alias filter (the test vehicle's form) is named alone, as a Bessel.

    Its flat group delay is nearly a pure delay below the cutoff. With only Butterworth
    filters of up to 4 poles to choose from, the fit here was a 4-pole at 21.2 Hz, and on
    drawn recordings (the drawn benchmark of 2026-12-22, in git's history of
    docs/benchmarks.md) a delay was named beside the filter.
    """
    train, holdout = _recordings(['sensor_lowpass:cutoff=20,order=6'], seed=5)
    diag = GapDiagnosis(candidates=['sensor_lowpass', 'sensor_delay', 'parameter:cs_front'])
    diag.fit(train, holdout)
    assert diag.verdict_ == ['sensor_lowpass'], diag.steps_
    assert diag.effect_params_['sensor_lowpass']['order'] == 6.0
    assert diag.effect_params_['sensor_lowpass']['cutoff'] == pytest.approx(20.0, rel=0.02)
    assert 'sensor_lowpass (bessel)' in diag.steps_[0].reason


def test_an_asymmetry_that_fits_a_rear_rate_gives_way_to_the_rate():
    """
    A 10 % stiffer rear damper beside an 8 % actuator gain error is named as such.

    With the gain error still unexplained, the damper asymmetry's freedom fits the first round
    better than the rear damping rate; once the gain is in, the asymmetry fits both rear
    ratios alike (a rate), and the rate nested in it explains as much: it takes its place.
    """
    pulses = {'rl': _bump(), 'fl': _iso(1), 'rr': _bump('left'), 'fr': _iso(2)}
    traces = [emulate(dataclasses.replace(s, actuator=(ForcePulse(c, 0.3, 0.4, 800.0),)),
                      ['actuator_gain:gain=1.08', 'parameter:cs_rear:scale=1.10'],
                      rate_hz=RATE, seed=30 + i) for i, (c, s) in enumerate(pulses.items())]
    diag = GapDiagnosis(candidates=['actuator_gain', 'parameter:cs_rear', 'damper_asymmetry',
                                    'parameter:mass', 'parameter:cs_front'])
    diag.fit(traces[:2], traces[2:])
    assert sorted(diag.verdict_) == ['actuator_gain', 'parameter:cs_rear'], diag.steps_
    assert diag.effect_params_['parameter:cs_rear']['scale'] == pytest.approx(1.10, rel=0.01)
    assert diag.effect_params_['actuator_gain']['gain'] == pytest.approx(1.08, rel=0.01)
    assert 'damper_asymmetry replaced by parameter:cs_rear' in diag.steps_[-1].reason


@pytest.mark.slow
def test_unlisted_effect_is_unexplained():
    train, holdout = _recordings(['unlisted:engine_mount'], seed=3)
    diag = GapDiagnosis().fit(train, holdout)
    assert diag.gap_beyond_noise_
    assert diag.verdict_ == ['unexplained'], diag.steps_
    assert diag.gap_test_['inputs_p'] <= ALPHA


def test_anti_roll_bar_on_symmetric_recordings_is_unidentifiable():
    train, holdout = _recordings(EFFECTS['damper_digressive'], kind='symmetric', seed=5)
    diag = GapDiagnosis(candidates=['anti_roll_bar', 'tire_liftoff', 'damper_digressive'])
    diag.fit(train, holdout)
    assert 'anti_roll_bar' in diag.unidentifiable_
    assert 'roll' in diag.unidentifiable_['anti_roll_bar']
    assert 'tire_liftoff' in diag.unidentifiable_
    assert diag.verdict_ == ['damper_digressive']
    entry = next(r for r in diag.ranking_ if r['effect'] == 'anti_roll_bar')
    assert entry['identifiable'] is False and entry['accepted'] is False


def test_fit_rejects_missing_recordings_and_unknown_candidates():
    from ride7dof_ros.errors import DiagnosisError
    with pytest.raises(DiagnosisError, match='train and one holdout'):
        GapDiagnosis().fit([], [])
    with pytest.raises(DiagnosisError, match='unknown candidate'):
        GapDiagnosis(candidates=['flux_capacitor'])
    with pytest.raises(DiagnosisError, match='fit'):
        GapDiagnosis().predict(simulate(_bump(), rate_hz=RATE))


def test_bootstrap_draws_without_excess_are_left_out_not_counted_as_no_gain():
    """An impact's excess in one block: draws that miss the block say nothing of the share."""
    import types

    diag = GapDiagnosis()
    rec = types.SimpleNamespace(block=10, y=np.zeros((400, 1)))
    noise = 0.01
    before = np.full(400, noise)
    before[100:110] += 1.0  # the impact's excess, one block of forty
    after = np.full(400, noise)  # the candidate removes all of it
    draws = diag._resamples([rec], np.random.default_rng(1))
    gain, (lo, hi), values = diag._bootstrap([rec], [before], [after], noise, draws)
    assert gain == pytest.approx(1.0)
    assert lo == pytest.approx(1.0) and hi == pytest.approx(1.0)
    missed = np.isnan(values)
    assert 0.2 < missed.mean() < 0.5  # (39/40)^40 = 36 % of the draws miss the block


@pytest.mark.parametrize('truth, kept', [
    (['parameter:kt:scale=3'], ['parameter:kt']),
    (['parameter:kt:scale=3', 'parameter:cs_front:scale=0.6'],
     ['parameter:cs_front', 'parameter:kt']),
])
def test_backward_step_drops_an_effect_the_later_ones_make_unnecessary(truth, kept):
    """A front damper accepted first, then the tire rate: the damper goes unless it is real."""
    train, holdout = _recordings(truth, seed=21)
    diag = GapDiagnosis(candidates=['parameter:cs_front', 'parameter:kt'])
    state = diag._prepare(train, holdout)
    diag.candidates_ = get_candidates(['parameter:cs_front', 'parameter:kt'], diag.params)
    by_name = {c.name: c for c in diag.candidates_}
    draws = diag._resamples(state.holdout, np.random.default_rng(0))
    for name in ('parameter:cs_front', 'parameter:kt'):  # the damper first, as if it won round 1
        fit = diag._fit(by_name[name], state.config, state.train)
        state = state.with_effect(diag._score(fit, state, 0, draws))
    diag.steps_, diag.ambiguities_ = [], []
    final = diag._backward(diag._refit(state), np.random.default_rng(1))
    assert sorted(f.candidate.name for f in final.accepted) == kept, diag.steps_
    dropped = [s.reason for s in diag.steps_ if 'dropped' in s.reason]
    assert len(dropped) == 2 - len(kept)
    if len(kept) == 1:
        assert dropped[0].startswith('parameter:cs_front dropped')
        assert final.energies.sum() <= 1.05 * state.energies.sum()  # it added nothing
