# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The real-time ride simulator node ``ride7dof_sim``.

The node simulates a vehicle of any layout (``vehicle.layout``: ``full``, ``half_pitch``,
``half_roll``, ``quarter``) and has topics for that layout's corners only: its inputs hold one
value per corner, its accelerometers are ``accel/sprung/<c>`` and ``accel/unsprung/<c>``, the
body IMU is published where the layout has one (not for a quarter car, whose body does not
rotate), and ``sensors.displacement`` adds the displacement sensors (``sensor_msgs/JointState``,
one joint per corner, :mod:`ride7dof_ros.io.topics`).

The main thread runs the model at a fixed step locked to absolute deadlines
(:class:`~ride7dof_ros.ros.pacing.Pacer`) and publishes every sample. An executor spins in its own
thread for the node's services (parameters). The two input subscriptions are left out of it
(:class:`_PolledGroup`): at every step the loop takes whatever they have queued, validates it and
keeps the latest value (:class:`~ride7dof_ros.ros.inputs.InputChannel`), which costs about a
microsecond when nothing came, and no executor pass (~150 us, one message each) runs inside the
loop. Parameters are read once into a :class:`~ride7dof_ros.ros.config.SimConfig`.

Load shedding: input can never cost more than a bounded share of a step. The input
subscriptions keep the last :data:`INPUT_DEPTH` messages per topic (reliable, keep last): a
flood beyond what the loop takes is overwritten inside DDS, where it costs no Python time; the
loop takes at most :data:`INPUT_BATCH` per topic and step, and stops taking once a step's input
has cost :data:`INPUT_BUDGET` of wall time (:data:`INPUT_BUDGET_LATE` when the step is already
due and the loop is catching up), a usual command's values are read
straight from its CDR bytes (:func:`~ride7dof_ros.io.cdr.plain_array`), and the messages
that were overwritten are counted from the publishers' sequence numbers
(:class:`~ride7dof_ros.ros.inputs.SequenceGaps`) as ``<topic>.dropped`` on ``/diagnostics``.
Only the newest valid value per topic and step is applied anyway. Each sensor group (IMU, body
accelerometers, wheel accelerometers, displacements) publishes every
``rate_hz / <group>_rate_hz``-th step,
stamped on the integration grid. ``realtime_priority`` runs the loop thread with SCHED_FIFO
where the system permits it (the log says whether it does).

Time: sample ``k`` is stamped ``start + k * dt``, where ``start`` is the wall-clock time
(``time.time_ns()``) when the loop starts. In real time (``real_time_factor`` 1) the stamps
therefore track wall time, lagging by the publication lag only; otherwise they run at the chosen
factor and ``/clock`` carries them for ``use_sim_time`` subscribers.

Each iteration ``k``, before the deadline of sample ``k``: read the latest inputs, which fix the
forces held over ``[t_k, t_k+1]`` and the road reached at ``t_k+1`` (linear in between), compute
the sensor readings at sample ``k`` (the accelerations with the forces just after ``t_k``, as the
offline simulator does), check the state and serialise every message of the sample; at the
deadline only hand them to DDS; then advance the model. So an input applies from the step after
the one being published when it arrived.

Numerical health: a state outside its physical range
(:func:`~ride7dof_ros.core.limits.state_limits`: heave from the mean road, roll, pitch, each wheel
from its road beyond what accepted roads can produce plus a margin; anything not finite) is
reported on ``/diagnostics`` (ERROR) and in the log, and handled by ``on_divergence``:
``reset`` puts the model back at rest on the current road, drops the actuator command (a new one
must come) and goes on; ``stop`` ends the node with exit code :data:`EXIT_DIVERGED`. NaN is never
published.

Stopping: at the end of ``duration``, on SIGINT or SIGTERM (a second one stops at once) or on
divergence with ``stop``, the node publishes a last ``/diagnostics`` report, waits until every
subscriber has acknowledged every message (:data:`ACK_TIMEOUT` at most), then stops its recorder
(SIGINT), so a recording holds every published sample.

Applied inputs: the node subscribes to ``road/wheel_heights`` and ``actuator/forces`` and never
publishes on them. What each step applied (after validation, limits and hold) goes out on
``applied/road_heights`` (every step) and ``applied/actuator_forces`` (every step from the first
non-zero force), ``std_msgs/msg/Float64MultiArray`` in corner order. That message type has no
header, so the first layout dimension's label carries the sample stamp
(``ride7dof_sim/applied@<stamp ns>``, :func:`~ride7dof_ros.io.cdr.applied_label`); nothing is
filtered by it. Playing a recording's input topics back into a node therefore re-drives it.

Recording: ``record_path`` starts the recorder (:mod:`ride7dof_ros.ros.recorder`) in a process of
its own; the node passes it the serialised sensor and applied-input messages through a pipe
(:mod:`ride7dof_ros.io.feed`, :data:`FEED_PERIOD`), written without blocking after each step's
publication, and the recorder takes the input commands, the speed and the reports over DDS.
"""

from __future__ import annotations

import array
import dataclasses
import math
import os
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

# One BLAS thread for the node (and the recorder it starts): OpenBLAS's threads only compete
# with the loop for this machine's cores, and made small matrix products 20-40x slower under
# load. OpenBLAS reads this once, when numpy first loads, so it must come before any import of
# numpy; ``ride7dof_sim`` and ``python -m ride7dof_ros.ros.node`` import this module first. An
# explicit OPENBLAS_NUM_THREADS is kept.
if 'OPENBLAS_NUM_THREADS' not in os.environ:
    os.environ['OPENBLAS_NUM_THREADS'] = '1'

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import CallbackGroup
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray

from ride7dof_ros.core.layout import BODY_COORDINATES
from ride7dof_ros.core.limits import checked, state_limits, state_problem
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.sensors import IMU_CHANNELS, orientation_quaternion
from ride7dof_ros.core.simulation import Stepper
from ride7dof_ros.errors import ParameterError, Ride7dofError
from ride7dof_ros.io import topics
from ride7dof_ros.io.cdr import ImuBytes, applied_label, array_bytes, cdr_problem, plain_array
from ride7dof_ros.io.feed import FeedWriter
from ride7dof_ros.ros.config import (
    PARAMETER_NAMES,
    PARAMETERS,
    SENSOR_GROUPS,
    SimConfig,
    config_from_parameters,
    defaults,
    layout_defaults,
)
from ride7dof_ros.ros.inputs import InputChannel, SequenceGaps
from ride7dof_ros.ros.pacing import Pacer

NODE_NAME = 'ride7dof_sim'
#: Exit codes: bad configuration, model diverged with ``on_divergence:=stop``.
EXIT_CONFIG = 2
EXIT_DIVERGED = 3
#: How long the node waits for a recorder to subscribe before it starts (s).
RECORDER_WAIT = 15.0
#: Longest wait at the end for every subscriber to acknowledge the last messages (s, in all).
#: A sample lost on a loaded machine is repaired only after the writer's next heartbeat, which
#: Fast DDS sends every 3 s by default: the wait must outlast a few of them.
ACK_TIMEOUT = 10.0
#: The wait goes in slices this long (s), so that a second stop signal still ends it at once.
ACK_SLICE = 0.1
#: History of the sensor and applied-input publishers (s of samples, reliable, keep last): a
#: subscriber that other processes hold back this long (the recorder, whose own queue holds 5 s)
#: still gets every sample once it runs again; older unacknowledged samples are overwritten.
PUBLISH_HISTORY = 5.0
#: Most samples kept per publisher, whatever the rate.
MAX_HISTORY = 20_000
#: The recorder started with ``record_path`` takes the sensor samples through a pipe
#: (:mod:`ride7dof_ros.io.feed`), written this often (s of samples): one write and one wake-up
#: of the recorder for ten steps at 1 kHz, instead of a DDS message per topic and step. The feed
#: keeps :data:`PUBLISH_HISTORY` of samples for a recorder held back.
FEED_PERIOD = 0.01
#: Queue depth of the input subscriptions (keep last): 1 s (``max_lag``) of a 500 Hz command
#: stream, so a loop held back that long still counts every command; older messages of a flood are
#: overwritten inside DDS, which costs no time in the loop, and are counted as dropped.
INPUT_DEPTH = 500
#: Most messages taken per input topic and step: a 20 kHz stream per topic at 1 kHz. A backlog
#: after a stall drains over the next steps.
INPUT_BATCH = 20
#: Longest time (s) the loop spends taking input messages in a step that is still ahead of its
#: deadline, shared equally by the input topics. A message costs 4-8 us on a quiet machine but
#: 10-25 us of wall time on a loaded one, where 2 x :data:`INPUT_BATCH` messages took 0.4-0.8
#: ms of every step and a loop held back by an unpaced flood could never catch up (it skipped
#: 1000-2000 steps; ``bench/fuzz_load.py``): the count alone does not bound the time.
INPUT_BUDGET = 0.0002
#: The same for a step whose deadline has already passed (the loop is catching up): input then
#: waits in its queues (a flood is overwritten there and counted as dropped), so that catching
#: up costs little more than the model and the publication.
INPUT_BUDGET_LATE = 0.00003


def _time(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _value(value):
    return tuple(value) if isinstance(value, (list, tuple, array.array)) else value


#: ROS parameter types of :attr:`~ride7dof_ros.ros.config.ParamSpec.kind`.
_KINDS = {'bool': Parameter.Type.BOOL, 'integer': Parameter.Type.INTEGER,
          'double': Parameter.Type.DOUBLE, 'string': Parameter.Type.STRING,
          'double_array': Parameter.Type.DOUBLE_ARRAY}


def _as_declared(given: Parameter | None, kind: Parameter.Type) -> Parameter | None:
    """Return an override with integers turned into the doubles ``kind`` takes."""
    if given is None:
        return None
    if kind == Parameter.Type.DOUBLE and given.type_ == Parameter.Type.INTEGER:
        return Parameter(given.name, value=float(given.value))
    if kind == Parameter.Type.DOUBLE_ARRAY and given.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(given.name, value=[float(v) for v in given.value])
    return given


class SimNode(Node):
    """
    The simulator node: parameters, publishers, subscriptions and the paced loop.

    Parameters
    ----------
    stop : threading.Event, optional
        Set (by :func:`main`'s SIGINT and SIGTERM handler) to end the loop cleanly: the last
        report on ``/diagnostics``, every subscriber's acknowledgement of the last messages
        (:data:`ACK_TIMEOUT` at most), then the recorder is stopped.
    **kwargs
        Passed to :class:`rclpy.node.Node`.

    Raises :class:`~ride7dof_ros.errors.Ride7dofError` from the constructor when a parameter
    is invalid.
    """

    def __init__(self, stop: threading.Event | None = None, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._stop = stop if stop is not None else threading.Event()
        self._flushed = False
        self.config: SimConfig = config_from_parameters(self._declare_parameters())
        self.add_on_set_parameters_callback(self._on_set_parameters)
        cfg = self.config
        if cfg.record_path:
            path = Path(cfg.record_path)
            if path.exists():
                raise ParameterError(f'record_path {path} already exists; refusing to '
                                     f'overwrite a recording')
            if not path.absolute().parent.is_dir():
                raise ParameterError(f'record_path {path}: folder {path.absolute().parent} '
                                     f'does not exist')
        depth = max(10, min(int(PUBLISH_HISTORY * cfg.rate_hz), MAX_HISTORY))
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
        layout = cfg.vehicle.layout
        self.channels = cfg.layout.channel_names(layout)
        #: ``(topic, message type, frame id, channels)`` of every sensor topic, in order.
        self.sensor_topics = topics.sensor_topics(layout, self.channels)
        self._sensor_pubs = [
            self.create_publisher(JointState if msgtype == topics.JOINT_TYPE else Imu, topic, qos)
            for topic, msgtype, _, _ in self.sensor_topics]
        # What each step applied, on topics of their own: the node only subscribes to its
        # input topics, so a replayed recording's inputs re-drive it.
        self._road_pub = self.create_publisher(Float64MultiArray, topics.APPLIED_ROAD, qos)
        self._force_pub = self.create_publisher(Float64MultiArray, topics.APPLIED_FORCES, qos)
        # Ground truth (ground_truth.*): None when switched off.
        self._odom_pub = (self.create_publisher(Odometry, topics.ODOM, qos)
                          if cfg.odom else None)
        self._joints_pub = (self.create_publisher(JointState, topics.JOINT_STATES, qos)
                            if cfg.joint_states else None)
        self._loads_pub = (self.create_publisher(Float64MultiArray, topics.TIRE_LOADS, qos)
                           if cfg.tire_loads else None)
        self._speed_pub = self.create_publisher(Float64, topics.SPEED, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._clock_pub = (self.create_publisher(Clock, topics.CLOCK, 10)
                           if cfg.clock_published else None)
        corners = cfg.vehicle.corners
        self.road_in = InputChannel(topics.ROAD, cfg.max_road_height, cfg.warn_period,
                                    corners=corners)
        self.force_in = InputChannel(topics.FORCES, cfg.max_force, cfg.warn_period,
                                     timeout=cfg.actuator_timeout, corners=corners)
        #: Wall time (ns) the loop spent taking input messages (``input_time_s`` on
        #: /diagnostics).
        self.input_ns = 0
        polled = _PolledGroup()
        input_qos = QoSProfile(depth=INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                               history=HistoryPolicy.KEEP_LAST)
        self._inputs = [
            (self.create_subscription(Float64MultiArray, topic, _never_called, input_qos,
                                      callback_group=polled, raw=True), channel, SequenceGaps())
            for topic, channel in ((topics.ROAD, self.road_in), (topics.FORCES, self.force_in))]
        self._build_messages()
        self._build_truth()
        self._has_truth = any(pub is not None for pub in (self._odom_pub, self._joints_pub,
                                                          self._loads_pub))
        self._recorder: subprocess.Popen | None = None
        #: The pipe of sensor messages to the recorder (:mod:`ride7dof_ros.io.feed`).
        self._feed: FeedWriter | None = None
        self._truth_pubs = [pub for pub in (self._odom_pub, self._joints_pub, self._loads_pub)
                            if pub is not None]
        self._fed = {id(pub): pub.topic_name
                     for pub in (*self._sensor_pubs, self._road_pub, self._force_pub,
                                 *self._truth_pubs)}
        self._feed_batch = max(1, int(round(FEED_PERIOD * cfg.rate_hz)))
        self._executor: SingleThreadedExecutor | None = None
        self._spin_thread: threading.Thread | None = None
        self.divergences = 0
        self.last_problem = ''
        self.limits: tuple[float, ...] = ()
        self._closed = False

    # -- parameters and inputs -------------------------------------------------------------

    def _declare_parameters(self) -> dict:
        """
        Declare every parameter (read-only, typed, with its range) and return the values.

        Each parameter has the type of its default (:attr:`ParamSpec.kind`) and, for a number
        with a :attr:`ParamSpec.range`, that range in its descriptor, so ``ros2 param describe``
        shows what the node accepts; a value of another type or out of range is refused with a
        :class:`~ride7dof_ros.errors.ParameterError` naming it (an integer for a double is
        taken as the double).

        ``vehicle.layout`` comes first: the other parameters are declared with that layout's
        defaults (:func:`~ride7dof_ros.ros.config.layout_defaults`), so ``ros2 param get``
        shows the values the node uses; a ``vehicle.*`` parameter the layout does not take is
        declared unset (None), and :func:`~ride7dof_ros.ros.config.config_from_parameters`
        refuses it when it was given.
        """
        def declare(name: str, default) -> object:
            spec = specs[name]
            kind = _KINDS[spec.kind]
            descriptor = ParameterDescriptor(description=spec.description, read_only=True,
                                             type=kind.value)
            if spec.range is not None:
                low, high = spec.range
                if spec.kind == 'integer':
                    descriptor.integer_range = [IntegerRange(from_value=int(low),
                                                             to_value=int(high), step=1)]
                else:
                    descriptor.floating_point_range = [FloatingPointRange(
                        from_value=float(low), to_value=float(high), step=0.0)]
            given = _as_declared(overrides.get(name), kind)
            if given is not None:
                overrides[name] = given
            try:
                param = self.declare_parameter(name, kind if default is None else default,
                                               descriptor)
            except InvalidParameterTypeException as err:
                raise ParameterError(f'parameter {name!r} must be of type {spec.kind}, got '
                                     f'{_value(given.value)!r}') from err
            except InvalidParameterValueException as err:
                low, high = spec.range if spec.range is not None else (None, None)
                raise ParameterError(f'parameter {name!r} must be from {low:g} to {high:g}, '
                                     f'got {_value(given.value)!r}') from err
            return _value(param.value)

        # An integer given for a double (``-p rate_hz:=500``) is taken as that double: rclpy
        # keeps the overrides of a node in this attribute until they are declared.
        overrides = getattr(self, '_parameter_overrides', {})

        specs = {spec.name: spec for spec in PARAMETERS}
        layout = declare('vehicle.layout', specs['vehicle.layout'].default)
        try:
            declared = layout_defaults(layout)
        except Ride7dofError:  # config_from_parameters names the bad layout
            declared = defaults()
        return {name: layout if name == 'vehicle.layout' else declare(name, declared[name])
                for name in PARAMETER_NAMES}

    def _on_set_parameters(self, params) -> SetParametersResult:
        for param in params:
            if param.name in PARAMETER_NAMES:
                return SetParametersResult(
                    successful=False,
                    reason=f'parameter {param.name!r} is read once at start-up and cannot '
                           f'change while {NODE_NAME} runs; restart it with '
                           f'-p {param.name}:=VALUE')
        return SetParametersResult(successful=True)

    def _poll_inputs(self, budget: float = INPUT_BUDGET) -> None:
        """
        Take queued input messages (without the executor), validate and store them.

        Each topic takes at most :data:`INPUT_BATCH` messages and, after the first, stops once
        its share of ``budget`` (s of wall time, shared equally by the topics) is spent; what is
        left waits in its queue for the next step.
        """
        clock = time.monotonic_ns
        begin = clock()
        share = int(budget * 1e9 / len(self._inputs))
        for sub, channel, gaps in self._inputs:
            handle = sub.handle
            end = clock() + share
            for _ in range(INPUT_BATCH):
                with handle:
                    taken = handle.take_message(Float64MultiArray, True)
                if taken is None:
                    break
                raw, info = taken
                now = clock()
                lost = gaps.add(info.get('publication_sequence_number'))
                if lost:
                    channel.drop(lost)
                warning = _offer(channel, raw, now)
                if warning:
                    self.get_logger().warning(warning)
                if clock() > end:
                    break
        self.input_ns += clock() - begin

    # -- messages ---------------------------------------------------------------------------

    def _build_messages(self) -> None:
        """
        Build the serialised template of every sensor topic and what fills it at each sample.

        ``self._outputs`` holds, per sensor topic in publication order, its group (index in
        :data:`SENSOR_GROUPS`), its kind (:data:`_IMU`, :data:`_AXIS`, :data:`_JOINTS`), its
        publisher, its template and where its channels are in the readings: ``lo:hi``, as the
        readings are in canonical channel order
        (:func:`~ride7dof_ros.core.sensors.layout_channels`), in which every topic's channels
        follow each other.
        """
        noise = self.config.noise
        accel_var = noise.accel_std ** 2 if noise is not None else 0.0
        gyro_var = noise.gyro_std ** 2 if noise is not None else 0.0
        unavailable = np.array([-1.0] + [0.0] * 8)
        self._outputs: list[tuple[int, int, object, object, int, int]] = []
        for (topic, msgtype, frame, chans), pub in zip(self.sensor_topics, self._sensor_pubs):
            lo = self.channels.index(chans[0])
            hi = lo + len(chans)
            if self.channels[lo:hi] != chans:
                raise Ride7dofError(f'the channels of {topic} are not in canonical order: '
                                    f'{", ".join(self.channels)}')
            group = SENSOR_GROUPS.index(topics.sensor_group(topic))
            if msgtype == topics.JOINT_TYPE:
                kind, template = _JOINTS, JointBytes(chans)
            elif topic == topics.IMU:
                imu = Imu()
                imu.header.frame_id = frame
                imu.linear_acceleration_covariance = np.diag([accel_var] * 3).ravel()
                imu.angular_velocity_covariance = np.diag([gyro_var] * 3).ravel()
                kind, template = _IMU, ImuBytes(serialize_message(imu))
                if chans != IMU_CHANNELS:
                    raise Ride7dofError(f'{topic} carries {", ".join(IMU_CHANNELS)}, not '
                                        f'{", ".join(chans)}')
            else:
                msg = Imu()
                msg.header.frame_id = frame
                msg.orientation.w = 1.0
                msg.orientation_covariance = unavailable
                msg.angular_velocity_covariance = unavailable
                msg.linear_acceleration_covariance = np.diag(  # x, y: not measured
                    [topics.UNMEASURED_VARIANCE, topics.UNMEASURED_VARIANCE, accel_var]).ravel()
                kind, template = _AXIS, ImuBytes(serialize_message(msg))
            self._outputs.append((group, kind, pub, template, lo, hi))

    def _build_truth(self) -> None:
        """
        Build the ground-truth templates and what fills them from the state.

        From the layout's model: the body coordinates (``z_b``, ``phi``, ``theta``, those the
        layout has) and the wheels' in the state, the corner map ``z_s = T q_body``, the static
        tire loads and the tire stiffness and damping.
        """
        cfg = self.config
        model = RideModel(cfg.vehicle)
        body = cfg.vehicle.layout_spec.body
        self._n_body, self._n_q = len(body), model.n_q
        self._body_index = tuple(body.index(name) if name in body else None
                                 for name in BODY_COORDINATES)
        self._corner_map = np.ascontiguousarray(model.corner_map)
        self._static_load = model.static_loads()['tire_force']
        self._kt, self._ct = cfg.vehicle.kt, cfg.vehicle.ct
        # the same in Python floats for the loop (numpy costs ~1 us an operation on 4 values)
        self._corners_py = tuple(zip(self._corner_map.tolist(), self._static_load.tolist(),
                                     self._kt.tolist(), self._ct.tolist()))
        self._odom_bytes = self._joint_bytes = None
        if self._odom_pub is not None:
            msg = Odometry()
            msg.header.frame_id = topics.ODOM_FRAME
            msg.child_frame_id = topics.BASE_FRAME
            pose, twist = msg.pose.pose, msg.twist.twist
            probes = _probes(11)
            (pose.position.z, pose.orientation.x, pose.orientation.y, pose.orientation.z,
             pose.orientation.w, twist.linear.x, twist.linear.y, twist.linear.z,
             twist.angular.x, twist.angular.y, twist.angular.z) = probes
            self._odom_bytes = PatchedBytes(msg, probes, topics.ODOM_TYPE)
        if self._joints_pub is not None:
            corners = cfg.vehicle.corners
            msg = JointState()
            msg.name = [topics.suspension_joint(c) for c in corners]
            probes = _probes(2 * len(corners))
            msg.position = probes[:len(corners)]
            msg.velocity = probes[len(corners):]
            self._joint_bytes = PatchedBytes(msg, probes, topics.JOINT_TYPE)

    def _truth_frames(self, stamp_ns: int, stepper: Stepper) -> list[tuple[object, bytes]]:
        """
        Return the serialised ground-truth messages of the current sample.

        ``odom``: heave, roll, pitch (0 for a coordinate the layout lacks), the orientation
        quaternion (x, y, z, w) of ``R = R_y(pitch) R_x(roll)`` (as :func:`orientation_quaternion`
        has it), and the body's linear and angular velocity in ``base_link`` (the child frame, as
        nav_msgs/Odometry has it): ``R^T (0, 0, dz)`` and ``(droll, cos(roll) dpitch,
        -sin(roll) dpitch)``. ``joint_states``: the travel ``z_u - z_s`` from static
        (compression +) and its rate per corner. ``tire/loads``: the static load plus
        ``K_t (z_r - z_u) + C_t (dz_r - dz_u)`` per corner (N). In Python floats: numpy costs
        about a microsecond an operation on four values.
        """
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        x = stepper.x.tolist()
        nb, nq = self._n_body, self._n_q
        body, rates = x[:nb], x[nq:nq + nb]
        frames = []
        if self._odom_bytes is not None:
            (z, roll, pitch), (dz, droll, dpitch) = (
                [0.0 if i is None else values[i] for i in self._body_index]
                for values in (body, rates))
            cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
            hr, hp = 0.5 * roll, 0.5 * pitch
            chr_, shr, chp, shp = math.cos(hr), math.sin(hr), math.cos(hp), math.sin(hp)
            frames.append((self._odom_pub, self._odom_bytes.fill(sec, nanosec, (
                z, shr * chp, chr_ * shp, -shr * shp, chr_ * chp,
                -sp * dz, sr * cp * dz, cr * cp * dz, droll, cr * dpitch, -sr * dpitch))))
        if self._joint_bytes is not None or self._loads_pub is not None:
            travel, travel_rate, loads = [], [], []
            road, road_rate = stepper.road.tolist(), stepper.road_rate.tolist()
            for i, (row, static, kt, ct) in enumerate(self._corners_py):
                z_u, dz_u = x[nb + i], x[nq + nb + i]
                travel.append(z_u - sum(t * q for t, q in zip(row, body)))
                travel_rate.append(dz_u - sum(t * q for t, q in zip(row, rates)))
                loads.append(static + kt * (road[i] - z_u) + ct * (road_rate[i] - dz_u))
            if self._joint_bytes is not None:
                frames.append((self._joints_pub,
                               self._joint_bytes.fill(sec, nanosec, travel + travel_rate)))
            if self._loads_pub is not None:
                frames.append((self._loads_pub, array_bytes(applied_label(stamp_ns), loads)))
        return frames

    def _frames(self, stamp_ns: int, due: tuple[bool, bool, bool], y: np.ndarray | None,
                quat: np.ndarray | None, road: np.ndarray, forces: np.ndarray,
                forces_active: bool) -> list[tuple[object, bytes]]:
        """
        Return the serialised messages of one sample, with their publishers, in publishing order.

        Built before the sample's deadline, so that at the deadline only the hand-over to DDS
        remains: the body IMU first, then the accelerometers, then the displacement sensors, then
        the applied inputs. ``due`` says which sensor groups (:data:`SENSOR_GROUPS`) publish at
        this step; ``y`` and ``quat`` may be None when none does.
        """
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        frames: list[tuple[object, bytes]] = []
        if y is not None:
            values = y.tolist()
            for group, kind, pub, template, lo, hi in self._outputs:
                if not due[group]:
                    continue
                if kind == _AXIS:
                    frames.append((pub, template.single_axis(sec, nanosec, values[lo])))
                elif kind == _IMU:
                    frames.append((pub, template.imu(sec, nanosec, quat.tolist(),
                                                     values[lo + 3:hi], values[lo:lo + 3])))
                else:
                    frames.append((pub, template.joints(sec, nanosec, values[lo:hi])))
        label = applied_label(stamp_ns)
        frames.append((self._road_pub, array_bytes(label, road.tolist())))
        if forces_active:
            frames.append((self._force_pub, array_bytes(label, forces.tolist())))
        return frames

    # -- recorder and executor --------------------------------------------------------------

    def _start_recorder(self) -> None:
        path = str(Path(self.config.record_path).absolute())
        cmd = [sys.executable, '-m', 'ride7dof_ros.ros.recorder', '--out', path,
               '--namespace', self.get_namespace(), '--layout', self.config.vehicle.layout]
        if self.config.record_diagnostics:
            cmd.append('--diagnostics')
        truth = [name for name, pub in ((topics.ODOM, self._odom_pub),
                                        (topics.JOINT_STATES, self._joints_pub),
                                        (topics.TIRE_LOADS, self._loads_pub)) if pub is not None]
        if truth:  # recorded too, through the feed
            cmd += ['--also', *truth]
        self.get_logger().info(f'recording to {path}')
        # The sensor samples go through a pipe, the inputs and reports through DDS.
        read_end, write_end = os.pipe()
        cmd += ['--feed', str(read_end)]
        # Its own process group: a Ctrl-C at the terminal reaches only the node, which stops
        # the recorder after its last samples, with one signal.
        try:
            self._recorder = subprocess.Popen(cmd, env=dict(os.environ), process_group=0,
                                              pass_fds=(read_end,))
        finally:
            os.close(read_end)
        self._feed = FeedWriter(write_end, batch=self._feed_batch,
                                max_pending=max(1, int(PUBLISH_HISTORY * self.config.rate_hz)
                                                // self._feed_batch))
        pubs = [self._speed_pub]  # the sensors and the applied inputs go through the feed
        if not self._wait_for_subscribers(RECORDER_WAIT, pubs) and self._running():
            if self._recorder.poll() is not None:
                self.get_logger().error(f'the recorder exited with code '
                                        f'{self._recorder.returncode}; running without a '
                                        f'recording')
            else:
                self.get_logger().warning('the recorder has not subscribed to every topic '
                                          'yet; starting anyway')

    def _wait_for_subscribers(self, timeout: float, pubs: list) -> bool:
        """
        Wait until every publisher of ``pubs`` has a subscriber; False on timeout or exit.

        The inputs are taken meanwhile, so that what a publisher sends before the loop starts is
        counted too (a message is counted as dropped only after one of its publisher's came).
        """
        end = time.monotonic() + timeout
        while time.monotonic() < end and self._running():
            self._poll_inputs()
            if self._recorder is not None and self._recorder.poll() is not None:
                return False
            try:
                if all(pub.get_subscription_count() > 0 for pub in pubs):
                    return True
            except Exception:  # rclpy's RCLError once a signal has shut the context down
                if self.context.ok():
                    raise
                return False
            time.sleep(0.02)
        return False

    def _running(self) -> bool:
        return self.context.ok() and not self._stop.is_set()

    def _all_publishers(self) -> list:
        truth = [pub for pub in (self._odom_pub, self._joints_pub, self._loads_pub)
                 if pub is not None]
        return [*self._sensor_pubs, self._road_pub, self._force_pub, *truth,
                self._speed_pub, self._diag_pub] + ([self._clock_pub] if self._clock_pub else [])

    def _flush(self) -> None:
        """Wait (once, :data:`ACK_TIMEOUT` at most) until every subscriber has every message."""
        if self._flushed or not self.context.ok():
            return
        self._flushed = True
        pending = self._all_publishers()
        end = time.monotonic() + ACK_TIMEOUT
        piece = Duration(nanoseconds=int(ACK_SLICE * 1e9))
        try:
            while pending and time.monotonic() < end:
                pending = [pub for pub in pending if not pub.wait_for_all_acked(piece)]
        except Exception:  # rclpy's RCLError once the context is shut down
            if self.context.ok():
                raise
            return
        if pending:
            self.get_logger().warning(
                f'not every subscriber acknowledged the last messages within {ACK_TIMEOUT:g} s '
                f'on {", ".join(pub.topic_name for pub in pending)}; they may miss them')

    def _stop_recorder(self) -> None:
        rec, self._recorder = self._recorder, None
        feed, self._feed = self._feed, None
        if feed is not None:  # every sample, then the end of the pipe, before the signal
            feed.close(ACK_TIMEOUT)
            if feed.lost:
                self.get_logger().warning(
                    f'{sum(feed.lost.values())} sensor samples did not reach the recorder '
                    f'(it was held back for longer than {PUBLISH_HISTORY:g} s)')
        if rec is None or rec.poll() is not None:
            return
        self._flush()  # the recorder has the last samples before it is told to stop
        for sig, wait in ((signal.SIGINT, 20.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            rec.send_signal(sig)
            try:
                rec.wait(wait)
                return
            except subprocess.TimeoutExpired:
                self.get_logger().warning(f'the recorder did not stop on {sig.name}')

    def _start_executor(self) -> None:
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self)

        def spin() -> None:
            try:
                self._executor.spin()
            except (ExternalShutdownException, KeyboardInterrupt):
                pass

        self._spin_thread = threading.Thread(target=spin, name='ride7dof_executor', daemon=True)
        self._spin_thread.start()

    def close(self) -> None:
        """Stop the executor thread and the recorder (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=1.0)
        if self._spin_thread is not None:
            self._spin_thread.join(timeout=2.0)
        self._stop_recorder()

    # -- the loop ---------------------------------------------------------------------------

    def run(self) -> int:
        """Run the simulation until stopped or ``duration``; return the exit code."""
        run = self._prepare_run()
        if not self._start_outputs():
            return 0  # stopped by a signal while waiting
        self._start_executor()
        self._set_priority(run.pacer)
        self._log_start(run)
        code = self._loop(run)
        self._finish(run)
        return code

    def _prepare_run(self) -> _Run:
        """Tabulate the scenario; build the model, its limits, the noise and the pacer."""
        cfg = self.config
        params = cfg.vehicle
        n_scn = int(round(cfg.scenario.duration * cfg.rate_hz)) + 1
        t_scn = np.arange(n_scn) / cfg.rate_hz
        scn_road = np.atleast_2d(cfg.scenario.wheel_heights(t_scn, params.wheelbase,
                                                            params.layout))
        # The scenario's own road may be higher than external ones may be.
        self.limits = state_limits(params, max(cfg.max_road_height,
                                               float(np.abs(scn_road).max())))
        stepper = Stepper(params, cfg.rate_hz, cfg.layout, scn_road[0])
        body = params.layout_spec.body
        zero = np.zeros(len(params.corners))
        zero.flags.writeable = False
        return _Run(
            scn_road=scn_road,
            scn_forces=np.atleast_2d(cfg.scenario.forces(t_scn, params.layout)),
            stepper=stepper,
            pacer=Pacer(cfg.rate_hz, cfg.real_time_factor, cfg.wait_strategy, cfg.spin_margin,
                        cfg.max_lag),
            noise=(cfg.noise.generator(stepper.channels) if cfg.noise is not None
                   else None),
            k_end=int(round(cfg.duration * cfg.rate_hz)) if cfg.duration > 0 else None,
            speed_every=max(1, int(round(cfg.speed_period * cfg.rate_hz))),
            step_ns=1e9 / cfg.rate_hz,
            every=tuple(cfg.every(group) for group in SENSOR_GROUPS),
            diag_period_ns=int(cfg.diagnostics_period * 1e9),
            zero=zero,
            angles=(body.index('phi') if 'phi' in body else None,
                    body.index('theta') if 'theta' in body else None))

    def _start_outputs(self) -> bool:
        """Start the recorder and wait for subscribers as configured; False when stopped."""
        cfg = self.config
        if cfg.record_path:
            self._start_recorder()
        if cfg.wait_for_subscribers > 0 and not self._wait_for_subscribers(
                cfg.wait_for_subscribers, self._sensor_pubs[:1]) and self._running():
            self.get_logger().warning(f'{self.sensor_topics[0][0]} has no subscriber after '
                                      f'{cfg.wait_for_subscribers:g} s; starting anyway')
        return self._running()

    def _set_priority(self, pacer: Pacer) -> None:
        """
        Run this (the loop's) thread with SCHED_FIFO when asked and permitted; log either.

        Not for an unpaced loop (``real_time_factor`` 0), which never waits: at SCHED_FIFO it
        would hold a core against every other process. A paced one at SCHED_FIFO spins at most
        :data:`~ride7dof_ros.ros.pacing.FIFO_SPIN_MARGIN` before each deadline
        (:meth:`~ride7dof_ros.ros.pacing.Pacer.use_realtime_priority`): the scheduler preempts
        a normal thread for it as soon as its sleep ends, and a longer spin at that priority
        would take a core from every other process.
        """
        priority = self.config.realtime_priority
        if not priority:
            return
        log = self.get_logger()
        if not pacer.paced:
            log.info(f'realtime_priority {priority}: not taken at real_time_factor 0 (a loop '
                     f'that never waits would hold a core at SCHED_FIFO)')
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError) as err:  # EPERM without CAP_SYS_NICE or rtprio limit
            log.info(f'realtime_priority {priority}: this system does not permit SCHED_FIFO for '
                     f'the loop ({err}); running with the normal scheduler (allow it with an '
                     f'rtprio limit in /etc/security/limits.conf or CAP_SYS_NICE)')
            return
        pacer.use_realtime_priority()
        waits = ''
        if pacer.strategy != 'sleep':
            waits = (f'; wait_strategy {self.config.wait_strategy} spins only the last '
                     f'{pacer.spin_margin_ns / 1e3:g} us before each deadline at this priority')
        log.info(f'the loop thread runs with SCHED_FIFO priority {priority}{waits}')

    def _log_start(self, run: _Run) -> None:
        cfg = self.config
        rates = ''
        if any(every != 1 for every in run.every):
            rates = '; publishing ' + ', '.join(
                f'{group} at {cfg.rate_hz / every:g} Hz'
                for group, every in zip(SENSOR_GROUPS, run.every))
        self.get_logger().info(
            f'running {cfg.scenario.name} at {cfg.rate_hz:g} Hz, real-time factor '
            f'{cfg.real_time_factor:g}, wait {cfg.wait_strategy}'
            + (f', for {cfg.duration:g} s' if run.k_end is not None else '') + rates
            + (f'; layout {cfg.vehicle.layout}' if cfg.vehicle.layout != 'full' else ''))

    def _loop(self, run: _Run) -> int:
        """Step, publish and report until the end, a stop or a divergence; return the code."""
        run.start_ns = time.time_ns()
        t0 = run.pacer.start()
        run.diag = _DiagnosticsState(t0, os.times())
        run.next_diag = t0 + run.diag_period_ns
        code = 0
        k = 0
        context = self.context
        stop = self._stop
        k_end = run.k_end
        stepper = run.stepper
        pacer = run.pacer
        while context.ok() and not stop.is_set() and (k_end is None or k <= k_end):
            self._poll_inputs(INPUT_BUDGET if pacer.behind(k) < 0.0 else INPUT_BUDGET_LATE)
            now = time.monotonic_ns()
            road_next, forces = self._step_inputs(run, k, now)
            forces, diverged = self._check_state(run, k, forces)
            if diverged:
                code = EXIT_DIVERGED
                break
            if not run.pacer.skip(k) and not self._publish_sample(run, k, forces):
                break  # the context was shut down while publishing
            stepper.step(road_next)
            if now >= run.next_diag:
                self._report(run, k, now)
            k += 1
        run.k = k
        return code

    def _step_inputs(self, run: _Run, k: int, now: int) -> tuple[np.ndarray, np.ndarray]:
        """Return the road reached at step ``k + 1`` and the forces held over the step."""
        ext_road = self.road_in.latest(now)
        if ext_road is not None:
            run.external_road = True
            road_next = ext_road
        else:
            road_next = run.scn_road[min(k + 1, len(run.scn_road) - 1)]
        forces = run.scn_forces[k] if k < len(run.scn_forces) else run.zero
        command = self.force_in.latest(now)
        if command is not None:
            forces = forces + command
        elif self.force_in.timeouts != run.timeouts:
            run.timeouts = self.force_in.timeouts
            self.get_logger().warning(
                f'no valid {topics.FORCES} command for {self.config.actuator_timeout:g} s: the '
                f'actuator forces drop to zero until the next one')
        run.forces_active = run.forces_active or bool(forces.any())
        run.stepper.set_forces(forces)
        return road_next, forces

    def _check_state(self, run: _Run, k: int, forces: np.ndarray) -> tuple[np.ndarray, bool]:
        """Handle a state outside its physical range; return the forces and whether to stop."""
        stepper = run.stepper
        problem = state_problem(stepper.x, stepper.road, self.limits,
                                self.config.vehicle.layout)
        if problem is None:
            return forces, False
        cfg = self.config
        self.divergences += 1
        self.last_problem = f'{problem} at t = {k / cfg.rate_hz:.4f} s'
        self.get_logger().error(
            f'model left its physical range: {self.last_problem}; '
            f'on_divergence={cfg.on_divergence}', throttle_duration_sec=1.0)
        if cfg.on_divergence == 'stop':
            return forces, True
        stepper.reset()
        stepper.set_forces(run.zero)  # reset() leaves four forces, whatever the layout
        self.force_in.clear()
        return run.zero, False

    def _publish_sample(self, run: _Run, k: int, forces: np.ndarray) -> bool:
        """Build sample ``k``, wait for its deadline, publish it; False if ROS was shut down."""
        stepper = run.stepper
        due = run.due(k)
        y = quat = None
        if any(due):
            y = stepper.outputs()
            if run.noise is not None:
                y = y + run.noise.sample()
            if due[0]:
                x = stepper.x
                roll, pitch = run.angles
                quat = orientation_quaternion(0.0 if roll is None else x[roll],
                                              0.0 if pitch is None else x[pitch])
        stamp_ns = run.start_ns + int(round(k * run.step_ns))
        frames = self._frames(stamp_ns, due, y, quat, stepper.road, forces, run.forces_active)
        if self._has_truth:
            frames += self._truth_frames(stamp_ns, stepper)
        if k % run.speed_every == 0:
            run.speed_msg.data = 0.0 if run.external_road else float(self.config.scenario.speed)
            # serialised now, like every message of the sample: at the deadline only publish
            frames.append((self._speed_pub, serialize_message(run.speed_msg)))
        if self._clock_pub is not None:
            run.clock_msg.clock = _time(stamp_ns)
            frames.append((self._clock_pub, serialize_message(run.clock_msg)))
        run.pacer.wait(k)
        try:
            for pub, data in frames:
                pub.publish(data)
        except Exception:  # rclpy's RCLError once a signal has shut the context down
            if self.context.ok():
                raise
            return False
        run.pacer.done(k)
        feed = self._feed
        if feed is not None:  # after the deadline's work: the recorder's copy can wait
            sent_ns, fed = time.time_ns(), self._fed
            for pub, data in frames:
                topic = fed.get(id(pub))
                if topic is not None:
                    feed.add(topic, data, sent_ns)
            feed.send()
        return True

    def _report(self, run: _Run, k: int, now: int) -> None:
        """Publish the periodic /diagnostics report and schedule the next one."""
        self._publish_diagnostics(run.diag, run.pacer, k, run.external_road)
        run.next_diag += run.diag_period_ns
        if run.next_diag < now:
            run.next_diag = now + run.diag_period_ns

    def _finish(self, run: _Run) -> None:
        """Publish the last report, wait for every subscriber's acknowledgement, log a summary."""
        k, pacer = run.k, run.pacer
        if self.context.ok():  # the last report, and every message to every subscriber
            self._publish_diagnostics(run.diag, pacer, k - 1, run.external_road)
            self._flush()
        summary = (f'stopped after {k} steps ({k / self.config.rate_hz:.3f} s simulated): late '
                   f'{pacer.late}, skipped {pacer.skipped}, divergences {self.divergences}')
        dropped = self.road_in.dropped + self.force_in.dropped
        if dropped:
            summary += f', input messages dropped {dropped}'
        if self.context.ok():
            self.get_logger().info(summary)
        else:  # the context was shut down from outside: rosout is gone
            print(f'{NODE_NAME}: {summary}', file=sys.stderr)

    # -- diagnostics ------------------------------------------------------------------------

    def _publish_diagnostics(self, diag: _DiagnosticsState, pacer: Pacer, k: int,
                             external_road: bool) -> None:
        cfg = self.config
        now = time.monotonic_ns()
        times = os.times()
        lag = [(h.percentile(50.0), h.percentile(99.0), h.max_ns / 1e3)
               for h in (pacer.window, pacer.wake_window, pacer.total, pacer.wake_total)]
        wall, rate = pacer.reset_window()
        cpu = ((times.user + times.system) - (diag.times.user + diag.times.system))
        sim_window = (k - diag.k) / cfg.rate_hz
        diag.k, diag.times = k, times
        elapsed = (now - pacer.t0) * 1e-9
        sim_time = k / cfg.rate_hz
        drift = sim_time - elapsed * cfg.real_time_factor if pacer.paced else 0.0
        timing = {
            'rate_hz': cfg.rate_hz, 'achieved_rate_hz': rate,
            'real_time_factor': cfg.real_time_factor,
            'achieved_real_time_factor': sim_window / wall if wall > 0 else 0.0,
            'wait_strategy': cfg.wait_strategy, 'steps': pacer.steps,
            'published_steps': pacer.published, 'late_steps': pacer.late,
            'skipped_steps': pacer.skipped, 'sim_time_s': sim_time, 'wall_time_s': elapsed,
            'drift_ms': drift * 1e3,
            'lag_p50_us': lag[0][0], 'lag_p99_us': lag[0][1], 'lag_max_us': lag[0][2],
            'wake_lag_p50_us': lag[1][0], 'wake_lag_p99_us': lag[1][1],
            'wake_lag_max_us': lag[1][2],
            'lag_p50_total_us': lag[2][0], 'lag_p99_total_us': lag[2][1],
            'lag_max_total_us': lag[2][2],
            'wake_lag_p50_total_us': lag[3][0], 'wake_lag_p99_total_us': lag[3][1],
            'wake_lag_max_total_us': lag[3][2],
            'cpu_percent': 100.0 * cpu / wall if wall > 0 else 0.0,
            'calm_waits': pacer.calm_waits,
        }
        new_late = pacer.late - diag.late
        new_skipped = pacer.skipped - diag.skipped
        diag.late, diag.skipped = pacer.late, pacer.skipped
        level = DiagnosticStatus.WARN if new_late or new_skipped else DiagnosticStatus.OK
        msg_timing = 'on time' if level == DiagnosticStatus.OK else \
            f'{new_late} late and {new_skipped} skipped steps since the last report'
        inputs: dict[str, object] = {'road_source': 'external' if external_road else 'scenario',
                                     'actuator_state': self.force_in.state(now)}
        rejected = dropped = 0
        for channel in (self.road_in, self.force_in):
            for key, count in channel.counts().items():
                if key == 'dropped':
                    dropped += count
                elif key not in ('accepted', 'timeouts'):
                    rejected += count
                inputs[f'{channel.topic}.{key}'] = count
        inputs['dropped'] = dropped
        inputs['input_time_s'] = self.input_ns * 1e-9
        new_rejected = rejected - diag.rejected
        new_dropped = dropped - diag.dropped
        diag.rejected, diag.dropped = rejected, dropped
        recorder = 'off'
        if self._recorder is not None:
            recorder = 'running' if self._recorder.poll() is None else \
                f'exited with code {self._recorder.returncode}'
        inputs['recorder'] = recorder
        new_div = self.divergences - diag.divergences
        diag.divergences = self.divergences
        health = {'divergences': self.divergences, 'last_problem': self.last_problem,
                  'on_divergence': cfg.on_divergence,
                  'limits': ', '.join(f'{name} {limit:.3g}' for name, limit
                                      in zip(checked(cfg.vehicle.layout), self.limits))}
        array_msg = DiagnosticArray()
        array_msg.header.stamp = self.get_clock().now().to_msg()
        array_msg.status = [
            _status('timing', level, msg_timing, timing),
            _status('inputs', DiagnosticStatus.WARN if new_rejected or new_dropped
                    or recorder.startswith('exited') else DiagnosticStatus.OK,
                    f'{new_rejected} inputs rejected and {new_dropped} dropped since the last '
                    f'report', inputs),
            _status('model', DiagnosticStatus.ERROR if new_div else DiagnosticStatus.OK,
                    f'{new_div} divergences since the last report' if new_div else 'healthy',
                    health),
        ]
        self._diag_pub.publish(array_msg)


class _PolledGroup(CallbackGroup):
    """
    Callback group the executor never runs: the loop takes its subscriptions' messages itself.

    The executor leaves entities whose group cannot execute out of its wait set, so it neither
    wakes up for them nor competes with the loop for them. Taking directly costs ~1 us when
    nothing is queued and drains every queued message, where a pass of the executor costs
    ~150 us per message.
    """

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def _never_called(msg) -> None:  # pragma: no cover - the executor never runs polled entities
    pass


class _DiagnosticsState:
    """Counters at the previous diagnostics report."""

    def __init__(self, t0: int, times) -> None:
        self.t0 = t0
        self.times = times
        self.k = 0
        self.late = 0
        self.skipped = 0
        self.rejected = 0
        self.dropped = 0
        self.divergences = 0


@dataclasses.dataclass(eq=False)
class _Run:
    """The state of one run of the loop: what :meth:`SimNode.run` sets up, and its counters."""

    scn_road: np.ndarray
    scn_forces: np.ndarray
    stepper: Stepper
    pacer: Pacer
    noise: object
    k_end: int | None
    speed_every: int
    step_ns: float
    every: tuple[int, ...]
    diag_period_ns: int
    zero: np.ndarray
    angles: tuple[int | None, int | None]
    start_ns: int = 0
    diag: _DiagnosticsState | None = None
    next_diag: int = 0
    k: int = 0
    forces_active: bool = False
    external_road: bool = False
    timeouts: int = 0
    speed_msg: Float64 = dataclasses.field(default_factory=Float64)
    clock_msg: Clock = dataclasses.field(default_factory=Clock)

    def due(self, k: int) -> tuple[bool, ...]:
        """Return which sensor groups (:data:`SENSOR_GROUPS`) publish at step ``k``."""
        every = self.every
        if every == _EVERY_STEP:
            return _ALL_DUE
        return tuple(k % e == 0 for e in every)


_EVERY_STEP = (1,) * len(SENSOR_GROUPS)
_ALL_DUE = (True,) * len(SENSOR_GROUPS)
#: Kinds of sensor message: the body IMU, a single-axis accelerometer, displacement joints.
_IMU, _AXIS, _JOINTS = range(3)


def _probes(n: int) -> list[float]:
    """Return ``n`` distinct doubles that no message field holds by chance."""
    return [0.123456789012345 + 0.0987654321 * i for i in range(n)]


class PatchedBytes:
    """
    A serialised message (with a header) whose stamp and chosen doubles are written in place.

    ``msg`` holds distinct probe values (:func:`_probes`) in the fields to fill; each is found
    by its bytes in rclpy's serialisation, once, so that no CDR offset is assumed, and
    :meth:`fill` writes the values in the order of ``probes``. rclpy's buffer may end with
    padding of its own, which rosbags' deserialiser (the recordings') refuses: the template is
    cut to the length that ``msgtype`` decodes from in rosbags.
    """

    def __init__(self, msg, probes: tuple[float, ...] | list[float], msgtype: str) -> None:
        from ride7dof_ros.io.recording import TYPESTORE

        raw = serialize_message(msg)
        if raw[:2] != b'\x00\x01':
            raise Ride7dofError(f'{type(msg).__name__} is not serialised as little-endian CDR')
        for cut in range(9):
            try:
                TYPESTORE.deserialize_cdr(raw[:len(raw) - cut], msgtype)
            except Exception:  # noqa: BLE001 - rosbags' own errors: try a shorter one
                continue
            raw = raw[:len(raw) - cut]
            break
        else:
            raise Ride7dofError(f'rosbags cannot decode the {msgtype} template')
        self._offsets = []
        for probe in probes:
            packed = _DOUBLE.pack(probe)
            at = raw.find(packed)
            if at < 0 or raw.find(packed, at + 1) >= 0:
                raise Ride7dofError(f'cannot place field {probe!r} of a {type(msg).__name__} '
                                    f'template')
            self._offsets.append(at)
        self._buf = bytearray(raw)
        # runs of adjacent fields, each written by one struct: (offset, struct, first, end)
        self._runs: list[tuple[int, struct.Struct, int, int]] = []
        first = 0
        for i in range(1, len(self._offsets) + 1):
            if i == len(self._offsets) or self._offsets[i] != self._offsets[i - 1] + 8:
                self._runs.append((self._offsets[first], struct.Struct(f'<{i - first}d'),
                                   first, i))
                first = i

    def fill(self, sec: int, nanosec: int, values) -> bytes:
        """Return the message with this stamp and these values (in the order of the probes)."""
        buf = self._buf
        _STAMP.pack_into(buf, 4, sec, nanosec)
        for at, packer, first, end in self._runs:
            packer.pack_into(buf, at, *values[first:end])
        return bytes(buf)


class JointBytes:
    """
    A serialised ``sensor_msgs/msg/JointState`` whose stamp and positions are written in place.

    One prismatic joint per channel (``name``), ``position`` the readings, ``velocity`` and
    ``effort`` empty, frame id empty. The template is rclpy's serialisation of such a message,
    cut after its last field: rclpy's buffer ends with 8 bytes of its own allocation, which
    rosbags' deserialiser refuses. The positions are found in it by their values and the
    template is checked against rclpy's deserialiser, so that no CDR offset is assumed.
    """

    def __init__(self, names: tuple[str, ...]) -> None:
        n = len(names)
        probe = [1.0 / 3.0 + i for i in range(n)]
        msg = JointState()
        msg.name = list(names)
        msg.position = probe
        raw = serialize_message(msg)
        self._positions = struct.Struct(f'<{n}d')
        self._offset = raw.find(self._positions.pack(*probe))
        end = self._offset + 8 * n + 8  # the positions, then the empty velocity and effort
        if raw[:2] != b'\x00\x01' or self._offset < 0 or end > len(raw):
            raise Ride7dofError(f'cannot build a JointState template for {", ".join(names)}')
        self._buf = bytearray(raw[:end])
        back = deserialize_message(bytes(self._buf), JointState)
        if list(back.name) != list(names) or list(back.position) != probe:
            raise Ride7dofError(f'the JointState template for {", ".join(names)} does not '
                                f'decode to itself')

    def joints(self, sec: int, nanosec: int, values: list[float]) -> bytes:
        """Return the message with this stamp and these positions (channel order)."""
        buf = self._buf
        _STAMP.pack_into(buf, 4, sec, nanosec)
        self._positions.pack_into(buf, self._offset, *values)
        return bytes(buf)


_STAMP = struct.Struct('<iI')
_DOUBLE = struct.Struct('<d')


def _offer(channel: InputChannel, raw: bytes, now: int) -> str | None:
    """Validate one input message's bytes into ``channel``; return its warning, if any."""
    data = plain_array(raw)  # the usual command, without the type support
    if data is not None:
        return channel.offer(data, now)
    problem = cdr_problem(raw)  # before the type support, which would print on stderr
    if problem is None:
        try:
            data = deserialize_message(raw, Float64MultiArray).data
        except Exception as err:  # a foreign type on the topic: count it, go on
            problem = f'{type(err).__name__}: {err}'
        else:
            return channel.offer(data, now)
    return channel.reject('undecodable', now, f'{len(raw)} bytes that are not a '
                                              f'Float64MultiArray ({problem})')


def _status(name: str, level: bytes, message: str, values: dict) -> DiagnosticStatus:
    status = DiagnosticStatus(level=level, name=f'{NODE_NAME}: {name}', message=message,
                              hardware_id=NODE_NAME)
    status.values = [KeyValue(key=key, value=f'{value:.6g}' if isinstance(value, float)
                              else str(value)) for key, value in values.items()]
    return status


def main(args: list[str] | None = None) -> int:
    """
    Run the ``ride7dof_sim`` node; return its exit code.

    SIGINT and SIGTERM end the loop cleanly (see :class:`SimNode`) with exit code 0; a second
    one stops at once.
    """
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as err:  # rclpy raises its own errors for bad --ros-args
        print(f'{NODE_NAME}: error: cannot initialise ROS: {err}', file=sys.stderr)
        return EXIT_CONFIG
    stop = threading.Event()

    def on_signal(signum, frame) -> None:
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    node = None
    code = 0
    try:
        node = SimNode(stop)
        code = node.run()
    except Ride7dofError as err:
        print(f'{NODE_NAME}: error: {" ".join(str(err).split())}', file=sys.stderr)
        code = EXIT_CONFIG
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
