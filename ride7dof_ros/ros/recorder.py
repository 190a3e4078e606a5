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
* ``--feed FD --fed TOPIC=TYPE ...`` (what the simulator node passes when it starts the
  recorder): every recorded topic comes through that pipe (:mod:`ride7dof_ros.io.feed`), named
  by ``--fed`` with the node's own resolved names, and the recorder starts no ROS at all (it
  starts in a fraction of the time and never waits for DDS discovery): the node's samples, its
  arrays, the speed, ``/tf_static``, the reports with ``--diagnostics`` and the input commands
  the node took (``--fed-inputs`` names those topics; they are shed as above), so a recording
  holds every command the node applied. The feed's records carry the wall-clock time the node
  published each sample (a command's own DDS source timestamp), which stand for the DDS source
  timestamps in the stamping rule above. The recording ends when the node closes the feed after
  its last sample (a stop signal reads on until then, :data:`DRAIN_TIME` at most); samples the
  node could not keep for it (held back longer than the node's 5 s) come as loss records and
  are counted like the lost ones above. ``--tf-from JSON`` (``{"odom": TOPIC,
  "joint_states": TOPIC, "wheels": {corner: [x, y, z]}}``) writes ``/tf`` from each sample of
  those topics (:mod:`ride7dof_ros.ros.frames`), for a node that cannot publish ``/tf`` itself
  (no ``tf2_msgs`` installed).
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
import json
import os
import select
import shutil
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from ride7dof_ros.core.layout import LAYOUT_NAMES
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io import topics
from ride7dof_ros.io.feed import PIPE_SIZE, parse
from ride7dof_ros.io.recording import TYPESTORE, check_new
from ride7dof_ros.ros.frames import TF, TF_STATIC, TF_TYPE
from ride7dof_ros.ros.inputs import SequenceGaps
from ride7dof_ros.ros.recording_sink import (
    FLUSH_PERIOD,
    MAX_INPUT_RATE,
    MAX_PENDING,
    NODE_ARRAYS,
    STAMPED_TYPES,
    FeedRecorder,
    InputShedder,
    RecordingSink,
)

__all__ = ['DEFAULT_TOPICS', 'FLUSH_PERIOD', 'InputShedder', 'KNOWN_TYPES', 'MAX_INPUT_RATE',
           'MAX_PENDING', 'RecordingSink', 'build_parser', 'default_topics', 'main']

#: Depth of each subscription's queue (messages).
QUEUE_DEPTH = 5000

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
               topics.CLOCK: 'rosgraph_msgs/msg/Clock', TF: TF_TYPE, TF_STATIC: TF_TYPE}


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
                        help='take every topic from this pipe instead of DDS, without ROS (the '
                             'simulator node passes its messages so, ride7dof_ros.io.feed)')
    parser.add_argument('--fed', nargs='+', metavar='TOPIC=TYPE', default=[],
                        help='with --feed: the topics (absolute names) the feed brings')
    parser.add_argument('--fed-inputs', nargs='+', metavar='TOPIC', default=[],
                        help='with --feed: which of them are input commands (shed beyond '
                             '--max-input-rate)')
    parser.add_argument('--tf-from', metavar='JSON',
                        help='with --feed: write /tf from these odom and joint_states topics '
                             '(ride7dof_ros.ros.frames)')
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


def _message_class(msgtype: str):
    import importlib

    package, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the recorder until SIGINT or SIGTERM (or the feed's end) and return its exit code."""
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
        fed = _fed_types(args)
        tf_from = json.loads(args.tf_from) if args.tf_from else None
    except (RecordingError, ValueError) as err:
        print(f'ride7dof_recorder: error: {err}', file=sys.stderr)
        return 2
    stop = _Stop(args.stop_with_parent)
    if args.feed is not None:
        return _run_feed(args, fed, tf_from, stop)
    return _run_dds(args, wanted, argv, stop)


def _fed_types(args: argparse.Namespace) -> dict[str, str]:
    """Return the type of each topic ``--fed`` names (``TOPIC=TYPE``)."""
    fed = {}
    for item in args.fed:
        topic, sep, msgtype = item.partition('=')
        if not sep or not topic.startswith('/') or msgtype not in TYPESTORE.types:
            raise RecordingError(f'--fed takes absolute TOPIC=TYPE of a known type, got '
                                 f'{item!r}')
        fed[topic] = msgtype
    if args.feed is not None and not fed:
        raise RecordingError('--feed needs --fed: the topics the feed brings')
    return fed


class _Stop:
    """The stop signals counted, and the parent process watched when it is the simulator."""

    def __init__(self, stop_with_parent: str) -> None:
        self.signals = 0
        self.parent = os.getppid()
        self.watch = stop_with_parent == 'yes' or (
            stop_with_parent == 'auto' and parent_is_simulator(self.parent))
        self._next_check = time.monotonic() + PARENT_CHECK
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)

    def _on_signal(self, signum, frame) -> None:  # noqa: ARG002 - signal handler signature
        self.signals += 1

    def parent_gone(self, out: Path) -> bool:
        """Return True (once said on stderr) when the simulator that started us is gone."""
        if not self.watch or time.monotonic() < self._next_check:
            return False
        self._next_check = time.monotonic() + PARENT_CHECK
        if os.getppid() == self.parent:
            return False
        print(f'ride7dof_recorder: the simulator (pid {self.parent}) is gone; closing {out}',
              file=sys.stderr, flush=True)
        return True


def _open_sink(args: argparse.Namespace) -> RecordingSink | None:
    try:
        return RecordingSink(args.out, compress=not args.no_compress,
                             flush_period=args.flush_period, layout=args.layout)
    except RecordingError as err:
        print(f'ride7dof_recorder: error: {err}', file=sys.stderr)
        return None


def _close(sink: RecordingSink, failure: list, args: argparse.Namespace,
           shedder: InputShedder, lost: dict[str, int]) -> int:
    """Close the recording (or abort it after a failure), print the closing line; the code."""
    if not failure:
        try:
            sink.close()
        except RecordingError as err:
            failure.append(err)
    if failure:
        sink.abort()
        print(f'ride7dof_recorder: error: {failure[0]}; {sink.total} messages taken before it '
              f'(`ride7dof repair {args.out}` recovers what reached the file)', file=sys.stderr,
              flush=True)
        return 1
    counts = ', '.join(f'{t} {n}' for t, n in sink.counts.items())
    shed = ', '.join(f'{t} {n}' for t, n in shedder.dropped.items())
    print(f'recorder: closed {args.out}: {sink.total} messages ({counts})'
          + (f'; {sink.dropped} dropped' if sink.dropped else '')
          + (f'; {shedder.total} external input messages beyond {args.max_input_rate:g}/s not '
             f'recorded ({shed})' if shedder.total else '')
          + (f'; {sum(lost.values())} sensor samples lost before they reached the recorder ('
             + ', '.join(f'{t} {n}' for t, n in lost.items()) + ')' if lost else ''),
          flush=True)
    return 0


def _run_feed(args: argparse.Namespace, fed: dict[str, str], tf_from: dict | None,
              stop: _Stop) -> int:
    """
    Record what the node's feed brings, without ROS, until the feed ends.

    The node closes the feed after its last sample, which ends the recording; a stop signal
    reads on until then for :data:`DRAIN_TIME` s at most, a second one at once.
    """
    sink = _open_sink(args)
    if sink is None:
        return 2
    shedder = InputShedder(args.max_input_rate)
    inputs = [topic for topic in args.fed_inputs if topic in fed]
    feed = FeedRecorder(sink, fed, inputs, shedder, tf_from)
    print(f'recorder: ready {args.out} ({len(fed)} topics: {" ".join(fed)})', flush=True)
    failure: list[RecordingError] = []
    fd, buf, deadline = args.feed, bytearray(), None
    try:
        while not failure and stop.signals < 2:
            if stop.signals and deadline is None:
                deadline = time.monotonic() + DRAIN_TIME
            if (deadline is not None and time.monotonic() > deadline) \
                    or stop.parent_gone(args.out):
                break
            try:
                ready = select.select([fd], [], [], 0.05)[0]
                data = os.read(fd, PIPE_SIZE) if ready else None
            except InterruptedError:
                continue
            if data == b'':
                break  # the node closed the feed after its last sample
            if data:
                buf += data
                records, used = parse(buf)
                del buf[:used]
                feed.write(records)
            sink.maybe_flush()
    except RecordingError as err:
        failure.append(err)
    finally:
        os.close(fd)
    return _close(sink, failure, args, shedder, feed.lost)


class _DdsRecorder:
    """The raw subscriptions of the DDS recorder and their callbacks (rclpy imported)."""

    def __init__(self, node, args: argparse.Namespace, sink: RecordingSink, qos) -> None:
        self.node, self.args, self.sink, self.qos = node, args, sink, qos
        self.failure: list[RecordingError] = []
        self.subs: list = []
        self.names: list[str] = []
        self.shedder = InputShedder(args.max_input_rate)
        self.lost: dict[str, int] = {}

    def subscribe(self, topic: str, msgtype: str) -> None:
        """Subscribe ``topic`` raw; an input topic's messages are shed beyond the rate."""
        is_input = msgtype == topics.ARRAY_TYPE and topics.relative(topic) not in NODE_ARRAYS
        self.subs.append(self.node.create_subscription(
            _message_class(msgtype), topic, self._callback(len(self.subs), msgtype, is_input),
            self.qos, raw=True))
        self.names.append(self.subs[-1].topic_name)

    def _count_lost(self, gaps: SequenceGaps, topic: str, info) -> None:
        try:
            missed = gaps.add(info['publication_sequence_number'])
        except (TypeError, KeyError):
            return
        if missed:
            if topic not in self.lost:
                print(f'ride7dof_recorder: {topic}: {missed} samples never reached the '
                      f'recorder (it was held back longer than the publisher keeps them)',
                      file=sys.stderr, flush=True)
            self.lost[topic] = self.lost.get(topic, 0) + missed

    def _keep(self, topic: str) -> bool:
        if self.shedder.allow(topic, time.monotonic()):
            return True
        if self.shedder.dropped[topic] == 1:
            print(f'ride7dof_recorder: {topic}: external messages beyond '
                  f'{self.args.max_input_rate:g}/s are not recorded (counted)', file=sys.stderr,
                  flush=True)
        return False

    def _callback(self, index: int, msgtype: str, is_input: bool):
        gaps = SequenceGaps() if msgtype in STAMPED_TYPES else None

        def take(topic: str, data: bytes, info) -> None:
            if gaps is not None:
                self._count_lost(gaps, topic, info)
            if not is_input or self._keep(topic):
                self.sink.write(topic, msgtype, data, _source_ns(info))

        def callback(data: bytes, info) -> None:
            if self.failure:
                return
            sub, topic = self.subs[index], self.names[index]
            try:
                take(topic, data, info)
                # take what else is queued now: one executor wait per message is too slow for
                # ~10 topics at 1-2 kHz; at most TAKE_BATCH, so that a flooded topic does not
                # keep the others waiting
                handle = sub.handle
                for _ in range(TAKE_BATCH):
                    with handle:
                        more = handle.take_message(sub.msg_type, True)
                    if more is None:
                        break
                    take(topic, more[0], more[1])
            except RecordingError as err:
                self.failure.append(err)
            except Exception as err:  # noqa: BLE001 - never leave the recording unclosed
                self.failure.append(RecordingError(f'recording {self.args.out}: topic {topic}: '
                                                   f'{type(err).__name__}: {err}'))
        return callback


def _start_ros(args: argparse.Namespace, argv: list[str]):
    """Initialise rclpy and create the recorder's node; None (said on stderr) when it fails."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from rclpy.validate_namespace import validate_namespace

    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    try:
        rclpy.init(args=['ride7dof_recorder', *ros_args],
                   signal_handler_options=SignalHandlerOptions.NO)
        validate_namespace(topics.absolute(args.namespace) if args.namespace else '/')
        return rclpy.create_node('ride7dof_recorder', namespace=args.namespace or '/')
    except Exception as err:  # rclpy's own errors for bad --ros-args or a bad namespace
        print(f'ride7dof_recorder: error: cannot start ROS: {type(err).__name__}: '
              f'{" ".join(str(err).split())}', file=sys.stderr)
        rclpy.try_shutdown()
        return None


def _run_dds(args: argparse.Namespace, wanted: dict[str, str], argv: list[str],
             stop: _Stop) -> int:
    """Record the ``wanted`` topics over DDS until a stop signal (or the parent's end)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    node = _start_ros(args, argv)
    if node is None:
        return 2
    sink = _open_sink(args)
    if sink is None:
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    reliability = (ReliabilityPolicy.BEST_EFFORT if args.best_effort
                   else ReliabilityPolicy.RELIABLE)
    rec = _DdsRecorder(node, args, sink, QoSProfile(depth=QUEUE_DEPTH, reliability=reliability,
                                                    history=HistoryPolicy.KEEP_LAST))
    for topic, msgtype in wanted.items():
        rec.subscribe(topic, msgtype)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print(f'recorder: ready {args.out} ({len(rec.subs)} topics: {" ".join(rec.names)})',
          flush=True)
    failure = rec.failure
    try:
        while not stop.signals and not failure and not stop.parent_gone(args.out):
            executor.spin_once(timeout_sec=0.05)
            try:
                sink.maybe_flush()
            except RecordingError as err:
                failure.append(err)
        # drain what is queued, until nothing came for DRAIN_QUIET s; at most DRAIN_TIME s
        deadline = time.monotonic() + DRAIN_TIME
        quiet_since, seen = time.monotonic(), sink.total
        while not failure and stop.signals < 2 and time.monotonic() < deadline \
                and time.monotonic() - quiet_since < DRAIN_QUIET:
            executor.spin_once(timeout_sec=0.02)
            if sink.total != seen:
                quiet_since, seen = time.monotonic(), sink.total
        return _close(sink, failure, args, rec.shedder, rec.lost)
    finally:
        executor.shutdown(timeout_sec=0.1)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
