# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Calibration of the linear model (issue 21) and the repeatability of repeated tests.

A rig whose datasheet is off in three ratings at once, with the actuator wired the other way,
is emulated by the package's own emulator (its equations, RK4, not the model the diagnosis
replays): the joint re-identification must recover every rating and the sign, the verdict must
name each of them, and ``report.json`` must carry ``calibration``. The cluster-robust
covariance is checked against the spread of estimates over many noise draws (an independent
reference), and the repeat detection on recordings with the same inputs and on drops.
"""

from __future__ import annotations

import dataclasses
import json
import types

import numpy as np
import pytest

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.scenario import ForcePulse, Scenario
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis import calibration, repeats
from ride7dof_ros.diagnosis.pipeline import diagnose, needs_calibration
from ride7dof_ros.diagnosis.report import write_report
from ride7dof_ros.emulator.effects import parse_effect
from ride7dof_ros.emulator.testvehicle import emulate

RIG = VehicleParams.from_mapping({'layout': 'quarter', 'mass': 2.45, 'mu': 1.0, 'ks': 900.0,
                                  'cs': 7.5, 'kt': 1250.0, 'ct': 5.0})
CHANNELS = ('disp_sprung_q', 'disp_unsprung_q')
#: The rig as built: three ratings off by 2.2-2.7x and the actuator wired the other way.
TRUTH = {'ks': 2000.0, 'cs': 20.0, 'kt': 3000.0}
EFFECTS = [f'parameter:{k}={v}' for k, v in TRUTH.items()] + ['actuator_gain:gain=-1']


def _scenario(i: int) -> Scenario:
    """Return a rig test: the base driven in time (a sweep or a sine), a pulse on the body."""
    kinds = [roads.SweptSine(amplitude=0.004, wavelength_start=2.0, wavelength_end=0.1,
                             length=4.0, start=0.5),
             roads.Sine(amplitude=0.003, wavelength=0.6)]
    pulses = (ForcePulse('q', 1.0 + 0.4 * i, 0.5, 3.0 if i % 2 else -3.0),)
    return Scenario(f'rig {i}', kinds[i % 2], speed=0.0, duration=4.0, actuator=pulses,
                    road_in_time=True)


@pytest.fixture(scope='module')
def datasheet_result(tmp_path_factory):
    parsed = [parse_effect(e) for e in EFFECTS]
    runs = [emulate(_scenario(i), parsed, RIG, rate_hz=500.0, seed=60 + i, channels=CHANNELS)
            for i in range(4)]
    result = diagnose(runs[:2], runs[2:], params=RIG)
    out = tmp_path_factory.mktemp('datasheet')
    report = write_report(out / 'report', result)
    return result, json.loads((out / 'report' / 'report.json').read_text()), report


@pytest.mark.slow
def test_a_datasheet_off_in_three_ratings_and_the_sign_is_recalibrated(datasheet_result):
    """Every rating within 3 % of the rig as built, the sign found, each named in the verdict."""
    result, report, _ = datasheet_result
    cal = result.calibration
    assert cal is not None and cal.warranted, [s.reason for s in result.steps]
    fitted = {p.name: p for p in cal.params}
    for name, value in TRUTH.items():
        assert fitted[name].value == pytest.approx(value, rel=0.03), name
        assert fitted[name].off
    assert fitted['actuator_gain'].value == pytest.approx(-1.0, rel=0.03)
    assert fitted['mu'].off is False and fitted['mu'].value == pytest.approx(1.0, rel=0.05)
    assert set(result.verdict) == {f'parameter:{k}' for k in TRUTH} | {'actuator_gain'}
    assert result.steps[0].accepted == 'calibration'
    # The gap is gone on the held-out runs, against the datasheet's error.
    pooled = result.pooled('holdout')
    assert pooled.before > 0.5 and pooled.after < 0.05 * pooled.before
    # report.json: the INTERFACE keys, absolute values under the nominal masses.
    keys = report['calibration']
    assert set(keys['params']) >= set(TRUTH) | {'actuator_gain'}
    assert {'value', 'nominal', 'sigma'} <= set(keys['params']['ks'])
    assert keys['normalisation'] == 'nominal_masses' and 'criterion' in keys
    assert report['effect_params']['parameter:ks']['ks'] == pytest.approx(2000.0, rel=0.03)
    assert report['effect_params']['actuator_gain']['gain'] == pytest.approx(-1.0, rel=0.03)


def test_the_sandwich_covariance_matches_the_spread_over_noise_draws():
    """
    The cluster-robust sigma of a fit agrees with the spread of its estimates over draws.

    A straight line through correlated noise (AR(1), correlation 0.9 between samples): the
    naive least-squares sigma is several times too small, the block sandwich is not.
    """
    rng = np.random.default_rng(5)
    n, block = 2000, 50
    x = np.linspace(-1.0, 1.0, n)
    rec = types.SimpleNamespace(y=np.zeros((n, 1)), active=np.array([True]), block=block)
    estimates, sigmas = [], []
    for _ in range(300):
        e = np.empty(n)
        e[0] = rng.normal()
        for i in range(1, n):
            e[i] = 0.9 * e[i - 1] + np.sqrt(1 - 0.81) * rng.normal()
        y = 0.3 * x + 0.1 * e

        def residuals(unit, y=y):
            return unit[0] * x - y

        slope = float(np.sum(x * y) / np.sum(x * x))
        cov = calibration._sandwich(residuals, np.array([slope]), [rec])
        estimates.append(slope)
        sigmas.append(float(np.sqrt(cov[0, 0])))
    spread = float(np.std(estimates))
    assert np.median(sigmas) == pytest.approx(spread, rel=0.25)


def _drop(initial: dict[str, float], seed: int, n: int = 500) -> object:
    """Return a stand-in free response: displacement channels and their initial positions."""
    from ride7dof_ros.core.trace import Trace

    rng = np.random.default_rng(seed)
    t = np.arange(n) / 500.0
    channels = {name: -v * np.exp(-t) * np.cos(9.0 * t) + 1e-4 * rng.normal(size=n)
                for name, v in initial.items()}
    meta = {'initial_state': 'measured', **{f'initial_{k}': v for k, v in initial.items()}}
    return Trace(time=t, start_ns=0, channels=channels, road=np.zeros((n, 2)),
                 speed=np.zeros(n), forces=np.zeros((n, 2)), meta=meta, layout='half_roll')


def test_drops_from_the_same_height_repeat_a_test_and_a_one_sided_drop_does_not():
    centre = {'disp_sprung_l': 0.029, 'disp_sprung_r': 0.027}
    again = {'disp_sprung_l': 0.031, 'disp_sprung_r': 0.028}
    left = {'disp_sprung_l': 0.030, 'disp_sprung_r': -0.004}
    a, b, c = _drop(centre, 1), _drop(again, 2), _drop(left, 3)
    assert repeats.same_test(a, b) and not repeats.same_test(a, c)
    found = repeats.repeatability([a, b, c], ['a', 'b', 'c'])
    assert [p[:2] for p in found.pairs] == [('a', 'b')]
    # Scaled to one height, the two differ only by their noise (1e-4 m against ~0.02 m rms).
    assert 0.0 < found.nrmse < 0.02
    assert found.to_dict() == {'nrmse': found.nrmse, 'pairs': [['a', 'b', found.nrmse]]}


def test_driven_runs_repeat_when_their_inputs_match_within_noise():
    run = [emulate(_scenario(0), [], RIG, rate_hz=500.0, seed=s, channels=CHANNELS)
           for s in (1, 2)]
    other = emulate(_scenario(1), [], RIG, rate_hz=500.0, seed=3, channels=CHANNELS)
    assert repeats.same_test(run[0], run[1])
    assert not repeats.same_test(run[0], other)
    spread = repeats.spread(run[0], run[1])
    assert 0.0 < spread < 0.05
    assert repeats.repeatability([run[0], other], ['a', 'b']) is None


def test_a_search_that_ends_well_needs_no_calibration():
    """No gap, or a verdict with nothing at a bound and nothing beyond the spread: no trigger."""
    fake = types.SimpleNamespace(gap_beyond_noise_=False)
    assert needs_calibration(fake, None) == []
    fake = types.SimpleNamespace(
        gap_beyond_noise_=True, verdict_=['parameter:ks'], at_bounds_={}, remaining_gap_=False,
        ranking_=[{'effect': 'parameter:ks', 'round': 1, 'identifiable': True, 'at_bound': []}],
        errors_={'overall': {'holdout_after': 0.01}, 'holdout': [{'noise_nrmse': 0.0005}]})
    assert needs_calibration(fake, None) == []
    bound = dataclasses.replace(repeats.Repeatability(0.001, ()), pairs=())
    fake.remaining_gap_ = True
    assert needs_calibration(fake, bound)
    # Repeats alike within their sensor noise (an emulator's) leave it to the noise tests.
    fake.errors_['holdout'][0]['noise_nrmse'] = 0.002
    assert needs_calibration(fake, bound) == []
    fake.ranking_[0]['at_bound'] = ['ks at the upper bound']
    assert any('at a bound' in why for why in needs_calibration(fake, None))


def test_repeats_closer_than_their_noise_are_not_a_run_to_run_spread():
    """Two copies of one run differ by less than the noise: no spread to judge against."""
    from ride7dof_ros.diagnosis.report import repeatability_sentence

    def result(spread: float) -> types.SimpleNamespace:
        held = [types.SimpleNamespace(noise_energy=1e-4)]  # a noise NRMSE of 0.01
        return types.SimpleNamespace(
            repeatability=repeats.Repeatability(spread, (('a', 'b', spread),)),
            pooled=lambda role: types.SimpleNamespace(after=0.05),
            role=lambda role: held)

    copies = repeatability_sentence(result(1e-15))
    assert 'not independent runs' in copies and 'times the rig repeatability' not in copies
    real = repeatability_sentence(result(0.02))
    assert '2.5 times the rig repeatability' in real, real
