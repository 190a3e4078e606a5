# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The drawing and scoring logic of the gap benchmark (``bench/cases.py``), without a diagnosis.

Seeded and fast: the families of a run, the magnitudes inside their physical ranges, the same
seed giving the same cases, the redraw of invisible cases, and the scoring of made-up reports.
One short emulation checks that the benchmark's visibility is the emulator's.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bench'))
import cases  # noqa: E402

from ride7dof_ros.emulator import EFFECTS, PARAMETER_TARGETS, parse_effect  # noqa: E402


def _supported(name):
    if name.startswith('parameter:'):
        return name.split(':', 1)[1] in PARAMETER_TARGETS
    return name in EFFECTS


AVAILABLE = cases.families(_supported)


def test_families_cover_every_interface_effect_and_the_required_groups():
    every = cases.families()
    assert set(cases.INTERFACE_EFFECTS) <= set(every)
    groups = list(every.values())
    assert groups.count('control') >= 2 and groups.count('unlisted') >= 2
    assert {'parameter:kt', 'payload', 'pair:random'} <= set(every)
    # The test vehicle emulates both unlisted effects, kt and payloads.
    assert {'unlisted:engine_mount', 'unlisted:body_bending', 'parameter:kt',
            'payload'} <= set(AVAILABLE)
    # A family the engines cannot emulate is left out.
    assert 'tire_damping' not in cases.families(lambda name: name != 'tire_damping')


def test_full_plan_has_every_family_and_is_seeded():
    plan = cases.plan(11, 60, AVAILABLE)
    assert len(plan) == 60 and set(plan) == set(AVAILABLE)
    assert cases.plan(11, 60, AVAILABLE) == plan
    assert cases.plan(12, 60, AVAILABLE) != plan


def test_short_plan_takes_every_group():
    plan = cases.plan(3, 12, AVAILABLE)
    groups = [AVAILABLE[f] for f in plan]
    assert len(plan) == 12
    assert groups.count('control') == 2 and groups.count('unlisted') == 2
    assert groups.count('pair') >= 1 and groups.count('parameter') >= 2
    assert len(set(f for f in plan if AVAILABLE[f] == 'effect')) == groups.count('effect')
    with pytest.raises(ValueError, match='positive integer'):
        cases.plan(3, 0, AVAILABLE)


def test_the_same_seed_gives_the_same_case():
    first = cases.draw_case(5, 7, 'bump_stop', AVAILABLE)
    assert cases.draw_case(5, 7, 'bump_stop', AVAILABLE) == first
    assert cases.draw_case(5, 7, 'bump_stop', AVAILABLE, attempt=1) != first
    assert cases.draw_case(6, 7, 'bump_stop', AVAILABLE) != first
    assert cases.draw_case(5, 8, 'bump_stop', AVAILABLE) != first
    with pytest.raises(ValueError, match='unknown family'):
        cases.draw_case(5, 7, 'no_such_family', AVAILABLE)


def _draws(family, n=40):
    return [cases.draw_case(2, i, family, AVAILABLE) for i in range(n)]


@pytest.mark.parametrize('family', sorted(f for f in AVAILABLE
                                          if f in cases.RANGES and f != 'sensor_lowpass'
                                          and f not in cases.PARAMETER_FIELDS
                                          and f != 'actuator_gain'))
def test_effect_magnitudes_lie_in_their_physical_ranges(family):
    for case in _draws(family, 15):
        (truth,) = case.truths
        assert set(truth.values) == set(cases.RANGES[family])
        for key, value in truth.values.items():
            assert value in cases.RANGES[family][key], (family, key, value)
        # The emulator accepts every drawn effect.
        effect = parse_effect(truth.effects[0])
        assert effect.name == family


def test_lowpass_orders_are_whole_numbers_from_1_to_8():
    orders = {c.truths[0].values['order'] for c in _draws('sensor_lowpass')}
    assert orders <= set(map(float, range(1, 9))) and len(orders) >= 4


def test_tire_stiffness_is_4_to_12_times_nominal_and_log_uniform():
    nominal = cases.NOMINAL.kt_front
    ratios = np.array([c.truths[0].values['kt_front'] / nominal
                       for c in _draws('parameter:kt', 1000)])
    assert ratios.min() >= 4.0 - 1e-9 and ratios.max() <= 12.0 + 1e-9
    # Log-uniform: the mean log is ln sqrt(48) = 1.936 (std of the mean 0.01); uniform draws
    # would give 2.03.
    assert abs(np.mean(np.log(ratios)) - math.log(math.sqrt(48.0))) < 0.04
    for case in _draws('parameter:kt', 3):
        texts = case.truths[0].effects
        assert {parse_effect(t).name for t in texts} == {'parameter:kt_front',
                                                         'parameter:kt_rear'}


def test_a_payload_changes_mass_inertias_and_cg_together():
    for case in _draws('payload', 30):
        (truth,) = case.truths
        v = truth.values
        assert v['payload_mass'] in cases.RANGES['payload']['mass']
        assert v['mass'] == pytest.approx(cases.NOMINAL.mass + v['payload_mass'], rel=1e-5)
        assert v['ixx'] > cases.NOMINAL.ixx
        assert v['iyy'] > cases.NOMINAL.iyy
        # The CG moves towards the payload: a payload behind the CG lengthens l_f.
        assert (v['l_f'] - cases.NOMINAL.l_f) * v['payload_x'] <= 1e-9
        assert {parse_effect(t).name for t in truth.effects} == {
            'parameter:mass', 'parameter:ixx', 'parameter:iyy', 'parameter:l_f'}
        assert 'parameter:mass' in truth.names and 'parameter:iyy' in truth.extras


@pytest.mark.parametrize('family', ['parameter:mass', 'parameter:ixx', 'parameter:iyy',
                                    'parameter:l_f', 'parameter:ks_front', 'parameter:cs_rear',
                                    'parameter:mu'])
def test_parameter_errors_lie_in_their_ranges(family):
    (key, rng_range), = cases.RANGES[family].items()
    for case in _draws(family, 20):
        (truth,) = case.truths
        for field, value in truth.values.items():
            drawn = value / getattr(cases.NOMINAL, field) if key == 'scale' else value
            assert drawn in rng_range, (family, field, value)


def test_tests_are_two_bump_speeds_a_one_track_bump_and_an_iso_road():
    t = cases.RANGES['tests']
    splits = set()
    for case in _draws('strut_friction', 30):
        kinds = {r.kind: r for r in case.recordings}
        assert set(kinds) == {'bump_slow', 'bump_brisk', 'one_track', 'iso8608'}
        assert [r.role for r in case.recordings].count('train') == cases.N_TRAIN
        slow, brisk = kinds['bump_slow'].scenario, kinds['bump_brisk'].scenario
        assert slow['speed'] in t['slow'] and brisk['speed'] in t['brisk']
        assert slow['road']['height'] == brisk['road']['height']
        assert slow['road']['height'] in t['bump_height']
        assert kinds['one_track'].scenario['road']['tracks'] in ('left', 'right')
        assert kinds['iso8608'].scenario['road']['road_class'] in ('A', 'B', 'C')
        # A quiet second before every bump, for the noise estimate.
        for rec in case.recordings:
            if rec.scenario['road']['type'] == 'bump':
                assert rec.scenario['road']['start'] == pytest.approx(rec.scenario['speed'])
        splits.add(tuple(r.kind for r in case.recordings if r.role == 'train'))
    assert len(splits) == 4  # which speed and which other test are trained on is drawn


def test_liftoff_alone_gets_ledge_drops_and_with_a_stiff_tire_bumps():
    for case in _draws('tire_liftoff', 5):
        kinds = {r.kind for r in case.recordings}
        assert {'ledge_slow', 'ledge_brisk'} <= kinds
        depth = -case.recordings[[r.kind for r in case.recordings].index('ledge_slow')] \
            .scenario['road']['height']
        assert depth in cases.RANGES['tests']['ledge_depth']
    for case in _draws('pair:kt+tire_liftoff', 5):
        assert {'bump_slow', 'bump_brisk'} <= {r.kind for r in case.recordings}


def test_actuator_effects_get_force_pulses_and_rig_effects_are_not_drawn():
    assert not set(cases.RIG_ONLY) & set(AVAILABLE)
    if 'actuator_gain' not in AVAILABLE:
        pytest.skip('no engine emulates actuator_gain')
    gains = []
    for case in _draws('actuator_gain', 40):
        gains.append(case.truths[0].values['gain'])
        assert abs(gains[-1]) in cases.RANGES['actuator_gain']['gain']
        for rec in case.recordings:
            (pulse,) = rec.scenario['actuator']
            assert pulse['force'] in cases.RANGES['tests']['pulse_force']
            assert pulse['start'] + pulse['duration'] < rec.scenario['duration']
    assert min(gains) < 0 < max(gains)  # a reversed sign is drawn too
    assert all('actuator' not in r.scenario for r in _draws('bump_stop', 1)[0].recordings)


def test_pairs_and_controls():
    for case in _draws('pair:random', 40):
        assert len(case.truths) == 2
        a, b = (t.label for t in case.truths)
        assert a != b and frozenset({a, b}) not in cases.EXCLUSIVE
        fields = [set(cases.PARAMETER_FIELDS.get(t.label, (t.label,))) for t in case.truths]
        assert not fields[0] & fields[1]
    assert [t.label for t in _draws('pair:kt+tire_damping', 1)[0].truths] == [
        'parameter:kt', 'tire_damping']
    for case in _draws('control:none', 3):
        assert case.truths == () and case.noise == {} and case.expected == []
    for case in _draws('control:coloured', 10):
        assert case.truths == ()
        for key, r in cases.RANGES['coloured_noise'].items():
            assert case.noise[key] in r
    for case in _draws('unlisted:engine_mount', 3):
        assert case.expected == ['unexplained']


def test_invisible_cases_are_redrawn_then_marked():
    calls = []

    def never(case):
        calls.append(case.draws)
        return [[0.1, 0.2, 5.0, 0.0]]  # visible in a holdout recording only

    case = cases.draw_visible_case(4, 0, 'imu_offset', AVAILABLE, never, redraws=3)
    assert calls == [1, 2, 3, 4] and case.visible is False and case.draws == 4
    roles = [r.role for r in case.recordings]

    def third(case):
        good = [5.0 if role in ('train', 'holdout') else 0.0 for role in roles]
        return [good if case.draws >= 3 else [0.0] * 4]

    case = cases.draw_visible_case(4, 0, 'imu_offset', AVAILABLE, third, redraws=5)
    assert case.visible is True and case.draws == 3
    control = cases.draw_visible_case(4, 1, 'control:none', AVAILABLE, never)
    assert control.visible is True and control.visibility == ()


def test_visibility_needs_a_train_and_a_holdout_recording():
    case = cases.draw_case(1, 0, 'bump_stop', AVAILABLE)
    roles = [r.role for r in case.recordings]
    only_train = [[2.0 if r == 'train' else 0.5 for r in roles]]
    both = [[2.0 if r == 'train' else 0.5 for r in roles]]
    both[0][roles.index('holdout')] = cases.VISIBLE
    assert not cases.is_visible(case, only_train)
    assert cases.is_visible(case, both)


def test_coloured_noise_has_the_drawn_level():
    spec = {'cutoff': 20.0, 'level': 1.2, 'walk': 0.0, 'seed': 3}
    out = cases.coloured_noise(5000, 1000.0, ['imu_az', 'imu_wx'], spec, 0.05, 0.002)
    assert np.std(out['imu_az']) == pytest.approx(0.06, rel=1e-6)
    assert np.std(out['imu_wx']) == pytest.approx(0.0024, rel=1e-6)
    spectrum = np.abs(np.fft.rfft(out['imu_az'])) ** 2
    freq = np.fft.rfftfreq(5000, 1e-3)
    assert spectrum[freq > 200].mean() < 0.01 * spectrum[freq < 10].mean()


def _case(family, index=0):
    return cases.draw_case(9, index, family, AVAILABLE)


def test_score_exact_false_claims_and_controls():
    case = _case('bump_stop')
    assert cases.score(case, {'verdict': ['bump_stop']})['points'] == 1.0
    wrong = cases.score(case, {'verdict': ['bump_stop', 'tire_damping']})
    assert wrong['points'] == 0.0 and wrong['false_claims'] == ['tire_damping']
    assert cases.score(case, {'verdict': []})['points'] == 0.0
    control = _case('control:none')
    assert cases.score(control, {'verdict': []})['exact']
    claimed = cases.score(control, {'verdict': ['unexplained']})
    assert claimed['points'] == 0.0 and claimed['false_claims'] == ['unexplained']
    unlisted = _case('unlisted:body_bending')
    assert cases.score(unlisted, {'verdict': ['unexplained']})['exact']
    assert cases.score(unlisted, {'verdict': ['imu_offset']})['false_claims'] == ['imu_offset']
    # What an engine did by itself is no false claim.
    assert cases.score(case, {'verdict': ['bump_stop', 'tire_liftoff']},
                       also=['tire_liftoff'])['exact']


def test_score_half_for_an_honest_ambiguity_that_contains_the_truth():
    case = _case('parameter:kt')
    amb = [{'candidates': ['parameter:kt', 'tire_damping'], 'reason': 'r',
            'separating_test': 's'}]
    half = cases.score(case, {'verdict': [], 'ambiguities': amb})
    assert half['half'] and half['points'] == 0.5
    other = [{'candidates': ['parameter:mass', 'parameter:ks_front']}]
    assert cases.score(case, {'verdict': [], 'ambiguities': other})['points'] == 0.0
    # A false name in the verdict loses the half point.
    assert cases.score(case, {'verdict': ['tire_damping'], 'ambiguities': amb})['points'] == 0.0
    pair = _case('pair:kt+tire_damping')
    assert cases.score(pair, {'verdict': ['tire_damping'], 'ambiguities': amb})['points'] == 0.5


def test_magnitudes_of_kt_and_a_payload():
    case = _case('parameter:kt')
    true = case.truths[0].values['kt_front']
    report = {'verdict': ['parameter:kt'],
              'effect_params': {'parameter:kt': {'scale': 1.1 * true / 23000.0}}}
    (mag,) = cases.score(case, report)['magnitudes']
    assert mag['primary'] and mag['error'] == pytest.approx(0.1)
    assert mag['source'] == 'effect_params[parameter:kt]'
    # Not accepted: read from the ranking.
    ranked = {'verdict': [], 'ranking': [{'effect': 'parameter:kt', 'params': {'kt': true}}]}
    assert cases.score(case, ranked)['magnitudes'][0]['error'] == pytest.approx(0.0)
    payload = _case('payload')
    v = payload.truths[0].values
    fitted = {'verdict': ['payload'], 'effect_params': {'payload': {
        'mass': 0.9 * v['payload_mass'], 'x': v['payload_x'], 'radius_x': 0.3,
        'radius_y': 0.4}}}
    mags = {m['field']: m for m in cases.score(payload, fitted)['magnitudes']}
    assert mags['payload_mass']['primary'] and mags['payload_mass']['error'] == \
        pytest.approx(-0.1)
    assert mags['mass']['fitted'] == pytest.approx(cases.NOMINAL.mass + 0.9 * v['payload_mass'])
    as_mass = {'verdict': ['parameter:mass'],
               'effect_params': {'parameter:mass': {'mass': v['mass']}}}
    mags = {m['field']: m for m in cases.score(payload, as_mass)['magnitudes']}
    assert mags['payload_mass']['error'] == pytest.approx(0.0, abs=1e-6)
    assert mags['ixx']['fitted'] is None


def test_benchmark_visibility_is_the_emulators():
    import gap_benchmark

    from ride7dof_ros.core.scenario import scenario_from_mapping
    from ride7dof_ros.emulator import visibility

    engine, _ = gap_benchmark.load_engine('testvehicle')
    case = cases.draw_case(1, 0, 'sensor_delay', AVAILABLE)
    rec = case.recordings[0]
    short = dict(rec.scenario, duration=2.0)
    case = cases.Case(0, case.family, case.group, case.truths,
                      (cases.Recording(rec.role, rec.kind, short, rec.seed),))
    (ours,), = gap_benchmark.measure_visibility(engine, case)
    theirs = visibility(case.effects, scenario_from_mapping(short))
    assert ours == pytest.approx(theirs, rel=1e-9) and ours > 0


@pytest.mark.slow
def test_calibration_runs_the_energy_test_on_a_drawn_control():
    """Pure white noise: the residual energy is the noise energy within its stated error."""
    import gap_benchmark
    import gap_calibration

    engine, _ = gap_benchmark.load_engine('testvehicle')
    test = gap_calibration.energy_test(engine, cases.draw_case(4, 0, 'control:none', AVAILABLE))
    assert 0.0 < test['noise_error'] < 0.05
    assert abs(test['ratio'] - 1.0) < 4.0 * test['noise_error'] + 0.05, test
    assert test['z'] < 3.0, test


@pytest.mark.slow
def test_a_drawn_damper_error_too_small_for_energy_and_structure_follows_the_inputs(tmp_path):
    """
    Seed 935740966's case 9: a front damper 6.6 % softer than its rating.

    On its four drawn recordings the energy test gives z = 1.54 and the best candidate's
    structure z = 2.98 against 3.04 over the whole pool: ``[]`` until the inputs test, at
    p = 0.0005, became the third test for a gap (docs/benchmarks.md, session 8).
    """
    import gap_benchmark

    from ride7dof_ros.diagnosis.selection import GAP_ALPHA

    engine, _ = gap_benchmark.load_engine('testvehicle')
    case = cases.draw_case(935740966, 9, 'parameter:cs_front', AVAILABLE)
    assert case.truths[0].values == {'cs_front': 2895.71}
    report, output, _ = gap_benchmark.diagnose(
        gap_benchmark.write_recordings(engine, case, tmp_path), tmp_path / 'report')
    assert report is not None, output
    test = report['gap_test']
    assert test['test'] == 'inputs' and test['inputs_p'] <= GAP_ALPHA, test
    assert report['verdict'] == ['parameter:cs_front'], report['steps']
    scale = report['effect_params']['parameter:cs_front']['scale']
    assert scale == pytest.approx(2895.71 / 3100.0, rel=0.01)
