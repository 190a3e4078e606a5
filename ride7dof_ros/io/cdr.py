# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The CDR wire details this package relies on, without rclpy.

- Serialised messages written in place: :class:`ImuBytes` (``sensor_msgs/msg/Imu``, stamp and
  vectors patched into a template) and :func:`array_bytes` (``std_msgs/msg/Float64MultiArray``).
- The applied-input convention: the node marks the input messages it publishes itself (the
  inputs it applied at each sample, for recordings) with a first layout dimension labelled
  ``ride7dof_sim/applied@<stamp ns>`` (:func:`applied_label`); its subscriptions skip such
  messages (:func:`is_applied_cdr` on the raw bytes), and the recorder and the reader use the
  label (:func:`parse_applied_label`, :func:`applied_stamp_ns`) to tell them from external
  commands and to stamp them.
- Checks on raw bytes before a type support sees them: :func:`cdr_problem`,
  :func:`header_stamp_ns`.

CDR here is plain CDR (encapsulation ``00 00`` big or ``00 01`` little endian), alignment
relative to the end of the 4-byte encapsulation header.
"""

from __future__ import annotations

import struct

APPLIED_PREFIX = 'ride7dof_sim/applied@'


def applied_label(stamp_ns: int) -> str:
    """Return the layout label of an input message the node applied at ``stamp_ns``."""
    return f'{APPLIED_PREFIX}{int(stamp_ns)}'


def parse_applied_label(label: str) -> int | None:
    """Return the sample stamp (ns) of an applied-input label, or None for any other label."""
    if not label.startswith(APPLIED_PREFIX):
        return None
    try:
        return int(label[len(APPLIED_PREFIX):])
    except ValueError:
        return None


_APPLIED_CDR = APPLIED_PREFIX.encode()


def is_applied_cdr(raw: bytes) -> bool:
    """
    Return whether a CDR-serialised ``Float64MultiArray`` is one of the node's applied inputs.

    Checks without decoding: the first layout dimension's label (bytes 12 on, after the 4-byte
    encapsulation header, the dimension count and the label's length) starts with
    :data:`APPLIED_PREFIX`.
    """
    return raw[12:12 + len(_APPLIED_CDR)] == _APPLIED_CDR and raw[4:8] != b'\x00\x00\x00\x00'


def cdr_problem(raw: bytes) -> str | None:
    """
    Return why ``raw`` cannot be a CDR ``Float64MultiArray``, or None if its lengths fit.

    Walks the layout without decoding values: the encapsulation header, the dimension count,
    each dimension's label length (and its size and stride), ``data_offset`` and the data's
    length, each checked against the bytes left (alignment is relative to the end of the 4-byte
    header, as in CDR). A payload that passes may still fail to decode; one that fails would
    make the type support refuse it too, after printing its own complaint on stderr. Only
    plain CDR (little or big endian) is walked; any other encapsulation passes.
    """
    size = len(raw)
    if size < 4:
        return f'{size} bytes, shorter than the CDR header'
    if raw[0] != 0 or raw[1] not in (0, 1):
        return None  # not plain CDR: left to the type support
    u32 = struct.Struct('<I' if raw[1] == 1 else '>I')
    pos = 4

    def take(what: str, align: int = 4) -> int:
        nonlocal pos
        pos += -(pos - 4) % align
        if pos + 4 > size:
            raise _Truncated(f'truncated before {what} at byte {pos} of {size}')
        value = u32.unpack_from(raw, pos)[0]
        pos += 4
        return value

    try:
        dims = take('the dimension count')
        if dims * 12 > size - pos:  # each dimension takes at least 12 bytes
            return f'{dims} layout dimensions in {size} bytes'
        for i in range(dims):
            length = take(f'the label length of dimension {i}')
            if length > size - pos:
                return f'a label of {length} bytes with {size - pos} bytes left'
            pos += length
            take(f'the size of dimension {i}')
            take(f'the stride of dimension {i}')
        take('data_offset')
        count = take('the data length')
        pos += -(pos - 4) % 8  # doubles align to 8 (no padding needed when there are none)
        if count and count * 8 > size - pos:
            return f'{count} values with {max(size - pos, 0)} bytes left'
    except _Truncated as err:
        return str(err)
    return None


class _Truncated(Exception):
    pass


_HEADS = {0: struct.Struct('>3I'), 1: struct.Struct('<3I')}


def plain_array(raw: bytes) -> tuple[float, ...] | None:
    """
    Return the values of a CDR ``Float64MultiArray`` with an empty layout, or None.

    The node's input drain takes the usual command this way (4-8 us, against 27-34 us through
    :func:`cdr_problem` and rclpy's type support, measured on the 2-core development machine
    under load).

    None for anything else (layout dimensions, an encapsulation other than plain CDR, too few
    bytes): the caller then decodes ``raw`` in full, which decides whether it is a message at all.
    The bytes are: the 4-byte encapsulation header, the dimension count (0), ``data_offset``, the
    value count, padding to 8 bytes (relative to the end of the header), the doubles.
    """
    if len(raw) < 16 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    dims, _, count = _HEADS[raw[1]].unpack_from(raw, 4)
    if dims != 0:
        return None
    if count == 0:
        return ()
    if 20 + 8 * count > len(raw):
        return None
    return struct.unpack_from(('<' if raw[1] else '>') + 'd' * count, raw, 20)


_LE = struct.Struct('<iI')
_BE = struct.Struct('>iI')


def header_stamp_ns(data: bytes | memoryview) -> int:
    """
    Return the header stamp (ns) of a CDR-serialised message that begins with a std_msgs Header.

    Raises
    ------
    ValueError
        When ``data`` is too short or its encapsulation is not plain CDR.
    """
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError(f'not a CDR message with a header ({len(data)} bytes)')
    sec, nanosec = (_LE if data[1] == 1 else _BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def applied_stamp_ns(data: bytes | memoryview) -> int | None:
    """
    Return the stamp of a serialised ``Float64MultiArray`` the node applied, or None.

    The node labels the first layout dimension of the inputs it applied with their sample stamp
    (:func:`ride7dof_ros.ros.inputs.applied_label`); any other message gives None.
    """
    try:
        if len(data) < 16 or data[0] != 0 or data[1] not in (0, 1):
            return None
        order = '<' if data[1] == 1 else '>'
        (dims,) = struct.unpack_from(f'{order}I', data, 4)
        if dims < 1:
            return None
        (size,) = struct.unpack_from(f'{order}I', data, 8)
        if not 1 <= size <= 64:
            return None
        return parse_applied_label(bytes(data[12:12 + size - 1]).decode('ascii'))
    except (struct.error, UnicodeDecodeError):
        return None


def array_bytes(label: str, values: list[float]) -> bytes:
    """
    Return a serialised ``std_msgs/msg/Float64MultiArray`` with one labelled dimension.

    CDR, little endian: dimension count, the label (length with its NUL, bytes, padding to 4),
    size and stride (``len(values)``), ``data_offset`` 0, the data's length, padding to 8 and the
    doubles. rclpy's own serialisation differs only in the padding bytes.
    """
    text = label.encode() + b'\x00'
    n = len(values)
    head = struct.pack('<II', 1, len(text)) + text
    head += b'\x00' * (-len(head) % 4)
    head += struct.pack('<IIII', n, n, 0, n)
    head += b'\x00' * (-len(head) % 8)
    return b'\x00\x01\x00\x00' + head + struct.pack(f'<{n}d', *values)


class ImuBytes:
    """
    A serialised ``sensor_msgs/msg/Imu`` whose stamp and vectors are written in place.

    Publishing bytes skips rclpy's conversion of a Python message (~6 us per message).
    ``template`` is a plain little-endian CDR serialisation of the message (rclpy's
    ``serialize_message`` gives one): the header's stamp at bytes 4-12, its ``frame_id``
    (length, bytes with the NUL), then 25 doubles in a row from the next multiple of 8 (relative
    to the end of the encapsulation header): orientation (4), its covariance (9), angular
    velocity (3), covariance (9), linear acceleration (3), covariance (9).
    """

    def __init__(self, template: bytes) -> None:
        if len(template) < 16 or bytes(template[:2]) != b'\x00\x01':
            raise ValueError(f'not a little-endian CDR Imu ({len(template)} bytes)')
        (length,) = struct.unpack_from('<I', template, 12)
        self._q = 4 + (8 + 4 + length + 7) // 8 * 8
        if len(template) < self._q + 34 * 8:
            raise ValueError(f'a CDR Imu with a frame_id of {length} bytes cannot be '
                             f'{len(template)} bytes long')
        self._buf = bytearray(template)
        self._w = self._q + 13 * 8
        self._a = self._q + 25 * 8

    def imu(self, sec: int, nanosec: int, quat, rate, accel) -> bytes:
        """Return the message with this stamp, orientation (x, y, z, w), rates, accelerations."""
        buf = self._buf
        _STAMP.pack_into(buf, 4, sec, nanosec)
        _VEC4.pack_into(buf, self._q, *quat)
        _VEC3.pack_into(buf, self._w, *rate)
        _VEC3.pack_into(buf, self._a, *accel)
        return bytes(buf)

    def single_axis(self, sec: int, nanosec: int, value: float) -> bytes:
        """Return the message with this stamp and ``linear_acceleration.z``."""
        buf = self._buf
        _STAMP.pack_into(buf, 4, sec, nanosec)
        _DOUBLE.pack_into(buf, self._a + 16, value)
        return bytes(buf)


_STAMP = struct.Struct('<iI')
_DOUBLE = struct.Struct('<d')
_VEC3 = struct.Struct('<3d')
_VEC4 = struct.Struct('<4d')


__all__ = ['APPLIED_PREFIX', 'ImuBytes', 'applied_label', 'applied_stamp_ns', 'array_bytes',
           'cdr_problem', 'header_stamp_ns', 'is_applied_cdr', 'parse_applied_label',
           'plain_array']
