# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Start and stop of ``ride7dof_sim`` with a recording, as a user feels them, against a baseline.

Runs ``python -m ride7dof_ros.ros.node --ros-args -p duration:=0.5 -p record_path:=DIR``
``--runs`` times from this tree and, as the baseline of the same run, from another source tree
(``--baseline DIR``, e.g. ``git archive <commit> | tar -x -C DIR``; the same venv), alternating
the two so that the machine's load hits both alike, each on a domain of its own, after one
warm-up run of each (numba's cache, the file cache). For each run,
from the launch (wall clock before the process starts):

* ``first step``: the first sample's stamp (the wall-clock time the loop started, as the
  recording holds it) minus the launch;
* ``closed``: the time ``metadata.yaml`` was written (the recording's last file, at its close)
  minus the last sample's stamp;
* ``exit``: the process's end minus the launch;
* ``samples``: what the recording holds of the ``imu/body`` samples the run had (``duration``
  times the rate, plus one): nothing lost is every one.

It prints the median of each (s) for both trees and the ratio current / baseline. The issue's
targets: first step <= 1.5 s, closed <= 1 s, nothing lost.

Usage::

    .venv/bin/python bench/startup.py --baseline /tmp/old [--runs 5] [--duration 0.5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(tree: Path, out: Path, duration: float, domain: int) -> dict[str, float]:
    """Run the node of ``tree`` once with a recording; return its timings."""
    from ride7dof_ros.io.recording import read_messages

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=str(tree))
    launch = time.time_ns()
    done = subprocess.run([sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args', '-p',
                           f'duration:={duration}', '-p', f'record_path:={out}'],
                          env=env, capture_output=True, text=True, timeout=120, cwd=str(tree))
    end = time.time_ns()
    if done.returncode != 0:
        raise SystemExit(f'{tree}: exit {done.returncode}: {done.stderr}')
    stamps = [log_ns for _, _, log_ns, _ in read_messages(out, {'imu/body'})]
    closed = (out / 'metadata.yaml').stat().st_mtime_ns
    return {'first step': (stamps[0] - launch) * 1e-9, 'closed': (closed - stamps[-1]) * 1e-9,
            'exit': (end - launch) * 1e-9, 'samples': float(len(stamps))}


def main(argv: list[str] | None = None) -> int:
    """Time both trees, alternating, and print the medians and the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--baseline', type=Path, required=True,
                        help='source tree of the baseline (a checkout of another commit)')
    parser.add_argument('--runs', type=int, default=5, help='runs of each tree')
    parser.add_argument('--duration', type=float, default=0.5, help='simulated s per run')
    args = parser.parse_args(argv)
    trees = {'current': ROOT, 'baseline': args.baseline.resolve()}
    results: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for name, tree in trees.items():  # warm-up: numba's cache, the OS's file cache
            _run(tree, Path(tmp) / f'{name}-warm', args.duration, 59)
        for i in range(args.runs):
            for j, (name, tree) in enumerate(trees.items()):
                got = _run(tree, Path(tmp) / f'{name}{i}', args.duration, 60 + 2 * i + j)
                results[name].append(got)
                print(f'{name:8s} run {i}: ' + ', '.join(f'{k} {v:.3f}' for k, v in got.items()),
                      flush=True)
    expected = int(round(args.duration * 1000.0)) + 1
    print(f'\nmedians of {args.runs} runs (s; samples of {expected}):')
    medians = {name: {key: statistics.median(r[key] for r in rows) for key in rows[0]}
               for name, rows in results.items()}
    print(f'{"":12s}' + ''.join(f'{name:>12s}' for name in trees) + f'{"ratio":>10s}')
    for key in medians['current']:
        now, base = medians['current'][key], medians['baseline'][key]
        print(f'{key:12s}{now:12.3f}{base:12.3f}{now / base if base else float("nan"):10.3f}')
    lost = {name: sum(expected - r['samples'] for r in rows) for name, rows in results.items()}
    print(f'samples missing from the recordings: {lost}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
