# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A real rig end to end (issue 21): import three drop tests of a half-car rig, diagnose them.

The heave drops of the rig's undamped setting (``../shared/data/halfcar_rig/``, beside the
repository; skipped when absent) are imported with ``ride7dof import`` and the maps of
``examples/halfcar_rig/``, then diagnosed against the builder's datasheet
(``config/rig_halfcar.yaml``) with ``ride7dof gap``: trained on repeats ``_1`` and ``_2``, held
out ``_3``, as docs/rig.md describes. Nobody knows the rig's true values, so the test asserts
what the method promises: the repeats are found and their spread measured, the datasheet's
error is far beyond that spread, the linear model is re-identified, and the held-out error of
the diagnosed model is within 1.5 times the rig's repeatability (issue 21's target).
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from ride7dof_ros import cli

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
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('halfcar')
    for run in RUNS:
        _run('import', str(MAPS / f'map_{run}.yaml'), '--out', str(tmp / run))
    _run('gap', '--vehicle', str(ROOT / 'config' / 'rig_halfcar.yaml'),
         '--train', str(tmp / RUNS[0]), str(tmp / RUNS[1]), '--holdout', str(tmp / RUNS[2]),
         '--out', str(tmp / 'report'), '--quiet')
    return json.loads((tmp / 'report' / 'report.json').read_text())


@pytest.mark.slow
def test_the_repeats_of_the_drop_are_found_and_their_spread_measured(report):
    rep = report['repeatability']
    assert rep is not None and len(rep['pairs']) == 3
    assert 0.005 < rep['nrmse'] < 0.2
    assert report['errors']['holdout_pooled']['before'] > 3 * rep['nrmse']


@pytest.mark.slow
def test_the_rig_is_calibrated_and_its_held_out_error_is_within_its_repeatability(report):
    cal = report['calibration']
    assert cal is not None and cal['warranted'], report['steps'][-1]['reason']
    assert report['steps'][0]['accepted'] == 'calibration'
    assert set(cal['named']) <= set(report['verdict'])
    for name, entry in cal['params'].items():
        assert {'value', 'nominal', 'sigma'} <= set(entry), name
    after = report['errors']['holdout_pooled']['after']
    assert after < 1.5 * report['repeatability']['nrmse'], report['summary']
    assert any('repeatability' in line for line in report['summary'])
