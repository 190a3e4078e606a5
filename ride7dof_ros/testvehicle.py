"""
A 'test vehicle': an independent nonlinear 7-DOF model that makes measured-like recordings.

It stands in for a real car on the road: its recordings differ from the nominal model
(:mod:`ride7dof_ros.model`) by known unmodelled effects that the caller chooses and keeps
secret (labels go to a separate file), plus realistic sensor noise and bias. The diagnosis
(``ride7dof gap``) has to find them without being told.

The dynamics are written here from scratch, per corner, and do not reuse the linear model:
generalised coordinates ``[z_b, phi, theta, z_u_fl..rr, z_e, eta]`` (body, wheels, an optional
engine on mounts and an optional body bending mode) plus internal states (strut friction
bristles, tire carcass dashpots). At each corner the body point moves by ``z_s = z_b + y phi -
x theta + psi eta``, the suspension force on the body is the spring ``ks d`` on the travel
``d = z_u - z_s`` (compression +) plus the damper law of the travel rate, friction, bump stops,
anti-roll bar share and the actuator force, and the wheel feels the tire force minus it (signs
of INTERFACE.md). The equations are integrated with the classic fourth-order Runge-Kutta method
at about 8 kHz (:data:`INTERNAL_RATE_HZ`), jitted with numba. Without effects and sensor noise
the result matches :func:`ride7dof_ros.simulation.simulate` to round-off level, which checks
both models.

Sensors are computed on the internal time grid with the shared kinematics of
:func:`ride7dof_ros.sensors.sensor_outputs`, then pass through the acquisition effects (analog
low-pass, delay) before being sampled at the recording rate and getting noise and bias.

Effects (:data:`EFFECTS`, and ``parameter:<name>``) are chosen as text, see
:func:`parse_effect`::

    strut_friction:force=150,presliding=0.0005
    parameter:iyy=4000          # set a vehicle parameter
    parameter:iyy:scale=1.2     # or scale it
"""

from __future__ import annotations

import dataclasses
import math
import types
from collections.abc import Mapping, Sequence
from typing import Any

import numba
import numpy as np
import scipy.signal

from ride7dof_ros.errors import ParameterError, ScenarioError
from ride7dof_ros.scenario import Scenario
from ride7dof_ros.sensors import CHANNELS, IMU_CHANNELS, SensorLayout, SensorNoise
from ride7dof_ros.sensors import orientation_quaternion
from ride7dof_ros.sensors import sensor_outputs
from ride7dof_ros.simulation import check_rate
from ride7dof_ros.trace import Trace
from ride7dof_ros.vehicle import FIELD_NAMES, VehicleParams

#: Target internal integration rate (Hz); the step is the sample interval over a whole number.
INTERNAL_RATE_HZ = 8000.0

#: Names accepted after ``parameter:`` (the vehicle fields and the both-axle shorthands).
PARAMETER_NAMES = tuple(name for name in FIELD_NAMES if name != 'gravity') + (
    'kt', 'ks', 'cs', 'mu')


@dataclasses.dataclass(frozen=True)
class ParamSpec:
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
    params : mapping of str to ParamSpec
        Parameters and their defaults.
    expected : str
        What a correct diagnosis names (the name itself, or ``'unexplained'``).
    """

    name: str
    form: str
    params: Mapping[str, ParamSpec]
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
               {'rebound': ParamSpec(1.6, 0.1, 10.0, '1', 'front rebound rate / nominal'),
                'compression': ParamSpec(0.6, 0.1, 10.0, '1', 'front compression rate / nominal'),
                'rear_rebound': ParamSpec(1.4, 0.1, 10.0, '1', 'rear rebound rate / nominal'),
                'rear_compression': ParamSpec(0.7, 0.1, 10.0, '1',
                                              'rear compression rate / nominal')}),
    EffectForm('damper_digressive',
               'blow-off valve: nominal rate up to the knee speed, then a much lower slope '
               '(bilinear, symmetric in compression and rebound)',
               {'knee': ParamSpec(0.12, 0.005, 5.0, 'm/s', 'piston speed where the valve opens'),
                'ratio': ParamSpec(0.3, 0.0, 1.0, '1', 'slope above the knee / nominal rate')}),
    EffectForm('strut_friction',
               'LuGre bristle friction in each strut: pre-sliding stiffness force/presliding, '
               'Stribeck breakaway peak decaying with a Gaussian of the travel rate',
               {'force': ParamSpec(150.0, 0.0, 5000.0, 'N', 'Coulomb (sliding) friction force'),
                'presliding': ParamSpec(5e-4, 1e-4, 0.01, 'm',
                                        'pre-sliding displacement (bristle compliance)'),
                'breakaway': ParamSpec(1.3, 1.0, 3.0, '1', 'static / Coulomb force ratio'),
                'width': ParamSpec(0.02, 1e-4, 1.0, 'm/s', 'Stribeck velocity')}),
    EffectForm('bump_stop',
               'progressive polyurethane jounce bumper: force stiffness*p^2 for penetration p '
               'beyond the clearance, going solid (1 MN/m more) after its stroke; a rebound stop '
               'of the same law beyond rebound_clearance',
               {'clearance': ParamSpec(0.015, 0.0, 0.3, 'm', 'compression travel before contact'),
                'stiffness': ParamSpec(1e7, 1e3, 1e10, 'N/m^2', 'quadratic coefficient'),
                'stroke': ParamSpec(0.03, 0.001, 0.3, 'm', 'penetration where it goes solid'),
                'rebound_clearance': ParamSpec(0.08, 0.0, _INF, 'm', 'rebound travel before '
                                               'the rebound stop (inf: none)')}),
    EffectForm('tire_liftoff',
               'unilateral tire: the total tire load (static load + deflection force, carcass '
               'damping included) cannot fall below min_force and fades smoothly to it as the '
               'footprint vanishes (softplus over kt*softness), then the wheel flies',
               {'min_force': ParamSpec(0.0, 0.0, 2000.0, 'N', 'lowest total tire load'),
                'softness': ParamSpec(0.004, 0.0, 0.05, 'm',
                                      'deflection over which the load fades (0: hard clamp)')}),
    EffectForm('tire_enveloping',
               'tandem elliptical cams (Schmeitz/Pacejka style): the effective road under each '
               'tire is the mean of two cams, spacing apart, each an ellipse-like shape '
               '(|u/a|^c + (w/b)^c = 1) swept over the true road profile',
               {'half_length': ParamSpec(0.2, 0.01, 1.0, 'm', 'cam half length a'),
                'height': ParamSpec(0.12, 0.01, 1.0, 'm', 'cam half height b'),
                'exponent': ParamSpec(1.8, 1.0, 6.0, '1', 'cam shape exponent c'),
                'spacing': ParamSpec(0.08, 0.0, 1.0, 'm', 'distance between the two cams')}),
    EffectForm('tire_damping',
               'carcass as a standard linear solid: a spring in series with a dashpot, in '
               'parallel with the tire spring (damping that fades above stiffness/damping rad/s)',
               {'damping': ParamSpec(250.0, 0.0, 1e5, 'N s/m', 'series dashpot rate'),
                'stiffness': ParamSpec(1.2e5, 1e3, 1e8, 'N/m', 'series spring rate')}),
    EffectForm('anti_roll_bar',
               'torsion bars coupling left and right travel, rates at the wheels, with a smooth '
               'bushing free play (deflection e becomes e - play tanh(e/play))',
               {'front': ParamSpec(12000.0, 0.0, 1e6, 'N/m', 'front bar rate at the wheels'),
                'rear': ParamSpec(5000.0, 0.0, 1e6, 'N/m', 'rear bar rate at the wheels'),
                'play': ParamSpec(0.001, 0.0, 0.05, 'm', 'bushing free play')}),
    EffectForm('imu_offset',
               'body IMU mounted away from the CG (body frame, from the CG)',
               {'x': ParamSpec(0.35, -3.0, 3.0, 'm', 'forward offset'),
                'y': ParamSpec(-0.15, -2.0, 2.0, 'm', 'left offset'),
                'z': ParamSpec(0.25, -2.0, 2.0, 'm', 'upward offset')}),
    EffectForm('sensor_lowpass',
               'analog anti-alias filter in every channel before sampling: Bessel low-pass '
               '(maximally flat group delay), -3 dB at cutoff, starting at rest',
               {'cutoff': ParamSpec(40.0, 0.5, 2000.0, 'Hz', '-3 dB frequency'),
                'order': ParamSpec(4.0, 1.0, 8.0, '1', 'filter order (whole number)')}),
    EffectForm('sensor_delay',
               'every channel lags the motion by a fixed fractional delay, the body IMU (its own '
               'digital pipeline) by imu_extra more (the first samples '
               'hold the initial value)',
               {'delay': ParamSpec(0.0037, 0.0, 1.0, 's', 'delay of every channel'),
                'imu_extra': ParamSpec(0.001, 0.0, 1.0, 's', 'extra delay of the body IMU')}),
    EffectForm('unlisted:engine_mount',
               'the engine-gearbox (part of the sprung mass) sits on elastic mounts ahead of the '
               'CG: an extra vertical/pitch resonance of the body near the mount frequency',
               {'mass': ParamSpec(180.0, 1.0, 600.0, 'kg', 'engine mass (out of the sprung mass)'),
                'x': ParamSpec(1.3, -3.0, 3.0, 'm', 'engine position ahead of the CG'),
                'frequency': ParamSpec(9.0, 1.0, 100.0, 'Hz', 'mount natural frequency'),
                'damping_ratio': ParamSpec(0.1, 0.0, 2.0, '1', 'mount damping ratio')},
               expected='unexplained'),
    EffectForm('unlisted:body_bending',
               'first vertical bending mode of the body shell: the four corners move up and '
               'the middle (IMU) down with a lightly damped modal coordinate',
               {'frequency': ParamSpec(24.0, 2.0, 200.0, 'Hz', 'bending mode frequency'),
                'modal_mass': ParamSpec(120.0, 1.0, 2000.0, 'kg',
                                        'modal mass, shape normalised to 1 at the corners'),
                'damping_ratio': ParamSpec(0.03, 0.0, 1.0, '1', 'modal damping ratio'),
                'centre': ParamSpec(-0.6, -2.0, 2.0, '1', 'mode shape at the CG (IMU)')},
               expected='unexplained'),
)}

#: Effects acting on the sensor chain rather than the dynamics.
SENSOR_EFFECTS = ('imu_offset', 'sensor_lowpass', 'sensor_delay')

#: A scenario (for :func:`ride7dof_ros.scenario.scenario_from_mapping`) that lifts the wheels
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
        :data:`PARAMETER_NAMES`.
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
            if target not in PARAMETER_NAMES:
                raise ParameterError(f'effect {self.name!r}: unknown vehicle parameter '
                                     f'{target!r}; known: {", ".join(PARAMETER_NAMES)}')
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


def _as_effects(effects: Sequence[Effect | str]) -> list[Effect]:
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
    """Return the test vehicle's real parameters: ``params`` with the parameter errors applied."""
    params = params if params is not None else VehicleParams()
    changes: dict[str, float] = {}
    for effect in _as_effects(effects):
        if not effect.name.startswith('parameter:'):
            continue
        target = effect.name.split(':', 1)[1]
        fields = ((target + '_front', target + '_rear') if target in ('kt', 'ks', 'cs', 'mu')
                  else (target,))
        for field in fields:
            if field in changes:
                raise ParameterError(f'effect {effect.name!r}: {field} is already changed by '
                                     f'another parameter effect')
            changes[field] = effect.params.get('value', getattr(params, field)
                                               * effect.params.get('scale', 1.0))
    try:
        return params.with_changes(**changes)
    except ParameterError as err:
        raise ParameterError(f'the parameter effects give an invalid vehicle: {err}') from err


# --- the jitted dynamics -------------------------------------------------------------------

# Per-corner coefficient columns.
_CX, _CY, _PSI, _KS, _CS, _KT, _MU, _F0 = range(8)
_REB, _COMP, _KNEE, _DRATIO = range(8, 12)
_SIGMA0, _FC, _FS, _VS = range(12, 16)
_BSC, _BSK, _BSS, _RBC = range(16, 20)
_FMIN, _K2, _ZRATE, _TSOFT = range(20, 24)
_NCP = 24
# Global coefficients.
_ARB_F, _ARB_R, _PLAY, _ME, _XE, _KE, _CE, _MMODE, _KETA, _CETA = range(10)
_NGP = 10
#: Solid stiffness of a bump stop beyond its stroke (N/m).
_SOLID = 1e6

#: Layout of the emulator's state vector.
N_GEN = 9          # z_b, phi, theta, z_u x4, z_e, eta
N_STATE = 2 * N_GEN + 8   # + 4 friction bristles + 4 carcass dashpots


@numba.njit(cache=True)
def _stop_force(pen, k, stroke):  # pragma: no cover - jitted
    if pen <= stroke:
        return k * pen * pen
    over = pen - stroke
    return k * stroke * stroke + (2.0 * k * stroke + _SOLID) * over


@numba.njit(cache=True)
def _rhs(y, zr, u, cp, gp, minv, out):  # pragma: no cover - jitted
    zb, ph, th, ze, eta = y[0], y[1], y[2], y[7], y[8]
    dzb, dph, dth, dze, deta = y[9], y[10], y[11], y[16], y[17]
    force = np.empty(4)
    travel = np.empty(4)
    for i in range(4):
        zs = zb + cp[i, _CY] * ph - cp[i, _CX] * th + cp[i, _PSI] * eta
        dzs = dzb + cp[i, _CY] * dph - cp[i, _CX] * dth + cp[i, _PSI] * deta
        d = y[3 + i] - zs
        v = y[12 + i] - dzs
        travel[i] = d
        f = cp[i, _KS] * d
        # Damper: blow-off knee, then compression/rebound ratios.
        av = abs(v)
        knee = cp[i, _KNEE]
        if av > knee:
            fd = cp[i, _CS] * (knee + cp[i, _DRATIO] * (av - knee))
            if v < 0.0:
                fd = -fd
        else:
            fd = cp[i, _CS] * v
        if v > 0.0:
            fd *= cp[i, _COMP]
        else:
            fd *= cp[i, _REB]
        f += fd
        # LuGre strut friction (bristle deflection y[18 + i]).
        s0 = cp[i, _SIGMA0]
        if s0 > 0.0:
            ratio = v / cp[i, _VS]
            g = cp[i, _FC] + (cp[i, _FS] - cp[i, _FC]) * math.exp(-ratio * ratio)
            bristle = y[18 + i]
            out[18 + i] = v - s0 * av * bristle / g
            f += s0 * bristle
        else:
            out[18 + i] = 0.0
        # Bump stops.
        if cp[i, _BSK] > 0.0:
            pen = d - cp[i, _BSC]
            if pen > 0.0:
                f += _stop_force(pen, cp[i, _BSK], cp[i, _BSS])
            pen = -d - cp[i, _RBC]
            if pen > 0.0:
                f -= _stop_force(pen, cp[i, _BSK], cp[i, _BSS])
        force[i] = f + u[i]
    # Anti-roll bars on the differential travel, with bushing free play.
    play = gp[_PLAY]
    for axle in range(2):
        k = gp[_ARB_F + axle]
        if k > 0.0:
            e = travel[2 * axle] - travel[2 * axle + 1]
            if play > 0.0:
                e = e - play * math.tanh(e / play)
            force[2 * axle] += k * e
            force[2 * axle + 1] -= k * e
    qz = 0.0
    qphi = 0.0
    qth = 0.0
    qeta = 0.0
    for i in range(4):
        qz += force[i]
        qphi += cp[i, _CY] * force[i]
        qth -= cp[i, _CX] * force[i]
        qeta += cp[i, _PSI] * force[i]
        deflection = zr[i] - y[3 + i]
        tire = cp[i, _KT] * deflection
        k2 = cp[i, _K2]
        if k2 > 0.0:
            stretch = deflection - y[22 + i]
            tire += k2 * stretch
            out[22 + i] = cp[i, _ZRATE] * stretch
        else:
            out[22 + i] = 0.0
        fmin = cp[i, _FMIN]
        if fmin > -1e300:
            # Unilateral contact: total load fades to fmin over the softness band.
            excess = tire + cp[i, _F0] - fmin
            band = cp[i, _TSOFT]
            load = max(excess, 0.0)
            if band > 0.0:
                load += band * math.log1p(math.exp(-abs(excess) / band))
            tire = fmin + load - cp[i, _F0]
        out[12 + i] = (tire - force[i]) / cp[i, _MU]
    # Engine on mounts at (x_e, 0).
    if gp[_ME] > 0.0:
        xe = gp[_XE]
        mount = gp[_KE] * (ze - zb + xe * th) + gp[_CE] * (dze - dzb + xe * dth)
        qz += mount
        qth -= xe * mount
        out[16] = -mount / gp[_ME]
    else:
        out[16] = 0.0
    if gp[_MMODE] > 0.0:
        out[17] = (qeta - gp[_KETA] * eta - gp[_CETA] * deta) / gp[_MMODE]
    else:
        out[17] = 0.0
    for r in range(3):
        out[9 + r] = minv[r, 0] * qz + minv[r, 1] * qphi + minv[r, 2] * qth
    for r in range(N_GEN):
        out[r] = y[N_GEN + r]


@numba.njit(cache=True)
def _integrate(y0, road, forces, dt, nsub, store_every, cp, gp, minv):  # pragma: no cover
    # road: (2 * nsub * (n - 1) + 1, 4) on the half-substep grid; forces: (n, 4), held.
    n = forces.shape[0]
    nfine = (n - 1) * nsub
    nout = nfine // store_every + 1
    ny = y0.shape[0]
    states = np.empty((nout, ny))
    rates = np.empty((nout, ny))
    y = y0.copy()
    k1 = np.empty(ny)
    k2 = np.empty(ny)
    k3 = np.empty(ny)
    k4 = np.empty(ny)
    tmp = np.empty(ny)
    step = dt / nsub
    _rhs(y, road[0], forces[0], cp, gp, minv, k1)
    states[0] = y
    rates[0] = k1
    slot = 1
    for j in range(nfine):
        k = j // nsub
        u = forces[k]
        _rhs(y, road[2 * j], u, cp, gp, minv, k1)
        for m in range(ny):
            tmp[m] = y[m] + 0.5 * step * k1[m]
        _rhs(tmp, road[2 * j + 1], u, cp, gp, minv, k2)
        for m in range(ny):
            tmp[m] = y[m] + 0.5 * step * k2[m]
        _rhs(tmp, road[2 * j + 1], u, cp, gp, minv, k3)
        for m in range(ny):
            tmp[m] = y[m] + step * k3[m]
        _rhs(tmp, road[2 * j + 2], u, cp, gp, minv, k4)
        for m in range(ny):
            y[m] += step / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
        if (j + 1) % store_every == 0:
            knext = (j + 1) // nsub
            _rhs(y, road[2 * j + 2], forces[min(knext, n - 1)], cp, gp, minv, k1)
            states[slot] = y
            rates[slot] = k1
            slot += 1
    return states, rates


# --- building the test vehicle -------------------------------------------------------------

@dataclasses.dataclass
class _Build:
    cp: np.ndarray
    gp: np.ndarray
    minv: np.ndarray
    psi0: float
    layout: SensorLayout
    lowpass: tuple[float, int] | None
    delay: tuple[float, float]
    enveloping: Mapping[str, float] | None


#: Highest internal rate the stiff effects may ask for (Hz).
MAX_INTERNAL_RATE_HZ = 400000.0


def _internal_rate(build: _Build) -> float:
    """Return the internal rate that keeps RK4 accurate on the stiffest element (Hz)."""
    cp, gp = build.cp, build.gp
    rates = [INTERNAL_RATE_HZ]
    # Friction bristles relax at |v| / presliding: allow 4 m/s with h * rate <= 1.
    rates += list(4.0 * cp[:, _SIGMA0] / np.maximum(cp[:, _FC], 1e-300))
    # Carcass dashpots relax at stiffness / damping.
    rates += list(cp[:, _ZRATE])
    # Stiffest spring on a wheel: h * omega <= 0.3.
    stop = np.where(cp[:, _BSK] > 0, 2 * cp[:, _BSK] * cp[:, _BSS] + _SOLID, 0.0)
    spring = cp[:, _KS] + cp[:, _KT] + cp[:, _K2] + stop + 2 * max(gp[_ARB_F], gp[_ARB_R])
    rates += list(np.sqrt(spring / cp[:, _MU]) / 0.3)
    rate = max(rates)
    if rate > MAX_INTERNAL_RATE_HZ:
        raise ParameterError(f'the effects are too stiff to emulate: they need an internal rate '
                             f'of {rate:.3g} Hz, above {MAX_INTERNAL_RATE_HZ:.3g} Hz (raise '
                             f'presliding or damping, lower stiffness)')
    return rate


def _build(effects: list[Effect], params: VehicleParams) -> _Build:
    p = params
    g = p.gravity
    front = p.mass * g * p.l_r / p.wheelbase / 2.0
    rear = p.mass * g * p.l_f / p.wheelbase / 2.0
    static_tire = np.array([front, front, rear, rear]) + p.unsprung_mass * g
    cp = np.zeros((4, _NCP))
    cp[:, _CX], cp[:, _CY] = p.corner_x, p.corner_y
    cp[:, _KS], cp[:, _CS], cp[:, _KT], cp[:, _MU] = p.ks, p.cs, p.kt, p.unsprung_mass
    cp[:, _F0] = static_tire
    cp[:, _REB] = cp[:, _COMP] = 1.0
    cp[:, _KNEE] = _INF
    cp[:, _VS] = 1.0
    cp[:, _FMIN] = -_INF
    cp[:, _RBC] = _INF
    gp = np.zeros(_NGP)
    mass = np.diag([p.mass, p.ixx, p.iyy])
    psi0 = 0.0
    layout = SensorLayout()
    lowpass = None
    delay = (0.0, 0.0)
    enveloping = None
    for effect in effects:
        q = effect.params
        name = effect.name
        if name == 'damper_asymmetry':
            cp[:2, _REB], cp[:2, _COMP] = q['rebound'], q['compression']
            cp[2:, _REB], cp[2:, _COMP] = q['rear_rebound'], q['rear_compression']
        elif name == 'damper_digressive':
            cp[:, _KNEE], cp[:, _DRATIO] = q['knee'], q['ratio']
        elif name == 'strut_friction':
            if q['force'] > 0:
                cp[:, _SIGMA0] = q['force'] / q['presliding']
                cp[:, _FC] = q['force']
                cp[:, _FS] = q['force'] * q['breakaway']
                cp[:, _VS] = q['width']
        elif name == 'bump_stop':
            cp[:, _BSC], cp[:, _BSK] = q['clearance'], q['stiffness']
            cp[:, _BSS], cp[:, _RBC] = q['stroke'], q['rebound_clearance']
        elif name == 'tire_liftoff':
            cp[:, _FMIN] = q['min_force']
            cp[:, _TSOFT] = q['softness'] * cp[:, _KT]
        elif name == 'tire_damping':
            if q['damping'] > 0:
                cp[:, _K2] = q['stiffness']
                cp[:, _ZRATE] = q['stiffness'] / q['damping']
        elif name == 'anti_roll_bar':
            gp[_ARB_F], gp[_ARB_R], gp[_PLAY] = q['front'], q['rear'], q['play']
        elif name == 'imu_offset':
            layout = SensorLayout(imu_position=(q['x'], q['y'], q['z']))
        elif name == 'sensor_lowpass':
            lowpass = (q['cutoff'], int(round(q['order'])))
        elif name == 'sensor_delay':
            delay = (q['delay'], q['delay'] + q['imu_extra'])
        elif name == 'tire_enveloping':
            enveloping = q
        elif name == 'unlisted:engine_mount':
            me, xe = q['mass'], q['x']
            if me >= p.mass or me * xe ** 2 >= p.iyy:
                raise ParameterError(f'effect unlisted:engine_mount: an engine of {me} kg at '
                                     f'x={xe} m does not fit in the sprung mass and I_yy')
            omega = 2 * math.pi * q['frequency']
            gp[_ME], gp[_XE] = me, xe
            gp[_KE] = me * omega ** 2
            gp[_CE] = 2 * q['damping_ratio'] * me * omega
            # The rest of the body about the combined CG: mass M - m_e, CG behind the origin.
            mass = np.array([[p.mass - me, 0.0, me * xe],
                             [0.0, p.ixx, 0.0],
                             [me * xe, 0.0, p.iyy - me * xe ** 2]])
        elif name == 'unlisted:body_bending':
            omega = 2 * math.pi * q['frequency']
            cp[:, _PSI] = 1.0
            gp[_MMODE] = q['modal_mass']
            gp[_KETA] = q['modal_mass'] * omega ** 2
            gp[_CETA] = 2 * q['damping_ratio'] * q['modal_mass'] * omega
            psi0 = q['centre']
    return _Build(cp, gp, np.linalg.inv(mass), psi0, layout, lowpass, delay, enveloping)


def _cam_envelope(s: np.ndarray, z: np.ndarray, q: Mapping[str, float]) -> np.ndarray:
    """Return the tandem elliptical cam effective road on the uniform grid ``s``."""
    ds = s[1] - s[0]
    a, b, c = q['half_length'], q['height'], q['exponent']
    reach = int(math.ceil(a / ds))
    offsets = np.arange(-reach, reach + 1)
    u = np.clip(np.abs(offsets * ds) / a, 0.0, 1.0)
    shape = b * (1.0 - (1.0 - u ** c) ** (1.0 / c))
    padded = np.pad(z, reach, mode='edge')
    env = np.full(z.shape, -np.inf)
    for offset, drop in zip(offsets, shape):
        start = reach + offset
        np.maximum(env, padded[start:start + z.size] - drop, out=env)
    half = int(round(0.5 * q['spacing'] / ds))
    if half == 0:
        return env
    env_pad = np.pad(env, half, mode='edge')
    return 0.5 * (env_pad[:z.size] + env_pad[2 * half:])


def _road_on_grid(scenario: Scenario, params: VehicleParams, time: np.ndarray,
                  fine_time: np.ndarray, road_samples: np.ndarray, road_input: str,
                  enveloping: Mapping[str, float] | None) -> np.ndarray:
    if enveloping is None:
        if road_input == 'sampled':
            return np.column_stack([np.interp(fine_time, time, road_samples[:, i])
                                    for i in range(4)])
        return scenario.wheel_heights(fine_time, params.wheelbase)
    # The tire filters the road in space: sample the true profile finely in distance.
    s_front = scenario.distance(fine_time)
    margin = enveloping['half_length'] + enveloping['spacing'] + 0.1
    lo = float(np.min(s_front)) - params.wheelbase - margin
    hi = float(np.max(s_front)) + margin
    ds = 0.002
    grid = lo + ds * np.arange(int(math.ceil((hi - lo) / ds)) + 1)
    left, right = scenario.road.heights(grid)
    left = _cam_envelope(grid, np.asarray(left, dtype=float), enveloping)
    right = _cam_envelope(grid, np.asarray(right, dtype=float), enveloping)
    s_rear = s_front - params.wheelbase
    return np.column_stack([np.interp(s_front, grid, left), np.interp(s_front, grid, right),
                            np.interp(s_rear, grid, left), np.interp(s_rear, grid, right)])


def _sensor_chain(signals: np.ndarray, fs: float, build: _Build) -> np.ndarray:
    """Apply the low-pass and the delay to signals sampled at ``fs`` (columns)."""
    out = signals
    if build.lowpass is not None:
        cutoff, order = build.lowpass
        if cutoff >= 0.5 * fs:
            raise ParameterError(f'effect sensor_lowpass: cutoff {cutoff} Hz must lie below '
                                 f'half the internal rate ({0.5 * fs:.0f} Hz)')
        sos = scipy.signal.bessel(order, cutoff, btype='low', norm='mag', fs=fs, output='sos')
        zi = scipy.signal.sosfilt_zi(sos)
        out = np.column_stack([scipy.signal.sosfilt(sos, out[:, i], zi=zi * out[0, i])[0]
                               for i in range(out.shape[1])])
    if max(build.delay) > 0.0:
        t = np.arange(out.shape[0]) / fs
        imu = [i < len(IMU_CHANNELS) or i >= len(CHANNELS) for i in range(out.shape[1])]
        out = np.column_stack([np.interp(t - build.delay[imu[i]], t, out[:, i])
                               for i in range(out.shape[1])])
    return out


def _default_noise() -> SensorNoise:
    return SensorNoise(accel_std=0.05, gyro_std=0.002, accel_bias_std=0.02,
                       gyro_bias_std=0.001)


#: Realistic MEMS noise: white 0.05 m/s^2 and 0.002 rad/s per sample, constant biases of
#: 0.02 m/s^2 and 0.001 rad/s standard deviation (seeded by ``emulate``'s ``seed``).
DEFAULT_NOISE = _default_noise()


def _initial_state(build: _Build, road0: np.ndarray, forces0: np.ndarray) -> np.ndarray:
    """Return the state at rest on ``road0`` under ``forces0`` (zero on a level road)."""
    y = np.zeros(N_STATE)
    if not (np.any(road0 != 0.0) or np.any(forces0 != 0.0)):
        return y

    def state(q: np.ndarray) -> np.ndarray:
        trial = np.zeros(N_STATE)
        trial[:N_GEN] = q
        # Friction bristles unstressed, carcass dashpots relaxed at the static deflection.
        trial[22:26] = road0 - q[3:7]
        return trial

    def residual(q: np.ndarray) -> np.ndarray:
        rate = np.empty(N_STATE)
        _rhs(state(q), road0, forces0, build.cp, build.gp, build.minv, rate)
        return rate[N_GEN:2 * N_GEN]

    # Newton's method with a finite-difference Jacobian (unused coordinates give zero rows).
    q = np.zeros(N_GEN)
    q[:7] = [np.mean(road0), 0.0, 0.0, *road0]
    step = 1e-7
    for _ in range(50):
        r = residual(q)
        if np.max(np.abs(r)) < 1e-10:
            return state(q)
        jac = np.column_stack([(residual(q + step * e) - r) / step for e in np.eye(N_GEN)])
        q = q - np.linalg.lstsq(jac, r, rcond=1e-12)[0]
    raise ParameterError(f'the test vehicle finds no rest state on the initial road '
                         f'{np.round(road0, 4).tolist()} m (residual {np.max(np.abs(r)):.3g})')


def emulate(scenario: Scenario, effects: Sequence[Effect | str] = (),
            params: VehicleParams | None = None, *, rate_hz: float = 1000.0,
            noise: SensorNoise | None = DEFAULT_NOISE, seed: int = 0,
            road_input: str = 'sampled', start_ns: int = 0) -> Trace:
    """
    Drive the test vehicle through a scenario and return what its sensors recorded.

    Parameters
    ----------
    scenario : Scenario
        The test (road, speed, duration, actuator pulses).
    effects : sequence of Effect or str
        The unmodelled effects the test vehicle has (see :data:`EFFECTS`, :func:`parse_effect`).
    params : VehicleParams, optional
        The nominal vehicle the parameter effects start from; the INTERFACE nominal by default.
    rate_hz : float
        Recording sample rate (Hz).
    noise : SensorNoise or None
        Sensor noise and bias levels (:data:`DEFAULT_NOISE` by default); ``None`` for exact
        sensors. Its own seed is replaced by ``seed``.
    seed : int
        Seed of the noise and bias.
    road_input : str
        ``'sampled'`` (default): the tires roll over the recorded road samples joined linearly
        in time, as INTERFACE.md defines the road between samples, so that a gap comes only
        from the effects; ``'continuous'``: over the true road profile between samples (an
        under-sampled road, e.g. a step or the bump's 3.6 ms ramps at 1 kHz, then makes a small
        gap of its own). ``tire_enveloping`` always works on the true spatial profile.
    start_ns : int
        Absolute stamp of the first sample (ns), e.g. a wall-clock epoch as a logger writes.

    Returns
    -------
    Trace
        Sensor channels, the surveyed point road under the tires at the samples, speed and
        actuator forces, like :func:`ride7dof_ros.simulation.simulate`; ``states`` holds the
        first 14 true states in :data:`ride7dof_ros.model.STATES` order and ``meta`` only what
        a real recording would carry (scenario name, rate, events), never the effects.
    """
    if not isinstance(scenario, Scenario):
        raise ScenarioError(f'emulate needs a Scenario, got {scenario!r}')
    if road_input not in ('continuous', 'sampled'):
        raise ParameterError(f"road_input must be 'continuous' or 'sampled', got {road_input!r}")
    for label, value in (('seed', seed), ('start_ns', start_ns)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ParameterError(f'{label} must be a non-negative integer, got {value!r}')
    effects = _as_effects(effects)
    nominal = params if params is not None else VehicleParams()
    real = true_params(effects, nominal)
    rate_hz = check_rate(rate_hz)
    n = int(round(scenario.duration * rate_hz)) + 1
    dt = 1.0 / rate_hz
    build = _build(effects, real)
    nsub = max(1, int(math.ceil(_internal_rate(build) / rate_hz - 1e-9)))
    sensor_chain = build.lowpass is not None or max(build.delay) > 0.0
    store_every = 1 if sensor_chain else nsub
    time = np.arange(n) / rate_hz
    # The surveyed road: point heights under the real tires at the samples (a parameter
    # effect may change the real wheelbase).
    road_samples = scenario.wheel_heights(time, real.wheelbase)
    forces = np.ascontiguousarray(scenario.forces(time), dtype=float)
    half_time = np.arange(2 * nsub * (n - 1) + 1) * (dt / (2 * nsub))
    road_fine = np.ascontiguousarray(_road_on_grid(scenario, real, time, half_time,
                                                   road_samples, road_input, build.enveloping),
                                     dtype=float)
    y0 = _initial_state(build, road_fine[0], forces[0])
    states, rates = _integrate(y0, road_fine, forces, dt, nsub, store_every, build.cp,
                               build.gp, build.minv)
    x14 = np.hstack([states[:, 0:7], states[:, N_GEN:N_GEN + 7]])
    qdd = rates[:, N_GEN:N_GEN + 7]
    readings = sensor_outputs(real, build.layout, x14, qdd)
    if build.gp[_MMODE] > 0.0:
        eta_dd = rates[:, 2 * N_GEN - 1]
        readings[:, 2] += build.psi0 * eta_dd
        readings[:, 6:10] += eta_dd[:, None]
    angles = states[:, 1:3]
    if sensor_chain:
        fs = rate_hz * nsub
        chained = _sensor_chain(np.hstack([readings, angles]), fs, build)
        readings, angles = chained[::nsub, :len(CHANNELS)], chained[::nsub, len(CHANNELS):]
        x14 = x14[::nsub]
    if noise is not None:
        noise = dataclasses.replace(noise, seed=int(seed))
        if not noise.is_off:
            readings = readings + noise.generator().sample(n)
    channels = {name: np.ascontiguousarray(readings[:, i]) for i, name in enumerate(CHANNELS)}
    meta: dict[str, Any] = {'scenario': scenario.name, 'rate_hz': rate_hz,
                            'events': scenario.events(real.wheelbase)}
    return Trace(time=time, start_ns=int(start_ns), channels=channels, road=road_samples,
                 speed=np.full(n, float(scenario.speed)), forces=forces,
                 orientation=orientation_quaternion(angles[:, 0], angles[:, 1]),
                 states=x14, meta=meta)


def _effect_size(with_effect: Trace, without: Trace, noise: SensorNoise) -> dict[str, float]:
    """Return ``rms(with - without) / noise std`` per channel."""
    out = {}
    for name in CHANNELS:
        std = noise.gyro_std if name.startswith('imu_w') else noise.accel_std
        diff = with_effect.channels[name] - without.channels[name]
        out[name] = float(np.sqrt(np.mean(diff ** 2)) / std) if std > 0 else math.inf
    return out


def visibility(effects: Sequence[Effect | str], scenario: Scenario,
               params: VehicleParams | None = None, *, rate_hz: float = 1000.0,
               noise: SensorNoise | None = None) -> float:
    """
    Return how visible effects are in a scenario against the sensor noise.

    The largest over the channels of ``rms(with the effects - without) / noise std``, both
    emulated noise-free; ``noise`` gives the levels (:data:`DEFAULT_NOISE` by default). Well
    below 1 the scenario can hardly reveal the effects; an anti-roll bar on a symmetric bump
    gives exactly 0.
    """
    levels = noise if noise is not None and not noise.is_off else DEFAULT_NOISE
    effects = _as_effects(effects)
    if not effects:
        return 0.0
    base = emulate(scenario, (), params, rate_hz=rate_hz, noise=None)
    every = emulate(scenario, effects, params, rate_hz=rate_hz, noise=None)
    return max(_effect_size(every, base, levels).values())


def labels(effects: Sequence[Effect | str], scenario: Scenario, seed: int, *,
           params: VehicleParams | None = None, rate_hz: float = 1000.0,
           noise: SensorNoise | None = DEFAULT_NOISE, recording: str | None = None,
           measure: bool = False) -> dict[str, Any]:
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

    Returns
    -------
    dict
        ``effects`` (name, params, text, expected verdict name, form), ``expected_verdict``
        (what a correct diagnosis says: ``[]`` without effects, unlisted effects as a final
        ``'unexplained'``), ``scenario``, ``seed``, ``rate_hz``, ``noise``, ``vehicle``
        (nominal and true parameters), and with ``measure`` the effect sizes.
    """
    effects = _as_effects(effects)
    nominal_params = params if params is not None else VehicleParams()
    expected: list[str] = []
    for effect in effects:
        if effect.expected not in expected:
            expected.append(effect.expected)
    if 'unexplained' in expected:
        # An effect outside the catalogue is what the diagnosis cannot name; whatever it names
        # for the others, the gap is not fully explained.
        expected = [name for name in expected if name != 'unexplained'] + ['unexplained']
    entries = [{'name': effect.name, 'params': dict(effect.params), 'expected': effect.expected,
                'text': effect.text(),
                'form': (EFFECTS[effect.name].form if effect.name in EFFECTS
                         else 'vehicle parameter differs from the nominal value')}
               for effect in effects]
    out: dict[str, Any] = {
        'effects': entries,
        'expected_verdict': expected,
        'scenario': scenario.name,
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


__all__ = ['DEFAULT_NOISE', 'EFFECTS', 'Effect', 'EffectForm', 'INTERNAL_RATE_HZ', 'LEDGE_DROP',
           'PARAMETER_NAMES', 'ParamSpec', 'SENSOR_EFFECTS', 'emulate', 'labels',
           'parse_effect', 'true_params', 'visibility']
