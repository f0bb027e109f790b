# SPDX-License-Identifier: Apache-2.0
"""Bags -> identification -> results store: one path for synthetic and recorded trials.

No ROS: the bags are written by ``driver-sim simulate --out`` (rosbags) and the batch
runs in real worker processes, and on a real local Dask cluster on loopback.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.analysis.trial_identification import identification_data_from_trial
from driver_sim.cli import main
from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.conventions import rad
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road_generators import RandomRoadParams, random_road
from driver_sim.identification import fit_driver_model, from_simulation
from driver_sim.io.bag import TOPIC_TYPES, BagWriter
from driver_sim.io.results_store import ResultsStore
from driver_sim.io.simulation_file import write_simulation_bag
from driver_sim.io.trial_data import load_trial
from driver_sim.offline.batch import FitJob, make_jobs, run_batch, run_job

TRUTH = VirtualDriverParams(DriverParams('G_I', q_y=0.05, q_theta=5.0), loop_delay_s=0.2,
                            noise=NoiseParams(rms_rad=rad(2.0), colour='M'))


def _simulate(seed: int, duration_s: float = 60.0, driver: VirtualDriverParams = TRUTH):
    road = random_road(20.0 * (duration_s + 10.0), RandomRoadParams(cutoff_cycles_per_m=0.05),
                       rng=np.random.default_rng(seed)).with_metadata(seed=seed)
    sim = simulate_closed_loop(road, driver, speed_mps=20.0, duration_s=duration_s,
                               rng=np.random.default_rng(seed + 100))
    return road, sim


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('bags')
    out = []
    for seed in (1, 2):
        road, sim = _simulate(seed)
        out.append(write_simulation_bag(sim, road, TRUTH, root / f'trial_{seed}',
                                        metadata={'session': 'unit', 'trial_index': seed}))
    return root, out


def test_a_simulated_bag_gives_the_same_data_as_the_simulation(tmp_path):
    """The bag path (rosbags, resampling, offline preview) equals the in-memory one."""
    road, sim = _simulate(5)
    bag = write_simulation_bag(sim, road, TRUTH, tmp_path / 'b')
    from_bag = identification_data_from_trial(load_trial(bag))
    direct = from_simulation(sim, skip_s=10.0)
    assert from_bag.n_samples == direct.n_samples
    assert_allclose(from_bag.steer_wheel_angle_rad, direct.steer_wheel_angle_rad, atol=1e-12)
    # one rate rule (the driver's backward difference), also across the warm-up cut
    assert_allclose(from_bag.steer_wheel_rate_radps, direct.steer_wheel_rate_radps, atol=1e-9)
    assert_allclose(from_bag.yaw_rate_radps, direct.yaw_rate_radps, atol=1e-12)
    assert_allclose(from_bag.preview_offsets_m, direct.preview_offsets_m, atol=1e-9)
    assert from_bag.metadata['driver']['truth']['q_theta'] == 5.0


def test_noise_free_trial_identifies_its_truth_through_a_bag(tmp_path):
    quiet = VirtualDriverParams(TRUTH.driver, loop_delay_s=0.2)
    road, sim = _simulate(6, driver=quiet)
    data = identification_data_from_trial(load_trial(write_simulation_bag(
        sim, road, quiet, tmp_path / 'b')))
    fit = fit_driver_model(data, 'G_I', delay_s=0.2)
    assert fit.parameters['q_y'] == pytest.approx(0.05, rel=0.01)
    assert fit.parameters['q_theta'] == pytest.approx(5.0, rel=0.01)


def test_too_short_and_free_speed_trials_are_refused_with_the_reason(tmp_path):
    road, sim = _simulate(7, duration_s=15.0)
    short = load_trial(write_simulation_bag(sim, road, TRUTH, tmp_path / 'short'))
    with pytest.raises(Exception, match=r'only 5\.0 s remain after the 10 s warm-up'):
        identification_data_from_trial(short)


def _bad_bags(root: Path) -> dict[str, Path]:
    corrupt = root / 'corrupt'
    w = BagWriter(corrupt, {'vehicle_state': TOPIC_TYPES['vehicle_state']})
    w.close()
    next(corrupt.glob('*.mcap')).write_bytes(b'garbage' * 100)
    lonely = root / 'no_road'
    w = BagWriter(lonely, {'vehicle_state': TOPIC_TYPES['vehicle_state']},
                  custom_data={'driver_sim.trial': json.dumps({'speed_mps': 20.0})})
    w.close()
    road, sim = _simulate(8, duration_s=15.0)
    short = write_simulation_bag(sim, road, TRUTH, root / 'short')
    return {'corrupt': corrupt, 'no_road': lonely, 'short': short}


def test_batch_records_bad_bags_as_errors_and_goes_on(bags, tmp_path):
    root, good = bags
    bad = _bad_bags(tmp_path)
    jobs = make_jobs([*good, *bad.values()], ['G_I'], [0.2], sweep=False)
    store = ResultsStore(tmp_path / 'r.sqlite')
    summary = run_batch(jobs, store, workers=2)
    rows = {Path(r['bag_path']).name: r for r in store.rows()}
    assert summary.rows == 5 and summary.errors == 3
    assert {rows[g.name]['status'] for g in good} <= {'ok', 'flagged'}
    assert 'cannot be read' in rows['corrupt']['message']
    assert 'no vehicle_state messages' in rows['no_road']['message'] \
        or 'no road' in rows['no_road']['message']
    assert 'only 5.0 s remain' in rows['short']['message']
    store.close()


def test_an_interrupted_batch_resumes_where_it_stopped(bags, tmp_path):
    _, good = bags
    jobs = make_jobs(good, ['G_I', 'G_III'], [0.15, 0.2], sweep=False)
    store = ResultsStore(tmp_path / 'r.sqlite')
    first = run_batch(jobs[:3], store, workers=1)      # "interrupted" after 3 of 8 jobs
    assert first.rows == 3
    second = run_batch(jobs, store, workers=2)
    assert second.skipped == 3 and second.rows == len(jobs) - 3
    assert len(list(store.rows())) == len(jobs)
    third = run_batch(jobs, store, workers=2)
    assert third.rows == 0 and third.skipped == len(jobs)
    store.close()


def test_a_delay_sweep_writes_one_row_per_delay_on_one_window(bags, tmp_path):
    _, good = bags
    jobs = make_jobs(good[:1], ['G_I'], [0.1, 0.2, 0.3], sweep=True)
    store = ResultsStore(tmp_path / 'r.sqlite')
    run_batch(jobs, store, workers=1)
    rows = sorted(store.rows(), key=lambda r: r['delay_s'])
    assert [r['delay_s'] for r in rows] == [0.1, 0.2, 0.3]
    assert len({r['n_samples'] for r in rows}) == 1                    # same cost window
    xi = [r['xi_upsilon_deg'] for r in rows]
    assert xi[1] == min(xi)                                            # the true delay fits best
    store.close()


def test_a_worker_prepares_a_bag_once_for_its_models_and_again_when_it_changes(bags,
                                                                           tmp_path):
    """run_job keeps a worker's last prepared bags by content hash (batch._kept_bag):
    the second model's job reuses the first's data and gives the rows a fresh read gives;
    a bag re-recorded at the same path is a new key, read again."""
    from driver_sim.offline import batch

    _, good = bags
    bag = tmp_path / 'trial'
    shutil.copytree(good[0], bag)
    g_i, g_iii = make_jobs([bag], ['G_I', 'G_III'], [0.2], sweep=False)
    batch._KEPT.clear()
    run_job(g_i)
    kept = batch._KEPT[(g_i.fingerprint, False)]
    data = kept.data
    assert data is not None
    assert batch._kept_bag(g_iii) is kept                     # the same objects, not re-read
    rows = run_job(g_iii)
    assert kept.data is data                                   # nor prepared again
    batch._KEPT.clear()
    fresh = run_job(g_iii)
    drop = ('wall_time_s', 'created_utc', 'id')
    assert [{k: v for k, v in r.items() if k not in drop} for r in rows] == \
        [{k: v for k, v in r.items() if k not in drop} for r in fresh]
    shutil.rmtree(bag)
    shutil.copytree(good[1], bag)                              # re-recorded in place
    (again,) = make_jobs([bag], ['G_I'], [0.2], sweep=False)
    assert again.fingerprint != g_i.fingerprint
    row = run_job(again)[0]
    direct = fit_driver_model(identification_data_from_trial(load_trial(good[1])), 'G_I',
                              delay_s=0.2)
    assert row['bag_fingerprint'] == again.fingerprint
    assert row['q_y'] == pytest.approx(
        direct.parameters['q_y'], rel=1e-12)
    assert len(batch._KEPT) <= batch.PREPARED_TRIALS_KEPT
    batch._KEPT.clear()


def crash_on_second_bag(job: FitJob) -> list:
    """A job function whose worker dies on one bag (a segfault, an OOM kill)."""
    if job.bag.endswith('trial_2'):
        os._exit(13)
    return run_job(job)


def test_a_crashed_worker_loses_only_its_own_job(bags, tmp_path):
    _, good = bags
    jobs = make_jobs(good, ['G_I'], [0.2], sweep=False)
    store = ResultsStore(tmp_path / 'r.sqlite')
    summary = run_batch(jobs, store, workers=2, job_fn=crash_on_second_bag)
    all_rows = list(store.rows())
    rows = {Path(r['bag_path']).name: r for r in all_rows}
    assert len(all_rows) == 2                         # one row each, none duplicated
    # trial_1 ran beside the crash (it broke the pool under it) and is re-run on its own
    assert rows['trial_1']['status'] in ('ok', 'flagged')
    assert rows['trial_2']['status'] == 'error' and 'died' in rows['trial_2']['message']
    assert summary.crashed_workers >= 1
    store.close()


def test_the_same_batch_runs_on_a_local_dask_cluster(bags, tmp_path):
    distributed = pytest.importorskip('dask.distributed')
    _, good = bags
    jobs = make_jobs(good, ['G_I'], [0.2], sweep=False)
    store = ResultsStore(tmp_path / 'r.sqlite')
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host='127.0.0.1', dashboard_address=None) as cluster:
        summary = run_batch(jobs, store, scheduler=cluster.scheduler_address)
    assert summary.rows == 2 and summary.errors == 0
    local = ResultsStore(tmp_path / 'local.sqlite')
    run_batch(jobs, local, workers=1)
    a = {r['bag_path']: r['q_theta'] for r in store.rows()}
    b = {r['bag_path']: r['q_theta'] for r in local.rows()}
    assert a == pytest.approx(b, rel=1e-12)                           # same numbers anywhere
    store.close()
    local.close()


def test_identify_cli_and_csv_export(bags, tmp_path, capsys):
    root, _ = bags
    store = tmp_path / 'r.sqlite'
    assert main(['identify', str(root), '--models', 'G_I,G_II', '--delay-s', '0.2',
                 '--store', str(store), '--workers', '2', '--json']) == 0
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert d['bags'] == 2 and d['rows_written'] == 4 and d['errors'] == 0
    assert d['skipped_free_speed'] == []
    csv_path = tmp_path / 'out.csv'
    assert main(['results', 'export', '--store', str(store), '--csv', str(csv_path)]) == 0
    header = csv_path.read_text().splitlines()[0].split(',')
    for col in ('model', 'q_y', 'q_theta', 'delay_s', 'xi_upsilon_deg', 'speed_mps', 'subject'):
        assert col in header
    with sqlite3.connect(store) as db:                   # a real database, documented schema
        assert db.execute('SELECT count(*) FROM fits').fetchone()[0] == 4
        cov, diag = db.execute("SELECT covariance_json, diagnostics_json FROM fits WHERE "
                               "model = 'G_I'").fetchone()
    assert set(json.loads(cov)) == {'q_y', 'q_theta'}     # the whole covariance, kept
    assert len(json.loads(diag)['acf']) == 25
    rows = list(csv.DictReader(csv_path.open()))
    own = [r for r in rows if r['model'] == 'G_I']         # the virtual driver's own model
    assert len(own) == 2 and all(r['truth_q_y'] and r['bias_q_y_percent'] for r in own)
    other = [r for r in rows if r['model'] == 'G_II']      # no truth for another model
    assert len(other) == 2 and not any(r['truth_q_y'] or r['bias_q_y_percent'] for r in other)
    assert all(-1.0 <= float(r['corr_q_y_q_theta']) <= 1.0 for r in rows)


def test_report_writes_the_chapter_5_figures_and_an_index(bags, tmp_path):
    pytest.importorskip('matplotlib')
    from driver_sim.offline.report import write_report

    _, good = bags
    store = ResultsStore(tmp_path / 'r.sqlite')
    run_batch(make_jobs(good, ['G_I'], [0.1, 0.2, 0.3], sweep=True), store, workers=2)
    store.add([{'job_key': 'broken', 'bag_path': '/nowhere', 'model': 'G_I',
                'status': 'error', 'message': 'BagFormatError: /nowhere is not a bag'}])
    store.close()
    steps: list[int] = []
    index = write_report(tmp_path / 'r.sqlite', tmp_path / 'report', max_time_histories=1,
                         progress=steps.append)
    assert steps == [1, 2, 3, 4, 5]                            # REPORT_SECTIONS
    text = index.read_text()
    pngs = sorted(p.name for p in (tmp_path / 'report').glob('*.png'))
    for stem in ('weights_G_I_q_y_by_width_m', 'xi_vs_delay_G_I', 'history_G_I_20mps',
                 'psd_G_I_20mps', 'resid_G_I_20mps', 'controllers_20mps'):
        assert any(p.startswith(stem) for p in pngs), stem
    assert all((tmp_path / 'report' / p).stat().st_size > 5000 for p in pngs)
    assert all(p in text for p in pngs)
    assert '/nowhere is not a bag' in text                     # failed jobs are listed
    assert 'the lowest mean Xi(eps) over the' in text           # the delay, and why


def test_free_speed_trials_are_skipped_by_identify_not_failed(bags, tmp_path, capsys):
    """Track 16 of a Table 5.1 session has no single U: identify leaves it out and says so."""
    root, _ = bags
    road, sim = _simulate(9)
    free = write_simulation_bag(sim, road, TRUTH, root / 'free_speed',
                                metadata={'speed_mps': 0.0})
    try:
        assert main(['identify', str(root), '--models', 'G_I', '--store',
                     str(tmp_path / 'r.sqlite'), '--workers', '1', '--json']) == 0
        d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        assert d['bags'] == 2 and d['errors'] == 0
        assert d['skipped_free_speed'] == [str(free)]
    finally:
        shutil.rmtree(free)
