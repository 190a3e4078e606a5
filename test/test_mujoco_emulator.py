# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Tests of the MuJoCo emulator: nominal agreement with the linear model, the tire contact, effects.

The emulator may not import the linear model (``.importlinter``); the comparison with
:func:`ride7dof_ros.core.simulation.simulate` happens here.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ride7dof_ros import cli
from ride7dof_ros.core.scenario import load_scenario, scenario_from_mapping
from ride7dof_ros.core.sensors import CHANNELS
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator import DEFAULT_NOISE, EFFECTS, LEDGE_DROP, effects, testvehicle
from ride7dof_ros.emulator.labels import labels, visibility
from ride7dof_ros.emulator.mujoco_car import ENGINE_EFFECTS, ENGINE_FORMS, emulate, native_events
from ride7dof_ros.errors import ParameterError
from ride7dof_ros.io.recording import read_recording

NOISE_STD = np.array([DEFAULT_NOISE.gyro_std if name.startswith('imu_w')
                      else DEFAULT_NOISE.accel_std for name in CHANNELS])
FLAT = {'name': 'flat', 'speed': 0.0, 'duration': 0.5, 'road': {'type': 'flat'}}


@pytest.fixture(scope='module')
def pitch():
    """Return the paper's pitch test."""
    return load_scenario('paper_pitch_test')


@pytest.fixture(scope='module')
def pitch_nominal(pitch):
    """Return the MuJoCo car without effects on the pitch test, exact sensors."""
    return emulate(pitch, noise=None)


def _rms(a, b):
    """Return the RMS difference per channel, in CHANNELS order."""
    return np.sqrt(np.mean((a.matrix() - b.matrix()) ** 2, axis=0))


def test_nominal_car_matches_the_linear_model_within_the_noise_on_the_pitch_test(
        pitch, pitch_nominal):
    reference = simulate(pitch)
    residual = _rms(pitch_nominal, reference)
    print('\nMuJoCo nominal - linear model on paper_pitch_test, RMS per channel '
          '(noise std: 0.05 m/s^2, 0.002 rad/s):')
    for name, value, std in zip(CHANNELS, residual, NOISE_STD):
        print(f'  {name:13s} {value:.2e}  ({value / std:.3f} of the noise)')
    assert np.all(residual < NOISE_STD), dict(zip(CHANNELS, residual / NOISE_STD))
    # The bump moves every vertical channel by far more than that: the test can fail.
    moved = reference.matrix().std(axis=0)
    vertical = [CHANNELS.index(name) for name in CHANNELS if 'sprung' in name]
    assert np.all(moved[vertical] > 10 * residual[vertical])
    # The true states agree too, to 0.1 % of their excursion.
    span = np.abs(reference.states).max(axis=0)
    moving = span > 1e-6
    error = np.abs(pitch_nominal.states - reference.states).max(axis=0)
    assert np.all(error[moving] < 1e-3 * span[moving])


def test_contact_damping_reads_like_a_tire_damper_that_cannot_pull():
    """
    The damped contact of MuJoCo equals the model's tire damper with a unilateral tire.

    A 78 mm bump at 10 m/s with 2 cm ramps drives the road at ~40 m/s, so a 180 N s/m contact
    damper would pull the wheel down at the crest: the unilateral contact gives no force
    there, as the diagnosis's tire lift-off has it, and the labels count the wheel unloaded.
    A sample at a kink of the road reads the slope before it, as the core model does.
    """
    from ride7dof_ros.core.sensors import SensorLayout
    from ride7dof_ros.diagnosis import plant

    bump = scenario_from_mapping({'name': 'bump', 'speed': 10.0, 'duration': 2.0, 'road': {
        'type': 'bump', 'height': 0.078, 'length': 0.4, 'ramp': 0.02, 'start': 10.0}})
    damping = 180.0
    run = emulate(bump, [f'tire_damping:damping={damping}'], noise=None)
    config = plant.PlantConfig(params=VehicleParams(), imu_position=SensorLayout().imu_position,
                               tire_damping=damping, tire_relaxation=1e7)
    channels = list(CHANNELS)
    with_liftoff = plant.simulate(run, dataclasses.replace(config, liftoff=True),
                                  channels=channels)
    bilateral = plant.simulate(run, config, channels=channels)
    residual = np.sqrt(np.mean((run.matrix() - with_liftoff) ** 2, axis=0))
    pulled = np.sqrt(np.mean((run.matrix() - bilateral) ** 2, axis=0))
    size = run.matrix().std(axis=0)
    print('\nMuJoCo damped contact - model tire damper, RMS per channel (unilateral, bilateral, '
          'signal RMS):')
    for name, a, b, c in zip(CHANNELS, residual, pulled, size):
        print(f'  {name:13s} {a:.2e} {b:.2e} {c:.2e}')
    # Every channel within the noise but the wheel hubs, whose damper spikes at the ramps'
    # kinks the engine's own wheel kinematics shift a little (0.12-0.16 m/s^2 RMS, measured
    # 2026-12-15): there within 5 % of the signal, and 10 times closer than a damper that
    # pulls (1.7-2.4 m/s^2).
    hubs = np.array(['unsprung' in name for name in CHANNELS])
    assert np.all(residual[~hubs] < NOISE_STD[~hubs]), dict(zip(CHANNELS,
                                                                residual / NOISE_STD))
    assert np.all(residual[hubs] < 0.05 * size[hubs]), dict(zip(CHANNELS, residual / size))
    assert np.all(10 * residual[hubs] < pulled[hubs])
    events = native_events(bump, [f'tire_damping:damping={damping}'])
    assert events['liftoff'] and events['min_deflection']['fl'] > 0.0  # unloaded, not airborne


@pytest.mark.parametrize('name', ['left_bump', 'actuator_pulse'])
def test_nominal_car_matches_the_linear_model_on_other_tests(name):
    scenario = load_scenario(name)
    residual = _rms(emulate(scenario, noise=None), simulate(scenario))
    assert np.all(residual < 0.2 * NOISE_STD), dict(zip(CHANNELS, residual / NOISE_STD))


def test_parameter_errors_build_the_car_the_linear_model_has_with_them(pitch):
    changed = emulate(pitch, ['parameter:iyy:scale=1.2', 'parameter:kt=30000',
                              'parameter:mass:scale=1.1'], noise=None)
    params = VehicleParams(iyy=3960.0, kt_front=30000.0, kt_rear=30000.0, mass=1375.0)
    assert np.all(_rms(changed, simulate(pitch, params)) < 0.2 * NOISE_STD)
    # ... and not the nominal one.
    assert np.max(_rms(changed, simulate(pitch)) / NOISE_STD) > 3


@pytest.mark.parametrize('kt', [23000.0, 230000.0])
def test_the_contact_is_the_tire_spring_at_rest(kt):
    params = VehicleParams(kt_front=kt, kt_rear=kt)
    events = native_events(scenario_from_mapping(FLAT), params=params)
    g = params.gravity
    front = params.mass * g * params.l_r / params.wheelbase / 2 + params.mu_front * g
    rear = params.mass * g * params.l_f / params.wheelbase / 2 + params.mu_rear * g
    deflection = events['min_deflection']
    for corner, load in (('fl', front), ('fr', front), ('rl', rear), ('rr', rear)):
        assert deflection[corner] == pytest.approx(load / kt, rel=1e-3)
    assert not events['liftoff']


def test_sensors_at_rest_read_gravity():
    trace = emulate(scenario_from_mapping(FLAT), noise=None)
    readings = trace.matrix()
    for i, name in enumerate(CHANNELS):
        expected = 9.81 if name in ('imu_az',) or 'sprung' in name else 0.0
        assert np.allclose(readings[:, i], expected, atol=1e-6), name
    # The road plates yield by nanometres within a step (1e6 kg under a 4 kN tire).
    assert np.allclose(trace.states, 0.0, atol=1e-6)
    assert np.allclose(trace.orientation, [0, 0, 0, 1], atol=1e-9)


def test_a_wheel_leaves_the_road_by_itself_and_the_labels_say_so(pitch):
    drop = scenario_from_mapping(LEDGE_DROP)
    events = native_events(drop)
    assert events['liftoff'] and min(events['airborne_s'].values()) > 0.01
    assert min(events['min_deflection'].values()) < 0
    # Against the same car with a bilateral tire, the flight shows far beyond the noise.
    assert events['liftoff_visibility'] > 10
    info = labels([], drop, 0, engine='mujoco')
    assert info['expected_verdict'] == ['tire_liftoff']
    assert info['engine']['name'] == 'mujoco' and 'tire' in info['engine']['native']
    # The pitch test's bump never unloads a tire.
    calm = labels(['bump_stop'], pitch, 0, engine='mujoco')
    assert calm['expected_verdict'] == ['bump_stop'] and not calm['engine']['events']['liftoff']
    assert calm['engine']['events']['liftoff_visibility'] is None
    assert calm['effects'][0]['form'] == ENGINE_FORMS['bump_stop']
    # A glued (bilateral) tire, as the linear model has, stays far from the engine's.
    assert np.max(_rms(emulate(drop, noise=None), simulate(drop)) / NOISE_STD) > 10


EXCITING = {'anti_roll_bar': 'left_bump', 'tire_liftoff:min_force=800': 'ledge_drop'}


@pytest.mark.parametrize('effect', [name for name in ENGINE_EFFECTS if name != 'tire_liftoff']
                         + ['tire_liftoff:min_force=800'])
def test_every_supported_effect_shows_beyond_the_noise(effect, pitch):
    name = EXCITING.get(effect, 'paper_pitch_test')
    scenario = scenario_from_mapping(LEDGE_DROP) if name == 'ledge_drop' else load_scenario(name)
    size = visibility([effect], scenario, engine='mujoco')
    assert size > 1.0, f'{effect} on {name}: {size:.3g} of the noise'


def test_an_effect_the_engine_has_no_form_for_is_refused(pitch, monkeypatch):
    # A catalogue entry added later, before the MuJoCo car has a form for it.
    monkeypatch.setitem(effects.EFFECTS, 'unlisted:tire_wear',
                        effects.EffectForm('unlisted:tire_wear', 'a worn tire', {},
                                           expected='unexplained'))
    with pytest.raises(ParameterError, match='unlisted:tire_wear'):
        emulate(pitch, ['unlisted:tire_wear'])


def test_a_reduced_layout_is_refused(pitch):
    with pytest.raises(ParameterError, match='half_pitch'):
        emulate(pitch, params=VehicleParams.nominal('half_pitch'))


def test_a_geometric_effect_agrees_with_the_first_test_vehicle(pitch, pitch_nominal):
    # An IMU off the CG senses the same rigid-body kinematics in both engines.
    effect = ['imu_offset:x=0.5,y=-0.2,z=0.3']
    mujoco_gap = emulate(pitch, effect, noise=None).matrix() - pitch_nominal.matrix()
    first_gap = (testvehicle.emulate(pitch, effect, noise=None).matrix()
                 - testvehicle.emulate(pitch, noise=None).matrix())
    size = np.sqrt(np.mean(first_gap ** 2))
    assert size > 0.01
    assert np.sqrt(np.mean((mujoco_gap - first_gap) ** 2)) < 0.02 * size


def test_noise_bias_and_meta_as_the_first_test_vehicle(pitch, pitch_nominal):
    noisy = emulate(pitch, noise=DEFAULT_NOISE, seed=7, start_ns=123)
    sample = dataclasses.replace(DEFAULT_NOISE, seed=7).generator().sample(len(noisy.time))
    assert np.allclose(noisy.matrix() - pitch_nominal.matrix(), sample, atol=1e-9)
    assert noisy.start_ns == 123
    other = testvehicle.emulate(pitch, ['bump_stop'], seed=7)
    assert emulate(pitch, ['bump_stop'], seed=7).meta == other.meta
    assert 'bump_stop' not in json.dumps(noisy.meta)
    assert np.array_equal(noisy.road, other.road) and np.array_equal(noisy.speed, other.speed)


def test_cli_writes_a_recording_and_labels_with_the_mujoco_engine(tmp_path, capsys):
    out = tmp_path / 'run'
    code = cli.main(['emulate', 'paper_pitch_test', '--engine', 'mujoco', '--effect',
                     'strut_friction:force=200', '--out', str(out), '--seed', '4'])
    assert code == 0
    assert 'mujoco' in capsys.readouterr().out
    trace = read_recording(out)
    again = emulate(load_scenario('paper_pitch_test'), ['strut_friction:force=200'], seed=4)
    assert np.allclose(trace.matrix(), again.matrix(), atol=1e-5)
    info = json.loads((tmp_path / 'run.labels.json').read_text())
    assert info['engine']['name'] == 'mujoco'
    assert info['expected_verdict'] == ['strut_friction']
    assert info['effects'][0]['visibility'] > 1


def test_cli_refuses_the_continuous_road_with_mujoco(tmp_path, capsys):
    code = cli.main(['emulate', 'paper_pitch_test', '--engine', 'mujoco', '--continuous-road',
                     '--out', str(tmp_path / 'x')])
    assert code == 2
    assert '--continuous-road' in capsys.readouterr().err
    assert not (tmp_path / 'x').exists()


def test_with_a_real_tire_rate_the_wheels_fly_and_both_emulators_agree(pitch):
    # 230 kN/m (a passenger-car tire, 10x Table 1) launches the wheels off the bump's far edge:
    # MuJoCo's unilateral contact does it by itself, the first test vehicle with its hard
    # lift-off effect; the linear model keeps pulling the wheels down.
    stiff = ['parameter:kt=230000']
    events = native_events(pitch, stiff)
    assert events['liftoff'] and min(events['airborne_s'].values()) > 0.03
    mujoco_run = emulate(pitch, stiff, noise=None)
    first = testvehicle.emulate(pitch, stiff + ['tire_liftoff:softness=0'], noise=None)
    assert np.all(_rms(mujoco_run, first) < 0.25 * NOISE_STD)
    linear = simulate(pitch, VehicleParams(kt_front=230000.0, kt_rear=230000.0))
    assert np.max(_rms(mujoco_run, linear) / NOISE_STD) > 50
    assert labels(stiff, pitch, 0, engine='mujoco')['expected_verdict'] == [
        'parameter:kt', 'tire_liftoff']


def test_a_soft_lift_off_lets_a_flying_wheel_go_as_the_first_test_vehicle_does(pitch):
    # The catalogue's form: the load fades to min_force over softness * kt of the (signed)
    # deflection, then the wheel flies carrying min_force alone. A band taken on the contact
    # load clipped at zero would keep pushing a flying wheel up by ln 2 of the band.
    effects = ['parameter:kt=230000', 'tire_liftoff:min_force=50,softness=0.004']
    assert native_events(pitch, effects)['liftoff']
    mujoco_run = emulate(pitch, effects, noise=None)
    first = testvehicle.emulate(pitch, effects, noise=None)
    assert np.all(_rms(mujoco_run, first) < 0.25 * NOISE_STD)


def test_every_supported_effect_has_an_engine_form():
    assert set(ENGINE_EFFECTS) == set(ENGINE_FORMS)
    assert {'unlisted:engine_mount', 'unlisted:body_bending'} <= set(ENGINE_EFFECTS)
    assert set(ENGINE_EFFECTS) <= set(EFFECTS)


def test_why_plates_a_height_field_makes_one_contact_per_prism():
    # The design reason for one road plate per wheel: a sphere pressed 5 cm into a flat height
    # field (1 cm grid) touches many prisms, each a contact with its own spring, so the total
    # force is not the single linear tire spring the contact parameters describe.
    import mujoco

    xml = """<mujoco><asset><hfield name="road" nrow="3" ncol="400" size="2 1 0.5 0.1"/></asset>
      <worldbody><geom type="hfield" hfield="road"/>
        <body pos="0 0 0.25"><joint type="slide" axis="0 0 1"/>
          <geom type="sphere" size="0.3" mass="50" condim="1"
                solref="-460 0" solimp="0.0001 0.0001 0.001 0.5 2"/></body>
      </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    force = np.zeros(6)
    total = 0.0
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, force)
        total += force[0]
    single = 460.0 / model.body_invweight0[1][0] * 0.05
    assert data.ncon > 10
    assert total > 2 * single
