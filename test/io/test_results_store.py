# SPDX-License-Identifier: Apache-2.0
"""The results store's later columns, older stores, and the CSV's truth and bias columns."""

from __future__ import annotations

import csv
import json
import sqlite3

import pytest

from driver_sim.io.results_store import ADDED_COLUMNS, COLUMNS, ResultsStore

ROW = {'job_key': 'k1', 'model': 'G_I', 'delay_s': 0.2, 'status': 'ok', 'q_y': 0.15,
       'q_theta': 18.0, 'truth_json': json.dumps({'model': 'G_I', 'q_y': 0.140,
                                                  'q_theta': 19.4}),
       'covariance_json': json.dumps({'q_y': {'q_y': 1e-4, 'q_theta': -0.012},
                                      'q_theta': {'q_y': -0.012, 'q_theta': 4.0}})}


def _old_store(path) -> None:
    """A store as identify wrote it before the covariance and diagnostics columns."""
    db = sqlite3.connect(path)
    cols = [(c, t) for c, t in COLUMNS if c not in ADDED_COLUMNS]
    db.execute('CREATE TABLE fits (id INTEGER PRIMARY KEY, '
               + ', '.join(f'{c} {t}' for c, t in cols) + ')')
    db.execute('INSERT INTO fits (job_key, model, q_y) VALUES (?, ?, ?)', ('old', 'G_I', 0.1))
    db.commit()
    db.close()


def test_an_older_store_reads_as_it_is_and_gains_the_columns_when_written(tmp_path):
    path = tmp_path / 'old.sqlite'
    _old_store(path)
    with pytest.raises(sqlite3.OperationalError):      # really without them
        sqlite3.connect(path).execute('SELECT covariance_json FROM fits').fetchall()
    ro = ResultsStore(path, readonly=True)
    (row,) = ro.rows()
    assert row['job_key'] == 'old' and row['covariance_json'] is None
    ro.close()
    assert 'covariance_json' not in {r[1] for r in sqlite3.connect(path).execute(
        'PRAGMA table_info(fits)')}                   # a read-only open changes nothing
    rw = ResultsStore(path)
    rw.add([ROW])
    assert {r['job_key'] for r in rw.rows()} == {'old', 'k1'}
    rw.close()


def test_the_csv_has_truth_bias_and_the_q_y_q_theta_correlation(tmp_path):
    store = ResultsStore(tmp_path / 's.sqlite')
    store.add([ROW, {'job_key': 'human', 'model': 'G_I', 'q_y': 0.2, 'q_theta': 5.0}])
    assert store.export_csv(tmp_path / 'out.csv') == 2
    rows = {r['job_key']: r for r in csv.DictReader((tmp_path / 'out.csv').open())}
    v = rows['k1']
    assert float(v['truth_q_y']) == 0.140 and float(v['truth_q_theta']) == 19.4
    assert float(v['bias_q_y_percent']) == pytest.approx(100 * (0.15 - 0.14) / 0.14)
    assert float(v['bias_q_theta_percent']) == pytest.approx(100 * (18.0 - 19.4) / 19.4)
    assert float(v['corr_q_y_q_theta']) == pytest.approx(-0.012 / (1e-2 * 2.0))
    assert v['truth_nms_freq_hz'] == '' and v['bias_nms_freq_hz_percent'] == ''
    h = rows['human']                                 # no truth: empty, not zero
    assert h['truth_q_y'] == '' and h['bias_q_y_percent'] == '' and h['corr_q_y_q_theta'] == ''
