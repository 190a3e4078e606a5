# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""The seed's Figs. 2-5: the panels from a trace, the issue-11 peak table, ride7dof figures."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from ride7dof_ros import cli
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.paper import (
    PAPER_PANELS,
    PaperSettings,
    paper_signals,
    peak_table,
    plausibility,
)
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import SensorNoise
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError, RecordingError
from ride7dof_ros.io.recording import read_recording

ROOT = Path(__file__).resolve().parents[1]
NOMINAL_YAML = ROOT / 'config' / 'vehicle_nominal.yaml'
PAPER_YAML = ROOT / 'config' / 'vehicle_paper_figures.yaml'

#: Issue 11's table: (peak key, largest or smallest, value, resolution of the printed figure).
#: "+-150" for the jerk is checked on both signs. The resolution is the unit of the figure's
#: last digit: a figure printed as -0.06 stands for -0.055 ... -0.065.
ISSUE_TABLE = {
    'published': [('vertical_acceleration', 'max', 2.2, 0.1),
                  ('vertical_acceleration', 'min', -1.05, 0.01),
                  ('pitch_rate', 'max', 0.11, 0.01), ('pitch_rate', 'min', -0.06, 0.01),
                  ('jerk', 'max', 150.0, 10.0), ('jerk', 'min', -150.0, 10.0),
                  ('heave', 'max', 0.016, 0.001)],
    'kt230': [('vertical_acceleration', 'max', 13.9, 0.1),
              ('vertical_acceleration', 'min', -17.8, 0.1),
              ('pitch_rate', 'max', 0.27, 0.01), ('pitch_rate', 'min', -0.18, 0.01),
              ('jerk', 'max', 1400.0, 100.0), ('jerk', 'min', -1400.0, 100.0),
              ('heave', 'max', 0.024, 0.001)],
}
VEHICLES = {'published': NOMINAL_YAML, 'kt230': PAPER_YAML}


@pytest.fixture(scope='module')
def noise_free() -> dict:
    """Noise-free offline simulations of the pitch test, 1 kHz, for both vehicles."""
    out = {}
    for name, path in VEHICLES.items():
        params = VehicleParams.from_yaml(path)
        out[name] = (params, simulate(load_scenario('paper_pitch_test'), params))
    return out


def test_paper_vehicle_is_table1_with_ten_times_kt():
    """The paper-figures vehicle differs from the nominal (Table 1) only in K_t, times ten."""
    nominal = VehicleParams.from_yaml(NOMINAL_YAML)
    paper = VehicleParams.from_yaml(PAPER_YAML)
    assert nominal == VehicleParams()
    assert paper.kt_front == paper.kt_rear == 230000.0
    assert paper == nominal.with_changes(kt=10.0 * nominal.kt_front)


def test_plausibility_of_table1_and_the_paper_vehicle():
    """Table 1's K_t sags a tire 18 cm under the car; ten times K_t gives a car's 1.8 cm."""
    published = plausibility(VehicleParams())
    paper = plausibility(VehicleParams.from_yaml(PAPER_YAML))
    corner_load = 1250.0 * 9.81 * 0.6 / 2.0 + 50.0 * 9.81  # N, 60 % on the front axle
    assert published['tire_sag_m'] == pytest.approx(corner_load / 23000.0, rel=1e-3)
    assert published['tire_sag_m'] == pytest.approx(
        RideModel(VehicleParams()).static_loads()['tire_sag'][0])
    assert paper['tire_sag_m'] == pytest.approx(published['tire_sag_m'] / 10.0)
    assert published['wheel_hop_hz'] == pytest.approx(np.sqrt(40900.0 / 50.0) / 2 / np.pi)
    assert published['wheel_hop_hz'] < 5.0 < 10.0 < paper['wheel_hop_hz'] < 15.0
    assert 1.0 < paper['body_hz'] < 1.5
    assert published['dynamic_index'] == pytest.approx(3300.0 / (1250.0 * 1.04 * 1.56))


@pytest.mark.parametrize('vehicle', sorted(ISSUE_TABLE))
def test_noise_free_peaks_match_issue_table(noise_free, vehicle):
    """Each peak is within 5 % of issue 11's table (or within the rounding of its figure)."""
    params, trace = noise_free[vehicle]
    peaks = paper_signals(trace, params).peaks()
    bad = []
    for key, side, reference, resolution in ISSUE_TABLE[vehicle]:
        value = peaks[key][0 if side == 'max' else 1]
        tolerance = max(0.05 * abs(reference), 0.5 * resolution)
        if abs(value - reference) > tolerance:
            bad.append(f'{key} {side} {value:.4g} vs {reference:g} +- {tolerance:.3g}')
    assert not bad, bad


def test_heave_tracks_the_simulator_true_heave(noise_free):
    """The doubly integrated body IMU follows the model's heave state."""
    limits = {'published': 1.0e-3, 'kt230': 5.0e-5}  # measured 0.6 mm and 0.003 mm
    for vehicle, (params, trace) in noise_free.items():
        signals = paper_signals(trace, params)
        assert signals.heave_anchored
        error = np.max(np.abs(signals.heave - trace.states[:, 0]))
        assert error < limits[vehicle], (vehicle, error)


@pytest.mark.parametrize('seed', [0, 1, 2, 3])
def test_heave_with_sensor_noise_and_bias(noise_free, seed):
    """With the node's default noise and bias the heave stays within 3 mm (16-24 mm peaks)."""
    for vehicle, (params, truth) in noise_free.items():
        noisy = simulate(load_scenario('paper_pitch_test'), params,
                         noise=SensorNoise(seed=seed))
        signals = paper_signals(noisy, params)
        error = np.max(np.abs(signals.heave - truth.states[:, 0]))
        assert error < 3.0e-3, (vehicle, seed, error)


def test_signals_against_the_model_states(noise_free):
    """Acceleration is imu_az - g, pitch rate the model's nose-down rate, rest ends at 0.95 s."""
    params, trace = noise_free['kt230']
    signals = paper_signals(trace, params)
    assert signals.rest_until == pytest.approx(0.95, abs=2e-3)
    np.testing.assert_allclose(signals.vertical_acceleration,
                               trace.channels['imu_az'] - params.gravity, atol=1e-9)
    # Body pitch rate = cos(roll) * theta-dot; no roll in the pitch test.
    np.testing.assert_allclose(signals.pitch_rate, trace.states[:, 9], atol=1e-9)
    # Front wheels up first: nose up (negative) before the rear impact's nose down.
    t = signals.time
    front = (t > 1.0) & (t < 1.4)
    assert signals.pitch_rate[front].min() < -0.1 < 0.1 < signals.pitch_rate[t > 1.45].max()
    # The filtered jerk keeps the raw derivative's peaks within 2 %.
    raw = np.gradient(signals.vertical_acceleration, t)
    assert np.max(np.abs(signals.jerk)) == pytest.approx(np.max(np.abs(raw)), rel=0.02)


def test_low_rate_lowers_the_jerk_cutoff_and_moving_end_is_not_anchored():
    """At 200 Hz the cut-off is 80 Hz; a road still moving at the end leaves no anchor."""
    slow = simulate(load_scenario('paper_pitch_test'), rate_hz=200.0)
    assert paper_signals(slow).jerk_cutoff_hz == pytest.approx(80.0)
    moving = simulate(load_scenario('sine'), rate_hz=200.0)
    assert not paper_signals(moving).heave_anchored


def test_bad_settings_and_missing_channels_are_refused(noise_free):
    """Settings name the bad value; a trace without the body IMU is refused."""
    with pytest.raises(ParameterError, match='jerk_cutoff_hz.*-5'):
        PaperSettings(jerk_cutoff_hz=-5.0)
    with pytest.raises(ParameterError, match='jerk_order.*0'):
        PaperSettings(jerk_order=0)
    params, trace = noise_free['published']
    lacking = dataclasses.replace(
        trace, channels={k: v for k, v in trace.channels.items() if k != 'imu_wy'})
    with pytest.raises(RecordingError, match='imu_wy'):
        paper_signals(lacking, params)


def test_missing_samples_are_interpolated(noise_free):
    """
    A body IMU read at every second sample (NaN between) gives nearly the same peaks.

    Within 2 %, and 5 % for the jerk: linear interpolation between 500 Hz samples is itself a
    low-pass (measured: 1351 against 1382 m/s^3).
    """
    params, trace = noise_free['kt230']
    holes = {name: np.where(np.arange(len(values)) % 2 == 1, np.nan, values)
             for name, values in trace.channels.items()}
    sparse = paper_signals(dataclasses.replace(trace, channels=holes), params).peaks()
    for key, (high, low) in paper_signals(trace, params).peaks().items():
        rel = 0.05 if key == 'jerk' else 0.02
        assert sparse[key][0] == pytest.approx(high, rel=rel), key
        assert sparse[key][1] == pytest.approx(low, rel=rel), key


def test_peak_table_lists_the_paper_ranges(noise_free):
    """The printed table has the paper's ranges and one row per trace."""
    rows = {name: paper_signals(trace, params) for name, (params, trace) in noise_free.items()}
    text = peak_table(rows)
    assert '+1000 / -1000' in text and '+15.00 / -20.00' in text
    assert '+0.0400 / -0.0100' in text and '+0.350 / -0.250' in text
    assert [line.split()[0] for line in text.splitlines()[2:]] == ['published', 'kt230']


def test_figures_command_on_written_recordings(tmp_path, capsys):
    """``ride7dof figures`` draws a PNG from two recordings and its JSON matches the panels."""
    recordings = []
    for name, path in VEHICLES.items():
        out = tmp_path / name
        assert cli.main(['simulate', 'paper_pitch_test', '--no-noise', '--rate', '500',
                         '--vehicle', str(path), '--out', str(out)]) == 0
        recordings.append(out)
    png, peaks = tmp_path / 'fig' / 'paper.png', tmp_path / 'peaks.json'
    capsys.readouterr()
    code = cli.main(['figures', *map(str, recordings), '--label', 'Table 1',
                     '--label', 'K_t 230 kN/m', '--out', str(png), '--json', str(peaks),
                     '--title', 'pitch test'])
    printed = capsys.readouterr().out
    assert code == 0
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert png.stat().st_size < 400_000
    assert 'paper axis range' in printed and 'K_t 230 kN/m' in printed
    data = json.loads(peaks.read_text())
    assert set(data['paper_axis_ranges']) == {p.key for p in PAPER_PANELS}
    expected = paper_signals(read_recording(recordings[1]),
                             VehicleParams.from_yaml(PAPER_YAML)).peaks()
    got = data['traces']['K_t 230 kN/m']['peaks']
    for key, (high, low) in expected.items():
        assert got[key]['max'] == pytest.approx(high) and got[key]['min'] == pytest.approx(low)
    # The recording at 500 Hz still gives the issue's figure for the stiff tire.
    assert got['vertical_acceleration']['min'] == pytest.approx(-17.8, rel=0.05)


def test_figures_command_errors(tmp_path, capsys):
    """A label count that does not match, or a missing recording, ends with exit code 2."""
    assert cli.main(['figures', str(tmp_path / 'a'), '--label', 'x', '--label', 'y',
                     '--out', str(tmp_path / 'f.png')]) == 2
    assert 'one --label per recording' in capsys.readouterr().err
    assert cli.main(['figures', str(tmp_path / 'none'), '--out', str(tmp_path / 'f.png')]) == 2
    assert 'figures: error' in capsys.readouterr().err
    assert not (tmp_path / 'f.png').exists()


def test_demo_accepted_model_and_kt_finding():
    """The demo rebuilds the accepted model from a report and says what it made of K_t."""
    from ride7dof_ros.demo import accepted_model, kt_finding

    report = {'verdict': ['parameter:kt'],
              'effect_params': {'parameter:kt': {'kt': 230000.0, 'scale': 10.0}},
              'ranking': [{'effect': 'parameter:kt', 'params': {'kt': 230000.0}}]}
    config = accepted_model(report, VehicleParams())
    assert config.params == VehicleParams.from_yaml(PAPER_YAML)
    assert 'ACCEPTED (ranked 1 of 1): fitted K_t 230000 N/m = 10.00 x' in kt_finding(
        report, VehicleParams())
    missed = {'verdict': ['tire_damping'], 'effect_params': {},
              'ranking': [{'effect': 'tire_damping', 'params': {}},
                          {'effect': 'parameter:kt', 'params': {'kt': 46000.0}}]}
    assert 'not accepted (ranked 2 of 2): fitted K_t 46000 N/m = 2.00 x' in kt_finding(
        missed, VehicleParams())


def test_demo_vehicle_arguments_are_valid_node_parameters():
    """The demo's -p vehicle.* arguments are the node's parameters and carry the YAML's K_t."""
    from ride7dof_ros.demo import vehicle_arguments
    from ride7dof_ros.ros.config import config_from_parameters

    args = vehicle_arguments(VehicleParams.from_yaml(PAPER_YAML))
    values = dict(item.split(':=') for item in args[1::2])
    assert args[0::2] == ['-p'] * len(values)
    config = config_from_parameters({k: float(v) for k, v in values.items()})
    assert config.vehicle == VehicleParams.from_yaml(PAPER_YAML)


@pytest.mark.slow
def test_demo_node_records_the_paper_vehicle(tmp_path, ros_env):
    """The node, given the paper vehicle by the demo, records its -17.8 m/s^2 acceleration."""
    from ride7dof_ros.demo import run_node

    params = VehicleParams.from_yaml(PAPER_YAML)
    recording = tmp_path / 'rec'
    run_node(recording, tmp_path / 'node.log', params, duration=2.0, env=ros_env)
    signals = paper_signals(read_recording(recording), params)
    low = signals.peaks()['vertical_acceleration'][1]
    assert low == pytest.approx(-17.8, rel=0.05)
    # The ground truth that config/foxglove_layout.json shows is in the demo's recording.
    from mcap.reader import make_reader

    (bag,) = recording.glob('*.mcap')
    with bag.open('rb') as stream:
        topics = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert {'/odom', '/joint_states', '/tire/loads', '/tf', '/tf_static'} <= topics, topics


@pytest.mark.slow
def test_kt_gap_case_is_found_as_parameter_kt(tmp_path, capsys):
    """The headline gap: a K_t 230 kN/m car against the published nominal is parameter:kt."""
    dirs = []
    for scenario, seed in (('paper_pitch_test', 11), ('step', 13)):
        out = tmp_path / scenario
        assert cli.main(['emulate', scenario, '--effect', 'parameter:kt=230000', '--seed',
                         str(seed), '--out', str(out), '--vehicle', str(NOMINAL_YAML)]) == 0
        dirs.append(str(out))
    report_dir = tmp_path / 'report'
    assert cli.main(['gap', '--train', dirs[0], '--holdout', dirs[1], '--vehicle',
                     str(NOMINAL_YAML), '--candidates', 'parameter:kt', 'tire_damping',
                     'parameter:ks_front', 'parameter:mass', '--out', str(report_dir),
                     '--quiet']) == 0
    report = json.loads((report_dir / 'report.json').read_text())
    assert report['verdict'] == ['parameter:kt'], capsys.readouterr().out
    # Only the ratio to the nominal is determined without a force reference.
    assert report['effect_params']['parameter:kt']['scale'] == pytest.approx(10.0, rel=0.02)
    assert any(a['candidates'][0].startswith('scale:') for a in report['ambiguities'])
