# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Pacing a fixed-step loop to absolute deadlines, and accounting for its timing.

Step ``k`` is due at ``t0 + k * dt / rtf`` on the monotonic clock, so the loop never drifts from
wall time however late a single step is: a late loop catches up by running the following steps
without waiting, each with its own exact stamp. A step found more than ``max_lag`` behind its
deadline is *skipped* (the caller advances the model but neither computes nor publishes the
sample), so an overloaded or suspended process returns to the schedule instead of flooding its
subscribers.

Three wait strategies trade CPU for wake-up precision: ``sleep`` (one ``time.sleep`` to the
deadline; the OS wakes it some 0.1-1 ms late), ``hybrid`` (sleep to ``spin_margin`` before the
deadline, then spin) and ``spin`` (spin the whole time). Spinning yields the processor on every
turn (``os.sched_yield``), which also releases Python's GIL to the node's executor thread.
``hybrid`` spins only while the loop keeps time: once :data:`CALM_LATE` of the steps of one second
were late (other processes hold the loop back, not a single hiccup), it only sleeps, for
:data:`CALM_SECONDS` after the last late step, so that it does not also burn the CPU they need
(its wake-ups are then the OS's, some 0.1 ms late, instead of a few µs).

A loop thread at a real-time priority (:meth:`Pacer.use_realtime_priority`) spins at most
:data:`FIFO_SPIN_MARGIN` before a deadline: there the scheduler gives the thread the core as soon
as its sleep ends, so a short spin covers the wake-up's own latency, while a longer one would
hold a core that no process at the normal priority can take from it.

Nothing here imports rclpy.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import numpy as np

from ride7dof_ros.errors import ParameterError

#: How the loop waits for a deadline (see :class:`Pacer`).
WAIT_STRATEGIES = ('sleep', 'hybrid', 'spin')

#: Once ``hybrid`` is held back, it only sleeps for this long after the last late step (s).
CALM_SECONDS = 1.0
#: Share of one second's steps that must be late for ``hybrid`` to stop spinning (10 at least).
#: A tenth: on a quiet 2-core machine a 1 kHz loop is late in well under 1 % of its steps, in
#: bursts (a garbage collection, a page fault) that spinning still helps to absorb; a loop that
#: misses one deadline in ten is held back by other processes, and spinning only takes more of
#: the CPU they need. (At 0.01 the quiet-machine bursts tripped it: p99 publication lag 1.7-2.3x
#: the bare loop's, against 1.3x without it.)
CALM_LATE = 0.1
#: Longest spin before a deadline at a real-time priority (s). Twice the p99 of how late the
#: sleep of a SCHED_FIFO thread ends on a 2-core VM (36-59 µs, docs/benchmarks.md), so the spin
#: absorbs it; it costs a tenth of a core at 1 kHz.
FIFO_SPIN_MARGIN = 0.0001


class LagHistogram:
    """
    Histogram of lags with 1 µs bins up to ``limit_us`` (the last bin holds everything beyond).

    Recording a lag is O(1); percentiles are exact to the bin width.
    """

    def __init__(self, limit_us: int = 100_000) -> None:
        self.counts = np.zeros(limit_us + 1, dtype=np.int64)
        self.n = 0
        self.max_ns = 0

    def add(self, lag_ns: int) -> None:
        """Record one lag (ns); negative lags count as zero."""
        lag_ns = max(int(lag_ns), 0)
        self.counts[min(lag_ns // 1000, len(self.counts) - 1)] += 1
        self.n += 1
        if lag_ns > self.max_ns:
            self.max_ns = lag_ns

    def percentile(self, q: float) -> float:
        """Return the ``q``-th percentile (0-100) in µs (upper edge of its bin), 0 when empty."""
        if self.n == 0:
            return 0.0
        rank = max(int(np.ceil(q / 100.0 * self.n)), 1)
        index = int(np.searchsorted(np.cumsum(self.counts), rank))
        return float(index + 1)

    def reset(self) -> None:
        """Forget every recorded lag."""
        self.counts[:] = 0
        self.n = 0
        self.max_ns = 0


class Pacer:
    """
    Absolute-deadline pacer of a fixed-step loop.

    Parameters
    ----------
    rate_hz : float
        Step rate in simulated time (Hz).
    real_time_factor : float
        Simulated seconds per wall-clock second; 0 runs as fast as possible (no waiting).
    strategy : str
        ``sleep``, ``hybrid`` or ``spin``.
    spin_margin : float
        With ``hybrid``, spin for this long before each deadline (s).
    max_lag : float
        A step found later than this behind its deadline is skipped (s).
    clock : callable, optional
        Monotonic clock returning ns (:func:`time.monotonic_ns` by default).
    sleep : callable, optional
        Sleep function taking seconds (:func:`time.sleep` by default).

    Attributes
    ----------
    steps, published, late, skipped : int
        Steps done, steps published, steps published more than one period after their
        deadline, steps skipped (not published).
    calm_waits : int
        Waits of ``hybrid`` that only slept because the loop was held back (see the module).
    window, total : LagHistogram
        Lag behind the deadline of the end of a step's publication (all its messages sent),
        since :meth:`reset_window` and over the run.
    wake_window, wake_total : LagHistogram
        The same for the end of the wait (when publication starts).

    """

    def __init__(self, rate_hz: float, real_time_factor: float = 1.0, strategy: str = 'hybrid',
                 spin_margin: float = 0.0007, max_lag: float = 1.0,
                 clock: Callable[[], int] = time.monotonic_ns,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if strategy not in WAIT_STRATEGIES:
            raise ParameterError(f'wait strategy must be one of {", ".join(WAIT_STRATEGIES)}, '
                                 f'got {strategy!r}')
        if not rate_hz > 0 or not real_time_factor >= 0:
            raise ParameterError(f'pacer needs a positive rate and a non-negative real-time '
                                 f'factor, got {rate_hz!r} Hz and {real_time_factor!r}')
        self.rate_hz = float(rate_hz)
        self.real_time_factor = float(real_time_factor)
        self.strategy = strategy
        self.paced = self.real_time_factor > 0
        # Wall-clock period (ns, float) between deadlines.
        self.period_ns = 1e9 / self.rate_hz / self.real_time_factor if self.paced else 0.0
        self.spin_margin_ns = int(spin_margin * 1e9)
        self.max_lag_ns = int(max_lag * 1e9)
        self._clock = clock
        self._sleep = sleep
        self.t0 = 0
        self.steps = 0
        self.published = 0
        self.late = 0
        self.skipped = 0
        self.calm_waits = 0
        self._calm_until = 0
        self._calm_ns = int(CALM_SECONDS * 1e9)
        steps_per_s = 1e9 / self.period_ns if self.paced else 0.0
        self._calm_late = max(10, int(CALM_LATE * steps_per_s))
        self._late_window = (0, 0)  # start (ns) of the current second, late steps in it
        self.window = LagHistogram()
        self.total = LagHistogram()
        self.wake_window = LagHistogram()
        self.wake_total = LagHistogram()
        self._window_start = (0, 0)

    def use_realtime_priority(self) -> None:
        """
        Wait as a thread at a real-time priority should: spin at most :data:`FIFO_SPIN_MARGIN`.

        ``sleep`` stays as it is; ``hybrid`` and ``spin`` sleep to ``min(spin_margin,
        FIFO_SPIN_MARGIN)`` before each deadline, then spin (and ``hybrid`` still only sleeps
        while the loop is held back).
        """
        if self.strategy == 'sleep':
            return
        self.strategy = 'hybrid'
        self.spin_margin_ns = min(self.spin_margin_ns, int(FIFO_SPIN_MARGIN * 1e9))

    def start(self) -> int:
        """Start the schedule now (step 0 is due at once); return the start time (ns)."""
        self.t0 = self._clock()
        self._window_start = (self.t0, 0)
        return self.t0

    def deadline(self, k: int) -> int:
        """Return the monotonic time (ns) at which step ``k`` is due."""
        return self.t0 + int(round(k * self.period_ns))

    def skip(self, k: int) -> bool:
        """
        Return whether step ``k`` is so late (more than ``max_lag``) that it should be skipped.

        A skipped step is counted in :attr:`steps` and :attr:`skipped`; the caller advances the
        model without computing or publishing the sample, and neither waits nor calls
        :meth:`done` for it.
        """
        if not self.paced or self._clock() - self.deadline(k) <= self.max_lag_ns:
            return False
        self.skipped += 1
        self.steps += 1
        return True

    def wait(self, k: int) -> None:
        """Wait until step ``k`` is due (at once if it is already)."""
        if not self.paced:
            return
        deadline = self.deadline(k)
        now = self._clock()
        if self.strategy == 'sleep':
            while now < deadline:
                self._sleep((deadline - now) * 1e-9)
                now = self._clock()
        elif self.strategy == 'hybrid' and now < self._calm_until:
            if now < deadline:
                self.calm_waits += 1
            while now < deadline:
                self._sleep((deadline - now) * 1e-9)
                now = self._clock()
        else:
            if self.strategy == 'hybrid' and deadline - now > self.spin_margin_ns:
                self._sleep((deadline - now - self.spin_margin_ns) * 1e-9)
            while self._clock() < deadline:
                os.sched_yield()
        wake = self._clock() - deadline
        self.wake_window.add(wake)
        self.wake_total.add(wake)

    def done(self, k: int) -> int:
        """Record that step ``k`` has been published; return its lag behind the deadline (ns)."""
        self.steps += 1
        self.published += 1
        if not self.paced:
            return 0
        now = self._clock()
        lag = now - self.deadline(k)
        if lag > self.period_ns:
            self.late += 1
            start, count = self._late_window
            if now - start > 1_000_000_000:
                start, count = now, 0
            count += 1
            self._late_window = (start, count)
            if count >= self._calm_late:
                self._calm_until = now + self._calm_ns
        self.window.add(lag)
        self.total.add(lag)
        return lag

    def behind(self, k: int) -> float:
        """Return how far (s) step ``k``'s deadline lies in the past (negative: in the future)."""
        if not self.paced:
            return 0.0
        return (self._clock() - self.deadline(k)) * 1e-9

    def reset_window(self) -> tuple[float, float]:
        """
        Start a new statistics window.

        Returns the window that ends: its wall-clock length (s) and published steps per second.
        """
        now = self._clock()
        start, published = self._window_start
        elapsed = (now - start) * 1e-9
        rate = (self.published - published) / elapsed if elapsed > 0 else 0.0
        self._window_start = (now, self.published)
        self.window.reset()
        self.wake_window.reset()
        return elapsed, rate


__all__ = ['CALM_SECONDS', 'FIFO_SPIN_MARGIN', 'LagHistogram', 'Pacer', 'WAIT_STRATEGIES']


def take_realtime_priority(pacer: Pacer, priority: int, wait_strategy: str) -> str:
    """
    Run the calling (the loop's) thread with SCHED_FIFO when permitted; return what happened.

    Not for an unpaced loop (``real_time_factor`` 0), which never waits: at SCHED_FIFO it would
    hold a core against every other process. A paced one at SCHED_FIFO spins at most
    :data:`FIFO_SPIN_MARGIN` before each deadline (:meth:`Pacer.use_realtime_priority`): the
    scheduler preempts a normal thread for it as soon as its sleep ends, and a longer spin at
    that priority would take a core from every other process. The line returned is for the log.
    """
    if not pacer.paced:
        return (f'realtime_priority {priority}: not taken at real_time_factor 0 (a loop that '
                f'never waits would hold a core at SCHED_FIFO)')
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as err:  # EPERM without CAP_SYS_NICE or rtprio limit
        return (f'realtime_priority {priority}: this system does not permit SCHED_FIFO for the '
                f'loop ({err}); running with the normal scheduler (allow it with an rtprio '
                f'limit in /etc/security/limits.conf or CAP_SYS_NICE)')
    pacer.use_realtime_priority()
    waits = ''
    if pacer.strategy != 'sleep':
        waits = (f'; wait_strategy {wait_strategy} spins only the last '
                 f'{pacer.spin_margin_ns / 1e3:g} us before each deadline at this priority')
    return f'the loop thread runs with SCHED_FIFO priority {priority}{waits}'
