# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A quarter-car rig end to end (issue 9): emulated, written as its software would, diagnosed.

``examples/rig_quarter/rig_files.py`` writes the runs of an emulated rig (the emulator's own
equations, with a hidden effect or none) as a Quanser-style rig's software would: encoder
positions of the road, tire and body plates in mm as three time/value column pairs with quoted
headers, and the commanded force. The README's rig example (its ``shell`` block: the writer,
``ride7dof import`` of each run, ``ride7dof gap``) is run here as written, through the console
entry points in a scratch folder, once with the effect it names and once without any (the
control); the verdict must be what the emulator hid (its ``labels.json``), and ``[]`` for the
control.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

#: The keys of report.json that INTERFACE.md "Diagnosis report" promises.
REPORT_KEYS = {'verdict', 'ranking', 'localization', 'errors', 'effect_params', 'ambiguities'}
RANKING_KEYS = {'effect', 'params', 'train_nrmse_before', 'train_nrmse_after',
                'holdout_nrmse_before', 'holdout_nrmse_after'}


def _rig_files():
    spec = importlib.util.spec_from_file_location(
        'rig_files', ROOT / 'examples' / 'rig_quarter' / 'rig_files.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def readme_rig_commands() -> list[list[str]]:
    """Return the command lines of README.md's rig example (its ``shell`` blocks)."""
    text = (ROOT / 'README.md').read_text()
    lines = [line.split('#', 1)[0].strip() for block in text.split('```shell\n')[1:]
             for line in block.split('```', 1)[0].splitlines()]
    return [line.split() for line in lines if line.startswith('.venv/bin/')]


def _run_readme(folder: Path, control: bool) -> list[subprocess.CompletedProcess]:
    """Run the README's rig example in ``folder``; without its ``--effect``s for the control."""
    shutil.copytree(ROOT / 'config', folder / 'config')
    shutil.copytree(ROOT / 'examples', folder / 'examples',
                    ignore=shutil.ignore_patterns('__pycache__'))
    done = []
    for argv in readme_rig_commands():
        if control:
            while '--effect' in argv:
                at = argv.index('--effect')
                argv = argv[:at] + argv[at + 2:]
        argv = [str(BIN / Path(argv[0]).name), *argv[1:]]
        result = subprocess.run(argv, cwd=folder, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, (argv, result.stderr)
        done.append(result)
    return done


def test_readme_names_a_rig_example():
    """The README's rig example writes the runs, imports each and diagnoses them."""
    commands = readme_rig_commands()
    programs = [Path(argv[0]).name + ' ' + (argv[1] if argv[0].endswith('ride7dof') else '')
                for argv in commands]
    assert programs[0].startswith('python') and 'rig_files.py' in commands[0][1]
    assert programs.count('ride7dof import') >= 4
    assert programs[-1] == 'ride7dof gap'
    assert '--effect' in commands[0]
    gap = commands[-1]
    assert gap[gap.index('--vehicle') + 1] == 'config/rig_quarter.yaml'


def test_rig_files_read_as_a_rigs_software_writes_them(tmp_path):
    """Quoted headers with units, 500 Hz, whole encoder counts off a home reading, the force."""
    rig = _rig_files()
    trace = rig.emulate_run('square', duration=2.0)
    rig.write_run(tmp_path / 'run', trace, seed=5)
    raw = (tmp_path / 'run' / 'positions.csv').read_bytes()
    assert raw.startswith(b'"Time (s)","Road plate, absolute position (mm)","Time (s)",')
    assert raw.count(b'\r\n') == trace.time.size + 1
    with (tmp_path / 'run' / 'positions.csv').open(newline='') as stream:
        rows = list(csv.reader(stream))
    assert tuple(rows[0]) == rig.POSITION_HEADERS
    data = np.array(rows[1:], dtype=float)
    for k in (0, 2, 4):
        np.testing.assert_allclose(np.diff(data[:, k]), 1 / rig.RATE_HZ, atol=1e-9)
    truth = {1: trace.road[:, 0], 3: trace.channels['disp_unsprung_q'],
             5: trace.channels['disp_sprung_q']}
    for k, part in zip((1, 3, 5), ('road', 'tire', 'body')):
        counts = data[:, k] / rig.COUNT_MM
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
        home = data[0, k] - rig.COUNT_MM * np.floor(1e3 * truth[k][0] / rig.COUNT_MM)
        assert abs(home - rig.HOME_MM[part]) <= rig.HOME_SPREAD * rig.COUNT_MM + 1e-9
        # the encoder floors: the reading is at most one count below home + motion
        below = home + 1e3 * truth[k] - data[:, k]
        assert below.min() > -1e-6 and below.max() < rig.COUNT_MM + 1e-6, part
        assert np.ptp(data[:, k]) > 100 * rig.COUNT_MM, part  # the plates moved
    force = np.loadtxt(tmp_path / 'run' / 'force.csv', delimiter=',', skiprows=1)
    np.testing.assert_allclose(force[:, 1], trace.forces[:, 0], atol=5e-5)
    assert (tmp_path / 'run' / 'map.yaml').read_text() == (
        ROOT / 'examples' / 'rig_quarter' / 'map.yaml').read_text()


def test_force_chirp_is_the_sampled_chirp_held_between_samples():
    """The chirp run's command, one pulse per sample, is the chirp at every sample."""
    rig = _rig_files()
    duration = 2.0
    trace = rig.emulate_run('chirp', duration=duration)
    t = trace.time
    chirp = 2.0 * np.sin(2 * np.pi * (0.5 * t + 0.5 * 9.5 * t ** 2 / duration))
    np.testing.assert_allclose(trace.forces[:, 0], chirp, atol=1e-12)
    assert np.ptp(trace.channels['disp_sprung_q']) > 1e-3  # the body moved
    assert not trace.road.any()


def _check_report(folder: Path, expected: list[str]) -> dict:
    report = json.loads((folder / 'out' / 'rig' / 'report' / 'report.json').read_text())
    assert REPORT_KEYS <= set(report), sorted(REPORT_KEYS - set(report))
    assert report['ranking'] and all(RANKING_KEYS <= set(row) for row in report['ranking'])
    assert [[Path(row['name']).name for row in report['errors'][role]]
            for role in ('train', 'holdout')] == [['sweep_1', 'steps_1'], ['bumps_1', 'sweep_2']]
    assert report['verdict'] == expected, (report['verdict'], report['ranking'][:3])
    return report


@pytest.mark.slow
def test_readme_rig_example_names_the_hidden_guide_friction(tmp_path):
    """The README's commands as written: the verdict is what the emulated rig hid."""
    done = _run_readme(tmp_path, control=False)
    labels = json.loads((tmp_path / 'out' / 'rig' / 'labels.json').read_text())
    (expected,) = {tuple(run['expected_verdict']) for run in labels.values()}
    assert expected == ('guide_friction',)
    report = _check_report(tmp_path, list(expected))
    assert 'guide_friction' in done[-1].stdout
    # The fitted body friction is the hidden one. The candidate's law is not the emulator's
    # (ideal Coulomb with a Dahl pre-sliding travel, not tanh at 2 mm/s), which matters most
    # where a plate moves slowly: the wheel under the force steps, whose encoder (0.3 mm RMS)
    # weighs at its own scale, so the wheel's friction comes out at about half the hidden
    # one (measured 2026-12-24: body 0.324 N, wheel 0.082 N for 0.3 N and 0.15 N), the
    # lighter of the two as hidden.
    hidden = labels['sweep_1']['effects'][0]['params']
    fitted = report['effect_params']['guide_friction']
    assert fitted['body'] == pytest.approx(hidden['body'], rel=0.15), (fitted, hidden)
    assert 0.0 < fitted['wheel'] < fitted['body'], (fitted, hidden)
    # It shrinks the held-out error on every holdout run (measured to 0.094 and 0.045 of the
    # nominal model's), far beyond what any one parameter does (the best leaves 6.9 times more).
    for row in report['errors']['holdout']:
        assert row['after'] < 0.2 * row['before'], row
    best = report['ranking'][0]
    assert best['effect'] == 'guide_friction'
    parameters = [row['holdout_nrmse_after'] for row in report['ranking']
                  if row['effect'].startswith('parameter:')]
    assert parameters and best['holdout_nrmse_after'] < 0.3 * min(parameters), parameters


@pytest.mark.slow
def test_readme_rig_example_without_the_effect_finds_no_gap(tmp_path):
    """The control: the same commands without ``--effect``; nothing differs, nothing named."""
    _run_readme(tmp_path, control=True)
    labels = json.loads((tmp_path / 'out' / 'rig' / 'labels.json').read_text())
    assert all(run['expected_verdict'] == [] for run in labels.values())
    _check_report(tmp_path, [])
