# SPDX-License-Identifier: Apache-2.0
"""``driver-sim compare``: a stored fit predicted on another trial."""

from __future__ import annotations

import json

import pytest

from driver_sim.cli import main
from driver_sim.io.results_store import ResultsStore

DRIVER = ['--q-y', '0.05', '--q-theta', '5', '--noise-deg', '10', '--duration-s', '60']


@pytest.fixture(scope='module')
def fitted(tmp_path_factory):
    """Two trials of the same virtual driver (roads 1 and 2); G_I fitted on the first."""
    d = tmp_path_factory.mktemp('cmp')
    for seed in (1, 2):
        assert main(['simulate', *DRIVER, '--seed', str(seed), '--out',
                     str(d / 'bags' / f'b{seed}')]) == 0
    assert main(['identify', str(d / 'bags' / 'b1'), '--models', 'G_I', '--store',
                 str(d / 'r.sqlite'), '--workers', '1']) == 0
    store = ResultsStore(d / 'r.sqlite', readonly=True)
    (row,) = store.rows()
    store.close()
    return d, row


def test_on_its_own_trial_compare_gives_the_fit_s_own_figures(fitted, capsys):
    d, row = fitted
    capsys.readouterr()
    assert main(['compare', str(d / 'bags' / 'b1'), '--store', str(d / 'r.sqlite'), '--id',
                 str(row['id']), '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['n_samples'] == row['n_samples']
    assert out['xi_upsilon_deg'] == pytest.approx(row['xi_upsilon_deg'], rel=1e-9)
    assert out['xi_eps_deg'] == pytest.approx(row['xi_eps_deg'], rel=1e-9)
    assert out['vaf_percent'] == pytest.approx(row['vaf_percent'], rel=1e-9)


def test_on_another_trial_it_predicts_as_well_as_it_fitted_and_draws_both_figures(
        fitted, capsys):
    d, row = fitted
    capsys.readouterr()
    png = d / 'cmp.png'
    assert main(['compare', str(d / 'bags' / 'b2'), '--store', str(d / 'r.sqlite'), '--id',
                 str(row['id']), '--figure', str(png), '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['fitted_on'] == str(d / 'bags' / 'b1') and out['bag'].endswith('b2')
    # the same driver on another road: about the fit's own prediction error
    assert 0.7 < out['xi_upsilon_deg'] / row['xi_upsilon_deg'] < 1.4
    assert out['vaf_percent'] > 50.0 and out['acf_outside_99'] <= 0.2
    for f in out['figures']:
        with open(f, 'rb') as fh:
            assert fh.read(8) == b'\x89PNG\r\n\x1a\n'
    assert out['figures'][1].endswith('cmp_resid.png')


def test_a_missing_or_failed_fit_is_named(fitted, capsys, tmp_path):
    d, row = fitted
    assert main(['compare', str(d / 'bags' / 'b2'), '--store', str(d / 'r.sqlite'),
                 '--id', '99']) == 2
    assert 'has no fit 99' in capsys.readouterr().err
    store = ResultsStore(tmp_path / 'e.sqlite')
    store.add([{'job_key': 'x', 'model': 'G_I', 'status': 'error', 'message': 'corrupt bag'}])
    store.close()
    assert main(['compare', str(d / 'bags' / 'b2'), '--store', str(tmp_path / 'e.sqlite'),
                 '--id', '1']) == 2
    assert 'failed (corrupt bag); it has no model to predict with' in capsys.readouterr().err
    assert main(['compare', str(tmp_path / 'nobag'), '--store', str(d / 'r.sqlite'), '--id',
                 str(row['id'])]) != 0
    assert 'nobag' in capsys.readouterr().err


def test_a_swept_fit_is_scored_over_its_sweep_s_window(fitted, capsys):
    """A sweep scores every delay after the longest one (fit_delay_sweep): compare of its
    shorter-delay fit on its own trial still gives the fit's own figures."""
    d, _ = fitted
    store = d / 'sweep.sqlite'
    assert main(['identify', str(d / 'bags' / 'b1'), '--models', 'G_I', '--delays', '0.1,0.3',
                 '--store', str(store), '--workers', '1']) == 0
    s = ResultsStore(store, readonly=True)
    (short,) = [r for r in s.rows() if r['delay_s'] == pytest.approx(0.1)]
    s.close()
    capsys.readouterr()
    assert main(['compare', str(d / 'bags' / 'b1'), '--store', str(store), '--id',
                 str(short['id']), '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['n_samples'] == short['n_samples']
    assert out['xi_upsilon_deg'] == pytest.approx(short['xi_upsilon_deg'], rel=1e-9)


def test_truth_and_bias_are_for_the_driver_s_own_model_only(fitted, tmp_path):
    import csv

    d, row = fitted
    store = ResultsStore(tmp_path / 'm.sqlite')
    store.add([{**{k: v for k, v in row.items() if k != 'id'}, 'job_key': 'other',
                'model': 'G_II'}])
    store.export_csv(tmp_path / 'm.csv')
    store.close()
    (r,) = list(csv.DictReader((tmp_path / 'm.csv').open()))
    assert r['model'] == 'G_II' and r['truth_q_y'] == '' and r['bias_q_y_percent'] == ''
