# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The effects beyond the linear ride model, as typed parameters (the model with effects).

:class:`PlantConfig` is the vehicle plus every effect the gap diagnosis fits (INTERFACE.md
"Names of unmodelled effects in a diagnosis"), every field at its no-effect value by default.
:mod:`ride7dof_ros.core.plant` runs it (in batch and one sample at a time); the diagnosis fits
it (:mod:`ride7dof_ros.diagnosis.candidates` builds one per candidate) and a model file
(INTERFACE.md "Model file") names its effects with the parameters of ``effect_params``, which
:func:`from_effects` maps onto a :class:`PlantConfig` (the inverse of the candidates'
``describe``). :func:`realtime_problem` says why a model cannot run causally, sample by sample.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any

from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError

#: Reference compression of the bump-stop law (m).
BUMP_REF = 0.01


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """
    The nominal model plus effects; every default is the nominal (no-effect) value.

    Attributes
    ----------
    params : VehicleParams
        Vehicle parameters.
    tire_damping : float
        Tire carcass damping per corner (N s/m).
    tire_relaxation : float
        Stiffness in series with the carcass dashpot (N/m); 0 for a plain dashpot.
    arb : tuple of float
        Anti-roll bar rate, front and rear axle (N/m of left-right compression difference).
    arb_play : float
        Free play of the anti-roll bars (m of left-right compression difference).
    damper_asym : tuple of float
        Compression and rebound damping factors ``(k_c, k_r)`` of every damper, or of the front
        and the rear axle's ``(k_c_front, k_r_front, k_c_rear, k_r_rear)``.
    digressive : tuple of float or None
        Knee speed (m/s) and slope ratio beyond it.
    friction : tuple of float
        Coulomb force (N) and pre-sliding displacement of the Dahl bristles (m).
    bump_stop : tuple of float or None
        Clearance (m), stiffness at 1 cm penetration (N/m) and exponent.
    liftoff : bool
        Whether tires lose contact instead of pulling.
    envelope : tuple of float
        Tire enveloping: cam half length, cam half height and footprint length (m), see
        :func:`ride7dof_ros.core.plant.envelope_road`; zeros for point contact.
    imu_position : tuple of float
        IMU position from the CG (m).
    lowpass : tuple or None
        The acquisition chain's low-pass: cutoff (-3 dB, Hz), order and, optionally, its
        prototype (``'butterworth'``, the default, or ``'bessel'``).
    delay : float
        Sensor delay (s).
    actuator_gain : float
        Factor on the recorded actuator force commands (negative: the opposite sign).
    actuator_lag : tuple of float
        Time constant of a first-order lag between command and force and a pure delay
        before it (s); zeros for none.
    guide_friction : tuple of float
        Coulomb friction against the ground frame (a rig's plates on their guides): force on
        the body's heave (N, the layout's body), force on each wheel (N) and the Dahl
        pre-sliding displacement of both (m; at least ``F dt^2 / m``, the shortest a force held
        over a step follows without chatter).
    drift : float
        Drift of every displacement channel (m/s from the recording's start).
    """

    params: VehicleParams = VehicleParams()
    tire_damping: float = 0.0
    tire_relaxation: float = 0.0
    arb: tuple[float, float] = (0.0, 0.0)
    arb_play: float = 0.0
    damper_asym: tuple[float, ...] = (1.0, 1.0)
    digressive: tuple[float, float] | None = None
    friction: tuple[float, float] = (0.0, 1e-3)
    bump_stop: tuple[float, float, float] | None = None
    liftoff: bool = False
    envelope: tuple[float, float, float] = (0.0, 0.0, 0.0)
    imu_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lowpass: tuple | None = None
    delay: float = 0.0
    actuator_gain: float = 1.0
    actuator_lag: tuple[float, float] = (0.0, 0.0)
    guide_friction: tuple[float, float, float] = (0.0, 0.0, 1e-3)
    drift: float = 0.0

    def replace(self, **changes) -> PlantConfig:
        """Return a copy with some fields changed."""
        return dataclasses.replace(self, **changes)


def _get(name: str, params: Mapping[str, Any], key: str, default: Any = None) -> float:
    """Return ``params[key]`` as a float, or raise naming the effect and the key."""
    if key not in params:
        if default is not None:
            return default
        raise ParameterError(f'effect {name} needs the parameter {key!r}')
    try:
        return float(params[key])
    except (TypeError, ValueError) as err:
        raise ParameterError(f'effect {name}: {key} must be a number, got '
                             f'{params[key]!r}') from err


def _apply(config: PlantConfig, name: str, p: Mapping[str, Any]) -> PlantConfig:
    """Return ``config`` with the effect ``name`` (model-file parameters ``p``) added."""
    if name == 'damper_asymmetry':
        keys = (('compression_front', 'rebound_front', 'compression_rear', 'rebound_rear')
                if 'compression_front' in p else ('compression_factor', 'rebound_factor'))
        return config.replace(damper_asym=tuple(_get(name, p, k) for k in keys))
    if name == 'damper_digressive':
        return config.replace(digressive=(_get(name, p, 'knee_speed'),
                                          _get(name, p, 'slope_ratio')))
    if name == 'strut_friction':
        return config.replace(friction=(_get(name, p, 'force'), _get(name, p, 'presliding')))
    if name == 'bump_stop':
        # The law takes the rate at the reference penetration: force / BUMP_REF.
        return config.replace(bump_stop=(_get(name, p, 'clearance'),
                                         _get(name, p, 'force_at_1cm') / BUMP_REF,
                                         _get(name, p, 'exponent')))
    if name == 'tire_liftoff':
        return config.replace(liftoff=True)
    if name == 'tire_enveloping':
        return config.replace(envelope=(_get(name, p, 'cam_half_length'),
                                        _get(name, p, 'cam_half_height'),
                                        _get(name, p, 'footprint')))
    if name == 'tire_damping':
        return config.replace(tire_damping=_get(name, p, 'damping'),
                              tire_relaxation=_get(name, p, 'series_stiffness', 0.0))
    if name == 'anti_roll_bar':
        if 'rate' in p:
            rate = _get(name, p, 'rate')
            return config.replace(arb=(rate, rate), arb_play=_get(name, p, 'play'))
        return config.replace(arb=(_get(name, p, 'rate_front'), _get(name, p, 'rate_rear')),
                              arb_play=_get(name, p, 'play'))
    if name == 'imu_offset':
        offset = tuple(_get(name, p, k) for k in ('x', 'y', 'z'))
        return config.replace(imu_position=tuple(float(b + d) for b, d in
                                                 zip(config.imu_position, offset)))
    if name == 'sensor_lowpass':
        prototype = p.get('prototype', 'butterworth')
        if prototype not in ('butterworth', 'bessel'):
            raise ParameterError(f'effect {name}: prototype must be butterworth or bessel, got '
                                 f'{prototype!r}')
        return config.replace(lowpass=(_get(name, p, 'cutoff'), _get(name, p, 'order', 2.0),
                                       prototype))
    if name == 'sensor_delay':
        return config.replace(delay=_get(name, p, 'delay'))
    if name == 'actuator_gain':
        return config.replace(actuator_gain=config.actuator_gain * _get(name, p, 'gain'))
    if name == 'actuator_lag':
        return config.replace(actuator_lag=(_get(name, p, 'tau'), _get(name, p, 'delay')))
    if name == 'guide_friction':
        return config.replace(guide_friction=(_get(name, p, 'body'), _get(name, p, 'wheel'),
                                              _get(name, p, 'presliding')))
    if name == 'sensor_drift':
        return config.replace(drift=_get(name, p, 'rate'))
    raise ParameterError(f'unknown effect {name!r}; known: {", ".join(EFFECT_NAMES)}')


#: The effects :func:`from_effects` knows (INTERFACE.md names; a payload and the
#: ``parameter:<name>`` families are part of the vehicle, not effects).
EFFECT_NAMES = ('damper_asymmetry', 'damper_digressive', 'strut_friction', 'bump_stop',
                'tire_liftoff', 'tire_enveloping', 'tire_damping', 'anti_roll_bar',
                'imu_offset', 'sensor_lowpass', 'sensor_delay', 'actuator_gain',
                'actuator_lag', 'guide_friction', 'sensor_drift')


def from_effects(params: VehicleParams, effects: Iterable[tuple[str, Mapping[str, Any]]],
                 imu_position: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> PlantConfig:
    """
    Return the model with effects of a vehicle and named effects (a model file's).

    Parameters
    ----------
    params : VehicleParams
        The vehicle.
    effects : iterable of (str, mapping)
        Effect names and their parameters in SI units, named as ``effect_params`` names them
        (INTERFACE.md): ``bump_stop`` ``{clearance, force_at_1cm, exponent}`` and so on.
    imu_position : tuple of float
        The IMU position of the sensor layout (m); an ``imu_offset`` moves it.

    Raises
    ------
    ParameterError
        For an unknown effect or a missing or non-numeric parameter.
    """
    config = PlantConfig(params=params, imu_position=tuple(float(v) for v in imu_position))
    for name, values in effects:
        config = _apply(config, str(name), values or {})
    return config


#: Why an effect cannot run causally, one sample at a time (a real-time loop).
NOT_REALTIME = {
    'tire_enveloping': 'the enveloping tire feels the road ahead of its contact point (a '
                       'cam and a footprint centred on it, a zero-phase filter in distance), '
                       'which a loop that gets the road height under the contact point '
                       'sample by sample does not know yet',
}


def realtime_problem(config: PlantConfig) -> str | None:
    """Return why ``config`` cannot run causally one sample at a time, or None when it can."""
    if any(float(v) > 0.0 for v in (config.envelope[0], config.envelope[2])):
        return f'tire_enveloping: {NOT_REALTIME["tire_enveloping"]}'
    return None


__all__ = ['BUMP_REF', 'EFFECT_NAMES', 'NOT_REALTIME', 'PlantConfig', 'from_effects',
           'realtime_problem']
