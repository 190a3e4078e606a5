# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Fuzz publisher of the simulator's input topics, run as a process of its own by test_node_fuzz.

``python test/fuzz_publisher.py --out SUMMARY.json --phases paced,flap,garbage`` creates a
node, waits until its publishers on ``road/wheel_heights`` and ``actuator/forces`` have matched
a subscriber (the simulator), prints ``ready`` and waits for a line on stdin. Then it runs the
phases in order, publishing ``std_msgs/msg/Float64MultiArray`` messages drawn from a seeded
generator (:func:`make_case`), and writes what it sent, by expected outcome, to ``SUMMARY.json``:

``paced``
    ``--cases`` seeded cases per topic, both topics interleaved, at ``--rate`` messages per
    second per topic.
``burst``
    ``--bursts`` bursts, one topic after the other, each of ``--burst-seconds`` of
    pre-serialised cases at ``--burst-rate`` messages per second (default 20 kHz; 0: as fast as
    rclpy publishes, ~20-25 kHz here), then a pause of ``--pause`` s.
``garbage``
    Bytes that are not a ``Float64MultiArray`` (truncated, random, impossible sequence
    lengths) published raw (:func:`garbage_payloads`); only payloads that rclpy itself cannot
    decode are sent.
``flap``
    A publisher that appears and disappears: new publishers on the same node, new nodes, a new
    context (a new DDS participant), each matched, used and destroyed; and one publisher that
    publishes before it is matched and is destroyed at once ("hit and run").

Each message is counted under the outcome :func:`expected_outcome` gives it (``accepted`` or a
rejection reason), computed here, apart from the node's code, and either as ``exact`` (sent by a
matched publisher at a pace the simulator keeps up with, and acknowledged by its reliable
subscription) or as ``lossy`` (a burst, or not acknowledged: DDS may drop it, e.g. when a
keep-last queue overflows). The simulator must count every ``exact`` message, and never more
than ``exact + lossy``, under each outcome.

This process's writers heartbeat every 50 ms (:data:`WRITER_PROFILE`, a Fast DDS profile for
this process only) instead of every 3 s, so that a message lost on a loaded machine is repaired
and acknowledged at once; the simulator's own QoS are untouched.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import struct
import sys
import tempfile
import time
from collections import Counter

import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

TOPICS = ('road/wheel_heights', 'actuator/forces')
#: Rejection reasons in the node's order of precedence (the first that applies).
REASONS = ('empty', 'wrong_length', 'nan', 'inf', 'too_large')
#: Wrong lengths to try (4 is the right one).
LENGTHS = (0, 1, 3, 5, 100)
#: Fast DDS profile of this process's writers: a heartbeat every 50 ms instead of 3 s, so that a
#: message lost on a loaded machine is repaired, and acknowledged, within a tenth of a second.
WRITER_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <publisher profile_name="ride7dof_fuzzer" is_default_profile="true">
    <times><heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod></times>
  </publisher>
</profiles>
"""
#: Kinds of cases and their weights.
KINDS = {'valid': 6, 'length': 4, 'nan': 2, 'pinf': 2, 'ninf': 2, 'huge': 2, 'beyond': 2,
         'mixed': 2, 'negzero': 1, 'edge': 2}


def expected_outcome(values: list[float], limit: float) -> str:
    """Return ``accepted`` or the rejection reason INTERFACE/issue 2 prescribe for ``values``."""
    if len(values) == 0:
        return 'empty'
    if len(values) != 4:
        return 'wrong_length'
    a = np.asarray(values, dtype=float)
    if np.isnan(a).any():
        return 'nan'
    if np.isinf(a).any():
        return 'inf'
    if (np.abs(a) > limit).any():
        return 'too_large'
    return 'accepted'


def make_case(rng: np.random.Generator, limit: float, sane: float) -> list[float]:
    """
    Return one seeded command of four (or a wrong number of) values.

    Parameters
    ----------
    rng : numpy.random.Generator
        The seeded generator.
    limit : float
        The node's largest accepted magnitude on this topic.
    sane : float
        Magnitude of ordinary values (m or N).

    """
    kind = rng.choice(list(KINDS), p=np.array(list(KINDS.values())) / sum(KINDS.values()))
    values = rng.uniform(-sane, sane, 4)
    i = int(rng.integers(4))
    if kind == 'valid':
        if rng.random() < 0.3:
            values[int(rng.integers(4))] = rng.choice([-0.0, 0.0, 1e-300, -5e-324])
    elif kind == 'length':
        size = int(rng.choice(LENGTHS))
        values = rng.uniform(-sane, sane, size)
        if size and rng.random() < 0.3:  # the length is checked first
            values[int(rng.integers(size))] = rng.choice([math.nan, math.inf, 1e300])
    elif kind == 'nan':
        values[i] = math.nan
    elif kind == 'pinf':
        values[i] = math.inf
    elif kind == 'ninf':
        values[i] = -math.inf
    elif kind == 'huge':
        values[i] = rng.choice([1e300, -1e300, 1.7976931348623157e308])
    elif kind == 'beyond':  # huge but finite, just or far beyond the limit
        values[i] = rng.choice([-1.0, 1.0]) * rng.choice(
            [np.nextafter(limit, math.inf), limit * 1.5, limit * 1e3, limit * 1e12])
    elif kind == 'mixed':  # several problems at once: the first reason applies
        values[i] = rng.choice([math.nan, math.inf, -math.inf, 1e300])
        values[(i + 1) % 4] = rng.choice([math.nan, math.inf, -math.inf, 1e300])
    elif kind == 'negzero':
        values[:] = -0.0
    elif kind == 'edge':  # exactly at the limit: still accepted
        values[i] = rng.choice([-limit, limit])
    return [float(v) for v in values]


def garbage_payloads(seed: int) -> list[bytes]:
    """
    Return byte strings, published raw as Float64MultiArray, that rclpy cannot decode.

    They keep a CDR encapsulation header and a length that is a multiple of 4: Fast DDS itself
    drops other payloads (unacknowledged) before any subscription sees them.
    """
    valid = serialize_message(Float64MultiArray(data=[0.1, 0.2, 0.3, 0.4]))
    head = valid[:4]
    rnd = random.Random(seed)
    candidates = [valid[:n] for n in range(4, len(valid), 4)]
    candidates += [valid[:12] + struct.pack('<I', n) + valid[16:]
                   for n in (5, 6, 100, 0x10000000, 0x7fffffff, 0xffffffff)]
    candidates += [head + struct.pack('<I', n) + valid[8:] for n in (1, 2, 0x7fffffff)]
    candidates += [head + bytes(rnd.randrange(256) for _ in range(4 * rnd.randrange(1, 20)))
                   for _ in range(30)]
    out = []
    for payload in candidates:
        try:
            deserialize_message(payload, Float64MultiArray)
        except Exception:  # noqa: BLE001 - undecodable is what we want
            out.append(payload)
    return out


class Fuzzer:
    """The publishing side, with the tally of what it sent."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.limits = {TOPICS[0]: args.max_road_height, TOPICS[1]: args.max_force}
        self.sane = {TOPICS[0]: 0.02, TOPICS[1]: 500.0}
        self.rng = np.random.default_rng(args.seed)
        self.exact = {topic: Counter() for topic in TOPICS}
        self.lossy = {topic: Counter() for topic in TOPICS}
        self.garbage = Counter()
        self.bursts: list[dict] = []
        self.flaps = Counter()
        self.garbage_acked = False
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=args.domain_id)
        self.node = rclpy.create_node('ride7dof_fuzzer', context=self.context)
        self.pubs = {topic: self._publisher(self.node, topic) for topic in TOPICS}

    def _publisher(self, node, topic: str):
        return node.create_publisher(Float64MultiArray, topic, self.args.depth)

    @staticmethod
    def _wait_matched(pubs, timeout: float = 20.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(pub.get_subscription_count() > 0 for pub in pubs):
                return True
            time.sleep(0.01)
        return False

    @staticmethod
    def _acked(pubs, timeout: float = 10.0) -> bool:
        return all(pub.wait_for_all_acked(Duration(seconds=timeout)) for pub in pubs)

    def case(self, topic: str) -> tuple[list[float], str]:
        values = make_case(self.rng, self.limits[topic], self.sane[topic])
        return values, expected_outcome(values, self.limits[topic])

    def _send(self, pubs: dict, per_topic: int, rate: float | None = None) -> dict:
        """Send ``per_topic`` cases on each publisher, interleaved; return the tally."""
        tally = {topic: Counter() for topic in pubs}
        t0 = time.monotonic()
        for i in range(per_topic):
            if rate:
                delay = t0 + i / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -0.01:  # this process was held up: go on at the pace, no flood
                    t0 -= delay
            for topic, pub in pubs.items():
                values, outcome = self.case(topic)
                pub.publish(Float64MultiArray(data=values))
                tally[topic][outcome] += 1
        return tally

    def _book(self, tally: dict, exact: bool) -> None:
        for topic, counts in tally.items():
            (self.exact if exact else self.lossy)[topic].update(counts)

    def paced(self) -> None:
        tally = self._send(self.pubs, self.args.cases, self.args.rate)
        self._book(tally, self._acked(self.pubs.values()))

    def burst(self) -> None:
        """Burst ``i`` floods ``TOPICS[i % 2]`` at ``--burst-rate`` (0: as fast as possible)."""
        size = 2000
        pool = {topic: [self.case(topic) for _ in range(size)] for topic in TOPICS}
        raw = {topic: [serialize_message(Float64MultiArray(data=v)) for v, _ in cases]
               for topic, cases in pool.items()}
        rate = self.args.burst_rate
        for i in range(self.args.bursts):
            topic = TOPICS[i % len(TOPICS)]
            pub, payloads = self.pubs[topic], raw[topic]
            n = 0
            t0 = time.monotonic()
            end = t0 + self.args.burst_seconds
            while True:
                now = time.monotonic()
                if now >= end:
                    break
                if rate and n > (now - t0) * rate:  # ahead of the schedule
                    time.sleep(min(n / rate - (now - t0), 0.001))
                    continue
                for _ in range(10):
                    pub.publish(payloads[n % size])
                    n += 1
            elapsed = time.monotonic() - t0
            full, rest = divmod(n, size)
            for j, (_, outcome) in enumerate(pool[topic]):
                self.lossy[topic][outcome] += full + (j < rest)
            self.bursts.append({'topic': topic, 'messages': n, 'seconds': elapsed,
                                'rate_hz': n / elapsed})
            self._acked([pub])
            time.sleep(self.args.pause)

    def garbage_phase(self) -> None:
        # Publishers of their own, so that no valid message queues behind the garbage.
        node = rclpy.create_node('ride7dof_fuzzer_garbage', context=self.context)
        pubs = {topic: self._publisher(node, topic) for topic in TOPICS}
        self._wait_matched(pubs.values())
        time.sleep(0.3)
        for payload in garbage_payloads(self.args.seed):
            for topic, pub in pubs.items():
                pub.publish(payload)
                self.garbage[topic] += 1
            time.sleep(0.002)
        self.garbage_acked = self._acked(pubs.values(), timeout=3.0)
        node.destroy_node()

    def _flap_once(self, node, kind: str) -> None:
        t0 = time.monotonic()
        pubs = {topic: self._publisher(node, topic) for topic in TOPICS}
        matched = self._wait_matched(pubs.values(), timeout=5.0)
        # The writer has matched the reader; give the reader the time to match the writer, or
        # the first messages wait for the next heartbeat (3 s) to be repaired.
        time.sleep(0.3)
        t1 = time.monotonic()
        tally = self._send(pubs, 5, rate=200.0)
        t2 = time.monotonic()
        acked = matched and self._acked(pubs.values())
        self._book(tally, acked)
        print(f'fuzzer: {kind} flap: matched {matched} in {t1 - t0:.2f} s, sent in '
              f'{t2 - t1:.2f} s, acked {acked} in {time.monotonic() - t2:.2f} s',
              file=sys.stderr, flush=True)
        for pub in pubs.values():
            node.destroy_publisher(pub)
        self.flaps[kind] += 1

    def flap(self) -> None:
        for _ in range(self.args.flaps):
            self._flap_once(self.node, 'publisher')
        for i in range(self.args.flaps):
            node = rclpy.create_node(f'ride7dof_fuzzer_flap{i}', context=self.context)
            self._flap_once(node, 'node')
            node.destroy_node()
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=self.args.domain_id)
        node = rclpy.create_node('ride7dof_fuzzer_participant', context=context)
        self._flap_once(node, 'context')
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        # Hit and run: publish before discovery and vanish; DDS may well lose these.
        pubs = {topic: self._publisher(self.node, topic) for topic in TOPICS}
        self._book(self._send(pubs, 5), exact=False)
        for pub in pubs.values():
            self.node.destroy_publisher(pub)
        self.flaps['hit_and_run'] += 1

    def summary(self) -> dict:
        return {'exact': {t: dict(c) for t, c in self.exact.items()},
                'lossy': {t: dict(c) for t, c in self.lossy.items()},
                'garbage': dict(self.garbage), 'garbage_acked': self.garbage_acked,
                'bursts': self.bursts, 'flaps': dict(self.flaps),
                'limits': self.limits, 'seed': self.args.seed, 'rate': self.args.rate}

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', required=True, help='summary JSON file to write')
    parser.add_argument('--domain-id', type=int, required=True)
    parser.add_argument('--phases', default='paced,flap,garbage')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--cases', type=int, default=500, help='paced cases per topic')
    parser.add_argument('--rate', type=float, default=500.0, help='paced messages/s per topic')
    parser.add_argument('--bursts', type=int, default=2)
    parser.add_argument('--burst-seconds', type=float, default=1.0)
    parser.add_argument('--burst-rate', type=float, default=20000.0,
                        help='messages/s of a burst (0: as fast as possible)')
    parser.add_argument('--pause', type=float, default=0.5)
    parser.add_argument('--flaps', type=int, default=2)
    parser.add_argument('--depth', type=int, default=1000, help='publisher queue depth')
    parser.add_argument('--max-road-height', type=float, required=True)
    parser.add_argument('--max-force', type=float, required=True)
    args = parser.parse_args(argv)
    with tempfile.NamedTemporaryFile('w', suffix='.xml', delete=False) as profile:
        profile.write(WRITER_PROFILE)
    os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = profile.name
    try:
        return _run(args)
    finally:
        os.unlink(profile.name)


def _run(args: argparse.Namespace) -> int:
    fuzzer = Fuzzer(args)
    try:
        if not fuzzer._wait_matched(fuzzer.pubs.values()):
            print('fuzzer: no subscriber on the input topics', file=sys.stderr)
            return 1
        print('ready', flush=True)
        sys.stdin.readline()
        phases = {'paced': fuzzer.paced, 'burst': fuzzer.burst, 'garbage': fuzzer.garbage_phase,
                  'flap': fuzzer.flap}
        for name in args.phases.split(','):
            t0 = time.monotonic()
            phases[name]()
            print(f'fuzzer: {name} took {time.monotonic() - t0:.2f} s', file=sys.stderr,
                  flush=True)
        with open(args.out, 'w') as out:
            json.dump(fuzzer.summary(), out, indent=1)
        print('done', flush=True)
    finally:
        fuzzer.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
