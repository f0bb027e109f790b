# SPDX-License-Identifier: Apache-2.0
"""``results show --id``: one fit as MATLAB's present shows a model."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from driver_sim.cli import main
from driver_sim.identification.diagnostics import residual_diagnostics
from driver_sim.io.results_store import ResultsStore
from driver_sim.offline.present import aic, unit_of

rng = np.random.default_rng(0)
DIAG = residual_diagnostics(rng.standard_normal(900), {'y_p0': rng.standard_normal(900)})
ROW = {'job_key': 'k1', 'session': 'demo', 'trial_index': 2, 'track': 3, 'speed_mps': 20.0,
       'model': 'G_I', 'delay_s': 0.2, 'delay_mode': 'fixed', 'noise_order': '2/2',
       'status': 'ok', 'q_y': 0.15, 'q_theta': 18.0, 'se_q_y': 0.01, 'se_q_theta': 2.0,
       'truth_json': json.dumps({'q_y': 0.140, 'q_theta': 19.4}),
       'covariance_json': json.dumps({'q_y': {'q_y': 1e-4, 'q_theta': -0.014},
                                      'q_theta': {'q_y': -0.014, 'q_theta': 4.0}}),
       'noise_ar_json': '[1.0, -1.5, 0.6]', 'noise_ma_json': '[1.0, 0.2]',
       'xi_upsilon_deg': 7.0, 'xi_eps_deg': 5.0, 'vaf_percent': 80.0, 'n_samples': 900,
       'ljung_box_pvalue': 0.4, 'iterations': 3, 'n_evals': 200, 'converged': 1,
       'diagnostics_json': json.dumps(DIAG.to_dict()), 'flags': ''}


def test_units_come_from_the_driver_parameters_own_metadata():
    assert (unit_of('q_y'), unit_of('q_theta'), unit_of('nms_freq_hz')) == \
        ('1/m^2', '1/rad^2', 'Hz')


def test_aic_counts_the_parameters_and_the_noise_coefficients():
    assert aic(ROW) == pytest.approx(900 * math.log(math.radians(5.0) ** 2) + 2 * (2 + 3))


def test_show_id_presents_one_fit_in_full(tmp_path, capsys):
    store = ResultsStore(tmp_path / 'r.sqlite')
    store.add([ROW, {**ROW, 'job_key': 'k2', 'status': 'error', 'message': 'bad bag'}])
    store.close()
    assert main(['results', 'show', '--store', str(tmp_path / 'r.sqlite')]) == 0
    listing = capsys.readouterr().out
    assert listing.splitlines()[0].split()[0] == '1'           # ids to refer to
    assert main(['results', 'show', '--store', str(tmp_path / 'r.sqlite'), '--id', '1']) == 0
    text = capsys.readouterr().out
    assert 'q_y          =       0.15 +- 0.01  1/m^2   truth 0.14, bias +7.1 %' in text
    assert '1/rad^2' in text and 'correlation q_y-q_theta: -0.700' in text
    assert "A(q) = 1 - 1.5 q^-1 + 0.6 q^-2; C(q) = 1 + 0.2 q^-1" in text
    assert f'AIC = {aic(ROW):.1f}' in text and 'VAF = 80.0 %' in text
    assert f'(+-{DIAG.bound_99:.3f})' in text and 'y_p0' in text
    assert main(['results', 'show', '--store', str(tmp_path / 'r.sqlite'), '--id', '2']) == 0
    assert 'error: bad bag' in capsys.readouterr().out
    assert main(['results', 'show', '--store', str(tmp_path / 'r.sqlite'), '--id', '9']) == 2
    assert 'has no fit 9' in capsys.readouterr().err
    with pytest.raises(SystemExit) as ex:
        main(['results', 'show', '--store', str(tmp_path / 'r.sqlite'), '--id', 'x'])
    assert ex.value.code == 2 and 'a fit id is a positive integer' in capsys.readouterr().err
