# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Tests of the absolute-deadline pacer with a fake clock (no real waiting, no timing flakes)."""

from __future__ import annotations

import numpy as np
import pytest

from ride7dof_ros.errors import ParameterError
from ride7dof_ros.ros.pacing import CALM_SECONDS, FIFO_SPIN_MARGIN, LagHistogram, Pacer


class FakeTime:
    """A clock that moves only when slept on, spun on, or told to (``work``)."""

    def __init__(self, start: int = 1_000_000_000, tick: int = 100) -> None:
        self.now = start
        self.tick = tick  # ns per clock read, so spinning terminates
        self.sleeps: list[float] = []

    def clock(self) -> int:
        self.now += self.tick
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += int(seconds * 1e9)

    def work(self, seconds: float) -> None:
        self.now += int(seconds * 1e9)


def make(strategy='sleep', rate=1000.0, rtf=1.0, **kw):
    fake = FakeTime()
    pacer = Pacer(rate, rtf, strategy, clock=fake.clock, sleep=fake.sleep, **kw)
    return fake, pacer


@pytest.mark.parametrize('strategy', ['sleep', 'hybrid', 'spin'])
def test_deadlines_are_absolute_whatever_the_work(strategy):
    fake, pacer = make(strategy)
    t0 = pacer.start()
    rng = np.random.default_rng(3)
    starts = []
    for k in range(200):
        assert not pacer.skip(k)
        pacer.wait(k)
        starts.append(fake.now)
        fake.work(rng.uniform(0, 0.0009))  # less than a period
        pacer.done(k)
    starts = np.array(starts)
    expected = t0 + np.arange(200) * 1_000_000
    # Every step starts at its own deadline (plus at most a few clock ticks), never earlier:
    # the schedule does not accumulate the work's time.
    assert np.all(starts >= expected)
    assert np.max(starts - expected) < 10_000
    assert pacer.late == 0 and pacer.skipped == 0 and pacer.published == 200
    # The wake-up lags are those starts; the publication lags include the work.
    assert pacer.wake_total.n == 200 and pacer.wake_total.max_ns == np.max(starts - expected)
    assert pacer.total.max_ns > 0.5e6


def test_late_steps_catch_up_without_waiting_and_are_counted():
    fake, pacer = make('sleep')
    pacer.start()
    for k in range(10):
        pacer.wait(k)
        if k == 3:
            fake.work(0.0045)  # step 3 overruns by 3.5 periods
        pacer.done(k)
    # Step 3 is published 4.5 ms after its deadline; steps 4 to 7 run at once, 3.5, 2.5, 1.5
    # and 0.5 ms behind theirs: 3 to 6 are more than a period late; from 8 on it waits again.
    assert pacer.late == 4
    assert pacer.skipped == 0
    assert pacer.behind(10) < 0  # step 10 is in the future: on schedule again


def test_far_behind_steps_are_skipped_then_the_schedule_resumes():
    fake, pacer = make('sleep', max_lag=0.01)
    pacer.start()
    published = []
    for k in range(100):
        if not pacer.skip(k):
            pacer.wait(k)
            published.append(k)
            pacer.done(k)
        if k == 5:
            fake.work(0.05)  # the process stalls for 50 periods
    assert pacer.skipped > 30
    assert pacer.steps == 100
    assert pacer.published + pacer.skipped == 100
    assert published[-1] == 99 and pacer.behind(100) < 0


def test_real_time_factor_scales_the_period_and_zero_means_no_waiting():
    fake, pacer = make('sleep', rtf=2.0)
    t0 = pacer.start()
    assert pacer.deadline(1000) - t0 == 500_000_000
    fake, pacer = make('sleep', rtf=0.0)
    pacer.start()
    for k in range(50):
        assert not pacer.skip(k)
        pacer.wait(k)
        pacer.done(k)
    assert fake.sleeps == [] and pacer.late == 0


def test_hybrid_sleeps_until_the_margin_then_spins():
    fake, pacer = make('hybrid', spin_margin=0.0007)
    pacer.start()
    pacer.wait(0)
    pacer.done(0)
    before = fake.now
    pacer.wait(1)
    assert len(fake.sleeps) == 1
    # It slept to 0.7 ms before the deadline and spun the rest.
    assert fake.sleeps[0] == pytest.approx(0.001 - 0.0007 - (before - pacer.deadline(0)) * 1e-9,
                                           abs=2e-6)
    assert fake.now >= pacer.deadline(1)


def test_hybrid_only_sleeps_for_a_while_once_it_is_held_back():
    fake = FakeTime(tick=20_000)  # 20 us per clock read: spinning takes few reads
    pacer = Pacer(1000.0, 1.0, 'hybrid', 0.0007, clock=fake.clock, sleep=fake.sleep)
    pacer.start()
    for k in range(int(2 * CALM_SECONDS * 1000) + 200):
        pacer.wait(k)
        if k == 5:
            fake.work(0.003)  # a hiccup: steps 5 to 7 are late, hybrid goes on spinning
        if k == 9:
            assert pacer.calm_waits == 0
        if k == 10:
            fake.work(0.102)  # held back by another process: steps 10 to 111 are late
        pacer.done(k)
    assert pacer.late >= 3 + 102  # catching up costs clock reads too
    # From the 100th late step of the second on, each wait sleeps right to the deadline: one
    # sleep and no spinning, for CALM_SECONDS after the last late step; then it spins again.
    calm = int(CALM_SECONDS * 1000)
    assert pacer.calm_waits == pytest.approx(calm - 1, abs=2)
    sleeps_to_deadline = [s for s in fake.sleeps if s > 0.0009]
    assert len(sleeps_to_deadline) == pytest.approx(calm - 1, abs=2)
    assert sum(1 for s in fake.sleeps if 0.0002 < s < 0.00035) > calm - 20  # hybrid again


def test_spin_never_sleeps():
    fake, pacer = make('spin')
    pacer.start()
    for k in range(5):
        pacer.wait(k)
        pacer.done(k)
    assert fake.sleeps == []
    assert fake.now >= pacer.deadline(4)


@pytest.mark.parametrize('strategy', ['hybrid', 'spin'])
def test_at_a_realtime_priority_the_loop_spins_only_the_fifo_margin(strategy):
    fake, pacer = make(strategy, spin_margin=0.0007)
    pacer.use_realtime_priority()
    pacer.start()
    for k in range(20):
        pacer.wait(k)
        pacer.done(k)
    # Every wait after the first slept to FIFO_SPIN_MARGIN before its deadline, then spun.
    assert len(fake.sleeps) == 19
    assert all(0.001 - FIFO_SPIN_MARGIN - 5e-6 < s < 0.001 - FIFO_SPIN_MARGIN for s in
               fake.sleeps)
    assert fake.now >= pacer.deadline(19) and pacer.late == 0


def test_at_a_realtime_priority_sleep_stays_and_a_shorter_margin_is_kept():
    fake, pacer = make('sleep')
    pacer.use_realtime_priority()
    assert pacer.strategy == 'sleep'
    fake, pacer = make('hybrid', spin_margin=0.00002)
    pacer.use_realtime_priority()
    assert pacer.spin_margin_ns == 20_000


def test_window_rate_counts_published_steps():
    fake, pacer = make('sleep', rate=500.0)
    pacer.start()
    for k in range(1000):
        pacer.wait(k)
        pacer.done(k)
    fake.work(0.002 - 100e-9 * 3)
    wall, rate = pacer.reset_window()
    assert wall == pytest.approx(2.0, rel=1e-3)
    assert rate == pytest.approx(500.0, rel=1e-3)
    assert pacer.window.n == 0 and pacer.total.n == 1000


def test_histogram_percentiles_match_numpy_to_the_bin():
    rng = np.random.default_rng(0)
    lags_ns = rng.exponential(40_000, 5000).astype(int)
    hist = LagHistogram()
    for lag in lags_ns:
        hist.add(int(lag))
    for q in (50, 90, 99, 100):
        reference = np.percentile(lags_ns / 1000.0, q, method='inverted_cdf')
        assert abs(hist.percentile(q) - reference) <= 1.0
    assert hist.max_ns == lags_ns.max()
    hist.reset()
    assert hist.percentile(99) == 0.0 and hist.n == 0


def test_bad_arguments_are_refused():
    with pytest.raises(ParameterError, match='wait strategy'):
        Pacer(1000.0, 1.0, 'busy')
    with pytest.raises(ParameterError, match='positive rate'):
        Pacer(0.0)
