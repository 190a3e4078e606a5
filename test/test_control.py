# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The model's state space and the control laws of ``core/control.py``, without ROS.

References that do not share the code under test: the state space's outputs against the
sensors' rigid-body kinematics (``core.sensors``) at small amplitude and against the model's own
``update``/``accelerations``; the LQR gain against a Riccati solution of scipy
(``solve_continuous_are``), the Kalman gain against ``solve_discrete_are``; the leaky integrator
against its closed-form frequency response; the loop with a passive law against ``simulate``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from ride7dof_ros.core import control
from ride7dof_ros.core import road as roads
from ride7dof_ros.core.comfort import W_K, axis_figures
from ride7dof_ros.core.layout import LAYOUT_NAMES
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.scenario import Scenario, load_scenario
from ride7dof_ros.core.sensors import SensorLayout, SensorNoise, layout_channels, sensor_readings
from ride7dof_ros.core.simulation import Stepper, simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError

pytest.importorskip('control')


@pytest.mark.parametrize('layout', LAYOUT_NAMES)
def test_state_space_equals_the_model_and_the_linearised_sensors(layout):
    params = VehicleParams.nominal(layout)
    model = RideModel(params)
    ss = model.state_space()
    np.testing.assert_array_equal(ss.a, model.a)
    np.testing.assert_array_equal(ss.b, model.b)
    assert ss.states == model.states and ss.inputs == model.inputs
    rng = np.random.default_rng(7)
    scale = 1e-6
    for _ in range(3):
        x = rng.normal(size=model.n_x) * scale
        w = rng.normal(size=model.n_w) * scale
        w[model.n_w // 2:] *= 1e7  # forces of ~10 N against heights of ~1 um
        qdd = model.accelerations(x, w)
        sensors = [n for n in ss.outputs if n in layout_channels(layout)]
        reference = sensor_readings(params, SensorLayout(), x, qdd, tuple(sensors))
        accelerometers = ('imu_az', 'sprung_', 'unsprung_')
        at_rest = np.array([params.gravity if n.startswith(accelerometers) else 0.0
                            for n in sensors])
        y = ss.c @ x + ss.d @ w
        got = dict(zip(ss.outputs, y))
        excursion = np.max(np.abs(reference - at_rest))
        # the kinematics are nonlinear in the angles: they agree to second order
        np.testing.assert_allclose([got[n] for n in sensors], reference - at_rest,
                                   atol=1e-4 * excursion)
        # the extra outputs, by hand from the states
        corners = model.corners
        zs = np.array([got[f'disp_sprung_{c}'] for c in corners])
        zu = x[len(model.layout.body):model.n_q]
        np.testing.assert_allclose([got[f'tire_{c}'] for c in corners],
                                   params.kt * (w[:len(corners)] - zu), rtol=1e-12, atol=1e-18)
        dzs = model.corner_map @ x[model.n_q:model.n_q + len(model.layout.body)]
        np.testing.assert_allclose([got[f'vel_sprung_{c}'] for c in corners], dzs, rtol=1e-12)
        dzu = x[model.n_q + len(model.layout.body):]
        np.testing.assert_allclose([got[f'vel_travel_{c}'] for c in corners], dzu - dzs,
                                   rtol=1e-12, atol=1e-20)
        np.testing.assert_allclose(zs, model.corner_map @ x[:len(model.layout.body)],
                                   rtol=1e-12)


def test_state_space_builds_a_named_python_control_system_and_refuses_tire_damping():
    import control as ct

    model = RideModel()
    ss = model.state_space(outputs=('imu_az', 'travel_fl'))
    system = ct.ss(ss.a, ss.b, ss.c, ss.d, states=list(ss.states), inputs=list(ss.inputs),
                   outputs=list(ss.outputs))
    assert system.state_labels == list(model.states)
    assert system.output_labels == ['imu_az', 'travel_fl']
    # the static gain of a force at one corner on its own travel: K^-1 of the hand statics
    dc = ct.dcgain(system)
    travel = np.linalg.solve(model.stiffness_matrix, model.actuator_matrix[:, 0])
    expected = travel[3] - (model.corner_map[0] @ travel[:3])
    assert dc[1, model.inputs.index('u_fl')] == pytest.approx(expected, rel=1e-9)
    with pytest.raises(ParameterError, match='no output'):
        model.state_space(outputs=('imu_az', 'sprung_q'))
    with pytest.raises(ParameterError, match='ct = 0'):
        RideModel(VehicleParams(ct_front=100.0)).state_space()


def test_lqr_gain_equals_a_separate_riccati_solution():
    params = VehicleParams()
    design = control.design_lqr(params)
    p = scipy.linalg.solve_continuous_are(design.a, design.b, design.q, design.r, s=design.n)
    gain = np.linalg.solve(design.r, design.b.T @ p + design.n.T)
    np.testing.assert_allclose(design.gain, gain, rtol=1e-6, atol=1e-6 * np.abs(gain).max())
    # the closed loop is stable
    assert np.max(np.linalg.eigvals(design.a - design.b @ design.gain).real) < 0
    assert len(design.states) == design.a.shape[0] == 18


def test_kalman_gain_equals_a_separate_discrete_riccati_solution():
    params = VehicleParams.nominal('half_pitch')
    settings = control.ControllerSettings(law='lqr')
    kf = control.design_kalman(params, settings)
    _, _, g, c, _ = control.augmented_model(params, control.sensor_channels(params, 'lqr'))
    dt = 1.0 / settings.rate_hz
    q = np.eye(g.shape[1]) * control.road_velocity_psd('C', 20.0) / 2.0 * dt
    r = np.diag([settings.noise.gyro_std ** 2 if n.startswith('imu_') else
                 settings.noise.accel_std ** 2
                 for n in control.sensor_channels(params, 'lqr')])
    p = scipy.linalg.solve_discrete_are(kf.phi.T, c.T, g @ q @ g.T, r)
    m = p @ c.T @ np.linalg.inv(c @ p @ c.T + r)
    np.testing.assert_allclose(kf.m, m, rtol=1e-6, atol=1e-9 * np.abs(m).max())
    np.testing.assert_allclose(kf.c, c)


def test_leaky_integrator_has_its_closed_form_response():
    # V(jw) / A(jw) = 1 / (jw + wc): amplitude 1 / sqrt(w^2 + wc^2) at a 1.2 Hz body motion
    # (a leak of 0.5 Hz and 200 Hz here, so that the start settles within the test's seconds)
    params = VehicleParams()
    settings = control.ControllerSettings(law='skyhook', skyhook_gain=1.0, force_limit=1e9,
                                          leak_hz=0.5, rate_hz=200.0)
    law = control.Controller(settings, params)
    rate, f = settings.rate_hz, 1.2
    t = np.arange(int(round(10 * rate / f)) + 1) / rate  # whole periods
    acc = np.sin(2 * math.pi * f * t)
    forces = np.array([law.update(np.full(4, params.gravity + a)) for a in acc])
    velocity = -forces[:, 0]  # u = -c_sky v, c_sky = 1
    tail = t > t[-1] - 5.0 / f
    amplitude = np.sqrt(2.0) * np.std(velocity[tail])
    w, wc = 2 * math.pi * f, 2 * math.pi * settings.leak_hz
    assert amplitude == pytest.approx(1.0 / math.hypot(w, wc), rel=2e-3)
    # a constant bias settles at bias / wc instead of growing without bound
    law = control.Controller(settings, params)
    for _ in range(int(6 * rate)):
        out = law.update(np.full(4, params.gravity + 0.02))
    assert -out[0] == pytest.approx(0.02 / wc, rel=1e-3)


def test_skyhook_pushes_the_body_down_when_a_road_step_lifts_it():
    # From rest on a 2 cm road step: the wheels rise, the springs lift the body; the
    # integrated accelerometers see it move up and every corner pushes it down.
    params = VehicleParams()
    law = control.Controller(control.ControllerSettings(law='skyhook'), params)
    stepper = Stepper(params, 1000.0)
    pick = [stepper.channels.index(c) for c in law.channels]
    index = RideModel(params).states.index('dz_b')
    forces, heave_rate = [], []
    for _ in range(120):
        stepper.step(np.full(4, 0.02))
        forces.append(law.update(stepper.outputs()[pick]))
        stepper.set_forces(forces[-1])
        heave_rate.append(stepper.x[index])
    moving_up = np.asarray(heave_rate) > 0.05
    assert moving_up.sum() > 50
    assert np.all(np.asarray(forces)[moving_up] < 0.0)


def test_lqr_pushes_the_body_down_when_it_moves_up():
    # In the loop with its filter: the body released moving up at 0.1 m/s (the filter starts
    # at rest and must see it from the sensors) is pushed down while it rises fast.
    params = VehicleParams()
    index = RideModel(params).states.index('dz_b')
    law = control.Controller(control.ControllerSettings(law='lqr'), params)
    stepper = Stepper(params, 1000.0)
    stepper.x[index] = 0.1
    pick = [stepper.channels.index(c) for c in law.channels]
    forces, heave_rate = [], []
    for _ in range(100):
        forces.append(law.update(stepper.outputs()[pick]))
        heave_rate.append(stepper.x[index])
        stepper.set_forces(forces[-1])
        stepper.step(np.zeros(4))
    forces = np.asarray(forces)
    assert np.all(np.asarray(heave_rate)[10:80] > 0.05)
    assert np.all(forces[10:80] < 0.0), forces[10:80:10]


def test_passive_is_zero_and_the_force_limit_clips_and_counts():
    params = VehicleParams()
    passive = control.Controller(control.ControllerSettings(law='passive'), params)
    assert passive.channels == ()
    np.testing.assert_array_equal(passive.update(()), np.zeros(4))
    law = control.Controller(control.ControllerSettings(law='skyhook', skyhook_gain=1e6,
                                                        force_limit=500.0), params)
    out = law.update(np.full(4, params.gravity + 50.0))
    np.testing.assert_array_equal(out, np.full(4, -500.0))
    assert law.saturated == 1


def test_watchdog_zeroes_the_force_after_n_steps_and_counts():
    params = VehicleParams()
    law = control.Controller(control.ControllerSettings(law='skyhook', watchdog_steps=3),
                             params)
    first = law.update(np.full(4, params.gravity + 5.0))
    assert np.all(first < 0)
    assert [law.tick() for _ in range(3)] == [None, None, None]  # within N steps: hold
    zero = law.tick()
    np.testing.assert_array_equal(zero, np.zeros(4))
    law.tick()
    assert law.watchdog.trips == 1 and law.watchdog.zeroed == 2
    law.update(np.full(4, params.gravity))
    assert not law.watchdog.stale and law.tick() is None
    for _ in range(4):
        law.tick()
    assert law.watchdog.trips == 2


def test_settings_refuse_bad_values():
    for bad in ({'law': 'bang-bang'}, {'force_limit': 0.0}, {'watchdog_steps': 0},
                {'leak_hz': -1.0}, {'road_class': 'Z'}, {'rate_hz': math.nan}):
        with pytest.raises(ParameterError):
            control.ControllerSettings(**bad)
    with pytest.raises(ParameterError):
        control.LqrWeights(travel=0.0)


@pytest.mark.slow
def test_a_passive_loop_is_the_open_loop_simulation():
    scenario = load_scenario('paper_pitch_test')
    loop = control.closed_loop(scenario, control.ControllerSettings(law='passive'))
    reference = simulate(scenario, rate_hz=1000.0)
    for name, values in reference.channels.items():
        np.testing.assert_allclose(loop.channels[name], values, rtol=0,
                                   atol=1e-9 * np.ptp(values) + 1e-12)


@pytest.mark.slow
def test_skyhook_and_lqr_cut_a_wz_on_an_iso_road_within_the_travel_limit():
    scenario = Scenario('iso_c', roads.Iso8608Road('C', length=120.0, seed=8608), speed=20.0,
                        duration=6.0)
    params = VehicleParams()
    model = RideModel(params)
    figures = {}
    for law in control.LAWS:
        trace = control.closed_loop(scenario, control.ControllerSettings(law=law), params,
                                    noise=SensorNoise())
        zs = trace.states[:, :3] @ model.corner_map.T
        travel = np.abs(trace.states[:, 3:7] - zs).max()
        figures[law] = (axis_figures(trace.channels['imu_az'], 1000.0, W_K)['a_w'], travel)
        assert np.abs(trace.forces).max() <= 3000.0
    passive = figures['passive'][0]
    for law in ('skyhook', 'lqr'):
        a_wz, travel = figures[law]
        assert a_wz <= 0.75 * passive, figures
        assert travel < 0.05, figures


@pytest.mark.parametrize('layout', LAYOUT_NAMES)
def test_every_layout_has_its_laws(layout):
    # the laws read the layout's own sensors (no gyro on a quarter car, one rate on a half
    # car) and the LQR stabilises each layout's model
    params = VehicleParams.nominal(layout)
    channels = control.sensor_channels(params, 'lqr')
    model = RideModel(params)
    assert len(channels) == 2 * len(model.corners) + len(model.layout.body) - 1
    assert all(name in layout_channels(layout) for name in channels)
    design = control.design_lqr(params)
    assert np.max(np.linalg.eigvals(design.a - design.b @ design.gain).real) < 0
    law = control.Controller(control.ControllerSettings(law='lqr'), params)
    readings = np.array([0.0 if n.startswith('imu_') else params.gravity for n in channels])
    np.testing.assert_allclose(law.update(readings), 0.0, atol=1e-9)  # at rest: no force
