# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The arithmetic of the node's ``/diagnostics`` reports, without ROS.

:func:`report` turns the pacer's statistics, the input channels' counters, the recorder's state
and the model's health into three statuses (``timing``, ``inputs``, ``model``), each a name, a
level (:data:`OK`, :data:`WARN`, :data:`ERROR`, the values of ``diagnostic_msgs``), a message
and its key-value pairs; what changed since the previous report (late and skipped steps,
rejected and dropped inputs, divergences) is counted against :class:`DiagnosticsState`. The node
turns them into a ``diagnostic_msgs/msg/DiagnosticArray``.
"""

from __future__ import annotations

import dataclasses
import os

from ride7dof_ros.core.limits import checked
from ride7dof_ros.ros.config import SimConfig
from ride7dof_ros.ros.pacing import Pacer

#: Levels of ``diagnostic_msgs/msg/DiagnosticStatus``.
OK, WARN, ERROR = 0, 1, 2


@dataclasses.dataclass(eq=False)
class DiagnosticsState:
    """Counters at the previous report; ``t0`` the loop's start (monotonic ns)."""

    t0: int
    times: object
    k: int = 0
    late: int = 0
    skipped: int = 0
    rejected: int = 0
    dropped: int = 0
    divergences: int = 0


@dataclasses.dataclass(frozen=True)
class Health:
    """
    What the report says besides the timing.

    ``channels`` are the node's input channels (:class:`~ride7dof_ros.ros.inputs.InputChannel`),
    ``input_ns`` the wall time (ns) the loop spent taking inputs, ``actuator_state`` the force
    channel's state, ``recorder`` ``off``, ``running`` or ``exited with code N``,
    ``divergences`` and ``last_problem`` the model's, ``limits`` its physical range.
    """

    channels: tuple
    input_ns: int
    actuator_state: str
    recorder: str
    divergences: int
    last_problem: str
    limits: tuple[float, ...]


def _timing(cfg: SimConfig, diag: DiagnosticsState, pacer: Pacer, k: int, now: int) -> dict:
    """Return the timing values of a report and reset the pacer's window."""
    times = os.times()
    lag = [(h.percentile(50.0), h.percentile(99.0), h.max_ns / 1e3)
           for h in (pacer.window, pacer.wake_window, pacer.total, pacer.wake_total)]
    wall, rate = pacer.reset_window()
    cpu = (times.user + times.system) - (diag.times.user + diag.times.system)
    sim_window = (k - diag.k) / cfg.rate_hz
    diag.k, diag.times = k, times
    elapsed = (now - pacer.t0) * 1e-9
    sim_time = k / cfg.rate_hz
    drift = sim_time - elapsed * cfg.real_time_factor if pacer.paced else 0.0
    timing = {
        'rate_hz': cfg.rate_hz, 'achieved_rate_hz': rate,
        'real_time_factor': cfg.real_time_factor,
        'achieved_real_time_factor': sim_window / wall if wall > 0 else 0.0,
        'wait_strategy': cfg.wait_strategy, 'steps': pacer.steps,
        'published_steps': pacer.published, 'late_steps': pacer.late,
        'skipped_steps': pacer.skipped, 'sim_time_s': sim_time, 'wall_time_s': elapsed,
        'drift_ms': drift * 1e3,
    }
    for (p50, p99, most), name in zip(lag, ('lag_{}_us', 'wake_lag_{}_us', 'lag_{}_total_us',
                                            'wake_lag_{}_total_us')):
        timing.update({name.format('p50'): p50, name.format('p99'): p99,
                       name.format('max'): most})
    timing['cpu_percent'] = 100.0 * cpu / wall if wall > 0 else 0.0
    timing['calm_waits'] = pacer.calm_waits
    return timing


def report(cfg: SimConfig, diag: DiagnosticsState, pacer: Pacer, k: int, external_road: bool,
           health: Health, now: int) -> list[tuple[str, int, str, dict]]:
    """
    Return the ``timing``, ``inputs`` and ``model`` statuses of a report at step ``k``.

    ``now`` is the monotonic time (ns). ``diag`` is updated to this report's counters.
    """
    timing = _timing(cfg, diag, pacer, k, now)
    new_late = pacer.late - diag.late
    new_skipped = pacer.skipped - diag.skipped
    diag.late, diag.skipped = pacer.late, pacer.skipped
    level = WARN if new_late or new_skipped else OK
    msg_timing = 'on time' if level == OK else \
        f'{new_late} late and {new_skipped} skipped steps since the last report'
    inputs: dict[str, object] = {'road_source': 'external' if external_road else 'scenario',
                                 'actuator_state': health.actuator_state}
    rejected = dropped = 0
    for channel in health.channels:
        for key, count in channel.counts().items():
            if key == 'dropped':
                dropped += count
            elif key not in ('accepted', 'timeouts'):
                rejected += count
            inputs[f'{channel.topic}.{key}'] = count
    inputs['dropped'] = dropped
    inputs['input_time_s'] = health.input_ns * 1e-9
    new_rejected = rejected - diag.rejected
    new_dropped = dropped - diag.dropped
    diag.rejected, diag.dropped = rejected, dropped
    inputs['recorder'] = health.recorder
    new_div = health.divergences - diag.divergences
    diag.divergences = health.divergences
    model = {'divergences': health.divergences, 'last_problem': health.last_problem,
             'on_divergence': cfg.on_divergence,
             'limits': ', '.join(f'{name} {limit:.3g}' for name, limit
                                 in zip(checked(cfg.vehicle.layout), health.limits))}
    return [
        ('timing', level, msg_timing, timing),
        ('inputs', WARN if new_rejected or new_dropped or health.recorder.startswith('exited')
         else OK, f'{new_rejected} inputs rejected and {new_dropped} dropped since the last '
         f'report', inputs),
        ('model', ERROR if new_div else OK,
         f'{new_div} divergences since the last report' if new_div else 'healthy', model),
    ]
