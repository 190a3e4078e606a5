# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A real rig end to end (issue 21): import three drop tests of a half-car rig, diagnose them.

The heave drops of the rig's undamped setting (``../shared/data/halfcar_rig/``, beside the
repository; skipped when absent) are imported with ``ride7dof import`` and the maps of
``examples/halfcar_rig/``, then diagnosed against the builder's datasheet
(``config/rig_halfcar.yaml``) with ``ride7dof gap``: trained on repeats ``_1`` and ``_2``, held
out ``_3``, as docs/rig.md describes. Nobody knows the rig's true values, so the test asserts
what the method promises and one thing the LVDTs measure without any model: the repeats are
found and their spread measured, the datasheet's error is far beyond that spread, the linear
model is re-identified and removes most of the datasheet's error beyond the spread, and its
tyre-to-spring rate ratio is the one the drops' static deflections give (a body lifted by a
force ``F`` settles ``F (1/ks + 1/kt)`` lower, its wheel ``F / kt``: ``kt / ks`` is the ratio
of the two settling distances less one, whatever the masses, the damping or the friction).
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from ride7dof_ros import cli
from ride7dof_ros.io.recording import read_recording

ROOT = Path(__file__).resolve().parents[1]
RIG_DATA = ROOT.parent / 'shared' / 'data' / 'halfcar_rig'
MAPS = ROOT / 'examples' / 'halfcar_rig'
RUNS = [f'centre_undamped_test_1_{k}_undamped' for k in (1, 2, 3)]

pytestmark = pytest.mark.skipif(not RIG_DATA.is_dir(),
                                reason=f'no real rig data at {RIG_DATA}')


def _run(*args: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(list(args))
    assert code == 0, (args, out.getvalue())
    return out.getvalue()


@pytest.fixture(scope='module')
def imported(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('halfcar')
    for run in RUNS:
        _run('import', str(MAPS / f'map_{run}.yaml'), '--out', str(tmp / run))
    return tmp


@pytest.fixture(scope='module')
def report(imported):
    _run('gap', '--vehicle', str(ROOT / 'config' / 'rig_halfcar.yaml'),
         '--train', str(imported / RUNS[0]), str(imported / RUNS[1]),
         '--holdout', str(imported / RUNS[2]), '--out', str(imported / 'report'), '--quiet')
    return json.loads((imported / 'report' / 'report.json').read_text())


def _static_rate_ratio(path: Path) -> list[float]:
    """Return ``kt / ks`` of each side from where the drop starts and where it settles."""
    trace = read_recording(path)
    settled = max(int(round(0.3 / trace.dt)), 1)
    out = []
    for side in ('l', 'r'):
        body, wheel = (trace.matrix((f'{kind}_{side}',))[:, 0]
                       for kind in ('disp_sprung', 'disp_unsprung'))
        drop_body = body[-settled:].mean() - body[0]
        drop_wheel = wheel[-settled:].mean() - wheel[0]
        out.append(drop_body / drop_wheel - 1.0)
    return out


@pytest.mark.slow
def test_the_repeats_of_the_drop_are_found_and_their_spread_measured(report):
    rep = report['repeatability']
    assert rep is not None and len(rep['pairs']) == 3
    assert 0.005 < rep['nrmse'] < 0.2
    assert report['errors']['holdout_pooled']['before'] > 3 * rep['nrmse']


@pytest.mark.slow
def test_the_rig_is_calibrated_and_removes_the_datasheet_error_beyond_its_repeatability(report):
    cal = report['calibration']
    assert cal is not None and cal['warranted'], report['steps'][-1]['reason']
    assert report['steps'][0]['accepted'] == 'calibration'
    assert set(cal['named']) <= set(report['verdict'])
    for name, entry in cal['params'].items():
        assert {'value', 'nominal', 'sigma'} <= set(entry), name
    floor = report['repeatability']['nrmse']
    held = report['errors']['holdout_pooled']
    # Nine tenths of the held-out error beyond the run-to-run spread removed (docs/rig.md
    # gives the figure against the spread itself).
    assert held['after'] - floor < 0.1 * (held['before'] - floor), report['summary']
    assert any('repeatability' in line for line in report['summary'])


@pytest.mark.slow
def test_the_fitted_tyre_to_spring_ratio_is_the_static_deflections_one(report, imported):
    measured = [r for run in RUNS for r in _static_rate_ratio(imported / run)]
    cal = report['calibration']['params']
    fitted = cal['kt']['value'] / cal['ks']['value']
    datasheet = cal['kt']['nominal'] / cal['ks']['nominal']
    mean = sum(measured) / len(measured)
    assert max(measured) / min(measured) < 1.3, measured  # the drops agree among themselves
    assert abs(datasheet / mean - 1.0) > 0.5, (datasheet, mean)  # the datasheet is far off
    assert abs(fitted / mean - 1.0) < 0.15, (fitted, mean, measured)
