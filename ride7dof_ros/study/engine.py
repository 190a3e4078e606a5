# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Batches of tasks on Dask (``dask.distributed``): a local cluster, or any running scheduler.

:func:`open_client` starts a :class:`~dask.distributed.LocalCluster` of worker processes (one
thread each, so that numpy and numba in one worker do not compete with another's; Dask's nanny
sets ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS`` and ``OPENBLAS_NUM_THREADS`` to 1 in them, and
:data:`WORKER_CONFIG` keeps it from setting ``MALLOC_TRIM_THRESHOLD_``), or
connects to ``--scheduler tcp://host:8786``. :func:`stream` submits one task per batch and
yields the results as they complete (``as_completed``), with Dask's retries: a batch whose
worker dies is run again elsewhere. Dask is the ``study`` extra: it is imported here, when a
command needs it, and its absence is one line naming the extra.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ride7dof_ros.errors import StudyError, missing_extra

#: How often Dask runs a task again whose worker died (or that raised).
RETRIES = 2
#: Seconds to wait for a scheduler to answer.
CONNECT_TIMEOUT = 20.0
#: Dask configuration of the local cluster's workers. Dask's nanny sets
#: ``MALLOC_TRIM_THRESHOLD_=65536`` in each worker it spawns, which turns glibc's dynamic mmap
#: threshold off: every array above 128 kB is then mapped and faulted in anew, and the runs of
#: a study took 1.24-1.51 times as long (docs/sweep.md, bench/sweep.py). ``None`` leaves it
#: unset.
WORKER_CONFIG = {'distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_': None}


def distributed() -> Any:
    """
    Return the ``dask.distributed`` module.

    Raises
    ------
    MissingExtraError
        When Dask is not installed (the ``study`` extra).

    """
    try:
        from dask import distributed as module
    except ModuleNotFoundError as err:
        raise missing_extra('dask', 'study', 'running on Dask') from err
    return module


def default_workers() -> int:
    """Return the local cluster's size: one worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def open_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """
    Yield a Dask client: of a new local cluster, or of the scheduler at ``scheduler``.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``); a local cluster when None.
    workers : int, optional
        Worker processes of the local cluster (:func:`default_workers` by default); for a
        scheduler, the workers to wait for (none by default).

    Raises
    ------
    StudyError
        For a scheduler that does not answer, or a bad worker count.

    """
    dd = distributed()
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise StudyError(f'--workers must be a positive integer, got {workers!r}')
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            import dask.config

            # A free port: other clusters on the machine may hold Dask's default 8787.
            with dask.config.set(WORKER_CONFIG):
                cluster = stack.enter_context(dd.LocalCluster(
                    n_workers=workers or default_workers(), threads_per_worker=1,
                    processes=True, dashboard_address=':0', silence_logs=logging.ERROR))
            client = stack.enter_context(dd.Client(cluster))
        else:
            try:
                client = stack.enter_context(dd.Client(scheduler, timeout=CONNECT_TIMEOUT))
            except (OSError, TimeoutError, ValueError) as err:
                raise StudyError(f'cannot reach the Dask scheduler {scheduler}: '
                                 f'{" ".join(str(err).split())}') from err
            if workers:
                client.wait_for_workers(workers, timeout=CONNECT_TIMEOUT * 3)
        yield client


def dashboard(client: Any) -> str:
    """Return the dashboard's address, or why there is none."""
    if importlib.util.find_spec('bokeh') is None:
        return 'off (the dashboard needs bokeh: pip install bokeh)'
    return str(client.dashboard_link)


def worker_count(client: Any) -> int:
    """Return the number of workers the scheduler has now."""
    return len(client.scheduler_info().get('workers', {}))


def stream(client: Any, function: Callable[..., Any], batches: Sequence[Any], *args: Any,
           retries: int = RETRIES) -> Iterator[tuple[int, Any, BaseException | None]]:
    """
    Run ``function(*args, batch)`` for every batch on the cluster; yield results as they come.

    Yields
    ------
    (index, result, error)
        The batch's index, its result (None when it failed) and the exception that ended it
        after Dask's retries (None when it succeeded).

    """
    dd = distributed()
    shared = [client.scatter(arg, broadcast=True) if not isinstance(arg, (int, float, str))
              else arg for arg in args]
    futures = {client.submit(function, *shared, batch, retries=retries, pure=False): i
               for i, batch in enumerate(batches)}
    try:
        for future in dd.as_completed(futures):
            index = futures[future]
            if future.status == 'error':
                yield index, None, future.exception()
            else:
                yield index, future.result(), None
            future.release()
    finally:
        for future in futures:
            if not future.done():
                future.cancel()


__all__ = ['CONNECT_TIMEOUT', 'RETRIES', 'WORKER_CONFIG', 'dashboard', 'default_workers',
           'distributed', 'open_client', 'stream', 'worker_count']
