# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The example active-suspension controller ``ride7dof_controller``: sensors in, forces out.

It subscribes to the sensor topics of INTERFACE.md that its law reads
(:func:`ride7dof_ros.core.control.sensor_channels`: ``accel/sprung/<c>`` for ``skyhook`` and
``passive``, also ``accel/unsprung/<c>`` and ``imu/body`` for ``lqr``), gathers the messages of
one sample by their header stamp, and once a sample is whole runs the law
(:class:`ride7dof_ros.core.control.Controller`) and publishes ``actuator/forces``
(``std_msgs/msg/Float64MultiArray``, one force per corner in corner order) with its first layout
dimension labelled ``ride7dof_controller/sample@<stamp ns>``: the stamp of the sensor sample it
reacted to, so that a recording tells the loop's delay (``bench/closed_loop.py``). A sample
that a newer one overtakes before it is whole is dropped, counted.

The watchdog: a wall-clock timer every ``watchdog_steps`` sensor periods; when no whole sample
came for longer than that, it publishes zero forces (labelled ``ride7dof_controller/watchdog@
<stamp ns of the last sample>``), counted, until samples come again. ``/diagnostics`` carries the
counts every ``diagnostics_period``. Parameters are declared read-only with typed descriptors
and ranges (:data:`PARAMETERS`); a bad one ends the node with one line and exit code 2.
"""

from __future__ import annotations

import math
import os
import struct
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

from ride7dof_ros.core.control import LAWS, Controller, ControllerSettings, LqrWeights
from ride7dof_ros.core.layout import LAYOUT_NAMES
from ride7dof_ros.core.sensors import SensorNoise
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError, Ride7dofError
from ride7dof_ros.io import topics
from ride7dof_ros.io.cdr import array_bytes
from ride7dof_ros.ros.config import ParamSpec
from ride7dof_ros.ros.parameters import descriptor

NODE_NAME = 'ride7dof_controller'
#: Label prefixes of the first layout dimension of a command: the sample it reacted to, or the
#: last sample before the watchdog zeroed the force.
SAMPLE_PREFIX = f'{NODE_NAME}/sample@'
WATCHDOG_PREFIX = f'{NODE_NAME}/watchdog@'
#: Longest wall time (s) the controller waits for the rest of a sample once its last topic came.
GATHER_WAIT = 0.0005
#: Exit code of a bad configuration (as the simulator node's).
EXIT_CONFIG = 2
#: Queue depth of each sensor subscription and of the command publisher: 1 s at 1 kHz, so that
#: a controller held back by the machine takes every sample late rather than lose it.
DEPTH = 1000
_INF = math.inf

#: The controller's parameters.
PARAMETERS = (
    ParamSpec('law', 'skyhook', f'control law: {", ".join(LAWS)}'),
    ParamSpec('vehicle.layout', 'full', 'layout of the vehicle (its nominal parameters are '
              f'the model): {", ".join(LAYOUT_NAMES)}'),
    ParamSpec('rate_hz', 1000.0, 'sensor sample rate (Hz): the step of the filters',
              (1.0, 100000.0)),
    ParamSpec('force_limit', 3000.0, 'largest force per corner (N); larger commands are clipped',
              (0.0, _INF)),
    ParamSpec('watchdog_steps', 10, 'sensor periods without a whole sample after which the '
              'force is zero (counted on /diagnostics)', (1, 100000)),
    ParamSpec('skyhook_gain', 3000.0, 'skyhook damping c_sky per corner (N s/m)', (0.0, _INF)),
    ParamSpec('leak_hz', 0.1, "corner frequency of the skyhook's leaky integrator (Hz)",
              (0.0, _INF)),
    ParamSpec('lqr.accel', 1.0, 'LQR scale of the body corner acceleration (m/s^2)',
              (0.0, _INF)),
    ParamSpec('lqr.travel', 0.04, 'LQR scale of the suspension travel (m)', (0.0, _INF)),
    ParamSpec('lqr.tire', 1500.0, 'LQR scale of the dynamic tire load (N)', (0.0, _INF)),
    ParamSpec('lqr.force', 1500.0, 'LQR scale of the actuator force (N)', (0.0, _INF)),
    ParamSpec('design_speed', 20.0, "speed of the ISO 8608 road the LQR's Kalman filter "
              'expects (m/s)', (0.0, _INF)),
    ParamSpec('road_class', 'C', 'ISO 8608 class of that road (A-H)'),
    ParamSpec('noise.accel_std', 0.05, 'accelerometer noise the Kalman filter expects (m/s^2)',
              (0.0, _INF)),
    ParamSpec('noise.gyro_std', 0.002, 'gyro noise the Kalman filter expects (rad/s)',
              (0.0, _INF)),
    ParamSpec('realtime_priority', 10, "run the controller's threads (its executor and the "
              'DDS threads that deliver the sensor samples) with SCHED_FIFO at this priority '
              "where the system permits it, as the simulator's loop; 0 = the normal scheduler",
              (0, 99)),
    ParamSpec('diagnostics_period', 1.0, 'period of /diagnostics (s, wall clock)', (0.0, _INF)),
)
PARAMETER_NAMES = tuple(spec.name for spec in PARAMETERS)
_KINDS = {'bool': Parameter.Type.BOOL, 'integer': Parameter.Type.INTEGER,
          'double': Parameter.Type.DOUBLE, 'string': Parameter.Type.STRING}

_STAMP = struct.Struct('<iI')
_LENGTH = struct.Struct('<I')
_DOUBLE = struct.Struct('<d')
_VEC3 = struct.Struct('<3d')


def parse_imu(raw: bytes) -> tuple[int, tuple[float, float, float], tuple[float, float, float]]:
    """
    Return the stamp (ns), angular velocity and linear acceleration of a CDR ``Imu``.

    Little-endian plain CDR (what rclpy sends): the header stamp at bytes 4-12, the frame id's
    length at 12, then 34 doubles from the next multiple of 8 after the frame id (relative to the
    end of the encapsulation header): orientation (4), its covariance (9), angular velocity (3),
    its covariance (9), linear acceleration (3), its covariance (9).

    Raises
    ------
    ValueError
        For bytes that are not such a message.
    """
    if len(raw) < 16 or raw[0] != 0 or raw[1] != 1:
        raise ValueError(f'not a little-endian CDR Imu ({len(raw)} bytes)')
    sec, nanosec = _STAMP.unpack_from(raw, 4)
    (length,) = _LENGTH.unpack_from(raw, 12)
    q = 4 + (8 + 4 + length + 7) // 8 * 8
    if len(raw) < q + 34 * 8:
        raise ValueError(f'a CDR Imu of {len(raw)} bytes is too short')
    return (sec * 1_000_000_000 + nanosec, _VEC3.unpack_from(raw, q + 13 * 8),
            _VEC3.unpack_from(raw, q + 25 * 8))


def parse_command_label(label: str) -> tuple[str, int] | None:
    """Return ``('sample' | 'watchdog', stamp ns)`` of a command's label, or None."""
    for kind, prefix in (('sample', SAMPLE_PREFIX), ('watchdog', WATCHDOG_PREFIX)):
        if label.startswith(prefix):
            try:
                return kind, int(label[len(prefix):])
            except ValueError:
                return None
    return None


def settings_from_parameters(values: dict) -> tuple[ControllerSettings, VehicleParams, float]:
    """
    Return the controller's settings, vehicle and diagnostics period from parameter values.

    Raises
    ------
    ParameterError
        Naming the bad value.
    """
    try:
        params = VehicleParams.nominal(values['vehicle.layout'])
        weights = LqrWeights(accel=values['lqr.accel'], travel=values['lqr.travel'],
                             tire=values['lqr.tire'], force=values['lqr.force'])
        noise = SensorNoise(accel_std=values['noise.accel_std'],
                            gyro_std=values['noise.gyro_std'])
        settings = ControllerSettings(
            law=values['law'], rate_hz=values['rate_hz'], force_limit=values['force_limit'],
            watchdog_steps=values['watchdog_steps'], skyhook_gain=values['skyhook_gain'],
            leak_hz=values['leak_hz'], lqr=weights, design_speed=values['design_speed'],
            road_class=values['road_class'], noise=noise)
    except Ride7dofError:
        raise
    except (TypeError, ValueError) as err:
        raise ParameterError(f'controller parameters: {err}') from err
    period = float(values['diagnostics_period'])
    if period <= 0:
        raise ParameterError(f'diagnostics_period must be positive, got {period!r}')
    return settings, params, period


def declare_parameters(node: Node) -> dict:
    """Declare :data:`PARAMETERS` on ``node`` (read-only, typed, ranged); return the values."""
    overrides = getattr(node, '_parameter_overrides', {})
    out = {}
    for spec in PARAMETERS:
        kind = _KINDS[spec.kind]
        given = overrides.get(spec.name)
        if (given is not None and kind == Parameter.Type.DOUBLE
                and given.type_ == Parameter.Type.INTEGER):
            overrides[spec.name] = given = Parameter(spec.name, value=float(given.value))
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor(spec, kind))
        except InvalidParameterTypeException as err:
            raise ParameterError(f'parameter {spec.name!r} must be of type {spec.kind}, got '
                                 f'{given.value!r}') from err
        except InvalidParameterValueException as err:
            low, high = spec.range
            raise ParameterError(f'parameter {spec.name!r} must be from {low:g} to {high:g}, '
                                 f'got {given.value!r}') from err
        out[spec.name] = param.value
    return out


class ControllerNode(Node):
    """The controller: sensor subscriptions, the law, the command publisher, the watchdog."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        values = declare_parameters(self)
        self.settings, self.params, period = settings_from_parameters(values)
        self.controller = Controller(self.settings, self.params)
        self.add_on_set_parameters_callback(self._refuse)
        self.dt = 1.0 / self.settings.rate_hz
        corners = self.params.corners
        # What each topic carries: (topic, index of its value in the law's channels, field).
        wanted = self.controller.channels or tuple(f'sprung_{c}' for c in corners)
        self._index = {name: i for i, name in enumerate(wanted)}
        self._n = len(wanted)
        self._law_reads = bool(self.controller.channels)
        qos = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        # (topic, handler of its raw bytes), in the order the simulator publishes a sample.
        sources = []
        gyros = [(axis, self._index[f'imu_w{axis}']) for axis in 'xy'
                 if f'imu_w{axis}' in self._index]
        if gyros:
            sources.append((topics.IMU, self._on_imu(gyros)))
        for part in ('sprung', 'unsprung'):
            for c in corners:
                if f'{part}_{c}' in self._index:
                    sources.append((f'accel/{part}/{c}',
                                    self._on_accel(self._index[f'{part}_{c}'])))
        # Only the last topic of a sample wakes the executor (~150 us a pass); its callback
        # takes the other topics' queued messages itself (~1 us when none is queued).
        polled = _PolledGroup()
        self._polled = [(self.create_subscription(Imu, topic, _never_called, qos,
                                                  callback_group=polled, raw=True), handler)
                        for topic, handler in sources[:-1]]
        last_topic, last_handler = sources[-1]
        last = self.create_subscription(Imu, last_topic, lambda raw: self._on_last(raw), qos,
                                        raw=True)
        self._polled.append((last, last_handler))
        self._last_handler = last_handler
        subscribed = [topic for topic, _ in sources]
        self._pub = self.create_publisher(Float64MultiArray, topics.FORCES, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._pending: dict[int, list] = {}
        self._last_stamp = None
        self._last_wall = None
        self.counts = {'samples': 0, 'commands': 0, 'superseded': 0, 'incomplete': 0,
                       'late': 0, 'malformed': 0, 'watchdog_commands': 0}
        self.realtime = _realtime(int(values['realtime_priority']))
        self.create_timer(self.settings.watchdog_steps * self.dt, self._watch)
        self.create_timer(period, self._diagnose)
        self.get_logger().info(
            f'law {self.settings.law}, layout {self.params.layout}, {self.settings.rate_hz:g} Hz'
            f', force limit {self.settings.force_limit:g} N, watchdog '
            f'{self.settings.watchdog_steps} steps, {self.realtime}; subscribed to '
            f'{", ".join(subscribed)}')

    def _refuse(self, params) -> SetParametersResult:
        for param in params:
            if param.name in PARAMETER_NAMES:
                return SetParametersResult(successful=False, reason=(
                    f'parameter {param.name!r} is read once at start-up; restart '
                    f'{NODE_NAME} with -p {param.name}:=VALUE'))
        return SetParametersResult(successful=True)

    def _drain(self) -> None:
        """Take every queued message of the polled topics, oldest first."""
        for sub, handler in self._polled:
            handle = sub.handle
            while True:
                with handle:
                    taken = handle.take_message(Imu, True)
                if taken is None:
                    break
                handler(taken[0])

    def _on_accel(self, index: int):
        def callback(raw: bytes) -> None:
            try:
                stamp, _, accel = parse_imu(raw)
            except ValueError:
                self.counts['malformed'] += 1
                return
            self._offer(stamp, ((index, accel[2]),))
        return callback

    def _on_imu(self, gyros):
        def callback(raw: bytes) -> None:
            try:
                stamp, rate, _ = parse_imu(raw)
            except ValueError:
                self.counts['malformed'] += 1
                return
            self._offer(stamp, tuple((i, rate[0 if axis == 'x' else 1]) for axis, i in gyros))
        return callback

    def _on_last(self, raw: bytes) -> None:
        """Take a sample's last message and everything queued, then act on whole samples."""
        self._last_handler(raw)
        self._drain()
        newest = max(self._pending) if self._pending else None
        if newest is not None and self._pending[newest][1] < self._n:
            # DDS delivers each topic on its own: the sample's other messages may still be on
            # their way. Wait for them, taking as they come, at most GATHER_WAIT.
            end = time.monotonic() + GATHER_WAIT
            while self._pending[newest][1] < self._n and time.monotonic() < end:
                self._drain()
        self._act()

    def _offer(self, stamp: int, values) -> None:
        if self._last_stamp is not None and stamp <= self._last_stamp:
            self.counts['late'] += 1  # a sample older than one already acted on
            return
        entry = self._pending.get(stamp)
        if entry is None:
            entry = self._pending[stamp] = [[0.0] * self._n, 0]
        for i, value in values:
            entry[0][i] = value
            entry[1] += 1

    def _act(self) -> None:
        """
        Run the law on every whole sample in stamp order; publish the newest one's forces.

        A sample overtaken by a whole newer one before it was whole is dropped (counted
        ``incomplete``); whole samples older than the newest still step the filters (their
        commands are counted ``superseded``, not sent: they would only be late).
        """
        whole = sorted(stamp for stamp, entry in self._pending.items() if entry[1] >= self._n)
        if not whole:
            return
        newest = whole[-1]
        forces = None
        for stamp in sorted(self._pending):
            if stamp > newest:
                break
            values, count = self._pending.pop(stamp)
            if count < self._n:
                self.counts['incomplete'] += 1
                continue
            self.counts['samples'] += 1
            forces = self.controller.update(values if self._law_reads else ())
            if stamp != newest:
                self.counts['superseded'] += 1
        self._last_stamp = newest
        self._last_wall = time.monotonic()
        self._publish(SAMPLE_PREFIX, newest, forces)
        self.counts['commands'] += 1

    def _publish(self, prefix: str, stamp: int, forces) -> None:
        self._pub.publish(array_bytes(f'{prefix}{stamp}', [float(f) for f in forces]))

    def _watch(self) -> None:
        if self._last_wall is None:
            return
        steps = int((time.monotonic() - self._last_wall) / self.dt)
        if self.controller.watchdog.check(steps):
            self.controller.forces[:] = 0.0
            self._publish(WATCHDOG_PREFIX, self._last_stamp, self.controller.forces)
            self.counts['watchdog_commands'] += 1

    def summary(self) -> str:
        """Return the counts as one line (the last words of :func:`main`)."""
        watchdog = self.controller.watchdog
        counts = {**self.counts, 'watchdog_trips': watchdog.trips,
                  'saturated': self.controller.saturated}
        return ', '.join(f'{key} {value}' for key, value in counts.items())

    def _diagnose(self) -> None:
        status = DiagnosticStatus(name=NODE_NAME, hardware_id=NODE_NAME)
        watchdog = self.controller.watchdog
        status.level = DiagnosticStatus.WARN if watchdog.stale else DiagnosticStatus.OK
        status.message = ('watchdog: no fresh sensor sample, force zero' if watchdog.stale
                          else f'law {self.settings.law}')
        values = {'law': self.settings.law, **self.counts,
                  'watchdog_trips': watchdog.trips, 'watchdog_zeroed': watchdog.zeroed,
                  'saturated': self.controller.saturated,
                  'last_stamp_ns': self._last_stamp if self._last_stamp is not None else -1}
        status.values = [KeyValue(key=key, value=str(value)) for key, value in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)


def _realtime(priority: int) -> str:
    """Put every thread of this process under SCHED_FIFO at ``priority``; say what was done."""
    if priority <= 0:
        return 'normal scheduler'
    done, refused = 0, None
    for task in os.listdir('/proc/self/task'):
        try:
            os.sched_setscheduler(int(task), os.SCHED_FIFO, os.sched_param(priority))
            done += 1
        except (PermissionError, ProcessLookupError, OSError) as err:
            refused = err
    if not done:
        return f'normal scheduler (SCHED_FIFO refused: {refused})'
    return f'SCHED_FIFO priority {priority} on {done} threads'


class _PolledGroup(CallbackGroup):
    """A callback group the executor never runs: the controller takes those messages itself."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False


def _never_called(msg) -> None:  # pragma: no cover - the executor never runs polled entities
    raise AssertionError('a polled subscription was executed')


def main(args: list[str] | None = None) -> int:
    """Run the ``ride7dof_controller`` node until stopped; return its exit code."""
    try:
        rclpy.init(args=args)
    except Exception as err:  # rclpy raises its own errors for bad --ros-args
        print(f'{NODE_NAME}: error: cannot initialise ROS: {err}', file=sys.stderr)
        return EXIT_CONFIG
    node = None
    code = 0
    try:
        node = ControllerNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except Ride7dofError as err:
        print(f'{NODE_NAME}: error: {" ".join(str(err).split())}', file=sys.stderr)
        code = EXIT_CONFIG
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                node._diagnose()  # the last counts
            except Exception:  # noqa: BLE001 - the context may be shut down already
                pass
            print(f'{NODE_NAME}: {node.summary()}', file=sys.stderr)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
