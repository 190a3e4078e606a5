# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Calibration of the gap test on drawn controls: how often pure noise is called a gap.

Run ``python bench/gap_calibration.py [--seed N] [--cases N] [--engine NAME]``. Draws ``N``
controls of each kind of :mod:`cases` beside this script (white sensor noise only; coloured
noise with a wandering bias), records them as the gap benchmark does (two train, two holdout
recordings of the drawn tests) and runs ``ride7dof gap``'s energy test on them through the
public estimator (:class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis` with one cheap
candidate, whose ``gap_test_`` holds the energy ratio, ``z`` and the p-value of the test that
the residual follows the inputs). Nothing is hidden, so every energy-test gap is a false alarm:
the expected rate is :data:`~ride7dof_ros.diagnosis.selection.GAP_ALPHA` when the noise floor's
uncertainty is right, less when it is conservative. The inputs test is the third test for a gap
at the same level, and a condition an unexplained energy gap must pass as well, at
:data:`~ride7dof_ros.diagnosis.selection.ALPHA`. Prints per control its noise draw, ratio, the
noise estimate's relative error, ``z`` and the inputs test's p, then per kind the mean and
spread of ``z``, the alarms of each test, the gaps either claims (the structure test, which
needs the full candidate pool, is not run here) and the energy gaps that also follow the inputs
at ``ALPHA`` (what would be an ``unexplained`` verdict on a control).
"""

from __future__ import annotations

import argparse
import secrets
import statistics
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import scipy.stats

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cases as drawn  # noqa: E402 (beside this script, not a package)
import gap_benchmark as benchmark  # noqa: E402

from ride7dof_ros.diagnosis.selection import ALPHA, GAP_ALPHA, GapDiagnosis  # noqa: E402
from ride7dof_ros.io.recording import read_recording  # noqa: E402

#: The control kinds drawn.
KINDS = ('control:none', 'control:coloured')


def energy_test(engine: benchmark.Engine, case: drawn.Case) -> dict[str, float]:
    """Record a case; return its gap tests: ``ratio``, ``z``, ``noise_error``, ``inputs_p``."""
    with tempfile.TemporaryDirectory() as tmp:
        paths = benchmark.write_recordings(engine, case, Path(tmp))
        train = [read_recording(p) for p in paths['train']]
        holdout = [read_recording(p) for p in paths['holdout']]
    # One quick candidate: the energy test runs before any fit, its figures are in gap_test_.
    diag = GapDiagnosis(candidates=['sensor_delay'], n_jobs=1).fit(train, holdout)
    test = diag.gap_test_
    return {'ratio': float(test['ratio']), 'z': float(test['z_energy']),
            'noise_error': float(test['noise_error']), 'inputs_p': test['inputs_p']}


def main(argv: Sequence[str] | None = None) -> int:
    """Draw the controls, run the energy test on each and print the table and the rates."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seed', type=int, help='seed of the draw (default: a new one)')
    parser.add_argument('--cases', type=int, default=20, help='controls per kind (default 20)')
    parser.add_argument('--engine', choices=benchmark.ENGINES, default='testvehicle')
    args = parser.parse_args(argv)
    seed = args.seed if args.seed is not None else secrets.randbelow(2 ** 31)
    engine, line = benchmark.load_engine(args.engine)
    if engine is None:
        parser.error(line)
    critical = float(scipy.stats.norm.ppf(1.0 - GAP_ALPHA))
    print(f'seed {seed} (rerun: --seed {seed} --cases {args.cases} --engine {args.engine}); '
          f'{line}; a gap from z = {critical:.2f} (one-sided {GAP_ALPHA:.1%})', flush=True)
    print('| kind | # | filter (Hz) | level | walk | ratio | noise error | z | inputs p |')
    print('|---|---|---|---|---|---|---|---|---|')
    available = drawn.families()
    summary = {}
    for kind in KINDS:
        zs, ps = [], []
        for index in range(args.cases):
            case = drawn.draw_case(seed, index, kind, available)
            test = energy_test(engine, case)
            zs.append(test['z'])
            ps.append(test['inputs_p'])
            noise = case.noise
            print(f'| {kind[8:]} | {index} | {noise.get("cutoff", float("nan")):.1f} | '
                  f'{noise.get("level", float("nan")):.2f} | '
                  f'{noise.get("walk", float("nan")):.4f} | {test["ratio"]:.4f} | '
                  f'{test["noise_error"]:.2%} | {test["z"]:.2f} | {_p(test["inputs_p"])} |',
                  flush=True)
        summary[kind] = zs, ps
    print()
    for kind, (zs, ps) in summary.items():
        alarms = [z > critical for z in zs]
        follows = [p is not None and p <= ALPHA for p in ps]
        detects = [p is not None and p <= GAP_ALPHA for p in ps]
        both = sum(a and f for a, f in zip(alarms, follows))
        either = sum(a or d for a, d in zip(alarms, detects))
        spread = statistics.stdev(zs) if len(zs) > 1 else float('nan')
        print(f'{kind}: z mean {statistics.fmean(zs):.2f}, sd {spread:.2f}, max {max(zs):.2f}; '
              f'energy gaps {sum(alarms)}/{len(zs)} (expected at most '
              f'{GAP_ALPHA * len(zs):.1f}); inputs test p <= {GAP_ALPHA:.3g} {sum(detects)}/'
              f'{len(ps)} (expected {GAP_ALPHA * len(ps):.1f}), p <= {ALPHA:g} {sum(follows)}; '
              f'a gap by either {either}/{len(zs)} (expected at most '
              f'{2 * GAP_ALPHA * len(zs):.1f}); an energy gap that follows the inputs, an '
              f'unexplained verdict, {both}/{len(zs)}')
    return 0


def _p(value: float | None) -> str:
    return '-' if value is None else f'{value:.3f}'


if __name__ == '__main__':
    sys.exit(main())
