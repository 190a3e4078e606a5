# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The four layouts from one derivation, against the full car and against independent references.

A reduced layout is the full car projected on a subspace (``ride7dof_ros.core.model``). The
tests show (1) that its matrices equal a Lagrange derivation from the reduced car's own
energies (``reference_model.py``), (2) that the full car, with the parameter mapping worked out
by hand below, moves exactly as the reduced car under the matching symmetric input, and that
the mapping's conditions matter, (3) closed-form quarter-car results: natural frequencies,
damped eigenvalues, transmissibility with tire damping and static sag.

The mapping (derived from the equations of motion, not from the code): a half-pitch car of body
mass ``m`` and pitch inertia ``I_yy`` is the full car with ``2 m`` and ``2 I_yy`` and the half
car's axle values at both wheels of that axle, driven with the same road and force left and
right (the roll coordinate then feels no force: every left term has its right mirror). A
half-roll car (``m``, ``I_xx``) is the full car with ``2 m``, ``2 I_xx``, its values at the front
and the rear wheels of each side and the CG mid-wheelbase, ``l_f = L / 2``, driven equally front
and rear: pitch then feels ``sum x_i F_i = (l_f - l_r) (F_l + F_r) = 0``. A quarter car (``m``)
is the full car with ``4 m``, its values at every corner, ``l_f = L / 2``, the same input at all
four corners: roll and pitch feel no force, each wheel obeys the quarter car's wheel equation and
the body's heave equation is the quarter car's times four. The inertias, the track of a
half-pitch or quarter car and the wheelbase of a half-roll or quarter car are free.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_model as ref
import scipy.linalg
from scipy.integrate import solve_ivp

from ride7dof_ros import cli
from ride7dof_ros.core import road as roads
from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.scenario import Scenario, load_scenario
from ride7dof_ros.core.sensors import SensorLayout, layout_channels
from ride7dof_ros.core.simulation import (
    Stepper,
    initial_state,
    propagate,
    replay,
    simulate,
    simulate_inputs,
)
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError
from ride7dof_ros.io.recording import read_recording, write_recording

G = 9.81
#: The quarter-car rig of issue 9 (manufacturer's nominal values), tire damping included.
RIG = VehicleParams.from_mapping({'layout': 'quarter', 'mass': 2.45, 'mu': 1.0, 'ks': 900.0,
                                  'cs': 7.5, 'kt': 1250.0, 'ct': 5.0})
HALF_PITCH = VehicleParams.from_mapping({
    'layout': 'half_pitch', 'mass': 700.0, 'iyy': 1500.0, 'l_f': 1.1, 'wheelbase': 2.7,
    'mu_front': 45.0, 'mu_rear': 55.0, 'ks_front': 20000.0, 'ks_rear': 16000.0,
    'cs_front': 2800.0, 'cs_rear': 3300.0, 'kt_front': 200000.0, 'kt_rear': 180000.0,
    'ct_front': 120.0, 'ct_rear': 90.0})
HALF_ROLL = VehicleParams.from_mapping({
    'layout': 'half_roll', 'mass': 600.0, 'ixx': 160.0, 'track': 1.6, 'mu': 48.0,
    'ks': 19000.0, 'cs': 3000.0, 'kt': 190000.0, 'ct': 100.0})
REDUCED = {'half_pitch': HALF_PITCH, 'half_roll': HALF_ROLL, 'quarter': RIG}


def _mapped(p: VehicleParams, l_f: float | None = None) -> VehicleParams:
    """Return the full car of the module docstring's mapping (written out, not full_car())."""
    axle = {}
    for name in ('mu', 'ks', 'cs', 'kt', 'ct'):
        axle[f'{name}_front'] = getattr(p, f'{name}_front')
        axle[f'{name}_rear'] = getattr(p, f'{name}_rear')
    if p.layout == 'half_pitch':
        return VehicleParams(mass=2 * p.mass, iyy=2 * p.iyy, ixx=333.0, track=1.37,
                             l_f=p.l_f, wheelbase=p.wheelbase, **axle)
    if p.layout == 'half_roll':
        return VehicleParams(mass=2 * p.mass, ixx=2 * p.ixx, iyy=2222.0, track=p.track,
                             wheelbase=2.4, l_f=1.2 if l_f is None else l_f, **axle)
    return VehicleParams(mass=4 * p.mass, ixx=0.7, iyy=1.9, track=0.3, wheelbase=0.5,
                         l_f=0.25 if l_f is None else l_f, **axle)


def _inputs(p: VehicleParams, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Return a road (steps, sines) and force pulses that differ between the corners."""
    t = np.arange(n) * dt
    nc = len(p.corners)
    scale = 0.02 if p.layout != 'quarter' else 0.005
    force = 400.0 if p.layout != 'quarter' else 3.0
    road = np.column_stack([scale * (np.sin(2 * np.pi * (1.3 + j) * t) * (t > 0.1 * (j + 1))
                                     + (t > 0.4 + 0.1 * j)) for j in range(nc)])
    forces = np.column_stack([force * ((t > 0.2 + 0.15 * j) & (t < 0.5 + 0.1 * j))
                              for j in range(nc)])
    return road, forces


@pytest.mark.parametrize('layout', list(REDUCED))
def test_matrices_equal_own_lagrange_derivation(layout):
    p = REDUCED[layout]
    model = RideModel(p)
    expected = ref.layout_matrices(p)
    pairs = {'M': model.mass_matrix, 'K': model.stiffness_matrix, 'C': model.damping_matrix,
             'Br': model.road_matrix, 'Bd': model.road_rate_matrix,
             'Bu': model.actuator_matrix}
    for name, actual in pairs.items():
        assert actual.shape == expected[name].shape, name
        scale = np.abs(expected[name]).max()
        np.testing.assert_allclose(actual, expected[name], rtol=0, atol=1e-12 * scale,
                                   err_msg=name)
    a, b, e = ref.state_space_e(p)
    np.testing.assert_allclose(model.a, a, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(model.b, b, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(model.e, e, rtol=1e-12, atol=1e-9)
    assert model.coordinates == LAYOUTS[layout].coordinates
    assert model.n_x == 2 * len(LAYOUTS[layout].coordinates)


@pytest.mark.parametrize('layout', list(REDUCED))
def test_full_car_under_symmetric_input_moves_as_the_reduced_car(layout):
    p = REDUCED[layout]
    full = _mapped(p)
    spec = LAYOUTS[layout]
    dt = 1e-3 if layout != 'quarter' else 2e-4
    road, forces = _inputs(p, 2000, dt)
    reduced = propagate(p, dt, road, forces)
    whole = propagate(full, dt, road @ spec.corner_selection.T, forces @ spec.corner_selection.T)
    expand = scipy.linalg.block_diag(spec.selection, spec.selection)
    scale = np.maximum(np.abs(whole).max(axis=0), 1e-6)  # m, rad, m/s, rad/s
    np.testing.assert_allclose(whole / scale, (reduced @ expand.T) / scale, rtol=0, atol=1e-9)
    kept = np.abs(expand).sum(axis=1) > 0
    assert np.all(np.abs(whole).max(axis=0)[kept] > 1e-6)  # every kept coordinate moves
    # full_car() is that mapping up to the free parameters: the same motion.
    again = propagate(p.full_car(), dt, road @ spec.corner_selection.T,
                      forces @ spec.corner_selection.T)
    np.testing.assert_allclose(again / scale, whole / scale, rtol=0, atol=1e-9)


@pytest.mark.parametrize('layout', ['half_roll', 'quarter'])
def test_mapping_needs_the_cg_mid_wheelbase(layout):
    p = REDUCED[layout]
    spec = LAYOUTS[layout]
    dt = 1e-3
    road, forces = _inputs(p, 1500, dt)
    reduced = propagate(p, dt, road, forces)
    off = _mapped(p, l_f=0.4 * _mapped(p).wheelbase)
    whole = propagate(off, dt, road @ spec.corner_selection.T, forces @ spec.corner_selection.T)
    assert np.abs(whole[:, 2]).max() > 1e-3 * np.abs(whole[:, 0]).max()  # heave drives pitch
    assert np.abs(whole[:, 0] - reduced[:, 0]).max() > 0.01 * np.abs(reduced[:, 0]).max()


@pytest.mark.parametrize('layout', list(REDUCED))
def test_sensors_of_the_reduced_car_are_the_full_cars(layout):
    p = REDUCED[layout]
    spec = LAYOUTS[layout]
    dt = 1e-3
    road, forces = _inputs(p, 1200, dt)
    time = np.arange(len(road)) * dt
    reduced = simulate_inputs(p, time, road, forces,
                              layout=SensorLayout(channels=layout_channels(layout)))
    whole = simulate_inputs(_mapped(p), time, road @ spec.corner_selection.T,
                            forces @ spec.corner_selection.T,
                            layout=SensorLayout(channels=layout_channels('full')))
    assert reduced.layout == layout and reduced.road.shape == (len(time), spec.n_corners)
    assert tuple(reduced.channels) == layout_channels(layout)
    for name, values in reduced.channels.items():
        if name.startswith('imu_'):
            twin = name
        else:
            kind, corner = name.rsplit('_', 1)
            twin = f'{kind}_{spec.members[spec.corners.index(corner)][0]}'
        expected = whole.channels[twin]
        scale = max(np.abs(expected).max(), 1e-3)
        np.testing.assert_allclose(values, expected, rtol=0, atol=1e-9 * scale, err_msg=name)


def test_quarter_car_natural_frequencies_in_closed_form():
    ms, mu, ks, kt = RIG.mass, RIG.mu_front, RIG.ks_front, RIG.kt_front
    # m_s m_u w^4 - (m_s (k_s + k_t) + m_u k_s) w^2 + k_s k_t = 0
    a, b, c = ms * mu, -(ms * (ks + kt) + mu * ks), ks * kt
    roots = sorted([(-b - math.sqrt(b * b - 4 * a * c)) / (2 * a),
                    (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)])
    expected = np.sqrt(roots) / (2 * np.pi)
    freq, shapes = RideModel(RIG).modes()
    np.testing.assert_allclose(freq, expected, rtol=1e-12)
    assert 2.0 < freq[0] < 3.0 and 7.0 < freq[1] < 8.0  # the rig's body and wheel modes
    assert shapes[0, 0] * shapes[1, 0] > 0 and shapes[0, 1] * shapes[1, 1] < 0  # in, out of phase


def test_quarter_car_damped_eigenvalues_and_transmissibility():
    ms, mu = RIG.mass, RIG.mu_front
    ks, cs, kt, ct = RIG.ks_front, RIG.cs_front, RIG.kt_front, RIG.ct_front
    # det(M s^2 + C s + K) by hand, highest power first
    body = [ms, cs, ks]
    wheel = [mu, cs + ct, ks + kt]
    coupling = [cs, ks]
    poly = np.polysub(np.polymul(body, wheel), np.polymul(coupling, coupling))
    expected = np.sort_complex(np.roots(poly))
    model = RideModel(RIG)
    got = np.sort_complex(np.linalg.eigvals(model.a))
    np.testing.assert_allclose(got, expected, rtol=1e-10)
    # Road to body transmissibility H = (cs s + ks)(ct s + kt) / det, with the road rate.
    for f in (0.5, 2.4, 5.0, 7.6, 20.0):
        s = 2j * np.pi * f
        hand = np.polyval(np.polymul(coupling, [ct, kt]), s) / np.polyval(poly, s)
        response = np.linalg.solve(s * np.eye(4) - model.a, model.b[:, 0] + s * model.e[:, 0])
        assert response[0] == pytest.approx(hand, rel=1e-10), f
    no_ct = RideModel(RIG.with_changes(ct=0.0))
    s = 2j * np.pi * 20.0
    plain = np.linalg.solve(s * np.eye(4) - no_ct.a, no_ct.b[:, 0])[0]
    assert abs(plain) < 0.9 * abs(np.polyval(np.polymul(coupling, [ct, kt]), s)
                                  / np.polyval(poly, s))  # ct lets more through up high


@pytest.mark.parametrize('layout', list(LAYOUTS))
def test_static_sag_equals_the_gravity_solve(layout):
    p = REDUCED.get(layout, VehicleParams())
    model = RideModel(p)
    # Gravity on each translational coordinate (the CG carries no moment about itself).
    load = np.array([-G * model.mass_matrix[i, i] if name == 'z_b' or name.startswith('z_u')
                     else 0.0 for i, name in enumerate(model.coordinates)])
    q = np.linalg.solve(model.stiffness_matrix, load * p.gravity / G)
    nb = len(LAYOUTS[layout].body)
    z_u = q[nb:]
    z_s = model.corner_map @ q[:nb]
    loads = model.static_loads()
    np.testing.assert_allclose(loads['spring_sag'], z_u - z_s, rtol=1e-12)
    np.testing.assert_allclose(loads['tire_sag'], -z_u, rtol=1e-12)
    if layout == 'quarter':
        assert loads['spring_sag'][0] == pytest.approx(RIG.mass * G / RIG.ks_front, rel=1e-14)
        assert loads['tire_sag'][0] == pytest.approx((RIG.mass + RIG.mu_front) * G
                                                     / RIG.kt_front, rel=1e-14)
    if layout == 'half_pitch':
        front = p.mass * G * (p.wheelbase - p.l_f) / p.wheelbase
        assert loads['spring_force'][0] == pytest.approx(front, rel=1e-14)


def test_tire_damping_discretisation_matches_solve_ivp():
    dt = 2e-3
    time = np.arange(0, 0.8 + 1e-9, dt)
    road, forces = _inputs(RIG, len(time), dt)
    a, b, e = ref.state_space_e(RIG)
    x0 = np.zeros(4)

    def rhs(t, x, k):
        slope = (road[k + 1] - road[k]) / dt
        z_r = road[k] + (t - time[k]) * slope
        return a @ x + b @ np.concatenate([z_r, forces[k]]) + e @ np.concatenate([slope, [0.0]])

    expected = [x0]
    for k in range(len(time) - 1):
        sol = solve_ivp(rhs, (time[k], time[k + 1]), expected[-1], args=(k,), method='DOP853',
                        rtol=1e-11, atol=1e-15)
        expected.append(sol.y[:, -1])
    expected = np.array(expected)
    states = propagate(RIG, dt, road, forces, x0=x0)
    scale = np.abs(expected).max(axis=0)
    assert (np.abs(states - expected).max(axis=0) / scale).max() < 1e-8
    plain = propagate(RIG.with_changes(ct=0.0), dt, road, forces, x0=x0)
    assert (np.abs(plain - expected).max(axis=0) / scale).max() > 1e-3  # ct matters here


def test_stepper_equals_simulate_for_a_quarter_car_with_displacements():
    sensors = SensorLayout(channels=layout_channels('quarter'))
    # the rig's body mode decays at 0.61 /s: 15 s leave 2e-4 of the step's transient
    scenario = Scenario('step', roads.Step(height=0.02, start=1.0), speed=1.0, duration=15.0)
    trace = simulate(scenario, RIG, rate_hz=200, layout=sensors)
    stepper = Stepper(RIG, 200, layout=sensors, road0=trace.road[0])
    outputs = [stepper.outputs()]
    for k in range(1, len(trace.time)):
        stepper.step(trace.road[k], trace.forces[k])
        outputs.append(stepper.outputs())
    assert stepper.channels == layout_channels('quarter')
    expected = trace.matrix()
    scale = np.maximum(np.abs(expected).max(axis=0), 1e-3)
    np.testing.assert_allclose(np.array(outputs) / scale, expected / scale, rtol=0, atol=1e-10)
    # after the 0.02 m step everything has risen by 0.02 m and the travel is back to zero
    end = trace.channels
    for name in ('disp_sprung_q', 'disp_unsprung_q'):
        assert end[name][0] == 0.0 and end[name][-1] == pytest.approx(0.02, abs=2e-5)
    assert abs(end['travel_q'][-1]) < 2e-5 and np.abs(end['travel_q']).max() > 1e-3


def test_reduced_trace_recorded_read_and_replayed(tmp_path):
    sensors = SensorLayout(channels=('sprung_q', 'unsprung_q', 'disp_sprung_q', 'travel_q'))
    trace = simulate(load_scenario('sine'), RIG, rate_hz=200, layout=sensors)
    back = read_recording(write_recording(trace, tmp_path / 'rig'))
    assert back.layout == 'quarter' and tuple(back.channels) == tuple(trace.channels)
    model = replay(back, RIG)
    assert set(model.channels) == {'sprung_q', 'unsprung_q', 'disp_sprung_q', 'travel_q'}
    for name, values in trace.channels.items():
        np.testing.assert_allclose(model.channels[name], values, rtol=0,
                                   atol=1e-9 * np.abs(values).max())
    with pytest.raises(ParameterError, match='layout quarter.*layout full'):
        replay(back, VehicleParams())


def test_parameters_per_layout():
    assert VehicleParams.nominal('half_pitch').full_car() == VehicleParams()
    assert VehicleParams.nominal('quarter').mass == 312.5
    assert RIG.corners == ('q',) and RIG.ks.tolist() == [900.0]
    with pytest.raises(ParameterError, match="layout quarter has no parameter 'iyy'"):
        RIG.with_changes(iyy=1.0)
    with pytest.raises(ParameterError, match="layout half_roll has one ks.*set 'ks'"):
        VehicleParams(layout='half_roll', ks_front=1000.0)
    with pytest.raises(ParameterError, match="layout half_roll has no parameter 'ks_front'"):
        VehicleParams.from_mapping({'layout': 'half_roll', 'ks_front': 1000.0})
    with pytest.raises(ParameterError, match="unknown vehicle layout 'bicycle'"):
        VehicleParams.from_mapping({'layout': 'bicycle'})
    with pytest.raises(ParameterError, match='layout quarter has no sensor channel .sprung_fl'):
        Stepper(RIG, 100, layout=SensorLayout(channels=('sprung_fl',)))
    assert HALF_PITCH.with_changes(ks=1.0).ks.tolist() == [1.0, 1.0]


@pytest.mark.parametrize('layout', ['full', 'half_pitch', 'half_roll'])
def test_simulate_command_writes_every_layout(layout, tmp_path, capsys):
    vehicle = tmp_path / 'car.yaml'
    vehicle.write_text(f'vehicle: {{layout: {layout}, ct: 50}}\n')
    out = tmp_path / 'run'
    code = cli.main(['simulate', 'left_bump', '--vehicle', str(vehicle), '--out', str(out),
                     '--rate', '100', '--channels', 'all', '--no-noise'])
    assert code == 0, capsys.readouterr()
    back = read_recording(out)
    assert back.layout == layout and tuple(back.channels) == layout_channels(layout)
    expected = simulate(load_scenario('left_bump'), VehicleParams.from_yaml(vehicle),
                        rate_hz=100, layout=SensorLayout(channels=layout_channels(layout)))
    for name, values in expected.channels.items():
        np.testing.assert_array_equal(back.channels[name], values, err_msg=name)
    np.testing.assert_array_equal(back.road, expected.road)


def test_simulate_command_accepts_a_quarter_car_rig(tmp_path, capsys):
    vehicle = tmp_path / 'rig.yaml'
    vehicle.write_text('vehicle: {layout: quarter, mass: 2.45, mu: 1.0, ks: 900, cs: 7.5, '
                       'kt: 1250, ct: 5}\n')
    out = tmp_path / 'run'
    code = cli.main(['simulate', 'step', '--vehicle', str(vehicle), '--out', str(out),
                     '--rate', '200', '--channels', 'all', '--seed', '3'])
    assert code == 0, capsys.readouterr()
    back = read_recording(out)
    assert back.layout == 'quarter' and tuple(back.channels) == layout_channels('quarter')
    assert np.std(back.channels['disp_sprung_q'][-50:]) > 0  # noisy
    code = cli.main(['simulate', 'step', '--vehicle', str(vehicle), '--out', str(tmp_path / 'x'),
                     '--channels', 'sprung_fl'])
    assert code == 2
    assert 'sprung_fl' in capsys.readouterr().err


def test_free_response_replays_from_the_measured_positions(tmp_path):
    # a drop test: the rig lifted 10 mm (body) and 4 mm (wheel) above equilibrium, let go
    x0 = np.array([0.010, 0.004, 0.0, 0.0])
    n = 10000  # 20 s: the body mode decays at 0.61 /s
    time = np.arange(n) / 500.0
    sensors = SensorLayout(channels=('disp_sprung_q', 'disp_unsprung_q'))
    drop = simulate_inputs(RIG, time, np.zeros((n, 1)), np.zeros((n, 1)), layout=sensors, x0=x0)
    # the displacements read from the start: they settle at minus the lift
    assert drop.channels['disp_sprung_q'][-1] == pytest.approx(-0.010, abs=1e-5)
    assert drop.channels['disp_unsprung_q'][-1] == pytest.approx(-0.004, abs=1e-5)
    assert initial_state(RIG, {'disp_sprung_q': 0.010, 'travel_q': -0.006}) == pytest.approx(x0)
    drop.meta.update({'no_road': True, 'initial_state': 'measured',
                      'initial_disp_sprung_q': 0.010, 'initial_disp_unsprung_q': 0.004})
    back = read_recording(write_recording(drop, tmp_path / 'drop'))
    assert back.meta['no_road'] is True and back.meta['initial_state'] == 'measured'
    model = replay(back, RIG)
    np.testing.assert_allclose(model.states, drop.states, rtol=0, atol=1e-12)
    at_rest = replay(back, RIG, x0=np.zeros(4))
    assert np.abs(at_rest.channels['disp_sprung_q']).max() == 0.0  # from rest nothing moves
    with pytest.raises(ParameterError, match='do not fix the coordinates of layout quarter'):
        initial_state(RIG, {'travel_q': 0.01})
    with pytest.raises(ParameterError, match="'sprung_q' is not a displacement channel"):
        initial_state(RIG, {'sprung_q': 9.81})
