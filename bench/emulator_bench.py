# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Benchmark of the test-vehicle emulator: seconds per emulation, and how visible each effect is.

Run ``python bench/emulator_bench.py``. Prints (1) the wall time of one emulation per scenario,
without effects and with every dynamic and sensor effect at once (numba compile excluded), and
(2) for every effect at its default parameters and every scenario, the effect's size against
the sensor noise: the largest over the channels of ``rms(with - without) / noise std``, both
noise-free. A value well below 1 means the scenario can hardly reveal the effect.
"""

from __future__ import annotations

import time

import numpy as np

from ride7dof_ros.core.scenario import BUILTIN, load_scenario, scenario_from_mapping
from ride7dof_ros.core.sensors import CHANNELS
from ride7dof_ros.emulator import (
    DEFAULT_NOISE,
    EFFECTS,
    LEDGE_DROP,
    emulate,
)

EXTRA = ('parameter:iyy:scale=1.2', 'parameter:mass:scale=1.1', 'parameter:kt:scale=0.8',
         'parameter:cs:scale=0.8', 'parameter:l_f=1.2')


def _scenarios():
    out = {name: load_scenario(name) for name in BUILTIN}
    out['ledge_drop'] = scenario_from_mapping(LEDGE_DROP)
    return out


def _size(with_effect, without):
    noise = np.array([DEFAULT_NOISE.gyro_std if name.startswith('imu_w')
                      else DEFAULT_NOISE.accel_std for name in CHANNELS])
    diff = with_effect.matrix() - without.matrix()
    return float(np.max(np.sqrt(np.mean(diff ** 2, axis=0)) / noise))


def main() -> None:
    """Print the timing and visibility tables."""
    scenarios = _scenarios()
    emulate(scenarios['paper_pitch_test'], list(EFFECTS)[:3], noise=None)  # compile
    dynamic = [name for name in EFFECTS if not name.startswith(('imu', 'sensor', 'unlisted'))]
    everything = dynamic + ['imu_offset', 'sensor_lowpass', 'sensor_delay']
    print('| scenario | length (s) | no effect (s) | all effects (s) |')
    print('|---|---|---|---|')
    for name, scenario in scenarios.items():
        times = []
        for effects in ((), everything):
            start = time.perf_counter()
            emulate(scenario, effects)
            times.append(time.perf_counter() - start)
        print(f'| {name} | {scenario.duration:.0f} | {times[0]:.3f} | {times[1]:.3f} |')
    print()
    names = list(EFFECTS) + list(EXTRA)
    print('| effect | ' + ' | '.join(scenarios) + ' |')
    print('|---' * (len(scenarios) + 1) + '|')
    base = {name: emulate(scenario, noise=None) for name, scenario in scenarios.items()}
    for effect in names:
        row = [f'{_size(emulate(scenario, [effect], noise=None), base[name]):.2f}'
               for name, scenario in scenarios.items()]
        print(f'| {effect} | ' + ' | '.join(row) + ' |')


if __name__ == '__main__':
    main()
