# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The node's external inputs: validation of per-corner commands, their latest values, timeouts.

Every message's data go to :meth:`InputChannel.offer`, which validates them
(:func:`check_values`), counts them by outcome and keeps the latest accepted value, read with
:meth:`InputChannel.latest` (a lock guards the state, so producer and consumer may be different
threads). Bytes that cannot be decoded as the topic's type are counted and warned about the same
way (:meth:`InputChannel.reject` with reason ``undecodable``;
:func:`~ride7dof_ros.io.cdr.cdr_problem` checks their lengths before the type support sees
them). A rejection's warning is throttled per topic *and*
reason (:class:`WarnThrottle`), so a flood of one problem cannot hide another; rclpy's
``throttle_duration_sec`` would throttle per call site, across topics.

The wire conventions (the applied-input label, the CDR length check, the drain's fast path
:func:`~ride7dof_ros.io.cdr.plain_array`) are in :mod:`ride7dof_ros.io.cdr`.
:class:`SequenceGaps` counts the messages a keep-last queue dropped before the loop took them.

Nothing here imports rclpy.
"""

from __future__ import annotations

import bisect
import math
import threading
from collections.abc import Callable, Sequence

import numpy as np

from ride7dof_ros.core.layout import FULL_CORNERS

#: Why an input is rejected: the reasons of :func:`check_values`, then ``undecodable`` (bytes
#: that are not a message of the topic's type).
REASONS = ('empty', 'wrong_length', 'nan', 'inf', 'too_large', 'undecodable')


def check_values(data: Sequence[float], limit: float, size: int = 4) -> str | None:
    """
    Return why ``data`` is not a usable command, or None when it is.

    Parameters
    ----------
    data : sequence of float
        The message's values.
    limit : float
        Largest accepted magnitude.
    size : int
        Expected number of values.

    Returns
    -------
    str or None
        One of :data:`REASONS` but ``undecodable`` (the first that applies, in that order), or
        None.

    """
    n = len(data)
    if n == 0:
        return 'empty'
    if n != size:
        return 'wrong_length'
    values = [float(v) for v in data]
    if any(math.isnan(v) for v in values):
        return 'nan'
    if any(math.isinf(v) for v in values):
        return 'inf'
    if any(abs(v) > limit for v in values):
        return 'too_large'
    return None


def describe(reason: str, data: Sequence[float], limit: float, size: int = 4,
             corners: Sequence[str] = FULL_CORNERS) -> str:
    """Return a short human description of a rejection (``corners``: the layout's, in order)."""
    if reason == 'empty':
        return 'empty array'
    if reason == 'wrong_length':
        return f'{len(data)} values, expected {size} (corner order {", ".join(corners)})'
    if reason == 'too_large':
        return f'a value beyond +-{limit:g} ({np.array2string(np.asarray(data), precision=4)})'
    return 'a NaN value' if reason == 'nan' else 'an infinite value'


class SequenceGaps:
    """
    The messages of one topic that were never taken, from the publishers' sequence numbers.

    A publisher numbers its messages 1, 2, 3, ...; a jump from ``n`` to ``n + j`` means that
    ``j - 1`` of its messages were dropped (overwritten in the subscription's keep-last queue
    before the loop took them, or lost on the way). A message does not name its publisher, so a
    number is attributed to the stream (at most :attr:`MAX_STREAMS`) whose last number lies
    closest below it, and a number at or below every stream's last starts a new stream: exact
    for one publisher per topic, an estimate with several. The messages of a publisher before
    the first one taken are not counted (it may have published long before the node started).

    Attributes
    ----------
    dropped : int
        Messages dropped so far.

    """

    #: Publishers tracked at once; the stream with the lowest last number is forgotten first.
    MAX_STREAMS = 16

    def __init__(self) -> None:
        self.dropped = 0
        self._last: list[int] = []

    def add(self, seq: int | None) -> int:
        """Account for a message numbered ``seq`` (None: unknown); return the new drops."""
        if not seq or seq < 0:
            return 0
        last = self._last
        i = bisect.bisect_left(last, seq) - 1
        gap = 0
        if i >= 0:
            gap = seq - last.pop(i) - 1
            self.dropped += gap
        elif len(last) >= self.MAX_STREAMS:
            last.pop(0)
        bisect.insort(last, seq)
        return gap


class WarnThrottle:
    """
    Decides whether to warn about a problem: at most once per ``period`` per key.

    Parameters
    ----------
    period : float
        Minimum time between two warnings of the same key (s).

    """

    def __init__(self, period: float) -> None:
        self.period_ns = int(period * 1e9)
        self._last: dict[object, int] = {}
        self._suppressed: dict[object, int] = {}

    def should_warn(self, key: object, now_ns: int) -> tuple[bool, int]:
        """Return whether to warn about ``key`` now, and how many warnings were held back."""
        last = self._last.get(key)
        if last is not None and now_ns - last < self.period_ns:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False, 0
        self._last[key] = now_ns
        return True, self._suppressed.pop(key, 0)


class InputChannel:
    """
    Latest valid value of one per-corner input topic, with counts of what arrived.

    Parameters
    ----------
    topic : str
        Topic name (for messages).
    limit : float
        Largest accepted magnitude.
    warn_period : float
        Throttle period of rejection warnings (s).
    timeout : float, optional
        When set, :meth:`latest` returns None once no valid message came for this long (s).
    corners : sequence of str
        The vehicle layout's corners, in order: a message holds one value per corner (four for
        the full car, one for a quarter car).

    Attributes
    ----------
    accepted : int
        Valid messages.
    rejected : dict
        Rejected messages by reason (every reason of :data:`REASONS`).
    timeouts : int
        How many times the value timed out.
    dropped : int
        Messages never taken (:meth:`drop`).

    """

    def __init__(self, topic: str, limit: float, warn_period: float,
                 timeout: float | None = None,
                 corners: Sequence[str] = FULL_CORNERS) -> None:
        self.topic = topic
        self.corners = tuple(corners)
        self.size = len(self.corners)
        self.limit = float(limit)
        self.timeout_ns = None if timeout is None else int(timeout * 1e9)
        self.accepted = 0
        self.rejected = dict.fromkeys(REASONS, 0)
        self.timeouts = 0
        self.dropped = 0
        self._throttle = WarnThrottle(warn_period)
        self._lock = threading.Lock()
        self._value: np.ndarray | None = None
        self._time_ns = 0
        self._timed_out = False

    def offer(self, data: Sequence[float], now_ns: int) -> str | None:
        """
        Validate a message's values received at ``now_ns``; keep them if valid.

        Returns
        -------
        str or None
            None when accepted; otherwise a warning to log, or an empty string when the
            rejection is counted but its warning is throttled.

        """
        reason = check_values(data, self.limit, self.size)
        if reason is not None:
            return self.reject(reason, now_ns, lambda: describe(reason, data, self.limit,
                                                                self.size, self.corners))
        with self._lock:
            self._value = np.array(data, dtype=float)
            self._time_ns = now_ns
            self._timed_out = False
            self.accepted += 1
        return None

    def reject(self, reason: str, now_ns: int, detail: str | Callable[[], str]) -> str:
        """
        Count a message rejected for ``reason`` (one of :data:`REASONS`) at ``now_ns``.

        Parameters
        ----------
        reason : str
            Why, e.g. ``undecodable`` for bytes that are not a message of the topic's type.
        now_ns : int
            Time of arrival (ns, monotonic), for the warning's throttle.
        detail : str or callable
            What was wrong, for the warning (a callable is called only when it warns).

        Returns
        -------
        str
            A warning to log, or an empty string when its warning is throttled.

        """
        with self._lock:
            self.rejected[reason] += 1
            warn, held = self._throttle.should_warn(reason, now_ns)
        if not warn:
            return ''
        more = f' ({held} more since the last warning)' if held else ''
        text = detail() if callable(detail) else detail
        return f'rejected a message on {self.topic}: {reason}: {text}{more}'

    def drop(self, count: int) -> None:
        """Count ``count`` messages that were dropped before they could be validated."""
        with self._lock:
            self.dropped += count

    def latest(self, now_ns: int) -> np.ndarray | None:
        """Return the latest valid value, or None if none came (or it timed out)."""
        with self._lock:
            if self._value is None:
                return None
            if self.timeout_ns is not None and now_ns - self._time_ns > self.timeout_ns:
                if not self._timed_out:
                    self._timed_out = True
                    self.timeouts += 1
                return None
            return self._value

    def clear(self) -> None:
        """Forget the held value (a new message must come to set one)."""
        with self._lock:
            self._value = None

    def state(self, now_ns: int) -> str:
        """Return ``none`` (nothing received), ``active`` or ``timed_out``."""
        with self._lock:
            if self._value is None and not self._timed_out:
                return 'none'
            if self._timed_out or (self.timeout_ns is not None
                                   and now_ns - self._time_ns > self.timeout_ns):
                return 'timed_out'
            return 'active'

    def counts(self) -> dict[str, int]:
        """Return a snapshot of the accepted and rejected counts."""
        with self._lock:
            return {'accepted': self.accepted, **self.rejected, 'timeouts': self.timeouts,
                    'dropped': self.dropped}


__all__ = ['InputChannel', 'REASONS', 'SequenceGaps', 'WarnThrottle', 'check_values',
           'describe']
