# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""``ride7dof fleet``: one gap diagnosis per entry of a fleet file, on a local Dask cluster."""

from __future__ import annotations

import json

import pytest
import yaml

from ride7dof_ros import cli
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.emulator import emulate
from ride7dof_ros.errors import StudyError
from ride7dof_ros.io.modelfile import load_model
from ride7dof_ros.io.recording import write_recording

pytest.importorskip('dask.distributed')


@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    """Return a fleet file: a car with a three times stiffer tire, a nominal car, a bad set."""
    tmp = tmp_path_factory.mktemp('fleet')
    entries = []
    for car, effects in (('stiff', ['parameter:kt:scale=3']), ('nominal', [])):
        dirs = {}
        (tmp / car).mkdir()
        for role, scenario, seed in (('train1', 'paper_pitch_test', 1),
                                     ('train2', 'left_bump', 2), ('hold1', 'step', 3)):
            dirs[role] = tmp / car / role
            write_recording(emulate(load_scenario(scenario), effects, rate_hz=500.0,
                                    seed=seed), dirs[role])
        entries.append({'name': car, 'train': [f'{car}/train1', f'{car}/train2'],
                        'holdout': [f'{car}/hold1'], 'candidates': ['parameter:kt']})
    entries.append({'name': 'missing', 'train': ['nowhere/train'], 'holdout': ['nowhere/hold'],
                    'candidates': ['parameter:kt']})
    path = tmp / 'fleet.yaml'
    path.write_text(yaml.safe_dump(entries))
    return path


@pytest.mark.slow
def test_each_entry_is_the_gap_diagnosis_and_the_fleet_resumes(fleet, tmp_path, capsys):
    out = tmp_path / 'out'
    assert cli.main(['fleet', str(fleet), '--out', str(out), '--workers', '2']) == 0
    printed = capsys.readouterr().out
    assert 'fleet: 3 entries (0 already in' in printed
    assert '3 diagnosed: 2 ok, 1 failed' in printed
    rows = {r['name']: r for r in json.loads((out / 'fleet.json').read_text())}
    assert rows['stiff']['verdict'] == ['parameter:kt'] and rows['nominal']['verdict'] == []
    assert rows['missing']['status'] == 'failed' and 'nowhere' in rows['missing']['reason']
    assert len((out / 'fleet.csv').read_text().splitlines()) == 4
    # The same as `ride7dof gap` of the entry (which fits with its own fork pool).
    gap = tmp_path / 'gap'
    base = fleet.parent
    assert cli.main(['gap', '--train', str(base / 'stiff/train1'), str(base / 'stiff/train2'),
                     '--holdout', str(base / 'stiff/hold1'), '--out', str(gap),
                     '--candidates', 'parameter:kt', '--quiet']) == 0
    capsys.readouterr()
    mine, theirs = (json.loads((d / 'report.json').read_text()) for d in (out / 'stiff', gap))
    assert mine['verdict'] == theirs['verdict'] == ['parameter:kt']
    kt = load_model(out / 'stiff' / 'model.yaml').vehicle.kt_front
    assert kt == pytest.approx(load_model(gap / 'model.yaml').vehicle.kt_front, rel=1e-9)
    assert kt == pytest.approx(69000.0, rel=0.05)
    assert (out / 'stiff' / 'report.html').stat().st_size > 1000
    # Resume: the two reports are kept, the failed entry is tried again.
    assert cli.main(['fleet', str(fleet), '--out', str(out), '--workers', '1']) == 0
    printed = capsys.readouterr().out
    assert 'fleet: 3 entries (2 already in' in printed and 'missing: failed' in printed


@pytest.mark.parametrize(('content', 'message'), [
    ([{'name': 'a', 'train': ['x']}], r'\[0\]\.holdout: missing'),
    ([{'name': 'a', 'train': ['x'], 'holdout': ['y'], 'speed': 3}], r'\[0\]\.speed: unknown'),
    ([{'name': 'a', 'train': ['x'], 'holdout': ['y']}] * 2, "'a' appears twice"),
    ({'car': []}, 'a non-empty list of recording sets'),
])
def test_a_bad_fleet_file_is_one_line_and_exit_2(tmp_path, capsys, content, message):
    from ride7dof_ros.commands.fleet import load_fleet

    path = tmp_path / 'fleet.yaml'
    path.write_text(yaml.safe_dump(content))
    with pytest.raises(StudyError, match=message):
        load_fleet(path)
    assert cli.main(['fleet', str(path), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('ride7dof fleet: error: fleet ')
