# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The simulator node's parameters: their table (name, default, description) and their validation.

:data:`PARAMETERS` lists every ROS parameter the node declares; the node reads them once at
start-up and hands the values to :func:`config_from_parameters`, which returns a frozen, validated
:class:`SimConfig` or raises :class:`~ride7dof_ros.errors.ParameterError` (or
:class:`~ride7dof_ros.errors.ScenarioError`) naming the bad value. Nothing here imports rclpy, so
the validation is testable without ROS. ``config/ride7dof_sim.yaml`` holds every parameter with
its default.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ride7dof_ros.core.layout import LAYOUT_NAMES, LAYOUTS, get_layout
from ride7dof_ros.core.scenario import Scenario, load_scenario
from ride7dof_ros.core.sensors import (
    DISPLACEMENT_KINDS,
    SensorLayout,
    SensorNoise,
    check_channels,
    corner_channels,
    default_channels,
)
from ride7dof_ros.core.timebase import check_rate
from ride7dof_ros.core.vehicle import AXLE_PARAMETERS, FIELD_NAMES, VehicleParams
from ride7dof_ros.errors import ParameterError, Ride7dofError, ScenarioError
from ride7dof_ros.io.topics import SENSOR_GROUPS
from ride7dof_ros.ros.pacing import WAIT_STRATEGIES
#: What the node does when the model's state leaves its physical range.
DIVERGENCE_POLICIES = ('reset', 'stop')


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """
    One ROS parameter of the node.

    Attributes
    ----------
    name : str
        Parameter name (dots group them, as in ``vehicle.mass``).
    default : bool, int, float, str or tuple of float
        Default value; its type is the parameter's type (an integer is accepted for a float).
    description : str
        What it is, with its unit.
    range : tuple of two numbers, optional
        The closed interval of accepted values of a number parameter (integers for an integer
        one; ``math.inf`` where there is no bound): the node declares it as the descriptor's
        ``floating_point_range`` / ``integer_range``, so that ``ros2 param describe`` shows it,
        and :func:`config_from_parameters` refuses a value outside it. Further checks (a
        strictly positive value, a rate that divides ``rate_hz``) come on top.

    """

    name: str
    default: Any
    description: str
    range: tuple[float, float] | None = None

    @property
    def kind(self) -> str:
        """
        Return the parameter's ROS type: ``bool``, ``integer``, ``double``, ``string``.

        Or ``double_array``. A default of None (a ``vehicle.*`` parameter the full car does not
        use) is a double.
        """
        value = self.default
        if isinstance(value, bool):
            return 'bool'
        if isinstance(value, int):
            return 'integer'
        if isinstance(value, str):
            return 'string'
        if isinstance(value, tuple):
            return 'double_array'
        return 'double'


_NOMINAL = VehicleParams()
_NOISE = SensorNoise()

_VEHICLE_DOC = {
    'mass': 'sprung mass (kg)', 'ixx': 'roll inertia of the sprung mass (kg m^2)',
    'iyy': 'pitch inertia of the sprung mass (kg m^2)',
    'l_f': 'CG to front axle (m); the wheelbase stays', 'track': 'track width (m)',
    'wheelbase': 'wheelbase (m)', 'mu_front': 'front unsprung mass per corner (kg)',
    'mu_rear': 'rear unsprung mass per corner (kg)',
    'ks_front': 'front spring rate per corner (N/m)', 'ks_rear': 'rear spring rate (N/m)',
    'cs_front': 'front damping per corner (N s/m)', 'cs_rear': 'rear damping (N s/m)',
    'kt_front': 'front tire stiffness per corner (N/m)', 'kt_rear': 'rear tire stiffness (N/m)',
    'gravity': 'gravitational acceleration (m/s^2)',
    'ct_front': 'front tire damping per corner (N s/m)', 'ct_rear': 'rear tire damping (N s/m)',
    'mu': 'half_roll and quarter: unsprung mass per wheel (kg)',
    'ks': 'half_roll and quarter: spring rate per wheel (N/m)',
    'cs': 'half_roll and quarter: damping per wheel (N s/m)',
    'kt': 'half_roll and quarter: tire stiffness per wheel (N/m)',
    'ct': 'half_roll and quarter: tire damping per wheel (N s/m)',
}


def _layout_vehicle_names(layout: str) -> tuple[str, ...]:
    """Return the vehicle parameters (without ``vehicle.``) the node reads for ``layout``."""
    used = LAYOUTS[layout].parameters
    # one name per quantity: per axle where the layout has two axles' values, else axle-free
    return tuple(name for name in used
                 if not (name in AXLE_PARAMETERS and f'{name}_front' in used)) + ('gravity',)


#: The ``vehicle.*`` parameters of each layout (names without ``vehicle.``): the full and the
#: half-pitch car per axle (``ks_front``, ``ks_rear``, ...), the half-roll and the quarter car
#: axle-free (``ks``, ...), as INTERFACE.md "Layouts" lists them.
VEHICLE_PARAMETERS = {layout: _layout_vehicle_names(layout) for layout in LAYOUT_NAMES}
#: Every ``vehicle.*`` parameter name of any layout (without ``vehicle.``), in table order.
VEHICLE_NAMES = FIELD_NAMES + ('ct_front', 'ct_rear') + AXLE_PARAMETERS

#: Every parameter the node declares, in the order of ``config/ride7dof_sim.yaml``. All are
#: read once at start-up and are read-only at run time.
PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('scenario', 'paper_pitch_test',
              'built-in scenario name or path of a scenario YAML file; after it the road '
              'stays flat at its last heights'),
    ParamSpec('rate_hz', 1000.0, 'step and publication rate (Hz), 1 to 100000'),
    ParamSpec('real_time_factor', 1.0,
              'simulated seconds per wall-clock second; 0 runs as fast as possible; /clock is '
              'published whenever it is not 1'),
    ParamSpec('wait_strategy', 'hybrid',
              'how the loop waits for a deadline: sleep, hybrid (sleep, then spin for the last '
              'spin_margin seconds) or spin'),
    ParamSpec('spin_margin', 0.0007, 'spin time before a deadline with wait_strategy hybrid (s)'),
    ParamSpec('max_lag', 1.0,
              'lag behind the deadline (s) beyond which steps are computed but not published '
              '(counted as skipped) until the loop is back on time'),
    ParamSpec('duration', 0.0, 'simulated time after which the node exits with 0 (s); 0 = run '
              'until stopped'),
    ParamSpec('publish_clock', False, 'publish /clock also in real time (always when '
              'real_time_factor != 1)'),
    ParamSpec('actuator_timeout', 0.5,
              'actuator forces drop to zero when no valid actuator/forces message came for this '
              'long (s, wall clock)'),
    ParamSpec('max_road_height', 1.0, 'road/wheel_heights values beyond +-this are rejected (m)'),
    ParamSpec('max_force', 1.0e5, 'actuator/forces values beyond +-this are rejected (N)'),
    ParamSpec('warn_period', 2.0, 'at most one warning per topic and reason per period (s)'),
    ParamSpec('on_divergence', 'reset',
              'when the state leaves its physical range: reset (reset to rest on the current '
              'road, zero the forces, go on) or stop (exit with code 3). The range: heave from '
              'the mean road and each wheel from its road within 1 m, roll and pitch within '
              '0.5 rad, each beyond the most that roads within max_road_height (or the '
              "scenario's) can produce in the linear model; the limits are on /diagnostics"),
    ParamSpec('diagnostics_period', 1.0, 'period of /diagnostics (s, wall clock)'),
    ParamSpec('speed_period', 0.1, 'period of vehicle/speed (s, simulated time)'),
    ParamSpec('wait_for_subscribers', 0.0,
              'before starting, wait up to this long (s) until the first sensor topic (imu/body; '
              'accel/sprung/<c> for a quarter car) has a subscriber (e.g. ros2 bag record), so '
              'that it does not miss sample 0'),
    ParamSpec('record_path', '',
              'record every published topic to this new rosbag2/MCAP directory (empty: no '
              'recording)'),
    ParamSpec('record_diagnostics', False, 'record /diagnostics too (with record_path)'),
    ParamSpec('imu_rate_hz', 0.0,
              'publication rate of imu/body (Hz): rate_hz divided by a whole number, stamps on '
              'the integration grid; 0 = rate_hz'),
    ParamSpec('sprung_rate_hz', 0.0,
              'publication rate of accel/sprung/* (Hz), as imu_rate_hz; 0 = rate_hz'),
    ParamSpec('unsprung_rate_hz', 0.0,
              'publication rate of accel/unsprung/* (Hz), as imu_rate_hz; 0 = rate_hz'),
    ParamSpec('displacement_rate_hz', 0.0,
              'publication rate of displacement/* and suspension/travel (Hz), as imu_rate_hz; '
              '0 = rate_hz'),
    ParamSpec('realtime_priority', 10,
              'run the loop thread with SCHED_FIFO at this priority (1-99) where the system '
              'permits it (a log line says whether it does; it then spins at most 0.1 ms '
              'before a deadline, whatever wait_strategy); 0 = the normal scheduler'),
    ParamSpec('sensors.displacement', False,
              "also publish the displacement sensors at the layout's corners: "
              'displacement/sprung, displacement/unsprung and suspension/travel '
              '(sensor_msgs/JointState, one prismatic joint per corner)'),
    ParamSpec('ground_truth.odom', False,
              'publish odom (nav_msgs/Odometry, odom -> base_link): the body heave, roll and '
              'pitch and their rates, every step'),
    ParamSpec('ground_truth.joint_states', False,
              'publish joint_states (sensor_msgs/JointState): the suspension travel from static '
              '(compression +) and its rate per corner, joints suspension_<c>, every step'),
    ParamSpec('ground_truth.tire_loads', False,
              'publish tire/loads (std_msgs/Float64MultiArray): the static plus dynamic vertical '
              'tire load per corner (N), corner order, every step'),
    ParamSpec('noise', True, 'add sensor noise and bias (noise.* parameters)'),
    ParamSpec('noise.accel_std', _NOISE.accel_std, 'accelerometer white noise per sample (m/s^2)'),
    ParamSpec('noise.gyro_std', _NOISE.gyro_std, 'gyro white noise per sample (rad/s)'),
    ParamSpec('noise.accel_bias_std', _NOISE.accel_bias_std,
              'std of the constant accelerometer bias (m/s^2)'),
    ParamSpec('noise.gyro_bias_std', _NOISE.gyro_bias_std,
              'std of the constant gyro bias (rad/s)'),
    ParamSpec('noise.disp_std', _NOISE.disp_std,
              'displacement and travel white noise per sample (m)'),
    ParamSpec('noise.disp_bias_std', _NOISE.disp_bias_std,
              'std of the constant displacement and travel offset (m)'),
    ParamSpec('noise.seed', _NOISE.seed, 'seed of the noise generator'),
    ParamSpec('imu_position', (0.0, 0.0, 0.0), 'body IMU position (x, y, z) from the CG (m)'),
    ParamSpec('sprung_offsets', (0.0,) * 12,
              'offsets of the body accelerometers from the corner points, 3 numbers (x, y, z, '
              'body frame, m) per corner of the layout in corner order: 12 for the full car, '
              '3 for a quarter car'),
    ParamSpec('vehicle.layout', 'full',
              'full, half_pitch, half_roll or quarter (INTERFACE.md "Layouts"). The vehicle.* '
              'defaults below are those of the full car; another layout takes the vehicle.* '
              'parameters it uses, per axle for half_pitch and axle-free (vehicle.mu, ks, cs, '
              'kt, ct) for half_roll and quarter, with its nominal share as defaults '
              '(VehicleParams.nominal), and refuses the others'),
) + tuple(ParamSpec(f'vehicle.{name}',
                    getattr(_NOMINAL, name) if name in VEHICLE_PARAMETERS['full'] else None,
                    _VEHICLE_DOC[name])
          for name in VEHICLE_NAMES)

_INF = math.inf
_NOT_NEGATIVE = (0.0, _INF)
#: The ranges of :attr:`ParamSpec.range`, by parameter name.
RANGES: dict[str, tuple[float, float]] = {
    'rate_hz': (1.0, 100_000.0), 'real_time_factor': _NOT_NEGATIVE,
    'spin_margin': _NOT_NEGATIVE, 'max_lag': _NOT_NEGATIVE, 'duration': _NOT_NEGATIVE,
    'actuator_timeout': _NOT_NEGATIVE, 'max_road_height': _NOT_NEGATIVE,
    'max_force': _NOT_NEGATIVE, 'warn_period': _NOT_NEGATIVE,
    'diagnostics_period': _NOT_NEGATIVE, 'speed_period': _NOT_NEGATIVE,
    'wait_for_subscribers': _NOT_NEGATIVE,
    **{f'{group}_rate_hz': (0.0, 100_000.0) for group in SENSOR_GROUPS},
    'realtime_priority': (0, 99),
    **{f'noise.{name}': _NOT_NEGATIVE for name in ('accel_std', 'gyro_std', 'accel_bias_std',
                                                   'gyro_bias_std', 'disp_std',
                                                   'disp_bias_std')},
    'noise.seed': (0, 2 ** 63 - 1),
    **{f'vehicle.{name}': _NOT_NEGATIVE for name in VEHICLE_NAMES},
}
PARAMETERS = tuple(dataclasses.replace(spec, range=RANGES.get(spec.name)) for spec in PARAMETERS)

PARAMETER_NAMES = tuple(spec.name for spec in PARAMETERS)


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """
    The node's validated configuration.

    Attributes
    ----------
    scenario : Scenario
        The test run from the start; afterwards the road holds its last heights.
    vehicle : VehicleParams
        The vehicle.
    rate_hz : float
        Step rate (Hz).
    real_time_factor : float
        Simulated seconds per wall-clock second; 0 = as fast as possible.
    wait_strategy : str
        One of :data:`WAIT_STRATEGIES`.
    spin_margin : float
        Spin time before each deadline with the hybrid strategy (s).
    max_lag : float
        Lag behind a deadline beyond which steps are skipped (not published) (s).
    duration : float
        Simulated time to run (s); 0 = until stopped.
    publish_clock : bool
        Whether ``/clock`` is published (always when ``real_time_factor != 1``).
    noise : SensorNoise or None
        Sensor noise and bias; None = noise-free.
    layout : SensorLayout
        Sensor positions and channels (``channels`` None: the default channels of the vehicle's
        layout, :func:`~ride7dof_ros.core.sensors.default_channels`).
    actuator_timeout : float
        Time without an actuator command after which the forces drop to zero (s).
    max_road_height : float
        Largest accepted magnitude of an external road height (m).
    max_force : float
        Largest accepted magnitude of an actuator force (N).
    warn_period : float
        Throttle period of input warnings, per topic and reason (s).
    on_divergence : str
        One of :data:`DIVERGENCE_POLICIES`.
    diagnostics_period : float
        Period of ``/diagnostics`` (s).
    speed_period : float
        Period of ``vehicle/speed`` (s, simulated time).
    wait_for_subscribers : float
        Longest wait for a subscriber on ``imu/body`` before starting (s).
    record_path : str
        Recording directory, or empty for none.
    record_diagnostics : bool
        Whether the recording holds ``/diagnostics`` too.
    imu_rate_hz, sprung_rate_hz, unsprung_rate_hz, displacement_rate_hz : float
        Publication rate of each sensor group (Hz): ``rate_hz`` divided by a whole number; 0
        publishes at every step.
    realtime_priority : int
        SCHED_FIFO priority of the loop thread (1-99), or 0 for the normal scheduler.
    odom, joint_states, tire_loads : bool
        Whether the node publishes each ground-truth topic (``ground_truth.*``).

    """

    scenario: Scenario
    vehicle: VehicleParams
    rate_hz: float = 1000.0
    real_time_factor: float = 1.0
    wait_strategy: str = 'hybrid'
    spin_margin: float = 0.0007
    max_lag: float = 1.0
    duration: float = 0.0
    publish_clock: bool = False
    noise: SensorNoise | None = None
    layout: SensorLayout = SensorLayout()
    actuator_timeout: float = 0.5
    max_road_height: float = 1.0
    max_force: float = 1.0e5
    warn_period: float = 2.0
    on_divergence: str = 'reset'
    diagnostics_period: float = 1.0
    speed_period: float = 0.1
    wait_for_subscribers: float = 0.0
    record_path: str = ''
    record_diagnostics: bool = False
    imu_rate_hz: float = 0.0
    sprung_rate_hz: float = 0.0
    unsprung_rate_hz: float = 0.0
    displacement_rate_hz: float = 0.0
    realtime_priority: int = 10
    odom: bool = False
    joint_states: bool = False
    tire_loads: bool = False

    def __post_init__(self) -> None:
        """Check that every sensor group's rate divides the step rate."""
        for name in SENSOR_GROUPS:
            _every(f'{name}_rate_hz', getattr(self, f'{name}_rate_hz'), self.rate_hz)

    def every(self, group: str) -> int:
        """Return after how many steps sensor ``group`` (one of SENSOR_GROUPS) publishes."""
        return _every(f'{group}_rate_hz', getattr(self, f'{group}_rate_hz'), self.rate_hz)

    @property
    def dt(self) -> float:
        """Step (s)."""
        return 1.0 / self.rate_hz

    @property
    def clock_published(self) -> bool:
        """Whether ``/clock`` is published."""
        return self.publish_clock or self.real_time_factor != 1.0


def _every(name: str, rate: float, step_rate: float) -> int:
    if rate == 0.0:
        return 1
    ratio = step_rate / rate if rate > 0 else 0.0
    every = round(ratio)
    if every < 1 or abs(ratio - every) > 1e-9 * ratio:
        raise ParameterError(f'parameter {name!r} must be rate_hz ({step_rate:g} Hz) divided by '
                             f'a whole number, got {rate!r} Hz')
    return every


def defaults() -> dict[str, Any]:
    """
    Return every parameter's default value by name, as :data:`PARAMETERS` has them.

    A default of None marks a parameter the full car does not use (not set).
    """
    return {spec.name: spec.default for spec in PARAMETERS}


def layout_defaults(layout: str = 'full') -> dict[str, Any]:
    """
    Return every parameter's default for a vehicle of ``layout``: what the node declares.

    The ``vehicle.*`` parameters the layout uses (:data:`VEHICLE_PARAMETERS`) default to its
    nominal share (:meth:`VehicleParams.nominal`), the others to None (not set);
    ``sprung_offsets`` to three zeros per corner. For ``full`` this is :func:`defaults`.

    Raises
    ------
    ParameterError
        When ``layout`` is not a layout name.

    """
    spec = _layout(layout)
    nominal = VehicleParams.nominal(spec.name)
    out = defaults()
    out['vehicle.layout'] = spec.name
    out['sprung_offsets'] = (0.0,) * (3 * spec.n_corners)
    used = VEHICLE_PARAMETERS[spec.name]
    for name in VEHICLE_NAMES:
        value = None
        if name in used:
            value = getattr(nominal, f'{name}_front' if name in AXLE_PARAMETERS else name)
        out[f'vehicle.{name}'] = value
    return out


def _layout(value: Any):
    try:
        return get_layout(value)
    except ParameterError as err:
        raise ParameterError(f"parameter 'vehicle.layout' must be one of "
                             f'{", ".join(LAYOUT_NAMES)}, got {value!r}') from err


def _in_range(spec: ParamSpec, value: Any) -> None:
    """Refuse a number outside ``spec.range`` (other values are checked where they are used)."""
    if spec.range is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    low, high = spec.range
    if low <= value <= high:
        return
    if (low, high) == _NOT_NEGATIVE:  # the wording of the other checks
        raise ParameterError(f'parameter {spec.name!r} must not be negative, got {value!r}')
    raise ParameterError(f'parameter {spec.name!r} must be from {low:g} to {high:g}, '
                         f'got {value!r}')


def _number(name: str, value: Any, *, positive: bool = False,
            non_negative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ParameterError(f'parameter {name!r} must be a finite number, got {value!r}')
    value = float(value)
    if positive and value <= 0.0:
        raise ParameterError(f'parameter {name!r} must be positive, got {value!r}')
    if non_negative and value < 0.0:
        raise ParameterError(f'parameter {name!r} must not be negative, got {value!r}')
    return value


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ParameterError(f'parameter {name!r} must be one of {", ".join(choices)}, '
                             f'got {value!r}')
    return str(value)


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(f'parameter {name!r} must be true or false, got {value!r}')
    return value


def _numbers(name: str, value: Any, sizes: tuple[int, ...], why: str = '') -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__') \
            or len(value) not in sizes:
        raise ParameterError(f'parameter {name!r} must be a list of '
                             f'{" or ".join(map(str, sizes))} numbers{why}, got {value!r}')
    return tuple(_number(name, v) for v in value)


def _vehicle(layout: str, v: Mapping[str, Any]) -> VehicleParams:
    """Return the vehicle of ``layout`` from the ``vehicle.*`` values; refuse unused ones."""
    used = VEHICLE_PARAMETERS[layout]
    for name in VEHICLE_NAMES:
        if name not in used and v[f'vehicle.{name}'] is not None:
            raise ParameterError(
                f'parameter {f"vehicle.{name}"!r} is not one of vehicle.layout {layout}, which '
                f'takes {", ".join(f"vehicle.{n}" for n in used)}')
    values = {name: _number(f'vehicle.{name}', v[f'vehicle.{name}']) for name in used}
    try:
        return VehicleParams.from_mapping({'layout': layout, **values})
    except Ride7dofError as err:
        text = str(err)
        for name in used:  # the vehicle's field names, as the node's parameters
            field = f'{name}_front' if name in AXLE_PARAMETERS else name
            text = text.replace(f'vehicle parameter {field!r}', f'parameter {f"vehicle.{name}"!r}')
        raise ParameterError(f'{text} (vehicle.layout {layout})') from err


def _noise(v: Mapping[str, Any]) -> SensorNoise:
    """Return the sensor noise of the ``noise.*`` parameters."""
    seed = v['noise.seed']
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"parameter 'noise.seed' must be a non-negative integer, "
                             f'got {seed!r}')
    return SensorNoise(*(_number(f'noise.{k}', v[f'noise.{k}'], non_negative=True)
                         for k in ('accel_std', 'gyro_std', 'accel_bias_std',
                                   'gyro_bias_std')), seed=seed,
                       disp_std=_number('noise.disp_std', v['noise.disp_std'],
                                        non_negative=True),
                       disp_bias_std=_number('noise.disp_bias_std', v['noise.disp_bias_std'],
                                             non_negative=True))


def _sensor_layout(v: Mapping[str, Any], spec, vehicle) -> SensorLayout:
    """Return where the sensors sit and which are simulated (``imu_position``, ...)."""
    imu = _numbers('imu_position', v['imu_position'], (3,))
    n_corners = spec.n_corners
    offsets = _numbers('sprung_offsets', v['sprung_offsets'], (3 * n_corners,),
                       f' (x, y, z for each corner of vehicle.layout {spec.name})')
    corners = zip(vehicle.corner_x, vehicle.corner_y, (0.0,) * n_corners)
    sprung = tuple(tuple(float(c + d) for c, d in zip(corner, offsets[3 * i:3 * i + 3]))
                   for i, corner in enumerate(corners))
    channels = None
    if _flag('sensors.displacement', v['sensors.displacement']):
        channels = check_channels(default_channels(spec.name) + tuple(
            name for kind in DISPLACEMENT_KINDS for name in corner_channels(kind, spec.name)),
            spec.name)
    return SensorLayout(imu_position=imu, sprung_positions=None if not any(offsets) else sprung,
                        channels=channels)


def _scenario(name: str, layout: str):
    """Return the scenario ``name`` (built-in or a file) after checking it fits ``layout``."""
    scenario = load_scenario(name)
    try:
        scenario.forces(np.zeros(1), layout)
    except ScenarioError as err:
        raise ScenarioError(f"parameter 'scenario' does not fit vehicle.layout "
                            f'{layout}: {err}') from err
    return scenario


def config_from_parameters(values: Mapping[str, Any]) -> SimConfig:
    """
    Validate parameter values and return the node's configuration.

    Parameters
    ----------
    values : mapping
        Parameter values by name; missing ones take their defaults for the ``vehicle.layout``
        (:func:`layout_defaults`), unknown ones are an error, and so is a ``vehicle.*``
        parameter the layout does not take (not None).

    Raises
    ------
    ParameterError
        A value is of the wrong type or out of range; the message names it.
    ScenarioError
        The scenario is not a built-in name or a readable scenario file.

    """
    unknown = set(values) - set(PARAMETER_NAMES)
    if unknown:
        raise ParameterError(f'unknown parameters: {", ".join(sorted(unknown))}')
    spec = _layout(values.get('vehicle.layout', 'full'))
    v = {**layout_defaults(spec.name), **values}
    for param in PARAMETERS:
        _in_range(param, v[param.name])
    if not isinstance(v['scenario'], str) or not v['scenario']:
        raise ParameterError("parameter 'scenario' must be a scenario name or YAML path, "
                             f'got {v["scenario"]!r}')
    vehicle = _vehicle(spec.name, v)
    try:
        rate_hz = check_rate(v['rate_hz'])
    except ParameterError as err:
        raise ParameterError(f"parameter 'rate_hz': {err}") from err
    noise = _noise(v) if _flag('noise', v['noise']) else None
    layout = _sensor_layout(v, spec, vehicle)
    scenario = _scenario(v['scenario'], spec.name)
    group_rates = {}
    for group in SENSOR_GROUPS:
        name = f'{group}_rate_hz'
        rate = _number(name, v[name], non_negative=True)
        _every(name, rate, rate_hz)
        group_rates[name] = rate_hz if rate == 0.0 else rate
    priority = v['realtime_priority']
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= 99:
        raise ParameterError(f"parameter 'realtime_priority' must be an integer from 0 to 99, "
                             f'got {priority!r}')
    if not isinstance(v['record_path'], str):
        raise ParameterError(f"parameter 'record_path' must be a path, got "
                             f'{v["record_path"]!r}')
    return SimConfig(
        scenario=scenario,
        vehicle=vehicle,
        rate_hz=rate_hz,
        real_time_factor=_number('real_time_factor', v['real_time_factor'], non_negative=True),
        wait_strategy=_choice('wait_strategy', v['wait_strategy'], WAIT_STRATEGIES),
        spin_margin=_number('spin_margin', v['spin_margin'], non_negative=True),
        max_lag=_number('max_lag', v['max_lag'], positive=True),
        duration=_number('duration', v['duration'], non_negative=True),
        publish_clock=_flag('publish_clock', v['publish_clock']),
        noise=noise,
        layout=layout,
        actuator_timeout=_number('actuator_timeout', v['actuator_timeout'], positive=True),
        max_road_height=_number('max_road_height', v['max_road_height'], positive=True),
        max_force=_number('max_force', v['max_force'], positive=True),
        warn_period=_number('warn_period', v['warn_period'], non_negative=True),
        on_divergence=_choice('on_divergence', v['on_divergence'], DIVERGENCE_POLICIES),
        diagnostics_period=_number('diagnostics_period', v['diagnostics_period'],
                                   positive=True),
        speed_period=_number('speed_period', v['speed_period'], positive=True),
        wait_for_subscribers=_number('wait_for_subscribers', v['wait_for_subscribers'],
                                     non_negative=True),
        record_path=v['record_path'],
        record_diagnostics=_flag('record_diagnostics', v['record_diagnostics']),
        realtime_priority=priority,
        odom=_flag('ground_truth.odom', v['ground_truth.odom']),
        joint_states=_flag('ground_truth.joint_states', v['ground_truth.joint_states']),
        tire_loads=_flag('ground_truth.tire_loads', v['ground_truth.tire_loads']),
        **group_rates,
    )


__all__ = ['DIVERGENCE_POLICIES', 'PARAMETERS', 'PARAMETER_NAMES', 'ParamSpec', 'RANGES',
           'SENSOR_GROUPS',
           'SimConfig', 'VEHICLE_NAMES', 'VEHICLE_PARAMETERS', 'config_from_parameters',
           'defaults', 'layout_defaults']
