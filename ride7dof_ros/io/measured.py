# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The base of the readers of measured files: a :class:`MeasuredFile` and its :class:`Column`.

Every reader of :mod:`ride7dof_ros.io.readers` is a :class:`MeasuredFile`; the message helpers
:func:`shown` and :func:`split_unit` are shared by the readers and the importer.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np

from ride7dof_ros.errors import ImportDataError

_UNIT = re.compile(r'^(?P<name>.*?)\s*[\(\[](?P<unit>[^\(\)\[\]]*)[\)\]]\s*$')


@dataclasses.dataclass(frozen=True)
class Column:
    """
    One column of a measured file.

    Attributes
    ----------
    key : str
        How the column was found (its index or name), for messages.
    name : str
        Its name in the file ('' when it has none).
    unit : str
        Its unit as the file states it ('' when unknown).
    values : ndarray, shape (N,)
        The values, NaN where the file holds none.
    time : ndarray, shape (N,) or None
        The column's own time base (s) when the format gives one (LVM, MDF), else None.

    """

    key: str
    name: str
    unit: str
    values: np.ndarray
    time: np.ndarray | None = None


def shown(value: object, limit: int = 60) -> str:
    """Return ``repr(value)`` for a message: one line, at most ``limit`` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + '...'


def split_unit(header: str) -> tuple[str, str]:
    """Return ``(name, unit)`` of a header such as ``'Body (mm)'`` or ``'Force [N]'``."""
    match = _UNIT.match(header.strip())
    if match:
        return match['name'].strip(), match['unit'].strip()
    return header.strip(), ''


class MeasuredFile:
    """Base class of the readers: columns by 0-based index or by name."""

    format = ''

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def fail(self, problem: str, column: object = None) -> ImportDataError:
        """Return an ImportDataError naming this file, ``column`` and ``problem``."""
        where = f'{self.path}: ' if column is None else f'{self.path}: column {shown(column)}: '
        return ImportDataError(where + ' '.join(problem.split()))

    def column(self, key: int | str) -> Column:
        """Return the column ``key`` (a 0-based index or a name)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the file (binary formats keep it open while their columns are read)."""

    def __enter__(self) -> MeasuredFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def time_unit(self, column: Column, key: int | str | None) -> str:
        """Return the unit the file states for the time of ``column`` ('' when none)."""
        if key is None:
            return 's'  # a format's own time base (LVM X values, MDF masters) is in seconds
        time = self.column(key)
        return time.unit or split_unit(time.name)[1]

    def time_of(self, column: Column, key: int | str | None) -> np.ndarray:
        """
        Return the time values of ``column``: the column ``key``, or its own time base.

        Raises when ``key`` is None and the column has no time base of its own, or when the
        time column has another length.
        """
        if key is None:
            if column.time is None:
                raise self.fail(f'the {self.format} file gives no time base for this column; '
                                f'name its time column', column.key)
            return column.time
        time = self.column(key).values
        if len(time) != len(column.values):
            raise self.fail(f'time column {key!r} holds {len(time)} values, the column '
                            f'{len(column.values)}', column.key)
        return time


__all__ = ['Column', 'MeasuredFile', 'shown', 'split_unit']
