# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The gap diagnosis on reduced layouts and rigs (issue 9).

The candidate plant runs a quarter or half car as the full car it restricts: it must equal the
core simulation of the layout itself (an independent path: the projected equations), with tire
damping and displacement channels. On a quarter-car rig the diagnosis names a guide friction,
gives the fitted values, and, on recordings driven by the base alone, reports that only ratios
are determined instead of an absolute stiffness.
"""

from __future__ import annotations

import numpy as np
import pytest

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.scenario import ForcePulse, Scenario
from ride7dof_ros.core.sensors import SensorLayout, layout_channels
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis import plant
from ride7dof_ros.diagnosis.candidates import (
    SEARCH_MARGIN,
    catalogue,
    get_candidates,
    vehicle_class,
)
from ride7dof_ros.diagnosis.pipeline import diagnose
from ride7dof_ros.diagnosis.plant import PlantConfig
from ride7dof_ros.diagnosis.selection import determined_combinations, scaled_config
from ride7dof_ros.emulator.effects import parse_effect
from ride7dof_ros.emulator.testvehicle import emulate
from ride7dof_ros.errors import DiagnosisError
from ride7dof_ros.io.recording import read_recording, write_recording

RIG = VehicleParams.from_mapping({'layout': 'quarter', 'mass': 2.45, 'mu': 1.0, 'ks': 900.0,
                                  'cs': 7.5, 'kt': 1250.0, 'ct': 5.0})
RIG_CHANNELS = ('disp_sprung_q', 'disp_unsprung_q')


def _scenario(i: int, force: bool = True) -> Scenario:
    # A rig's base is driven in time, standing still (speed 0), as an imported rig recording.
    kinds = [roads.SweptSine(amplitude=0.004, wavelength_start=2.0, wavelength_end=0.1,
                             length=8.0, start=0.5),
             roads.Sine(amplitude=0.003, wavelength=0.5)]
    pulses = (ForcePulse('q', 1.0 + 0.3 * i, 0.5, 3.0),) if force else ()
    return Scenario(f'rig {i}', kinds[i % 2], speed=0.0, duration=8.0, actuator=pulses,
                    road_in_time=True)


def _rig_runs(effects, force=True, n=4):
    parsed = [parse_effect(e) for e in effects]
    runs = [emulate(_scenario(i, force), parsed, RIG, rate_hz=500.0, seed=40 + i,
                    channels=RIG_CHANNELS) for i in range(n)]
    assert all(np.all(run.speed == 0.0) for run in runs)
    return runs[:2], runs[2:]


@pytest.mark.parametrize('layout', ['quarter', 'half_pitch', 'half_roll'])
def test_the_plant_equals_the_layouts_own_simulation(layout):
    """Every channel of a reduced layout, tire damping included, as the layout's own model."""
    params = VehicleParams.nominal(layout).with_changes(ct=400.0)
    scenario = Scenario('bump', roads.Bump(height=0.03, length=2.0, start=3.0), speed=8.0,
                        duration=2.0)
    channels = layout_channels(layout)
    trace = simulate(scenario, params, rate_hz=500.0, layout=SensorLayout(channels=channels))
    out = plant.simulate(trace, PlantConfig(params=params), channels=channels)
    for i, name in enumerate(channels):
        scale = max(float(np.ptp(trace.channels[name])), 1e-9)
        np.testing.assert_allclose(out[:, i], trace.channels[name], atol=1e-8 * scale + 1e-12,
                                   err_msg=name)
    predicted = plant.predict(trace, PlantConfig(params=params))
    assert predicted.layout == layout and predicted.states.shape[1] == trace.states.shape[1]
    np.testing.assert_allclose(predicted.states, trace.states, atol=1e-9)


def test_the_plant_refuses_a_vehicle_of_another_layout():
    trace = simulate(Scenario('flat', roads.Flat(), speed=0.0, duration=0.5), RIG,
                     rate_hz=500.0)
    with pytest.raises(DiagnosisError, match='layout quarter.*layout full'):
        plant.simulate(trace, PlantConfig())


def test_a_guide_beyond_the_spring_forces_holds_the_body():
    """
    Coulomb friction beyond every force the springs pass keeps the body still.

    The base moves 5 mm; the springs in series pass at most ``ks kt / (ks + kt)`` times that,
    2.6 N. Below it the body slides less, beyond it (4 N) it sticks, up to the chatter of a
    friction force held over a step, which shrinks with the step.
    """
    base = Scenario('sine', roads.Sine(amplitude=0.005, wavelength=1.0), speed=0.0,
                    duration=3.0, road_in_time=True)
    spread = {}
    for rate in (500.0, 2000.0):
        trace = simulate(base, RIG, rate_hz=rate)
        for force in (0.0, 1.0, 2.0, 4.0):
            out = plant.simulate(trace, PlantConfig(params=RIG, guide_friction=(force, 0.0,
                                                                                1e-5)),
                                 channels=('disp_sprung_q',))
            spread[rate, force] = float(np.ptp(out))
    for rate in (500.0, 2000.0):
        moving = [spread[rate, f] for f in (0.0, 1.0, 2.0)]
        assert moving == sorted(moving, reverse=True) and moving[-1] > 0.3 * moving[0]
    assert spread[500.0, 4.0] < 0.1 * spread[500.0, 0.0]
    assert spread[2000.0, 4.0] < 0.3 * spread[500.0, 4.0]


def test_a_quarter_rig_has_rig_ranges_and_its_own_families():
    """A few-kilogram plate is a rig: ranges around its ratings, no payload, bar or IMU."""
    assert vehicle_class(RIG) == 'rig' and vehicle_class(VehicleParams()) == 'passenger_car'
    every = catalogue(RIG, stationary=True)
    assert {'parameter:mass', 'parameter:ks', 'parameter:cs', 'parameter:kt', 'parameter:mu',
            'parameter:ct', 'guide_friction', 'sensor_drift', 'actuator_gain',
            'actuator_lag'} <= set(every)
    assert not {'payload', 'anti_roll_bar', 'imu_offset'} & set(every)
    ks = every['parameter:ks']
    assert ks.physical == ((pytest.approx(450.0), pytest.approx(1800.0)),)
    assert ks.lower[0] == pytest.approx(450.0 / SEARCH_MARGIN)
    assert ks.upper[0] == pytest.approx(1800.0 * SEARCH_MARGIN)
    # Friction bounded by a third of the plate's weight, not by a car's kilonewton.
    assert every['guide_friction'].upper[0] == pytest.approx(2.45 * 9.81 / 3.0)
    assert 'guide_friction' not in catalogue(RIG, stationary=False)
    with pytest.raises(DiagnosisError, match='payload'):
        get_candidates(['payload'], RIG)


def test_scaling_every_mass_stiffness_and_damping_changes_nothing_without_force():
    """The invariance the scale ambiguity rests on, and what it leaves determined."""
    trace = simulate(_scenario(0, force=False), RIG, rate_hz=500.0)
    trace.channels.update(dict(zip(RIG_CHANNELS, plant.simulate(
        trace, PlantConfig(params=RIG), channels=RIG_CHANNELS).T)))
    config = PlantConfig(params=RIG, guide_friction=(0.5, 0.2, 1e-4))
    out = plant.simulate(trace, config, channels=RIG_CHANNELS)
    scaled = plant.simulate(trace, scaled_config(config, 1.7), channels=RIG_CHANNELS)
    np.testing.assert_allclose(scaled, out, atol=1e-12)
    forced = simulate(_scenario(0, force=True), RIG, rate_hz=500.0)
    a = plant.simulate(forced, config, channels=RIG_CHANNELS)
    b = plant.simulate(forced, scaled_config(config, 1.7), channels=RIG_CHANNELS)
    assert np.max(np.abs(a - b)) > 1e-4  # a known force fixes the scale
    text = determined_combinations(RIG)
    assert 'Hz (damping ratio' in text and 'kt / ks = 1.39' in text


@pytest.mark.slow
def test_a_rig_with_guide_friction_is_diagnosed_with_its_forces(tmp_path):
    """Guide friction on both plates is named and fitted; the recordings round-trip first."""
    train, holdout = _rig_runs(['guide_friction:body=1.0,wheel=0.5'])
    paths = []
    for i, trace in enumerate(train + holdout):
        write_recording(trace, tmp_path / f'run{i}')
        paths.append(read_recording(tmp_path / f'run{i}'))
    assert paths[0].layout == 'quarter'
    result = diagnose(paths[:2], paths[2:], params=RIG)
    assert result.verdict == ('guide_friction',), [s.reason for s in result.steps]
    fitted = result.effect_params['guide_friction']
    assert fitted['body'] == pytest.approx(1.0, rel=0.15)
    assert fitted['wheel'] == pytest.approx(0.5, rel=0.25)
    assert result.pooled('holdout').excess_shrink > 0.9
    assert not any(a.candidates[0].startswith('scale:') for a in result.ambiguities)


@pytest.mark.slow
def test_a_rig_driven_by_its_base_alone_gives_ratios_not_an_absolute_stiffness():
    """Without a force reference a stiffer spring is named, its rate under the nominal masses."""
    train, holdout = _rig_runs(['parameter:ks:scale=1.3'], force=False)
    result = diagnose(train, holdout, params=RIG)
    assert result.verdict == ('parameter:ks',), [s.reason for s in result.steps]
    fitted = result.effect_params['parameter:ks']
    assert fitted['ks'] == pytest.approx(1.3 * RIG.ks_front, rel=0.05)
    assert fitted['scale'] == pytest.approx(1.3, rel=0.05)
    scale = [a for a in result.ambiguities if a.candidates[0].startswith('scale:')]
    assert len(scale) == 1
    assert {'scale:mass', 'scale:ks', 'scale:kt'} <= set(scale[0].candidates)
    assert 'Hz (damping ratio' in scale[0].reason and 'known force' in scale[0].separating_test


@pytest.mark.slow
def test_a_rig_without_an_effect_has_no_gap():
    train, holdout = _rig_runs([])
    result = diagnose(train, holdout, params=RIG)
    assert result.verdict == () and not result.gap_beyond_noise
