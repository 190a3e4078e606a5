"""
Calibration of the gap test on drawn controls: how often pure noise is called a gap.

Run ``python bench/gap_calibration.py [--seed N] [--cases N] [--engine NAME]``. Draws ``N``
controls of each kind of :mod:`cases` beside this script (white sensor noise only; coloured
noise with a wandering bias), records them as the gap benchmark does (two train, two holdout
recordings of the drawn tests) and runs ``ride7dof gap``'s energy test on them through the
public estimator (:class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis` with one cheap
candidate, whose ``gap_test_`` holds the energy ratio and ``z``). Nothing is hidden, so every
energy-test gap is a false alarm: the expected rate is
:data:`~ride7dof_ros.diagnosis.selection.GAP_ALPHA` when the noise floor's uncertainty is
right, less when it is conservative. Prints per control its noise draw, ratio, the noise
estimate's relative error and ``z``, then per kind the mean and spread of ``z`` and the alarms.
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

from ride7dof_ros.diagnosis.selection import GAP_ALPHA, GapDiagnosis  # noqa: E402
from ride7dof_ros.io.recording import read_recording  # noqa: E402

#: The control kinds drawn.
KINDS = ('control:none', 'control:coloured')


def energy_test(engine: benchmark.Engine, case: drawn.Case) -> dict[str, float]:
    """Record a case and return its energy test: ``ratio``, ``z``, ``noise_error``."""
    with tempfile.TemporaryDirectory() as tmp:
        paths = benchmark.write_recordings(engine, case, Path(tmp))
        train = [read_recording(p) for p in paths['train']]
        holdout = [read_recording(p) for p in paths['holdout']]
    # One quick candidate: the energy test runs before any fit, its figures are in gap_test_.
    diag = GapDiagnosis(candidates=['sensor_delay'], n_jobs=1).fit(train, holdout)
    test = diag.gap_test_
    return {'ratio': float(test['ratio']), 'z': float(test['z_energy']),
            'noise_error': float(test['noise_error'])}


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
    print('| kind | # | filter (Hz) | level | walk | ratio | noise error | z |')
    print('|---|---|---|---|---|---|---|---|')
    available = drawn.families()
    summary = {}
    for kind in KINDS:
        zs = []
        for index in range(args.cases):
            case = drawn.draw_case(seed, index, kind, available)
            test = energy_test(engine, case)
            zs.append(test['z'])
            noise = case.noise
            print(f'| {kind[8:]} | {index} | {noise.get("cutoff", float("nan")):.1f} | '
                  f'{noise.get("level", float("nan")):.2f} | '
                  f'{noise.get("walk", float("nan")):.4f} | {test["ratio"]:.4f} | '
                  f'{test["noise_error"]:.2%} | {test["z"]:.2f} |', flush=True)
        summary[kind] = zs
    print()
    for kind, zs in summary.items():
        alarms = sum(z > critical for z in zs)
        spread = statistics.stdev(zs) if len(zs) > 1 else float('nan')
        print(f'{kind}: z mean {statistics.fmean(zs):.2f}, sd {spread:.2f}, max {max(zs):.2f}; '
              f'false gaps {alarms}/{len(zs)} (expected at most {GAP_ALPHA * len(zs):.1f})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
