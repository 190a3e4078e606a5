# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Tests of importing drop tests: gzip-compressed files, ``start`` and ``equilibrium: settled``.

The first part runs on files written here (synthetic drop tests with a known release instant
and equilibrium). The second imports real drop tests of a roll-plane half-car rig
(``../shared/data/halfcar_rig/``, beside the repository; skipped when absent) end to end with
``ride7dof import`` and the maps of ``examples/halfcar_rig/``, and checks the recordings with
the independent ``mcap`` + ``mcap_ros2`` readers and against the raw files, read here with
``gzip`` and numpy alone.
"""

from __future__ import annotations

import contextlib
import gzip
import io
from pathlib import Path

import numpy as np
import pytest
import yaml

from ride7dof_ros import cli
from ride7dof_ros.errors import ImportDataError
from ride7dof_ros.io.importer import (
    RELEASE_NOISE_FLOORS,
    Series,
    detect_release,
    import_map,
    load_map,
    settled_value,
)
from ride7dof_ros.io.readers import open_measured

ROOT = Path(__file__).resolve().parents[1]
RIG_DATA = ROOT.parent / 'shared' / 'data' / 'halfcar_rig'
MAPS = ROOT / 'examples' / 'halfcar_rig'

#: The synthetic drop: source rate, release instant, held and settled positions (m).
RATE = 5000.0
T0 = 0.4213
HELD = {'disp_sprung_q': 0.0412, 'disp_unsprung_q': 0.0031}
SETTLED = {'disp_sprung_q': 0.0105, 'disp_unsprung_q': 0.0011}


def _drop(t: np.ndarray, held: float, settled: float, omega: float, zeta: float) -> np.ndarray:
    """Return a free response from rest at ``held``, released at T0, ringing to ``settled``."""
    s = np.clip(t - T0, 0.0, None)
    sigma, wd = zeta * omega, omega * np.sqrt(1 - zeta ** 2)
    ring = np.cos(wd * s) + sigma / wd * np.sin(wd * s)
    return settled + (held - settled) * np.exp(-sigma * s) * ring


def _drop_columns(duration: float = 4.0, seed: int = 3) -> tuple[np.ndarray, dict]:
    """Time (s) and mm columns of a quarter-car drop: Gaussian noise and a hum on the body."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * RATE)) / RATE
    body = _drop(t, HELD['disp_sprung_q'], SETTLED['disp_sprung_q'], 2 * np.pi * 1.4, 0.12)
    wheel = _drop(t, HELD['disp_unsprung_q'], SETTLED['disp_unsprung_q'], 2 * np.pi * 1.4, 0.12)
    body = body + 4e-6 * rng.standard_normal(len(t)) + 1e-5 * np.sin(2 * np.pi * 47.0 * t)
    wheel = wheel + 1e-6 * rng.standard_normal(len(t))
    return t, {'body': 1e3 * body, 'wheel': 1e3 * wheel}


def _write_csv(path: Path, t: np.ndarray, cols: dict, compress: bool) -> None:
    lines = ['Time (s),Body (mm),Wheel (mm)']
    lines += [f'{a:.6f},{b:.6f},{c:.6f}' for a, b, c in zip(t, cols['body'], cols['wheel'])]
    text = '\n'.join(lines) + '\n'
    if compress:
        path.write_bytes(gzip.compress(text.encode()))
    else:
        path.write_text(text)


def _map(folder: Path, file: str, **top) -> Path:
    (folder / 'rig.yaml').write_text(yaml.safe_dump({'vehicle': {'layout': 'quarter'}}))
    data = {'vehicle': 'rig.yaml', 'rate': 500, 'no_road': True, **top, 'sources': [{
        'file': file, 'time': 0, 'channels': {
            'disp_sprung_q': {'column': 1, 'scale': 0.001},
            'disp_unsprung_q': {'column': 2, 'scale': 0.001}}}]}
    path = folder / 'map.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# -- gzip -------------------------------------------------------------------------------------

def test_gzip_text_and_lvm_read_as_their_uncompressed_files(tmp_path):
    t, cols = _drop_columns(0.2)
    _write_csv(tmp_path / 'run.csv', t, cols, compress=False)
    _write_csv(tmp_path / 'run.csv.gz', t, cols, compress=True)
    plain, packed = open_measured(tmp_path / 'run.csv'), open_measured(tmp_path / 'run.csv.gz')
    assert packed.format == 'text'
    for key in (0, 'Body', 2):
        np.testing.assert_array_equal(packed.column(key).values, plain.column(key).values)
    assert packed.column('Body').unit == 'mm'
    text = ('LabVIEW Measurement\t\nSeparator\tTab\nDecimal_Separator\t.\nX_Columns\tOne\n'
            '***End_of_Header***\t\n\nChannels\t1\t\nY_Unit_Label\tmm\t\n***End_of_Header***\t\n'
            'X_Value\tDisp\tComment\n0.0\t1.5\tnote\n0.5\t2.5\n1.0\t3.5\n')
    (tmp_path / 'a.lvm.gz').write_bytes(gzip.compress(text.encode('cp1252')))
    column = open_measured(tmp_path / 'a.lvm.gz').column('Disp')
    np.testing.assert_array_equal(column.values, [1.5, 2.5, 3.5])
    np.testing.assert_array_equal(column.time, [0.0, 0.5, 1.0])
    assert column.unit == 'mm'


@pytest.mark.parametrize('name,content,message', [
    ('run.csv.gz', b'time,x\n0,1\n1,2\n', 'not a gzip file'),
    ('run.csv.gz', gzip.compress(b'time,x\n0,1\n1,2\n' * 50, mtime=0)[:40], 'cannot decompress'),
    ('run.mat.gz', gzip.compress(b'x', mtime=0), 'decompress it first'),
    ('run.gz', gzip.compress(b'x', mtime=0), "unknown file format ''"),
])
def test_bad_gzip_files_are_refused_with_one_line(tmp_path, name, content, message):
    (tmp_path / name).write_bytes(content)
    with pytest.raises(ImportDataError, match=message) as err:
        open_measured(tmp_path / name)
    assert str(tmp_path / name) in str(err.value) and '\n' not in str(err.value)


# -- start and equilibrium --------------------------------------------------------------------

def test_start_at_a_time_drops_the_samples_before_and_rebases_time(tmp_path):
    t, cols = _drop_columns(1.0)
    _write_csv(tmp_path / 'run.csv.gz', t, cols, compress=True)
    whole = import_map(_map(tmp_path, 'run.csv.gz'))
    cut = import_map(_map(tmp_path, 'run.csv.gz', start=0.3011))
    k = 150  # the last 500 Hz grid point at or before 0.3011 s is 0.300 s
    assert cut.origin == pytest.approx(0.3) and cut.dropped == pytest.approx(0.3)
    assert cut.time[0] == 0.0 and len(cut.time) == len(whole.time) - k
    np.testing.assert_allclose(cut.time, whole.time[k:] - whole.time[k], atol=1e-12)
    for name in HELD:
        # the same samples, now measured from the new first one, which is kept as initial_*
        full = whole.channels[name] + whole.initial[name]
        assert cut.initial[name] == pytest.approx(full[k], abs=1e-12)
        np.testing.assert_allclose(cut.channels[name], full[k:] - full[k], atol=1e-12)


def test_release_found_within_the_documented_lag_of_the_true_instant():
    t, cols = _drop_columns(2.0)
    series = [Series('disp_sprung_q', 'body', t, 1e-3 * cols['body']),
              Series('disp_unsprung_q', 'wheel', t, 1e-3 * cols['wheel'])]
    release = detect_release(series)
    omega = 2 * np.pi * 1.4
    lags = []
    for name, found in release['channels'].items():
        assert found['held'] == pytest.approx(HELD[name], abs=3 * found['noise'])
        # from rest the fall is (held - settled) omega^2 s^2 / 2 at first
        accel = (HELD[name] - SETTLED[name]) * omega ** 2
        # the fall reaches k noise floors after sqrt(2 k sigma / a), the documented lag; noise
        # up to 3 sigma back towards the held value holds it in the band until k + 3 floors
        lags.append(np.sqrt(2 * (RELEASE_NOISE_FLOORS + 3) * found['noise'] / accel))
    # the hum (10 um) and noise never pass for a release: nothing before the true instant
    assert T0 - 1 / RATE <= release['time'] <= T0 + min(lags) + 1 / RATE
    assert release['time'] == min(v['time'] for v in release['channels'].values())


def test_release_and_settled_equilibrium_through_the_map(tmp_path):
    t, cols = _drop_columns(4.0)
    _write_csv(tmp_path / 'run.csv.gz', t, cols, compress=True)
    data = import_map(_map(tmp_path, 'run.csv.gz', start='release', equilibrium='settled'))
    # the last grid point at or before the release, which lags T0 as the test above allows
    assert data.origin <= data.release['time'] < data.origin + 0.002
    assert T0 - 0.002 - 1e-9 <= data.origin <= T0 + 0.009
    assert data.origin == pytest.approx(2e-3 * round(data.origin / 2e-3), abs=1e-9)
    for name in HELD:
        # still ringing at the end (a tail of 4 % of the drop): whole periods of the tail give
        # the settled value within a tenth of what still rings there (the decay over a period)
        tail = data.channels[name][-len(data.time) // 4:]
        ringing = 0.5 * float(np.max(tail) - np.min(tail))
        assert data.equilibrium[name] == pytest.approx(SETTLED[name], abs=0.12 * ringing)
        # the start is the true position there less that (the hum and noise: 15 um)
        truth = _drop(np.array([data.origin]), HELD[name], SETTLED[name], 2 * np.pi * 1.4, 0.12)
        assert data.initial[name] == pytest.approx(truth[0] - data.equilibrium[name], abs=3e-5)
        assert data.channels[name][0] == 0.0
        assert abs(settled_value(data.channels[name] + data.initial[name])) < 1e-12


def test_settled_value_of_a_ringing_and_of_a_settled_tail():
    t = np.arange(0, 10, 0.002)
    ringing = 0.5 + 0.1 * np.exp(-0.1 * t) * np.sin(2 * np.pi * 0.7 * t)
    assert settled_value(ringing) == pytest.approx(0.5, abs=2e-3)
    assert np.mean(ringing[-len(t) // 4:]) != pytest.approx(0.5, abs=2e-3)  # a plain mean errs
    flat = np.full(len(t), -0.25) + 1e-6 * np.random.default_rng(1).standard_normal(len(t))
    assert settled_value(flat) == pytest.approx(-0.25, abs=1e-6)


@pytest.mark.parametrize('top,message', [
    ({'start': 'later'}, "start: must be a time \\(s\\) or 'release'"),
    ({'start': True}, 'start: must be a finite number'),
    ({'equilibrium': 'final'}, "equilibrium: must be 'settled'"),
])
def test_bad_start_and_equilibrium_keys_are_named(tmp_path, top, message):
    t, cols = _drop_columns(0.2)
    _write_csv(tmp_path / 'run.csv', t, cols, compress=False)
    with pytest.raises(ImportDataError, match=message):
        load_map(_map(tmp_path, 'run.csv', **top))


def test_start_outside_the_data_or_no_release_is_refused(tmp_path):
    t, cols = _drop_columns(1.0)
    _write_csv(tmp_path / 'run.csv', t, cols, compress=False)
    with pytest.raises(ImportDataError, match='start 5 s at 5 s lies outside the span'):
        import_map(_map(tmp_path, 'run.csv', start=5))
    still = {'body': np.full(len(t), 41.2) + 0.001 * np.sin(40 * t), 'wheel': np.full(len(t), 3.1)}
    _write_csv(tmp_path / 'still.csv', t, still, compress=False)
    with pytest.raises(ImportDataError, match='leaves its held value by more than 5 noise'):
        import_map(_map(tmp_path, 'still.csv', start='release'))


def test_settled_equilibrium_refuses_an_offset_of_its_own(tmp_path):
    t, cols = _drop_columns(0.2)
    _write_csv(tmp_path / 'run.csv', t, cols, compress=False)
    path = _map(tmp_path, 'run.csv', equilibrium='settled')
    data = yaml.safe_load(path.read_text())
    data['sources'][0]['channels']['disp_sprung_q']['offset'] = -0.01
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ImportDataError, match='disp_sprung_q give an offset of their own'):
        load_map(path)


# -- the real half-car rig --------------------------------------------------------------------

needs_rig = pytest.mark.skipif(not RIG_DATA.is_dir(),
                               reason=f'the half-car rig drop tests are not at {RIG_DATA} '
                                      f'(shared/ beside the repository)')


def _raw(path: Path) -> np.ndarray:
    """Return the numbers of a LabVIEW file, read with gzip and numpy: (N, 5) t and 4 mm."""
    lines = gzip.decompress(path.read_bytes()).decode('cp1252').splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith('X_Value')) + 1
    rows = [line.split('\t')[:5] for line in lines[first:] if line.strip()]
    return np.array(rows, dtype=float)


def _below_100hz(values: np.ndarray, rate: float) -> np.ndarray:
    """Return ``values`` low-passed at 100 Hz (4th-order Butterworth, forwards and back)."""
    from scipy.signal import butter, sosfiltfilt

    return sosfiltfilt(butter(4, 100.0, fs=rate, output='sos'), values)


def _onset(t: np.ndarray, mm: np.ndarray) -> float:
    """
    Return where a sprung LVDT's fall starts, by a quadratic fit of its first millimetres.

    Released from rest the fall is ``a (t - t0)^2 / 2``: its square root is linear in time.
    Fitted between 0.2 and 2 mm from the value held in the first 50 ms.
    """
    fall = np.abs(mm - np.median(mm[t < 0.05]))
    end = int(np.argmax(fall > 2.0))
    begin = int(np.flatnonzero(fall[:end] <= 0.2)[-1]) + 1
    slope, intercept = np.polyfit(t[begin:end], np.sqrt(fall[begin:end]), 1)
    return -intercept / slope


def _mcap_positions(folder: Path) -> tuple[dict, set]:
    """Every JointState position of a recording by mcap_ros2: name -> (stamps s, m); topics."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = folder.glob('*.mcap')
    series: dict[str, list] = {}
    topics = set()
    with mcap_file.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            topics.add(channel.topic)
            if schema.name == 'sensor_msgs/msg/JointState':
                for name, value in zip(msg.name, msg.position):
                    series.setdefault(name, []).append((message.log_time * 1e-9, value))
    return ({name: (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
             for name, rows in series.items()}, topics)


@needs_rig
@pytest.mark.parametrize('run', ['centre_damped_test_3_1_damped_1000',
                                 'lhs_damped_test_18_3_damped_1000',
                                 'lhs_undamped_test_16_2_undamped'])
def test_real_halfcar_drop_imported_end_to_end(tmp_path, run):
    from ride7dof_ros.io.recording import read_recording

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(['import', str(MAPS / f'map_{run}.yaml'), '--out', str(tmp_path / 'r')])
    assert code == 0 and 'half_roll' in out.getvalue() and 'no road' in out.getvalue()
    assert 'warning' not in out.getvalue()
    raw = _raw(RIG_DATA / f'{run}.lvm.gz')
    t = raw[:, 0]
    got, topics = _mcap_positions(tmp_path / 'r')
    assert '/road/wheel_heights' not in topics and '/actuator/forces' not in topics
    columns = {'disp_sprung_l': 1, 'disp_sprung_r': 2, 'disp_unsprung_l': 3,
               'disp_unsprung_r': 4}
    assert set(got) == set(columns)
    stamps = got['disp_sprung_l'][0]
    assert stamps[0] == 0.0
    np.testing.assert_allclose(np.diff(stamps), 0.002, atol=1e-9)  # 500 Hz
    trace = read_recording(tmp_path / 'r')
    assert trace.layout == 'half_roll' and trace.meta['no_road'] is True
    assert trace.meta['initial_state'] == 'measured'
    start = float(trace.meta['start_s'])
    # starts at the release that the sprung LVDTs' fall shows, within a few ms
    onset = min(_onset(t, raw[:, 1]), _onset(t, raw[:, 2]))
    assert abs(start - onset) < 0.005, (start, onset)
    # and lasts to the file's end: no sample lost but those before the start
    assert stamps[-1] == pytest.approx(t[-1] - start, abs=0.002)
    for name, j in columns.items():
        values = got[name][1]
        assert values[0] == 0.0
        # settled: the file's own last quarter, in m, is the equilibrium taken
        tail = raw[t >= t[-1] - 0.25 * (t[-1] - start), j] * 1e-3
        equilibrium = float(trace.meta[f'equilibrium_{name}'])
        assert equilibrium == pytest.approx(np.mean(tail), abs=2e-4 if 'centre' in run
                                            else 2e-5)
        # the first sample is the raw file's at the start, less that equilibrium
        first = float(np.interp(start, t, raw[:, j])) * 1e-3
        initial = float(trace.meta[f'initial_{name}'])
        assert initial == pytest.approx(first - equilibrium, abs=1e-4)
        # the values are the raw file's, in time and scale: the LVDTs carry 0.25 mm rms above
        # 200 Hz (rig vibration) that the decimation's anti-alias FIR removes, so both are
        # compared below 100 Hz (the same zero-phase Butterworth at either rate)
        low = np.interp(stamps + start, t, _below_100hz(raw[:, j], 5000.0)) * 1e-3 - first
        error = np.abs(_below_100hz(values, 500.0) - low)[50:-50]  # the filter's ends aside
        assert np.max(error) < 3e-5, (name, np.max(error))
    if run.startswith('lhs'):
        # a roll drop: lifted on the left, so the left body starts high, the right one lower
        left, right = (float(trace.meta[f'initial_disp_sprung_{c}']) for c in 'lr')
        assert left > 0.02 and left > 2 * abs(right)
