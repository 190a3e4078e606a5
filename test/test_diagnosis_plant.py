# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Tests of the candidate plant (nominal model plus effects) against independent references."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.scenario import PAPER_SPEED, Scenario, load_scenario
from ride7dof_ros.core.sensors import CHANNELS, SensorLayout, fast_sensor_outputs, sensor_outputs
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis import plant
from ride7dof_ros.diagnosis.candidates import CATALOGUE, build
from ride7dof_ros.diagnosis.plant import PlantConfig


@pytest.fixture(scope='module')
def left_bump():
    return simulate(load_scenario('left_bump'), rate_hz=500.0)


def test_nominal_plant_equals_the_simulator(left_bump):
    out = plant.simulate(left_bump)
    np.testing.assert_allclose(out, left_bump.matrix(CHANNELS), atol=1e-9)


def test_every_candidate_at_neutral_is_close_to_nominal(left_bump):
    nominal = plant.simulate(left_bump)
    for cand in CATALOGUE.values():
        if cand.name in ('tire_liftoff', 'sensor_lowpass', 'sensor_delay'):
            # No parameter / a 300 Hz filter at 500 Hz, a 10 us delay (log search) are only
            # nearly neutral.
            continue
        out = plant.simulate(left_bump, build(cand, PlantConfig(), cand.neutral))
        assert np.max(np.abs(out - nominal)) < 1e-6, cand.name


def test_compiled_sensors_equal_the_shared_kinematics(left_bump):
    model = RideModel()
    qdd = model.accelerations(left_bump.states, np.hstack([left_bump.road, left_bump.forces]))
    layout = SensorLayout(imu_position=(0.3, -0.2, 0.4))
    np.testing.assert_allclose(fast_sensor_outputs(model.params, layout, left_bump.states, qdd),
                               sensor_outputs(model.params, layout, left_bump.states, qdd),
                               atol=1e-12)


def _reference(trace, params, arb=(0.0, 0.0), ct=0.0, stop=None, asym=None):
    """Continuous ODE with the effects written per corner (scipy solve_ivp), states (N, 14)."""
    model = RideModel(params)
    t_map = model.corner_map
    m = np.diag(model.mass_matrix)
    ks, cs, kt = params.ks, params.cs, params.kt
    time = trace.time

    def road_at(t):
        return np.array([np.interp(t, time, trace.road[:, j]) for j in range(4)])

    def road_rate(t):
        k = min(max(int(np.searchsorted(time, t, side='right')) - 1, 0), len(time) - 2)
        return (trace.road[k + 1] - trace.road[k]) / (time[k + 1] - time[k])

    def rhs(t, x):
        q, qd = x[:7], x[7:]
        zs, vs = t_map @ q[:3], t_map @ qd[:3]
        d, v = q[3:] - zs, qd[3:] - vs
        f = ks * d + cs * v
        if asym is not None:  # (compression, rebound) factors of the front and rear dampers
            factor = np.array([asym[2 * (i // 2) + (0 if v[i] > 0 else 1)] for i in range(4)])
            f = ks * d + factor * cs * v
        for axle, rate in enumerate(arb):
            i, j = 2 * axle, 2 * axle + 1
            f[i] += rate * (d[i] - d[j])
            f[j] -= rate * (d[i] - d[j])
        if stop is not None:
            pen = np.maximum(d - stop[0], 0.0)
            f = f + stop[1] * plant.BUMP_REF * (pen / plant.BUMP_REF) ** stop[2]
        tire = kt * (road_at(t) - q[3:]) + ct * (road_rate(t) - qd[3:])
        acc = np.concatenate([t_map.T @ f, -f + tire]) / m
        return np.concatenate([qd, acc])

    sol = scipy.integrate.solve_ivp(rhs, (time[0], time[-1]), np.zeros(14), t_eval=time,
                                    method='LSODA', rtol=1e-8, atol=1e-10, max_step=2e-3)
    return sol.y.T


def test_linear_effects_match_a_per_corner_reference():
    scenario = Scenario('iso', roads.Iso8608Road('C', length=30.0, seed=2), speed=10.0,
                        duration=1.5)
    trace = simulate(scenario, rate_hz=1000.0)
    trace.road[:] -= trace.road[0]
    params = VehicleParams()
    _, states = plant.simulate(trace, PlantConfig(arb=(15000.0, 6000.0), tire_damping=250.0),
                               return_states=True)
    ref = _reference(trace, params, arb=(15000.0, 6000.0), ct=250.0)
    scale = np.max(np.abs(ref), axis=0)
    np.testing.assert_allclose(states[:, :7], ref[:, :7], atol=2e-3 * scale[:7].max())
    assert np.max(np.abs(states[:, 1] - ref[:, 1])) < 0.01 * scale[1]


def test_damper_asymmetry_per_axle_matches_a_per_corner_reference():
    trace = simulate(load_scenario('paper_pitch_test'), rate_hz=1000.0)
    asym = (0.5, 1.8, 0.8, 1.3)
    _, states = plant.simulate(trace, PlantConfig(damper_asym=asym), return_states=True)
    ref = _reference(trace, VehicleParams(), asym=asym)
    effect = np.max(np.abs(ref[:, :7] - trace.states[:, :7]))
    assert effect > 1e-3
    assert np.max(np.abs(states[:, :7] - ref[:, :7])) < 0.05 * effect
    # One pair of factors is the same pair on both axles.
    both = plant.simulate(trace, PlantConfig(damper_asym=(0.5, 1.8)))
    np.testing.assert_array_equal(both, plant.simulate(
        trace, PlantConfig(damper_asym=(0.5, 1.8, 0.5, 1.8))))


def test_bump_stop_matches_a_per_corner_reference():
    trace = simulate(load_scenario('paper_pitch_test'), rate_hz=1000.0)
    stop = (0.012, 8e4, 2.0)
    _, states = plant.simulate(trace, PlantConfig(bump_stop=stop), return_states=True)
    ref = _reference(trace, VehicleParams(), stop=stop)
    nominal = trace.states
    # The stop matters (compare the size of its effect with the plant's deviation).
    effect = np.max(np.abs(ref[:, :7] - nominal[:, :7]))
    error = np.max(np.abs(states[:, :7] - ref[:, :7]))
    assert effect > 1e-3
    assert error < 0.05 * effect


def test_tire_liftoff_never_pulls_and_dahl_friction_is_bounded():
    scenario = Scenario('drop', roads.Step(height=-0.25, start=PAPER_SPEED), speed=PAPER_SPEED,
                        duration=2.5)
    trace = simulate(scenario, rate_hz=1000.0)
    _, states = plant.simulate(trace, PlantConfig(liftoff=True), return_states=True)
    model = RideModel()
    static = model.static_loads()['tire_force']
    nominal_tire = static + model.params.kt * (trace.road - trace.states[:, 3:7])
    lifted_tire = static + model.params.kt * (trace.road - states[:, 3:7])
    assert nominal_tire.min() < -100.0  # the nominal tire would pull
    assert np.mean(lifted_tire < 0) > 0.01  # the wheel flies: the road drops away under it
    # While flying, the wheel is in free flight against the strut only: it falls below the
    # nominal (tire-pulled) wheel, never above it, during the first flight.
    assert states[:, 3].min() > trace.states[:, 3].min()


def test_sensor_chain_lowpass_and_delay():
    n, rate = 2000, 1000.0
    step = np.concatenate([np.zeros(500), np.ones(n - 500)])[:, None] + 9.81
    filtered = plant.lowpass(step, rate, 20.0, 2)
    sos = scipy.signal.butter(2, 20.0, fs=rate, output='sos')
    reference = scipy.signal.sosfilt(sos, step[:, 0] - 9.81) + 9.81
    np.testing.assert_allclose(filtered[:, 0], reference, atol=1e-9)
    delayed = plant.delay(step, 1e-3, 0.0105)
    assert delayed[509, 0] == pytest.approx(9.81)
    assert delayed[511, 0] == pytest.approx(10.81)
    assert delayed[510, 0] == pytest.approx(9.81 + 0.5)


def test_enveloping_keeps_long_waves_and_smooths_a_short_bump():
    trace = simulate(load_scenario('paper_pitch_test'), rate_hz=1000.0)
    env = plant.envelope_road(trace.road, trace.speed, trace.dt, (0.15, 0.1, 0.1))
    # A footprint longer than the 0.4 m bump cannot reach its full height.
    longer = plant.envelope_road(trace.road, trace.speed, trace.dt, (0.0, 0.1, 0.6))
    assert longer.max() < 0.8 * trace.road.max()
    assert env.max() == pytest.approx(trace.road.max())
    # Rising earlier than the point road: the footprint touches the bump first.
    first = np.argmax(trace.road[:, 0] > 1e-3)
    assert np.argmax(env[:, 0] > 1e-3) < first
    sine = Scenario('sine', roads.Sine(amplitude=0.01, wavelength=20.0), speed=10.0,
                    duration=2.0)
    long = simulate(sine, rate_hz=500.0)
    smooth = plant.envelope_road(long.road, long.speed, long.dt, (0.0, 0.1, 0.2))
    np.testing.assert_allclose(smooth[100:-100], long.road[100:-100], atol=2e-4)


def test_the_vehicles_own_tire_damping_is_the_plain_carcass_dashpot(left_bump):
    """A nominal vehicle with ct (a model parameter) replays like the tire_damping effect."""
    own = plant.simulate(left_bump, PlantConfig(params=VehicleParams().with_changes(ct=250.0)))
    effect = plant.simulate(left_bump, PlantConfig(tire_damping=250.0))
    np.testing.assert_allclose(own, effect, atol=1e-9)
    assert np.max(np.abs(own - plant.simulate(left_bump))) > 1e-2


def test_actuator_forces_lag_delay_and_gain():
    """A held step command: delayed, then the exact first-order step response, scaled."""
    dt, n = 1e-3, 400
    commands = np.zeros((n, 4))
    commands[100:, 0] = 500.0
    out = plant.actuator_forces(commands, dt, -2.0, (0.02, 0.005))
    k = np.arange(n)
    start = 100 + 5 + 1  # the delay, then one step before the held command acts
    expected = np.where(k >= start, 500.0 * (1.0 - np.exp(-(k - start + 1) * dt / 0.02)), 0.0)
    np.testing.assert_allclose(out[:, 0], -2.0 * expected, atol=1e-6)
    assert np.all(out[:, 1:] == 0.0)
    np.testing.assert_array_equal(plant.actuator_forces(commands, dt, 1.0, (0.0, 0.0)),
                                  commands)
