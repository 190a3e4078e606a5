# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof sweep``'s engine: runs per second on 1 and 2 local Dask workers against a plain loop.

One study of ``--runs`` runs (ISO 8608 class C roads, ``--duration`` s at ``--rate`` Hz, the
nominal car over speed and front damping) is run, in the same process and the same session:

1. as a plain loop in this process (:func:`ride7dof_ros.study.runs.run_batch` over the batches);
2. on a local Dask cluster of 1 worker process, then of 2, through
   :func:`ride7dof_ros.study.engine.stream` (the batches submitted, the rows streamed back), the
   study scattered and every worker warmed up (kernels compiled, roads built) before the clock
   starts, as the loop is; the workers as ``ride7dof sweep`` starts them
   (:data:`ride7dof_ros.study.engine.WORKER_CONFIG`);
3. on 1 worker with Dask's default worker environment (``MALLOC_TRIM_THRESHOLD_=65536``):
   ``dask_1_default``.

Each is repeated ``--rounds`` times, interleaved, and the best time kept (the machine is
shared). It prints runs/s of each, the scaling from 1 to 2 workers, Dask's overhead over the
loop on one worker (``dask_1 / loop - 1``), whether every run's figures equal the loop's, and
a projection to a 100-worker cluster on 10^6 runs from what it measured: the compute per run
(the loop's), Dask's wall time per task (``--tasks`` tasks that return their batch and compute
nothing, on the 1-worker cluster) and the bytes a task moves (the pickled batch and its rows).
BLAS runs single-threaded, as in Dask's workers.

Usage::

    .venv/bin/python bench/sweep.py [--runs 1200] [--batch 50] [--rounds 2] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import platform
import subprocess
import sys
import time

for _name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_name, '1')

import numpy as np  # noqa: E402

from ride7dof_ros.study import engine  # noqa: E402
from ride7dof_ros.study.runs import METRICS, iso_road, run_batch, warm_up  # noqa: E402
from ride7dof_ros.study.spec import Study, study_from_mapping  # noqa: E402

#: The projection's cluster and study.
CLUSTER_WORKERS = 100
STUDY_RUNS = 1_000_000


def make_study(runs: int, duration: float, rate: float, batch: int) -> Study:
    """Return a study of about ``runs`` runs: 4 seeds x speeds x front damping."""
    speeds = max(2, int(round(np.sqrt(runs / 4))))
    dampings = max(2, int(round(runs / 4 / speeds)))
    return study_from_mapping({
        'name': 'bench', 'rate_hz': rate, 'duration': duration, 'batch_size': batch,
        'scenarios': [{'iso8608': {'seeds': [1, 2, 3, 4], 'road_class': 'C'}}],
        'sweep': {'speed': [8.0, 30.0, speeds], 'cs_front': [1500.0, 6000.0, dampings, 'log']}})


def prepare(study: Study) -> float:
    """Warm this process up for the study: kernels compiled, every road built; return s."""
    start = time.perf_counter()
    warm_up()
    for entry in study.scenarios:
        for seed in entry.seeds:
            iso_road(entry.road_class, seed, study.road_length)
    return time.perf_counter() - start


def batches_of(study: Study) -> list:
    """Return the study's runs in batches of its batch size."""
    runs = study.runs()
    return [runs[i:i + study.batch_size] for i in range(0, len(runs), study.batch_size)]


def time_loop(study: Study, batches: list) -> tuple[float, list]:
    """Return the wall time of the plain loop and its rows."""
    start = time.perf_counter()
    rows = [row for batch in batches for row in run_batch(study, batch)]
    return time.perf_counter() - start, rows


def time_dask(client, study: Study, batches: list) -> tuple[float, list]:
    """Return the wall time of the batches on the cluster (submit to last row) and the rows."""
    out: list = [None] * len(batches)
    start = time.perf_counter()
    for index, rows, error in engine.stream(client, run_batch, batches, study):
        if error is not None:
            raise RuntimeError(f'batch {index} failed: {error}')
        out[index] = rows
    wall = time.perf_counter() - start
    return wall, [row for rows in out for row in rows]


def echo(batch: list) -> list:
    """Return the batch: a task that costs Dask what a batch costs it, and no compute."""
    return batch


def time_tasks(client, batches: list, count: int) -> float:
    """Return Dask's wall time per task for ``count`` tasks that compute nothing."""
    payload = [batches[i % len(batches)] for i in range(count)]
    start = time.perf_counter()
    for _ in engine.stream(client, echo, payload):
        pass
    return (time.perf_counter() - start) / count


def compare(reference: list, other: list) -> dict:
    """Return how far ``other``'s figures are from ``reference``'s, run by run."""
    worst, identical = 0.0, 0
    for a, b in zip(reference, other):
        if a['run_id'] != b['run_id']:
            raise RuntimeError('runs out of order')
        values = [(a[k], b[k]) for k in METRICS]
        identical += all(x == y for x, y in values)
        worst = max([worst] + [abs(x - y) / max(abs(x), 1e-300) for x, y in values])
    return {'identical_runs': identical, 'runs': len(reference), 'max_rel_diff': worst}


def _commit() -> str:
    try:
        return subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=1200)
    parser.add_argument('--duration', type=float, default=20.0, help='s per run')
    parser.add_argument('--rate', type=float, default=200.0, help='Hz')
    parser.add_argument('--batch', type=int, default=50, help='runs per task')
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--tasks', type=int, default=400, help='empty tasks timed')
    parser.add_argument('--out', help='write the figures as JSON here')
    args = parser.parse_args(argv)
    import logging

    logging.getLogger('distributed').setLevel(logging.ERROR)
    dd = engine.distributed()
    study = make_study(args.runs, args.duration, args.rate, args.batch)
    batches = batches_of(study)
    n = sum(len(b) for b in batches)
    load0 = os.getloadavg()[0]
    print(f'{n} runs of {args.duration:g} s at {args.rate:g} Hz in {len(batches)} tasks of '
          f'{args.batch}; commit {_commit()}, {platform.node()}, {os.cpu_count()} cores, '
          f'load {load0:.1f}')
    print(f'warm-up in this process: {prepare(study):.2f} s')
    times: dict[str, list[float]] = {'loop': [], 'dask_1': [], 'dask_2': [], 'dask_1_default': []}
    rows: dict[str, list] = {}
    clusters = {}
    try:
        import dask.config

        for name, workers, config in (('dask_1', 1, engine.WORKER_CONFIG),
                                      ('dask_2', 2, engine.WORKER_CONFIG),
                                      ('dask_1_default', 1, {})):
            with dask.config.set(config):
                cluster = dd.LocalCluster(n_workers=workers, threads_per_worker=1,
                                          processes=True, dashboard_address=':0',
                                          silence_logs=logging.ERROR)
            client = dd.Client(cluster)
            client.run(prepare, study)
            clusters[name] = (cluster, client)
        for _ in range(args.rounds):
            wall, rows['loop'] = time_loop(study, batches)
            times['loop'].append(wall)
            for name, (_, client) in clusters.items():
                wall, rows[name] = time_dask(client, study, batches)
                times[name].append(wall)
            print('  round: ' + ', '.join(f'{k} {v[-1]:.2f} s' for k, v in times.items()))
        per_task = time_tasks(clusters['dask_1'][1], batches, args.tasks)
    finally:
        for cluster, client in clusters.values():
            client.close()
            cluster.close()
    best = {k: min(v) for k, v in times.items()}
    rate = {k: n / v for k, v in best.items()}
    per_run = best['loop'] / n
    sent = len(pickle.dumps((batches[0],), protocol=5))
    received = len(pickle.dumps(rows['loop'][:len(batches[0])], protocol=5))
    figures = {
        'per_empty_task_s': per_task, 'runs': n, 'tasks': len(batches), 'batch': args.batch,
        'duration_s': args.duration,
        'rate_hz': args.rate, 'best_s': best, 'runs_per_s': rate,
        'scaling_1_to_2': rate['dask_2'] / rate['dask_1'],
        'overhead_dask_1_vs_loop': best['dask_1'] / best['loop'] - 1.0,
        'dask_2_vs_loop': best['loop'] / best['dask_2'],
        'default_environment_vs_dask_1': best['dask_1_default'] / best['dask_1'],
        'same_as_loop': {k: compare(rows['loop'], rows[k])
                         for k in ('dask_1', 'dask_2', 'dask_1_default')},
        'per_run_s': per_run,
        'bytes_per_task': {'sent': sent, 'received': received},
        'load_average': [load0, os.getloadavg()[0]], 'commit': _commit(),
        'machine': f'{platform.node()} {platform.machine()}, {os.cpu_count()} cores',
        'date': time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}
    print(f'loop {rate["loop"]:.0f} runs/s, dask 1 worker {rate["dask_1"]:.0f} runs/s, '
          f'2 workers {rate["dask_2"]:.0f} runs/s (best of {args.rounds})')
    print(f'scaling 1 -> 2 workers: {figures["scaling_1_to_2"]:.2f}x; Dask overhead on 1 worker '
          f'over the loop: {100 * figures["overhead_dask_1_vs_loop"]:+.1f} %; 2 workers vs '
          f'the loop: {figures["dask_2_vs_loop"]:.2f}x')
    print('1 worker in the default environment of Dask (MALLOC_TRIM_THRESHOLD_=65536): '
          f'{rate["dask_1_default"]:.0f} runs/s, {figures["default_environment_vs_dask_1"]:.2f}x '
          f'the time of the worker ride7dof sweep starts')
    for key, same in figures['same_as_loop'].items():
        print(f'{key} vs loop: {same["identical_runs"]} of {same["runs"]} runs bit-identical, '
              f'largest relative difference {same["max_rel_diff"]:.1e}')
    # Projection: compute spread over the cluster; Dask's per-task wall time as the scheduler
    # and the client pay it one task after another (an upper bound: measured with the worker,
    # the scheduler and the client on the same 2 cores); the rows streamed to the client.
    tasks = STUDY_RUNS / args.batch
    compute = STUDY_RUNS * per_run / CLUSTER_WORKERS
    scheduler = tasks * per_task
    moved = tasks * (sent + received)
    figures['projection'] = {'workers': CLUSTER_WORKERS, 'runs': STUDY_RUNS, 'tasks': tasks,
                             'compute_s': compute, 'scheduler_s': scheduler,
                             'bytes_moved': moved}
    print(f'measured: {1e3 * per_run:.2f} ms compute per run, {1e3 * per_task:.2f} ms Dask '
          f'wall time per empty task, {sent / 1e3:.1f} kB sent and {received / 1e3:.1f} kB '
          f'back per task of {args.batch} runs')
    print(f'projection, {STUDY_RUNS:.0e} runs on {CLUSTER_WORKERS} workers of this speed: '
          f'{compute / 60:.1f} min of compute, {scheduler / 60:.1f} min of per-task cost '
          f'({tasks:.0f} tasks, if the scheduler paid it one task after another), '
          f'{moved / 1e6:.0f} MB moved; about {max(compute, scheduler) / 60:.1f} min')
    if args.out:
        with open(args.out, 'w') as stream:
            json.dump(figures, stream, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
