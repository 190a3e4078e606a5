# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The binary readers of :mod:`ride7dof_ros.io.readers`: MATLAB MAT files and ASAM MDF files.

MAT v4 to v7 are read with :func:`scipy.io.loadmat`, v7.3 (HDF5) with ``h5py``, MDF with
``asammdf`` (``h5py`` and ``asammdf`` are the ``mdf`` extra); the formats are described in
:mod:`ride7dof_ros.io.readers`.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np

from ride7dof_ros.errors import ImportDataError, missing_extra
from ride7dof_ros.io.measured import Column, MeasuredFile, shown

_INDEX = re.compile(r'^(?P<name>[^\[\]]+)\[\s*(?::\s*,\s*(?P<col>\d+)|(?P<row>\d+)\s*,\s*:)'
                    r'\s*\]$')


class MatFile(MeasuredFile):
    """MATLAB MAT file, v4 to v7 (scipy) or v7.3 (h5py), see the module docstring."""

    format = 'mat'

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        try:  # the optional 'mdf' extra, for v7.3 files only
            import h5py
        except ModuleNotFoundError:
            h5py = None
        self._h5 = None
        self._vars: dict = {}
        if h5py is not None and h5py.is_hdf5(str(path)):
            try:
                self._h5 = h5py.File(path, 'r')
            except OSError as err:
                raise self.fail(f'cannot open the MAT v7.3 (HDF5) file: {err}') from err
            self.version = '7.3'
            return
        from scipy.io import loadmat

        try:
            self._vars = loadmat(path, simplify_cells=True)
        except NotImplementedError as err:
            if h5py is None:  # scipy reads v4 to v7 and refuses v7.3 (HDF5) so
                raise missing_extra('h5py', 'mdf', 'reading a MAT v7.3 (HDF5) file') from err
            raise self.fail(f'unsupported MAT file: {err}') from err
        except Exception as err:  # scipy raises ValueError, TypeError... on corrupt files
            raise self.fail(f'cannot read the MAT file: {type(err).__name__}: '
                            f'{err}') from err
        self.version = '5'

    def close(self) -> None:
        """Close the HDF5 file of a v7.3 file."""
        if self._h5 is not None:
            self._h5.close()

    def _names(self) -> list[str]:
        if self._h5 is not None:
            found: list[str] = []
            try:
                self._h5.visititems(lambda name, obj: found.append(name.replace('/', '.'))
                                    if hasattr(obj, 'shape') and not name.startswith('#')
                                    else None)
            except (KeyError, OSError, RuntimeError, ValueError):  # a damaged file
                found.append('(the rest cannot be read)')
            return found
        return [k for k in self._vars if not k.startswith('__')]

    def _lookup(self, name: str, key: str) -> np.ndarray:
        parts = name.strip().split('.')
        try:
            if self._h5 is not None:
                obj = self._h5['/'.join(parts)]
                if not hasattr(obj, 'shape'):
                    raise self.fail('is a struct (HDF5 group), not an array; name one of its '
                                    'fields', key)
                if obj.attrs.get('MATLAB_class', b'double') in (b'char', b'cell', b'struct'):
                    raise self.fail(f'holds MATLAB {obj.attrs["MATLAB_class"].decode()}, '
                                    f'not numbers', key)
                return np.asarray(obj[()]).T  # HDF5 stores MATLAB's column-major arrays
            obj = self._vars
            for part in parts:
                obj = obj[part]
            return obj
        except ImportDataError:
            raise
        except (OSError, RuntimeError, ValueError) as err:  # h5py on a damaged file
            raise self.fail(f'cannot read: {type(err).__name__}: {err}', key) from err
        except (KeyError, TypeError, IndexError) as err:
            names = self._names()
            raise self.fail('no such variable; variables: '
                            + ', '.join(shown(n) for n in names[:20])
                            + (' ...' if len(names) > 20 else ''), key) from err

    def column(self, key: int | str) -> Column:
        """Return variable ``key`` (``name``, ``name[:, k]`` or ``name[k, :]``) as a column."""
        if not isinstance(key, str):
            raise self.fail('a MAT file column is a variable name, not an index', key)
        match = _INDEX.match(key.strip())
        name = match['name'].strip() if match else key
        raw = self._lookup(name, key)
        try:
            array = np.asarray(raw, dtype=float)
        except (TypeError, ValueError) as err:
            raise self.fail(f'holds {type(raw).__name__} data, not numbers', key) from err
        if match:
            if array.ndim != 2:
                raise self.fail(f'{name} has shape {array.shape}; an index needs a matrix', key)
            k = int(match['col'] if match['col'] is not None else match['row'])
            axis = 1 if match['col'] is not None else 0
            if k >= array.shape[axis]:
                raise self.fail(f'{name} has shape {array.shape}: index {k} is out of range',
                                key)
            array = array[:, k] if axis == 1 else array[k, :]
        elif array.ndim == 0 or (array.ndim == 2 and min(array.shape) > 1) or array.ndim > 2:
            raise self.fail(f'has shape {array.shape}, not a vector; pick a column with '
                            f'{name}[:, k] or a row with {name}[k, :]', key)
        return Column(key=key, name=name, unit='', values=array.ravel())


class MdfFile(MeasuredFile):
    """ASAM MDF file (asammdf), see the module docstring."""

    format = 'mdf'

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        try:  # the optional 'mdf' extra
            from asammdf import MDF
        except ModuleNotFoundError as err:
            raise missing_extra('asammdf', 'mdf', 'reading an MDF file') from err

        try:
            with path.open('rb') as stream:
                ident = stream.read(8)
        except OSError as err:
            raise self.fail(f'cannot read: {err.strerror or err}') from err
        if ident not in (b'MDF     ', b'UnFinMF '):
            raise self.fail(f'not an MDF file: it starts with {shown(ident)}, not '
                            f"b'MDF     '")
        problem = None
        try:
            with _quiet('asammdf'):
                self._mdf = MDF(path)
        except Exception as err:  # asammdf raises MdfException, OSError, struct errors...
            problem = f'cannot read the MDF file: {type(err).__name__}: {err}'
        if problem is not None:
            _collect_quietly()
            raise self.fail(problem)

    def close(self) -> None:
        """Close the MDF file."""
        with _quiet('asammdf'):
            self._mdf.close()

    def _get(self, key: str, group: int | None = None):
        try:
            with _quiet('asammdf'):
                if group is None:
                    return self._mdf.get(key)
                return self._mdf.get(key, group=group, index=self._index(key, group))
        except Exception as err:  # MdfException for missing or ambiguous names
            raise self.fail(' '.join(str(err).split()), key) from err

    def _index(self, key: str, group: int) -> int:
        for g, index in self._mdf.channels_db.get(key, ()):
            if g == group:
                return index
        raise self.fail(f'is not a channel of channel group {group}', key)

    def _master_name(self, group: int) -> str:
        index = self._mdf.masters_db.get(group)
        return '' if index is None else self._mdf.groups[group].channels[index].name

    def column(self, key: int | str) -> Column:
        """Return channel ``key`` with its group's master time stamps."""
        if not isinstance(key, str):
            raise self.fail('an MDF column is a channel name, not an index', key)
        signal = self._get(key)
        try:
            values = np.asarray(signal.samples, dtype=float)
        except (TypeError, ValueError) as err:
            raise self.fail(f'holds {signal.samples.dtype} samples, not numbers', key) from err
        if values.ndim != 1:
            raise self.fail(f'holds samples of shape {values.shape[1:]}, not scalars', key)
        return Column(key=key, name=key, unit=str(signal.unit or ''), values=values,
                      time=np.asarray(signal.timestamps, dtype=float))

    def time_unit(self, column: Column, key: int | str | None) -> str:
        """Return ``'s'`` for the master channel, else the named channel's unit."""
        if key is None:
            return 's'
        group = self._get(column.key).group_index
        if key == self._master_name(group):
            return 's'
        return str(self._get(str(key), group).unit or '')

    def time_of(self, column: Column, key: int | str | None) -> np.ndarray:
        """Return the master time stamps, or the samples of another channel of its group."""
        if key is None:
            return column.time
        signal = self._get(column.key)
        group = signal.group_index
        if key == self._master_name(group):
            return column.time
        time = np.asarray(self._get(str(key), group).samples, dtype=float)
        if len(time) != len(column.values):
            raise self.fail(f'time channel {key!r} holds {len(time)} samples, the channel '
                            f'{len(column.values)}', column.key)
        return time


def _collect_quietly() -> None:
    """
    Collect the half-built reader asammdf leaves behind when it refuses a file, now.

    Its ``MDF4.__del__`` fails on such an object; left to a later garbage collection it would
    report that failure at a random point of the program (and, inside :func:`ast.parse`, trip
    CPython 3.11's recursion-depth check). Collected here with the report silenced.
    """
    import gc
    import sys

    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None
    try:
        gc.collect()
    finally:
        sys.unraisablehook = hook


class _quiet:
    """Silence a library's logger (asammdf logs errors it also raises)."""

    def __init__(self, name: str) -> None:
        self.logger = logging.getLogger(name)

    def __enter__(self):
        self.level = self.logger.level
        self.logger.setLevel(logging.CRITICAL + 1)

    def __exit__(self, *exc) -> None:
        self.logger.setLevel(self.level)


__all__ = ['MatFile', 'MdfFile']
