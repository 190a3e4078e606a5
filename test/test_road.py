# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Road profiles: the paper's bump, ISO 8608 random roads, CSV profiles, sines and sweeps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from ride7dof_ros.core import road as roads
from ride7dof_ros.errors import ScenarioError

# ISO 8608:2016 Table F.1 (and 1995 Table 1): geometric mean of the displacement PSD of each
# class at n0 = 0.1 cycle/m, in 1e-6 m^3. Written out here, not read from the package.
ISO8608_GD0 = {'A': 16, 'B': 64, 'C': 256, 'D': 1024, 'E': 4096, 'F': 16384, 'G': 65536,
               'H': 262144}


def test_paper_bump_geometry():
    bump = roads.Bump(start=10.0)
    s = np.array([9.0, 10.0, 10.01, 10.02, 10.2, 10.38, 10.39, 10.4, 11.0])
    left, right = bump.heights(s)
    np.testing.assert_allclose(left, [0, 0, 0.0375, 0.075, 0.075, 0.075, 0.0375, 0, 0],
                               atol=1e-15)
    np.testing.assert_array_equal(left, right)
    fine = np.linspace(9.5, 11.0, 150001)
    height = bump.heights(fine)[0]
    # Area: 0.075 over the 0.36 m top plus two triangular 0.02 m ramps.
    assert np.trapezoid(height, fine) == pytest.approx(0.075 * (0.36 + 0.02), rel=1e-6)
    assert height.max() == 0.075
    support = fine[height > 0]
    assert support.min() == pytest.approx(10.0, abs=1e-4)
    assert support.max() == pytest.approx(10.4, abs=1e-4)
    assert bump.events() == {'obstacle_start': 10.0, 'obstacle_end': pytest.approx(10.4)}


@pytest.mark.parametrize('tracks', ['left', 'right'])
def test_one_track_bump(tracks):
    left, right = roads.Bump(start=0.0, tracks=tracks).heights(np.array([0.2]))
    assert (left[0], right[0]) == ((0.075, 0.0) if tracks == 'left' else (0.0, 0.075))


@pytest.mark.parametrize('kwargs,word', [
    ({'ramp': 0.3}, 'ramps'), ({'tracks': 'middle'}, 'middle'), ({'length': -1.0}, '-1.0'),
    ({'height': float('nan')}, 'nan')])
def test_bad_bump_names_the_value(kwargs, word):
    with pytest.raises(ScenarioError, match=word):
        roads.Bump(**kwargs)


def test_rear_wheels_are_one_wheelbase_behind():
    road = roads.Iso8608Road('C', length=60.0, seed=4)
    s = np.linspace(0.0, 60.0, 3001)
    wheels = road.wheel_heights(s, 2.6)
    left, right = road.heights(s - 2.6)
    np.testing.assert_array_equal(wheels[:, 2], left)
    np.testing.assert_array_equal(wheels[:, 3], right)
    np.testing.assert_array_equal(wheels[:, :2], np.column_stack(road.heights(s)))


def _psd(profile: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    n, psd = signal.welch(profile, fs=1.0 / resolution, nperseg=4096, detrend='linear')
    return n, psd


@pytest.mark.parametrize('road_class', list('ABCDEFGH'))
def test_iso8608_psd_follows_the_class(road_class):
    road = roads.Iso8608Road(road_class, length=400.0, seed=11 + ord(road_class))
    s = np.arange(10.0, 400.0, 0.02)
    left, right = road.heights(s)
    gd0 = ISO8608_GD0[road_class] * 1e-6
    for track in (left, right):
        n, psd = _psd(track, 0.02)
        # Compare band by band (octaves from 0.0625 to 4 cycle/m) with Gd(n0) (n / n0)^-2.
        for low in 0.0625 * 2.0 ** np.arange(6):
            band = (n >= low) & (n < 2 * low)
            expected = gd0 * (n[band] / 0.1) ** -2
            ratio = psd[band].mean() / expected.mean()
            assert 0.7 < ratio < 1.4, (low, ratio)
        # The log-log slope over 0.05-5 cycle/m is the standard's waviness w = 2.
        fit = (n > 0.05) & (n < 5)
        slope = np.polyfit(np.log(n[fit]), np.log(psd[fit]), 1)[0]
        assert slope == pytest.approx(-2.0, abs=0.1)
    # Independent tracks: low coherence over the band.
    n, coh = signal.coherence(left, right, fs=50.0, nperseg=2048)
    band = (n > 0.05) & (n < 5)
    assert coh[band].mean() < 0.15


@pytest.mark.parametrize('road_class', list('ABDEFGH'))
def test_iso8608_classes_scale_from_class_c(road_class):
    # With the same seed the profiles differ only in level: each class up is four times the
    # PSD (twice the amplitude).
    s = np.linspace(0.0, 40.0, 2001)
    base = np.column_stack(roads.Iso8608Road('C', 40.0, seed=1).heights(s))
    other = np.column_stack(roads.Iso8608Road(road_class, 40.0, seed=1).heights(s))
    ratio = np.sqrt(ISO8608_GD0[road_class] / ISO8608_GD0['C'])
    np.testing.assert_allclose(other, ratio * base, rtol=1e-12, atol=1e-18)


def test_iso8608_is_seeded():
    s = np.linspace(0.0, 40.0, 2001)
    first = np.column_stack(roads.Iso8608Road('C', 40.0, seed=1).heights(s))
    again = np.column_stack(roads.Iso8608Road('C', 40.0, seed=1).heights(s))
    other = np.column_stack(roads.Iso8608Road('C', 40.0, seed=2).heights(s))
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)
    # It starts level (fade-in) and is zero before its start.
    assert first[0, 0] == 0.0
    assert roads.Iso8608Road('C', 20.0, seed=1, start=20.0).heights(np.array([5.0]))[0][0] == 0


def test_iso8608_bad_class():
    with pytest.raises(ScenarioError, match="'Z'"):
        roads.Iso8608Road('Z')


def test_csv_road_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    distance = np.cumsum(rng.uniform(0.01, 0.05, 200))
    left, right = rng.normal(0, 0.01, 200), rng.normal(0, 0.01, 200)
    path = tmp_path / 'road.csv'
    np.savetxt(path, np.column_stack([distance, left, right]), delimiter=',',
               header='distance,left,right', comments='', fmt='%.17g')
    road = roads.CsvRoad(path)
    got_left, got_right = road.heights(distance)
    np.testing.assert_array_equal(got_left, left)
    np.testing.assert_array_equal(got_right, right)
    middle = (distance[:-1] + distance[1:]) / 2
    np.testing.assert_allclose(road.heights(middle)[0], (left[:-1] + left[1:]) / 2, atol=1e-15)


@pytest.mark.parametrize('content,word', [('0,0,0\n1,x,0\n', 'three numbers'),
                                          ('0,0,0\n', 'two rows'),
                                          ('0,0,0\n0,1,1\n', 'increase'),
                                          ('0,0,0\n1,nan,0\n', 'NaN')])
def test_bad_csv_names_the_file_and_problem(tmp_path, content, word):
    path = tmp_path / 'bad.csv'
    path.write_text(content)
    with pytest.raises(ScenarioError, match=word) as info:
        roads.CsvRoad(path)
    assert 'bad.csv' in str(info.value)


def test_missing_csv_names_the_file(tmp_path):
    with pytest.raises(ScenarioError, match='nothere.csv'):
        roads.CsvRoad(tmp_path / 'nothere.csv')


def _dominant_frequency(values: np.ndarray, rate: float) -> float:
    spectrum = np.abs(np.fft.rfft(values * np.hanning(len(values))))
    freqs = np.fft.rfftfreq(len(values), 1.0 / rate)
    return float(freqs[np.argmax(spectrum)])


@pytest.mark.parametrize('speed,wavelength', [(10.0, 10.0), (20.0, 4.0), (5.0, 0.5)])
def test_sine_frequency_is_speed_over_wavelength(speed, wavelength):
    road = roads.Sine(amplitude=0.01, wavelength=wavelength)
    rate = 1000.0
    t = np.arange(0, 20.0, 1 / rate)
    left, right = road.heights(speed * t)
    assert _dominant_frequency(left, rate) == pytest.approx(speed / wavelength, rel=0.01)
    assert np.abs(left).max() == pytest.approx(0.01, rel=1e-3)
    np.testing.assert_array_equal(left, right)
    anti = roads.Sine(amplitude=0.01, wavelength=wavelength, antiphase=True)
    a_left, a_right = anti.heights(speed * t)
    np.testing.assert_array_equal(a_right, -a_left)


def test_swept_sine_sweeps_between_its_wavelengths():
    road = roads.SweptSine(amplitude=0.004, wavelength_start=20.0, wavelength_end=0.5,
                           length=200.0, start=5.0)
    s = np.arange(0.0, 210.0, 0.001)
    height = road.heights(s)[0]
    assert np.all(height[s < 5.0] == 0) and np.all(height[s > 205.0] == 0)
    assert np.abs(height).max() == pytest.approx(0.004, rel=1e-3)

    def cycles(lo, hi):
        inside = height[(s > 5.0 + lo) & (s < 5.0 + hi)]
        return np.count_nonzero(np.diff(np.signbit(inside))) / 2

    # Spatial frequency rising linearly from 1/20 to 1/0.5 cycle/m: the number of cycles over
    # [lo, hi] is the integral of n(u) = 1/20 + (1/0.5 - 1/20) u / 200.
    for lo, hi in ((0.0, 40.0), (80.0, 120.0), (180.0, 200.0)):
        expected = (hi - lo) / 20.0 + (2.0 - 0.05) * (hi ** 2 - lo ** 2) / 400.0
        assert cycles(lo, hi) == pytest.approx(expected, abs=1.0)


def test_step_road():
    left, right = roads.Step(height=0.02, start=3.0).heights(np.array([2.999, 3.0, 4.0]))
    np.testing.assert_array_equal(left, [0.0, 0.02, 0.02])
    np.testing.assert_array_equal(left, right)
    assert np.all(roads.Flat().heights(np.arange(5.0))[0] == 0)
