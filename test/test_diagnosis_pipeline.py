# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""The diagnosis pipeline: one typed result, physical ranges, payloads, bounds, ambiguities."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.scenario import Scenario, load_scenario
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis import candidates as cands
from ride7dof_ros.diagnosis.pipeline import DiagnosisResult, diagnose
from ride7dof_ros.diagnosis.plant import PlantConfig
from ride7dof_ros.diagnosis.selection import Fit, GapDiagnosis, Trial
from ride7dof_ros.emulator import emulate, parse_effect

RATE = 500.0


def _recordings(effects, seed=0):
    """Two train and two holdout recordings: bumps at two speeds, a one-track bump, a road."""
    fast = Scenario('bump_fast', roads.Bump(start=11.1), speed=11.1, duration=3.0)
    iso = Scenario('iso', roads.Iso8608Road('C', length=60.0, seed=3), speed=10.0,
                   duration=4.0)
    scenarios = [load_scenario('paper_pitch_test'), iso, fast, load_scenario('left_bump')]
    parsed = [parse_effect(e) for e in effects]
    traces = [emulate(s, parsed, rate_hz=RATE, seed=seed + i) for i, s in enumerate(scenarios)]
    return traces[:2], traces[2:]


def test_ranges_are_physical_and_reach_the_nominal():
    """Bounds are what passenger cars have (log-scaled over decades) and contain the nominal."""
    params = VehicleParams()
    kt = cands.CATALOGUE['parameter:kt']
    assert kt.lower[0] <= 23000.0 and kt.lower[0] >= 1e4  # Table 1's 23 kN/m is reachable
    assert kt.upper[0] >= 5e5 and kt.log == (True,)
    cs = cands.CATALOGUE['parameter:cs_front']
    assert cs.lower[0] <= 500.0 and cs.upper[0] >= 8000.0
    for cand in cands.CATALOGUE.values():
        unit = cand.to_unit(cand.neutral)
        assert np.all((unit >= 0) & (unit <= 1)), cand.name
        np.testing.assert_allclose(cand.from_unit(unit), cand.neutral, rtol=1e-9, atol=1e-12)
        assert cand.reveals, cand.name
    # A vehicle far from a passenger car (a rig) is searched around its own values.
    rig = dataclasses.replace(params, kt_front=1250.0, kt_rear=1250.0)
    lo, hi = cands.physical_bounds('kt', rig)
    assert lo <= 625.0 and hi >= 5e5


def test_a_fit_at_a_range_edge_is_named_and_a_natural_limit_is_not():
    """at_bounds names a parameter at the edge of its range, not one at zero friction."""
    kt = cands.CATALOGUE['parameter:kt']
    assert 'kt' in kt.at_bounds([kt.upper[0]])
    assert kt.at_bounds([230000.0]) == {}
    friction = cands.CATALOGUE['strut_friction']
    assert friction.at_bounds([0.0, 1e-3]) == {}
    assert 'force' in friction.at_bounds([1000.0, 1e-3])


def test_payload_moves_mass_inertias_and_cg_together():
    """A payload ahead of the CG adds mass, moves the CG forward and adds inertia."""
    params = VehicleParams()
    out = cands.apply_payload(params, 200.0, 1.0, 0.4, 0.8)
    shift = 200.0 * 1.0 / 1450.0
    assert out.mass == pytest.approx(1450.0)
    assert out.l_f == pytest.approx(params.l_f - shift)
    assert out.ixx == pytest.approx(params.ixx + 200.0 * 0.4 ** 2)
    assert out.iyy == pytest.approx(params.iyy + params.mass * shift ** 2
                                    + 200.0 * ((1.0 - shift) ** 2 + 0.8 ** 2))
    assert cands.apply_payload(params, 0.0, 0.5, 0.3, 0.3) == params


def _trial(name, gain, draws, n_params=1, nests=()):
    cand = dataclasses.replace(cands.CATALOGUE['parameter:kt'], name=name, nests=nests,
                               names=('p',) * n_params)
    draws = np.asarray(draws, dtype=float)
    lo, hi = np.percentile(draws, [5.0, 95.0])
    return Trial(fit=Fit(cand, (23000.0,) * n_params, {}, 0.0), round=1, outputs=(),
                 energies=np.ones(2), gain=gain, gain_ci=(lo, hi), train_gain=0.5,
                 holdout_energy_gain=0.5, nrmse={}, holdout_after=(), gain_draws=draws,
                 config=PlantConfig())


def test_rank_ties_separates_and_prefers_the_nested_family():
    """Paired bootstrap: overlapping gains tie, a clear lead does not, nesting is parsimony."""
    rng = np.random.default_rng(1)
    common = 0.9 + 0.02 * rng.standard_normal(400)
    diag = GapDiagnosis(candidates=['parameter:kt'])
    a = _trial('a', 0.9, common)
    b = _trial('b', 0.9, common + 0.01 * rng.standard_normal(400), n_params=2)
    ranked, tied = diag._rank([a, b])
    assert {t.name for t in tied} == {'a', 'b'}
    clear = _trial('c', 0.7, common - 0.2, n_params=1)
    ranked, tied = diag._rank([a, clear])
    assert ranked[0].name == 'a' and [t.name for t in tied] == ['a']
    # A payload that does no better than the mass change it contains gives way to it.
    big = _trial('payload', 0.91, common + 0.001, n_params=4, nests=('mass',))
    mass = _trial('mass', 0.9, common, n_params=1)
    ranked, tied = diag._rank([big, mass])
    assert ranked[0].name == 'mass' and [t.name for t in tied] == ['mass']


@pytest.fixture(scope='module')
def kt_result():  # a diagnosis of 3 candidates: seconds on a quiet machine
    """Return the diagnosis of a tire 10 times stiffer than Table 1's (a real tire's rate)."""
    train, holdout = _recordings(['parameter:kt=230000'], seed=10)
    return diagnose(train, holdout, candidates=['parameter:kt', 'tire_damping', 'payload'])


def test_result_is_one_frozen_typed_object(kt_result):
    """The pipeline returns frozen dataclasses with every report key filled."""
    assert isinstance(kt_result, DiagnosisResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        kt_result.verdict = ()
    errors = kt_result.errors()
    assert [e['name'] for e in errors['train']] == ['train 1', 'train 2']
    assert all({'name', 'before', 'after'} <= set(e) for e in errors['holdout'])
    assert set(kt_result.effect_params) == set(kt_result.verdict)


@pytest.mark.slow
def test_tire_ten_times_stiffer_is_named_kt_with_its_value(kt_result):
    """
    A tire rate 10x nominal is reachable: named parameter:kt, its ratio fitted within 5 %.

    Bumps and a road carry no absolute force reference: the scale ambiguity says so, and the
    absolute rate is given under the normalisation of the nominal masses (INTERFACE.md), which
    are the truth's here.
    """
    assert kt_result.verdict == ('parameter:kt',), kt_result.steps
    fitted = kt_result.effect_params['parameter:kt']
    assert fitted['kt'] == pytest.approx(230_000.0, rel=0.05)
    assert fitted['scale'] == pytest.approx(10.0, rel=0.05)
    scale = [a for a in kt_result.ambiguities if a.candidates[0].startswith('scale:')]
    assert scale and 'scale:kt' in scale[0].candidates and 'Hz' in scale[0].reason
    # Given the nominal masses (the truth's here), the rate is the 230 kN/m emulated.
    given = scale[0].given_nominal_masses
    assert given['parameter:kt.kt'] == pytest.approx(230_000.0, rel=0.05)
    assert scale[0].to_dict()['given_nominal_masses'] == given
    assert kt_result.pooled('holdout').excess_shrink > 0.9


@pytest.mark.slow
def test_payload_with_inertias_scaled_alike_is_a_payload():
    """+15 % mass with I_xx and I_yy scaled alike is named payload, not parameter:kt."""
    effects = [f'parameter:{name}:scale=1.15' for name in ('mass', 'ixx', 'iyy')]
    train, holdout = _recordings(effects, seed=20)
    result = diagnose(train, holdout, candidates=['payload', 'parameter:mass', 'parameter:kt'])
    assert result.verdict == ('payload',), result.steps
    # Bumps fix no absolute mass: the payload is given under the nominal masses (the truth's).
    assert result.effect_params['payload']['mass'] == pytest.approx(0.15 * 1250.0, rel=0.15)
    assert result.effect_params['payload']['scale'] == pytest.approx(1.15, rel=0.02)


@pytest.mark.slow
def test_a_fit_on_a_bound_is_reported_not_accepted():
    """A tire stiffer than any real one cannot be fitted inside its range: not accepted."""
    train, holdout = _recordings(['parameter:kt=2000000'], seed=30)
    result = diagnose(train, holdout, candidates=['parameter:kt'])
    assert result.gap_beyond_noise
    assert result.verdict == ('unexplained',)
    entry = result.ranking[0]
    assert entry.effect == 'parameter:kt' and entry.at_bound
    assert 'bound' in result.steps[0].reason


def test_parameters_the_recordings_cannot_fix_are_an_ambiguity_not_a_value():
    """A payload of 1 kg: its mass is fixed by the data, its position and radii are not."""
    from ride7dof_ros.core.sensors import SensorNoise
    from ride7dof_ros.core.simulation import simulate

    load = cands.apply_payload(VehicleParams(), 1.0, 0.5, 0.4, 1.0)
    traces = [simulate(load_scenario(name), load, rate_hz=RATE, noise=SensorNoise(seed=i))
              for i, name in enumerate(('paper_pitch_test', 'left_bump'))]
    diag = GapDiagnosis(candidates=['payload'])
    state = diag._prepare(traces[:1], traces[1:])
    cand = cands.CATALOGUE['payload']
    fit = Fit(cand, (1.0, 0.5, 0.4, 1.0), {}, 0.0)
    state = dataclasses.replace(state, accepted=(fit,), config=fit.build(state.config))
    diag.ambiguities_ = []
    diag.effect_params_ = {'payload': cand.describe(state.config, fit.values)}
    diag._undetermined(state, [fit])
    loose = {name for amb in diag.ambiguities_ for name in amb['candidates']}
    assert {'payload.x', 'payload.radius_x'} & loose
    assert all('Fisher' in amb['reason'] and amb['separating_test']
               for amb in diag.ambiguities_)
    params = diag.effect_params_['payload']
    assert any(params[name.split('.')[1]] is None for name in loose)


def _pulses(name, corner, start, force):
    from ride7dof_ros.core.scenario import scenario_from_mapping

    return scenario_from_mapping({'name': name, 'speed': 0.0, 'duration': 3.0,
                                  'road': {'type': 'flat'},
                                  'actuator': [{'corner': corner, 'start': start,
                                                'duration': 0.6, 'force': force}]})


def test_a_reversed_weak_actuator_is_actuator_gain_with_its_sign():
    """Force pulses on a flat road: a -0.8 actuator gain is named and fitted with its sign."""
    scenarios = [_pulses('p1', 'fl', 0.8, 800.0), _pulses('p2', 'rr', 0.6, -600.0),
                 _pulses('p3', 'fr', 0.7, 700.0), _pulses('p4', 'rl', 0.9, 500.0)]
    effect = [parse_effect('actuator_gain:gain=-0.8')]
    traces = [emulate(s, effect, rate_hz=RATE, seed=40 + i) for i, s in enumerate(scenarios)]
    result = diagnose(traces[:2], traces[2:],
                      candidates=['actuator_gain', 'actuator_lag', 'parameter:mass'])
    assert result.verdict == ('actuator_gain',), result.steps
    assert result.effect_params['actuator_gain']['gain'] == pytest.approx(-0.8, rel=0.05)
