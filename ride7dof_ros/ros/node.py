# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The real-time ride simulator node ``ride7dof_sim`` (operations manual: ``docs/node.md``).

The node simulates a vehicle of any layout (``vehicle.layout``) with topics for that layout's
corners only (:mod:`ride7dof_ros.io.topics`). The main thread runs the model at a fixed step
locked to absolute deadlines (:class:`~ride7dof_ros.ros.pacing.Pacer`) and publishes every
sample; an executor thread serves the parameters. The two input subscriptions are left out of
it (:class:`~ride7dof_ros.ros.wiring.PolledGroup`): at every step the loop takes what they have
queued (at most
:data:`INPUT_BATCH` per topic and :data:`INPUT_BUDGET` of wall time, :data:`INPUT_BUDGET_LATE`
when catching up; a flood beyond :data:`INPUT_DEPTH` is overwritten inside DDS and counted from
the publishers' sequence numbers), validates it and keeps the latest value
(:class:`~ride7dof_ros.ros.inputs.InputChannel`).

Each iteration ``k``, before the deadline of sample ``k``: read the latest inputs, which fix the
forces held over ``[t_k, t_k+1]`` and the road reached at ``t_k+1``, compute the readings at
sample ``k``, check the state and serialise every message of the sample; at the deadline only
hand them to DDS; then advance the model. Sample ``k`` is stamped ``start + k * dt`` (``start``
the wall-clock time when the loop starts); ``/clock`` carries the stamps when
``real_time_factor`` is not 1. What each step applied goes out on ``applied/road_heights`` and
``applied/actuator_forces`` (stamped by the label of their first dimension); the node never
publishes on its input topics, so a recording's inputs played back re-drive it.

A state outside its physical range is reported and handled by ``on_divergence`` (``reset`` or
``stop`` with :data:`EXIT_DIVERGED`); NaN is never published. Stopping (``duration``, SIGINT or
SIGTERM, a second one stops at once): a last ``/diagnostics`` report, every DDS subscriber's
acknowledgement (:data:`ACK_TIMEOUT` at most), then the end of the recorder's feed.

Recording: ``record_path`` starts the recorder (:mod:`ride7dof_ros.ros.recorder`) in a process of
its own before the model is built; every message to record goes to it through a pipe
(:mod:`ride7dof_ros.io.feed`, :data:`FEED_PERIOD`), written without blocking after each step's
publication: the samples, the applied inputs, the ground truth, ``/tf_static``, the speed, the
reports with ``record_diagnostics`` and every input command the loop took. The recorder needs
no DDS, so the loop never waits for it; the end of the feed closes the recording.

Modules: this one wires rclpy; the pure parts live apart: the run plan and divergence policy
(:mod:`~ride7dof_ros.ros.plan`), the ``/diagnostics`` arithmetic
(:mod:`~ride7dof_ros.ros.diagnostics`), the message templates
(:mod:`~ride7dof_ros.ros.templates`), the frames (:mod:`~ride7dof_ros.ros.frames`), the
parameter declarations (:mod:`~ride7dof_ros.ros.parameters`) and the recorder process
(:mod:`~ride7dof_ros.ros.recorder_process`).
"""

from __future__ import annotations

import os
import signal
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
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray

from ride7dof_ros.core.sensors import orientation_quaternion
from ride7dof_ros.core.simulation import Stepper
from ride7dof_ros.errors import Ride7dofError
from ride7dof_ros.io import topics
from ride7dof_ros.ros import diagnostics, frames
from ride7dof_ros.ros.config import SENSOR_GROUPS, SimConfig, config_from_parameters
from ride7dof_ros.ros.inputs import InputChannel, SequenceGaps
from ride7dof_ros.ros.pacing import Pacer, take_realtime_priority
from ride7dof_ros.ros.parameters import declare_parameters, refuse_changes
from ride7dof_ros.ros.plan import (
    RunPlan,
    check_record_path,
    divergence,
    plan_run,
    recover,
    step_inputs,
)
from ride7dof_ros.ros.recorder_process import RecorderProcess
from ride7dof_ros.ros.templates import JointBytes, PatchedBytes, SampleMessages
from ride7dof_ros.ros import wiring
from ride7dof_ros.ros.wiring import NODE_NAME, PolledGroup, never_called, offer, tf_publishers

__all__ = ['NODE_NAME', 'JointBytes', 'PatchedBytes', 'SimNode', 'main']

#: Exit codes: bad configuration, model diverged with ``on_divergence:=stop``.
EXIT_CONFIG = 2
EXIT_DIVERGED = 3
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
        self.config: SimConfig = config_from_parameters(declare_parameters(self))
        self.add_on_set_parameters_callback(refuse_changes(NODE_NAME))
        cfg = self.config
        if cfg.record_path:
            check_record_path(Path(cfg.record_path))
        self.channels = cfg.layout.channel_names(cfg.vehicle.layout)
        #: ``(topic, message type, frame id, channels)`` of every sensor topic, in order.
        self.sensor_topics = topics.sensor_topics(cfg.vehicle.layout, self.channels)
        self._create_publishers()
        corners = cfg.vehicle.corners
        self.road_in = InputChannel(topics.ROAD, cfg.max_road_height, cfg.warn_period,
                                    corners=corners)
        self.force_in = InputChannel(topics.FORCES, cfg.max_force, cfg.warn_period,
                                     timeout=cfg.actuator_timeout, corners=corners)
        #: Wall time (ns) the loop spent taking input messages (``input_time_s`` on
        #: /diagnostics).
        self.input_ns = 0
        polled = PolledGroup()
        input_qos = QoSProfile(depth=INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                               history=HistoryPolicy.KEEP_LAST)
        self._inputs = [
            (self.create_subscription(Float64MultiArray, topic, never_called, input_qos,
                                      callback_group=polled, raw=True), channel, SequenceGaps())
            for topic, channel in ((topics.ROAD, self.road_in), (topics.FORCES, self.force_in))]
        self._messages = SampleMessages(cfg, self.channels, self.sensor_topics, {
            'sensors': self._sensor_pubs, 'road': self._road_pub, 'forces': self._force_pub,
            'odom': self._odom_pub, 'joints': self._joints_pub, 'loads': self._loads_pub})
        self._recorder: RecorderProcess | None = None
        #: The pipe of messages to the recorder (:mod:`ride7dof_ros.io.feed`), with record_path.
        self._feed = None
        self._fed = {id(pub): pub.topic_name
                     for pub in (*self._sensor_pubs, self._road_pub, self._force_pub,
                                 *self._truth_pubs, self._speed_pub, *self._tf_pubs)}
        self._feed_batch = max(1, int(round(FEED_PERIOD * cfg.rate_hz)))
        #: ``/tf`` of each ground-truth sample, by the id of its publisher (with tf2_msgs).
        self._tf_of = {}
        if self._tf_pubs:
            if self._odom_pub is not None:
                self._tf_of[id(self._odom_pub)] = frames.OdomTf()
            if self._joints_pub is not None:
                self._tf_of[id(self._joints_pub)] = frames.JointTf(
                    frames.wheel_origins(cfg.vehicle))
        self._executor: SingleThreadedExecutor | None = None
        self._spin_thread: threading.Thread | None = None
        self.divergences = 0
        self.last_problem = ''
        self.limits: tuple[float, ...] = ()
        self._closed = False
        self._speed_msg, self._clock_msg = Float64(), Clock()
        self._static_tf = None

    def _create_publishers(self) -> None:
        """Create the sensor, applied-input, ground-truth and report publishers."""
        cfg = self.config
        depth = max(10, min(int(PUBLISH_HISTORY * cfg.rate_hz), MAX_HISTORY))
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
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
        self._truth_pubs = [pub for pub in (self._odom_pub, self._joints_pub, self._loads_pub)
                            if pub is not None]
        self._speed_pub = self.create_publisher(Float64, topics.SPEED, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._clock_pub = (self.create_publisher(Clock, topics.CLOCK, 10)
                           if cfg.clock_published else None)
        self._tf_pubs = tf_publishers(self, qos)

    # -- inputs ------------------------------------------------------------------------------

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
        feed = self._feed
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
                if feed is not None:  # recorded as the node took it, at its source time
                    feed.add(sub.topic_name, raw, info.get('source_timestamp', 0))
                lost = gaps.add(info.get('publication_sequence_number'))
                if lost:
                    channel.drop(lost)
                warning = offer(channel, raw, now)
                if warning:
                    self.get_logger().warning(warning)
                if clock() > end:
                    break
        self.input_ns += clock() - begin

    # -- messages ----------------------------------------------------------------------------

    def _truth_frames(self, stamp_ns: int, stepper: Stepper) -> list[tuple[object, bytes]]:
        """Return the serialised ground-truth messages of the current sample (see templates)."""
        return self._messages.truth(stamp_ns, stepper)

    # -- recorder and executor --------------------------------------------------------------

    def _start_recorder(self) -> None:
        """
        Start the recorder; every message to record goes to it through the feed.

        The recorder then needs no DDS: the node does not wait for it (the feed keeps
        :data:`PUBLISH_HISTORY` of samples until the recorder reads them).
        """
        cfg = self.config
        path = str(Path(cfg.record_path).absolute())
        self.get_logger().info(f'recording to {path}')
        fed = {pub.topic_name: msgtype for pub, msgtype in (
            *zip(self._sensor_pubs, (t[1] for t in self.sensor_topics)),
            (self._road_pub, topics.ARRAY_TYPE), (self._force_pub, topics.ARRAY_TYPE),
            (self._odom_pub, topics.ODOM_TYPE), (self._joints_pub, topics.JOINT_TYPE),
            (self._loads_pub, topics.ARRAY_TYPE), (self._speed_pub, topics.SPEED_TYPE))
            if pub is not None}
        inputs = [sub.topic_name for sub, _, _ in self._inputs]
        fed.update({topic: topics.ARRAY_TYPE for topic in inputs})
        fed[frames.TF_STATIC] = frames.TF_TYPE
        tf_from = None
        if self._tf_pubs:
            fed[frames.TF] = frames.TF_TYPE
        elif self._odom_pub is not None or self._joints_pub is not None:
            fed[frames.TF] = frames.TF_TYPE
            tf_from = {'odom': self._odom_pub.topic_name if self._odom_pub else None,
                       'joint_states': self._joints_pub.topic_name if self._joints_pub else None,
                       'wheels': frames.wheel_origins(cfg.vehicle)}
        if cfg.record_diagnostics:
            fed[self._diag_pub.topic_name] = 'diagnostic_msgs/msg/DiagnosticArray'
        self._recorder = RecorderProcess(
            path, cfg.vehicle.layout, fed, inputs=inputs, tf_from=tf_from,
            batch=self._feed_batch,
            max_pending=max(1, int(PUBLISH_HISTORY * cfg.rate_hz) // self._feed_batch))
        self._feed = self._recorder.feed

    def _wait_for_subscribers(self, timeout: float, pubs: list) -> bool:
        """
        Wait until every publisher of ``pubs`` has a subscriber; False on timeout or exit.

        The inputs are taken meanwhile, so that what a publisher sends before the loop starts is
        counted too (a message is counted as dropped only after one of its publisher's came).
        """
        end = time.monotonic() + timeout
        while time.monotonic() < end and self._running():
            self._poll_inputs()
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
        return [*self._sensor_pubs, self._road_pub, self._force_pub, *self._truth_pubs,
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
        self._feed = None
        if rec is None:
            return
        log = self.get_logger()
        lost = rec.stop(ACK_TIMEOUT, log.warning)
        if rec.poll():
            log.error(f'the recorder exited with code {rec.poll()}; {rec.path} may be '
                      f'incomplete (its stderr says why)')
        elif lost:
            log.warning(f'{sum(lost.values())} sensor samples did not reach the recorder '
                        f'(it was held back for longer than {PUBLISH_HISTORY:g} s)')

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
        if self.config.record_path:  # first: it starts while the model is built
            self._start_recorder()
        run = self._prepare_run()
        if not self._start_outputs():
            return 0  # stopped by a signal while waiting
        self._start_executor()
        self._set_priority(run.pacer)
        self._log_start(run)
        code = self._loop(run)
        self._finish(run)
        return code

    def _prepare_run(self) -> RunPlan:
        """Tabulate the scenario; build the model, its limits, the noise, the pacer, the TF."""
        run = plan_run(self.config)
        self.limits = run.limits
        static = frames.static_transforms(self.config.vehicle, self.config.layout,
                                          self.channels)
        self._static_tf = (frames.StaticTf(static) if static and (
            self._feed is not None or self._tf_pubs) else None)
        return run

    def _start_outputs(self) -> bool:
        """Wait for subscribers as configured; False when stopped."""
        cfg = self.config
        if cfg.wait_for_subscribers > 0 and not self._wait_for_subscribers(
                cfg.wait_for_subscribers, self._sensor_pubs[:1]) and self._running():
            self.get_logger().warning(f'{self.sensor_topics[0][0]} has no subscriber after '
                                      f'{cfg.wait_for_subscribers:g} s; starting anyway')
        return self._running()

    def _set_priority(self, pacer: Pacer) -> None:
        """Run the loop's thread with SCHED_FIFO when asked and permitted; log either."""
        if self.config.realtime_priority:
            self.get_logger().info(take_realtime_priority(pacer, self.config.realtime_priority,
                                                          self.config.wait_strategy))

    def _log_start(self, run: RunPlan) -> None:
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

    def _loop(self, run: RunPlan) -> int:
        """Step, publish and report until the end, a stop or a divergence; return the code."""
        run.start_ns = time.time_ns()
        self._publish_static(run.start_ns)
        t0 = run.pacer.start()
        run.diag = diagnostics.DiagnosticsState(t0, os.times())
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

    def _step_inputs(self, run: RunPlan, k: int, now: int) -> tuple[np.ndarray, np.ndarray]:
        """Return the road reached at step ``k + 1`` and the forces held over the step."""
        command = self.force_in.latest(now)
        if command is None and self.force_in.timeouts != run.timeouts:
            run.timeouts = self.force_in.timeouts
            self.get_logger().warning(
                f'no valid {topics.FORCES} command for {self.config.actuator_timeout:g} s: the '
                f'actuator forces drop to zero until the next one')
        return step_inputs(run, k, self.road_in.latest(now), command)

    def _check_state(self, run: RunPlan, k: int,
                     forces: np.ndarray) -> tuple[np.ndarray, bool]:
        """Handle a state outside its physical range; return the forces and whether to stop."""
        cfg = self.config
        problem = divergence(run, cfg.vehicle.layout)
        if problem is None:
            return forces, False
        self.divergences += 1
        self.last_problem = f'{problem} at t = {k / cfg.rate_hz:.4f} s'
        self.get_logger().error(
            f'model left its physical range: {self.last_problem}; '
            f'on_divergence={cfg.on_divergence}', throttle_duration_sec=1.0)
        if cfg.on_divergence == 'stop':
            return forces, True
        self.force_in.clear()
        return recover(run), False

    def _publish_sample(self, run: RunPlan, k: int, forces: np.ndarray) -> bool:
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
        messages = self._messages
        out = messages.sample(stamp_ns, due, y, quat, stepper.road, forces, run.forces_active)
        if messages.has_truth:
            truth = messages.truth(stamp_ns, stepper)
            out += truth
            if self._tf_of:  # the node publishes /tf where tf2_msgs is installed
                tf_pub = self._tf_pubs[0]
                out += [(tf_pub, self._tf_of[id(pub)].tf(data)[1]) for pub, data in truth
                        if id(pub) in self._tf_of]
        if k % run.speed_every == 0:
            self._speed_msg.data = 0.0 if run.external_road else float(self.config.scenario.speed)
            # serialised now, like every message of the sample: at the deadline only publish
            out.append((self._speed_pub, serialize_message(self._speed_msg)))
        if self._clock_pub is not None:
            self._clock_msg.clock = _time(stamp_ns)
            out.append((self._clock_pub, serialize_message(self._clock_msg)))
        run.pacer.wait(k)
        try:
            for pub, data in out:
                pub.publish(data)
        except Exception:  # rclpy's RCLError once a signal has shut the context down
            if self.context.ok():
                raise
            return False
        run.pacer.done(k)
        feed = self._feed
        if feed is not None:  # after the deadline's work: the recorder's copy can wait
            sent_ns, fed = time.time_ns(), self._fed
            for pub, data in out:
                topic = fed.get(id(pub))
                if topic is not None:
                    feed.add(topic, data, sent_ns)
            feed.send()
        return True

    def _report(self, run: RunPlan, k: int, now: int) -> None:
        """Publish the periodic /diagnostics report and schedule the next one."""
        self._publish_diagnostics(run.diag, run.pacer, k, run.external_road)
        run.next_diag += run.diag_period_ns
        if run.next_diag < now:
            run.next_diag = now + run.diag_period_ns

    def _finish(self, run: RunPlan) -> None:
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

    def _publish_diagnostics(self, diag: diagnostics.DiagnosticsState, pacer: Pacer, k: int,
                             external_road: bool) -> None:
        now = time.monotonic_ns()
        health = diagnostics.Health(
            channels=(self.road_in, self.force_in), input_ns=self.input_ns,
            actuator_state=self.force_in.state(now),
            recorder='off' if self._recorder is None else self._recorder.state(),
            divergences=self.divergences, last_problem=self.last_problem, limits=self.limits)
        array_msg = DiagnosticArray()
        array_msg.header.stamp = self.get_clock().now().to_msg()
        array_msg.status = [wiring.status(*item) for item in diagnostics.report(
            self.config, diag, pacer, k, external_road, health, now)]
        if self._feed is None or not self.config.record_diagnostics:
            self._diag_pub.publish(array_msg)
            return
        data = serialize_message(array_msg)
        self._diag_pub.publish(data)
        self._feed.add(self._diag_pub.topic_name, data, time.time_ns())

    def _publish_static(self, stamp_ns: int) -> None:
        """Publish ``/tf_static`` (with tf2_msgs) and hand it to the recorder, once."""
        if self._static_tf is None:
            return
        data = self._static_tf.at(stamp_ns)  # built before the loop: only stamped here
        if self._tf_pubs:
            self._tf_pubs[1].publish(data)
        if self._feed is not None:
            self._feed.add(frames.TF_STATIC, data, time.time_ns())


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
