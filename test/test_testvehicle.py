"""Tests of the test-vehicle emulator: nominal agreement, every effect's action, labels, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.signal

from ride7dof_ros import cli
from ride7dof_ros.core.scenario import load_scenario, scenario_from_mapping
from ride7dof_ros.core.sensors import CHANNELS
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator import (
    DEFAULT_NOISE,
    EFFECTS,
    LEDGE_DROP,
    Effect,
    emulate,
    labels,
    parse_effect,
    visibility,
)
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
