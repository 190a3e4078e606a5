"""
The real-time ride simulator node ``ride7dof_sim``.

The main thread runs the model at a fixed step locked to absolute deadlines
(:class:`~ride7dof_ros.ros.pacing.Pacer`) and publishes every sample. An executor spins in its own
thread for the node's services (parameters). The two input subscriptions are left out of it
(:class:`_PolledGroup`): at every step the loop takes whatever they have queued, validates it and
keeps the latest value (:class:`~ride7dof_ros.ros.inputs.InputChannel`), which costs about a
microsecond when nothing came, so no input is lost and no executor pass (~150 us, one message
each) runs inside the loop. Parameters are read once into a
:class:`~ride7dof_ros.ros.config.SimConfig`.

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
"""

from __future__ import annotations

import array
import os
import signal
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
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import CallbackGroup
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64, Float64MultiArray

from ride7dof_ros.core.limits import CHECKED, state_limits, state_problem
from ride7dof_ros.core.sensors import orientation_quaternion
from ride7dof_ros.core.simulation import Stepper
from ride7dof_ros.errors import ParameterError, Ride7dofError
from ride7dof_ros.io import topics
from ride7dof_ros.io.cdr import (
    ImuBytes,
    applied_label,
    array_bytes,
    cdr_problem,
    is_applied_cdr,
)
from ride7dof_ros.ros.config import (
    PARAMETER_NAMES,
    PARAMETERS,
    SimConfig,
    config_from_parameters,
)
from ride7dof_ros.ros.inputs import InputChannel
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
#: Queue depth of the input subscriptions: 50 ms of a 20 kHz stream, so a loop stalled for a few
#: ms loses nothing (the queues allocate as they fill: no memory cost while they are empty).
INPUT_DEPTH = 1000
#: Most messages taken per input topic and step (~10 us each): a backlog after a stall drains
#: over the next steps instead of delaying one step by up to ``INPUT_DEPTH`` messages.
INPUT_BATCH = 50


def _time(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _value(value):
    return tuple(value) if isinstance(value, (list, tuple, array.array)) else value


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
        for spec in PARAMETERS:
            self.declare_parameter(spec.name, spec.default, ParameterDescriptor(
                description=spec.description, read_only=True, dynamic_typing=True))
        self.config: SimConfig = config_from_parameters(
            {name: _value(self.get_parameter(name).value) for name in PARAMETER_NAMES})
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
        depth = max(10, int(cfg.rate_hz))
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST)
        self._imu_pub = self.create_publisher(Imu, topics.IMU, qos)
        self._axis_pubs = [self.create_publisher(Imu, topic, qos)
                           for topic, _ in topics.SINGLE_AXIS]
        self._road_pub = self.create_publisher(Float64MultiArray, topics.ROAD, qos)
        self._force_pub = self.create_publisher(Float64MultiArray, topics.FORCES, qos)
        self._speed_pub = self.create_publisher(Float64, topics.SPEED, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._clock_pub = (self.create_publisher(Clock, topics.CLOCK, 10)
                           if cfg.clock_published else None)
        self.road_in = InputChannel(topics.ROAD, cfg.max_road_height, cfg.warn_period)
        self.force_in = InputChannel(topics.FORCES, cfg.max_force, cfg.warn_period,
                                     timeout=cfg.actuator_timeout)
        polled = _PolledGroup()
        self._inputs = [
            (self.create_subscription(Float64MultiArray, topic, _never_called, INPUT_DEPTH,
                                      callback_group=polled, raw=True), channel)
            for topic, channel in ((topics.ROAD, self.road_in), (topics.FORCES, self.force_in))]
        self._build_messages()
        self._recorder: subprocess.Popen | None = None
        self._executor: SingleThreadedExecutor | None = None
        self._spin_thread: threading.Thread | None = None
        self.divergences = 0
        self.last_problem = ''
        self.limits: tuple[float, ...] = ()
        self._closed = False

    # -- parameters and inputs -------------------------------------------------------------

    def _on_set_parameters(self, params) -> SetParametersResult:
        for param in params:
            if param.name in PARAMETER_NAMES:
                return SetParametersResult(
                    successful=False,
                    reason=f'parameter {param.name!r} is read once at start-up and cannot '
                           f'change while {NODE_NAME} runs; restart it with '
                           f'-p {param.name}:=VALUE')
        return SetParametersResult(successful=True)

    def _poll_inputs(self) -> None:
        """Take queued input messages (without the executor), validate and store them."""
        for sub, channel in self._inputs:
            handle = sub.handle
            for _ in range(INPUT_BATCH):
                with handle:
                    taken = handle.take_message(Float64MultiArray, True)
                if taken is None:
                    break
                raw = taken[0]
                if is_applied_cdr(raw):
                    continue  # the node's own record of an applied input
                problem = cdr_problem(raw)  # before the type support, which would print on stderr
                if problem is None:
                    try:
                        data = deserialize_message(raw, Float64MultiArray).data
                    except Exception as err:  # a foreign type on the topic: count it, go on
                        problem = f'{type(err).__name__}: {err}'
                if problem is None:
                    warning = channel.offer(data, time.monotonic_ns())
                else:
                    warning = channel.reject('undecodable', time.monotonic_ns(),
                                             f'{len(raw)} bytes that are not a '
                                             f'Float64MultiArray ({problem})')
                if warning:
                    self.get_logger().warning(warning)

    # -- messages ---------------------------------------------------------------------------

    def _build_messages(self) -> None:
        noise = self.config.noise
        accel_var = noise.accel_std ** 2 if noise is not None else 0.0
        gyro_var = noise.gyro_std ** 2 if noise is not None else 0.0
        imu = Imu()
        imu.header.frame_id = topics.IMU_FRAME
        imu.linear_acceleration_covariance = np.diag([accel_var] * 3).ravel()
        imu.angular_velocity_covariance = np.diag([gyro_var] * 3).ravel()
        self._imu_bytes = ImuBytes(serialize_message(imu))
        unavailable = np.array([-1.0] + [0.0] * 8)
        self._axis_bytes = []
        for _, frame in topics.SINGLE_AXIS:
            msg = Imu()
            msg.header.frame_id = frame
            msg.orientation.w = 1.0
            msg.orientation_covariance = unavailable
            msg.angular_velocity_covariance = unavailable
            msg.linear_acceleration_covariance = np.diag([0.0, 0.0, accel_var]).ravel()
            self._axis_bytes.append(ImuBytes(serialize_message(msg)))

    def _frames(self, stamp_ns: int, y: np.ndarray, quat: np.ndarray, road: np.ndarray,
                forces: np.ndarray, forces_active: bool) -> list[tuple[object, bytes]]:
        """
        Return the serialised messages of one sample, with their publishers, in publishing order.

        Built before the sample's deadline, so that at the deadline only the hand-over to DDS
        remains: the body IMU first, then the eight accelerometers, then the applied inputs.
        """
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        values = y.tolist()
        frames: list[tuple[object, bytes]] = [
            (self._imu_pub, self._imu_bytes.imu(sec, nanosec, quat.tolist(), values[3:6],
                                                values[:3]))]
        frames.extend((pub, msg.single_axis(sec, nanosec, value))
                      for pub, msg, value in zip(self._axis_pubs, self._axis_bytes, values[6:]))
        label = applied_label(stamp_ns)
        frames.append((self._road_pub, array_bytes(label, road.tolist())))
        if forces_active:
            frames.append((self._force_pub, array_bytes(label, forces.tolist())))
        return frames

    # -- recorder and executor --------------------------------------------------------------

    def _start_recorder(self) -> None:
        path = str(Path(self.config.record_path).absolute())
        cmd = [sys.executable, '-m', 'ride7dof_ros.ros.recorder', '--out', path,
               '--namespace', self.get_namespace()]
        self.get_logger().info(f'recording to {path}')
        # Its own process group: a Ctrl-C at the terminal reaches only the node, which stops
        # the recorder after its last samples, with one signal.
        self._recorder = subprocess.Popen(cmd, env=dict(os.environ), process_group=0)
        pubs = [self._imu_pub, *self._axis_pubs, self._road_pub, self._speed_pub]
        if not self._wait_for_subscribers(RECORDER_WAIT, pubs) and self._running():
            if self._recorder.poll() is not None:
                self.get_logger().error(f'the recorder exited with code '
                                        f'{self._recorder.returncode}; running without a '
                                        f'recording')
            else:
                self.get_logger().warning('the recorder has not subscribed to every topic '
                                          'yet; starting anyway')

    def _wait_for_subscribers(self, timeout: float, pubs: list) -> bool:
        """Wait until every publisher of ``pubs`` has a subscriber; False on timeout or exit."""
        end = time.monotonic() + timeout
        while time.monotonic() < end and self._running():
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
        return [self._imu_pub, *self._axis_pubs, self._road_pub, self._force_pub,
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
        cfg = self.config
        params = cfg.vehicle
        scenario = cfg.scenario
        n_scn = int(round(scenario.duration * cfg.rate_hz)) + 1
        t_scn = np.arange(n_scn) / cfg.rate_hz
        scn_road = np.atleast_2d(scenario.wheel_heights(t_scn, params.wheelbase))
        scn_forces = np.atleast_2d(scenario.forces(t_scn))
        stepper = Stepper(params, cfg.rate_hz, cfg.layout, scn_road[0])
        # The scenario's own road may be higher than external ones may be.
        self.limits = state_limits(params, max(cfg.max_road_height,
                                               float(np.abs(scn_road).max())))
        noise = cfg.noise.generator() if cfg.noise is not None else None
        k_end = int(round(cfg.duration * cfg.rate_hz)) if cfg.duration > 0 else None
        speed_every = max(1, int(round(cfg.speed_period * cfg.rate_hz)))
        step_ns = 1e9 / cfg.rate_hz
        pacer = Pacer(cfg.rate_hz, cfg.real_time_factor, cfg.wait_strategy, cfg.spin_margin,
                      cfg.max_lag)
        if cfg.record_path:
            self._start_recorder()
        if cfg.wait_for_subscribers > 0 and not self._wait_for_subscribers(
                cfg.wait_for_subscribers, [self._imu_pub]) and self._running():
            self.get_logger().warning(f'{topics.IMU} has no subscriber after '
                                      f'{cfg.wait_for_subscribers:g} s; starting anyway')
        if not self._running():  # stopped by a signal while waiting
            return 0
        self._start_executor()
        zero = np.zeros(4)
        forces_active = False
        external_road = False
        timeouts = 0
        speed_msg = Float64()
        clock_msg = Clock()
        diag_period_ns = int(cfg.diagnostics_period * 1e9)
        code = 0
        self.get_logger().info(
            f'running {scenario.name} at {cfg.rate_hz:g} Hz, real-time factor '
            f'{cfg.real_time_factor:g}, wait {cfg.wait_strategy}'
            + (f', for {cfg.duration:g} s' if k_end is not None else ''))
        start_ns = time.time_ns()
        t0 = pacer.start()
        diag = _DiagnosticsState(t0, os.times())
        next_diag = t0 + diag_period_ns
        k = 0
        context = self.context
        stop = self._stop
        while context.ok() and not stop.is_set() and (k_end is None or k <= k_end):
            self._poll_inputs()
            now = time.monotonic_ns()
            # Inputs of the step k -> k+1.
            ext_road = self.road_in.latest(now)
            if ext_road is not None:
                external_road = True
                road_next = ext_road
            else:
                road_next = scn_road[min(k + 1, n_scn - 1)]
            forces = scn_forces[k] if k < n_scn else zero
            command = self.force_in.latest(now)
            if command is not None:
                forces = forces + command
            elif self.force_in.timeouts != timeouts:
                timeouts = self.force_in.timeouts
                self.get_logger().warning(
                    f'no valid {topics.FORCES} command for {cfg.actuator_timeout:g} s: the '
                    f'actuator forces drop to zero until the next one')
            forces_active = forces_active or bool(forces.any())
            stepper.set_forces(forces)
            # Sample k.
            problem = state_problem(stepper.x, stepper.road, self.limits)
            if problem is not None:
                self.divergences += 1
                self.last_problem = f'{problem} at t = {k / cfg.rate_hz:.4f} s'
                self.get_logger().error(
                    f'model left its physical range: {self.last_problem}; '
                    f'on_divergence={cfg.on_divergence}', throttle_duration_sec=1.0)
                if cfg.on_divergence == 'stop':
                    code = EXIT_DIVERGED
                    break
                stepper.reset()
                self.force_in.clear()
                forces = zero
            if not pacer.skip(k):
                y = stepper.outputs()
                if noise is not None:
                    y = y + noise.sample()
                x = stepper.x
                quat = orientation_quaternion(x[1], x[2])
                stamp_ns = start_ns + int(round(k * step_ns))
                frames = self._frames(stamp_ns, y, quat, stepper.road, forces, forces_active)
                if k % speed_every == 0:
                    speed_msg.data = 0.0 if external_road else float(scenario.speed)
                    frames.append((self._speed_pub, speed_msg))
                if self._clock_pub is not None:
                    clock_msg.clock = _time(stamp_ns)
                    frames.append((self._clock_pub, clock_msg))
                pacer.wait(k)
                try:
                    for pub, data in frames:
                        pub.publish(data)
                except Exception:  # rclpy's RCLError once a signal has shut the context down
                    if context.ok():
                        raise
                    break
                pacer.done(k)
            stepper.step(road_next)
            if now >= next_diag:
                self._publish_diagnostics(diag, pacer, k, external_road)
                next_diag += diag_period_ns
                if next_diag < now:
                    next_diag = now + diag_period_ns
            k += 1
        if context.ok():  # the last report, and every message to every subscriber
            self._publish_diagnostics(diag, pacer, k - 1, external_road)
            self._flush()
        summary = (f'stopped after {k} steps ({k / cfg.rate_hz:.3f} s simulated): late '
                   f'{pacer.late}, skipped {pacer.skipped}, divergences {self.divergences}')
        if context.ok():
            self.get_logger().info(summary)
        else:  # the context was shut down from outside: rosout is gone
            print(f'{NODE_NAME}: {summary}', file=sys.stderr)
        return code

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
        }
        new_late = pacer.late - diag.late
        new_skipped = pacer.skipped - diag.skipped
        diag.late, diag.skipped = pacer.late, pacer.skipped
        level = DiagnosticStatus.WARN if new_late or new_skipped else DiagnosticStatus.OK
        msg_timing = 'on time' if level == DiagnosticStatus.OK else \
            f'{new_late} late and {new_skipped} skipped steps since the last report'
        inputs: dict[str, object] = {'road_source': 'external' if external_road else 'scenario',
                                     'actuator_state': self.force_in.state(now)}
        rejected = 0
        for channel in (self.road_in, self.force_in):
            for key, count in channel.counts().items():
                if key not in ('accepted', 'timeouts'):
                    rejected += count
                inputs[f'{channel.topic}.{key}'] = count
        new_rejected = rejected - diag.rejected
        diag.rejected = rejected
        recorder = 'off'
        if self._recorder is not None:
            recorder = 'running' if self._recorder.poll() is None else \
                f'exited with code {self._recorder.returncode}'
        inputs['recorder'] = recorder
        new_div = self.divergences - diag.divergences
        diag.divergences = self.divergences
        health = {'divergences': self.divergences, 'last_problem': self.last_problem,
                  'on_divergence': cfg.on_divergence,
                  'limits': ', '.join(f'{name} {limit:.3g}'
                                      for name, limit in zip(CHECKED, self.limits))}
        array_msg = DiagnosticArray()
        array_msg.header.stamp = self.get_clock().now().to_msg()
        array_msg.status = [
            _status('timing', level, msg_timing, timing),
            _status('inputs', DiagnosticStatus.WARN if new_rejected or recorder.startswith(
                'exited') else DiagnosticStatus.OK,
                f'{new_rejected} inputs rejected since the last report', inputs),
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
    ~150 us per message; the node also receives its own applied-input messages on these
    topics, which would otherwise cost that much every step.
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
        self.divergences = 0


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
