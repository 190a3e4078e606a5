# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof gap --train DIR... --holdout DIR... --out OUT``: diagnose the sim-to-real gap.

Parses the arguments, reads the recordings, runs the diagnosis
(:func:`~ride7dof_ros.diagnosis.pipeline.diagnose`: the nominal model replayed on each
recording's own inputs, every candidate effect fitted on the train recordings and scored on the
holdout ones, the residual localised) and writes its result as ``OUT/report.json`` and
``OUT/report.html`` (:mod:`~ride7dof_ros.diagnosis.report`), and the fitted model as
``OUT/model.yaml`` (:func:`fitted_model`, INTERFACE.md "Model file"). Progress goes to stderr, a
short verdict to stdout. An existing ``OUT/report.json`` or ``OUT/model.yaml`` is kept unless
``--force`` is given. ``--vehicle`` takes a vehicle YAML or a model file without effects.
Never imports rclpy.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import ride7dof_ros
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import DiagnosisError, ModelFileError
from ride7dof_ros.io.modelfile import (ModelFile, load_model, utc_now, vehicle_block,
                                       write_model)
from ride7dof_ros.io.recording import read_recording

#: The model file ``gap`` writes beside the report.
MODEL_FILE = 'model.yaml'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``gap``."""
    parser.add_argument('--train', nargs='+', required=True, type=Path, metavar='DIR',
                        help='recordings the candidate effects are fitted on')
    parser.add_argument('--holdout', nargs='+', required=True, type=Path, metavar='DIR',
                        help='recordings the fitted effects are scored on (never fitted)')
    parser.add_argument('--out', required=True, type=Path,
                        help='report directory (report.json, report.html, model.yaml)')
    parser.add_argument('--vehicle', type=Path,
                        help='nominal vehicle YAML or model file without effects (INTERFACE '
                             'default)')
    parser.add_argument('--candidates', nargs='+', metavar='NAME',
                        help='candidate effects to try (INTERFACE names, parameter:<name>; '
                             'comma-separated lists work too); all by default')
    parser.add_argument('--max-effects', type=int, default=3, metavar='N',
                        help='largest number of effects accepted together (default 3)')
    parser.add_argument('--force', action='store_true',
                        help='overwrite an existing report and model file')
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
                  progress: Callable[[str, float], None] | None = None,
                  n_jobs: int | None = None) -> dict[str, Any]:
    """
    Read the recordings, diagnose them and write the report; return the ``report.json`` content.

    ``n_jobs``: the diagnosis' worker processes (its default when None; 1 where the caller is
    the parallelism, a Dask task).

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
    if (Path(out) / MODEL_FILE).exists() and not force:
        raise DiagnosisError(f'{Path(out) / MODEL_FILE} exists; choose another --out or pass '
                             f'--force to overwrite it')
    traces = read_all(list(train_paths) + list(holdout_paths), _Stage(progress, 0.0, 0.05))
    result = diagnose(traces[:len(train_paths)], traces[len(train_paths):],
                      train_names=[str(p) for p in train_paths],
                      holdout_names=[str(p) for p in holdout_paths], params=params,
                      candidates=candidates, max_effects=max_effects,
                      progress=_Stage(progress, 0.05, 0.95), n_jobs=n_jobs)
    progress('writing the report', 0.95)
    report = write_report(out, result, force=force)
    write_model(Path(out) / MODEL_FILE, fitted_model(result), force=force)
    return report


def _normalisation(result: Any) -> str:
    """
    Return how the model's absolute values were fixed (INTERFACE.md "Model file").

    ``nominal_masses`` when the diagnosis reports a scale ambiguity (candidates ``scale:*``:
    only ratios are determined, the nominal masses fix the scale); otherwise ``known_force``
    when effects were fitted on recordings with actuator force commands (a known force fixed
    it), else ``none``.
    """
    if any(str(c).startswith('scale:') for a in result.ambiguities for c in a.candidates):
        return 'nominal_masses'
    fitted = [v for v in result.verdict if v != 'unexplained']
    forces = any(np.any(np.nan_to_num(np.asarray(r.measured.forces, dtype=float)) != 0.0)
                 for r in result.recordings)
    return 'known_force' if fitted and forces else 'none'


def fitted_model(result: Any) -> ModelFile:
    """
    Return the model a diagnosis fitted, as a model file (``OUT/model.yaml``).

    Parameters
    ----------
    result : DiagnosisResult
        The result of :func:`~ride7dof_ros.diagnosis.pipeline.diagnose`.

    Returns
    -------
    ModelFile
        The vehicle: the nominal one, or the calibrated one when the calibration was kept, with
        every fitted ``parameter:<name>`` (its absolute value) and a ``payload`` folded in. The
        effects: every other accepted effect with its ``effect_params`` (a ``scale`` ratio left
        out), in the order of the verdict, then those of the model the verdict leaves out (an
        effect accepted as one of an ambiguity: the held-out errors are the model's with it);
        the actuator gain (the calibrated one times the
        fitted one) is the ``actuator_gain`` effect when it is not 1. A tire damping the kept
        calibration identified as the vehicle's ``ct`` is in the vehicle, not an effect.
        ``provenance``: creation time, version, the nominal values of the parameters that
        changed, verdict, train names and the held-out NRMSE before and after per recording.

    Raises
    ------
    ModelFileError
        For a fitted value the model file refuses (one line naming it).
    """
    from ride7dof_ros.diagnosis.candidates import apply_payload

    calibration = result.calibration
    calibrated = calibration is not None and bool(calibration.warranted)
    vehicle = calibration.vehicle if calibrated else result.vehicle
    gain = float(calibration.actuator_gain) if calibrated else 1.0
    effects: list[tuple[str, dict[str, Any]]] = []
    gain_at = None
    # The verdict's names, then the effects the model holds beyond it (one of an ambiguity).
    fitted_of = getattr(result, 'fitted_params', {})
    for name in dict.fromkeys(list(result.verdict) + list(fitted_of)):
        if name == 'unexplained':
            continue
        fitted = dict(fitted_of.get(name) or result.effect_params.get(name) or {})
        if name.startswith('parameter:'):
            field = name.split(':', 1)[1]
            value = fitted.get(field)
            if value is None:
                raise ModelFileError(f'effect_params[{name!r}].{field} is not given: no '
                                     f'absolute value for the model file')
            vehicle = vehicle.with_changes(**{field: float(value)})
        elif name == 'payload':
            vehicle = apply_payload(vehicle, fitted['mass'], fitted['x'], fitted['radius_x'],
                                    fitted['radius_y'])
        elif name == 'actuator_gain':
            # The total gain: effect_params already holds the calibrated one times the fitted.
            gain, gain_at = float(fitted['gain']), len(effects)
        elif name == 'tire_damping' and calibrated and 'series_stiffness' not in fitted:
            continue  # the calibration's tire damping is the vehicle's ct, already in vehicle
        else:
            effects.append((name, {k: v for k, v in fitted.items() if k != 'scale'}))
    if gain != 1.0:
        effects.insert(len(effects) if gain_at is None else gain_at,
                       ('actuator_gain', {'gain': gain}))
    nominal, final = vehicle_block(result.vehicle), vehicle_block(vehicle)
    holdout = result.role('holdout')
    provenance = {
        'created': utc_now(), 'version': ride7dof_ros.__version__,
        'nominal': {k: v for k, v in nominal.items() if final.get(k) != v},
        'verdict': list(result.verdict),
        'train': [r.name for r in result.role('train')],
        'holdout': {'names': [r.name for r in holdout],
                    'before': [float(r.before) for r in holdout],
                    'after': [float(r.after) for r in holdout]},
    }
    if calibration is not None:
        provenance['calibration'] = 'kept' if calibrated else 'not kept'
    return ModelFile(vehicle=vehicle, effects=tuple(effects),
                     normalisation=_normalisation(result), provenance=provenance)


def read_vehicle(path: Path) -> VehicleParams:
    """
    Return the vehicle of ``--vehicle``: a vehicle YAML or a model file without effects.

    Raises
    ------
    ModelFileError
        For a bad file, or a model file with effects (the diagnosis starts from a vehicle).
    """
    model = load_model(path)
    if model.effects:
        raise ModelFileError(f'--vehicle {path}: the model file has effects '
                             f'({", ".join(model.effect_names)}); the diagnosis starts from '
                             f'the linear model only for now: give a vehicle file')
    return model.vehicle


def verdict_lines(report: dict[str, Any], out: Path) -> list[str]:
    """Return the short verdict printed at the end (3 to 6 lines)."""
    import json

    lines = [f'verdict: {json.dumps(report["verdict"])}']
    lines += [line for line in report['summary'] if not line.startswith('Verdict')][:4]
    lines.append(f'report: {out / "report.html"} (data: {out / "report.json"}, model: '
                 f'{out / MODEL_FILE})')
    return lines


def run(args: argparse.Namespace) -> int:
    """Diagnose, write the report and print the verdict."""
    params = read_vehicle(args.vehicle) if args.vehicle else VehicleParams()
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
