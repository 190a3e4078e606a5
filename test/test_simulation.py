# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The fixed-step simulation: exactness of the discretisation, the two run paths, road geometry.

The continuous-time reference is the Lagrange model of ``reference_model.py`` integrated by
scipy's ``solve_ivp`` at tight tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
import reference_model as ref
from scipy.integrate import solve_ivp

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.model import N_X
from ride7dof_ros.core.scenario import PAPER_SPEED, ForcePulse, Scenario, load_scenario
from ride7dof_ros.core.sensors import CHANNELS, DISPLACEMENT_CHANNELS, SensorLayout, SensorNoise
from ride7dof_ros.core.simulation import (
    Stepper,
    propagate,
    replay,
    simulate,
    simulate_inputs,
)
from ride7dof_ros.core.vehicle import VehicleParams

NOMINAL = VehicleParams()


def _reference_run(params, time, road, forces, x0):
    """Integrate the reference ODE with the road linear between samples, forces held."""
    a, b = ref.state_space(params)
    dt = time[1] - time[0]

    def rhs(t, x):
        k = min(int(np.floor(t / dt + 1e-9)), len(time) - 2)
        frac = (t - time[k]) / dt
        z_r = road[k] + frac * (road[k + 1] - road[k])
        return a @ x + b @ np.concatenate([z_r, forces[k]])

    out = [x0]
    x = x0
    # One call per sample interval: the inputs are smooth inside an interval.
    for k in range(len(time) - 1):
        sol = solve_ivp(rhs, (time[k], time[k + 1]), x, method='DOP853', rtol=1e-10,
                        atol=1e-14)
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out)


def test_discretisation_matches_solve_ivp():
    rate = 200.0
    time = np.arange(0, 1.6 + 1e-9, 1 / rate)
    scenario = Scenario('ivp', roads.Bump(start=PAPER_SPEED * 0.2, tracks='left'),
                        speed=PAPER_SPEED, duration=1.6,
                        actuator=(ForcePulse('rr', 0.3, 0.25, 600.0),))
    road = scenario.wheel_heights(time, NOMINAL.wheelbase)
    forces = scenario.forces(time)
    x0 = np.zeros(N_X)
    states = propagate(NOMINAL, 1 / rate, road, forces, x0=x0)
    expected = _reference_run(NOMINAL, time, road, forces, x0)
    scale = np.abs(expected).max(axis=0)
    error = np.abs(states - expected).max(axis=0) / scale
    assert error.max() < 1e-8, dict(zip(range(N_X), error))
    assert np.abs(expected[:, 1]).max() > 1e-3  # the test excites roll


def test_step_size_independence_at_common_instants():
    coarse_t = np.arange(0, 3.0 + 1e-9, 1 / 500)
    fine_t = np.arange(0, 3.0 + 1e-9, 1 / 1000)
    scenario = load_scenario('left_bump')
    coarse_road = scenario.wheel_heights(coarse_t, NOMINAL.wheelbase)
    # The same first-order-hold road on the fine grid: linear between the coarse samples.
    fine_road = np.column_stack([np.interp(fine_t, coarse_t, coarse_road[:, i])
                                 for i in range(4)])
    coarse_f = np.zeros_like(coarse_road)
    coarse_f[250:400, 1] = -500.0
    fine_f = np.repeat(coarse_f, 2, axis=0)[:len(fine_t)]
    coarse = propagate(NOMINAL, 1 / 500, coarse_road, coarse_f)
    fine = propagate(NOMINAL, 1 / 1000, fine_road, fine_f)
    scale = np.abs(coarse).max(axis=0)
    np.testing.assert_allclose(fine[::2] / scale, coarse / scale, rtol=0, atol=1e-11)


def test_stepper_equals_simulate():
    scenario = Scenario('both', roads.Bump(start=PAPER_SPEED * 0.3, tracks='right'),
                        speed=PAPER_SPEED, duration=1.5,
                        actuator=(ForcePulse('fl', 0.2, 0.3, 700.0),))
    trace = simulate(scenario, NOMINAL, rate_hz=1000)
    stepper = Stepper(NOMINAL, 1000, road0=trace.road[0])
    stepper.set_forces(trace.forces[0])
    outputs = [stepper.outputs()]
    states = [stepper.x.copy()]
    for k in range(1, len(trace.time)):
        # The inputs given at a sample are in force from that sample on.
        stepper.step(trace.road[k], trace.forces[k])
        states.append(stepper.x.copy())
        outputs.append(stepper.outputs())
    assert np.abs(trace.states[:, 1]).max() > 1e-3
    np.testing.assert_allclose(np.array(states), trace.states, rtol=0, atol=1e-13)
    np.testing.assert_allclose(np.array(outputs), trace.matrix(CHANNELS), rtol=0, atol=1e-10)


def test_paper_bump_gives_exactly_zero_roll():
    trace = simulate(load_scenario('paper_pitch_test'), NOMINAL)
    assert np.abs(trace.states[:, 2]).max() > 1e-3  # it pitches
    # Zero up to round-off (1e-12 of the pitch); the model has no left-right coupling.
    tiny = 1e-12 * np.abs(trace.states[:, 2]).max()
    assert np.abs(trace.states[:, 1]).max() < tiny
    assert np.abs(trace.states[:, 8]).max() < tiny * 100
    np.testing.assert_allclose(trace.states[:, 3], trace.states[:, 4], rtol=0, atol=1e-15)
    np.testing.assert_allclose(trace.states[:, 5], trace.states[:, 6], rtol=0, atol=1e-15)
    assert np.abs(trace.channels['imu_ay']).max() < 1e-9
    assert np.abs(trace.channels['imu_wx']).max() < 1e-9


def test_left_bump_rolls_left_side_up_first():
    trace = simulate(load_scenario('left_bump'), NOMINAL)
    phi = trace.states[:, 1]
    first = np.flatnonzero(np.abs(phi) > 1e-6)[0]
    assert phi[first] > 0
    assert phi.max() > 5e-3
    assert trace.channels['imu_wx'][first] > 0  # roll rate left side up


@pytest.mark.parametrize('speed', [PAPER_SPEED, 10.0, 26.0])
@pytest.mark.parametrize('road', [roads.Bump(start=3.0), roads.Iso8608Road('D', 150.0, 7)],
                         ids=['bump', 'iso8608'])
def test_rear_wheels_see_front_track_wheelbase_later(road, speed):
    scenario = Scenario('delay', road, speed=speed, duration=100.0 / speed)
    delay = NOMINAL.wheelbase / speed
    t = np.linspace(0.0, scenario.duration - delay, 5001)
    front = scenario.wheel_heights(t, NOMINAL.wheelbase)[:, :2]
    rear = scenario.wheel_heights(t + delay, NOMINAL.wheelbase)[:, 2:]
    np.testing.assert_allclose(rear, front, rtol=0, atol=1e-12)
    assert np.abs(front).max() > 1e-3


def test_rear_response_is_front_response_delayed():
    # With a body too heavy to move, each wheel is its own quarter car, so the rear wheel
    # repeats the front wheel's motion exactly L/v later (delay = whole samples here).
    params = NOMINAL.with_changes(mass=1250e9, ixx=289e9, iyy=3300e9)
    speed = 5.2  # 2.6 m / 5.2 m/s = 0.5 s = 500 samples at 1 kHz
    scenario = Scenario('delay', roads.Iso8608Road('C', 80.0, 3, start=1.0), speed=speed,
                        duration=12.0)
    trace = simulate(scenario, params, rate_hz=1000)
    shift = 500
    front = trace.states[:-shift, 3:5]
    rear = trace.states[shift:, 5:7]
    assert np.abs(front).max() > 1e-3
    np.testing.assert_allclose(rear, front, rtol=0, atol=1e-6 * np.abs(front).max())
    acc = trace.channels['unsprung_fl'] - 9.81
    np.testing.assert_allclose(trace.channels['unsprung_rl'][shift:] - 9.81, acc[:-shift],
                               rtol=0, atol=1e-6 * np.abs(acc).max())


def test_simulate_trace_layout_and_events():
    scenario = load_scenario('paper_pitch_test')
    trace = simulate(scenario, NOMINAL, rate_hz=500)
    n = int(round(scenario.duration * 500)) + 1
    assert len(trace.time) == n and trace.rate_hz == pytest.approx(500)
    assert set(trace.channels) == set(CHANNELS)
    assert trace.road.shape == (n, 4) and trace.states.shape == (n, N_X)
    np.testing.assert_allclose(trace.speed, PAPER_SPEED)
    events = trace.meta['events']
    assert events['front_impact'] == pytest.approx(1.0)
    assert events['rear_impact'] == pytest.approx(1.0 + 2.6 / PAPER_SPEED)


def test_noise_is_seeded_and_replay_recovers_the_clean_signal():
    scenario = load_scenario('paper_pitch_test')
    noisy = simulate(scenario, NOMINAL, noise=SensorNoise(seed=5))
    again = simulate(scenario, NOMINAL, noise=SensorNoise(seed=5))
    other = simulate(scenario, NOMINAL, noise=SensorNoise(seed=6))
    clean = simulate(scenario, NOMINAL)
    np.testing.assert_array_equal(noisy.matrix(), again.matrix())
    assert not np.array_equal(noisy.matrix(), other.matrix())
    residual = noisy.channels['imu_az'] - clean.channels['imu_az']
    assert np.std(residual) == pytest.approx(0.05, rel=0.1)
    replayed = replay(noisy, NOMINAL)
    np.testing.assert_allclose(replayed.matrix(), clean.matrix(), rtol=0, atol=1e-12)


def test_simulate_inputs_rejects_uneven_time():
    time = np.array([0.0, 0.001, 0.003, 0.004])
    with pytest.raises(ValueError, match='evenly spaced'):
        simulate_inputs(NOMINAL, time, np.zeros((4, 4)), np.zeros((4, 4)))


def test_tire_damping_discretisation_matches_solve_ivp():
    params = NOMINAL.with_changes(ct_front=250.0, ct_rear=400.0)
    rate = 200.0
    time = np.arange(0, 1.2 + 1e-9, 1 / rate)
    scenario = Scenario('ivp', roads.Bump(start=PAPER_SPEED * 0.2, tracks='left'),
                        speed=PAPER_SPEED, duration=1.2,
                        actuator=(ForcePulse('rr', 0.3, 0.25, 600.0),))
    road = scenario.wheel_heights(time, params.wheelbase)
    forces = scenario.forces(time)
    a, b, e = ref.state_space_e(params)
    dt = 1 / rate

    def rhs(t, x, k):
        slope = (road[k + 1] - road[k]) / dt
        w = np.concatenate([road[k] + (t - time[k]) * slope, forces[k]])
        return a @ x + b @ w + e @ np.concatenate([slope, np.zeros(4)])

    expected = [np.zeros(N_X)]
    for k in range(len(time) - 1):
        sol = solve_ivp(rhs, (time[k], time[k + 1]), expected[-1], args=(k,), method='DOP853',
                        rtol=1e-10, atol=1e-14)
        expected.append(sol.y[:, -1])
    expected = np.array(expected)
    states = propagate(params, dt, road, forces, x0=np.zeros(N_X))
    scale = np.abs(expected).max(axis=0)
    assert (np.abs(states - expected).max(axis=0) / scale).max() < 1e-8
    without = propagate(NOMINAL, dt, road, forces, x0=np.zeros(N_X))
    assert (np.abs(without - expected).max(axis=0) / scale).max() > 1e-3


def test_stepper_equals_simulate_with_tire_damping_and_displacements():
    params = NOMINAL.with_changes(ct=300.0)
    sensors = SensorLayout(channels=CHANNELS + DISPLACEMENT_CHANNELS)
    trace = simulate(load_scenario('left_bump'), params, rate_hz=500, layout=sensors)
    stepper = Stepper(params, 500, layout=sensors, road0=trace.road[0])
    outputs = [stepper.outputs()]
    for k in range(1, len(trace.time)):
        stepper.step(trace.road[k], trace.forces[k])
        outputs.append(stepper.outputs())
    scale = np.maximum(np.abs(trace.matrix()).max(axis=0), 1e-3)
    np.testing.assert_allclose(np.array(outputs) / scale, trace.matrix() / scale, rtol=0,
                               atol=1e-10)
    # the road rate reaches the wheels' accelerometers through the tire damper
    plain = simulate(load_scenario('left_bump'), NOMINAL, rate_hz=500)
    assert np.abs(trace.channels['unsprung_fl'] - plain.channels['unsprung_fl']).max() > 1.0
