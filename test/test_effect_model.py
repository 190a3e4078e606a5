# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The model with effects of ``core/`` (:mod:`ride7dof_ros.core.plant`): batch and stepper agree.

The per-sample :class:`~ride7dof_ros.core.plant.EffectStepper` gives the batch
:func:`~ride7dof_ros.core.plant.simulate`'s states and readings to round-off for every effect
the diagnosis fits (each at its candidate's ``strong`` value, and variants), on a bump with
actuator force pulses; a reduced layout with displacement channels too. The effects of a model
file map onto the same model as the diagnosis' candidates build (:func:`from_effects` against
``Candidate.build``), and a model that cannot run causally is refused in one line.
"""

from __future__ import annotations

import numpy as np
import pytest

from ride7dof_ros.core import plant
from ride7dof_ros.core.effects import PlantConfig, from_effects, realtime_problem
from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import SensorLayout, layout_channels
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis.candidates import catalogue
from ride7dof_ros.errors import ParameterError

RATE = 500.0


def _inputs(layout: str = 'full', duration: float = 1.4):
    """Return road, force commands and speed: a one-track bump and two force pulses."""
    params = VehicleParams.nominal(layout)
    scenario = load_scenario('left_bump')
    n = int(duration * RATE) + 1
    time = np.arange(n) / RATE
    road = scenario.wheel_heights(time, params.wheelbase, layout)
    forces = np.zeros_like(road)
    forces[(time > 0.3) & (time < 0.6), 0] = 800.0
    forces[(time > 0.9) & (time < 1.1), -1] = -500.0
    return params, road, forces, np.full(n, scenario.speed)


def _stepped(config, road, forces, layout=None, channels=None):
    """Return the stepper's outputs and states at every sample."""
    sensors = SensorLayout(channels=channels) if layout is None else layout
    stepper = plant.EffectStepper(config, RATE, sensors, road[0], forces[0])
    outs, states = [stepper.outputs().copy()], [stepper.x[:14].copy()]
    for k in range(1, len(road)):
        stepper.step(road[k], forces[k])
        outs.append(stepper.outputs().copy())
        states.append(stepper.x[:14].copy())
    return np.array(outs), np.array(states), stepper


def _assert_close(a, b, what):
    scale = np.maximum(np.max(np.abs(b), axis=0), 1e-12)
    err = float(np.max(np.abs(a - b) / scale))
    assert err < 1e-9, f'{what}: relative difference {err:.3g}'


def _configs(params):
    base = PlantConfig(params=params)
    # Lift-off is tested on a road that unloads the tires (below); enveloping is refused.
    out = {name: cand.build(base, cand.strong) for name, cand in catalogue(params, None).items()
           if name not in ('tire_enveloping', 'tire_liftoff')}
    out.update({
        'bessel4': base.replace(lowpass=(25.0, 4.0, 'bessel')),
        'maxwell_tire': base.replace(tire_damping=400.0, tire_relaxation=2e5),
        'plain_tire': base.replace(tire_damping=400.0),
        'asym_per_axle': base.replace(damper_asym=(0.6, 1.7, 0.8, 2.2)),
        'lag_with_delay': base.replace(actuator_lag=(0.01, 0.0053), actuator_gain=-1.4),
        'delay_fraction': base.replace(delay=0.0047),
        'friction_stop_tire_lowpass': base.replace(
            friction=(150.0, 1e-3), bump_stop=(0.01, 2e4, 2.0), tire_damping=300.0,
            lowpass=(40.0, 2.0, 'butterworth')),
        'together': base.replace(
            friction=(150.0, 1e-3), bump_stop=(0.005, 2e4, 2.0), tire_damping=300.0,
            tire_relaxation=3e5, lowpass=(40.0, 3.0, 'butterworth'), damper_asym=(0.7, 1.5),
            digressive=(0.1, 0.4), liftoff=True, imu_position=(0.2, -0.1, 0.3), delay=0.004,
            actuator_gain=0.8, actuator_lag=(0.01, 0.003), guide_friction=(20.0, 5.0, 1e-4),
            drift=1e-4),
    })
    if params.layout == 'full':
        out['bar_with_play'] = base.replace(arb=(2e4, 1e4), arb_play=0.002)
    return out


def test_stepper_gives_the_batch_samples_for_all_effects_together():
    """Every causal effect at once: the stepper's states and readings are the batch's."""
    params, road, forces, speed = _inputs()
    config = _configs(params)['together'].replace(arb=(2e4, 1e4), arb_play=0.002)
    for channels in (None, layout_channels('full')):
        batch, states = plant.simulate(config, 1.0 / RATE, road, forces, speed,
                                       return_states=True, channels=channels)
        outs, stepped, _ = _stepped(config, road, forces, channels=channels)
        _assert_close(stepped, states, 'states')
        _assert_close(outs, batch, 'readings')


@pytest.mark.slow
def test_stepper_gives_the_batch_samples_for_every_effect():
    """Every effect alone and together: the stepper's states and readings are the batch's."""
    params, road, forces, speed = _inputs()
    every = layout_channels('full')  # the displacement channels too (drift)
    nominal = plant.simulate(PlantConfig(params=params), 1.0 / RATE, road, forces,
                             channels=every)
    configs = _configs(params)
    for name, config in configs.items():
        batch, states = plant.simulate(config, 1.0 / RATE, road, forces, speed,
                                       return_states=True, channels=every)
        outs, stepped, _ = _stepped(config, road, forces, channels=every)
        _assert_close(stepped, states, f'{name} states')
        _assert_close(outs, batch, f'{name} readings')
        # The effect is there: it moves the readings away from the nominal model's.
        assert np.max(np.abs(batch - nominal)) > 1e-6, name
    # The default channels (the compiled kinematics of a real-time loop).
    for name in ('together', 'friction_stop_tire_lowpass'):
        batch = plant.simulate(configs[name], 1.0 / RATE, road, forces, speed)
        _assert_close(_stepped(configs[name], road, forces)[0], batch, f'{name} default')


def test_liftoff_states_agree_readings_causal():
    """
    Lift-off: the batch's samples; with a damped tire the readings use the past step's rate.

    The stepper's states are the batch's either way; with tire damping the lift-off check of
    the readings at a sample takes the road rate of the step that ended there, the batch's the
    one that starts there (which a real-time loop does not know yet).
    """
    params, road, forces, speed = _inputs()
    road = road * 4.0  # a 20 cm bump: a stiff tire leaves the road
    stiff = params.with_changes(kt=2.3e5)
    config = PlantConfig(params=stiff, liftoff=True)
    batch, states = plant.simulate(config, 1.0 / RATE, road, forces, speed, return_states=True)
    bilateral = plant.simulate(PlantConfig(params=stiff), 1.0 / RATE, road, forces, speed)
    assert np.max(np.abs(batch - bilateral)) > 1.0  # the tires did leave the road
    outs, stepped, _ = _stepped(config, road, forces)
    _assert_close(stepped, states, 'states')
    _assert_close(outs, batch, 'readings')
    damped = config.replace(tire_damping=500.0)
    batch, states = plant.simulate(damped, 1.0 / RATE, road, forces, speed, return_states=True)
    outs, stepped, _ = _stepped(damped, road, forces)
    _assert_close(stepped, states, 'damped states')
    # The readings differ only at samples where a tire is off the road by either rate.
    static = RideModel(stiff).static_loads()['tire_force']
    forward = np.vstack([np.diff(road, axis=0) * RATE, np.diff(road, axis=0)[-1:] * RATE])
    backward = np.vstack([np.zeros((1, 4)), np.diff(road, axis=0) * RATE])
    lifted = np.zeros(len(road), dtype=bool)
    for rate in (forward, backward):
        total = static + stiff.kt * (road - states[:, 3:7]) + 500.0 * (rate - states[:, 10:14])
        lifted |= np.any(total < 0.0, axis=1)
    assert 0 < lifted.sum() < 0.5 * len(road)
    _assert_close(outs[~lifted], batch[~lifted], 'damped readings on the road')


def test_reduced_layout_with_displacements_and_drift():
    """A quarter and a half-pitch car with every channel: the stepper equals the batch."""
    for layout in ('quarter', 'half_pitch'):
        params, road, forces, speed = _inputs(layout)
        config = PlantConfig(params=params, friction=(20.0, 1e-3), bump_stop=(0.01, 2e3, 2.0),
                             lowpass=(30.0, 2.0), delay=0.003, drift=2e-4,
                             guide_friction=(5.0, 2.0, 1e-4), actuator_lag=(0.005, 0.0))
        names = layout_channels(layout)
        batch, states = plant.simulate(config, 1.0 / RATE, road, forces * 0.02, speed,
                                       channels=names, return_states=True)
        outs, stepped, _ = _stepped(config, road, forces * 0.02, channels=names)
        _assert_close(stepped, states, f'{layout} states')
        _assert_close(outs, batch, f'{layout} readings')


def test_reset_starts_over():
    """After reset the same inputs give the same samples as a new stepper."""
    params, road, forces, _ = _inputs()
    config = PlantConfig(params=params, friction=(150.0, 1e-3), lowpass=(40.0, 2.0),
                         delay=0.004, actuator_lag=(0.01, 0.002))
    first, _, stepper = _stepped(config, road[:300], forces[:300])
    flat = np.full_like(road[:300], road[299])
    for k in range(300):
        stepper.step(flat[k], np.zeros(4))
    stepper.reset()
    fresh = plant.EffectStepper(config, RATE, road0=flat[0])
    np.testing.assert_allclose(stepper.outputs(), fresh.outputs(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(stepper.x, fresh.x, rtol=0, atol=1e-15)
    assert stepper.sample == 0


def test_outputs_are_a_read_only_view_without_allocation():
    """``outputs()`` is a view of the stepper's buffer, refreshed in place by each step."""
    params, road, forces, _ = _inputs()
    stepper = plant.EffectStepper(PlantConfig(params=params, friction=(100.0, 1e-3)), RATE,
                                  road0=road[0])
    view = stepper.outputs()
    with pytest.raises(ValueError):
        view[0] = 1.0
    stepper.step(road[1], forces[1])
    assert np.shares_memory(view, stepper.outputs())


def test_enveloping_cannot_run_in_real_time():
    """The enveloping tire looks ahead: refused by the stepper in one line saying why."""
    config = PlantConfig(envelope=(0.15, 0.1, 0.1))
    assert 'tire_enveloping' in realtime_problem(config)
    with pytest.raises(ParameterError) as info:
        plant.EffectStepper(config, RATE)
    assert '\n' not in str(info.value) and 'road ahead' in str(info.value)
    assert realtime_problem(PlantConfig(lowpass=(30.0, 4.0, 'bessel'))) is None


def test_model_file_effects_are_the_candidates_models():
    """from_effects of what each candidate describes is the model the candidate builds."""
    seen = set()
    for layout in LAYOUTS:
        params = VehicleParams.nominal(layout)
        base = PlantConfig(params=params, imu_position=(0.1, 0.0, 0.2))
        for name, cand in catalogue(params, None).items():
            if name.startswith('parameter:') or name == 'payload':
                continue
            choice = {k: v[-1] for k, v in cand.choices.items() if k != 'prototype'}
            described = cand.describe(base, cand.strong, choice)
            built = cand.build(base, cand.strong, **choice)
            assert from_effects(params, [(name, described)], (0.1, 0.0, 0.2)) == built, name
            seen.add(name)
    assert len(seen) == 15
    with pytest.raises(ParameterError, match='magic'):
        from_effects(VehicleParams(), [('magic', {})])
    with pytest.raises(ParameterError, match='clearance'):
        from_effects(VehicleParams(), [('bump_stop', {'force_at_1cm': 1.0, 'exponent': 2.0})])


NEW_SCENARIO = {'name': 'bump_right_tall', 'speed': 6.0, 'duration': 3.0,
                'road': {'type': 'bump', 'height': 0.09, 'length': 0.6, 'start': 6.0,
                         'tracks': 'right'}}


def _tests() -> dict[str, object]:
    """Return the train and holdout tests (bumps and ISO roads, as the selection tests')."""
    from ride7dof_ros.core import road as roads
    from ride7dof_ros.core.scenario import PAPER_SPEED, Scenario

    def bump(tracks):
        return Scenario(f'bump_{tracks}', roads.Bump(start=PAPER_SPEED, tracks=tracks),
                        speed=PAPER_SPEED, duration=3.0)

    def iso(seed):
        return Scenario(f'iso_{seed}', roads.Iso8608Road('C', length=50.0, seed=seed),
                        speed=10.0, duration=3.0)

    return {'train_bump': bump('both'), 'train_iso': iso(1), 'hold_left': bump('left'),
            'hold_iso': iso(2)}


@pytest.mark.slow
@pytest.mark.parametrize('hidden, name', [('bump_stop:clearance=0.012', 'bump_stop'),
                                          ('sensor_lowpass:cutoff=35,order=4',
                                           'sensor_lowpass')])
def test_the_fitted_model_predicts_a_new_scenario_within_the_noise(tmp_path, hidden, name):
    """
    Emulate a car with a hidden effect, ``gap --out``, ``simulate --model`` a new scenario.

    The scenario (a taller, longer bump under the right track at another speed) is neither a
    train nor a holdout test; ``simulate --model OUT/model.yaml`` of it (noise-free) against
    the emulated recording of it is within 1.5 times the sensor-noise floor (the NRMSE of
    ``validate``), the nominal model's is not.
    """
    import yaml

    from ride7dof_ros import cli
    from ride7dof_ros.commands.validate import score_prediction
    from ride7dof_ros.emulator import emulate
    from ride7dof_ros.io.modelfile import load_model
    from ride7dof_ros.io.recording import read_recording, write_recording

    for i, (key, scenario) in enumerate(_tests().items()):
        write_recording(emulate(scenario, [hidden], rate_hz=RATE, seed=20 + i), tmp_path / key)
    out = tmp_path / 'out'
    assert cli.main(['gap', '--train', str(tmp_path / 'train_bump'), str(tmp_path / 'train_iso'),
                     '--holdout', str(tmp_path / 'hold_left'), str(tmp_path / 'hold_iso'),
                     '--out', str(out), '--quiet']) == 0
    model_path = out / 'model.yaml'
    model = load_model(model_path)
    assert name in model.effect_names
    index = model.effect_names.index(name)
    if name == 'sensor_lowpass':
        # The test vehicle's acquisition filter is a Bessel one: the model file says so.
        assert model.effects[index].params.get('prototype') == 'bessel', model.effects[index]
    new = tmp_path / 'new.yaml'
    new.write_text(yaml.safe_dump(NEW_SCENARIO))
    write_recording(emulate(load_scenario(new), [hidden], rate_hz=RATE, seed=99),
                    tmp_path / 'new')
    measured = read_recording(tmp_path / 'new')
    ratios = {}
    for key, extra in (('fitted', ['--model', str(model_path)]), ('nominal', [])):
        assert cli.main(['simulate', str(new), '--rate', str(RATE), '--no-noise', '--out',
                         str(tmp_path / key), *extra]) == 0
        simulated = read_recording(tmp_path / key)
        ratios[key] = score_prediction(measured, simulated, model.vehicle)['ratio']
    assert ratios['fitted'] <= 1.5 < ratios['nominal'], ratios
