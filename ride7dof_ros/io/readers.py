# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Readers of measured files for ``ride7dof import``: delimited text, LabVIEW LVM, MAT and MDF4.

Each reader opens one file and hands out its columns by 0-based index or by name
(:meth:`MeasuredFile.column`), as a :class:`Column` of float values with, where the format
carries one, the column's own time base. What a reader cannot read raises
:class:`~ride7dof_ros.errors.ImportDataError` with one line naming the file, the column (or
line) and the problem. The text readers are this module's, the MAT and MDF readers
:mod:`ride7dof_ros.io.matmdf`'s, their base class :mod:`ride7dof_ros.io.measured`'s.

Formats
-------
Delimited text (``.csv``, ``.tsv``, ``.txt``, ``.dat``)
    The delimiter (tab, ``;``, ``,``, ``|`` or runs of blanks) and the decimal separator
    (``.`` or ``,``) are found from the data lines, unless given. Lines before the first data
    line are the header: every header row as wide as the data names the columns (so both a
    name row and a unit row can be used); quoted names may hold the delimiter (``"Road, plate
    (m)"``). Empty cells and ``NaN``/``NA``/``#N/A``/``null`` read as NaN; rows shorter than
    the widest (columns of different lengths) are filled with NaN. Any column may serve as a
    time column, so a file with several time/value pairs is read as it is.
LabVIEW LVM (``.lvm``)
    The text format of LabVIEW's *Write to Measurement File*: the file header (``Separator``,
    ``Decimal_Separator``, ``X_Columns``) up to ``***End_of_Header***``, then one or more
    segments, each with its own header (``Channels``, ``X0``, ``Delta_X``,
    ``Y_Unit_Label``...) and a column-name row starting with ``X_Value``. With ``X_Columns``
    ``One`` the first column is every channel's time, with ``Multi`` the X column before each
    channel is its time, with ``No`` each channel's time is ``X0 + k Delta_X``. Segments with the
    same columns are concatenated. Column indices count every data column, X columns included.
MATLAB MAT (``.mat``)
    Versions 4 to 7 with :func:`scipy.io.loadmat`, version 7.3 (HDF5) with ``h5py`` (the
    ``mdf`` extra: without it a v7.3 file raises :class:`~ride7dof_ros.errors.MissingExtraError`,
    the older versions are read all the same). A column is a variable: a vector,
    ``name[:, k]`` (column ``k``, 0-based, of a matrix with samples in rows) or ``name[k, :]``;
    fields of structs are reached with dots (``run1.road``).
ASAM MDF (``.mf4``, ``.mdf``)
    With ``asammdf`` (the ``mdf`` extra, else :class:`~ride7dof_ros.errors.MissingExtraError`).
    A column is a channel name; its time base is its channel group's master channel unless
    another channel of the same group is named as the time.

Compressed text
---------------
A text format compressed with gzip (``run.csv.gz``, ``run.lvm.gz``, ...) is read directly: its
format is that of the suffix before ``.gz`` (:data:`FORMATS`), and it is decompressed in memory.
The binary formats (MAT, MDF) are read from their files by their libraries, so a ``.mat.gz``
or ``.mf4.gz`` is refused with the advice to decompress it first.
"""

from __future__ import annotations

import csv
import gzip
import io
import math
import zlib
from pathlib import Path

import numpy as np

from ride7dof_ros.errors import ImportDataError
from ride7dof_ros.io.matmdf import MatFile, MdfFile
from ride7dof_ros.io.measured import Column, MeasuredFile, shown, split_unit

#: File suffixes of each format.
FORMATS = {'.csv': 'text', '.tsv': 'text', '.txt': 'text', '.dat': 'text', '.lvm': 'lvm',
           '.mat': 'mat', '.mf4': 'mdf', '.mdf': 'mdf'}

#: The suffix of a gzip-compressed file; the suffix before it names the format.
GZIP_SUFFIX = '.gz'

#: Formats that may be read gzip-compressed (text, decompressed in memory).
GZIP_FORMATS = frozenset({'text', 'lvm'})

#: Cells read as NaN (lower case).
NA_TOKENS = frozenset({'', 'nan', '-nan', '+nan', 'na', 'n/a', '#n/a', 'null', 'none', '#nv'})

#: Delimiters tried on delimited text, in order of preference (``None``: runs of blanks).
DELIMITERS = ('\t', ';', ',', '|', None)

#: How many lines from the end of a text file decide its delimiter.
SNIFF_LINES = 200


def open_measured(path: str | Path, fmt: str | None = None, **options) -> MeasuredFile:
    """
    Open a measured file with the reader of its format.

    Parameters
    ----------
    path : str or Path
        The file.
    fmt : str, optional
        ``'text'``, ``'lvm'``, ``'mat'`` or ``'mdf'``; by default from the file's suffix
        (:data:`FORMATS`).
    **options
        ``delimiter`` and ``decimal`` of delimited text.

    Returns
    -------
    MeasuredFile
        The open file.

    Raises
    ------
    ImportDataError
        When the file is missing, of an unknown format or unreadable.

    """
    path = Path(path)
    suffix = format_suffix(path)
    if fmt is None:
        fmt = FORMATS.get(suffix)
        if fmt is None:
            raise ImportDataError(f'{path}: unknown file format {suffix!r}; known: '
                                  f'{", ".join(sorted(FORMATS))}, the text ones also '
                                  f"gzip-compressed (run.csv{GZIP_SUFFIX}) (or set the source's "
                                  f'format: {", ".join(sorted(set(FORMATS.values())))})')
    readers = {'text': TextFile, 'lvm': LvmFile, 'mat': MatFile, 'mdf': MdfFile}
    if fmt not in readers:
        raise ImportDataError(f'{path}: unknown format {fmt!r}; known: '
                              f'{", ".join(sorted(readers))}')
    if is_gzip(path) and fmt not in GZIP_FORMATS:
        raise ImportDataError(f'{path}: a gzip-compressed {fmt} file cannot be read directly; '
                              f'decompress it first (gunzip -k {path.name})')
    if not path.is_file():
        raise ImportDataError(f'{path}: no such file' if not path.exists()
                              else f'{path}: not a file')
    if fmt != 'text' and options:
        raise ImportDataError(f'{path}: {", ".join(sorted(options))} only apply to delimited '
                              f'text, not to a {fmt} file')
    return readers[fmt](path, **options)


def is_gzip(path: str | Path) -> bool:
    """Whether ``path`` names a gzip-compressed file (its suffix is ``.gz``)."""
    return Path(path).suffix.lower() == GZIP_SUFFIX


def format_suffix(path: str | Path) -> str:
    """
    Return the suffix that names the format of ``path``, lower case.

    The last suffix, or for a gzip-compressed file the one before ``.gz`` (``run.lvm.gz``:
    ``'.lvm'``; ``run.gz``: ``''``).
    """
    path = Path(path)
    if is_gzip(path):
        path = path.with_suffix('')
    return path.suffix.lower()


def _read_text(path: Path) -> str:
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise ImportDataError(f'{path}: cannot read: {err.strerror or err}') from err
    if is_gzip(path):
        if raw[:2] != b'\x1f\x8b':
            raise ImportDataError(f'{path}: not a gzip file: it starts with {shown(raw[:2])}, '
                                  f"not b'\\x1f\\x8b'")
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError, zlib.error) as err:  # BadGzipFile is an OSError
            raise ImportDataError(f'{path}: cannot decompress: {type(err).__name__}: '
                                  f'{" ".join(str(err).split()) or "truncated"}') from err
    if b'\x00' in raw[:4096]:
        raise ImportDataError(f'{path}: holds NUL bytes; not a text file')
    try:
        return raw.decode('utf-8-sig')
    except UnicodeDecodeError:
        return raw.decode('cp1252', errors='replace')  # Windows DAQ software: µ, °, ²


def _number(cell: str, decimal: str) -> float | None:
    """Return the number in ``cell`` (NaN for an NA token), or None when it holds none."""
    text = cell.strip().strip('"').strip()
    if text.lower() in NA_TOKENS:
        return math.nan
    if decimal == ',':
        if '.' in text:
            return None
        text = text.replace(',', '.')
    try:
        return float(text)
    except ValueError:
        return None


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return next(csv.reader([line], delimiter=delimiter, skipinitialspace=True), [])


def _numeric(fields: list[str], decimal: str) -> bool:
    values = [_number(f, decimal) for f in fields]
    return (len(fields) >= 1 and all(v is not None for v in values)
            and any(v is not None and not math.isnan(v) for v in values))


class TextFile(MeasuredFile):
    """Delimited text: CSV, TSV, blank-separated TXT (see the module docstring)."""

    format = 'text'

    def __init__(self, path: Path, delimiter: str | None = None,
                 decimal: str | None = None) -> None:
        super().__init__(path)
        if delimiter is not None and (not isinstance(delimiter, str) or len(delimiter) != 1):
            raise self.fail(f'delimiter must be one character, got {delimiter!r}')
        if decimal not in (None, '.', ','):
            raise self.fail(f"decimal must be '.' or ',', got {decimal!r}")
        lines = _read_text(path).splitlines()
        if not any(line.strip() for line in lines):
            raise self.fail('the file is empty')
        self.delimiter, self.decimal = self._sniff(lines, delimiter, decimal)
        self._parse(lines)

    def _sniff(self, lines: list[str], delimiter: str | None,
               decimal: str | None) -> tuple[str | None, str]:
        """Return the delimiter and decimal separator under which most tail lines are data."""
        tail = [line for line in lines if line.strip()][-SNIFF_LINES:]
        best, best_score = None, (0, 0)
        candidates = DELIMITERS if delimiter is None else (delimiter,)
        for delim in candidates:
            # a comma-delimited file can hold decimal commas only in quoted cells
            decimals = ('.', ',') if decimal is None else (decimal,)
            for dec in decimals:
                rows = [_split(line, delim) for line in tail]
                good = [len(r) for r in rows if _numeric(r, dec)]
                width = max(set(good), key=good.count) if good else 0
                score = (len(good), width)
                if width >= 2 and score > best_score:
                    best, best_score = (delim, dec), score
        if best is None:
            raise self.fail('no data lines: no delimiter (tab, ;, comma, |, blanks) splits its '
                            'last lines into two or more numbers')
        return best

    def _parse(self, lines: list[str]) -> None:
        rows = [(number, _split(line, self.delimiter)) for number, line in
                enumerate(lines, start=1) if line.strip()]
        data_widths = [len(r) for _, r in rows[-SNIFF_LINES:] if _numeric(r, self.decimal)]
        width = max(set(data_widths), key=data_widths.count)
        start = next(i for i, (_, r) in enumerate(rows)
                     if len(r) == width and _numeric(r, self.decimal))
        header = [r for _, r in rows[:start]]
        body = rows[start:]
        ncol = max(len(r) for _, r in body)
        values = self._fast(body, ncol)
        if values is None:
            values = np.full((len(body), ncol), np.nan)
            for i, (number, fields) in enumerate(body):
                for j, cell in enumerate(fields):
                    value = _number(cell, self.decimal)
                    if value is None:
                        name = self._header_name(header, j)
                        raise self.fail(f'line {number}: cannot read {shown(cell.strip())} as a '
                                        f'number', name or j)
                    values[i, j] = value
        # a trailing delimiter on every line makes an empty last column: drop it
        while ncol > 1 and np.all(np.isnan(values[:, ncol - 1])) and not any(
                len(h) >= ncol and h[ncol - 1].strip() for h in header):
            ncol -= 1
        self.values = values[:, :ncol]
        widths = {width, ncol, width + 1, ncol + 1}  # a trailing delimiter on either side
        named = [h for h in header if len(h) in widths
                 and not h[0].lstrip().startswith(('#', '%', '//'))]  # not comment lines
        self.names = [tuple(h[j].strip() for h in named if len(h) > j) for j in range(ncol)]
        self.header_lines = [number for number, _ in rows[:start]]

    def _fast(self, body: list[tuple[int, list[str]]], ncol: int) -> np.ndarray | None:
        """Convert a regular, plain numeric body at once; None when a cell needs a look."""
        if any(len(fields) != ncol for _, fields in body):
            return None
        text = '\n'.join(','.join(f.strip().strip('"') for f in fields) for _, fields in body)
        if self.decimal == ',':
            return None
        try:
            out = np.loadtxt(io.StringIO(text), delimiter=',', ndmin=2, dtype=float)
        except ValueError:
            return None
        return out if out.shape == (len(body), ncol) else None

    @staticmethod
    def _header_name(header: list[list[str]], j: int) -> str:
        for row in header:
            if len(row) > j and row[j].strip():
                return row[j].strip()
        return ''

    def find(self, key: int | str) -> int:
        """Return the index of column ``key`` (an index, or a header of exactly one column)."""
        ncol = self.values.shape[1]
        if isinstance(key, int):
            if not 0 <= key < ncol:
                raise self.fail(f'no such column: the file has {ncol} columns (0 to '
                                f'{ncol - 1})', key)
            return key
        for match in (lambda a, b: a == b, lambda a, b: a.casefold() == b.casefold(),
                      lambda a, b: split_unit(a)[0].casefold() == b.casefold()):
            hits = [j for j, names in enumerate(self.names)
                    if any(match(n, key.strip()) for n in names)]
            if len(hits) == 1:
                return hits[0]
            if len(hits) > 1:
                raise self.fail(f'the header names {len(hits)} columns '
                                f'({", ".join(map(str, hits))}); give a 0-based index', key)
        known = sorted({n for names in self.names for n in names if n})
        raise self.fail('no column has this header; headers: '
                        + (', '.join(shown(n) for n in known) if known else 'none'), key)

    def column(self, key: int | str) -> Column:
        """Return column ``key``; a text file gives no time base of its own."""
        j = self.find(key)
        name = next((n for n in self.names[j] if n), '')
        unit = next((split_unit(n)[1] for n in self.names[j] if split_unit(n)[1]), '')
        if not unit and len(self.names[j]) > 1:
            unit = self.names[j][-1] if len(self.names[j][-1]) <= 8 else ''
        return Column(key=str(key), name=name, unit=unit, values=self.values[:, j])


class LvmFile(MeasuredFile):
    """LabVIEW measurement file (text LVM), see the module docstring."""

    format = 'lvm'
    END = '***End_of_Header***'

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        lines = _read_text(path).splitlines()
        if not lines or not lines[0].startswith('LabVIEW Measurement'):
            raise self.fail('not a LabVIEW measurement file: the first line is not '
                            "'LabVIEW Measurement'")
        ends = [i for i, line in enumerate(lines) if line.strip().strip('\t,').strip()
                == self.END]
        if not ends:
            raise self.fail(f'no {self.END} line ends the file header')
        info = self._fields(lines[1:ends[0]], '\t')
        if 'Separator' not in info:  # a comma-separated file: its header lines are too
            info = self._fields(lines[1:ends[0]], ',')
        separator = {'tab': '\t', 'comma': ','}.get(info.get('Separator', ['Tab'])[0].lower())
        if separator is None:
            raise self.fail(f'unknown Separator {shown(info["Separator"][0])} (Tab or Comma)')
        self.sep = separator
        info = self._fields(lines[1:ends[0]], separator)
        self.decimal = info.get('Decimal_Separator', ['.'])[0] or '.'
        if self.decimal not in ('.', ','):
            raise self.fail(f'unknown Decimal_Separator {self.decimal!r}')
        self.x_columns = info.get('X_Columns', ['One'])[0].capitalize()
        if self.x_columns not in ('No', 'One', 'Multi'):
            raise self.fail(f'unknown X_Columns {self.x_columns!r} (No, One or Multi)')
        if len(ends) < 2:
            raise self.fail(f'no data segment: a segment header ending with {self.END} is '
                            f'missing')
        segments = []
        for k, end in enumerate(ends[1:]):
            head = self._fields(lines[ends[k] + 1:end], self.sep)
            stop = ends[k + 2] if k + 2 < len(ends) else len(lines)
            segments.append(self._segment(lines, head, end + 1, stop))
        self._join(segments)

    @staticmethod
    def _fields(lines: list[str], sep: str) -> dict[str, list[str]]:
        out: dict[str, list[str]] = {}
        for line in lines:
            cells = [c.strip() for c in line.split(sep)]
            if cells and cells[0]:
                out.setdefault(cells[0], [c for c in cells[1:]] or [''])
        return out

    def _segment(self, lines: list[str], head: dict, first: int, stop: int) -> dict:
        body = [(i + 1, line) for i, line in enumerate(lines[first:stop], start=first)
                if line.strip().strip(self.sep)]
        # a segment header may follow: it starts after the data of this segment
        if not body:
            raise self.fail(f'line {first + 1}: empty data segment')
        names_line, data = body[0], body[1:]
        names = [c.strip() for c in names_line[1].split(self.sep)]
        while names and not names[-1]:
            names.pop()
        if names and names[-1] == 'Comment':
            names.pop()  # free text after the channels, never a number
        if names[0] != 'X_Value' and self.x_columns != 'No':
            raise self.fail(f'line {names_line[0]}: the column names should start with '
                            f"'X_Value', got {names[0]!r}")
        numbers = []
        for number, line in data:
            cells = line.split(self.sep)
            if cells and _number(cells[0], self.decimal) is None:
                if cells[0].strip() in ('Channels', 'Samples', 'Date', 'Time', 'X0'):
                    break  # the next segment's header
                raise self.fail(f'line {number}: cannot read {shown(cells[0].strip())} as a '
                                f'number', names[0])
            row = []
            for j, cell in enumerate(cells[:len(names)]):
                value = _number(cell, self.decimal)
                if value is None:
                    raise self.fail(f'line {number}: cannot read {shown(cell.strip())} as a '
                                    f'number', names[j])
                row.append(value)
            numbers.append(row)
        table = np.full((len(numbers), len(names)), np.nan)
        for i, row in enumerate(numbers):
            table[i, :min(len(row), len(names))] = row[:len(names)]
        return {'head': head, 'names': names, 'values': table}

    def _join(self, segments: list[dict]) -> None:
        names = segments[0]['names']
        for seg in segments[1:]:
            if seg['names'] != names:
                raise self.fail(f'segments have different columns ({names} then '
                                f'{seg["names"]}); import them as separate sources')
        self.names = names
        self.values = np.concatenate([seg['values'] for seg in segments])
        width = len(names)
        self.x_index = [0] * width if self.x_columns == 'One' else list(range(width))
        if self.x_columns == 'Multi':
            for j in range(width):
                self.x_index[j] = j if names[j] == 'X_Value' else j - 1
        self.units = [''] * width
        self.own_time = [None] * width
        ys = [j for j in range(width) if names[j] != 'X_Value']
        for k, j in enumerate(ys):
            unit = segments[0]['head'].get('Y_Unit_Label', [])
            self.units[j] = unit[k] if k < len(unit) else ''
        if self.x_columns == 'No':
            parts = []
            for seg in segments:
                x0 = [_number(v, self.decimal) for v in seg['head'].get('X0', [])]
                dx = [_number(v, self.decimal) for v in seg['head'].get('Delta_X', [])]
                if len(x0) < len(ys) or len(dx) < len(ys) or None in x0 or None in dx:
                    raise self.fail('X_Columns is No but the segment header lacks X0 or '
                                    'Delta_X for every channel')
                n = len(seg['values'])
                parts.append([x0[k] + dx[k] * np.arange(n) for k in range(len(ys))])
            for k, j in enumerate(ys):
                self.own_time[j] = np.concatenate([p[k] for p in parts])

    def column(self, key: int | str) -> Column:
        """Return column ``key``; its time is its X column (or X0 + k Delta_X)."""
        width = len(self.names)
        if isinstance(key, int):
            if not 0 <= key < width:
                raise self.fail(f'no such column: the file has {width} columns (0 to '
                                f'{width - 1})', key)
            j = key
        else:
            hits = [j for j, n in enumerate(self.names) if n == key.strip()]
            if len(hits) != 1:
                raise self.fail((f'{len(hits)} columns have this name; give a 0-based index'
                                 if hits else 'no column has this name; names: '
                                 + ', '.join(shown(n) for n in self.names)), key)
            j = hits[0]
        time = self.own_time[j]
        if time is None and self.names[j] != 'X_Value':
            time = self.values[:, self.x_index[j]]
        return Column(key=str(key), name=self.names[j], unit=self.units[j],
                      values=self.values[:, j], time=time)


__all__ = ['DELIMITERS', 'FORMATS', 'GZIP_FORMATS', 'GZIP_SUFFIX', 'NA_TOKENS', 'SNIFF_LINES',
           'Column', 'LvmFile', 'MatFile', 'MdfFile', 'MeasuredFile', 'TextFile', 'format_suffix',
           'is_gzip', 'open_measured', 'shown', 'split_unit']
