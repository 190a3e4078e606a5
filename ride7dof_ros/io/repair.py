# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Repair a recording whose writer was killed: rebuild a complete MCAP file and ``metadata.yaml``.

A writer that is killed (SIGKILL, power loss of the process, a crash) leaves a rosbag2 folder
without ``metadata.yaml`` and an MCAP file without its summary and footer, which ``rosbags``
and ``ros2 bag`` refuse. The chunks written before the kill are intact: this module reads them
in file order with ``mcap``'s :class:`~mcap.reader.NonSeekingReader` (``log_time_order=False``)
up to the first record that is cut off or unreadable, and writes every message read into a new,
complete recording with the ``rosbags`` writer.

Nothing is destroyed:

* by default the repair happens in place: the original MCAP file is kept as
  ``<name>.mcap.orig`` (and an existing ``metadata.yaml`` as ``metadata.yaml.orig``) next to
  the rebuilt ``<name>.mcap`` and ``metadata.yaml``; a folder that already holds such
  ``.orig`` files is refused;
* with ``out`` the repaired recording is written to a new folder and the original is left
  untouched.

No rclpy: this is an offline tool.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from pathlib import Path

from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io.recording import TYPESTORE, check_new, open_writer

#: Largest MCAP record read (bytes); a corrupt length field beyond it ends the read.
RECORD_SIZE_LIMIT = 1 << 28


@dataclasses.dataclass(frozen=True)
class RepairResult:
    """
    What a repair recovered.

    Attributes
    ----------
    path : Path
        The repaired recording directory.
    source : Path
        The MCAP file the messages were read from (the ``.orig`` file after an in-place repair).
    counts : dict of str to int
        Messages recovered per topic (absolute names).
    start_ns, end_ns : int
        First and last log time recovered (ns).
    bytes_read : int
        Bytes of the source file read up to the end of the last complete record.
    size : int
        Size of the source file (bytes).
    stopped : str
        Why reading stopped: ``'end of file'`` for an intact file, else the problem met.
    """

    path: Path
    source: Path
    counts: dict[str, int]
    start_ns: int
    end_ns: int
    bytes_read: int
    size: int
    stopped: str

    @property
    def total(self) -> int:
        """Messages recovered."""
        return sum(self.counts.values())

    def summary(self) -> str:
        """Return a few lines for a human: what was recovered from where."""
        span = (self.end_ns - self.start_ns) * 1e-9 if self.total else 0.0
        lines = [f'repaired {self.path}: {self.total} messages over {span:.3f} s recovered '
                 f'from {self.source} ({self.bytes_read} of {self.size} bytes; stopped at '
                 f'{self.stopped})']
        lines += [f'  {topic}: {count}' for topic, count in self.counts.items()]
        return '\n'.join(lines)


def _find_mcap(path: Path) -> Path:
    if not path.exists():
        raise RecordingError(f'recording {path} does not exist')
    if path.is_file():
        return path
    files = sorted(p for p in path.glob('*.mcap') if p.is_file())
    if not files:
        raise RecordingError(f'recording {path} holds no .mcap file to repair')
    if len(files) > 1:
        raise RecordingError(f'recording {path} holds {len(files)} .mcap files; repair one '
                             f'at a time by naming it')
    return files[0]


def _is_complete(folder: Path) -> bool:
    """Return True when ``rosbags`` reads every message of the recording in ``folder``."""
    from rosbags.highlevel import AnyReader

    if not (folder / 'metadata.yaml').is_file():
        return False
    try:
        with AnyReader([folder], default_typestore=TYPESTORE) as reader:
            expected = reader.message_count
            seen = sum(1 for _ in reader.messages())
    except Exception:  # noqa: BLE001 - any failure means it needs repair
        return False
    return seen == expected


class _Counter:
    """A read-only file wrapper that counts the bytes consumed."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.count = 0

    def read(self, size: int = -1) -> bytes:
        data = self.stream.read(size)
        self.count += len(data)
        return data

    def readable(self) -> bool:
        return True


def _copy_messages(source: Path, target: Path) -> RepairResult:
    """Stream every readable message of ``source`` into a new recording at ``target``."""
    from mcap.reader import NonSeekingReader

    counts: dict[str, int] = {}
    conns: dict[int, object] = {}
    start, end = 2 ** 63 - 1, 0
    stopped = 'end of file'
    good_bytes = 0
    writer = open_writer(target)
    try:
        with source.open('rb') as raw:
            stream = _Counter(raw)
            reader = NonSeekingReader(stream, record_size_limit=RECORD_SIZE_LIMIT)
            messages = reader.iter_messages(log_time_order=False)
            while True:
                try:
                    schema, channel, message = next(messages)
                except StopIteration:
                    break
                except Exception as err:  # noqa: BLE001 - truncation or corruption: stop here
                    stopped = f'{type(err).__name__}: {err}' if str(err) else type(err).__name__
                    break
                good_bytes = stream.count
                conn = conns.get(channel.id)
                if conn is None:
                    conn = _add_connection(writer, schema, channel)
                    conns[channel.id] = conn
                    counts.setdefault(channel.topic, 0)
                writer.write(conn, message.log_time, message.data)
                counts[channel.topic] += 1
                start, end = min(start, message.log_time), max(end, message.log_time)
        if not counts:
            raise RecordingError(f'{source} holds no complete message to recover (read '
                                 f'{good_bytes} of {source.stat().st_size} bytes; stopped at '
                                 f'{stopped})')
        writer.set_custom_data('ride7dof.repaired_from', source.name)
        writer.set_custom_data('ride7dof.repair_stopped', stopped)
        writer.close()
    except Exception as err:
        writer.abort()
        shutil.rmtree(target, ignore_errors=True)  # the new folder made here, nothing else
        if isinstance(err, RecordingError):
            raise
        raise RecordingError(f'cannot repair {source} into {target}: {err}') from err
    if stopped == 'end of file':
        good_bytes = source.stat().st_size
    return RepairResult(path=target, source=source, counts=counts,
                        start_ns=start if counts else 0, end_ns=end, bytes_read=good_bytes,
                        size=source.stat().st_size, stopped=stopped)


def _add_connection(writer, schema, channel):
    """Add ``channel`` to ``writer`` with its type from the typestore or from its schema."""
    if schema is None:
        raise RecordingError(f'topic {channel.topic} has no schema; cannot rebuild its type')
    msgtype = schema.name
    if msgtype in TYPESTORE.types:
        return writer.add_connection(channel.topic, msgtype, typestore=TYPESTORE)
    from rosbags.interfaces import MessageDefinition, MessageDefinitionFormat

    fmt = MessageDefinitionFormat.IDL if schema.encoding == 'ros2idl' \
        else MessageDefinitionFormat.MSG
    return writer.add_connection(channel.topic, msgtype,
                                 msgdef=MessageDefinition(fmt, schema.data.decode()), rihs01='')


def repair(path: str | Path, out: str | Path | None = None) -> RepairResult:
    """
    Rebuild the recording at ``path`` from what its MCAP file still holds.

    Parameters
    ----------
    path : str or Path
        The recording folder (or its ``.mcap`` file).
    out : str or Path, optional
        A new folder for the repaired recording; by default the repair is in place and keeps the
        original file as ``<name>.mcap.orig``.

    Returns
    -------
    RepairResult
        What was recovered.

    Raises
    ------
    RecordingError
        When there is nothing to repair from, the recording is already complete (in place), or
        the result cannot be written.
    """
    path = Path(path)
    source = _find_mcap(path)
    folder = source.parent
    if out is not None:
        return _copy_messages(source, check_new(out))
    if _is_complete(folder):
        raise RecordingError(f'recording {folder} is complete; nothing to repair')
    orig = source.with_name(source.name + '.orig')
    meta = folder / 'metadata.yaml'
    meta_orig = folder / 'metadata.yaml.orig'
    for keep in (orig, meta_orig):
        if keep.exists():
            raise RecordingError(f'{keep} exists already (an earlier repair?); refusing to '
                                 f'overwrite it; use --out for a new folder')
    staging = folder / source.stem
    if staging.exists():
        raise RecordingError(f'cannot repair {folder} in place: {staging} exists already; use '
                             f'--out for a new folder')
    result = _copy_messages(source, staging)
    try:
        os.replace(source, orig)
        if meta.exists():
            os.replace(meta, meta_orig)
        os.replace(staging / f'{staging.name}.mcap', source)
        os.replace(staging / 'metadata.yaml', meta)
        shutil.rmtree(staging)
    except OSError as err:
        raise RecordingError(f'repaired {source} into {staging} but could not move it in '
                             f'place: {err}') from err
    return dataclasses.replace(result, path=folder, source=orig)
