# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
How much slower the same work runs right after each wait strategy's wait, in one process.

A 1 kHz loop paced by :class:`~ride7dof_ros.ros.pacing.Pacer` times a fixed piece of pure
Python work (no ROS, no numpy) just after each deadline, the place where the node publishes a
sample. Blocks of ``--block`` steps alternate between the waits, round after round, so that a
change of the machine's load reaches each of them alike:

- ``spin``: the whole period spent spinning, as the bare loop of ``bench/realtime.py`` waits;
- ``hybrid``: sleep to ``spin_margin`` (0.7 ms) before the deadline, then spin;
- ``fifo``: at SCHED_FIFO (priority 10) where permitted, sleep to
  :data:`~ride7dof_ros.ros.pacing.FIFO_SPIN_MARGIN` before the deadline, then spin: the
  node's default wait.

It prints each wait's median and 90th percentile of the work's time (µs) and the median over
``spin``'s. On a machine whose cores run code slower after they have been idle (a VM's vCPU
that halts, a core in a power-saving state), a loop that sleeps part of each period publishes
slower than one that spins all of it, however well it wakes.

Usage::

    .venv/bin/python bench/wake_cost.py [--rounds 10] [--block 1000] [--items 1000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

from ride7dof_ros.ros.pacing import Pacer

#: The waits compared, in the order of each round.
WAITS = ('spin', 'hybrid', 'fifo')


def _use(wait: str, pacer: Pacer) -> bool:
    """Set this thread's scheduler for ``wait``; return False if it is not permitted."""
    if wait != 'fifo':
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        return True
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except OSError:
        return False
    pacer.use_realtime_priority()
    return True


def main(argv: list[str] | None = None) -> int:
    """Alternate the waits in blocks, time the work after each deadline, print the summary."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rounds', type=int, default=10, help='rounds of one block per wait')
    parser.add_argument('--block', type=int, default=1000, help='steps per block')
    parser.add_argument('--items', type=int, default=1000, help='size of the timed work')
    args = parser.parse_args(argv)
    data = list(range(args.items))
    times: dict[str, list[int]] = {wait: [] for wait in WAITS}
    refused = set()
    clock = time.perf_counter_ns
    for _ in range(args.rounds):
        for wait in WAITS:
            pacer = Pacer(1000.0, strategy='spin' if wait == 'spin' else 'hybrid')
            if not _use(wait, pacer):
                refused.add(wait)
                continue
            pacer.start()
            for k in range(args.block):
                pacer.wait(k)
                begin = clock()
                total = 0
                for value in data:
                    total += value
                times[wait].append(clock() - begin)
                pacer.done(k)
    _use('spin', pacer)
    base = statistics.median(times['spin'])
    print(f'work after the wait ({args.items} additions), {args.rounds} rounds of '
          f'{args.block} steps per wait at 1 kHz, load {os.getloadavg()[0]:.2f}')
    for wait in WAITS:
        if wait in refused:
            print(f'{wait:>7}: not permitted here (SCHED_FIFO)')
            continue
        values = sorted(times[wait])
        median = statistics.median(values)
        print(f'{wait:>7}: median {median / 1e3:6.1f} us, p90 '
              f'{values[int(0.9 * len(values))] / 1e3:6.1f} us, {median / base:.2f}x spin')
    return 0


if __name__ == '__main__':
    sys.exit(main())
