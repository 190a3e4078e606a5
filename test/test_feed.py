# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""The node's sample feed to its recorder: records through a pipe, never blocking the writer."""

import fcntl
import os
import threading

from ride7dof_ros.io.feed import HEADER, FeedReader, FeedWriter, parse


def _read_all(fd):
    """Read a feed to its end in a thread; return the thread and the records list it fills."""
    out = []
    thread = threading.Thread(target=lambda: [out.extend(r) for r in FeedReader(fd).records()])
    thread.start()
    return thread, out


def test_records_arrive_whole_and_in_order_in_batches():
    read_end, write_end = os.pipe()
    thread, out = _read_all(read_end)
    writer = FeedWriter(write_end, batch=3)
    sent = []
    for k in range(100):
        for topic in ('/imu/body', '/accel/sprung/fl'):
            data = bytes([k % 256]) * (50 + k)
            writer.add(topic, data, 1_000 + k)
            sent.append((topic, 1_000 + k, data))
        writer.send()
    writer.close(timeout=5.0)
    thread.join(5.0)
    assert out == sent
    assert not writer.lost and not writer.broken


def test_parse_keeps_an_incomplete_record_for_the_next_read():
    record = HEADER.pack(7, 2, 3) + b'/a' + b'xyz'
    records, used = parse(record + record[:5])
    assert records == [('/a', 7, b'xyz')] and used == len(record)
    assert parse(record[:HEADER.size + 1]) == ([], 0)


def test_a_reader_held_back_never_blocks_the_writer_and_what_it_misses_is_counted():
    read_end, write_end = os.pipe()
    writer = FeedWriter(write_end, batch=1, max_pending=4)
    fcntl.fcntl(write_end, 1031, 4096)  # a small pipe (FeedWriter asked for 1 MiB)
    data = b'x' * 1000
    for k in range(50):  # nobody reads: every send must return at once
        writer.add('/imu/body', data, k + 1)
        writer.send()
    assert writer.pending == 4
    thread, out = _read_all(read_end)
    writer.close(timeout=5.0)
    thread.join(5.0)
    samples = [r for r in out if r[2] is not None]
    losses = [r for r in out if r[2] is None]
    # What the pipe held, then the four batches kept; the rest is told as lost, by topic.
    assert losses == [('/imu/body', 50 - len(samples), None)]
    assert writer.lost['/imu/body'] == 50 - len(samples) > 0
    stamps = [r[1] for r in samples]
    assert stamps == sorted(stamps) and stamps[-4:] == [47, 48, 49, 50]


def test_a_reader_that_is_gone_ends_the_feed_without_an_error():
    read_end, write_end = os.pipe()
    os.close(read_end)
    writer = FeedWriter(write_end, batch=1)
    for k in range(3):
        writer.add('/imu/body', b'abc', k + 1)
        writer.send()
    writer.close(timeout=1.0)
    assert writer.broken and writer.lost['/imu/body'] == 3
