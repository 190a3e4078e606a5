# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Localisation of the nominal model's residual: channels, mode-based bands, road events."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.signal

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.scenario import Scenario, load_scenario
from ride7dof_ros.core.sensors import CHANNELS, SensorNoise
from ride7dof_ros.core.simulation import replay, simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis.localization import (
    DECAY,
    FRONT,
    REAR,
    detect_events,
    localize,
    mode_bands,
    time_windows,
)

NOMINAL = VehicleParams()


def _bands_share(loc, low, high=np.inf):
    return sum(loc.bands[b.label] for b in loc.band_info if b.low >= low and b.high <= high)


@pytest.fixture(scope='module')
def pitch_test():
    """Return the paper's pitch test."""
    return load_scenario('paper_pitch_test')


def test_bands_follow_the_modes_and_tile_to_nyquist():
    """Band edges come from the model's body and wheel-hop modes."""
    bands = mode_bands(NOMINAL, 1000.0)
    freqs, _ = RideModel(NOMINAL).modes()
    assert bands[0].low == 0.0 and bands[-1].high == 500.0
    assert all(a.high == b.low for a, b in zip(bands[:-1], bands[1:]))
    body = next(b for b in bands if b.role == 'body modes')
    wheel = next(b for b in bands if b.role == 'wheel hop')
    # The three body modes (lowest) and the four wheel-hop modes fall in their bands.
    assert all(body.low <= f < body.high for f in freqs[:3])
    assert all(wheel.low <= f < wheel.high for f in freqs[3:])
    # A stiffer tire moves the wheel-hop band up.
    stiff = next(b for b in mode_bands(NOMINAL.with_changes(kt=60000.0)) if b.role == 'wheel hop')
    assert stiff.low > wheel.low
    assert all(b.label == f'{b.low:g}-{b.high:g} Hz' for b in bands)


def test_lowpass_puts_the_gap_in_the_high_bands(pitch_test):
    """A 15 Hz acquisition low-pass puts most of the gap above 8 Hz."""
    measured = simulate(pitch_test, NOMINAL, noise=SensorNoise(seed=2))
    sos = scipy.signal.butter(2, 15.0, fs=measured.rate_hz, output='sos')
    channels = {name: scipy.signal.sosfilt(sos, v - v[0]) + v[0]
                for name, v in measured.channels.items()}
    filtered = dataclasses.replace(measured, channels=channels)
    loc = localize([filtered], [replay(filtered, NOMINAL)], NOMINAL)
    above = _bands_share(loc, 8.0)
    assert above > 0.5
    assert max(loc.bands, key=loc.bands.get) in {b.label for b in loc.band_info if b.low >= 8}
    assert loc.beyond_noise


def test_iyy_error_puts_the_gap_in_pitch_at_body_modes(pitch_test):
    """A pitch inertia error shows in pitch at the body modes."""
    measured = simulate(pitch_test, NOMINAL.with_changes(iyy=4300.0), noise=SensorNoise(seed=1))
    loc = localize([measured], [replay(measured, NOMINAL)], NOMINAL)
    body_band = next(b.label for b in loc.band_info if b.role == 'body modes')
    assert max(loc.bands, key=loc.bands.get) == body_band
    assert max(loc.body, key=loc.body.get) == 'pitch'
    assert loc.channels['imu_wy'] == max(loc.channels[c] for c in CHANNELS)
    assert 'pitch' in loc.summary and '%' in loc.summary


def test_shares_sum_to_one_per_grouping_and_per_recording(pitch_test):
    """Every grouping sums to one, aggregated and per recording."""
    measured = [simulate(pitch_test, NOMINAL.with_changes(cs=2500.0), noise=SensorNoise(seed=s))
                for s in (3, 4)]
    loc = localize(measured, [replay(m, NOMINAL) for m in measured], NOMINAL, names=['a', 'b'])
    for result in [loc.to_dict()] + loc.per_recording:
        for key in ('channels', 'groups', 'body', 'bands', 'windows'):
            shares = result[key]
            assert sum(shares.values()) == pytest.approx(1.0)
            assert all(v >= 0 for v in shares.values())
        assert set(result['channels']) == set(CHANNELS)
    assert sum(c['share'] for c in loc.cells) == pytest.approx(1.0)
    assert [r['name'] for r in loc.per_recording] == ['a', 'b']


def test_no_gap_is_within_noise(pitch_test):
    """The nominal vehicle with noise only is reported within noise."""
    measured = simulate(pitch_test, NOMINAL, noise=SensorNoise(seed=5))
    loc = localize([measured], [replay(measured, NOMINAL)], NOMINAL)
    assert not loc.beyond_noise
    assert 'within the sensor noise' in loc.summary


def test_windows_come_from_the_recorded_road_at_any_epoch():
    """Impact windows come from the road alone, whatever the epoch."""
    speed, start_time, wheelbase = 7.0, 1.7, NOMINAL.wheelbase
    scenario = Scenario('bump', roads.Bump(start=speed * start_time), speed=speed, duration=5.0)
    trace = simulate(scenario, NOMINAL, rate_hz=500.0)
    trace = dataclasses.replace(trace, start_ns=1_765_000_000_123_456_789, meta={})
    events = detect_events(trace)
    assert events['front_impact'] == pytest.approx(start_time, abs=0.005)
    assert events['rear_impact'] == pytest.approx(start_time + wheelbase / speed, abs=0.005)
    windows = {w.label: (w.start, w.end) for w in time_windows(trace)}
    assert list(windows) == ['before obstacle', FRONT, REAR, DECAY]
    assert windows[FRONT][0] == pytest.approx(events['front_impact'])
    assert windows[REAR][0] == pytest.approx(events['rear_impact'])
    assert windows[DECAY][1] == pytest.approx(trace.time[-1])


def test_random_road_gets_fixed_windows():
    """A road active throughout gets fixed time spans."""
    scenario = Scenario('rough', roads.Iso8608Road('C', length=120.0, seed=1), speed=10.0,
                        duration=10.0)
    trace = simulate(scenario, NOMINAL, rate_hz=200.0)
    windows = time_windows(trace)
    assert windows[0].start == 0.0 and windows[-1].end == pytest.approx(10.0)
    assert all(w.label.endswith(' s') for w in windows)
    assert 2 <= len(windows) <= 6


def test_late_rear_effect_shows_in_the_rear_impact_window(pitch_test):
    """A rear-axle error shows from the rear impact on."""
    # Rear dampers only differ: the residual starts when the rear wheels hit the bump.
    measured = simulate(pitch_test, NOMINAL.with_changes(cs_rear=1500.0),
                        noise=SensorNoise(seed=6))
    loc = localize([measured], [replay(measured, NOMINAL)], NOMINAL)
    assert loc.windows[REAR] > loc.windows[FRONT]
    assert loc.windows['before obstacle'] < 0.05


def test_recordings_at_different_rates_share_one_set_of_bands(pitch_test):
    """A 500 Hz and a 1 kHz recording aggregate; the top band reaches the higher Nyquist."""
    params = NOMINAL.with_changes(cs=2500.0)
    measured = [simulate(pitch_test, params, rate_hz=rate, noise=SensorNoise(seed=8))
                for rate in (500.0, 1000.0)]
    loc = localize(measured, [replay(m, NOMINAL) for m in measured], NOMINAL)
    assert loc.band_info[-1].high == pytest.approx(500.0)
    assert sum(loc.bands.values()) == pytest.approx(1.0)
    assert [r['bands'] for r in loc.per_recording][0].keys() == loc.bands.keys()


def test_imu_offset_of_the_test_vehicle_shows_in_the_imu_accelerometer(pitch_test):
    """An IMU away from the CG (independent test-vehicle model) only changes the IMU readings."""
    from ride7dof_ros.diagnosis import plant
    from ride7dof_ros.emulator import emulate

    measured = emulate(pitch_test, ['imu_offset'], seed=3)
    loc = localize([measured], [plant.predict(measured)], NOMINAL)
    assert max(loc.groups, key=loc.groups.get) == 'body IMU accelerometer'
    assert loc.groups['body IMU accelerometer'] > 0.5
    assert 'IMU accelerometer' in loc.summary
