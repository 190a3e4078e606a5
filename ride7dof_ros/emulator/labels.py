# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The labels of an emulated recording: its effects, their true values and how visible each is.

Labels go to a file of their own, so that a diagnosis never sees them. Two emulators can make a
recording (:data:`ENGINES`): ``testvehicle`` (:mod:`ride7dof_ros.emulator.testvehicle`) and
``mujoco`` (:mod:`ride7dof_ros.emulator.mujoco_car`); the labels name the one used, and for
MuJoCo also what the engine added by itself (a wheel that left the road, changing the recording
by more than the noise, is a ``tire_liftoff`` a correct diagnosis names, asked for or not).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ride7dof_ros.core.scenario import Scenario
from ride7dof_ros.core.sensors import CHANNELS, SensorNoise
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.emulator.effects import EFFECTS, Effect, as_effects, true_params
from ride7dof_ros.emulator.testvehicle import DEFAULT_NOISE
from ride7dof_ros.emulator.testvehicle import emulate as _testvehicle_emulate
from ride7dof_ros.errors import ParameterError

#: The emulators that can make a recording.
ENGINES = ('testvehicle', 'mujoco')


def emulator(engine: str = 'testvehicle') -> Callable[..., Trace]:
    """
    Return the ``emulate`` function of an engine of :data:`ENGINES`.

    Raises
    ------
    ParameterError
        For an unknown engine name.
    """
    if engine == 'testvehicle':
        return _testvehicle_emulate
    if engine == 'mujoco':
        from ride7dof_ros.emulator import mujoco_car
        return mujoco_car.emulate
    raise ParameterError(f'unknown emulator engine {engine!r}; known: {", ".join(ENGINES)}')


def _effect_size(with_effect: Trace, without: Trace, noise: SensorNoise) -> dict[str, float]:
    """Return ``rms(with - without) / noise std`` per channel."""
    out = {}
    for name in with_effect.channels:
        std = (noise.gyro_std if name.startswith('imu_w') else noise.disp_std
               if name.startswith(('disp_', 'travel_')) else noise.accel_std)
        diff = with_effect.channels[name] - without.channels[name]
        out[name] = float(np.sqrt(np.mean(diff ** 2)) / std) if std > 0 else math.inf
    return out


def visibility(effects: Sequence[Effect | str], scenario: Scenario,
               params: VehicleParams | None = None, *, rate_hz: float = 1000.0,
               noise: SensorNoise | None = None, engine: str = 'testvehicle') -> float:
    """
    Return how visible effects are in a scenario against the sensor noise.

    The largest over the channels of ``rms(with the effects - without) / noise std``, both
    emulated noise-free by ``engine`` (:data:`ENGINES`); ``noise`` gives the levels
    (:data:`DEFAULT_NOISE` by default). Well below 1 the scenario can hardly reveal the effects;
    an anti-roll bar on a symmetric bump gives exactly 0.
    """
    emulate = emulator(engine)
    levels = noise if noise is not None and not noise.is_off else DEFAULT_NOISE
    effects = as_effects(effects)
    if not effects:
        return 0.0
    base = emulate(scenario, (), params, rate_hz=rate_hz, noise=None)
    every = emulate(scenario, effects, params, rate_hz=rate_hz, noise=None)
    return max(_effect_size(every, base, levels).values())


def labels(effects: Sequence[Effect | str], scenario: Scenario, seed: int, *,
           params: VehicleParams | None = None, rate_hz: float = 1000.0,
           noise: SensorNoise | None = DEFAULT_NOISE, recording: str | None = None,
           measure: bool = False, engine: str = 'testvehicle') -> dict[str, Any]:
    """
    Return a JSON-able description of what the test vehicle hides in a recording.

    Parameters
    ----------
    effects : sequence of Effect or str
        The effects given to :func:`emulate`.
    scenario : Scenario
        The scenario emulated.
    seed : int
        The noise seed.
    params : VehicleParams, optional
        The nominal vehicle given to :func:`emulate`.
    rate_hz : float
        Sample rate (Hz).
    noise : SensorNoise or None
        The noise levels used.
    recording : str, optional
        Path of the recording these labels describe.
    measure : bool
        Also tell how large the effects are against the noise, from noise-free emulations
        (a few tenths of a second each): ``effect_to_noise`` per channel for all effects
        together, and per effect its ``visibility``, the largest over the channels of
        ``rms(with the effect alone - without) / noise std`` (noise levels of ``noise``, or of
        :data:`DEFAULT_NOISE` when there is none). Well below 1, this scenario can hardly
        reveal the effect (an anti-roll bar on a symmetric bump gives 0).
    engine : str
        The emulator that made the recording (:data:`ENGINES`).

    Returns
    -------
    dict
        ``effects`` (name, params, text, expected verdict name, form), ``expected_verdict``
        (what a correct diagnosis says: ``[]`` without effects, unlisted effects as a final
        ``'unexplained'``), ``scenario``, ``seed``, ``rate_hz``, ``noise``, ``vehicle``
        (nominal and true parameters), ``engine`` (its name; for ``mujoco`` also ``native``,
        what the engine adds in every run, and ``events``, what it did in this one: least tire
        deflection, time airborne, lift-off), and with ``measure`` the effect sizes. Each
        effect's ``form`` is the law this engine used.
    """
    emulate = emulator(engine)
    effects = as_effects(effects)
    nominal_params = params if params is not None else VehicleParams()
    expected: list[str] = []
    for effect in effects:
        if effect.expected not in expected:
            expected.append(effect.expected)
    if 'unexplained' in expected:
        # An effect outside the catalogue is what the diagnosis cannot name; whatever it names
        # for the others, the gap is not fully explained.
        expected = [name for name in expected if name != 'unexplained'] + ['unexplained']
    engine_info: dict[str, Any] = {'name': engine}
    forms = {name: form.form for name, form in EFFECTS.items()}
    if engine == 'mujoco':
        from ride7dof_ros.emulator import mujoco_car
        forms = dict(mujoco_car.ENGINE_FORMS)
        events = mujoco_car.native_events(scenario, effects, nominal_params, rate_hz=rate_hz)
        engine_info.update(native=dict(mujoco_car.ENGINE_NATIVE), events=events)
        seen = events['liftoff_visibility']
        if seen is not None and seen >= 1.0 and 'tire_liftoff' not in expected:
            # The engine's contact is unilateral: a wheel that flew and so changed the
            # recording by more than the noise is a lift-off to name.
            expected.insert(len([n for n in expected if n != 'unexplained']), 'tire_liftoff')
    entries = [{'name': effect.name, 'params': dict(effect.params), 'expected': effect.expected,
                'text': effect.text(),
                'form': forms.get(effect.name, 'vehicle parameter differs from the nominal value')}
               for effect in effects]
    out: dict[str, Any] = {
        'effects': entries,
        'expected_verdict': expected,
        'scenario': scenario.name,
        'engine': engine_info,
        'seed': int(seed),
        'rate_hz': float(rate_hz),
        'noise': None if noise is None else {
            'accel_std': noise.accel_std, 'gyro_std': noise.gyro_std,
            'accel_bias_std': noise.accel_bias_std, 'gyro_bias_std': noise.gyro_bias_std},
        'vehicle': {'nominal': nominal_params.as_dict(),
                    'true': true_params(effects, nominal_params).as_dict()},
    }
    if recording is not None:
        out['recording'] = str(recording)
    if measure:
        levels = noise if noise is not None and not noise.is_off else DEFAULT_NOISE
        base = emulate(scenario, (), nominal_params, rate_hz=rate_hz, noise=None)
        if effects:
            every = emulate(scenario, effects, nominal_params, rate_hz=rate_hz, noise=None)
            out['effect_to_noise'] = _effect_size(every, base, levels)
        else:
            out['effect_to_noise'] = {name: 0.0 for name in CHANNELS}
        for effect, entry in zip(effects, entries):
            alone = emulate(scenario, [effect], nominal_params, rate_hz=rate_hz, noise=None)
            entry['visibility'] = max(_effect_size(alone, base, levels).values())
    return out


__all__ = ['ENGINES', 'emulator', 'labels', 'visibility']
