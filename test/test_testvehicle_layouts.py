"""
The test vehicle in every layout, its tire damping, and the rig and actuator effects.

Without effects the emulator (its own nonlinear equations, RK4) must equal the exact linear core
model of the same layout, for every channel a layout carries; a reduced layout must move as its
full car driven alike at every member corner, with the effects as well; each rig and actuator
effect must change what its law says, checked against Newton's law on the recorded states, and
nothing else.
"""

from __future__ import annotations

import numpy as np
import pytest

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
from ride7dof_ros.emulator import EFFECTS, PARAMETER_TARGETS, emulate
from ride7dof_ros.emulator.effects import parameter_targets
from ride7dof_ros.errors import ParameterError
from ride7dof_ros.io.recording import read_recording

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
ROOT = __import__('pathlib').Path(__file__).resolve().parents[1]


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


def _relative(a, b):
    """Largest deviation per channel relative to the reference's own excursion."""
    span = np.abs(b - b[0]).max(axis=0)
    keep = span > 1e-6
    return (np.abs(a - b).max(axis=0)[keep] / span[keep]).max()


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
                     'unlisted:body_bending:modal_mass=BENDING']


@pytest.mark.parametrize('layout', ['half_pitch', 'quarter'])
def test_reduced_layout_is_its_full_car_with_effects(layout):
    """With nonlinear effects a reduced car still moves as its full car driven alike."""
    params = VehicleParams.nominal(layout)
    full = params.full_car()
    copies = params.layout_spec.copies
    # The force goes to every member corner of the full car; the road is the same under
    # both tracks (paper bump) and, for the quarter car, under all four wheels (flat).
    road = {'type': 'bump', 'height': 0.05, 'length': 0.4, 'ramp': 0.02, 'start': 1.0}
    if layout == 'quarter':
        road = {'type': 'flat'}
    pulses = {c: [m for m in members] for c, members in zip(params.corners,
                                                            params.layout_spec.members)}

    def scenario(corners):
        return scenario_from_mapping({
            'name': 'sym', 'speed': 5.0, 'duration': 1.2, 'road': road,
            'actuator': [{'corner': c, 'start': 0.1, 'duration': 0.3, 'force': 3000.0}
                         for c in corners]})

    small = [e.replace('BENDING', '60') for e in SYMMETRIC_EFFECTS]
    # What the layout's car carries in total, its full car carries copies times.
    big = [e.replace('BENDING', str(60 * copies)).replace('body=30', f'body={30 * copies}')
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
    for name in ('imu_ax', 'imu_az', 'imu_wy'):
        np.testing.assert_allclose(reduced.channels.get(name, driven.channels[name]),
                                   driven.channels[name], rtol=0, atol=1e-9)
    # The full car did not roll (and, for the quarter car, did not pitch) at all.
    assert np.abs(driven.channels['imu_wx']).max() == 0.0
    if layout == 'quarter':
        assert np.abs(driven.channels['imu_wy']).max() == 0.0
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
