# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Tests of the diagnosis metrics (residuals, scales, noise floor, NRMSE, body channels)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import CHANNELS
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.diagnosis import metrics
from ride7dof_ros.errors import DiagnosisError


def _trace(channels: dict[str, np.ndarray], start_ns: int = 0) -> Trace:
    n = len(next(iter(channels.values())))
    return Trace(time=np.arange(n) * 1e-3, start_ns=start_ns, channels=channels,
                 road=np.zeros((n, 4)), speed=np.zeros(n), forces=np.zeros((n, 4)))


def test_residual_removes_the_constant_bias_and_masks_nan():
    t = np.arange(2000) * 1e-3
    signal = np.sin(2 * np.pi * 3 * t)
    extra = 0.1 * np.cos(2 * np.pi * 7 * t)
    measured = signal + extra + 0.37
    measured[100] = np.nan
    names, res = metrics.residuals(_trace({'a': measured}), _trace({'a': signal}))
    assert names == ('a',)
    valid = np.isfinite(measured)
    assert np.isnan(res[100, 0])
    expected = extra[valid] - np.mean(extra[valid])
    np.testing.assert_allclose(res[valid, 0], expected, atol=1e-12)


def test_noise_floor_finds_white_noise_under_a_smooth_signal():
    rng = np.random.default_rng(3)
    t = np.arange(20000) * 1e-3
    values = 2.0 * np.sin(2 * np.pi * 1.5 * t) + rng.normal(0, 0.05, t.size)
    floor = metrics.noise_floor(_trace({'a': values}))['a']
    assert floor == pytest.approx(0.05, rel=0.05)


def test_nrmse_is_rms_residual_over_dynamic_rms():
    rng = np.random.default_rng(4)
    t = np.arange(5000) * 1e-3
    pred = np.sin(2 * np.pi * 2 * t)
    meas = pred + 0.2 * np.sin(2 * np.pi * 5 * t) + 3.0
    dead = rng.normal(0, 0.01, t.size)
    overall, per = metrics.nrmse(_trace({'a': meas, 'b': dead}),
                                 _trace({'a': pred, 'b': np.zeros(t.size)}))
    expected = np.sqrt(np.mean((0.2 * np.sin(2 * np.pi * 5 * t)) ** 2)) / np.std(meas)
    assert per['a'] == pytest.approx(expected, rel=1e-3)
    # The dead channel is floored at three noise floors and left out of the overall mean.
    assert per['b'] == pytest.approx(1.0 / 3.0, rel=0.1)
    assert overall == pytest.approx(per['a'])
    same, _ = metrics.nrmse(_trace({'a': meas}), _trace({'a': meas}))
    assert same == 0.0


def test_nrmse_ignores_the_epoch_and_needs_matching_traces():
    trace = simulate(load_scenario('step'), rate_hz=200.0)
    other = dataclasses.replace(trace, start_ns=1_700_000_000_000_000_000)
    assert metrics.nrmse(trace, trace) == metrics.nrmse(other, trace)
    short = _trace({'imu_ax': np.zeros(10)})
    with pytest.raises(DiagnosisError, match='differ in length'):
        metrics.nrmse(trace, short)


def test_body_channels_reconstruct_heave_roll_pitch_accelerations():
    trace = simulate(load_scenario('left_bump'), rate_hz=500.0)
    model = RideModel()
    qdd = model.accelerations(trace.states, np.hstack([trace.road, trace.forces]))
    body = metrics.body_channels(trace)
    assert set(metrics.BODY_CHANNELS) <= set(body.channels)
    assert set(CHANNELS) <= set(body.channels)
    for i, name in enumerate(metrics.BODY_CHANNELS):
        scale = np.max(np.abs(qdd[:, i]))
        # Small-angle kinematics: the corner readings hold cos/centripetal terms of order 1e-3.
        np.testing.assert_allclose(body.channels[name], qdd[:, i], atol=0.02 * scale)


def test_a_quantised_channel_has_at_least_its_quantisation_noise():
    """Encoder counts that rarely change give a third-difference noise of 0; q/sqrt(12) stays."""
    t = np.arange(0.0, 4.0, 0.002)
    step = 1e-5
    counts = np.floor(0.003 * np.sin(2 * np.pi * 0.5 * t) / step) * step + 0.0123
    assert metrics.quantum(counts) == pytest.approx(step, rel=1e-6)
    assert metrics.noise_std(counts)[0] >= step / np.sqrt(12.0) * (1 - 1e-9)
    smooth = 0.003 * np.sin(2 * np.pi * 0.5 * t)
    assert metrics.quantum(smooth) == 0.0
    assert metrics.quantum(counts + 0.3 * step * np.sin(7 * t)) == 0.0


def test_a_channel_active_in_one_recording_is_weighed_in_every_one():
    """The diagnosis weighs the same channels in every recording (metrics.shared_active)."""
    rng = np.random.default_rng(3)
    t = np.arange(4000) / 1000.0
    noise = 0.05
    moving = np.sin(2 * np.pi * 1.5 * t)
    quiet = 0.5 * metrics.ACTIVE_FACTOR * noise * np.sin(2 * np.pi * 1.5 * t)
    first = _trace({'imu_az': quiet + noise * rng.standard_normal(t.size),
                    'sprung_fl': moving + noise * rng.standard_normal(t.size)})
    second = _trace({'imu_az': moving + noise * rng.standard_normal(t.size),
                     'sprung_fl': moving + noise * rng.standard_normal(t.size)})
    names = ('imu_az', 'sprung_fl')
    alone = metrics.active_mask(first.matrix(names), metrics.trace_noise(first, names))
    assert alone.tolist() == [False, True]  # by itself the first hardly moves imu_az
    assert metrics.shared_active(first, names, [first, second]).tolist() == [True, True]
    assert metrics.shared_active(first, names, [first]).tolist() == [False, True]


def _ar1(phi: float, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    e = rng.standard_normal(n + 500)
    x = np.zeros_like(e)
    for i in range(1, e.size):
        x[i] = phi * x[i - 1] + e[i]
    return x[500:]  # stationary: the start-up transient dropped


@pytest.mark.parametrize('phi', [0.0, 0.8])
def test_variance_terms_match_bartletts_formulas_for_an_ar1_series(phi):
    """For AR(1) ``sum rho_k = phi/(1-phi)`` and ``sum rho_k^2 = phi^2/(1-phi^2)``: exact."""
    n = 20000
    share, error = metrics.variance_terms(_ar1(phi, n, seed=5))
    assert share == pytest.approx((1 + phi) / (1 - phi) / n, rel=0.15)
    assert error == pytest.approx(np.sqrt(2.0 / n * (1 + phi ** 2) / (1 - phi ** 2)), rel=0.1)


def test_a_coloured_quiet_window_makes_a_less_certain_noise_floor():
    """Same variance, fewer independent samples: the noise energy's error grows, no bias."""
    n, quiet = 3000, 1000
    road = np.zeros((n, 4))
    road[quiet + 100:, 0] = 0.01  # the road changes after a quiet second

    def trace(values):
        return dataclasses.replace(_trace({'a': values}), road=road)

    white = trace(np.random.default_rng(1).standard_normal(n))
    coloured = _ar1(0.9, n, seed=2)
    coloured = trace(coloured / coloured.std())
    noise_w, error_w, sources_w = metrics.noise_estimate(white, ('a',))
    noise_c, error_c, _ = metrics.noise_estimate(coloured, ('a',))
    assert sources_w == ()
    assert error_w[0] == pytest.approx(np.sqrt(2.0 / quiet), rel=0.2)
    assert error_c[0] > 2.5 * error_w[0]  # AR(1) at 0.9: sqrt(1.81 / 0.19) = 3.1 times
    assert noise_c[0] == pytest.approx(1.0, abs=3 * error_c[0])
    # A recording without a quiet window borrows its peers' colour, and with it their error.
    moving = dataclasses.replace(white, road=np.tile(np.linspace(0, 0.01, n)[:, None], 4))
    _, error_m, sources_m = metrics.noise_estimate(moving, ('a',), [moving, coloured])
    assert sources_m == (1,)
    assert error_m[0] == pytest.approx(error_c[0])
