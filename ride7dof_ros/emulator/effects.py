# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The test vehicle's catalogue of unmodelled effects and the text form that chooses them.

An effect (:class:`Effect`) is a name of INTERFACE.md (or ``unlisted:...`` for one outside the
catalogue, which a correct diagnosis must call ``unexplained``) with validated parameters; its
physical law and parameter table are an :class:`EffectForm` in :data:`EFFECTS`. Effects are
written as text, see :func:`parse_effect`::

    strut_friction:force=150,presliding=0.0005
    parameter:iyy=4000          # set a vehicle parameter
    parameter:iyy:scale=1.2     # or scale it
"""

from __future__ import annotations

import dataclasses
import math
import types
from collections.abc import Mapping, Sequence

from ride7dof_ros.core.layout import get_layout
from ride7dof_ros.core.vehicle import AXLE_PARAMETERS, PARAMETER_FIELDS, VehicleParams
from ride7dof_ros.errors import ParameterError

#: Names accepted after ``parameter:`` (the vehicle fields, tire damping included, and the
#: both-axle shorthands ``mu``, ``ks``, ``cs``, ``kt``, ``ct``); a vehicle of a reduced layout
#: accepts those of :func:`parameter_targets`.
PARAMETER_TARGETS = tuple(name for name in PARAMETER_FIELDS if name != 'gravity') + tuple(
    AXLE_PARAMETERS)


def parameter_targets(layout: str = 'full') -> tuple[str, ...]:
    """Return the ``parameter:<name>`` targets a vehicle of ``layout`` has (INTERFACE.md)."""
    used = get_layout(layout).parameters
    return tuple(name for name in PARAMETER_TARGETS if name in used)


@dataclasses.dataclass(frozen=True)
class EffectParam:
    """
    One parameter of an effect.

    Attributes
    ----------
    default : float
        Value when the caller gives none.
    low, high : float
        Accepted range, inclusive.
    unit : str
        SI unit, or ``'1'`` for a ratio.
    doc : str
        What the parameter is.
    """

    default: float
    low: float
    high: float
    unit: str
    doc: str


@dataclasses.dataclass(frozen=True)
class EffectForm:
    """
    An effect the test vehicle can have: its physical form and parameters.

    Attributes
    ----------
    name : str
        The effect name (INTERFACE.md, or ``unlisted:...`` for one outside the catalogue).
    form : str
        The physical law the test vehicle uses, in words.
    params : mapping of str to EffectParam
        Parameters and their defaults.
    expected : str
        What a correct diagnosis names (the name itself, or ``'unexplained'``).
    """

    name: str
    form: str
    params: Mapping[str, EffectParam]
    expected: str = ''

    def __post_init__(self) -> None:
        """Freeze the parameter table."""
        object.__setattr__(self, 'params', types.MappingProxyType(dict(self.params)))
        if not self.expected:
            object.__setattr__(self, 'expected', self.name)

    def defaults(self) -> dict[str, float]:
        """Return the default parameter values."""
        return {key: spec.default for key, spec in self.params.items()}


_INF = math.inf

#: The effects of the test vehicle by name (every INTERFACE effect but ``unexplained`` and
#: ``parameter:<name>``, plus effects outside the catalogue).
EFFECTS: dict[str, EffectForm] = {form.name: form for form in (
    EffectForm('damper_asymmetry',
               'piecewise-linear damper: rebound (extension) and compression rates are '
               'different multiples of the nominal rate, with other ratios on the rear axle',
               {'rebound': EffectParam(1.6, 0.1, 10.0, '1', 'front rebound rate / nominal'),
                'compression': EffectParam(0.6, 0.1, 10.0, '1',
                                           'front compression rate / nominal'),
                'rear_rebound': EffectParam(1.4, 0.1, 10.0, '1', 'rear rebound rate / nominal'),
                'rear_compression': EffectParam(0.7, 0.1, 10.0, '1',
                                                'rear compression rate / nominal')}),
    EffectForm('damper_digressive',
               'blow-off valve: nominal rate up to the knee speed, then a much lower slope '
               '(bilinear, symmetric in compression and rebound)',
               {'knee': EffectParam(0.12, 0.005, 5.0, 'm/s', 'piston speed where the valve opens'),
                'ratio': EffectParam(0.3, 0.0, 1.0, '1', 'slope above the knee / nominal rate')}),
    EffectForm('strut_friction',
               'LuGre bristle friction in each strut: pre-sliding stiffness force/presliding, '
               'Stribeck breakaway peak decaying with a Gaussian of the travel rate',
               {'force': EffectParam(150.0, 0.0, 5000.0, 'N', 'Coulomb (sliding) friction force'),
                'presliding': EffectParam(5e-4, 1e-4, 0.01, 'm',
                                          'pre-sliding displacement (bristle compliance)'),
                'breakaway': EffectParam(1.3, 1.0, 3.0, '1', 'static / Coulomb force ratio'),
                'width': EffectParam(0.02, 1e-4, 1.0, 'm/s', 'Stribeck velocity')}),
    EffectForm('bump_stop',
               'progressive polyurethane jounce bumper: force stiffness*p^2 for penetration p '
               'beyond the clearance, going solid (1 MN/m more) after its stroke; a rebound stop '
               'of the same law beyond rebound_clearance',
               {'clearance': EffectParam(0.015, 0.0, 0.3, 'm',
                                         'compression travel before contact'),
                'stiffness': EffectParam(1e7, 1e3, 1e10, 'N/m^2', 'quadratic coefficient'),
                'stroke': EffectParam(0.03, 0.001, 0.3, 'm', 'penetration where it goes solid'),
                'rebound_clearance': EffectParam(0.08, 0.0, _INF, 'm', 'rebound travel before '
                                                 'the rebound stop (inf: none)')}),
    EffectForm('tire_liftoff',
               'unilateral tire: the total tire load (static load + deflection force, carcass '
               'damping included) cannot fall below min_force and fades smoothly to it as the '
               'footprint vanishes (softplus over kt*softness), then the wheel flies',
               {'min_force': EffectParam(0.0, 0.0, 2000.0, 'N', 'lowest total tire load'),
                'softness': EffectParam(0.004, 0.0, 0.05, 'm',
                                        'deflection over which the load fades (0: hard clamp)')}),
    EffectForm('tire_enveloping',
               'tandem elliptical cams (Schmeitz/Pacejka style): the effective road under each '
               'tire is the mean of two cams, spacing apart, each an ellipse-like shape '
               '(|u/a|^c + (w/b)^c = 1) swept over the true road profile',
               {'half_length': EffectParam(0.2, 0.01, 1.0, 'm', 'cam half length a'),
                'height': EffectParam(0.12, 0.01, 1.0, 'm', 'cam half height b'),
                'exponent': EffectParam(1.8, 1.0, 6.0, '1', 'cam shape exponent c'),
                'spacing': EffectParam(0.08, 0.0, 1.0, 'm', 'distance between the two cams')}),
    EffectForm('tire_damping',
               'carcass as a standard linear solid: a spring in series with a dashpot, in '
               'parallel with the tire spring (damping that fades above stiffness/damping rad/s)',
               {'damping': EffectParam(250.0, 0.0, 1e5, 'N s/m', 'series dashpot rate'),
                'stiffness': EffectParam(1.2e5, 1e3, 1e8, 'N/m', 'series spring rate')}),
    EffectForm('anti_roll_bar',
               'torsion bars coupling left and right travel, rates at the wheels, with a smooth '
               'bushing free play (deflection e becomes e - play tanh(e/play))',
               {'front': EffectParam(12000.0, 0.0, 1e6, 'N/m', 'front bar rate at the wheels'),
                'rear': EffectParam(5000.0, 0.0, 1e6, 'N/m', 'rear bar rate at the wheels'),
                'play': EffectParam(0.001, 0.0, 0.05, 'm', 'bushing free play')}),
    EffectForm('imu_offset',
               'body IMU mounted away from the CG (body frame, from the CG)',
               {'x': EffectParam(0.35, -3.0, 3.0, 'm', 'forward offset'),
                'y': EffectParam(-0.15, -2.0, 2.0, 'm', 'left offset'),
                'z': EffectParam(0.25, -2.0, 2.0, 'm', 'upward offset')}),
    EffectForm('sensor_lowpass',
               'analog anti-alias filter in every channel before sampling: Bessel low-pass '
               '(maximally flat group delay), -3 dB at cutoff, starting at rest',
               {'cutoff': EffectParam(40.0, 0.5, 2000.0, 'Hz', '-3 dB frequency'),
                'order': EffectParam(4.0, 1.0, 8.0, '1', 'filter order (whole number)')}),
    EffectForm('sensor_delay',
               'every channel lags the motion by a fixed fractional delay, the body IMU (its own '
               'digital pipeline) by imu_extra more (the first samples '
               'hold the initial value)',
               {'delay': EffectParam(0.0037, 0.0, 1.0, 's', 'delay of every channel'),
                'imu_extra': EffectParam(0.001, 0.0, 1.0, 's', 'extra delay of the body IMU')}),
    # Rig and actuator effects (issue 9). A lab rig's actuator is a DC motor with a capstan or
    # a voice coil behind a current amplifier; its force constant is known to 10-30 % at best
    # and a swapped lead or a sign convention flips it: gains from -3 to 3 cover a flipped,
    # weak or doubled (wrong units) actuator; 0 is a disconnected one.
    EffectForm('actuator_gain',
               'the actuator force reaches the plant scaled by gain (negative: the opposite '
               'sign) at every corner',
               {'gain': EffectParam(0.8, -3.0, 3.0, '1', 'delivered force / commanded force')}),
    # A current loop and the motor's electrical time constant give 1-20 ms; a hydraulic
    # servo-valve 5-50 ms; up to 0.5 s covers a badly tuned loop. The pure delay is the
    # controller's cycle and bus (a DAQ card 1-2 ms, a networked drive up to ~20 ms); 0.2 s
    # bounds a buffered PC loop.
    EffectForm('actuator_lag',
               'the delivered force follows the command through a pure delay, then a '
               'first-order lag tau du/dt = u_cmd(t - delay) - u (before the first sample the '
               'first command holds)',
               {'tau': EffectParam(0.01, 0.0, 0.5, 's', 'first-order time constant (0: none)'),
                'delay': EffectParam(0.002, 0.0, 0.2, 's', 'pure delay of the command')}),
    # Linear ball bushings on a rig's plates give 0.1-2 % of the carried load, plain bushings
    # or a preloaded guide up to ~10 %: a few newtons for a 2.5 kg body plate. The bounds allow
    # a four-post rig's car-sized masses (a few kN at most). The tanh smoothing speed stands
    # for the stick-slip zone of the bearing (0.1-10 mm/s); below 1e-5 m/s the law is too stiff
    # to integrate.
    EffectForm('guide_friction',
               'smoothed Coulomb friction of the body (at the CG, heave) and of each wheel '
               '(plate) against the ground frame: -force tanh(v / width) on the absolute '
               'vertical velocity, not the suspension travel rate',
               {'body': EffectParam(1.0, 0.0, 5000.0, 'N', 'friction on the body guide'),
                'wheel': EffectParam(0.5, 0.0, 5000.0, 'N', 'friction on each wheel guide'),
                'width': EffectParam(0.002, 1e-5, 0.1, 'm/s', 'smoothing speed')}),
    # An encoder zeroed off the rest position or an LVDT mounted off-centre is off by up to a
    # few centimetres; thermal drift of an LVDT or string pot and lost encoder counts are
    # slow, up to ~1 mm/s (a 10 s run then drifts 1 cm).
    EffectForm('sensor_drift',
               'every displacement channel (disp_sprung, disp_unsprung, travel) reads offset '
               '+ rate * t more; accelerometers and gyros are untouched',
               {'offset': EffectParam(0.002, -0.05, 0.05, 'm', 'offset at the first sample'),
                'rate': EffectParam(2e-4, -1e-3, 1e-3, 'm/s', 'drift rate')}),
    EffectForm('unlisted:engine_mount',
               'the engine-gearbox (part of the sprung mass) sits on elastic mounts ahead of the '
               'CG: an extra vertical/pitch resonance of the body near the mount frequency',
               {'mass': EffectParam(180.0, 1.0, 600.0, 'kg',
                                    'engine mass (out of the sprung mass)'),
                'x': EffectParam(1.3, -3.0, 3.0, 'm', 'engine position ahead of the CG'),
                'frequency': EffectParam(9.0, 1.0, 100.0, 'Hz', 'mount natural frequency'),
                'damping_ratio': EffectParam(0.1, 0.0, 2.0, '1', 'mount damping ratio')},
               expected='unexplained'),
    EffectForm('unlisted:body_bending',
               'first vertical bending mode of the body shell: the four corners move up and '
               'the middle (IMU) down with a lightly damped modal coordinate',
               {'frequency': EffectParam(24.0, 2.0, 200.0, 'Hz', 'bending mode frequency'),
                'modal_mass': EffectParam(120.0, 1.0, 2000.0, 'kg',
                                          'modal mass, shape normalised to 1 at the corners'),
                'damping_ratio': EffectParam(0.03, 0.0, 1.0, '1', 'modal damping ratio'),
                'centre': EffectParam(-0.6, -2.0, 2.0, '1', 'mode shape at the CG (IMU)')},
               expected='unexplained'),
)}

#: A scenario (for :func:`ride7dof_ros.core.scenario.scenario_from_mapping`) that lifts the wheels
#: off the road: a 0.25 m ledge drop at 20 km/h, down a 5 cm steep ramp (a true step cannot be
#: represented by road samples joined linearly, so it would make a gap of its own). With the
#: nominal tire rate (23 kN/m) the static tire deflection is 0.18 m, so bumps and random roads
#: at ride speeds never unload a tire; a drop deeper than that does, the front wheels 1 s and
#: the rear wheels 1.47 s after the start.
LEDGE_DROP = {'name': 'ledge_drop', 'speed': 20.0 / 3.6, 'duration': 4.0,
              'road': {'type': 'bump', 'height': -0.25, 'length': 30.0, 'ramp': 0.05,
                       'start': 20.0 / 3.6}}


@dataclasses.dataclass(frozen=True)
class Effect:
    """
    One unmodelled effect of the test vehicle, with validated parameters.

    Attributes
    ----------
    name : str
        A key of :data:`EFFECTS`, or ``parameter:<name>`` with ``<name>`` one of
        :data:`PARAMETER_TARGETS`.
    params : mapping of str to float
        The effect's parameters, defaults filled in. A ``parameter:<name>`` effect has exactly
        one of ``value`` (the new value, SI units) or ``scale`` (factor on the nominal value).
    """

    name: str
    params: Mapping[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        """Check the name and parameters, fill in the defaults and freeze them."""
        if not isinstance(self.name, str):
            raise ParameterError(f'an effect name must be text, got {self.name!r}')
        if not isinstance(self.params, Mapping):
            raise ParameterError(f'effect {self.name!r}: params must be a mapping, '
                                 f'got {self.params!r}')
        values: dict[str, float] = {}
        for key, value in self.params.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or math.isnan(value):
                raise ParameterError(f'effect {self.name!r}: parameter {key!r} must be a '
                                     f'number, got {value!r}')
            values[str(key)] = float(value)
        if self.name.startswith('parameter:'):
            target = self.name.split(':', 1)[1]
            if target not in PARAMETER_TARGETS:
                raise ParameterError(f'effect {self.name!r}: unknown vehicle parameter '
                                     f'{target!r}; known: {", ".join(PARAMETER_TARGETS)}')
            if set(values) not in ({'value'}, {'scale'}):
                raise ParameterError(f'effect {self.name!r} needs exactly one of value or '
                                     f'scale, got {sorted(values) or "none"}')
            for key, value in values.items():
                if not (math.isfinite(value) and value > 0):
                    raise ParameterError(f'effect {self.name!r}: {key} must be a positive '
                                         f'finite number, got {value!r}')
        else:
            form = EFFECTS.get(self.name)
            if form is None:
                raise ParameterError(f'unknown effect {self.name!r}; known: '
                                     f'{", ".join(EFFECTS)}, parameter:<name>')
            unknown = sorted(set(values) - set(form.params))
            if unknown:
                raise ParameterError(f'effect {self.name!r}: unknown parameter(s) '
                                     f'{", ".join(unknown)}; known: {", ".join(form.params)}')
            merged = form.defaults()
            merged.update(values)
            for key, value in merged.items():
                spec = form.params[key]
                if not spec.low <= value <= spec.high:
                    raise ParameterError(f'effect {self.name!r}: parameter {key}={value!r} is '
                                         f'outside [{spec.low}, {spec.high}] {spec.unit}')
            if self.name == 'sensor_lowpass' and merged['order'] != round(merged['order']):
                raise ParameterError(f'effect sensor_lowpass: order must be a whole number, '
                                     f'got {merged["order"]!r}')
            values = merged
        object.__setattr__(self, 'params', types.MappingProxyType(values))

    def __hash__(self) -> int:
        """Hash the name and the parameter values."""
        return hash((self.name, tuple(sorted(self.params.items()))))

    @property
    def expected(self) -> str:
        """What a correct diagnosis names for this effect (``'unexplained'`` if unlisted)."""
        if self.name.startswith('parameter:'):
            return self.name
        return EFFECTS[self.name].expected

    def text(self) -> str:
        """Return the effect as text that :func:`parse_effect` reads back."""
        if self.name.startswith('parameter:'):
            key, value = next(iter(self.params.items()))
            if key == 'scale':
                return f'{self.name}:scale={value!r}'
            return f'{self.name}={value!r}'
        args = ','.join(f'{key}={value!r}' for key, value in self.params.items())
        return f'{self.name}:{args}' if args else self.name


def parse_effect(text: str) -> Effect:
    """
    Read an effect from text.

    Parameters
    ----------
    text : str
        ``NAME`` or ``NAME:key=value,key=value`` (e.g. ``strut_friction:force=150``), or for a
        parameter error ``parameter:<name>=<value>`` or ``parameter:<name>:scale=<factor>``.

    Returns
    -------
    Effect

    Raises
    ------
    ParameterError
        For an unknown effect or parameter, or a value that is not a number or out of range.
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError(f'an effect must be a non-empty text, got {text!r}')
    text = text.strip()
    if text.startswith('parameter:'):
        rest = text[len('parameter:'):]
        if ':' in rest:
            target, args = rest.split(':', 1)
            return Effect(f'parameter:{target}', _parse_args(text, args))
        if '=' not in rest:
            raise ParameterError(f'effect {text!r}: write parameter:<name>=<value> or '
                                 f'parameter:<name>:scale=<factor>')
        target, value = rest.split('=', 1)
        return Effect(f'parameter:{target}', {'value': _number(text, 'value', value)})
    # Names may contain one colon themselves ('unlisted:engine_mount').
    for name in sorted(EFFECTS, key=len, reverse=True):
        if text == name:
            return Effect(name, {})
        if text.startswith(name + ':'):
            return Effect(name, _parse_args(text, text[len(name) + 1:]))
    name = text.split(':', 1)[0] if not text.startswith('unlisted:') else text.split(',')[0]
    raise ParameterError(f'unknown effect {name!r}; known: {", ".join(EFFECTS)}, '
                         f'parameter:<name>')


def _number(text: str, key: str, value: str) -> float:
    try:
        return float(value)
    except ValueError as err:
        raise ParameterError(f'effect {text!r}: parameter {key} must be a number, '
                             f'got {value!r}') from err


def _parse_args(text: str, args: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in args.split(','):
        if not item.strip():
            continue
        if '=' not in item:
            raise ParameterError(f'effect {text!r}: expected key=value, got {item!r}')
        key, value = (part.strip() for part in item.split('=', 1))
        if key in out:
            raise ParameterError(f'effect {text!r}: parameter {key} given twice')
        out[key] = _number(text, key, value)
    return out


def as_effects(effects: Sequence[Effect | str]) -> list[Effect]:
    out = []
    for effect in effects:
        out.append(parse_effect(effect) if isinstance(effect, str) else effect)
        if not isinstance(out[-1], Effect):
            raise ParameterError(f'effects must be Effect or text, got {effect!r}')
    names = [effect.name for effect in out]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ParameterError(f'effect(s) given more than once: {", ".join(repeated)}')
    return out


def true_params(effects: Sequence[Effect | str], params: VehicleParams | None = None
                ) -> VehicleParams:
    """
    Return the test vehicle's real parameters: ``params`` with the parameter errors applied.

    A vehicle of a reduced layout accepts the targets of :func:`parameter_targets` (a quarter
    car has no ``iyy``, and one ``ks`` for its single wheel).
    """
    params = params if params is not None else VehicleParams()
    known = parameter_targets(params.layout)
    tied = params.layout in ('half_roll', 'quarter')
    changes: dict[str, float] = {}
    for effect in as_effects(effects):
        if not effect.name.startswith('parameter:'):
            continue
        target = effect.name.split(':', 1)[1]
        if target not in known:
            raise ParameterError(f'effect {effect.name!r}: a {params.layout} vehicle has no '
                                 f'parameter {target!r}; its parameters: {", ".join(known)}')
        fields = ((target + '_front', target + '_rear') if target in AXLE_PARAMETERS
                  else (target,))
        for field in fields:
            if field in changes:
                raise ParameterError(f'effect {effect.name!r}: {field} is already changed by '
                                     f'another parameter effect')
            changes[field] = effect.params.get('value', getattr(params, field)
                                               * effect.params.get('scale', 1.0))
    try:
        if tied:
            # One value per axle parameter: the layout takes only the shorthand names.
            short = {name: changes.pop(f'{name}_front') for name in AXLE_PARAMETERS
                     if f'{name}_front' in changes}
            for name in short:
                changes.pop(f'{name}_rear')
            changes.update(short)
        return params.with_changes(**changes)
    except ParameterError as err:
        raise ParameterError(f'the parameter effects give an invalid vehicle: {err}') from err


__all__ = ['EFFECTS', 'Effect', 'EffectForm', 'EffectParam', 'LEDGE_DROP', 'PARAMETER_TARGETS',
           'as_effects', 'parameter_targets', 'parse_effect', 'true_params']
