# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Tests of the test-vehicle emulator: nominal agreement, every effect's action, labels, CLI.

The second part covers every layout (issue 9): without effects and noise the emulator equals
the exact linear core model of the same layout for every channel it carries; a reduced layout
moves as its full car driven alike at every member corner, effects included; each rig and
actuator effect changes what its law says, checked against Newton's law on the recorded
states, and nothing else.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from ride7dof_ros import cli
from ride7dof_ros.core.layout import LAYOUT_NAMES
from ride7dof_ros.core.scenario import load_scenario, scenario_from_mapping
from ride7dof_ros.core.sensors import (
    CHANNELS,
    SensorLayout,
    SensorNoise,
    channel_kind,
    default_channels,
    layout_channels,
)
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator import (
    DEFAULT_NOISE,
    EFFECTS,
    LEDGE_DROP,
    PARAMETER_TARGETS,
    Effect,
    emulate,
    labels,
    parse_effect,
    visibility,
)
from ride7dof_ros.emulator.effects import parameter_targets
from ride7dof_ros.errors import ParameterError
from ride7dof_ros.io.recording import read_recording

NOMINAL = VehicleParams()
SPRUNG = [CHANNELS.index(f'sprung_{c}') for c in ('fl', 'fr', 'rl', 'rr')]
UNSPRUNG = [CHANNELS.index(f'unsprung_{c}') for c in ('fl', 'fr', 'rl', 'rr')]


@pytest.fixture(scope='module')
def pitch():
    """Return the paper's pitch test."""
    return load_scenario('paper_pitch_test')


@pytest.fixture(scope='module')
def pitch_nominal(pitch):
    """Return the test vehicle without effects on the pitch test, exact sensors."""
    return emulate(pitch, noise=None)


def _travel(trace, params=NOMINAL):
    x = trace.states
    z_s = x[:, 0:1] + params.corner_y * x[:, 1:2] - params.corner_x * x[:, 2:3]
    dz_s = x[:, 7:8] + params.corner_y * x[:, 8:9] - params.corner_x * x[:, 9:10]
    return x[:, 3:7] - z_s, x[:, 10:14] - dz_s


def _relative(a, b):
    """Largest deviation per channel relative to the reference's own excursion."""
    span = np.abs(b - b[0]).max(axis=0)
    keep = span > 1e-6
    return (np.abs(a - b).max(axis=0)[keep] / span[keep]).max()


@pytest.mark.parametrize('name', ['paper_pitch_test', 'left_bump', 'actuator_pulse', 'sine'])
def test_nominal_matches_linear_model(name):
    """Without effects the emulator matches the exact linear model to round-off."""
    # Independent equations and integrator (RK4 per corner) against the exact discretisation.
    scenario = load_scenario(name)
    ref = simulate(scenario)
    got = emulate(scenario, noise=None)
    assert _relative(got.matrix(), ref.matrix()) < 1e-6
    assert np.allclose(got.states, ref.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.road, ref.road, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.speed, ref.speed)
    np.testing.assert_allclose(got.forces, ref.forces)
    # On the true continuous road the difference is only the ramp corners between samples.
    continuous = emulate(scenario, noise=None, road_input='continuous')
    assert _relative(continuous.matrix(), ref.matrix()) < 0.02


def test_nominal_with_other_vehicle_and_rate():
    """The agreement holds for another vehicle and sample rate."""
    params = VehicleParams(mass=1400.0, iyy=3900.0, l_f=1.2, ks_rear=21000.0, cs_front=2500.0)
    scenario = load_scenario('left_bump')
    ref = simulate(scenario, params, rate_hz=500.0)
    got = emulate(scenario, params=params, noise=None, rate_hz=500.0, road_input='sampled')
    assert _relative(got.matrix(), ref.matrix()) < 1e-6


def test_starts_at_rest_on_a_raised_road():
    """On a road that starts away from zero both models start at rest on it."""
    scenario = scenario_from_mapping({'name': 'raised', 'speed': 5.0, 'duration': 3.0,
                                      'road': {'type': 'step', 'height': 0.03, 'start': -1.0},
                                      'actuator': [{'corner': 'rr', 'start': 0.0,
                                                    'duration': 1.0, 'force': 400.0}]})
    ref = simulate(scenario)
    got = emulate(scenario, noise=None, road_input='sampled')
    assert np.abs(got.states[0] - ref.states[0]).max() < 1e-9
    assert _relative(got.matrix(), ref.matrix()) < 1e-6
    # With effects holding internal states too (friction bristles, carcass dashpots).
    held = emulate(scenario, ['tire_damping', 'strut_friction', 'anti_roll_bar'], noise=None)
    assert np.abs(held.matrix()[:10] - held.matrix()[0]).max() < 1e-6


def test_parse_effect_forms():
    """Effects are read from text, defaults filled in, and written back."""
    effect = parse_effect('strut_friction:force=200,width=0.05')
    assert effect.name == 'strut_friction'
    assert effect.params['force'] == 200.0 and effect.params['width'] == 0.05
    assert effect.params['presliding'] == EFFECTS['strut_friction'].params['presliding'].default
    assert parse_effect('bump_stop').params == EFFECTS['bump_stop'].defaults()
    assert parse_effect('parameter:iyy=4000') == Effect('parameter:iyy', {'value': 4000.0})
    assert parse_effect('parameter:kt:scale=0.8').params == {'scale': 0.8}
    assert parse_effect('unlisted:engine_mount:mass=120').params['mass'] == 120.0
    assert parse_effect('unlisted:engine_mount').expected == 'unexplained'
    for effect in [parse_effect(name) for name in EFFECTS] + [parse_effect('parameter:ks=2e4')]:
        assert parse_effect(effect.text()) == effect
        assert hash(parse_effect(effect.text())) == hash(effect)


@pytest.mark.parametrize('text, words', [
    ('no_such_effect', 'unknown effect'),
    ('unlisted:seat', 'unknown effect'),
    ('strut_friction:force=abc', 'force'),
    ('strut_friction:grip=3', 'grip'),
    ('strut_friction:force=-5', 'force'),
    ('sensor_lowpass:order=2.5', 'order'),
    ('parameter:wingspan=3', 'wingspan'),
    ('parameter:iyy', 'parameter:'),
    ('parameter:iyy=-1', 'positive'),
    ('parameter:iyy:gain=2', 'value or scale'),
])
def test_parse_effect_errors(text, words):
    """Bad effect texts raise ParameterError naming the culprit."""
    with pytest.raises(ParameterError, match=words):
        parse_effect(text)


def test_interface_effects_are_all_there():
    """Every INTERFACE effect has a form, and one lies outside the catalogue."""
    interface = {'damper_asymmetry', 'damper_digressive', 'strut_friction', 'bump_stop',
                 'tire_liftoff', 'tire_enveloping', 'tire_damping', 'anti_roll_bar',
                 'imu_offset', 'sensor_lowpass', 'sensor_delay'}
    assert interface <= set(EFFECTS)
    assert any(name.startswith('unlisted:') for name in EFFECTS)


def test_duplicate_effect_and_bad_vehicle(pitch):
    """An effect given twice or an impossible vehicle is refused."""
    with pytest.raises(ParameterError, match='more than once'):
        emulate(pitch, ['bump_stop', 'bump_stop:clearance=0.02'])
    with pytest.raises(ParameterError, match='l_f'):
        emulate(pitch, ['parameter:l_f=3.0'])
    with pytest.raises(ParameterError, match='kt_front'):
        emulate(pitch, ['parameter:kt:scale=0.9', 'parameter:kt_front=20000'])


def test_parameter_effect_is_the_changed_vehicle(pitch):
    """A parameter effect is the nominal model of the changed vehicle."""
    got = emulate(pitch, ['parameter:iyy:scale=1.2', 'parameter:kt=20000'], noise=None,
                  road_input='sampled')
    ref = simulate(pitch, VehicleParams(iyy=3960.0, kt_front=20000.0, kt_rear=20000.0))
    assert _relative(got.matrix(), ref.matrix()) < 1e-6


def test_damper_laws_reduce_to_linear_ones(pitch, pitch_nominal):
    """Equal ratios give a scaled linear damper; ratio 1 gives the nominal one."""
    same = emulate(pitch, ['damper_asymmetry:rebound=1.3,compression=1.3,rear_rebound=1.3,'
                           'rear_compression=1.3'], noise=None)
    scaled = emulate(pitch, ['parameter:cs:scale=1.3'], noise=None)
    assert _relative(same.matrix(), scaled.matrix()) < 1e-9
    linear = emulate(pitch, ['damper_digressive:ratio=1'], noise=None)
    assert _relative(linear.matrix(), pitch_nominal.matrix()) < 1e-9


def test_damper_asymmetry_acts_by_direction(pitch, pitch_nominal):
    """A rebound-only change leaves compression strokes alone."""
    # Stiffer only in rebound: compression strokes see the nominal force, so the first
    # compression at the front impact is unchanged while the later rebound is slower.
    stiff = emulate(pitch, ['damper_asymmetry:rebound=2,compression=1,rear_rebound=2,'
                            'rear_compression=1'], noise=None)
    _, rate_nom = _travel(pitch_nominal)
    _, rate = _travel(stiff)
    assert rate[:, 0].min() > rate_nom[:, 0].min()   # rebound speed reduced
    assert rate[:, 0].max() > 0.97 * rate_nom[:, 0].max()
    # The front compression stroke starts as in the nominal car (only the rear corners'
    # small rebound couples in through the body).
    first = int(np.argmax(rate_nom[:, 0] > 0))
    np.testing.assert_allclose(rate[:first + 3, 0], rate_nom[:first + 3, 0], rtol=1e-4)


def test_digressive_damper_limits_force_above_knee(pitch, pitch_nominal):
    """A blow-off damper acts only above its knee speed."""
    soft = emulate(pitch, ['damper_digressive:knee=0.1,ratio=0.2'], noise=None)
    _, rate_nom = _travel(pitch_nominal)
    _, rate = _travel(soft)
    # Less damping force at high piston speed: the wheel moves faster relative to the body.
    assert np.abs(rate).max() > 1.1 * np.abs(rate_nom).max()
    # Below the knee everywhere (a gentle sine road) the law is linear.
    gentle = scenario_from_mapping({'name': 'gentle', 'speed': 5.0, 'duration': 4.0,
                                    'road': {'type': 'sine', 'amplitude': 0.002,
                                             'wavelength': 5.0}})
    a = emulate(gentle, ['damper_digressive:knee=0.5,ratio=0.2'], noise=None)
    b = emulate(gentle, noise=None)
    assert np.abs(_travel(b)[1]).max() < 0.5
    assert _relative(a.matrix(), b.matrix()) < 1e-9


def test_strut_friction_sticks_at_low_speed():
    """Friction locks the struts on a gentle road."""
    # A 2 Hz, 3 mm road: the strut forces stay near the friction level, so the struts stick.
    gentle = scenario_from_mapping({'name': 'gentle', 'speed': 10.0, 'duration': 6.0,
                                    'road': {'type': 'sine', 'amplitude': 0.003,
                                             'wavelength': 5.0}})
    free = emulate(gentle, noise=None)
    stuck = emulate(gentle, ['strut_friction:force=150'], noise=None)
    late = free.time > 2.0
    rate_free = _travel(free)[1][late]
    rate_stuck = _travel(stuck)[1][late]
    assert np.sqrt(np.mean(rate_stuck ** 2)) < 0.5 * np.sqrt(np.mean(rate_free ** 2))
    # Without a force the friction does nothing at all.
    none = emulate(gentle, ['strut_friction:force=0'], noise=None)
    assert _relative(none.matrix(), free.matrix()) < 1e-12


def test_bump_stop_acts_only_beyond_clearance(pitch, pitch_nominal):
    """A bump stop changes nothing until the travel reaches its clearance."""
    travel = _travel(pitch_nominal)[0]
    wide = emulate(pitch, [f'bump_stop:clearance={travel.max() + 0.002},'
                           f'rebound_clearance={-travel.min() + 0.002}'], noise=None)
    assert _relative(wide.matrix(), pitch_nominal.matrix()) < 1e-12
    clearance = 0.5 * travel.max()
    hit = emulate(pitch, [f'bump_stop:clearance={clearance}'], noise=None)
    diff = np.abs(hit.matrix() - pitch_nominal.matrix())[:, SPRUNG].max(axis=1)
    engaged = (travel > clearance).any(axis=1)
    first = int(np.argmax(engaged))
    assert diff[:first].max() < 1e-12
    assert (np.abs(hit.matrix()[:, SPRUNG] - 9.81).max()
            > 1.1 * np.abs(pitch_nominal.matrix()[:, SPRUNG] - 9.81).max())


def test_tire_liftoff_on_a_ledge_drop():
    """A unilateral tire never pulls the wheel down: it flies off a ledge."""
    scenario = scenario_from_mapping(LEDGE_DROP)
    flying = emulate(scenario, ['tire_liftoff'], noise=None)
    glued = emulate(scenario, noise=None)
    static = 0.5 * NOMINAL.mass * NOMINAL.gravity * np.array(
        [NOMINAL.l_r, NOMINAL.l_r, NOMINAL.l_f, NOMINAL.l_f]) / NOMINAL.wheelbase \
        + NOMINAL.unsprung_mass * NOMINAL.gravity

    def tire_load(trace):
        # Newton on each wheel: tire load = static + m_u zdd_u + suspension force on the body.
        travel, rate = _travel(trace)
        zdd_u = trace.matrix()[:, UNSPRUNG] - NOMINAL.gravity
        return static + NOMINAL.unsprung_mass * zdd_u + NOMINAL.ks * travel + NOMINAL.cs * rate

    assert tire_load(glued).min() < -1000.0          # the linear tire pulls the wheel down
    assert tire_load(flying).min() > -1.0             # the real one cannot
    hard = emulate(scenario, ['tire_liftoff:softness=0,min_force=50'], noise=None)
    assert tire_load(hard).min() > 49.0
    gap = flying.states[:, 3:7] - flying.road - static / NOMINAL.kt
    assert gap.max() > 0.005                          # the wheel leaves the road
    # Identical until the front wheels reach the ledge.
    before = flying.time < 0.99
    assert np.abs(flying.matrix()[before] - glued.matrix()[before]).max() < 1e-12
    # On the paper's bump the tires stay loaded: nothing changes.
    pitch = load_scenario('paper_pitch_test')
    assert _relative(emulate(pitch, ['tire_liftoff'], noise=None).matrix(),
                     emulate(pitch, noise=None).matrix()) < 1e-12


def test_tire_enveloping_filters_short_obstacles(pitch, pitch_nominal):
    """The tire's footprint softens a short bump and passes long waves."""
    wrapped = emulate(pitch, ['tire_enveloping'], noise=None)
    peak = np.abs(pitch_nominal.matrix()[:, UNSPRUNG] - 9.81).max()
    assert np.abs(wrapped.matrix()[:, UNSPRUNG] - 9.81).max() < 0.8 * peak
    # The recorded road stays the surveyed point profile.
    np.testing.assert_allclose(wrapped.road, pitch_nominal.road)
    # A long wave (10 m) passes almost unchanged, once past the kink where it starts.
    wave = load_scenario('sine')
    a = emulate(wave, ['tire_enveloping'], noise=None)
    b = emulate(wave, noise=None)
    late = b.time > 2.0
    assert _relative(a.matrix()[late], b.matrix()[late]) < 0.01


def test_tire_damping_damps_wheel_hop(pitch, pitch_nominal):
    """Carcass damping shortens the wheel-hop ringing."""
    damped = emulate(pitch, ['tire_damping:damping=600'], noise=None)
    decay = (pitch.events(NOMINAL.wheelbase)['rear_impact'] + 0.15 < pitch_nominal.time)
    wheel_nom = pitch_nominal.matrix()[decay][:, UNSPRUNG]
    wheel = damped.matrix()[decay][:, UNSPRUNG]
    assert np.std(wheel) < 0.9 * np.std(wheel_nom)
    # Rigid series spring, dashpot -> 0: the nominal tire.
    none = emulate(pitch, ['tire_damping:damping=0'], noise=None)
    assert _relative(none.matrix(), pitch_nominal.matrix()) < 1e-12


def test_anti_roll_bar_needs_a_roll_excitation(pitch, pitch_nominal):
    """An anti-roll bar does nothing on a symmetric bump, and acts on a one-sided one."""
    symmetric = emulate(pitch, ['anti_roll_bar'], noise=None)
    assert _relative(symmetric.matrix(), pitch_nominal.matrix()) < 1e-12
    left = load_scenario('left_bump')
    roll_nom = emulate(left, noise=None).channels['imu_wx']
    roll = emulate(left, ['anti_roll_bar:front=20000,rear=10000'], noise=None).channels['imu_wx']
    assert np.abs(roll - roll_nom).max() > 0.1 * np.abs(roll_nom).max()


def test_imu_offset_senses_angular_acceleration():
    """An IMU away from the CG adds alpha x r to its specific force."""
    left = load_scenario('left_bump')
    base = emulate(left, noise=None)
    moved = emulate(left, ['imu_offset:x=0.5,y=0.2,z=0.3'], noise=None)
    dt = base.dt
    alpha_x = np.gradient(base.channels['imu_wx'], dt)
    alpha_y = np.gradient(base.channels['imu_wy'], dt)
    # Small angles: delta a = alpha x r, r = (0.5, 0.2, 0.3).
    expect = {'imu_ax': 0.3 * alpha_y, 'imu_ay': -0.3 * alpha_x,
              'imu_az': 0.2 * alpha_x - 0.5 * alpha_y}
    for name, ref in expect.items():
        delta = moved.channels[name] - base.channels[name]
        assert np.abs(delta - ref).max() < 0.05 * np.abs(ref).max(), name
    for name in CHANNELS[3:]:
        np.testing.assert_array_equal(moved.channels[name], base.channels[name])


def test_sensor_lowpass_follows_a_bessel_filter():
    """The acquisition low-pass has the gain of an analog Bessel filter."""
    road = load_scenario('iso8608_c')
    base = emulate(road, noise=None)
    filtered = emulate(road, ['sensor_lowpass:cutoff=20,order=4'], noise=None)
    i = CHANNELS.index('unsprung_fl')
    fs = base.rate_hz
    f, pxy = scipy.signal.csd(base.matrix()[:, i], filtered.matrix()[:, i], fs, nperseg=2048)
    _, pxx = scipy.signal.welch(base.matrix()[:, i], fs, nperseg=2048)
    gain = np.abs(pxy / pxx)
    b, a = scipy.signal.bessel(4, 2 * np.pi * 20.0, analog=True, norm='mag')
    _, ref = scipy.signal.freqs(b, a, 2 * np.pi * f)
    for frequency in (2.0, 10.0, 20.0, 40.0):
        k = int(np.argmin(np.abs(f - frequency)))
        assert abs(gain[k] - abs(ref[k])) < 0.05 * max(abs(ref[k]), 0.05), frequency
    # Starting at rest: no ringing from the gravity offset.
    assert abs(filtered.channels['imu_az'][0] - base.channels['imu_az'][0]) < 1e-9


def test_sensor_delay_shifts_the_signals():
    """A delay moves the cross-correlation peak by the delay."""
    road = load_scenario('iso8608_c')
    base = emulate(road, noise=None)
    late = emulate(road, ['sensor_delay:delay=0.0052,imu_extra=0.003'], noise=None)
    for name, delay in (('sprung_rl', 0.0052), ('unsprung_fr', 0.0052), ('imu_wy', 0.0082)):
        i = CHANNELS.index(name)
        a = base.matrix()[:, i] - base.matrix()[:, i].mean()
        b = late.matrix()[:, i] - late.matrix()[:, i].mean()
        corr = scipy.signal.correlate(b, a, mode='full')
        lags = scipy.signal.correlation_lags(len(b), len(a), mode='full')
        k = int(np.argmax(corr))
        # Sub-sample peak by a parabola through the three points around the maximum.
        y0, y1, y2 = corr[k - 1], corr[k], corr[k + 1]
        peak = lags[k] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        assert abs(peak * base.dt - delay) < 0.3e-3, name
    assert late.channels['imu_az'][0] == base.channels['imu_az'][0]


def test_engine_mount_rigid_limit_and_resonance(pitch, pitch_nominal):
    """Stiff mounts give the rigid body; soft ones add a resonance near their frequency."""
    stiff = emulate(pitch, ['unlisted:engine_mount:frequency=100,damping_ratio=0.5'],
                    noise=None)
    assert _relative(stiff.matrix(), pitch_nominal.matrix()) < 0.02
    soft = emulate(pitch, ['unlisted:engine_mount'], noise=None)
    i = SPRUNG[0]
    diff = soft.matrix()[:, i] - pitch_nominal.matrix()[:, i]
    f, p = scipy.signal.periodogram(diff, pitch_nominal.rate_hz)
    peak = f[np.argmax(p)]
    assert 5.0 < peak < 13.0


def test_body_bending_rigid_limit(pitch, pitch_nominal):
    """A stiff body gives the rigid one; the default bending mode changes the corners."""
    stiff = emulate(pitch, ['unlisted:body_bending:frequency=200,damping_ratio=0.5'],
                    noise=None)
    bent = emulate(pitch, ['unlisted:body_bending'], noise=None)
    error_stiff = np.abs(stiff.matrix() - pitch_nominal.matrix())[:, SPRUNG].max()
    error_bent = np.abs(bent.matrix() - pitch_nominal.matrix())[:, SPRUNG].max()
    assert error_stiff < 0.1 * error_bent


def test_noise_is_seeded_and_realistic(pitch, pitch_nominal):
    """Noise is reproducible by seed and of the documented level."""
    a = emulate(pitch, seed=1)
    b = emulate(pitch, seed=1)
    c = emulate(pitch, seed=2)
    np.testing.assert_array_equal(a.matrix(), b.matrix())
    assert not np.allclose(a.matrix(), c.matrix())
    residual = a.matrix() - pitch_nominal.matrix()
    accel = [CHANNELS.index(n) for n in CHANNELS if not n.startswith('imu_w')]
    std = residual[:, accel].std(axis=0)
    assert np.all(np.abs(std - DEFAULT_NOISE.accel_std) < 0.2 * DEFAULT_NOISE.accel_std)


def test_effects_do_not_leak_into_the_trace(pitch):
    """The trace metadata says nothing about the effects."""
    trace = emulate(pitch, ['strut_friction', 'parameter:iyy=4000'])
    text = json.dumps(trace.meta, default=str)
    assert 'friction' not in text and 'iyy' not in text and 'effect' not in text
    assert set(trace.channels) == set(CHANNELS)


def test_labels_describe_what_is_hidden(pitch):
    """Labels give the effects, their parameters and the expected verdict."""
    effects = ['tire_damping:damping=300', 'unlisted:engine_mount', 'parameter:iyy:scale=1.1']
    info = labels(effects, pitch, 7)
    json.dumps(info)
    assert info['expected_verdict'] == ['tire_damping', 'parameter:iyy', 'unexplained']
    assert info['effects'][0]['params']['damping'] == 300.0
    assert info['vehicle']['true']['iyy'] == pytest.approx(3630.0)
    assert labels([], pitch, 0)['expected_verdict'] == []
    sizes = labels(['anti_roll_bar', 'tire_damping'], pitch, 0, measure=True)
    assert sizes['effects'][0]['visibility'] == 0.0      # symmetric bump: no roll
    assert sizes['effects'][1]['visibility'] > 3.0
    assert sizes['effects'][1]['visibility'] == pytest.approx(visibility(['tire_damping'], pitch))
    assert max(sizes['effect_to_noise'].values()) > 3.0


def test_cli_round_trip(tmp_path):
    """The CLI writes a recording without trace of the effects and labels beside it."""
    out = tmp_path / 'rec'
    code = cli.main(['emulate', 'paper_pitch_test', '--effect', 'strut_friction:force=180',
                     '--effect', 'parameter:iyy=3800', '--out', str(out), '--seed', '3'])
    assert code == 0
    info = json.loads((tmp_path / 'rec.labels.json').read_text())
    assert info['expected_verdict'] == ['strut_friction', 'parameter:iyy']
    assert info['seed'] == 3 and info['effect_to_noise']['sprung_fl'] > 0
    recorded = read_recording(out)
    again = emulate(load_scenario('paper_pitch_test'),
                    [parse_effect('strut_friction:force=180'), 'parameter:iyy=3800'], seed=3)
    np.testing.assert_allclose(recorded.matrix(), again.matrix(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(recorded.road, again.road, atol=1e-12)
    # The recording itself carries no trace of the effects.
    for path in out.rglob('*'):
        data = path.read_bytes()
        for word in (b'friction', b'strut_', b'parameter', b'effect'):
            assert word not in data, (path.name, word)


def test_cli_labels_path_and_yaml_scenario(tmp_path):
    """The CLI reads a YAML scenario and writes labels where told."""
    scenario = tmp_path / 'drop.yaml'
    scenario.write_text(json.dumps(LEDGE_DROP))   # JSON is YAML
    labels_path = tmp_path / 'hidden' / 'x.json'
    code = cli.main(['emulate', str(scenario), '--effect', 'tire_liftoff', '--no-noise',
                     '--out', str(tmp_path / 'new' / 'drop'), '--labels', str(labels_path),
                     '--rate', '500', '--start-ns', '1765600000123456789', '--continuous-road'])
    assert code == 0
    assert json.loads(labels_path.read_text())['scenario'] == 'ledge_drop'
    recorded = read_recording(tmp_path / 'new' / 'drop')
    assert recorded.rate_hz == pytest.approx(500.0)
    assert recorded.start_ns == 1765600000123456789


@pytest.mark.parametrize('argv, words', [
    (['--effect', 'flux_capacitor'], 'flux_capacitor'),
    (['--effect', 'bump_stop:clearance=-1'], 'clearance'),
    (['--effect', 'bump_stop', '--labels', 'INSIDE'], 'inside'),
    (['--effect', 'bump_stop', '--seed', '-1'], 'seed'),
])
def test_cli_errors_exit_2_with_one_line(tmp_path, capsys, argv, words):
    """Bad effects and a labels file inside the recording end with exit 2 and one line."""
    out = tmp_path / 'rec'
    argv = [str(out / 'l.json') if a == 'INSIDE' else a for a in argv]
    code = cli.main(['emulate', 'paper_pitch_test', '--out', str(out)] + argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and words in err
    assert not out.exists()


def test_cli_refuses_to_overwrite(tmp_path, capsys):
    """An existing recording is kept and the command says why it stopped."""
    out = tmp_path / 'rec'
    out.mkdir()
    code = cli.main(['emulate', 'step', '--out', str(out)])
    assert code == 2 and 'already exists' in capsys.readouterr().err
    assert list(out.iterdir()) == []


@pytest.mark.parametrize('scenario', ['paper_pitch_test', 'ledge_drop'])
def test_integration_has_converged(monkeypatch, scenario):
    """Every effect together gives the same recording at four times the internal rate."""
    from ride7dof_ros.emulator import testvehicle

    scenario = (scenario_from_mapping(LEDGE_DROP) if scenario == 'ledge_drop'
                else load_scenario(scenario))
    coarse = emulate(scenario, list(EFFECTS), noise=None)
    monkeypatch.setattr(testvehicle, 'INTERNAL_RATE_HZ', 4 * testvehicle.INTERNAL_RATE_HZ)
    fine = emulate(scenario, list(EFFECTS), noise=None)
    assert _relative(coarse.matrix(), fine.matrix()) < 5e-3


# Layouts, tire damping, rig and actuator effects (issue 9).

G = 9.81
#: The quarter-car rig of issue 9 (config/rig_quarter.yaml).
RIG = VehicleParams.from_mapping({'layout': 'quarter', 'mass': 2.45, 'mu': 1.0, 'ks': 900.0,
                                  'cs': 7.5, 'kt': 1250.0, 'ct': 5.0})
VEHICLES = {
    'full': VehicleParams(ct_front=150.0, ct_rear=90.0, l_f=1.2, ks_rear=21000.0),
    'half_pitch': VehicleParams.from_mapping({
        'layout': 'half_pitch', 'mass': 700.0, 'iyy': 1500.0, 'l_f': 1.1, 'wheelbase': 2.7,
        'mu_front': 45.0, 'mu_rear': 55.0, 'ks_front': 20000.0, 'ks_rear': 16000.0,
        'cs_front': 2800.0, 'cs_rear': 3300.0, 'kt_front': 200000.0, 'kt_rear': 180000.0,
        'ct_front': 120.0, 'ct_rear': 90.0}),
    'half_roll': VehicleParams.nominal('half_roll').with_changes(ct=200.0, track=1.6),
    'quarter': RIG,
}
ROOT = Path(__file__).resolve().parents[1]


def _scenario(params, road, name='test'):
    """Return a short test on ``road`` with a force pulse at the layout's first corner."""
    force = 0.2 * params.mass * G
    return scenario_from_mapping({
        'name': name, 'speed': 5.0, 'duration': 1.5, 'road': road,
        'actuator': [{'corner': params.corners[0], 'start': 0.3, 'duration': 0.4,
                      'force': force}]})


LEFT_BUMP = {'type': 'bump', 'height': 0.03, 'length': 0.5, 'ramp': 0.05, 'start': 1.0,
             'tracks': 'left'}
RAISED = {'type': 'step', 'height': 0.02, 'start': -1.0}


@pytest.mark.parametrize('road', [LEFT_BUMP, RAISED], ids=['left_bump', 'raised'])
@pytest.mark.parametrize('layout', LAYOUT_NAMES)
def test_every_layout_matches_the_linear_model(layout, road):
    """Without effects and noise the emulator is the core model of the layout, every channel."""
    params = VEHICLES[layout]
    scenario = _scenario(params, road)
    channels = layout_channels(layout)
    ref = simulate(scenario, params, layout=SensorLayout(channels=channels))
    got = emulate(scenario, params=params, noise=None, channels=channels)
    assert got.layout == layout and got.channel_names == channels
    assert _relative(got.matrix(), ref.matrix()) < 1e-6
    disp = [name for name in channels if channel_kind(name) == 'displacement']
    assert np.abs(got.matrix(disp) - ref.matrix(disp)).max() < 1e-9
    assert np.abs(got.matrix(disp)).max() > 1e-3       # the displacements did move
    np.testing.assert_allclose(got.states, ref.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.road, ref.road, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.forces, ref.forces, rtol=0, atol=0)
    np.testing.assert_allclose(got.orientation, ref.orientation, rtol=0, atol=1e-9)
    # By default the layout's default channels (the accelerometers, and the gyro if it turns).
    assert emulate(scenario, params=params, noise=None).channel_names == \
        default_channels(layout)


def test_channels_are_checked_against_the_layout():
    """A channel the layout does not carry is refused, naming it."""
    scenario = _scenario(RIG, LEFT_BUMP)
    with pytest.raises(ParameterError, match='sprung_fl'):
        emulate(scenario, params=RIG, channels=['sprung_fl'])
    with pytest.raises(ParameterError, match='params'):
        emulate(scenario, params={'layout': 'quarter'})


@pytest.mark.parametrize('layout', ['full', 'quarter'])
def test_noise_and_bias_are_the_cores(layout):
    """Noise and bias on any channel set are those of core.sensors' generator for the seed."""
    params = VEHICLES[layout]
    scenario = _scenario(params, LEFT_BUMP)
    names = ('imu_az', 'sprung_fl', 'disp_sprung_rr', 'travel_fl') if layout == 'full' \
        else ('unsprung_q', 'disp_sprung_q', 'disp_unsprung_q')
    noise = SensorNoise(accel_std=0.05, gyro_std=0.002, accel_bias_std=0.02,
                        gyro_bias_std=0.001, disp_std=1e-4, disp_bias_std=2e-4)
    exact = emulate(scenario, params=params, noise=None, channels=names)
    noisy = emulate(scenario, params=params, noise=noise, seed=11, channels=names)
    expect = SensorNoise(**{**noise.__dict__, 'seed': 11}).generator(names).sample(
        len(exact.time))
    np.testing.assert_allclose(noisy.matrix() - exact.matrix(), expect, rtol=0, atol=1e-12)
    # Displacements get their own (metre-sized) noise, accelerometers theirs.
    std = (noisy.matrix() - exact.matrix()).std(axis=0)
    for name, value in zip(names, std):
        level = noise.disp_std if channel_kind(name) == 'displacement' else noise.accel_std
        assert abs(value - level) < 0.2 * level, name
    # The full car's 14 channels draw what they always drew (one generator, seed 0).
    if layout == 'full':
        plain = emulate(scenario, params=params, seed=3)
        base = emulate(scenario, params=params, noise=None)
        draw = SensorNoise(accel_std=0.05, gyro_std=0.002, accel_bias_std=0.02,
                           gyro_bias_std=0.001, seed=3).generator(CHANNELS).sample(
                               len(base.time))
        np.testing.assert_allclose(plain.matrix() - base.matrix(), draw, rtol=0, atol=1e-12)


def test_parameter_targets_per_layout():
    """Tire damping is a target; a reduced layout takes only its own parameters."""
    assert {'ct', 'ct_front', 'ct_rear'} <= set(PARAMETER_TARGETS)
    assert parameter_targets('quarter') == ('mass', 'mu', 'ks', 'cs', 'kt', 'ct')
    assert 'iyy' in parameter_targets('half_pitch') and 'ixx' not in parameter_targets(
        'half_pitch')
    assert parameter_targets('full') == PARAMETER_TARGETS
    scenario = _scenario(RIG, LEFT_BUMP)
    for text, word in (('parameter:iyy=3', 'iyy'), ('parameter:ks_front=900', 'ks_front')):
        with pytest.raises(ParameterError, match=word):
            emulate(scenario, [text], params=RIG)


@pytest.mark.parametrize('layout', LAYOUT_NAMES)
def test_tire_damping_parameter(layout):
    """``parameter:ct`` is the core model with that tire damping, and it damps."""
    params = VehicleParams.nominal(layout) if layout != 'quarter' else RIG.with_changes(ct=0.0)
    value = 400.0 if layout != 'quarter' else 8.0
    scenario = _scenario(params, LEFT_BUMP)
    channels = layout_channels(layout)
    got = emulate(scenario, [f'parameter:ct={value}'], params=params, noise=None,
                  channels=channels)
    ref = simulate(scenario, params.with_changes(ct=value),
                   layout=SensorLayout(channels=channels))
    assert _relative(got.matrix(), ref.matrix()) < 1e-6
    undamped = emulate(scenario, params=params, noise=None, channels=channels)
    assert _relative(got.matrix(), undamped.matrix()) > 1e-3
    scaled = emulate(scenario, ['parameter:ct_front:scale=2.0'], params=VEHICLES['full'],
                     noise=None) if layout == 'full' else None
    if scaled is not None:
        ref = simulate(scenario, VEHICLES['full'].with_changes(ct_front=300.0))
        assert _relative(scaled.matrix(), ref.matrix()) < 1e-6


#: Nonlinear effects that act alike at every corner (front and rear values equal).
SYMMETRIC_EFFECTS = ['damper_asymmetry:rebound=1.5,compression=0.7,rear_rebound=1.5,'
                     'rear_compression=0.7', 'strut_friction:force=40', 'bump_stop:clearance=0.01',
                     'tire_damping', 'guide_friction:body=30,wheel=10',
                     'actuator_gain:gain=-0.7', 'actuator_lag:tau=0.02,delay=0.0033',
                     'unlisted:body_bending:modal_mass=BENDING',
                     'unlisted:engine_mount:mass=ENGINE,x=XE', 'anti_roll_bar:BARS']


@pytest.mark.parametrize('layout', ['half_pitch', 'half_roll', 'quarter'])
def test_reduced_layout_is_its_full_car_with_effects(layout):
    """With nonlinear effects a reduced car still moves as its full car driven alike."""
    params = VehicleParams.nominal(layout)
    full = params.full_car()
    copies = params.layout_spec.copies
    # The force goes to every member corner of the full car; the road is the same under
    # both tracks (paper bump) and, without pitch, under all four wheels (flat).
    road = {'type': 'bump', 'height': 0.05, 'length': 0.4, 'ramp': 0.02, 'start': 1.0}
    if layout != 'half_pitch':
        road = {'type': 'flat'}
    pulses = {c: [m for m in members] for c, members in zip(params.corners,
                                                            params.layout_spec.members)}

    def scenario(corners):
        return scenario_from_mapping({
            'name': 'sym', 'speed': 5.0, 'duration': 1.2, 'road': road,
            'actuator': [{'corner': c, 'start': 0.1, 'duration': 0.3, 'force': 3000.0}
                         for c in corners]})

    # An engine ahead of the CG where the car pitches; above it otherwise (the reduced car
    # puts it there itself).
    xe = '0.5' if layout == 'half_pitch' else '0'
    # A half-roll car's wheel has the mean of the front and rear bar rates.
    bars = 'front=9000,rear=9000' if layout == 'half_roll' else 'front=12000,rear=6000'
    small = [e.replace('BENDING', '60').replace('ENGINE', '30').replace('XE', '0.5')
             .replace('BARS', 'front=12000,rear=6000') for e in SYMMETRIC_EFFECTS]
    # What the layout's car carries in total, its full car carries copies times.
    big = [e.replace('BENDING', str(60 * copies)).replace('body=30', f'body={30 * copies}')
           .replace('ENGINE', str(30 * copies)).replace('XE', xe).replace('BARS', bars)
           for e in SYMMETRIC_EFFECTS]
    reduced = emulate(scenario(params.corners[:1]), small, params=params, noise=None,
                      channels=layout_channels(layout))
    driven = emulate(scenario(pulses[params.corners[0]]), big, params=full, noise=None,
                     channels=layout_channels('full'))
    rep = params.layout_spec.representatives
    for j, c in enumerate(params.corners):
        for kind in ('sprung', 'unsprung', 'disp_sprung', 'disp_unsprung', 'travel'):
            np.testing.assert_allclose(reduced.channels[f'{kind}_{c}'],
                                       driven.channels[f'{kind}_{"fl fr rl rr".split()[rep[j]]}'],
                                       rtol=0, atol=1e-9, err_msg=f'{kind}_{c}')
    for name in ('imu_ax', 'imu_ay', 'imu_az', 'imu_wx', 'imu_wy'):
        np.testing.assert_allclose(reduced.channels[name], driven.channels[name], rtol=0,
                                   atol=1e-9, err_msg=name)
    # The full car did not roll or pitch at all where the layout does not.
    body = params.layout_spec.body
    assert ('phi' in body) == (np.abs(driven.channels['imu_wx']).max() > 0.0)
    assert ('theta' in body) == (np.abs(driven.channels['imu_wy']).max() > 0.0)
    # The effects did act.
    plain = emulate(scenario(params.corners[:1]), params=params, noise=None,
                    channels=layout_channels(layout))
    assert _relative(reduced.matrix(), plain.matrix()) > 0.05


def _rig_pulse(start=0.2, force=5.0, duration=2.0):
    return scenario_from_mapping({'name': 'rig', 'speed': 0.0, 'duration': duration,
                                  'road': {'type': 'flat'},
                                  'actuator': [{'corner': 'q', 'start': start,
                                                'duration': 0.5, 'force': force}]})


def _delivered(trace, params=RIG, effects=()):
    """Return the actuator force and the guide forces that Newton's law needs, rig states."""
    zb, zu, dzb, dzu = trace.states.T
    zdd_b = trace.channels['sprung_q'] - G
    zdd_u = trace.channels['unsprung_q'] - G
    spring = params.ks[0] * (zu - zb) + params.cs[0] * (dzu - dzb)
    tire = params.kt[0] * (trace.road[:, 0] - zu)    # a flat road: no road rate
    on_body = params.mass * zdd_b - spring            # = u + body guide force
    on_wheel = params.unsprung_mass[0] * zdd_u - tire + spring   # = -u + ct... + wheel guide
    return on_body, on_wheel, dzb, dzu


def test_actuator_gain_scales_the_delivered_force():
    """The plant feels gain times the command; the recorded command is unchanged."""
    scenario = _rig_pulse()
    got = emulate(scenario, ['actuator_gain:gain=-0.6'], params=RIG.with_changes(ct=0.0),
                  noise=None)
    on_body, on_wheel, _, dzu = _delivered(got, RIG.with_changes(ct=0.0))
    command = got.forces[:, 0]
    np.testing.assert_allclose(on_body, -0.6 * command, rtol=0, atol=1e-9)
    np.testing.assert_allclose(on_wheel, 0.6 * command, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(got.forces, emulate(scenario, params=RIG, noise=None).forces)


@pytest.mark.parametrize('effect', ['actuator_gain:gain=-1', 'actuator_lag:tau=0.05,delay=0.01'])
def test_actuator_effects_do_nothing_without_forces(effect):
    """Without an actuator force an actuator effect changes nothing at all."""
    pitch = load_scenario('paper_pitch_test')
    a = emulate(pitch, [effect], noise=None, channels=layout_channels('full'))
    b = emulate(pitch, noise=None, channels=layout_channels('full'))
    np.testing.assert_array_equal(a.matrix(), b.matrix())


def test_actuator_delay_shifts_the_force():
    """A pure delay of a whole number of samples is the command pulse moved by it."""
    params = RIG.with_changes(ct=0.0)
    got = emulate(_rig_pulse(start=0.2), ['actuator_lag:tau=0,delay=0.014'], params=params,
                  noise=None, channels=layout_channels('quarter'))
    moved = emulate(_rig_pulse(start=0.214), params=params, noise=None,
                    channels=layout_channels('quarter'))
    np.testing.assert_allclose(got.states, moved.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.matrix(), moved.matrix(), rtol=0, atol=1e-9)
    # A delay between samples: the delivered force switches between them (here half way).
    half = emulate(_rig_pulse(start=0.2), ['actuator_lag:tau=0,delay=0.0015'], params=params,
                   noise=None)
    on_body = _delivered(half, params)[0]
    t = half.time
    assert np.abs(on_body[(t > 0.19) & (t < 0.2015)]).max() < 1e-9
    np.testing.assert_allclose(on_body[(t > 0.2025) & (t < 0.7)], 5.0, atol=1e-9)


def test_actuator_lag_is_first_order():
    """The delivered force rises and falls as ``1 - exp(-t / tau)`` after the delay."""
    params = RIG.with_changes(ct=0.0)
    tau, delay, start, force = 0.03, 0.004, 0.2, 5.0
    got = emulate(_rig_pulse(start=start, force=force), [f'actuator_lag:tau={tau},'
                                                         f'delay={delay}'],
                  params=params, noise=None)
    on_body = _delivered(got, params)[0]
    t = got.time - start - delay
    expect = np.where(t > 0, force * (1 - np.exp(-np.maximum(t, 0) / tau)), 0.0)
    off = t > 0.5
    expect[off] = force * (1 - np.exp(-0.5 / tau)) * np.exp(-(t[off] - 0.5) / tau)
    np.testing.assert_allclose(on_body, expect, rtol=0, atol=1e-6 * force)


def test_guide_friction_acts_on_absolute_velocity():
    """Coulomb friction of the plates against the frame, on their own velocities only."""
    params = RIG.with_changes(ct=0.0)
    body, wheel, width = 0.4, 0.3, 0.002
    got = emulate(_rig_pulse(), [f'guide_friction:body={body},wheel={wheel},width={width}'],
                  params=params, noise=None)
    on_body, on_wheel, dzb, dzu = _delivered(got, params)
    command = got.forces[:, 0]
    np.testing.assert_allclose(on_body, command - body * np.tanh(dzb / width),
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(on_wheel, -command - wheel * np.tanh(dzu / width),
                               rtol=0, atol=1e-9)
    # It damps the free response after the pulse, and at rest it does nothing.
    free = emulate(_rig_pulse(), params=params, noise=None)
    late = got.time > 1.0
    assert np.abs(got.states[late, 0]).max() < 0.8 * np.abs(free.states[late, 0]).max()
    still = emulate(_rig_pulse(force=0.0), ['guide_friction'], params=params, noise=None)
    assert np.abs(still.states).max() == 0.0
    # No friction force: exactly the plain rig.
    none = emulate(_rig_pulse(), ['guide_friction:body=0,wheel=0'], params=params, noise=None)
    np.testing.assert_array_equal(none.matrix(), free.matrix())
    # Too narrow a smoothing for heavy friction is refused, not integrated badly.
    with pytest.raises(ParameterError, match='too stiff'):
        emulate(_rig_pulse(), ['guide_friction:body=5000,width=1e-5'], params=params)


def test_sensor_drift_moves_only_the_displacement_channels():
    """Offset and drift add to every displacement channel, to nothing else."""
    scenario = _scenario(VEHICLES['full'], LEFT_BUMP)
    channels = layout_channels('full')
    base = emulate(scenario, params=VEHICLES['full'], noise=None, channels=channels)
    drift = emulate(scenario, ['sensor_drift:offset=-0.003,rate=0.0005'],
                    params=VEHICLES['full'], noise=None, channels=channels)
    for name in channels:
        if channel_kind(name) == 'displacement':
            np.testing.assert_allclose(drift.channels[name],
                                       base.channels[name] - 0.003 + 0.0005 * base.time,
                                       rtol=0, atol=1e-12, err_msg=name)
        else:
            np.testing.assert_array_equal(drift.channels[name], base.channels[name])
    np.testing.assert_array_equal(drift.states, base.states)
    # Without displacement channels there is nothing to drift.
    plain = emulate(scenario, ['sensor_drift'], params=VEHICLES['full'], noise=None)
    np.testing.assert_array_equal(plain.matrix(),
                                  emulate(scenario, params=VEHICLES['full'],
                                          noise=None).matrix())


def test_new_effects_are_in_the_catalogue_with_ranges():
    """The rig and actuator effects of INTERFACE.md have forms and physical ranges."""
    for name in ('actuator_gain', 'actuator_lag', 'guide_friction', 'sensor_drift'):
        form = EFFECTS[name]
        assert form.expected == name
        for spec in form.params.values():
            assert spec.low <= spec.default <= spec.high
    assert EFFECTS['actuator_gain'].params['gain'].low < 0      # a flipped sign is possible
    with pytest.raises(ParameterError, match='tau'):
        emulate(_rig_pulse(), ['actuator_lag:tau=-1'], params=RIG)


def test_rig_yaml_and_cli_end_to_end(tmp_path):
    """``ride7dof emulate --vehicle config/rig_quarter.yaml`` writes a quarter-car recording."""
    rig = VehicleParams.from_yaml(ROOT / 'config' / 'rig_quarter.yaml')
    assert rig == RIG
    out = tmp_path / 'rig'
    code = cli.main(['emulate', 'step', '--vehicle', str(ROOT / 'config' / 'rig_quarter.yaml'),
                     '--effect', 'guide_friction', '--effect', 'sensor_drift', '--out', str(out),
                     '--rate', '500', '--channels',
                     'sprung_q,unsprung_q,disp_sprung_q,disp_unsprung_q,travel_q'])
    assert code == 0
    recorded = read_recording(out)
    assert recorded.layout == 'quarter' and recorded.road.shape[1] == 1
    again = emulate(load_scenario('step'), ['guide_friction', 'sensor_drift'], params=rig,
                    rate_hz=500.0, channels=('sprung_q', 'unsprung_q', 'disp_sprung_q',
                                             'disp_unsprung_q', 'travel_q'))
    assert set(recorded.channels) == set(again.channels)
    for name in again.channels:
        np.testing.assert_allclose(recorded.channels[name], again.channels[name], rtol=0,
                                   atol=1e-9, err_msg=name)


def test_a_light_rig_at_rest_stays_at_rest():
    """Every listed effect at once: a rig with no input starts and stays at its rest state."""
    # (But for the sensor drift, which moves the displacement readings by design.)
    # The smoothed lift-off's softplus is not negligible on a 34 N static tire load: the rest
    # state moves off zero by a few micrometres, and the emulator must start there.
    flat = scenario_from_mapping({'name': 'rest', 'speed': 0.0, 'duration': 1.0,
                                  'road': {'type': 'flat'}})
    listed = [name for name in EFFECTS if not name.startswith('unlisted:')
              and name != 'sensor_drift']
    trace = emulate(flat, listed, params=RIG, noise=None, rate_hz=500.0,
                    channels=layout_channels('quarter'))
    assert np.abs(trace.matrix() - trace.matrix()[0]).max() < 1e-9
    assert np.abs(trace.states - trace.states[0]).max() < 1e-12
    assert 0.0 < trace.states[0, 0] < 1e-5
