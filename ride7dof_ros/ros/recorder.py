# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The recorder process: INTERFACE topics to a rosbag2/MCAP recording, outside the simulator loop.

``python -m ride7dof_ros.ros.recorder --out DIR [--namespace NS] [--layout L] [--topics T ...]``
(console script ``ride7dof_recorder``) subscribes with raw (undecoded) subscriptions to the
INTERFACE topics and writes the bytes as they arrive with the ``rosbags`` rosbag2 writer
(version 9, MCAP storage, zstd chunks), so the simulator's loop never pays for serialisation or
file writes.

Contract (what the node and tests rely on)
-----------------------------------------
* The recording directory must not exist: an existing one is never overwritten (one line on
  stderr, exit 2), nor is an unwritable or missing parent folder accepted (exit 2).
* ``recorder: ready`` is printed on stdout (flushed) once every subscription exists. DDS
  discovery still takes a few tenths of a second after that: a publisher that must lose
  nothing waits until its ``get_subscription_count()`` is non-zero.
* QoS: reliable, keep last :data:`QUEUE_DEPTH` (5000: 5 s at 1 kHz, for a recorder that a loaded
  machine stalls) messages per topic, volatile; matches the
  default publishers of rclpy. ``--best-effort`` subscribes best effort instead.
* Topic names are stored fully resolved and absolute (``/imu/body``, ``/NS/imu/body``), as
  ``ros2 bag record`` stores them.
* ``--layout`` (``full`` by default) names the vehicle layout: the default topics are that
  layout's (:func:`default_topics`: its corners' accelerometers, the IMU, the displacement
  sensors, the inputs) and a layout other than ``full`` is stored as the custom data
  ``ride7dof.layout``, as :func:`ride7dof_ros.io.recording.write_recording` stores it, so that
  :func:`~ride7dof_ros.io.recording.read_recording` reads the recording in its layout.
* Log times are sample times: a message with a header (``sensor_msgs/msg/Imu``,
  ``sensor_msgs/msg/JointState``, ``nav_msgs/msg/Odometry``) is logged at its header stamp, and
  an array the node publishes itself (:data:`NODE_ARRAYS`: ``applied/road_heights``,
  ``applied/actuator_forces``, ``tire/loads``, a ``Float64MultiArray`` whose first layout
  dimension is labelled ``ride7dof_sim/applied@<stamp ns>``,
  :func:`ride7dof_ros.io.cdr.applied_label`) at the stamp of its label. Any other message
  (``Float64MultiArray`` commands, ``Float64``, and ``/diagnostics``, whose stamps may use
  another clock) is logged at the header stamp of the newest sensor sample *published before
  it*: the recorder keeps the DDS source timestamps of recent sensor samples and looks the
  message's source timestamp up among them, so the order in which the executor happens to take
  messages does not matter. (For a command on an input topic, that is the sample that was
  newest when it was sent.) Log times of a topic are raised by 1 ns where needed so that they
  strictly increase. A message sent before any sensor sample is logged at the first sensor
  stamp; if no sensor sample ever comes, at the wall-clock receive time.
* SIGINT and SIGTERM close the recording cleanly (queued messages are taken first, until none
  came for :data:`DRAIN_QUIET` s, for at most :data:`DRAIN_TIME` s; a publisher that must lose
  nothing calls ``wait_for_all_acked()`` before stopping the recorder): ``metadata.yaml``
  then matches the MCAP file. A second signal skips the draining.
* SIGKILL: the open MCAP chunk is closed and the file flushed to the operating system every
  :data:`FLUSH_PERIOD` s (rosbags' writer alone closes a chunk only every 1 MiB), so a killed
  recorder loses at most the last ``FLUSH_PERIOD`` s; ``ride7dof repair DIR`` rebuilds the
  rest into a complete recording. (The data are in the OS page cache, not on disk: a power cut
  can lose more.)
* Load shedding: a third party that floods an input topic (``road/wheel_heights``,
  ``actuator/forces``) must not make the recorder lose sensor samples. The node's applied
  inputs (``applied/*``) are always recorded; the messages on the input topics are recorded up
  to ``--max-input-rate`` per topic (:class:`InputShedder`, a token bucket), the rest are counted
  and named in the closing line (``N external input messages beyond ... not recorded``) and in
  one line on stderr when the shedding starts. One executor callback takes at most
  :data:`TAKE_BATCH` messages, so a flooded topic cannot keep the sensor topics waiting.
* A sensor sample that never reached the recorder (the recorder was held back longer than the
  publisher's history lasts) is not silent: the publishers' sequence numbers show it
  (:class:`~ride7dof_ros.ros.inputs.SequenceGaps`); one line on stderr names the topic when it
  first happens, and the closing line counts them (``N sensor samples lost before they reached
  the recorder``).
* ``--also TOPIC ...`` adds known topics to the default (or ``--topics``) ones: the node
  passes its ground-truth topics (``odom``, ``joint_states``, ``tire/loads``) when it
  publishes them.
* ``--feed FD`` (what the simulator node passes when it starts the recorder): the topics with a
  header (sensors, ground truth) and the node's own arrays come through that pipe
  (:mod:`ride7dof_ros.io.feed`) instead of DDS,
  so that the node's samples cost neither process a DDS message each; the other topics (the
  input commands, the speed, ``/diagnostics``) are still subscribed. The feed's records carry the
  wall-clock time the node published each sample, which stands for its DDS source timestamp in
  the stamping rule above. The recorder reads the feed to its end (the node closes it after its
  last sample) before it closes the recording; samples the node could not keep for it (held
  back longer than the node's 5 s) come as loss records and are counted like the lost ones
  above.
* Less than :data:`MIN_FREE` free on the disk refuses the start (exit 2). A write error later
  (full disk, file size limit) is logged as one line on stderr, the recording
  is left as far as it got (``ride7dof repair`` reads it) and the recorder exits with code 1;
  the simulator, another process, goes on.
* When the recorder was started by the simulator node (its parent process runs
  ``ride7dof_sim`` or ``ride7dof_ros.ros.node``) and that process dies without stopping it
  (the node was killed), the recorder notices within :data:`PARENT_CHECK` s and closes the
  recording cleanly instead of recording nothing forever. ``--stop-with-parent yes|no`` forces
  the choice.
* Exit codes: 0 after a clean stop, 1 after a write error, 2 for a bad command line or path.
"""

from __future__ import annotations

import argparse
import bisect
import collections
import os
import shutil
import queue
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from ride7dof_ros.core.layout import LAYOUT_NAMES
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io import topics
from ride7dof_ros.io.cdr import applied_stamp_ns, header_stamp_ns
from ride7dof_ros.io.feed import FeedReader
from ride7dof_ros.io.recording import TYPESTORE, check_new, open_writer
from ride7dof_ros.ros.inputs import SequenceGaps

#: Depth of each subscription's queue (messages).
QUEUE_DEPTH = 5000

#: Longest time between two flushes of the MCAP file to the operating system (s).
FLUSH_PERIOD = 0.25

#: Longest time spent taking queued messages after a stop signal (s).
DRAIN_TIME = 5.0

#: The draining after a stop signal ends when no message came for this long (s).
DRAIN_QUIET = 0.3

#: Least free disk space to start recording (bytes); about 40 s of uncompressed data at 1 kHz.
MIN_FREE = 16 * 2 ** 20

#: Period of the check that the parent process still lives (s).
PARENT_CHECK = 0.5

#: Words in a parent's command line that make the recorder stop when the parent dies.
PARENT_NAMES = ('ride7dof_sim', 'ride7dof_ros.ros.node')

#: Most messages without a header waiting for their sensor sample (more are dropped).
MAX_PENDING = 100_000

#: Most messages recorded per input topic (not ``applied/*``) and second.
MAX_INPUT_RATE = 2000.0

#: Most messages one executor callback takes from its subscription before the next topic's turn.
TAKE_BATCH = 500


def default_topics(layout: str = 'full') -> dict[str, str]:
    """
    Return the topics recorded by default for ``layout`` (relative names) and their types.

    Every topic a recording of that layout may hold
    (:func:`ride7dof_ros.io.topics.recording_types`): the IMU, the accelerometers at the
    layout's corners, the displacement sensors, the inputs and the speed; sensor topics first.
    """
    return topics.recording_types(layout)


#: Topics recorded by default for the full car (relative names) and their types.
DEFAULT_TOPICS = default_topics('full')

#: Types of the other topics ``--topics`` may name.
KNOWN_TYPES = {**topics.READABLE_TYPES, **topics.GROUND_TRUTH_TYPES,
               topics.DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
               topics.CLOCK: 'rosgraph_msgs/msg/Clock'}

#: Message types whose header stamp is the sample time.
STAMPED_TYPES = frozenset({topics.IMU_TYPE, topics.JOINT_TYPE, topics.ODOM_TYPE})
#: Array topics the node publishes itself, stamped by the label of their first dimension: never
#: shed, and through the feed when the node started the recorder.
NODE_ARRAYS = frozenset({*topics.APPLIED.values(), topics.TIRE_LOADS})


class RecordingSink:
    """
    The file side of the recorder: stamps and writes serialised messages, flushes on time.

    It needs no ROS: :meth:`write` takes the bytes a raw subscription delivers and the DDS
    source timestamp of the message (see the module docstring for the stamping rule).

    Parameters
    ----------
    path : str or Path
        New recording directory.
    compress : bool
        zstd-compress the MCAP chunks.
    flush_period : float
        Longest time between two flushes to the operating system (s).
    layout : str
        The vehicle layout, stored as the custom data ``ride7dof.layout`` unless ``full``.
    """

    #: Sensor samples whose source timestamps are kept for the look-up.
    HISTORY = 20_000

    #: Longest time a message without a header waits for a later sensor sample (s).
    WAIT = 0.5

    def __init__(self, path: str | Path, compress: bool = True,
                 flush_period: float = FLUSH_PERIOD, layout: str = 'full') -> None:
        """Open the recording; raise :class:`RecordingError` if it cannot be created."""
        self.path = Path(path)
        self.flush_period = float(flush_period)
        if layout not in LAYOUT_NAMES:
            raise RecordingError(f'unknown layout {layout!r}; known: {", ".join(LAYOUT_NAMES)}')
        self.writer = open_writer(self.path, compress)
        if layout != 'full':  # as write_recording names it
            self.writer.set_custom_data('ride7dof.layout', layout)
        self.connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.last_ns: dict[str, int] = {}
        self.latest_ns: int | None = None
        self.history_src: collections.deque[int] = collections.deque(maxlen=self.HISTORY)
        self.history_ns: collections.deque[int] = collections.deque(maxlen=self.HISTORY)
        self.pending: collections.deque[tuple[str, str, bytes, int, float]] = \
            collections.deque()
        self.dropped = 0
        self.bad_stamps = 0
        self.last_flush = time.monotonic()
        # rosbags' MCAP writer closes a chunk only past 1 MiB; flush() closes it on time
        self._chunked = all(hasattr(self.writer.storage, name)
                            for name in ('chunk', 'bio', 'close_chunk'))

    def _connection(self, topic: str, msgtype: str):
        conn = self.connections.get(topic)
        if conn is None:
            conn = self.writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            self.connections[topic] = conn
            self.counts[topic] = 0
        return conn

    def _put(self, topic: str, msgtype: str, ns: int, data: bytes) -> None:
        try:
            self.writer.write(self._connection(topic, msgtype), ns, data)
        except Exception as err:  # an OS error of the file, or rosbags' own
            raise RecordingError(f'writing recording {self.path} failed: {err}') from err
        self.counts[topic] += 1
        self.last_ns[topic] = ns

    def _sample_at(self, source_ns: int) -> int:
        """Return the stamp of the newest sensor sample published at or before ``source_ns``."""
        index = bisect.bisect_right(self.history_src, source_ns) - 1 if source_ns else -1
        if source_ns and index >= 0:
            return self.history_ns[index]
        if source_ns and self.history_ns:
            return self.history_ns[0]
        return self.latest_ns

    def _resolve(self, until_src: int | None, now: float) -> None:
        """Write waiting messages sent before ``until_src`` (or waiting too long)."""
        while self.pending:
            topic, msgtype, data, source_ns, since = self.pending[0]
            if until_src is not None and source_ns and source_ns >= until_src \
                    and now - since < self.WAIT:
                break
            self.pending.popleft()
            ns = max(self._sample_at(source_ns), self.last_ns.get(topic, -1) + 1)
            self._put(topic, msgtype, ns, data)

    def write(self, topic: str, msgtype: str, data: bytes, source_ns: int = 0) -> None:
        """
        Write one serialised message of ``topic`` (absolute name) at its sample time.

        ``source_ns`` is the DDS source timestamp (ns, 0 when unknown). Messages without a
        header wait until a sensor sample published after them has arrived.

        Raises
        ------
        RecordingError
            When the file cannot be written.
        """
        data = bytes(data)
        now = time.monotonic()
        if msgtype in STAMPED_TYPES:
            try:
                ns = header_stamp_ns(data)
            except ValueError:
                self.bad_stamps += 1
                ns = None
            if ns is not None:
                if self.latest_ns is None or ns > self.latest_ns:
                    self.latest_ns = ns
                    if source_ns and (not self.history_src or source_ns >= self.history_src[-1]):
                        self.history_src.append(source_ns)
                        self.history_ns.append(ns)
                self._put(topic, msgtype, ns, data)
                self._resolve(source_ns or None, now)
                return
        if msgtype == topics.ARRAY_TYPE:
            ns = applied_stamp_ns(data)
            if ns is not None:
                self._put(topic, msgtype, ns, data)
                return
        if len(self.pending) >= MAX_PENDING:
            self.dropped += 1
            return
        self.pending.append((topic, msgtype, data, source_ns, now))
        if self.latest_ns is not None:
            self._resolve(self.history_src[-1] if self.history_src else None, now)

    def maybe_flush(self, now: float | None = None) -> None:
        """Flush when :attr:`flush_period` has passed since the last flush."""
        now = time.monotonic() if now is None else now
        if now - self.last_flush >= self.flush_period:
            self.flush()
            self.last_flush = now

    def flush(self) -> None:
        """Close the open MCAP chunk (when it holds messages) and flush the file to the OS."""
        if self.latest_ns is not None:
            self._resolve(None if not self.history_src else self.history_src[-1],
                          time.monotonic())
        if not self._chunked:
            return
        storage = self.writer.storage
        try:
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()
        except Exception as err:
            raise RecordingError(f'writing recording {self.path} failed: {err}') from err

    def close(self) -> None:
        """Write what waits, then the MCAP summary and ``metadata.yaml``."""
        if self.latest_ns is not None:
            self._resolve(None, time.monotonic())
        while self.pending:
            topic, msgtype, data, _, _ = self.pending.popleft()
            ns = max(time.time_ns(), self.last_ns.get(topic, -1) + 1)
            self._put(topic, msgtype, ns, data)
        try:
            self.writer.close()
        except Exception as err:
            raise RecordingError(f'closing recording {self.path} failed: {err}') from err

    def abort(self) -> None:
        """Close the file as it is, without summary or metadata (after a write error)."""
        try:
            self.writer.abort()
        except Exception:  # noqa: BLE001 - the write error is the one to report
            pass

    @property
    def total(self) -> int:
        """Messages written so far."""
        return sum(self.counts.values())


class InputShedder:
    """
    Token bucket per input topic: which external messages to record, and how many were not.

    Parameters
    ----------
    rate : float
        Messages recorded per topic and second in the long run (0: none).
    burst : float
        Messages recorded at once after a quiet time (s of ``rate``).

    Attributes
    ----------
    dropped : dict
        Messages not recorded, by topic.
    """

    def __init__(self, rate: float = MAX_INPUT_RATE, burst: float = 0.5) -> None:
        self.rate = float(rate)
        self.capacity = max(self.rate * burst, 1.0) if self.rate > 0 else 0.0
        self.dropped: dict[str, int] = {}
        self._tokens: dict[str, tuple[float, float]] = {}

    def allow(self, topic: str, now: float) -> bool:
        """Return whether to record an external message of ``topic`` arriving at ``now`` (s)."""
        tokens, last = self._tokens.get(topic, (self.capacity, now))
        tokens = min(self.capacity, tokens + (now - last) * self.rate)
        if tokens >= 1.0:
            self._tokens[topic] = (tokens - 1.0, now)
            return True
        self._tokens[topic] = (tokens, now)
        self.dropped[topic] = self.dropped.get(topic, 0) + 1
        return False

    @property
    def total(self) -> int:
        """Messages not recorded, over every topic."""
        return sum(self.dropped.values())


def build_parser() -> argparse.ArgumentParser:
    """Return the recorder's argument parser."""
    parser = argparse.ArgumentParser(
        prog='ride7dof_recorder', description='Record the ride7dof topics to a rosbag2/MCAP '
        'directory in a process of its own (SIGINT or SIGTERM stops it cleanly).')
    parser.add_argument('--out', required=True, type=Path, help='new recording directory')
    parser.add_argument('--namespace', default='', help='namespace of the simulator node')
    parser.add_argument('--layout', default='full', choices=LAYOUT_NAMES,
                        help="the vehicle's layout: its topics by default, stored in the "
                             'recording (default: full)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='topics to record (relative names resolve in the namespace); '
                             "default: the layout's sensor topics, the inputs and the speed, "
                             f'for the full car {" ".join(DEFAULT_TOPICS)}')
    parser.add_argument('--also', nargs='+', metavar='TOPIC', default=[],
                        help='record these known topics too, on top of the default or --topics '
                             '(the node passes its ground truth: '
                             f'{" ".join(topics.GROUND_TRUTH_TYPES)})')
    parser.add_argument('--diagnostics', action='store_true', help='record /diagnostics too')
    parser.add_argument('--best-effort', action='store_true',
                        help='subscribe best effort instead of reliable')
    parser.add_argument('--no-compress', action='store_true',
                        help='write uncompressed MCAP chunks')
    parser.add_argument('--stop-with-parent', choices=('auto', 'yes', 'no'), default='auto',
                        help='close the recording when the parent process dies (auto: when '
                             'the parent is the simulator node)')
    parser.add_argument('--flush-period', type=float, default=FLUSH_PERIOD,
                        help='longest time between flushes to the OS (s)')
    parser.add_argument('--feed', type=int, metavar='FD',
                        help='take the sensor topics from this pipe instead of DDS (the '
                             'simulator node passes its samples so, ride7dof_ros.io.feed)')
    parser.add_argument('--max-input-rate', type=float, default=MAX_INPUT_RATE,
                        help='most messages recorded per input topic and second (the '
                             "node's applied/* inputs are always recorded)")
    return parser


def _topic_types(args: argparse.Namespace) -> dict[str, str]:
    wanted = default_topics(args.layout) if not args.topics else {}
    for topic in [*(args.topics or ()), *args.also]:
        msgtype = (KNOWN_TYPES.get(topic) or KNOWN_TYPES.get(topics.relative(topic))
                   or KNOWN_TYPES.get(topics.absolute(topic)))
        if msgtype is None:
            raise RecordingError(f'topic {topic!r} is not one the recorder knows the type of '
                                 f'({", ".join(KNOWN_TYPES)})')
        wanted[topic] = msgtype
    if args.diagnostics:
        wanted[topics.DIAGNOSTICS] = KNOWN_TYPES[topics.DIAGNOSTICS]
    # sensor topics first, so that one wait of the executor takes them before the inputs
    return dict(sorted(wanted.items(), key=lambda item: item[1] not in STAMPED_TYPES))


def parent_is_simulator(pid: int) -> bool:
    """Return True when process ``pid`` runs the simulator node (Linux ``/proc``)."""
    try:
        cmdline = Path(f'/proc/{pid}/cmdline').read_bytes().decode(errors='replace')
    except OSError:
        return False
    return any(name in cmdline for name in PARENT_NAMES)


def _source_ns(info) -> int:
    """Return the DDS source timestamp (ns) of a message's info, or 0."""
    try:
        return int(info['source_timestamp'])
    except (TypeError, KeyError, ValueError):
        return 0


class _Feed:
    """The recorder's side of the node's feed: a thread reads it, the executor writes."""

    def __init__(self, node, fd: int, fed: dict[str, str], sink: RecordingSink,
                 lost: dict[str, int], failure: list) -> None:
        self.fed, self.sink, self.lost, self.failure = fed, sink, lost, failure
        self.queue: queue.SimpleQueue = queue.SimpleQueue()
        self.done = False
        self.guard = node.create_guard_condition(self.take)
        self.thread = threading.Thread(target=self._read, args=(FeedReader(fd),),
                                       name='ride7dof_feed', daemon=True)
        self.thread.start()

    def _read(self, reader: FeedReader) -> None:
        try:
            for records in reader.records():
                self.queue.put(records)
                self.guard.trigger()
        except OSError as err:
            self.queue.put(RecordingError(f'reading the feed failed: {err}'))
        self.queue.put(None)
        self.guard.trigger()

    def take(self) -> None:
        """Write every record read so far (in the executor's thread, like the callbacks)."""
        while not self.failure:
            try:
                records = self.queue.get_nowait()
            except queue.Empty:
                return
            if records is None:
                self.done = True
                continue
            if isinstance(records, RecordingError):
                self.failure.append(records)
                return
            try:
                for topic, source_ns, data in records:
                    msgtype = self.fed.get(topic)
                    if msgtype is None:
                        continue
                    if data is None:
                        self.lost[topic] = self.lost.get(topic, 0) + source_ns
                        print(f'ride7dof_recorder: {topic}: {source_ns} samples never reached '
                              f'the recorder (it was held back longer than the node keeps '
                              f'them)', file=sys.stderr, flush=True)
                    else:
                        self.sink.write(topic, msgtype, data, source_ns)
            except RecordingError as err:
                self.failure.append(err)


def _message_class(msgtype: str):
    import importlib

    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the recorder until SIGINT or SIGTERM and return its exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    user_args = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    args = build_parser().parse_args(user_args)
    try:
        wanted = _topic_types(args)
        check_new(args.out)
        free = shutil.disk_usage(args.out.absolute().parent).free
        if free < MIN_FREE:
            raise RecordingError(f'cannot record to {args.out}: only {free / 2**20:.1f} MiB '
                                 f'free on its disk (at least {MIN_FREE // 2**20} MiB needed)')
        if not args.max_input_rate >= 0.0:
            raise RecordingError(f'--max-input-rate must not be negative, got '
                                 f'{args.max_input_rate}')
        if not 0.01 <= args.flush_period <= 10.0:
            raise RecordingError(f'--flush-period must be from 0.01 to 10 s, got '
                                 f'{args.flush_period}')
    except RecordingError as err:
        print(f'ride7dof_recorder: error: {err}', file=sys.stderr)
        return 2
    return _run(args, wanted, argv)


def _run(args: argparse.Namespace, wanted: dict[str, str], argv: list[str]) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.validate_namespace import validate_namespace

    stop = {'signals': 0}
    parent = os.getppid()
    watch_parent = args.stop_with_parent == 'yes' or (
        args.stop_with_parent == 'auto' and parent_is_simulator(parent))

    def on_signal(signum, frame):  # noqa: ARG001 - signal handler signature
        stop['signals'] += 1

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    try:
        rclpy.init(args=['ride7dof_recorder', *ros_args],
                   signal_handler_options=SignalHandlerOptions.NO)
        validate_namespace(topics.absolute(args.namespace) if args.namespace else '/')
        node = rclpy.create_node('ride7dof_recorder', namespace=args.namespace or '/')
    except Exception as err:  # rclpy's own errors for bad --ros-args or a bad namespace
        print(f'ride7dof_recorder: error: cannot start ROS: {type(err).__name__}: '
              f'{" ".join(str(err).split())}',
              file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        sink = RecordingSink(args.out, compress=not args.no_compress,
                             flush_period=args.flush_period, layout=args.layout)
    except RecordingError as err:
        print(f'ride7dof_recorder: error: {err}', file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    reliability = (ReliabilityPolicy.BEST_EFFORT if args.best_effort
                   else ReliabilityPolicy.RELIABLE)
    qos = QoSProfile(depth=QUEUE_DEPTH, history=HistoryPolicy.KEEP_LAST,
                     reliability=reliability)
    failure: list[RecordingError] = []
    subs = []
    names: list[str] = []
    shedder = InputShedder(args.max_input_rate)

    lost: dict[str, int] = {}

    def make_callback(index: int, msgtype: str, is_input: bool):
        gaps = SequenceGaps() if msgtype in STAMPED_TYPES else None

        def count_lost(topic: str, info) -> None:
            try:
                missed = gaps.add(info['publication_sequence_number'])
            except (TypeError, KeyError):
                return
            if missed:
                if topic not in lost:
                    print(f'ride7dof_recorder: {topic}: {missed} samples never reached the '
                          f'recorder (it was held back longer than the publisher keeps them)',
                          file=sys.stderr, flush=True)
                lost[topic] = lost.get(topic, 0) + missed

        def keep(topic: str, data: bytes) -> bool:
            if not is_input:
                return True
            if shedder.allow(topic, time.monotonic()):
                return True
            if shedder.dropped[topic] == 1:
                print(f'ride7dof_recorder: {topic}: external messages beyond '
                      f'{args.max_input_rate:g}/s are not recorded (counted)', file=sys.stderr,
                      flush=True)
            return False

        def callback(data: bytes, info) -> None:
            if failure:
                return
            sub, topic = subs[index], names[index]
            try:
                if gaps is not None:
                    count_lost(topic, info)
                if keep(topic, data):
                    sink.write(topic, msgtype, data, _source_ns(info))
                # take what else is queued now: one executor wait per message is too slow
                # for ~10 topics at 1-2 kHz; at most TAKE_BATCH, so that a flooded topic does
                # not keep the others waiting
                handle = sub.handle
                for _ in range(TAKE_BATCH):
                    with handle:
                        more = handle.take_message(sub.msg_type, True)
                    if more is None:
                        break
                    if gaps is not None:
                        count_lost(topic, more[1])
                    if keep(topic, more[0]):
                        sink.write(topic, msgtype, more[0], _source_ns(more[1]))
            except RecordingError as err:
                failure.append(err)
            except Exception as err:  # noqa: BLE001 - never leave the recording unclosed
                failure.append(RecordingError(f'recording {args.out}: topic {topic}: '
                                              f'{type(err).__name__}: {err}'))
        return callback

    fed: dict[str, str] = {}  # absolute name -> type, of the topics the feed brings
    for topic, msgtype in wanted.items():
        own = topics.relative(topic) in NODE_ARRAYS  # the node's applied inputs, tire loads
        if args.feed is not None and (msgtype in STAMPED_TYPES or own):
            fed[node.resolve_topic_name(topic)] = msgtype
            continue
        is_input = msgtype == topics.ARRAY_TYPE and not own
        subs.append(node.create_subscription(_message_class(msgtype), topic,
                                             make_callback(len(subs), msgtype, is_input), qos,
                                             raw=True))
        names.append(subs[-1].topic_name)
    feed = None if args.feed is None else _Feed(node, args.feed, fed, sink, lost, failure)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print(f'recorder: ready {args.out} ({len(subs) + len(fed)} topics: '
          f'{" ".join([*fed, *(s.topic_name for s in subs)])})', flush=True)
    code = 0
    next_parent_check = time.monotonic() + PARENT_CHECK
    try:
        while not stop['signals'] and not failure:
            executor.spin_once(timeout_sec=0.05)
            try:
                sink.maybe_flush()
            except RecordingError as err:
                failure.append(err)
            if watch_parent and time.monotonic() > next_parent_check:
                next_parent_check = time.monotonic() + PARENT_CHECK
                if os.getppid() != parent:
                    print(f'ride7dof_recorder: the simulator (pid {parent}) is gone; closing '
                          f'{args.out}', file=sys.stderr, flush=True)
                    break
        # drain what is queued: the feed to its end, and DDS until nothing came for
        # DRAIN_QUIET s; at most DRAIN_TIME s
        deadline = time.monotonic() + DRAIN_TIME
        quiet_since, seen = time.monotonic(), sink.total
        while not failure and stop['signals'] < 2 and time.monotonic() < deadline \
                and (time.monotonic() - quiet_since < DRAIN_QUIET
                     or (feed is not None and not feed.done)):
            executor.spin_once(timeout_sec=0.02)
            if sink.total != seen:
                quiet_since, seen = time.monotonic(), sink.total
        if feed is not None:
            feed.take()
        if not failure:
            try:
                sink.close()
            except RecordingError as err:
                failure.append(err)
        if failure:
            sink.abort()
            print(f'ride7dof_recorder: error: {failure[0]}; {sink.total} messages taken '
                  f'before it (`ride7dof repair {args.out}` recovers what reached the file)',
                  file=sys.stderr, flush=True)
            code = 1
        else:
            counts = ', '.join(f'{t} {n}' for t, n in sink.counts.items())
            shed = ', '.join(f'{t} {n}' for t, n in shedder.dropped.items())
            print(f'recorder: closed {args.out}: {sink.total} messages ({counts})'
                  + (f'; {sink.dropped} dropped' if sink.dropped else '')
                  + (f'; {shedder.total} external input messages beyond '
                     f'{args.max_input_rate:g}/s not recorded ({shed})' if shedder.total else '')
                  + (f'; {sum(lost.values())} sensor samples lost before they reached the '
                     f'recorder (' + ', '.join(f'{t} {n}' for t, n in lost.items()) + ')'
                     if lost else ''),
                  flush=True)
    finally:
        executor.shutdown(timeout_sec=0.1)
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
