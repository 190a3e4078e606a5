# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The recorder's file side, without ROS: stamping, writing, shedding and the node's feed.

:class:`RecordingSink` stamps serialised messages by the rules of
:mod:`ride7dof_ros.ros.recorder` and writes them with the ``rosbags`` rosbag2 writer;
:class:`InputShedder` bounds what a flood of an input topic adds to a recording;
:class:`FeedRecorder` writes the records of the simulator node's feed
(:mod:`ride7dof_ros.io.feed`) into a sink, with the shedding, the count of samples that never
came, and the ``/tf`` of each ``odom`` and ``joint_states`` sample when the node cannot
publish it (:mod:`ride7dof_ros.ros.frames`).
"""

from __future__ import annotations

import bisect
import collections
import struct
import sys
import time
from pathlib import Path

from ride7dof_ros.core.layout import LAYOUT_NAMES
from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io import topics
from ride7dof_ros.io.cdr import applied_stamp_ns, header_stamp_ns
from ride7dof_ros.io.recording import TYPESTORE, open_writer
from ride7dof_ros.ros.frames import TF, TF_TYPE, JointTf, OdomTf

#: Longest time between two flushes of the MCAP file to the operating system (s).
FLUSH_PERIOD = 0.25

#: Most messages without a header waiting for their sensor sample (more are dropped).
MAX_PENDING = 100_000

#: Most messages recorded per input topic (not ``applied/*``) and second.
MAX_INPUT_RATE = 2000.0

#: Message types whose header stamp is the sample time.
STAMPED_TYPES = frozenset({topics.IMU_TYPE, topics.JOINT_TYPE, topics.ODOM_TYPE})
#: Array topics the node publishes itself, stamped by the label of their first dimension: never
#: shed, and through the feed when the node started the recorder.
NODE_ARRAYS = frozenset({*topics.APPLIED.values(), topics.TIRE_LOADS})

_COUNT = struct.Struct('<I')
_STAMP = struct.Struct('<iI')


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
        if msgtype == TF_TYPE and len(data) >= 16 and _COUNT.unpack_from(data, 4)[0]:
            sec, nanosec = _STAMP.unpack_from(data, 8)  # the first transform's stamp
            ns = sec * 1_000_000_000 + nanosec
            self._put(topic, msgtype, max(ns, self.last_ns.get(topic, -1) + 1), data)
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


class FeedRecorder:
    """
    Writes the records of the node's feed into a sink.

    Parameters
    ----------
    sink : RecordingSink
        Where the messages go.
    fed : dict
        Type of each topic (absolute name) the feed brings; records of other topics are
        ignored.
    inputs : collection of str
        The input topics among them (the commands the node took), recorded up to the
        ``shedder``'s rate.
    shedder : InputShedder
        The token bucket of the input topics.
    tf_from : dict, optional
        ``{'odom': topic, 'joint_states': topic, 'wheels': {corner: (x, y, z)}}``: write the
        ``/tf`` of each sample of those topics (:class:`~ride7dof_ros.ros.frames.OdomTf`,
        :class:`~ride7dof_ros.ros.frames.JointTf`).

    Attributes
    ----------
    lost : dict
        Samples the node could not keep for the recorder, by topic.

    """

    def __init__(self, sink: RecordingSink, fed: dict[str, str], inputs, shedder: InputShedder,
                 tf_from: dict | None = None) -> None:
        self.sink, self.fed, self.inputs, self.shedder = sink, fed, frozenset(inputs), shedder
        self.lost: dict[str, int] = {}
        self.tf: dict[str, object] = {}
        if tf_from:
            if tf_from.get('odom'):
                self.tf[tf_from['odom']] = OdomTf()
            if tf_from.get('joint_states') and tf_from.get('wheels'):
                self.tf[tf_from['joint_states']] = JointTf(
                    {c: tuple(xyz) for c, xyz in tf_from['wheels'].items()})

    def write(self, records) -> None:
        """Write a batch of ``(topic, source_ns, data)`` records (``data`` None: a loss)."""
        sink, now = self.sink, time.monotonic()
        for topic, source_ns, data in records:
            msgtype = self.fed.get(topic)
            if msgtype is None:
                continue
            if data is None:
                self.lost[topic] = self.lost.get(topic, 0) + source_ns
                print(f'ride7dof_recorder: {topic}: {source_ns} samples never reached the '
                      f'recorder (it was held back longer than the node keeps them)',
                      file=sys.stderr, flush=True)
                continue
            if topic in self.inputs and not self.shedder.allow(topic, now):
                if self.shedder.dropped[topic] == 1:
                    print(f'ride7dof_recorder: {topic}: external messages beyond '
                          f'{self.shedder.rate:g}/s are not recorded (counted)', file=sys.stderr,
                          flush=True)
                continue
            sink.write(topic, msgtype, data, source_ns)
            derive = self.tf.get(topic)
            if derive is not None:
                _, message = derive.tf(data)
                sink.write(TF, TF_TYPE, message)
