# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof validate --model model.yaml REC...``: score a model on recordings it was not fit on.

The model file's vehicle with its effects
(:meth:`~ride7dof_ros.io.modelfile.ModelFile.plant_config`, the model of
:mod:`ride7dof_ros.core.plant`) is replayed on each recording's own inputs by the diagnosis
plant (:func:`ride7dof_ros.diagnosis.plant.predict`, the model the diagnosis fits) and compared
with the measured channels by the diagnosis's NRMSE (:func:`ride7dof_ros.diagnosis.metrics.nrmse`:
bias-free residual over the channel's dynamic RMS, the mean over the active channels). The
noise floor of a recording is the NRMSE an exact model would leave, each channel's sensor
noise over its scale (:func:`~ride7dof_ros.diagnosis.metrics.trace_noise`); a recording is
*within the noise* when its NRMSE is at most ``--factor`` (1.5) times that floor. The replay
is offline, so every effect runs, the tire enveloping too (``--linear-only`` drops the effects
but the actuator gain, with a warning). One line per recording on stdout (and, beyond the
noise, where the residual lies), the channels with ``--channels``, and the whole result as
JSON with ``--json``. Never imports rclpy.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ModelFileError, RecordingError
from ride7dof_ros.io.modelfile import ModelFile, file_sha256, load_model
from ride7dof_ros.io.recording import read_recording

#: Effects ``--linear-only`` keeps: the actuator gain (the linear model's own input).
RUNNABLE = ('actuator_gain',)
#: Default factor on the noise floor under which a model is within the noise (issue 23).
FACTOR = 1.5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``validate``."""
    parser.add_argument('recordings', nargs='+', type=Path, metavar='REC',
                        help='recordings to score the model on')
    parser.add_argument('--model', required=True, type=Path,
                        help='model file (model.yaml of ride7dof gap) or vehicle YAML')
    parser.add_argument('--linear-only', action='store_true',
                        help="score the model's vehicle block (and actuator gain) without its "
                             'other effects')
    parser.add_argument('--factor', type=float, default=FACTOR,
                        help=f'within the noise: NRMSE <= factor x noise floor (default '
                             f'{FACTOR:g})')
    parser.add_argument('--channels', action='store_true', help='print every channel too')
    parser.add_argument('--json', type=Path, metavar='FILE', help='write the result as JSON')


def runnable_model(model: ModelFile, path: Path, linear_only: bool) -> tuple[str, ...]:
    """Return the effects ``validate`` drops: none, or with ``linear_only`` all but the gain."""
    if not linear_only:
        return ()
    return tuple(n for n in model.effect_names if n not in RUNNABLE)


def score(model: ModelFile, trace: Any, factor: float = FACTOR) -> dict[str, Any]:
    """
    Return the NRMSE of ``model`` on one recording, per channel, against its noise floor.

    The model with its effects replayed on the recording's inputs
    (:func:`~ride7dof_ros.diagnosis.plant.predict`), scored by :func:`score_prediction`.

    Raises
    ------
    ModelFileError
        For a model of another layout than the recording's.
    """
    from ride7dof_ros.diagnosis.plant import predict

    if trace.layout != model.vehicle.layout:
        raise ModelFileError(f'vehicle.layout: the model is a {model.vehicle.layout} vehicle, '
                             f'the recording {trace.meta.get("source", "")} a {trace.layout} '
                             f'one')
    return score_prediction(trace, predict(trace, model.plant_config()), model.vehicle, factor)


def score_prediction(trace: Any, predicted: Any, vehicle: VehicleParams,
                     factor: float = FACTOR) -> dict[str, Any]:
    """
    Return the NRMSE of a prediction of a recording, per channel, against its noise floor.

    ``predicted`` is a noise-free trace of the same samples (a replay, or ``ride7dof simulate
    --no-noise`` of the recording's scenario).

    Returns
    -------
    dict
        ``nrmse`` (overall), ``floor`` (the overall NRMSE of the noise alone), ``ratio``,
        ``within`` (``nrmse <= factor * floor``), ``channels``: per channel ``{nrmse,
        floor, active}``, and ``localization``: where the residual lies
        (:func:`~ride7dof_ros.diagnosis.localization.localize`: ``summary``, ``beyond_noise``
        and the energy shares of ``channels``, ``bands`` and ``windows``).
    """
    from ride7dof_ros.diagnosis import metrics
    from ride7dof_ros.diagnosis.localization import localize

    overall, per = metrics.nrmse(trace, predicted)
    names = tuple(per)
    noise = metrics.trace_noise(trace, names)
    scale = metrics.scale_from(trace.matrix(names), noise, names)
    active = metrics.shared_active(trace, names, (), noise)
    floor_per = noise / scale
    floor = float(np.mean(floor_per[active]))
    ratio = overall / floor if floor > 0.0 else float('inf')
    where = localize([trace], [predicted], vehicle)
    return {'nrmse': float(overall), 'floor': floor, 'ratio': float(ratio),
            'within': bool(overall <= factor * floor),
            'channels': {n: {'nrmse': float(per[n]), 'floor': float(floor_per[i]),
                             'active': bool(active[i])} for i, n in enumerate(names)},
            'localization': {'summary': where.summary, 'beyond_noise': bool(where.beyond_noise),
                             'channels': {k: float(v) for k, v in where.channels.items()},
                             'bands': {k: float(v) for k, v in where.bands.items()},
                             'windows': {k: float(v) for k, v in where.windows.items()}}}


def run(args: argparse.Namespace) -> int:
    """Score the model on each recording and print one line per recording."""
    if not np.isfinite(args.factor) or args.factor <= 0.0:
        raise ModelFileError(f'--factor must be a positive number, got {args.factor!r}')
    model = load_model(args.model)
    dropped = runnable_model(model, args.model, args.linear_only)
    if dropped:
        model = dataclasses.replace(model, effects=tuple(
            e for e in model.effects if e.name not in dropped))
    if dropped:
        print(f'ride7dof validate: warning: --linear-only drops the effects of {args.model}: '
              f'{", ".join(dropped)}', file=sys.stderr)
    results = []
    for path in args.recordings:
        trace = read_recording(path)
        try:
            entry = score(model, trace, args.factor)
        except ModelFileError as err:
            raise ModelFileError(f'{path}: {err}') from err
        results.append(dict(entry, name=str(path)))
        verdict = 'within' if entry['within'] else 'beyond'
        print(f'{path}: NRMSE {entry["nrmse"]:.4g}, noise floor {entry["floor"]:.4g} '
              f'({entry["ratio"]:.2f} x: {verdict} {args.factor:g} x the noise)')
        if not entry['within']:
            print(f'  {entry["localization"]["summary"]}')
        if args.channels:
            for name, ch in entry['channels'].items():
                mark = '' if ch['active'] else ' (inactive)'
                print(f'  {name}: NRMSE {ch["nrmse"]:.4g}, floor {ch["floor"]:.4g}{mark}')
    if args.json is not None:
        out = {'model': str(args.model), 'model_sha256': file_sha256(args.model),
               'dropped_effects': list(dropped), 'factor': args.factor,
               'recordings': results}
        try:
            args.json.write_text(json.dumps(out, indent=2) + '\n')
        except OSError as err:
            raise RecordingError(f'cannot write {args.json}: {err}') from err
    return 0
