# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Tests of the node's input validation, throttling and timeouts (no ROS)."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ride7dof_ros.io.cdr import (
    applied_label,
    cdr_problem,
    is_applied_cdr,
    parse_applied_label,
    plain_array,
)
from ride7dof_ros.ros.inputs import (
    REASONS,
    InputChannel,
    SequenceGaps,
    WarnThrottle,
    check_values,
)

S = 1_000_000_000


@pytest.mark.parametrize('data, reason', [
    ([], 'empty'),
    ([0.0, 0.0, 0.0], 'wrong_length'),
    ([0.0] * 5, 'wrong_length'),
    ([0.0, math.nan, 0.0, 0.0], 'nan'),
    ([0.0, 0.0, math.inf, 0.0], 'inf'),
    ([-math.inf, 0.0, 0.0, 0.0], 'inf'),
    ([1e300, 0.0, 0.0, 0.0], 'too_large'),
    ([0.0, 0.0, 0.0, -1.0001], 'too_large'),
    ([0.0, -0.0, 1.0, -1.0], None),
])
def test_check_values(data, reason):
    assert check_values(data, limit=1.0) == reason


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8))
def test_check_values_accepts_exactly_four_finite_bounded_values(data):
    ok = len(data) == 4 and all(math.isfinite(v) and abs(v) <= 10.0 for v in data)
    reason = check_values(data, limit=10.0)
    assert (reason is None) == ok
    assert reason is None or reason in REASONS


def test_channel_keeps_the_latest_valid_value_and_counts_rejections():
    channel = InputChannel('road/wheel_heights', limit=1.0, warn_period=1.0)
    assert channel.latest(0) is None and channel.state(0) == 'none'
    assert channel.offer([0.1, 0.2, 0.3, 0.4], 0) is None
    warning = channel.offer([0.1, math.nan, 0.3, 0.4], 1)
    assert 'road/wheel_heights' in warning and 'nan' in warning
    assert channel.offer([2.0, 0.0, 0.0, 0.0], 2).startswith('rejected a message on road')
    assert channel.offer([], 3) is not None
    np.testing.assert_array_equal(channel.latest(4), [0.1, 0.2, 0.3, 0.4])
    counts = channel.counts()
    assert counts['accepted'] == 1
    assert (counts['nan'], counts['too_large'], counts['empty'], counts['inf']) == (1, 1, 1, 0)


def test_warnings_are_throttled_per_reason_not_across_reasons():
    channel = InputChannel('actuator/forces', limit=1e5, warn_period=1.0)
    assert channel.offer([math.nan] * 4, 0)
    assert channel.offer([math.nan] * 4, S // 10) == ''  # counted, warning held back
    assert channel.offer([1.0] * 3, S // 5)  # another reason still warns at once
    warning = channel.offer([math.nan] * 4, 2 * S)
    assert '1 more since the last warning' in warning
    assert channel.counts()['nan'] == 3


def test_throttle_period():
    throttle = WarnThrottle(2.0)
    assert throttle.should_warn('a', 0) == (True, 0)
    assert throttle.should_warn('a', S) == (False, 0)
    assert throttle.should_warn('b', S) == (True, 0)
    assert throttle.should_warn('a', 2 * S) == (True, 1)


def test_actuator_command_times_out_and_a_new_one_revives_it():
    channel = InputChannel('actuator/forces', limit=1e5, warn_period=1.0, timeout=0.5)
    channel.offer([100.0, 0.0, 0.0, 0.0], 0)
    assert channel.latest(S // 4) is not None and channel.state(S // 4) == 'active'
    assert channel.latest(S) is None and channel.state(S) == 'timed_out'
    assert channel.latest(2 * S) is None
    assert channel.counts()['timeouts'] == 1
    channel.offer([5.0, 0.0, 0.0, 0.0], 3 * S)
    np.testing.assert_array_equal(channel.latest(3 * S), [5.0, 0.0, 0.0, 0.0])
    channel.clear()
    assert channel.latest(3 * S) is None


def test_channel_is_consistent_under_concurrent_offers():
    channel = InputChannel('road/wheel_heights', limit=1.0, warn_period=10.0)

    def feed(value):
        for _ in range(2000):
            channel.offer([value] * 4, 0)
            channel.offer([value] * 3, 0)

    threads = [threading.Thread(target=feed, args=(v,)) for v in (0.1, 0.2)]
    for thread in threads:
        thread.start()
    for _ in range(2000):
        latest = channel.latest(0)
        assert latest is None or len(set(latest.tolist())) == 1  # never a torn value
    for thread in threads:
        thread.join()
    counts = channel.counts()
    assert counts['accepted'] == 4000 and counts['wrong_length'] == 4000


def test_applied_label_round_trip():
    assert parse_applied_label(applied_label(1_797_131_946_152_760_136)) == \
        1_797_131_946_152_760_136
    assert parse_applied_label('') is None
    assert parse_applied_label('corner') is None
    assert parse_applied_label('ride7dof_sim/applied@x') is None


def _cdr(labels, data, big_endian: bool = False) -> bytes:
    """Serialise a Float64MultiArray with rosbags (independent of the node's code)."""
    from ride7dof_ros.io.recording import TYPESTORE
    types = TYPESTORE.types
    dims = [types['std_msgs/msg/MultiArrayDimension'](label=label, size=len(data), stride=1)
            for label in labels]
    layout = types['std_msgs/msg/MultiArrayLayout'](dim=dims, data_offset=0)
    msg = types['std_msgs/msg/Float64MultiArray'](layout=layout,
                                                  data=np.asarray(data, dtype=float))
    return bytes(TYPESTORE.serialize_cdr(msg, 'std_msgs/msg/Float64MultiArray',
                                         little_endian=not big_endian))


def _decodes(raw: bytes) -> bool:
    from ride7dof_ros.io.recording import TYPESTORE
    try:
        TYPESTORE.deserialize_cdr(raw, 'std_msgs/msg/Float64MultiArray')
    except Exception:  # noqa: BLE001 - any failure means undecodable
        return False
    return True


LABELS = st.lists(st.text(max_size=6), max_size=3)
DATA = st.lists(st.floats(allow_nan=False), max_size=6)


@given(LABELS, DATA)
def test_cdr_problem_passes_every_valid_message(labels, data):
    assert cdr_problem(_cdr(labels, data)) is None


@given(LABELS, DATA, st.data())
def test_cdr_problem_only_flags_what_cannot_decode(labels, data, draw):
    raw = bytearray(_cdr(labels, data))
    kind = draw.draw(st.sampled_from(['truncate', 'length', 'random']))
    if kind == 'truncate':
        raw = raw[:draw.draw(st.integers(0, len(raw) - 1))]
    elif kind == 'length':  # overwrite one aligned word with a large count
        i = 4 + 4 * draw.draw(st.integers(0, (len(raw) - 8) // 4))
        raw[i:i + 4] = draw.draw(st.integers(len(raw), 2 ** 32 - 1)).to_bytes(4, 'little')
    else:
        raw = raw[:4] + bytearray(draw.draw(st.binary(max_size=64)))
    problem = cdr_problem(bytes(raw))
    if problem is not None:
        assert not _decodes(bytes(raw)), problem


def test_cdr_problem_names_the_length_that_does_not_fit():
    valid = _cdr(['corner'], [0.1, 0.2, 0.3, 0.4])
    assert cdr_problem(valid[:-8]) == '4 values with 24 bytes left'
    assert 'label of 1000 bytes' in cdr_problem(valid[:8] + (1000).to_bytes(4, 'little')
                                                + valid[12:])
    assert 'dimensions' in cdr_problem(valid[:4] + (2 ** 31).to_bytes(4, 'little'))
    assert 'shorter than the CDR header' in cdr_problem(b'\x00\x01')
    assert cdr_problem(_cdr(['x'], [1.0, 2.0], big_endian=True)) is None
    every = [cdr_problem(valid[:n]) for n in range(len(valid))]
    assert all(every), every  # any truncation of a message that ends with its data


def test_undecodable_bytes_are_counted_and_warned_per_topic_and_reason():
    channel = InputChannel('actuator/forces', limit=1e5, warn_period=1.0)
    warning = channel.reject('undecodable', 0, 'garbage')
    assert warning == 'rejected a message on actuator/forces: undecodable: garbage'
    assert channel.reject('undecodable', S // 10, lambda: 1 / 0) == ''  # held back, not built
    assert channel.offer([math.nan] * 4, S // 5)  # another reason warns at once
    assert '1 more since the last warning' in channel.reject('undecodable', 2 * S, 'x')
    counts = channel.counts()
    assert counts['undecodable'] == 3 and counts['nan'] == 1 and counts['accepted'] == 0


def test_applied_messages_are_recognised_in_cdr_bytes_of_an_independent_serialiser():
    from ride7dof_ros.io.recording import TYPESTORE
    types = TYPESTORE.types

    def cdr(labels):
        dims = [types['std_msgs/msg/MultiArrayDimension'](label=label, size=4, stride=4)
                for label in labels]
        layout = types['std_msgs/msg/MultiArrayLayout'](dim=dims, data_offset=0)
        msg = types['std_msgs/msg/Float64MultiArray'](layout=layout, data=np.zeros(4))
        return bytes(TYPESTORE.serialize_cdr(msg, 'std_msgs/msg/Float64MultiArray'))

    assert is_applied_cdr(cdr([applied_label(123)]))
    assert not is_applied_cdr(cdr([]))
    assert not is_applied_cdr(cdr(['corner']))
    assert not is_applied_cdr(cdr(['x', applied_label(5)]))
    assert not is_applied_cdr(b'')


def _array_cdr(values, labels=()):
    """CDR bytes of a Float64MultiArray from rosbags, a serialiser independent of the node."""
    from ride7dof_ros.io.recording import TYPESTORE
    types = TYPESTORE.types
    dims = [types['std_msgs/msg/MultiArrayDimension'](label=label, size=4, stride=4)
            for label in labels]
    layout = types['std_msgs/msg/MultiArrayLayout'](dim=dims, data_offset=0)
    msg = types['std_msgs/msg/Float64MultiArray'](layout=layout,
                                                  data=np.asarray(values, dtype=float))
    return bytes(TYPESTORE.serialize_cdr(msg, 'std_msgs/msg/Float64MultiArray'))


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=12))
def test_plain_array_reads_what_an_independent_serialiser_wrote(values):
    got = plain_array(_array_cdr(values))
    assert got is not None and len(got) == len(values)
    np.testing.assert_array_equal(np.array(got), np.array(values, dtype=float))


def test_plain_array_leaves_everything_else_to_the_full_decoder():
    assert plain_array(_array_cdr([1.0] * 4, labels=['x'])) is None  # a layout
    raw = _array_cdr([1.0] * 4)
    assert plain_array(raw[:-8]) is None  # a value short
    assert plain_array(raw[:12]) is None
    assert plain_array(b'\x00\x07' + raw[2:]) is None  # not plain CDR
    big = b'\x00\x00\x00\x00' + bytes(8) + (4).to_bytes(4, 'big') + bytes(4) + \
        np.array([1.0, -2.0, 3.0, 4.5], dtype='>f8').tobytes()
    assert plain_array(big) == (1.0, -2.0, 3.0, 4.5)
    assert plain_array(_array_cdr([])) == ()


def test_sequence_gaps_of_one_publisher_are_exact():
    gaps = SequenceGaps()
    assert [gaps.add(n) for n in (1, 2, 5, 6, 10)] == [0, 0, 2, 0, 3]
    assert gaps.dropped == 5
    assert gaps.add(None) == 0 and gaps.add(0) == 0 and gaps.dropped == 5


def test_sequence_gaps_tell_interleaved_publishers_apart():
    gaps = SequenceGaps()
    # publisher A far ahead, publisher B starting: A 500, B 1, A 501, B 2, A 503, B 5
    assert [gaps.add(n) for n in (500, 1, 501, 2, 503, 5)] == [0, 0, 0, 0, 1, 2]
    assert gaps.dropped == 3
    for n in range(1000, 1000 + 3 * SequenceGaps.MAX_STREAMS, 3):  # many publishers: bounded
        gaps.add(n)
    assert len(gaps._last) <= SequenceGaps.MAX_STREAMS


def test_dropped_messages_are_counted_apart_from_rejections():
    channel = InputChannel('actuator/forces', limit=1e5, warn_period=1.0)
    channel.drop(3)
    channel.drop(2)
    counts = channel.counts()
    assert counts['dropped'] == 5 and counts['accepted'] == 0
    assert all(counts[reason] == 0 for reason in REASONS)
