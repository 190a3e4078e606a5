"""Tests of the node's input validation, throttling and timeouts (no ROS)."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ride7dof_ros.inputs import REASONS, InputChannel, WarnThrottle, applied_label, \
    check_values, is_applied_cdr, parse_applied_label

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


def test_applied_messages_are_recognised_in_cdr_bytes_of_an_independent_serialiser():
    from ride7dof_ros.recording import TYPESTORE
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
