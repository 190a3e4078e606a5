# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof sweep STUDY.yaml --out DIR [--scheduler ADDRESS] [--workers N]``: a ride study on Dask.

Reads the study (:mod:`ride7dof_ros.study.spec`), skips the runs a previous call on the same DIR
finished, runs the rest in batches on a local Dask cluster (one worker process per core, or
``--workers``) or on the scheduler at ``--scheduler``, writes each batch's rows to
``DIR/parts/`` as it completes, and at the end ``DIR/results.parquet``, ``DIR/results.csv`` and
``DIR/report.html`` (the latter with the ``plots`` extra). It prints the dashboard's address,
shows a progress bar on stderr and ends with the count of runs done and failed and the best
setting per criterion. Needs the ``study`` extra (Dask, pyarrow).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ride7dof_ros.errors import MissingExtraError
from ride7dof_ros.study.spec import load_study


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``sweep``."""
    parser.add_argument('study', type=Path, help='study YAML (docs/sweep.md)')
    parser.add_argument('--out', required=True, type=Path,
                        help='output folder; a study run again on it resumes')
    parser.add_argument('--scheduler', help='address of a running Dask scheduler '
                                            '(tcp://host:8786); a local cluster by default')
    parser.add_argument('--workers', type=int,
                        help='worker processes of the local cluster (default: one per core)')
    parser.add_argument('--no-report', action='store_true', help='write the tables only')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args: argparse.Namespace) -> int:
    """Run the study and write its results."""
    from tqdm import tqdm

    from ride7dof_ros.study import engine, runs
    from ride7dof_ros.study.results import ResultStore

    study = load_study(args.study)
    store = ResultStore(args.out, study)
    todo_all = study.runs()
    done = store.done_ids()
    todo = [run for run in todo_all if run.run_id not in done]
    size = study.batch_size
    batches = [todo[i:i + size] for i in range(0, len(todo), size)]
    skipped = len(todo_all) - len(todo)
    print(f'study {study.name!r}: {len(todo_all)} runs ({skipped} already in {args.out}), '
          f'{len(batches)} batches of up to {size}')
    lost = 0
    start = time.perf_counter()
    if batches:
        with engine.open_client(args.scheduler, args.workers) as client:
            count = engine.worker_count(client)
            print(f'dask: {count} worker{"s" if count != 1 else ""} at '
                  f'{client.scheduler.address}; dashboard: {engine.dashboard(client)}')
            client.run(runs.warm_up)
            bar = tqdm(total=len(todo_all), initial=skipped, unit='run', file=sys.stderr,
                       disable=args.quiet, dynamic_ncols=True)
            with bar:
                for index, rows, error in engine.stream(client, runs.run_batch, batches, study):
                    if error is not None:
                        lost += len(batches[index])
                        bar.write(f'batch {index}: {type(error).__name__}: {error} (its '
                                  f'{len(batches[index])} runs are not saved: run again)')
                        continue
                    store.write_part(rows)
                    bar.update(len(rows))
    wall = time.perf_counter() - start
    table = store.table()
    parquet, csv = store.write_tables(table)
    status = table.column('status').to_pylist()
    failed = status.count('failed')
    rate = f', {len(todo) - lost} runs in {wall:.1f} s' if todo else ''
    print(f'{len(status)} runs: {len(status) - failed} ok, {failed} failed{rate}; wrote '
          f'{parquet} and {csv}')
    if lost:
        print(f'{lost} runs were lost with their batches; run the same command again to '
              f'redo them', file=sys.stderr)
    if not args.no_report:
        from ride7dof_ros.study.report import best_settings, write_report

        for line in best_settings(study, table):
            print(line)
        try:
            print(f'report: {write_report(args.out, study, table)}')
        except MissingExtraError as err:
            print(f'ride7dof sweep: no report.html: {err}', file=sys.stderr)
    return 1 if lost else 0
