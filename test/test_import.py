# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Tests of ``ride7dof import``: every format round-tripped, the sample grid, a quarter-car rig.

Each format's file is written by the format's own library (``csv``, ``scipy.io.savemat``,
``h5py``, ``asammdf``; LVM, a text format without a Python writer, by hand after NI's
specification of LabVIEW's *Write to Measurement File*), imported, and compared with the values
written. The rig case emulates a quarter-car rig (its own ODE here, not the package's model),
writes its CSV files the way a rig's software does, imports them and reads the recording back
with the independent ``mcap`` + ``mcap_ros2`` readers.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ride7dof_ros import cli
from ride7dof_ros.errors import ImportDataError
from ride7dof_ros.io.importer import import_map, load_map, write_import
from ride7dof_ros.io.readers import open_measured

RATE = 500.0


def _write_map(folder: Path, sources: list, **top) -> Path:
    (folder / 'rig.yaml').write_text(yaml.safe_dump({'vehicle': {'layout': 'quarter'}}))
    data = {'vehicle': 'rig.yaml', **top, 'sources': sources}
    path = folder / 'map.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _signals(t: np.ndarray) -> dict[str, np.ndarray]:
    """Smooth test signals (m, N) of a quarter car's channels at times ``t``."""
    return {'road_q': 0.004 * np.sin(2 * np.pi * 1.3 * t),
            'disp_unsprung_q': 0.003 * np.sin(2 * np.pi * 2.1 * t + 0.3),
            'disp_sprung_q': 0.002 * np.sin(2 * np.pi * 0.7 * t + 1.0),
            'force_q': 0.8 * np.cos(2 * np.pi * 3.0 * t)}


def _check(imported, truth_at, tol: float, names=None) -> None:
    """Every channel equals ``truth_at(t)`` minus its first value, within ``tol``."""
    t = imported.time + imported.origin
    truth = truth_at(t)
    for name in names or imported.channels:
        expected = truth[name] - (truth[name][0] if name in imported.initial else 0.0)
        got = imported.channels[name]
        assert np.all(np.isfinite(got)), name
        np.testing.assert_allclose(got, expected, atol=tol, err_msg=name)


# -- delimited text ---------------------------------------------------------------------------

def _csv_text(rows, header, delimiter=',', decimal='.', quoting=csv.QUOTE_MINIMAL,
              preamble=()):
    out = io.StringIO()
    writer = csv.writer(out, delimiter=delimiter, quoting=quoting, lineterminator='\n')
    for line in preamble:
        writer.writerow(line)
    writer.writerow(header)
    for row in rows:
        cells = ['' if (isinstance(v, float) and math.isnan(v)) else f'{v:.9g}' for v in row]
        if decimal == ',':
            cells = [c.replace('.', ',') for c in cells]
        writer.writerow(cells)
    return out.getvalue()


@pytest.mark.parametrize('delimiter,decimal,suffix', [
    (',', '.', 'csv'), ('\t', '.', 'tsv'), (';', ',', 'csv'), (' ', '.', 'txt'),
    ('|', '.', 'txt')])
def test_delimited_text_round_trip(tmp_path, delimiter, decimal, suffix):
    t = np.arange(0, 2.0, 1 / RATE)
    sig = _signals(t)
    header = ['Time (s)', 'Road (m)', 'Wheel (m)', 'Body (m)', 'Force (N)']
    if delimiter == ' ':
        header = ['time', 'road', 'wheel', 'body', 'force']
    rows = np.column_stack([t, sig['road_q'], sig['disp_unsprung_q'], sig['disp_sprung_q'],
                            sig['force_q']])
    text = _csv_text(rows, header, delimiter, decimal, preamble=[['Rig 3', 'run 7']])
    if delimiter == ' ':
        text = '\n'.join('  '.join(line.split(' ')) for line in text.splitlines())
    (tmp_path / f'run.{suffix}').write_text(text)
    sources = [{'file': f'run.{suffix}', 'time': 0,
                'channels': {'road_q': {'column': 1}, 'disp_unsprung_q': {'column': header[2]},
                             'disp_sprung_q': 3, 'force_q': {'column': 4}}}]
    imported = import_map(_write_map(tmp_path, sources))
    assert imported.rate == RATE
    assert set(imported.resampling.values()) == {'copied'}
    assert imported.warnings == []
    _check(imported, _signals, 1e-9)


def test_quoted_headers_with_commas_units_and_three_time_columns(tmp_path):
    """Three time/value pairs, each with its own (offset) time column, and quoted headers."""
    n = 1000
    times = [np.arange(n) / RATE + shift for shift in (0.0, 0.0004, 0.0011)]
    sig = [_signals(times[0])['road_q'], _signals(times[1])['disp_unsprung_q'],
           _signals(times[2])['disp_sprung_q']]
    header = ['Time (s)', 'Road plate, absolute (mm)', 'Time (s)',
              'Tire plate, absolute (mm)', 'Time (s)', 'Body, absolute (mm)']
    rows = np.column_stack([times[0], 1e3 * sig[0] + 12.0, times[1], 1e3 * sig[1] + 40.0,
                            times[2], 1e3 * sig[2] + 95.0])
    (tmp_path / 'pos.csv').write_text(_csv_text(rows, header, quoting=csv.QUOTE_ALL))
    m = _write_map(tmp_path, [{'file': 'pos.csv', 'time': 0, 'channels': {
        'road_q': {'column': 'Road plate, absolute (mm)', 'scale': 0.001},
        'disp_unsprung_q': {'column': 'Tire plate, absolute', 'scale': 0.001, 'time': 2},
        'disp_sprung_q': {'column': 5, 'scale': 0.001, 'time': 4}}}])
    imported = import_map(m)
    assert imported.resampling == {'road_q': 'copied', 'disp_unsprung_q': 'cubic spline',
                                   'disp_sprung_q': 'cubic spline'}
    assert imported.origin == pytest.approx(0.002)  # the road's first sample in every span
    assert imported.initial['road_q'] == pytest.approx(
        0.012 + _signals(np.array([0.002]))['road_q'][0])
    _check(imported, _signals, 2e-7)
    # mapped with the first time column only (the INTERFACE example's form), it is warned of
    m = _write_map(tmp_path, [{'file': 'pos.csv', 'time': 0, 'channels': {
        'road_q': {'column': 1, 'scale': 0.001}, 'disp_unsprung_q': {'column': 3, 'scale': 1e-3},
        'disp_sprung_q': {'column': 5, 'scale': 0.001}}}])
    hints = [w for w in import_map(m).warnings if 'follows time column' in w]
    assert len(hints) == 2
    assert 'set time: 2 on disp_unsprung_q' in hints[0] and 'up to 0.0004' in hints[0]
    assert 'set time: 4 on disp_sprung_q' in hints[1]
    # the same header three times is refused by name, with the columns it could mean
    with pytest.raises(ImportDataError, match=r"pos.csv: column 'Time \(s\)': the header names "
                                              r'3 columns \(0, 2, 4\)'):
        open_measured(tmp_path / 'pos.csv').column('Time (s)')


@pytest.mark.parametrize('text,delimiter,decimal', [
    ('Time,Road,Body,\n0,0,0\n0.002,0.1,0.2\n', ',', '.'),  # trailing delimiter: header only
    ('Time\tRoad\tBody\n0\t0\t0\t\n0.002\t0.1\t0.2\t\n', '\t', '.'),  # data only
    ('"Time";"Road";"Body"\n"0,000";"0";"0"\n"0,002";"0,1";"0,2"\n', ';', ','),
    ('"Time","Road","Body"\n"0,000","0","0"\n"0,002","0,1","0,2"\n', ',', ','),
    ('# rig 3\nTime  Road  Body\n s  m  m\n0  0  0\n0.002  0.1  0.2\n', None, '.'),
])
def test_dialects(tmp_path, text, delimiter, decimal):
    (tmp_path / 'd.txt').write_text(text)
    measured = open_measured(tmp_path / 'd.txt')
    assert (measured.delimiter, measured.decimal) == (delimiter, decimal)
    np.testing.assert_allclose(measured.column('Body').values, [0.0, 0.2])
    assert measured.column('Time').values.tolist() == [0.0, 0.002]
    assert measured.values.shape == (2, 3)
    assert measured.column(2).name == 'Body'


def test_a_header_in_mm_without_a_scale_is_warned_about(tmp_path):
    t = np.arange(0, 1, 1 / RATE)
    rows = np.column_stack([t, 1e3 * _signals(t)['disp_sprung_q']])
    (tmp_path / 'a.csv').write_text(_csv_text(rows, ['t (ms)', 'Body (mm)']))
    m = _write_map(tmp_path, [{'file': 'a.csv', 'time': 0,
                               'channels': {'disp_sprung_q': {'column': 1}}}], no_road=True)
    imported = import_map(m)
    assert any('Body (mm)' not in w and 'set scale: 0.001' in w for w in imported.warnings)
    # the time column says ms: 1000 times faster than the numbers alone
    assert imported.rate == pytest.approx(RATE * 1000)


# -- LabVIEW LVM ------------------------------------------------------------------------------

def _lvm(t: np.ndarray, columns: dict[str, np.ndarray], x_columns: str = 'One',
         decimal: str = '.', segments: int = 1, sep: str = '\t') -> str:
    """Return a LabVIEW measurement file as Write to Measurement File writes it."""
    names = list(columns)
    k = len(names)

    def row(*cells):
        return sep.join(cells) + sep

    def num(v):
        text = f'{v:.9f}'
        return text.replace('.', ',') if decimal == ',' else text

    lines = ['LabVIEW Measurement\t', row('Writer_Version', '2'), row('Reader_Version', '2'),
             row('Separator', 'Tab' if sep == '\t' else 'Comma'),
             row('Decimal_Separator', decimal),
             row('Multi_Headings', 'Yes'), row('X_Columns', x_columns),
             row('Time_Pref', 'Relative'), row('Operator', 'rig'),
             row('Description', 'quarter-car rig, run 4'), row('Date', '2024/03/05'),
             row('Time', '14:03:12.5160000000000000'), '***End_of_Header***\t', '']
    for part in np.array_split(np.arange(len(t)), segments):
        dt = t[1] - t[0]
        lines += [row('Channels', str(k)), row('Samples', *[str(len(part))] * k),
                  row('Date', *['2024/03/05'] * k),
                  row('Time', *['14:03:12.5160000000000000'] * k),
                  row('Y_Unit_Label', *['m'] * k), row('X_Dimension', *['Time'] * k),
                  row('X0', *[f'{t[part[0]]:.16E}'] * k), row('Delta_X', *[num(dt)] * k),
                  '***End_of_Header***\t']
        if x_columns == 'One':
            lines.append(row('X_Value', *names, 'Comment'))
        elif x_columns == 'Multi':
            lines.append(row(*[c for n in names for c in ('X_Value', n)], 'Comment'))
        else:
            lines.append(row(*names, 'Comment'))
        for i in part:
            values = [num(columns[n][i]) for n in names]
            if x_columns == 'One':
                lines.append(row(num(t[i]), *values))
            elif x_columns == 'Multi':
                lines.append(row(*[c for v in values for c in (num(t[i]), v)]))
            else:
                lines.append(row(*values))
        lines.append('')
    return '\r\n'.join(lines) + '\r\n'


@pytest.mark.parametrize('x_columns,decimal,segments,sep', [
    ('One', '.', 1, '\t'), ('Multi', '.', 1, '\t'), ('No', '.', 1, '\t'), ('One', ',', 2, '\t'),
    ('Multi', '.', 2, ',')])
def test_lvm_round_trip(tmp_path, x_columns, decimal, segments, sep):
    t = np.arange(0, 2.0, 1 / RATE)
    sig = _signals(t)
    (tmp_path / 'run.lvm').write_text(_lvm(t, {'Road': sig['road_q'],
                                               'Body': sig['disp_sprung_q']},
                                           x_columns, decimal, segments, sep))
    imported = import_map(_write_map(tmp_path, [{'file': 'run.lvm', 'channels': {
        'road_q': 'Road', 'disp_sprung_q': 'Body'}}]))
    assert imported.rate == RATE
    _check(imported, _signals, 1e-8)
    measured = open_measured(tmp_path / 'run.lvm')
    assert measured.column('Body').unit == 'm'


# -- MATLAB MAT -------------------------------------------------------------------------------

def test_mat_v5_round_trip(tmp_path):
    from scipy.io import savemat

    t = np.arange(0, 2.0, 1 / RATE)
    sig = _signals(t)
    savemat(tmp_path / 'run.mat', {
        't': t[:, None], 'road': sig['road_q'],
        'data': np.column_stack([t, sig['disp_unsprung_q'], sig['force_q']]),
        'run1': {'body': sig['disp_sprung_q'], 'time': t}})
    imported = import_map(_write_map(tmp_path, [
        {'file': 'run.mat', 'time': 't', 'channels': {'road_q': 'road',
                                                      'disp_unsprung_q': 'data[:, 1]',
                                                      'force_q': 'data[:, 2]'}},
        {'file': 'run.mat', 'time': 'run1.time', 'channels': {'disp_sprung_q': 'run1.body'}}]))
    _check(imported, _signals, 1e-12)
    with pytest.raises(ImportDataError, match=r"run.mat: column 'data': has shape \(1000, 3\), "
                                              r'not a vector'):
        open_measured(tmp_path / 'run.mat').column('data')


def test_mat_v73_round_trip(tmp_path):
    """A v7.3 file as MATLAB writes it: HDF5 with a 512-byte header, arrays column-major."""
    import h5py

    t = np.arange(0, 2.0, 1 / RATE)
    sig = _signals(t)
    path = tmp_path / 'run73.mat'
    with h5py.File(path, 'w', userblock_size=512) as f:
        for name, value in (('t', t), ('road', sig['road_q'])):
            ds = f.create_dataset(name, data=value[None, :])  # MATLAB's N x 1 is (1, N) here
            ds.attrs['MATLAB_class'] = np.bytes_('double')
        ds = f.create_dataset('data', data=np.column_stack(
            [sig['disp_unsprung_q'], sig['disp_sprung_q']]).T)  # MATLAB N x 2
        ds.attrs['MATLAB_class'] = np.bytes_('double')
        group = f.create_group('run1')
        group.attrs['MATLAB_class'] = np.bytes_('struct')
        ds = group.create_dataset('force', data=sig['force_q'][None, :])
        ds.attrs['MATLAB_class'] = np.bytes_('double')
    header = b'MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Tue Mar  5 14:03:12 2024 HDF5'
    with path.open('r+b') as f:
        f.write(header.ljust(116) + b'\x00' * 8 + b'\x00\x02IM')
    imported = import_map(_write_map(tmp_path, [{'file': 'run73.mat', 'time': 't', 'channels': {
        'road_q': 'road', 'disp_unsprung_q': 'data[:, 0]', 'disp_sprung_q': 'data[:, 1]',
        'force_q': 'run1.force'}}]))
    _check(imported, _signals, 1e-12)
    with pytest.raises(ImportDataError, match="run73.mat: column 'run1': is a struct"):
        open_measured(path).column('run1')


# -- ASAM MDF4 --------------------------------------------------------------------------------

@pytest.mark.parametrize('version,suffix', [('4.10', 'mf4'), ('3.30', 'mdf')])
def test_mdf_round_trip_at_two_rates(tmp_path, version, suffix):
    """Positions at 1 kHz, the force at 500 Hz: the positions are decimated onto 500 Hz."""
    from asammdf import MDF, Signal

    fast = np.arange(0, 3.0, 1 / 1000.0)
    slow = np.arange(0, 3.0, 1 / RATE)
    sig_fast, sig_slow = _signals(fast), _signals(slow)
    mdf = MDF(version=version)
    mdf.append([Signal(sig_fast['road_q'], fast, name='RoadPlate', unit='m'),
                Signal(sig_fast['disp_sprung_q'], fast, name='BodyPos', unit='m')],
               comment='positions')
    mdf.append([Signal(sig_slow['force_q'], slow, name='ForceCmd', unit='N')], comment='cmd')
    mdf.save(tmp_path / f'run.{suffix}', overwrite=True)
    mdf.close()
    imported = import_map(_write_map(tmp_path, [{'file': f'run.{suffix}', 'channels': {
        'road_q': 'RoadPlate', 'disp_sprung_q': 'BodyPos',
        'force_q': {'column': 'ForceCmd', 'time': 'time'}}}]))
    assert imported.rate == 1000.0
    # the map may set the rate below the fastest source's
    imported = import_map(_write_map(tmp_path, [{'file': f'run.{suffix}', 'channels': {
        'road_q': 'RoadPlate', 'disp_sprung_q': 'BodyPos', 'force_q': 'ForceCmd'}}],
        rate=RATE))
    assert imported.resampling['road_q'] == 'anti-alias FIR + copied'
    assert imported.resampling['force_q'] == 'copied'
    t = imported.time + imported.origin
    for name in ('road_q', 'disp_sprung_q'):  # to the ends: the filter pads by odd reflection
        expected = _signals(t)[name] - _signals(t)[name][0]
        np.testing.assert_allclose(imported.channels[name], expected, atol=2e-7)


# -- the grid ---------------------------------------------------------------------------------

def test_decimation_does_not_alias(tmp_path):
    """
    A 900 Hz tone at 4 kHz folds to 100 Hz when every 8th sample is taken; the import removes it.

    The test checks its own power to fail: plain subsampling keeps the 100 Hz alias.
    """
    t = np.arange(0, 4.0, 1 / 4000.0)
    wanted = 0.002 * np.sin(2 * np.pi * 10.0 * t)
    tone = 0.001 * np.sin(2 * np.pi * 900.0 * t)
    fast = np.column_stack([t, wanted + tone])
    slow_t = np.arange(0, 4.0, 1 / RATE)
    (tmp_path / 'fast.csv').write_text(_csv_text(fast, ['t', 'body']))
    (tmp_path / 'slow.csv').write_text(_csv_text(np.column_stack([slow_t, 0 * slow_t]),
                                                 ['t', 'road']))
    imported = import_map(_write_map(tmp_path, [
        {'file': 'slow.csv', 'time': 0, 'channels': {'road_q': 1}},
        {'file': 'fast.csv', 'time': 0, 'channels': {'disp_sprung_q': {'column': 1,
                                                                       'zero': False}}}]))
    assert imported.rate == 4000.0  # the fastest source, unless the map says otherwise
    imported = import_map(_write_map(tmp_path, [
        {'file': 'slow.csv', 'time': 0, 'channels': {'road_q': 1}},
        {'file': 'fast.csv', 'time': 0, 'channels': {'disp_sprung_q': {'column': 1,
                                                                       'zero': False}}}],
        rate=RATE))
    got = imported.channels['disp_sprung_q']
    assert imported.resampling['disp_sprung_q'] == 'anti-alias FIR + copied'

    def alias_amplitude(x):
        spectrum = np.abs(np.fft.rfft(x[200:-200] * np.hanning(len(x) - 400)))
        freqs = np.fft.rfftfreq(len(x) - 400, 1 / RATE)
        band = (freqs > 90) & (freqs < 110)
        return spectrum[band].max() / spectrum[(freqs > 5) & (freqs < 15)].max() * 0.002

    plain = (wanted + tone)[::8]
    assert alias_amplitude(plain) > 5e-4  # plain subsampling: the tone at full size, at 100 Hz
    assert alias_amplitude(got) < 2e-6  # 60 dB down
    inner = slice(100, -100)
    np.testing.assert_allclose(got[inner], (0.002 * np.sin(2 * np.pi * 10.0 * slow_t))[inner],
                               atol=5e-6)


def test_a_drifting_clock_is_followed(tmp_path):
    """A DAQ whose 1 kHz clock runs 0.05 % fast: decimated by its own stamps, no phase drift."""
    t = np.arange(0, 20.0, 1 / 1000.5)
    body = 0.002 * np.sin(2 * np.pi * 2.0 * t)
    road_t = np.arange(0, 20.0, 1 / RATE)
    (tmp_path / 'body.csv').write_text(_csv_text(np.column_stack([t, body]), ['t', 'z']))
    (tmp_path / 'road.csv').write_text(_csv_text(np.column_stack([road_t, 0 * road_t]),
                                                 ['t', 'z']))
    imported = import_map(_write_map(tmp_path, [
        {'file': 'road.csv', 'time': 0, 'channels': {'road_q': 1}},
        {'file': 'body.csv', 'time': 0, 'channels': {'disp_sprung_q': {'column': 1,
                                                                       'zero': False}}}],
        rate=RATE))
    assert imported.resampling['disp_sprung_q'] == 'anti-alias FIR + cubic spline'
    truth = 0.002 * np.sin(2 * np.pi * 2.0 * (imported.time + imported.origin))
    np.testing.assert_allclose(imported.channels['disp_sprung_q'][100:-100], truth[100:-100],
                               atol=2e-6)


def test_gaps_and_nan_stay_visible(tmp_path):
    """Missing rows and a NaN cell are NaN on the grid, reported, never interpolated across."""
    t = np.arange(0, 2.0, 1 / RATE)
    sig = _signals(t)
    rows = np.column_stack([t, sig['road_q'], sig['disp_sprung_q']])
    rows[300, 2] = np.nan
    rows = np.delete(rows, np.arange(500, 520), axis=0)  # 20 rows lost: a gap in time
    (tmp_path / 'g.csv').write_text(_csv_text(rows, ['t', 'road', 'body']))
    # the other source (and so the grid) is offset by 0.7 samples: interpolated, still NaN
    shifted = t + 0.7 / RATE
    rows2 = np.column_stack([shifted, _signals(shifted)['force_q']])
    (tmp_path / 'f.csv').write_text(_csv_text(rows2, ['t', 'force']))
    for first in ('g.csv', 'f.csv'):
        sources = [{'file': 'g.csv', 'time': 0, 'channels': {'road_q': 1, 'disp_sprung_q': 2}},
                   {'file': 'f.csv', 'time': 0, 'channels': {'force_q': 1}}]
        if first == 'f.csv':
            sources.reverse()
        imported = import_map(_write_map(tmp_path, sources))
        body = imported.channels['disp_sprung_q']
        grid_t = imported.time + imported.origin
        nan_t = grid_t[np.isnan(body)]
        # nothing between the samples around the NaN and around the 20 lost rows
        near_nan = (nan_t > t[299]) & (nan_t < t[301])
        in_gap = (nan_t > t[499]) & (nan_t < t[520])
        assert np.all(near_nan | in_gap)
        expected_nan = np.sum((grid_t > t[499]) & (grid_t < t[520])) + np.sum(
            (grid_t > t[299]) & (grid_t < t[301]))
        assert np.sum(np.isnan(body)) == expected_nan >= 21
        gaps = [g for g in imported.gaps if g['channel'] == 'disp_sprung_q']
        assert len(gaps) == 2 and sum(g['samples'] for g in gaps) == expected_nan
        assert any('disp_sprung_q has' in w and 'kept as NaN' in w for w in imported.warnings)
        assert np.all(np.isfinite(imported.channels['force_q']))


def test_cubic_interpolation_of_an_offset_grid(tmp_path):
    """Half a sample off: a 50 Hz sine (a tenth of the rate) within 0.05 % of its amplitude."""
    t = np.arange(0, 2.0, 1 / RATE)
    half = t + 0.5 / RATE
    (tmp_path / 'a.csv').write_text(_csv_text(np.column_stack([t, 0 * t]), ['t', 'road']))
    (tmp_path / 'b.csv').write_text(_csv_text(
        np.column_stack([half, np.sin(2 * np.pi * 50 * half)]), ['t', 'acc']))
    imported = import_map(_write_map(tmp_path, [
        {'file': 'a.csv', 'time': 0, 'channels': {'road_q': 1}},
        {'file': 'b.csv', 'time': 0, 'channels': {'sprung_q': 1}}]))
    grid_t = imported.time + imported.origin
    err = imported.channels['sprung_q'] - np.sin(2 * np.pi * 50 * grid_t)
    assert imported.resampling['sprung_q'] == 'cubic spline'
    assert np.max(np.abs(err[5:-5])) < 5e-4
    assert np.max(np.abs(err[5:-5])) > 1e-6  # interpolated, not copied


# -- errors -----------------------------------------------------------------------------------

@pytest.mark.parametrize('change,message', [
    ({'channels': {'road_q': 1, 'disp_sprung_q': 9}},
     r'run.csv: column 9: no such column: the file has 3 columns \(0 to 2\)'),
    ({'channels': {'road_q': 1, 'disp_sprung_q': 'Bdy'}},
     r"run.csv: column 'Bdy': no column has this header; headers: 'Body \(m\)', 'Road \(m\)', "
     r"'Time \(s\)'"),
    ({'channels': {'road_q': 1, 'sprung_fl': 2}},
     r'map.yaml: sources\[0\].channels: unknown key\(s\) sprung_fl'),
    ({'channels': {'disp_sprung_q': 2}},
     r'map.yaml: sources: map no road_q: the road under every tire is needed \(set no_road'),
    ({'channels': {'road_q': 1}}, r'map.yaml: sources: map no sensor channel'),
    ({'time': 'Tme'}, r"run.csv: column 'Tme': no column has this header"),
    ({'channels': {'road_q': 1, 'disp_sprung_q': {'column': 2, 'scale': 'x'}}},
     r"sources\[0\].channels.disp_sprung_q.scale: must be a finite number, got 'x'"),
    ({'file': 'none.csv'}, r'none.csv: no such file'),
    ({'file': 'run.xlsx'}, r"run.xlsx: unknown file format '.xlsx'"),
])
def test_bad_maps_name_the_key_or_file_and_column(tmp_path, change, message):
    t = np.arange(0, 1, 1 / RATE)
    rows = np.column_stack([t, _signals(t)['road_q'], _signals(t)['disp_sprung_q']])
    (tmp_path / 'run.csv').write_text(_csv_text(rows, ['Time (s)', 'Road (m)', 'Body (m)']))
    (tmp_path / 'run.xlsx').write_text('x')
    source = {'file': 'run.csv', 'time': 0, 'channels': {'road_q': 1, 'disp_sprung_q': 2}}
    source.update(change)
    m = _write_map(tmp_path, [source])
    with pytest.raises(ImportDataError, match=message):
        import_map(m)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = cli.main(['import', str(m), '--out', str(tmp_path / 'rec')])
    assert code == 2
    lines = err.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith('ride7dof import: error: ')
    assert not (tmp_path / 'rec').exists()


def test_bad_files_name_file_line_and_column(tmp_path):
    good = 'Time (s),Road (m),Body (m)\n0,0,0\n0.002,0.1,0.2\n0.004,0.2,0.3\n'
    cases = {
        'text.csv': (good.replace('0.1,0.2', '0.1,abc'),
                     r"text.csv: column 'Body \(m\)': line 3: cannot read 'abc' as a number"),
        'back.csv': (good.replace('0.004', '0.001'),
                     r'back.csv: column 1: time \(0\) goes backwards at sample 2'),
        'rep.csv': (good.replace('0.004', '0.002'), r'rep.csv: column 1: time \(0\) repeats'),
        'empty.csv': ('', r'empty.csv: the file is empty'),
        'words.csv': ('just, words\nand, more\n', r'words.csv: no data lines'),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        m = _write_map(tmp_path, [{'file': name, 'time': 0,
                                   'channels': {'road_q': 1, 'disp_sprung_q': 2}}])
        with pytest.raises(ImportDataError, match=message):
            import_map(m)
    (tmp_path / 'late.csv').write_text('t,f\n5,1\n6,2\n')
    (tmp_path / 'ok.csv').write_text(good)
    m = _write_map(tmp_path, [{'file': 'ok.csv', 'time': 0,
                               'channels': {'road_q': 1, 'disp_sprung_q': 2}},
                              {'file': 'late.csv', 'time': 0, 'channels': {'force_q': 1}}])
    with pytest.raises(ImportDataError, match=r'map.yaml: the sources do not overlap in time'):
        import_map(m)


def test_map_validation(tmp_path):
    m = _write_map(tmp_path, [{'file': 'a.csv', 'time': 0, 'channels': {'road_q': 1}}],
                   no_road=True)
    with pytest.raises(ImportDataError, match=r'no_road: is true but the map gives road_q'):
        load_map(m)
    (tmp_path / 'rig.yaml').write_text('vehicle: {layout: bicycle}\n')
    (tmp_path / 'm2.yaml').write_text('vehicle: rig.yaml\nsources: [{file: a.csv, time: 0, '
                                      'channels: {disp_sprung_q: 1}}]\nno_road: true\n')
    with pytest.raises(ImportDataError, match=r'm2.yaml: vehicle: .*rig.yaml: unknown '
                                              r"vehicle layout 'bicycle'"):
        load_map(tmp_path / 'm2.yaml')
    (tmp_path / 'm3.yaml').write_text('sources: [{file: a.csv, time: 0, channels: '
                                      '{disp_sprung_fl: 1, disp_sprung_q: 2}}]\nno_road: true\n')
    with pytest.raises(ImportDataError, match=r'unknown key\(s\) disp_sprung_q'):
        load_map(tmp_path / 'm3.yaml')  # no vehicle: the full car's corners
    (tmp_path / 'm4.yaml').write_text('sources: [{file: a.csv, time: 0, channels: {}}]\n'
                                      'rate: -5\n')
    with pytest.raises(ImportDataError, match=r'm4.yaml: rate: must be a positive number, '
                                              r'got -5'):
        load_map(tmp_path / 'm4.yaml')
    (tmp_path / 'm5.yaml').write_text('sources: [{file: a.csv, time: 0, chanels: {}}]\n')
    with pytest.raises(ImportDataError, match=r'sources\[0\]: unknown key\(s\) chanels'):
        load_map(tmp_path / 'm5.yaml')
    (tmp_path / 'm7.yaml').write_text('sources: [{file: a.csv, time: 0, channels: '
                                      '{imu_az: 1, imu_wy: 2}}]\nno_road: true\n')
    with pytest.raises(ImportDataError, match=r'map imu_az, imu_wy but not imu_ax, imu_ay, '
                                              r'imu_wx, imu_wz: the body IMU is recorded'):
        load_map(tmp_path / 'm7.yaml')
    (tmp_path / 'm6.yaml').write_text('sources: [{file: a.csv\n')
    with pytest.raises(ImportDataError, match=r'm6.yaml: not valid YAML'):
        load_map(tmp_path / 'm6.yaml')


# -- an emulated quarter-car rig, imported end to end ----------------------------------------

#: The manufacturer's nominal rig of issue 9: body, tire plate, suspension and tire.
RIG = {'mass': 2.45, 'mu': 1.0, 'ks': 900.0, 'cs': 7.5, 'kt': 1250.0, 'ct': 5.0}
#: Home positions of the rig's plates (mm): what its encoders read at static equilibrium.
HOME = {'road': 12.0, 'tire': 40.0, 'body': 95.0}


def _rig_run(duration: float, lift: float = 0.0, excite: bool = True):
    """
    Return ``(t, positions)`` of a quarter-car rig at 500 Hz (its own linear model, not ours).

    The base plate moves by a ramped multi-sine and the actuator (between body and tire plate)
    pushes with another, unless ``excite`` is False; ``lift`` starts the body that far above
    equilibrium (m) and lets it drop. Positions are deviations from equilibrium (m). Integrated
    by :func:`scipy.signal.lsim` (exact for inputs linear between its 5 kHz samples).
    """
    from scipy.signal import lsim

    m, mu, ks, cs, kt, ct = (RIG[k] for k in ('mass', 'mu', 'ks', 'cs', 'kt', 'ct'))
    # x = (z_b, z_u, v_b, v_u); inputs (z_r, dz_r, u)
    a = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-ks / m, ks / m, -cs / m, cs / m],
                  [ks / mu, -(ks + kt) / mu, cs / mu, -(cs + ct) / mu]])
    b = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 1 / m], [kt / mu, ct / mu, -1 / mu]])
    fine = np.arange(0, duration, 1 / 5000.0)
    ramp = np.where(fine < 0.5, 0.5 * (1 - np.cos(2 * np.pi * fine)), 1.0)
    dramp = np.where(fine < 0.5, np.pi * np.sin(2 * np.pi * fine), 0.0)
    w1, w2 = 2 * np.pi * 1.7, 2 * np.pi * 6.1
    wave = 0.005 * (np.sin(w1 * fine) + 0.5 * np.sin(w2 * fine))
    dwave = 0.005 * (w1 * np.cos(w1 * fine) + 0.5 * w2 * np.cos(w2 * fine))
    road = excite * ramp * wave
    droad = excite * (dramp * wave + ramp * dwave)
    force = excite * ramp * 1.5 * np.sin(2 * np.pi * 3.3 * fine + 0.4)
    _, _, x = lsim((a, b, np.eye(4), np.zeros((4, 3))), np.column_stack([road, droad, force]),
                   fine, X0=[lift, 0.0, 0.0, 0.0])
    every = slice(None, None, 10)
    return fine[every], {'road': road[every], 'tire': x[every, 1], 'body': x[every, 0],
                         'force': force[every]}


def _write_rig_files(folder: Path, t: np.ndarray, pos: dict, prefix: str = 'run1') -> None:
    """Write the rig software's files: positions as three time/value pairs (mm), a force."""
    header = ['Time (s)', 'Road plate position, absolute (mm)', 'Time (s)',
              'Tire plate position, absolute (mm)', 'Time (s)',
              'Body position, absolute (mm)']
    with (folder / f'{prefix}_positions.csv').open('w', newline='') as stream:
        writer = csv.writer(stream, quoting=csv.QUOTE_NONNUMERIC, lineterminator='\r\n')
        writer.writerow(header)
        for k, tk in enumerate(t):
            writer.writerow([round(tk, 6), round(1e3 * pos['road'][k] + HOME['road'], 6),
                             round(tk, 6), round(1e3 * pos['tire'][k] + HOME['tire'], 6),
                             round(tk, 6), round(1e3 * pos['body'][k] + HOME['body'], 6)])
    with (folder / f'{prefix}_force.csv').open('w', newline='') as stream:
        writer = csv.writer(stream, quoting=csv.QUOTE_NONNUMERIC, lineterminator='\r\n')
        writer.writerow(['Time (s)', 'Commanded force (N)'])
        for k, tk in enumerate(t):
            writer.writerow([round(tk, 6), round(pos['force'][k], 6)])


def _rig_map(folder: Path, prefix: str = 'run1', no_road: bool = False) -> Path:
    """Write the map (INTERFACE.md "Import map") of the rig's files."""
    (folder / 'rig.yaml').write_text(yaml.safe_dump(
        {'vehicle': {'layout': 'quarter', **RIG}}))
    positions = {'disp_unsprung_q': {'column': 3, 'scale': 0.001},
                 'disp_sprung_q': {'column': 5, 'scale': 0.001}}
    if no_road:  # offsets put zero at equilibrium: the initial values are the lift
        positions = {name: {**spec, 'offset': -0.001 * HOME[part]}
                     for (name, spec), part in zip(positions.items(), ('tire', 'body'))}
    else:
        positions = {'road_q': {'column': 1, 'scale': 0.001}, **positions}
    sources = [{'file': f'{prefix}_positions.csv', 'time': 0, 'channels': positions}]
    if not no_road:
        sources.append({'file': f'{prefix}_force.csv', 'time': 0,
                        'channels': {'force_q': {'column': 1}}})
    data = {'vehicle': 'rig.yaml', 'rate': 500, 'no_road': no_road, 'speed': 0.0,
            'sources': sources}
    path = folder / f'{prefix}_map.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _mcap_values(folder: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every channel of a recording, decoded by mcap_ros2 (not rosbags): (stamps s, values)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = folder.glob('*.mcap')
    series: dict[str, list] = {}
    with mcap_file.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            topic, stamp = channel.topic, message.log_time * 1e-9
            if schema.name == 'sensor_msgs/msg/JointState':
                for name, value in zip(msg.name, msg.position):
                    series.setdefault(name, []).append((stamp, value))
            elif topic == '/road/wheel_heights':
                series.setdefault('road_q', []).append((stamp, msg.data[0]))
            elif topic == '/actuator/forces':
                series.setdefault('force_q', []).append((stamp, msg.data[0]))
            elif schema.name == 'sensor_msgs/msg/Imu':
                series.setdefault(topic, []).append((stamp, msg.linear_acceleration.z))
    return {name: (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
            for name, rows in series.items()}


def test_quarter_car_rig_csv_imported_end_to_end(tmp_path):
    """Issue 9's acceptance case: a rig's 500 Hz CSV files in, a quarter-car recording out."""
    from ride7dof_ros.io.recording import read_recording

    t, pos = _rig_run(6.0)
    _write_rig_files(tmp_path, t, pos)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(['import', str(_rig_map(tmp_path)), '--out', str(tmp_path / 'rec')])
    assert code == 0
    assert 'wrote' in out.getvalue() and 'quarter' in out.getvalue()
    assert 'warning' not in out.getvalue()
    got = _mcap_values(tmp_path / 'rec')
    assert set(got) == {'road_q', 'force_q', 'disp_sprung_q', 'disp_unsprung_q'}
    truth = {'road_q': pos['road'], 'disp_unsprung_q': pos['tire'],
             'disp_sprung_q': pos['body'], 'force_q': pos['force']}
    for name, values in truth.items():
        stamps, recorded = got[name]
        np.testing.assert_allclose(stamps, t, atol=1e-9, err_msg=name)
        # 6 decimals in the file: mm to 1e-9 m, N to 1e-6 N; the positions start at rest (0)
        is_force = name == 'force_q'
        np.testing.assert_allclose(recorded, values - (0 if is_force else values[0]),
                                   atol=6e-7 if is_force else 2e-9, err_msg=name)
    trace = read_recording(tmp_path / 'rec')
    assert trace.layout == 'quarter'
    assert set(trace.channels) == {'disp_sprung_q', 'disp_unsprung_q'}
    assert trace.meta['initial_state'] == 'rest'
    assert float(trace.meta['initial_disp_sprung_q']) == pytest.approx(HOME['body'] * 1e-3)
    assert float(trace.meta['rate_hz']) == RATE
    np.testing.assert_allclose(trace.forces[:, 0], pos['force'], atol=2e-6)
    assert not trace.meta.get('no_road')
    # the rig moved: a test that cannot fail on zeros
    assert np.ptp(trace.channels['disp_sprung_q']) > 5e-3


def test_drop_test_without_a_road(tmp_path):
    """A free response from a lifted body: no road topic, the measured initial state kept."""
    from ride7dof_ros.core.simulation import replay
    from ride7dof_ros.core.vehicle import VehicleParams
    from ride7dof_ros.io.recording import read_recording

    lift = 0.02
    t, pos = _rig_run(3.0, lift=lift, excite=False)
    _write_rig_files(tmp_path, t, pos, prefix='drop')
    trace, imported = write_import(_rig_map(tmp_path, 'drop', no_road=True), tmp_path / 'rec')
    got = _mcap_values(tmp_path / 'rec')
    assert 'road_q' not in got and 'force_q' not in got
    back = read_recording(tmp_path / 'rec')
    assert back.meta['no_road'] is True and back.meta['initial_state'] == 'measured'
    assert float(back.meta['initial_disp_sprung_q']) == pytest.approx(lift, abs=1e-8)
    assert float(back.meta['initial_disp_unsprung_q']) == pytest.approx(0.0, abs=1e-8)
    np.testing.assert_allclose(back.channels['disp_sprung_q'], pos['body'] - lift, atol=2e-9)
    # it settles 2 cm below where it started: at equilibrium
    assert back.channels['disp_sprung_q'][-1] == pytest.approx(-lift, abs=1e-3)
    # the model replays it from the measured initial state, not from rest
    replayed = replay(back, VehicleParams.from_mapping({'layout': 'quarter', **RIG}))
    for name in ('disp_sprung_q', 'disp_unsprung_q'):
        error = np.max(np.abs(replayed.channels[name] - back.channels[name]))
        assert error < 1e-8, (name, error)  # measured 5e-10 m: the files' 6 decimals of mm
    assert np.ptp(replay(back, VehicleParams.from_mapping(
        {'layout': 'quarter', **RIG}), x0=np.zeros(4)).channels['disp_sprung_q']) == 0.0


def _sim_inputs(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ramp = np.where(t < 0.5, 0.5 * (1 - np.cos(2 * np.pi * t)), 1.0)
    road = ramp * 0.005 * (np.sin(2 * np.pi * 1.7 * t) + 0.5 * np.sin(2 * np.pi * 6.1 * t))
    return road, ramp * 1.5 * np.sin(2 * np.pi * 3.3 * t + 0.4)


def _export(folder: Path, trace, prefix: str, force_every: int = 1) -> Path:
    """Write a simulated quarter car's recording as a rig's files and their map."""
    t = np.round(trace.time, 9)
    pos = {'road': trace.road[:, 0], 'tire': trace.channels['disp_unsprung_q'],
           'body': trace.channels['disp_sprung_q'], 'force': trace.forces[:, 0]}
    _write_rig_files(folder, t, pos, prefix)
    forces = np.column_stack([t, pos['force']])[::force_every]
    (folder / f'{prefix}_force.csv').write_text(_csv_text(forces, ['Time (s)', 'Force (N)']))
    accel = np.column_stack([t, trace.channels['sprung_q'] / 9.80665,
                             trace.channels['unsprung_q'] / 9.80665,
                             1e3 * trace.channels['travel_q']])
    (folder / f'{prefix}_accel.tsv').write_text(_csv_text(
        accel, ['Time [s]', 'Body accel [g]', 'Hub accel [g]', 'Travel [mm]'], '\t'))
    path = _rig_map(folder, prefix)
    spec = yaml.safe_load(path.read_text())
    spec['sources'].append({'file': f'{prefix}_accel.tsv', 'time': 0, 'channels': {
        'sprung_q': {'column': 'Body accel', 'scale': 9.80665},
        'unsprung_q': {'column': 'Hub accel', 'scale': 9.80665},
        'travel_q': {'column': 'Travel', 'scale': 0.001}}})
    spec['rate'] = 500
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.mark.slow
def test_the_simulators_quarter_car_survives_export_and_import(tmp_path):
    """
    The package's own simulated quarter car, written as a rig's files, imports back.

    At the same rate the imported recording reads like the simulator's own; from 2 kHz files
    (the force at 500 Hz) onto 500 Hz it equals the 2 kHz simulation at the grid points to 1e-4
    of each channel's range (measured: at most 1.6e-5, the hub accelerometer).
    """
    from ride7dof_ros.core.sensors import SensorLayout
    from ride7dof_ros.core.simulation import simulate_inputs
    from ride7dof_ros.core.vehicle import VehicleParams
    from ride7dof_ros.io.recording import read_recording, write_recording

    params = VehicleParams.from_mapping({'layout': 'quarter', **RIG})
    sensors = SensorLayout(channels=('sprung_q', 'unsprung_q', 'disp_sprung_q',
                                     'disp_unsprung_q', 'travel_q'))

    def run(rate):
        t = np.arange(0, 4.0, 1 / rate)
        road, force = _sim_inputs(t)
        return simulate_inputs(params, t, road[:, None], force[:, None], layout=sensors)

    slow = run(RATE)
    write_recording(slow, tmp_path / 'simulated')
    write_import(_export(tmp_path, slow, 'same'), tmp_path / 'imported')
    simulated, imported = (read_recording(tmp_path / name) for name in ('simulated', 'imported'))
    assert imported.layout == simulated.layout == 'quarter'
    assert set(imported.channels) == set(simulated.channels)
    np.testing.assert_allclose(imported.time, simulated.time, atol=1e-9)
    for name, values in simulated.channels.items():
        atol = 2e-9 if name.startswith(('disp', 'travel')) else 1e-7
        np.testing.assert_allclose(imported.channels[name], values, atol=atol, err_msg=name)
    np.testing.assert_allclose(imported.road, simulated.road, atol=2e-9)
    np.testing.assert_allclose(imported.forces, simulated.forces, atol=6e-7)

    fast = run(2000.0)
    trace, data = write_import(_export(tmp_path, fast, 'fast', force_every=4),
                               tmp_path / 'decimated')
    assert data.rate == RATE and data.resampling['force_q'] == 'copied'
    assert data.resampling['sprung_q'] == 'anti-alias FIR + copied'
    for name in simulated.channels:
        expected = fast.channels[name][::4]
        np.testing.assert_allclose(trace.channels[name], expected,
                                   atol=1e-4 * np.ptp(expected), err_msg=name)
    np.testing.assert_allclose(trace.road[:, 0], fast.road[::4, 0],
                               atol=1e-4 * np.ptp(fast.road))


def test_full_car_imu_and_roads(tmp_path):
    """Without a vehicle the map names the full car's corners; the IMU is one Imu topic."""
    from ride7dof_ros.io.recording import read_recording

    t = np.arange(0, 1.0, 1 / RATE)
    imu = [9.81 + 0.1 * np.sin(2 * np.pi * (k + 1) * t) if k == 2 else 0.01 * np.sin(
        2 * np.pi * (k + 1) * t) for k in range(6)]
    roads = [0.001 * (c + 1) * np.sin(2 * np.pi * t) for c in range(4)]
    header = ['t'] + [f'imu{k}' for k in range(6)] + [f'road{c}' for c in range(4)]
    (tmp_path / 'car.csv').write_text(_csv_text(np.column_stack([t, *imu, *roads]), header))
    names = ('imu_ax', 'imu_ay', 'imu_az', 'imu_wx', 'imu_wy', 'imu_wz')
    channels = {name: k + 1 for k, name in enumerate(names)}
    channels.update({f'road_{c}': 7 + i for i, c in enumerate(('fl', 'fr', 'rl', 'rr'))})
    path = tmp_path / 'map.yaml'
    path.write_text(yaml.safe_dump({'speed': 5.0, 'sources': [
        {'file': 'car.csv', 'time': 't', 'channels': channels}]}))
    write_import(path, tmp_path / 'rec')
    back = read_recording(tmp_path / 'rec')
    assert back.layout == 'full' and set(back.channels) == set(names)
    for k, name in enumerate(names):
        np.testing.assert_allclose(back.channels[name], imu[k], atol=1e-8, err_msg=name)
    np.testing.assert_allclose(back.road, np.column_stack(roads), atol=1e-9)  # sines from 0
    np.testing.assert_allclose(back.speed, 5.0)


def test_decimation_after_a_gap_at_an_odd_sample(tmp_path):
    """
    After a NaN at 1.000 s the next 1 kHz segment starts at 1.001 s, between 500 Hz grid points.

    Filtered at its own rate, it is still sampled at the grid points (a polyphase resampler
    would have put its outputs between them: 0.9 % off at 100 Hz after a second interpolation).
    """
    t = np.arange(0, 4.0, 1e-3)
    tone = np.sin(2 * np.pi * 100.0 * t)
    tone[1000] = np.nan
    (tmp_path / 'acc.csv').write_text(_csv_text(np.column_stack([t, tone]), ['t', 'a']))
    slow = np.arange(0, 4.0, 1 / RATE)
    (tmp_path / 'road.csv').write_text(_csv_text(np.column_stack([slow, 0 * slow]), ['t', 'z']))
    imported = import_map(_write_map(tmp_path, [
        {'file': 'road.csv', 'time': 0, 'channels': {'road_q': 1}},
        {'file': 'acc.csv', 'time': 0, 'channels': {'sprung_q': 1}}], rate=RATE))
    got = imported.channels['sprung_q']
    grid_t = imported.time + imported.origin
    assert np.flatnonzero(np.isnan(got)).tolist() == [500]  # 1.000 s, nothing else
    assert imported.resampling['sprung_q'] == 'anti-alias FIR + copied'
    error = np.abs(got - np.sin(2 * np.pi * 100.0 * grid_t))
    # beyond half the filter's length (37 ms) from the ends and the gap: its passband ripple
    clear = (grid_t > 0.04) & (grid_t < 3.95) & (np.abs(grid_t - 1.0) > 0.04)
    assert np.max(error[clear]) < 1e-4
    # nearer, the filter sees the segment's odd reflection: measured 2.7 % at the gap
    assert 0.005 < np.nanmax(error[~clear]) < 0.05


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(src_rate=st.sampled_from([250.0, 500.0, 1000.0, 2000.0, 1234.5]),
       shift=st.floats(0.0, 0.9), nan_at=st.lists(st.integers(0, 399), max_size=6),
       lost=st.lists(st.tuples(st.integers(0, 399), st.integers(1, 30)), max_size=3))
def test_no_grid_point_is_filled_across_a_gap_or_nan(tmp_path_factory, src_rate, shift, nan_at,
                                                     lost):
    """A grid point has a value exactly when it lies within a run of samples without gaps."""
    folder = tmp_path_factory.mktemp('grid')
    n = int(src_rate * 0.8)
    t = (np.arange(n) + shift) / src_rate
    v = np.sin(2 * np.pi * 7.0 * t)
    v[[k % n for k in nan_at]] = np.nan
    keep = np.ones(n, bool)
    for start, length in lost:
        keep[start % n:start % n + length] = False
    keep[[0, -1]] = True
    t, v = t[keep], v[keep]
    (folder / 'a.csv').write_text(_csv_text(np.column_stack([t, v]), ['t', 'a']))
    road_t = np.arange(0, 1.0, 1 / RATE)
    (folder / 'r.csv').write_text(_csv_text(np.column_stack([road_t, 0 * road_t]), ['t', 'z']))
    imported = import_map(_write_map(folder, [
        {'file': 'r.csv', 'time': 0, 'channels': {'road_q': 1}},
        {'file': 'a.csv', 'time': 0, 'channels': {'sprung_q': 1}}], rate=RATE))
    grid = imported.time + imported.origin
    period = np.median(np.diff(t))
    finite = np.isfinite(v)
    covered = np.zeros(len(grid), bool)
    start = None
    for k in range(len(t)):  # runs of finite samples without a gap, by a plain loop
        if finite[k] and start is None:
            start = k
        ends = (k == len(t) - 1 or not finite[k + 1] or t[k + 1] - t[k] > 1.5 * period)
        if start is not None and ends:
            covered |= (grid >= t[start] - 1e-3 / RATE) & (grid <= t[k] + 1e-3 / RATE)
            start = None
    got = np.isfinite(imported.channels['sprung_q'])
    assert np.array_equal(got, covered), np.flatnonzero(got != covered)
