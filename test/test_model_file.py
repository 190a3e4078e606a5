# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The model file (INTERFACE.md "Model file"): schema, refusals, ``gap --out`` and ``--model``.

A model file round-trips; every vehicle YAML reads as a model without effects; each bad field
is one line naming it (exit 2 from the CLI); ``gap --out`` writes the fitted tire rate of an
emulated car into ``model.yaml``, and ``simulate --model`` of that file gives, sample for
sample, what ``simulate --vehicle`` gives for a vehicle YAML with the same parameters;
``simulate --model`` and ``validate --model`` run a model's effects (the core model with
effects), and refuse in one line what cannot run in real time.
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import yaml

from ride7dof_ros import cli
from ride7dof_ros.commands.gap import fitted_model
from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis.candidates import apply_payload, catalogue
from ride7dof_ros.diagnosis.pipeline import Ambiguity
from ride7dof_ros.diagnosis.plant import PlantConfig
from ride7dof_ros.emulator import emulate
from ride7dof_ros.errors import ModelFileError
from ride7dof_ros.io.modelfile import (EFFECT_NAMES, ModelFile, check_effect, load_model,
                                       write_model)
from ride7dof_ros.io.recording import read_recording, write_recording

CONFIG = Path(__file__).resolve().parents[1] / 'config'
VEHICLE_FILES = ('vehicle_nominal.yaml', 'rig_quarter.yaml', 'rig_halfcar.yaml',
                 'vehicle_paper_figures.yaml')
BUMP = {'clearance': 0.0158, 'force_at_1cm': 800.0, 'exponent': 2.0}


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ride7dof_ros.cli', *args],
                          capture_output=True, text=True, timeout=120)


def _write_yaml(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_round_trip_of_every_layout(tmp_path):
    """write_model then load_model gives the same model, for each layout, effects and all."""
    for layout in LAYOUTS:
        vehicle = VehicleParams.nominal(layout).with_changes(kt=61234.5678901, ks=12345.0)
        effects = [('bump_stop', BUMP), ('sensor_lowpass', {'cutoff': 35.5, 'order': 4.0}),
                   ('actuator_gain', {'gain': -0.8125})]
        if layout == 'full':
            effects.append(('anti_roll_bar', {'rate_front': 2e4, 'rate_rear': 1e4,
                                              'play': 0.001}))
        model = ModelFile(vehicle=vehicle, effects=tuple(effects),
                          normalisation='nominal_masses',
                          provenance={'verdict': ('parameter:kt', 'bump_stop'),
                                      'nominal': {'kt': 23000.0}})
        path = write_model(tmp_path / f'{layout}.yaml', model)
        back = load_model(path)
        assert back == model
        assert back.vehicle == vehicle
        assert back.effect_names == tuple(e[0] for e in effects)
        assert back.actuator_gain == -0.8125
        assert dict(back.effects[0].params) == BUMP
        assert back.provenance['verdict'] == ['parameter:kt', 'bump_stop']
    assert ModelFile(VehicleParams()).actuator_gain == 1.0


@pytest.mark.parametrize('name', VEHICLE_FILES)
def test_vehicle_yaml_is_a_model_without_effects(name):
    """Each vehicle YAML reads as a model file: its vehicle exactly, no effects."""
    model = load_model(CONFIG / name)
    assert model.vehicle == VehicleParams.from_yaml(CONFIG / name)
    assert model.effects == () and model.normalisation == 'none'


def test_top_level_vehicle_mapping_is_a_model(tmp_path):
    """A vehicle file with its parameters at the top level (no vehicle key) reads too."""
    path = _write_yaml(tmp_path / 'flat.yaml', {'layout': 'quarter', 'mass': 3.0, 'kt': 900.0})
    assert load_model(path).vehicle == VehicleParams.from_yaml(path)


def test_existing_model_file_is_kept_unless_forced(tmp_path):
    """write_model refuses an existing file (one line naming it) and overwrites with force."""
    path = tmp_path / 'model.yaml'
    path.write_text('keep me\n')
    with pytest.raises(ModelFileError, match='exists'):
        write_model(path, ModelFile(VehicleParams()))
    assert path.read_text() == 'keep me\n'
    write_model(path, ModelFile(VehicleParams()), force=True)
    assert load_model(path) == ModelFile(VehicleParams())


def _good() -> dict:
    return {'vehicle': {'layout': 'full', 'mass': 1250.0, 'kt': 69000.0},
            'effects': [{'name': 'bump_stop', 'params': dict(BUMP)}],
            'normalisation': 'nominal_masses', 'provenance': {'verdict': ['bump_stop']}}


def _bad(change):
    data = _good()
    change(data)
    return data


BAD = {
    'unknown effect': (lambda d: d['effects'][0].update(name='magic_damper'),
                       'effects[0].name'),
    'parameter under effects': (lambda d: d['effects'].append(
        {'name': 'parameter:kt', 'params': {'kt': 1.0}}), 'effects[1].name'),
    'unexplained is no effect': (lambda d: d['effects'][0].update(name='unexplained'),
                                 'effects[0].name'),
    'missing params': (lambda d: d['effects'][0].pop('params'), 'effects[0].params'),
    'missing effect parameter': (lambda d: d['effects'][0]['params'].pop('exponent'),
                                 'effects[0].params.exponent'),
    'unknown effect parameter': (lambda d: d['effects'][0]['params'].update(stiffness=1.0),
                                 'effects[0].params.stiffness'),
    'negative clearance': (lambda d: d['effects'][0]['params'].update(clearance=-0.01),
                           'effects[0].params.clearance'),
    'slope ratio above 1': (lambda d: d['effects'].append({'name': 'damper_digressive',
                                                           'params': {'knee_speed': 0.1,
                                                                      'slope_ratio': 1.5}}),
                            'effects[1].params.slope_ratio'),
    'filter order below 1': (lambda d: d['effects'].append({'name': 'sensor_lowpass',
                                                            'params': {'cutoff': 30.0,
                                                                       'order': 0.5}}),
                             'effects[1].params.order'),
    'zero friction travel': (lambda d: d['effects'].append({'name': 'strut_friction',
                                                            'params': {'force': 10.0,
                                                                       'presliding': 0.0}}),
                             'effects[1].params.presliding'),
    'effect parameter not a number': (lambda d: d['effects'][0]['params'].update(
        exponent='two'), 'effects[0].params.exponent'),
    'missing normalisation': (lambda d: d.pop('normalisation'), 'normalisation'),
    'bad normalisation': (lambda d: d.update(normalisation='guessed'), 'normalisation'),
    'missing vehicle': (lambda d: d.pop('vehicle'), 'vehicle'),
    'negative mass': (lambda d: d['vehicle'].update(mass=-5.0), "'mass'"),
    'zero tire rate': (lambda d: d['vehicle'].update(kt=0.0), "'kt_front'"),
    'unknown vehicle parameter': (lambda d: d['vehicle'].update(kt_middle=1.0), 'kt_middle'),
    'unknown layout': (lambda d: d['vehicle'].update(layout='tricycle'), 'tricycle'),
    'layout mismatch': (lambda d: (d['vehicle'].clear(), d['vehicle'].update(layout='quarter'),
                                   d['effects'].append({'name': 'anti_roll_bar', 'params': {
                                       'rate': 1e4, 'play': 0.0}})), 'effects[1].name'),
    'duplicate effect': (lambda d: d['effects'].append(dict(d['effects'][0])),
                         'effects[1].name'),
    'unknown top-level key': (lambda d: d.update(effect=[]), 'effect'),
    'provenance not a mapping': (lambda d: d.update(provenance=[1, 2]), 'provenance'),
}


@pytest.mark.parametrize('case', sorted(BAD))
def test_bad_field_is_one_line_naming_it(tmp_path, case):
    """Each bad field: ModelFileError naming the field and the file; the good file loads."""
    assert load_model(_write_yaml(tmp_path / 'good.yaml', _good())).effect_names == (
        'bump_stop',)
    change, field = BAD[case]
    path = _write_yaml(tmp_path / 'bad.yaml', _bad(change))
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    message = str(info.value)
    assert '\n' not in message and field in message and str(path) in message, message


@pytest.mark.parametrize('case', ['unknown effect', 'negative clearance', 'missing params',
                                  'zero tire rate', 'slope ratio above 1', 'layout mismatch',
                                  'missing normalisation'])
def test_bad_model_file_exits_2_from_the_cli(tmp_path, case):
    """``simulate --model BAD``: exit 2, one stderr line naming the field, no recording."""
    change, field = BAD[case]
    path = _write_yaml(tmp_path / 'bad.yaml', _bad(change))
    done = _cli('simulate', 'step', '--rate', '100', '--out', str(tmp_path / 'rec'),
                '--model', str(path))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and field in lines[0], done.stderr
    assert lines[0].startswith('ride7dof simulate: error:')
    assert not (tmp_path / 'rec').exists()


def test_every_effect_the_diagnosis_fits_fits_the_schema():
    """
    What ``effect_params`` gives for each candidate family (but parameters and payload) loads.

    Candidate.describe is what the diagnosis reports; the values are the families' strong
    starting points, inside their search ranges.
    """
    seen = set()
    for layout in LAYOUTS:
        params = VehicleParams.nominal(layout)
        for name, cand in catalogue(params, None).items():
            if name.startswith('parameter:') or name == 'payload':
                continue
            choice = {k: v[0] for k, v in cand.choices.items()}
            described = cand.describe(PlantConfig(params=params), cand.strong, choice)
            effect = check_effect(0, name, described, layout)
            assert set(effect.params) == set(described)
            seen.add(name)
    assert seen == set(EFFECT_NAMES)


def _result(verdict, effect_params, *, calibration=None, ambiguities=(), forces=False,
            vehicle=None):
    """Return a DiagnosisResult-like object with what fitted_model reads."""
    vehicle = vehicle if vehicle is not None else VehicleParams()
    measured = types.SimpleNamespace(forces=np.full((5, 4), 100.0 if forces else 0.0))
    recordings = (types.SimpleNamespace(name='t1', role='train', before=0.9, after=0.1,
                                        measured=measured),
                  types.SimpleNamespace(name='h1', role='holdout', before=0.8, after=0.05,
                                        measured=measured),
                  types.SimpleNamespace(name='h2', role='holdout', before=0.7, after=0.04,
                                        measured=measured))
    return types.SimpleNamespace(
        verdict=tuple(verdict), effect_params=effect_params, calibration=calibration,
        ambiguities=tuple(ambiguities), vehicle=vehicle, recordings=recordings,
        role=lambda role: tuple(r for r in recordings if r.role == role))


def test_fitted_model_from_a_result():
    """Parameters and a payload go into the vehicle, effects in verdict order, scale dropped."""
    payload = {'mass': 80.0, 'x': 0.5, 'radius_x': 0.3, 'radius_y': 0.4, 'scale': 1.064}
    result = _result(['parameter:kt', 'bump_stop', 'payload', 'actuator_gain', 'tire_liftoff'],
                     {'parameter:kt': {'kt': 69000.0, 'scale': 3.0}, 'bump_stop': dict(BUMP),
                      'payload': payload, 'actuator_gain': {'gain': -1.1},
                      'tire_liftoff': {}}, forces=True)
    model = fitted_model(result)
    expected = apply_payload(VehicleParams().with_changes(kt=69000.0), 80.0, 0.5, 0.3, 0.4)
    assert model.vehicle == expected
    assert model.effect_names == ('bump_stop', 'actuator_gain', 'tire_liftoff')
    assert model.actuator_gain == -1.1
    assert model.normalisation == 'known_force'
    prov = model.provenance
    assert prov['nominal']['kt_front'] == 23000.0 and prov['nominal']['mass'] == 1250.0
    assert 'ks_front' not in prov['nominal']
    assert prov['verdict'] == list(result.verdict) and prov['train'] == ['t1']
    assert prov['holdout'] == {'names': ['h1', 'h2'], 'before': [0.8, 0.7],
                               'after': [0.05, 0.04]}
    assert isinstance(prov['created'], str) and prov['version']


def test_fitted_model_normalisation_and_calibration():
    """A scale ambiguity: nominal_masses; a kept calibration's vehicle, ct and gain are used."""
    scale = Ambiguity(candidates=('scale:mass', 'scale:kt'), reason='r', separating_test='s')
    assert fitted_model(_result(['parameter:kt'], {'parameter:kt': {'kt': 5e4, 'scale': 2.17}},
                                ambiguities=[scale])).normalisation == 'nominal_masses'
    assert fitted_model(_result([], {}, forces=True)).normalisation == 'none'
    assert fitted_model(_result(['unexplained'], {})).effects == ()
    calibrated = VehicleParams().with_changes(ks=20000.0, ct=150.0)
    calibration = types.SimpleNamespace(vehicle=calibrated, actuator_gain=0.9, warranted=True)
    model = fitted_model(_result(
        ['parameter:ks', 'tire_damping', 'strut_friction'],
        {'parameter:ks': {'ks': 20000.0, 'scale': 1.117}, 'tire_damping': {'damping': 150.0},
         'strut_friction': {'force': 120.0, 'presliding': 0.001}}, calibration=calibration))
    assert model.vehicle == calibrated
    assert model.effect_names == ('strut_friction', 'actuator_gain')
    assert model.actuator_gain == 0.9
    calibration.warranted = False
    model = fitted_model(_result(['strut_friction'], {'strut_friction': {
        'force': 120.0, 'presliding': 0.001}}, calibration=calibration))
    assert model.vehicle == VehicleParams() and model.effect_names == ('strut_friction',)
    assert model.provenance['calibration'] == 'not kept'


@pytest.fixture(scope='module')
def diagnosed(tmp_path_factory):
    """Return the recordings and OUT of ``gap --candidates parameter:kt`` on a stiffer tire."""
    tmp = tmp_path_factory.mktemp('kt')
    dirs = {}
    for role, scenario, seed in (('train1', 'paper_pitch_test', 1), ('train2', 'left_bump', 2),
                                 ('hold1', 'paper_pitch_test', 3)):
        trace = emulate(load_scenario(scenario), ['parameter:kt:scale=3'], rate_hz=500.0,
                        seed=seed)
        dirs[role] = tmp / role
        write_recording(trace, dirs[role])
    out = tmp / 'out'
    code = cli.main(['gap', '--train', str(dirs['train1']), str(dirs['train2']), '--holdout',
                     str(dirs['hold1']), '--out', str(out), '--candidates', 'parameter:kt',
                     '--quiet'])
    assert code == 0
    return tmp, out


@pytest.mark.slow
def test_gap_writes_the_fitted_tire_rate(diagnosed, capsys):
    """model.yaml holds the fitted kt (3 x 23 kN/m within 5 %), nominal and errors beside it."""
    tmp, out = diagnosed
    model = load_model(out / 'model.yaml')
    assert model.effects == ()
    assert abs(model.vehicle.kt_front / 69000.0 - 1.0) < 0.05
    assert model.vehicle.kt_rear == model.vehicle.kt_front
    assert model.vehicle == VehicleParams().with_changes(kt=model.vehicle.kt_front)
    assert model.normalisation == 'nominal_masses'  # no actuator force: only ratios known
    prov = model.provenance
    assert prov['nominal'] == {'kt_front': 23000.0, 'kt_rear': 23000.0}
    assert prov['verdict'] == ['parameter:kt']
    assert prov['train'] == [str(tmp / 'train1'), str(tmp / 'train2')]
    assert prov['holdout']['after'][0] < prov['holdout']['before'][0]
    # A second run into the same OUT keeps the model file (exit 2) unless --force.
    (out / 'report.json').unlink()
    code = cli.main(['gap', '--train', str(tmp / 'train1'), '--holdout', str(tmp / 'hold1'),
                     '--out', str(out), '--candidates', 'parameter:kt', '--quiet'])
    assert code == 2 and 'model.yaml exists' in capsys.readouterr().err


@pytest.mark.slow
def test_gap_from_the_fitted_model_finds_no_gap(diagnosed, tmp_path):
    """``gap --vehicle OUT/model.yaml`` on the same recordings: ``[]``, the same vehicle."""
    import json

    tmp, out = diagnosed
    again = tmp_path / 'again'
    code = cli.main(['gap', '--vehicle', str(out / 'model.yaml'), '--train', str(tmp / 'train1'),
                     str(tmp / 'train2'), '--holdout', str(tmp / 'hold1'), '--out', str(again),
                     '--candidates', 'parameter:kt', '--quiet'])
    assert code == 0
    assert json.loads((again / 'report.json').read_text())['verdict'] == []
    second = load_model(again / 'model.yaml')
    assert second.vehicle == load_model(out / 'model.yaml').vehicle
    assert second.effects == () and second.provenance['nominal'] == {}


@pytest.mark.slow
def test_simulate_model_equals_simulate_vehicle(diagnosed, tmp_path):
    """``simulate --model model.yaml`` = ``simulate --vehicle`` of the same parameters."""
    _, out = diagnosed
    model_path = out / 'model.yaml'
    kt = load_model(model_path).vehicle.kt_front
    vehicle_path = _write_yaml(tmp_path / 'vehicle.yaml', {'vehicle': {'kt': kt}})
    for option, path, rec in (('--model', model_path, 'a'), ('--vehicle', vehicle_path, 'b')):
        assert cli.main(['simulate', 'left_bump', '--rate', '500', '--seed', '7', '--out',
                         str(tmp_path / rec), option, str(path)]) == 0
    a, b = read_recording(tmp_path / 'a'), read_recording(tmp_path / 'b')
    assert set(a.channels) == set(b.channels) and len(a.time) == len(b.time)
    for name in a.channels:
        np.testing.assert_array_equal(a.channels[name], b.channels[name], err_msg=name)
    assert a.meta['model'] == str(model_path)
    assert a.meta['model_sha256'] == hashlib.sha256(model_path.read_bytes()).hexdigest()
    assert b.meta['model_sha256'] == hashlib.sha256(vehicle_path.read_bytes()).hexdigest()
    # The fitted tire is not the nominal one: the same scenario on the nominal car differs.
    assert cli.main(['simulate', 'left_bump', '--rate', '500', '--seed', '7', '--out',
                     str(tmp_path / 'c')]) == 0
    c = read_recording(tmp_path / 'c')
    assert not np.array_equal(a.channels['unsprung_fl'], c.channels['unsprung_fl'])


def test_simulate_runs_a_model_with_its_effects(tmp_path):
    """
    Effects run (named in the metadata); ``--linear-only`` drops them with a warning.

    The effects move the readings away from the vehicle block's; the linear-only run is the
    vehicle file's sample for sample; ``--vehicle`` still takes a vehicle only (exit 2).
    """
    data = _good()
    data['effects'].append({'name': 'strut_friction', 'params': {'force': 100.0,
                                                                 'presliding': 0.001}})
    path = _write_yaml(tmp_path / 'model.yaml', data)
    done = _cli('simulate', 'left_bump', '--rate', '200', '--out', str(tmp_path / 'a'),
                '--model', str(path))
    assert done.returncode == 0, done.stderr
    a = read_recording(tmp_path / 'a')
    assert a.meta['model_effects'] == 'bump_stop,strut_friction'
    assert a.meta['model_sha256'] == hashlib.sha256(path.read_bytes()).hexdigest()
    done = _cli('simulate', 'left_bump', '--rate', '200', '--out', str(tmp_path / 'b'),
                '--vehicle', str(path))
    assert done.returncode == 2 and 'bump_stop' in done.stderr and '--model' in done.stderr
    done = _cli('simulate', 'left_bump', '--rate', '200', '--out', str(tmp_path / 'c'),
                '--model', str(path), '--linear-only')
    assert done.returncode == 0, done.stderr
    assert 'warning' in done.stderr and 'bump_stop, strut_friction' in done.stderr
    linear = _write_yaml(tmp_path / 'linear.yaml', {'vehicle': data['vehicle']})
    done = _cli('simulate', 'left_bump', '--rate', '200', '--out', str(tmp_path / 'd'),
                '--vehicle', str(linear))
    assert done.returncode == 0, done.stderr
    c, d = read_recording(tmp_path / 'c'), read_recording(tmp_path / 'd')
    for name in c.channels:
        np.testing.assert_array_equal(c.channels[name], d.channels[name], err_msg=name)
    assert c.meta['model_dropped_effects'] == 'bump_stop,strut_friction'
    moved = max(np.max(np.abs(a.channels[n] - d.channels[n])) for n in a.channels)
    assert moved > 0.05  # m/s^2: friction and the stop are in the recording


def test_simulate_model_equals_the_core_model_stepped(tmp_path):
    """``simulate --model`` (noise-free) is the core model with effects on the scenario."""
    from ride7dof_ros.core import plant
    from ride7dof_ros.core.sensors import CHANNELS

    data = _good()
    data['effects'] += [{'name': 'sensor_lowpass', 'params': {'cutoff': 30.0, 'order': 2}},
                        {'name': 'sensor_delay', 'params': {'delay': 0.0125}},
                        {'name': 'imu_offset', 'params': {'x': 0.3, 'y': -0.1, 'z': 0.2}}]
    path = _write_yaml(tmp_path / 'model.yaml', data)
    assert cli.main(['simulate', 'left_bump', '--rate', '200', '--no-noise', '--out',
                     str(tmp_path / 'a'), '--model', str(path)]) == 0
    rec = read_recording(tmp_path / 'a')
    model = load_model(path)
    config = model.plant_config()
    assert config.lowpass == (30.0, 2.0, 'butterworth') and config.delay == 0.0125
    scenario = load_scenario('left_bump')
    time = np.arange(len(rec.time)) / 200.0
    road = scenario.wheel_heights(time, model.vehicle.wheelbase)
    forces = scenario.forces(time)
    batch = plant.simulate(config, 1.0 / 200.0, road, forces)
    np.testing.assert_allclose(rec.matrix(CHANNELS), batch, rtol=0, atol=1e-9)


def test_simulate_refuses_an_effect_that_cannot_run_in_real_time(tmp_path):
    """The tire enveloping looks at the road ahead: exit 2, one line saying why."""
    data = _good()
    data['effects'].append({'name': 'tire_enveloping', 'params': {
        'cam_half_length': 0.15, 'cam_half_height': 0.1, 'footprint': 0.1}})
    path = _write_yaml(tmp_path / 'model.yaml', data)
    done = _cli('simulate', 'left_bump', '--rate', '200', '--out', str(tmp_path / 'a'),
                '--model', str(path))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert 'tire_enveloping' in lines[0] and 'road ahead' in lines[0]
    assert not (tmp_path / 'a').exists()


def test_gap_vehicle_refuses_a_model_with_effects(tmp_path):
    """``gap --vehicle`` with a model that has effects: exit 2 before reading recordings."""
    path = _write_yaml(tmp_path / 'model.yaml', _good())
    done = _cli('gap', '--train', str(tmp_path / 'x'), '--holdout', str(tmp_path / 'y'),
                '--out', str(tmp_path / 'out'), '--vehicle', str(path))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and 'bump_stop' in lines[0], done.stderr


@pytest.fixture(scope='module')
def stiff_tire_recordings(tmp_path_factory):
    """Return two emulated recordings of a car with a three times stiffer tire."""
    tmp = tmp_path_factory.mktemp('validate')
    paths = []
    for scenario, seed in (('left_bump', 11), ('step', 12)):
        path = tmp / scenario
        write_recording(emulate(load_scenario(scenario), ['parameter:kt:scale=3'],
                                rate_hz=500.0, seed=seed), path)
        paths.append(path)
    return tmp, paths


def test_validate_true_model_within_noise_nominal_beyond(stiff_tire_recordings, tmp_path,
                                                         capsys):
    """The true tire rate is within 1.5 x the noise floor, the nominal one is not."""
    import json

    _, paths = stiff_tire_recordings
    true = _write_yaml(tmp_path / 'true.yaml', {'vehicle': {'kt': 69000.0}})
    code = cli.main(['validate', '--model', str(true), *map(str, paths), '--json',
                     str(tmp_path / 'true.json')])
    assert code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and all('within 1.5 x' in line for line in lines), lines
    result = json.loads((tmp_path / 'true.json').read_text())
    assert result['model_sha256'] == hashlib.sha256(true.read_bytes()).hexdigest()
    for entry in result['recordings']:
        assert entry['within'] and entry['nrmse'] <= 1.5 * entry['floor']
        assert set(entry['channels']) >= {'unsprung_fl', 'sprung_fl', 'imu_az'}
    code = cli.main(['validate', '--model', str(CONFIG / 'vehicle_nominal.yaml'),
                     *map(str, paths), '--json', str(tmp_path / 'nominal.json')])
    assert code == 0
    nominal = json.loads((tmp_path / 'nominal.json').read_text())
    for entry, good in zip(nominal['recordings'], result['recordings']):
        assert not entry['within'] and entry['nrmse'] > 5.0 * good['nrmse']
        where = entry['localization']
        assert where['beyond_noise'] and where['summary']
        for key in ('channels', 'bands', 'windows'):
            assert abs(sum(where[key].values()) - 1.0) < 1e-6, key


def test_validate_scores_effects_and_refuses_a_layout_mismatch(stiff_tire_recordings,
                                                               tmp_path):
    """
    A model with effects is scored with them; another layout: exit 2, one line naming it.

    The recordings have no bump stop: a stop that engages (clearance 0) makes the score worse
    than the same vehicle without it, and ``--linear-only`` drops it (with a warning).
    """
    import json

    _, paths = stiff_tire_recordings
    data = _good()
    data['effects'][0]['params'].update(clearance=0.0, force_at_1cm=5000.0)
    model = _write_yaml(tmp_path / 'model.yaml', data)
    scores = {}
    for key, extra in (('effects', ()), ('linear', ('--linear-only',))):
        done = _cli('validate', '--model', str(model), str(paths[0]), '--json',
                    str(tmp_path / f'{key}.json'), *extra)
        assert done.returncode == 0, done.stderr
        assert ('warning' in done.stderr) == bool(extra), done.stderr
        scores[key] = json.loads((tmp_path / f'{key}.json').read_text())
    assert scores['linear']['dropped_effects'] == ['bump_stop']
    assert scores['effects']['dropped_effects'] == []
    assert (scores['effects']['recordings'][0]['nrmse']
            > 2.0 * scores['linear']['recordings'][0]['nrmse'])
    done = _cli('validate', '--model', str(CONFIG / 'rig_quarter.yaml'), str(paths[0]))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and 'vehicle.layout' in lines[0], done.stderr
