# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The sample feed: the simulator node hands its serialised sensor messages to its recorder.

The node records its own sensor topics through a pipe to the recorder process it starts, not
through DDS: on a 2-core VM a message to a subscriber in another process costs the publisher
35-140 µs (the wake-up of the reader's thread is the expensive part), against about 5 µs to no
subscriber, and the recorder then pays as much again to take it, so ten sensor topics at 1 kHz
took most of a core in the two processes before anything else ran (measured 2026-12-22,
docs/benchmarks.md, "The recorder's feed"). Through the feed the node writes the bytes it has
already serialised, many steps in one non-blocking write, and the recorder wakes once per write.

Wire format: a stream of records, each ``<q source_ns><H name length><I data length>``
(little-endian), the absolute topic name (UTF-8) and the serialised message. ``source_ns`` is
the wall-clock time the node published the message (the clock of DDS source timestamps, which
the recorder compares with the source timestamps of the messages it takes over DDS). A record
with a negative ``source_ns`` and no data says that ``-source_ns`` messages of that topic were
lost: the recorder was held back for longer than the feed keeps them.

Nothing here imports ROS: :class:`FeedWriter` is the node's side, :class:`FeedReader` the
recorder's.
"""

from __future__ import annotations

import collections
import fcntl
import os
import struct
import time
from collections.abc import Iterator

#: Header of one record: source timestamp (ns), name length, data length.
HEADER = struct.Struct('<qHI')

#: Pipe capacity asked for (bytes; Linux caps it at /proc/sys/fs/pipe-max-size, 1 MiB here).
PIPE_SIZE = 1 << 20

#: ``fcntl`` command that sets a pipe's capacity (Linux).
F_SETPIPE_SZ = 1031


class FeedWriter:
    """
    The writing end of a feed: records gathered per step, written without ever blocking.

    Messages added with :meth:`add` are written by :meth:`send` once a batch is complete; what
    the pipe cannot take at once waits in memory, at most ``max_pending`` batches, the oldest
    are then dropped and counted in :attr:`lost` (per topic) and told to the reader at
    :meth:`close`. A reader that is gone (a broken pipe) ends the feed: nothing more is
    written, and every later message counts as lost.

    Parameters
    ----------
    fd : int
        Writing end of a pipe; made non-blocking.
    batch : int
        Calls of :meth:`send` per write (steps).
    max_pending : int
        Batches kept while the reader cannot take them.
    """

    def __init__(self, fd: int, batch: int = 10, max_pending: int = 500) -> None:
        if batch < 1 or max_pending < 1:
            raise ValueError(f'batch and max_pending must be at least 1, got {batch} and '
                             f'{max_pending}')
        self.fd = fd
        self.batch = int(batch)
        self.max_pending = int(max_pending)
        os.set_blocking(fd, False)
        try:
            fcntl.fcntl(fd, F_SETPIPE_SZ, PIPE_SIZE)
        except OSError:  # not a pipe, or a smaller system limit: the default capacity
            pass
        self.lost: collections.Counter[str] = collections.Counter()
        self.broken = False
        self._names: dict[str, bytes] = {}
        self._buf = bytearray()
        self._counts: collections.Counter[str] = collections.Counter()
        self._calls = 0
        self._offset = 0  # bytes of the first pending batch already written
        # batches not written yet: (bytes, messages per topic); the first may be half written
        self._pending: collections.deque[tuple[memoryview, collections.Counter]] = \
            collections.deque()

    def add(self, topic: str, data: bytes, source_ns: int) -> None:
        """Add one serialised message of ``topic`` (absolute name) published at ``source_ns``."""
        name = self._names.get(topic)
        if name is None:
            name = self._names[topic] = topic.encode()
        self._buf += HEADER.pack(source_ns, len(name), len(data))
        self._buf += name
        self._buf += data
        self._counts[topic] += 1

    def send(self, force: bool = False) -> None:
        """Count one step; write what waits once a batch is complete (or at once with force)."""
        self._calls += 1
        if self._buf and (force or self._calls >= self.batch):
            self._calls = 0
            if self.broken:
                self.lost.update(self._counts)
            else:
                self._pending.append((memoryview(bytes(self._buf)), self._counts))
            self._buf = bytearray()
            self._counts = collections.Counter()
            # the oldest whole batch goes; one written in part must go on
            first = 1 if self._offset else 0
            while len(self._pending) > self.max_pending:
                self.lost.update(self._pending[first][1])
                del self._pending[first]
        self._write()

    def _write(self) -> bool:
        """Write what the pipe takes now; return True when nothing waits any more."""
        while self._pending and not self.broken:
            data = self._pending[0][0]
            offset = self._offset
            try:
                done = os.write(self.fd, data[offset:])
            except BlockingIOError:
                return False
            except OSError:  # the reader is gone
                self.broken = True
                for _, counts in self._pending:
                    self.lost.update(counts)
                self._pending.clear()
                self._offset = 0
                return True
            if offset + done < len(data):
                self._offset = offset + done
                return False
            self._offset = 0
            self._pending.popleft()
        return True

    @property
    def pending(self) -> int:
        """Batches waiting for the reader."""
        return len(self._pending)

    def close(self, timeout: float = 5.0) -> None:
        """Write what waits (for ``timeout`` s at most), tell the losses, close the pipe."""
        self.send(force=True)
        end = time.monotonic() + timeout
        while not self._write() and time.monotonic() < end:
            time.sleep(0.005)
        for _, counts in self._pending:
            self.lost.update(counts)
        self._pending.clear()
        if not self.broken and self.lost:
            for topic, n in self.lost.items():
                name = self._names.get(topic, topic.encode())
                self._pending.append((memoryview(HEADER.pack(-n, len(name), 0) + name),
                                      collections.Counter()))
            self._offset = 0
            while not self._write() and time.monotonic() < end:
                time.sleep(0.005)
        os.close(self.fd)


class FeedReader:
    """
    The reading end of a feed: records from the bytes read, in order.

    :meth:`records` reads the pipe (blocking) until the writer closes it and yields, per read,
    a list of ``(topic, source_ns, data)``; a loss record has ``data`` None and ``source_ns``
    the number of messages lost.
    """

    def __init__(self, fd: int, chunk: int = PIPE_SIZE) -> None:
        self.fd = fd
        self.chunk = int(chunk)

    def records(self) -> Iterator[list[tuple[str, int, bytes | None]]]:
        """Yield the complete records of every read until end of file."""
        buf = bytearray()
        while True:
            try:
                data = os.read(self.fd, self.chunk)
            except InterruptedError:
                continue
            if not data:
                break
            buf += data
            out, used = parse(buf)
            del buf[:used]
            if out:
                yield out
        os.close(self.fd)


def parse(buf: bytes | bytearray) -> tuple[list[tuple[str, int, bytes | None]], int]:
    """Return the complete records at the start of ``buf`` and the bytes they take."""
    out = []
    pos, size = 0, len(buf)
    view = memoryview(buf)
    while pos + HEADER.size <= size:
        source_ns, n_name, n_data = HEADER.unpack_from(buf, pos)
        end = pos + HEADER.size + n_name + n_data
        if end > size:
            break
        name = bytes(view[pos + HEADER.size:pos + HEADER.size + n_name]).decode()
        if source_ns < 0:
            out.append((name, -source_ns, None))
        else:
            out.append((name, source_ns, bytes(view[end - n_data:end])))
        pos = end
    view.release()
    return out, pos
