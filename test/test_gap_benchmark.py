# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The drawing and scoring logic of the gap benchmark (``bench/cases.py``), without a diagnosis.

Seeded and fast: the families of a run, the magnitudes inside their physical ranges, the same
seed giving the same cases, the redraw of invisible cases, and the scoring of made-up reports.
One short emulation checks that the benchmark's visibility is the emulator's.
"""

from __future__ import annotations

import dataclasses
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
    p = 0.0005, became the third test for a gap (commit bf02fcb, 2026-12-22).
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


# ----------------------------------------------------------------------------------------------
# Datasheet cases (issue 21): the nominal off in several parameters at once


def _datasheet(layout, n, seed=21):
    return [cases.draw_datasheet_case(seed, i, layout) for i in range(n)]


def _real(case):
    nominal = cases.VehicleParams.nominal(case.layout)
    changes = {t.label.split(':', 1)[1]: t.values[t.label.split(':', 1)[1]]
               for t in case.truths if t.label.startswith('parameter:')}
    return nominal, nominal.with_changes(**changes)


def test_datasheet_draws_are_seeded():
    first = cases.draw_datasheet_case(5, 3, 'half_pitch')
    assert cases.draw_datasheet_case(5, 3, 'half_pitch') == first
    assert cases.draw_case(5, 3, 'datasheet:half_pitch', AVAILABLE) == first
    for other in (cases.draw_datasheet_case(5, 3, 'half_pitch', attempt=1),
                  cases.draw_datasheet_case(6, 3, 'half_pitch'),
                  cases.draw_datasheet_case(5, 4, 'half_pitch')):
        assert other != first
    assert first.layout == 'half_pitch' and first.group == 'datasheet'
    with pytest.raises(ValueError, match="unknown datasheet layout 'octo'"):
        cases.draw_datasheet_case(5, 3, 'octo')


def test_datasheet_plan_takes_every_layout_in_turn():
    plan = cases.plan_datasheet(8, 4)
    assert sorted(plan) == sorted(cases.datasheet_families())
    assert cases.plan_datasheet(8, 4) == plan and cases.plan_datasheet(9, 24) != \
        cases.plan_datasheet(8, 24)
    long = cases.plan_datasheet(8, 26)
    counts = [long.count(f) for f in cases.datasheet_families()]
    assert max(counts) - min(counts) <= 1 and sum(counts) == 26
    assert set(cases.plan_datasheet(8, 5, ('quarter',))) == {'datasheet:quarter'}
    with pytest.raises(ValueError, match='datasheet layouts'):
        cases.plan_datasheet(8, 4, ('tricycle',))
    with pytest.raises(ValueError, match='positive integer'):
        cases.plan_datasheet(8, 0)
    # The existing families and their plans do not know the datasheet ones.
    assert not set(cases.datasheet_families()) & set(cases.families())


@pytest.mark.parametrize('layout', cases.DATASHEET_LAYOUTS)
def test_datasheet_cases_are_3_to_5_sane_parameter_errors_of_1_5_to_4(layout):
    directions = set()
    for case in _datasheet(layout, 60):
        nominal, real = _real(case)
        pool = cases.datasheet_pool(nominal)
        wrong = [t for t in case.truths if t.label.startswith('parameter:')]
        assert cases.DATASHEET_COUNT[0] <= len(wrong) <= min(cases.DATASHEET_COUNT[1],
                                                             len(pool))
        names = [t.label.split(':', 1)[1] for t in wrong]
        assert len(set(names)) == len(names) and set(names) <= set(pool)
        assert 'mass' not in names and real.mass == nominal.mass  # weighed
        for truth in wrong:
            name = truth.label.split(':', 1)[1]
            factor = truth.values[name] / cases.parameter_value(nominal, name)
            spread = max(factor, 1.0 / factor)
            assert 1.5 * (1 - 1e-5) <= spread <= 4.0 * (1 + 1e-5), (name, factor)
            directions.add(factor > 1.0)
            assert truth.names == (truth.label,)
        assert cases.datasheet_problems(real) == []
        assert real.layout == layout and case.layout == layout
    assert directions == {True, False}


def test_datasheet_factors_are_log_uniform():
    spreads = []
    for layout in cases.DATASHEET_LAYOUTS:
        for case in _datasheet(layout, 100, seed=4):
            nominal, _ = _real(case)
            for t in case.truths:
                if t.label.startswith('parameter:'):
                    f = t.values['factor']
                    spreads.append(max(f, 1.0 / f))
    logs = np.log(spreads)
    # Log-uniform on [1.5, 4] before the sanity redraws: mean log ln sqrt(6) = 0.896 (standard
    # error 0.008 here); a uniform draw would give 0.975. The redraws remove some large factors
    # (a tire 4x softer sags too far), which lowers the mean: 0.867 for this seed, 0.854 and
    # 0.862 for seeds 5 and 6.
    assert len(spreads) > 1300
    assert 0.83 < logs.mean() < 0.91, logs.mean()


def test_datasheet_problems_name_what_is_unsound():
    nominal = cases.VehicleParams.nominal('quarter')
    assert cases.datasheet_problems(nominal) == []
    assert any('tire_sag' in p for p in cases.datasheet_problems(nominal.with_changes(kt=5e3)))
    assert any('spring_sag' in p
               for p in cases.datasheet_problems(nominal.with_changes(ks=3e3)))
    assert any('Hz' in p for p in cases.datasheet_problems(nominal.with_changes(mu=0.2)))


def test_datasheet_sign_inversion_and_added_effect_come_at_their_rates():
    n = 0
    inverted, added = 0, {'friction': 0, 'bump_stop': 0}
    for layout in cases.DATASHEET_LAYOUTS:
        for case in _datasheet(layout, 100, seed=7):
            n += 1
            labels = [t.label for t in case.truths]
            gains = [t for t in case.truths if t.label == 'actuator_gain']
            if gains:
                inverted += 1
                gain = gains[0].values['gain']
                assert gain < 0 and -gain in cases.RANGES['actuator_gain']['gain']
            others = [label for label in labels if not label.startswith('parameter:')
                      and label != 'actuator_gain']
            assert len(others) <= 1
            for label in others:
                friction = 'strut_friction' if layout == 'full' else 'guide_friction'
                assert label in (friction, 'bump_stop'), (layout, label)
                added['bump_stop' if label == 'bump_stop' else 'friction'] += 1
                effect = next(t for t in case.truths if t.label == label)
                assert parse_effect(effect.effects[0]).name == label
            assert case.expected == [t.names[0] for t in case.truths]
    for share, count in ((cases.INVERTED_SIGN_RATE, inverted),
                         (cases.ADDED_EFFECT_RATES['friction'], added['friction']),
                         (cases.ADDED_EFFECT_RATES['bump_stop'], added['bump_stop'])):
        # Within four binomial standard deviations of the stated rate.
        assert abs(count - share * n) < 4.0 * math.sqrt(n * share * (1 - share)), (share, count)


def test_guide_friction_is_a_share_of_the_carried_weight():
    for case in _datasheet('half_roll', 80, seed=3):
        for t in case.truths:
            if t.label == 'guide_friction':
                _, real = _real(case)
                share = t.values['body'] / (real.mass * real.gravity)
                assert 0.005 * 0.999 <= share <= 0.05 * 1.001
                assert t.values['width'] in cases.DATASHEET_RANGES['guide_friction']['width']


@pytest.mark.parametrize('layout', ['quarter', 'half_pitch', 'half_roll'])
def test_rig_layouts_get_base_and_force_tests_at_standstill(layout):
    from ride7dof_ros.core.scenario import scenario_from_mapping

    for case in _datasheet(layout, 10):
        nominal, _ = _real(case)
        kinds = {r.kind: r for r in case.recordings}
        assert set(kinds) == {'rig_sweep', 'rig_bump', 'rig_steps', 'rig_sine'}
        train = {r.kind for r in case.recordings if r.role == 'train'}
        assert len(train) == cases.N_TRAIN and len(train & {'rig_sweep', 'rig_bump'}) == 1
        for rec in case.recordings:
            scenario = scenario_from_mapping(rec.scenario)
            assert scenario.speed == 0.0 and scenario.road_in_time
            assert scenario.duration == cases.RIG_DURATION
            # Force steps in every test, at a corner of the layout, after a quiet second.
            assert scenario.actuator and {p.corner for p in scenario.actuator} <= set(
                nominal.corners)
            assert min(p.start for p in scenario.actuator) >= 1.0
            assert max(p.start + p.duration for p in scenario.actuator) < scenario.duration
            t = np.arange(0.0, 1.0, 0.001)
            assert not np.any(scenario.wheel_heights(t, nominal.wheelbase, layout))
        assert kinds['rig_steps'].scenario['road'] == {'type': 'flat'}


def test_full_car_datasheet_cases_drive_the_road_tests_with_force_pulses():
    for case in _datasheet('full', 10):
        assert {r.kind for r in case.recordings} == {'bump_slow', 'bump_brisk', 'one_track',
                                                     'iso8608'}
        assert all(r.scenario['actuator'] for r in case.recordings)


def _exact_report(case, scale=1.0, calibration=False):
    """Return a report naming the truth, its fitted values scaled by ``scale`` (masses too)."""
    nominal = cases.VehicleParams.nominal(case.layout)
    effect_params, params = {}, {}
    for t in case.truths:
        if t.label.startswith('parameter:'):
            name = t.label.split(':', 1)[1]
            effect_params[t.label] = {name: scale * t.values[name],
                                      'scale': scale * t.values['factor']}
        elif t.label == 'actuator_gain':
            effect_params['actuator_gain'] = {'gain': scale * t.values['gain']}
        else:
            effect_params[t.label] = dict(t.values)
    if calibration:
        _, real = _real(case)
        params = {name: {'value': scale * cases.parameter_value(real, name),
                         'nominal': cases.parameter_value(nominal, name), 'sigma': 0.01}
                  for name in cases.datasheet_pool(nominal) + ('mass',)}
        gain = [t.values['gain'] for t in case.truths if t.label == 'actuator_gain']
        params['actuator_gain'] = {'value': scale * (gain[0] if gain else 1.0),
                                   'nominal': 1.0, 'sigma': 0.01}
    holdout = [{'name': 'h1', 'before': 3.0, 'after': 0.05, 'nrmse_before': 3.0,
                'nrmse_after': 0.055, 'noise_nrmse': 0.05},
               {'name': 'h2', 'before': 2.0, 'after': 0.04, 'nrmse_before': 2.0,
                'nrmse_after': 0.04, 'noise_nrmse': 0.04}]
    report = {'verdict': list(case.expected), 'effect_params': effect_params,
              'errors': {'train': [], 'holdout': holdout}}
    if calibration:
        report['calibration'] = {'params': params, 'undetermined': [], 'criterion': 'x'}
    return report


def _gain_case():
    return next(c for c in _datasheet('quarter', 40) if 'actuator_gain' in c.expected)


def test_datasheet_score_of_an_exact_report():
    case = _gain_case()
    scored = cases.score_datasheet(case, _exact_report(case))
    assert scored['exact'] and scored['missing'] == [] and scored['false_claims'] == []
    assert scored['fits_ok'] and scored['worst_fit'] == pytest.approx(0.0, abs=1e-9)
    fits = {f['parameter']: f for f in scored['fits']}
    assert set(fits) == set(cases.datasheet_pool(cases.VehicleParams.nominal('quarter'))) | {
        'actuator_gain'}
    assert fits['actuator_gain']['wrong'] and fits['actuator_gain']['fitted'] < 0
    # Held-out error: sqrt((0.055^2 + 0.04^2) / (0.05^2 + 0.04^2)) = 1.062.
    assert scored['holdout_noise']['pooled'] == pytest.approx(1.0621, rel=1e-3)
    assert scored['holdout_noise']['worst'] == pytest.approx(1.1)
    assert scored['holdout_ok']
    # A calibration that scaled every mass, stiffness, damping and the gain by 1.3 (the scale
    # the recordings cannot fix) is as right: ratios to the sprung mass are compared.
    calibrated = cases.score_datasheet(case, _exact_report(case, 1.3, calibration=True))
    assert calibrated['exact'] and calibrated['fits_ok'], calibrated['fits']
    assert {f['source'] for f in calibrated['fits']} == {'calibration'}
    # Without the mass in the calibration the same values are 30 % off.
    report = _exact_report(case, 1.3, calibration=True)
    del report['calibration']['params']['mass']
    assert not cases.score_datasheet(case, report)['fits_ok']


def test_datasheet_score_of_a_report_missing_a_name():
    case = _gain_case()
    report = _exact_report(case)
    dropped = next(n for n in case.expected if n.startswith('parameter:'))
    report['verdict'].remove(dropped)
    del report['effect_params'][dropped]
    scored = cases.score_datasheet(case, report)
    assert not scored['exact'] and scored['missing'] == [dropped]
    # The diagnosed model kept the datasheet value: off by the drawn factor.
    fit = next(f for f in scored['fits'] if f['parameter'] == dropped.split(':', 1)[1])
    assert fit['source'] == 'nominal' and abs(fit['error']) >= 1.0 - 1.0 / 1.5 - 1e-6
    assert not scored['fits_ok']
    # A sign left out: the gain is 1 in the diagnosed model, an error of more than 100 %.
    report = _exact_report(case)
    report['verdict'].remove('actuator_gain')
    del report['effect_params']['actuator_gain']
    scored = cases.score_datasheet(case, report)
    assert scored['missing'] == ['actuator_gain'] and not scored['fits_ok']
    assert next(f for f in scored['fits'] if f['parameter'] == 'actuator_gain')['error'] < -1.0


def test_datasheet_score_of_a_wrong_fitted_value_and_a_false_name():
    case = _gain_case()
    report = _exact_report(case)
    name = next(n for n in case.expected if n.startswith('parameter:'))
    field = name.split(':', 1)[1]
    report['effect_params'][name][field] *= 1.2
    scored = cases.score_datasheet(case, report)
    assert scored['exact'] and not scored['fits_ok']
    assert scored['worst_fit'] == pytest.approx(0.2, rel=1e-6)
    # Within 15 %: accepted.
    report['effect_params'][name][field] *= 1.1 / 1.2
    assert cases.score_datasheet(case, report)['fits_ok']
    # Read from the scale when the value is not given (no given_nominal_masses either).
    report = _exact_report(case)
    report['effect_params'][name][field] = None
    assert cases.score_datasheet(case, report)['fits_ok']
    # A parameter the datasheet had right, fitted off (an inertia): a fit to judge too.
    report = _exact_report(case, calibration=True)
    report['calibration']['params']['ixx'] = {'value': 1.3 * cases.NOMINAL.ixx / 4,
                                              'nominal': cases.NOMINAL.ixx / 4}
    scored = cases.score_datasheet(case, report)
    assert 'ixx' not in cases.VehicleParams.nominal('quarter').layout_spec.parameters
    assert scored['fits_ok']  # a quarter car has no ixx: not its parameter
    half = next(c for c in _datasheet('half_roll', 10))
    report = _exact_report(half, calibration=True)
    report['calibration']['params']['ixx'] = {'value': 1.3 * cases.NOMINAL.ixx / 2}
    ixx = next(f for f in cases.score_datasheet(half, report)['fits'] if f['parameter'] == 'ixx')
    assert not ixx['wrong'] and ixx['error'] == pytest.approx(0.3)
    # A name beyond the truth is a false claim; a held-out error at 2x noise misses.
    report = _exact_report(case)
    report['verdict'].append('sensor_delay')
    report['errors']['holdout'][0]['nrmse_after'] = 0.1
    report['errors']['holdout'][1]['nrmse_after'] = 0.08
    scored = cases.score_datasheet(case, report)
    assert not scored['exact'] and scored['false_claims'] == ['sensor_delay']
    assert scored['holdout_noise']['pooled'] == pytest.approx(2.0)
    assert not scored['holdout_ok']
    assert cases.holdout_noise_ratio({})['pooled'] is None
    # report.json's own keys: energies, pooled over the holdout recordings.
    energies = {'errors': {'holdout': [
        {'before': 1.1, 'after': 0.4, 'energy_before': 1.8, 'energy_after': 0.2,
         'noise_energy': 0.02},
        {'before': 2.9, 'after': 0.3, 'energy_before': 8.8, 'energy_after': 0.1,
         'noise_energy': 0.03}]}}
    ratio = cases.holdout_noise_ratio(energies)
    assert ratio['basis'] == 'energy' and ratio['pooled'] == pytest.approx(math.sqrt(6.0))
    assert ratio['worst'] == pytest.approx(math.sqrt(10.0))
    assert ratio['before'] == pytest.approx(math.sqrt(212.0))


def test_an_actuator_gain_reaches_an_engine_without_it_as_delivered_force():
    import gap_benchmark

    from ride7dof_ros.core.scenario import scenario_from_mapping

    got = []

    def emulate(scenario, effects, **kwargs):
        got.append((scenario, effects, kwargs))
        return gap_benchmark.load_engine('testvehicle')[0].emulate(
            dataclasses.replace(scenario, duration=0.01), effects, **kwargs)

    engine = gap_benchmark.Engine('fake', emulate, None, lambda name: name != 'actuator_gain')
    case = _gain_case()
    gain = next(t.values['gain'] for t in case.truths if t.label == 'actuator_gain')
    rec = next(r for r in case.recordings if r.kind == 'rig_steps')
    scenario = scenario_from_mapping(rec.scenario)
    trace = gap_benchmark.emulate(engine, case, scenario, case.effects, noise=None)
    (delivered, effects, kwargs), = got
    assert not any(e.startswith('actuator_gain') for e in effects)
    assert kwargs['params'] == cases.VehicleParams.nominal('quarter')
    assert [p.force for p in delivered.actuator] == pytest.approx(
        [gain * p.force for p in scenario.actuator])
    # The recording holds the command.
    assert np.array_equal(trace.forces, scenario.forces(trace.time, 'quarter'))


def test_datasheet_summary_counts_the_three_targets_per_layout():
    import gap_benchmark

    def result(layout, exact, fits, holdout, **extra):
        return dict({'case': f'c_{layout}', 'engine': 'testvehicle', 'index': 0,
                     'family': f'datasheet:{layout}', 'group': 'datasheet', 'layout': layout,
                     'visible': True, 'exact': exact, 'fits_ok': fits, 'holdout_ok': holdout,
                     'missing': [] if exact else ['parameter:kt'], 'false_claims': [],
                     'worst_fit': 0.05 if fits else 0.5, 'seconds': 10.0,
                     'holdout_noise': {'pooled': 1.1 if holdout else 3.0},
                     'expected': ['parameter:kt'], 'verdict': ['parameter:kt']}, **extra)

    results = [result('quarter', True, True, True), result('quarter', False, False, True),
               result('full', True, False, False),
               {'case': 'c_half', 'engine': 'testvehicle', 'skipped': 'layout'}]
    s = gap_benchmark.summarize_datasheet(results)
    assert (s['cases_scored'], s['exact'], s['fits_ok'], s['holdout_ok']) == (3, 2, 1, 2)
    assert s['exact_share'] == pytest.approx(2 / 3) and s['missing_total'] == 1
    assert s['layouts']['quarter'] == {'cases': 2, 'exact': 1, 'exact_share': 0.5,
                                       'fits_ok': 1, 'fits_ok_share': 0.5, 'holdout_ok': 2,
                                       'holdout_ok_share': 1.0}
    assert s['skipped'] == ['c_half'] and s['median_holdout_noise'] == pytest.approx(1.1)
    lines = gap_benchmark.datasheet_summary_lines('testvehicle', s)
    assert 'exact verdicts: 2/3 = 66.7 % -- MISSES >= 90 %' in lines[1]
    assert gap_benchmark._datasheet_row(results[0]).split()[:2] == ['c_quarter', 'testvehicle']
