# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""``ride7dof sweep``: the study file, a run's figures, and the study on a Dask cluster."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from ride7dof_ros import cli
from ride7dof_ros.errors import StudyError
from ride7dof_ros.io.modelfile import vehicle_block
from ride7dof_ros.io.recording import read_recording
from ride7dof_ros.study.runs import METRICS, run_figures, run_one, run_scenario
from ride7dof_ros.study.spec import load_study, study_from_mapping

ROOT = Path(__file__).resolve().parents[1]


def _study(tmp_path: Path, sweep: dict, **extra) -> Path:
    data = {'name': 'unit', 'vehicle': str(ROOT / 'config' / 'vehicle_nominal.yaml'),
            'rate_hz': 200, 'duration': 4.0, 'batch_size': 4,
            'scenarios': [{'iso8608': {'seeds': [1, 2]}}], 'sweep': sweep}
    data.update(extra)
    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_grid_expands_into_every_combination_with_stable_ids(tmp_path):
    study = load_study(_study(tmp_path, {'speed': [10, 30, 3], 'road_class': ['b', 'C'],
                                         'cs_front': [1500, 6000, 4, 'log']}))
    runs = study.runs()
    assert len(runs) == 3 * 2 * 4 * 2
    cs = sorted({dict(r.params)['cs_front'] for r in runs})
    assert cs == pytest.approx([1500 * 4 ** (k / 3) for k in range(4)], rel=1e-12)
    assert {r.road_class for r in runs} == {'B', 'C'}
    assert len({r.run_id for r in runs}) == len(runs)
    again = load_study(tmp_path / 'study.yaml').runs()
    assert [r.run_id for r in again] == [r.run_id for r in runs]
    # One road per seed whatever the speed: long enough for the fastest run.
    assert study.road_length >= 30 * 4.0 + study.vehicle.wheelbase


def test_a_random_sample_stays_within_its_bounds(tmp_path):
    study = load_study(_study(tmp_path, {'mode': 'random', 'samples': 50, 'seed': 3,
                                         'speed': [5, 25], 'road_class': ['C'],
                                         'ks': [1e4, 4e4, 'log']}))
    runs = study.runs()
    assert len(runs) == 100
    ks = np.array([dict(r.params)['ks'] for r in runs])
    speeds = np.array([r.speed for r in runs])
    assert ks.min() >= 1e4 and ks.max() <= 4e4 and speeds.min() >= 5 and speeds.max() <= 25
    # Log-uniform: about half the draws below the geometric mean.
    assert 0.25 < np.mean(ks < 2e4) < 0.75


@pytest.mark.parametrize(('sweep', 'scenarios', 'message'), [
    ({'speed': [10, 20, 2], 'road_class': ['C'], 'cs_fornt': [1, 2, 2]}, None,
     'sweep.cs_fornt: unknown parameter'),
    ({'speed': [], 'road_class': ['C']}, None, 'empty axis'),
    ({'speed': [30, 10, 3], 'road_class': ['C']}, None, 'bad range, low 30 must be below'),
    ({'speed': [10, 20, 3], 'road_class': ['C'], 'ks': [0, 1e4, 3, 'log']}, None,
     'a log range needs a positive low bound'),
    ({'speed': [10, 20, 3], 'road_class': ['Z']}, None, "unknown ISO 8608 class 'Z'"),
    ({'speed': [10, 20, 3], 'road_class': ['C']}, [{'name': 'paper_pitch_test'}],
     'the road_class axis sweeps ISO 8608 roads'),
    ({'speed': [10, 20, 3]}, None, 'give the road class either here'),
])
def test_a_bad_study_is_one_line_and_exit_2(tmp_path, capsys, sweep, scenarios, message):
    extra = {'scenarios': scenarios} if scenarios else {}
    path = _study(tmp_path, sweep, **extra)
    with pytest.raises(StudyError, match=message):
        load_study(path)
    assert cli.main(['sweep', str(path), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('ride7dof sweep: error: study ')
    assert message in err[0]


@pytest.mark.slow
def test_a_run_equals_ride7dof_simulate_of_the_same_case(tmp_path, capsys):
    # The sweep's row against the figures of the recording `ride7dof simulate` writes of the
    # same scenario and vehicle (noise off, every channel), read back from disk.
    path = _study(tmp_path, {'speed': 12.5, 'road_class': ['D'],
                             'cs_front': {'values': [2200.0]}, 'ct': {'values': [40.0]}},
                  duration=6.0)
    study = load_study(path)
    run = study.runs()[1]
    row = run_one(study, run)
    assert row['status'] == 'ok', row['reason']
    scenario = tmp_path / 'case.yaml'
    scenario.write_text(yaml.safe_dump(study.iso_mapping(run)))
    vehicle = tmp_path / 'vehicle.yaml'
    vehicle.write_text(yaml.safe_dump(vehicle_block(study.params(run))))
    rec = tmp_path / 'rec'
    assert cli.main(['simulate', str(scenario), '--out', str(rec), '--no-noise', '--channels',
                     'all', '--rate', '200', '--vehicle', str(vehicle)]) == 0
    capsys.readouterr()
    figures = run_figures(read_recording(rec), study.params(run))
    for name in METRICS:
        assert row[name] == pytest.approx(figures[name], rel=1e-9, abs=1e-12), name
    assert row['comfort'] == figures['comfort']


def test_tire_load_and_lift_off_against_the_model_states(tmp_path):
    # Independent of run_figures' channel arithmetic: the tire force from the model's own
    # states and road, and the static loads of the quarter car from its masses by hand.
    data = {'vehicle': {'layout': 'quarter', 'cs': 400.0}, 'rate_hz': 200, 'duration': 8.0,
            'scenarios': [{'iso8608': {'seeds': [4], 'road_class': 'F'}}],
            'sweep': {'speed': 25.0}}
    study = study_from_mapping(data)
    run = study.runs()[0]
    row = run_one(study, run)
    params = study.params(run)
    from ride7dof_ros.core.sensors import SensorLayout
    from ride7dof_ros.core.simulation import simulate
    from ride7dof_ros.study.runs import study_channels

    trace = simulate(run_scenario(study, run), params, rate_hz=200,
                     layout=SensorLayout(channels=study_channels('quarter')))
    zu, zr = trace.states[:, 1], trace.road[:, 0]
    static = (params.mass + params.mu_front) * params.gravity
    dynamic = params.kt_front * ((zr - zr[0]) - (zu - zu[0]))
    assert row['tire_load_rms'] == pytest.approx(np.sqrt(np.mean(dynamic ** 2)) / static,
                                                 rel=1e-9)
    share = np.mean(static + dynamic < 0)
    assert 0.005 < share < 0.5, share  # a class F road at 25 m/s lifts the soft wheel off
    assert row['tire_unloaded'] == pytest.approx(share, abs=1e-12)


def test_an_invalid_vehicle_is_a_failed_row_with_its_reason(tmp_path):
    # Each axis is valid on its own; l_f 2.0 m on a 1.5 m wheelbase is not.
    study = load_study(_study(tmp_path, {'speed': 10.0, 'road_class': ['C'],
                                         'l_f': [1.0, 2.0, 2], 'wheelbase': [1.5, 3.0, 2]}))
    rows = [run_one(study, run) for run in study.runs()]
    bad = [r for r in rows if r['l_f'] == 2.0 and r['wheelbase'] == 1.5]
    assert len(bad) == 2 and all(r['status'] == 'failed' for r in bad)
    assert all('l_f must lie strictly between 0 and the wheelbase' in r['reason'] for r in bad)
    assert all(math.isnan(r['a_wz']) for r in bad)
    assert all(r['status'] == 'ok' for r in rows if r not in bad)


# --- on Dask ------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def scheduler():
    distributed = pytest.importorskip('dask.distributed')
    import logging

    import dask.config

    from ride7dof_ros.study.engine import WORKER_CONFIG

    with dask.config.set(WORKER_CONFIG), distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=':0',
            silence_logs=logging.ERROR) as c:
        yield c.scheduler_address


@pytest.mark.slow
def test_the_study_on_dask_equals_the_loop_and_resumes(tmp_path, capsys, scheduler):
    pq = pytest.importorskip('pyarrow.parquet')
    path = _study(tmp_path, {'speed': [8, 24, 3], 'road_class': ['B', 'D'],
                             'cs_front': [1500, 6000, 2, 'log']})
    out = tmp_path / 'out'
    assert cli.main(['sweep', str(path), '--out', str(out), '--scheduler', scheduler,
                     '--quiet']) == 0
    printed = capsys.readouterr().out
    assert "study 'unit': 24 runs (0 already in" in printed and '24 ok, 0 failed' in printed
    table = pq.read_table(out / 'results.parquet').to_pylist()
    study = load_study(path)
    assert [r['run_id'] for r in table] == [r.run_id for r in study.runs()]
    for row, run in zip(table, study.runs()):
        loop = run_one(study, run)
        # The same arithmetic; numpy's reductions may round the last bit differently on
        # buffers aligned otherwise in another process (seen: 1 ulp of a VDV).
        for name in METRICS:
            assert row[name] == pytest.approx(loop[name], rel=1e-13, abs=0.0), name
        assert row['speed'] == run.speed and row['cs_front'] == dict(run.params)['cs_front']
    csv = (out / 'results.csv').read_text().splitlines()
    assert len(csv) == 25 and '"a_wz"' in csv[0]
    html = (out / 'report.html').read_text()
    assert 'Comfort maps' in html and 'Comfort, road holding and travel' in html
    assert html.count('<img') == 2 and 'best for vertical comfort a_wz' in html
    # Resume: nothing to redo; then a lost part (an interrupted study) redoes its runs only.
    assert cli.main(['sweep', str(path), '--out', str(out), '--scheduler', scheduler,
                     '--quiet', '--no-report']) == 0
    assert '24 runs (24 already in' in capsys.readouterr().out
    parts = sorted((out / 'parts').glob('part-*.parquet'))
    assert len(parts) == 6
    parts[0].unlink()
    assert cli.main(['sweep', str(path), '--out', str(out), '--scheduler', scheduler,
                     '--quiet', '--no-report']) == 0
    assert '24 runs (20 already in' in capsys.readouterr().out
    again = pq.read_table(out / 'results.parquet').to_pylist()
    assert [r['run_id'] for r in again] == [r['run_id'] for r in table]
    for new, old in zip(again, table):
        assert {k: new[k] for k in METRICS} == pytest.approx({k: old[k] for k in METRICS},
                                                             rel=1e-13, abs=0.0)
    # Another study in the same folder is refused.
    other = _study(tmp_path, {'speed': [8, 40, 3], 'road_class': ['B']})
    assert cli.main(['sweep', str(other), '--out', str(out), '--scheduler', scheduler]) == 2
    assert 'holds the results of another study' in capsys.readouterr().err


def test_without_dask_the_engine_is_one_line_naming_the_extra(monkeypatch):
    import sys

    from ride7dof_ros.errors import MissingExtraError
    from ride7dof_ros.study import engine, results

    monkeypatch.setitem(sys.modules, 'dask', None)
    monkeypatch.setitem(sys.modules, 'pyarrow', None)
    with pytest.raises(MissingExtraError, match=r"pip install 'ride7dof_ros\[study\]'"):
        engine.distributed()
    with pytest.raises(MissingExtraError, match=r"'pyarrow'.*ride7dof_ros\[study\]"):
        results.arrow()


def _dies_once(marker: str) -> str:
    """Kill this worker process the first time (no marker yet), return 'done' the second."""
    import os

    if not os.path.exists(marker):
        open(marker, 'w').close()
        os._exit(1)
    return 'done'


@pytest.mark.slow
def test_a_batch_whose_worker_dies_is_run_again(tmp_path, scheduler):
    import cloudpickle
    from dask.distributed import Client

    from ride7dof_ros.study import engine

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        with Client(scheduler) as client:
            results = list(engine.stream(client, _dies_once, [str(tmp_path / 'died')]))
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert (tmp_path / 'died').exists()
    assert results == [(0, 'done', None)]
