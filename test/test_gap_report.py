# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""The gap report: report.json keys and types, a self-contained report.html, no overwrite."""

from __future__ import annotations

import base64
import dataclasses
import json
import re

import pytest

from ride7dof_ros.core.scenario import load_scenario
from ride7dof_ros.core.sensors import CHANNELS, SensorNoise
from ride7dof_ros.core.simulation import simulate
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis.pipeline import Ambiguity, diagnose
from ride7dof_ros.diagnosis.report import jsonable, write_report
from ride7dof_ros.errors import DiagnosisError

NOMINAL = VehicleParams()
TRUE = NOMINAL.with_changes(iyy=4300.0)
INTERFACE_RANKING = ('effect', 'params', 'train_nrmse_before', 'train_nrmse_after',
                     'holdout_nrmse_before', 'holdout_nrmse_after')


@pytest.fixture(scope='module')
def result():
    """Return the diagnosis of recordings of a vehicle with a pitch inertia error."""
    train = [simulate(load_scenario('paper_pitch_test'), TRUE, rate_hz=500.0,
                      noise=SensorNoise(seed=s)) for s in (1, 2)]
    holdout = [simulate(load_scenario('step'), TRUE, rate_hz=500.0, noise=SensorNoise(seed=3))]
    return diagnose(train, holdout, train_names=['pitch-1', 'pitch-2'],
                    holdout_names=['step-3'], params=NOMINAL,
                    candidates=['parameter:iyy', 'sensor_delay', 'anti_roll_bar'])


@pytest.fixture(scope='module')
def written(result, tmp_path_factory):
    """Write the report once; return its directory and the returned mapping."""
    out = tmp_path_factory.mktemp('gap') / 'report'
    return out, write_report(out, result)


def _strict(text):
    return json.loads(text, parse_constant=lambda name: pytest.fail(f'non-JSON {name}'))


def test_report_json_has_the_interface_keys(written):
    """report.json carries verdict, ranking and localization of the INTERFACE types."""
    out, report = written
    data = _strict((out / 'report.json').read_text())
    assert data == report
    assert data['verdict'] == ['parameter:iyy']
    assert all(isinstance(entry, dict) and set(INTERFACE_RANKING) <= set(entry)
               for entry in data['ranking'])
    assert all(isinstance(data['ranking'][0][k], float) for k in INTERFACE_RANKING[2:])
    # Symmetric bumps do not roll the body: the bar is not fitted, its keys are null.
    bar = next(entry for entry in data['ranking'] if entry['effect'] == 'anti_roll_bar')
    assert bar['train_nrmse_after'] is None and bar['identifiable'] is False
    loc = data['localization']
    for key in ('channels', 'bands', 'windows'):
        assert isinstance(loc[key], dict) and loc[key]
        assert all(isinstance(k, str) and isinstance(v, float) for k, v in loc[key].items())
        assert sum(loc[key].values()) == pytest.approx(1.0)
    assert all(re.fullmatch(r'[\d.]+-[\d.]+ Hz', label) for label in loc['bands'])
    assert 'rear impact' in loc['windows']


def test_report_json_has_errors_per_recording_and_extras(written):
    """Before/after errors per recording and channel, noise floor, versions and inputs."""
    _, data = written
    errors = data['errors']
    assert [e['name'] for e in errors['train']] == ['pitch-1', 'pitch-2']
    assert [e['name'] for e in errors['holdout']] == ['step-3']
    for entry in errors['train'] + errors['holdout']:
        assert entry['after'] < entry['before']
        assert set(entry['channels']) == set(CHANNELS)
    assert errors['holdout_pooled']['shrink'] > 0
    # The fitted model is the true vehicle: what is left is noise.
    assert errors['holdout_pooled']['excess_shrink'] > 0.9
    assert set(data['noise_floor']) == set(CHANNELS)
    assert list(data['unidentifiable']) == ['anti_roll_bar']
    assert 'roll' in data['unidentifiable']['anti_roll_bar']
    assert data['versions']['ride7dof_ros'] and data['inputs']['train'] == ['pitch-1', 'pitch-2']
    assert any('%' in line for line in data['summary'])
    # The fitted model is the true vehicle: nothing beyond noise remains.
    assert data['remaining_localization']['beyond_noise'] is False


def test_report_html_is_self_contained_with_images(written):
    """report.html embeds PNG figures and refers to no external file or script."""
    out, _ = written
    text = (out / 'report.html').read_text()
    # Outside the embedded images (base64 may spell anything) no URL and no script.
    markup = re.sub(r'base64,[A-Za-z0-9+/=]+', 'base64,', text).lower()
    assert '<script' not in markup and '<link' not in markup
    assert 'http' not in markup and 'url(' not in markup
    sources = re.findall(r'src="([^"]*)"', text)
    assert len(sources) >= 4
    assert all(src.startswith('data:image/png;base64,') for src in sources)
    png = base64.b64decode(sources[0].split(',', 1)[1])
    assert png[:8] == b'\x89PNG\r\n\x1a\n'
    for section in ('Verdict', 'Where the gap lies', 'Residual spectra', 'Candidate ranking',
                    'Errors before and after'):
        assert section in text
    assert 'parameter:iyy' in text and 'pitch-2' in text


def test_existing_report_is_kept_unless_forced(written, result):
    """A second report into the same directory is refused, and written with force."""
    out, _ = written
    before = (out / 'report.json').read_text()
    with pytest.raises(DiagnosisError, match='--force'):
        write_report(out, result)
    assert (out / 'report.json').read_text() == before
    write_report(out, result, force=True)
    assert _strict((out / 'report.json').read_text())['verdict'] == ['parameter:iyy']


def test_jsonable_converts_numpy_and_non_finite():
    """Numpy scalars and arrays become JSON numbers and lists; NaN and inf become null."""
    import numpy as np

    value = jsonable({'a': np.float64(1.5), 'b': np.arange(3), 'c': (np.nan, np.inf),
                      'd': np.bool_(True)})
    assert value == {'a': 1.5, 'b': [0, 1, 2], 'c': [None, None], 'd': True}
    json.dumps(value, allow_nan=False)


def test_report_html_tables_steps_fitted_values_and_ambiguities(result, tmp_path):
    """Steps as a table (no JSON dump), fitted values in SI beside nominal, ambiguities."""
    amb = Ambiguity(('parameter:kt', 'tire_damping'), 'both remove 90 % of the holdout error',
                    'an ISO 8608 road at 15 m/s or more')
    report = write_report(tmp_path / 'r', dataclasses.replace(result, ambiguities=(amb,)))
    text = (tmp_path / 'r' / 'report.html').read_text()
    assert 'Selection steps' in text and '&quot;tried&quot;' not in text and '"tried"' not in text
    steps = text[text.index('Selection steps'):]
    assert '<table>' in steps and 'accepted into the model' in steps
    fitted = text[text.index('Fitted values'):]
    # Bumps carry no absolute mass reference: the inertia is given under the nominal masses.
    scale = report['effect_params']['parameter:iyy']['scale']
    iyy = report['effect_params']['parameter:iyy']['iyy']
    assert iyy == pytest.approx(3300.0 * scale)
    assert f'{iyy:.4g} kg m^2' in fitted and '3300 kg m^2' in fitted
    assert 'cannot tell apart' in text and 'an ISO 8608 road at 15 m/s or more' in text
    assert report['ambiguities'] == [amb.to_dict()]
