# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
ISO 2631-1 comfort figures against the standard's tables and closed forms.

Reference values: ISO 2631-1:1997 Table 3, the principal frequency weightings W_k and W_d at
the one-third-octave band centres (factors x 1000), as transcribed in a public ISO 2631-1
analyser (``ISO2631Analyzer``, "Exact frequency weightings from ISO 2631-1 Tables 3 and 4",
found by code search); they agree with the table as printed in the standard.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from ride7dof_ros.core import comfort
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.errors import ParameterError

BANDS = [0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5,
         3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0]
TABLE3_WK = [31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631,
             804, 967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132]
TABLE3_WD = [62.4, 97.3, 158, 243, 365, 530, 713, 853, 944, 992, 1011, 1008, 968, 890, 776,
             642, 512, 409, 323, 253, 212, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1]


@pytest.mark.parametrize('weighting,table', [(comfort.W_K, TABLE3_WK),
                                             (comfort.W_D, TABLE3_WD)], ids=['W_k', 'W_d'])
def test_weighting_factors_match_iso_2631_table_3(weighting, table):
    factors = weighting.factor(np.array(BANDS)) * 1000
    # The table is given to three significant digits. Its W_d entry at 10 Hz (212) is off the
    # 1/f slope of its neighbours (253 at 8 Hz, 161 at 12.5 Hz); the formula gives 201.7, so
    # that one entry gets a 6 % tolerance.
    for band, got, expected in zip(BANDS, factors, table):
        odd = weighting is comfort.W_D and band == 10.0
        assert got == pytest.approx(expected, rel=0.06 if odd else 0.01, abs=0.6), band


def test_weighting_shape():
    wk = comfort.W_K.factor(np.array([1.0, 5.0, 6.3, 8.0]))
    assert 0.45 < wk[0] < 0.55 and np.all(np.abs(wk[1:] - 1.0) < 0.06)
    # W_d is flat below 2 Hz and falls 6 dB per octave (1/f) well above it.
    wd = comfort.W_D.factor(np.array([1.0, 20.0, 40.0]))
    assert wd[0] == pytest.approx(1.0, abs=0.02)
    assert wd[1] / wd[2] == pytest.approx(2.0, rel=0.03)


def _sine(freq, amplitude, rate=500.0, duration=120.0):
    t = np.arange(0, duration, 1 / rate)
    return t, amplitude * np.sin(2 * np.pi * freq * t)


@pytest.mark.parametrize('freq', [0.8, 1.0, 4.0, 6.3, 16.0])
@pytest.mark.parametrize('weighting', [comfort.W_K, comfort.W_D], ids=['W_k', 'W_d'])
def test_sine_rms_and_vdv(freq, weighting):
    amplitude, rate, duration = 1.5, 500.0, 120.0
    _, accel = _sine(freq, amplitude, rate, duration)
    a_w = comfort.weighted(accel, rate, weighting)
    gain = float(weighting.factor(freq))
    assert comfort.rms(a_w) == pytest.approx(amplitude / np.sqrt(2) * gain, rel=0.01)
    # VDV of a sine: (int (A sin)^4 dt)^(1/4) = A (3 T / 8)^(1/4).
    assert comfort.vdv(a_w, rate) == pytest.approx(amplitude * gain * (3 * duration / 8) ** 0.25,
                                                   rel=0.01)
    # Past the start-up transient of the filter, the crest factor of a sine.
    assert comfort.crest_factor(a_w[int(10 * rate):]) == pytest.approx(np.sqrt(2), rel=0.01)


def test_weighting_filter_equals_analog_filter_in_time():
    # An independent time-domain filter: the same analog transfer function as polynomials,
    # simulated exactly by scipy's lsim on the linearly interpolated signal.
    s = np.poly1d([1, 0])
    corners = dict(w1=0.4, w2=100.0, w3=12.5, w4=12.5, w5=2.37, w6=3.35)
    w = {k: 2 * np.pi * f for k, f in corners.items()}
    num = (s ** 2) * w['w2'] ** 2 * (s + w['w3']) * w['w4'] ** 2 \
        * (s ** 2 + w['w5'] / 0.91 * s + w['w5'] ** 2)
    den = (s ** 2 + np.sqrt(2) * w['w1'] * s + w['w1'] ** 2) \
        * (s ** 2 + np.sqrt(2) * w['w2'] * s + w['w2'] ** 2) \
        * (s ** 2 + w['w4'] / 0.63 * s + w['w4'] ** 2) * w['w3'] \
        * (s ** 2 + w['w6'] / 0.91 * s + w['w6'] ** 2)
    rate = 1000.0
    t = np.arange(0, 20.0, 1 / rate)
    accel = (np.sin(2 * np.pi * 0.7 * t) + 0.5 * np.sin(2 * np.pi * 3.1 * t + 1)
             + 0.3 * np.sin(2 * np.pi * 9.0 * t + 2)) * np.clip(t, 0, 1)
    _, expected, _ = signal.lsim((num.coeffs, den.coeffs), accel, t)
    got = comfort.weighted(accel, rate, comfort.W_K)
    assert np.abs(got - expected).max() < 0.01 * np.abs(expected).max()


def test_total_value_and_reaction():
    assert comfort.total_value(0.3, 0.4, 1.2) == pytest.approx(1.3)
    assert comfort.total_value(1.0, 1.0, 1.0, k=(1.4, 1.4, 1.0)) == pytest.approx(
        np.sqrt(1.96 + 1.96 + 1.0))
    assert comfort.comfort_reaction(0.2) == 'not uncomfortable'
    assert comfort.comfort_reaction(0.7) == 'fairly uncomfortable'
    assert comfort.comfort_reaction(3.0) == 'extremely uncomfortable'


def _trace(ax, ay, az, rate):
    n = len(az)
    channels = {'imu_ax': ax, 'imu_ay': ay, 'imu_az': az}
    return Trace(time=np.arange(n) / rate, start_ns=0, channels=channels,
                 road=np.zeros((n, 4)), speed=np.zeros(n), forces=np.zeros((n, 4)))


def test_summary_of_a_known_vibration():
    rate = 500.0
    t, vertical = _sine(5.0, 0.8, rate, 60.0)
    _, fore_aft = _sine(1.0, 0.3, rate, 60.0)
    trace = _trace(fore_aft - 0.2, np.zeros_like(t), 9.81 + vertical, rate)
    summary = comfort.comfort_summary(trace)
    a_wz = 0.8 / np.sqrt(2) * float(comfort.W_K.factor(5.0))
    a_wx = 0.3 / np.sqrt(2) * float(comfort.W_D.factor(1.0))
    assert summary['a_wz'] == pytest.approx(a_wz, rel=0.01)  # gravity removed
    assert summary['a_wx'] == pytest.approx(a_wx, rel=0.02)  # static tilt removed
    assert summary['a_wy'] == 0.0
    assert summary['a_v'] == pytest.approx(np.hypot(a_wx, a_wz), rel=0.01)
    assert summary['vdv_z'] == pytest.approx(
        0.8 * float(comfort.W_K.factor(5.0)) * (3 * 60.0 / 8) ** 0.25, rel=0.01)
    assert summary['weightings'] == {'x': 'W_d', 'y': 'W_d', 'z': 'W_k'}
    assert summary['comfort'] == comfort.comfort_reaction(summary['a_v'])


def test_summary_of_the_paper_pitch_test():
    trace = simulate(load_scenario('paper_pitch_test'))
    summary = comfort.comfort_summary(trace)
    # The bump on both tracks: vertical and fore-aft (pitch tilts gravity), no lateral.
    assert summary['a_wz'] > 0.05 and summary['a_wx'] > 0.001
    assert summary['a_wy'] < 1e-9
    assert summary['vdv_z'] > summary['a_wz']  # a short shock over a 5 s run
    assert summary['crest_z'] > 3


def test_bad_signals_name_the_problem():
    with pytest.raises(ParameterError, match='NaN'):
        comfort.weighted(np.array([0.0, np.nan, 1.0]), 100.0, comfort.W_K)
    with pytest.raises(ParameterError, match='-5'):
        comfort.vdv(np.zeros(10), -5)
    with pytest.raises(ParameterError, match='q4'):
        comfort.Weighting('bad', 0.4, 100, 2, 2, q4=0.0)
