# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Physics of the 7-DOF model against independent references.

The references are Lagrange's equations derived symbolically in ``reference_model.py`` from the
energies and the exact rotation of the body, hand statics, closed-form limiting cases and an
eigen-analysis with a different solver; none of them reads the package's matrices.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import reference_model as ref
import scipy.linalg

from ride7dof_ros.core.model import N_X, RideModel
from ride7dof_ros.core.simulation import propagate
from ride7dof_ros.core.vehicle import VehicleParams

NOMINAL = VehicleParams()


def _random_vehicles(count: int = 3) -> list[VehicleParams]:
    rng = np.random.default_rng(2014)
    out = []
    for _ in range(count):
        scale = rng.uniform(0.6, 1.6, 12)
        out.append(VehicleParams(
            mass=1250 * scale[0], ixx=289 * scale[1], iyy=3300 * scale[2],
            l_f=rng.uniform(0.8, 1.8), track=1.5 * scale[3], wheelbase=2.6,
            mu_front=50 * scale[4], mu_rear=50 * scale[5], ks_front=17900 * scale[6],
            ks_rear=17900 * scale[7], cs_front=3100 * scale[8], cs_rear=3100 * scale[9],
            kt_front=23000 * scale[10], kt_rear=230000 * scale[11]))
    return out


VEHICLES = [NOMINAL] + _random_vehicles()


@pytest.mark.parametrize('params', VEHICLES, ids=['nominal', 'random1', 'random2', 'random3'])
def test_matrices_equal_lagrange_derivation(params):
    model = RideModel(params)
    expected = ref.matrices(params)
    pairs = {'M': model.mass_matrix, 'K': model.stiffness_matrix, 'C': model.damping_matrix,
             'Br': model.road_matrix, 'Bu': model.actuator_matrix}
    for name, actual in pairs.items():
        scale = np.abs(expected[name]).max()
        np.testing.assert_allclose(actual, expected[name], rtol=0, atol=1e-12 * scale,
                                   err_msg=name)
    a, b = ref.state_space(params)
    np.testing.assert_allclose(model.a, a, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(model.b, b, rtol=1e-12, atol=1e-9)


def test_zero_state_stays_at_rest():
    n = 2000
    states = propagate(NOMINAL, 1e-3, np.zeros((n, 4)), np.zeros((n, 4)))
    assert np.all(states == 0.0)
    model = RideModel(NOMINAL)
    assert np.all(model.accelerations(np.zeros(N_X), np.zeros(8)) == 0.0)


def test_static_loads_and_sag_under_gravity():
    loads = RideModel(NOMINAL).static_loads()
    weight = 1250.0 * 9.81
    # 60/40: the CG is 1.04 m behind the front axle of a 2.6 m wheelbase -> 1.56/2.6 = 0.6.
    front_share = (2.6 - 1.04) / 2.6
    assert front_share == pytest.approx(0.6)
    expected_spring = np.array([front_share, front_share, 1 - front_share, 1 - front_share]) \
        * weight / 2
    np.testing.assert_allclose(loads['spring_force'], expected_spring, rtol=1e-12)
    # Moment balance about the CG and vertical balance of the body.
    spring = loads['spring_force']
    assert spring.sum() == pytest.approx(weight, rel=1e-12)
    assert (spring[:2].sum() * 1.04) == pytest.approx(spring[2:].sum() * 1.56, rel=1e-12)
    np.testing.assert_allclose(loads['tire_force'], expected_spring + 50 * 9.81, rtol=1e-12)
    np.testing.assert_allclose(loads['spring_sag'], expected_spring / 17900, rtol=1e-12)
    np.testing.assert_allclose(loads['tire_sag'], (expected_spring + 50 * 9.81) / 23000,
                               rtol=1e-12)


@pytest.mark.parametrize('params', VEHICLES[:2], ids=['nominal', 'random'])
def test_uniform_road_rise_lifts_everything(params):
    x = RideModel(params).equilibrium(np.full(4, 0.01))
    np.testing.assert_allclose(x[[0, 3, 4, 5, 6]], 0.01, rtol=1e-12)
    np.testing.assert_allclose(x[[1, 2]], 0.0, atol=1e-14)
    np.testing.assert_allclose(x[7:], 0.0)
    # The simulation settles there too, from rest on the flat road.
    n = 40000
    road = np.zeros((n, 4))
    road[1000:] = 0.01
    states = propagate(params, 1e-3, road, np.zeros((n, 4)))
    np.testing.assert_allclose(states[-1], x, atol=1e-9)


def test_force_at_one_corner_matches_hand_statics():
    # Hand statics of a rigid rectangle on four equal corners: the suspension forces on the body
    # balance (sum F = sum y F = sum x F = 0), so F = alpha (1, -1, -1, 1) (warp); the body
    # corners stay in a plane, so the warp of z_s = z_u - (F - u)/ks with z_u = -F/kt vanishes.
    u, ks, kt = 800.0, 17900.0, 23000.0
    force = np.array([u, 0.0, 0.0, 0.0])
    warp = np.array([1.0, -1.0, -1.0, 1.0])
    alpha = u * kt / (4 * (ks + kt))
    f_body = alpha * warp
    z_u = -f_body / kt
    z_s = z_u - (f_body - force) / ks
    t_map = np.column_stack([np.ones(4), [0.75, -0.75, 0.75, -0.75],
                             [-1.04, -1.04, 1.56, 1.56]])
    q_body, residual, *_ = np.linalg.lstsq(t_map, z_s, rcond=None)
    assert abs(warp @ z_s) < 1e-15
    x = RideModel(NOMINAL).equilibrium(np.zeros(4), force)
    np.testing.assert_allclose(x[:3], q_body, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(x[3:7], z_u, rtol=1e-10, atol=1e-15)
    # Signs of INTERFACE: the body rises at fl, the fl wheel is pushed down.
    assert z_s[0] > 0 and x[3] < 0
    assert x[0] > 0 and x[1] > 0 and x[2] < 0  # heave up, left side up, nose up


def test_force_at_fl_first_response_signs():
    n = 50
    forces = np.zeros((n, 4))
    forces[:, 0] = 1000.0
    states = propagate(NOMINAL, 1e-3, np.zeros((n, 4)), forces, x0=np.zeros(N_X))
    z_s = ref.corner_heights(NOMINAL, states[:, :7])
    assert z_s[5, 0] > 0  # body corner fl up
    assert states[5, 3] < 0  # fl wheel down
    assert np.all(np.abs(states[5, 4:7]) < np.abs(states[5, 3]) * 5e-2)


def test_front_road_rise_pitches_nose_up_first():
    n = 300
    road = np.zeros((n, 4))
    road[10:, :2] = 0.01  # front wheels only
    states = propagate(NOMINAL, 1e-3, road, np.zeros((n, 4)))
    moved = np.flatnonzero(np.abs(states[:, 2]) > 1e-9)
    assert moved.size and states[moved[0], 2] < 0  # theta < 0: nose up
    assert states[moved[0]:, 2].min() < -1e-4
    np.testing.assert_allclose(states[:, 1], 0.0, atol=1e-15)  # no roll


def _modal_assurance(a: np.ndarray, b: np.ndarray) -> float:
    return float((a @ b) ** 2 / ((a @ a) * (b @ b)))


@pytest.mark.parametrize('params', VEHICLES, ids=['nominal', 'random1', 'random2', 'random3'])
def test_modes_equal_eigen_analysis_of_reference(params):
    m = ref.matrices(params)
    # A different solver: the general (non-symmetric) eigenproblem of M^-1 K.
    eigvals, vectors = scipy.linalg.eig(np.linalg.solve(m['M'], m['K']))
    order = np.argsort(eigvals.real)
    freq_ref = np.sqrt(eigvals.real[order]) / (2 * np.pi)
    vectors = vectors.real[:, order]
    freq, shapes = RideModel(params).modes()
    np.testing.assert_allclose(freq, freq_ref, rtol=1e-9)
    for i in range(7):
        close = np.abs(freq_ref - freq_ref[i]) < 1e-6 * freq_ref[i]
        if close.sum() == 1:  # a distinct frequency has one mode shape
            assert _modal_assurance(shapes[:, i], vectors[:, i]) == pytest.approx(1.0, abs=1e-9)


def test_nominal_modes_heave_pitch_roll_wheel_hop():
    freq, shapes = RideModel(NOMINAL).modes()
    m = ref.matrices(NOMINAL)
    # Kinetic-energy share of each coordinate in each mode names the mode.
    share = shapes * (m['M'] @ shapes)
    share = share / share.sum(axis=0)
    dominant = np.argmax(np.abs(share), axis=0)
    heave, roll, pitch = (int(np.flatnonzero(dominant == k)[0]) for k in (0, 1, 2))
    # Quarter-car estimates: a quarter of the body on ks and kt in series, the wheel between
    # ks and kt with the body held.
    ks, kt, mu = 17900.0, 23000.0, 50.0
    heave_est = math.sqrt(ks * kt / (ks + kt) / (1250.0 / 4)) / (2 * math.pi)
    hop_est = math.sqrt((ks + kt) / mu) / (2 * math.pi)
    assert freq[heave] == pytest.approx(heave_est, rel=0.03)
    assert 0.85 < freq[heave] < 0.95
    assert sorted((heave, roll, pitch)) == [0, 1, 2]
    for i in range(3, 7):
        assert dominant[i] >= 3
        assert freq[i] == pytest.approx(hop_est, rel=0.05)
    # Roll with the body on series springs: sum ks_eff y^2 / Ixx.
    roll_est = math.sqrt(4 * ks * kt / (ks + kt) * 0.75 ** 2 / 289.0) / (2 * math.pi)
    assert freq[roll] == pytest.approx(roll_est, rel=0.06)


def test_limit_heavy_body_gives_quarter_car_wheel_hop():
    params = NOMINAL.with_changes(mass=1250e6, ixx=289e6, iyy=3300e6, mu_rear=80.0,
                                  kt_rear=30000.0)
    freq, _ = RideModel(params).modes()
    front = math.sqrt((17900 + 23000) / 50) / (2 * math.pi)
    rear = math.sqrt((17900 + 30000) / 80) / (2 * math.pi)
    assert freq[:3].max() < 1e-2
    np.testing.assert_allclose(freq[3:], sorted([rear, rear, front, front]), rtol=1e-6)


def test_limit_rigid_tires_gives_body_on_springs():
    kt = 1e12
    params = NOMINAL.with_changes(kt=kt, ks_rear=21000.0)
    freq, _ = RideModel(params).modes()
    ksf, ksr, lf, lr, mass, iyy = 17900.0, 21000.0, 1.04, 1.56, 1250.0, 3300.0
    # Roll: decoupled by left-right symmetry.
    roll = math.sqrt(2 * (ksf + ksr) * 0.75 ** 2 / 289.0) / (2 * math.pi)
    # Heave and pitch: the 2-DOF body on four springs, roots of det(K - w^2 M) = 0.
    k11 = 2 * (ksf + ksr)
    k12 = -2 * (ksf * lf - ksr * lr)
    k22 = 2 * (ksf * lf ** 2 + ksr * lr ** 2)
    a, b, c = mass * iyy, -(k11 * iyy + k22 * mass), k11 * k22 - k12 ** 2
    w2 = sorted(((-b - math.sqrt(b * b - 4 * a * c)) / (2 * a),
                 (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)))
    expected = sorted([math.sqrt(w2[0]) / (2 * math.pi), math.sqrt(w2[1]) / (2 * math.pi),
                       roll])
    np.testing.assert_allclose(freq[:3], expected, rtol=1e-6)


def _initial_displacement() -> np.ndarray:
    x0 = np.zeros(N_X)
    x0[[0, 1, 2, 3, 6]] = [0.02, 0.01, -0.008, 0.01, -0.005]
    x0[7] = 0.05
    return x0


def test_energy_decays_without_input():
    n = 10000
    x0 = _initial_displacement()
    states = propagate(NOMINAL, 1e-3, np.zeros((n, 4)), np.zeros((n, 4)), x0=x0)
    energy = ref.energy(NOMINAL, states)
    assert energy[0] > 0
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] < 1e-4 * energy[0]


def test_energy_is_conserved_without_damping():
    params = NOMINAL.with_changes(cs=0.0)
    n = 10000
    states = propagate(params, 1e-3, np.zeros((n, 4)), np.zeros((n, 4)),
                       x0=_initial_displacement())
    energy = ref.energy(params, states)
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    # It really oscillates: the kinetic part swings between near zero and most of the total.
    assert np.ptp(states[:, 7]) > 0.01


def test_nominal_vehicle_is_the_interface_table():
    # shared/INTERFACE.md "Nominal vehicle", written out here.
    table = dict(mass=1250.0, mu_front=50.0, mu_rear=50.0, track=1.5, wheelbase=2.6, l_f=1.04,
                 ixx=289.0, iyy=3300.0, ks_front=17900.0, ks_rear=17900.0, cs_front=3100.0,
                 cs_rear=3100.0, kt_front=23000.0, kt_rear=23000.0, gravity=9.81,
                 ct_front=0.0, ct_rear=0.0, layout='full')
    assert NOMINAL.as_dict() == table
    assert NOMINAL.l_r == pytest.approx(1.56)
    config = Path(__file__).resolve().parents[1] / 'config' / 'vehicle_nominal.yaml'
    assert VehicleParams.from_yaml(config) == NOMINAL


@pytest.mark.parametrize('params', VEHICLES[1:], ids=['random1', 'random2', 'random3'])
def test_tire_damping_equals_lagrange_derivation(params):
    params = params.with_changes(ct_front=150.0, ct_rear=80.0)
    model = RideModel(params)
    expected = ref.matrices(params)
    np.testing.assert_allclose(model.damping_matrix, expected['C'], rtol=0,
                               atol=1e-12 * np.abs(expected['C']).max())
    np.testing.assert_allclose(model.road_rate_matrix, expected['Bd'], rtol=0, atol=1e-12)
    assert model.road_rate_matrix[3:].diagonal().tolist() == [150.0, 150.0, 80.0, 80.0]
    a, b, e = ref.state_space_e(params)
    np.testing.assert_allclose(model.e, e, rtol=1e-12, atol=1e-12)
    # ct = 0 gives back the model without tire damping, exactly
    plain = RideModel(params.with_changes(ct=0.0))
    assert not plain.has_tire_damping and not np.any(plain.e)
    added = model.damping_matrix - plain.damping_matrix
    assert np.array_equal(added, np.diag([0, 0, 0, 150.0, 150.0, 80.0, 80.0]))


def test_tire_damping_dissipates_energy_of_the_wheel_hop():
    x0 = np.zeros(N_X)
    x0[3:7] = 0.01  # the wheels lifted, the body at rest: mostly wheel hop
    n = 300
    free = propagate(NOMINAL.with_changes(cs=0.0), 1e-3, np.zeros((n, 4)), np.zeros((n, 4)), x0)
    damped = propagate(NOMINAL.with_changes(cs=0.0, ct=300.0), 1e-3, np.zeros((n, 4)),
                       np.zeros((n, 4)), x0)
    energy_free = ref.energy(NOMINAL, free)
    energy_damped = ref.energy(NOMINAL, damped)
    np.testing.assert_allclose(energy_free, energy_free[0], rtol=1e-9)
    assert np.all(np.diff(energy_damped) <= 1e-12 * energy_damped[0])
    assert energy_damped[-1] < 0.5 * energy_damped[0]
