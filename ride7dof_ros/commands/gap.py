# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof gap --train DIR... --holdout DIR... --out OUT``: diagnose the sim-to-real gap.

Parses the arguments, reads the recordings, runs the diagnosis
(:func:`~ride7dof_ros.diagnosis.pipeline.diagnose`: the nominal model replayed on each
recording's own inputs, every candidate effect fitted on the train recordings and scored on the
holdout ones, the residual localised) and writes its result as ``OUT/report.json`` and
``OUT/report.html`` (:mod:`~ride7dof_ros.diagnosis.report`). Progress goes to stderr, a short
verdict to stdout. An existing ``OUT/report.json`` is kept unless ``--force`` is given.
Never imports rclpy.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import DiagnosisError
from ride7dof_ros.io.recording import read_recording


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``gap``."""
    parser.add_argument('--train', nargs='+', required=True, type=Path, metavar='DIR',
                        help='recordings the candidate effects are fitted on')
    parser.add_argument('--holdout', nargs='+', required=True, type=Path, metavar='DIR',
                        help='recordings the fitted effects are scored on (never fitted)')
    parser.add_argument('--out', required=True, type=Path,
                        help='report directory (report.json, report.html)')
    parser.add_argument('--vehicle', type=Path, help='nominal vehicle YAML (INTERFACE default)')
    parser.add_argument('--candidates', nargs='+', metavar='NAME',
                        help='candidate effects to try (INTERFACE names, parameter:<name>; '
                             'comma-separated lists work too); all by default')
    parser.add_argument('--max-effects', type=int, default=3, metavar='N',
                        help='largest number of effects accepted together (default 3)')
    parser.add_argument('--force', action='store_true', help='overwrite an existing report')
    parser.add_argument('--quiet', action='store_true', help='no progress display')


class Progress:
    """
    A tqdm progress bar on stderr, driven by the diagnosis's ``progress(message, fraction)``.

    ``fraction`` (0-1) sets the bar, ``message`` its description. The bar shows only when
    stderr is a terminal; ``quiet`` makes every call a no-op.
    """

    def __init__(self, quiet: bool = False) -> None:
        """Create the display; the bar appears at the first call."""
        self.quiet = quiet
        self._bar = None

    def __call__(self, message: str, fraction: float) -> None:
        """Show that ``fraction`` of the work is done, now doing ``message``."""
        if self.quiet:
            return
        if self._bar is None:
            from tqdm import tqdm

            # disable=None: a bar only on a terminal, so logs and pipes get clean lines.
            self._bar = tqdm(total=100, file=sys.stderr, leave=False, dynamic_ncols=True,
                             disable=None,
                             mininterval=0.2, bar_format='{desc:40.40} {percentage:3.0f}%|'
                                                         '{bar}| {elapsed}')
        self._bar.set_description_str(str(message), refresh=False)
        self._bar.n = int(round(100 * min(max(fraction, 0.0), 1.0)))
        self._bar.refresh()

    def close(self) -> None:
        """Remove the bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class _Stage:
    """Map the progress of one stage of the command onto a slice of the whole bar."""

    def __init__(self, progress: Callable[[str, float], None], start: float, end: float,
                 prefix: str = '') -> None:
        """Forward ``fraction`` 0-1 as ``start`` to ``end`` of ``progress``."""
        self.progress, self.start, self.end, self.prefix = progress, start, end, prefix

    def __call__(self, message: str, fraction: float) -> None:
        self.progress(self.prefix + message, self.start + (self.end - self.start) * fraction)


def read_all(paths: Sequence[Path], progress: Callable[[str, float], None]) -> list[Trace]:
    """Read recordings with progress; a bad one raises a one-line :class:`RecordingError`."""
    traces = []
    for i, path in enumerate(paths):
        progress(f'reading {path.name}', i / len(paths))
        traces.append(read_recording(path))
    return traces


def parse_candidates(values: Sequence[str] | None) -> list[str] | None:
    """Return candidate names from space- or comma-separated arguments (None for all)."""
    if not values:
        return None
    names = [name.strip() for value in values for name in value.split(',') if name.strip()]
    if not names:
        raise DiagnosisError('--candidates needs at least one effect name')
    return names


def run_diagnosis(train_paths: Sequence[Path], holdout_paths: Sequence[Path], out: Path, *,
                  params: VehicleParams | None = None, candidates: Sequence[str] | None = None,
                  max_effects: int = 3, force: bool = False,
                  progress: Callable[[str, float], None] | None = None) -> dict[str, Any]:
    """
    Read the recordings, diagnose them and write the report; return the ``report.json`` content.

    Raises
    ------
    DiagnosisError, RecordingError
        Before any work for a bad ``max_effects`` or an existing report (without ``force``);
        for an unreadable recording.
    """
    from ride7dof_ros.diagnosis.pipeline import diagnose
    from ride7dof_ros.diagnosis.report import check_output, write_report

    progress = progress if progress is not None else Progress(quiet=True)
    if isinstance(max_effects, bool) or not isinstance(max_effects, int) or max_effects < 1:
        raise DiagnosisError(f'--max-effects must be a positive integer, got {max_effects!r}')
    check_output(out, force)
    traces = read_all(list(train_paths) + list(holdout_paths), _Stage(progress, 0.0, 0.05))
    result = diagnose(traces[:len(train_paths)], traces[len(train_paths):],
                      train_names=[str(p) for p in train_paths],
                      holdout_names=[str(p) for p in holdout_paths], params=params,
                      candidates=candidates, max_effects=max_effects,
                      progress=_Stage(progress, 0.05, 0.95))
    progress('writing the report', 0.95)
    return write_report(out, result, force=force)


def verdict_lines(report: dict[str, Any], out: Path) -> list[str]:
    """Return the short verdict printed at the end (3 to 6 lines)."""
    import json

    lines = [f'verdict: {json.dumps(report["verdict"])}']
    lines += [line for line in report['summary'] if not line.startswith('Verdict')][:4]
    lines.append(f'report: {out / "report.html"} (data: {out / "report.json"})')
    return lines


def run(args: argparse.Namespace) -> int:
    """Diagnose, write the report and print the verdict."""
    params = VehicleParams.from_yaml(args.vehicle) if args.vehicle else VehicleParams()
    progress = Progress(quiet=args.quiet)
    try:
        report = run_diagnosis(args.train, args.holdout, args.out, params=params,
                               candidates=parse_candidates(args.candidates),
                               max_effects=args.max_effects, force=args.force,
                               progress=progress)
    finally:
        progress.close()
    print('\n'.join(verdict_lines(report, args.out)))
    return 0
