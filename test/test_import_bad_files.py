# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Property tests of ``ride7dof import`` under bad files and maps: ImportDataError or a recording.

Hypothesis damages valid files of every format (truncation, flipped bytes, inserted junk,
dropped and repeated lines) and builds maps of random structure; the importer must either
import or refuse with :class:`ImportDataError` (the command line: exit 0, or exit 2 with one
line), never with another exception.
"""

from __future__ import annotations

import contextlib
import functools
import io
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ride7dof_ros import cli
from ride7dof_ros.errors import ImportDataError, Ride7dofError
from ride7dof_ros.io.importer import import_map, load_map, to_trace

#: scipy warns of byte orders it reads from damaged headers: files damaged on purpose.
DAMAGE_NOISE = pytest.mark.filterwarnings('ignore:We do not support byte ordering')
SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])
RATE = 200.0
N = 60
JUNK = ['', ',', ';', '\t', '"', '""', 'nan', 'NaN', '-', 'abc', '1e999', '-1e308', '\n',
        '\r\n', '\x00', '1,5', '0.0.1', '***End_of_Header***', 'X_Value', ' ', '\ufeff', 'µ',
        '1e-320', '9' * 40]


def _signals():
    t = np.arange(N) / RATE
    return t, 0.01 * np.sin(2 * np.pi * 3 * t), 0.02 * np.cos(2 * np.pi * 5 * t)


@functools.lru_cache(maxsize=None)
def _originals() -> dict[str, bytes]:
    """Return valid small files of every format, written by each format's own library."""
    import h5py
    from asammdf import MDF, Signal
    from scipy.io import savemat

    t, road, body = _signals()
    folder = Path(tempfile.mkdtemp(prefix='ride7dof_imp_'))
    out = {}
    text = io.StringIO()
    text.write('"Time (s)","Road, plate (m)","Time (s)","Body (m)"\n')
    for k in range(N):
        text.write(f'{t[k]:.6f},{road[k]:.9f},{t[k]:.6f},{body[k]:.9f}\n')
    out['run.csv'] = text.getvalue().encode()
    lvm = ['LabVIEW Measurement\t', 'Writer_Version\t2', 'Reader_Version\t2', 'Separator\tTab',
           'Decimal_Separator\t.', 'Multi_Headings\tNo', 'X_Columns\tOne',
           '***End_of_Header***\t', '', 'Channels\t2\t', f'Samples\t{N}\t{N}\t',
           'Y_Unit_Label\tm\tm\t', 'X0\t0.0E+0\t0.0E+0\t', f'Delta_X\t{1 / RATE}\t{1 / RATE}\t',
           '***End_of_Header***\t', 'X_Value\tRoad\tBody\tComment']
    lvm += [f'{t[k]:.6f}\t{road[k]:.9f}\t{body[k]:.9f}' for k in range(N)]
    out['run.lvm'] = '\r\n'.join(lvm).encode()
    savemat(folder / 'run.mat', {'t': t, 'road': road, 'body': body})
    out['run.mat'] = (folder / 'run.mat').read_bytes()
    with h5py.File(folder / 'run73.mat', 'w', userblock_size=512) as f:
        for name, value in (('t', t), ('road', road), ('body', body)):
            f.create_dataset(name, data=value[None, :]).attrs['MATLAB_class'] = b'double'
    out['run73.mat'] = (folder / 'run73.mat').read_bytes()
    mdf = MDF(version='4.10')
    mdf.append([Signal(road, t, name='road'), Signal(body, t, name='body')])
    mdf.save(folder / 'run.mf4', overwrite=True)
    mdf.close()
    out['run.mf4'] = (folder / 'run.mf4').read_bytes()
    shutil.rmtree(folder)
    return out


#: The map of each file: (time, road column, body column).
COLUMNS = {'run.csv': (0, 1, 3), 'run.lvm': (None, 'Road', 'Body'),
           'run.mat': ('t', 'road', 'body'), 'run73.mat': ('t', 'road', 'body'),
           'run.mf4': (None, 'road', 'body')}


def _map(folder: Path, name: str) -> Path:
    time, road, body = COLUMNS[name]
    (folder / 'rig.yaml').write_text('vehicle: {layout: quarter}\n')
    source = {'file': name, 'channels': {'road_q': road, 'disp_sprung_q': body}}
    if time is not None:
        source['time'] = time
    path = folder / 'map.yaml'
    path.write_text(yaml.safe_dump({'vehicle': 'rig.yaml', 'sources': [source]}))
    return path


def _check_import(path: Path) -> None:
    """Import works (a valid trace) or raises ImportDataError; nothing else escapes."""
    try:
        spec = load_map(path)
        data = import_map(spec)
    except ImportDataError as err:
        assert str(err) and '\n' not in str(err).strip()
        return
    trace = to_trace(spec, data)
    assert len(trace.time) >= 2 and np.all(np.diff(trace.time) > 0)


def _check_cli(path: Path, out: Path) -> None:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(['import', str(path), '--out', str(out)])
    assert code in (0, 2), code
    if code == 2:
        lines = err.getvalue().splitlines()
        assert len(lines) == 1 and lines[0].startswith('ride7dof import: error: '), lines


def test_the_originals_import():
    """The undamaged files import: the damage below is what makes any refusal."""
    for name in COLUMNS:
        folder = Path(tempfile.mkdtemp(prefix='ride7dof_imp_'))
        try:
            (folder / name).write_bytes(_originals()[name])
            data = import_map(_map(folder, name))
            assert data.rate == RATE and len(data.time) == N, name
        finally:
            shutil.rmtree(folder)


_damage = st.lists(st.tuples(st.sampled_from(['truncate', 'flip', 'insert', 'drop_line',
                                              'repeat_line']),
                             st.floats(0, 1), st.integers(0, 255), st.sampled_from(JUNK)),
                   min_size=1, max_size=4)


def _apply(data: bytes, damage) -> bytes:
    for kind, where, byte, junk in damage:
        at = int(where * len(data))
        if kind == 'truncate':
            data = data[:at]
        elif kind == 'flip':
            data = data[:at] + bytes([byte]) + data[at + 1:]
        elif kind == 'insert':
            data = data[:at] + junk.encode() + data[at:]
        else:
            lines = data.split(b'\n')
            k = min(int(where * len(lines)), len(lines) - 1)
            if kind == 'drop_line':
                del lines[k]
            else:
                lines.insert(k, lines[k])
            data = b'\n'.join(lines)
    return data


@DAMAGE_NOISE
@SETTINGS
@given(name=st.sampled_from(sorted(COLUMNS)), damage=_damage)
def test_damaged_files_import_or_refuse(name, damage):
    folder = Path(tempfile.mkdtemp(prefix='ride7dof_imp_'))
    try:
        (folder / name).write_bytes(_apply(_originals()[name], damage))
        _check_import(_map(folder, name))
    finally:
        shutil.rmtree(folder)


@DAMAGE_NOISE
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(sorted(COLUMNS)), damage=_damage)
def test_damaged_files_through_the_command_line(name, damage):
    folder = Path(tempfile.mkdtemp(prefix='ride7dof_imp_'))
    try:
        (folder / name).write_bytes(_apply(_originals()[name], damage))
        _check_cli(_map(folder, name), folder / 'rec')
    finally:
        shutil.rmtree(folder)


_scalar = st.one_of(st.none(), st.booleans(), st.integers(-3, 8), st.floats(allow_nan=True),
                    st.sampled_from(['run.csv', 'Road, plate (m)', 'Time (s)', '', 'x', '0',
                                     'csv', 'mdf', ',', 'rig.yaml']))
_keys = st.sampled_from(['vehicle', 'rate', 'no_road', 'speed', 'sources', 'file', 'time',
                         'channels', 'format', 'delimiter', 'decimal', 'time_scale',
                         'time_offset', 'column', 'scale', 'offset', 'zero', 'road_q',
                         'disp_sprung_q', 'force_q', 'speed', 'sprung_fl', 'bogus'])
_tree = st.recursive(_scalar, lambda children: st.one_of(
    st.lists(children, max_size=3), st.dictionaries(_keys, children, max_size=4)),
    max_leaves=12)


@SETTINGS
@given(tree=_tree, base=st.booleans())
def test_random_maps_load_or_refuse(tree, base):
    """Maps of any structure: a valid map's parts replaced by random ones."""
    folder = Path(tempfile.mkdtemp(prefix='ride7dof_imp_'))
    try:
        (folder / 'run.csv').write_bytes(_originals()['run.csv'])
        (folder / 'rig.yaml').write_text('vehicle: {layout: quarter}\n')
        data = {'vehicle': 'rig.yaml', 'sources': [{'file': 'run.csv', 'time': 0, 'channels': {
            'road_q': 1, 'disp_sprung_q': {'column': 3, 'time': 2}}}]}
        if base and isinstance(tree, dict):
            source = data['sources'][0]
            source.update({k: v for k, v in tree.items() if k in source or k == 'bogus'})
            data.update({k: v for k, v in tree.items() if k in ('rate', 'no_road', 'speed')})
        else:
            data = tree
        path = folder / 'map.yaml'
        path.write_text(yaml.safe_dump(data))
        try:
            _check_import(path)
        except Ride7dofError as err:  # pragma: no cover - reported with its type
            raise AssertionError(f'{type(err).__name__} instead of ImportDataError: {err}')
    finally:
        shutil.rmtree(folder)
