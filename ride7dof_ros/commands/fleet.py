# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof fleet FLEET.yaml --out DIR [--scheduler ADDRESS] [--workers N]``: many gap diagnoses.

A fleet file lists recording sets, one per vehicle, each diagnosed as ``ride7dof gap`` would
(:func:`~ride7dof_ros.diagnosis.pipeline.diagnose`, then ``report.json``, ``report.html`` and
``model.yaml``), one Dask task per entry on the engine of ``ride7dof sweep``
(:mod:`ride7dof_ros.study.engine`)::

    - name: car_001                 # folder of its reports in DIR (unique)
      vehicle: car_001/vehicle.yaml # optional: nominal vehicle YAML or model file without effects
      train: [car_001/rec/train_pitch, car_001/rec/train_left]
      holdout: [car_001/rec/holdout_step]
      candidates: [parameter:kt]    # optional, as gap --candidates
      max_effects: 3                # optional
    - name: car_002
      ...

(or the same list under a ``cars`` key). Paths are relative to the fleet file; the workers read
the recordings themselves, so on a remote cluster they must see the same paths. The reports
come back to the client, which writes them to ``DIR/<name>/``: the workers need no shared disk
for the output. An entry whose ``DIR/<name>/report.json`` exists is skipped (resume) unless
``--force``. Each diagnosis runs its candidate fits in its own worker process
(``diagnose(n_jobs=1)``): the Dask workers are the parallelism, not a fork pool per task.
``DIR/fleet.json`` and ``DIR/fleet.csv`` list every entry with its verdict, or its error.
"""

from __future__ import annotations

import argparse
import csv
import json
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ride7dof_ros.errors import Ride7dofError, StudyError

#: Keys of a fleet entry.
ENTRY_KEYS = ('name', 'vehicle', 'train', 'holdout', 'candidates', 'max_effects')
#: Files of a diagnosis's output folder that go back to the client.
REPORT_FILES = ('report.json', 'report.html', 'model.yaml')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fleet``."""
    parser.add_argument('fleet', type=Path, help='fleet YAML: a list of recording sets')
    parser.add_argument('--out', required=True, type=Path,
                        help='output folder: one report folder per entry, fleet.json/csv')
    parser.add_argument('--scheduler', help='address of a running Dask scheduler '
                                            '(tcp://host:8786); a local cluster by default')
    parser.add_argument('--workers', type=int,
                        help='worker processes of the local cluster (default: one per core)')
    parser.add_argument('--force', action='store_true',
                        help='diagnose again the entries whose report exists')


def _paths(where: str, value: Any, base: Path) -> list[str]:
    values = value if isinstance(value, (list, tuple)) else [value]
    if not values or not all(isinstance(v, str) and v for v in values):
        raise StudyError(f'{where}: a non-empty list of recording folders, got {value!r}')
    return [str(p if (p := Path(v)).is_absolute() else base / p) for v in values]


def load_fleet(path: str | Path) -> list[dict[str, Any]]:
    """
    Read a fleet file into its entries, paths made absolute.

    Raises
    ------
    StudyError
        One line naming the bad entry and key: not a list, a missing train or holdout, an
        unknown key, a name twice.

    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise StudyError(f'cannot read fleet file {path}: {err}') from err
    if isinstance(data, Mapping) and set(data) == {'cars'}:
        data = data['cars']
    if not isinstance(data, list) or not data:
        raise StudyError(f'fleet {path}: a non-empty list of recording sets (or cars: [...])')
    base, entries, names = path.parent, [], set()
    for i, item in enumerate(data):
        where = f'fleet {path}: [{i}]'
        if not isinstance(item, Mapping):
            raise StudyError(f'{where}: a mapping {{name, train, holdout, ...}}, got {item!r}')
        unknown = sorted(str(k) for k in item if k not in ENTRY_KEYS)
        if unknown:
            raise StudyError(f'{where}.{unknown[0]}: unknown key; known: '
                             f'{", ".join(ENTRY_KEYS)}')
        name = str(item.get('name', f'entry_{i:04d}'))
        if not name or '/' in name or name in ('.', '..'):
            raise StudyError(f'{where}.name: a folder name, got {name!r}')
        if name in names:
            raise StudyError(f'{where}.name: {name!r} appears twice')
        names.add(name)
        for key in ('train', 'holdout'):
            if key not in item:
                raise StudyError(f'{where}.{key}: missing')
        vehicle = item.get('vehicle')
        if vehicle is not None:
            vehicle = _paths(f'{where}.vehicle', vehicle, base)[0]
        max_effects = item.get('max_effects', 3)
        if isinstance(max_effects, bool) or not isinstance(max_effects, int) or max_effects < 1:
            raise StudyError(f'{where}.max_effects: a positive integer, got {max_effects!r}')
        candidates = item.get('candidates')
        if candidates is not None and (not isinstance(candidates, (list, tuple))
                                       or not all(isinstance(c, str) for c in candidates)):
            raise StudyError(f'{where}.candidates: a list of effect names, got {candidates!r}')
        entries.append({'name': name, 'vehicle': vehicle,
                        'train': _paths(f'{where}.train', item['train'], base),
                        'holdout': _paths(f'{where}.holdout', item['holdout'], base),
                        'candidates': list(candidates) if candidates else None,
                        'max_effects': max_effects})
    return entries


def diagnose_recordings(train: Sequence[str | Path], holdout: Sequence[str | Path],
                        out: str | Path, *, vehicle: str | Path | None = None,
                        candidates: Sequence[str] | None = None, max_effects: int = 3,
                        n_jobs: int = 1) -> dict[str, Any]:
    """
    Diagnose recordings as ``ride7dof gap`` does, with the pool size given; return the report.

    :func:`ride7dof_ros.commands.gap.run_diagnosis` with ``n_jobs``: 1 in a Dask task, where
    the workers are the parallelism (and a daemonic worker process may not fork a pool anyway).
    Writes ``out/report.json``, ``out/report.html`` and ``out/model.yaml`` (over any there).
    """
    from ride7dof_ros.commands.gap import parse_candidates, read_vehicle, run_diagnosis

    params = read_vehicle(Path(vehicle)) if vehicle is not None else None
    return run_diagnosis([Path(p) for p in train], [Path(p) for p in holdout], Path(out),
                         params=params, candidates=parse_candidates(candidates),
                         max_effects=max_effects, force=True, n_jobs=n_jobs)


def diagnose_entry(entry: Mapping[str, Any]) -> dict[str, Any]:
    """
    Diagnose one fleet entry (a Dask task); return its summary and its report files' bytes.

    A diagnosis that fails on purpose (a bad recording, a bad vehicle file) is a summary with
    ``status`` ``failed`` and the reason, not an exception.
    """
    start = time.perf_counter()
    summary: dict[str, Any] = {'name': entry['name'], 'status': 'ok', 'reason': '',
                               'verdict': None, 'train': len(entry['train']),
                               'holdout': len(entry['holdout'])}
    files: dict[str, bytes] = {}
    with tempfile.TemporaryDirectory() as tmp:
        try:
            report = diagnose_recordings(entry['train'], entry['holdout'], tmp,
                                         vehicle=entry.get('vehicle'),
                                         candidates=entry.get('candidates'),
                                         max_effects=entry.get('max_effects', 3), n_jobs=1)
            summary['verdict'] = report['verdict']
            files = {name: (Path(tmp) / name).read_bytes() for name in REPORT_FILES
                     if (Path(tmp) / name).exists()}
        except Ride7dofError as err:
            summary.update(status='failed',
                           reason=f'{type(err).__name__}: {" ".join(str(err).split())}')
    summary['seconds'] = time.perf_counter() - start
    return {'summary': summary, 'files': files}


def _write_summary(out: Path, rows: list[dict[str, Any]]) -> None:
    (out / 'fleet.json').write_text(json.dumps(rows, indent=1) + '\n')
    with open(out / 'fleet.csv', 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(['name', 'status', 'verdict', 'reason', 'train', 'holdout', 'seconds'])
        for r in rows:
            writer.writerow([r['name'], r['status'], json.dumps(r['verdict']), r['reason'],
                             r['train'], r['holdout'], r.get('seconds')])


def run(args: argparse.Namespace) -> int:
    """Diagnose every entry and write the reports and the fleet summary."""
    from ride7dof_ros.study import engine

    entries = load_fleet(args.fleet)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise StudyError(f'cannot create {out}: {err}') from err
    previous = {}
    if (out / 'fleet.json').exists():
        try:
            previous = {r['name']: r for r in json.loads((out / 'fleet.json').read_text())}
        except (OSError, ValueError, TypeError, KeyError):
            previous = {}
    done = {e['name'] for e in entries
            if not args.force and (out / e['name'] / 'report.json').exists()
            and e['name'] in previous}
    todo = [e for e in entries if e['name'] not in done]
    print(f'fleet: {len(entries)} entries ({len(done)} already in {out})')
    rows = {name: previous[name] for name in done}
    lost = 0
    if todo:
        with engine.open_client(args.scheduler, args.workers) as client:
            count = engine.worker_count(client)
            print(f'dask: {count} worker{"s" if count != 1 else ""} at '
                  f'{client.scheduler.address}; dashboard: {engine.dashboard(client)}')
            for index, result, error in engine.stream(client, diagnose_entry, todo):
                name = todo[index]['name']
                if error is not None:
                    lost += 1
                    print(f'{name}: lost: {type(error).__name__}: {error}')
                    continue
                summary = result['summary']
                folder = out / name
                folder.mkdir(parents=True, exist_ok=True)
                for file, data in result['files'].items():
                    (folder / file).write_bytes(data)
                rows[name] = summary
                text = (f'verdict {json.dumps(summary["verdict"])}' if summary['status'] == 'ok'
                        else f'failed: {summary["reason"]}')
                print(f'{name}: {text} ({summary["seconds"]:.1f} s)', flush=True)
    ordered = [rows[e['name']] for e in entries if e['name'] in rows]
    _write_summary(out, ordered)
    failed = sum(r['status'] != 'ok' for r in ordered)
    print(f'{len(ordered)} diagnosed: {len(ordered) - failed} ok, {failed} failed; wrote '
          f'{out / "fleet.json"} and {out / "fleet.csv"}')
    return 1 if lost else 0
