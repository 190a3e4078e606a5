# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The sensor models against rigid-body kinematics done separately with scipy's rotations.

Reference: a strapdown accelerometer at ``r`` in a body with orientation ``R`` senses
``R^T (a_p - g_world)`` with ``g_world = (0, 0, -g)`` and ``a_p`` the inertial acceleration of
its point, obtained here by differentiating the point's world position numerically.
"""

from __future__ import annotations

import numpy as np
import pytest
import reference_model as ref
from scipy.spatial.transform import Rotation

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.model import N_X, RideModel
from ride7dof_ros.core.scenario import PAPER_SPEED, Scenario, load_scenario
from ride7dof_ros.core.sensors import (
    CHANNELS,
    DISPLACEMENT_CHANNELS,
    SensorLayout,
    SensorNoise,
    default_channels,
    layout_channels,
    orientation_quaternion,
    sensor_outputs,
)
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams

NOMINAL = VehicleParams()
G = 9.81


def _read(x, qdd=None, layout=None):
    qdd = np.zeros(7) if qdd is None else qdd
    out = sensor_outputs(NOMINAL, layout or SensorLayout(), x, qdd)
    return dict(zip(CHANNELS, out))


def _rotation(phi, theta):
    # R = Ry(theta) Rx(phi): intrinsic rotations about y, then the new x.
    return Rotation.from_euler('YX', [theta, phi])


def test_at_rest_reads_gravity_up():
    reading = _read(np.zeros(N_X))
    assert (reading['imu_ax'], reading['imu_ay'], reading['imu_az']) == (0.0, 0.0, G)
    for name in CHANNELS:
        if name.startswith(('sprung', 'unsprung')):
            assert reading[name] == G
        elif name.startswith('imu_w'):
            assert reading[name] == 0.0


@pytest.mark.parametrize('phi,theta', [(0.0, 0.05), (0.04, 0.0), (-0.03, 0.02), (0.1, -0.2)])
def test_tilted_body_senses_projected_gravity(phi, theta):
    x = np.zeros(N_X)
    x[1], x[2] = phi, theta
    reading = _read(x)
    expected = _rotation(phi, theta).inv().apply([0.0, 0.0, G])
    np.testing.assert_allclose([reading['imu_ax'], reading['imu_ay'], reading['imu_az']],
                               expected, rtol=0, atol=1e-12)
    if phi == 0.0:
        # Nose down (theta > 0) reads -g sin(theta) along x.
        assert reading['imu_ax'] == pytest.approx(-G * np.sin(theta), abs=1e-12)
        assert reading['imu_ax'] < 0


def test_orientation_quaternion_matches_scipy():
    for phi, theta in [(0.1, 0.0), (0.0, 0.1), (0.05, -0.08)]:
        np.testing.assert_allclose(orientation_quaternion(phi, theta),
                                   _rotation(phi, theta).as_quat(), atol=1e-15)
        # a trace's samples (numpy) and a node's step (math) alike
        np.testing.assert_allclose(orientation_quaternion(np.array([phi]), np.array([theta]))[0],
                                   _rotation(phi, theta).as_quat(), atol=1e-15)


def test_nose_down_quaternion_moves_the_nose_down():
    quat = orientation_quaternion(0.0, 0.1)
    nose = Rotation.from_quat(quat).apply([1.0, 0.0, 0.0])
    left = Rotation.from_quat(orientation_quaternion(0.1, 0.0)).apply([0.0, 1.0, 0.0])
    assert nose[2] < 0 and left[2] > 0


def _moving_body(t):
    # A smooth, large motion of the body in heave, roll and pitch (rad, m).
    z = 0.03 * np.sin(2 * np.pi * 1.1 * t)
    phi = 0.08 * np.sin(2 * np.pi * 1.7 * t + 0.3)
    theta = 0.06 * np.sin(2 * np.pi * 0.9 * t + 1.0)
    return z, phi, theta


def test_accelerometers_match_rigid_body_kinematics():
    layout = SensorLayout(imu_position=(0.4, -0.3, 0.2),
                          sprung_positions=((1.0, 0.7, 0.1), (1.0, -0.7, 0.0),
                                            (-1.5, 0.7, 0.0), (-1.5, -0.7, -0.1)))
    h = 1e-4
    t0 = 0.37
    times = t0 + h * np.arange(-2, 3)
    z, phi, theta = _moving_body(times)

    # States and accelerations at t0 by finite differences of the coordinates.
    def d1(v):
        return (v[0] - 8 * v[1] + 8 * v[3] - v[4]) / (12 * h)

    def d2(v):
        return (-v[0] + 16 * v[1] - 30 * v[2] + 16 * v[3] - v[4]) / (12 * h * h)

    x = np.zeros(N_X)
    x[:3] = z[2], phi[2], theta[2]
    x[7:10] = d1(z), d1(phi), d1(theta)
    qdd = np.zeros(7)
    qdd[:3] = d2(z), d2(phi), d2(theta)
    reading = sensor_outputs(NOMINAL, layout, x, qdd)

    def specific_force(position):
        rots = [_rotation(p, q) for p, q in zip(phi, theta)]
        world = np.array([rot.apply(position) + [0.0, 0.0, zi] for rot, zi in zip(rots, z)])
        accel = d2(world)
        return rots[2].inv().apply(accel + [0.0, 0.0, G])

    imu = specific_force(np.array(layout.imu_position))
    np.testing.assert_allclose(reading[:3], imu, rtol=0, atol=1e-5)
    for i, position in enumerate(layout.sprung_positions):
        assert reading[6 + i] == pytest.approx(specific_force(np.array(position))[2], abs=1e-5)
    # Body angular rate in body axes: from R^T dR/dt.
    rots = [_rotation(p, q).as_matrix() for p, q in zip(phi, theta)]
    skew = rots[2].T @ d1(np.array(rots))
    omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    np.testing.assert_allclose(reading[3:6], omega, rtol=0, atol=1e-8)


def test_unsprung_and_sprung_channels_in_a_simulation():
    trace = simulate(load_scenario('left_bump'), NOMINAL, rate_hz=1000)
    dt = trace.dt
    for i, corner in enumerate(('fl', 'fr', 'rl', 'rr')):
        z_u = trace.states[:, 3 + i]
        second = (z_u[2:] - 2 * z_u[1:-1] + z_u[:-2]) / dt ** 2
        acc = trace.channels[f'unsprung_{corner}'] - G
        # The second difference of positions equals the acceleration averaged with a hat
        # weight; (a[k-1] + 10 a[k] + a[k+1]) / 12 matches it to third order (Numerov).
        averaged = (acc[:-2] + 10 * acc[1:-1] + acc[2:]) / 12
        # Except where the road bends at a sample (then the acceleration has a kink there).
        road = trace.road[:, i]
        smooth = np.abs(road[2:] - 2 * road[1:-1] + road[:-2]) < 1e-15
        scale = np.abs(acc).max()
        assert scale > 0.5 and smooth.mean() > 0.99
        # The hub accelerometer reads the wheel's vertical acceleration plus g.
        assert np.abs(second - averaged)[smooth].max() < 1e-4 * scale
    # The body corners: the small-angle corner acceleration plus g, within small-angle terms.
    model = RideModel(NOMINAL)
    qdd = model.accelerations(trace.states, np.hstack([trace.road, trace.forces]))
    corner = qdd[:, :3] @ model.corner_map.T
    for i, name in enumerate(('fl', 'fr', 'rl', 'rr')):
        measured = trace.channels[f'sprung_{name}'] - G
        assert np.abs(measured - corner[:, i]).max() < 0.01 * np.abs(corner[:, i]).max() + 0.01


def test_sprung_accelerometers_default_to_the_corner_points():
    layout = SensorLayout()
    np.testing.assert_allclose(layout.sprung_array(NOMINAL)[:, :2],
                               [[1.04, 0.75], [1.04, -0.75], [-1.56, 0.75], [-1.56, -0.75]])


def test_noise_is_seeded_with_the_configured_spread():
    noise = SensorNoise(accel_std=0.1, gyro_std=0.01, accel_bias_std=0.0, gyro_bias_std=0.0,
                        seed=3)
    first = noise.generator().sample(20000)
    again = noise.generator().sample(20000)
    np.testing.assert_array_equal(first, again)
    gyro = np.array([name.startswith('imu_w') for name in CHANNELS])
    np.testing.assert_allclose(first[:, ~gyro].std(axis=0), 0.1, rtol=0.05)
    np.testing.assert_allclose(first[:, gyro].std(axis=0), 0.01, rtol=0.05)
    assert SensorNoise.off().is_off
    assert np.all(SensorNoise.off().generator().sample(5) == 0.0)
    biased = SensorNoise(0.0, 0.0, 0.5, 0.0, seed=1).generator()
    np.testing.assert_array_equal(biased.sample(3), np.tile(biased.bias, (3, 1)))


@pytest.mark.parametrize('bad', [(0.0, 0.0), (0.0, float('nan'), 0.0), 'abc'])
def test_bad_layout_names_the_value(bad):
    with pytest.raises(ValueError, match='imu_position'):
        SensorLayout(imu_position=bad)


def test_negative_noise_names_the_value():
    with pytest.raises(ValueError, match='accel_std.*-1'):
        SensorNoise(accel_std=-1.0)


# --- displacement and travel sensors ---------------------------------------------------------

def test_displacements_follow_the_corner_kinematics_from_the_start():
    sensors = SensorLayout(channels=CHANNELS + DISPLACEMENT_CHANNELS)
    # the front wheels start on top of a step the rear ones climb later: a pitched start
    scenario = Scenario('offset', roads.Step(height=0.02, start=-1.0), speed=PAPER_SPEED,
                        duration=2.0)
    trace = simulate(scenario, NOMINAL, rate_hz=500, layout=sensors)
    assert np.abs(trace.states[0, [0, 2, 3, 4]]).min() > 1e-3  # heave, pitch, front wheels
    _check_displacements(trace)
    trace = simulate(load_scenario('left_bump'), NOMINAL, rate_hz=500, layout=sensors)
    plain = simulate(load_scenario('left_bump'), NOMINAL, rate_hz=500)
    _check_displacements(trace)
    for name in CHANNELS:  # the accelerometers are those of a trace without displacements
        np.testing.assert_array_equal(trace.channels[name], plain.channels[name])
    # the bump on the left track: the left wheels rise most, and compress their suspension
    left, right = trace.channels['disp_unsprung_fl'], trace.channels['disp_unsprung_fr']
    assert left.max() > 0.03 > right.max()
    assert trace.channels['travel_fl'].max() > 0.01 > -trace.channels['travel_fl'].min()


def _check_displacements(trace):
    q = trace.states[:, :7]
    z_s = ref.corner_heights(NOMINAL, q)  # the reference's small-angle corner heights
    z_u = q[:, 3:]
    for i, c in enumerate(('fl', 'fr', 'rl', 'rr')):
        np.testing.assert_allclose(trace.channels[f'disp_sprung_{c}'], z_s[:, i] - z_s[0, i],
                                   rtol=0, atol=1e-15)
        np.testing.assert_allclose(trace.channels[f'disp_unsprung_{c}'], z_u[:, i] - z_u[0, i],
                                   rtol=0, atol=1e-15)
        travel = trace.channels[f'travel_{c}']
        np.testing.assert_allclose(travel, trace.channels[f'disp_unsprung_{c}']
                                   - trace.channels[f'disp_sprung_{c}'], rtol=0, atol=1e-15)
        assert travel[0] == 0.0


def test_displacement_noise_has_its_own_spread_and_stream():
    noise = SensorNoise(accel_std=0.1, gyro_std=0.01, accel_bias_std=0.0, gyro_bias_std=0.0,
                        seed=3, disp_std=2e-4, disp_bias_std=0.0)
    names = CHANNELS + DISPLACEMENT_CHANNELS
    both = noise.generator(names).sample(20000)
    np.testing.assert_array_equal(both[:, :len(CHANNELS)], noise.generator().sample(20000))
    np.testing.assert_allclose(both[:, len(CHANNELS):].std(axis=0), 2e-4, rtol=0.05)
    corr = np.corrcoef(both[:, len(CHANNELS):].T)
    assert np.abs(corr - np.eye(len(DISPLACEMENT_CHANNELS))).max() < 0.05
    biased = SensorNoise.off().generator(('travel_fl',))
    assert np.all(biased.sample(4) == 0.0)
    offset = SensorNoise(0.0, 0.0, 0.0, 0.0, disp_std=0.0, disp_bias_std=1e-3, seed=5)
    draws = offset.generator(('travel_fl', 'disp_sprung_rr')).sample(3)
    assert np.all(draws == draws[0]) and np.all(draws[0] != 0.0)
    with pytest.raises(ValueError, match='disp_std.*-1'):
        SensorNoise(disp_std=-1.0)


def test_channel_names_are_checked_against_the_layout():
    with pytest.raises(ValueError, match="unknown sensor channels 'travel_x'"):
        SensorLayout(channels=('travel_x',))
    with pytest.raises(ValueError, match='must be a list of names'):
        SensorLayout(channels='travel_fl')
    assert SensorLayout(channels=('travel_fl', 'imu_ax')).channel_names() == ('imu_ax',
                                                                              'travel_fl')
    with pytest.raises(ValueError, match="layout quarter has no sensor channel 'travel_fl'"):
        SensorLayout(channels=('travel_fl',)).channel_names('quarter')
    assert default_channels('full') == CHANNELS
    assert default_channels('quarter') == ('sprung_q', 'unsprung_q')
    assert len(layout_channels('half_roll')) == 6 + 5 * 2
    with pytest.raises(ValueError, match='sprung_positions holds 4 positions; layout quarter'):
        SensorLayout(sprung_positions=((0, 0, 0),) * 4).sprung_array(
            VehicleParams.nominal('quarter'))
