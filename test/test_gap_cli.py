# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""The ``ride7dof gap`` command: no rclpy, one-line errors, end to end on small recordings."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ride7dof_ros import cli
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.emulator import emulate
from ride7dof_ros.io.recording import write_recording

OFFLINE_MODULES = ('ride7dof_ros.cli', 'ride7dof_ros.commands.gap',
                   'ride7dof_ros.diagnosis.metrics', 'ride7dof_ros.diagnosis.plant',
                   'ride7dof_ros.diagnosis.candidates', 'ride7dof_ros.diagnosis.selection',
                   'ride7dof_ros.diagnosis.localization', 'ride7dof_ros.diagnosis.report')


def _gap(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ride7dof_ros.cli', 'gap', *args],
                          capture_output=True, text=True, timeout=120)


def test_diagnosis_and_gap_command_never_import_rclpy():
    """Importing the offline diagnosis and building the gap parser leaves rclpy unloaded."""
    code = ('import sys, importlib\n'
            f'for name in {OFFLINE_MODULES!r}:\n'
            '    importlib.import_module(name)\n'
            'from ride7dof_ros import cli\n'
            "cli.build_parser(['gap'])\n"
            "import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot\n"
            "print('rclpy' in sys.modules)\n")
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == 'False'


def test_missing_recording_is_one_line_and_exit_2(tmp_path):
    """A recording that does not exist ends with exit code 2 and one line naming it."""
    missing = tmp_path / 'no_such_recording'
    done = _gap('--train', str(missing), '--holdout', str(missing), '--out',
                str(tmp_path / 'out'))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and str(missing) in lines[0], done.stderr
    assert lines[0].startswith('ride7dof gap: error:')
    assert not (tmp_path / 'out' / 'report.json').exists()


def test_existing_report_is_refused_before_any_work(tmp_path):
    """An OUT that holds a report.json is refused (exit 2) unless --force."""
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'report.json').write_text('{}')
    done = _gap('--train', str(tmp_path / 'a'), '--holdout', str(tmp_path / 'b'), '--out',
                str(out))
    assert done.returncode == 2
    assert '--force' in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert (out / 'report.json').read_text() == '{}'


@pytest.mark.slow
def test_gap_end_to_end_on_small_recordings(tmp_path, capsys):
    """Emulated recordings with a pitch inertia error: verdict, report files, short output."""
    dirs = {}
    for role, scenario, seed in (('train1', 'paper_pitch_test', 1), ('train2', 'left_bump', 2),
                                 ('hold1', 'step', 3), ('hold2', 'paper_pitch_test', 4)):
        trace = emulate(load_scenario(scenario), ['parameter:iyy=4300'], rate_hz=500.0,
                        seed=seed)
        dirs[role] = tmp_path / role
        write_recording(trace, dirs[role])
    out = tmp_path / 'report'
    code = cli.main(['gap', '--train', str(dirs['train1']), str(dirs['train2']),
                     '--holdout', str(dirs['hold1']), str(dirs['hold2']), '--out', str(out),
                     '--candidates', 'parameter:iyy,damper_asymmetry', 'sensor_delay',
                     '--quiet'])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    lines = captured.out.strip().splitlines()
    assert 3 <= len(lines) <= 6
    assert lines[0] == 'verdict: ["parameter:iyy"]'
    assert str(out / 'report.html') in lines[-1]
    report = json.loads((out / 'report.json').read_text())
    assert report['verdict'] == ['parameter:iyy']
    assert {r['effect'] for r in report['ranking']} == {'parameter:iyy', 'damper_asymmetry',
                                                        'sensor_delay'}
    assert all(e['after'] < e['before'] for e in report['errors']['holdout'])
    assert (out / 'report.html').stat().st_size > 10000
    assert report['inputs']['candidates'] == ['parameter:iyy', 'damper_asymmetry',
                                              'sensor_delay']


def test_demo_pitch_test_figures_match_the_simulated_states():
    """The demo's peaks and impact times, from sensors and road only, match the true states."""
    from ride7dof_ros.core.sensors import SensorNoise
    from ride7dof_ros.core.simulation import simulate
    from ride7dof_ros.demo import pitch_test_figures

    scenario = load_scenario('paper_pitch_test')
    trace = simulate(scenario, noise=SensorNoise(seed=7))
    figures = pitch_test_figures(trace)
    events = scenario.events(2.6)
    assert figures['front_impact'] == pytest.approx(events['front_impact'], abs=2e-3)
    assert figures['rear_impact'] == pytest.approx(events['rear_impact'], abs=2e-3)
    heave = abs(trace.states[:, 0]).max()
    assert figures['peak_heave'] == pytest.approx(heave, rel=0.1)
    assert figures['peak_heave_model'] == pytest.approx(heave, rel=1e-6)
    assert figures['peak_pitch_rate'] == pytest.approx(abs(trace.states[:, 9]).max(), rel=0.1)
    assert figures['comfort_a_wz'] > 0 and isinstance(figures['comfort_comfort'], str)


def test_corrupt_recording_is_one_line_and_exit_2(tmp_path):
    """A recording with unreadable metadata ends with exit code 2 and one line."""
    bad = tmp_path / 'bad'
    bad.mkdir()
    (bad / 'metadata.yaml').write_text('rosbag2_bagfile_information: [\n')
    (bad / 'bad_0.mcap').write_bytes(b'')
    done = _gap('--train', str(bad), '--holdout', str(bad), '--out', str(tmp_path / 'out'))
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert str(bad) in done.stderr
