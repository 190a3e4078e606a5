# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A study's results on disk: one parquet part per finished batch, then the tidy tables.

``DIR/parts/part-*.parquet`` holds the rows of each batch as it completes (written to a
temporary name and renamed, so that a part is whole or absent); ``DIR/study.json`` the study's
fingerprint. A study run again on the same DIR skips every run whose id a part holds (resume);
one of another fingerprint (another vehicle, rate, duration or road length: other results for
the same ids) is refused. :meth:`ResultStore.table` gathers the parts into one row per run of
the study, in the study's order, written as ``results.parquet`` and ``results.csv``.
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ride7dof_ros.errors import StudyError, missing_extra
from ride7dof_ros.study.runs import METRICS
from ride7dof_ros.study.spec import Study

#: Files of a study's output folder.
STUDY_FILE = 'study.json'
PARTS = 'parts'
RESULTS_PARQUET = 'results.parquet'
RESULTS_CSV = 'results.csv'


def arrow() -> Any:
    """
    Return the ``pyarrow`` module with its parquet and csv modules loaded.

    Raises
    ------
    MissingExtraError
        When pyarrow is not installed (the ``study`` extra).

    """
    try:
        import pyarrow
        import pyarrow.csv  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ModuleNotFoundError as err:
        raise missing_extra('pyarrow', 'study', 'the results table') from err
    return pyarrow


def schema(study: Study) -> Any:
    """Return the results table's schema: the inputs, :data:`METRICS` and the status."""
    pa = arrow()
    fields = [('run_id', pa.string()), ('scenario', pa.string()), ('road_class', pa.string()),
              ('road_seed', pa.int64()), ('speed', pa.float64())]
    fields += [(name, pa.float64()) for name in study.param_names]
    fields += [(name, pa.float64()) for name in METRICS]
    fields += [('status', pa.string()), ('reason', pa.string()), ('comfort', pa.string()),
               ('seconds', pa.float64())]
    return pa.schema(fields)


class ResultStore:
    """
    The output folder of a study: its fingerprint, its parts and its tables.

    Parameters
    ----------
    out : path
        The folder (created if needed).
    study : Study
        The study whose results it holds.

    Raises
    ------
    StudyError
        When the folder cannot be created or holds another study's results.

    """

    def __init__(self, out: str | Path, study: Study) -> None:
        self.out = Path(out)
        self.study = study
        self.parts = self.out / PARTS
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise StudyError(f'cannot create {self.parts}: {err}') from err
        marker = self.out / STUDY_FILE
        mine = {'name': study.name, 'fingerprint': study.fingerprint()}
        if marker.exists():
            try:
                theirs = json.loads(marker.read_text())
            except (OSError, ValueError) as err:
                raise StudyError(f'cannot read {marker}: {err}') from err
            if theirs.get('fingerprint') != mine['fingerprint']:
                raise StudyError(f'{self.out} holds the results of another study '
                                 f'({theirs.get("name")!r}: another vehicle, rate, duration '
                                 f'or road length); choose another --out')
        else:
            marker.write_text(json.dumps(mine, indent=1) + '\n')

    def part_files(self) -> list[Path]:
        """Return the parts written so far."""
        return sorted(self.parts.glob('part-*.parquet'))

    def done_ids(self) -> set[str]:
        """Return the ids of the runs the parts hold."""
        pq = arrow().parquet
        done: set[str] = set()
        for path in self.part_files():
            try:
                done.update(pq.read_table(path, columns=['run_id']).column(0).to_pylist())
            except (OSError, ValueError) as err:
                raise StudyError(f'cannot read the part {path} (delete it to redo its runs): '
                                 f'{err}') from err
        return done

    def write_part(self, rows: Sequence[dict[str, Any]]) -> Path:
        """Write one batch's rows as a new part; return its path."""
        pa = arrow()
        table = pa.Table.from_pylist(list(rows), schema=schema(self.study))
        name = f'part-{uuid.uuid4().hex[:12]}.parquet'
        temporary = self.parts / f'.{name}.tmp'
        pa.parquet.write_table(table, temporary)
        os.replace(temporary, self.parts / name)
        return self.parts / name

    def table(self) -> Any:
        """Return one row per run of the study that a part holds, in the study's order."""
        pa = arrow()
        order = {run.run_id: run.index for run in self.study.runs()}
        rows: dict[str, dict[str, Any]] = {}
        want = schema(self.study)
        for path in self.part_files():
            part = pa.parquet.read_table(path)
            for row in part.to_pylist():
                if row['run_id'] in order:
                    rows[row['run_id']] = {name: row.get(name) for name in want.names}
        ordered = sorted(rows.values(), key=lambda row: order[row['run_id']])
        return pa.Table.from_pylist(ordered, schema=want)

    def write_tables(self, table: Any) -> tuple[Path, Path]:
        """Write ``results.parquet`` and ``results.csv``; return their paths."""
        pa = arrow()
        parquet, csv = self.out / RESULTS_PARQUET, self.out / RESULTS_CSV
        pa.parquet.write_table(table, parquet)
        pa.csv.write_csv(table, csv)
        return parquet, csv


__all__ = ['PARTS', 'RESULTS_CSV', 'RESULTS_PARQUET', 'ResultStore', 'STUDY_FILE', 'arrow',
           'schema']
