# SPDX-License-Identifier: Apache-2.0
"""fit_driver_model: recovery, delay search, flags, failure as data, errors."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
from id_sim import simulate
from numpy.testing import assert_allclose

from driver_sim.core.driver_model import DRIVER_MODELS, DriverParams
from driver_sim.errors import ConfigError, DriverSimWarning, IdentificationError, ModelError
from driver_sim.identification import prediction
from driver_sim.identification.data import from_simulation
from driver_sim.identification.fit import fit_delay_sweep, fit_driver_model
from driver_sim.identification.results import FitOptions

TRUTH = {'q_y': 0.05, 'q_theta': 5.0, 'nms_freq_hz': 1.0}


def _data(model: str, **kw: object):
    dp = DriverParams(model)
    return from_simulation(simulate(model, **kw), skip_s=0.0,
                           nms=dp.nms if dp.has_nms else None)


@pytest.mark.parametrize('model', list(DRIVER_MODELS))
def test_noise_free_data_recover_the_truth(model):
    dp = DriverParams(model)
    truth = dict(TRUTH, nms_damping=dp.nms.damping)
    opts = FitOptions(noise_model='white', nms_states='true', xatol_dex=1e-5)
    with warnings.catch_warnings():
        warnings.simplefilter('error', DriverSimWarning)     # a clean fit: no flags
        res = fit_driver_model(_data(model), model, delay_s=0.2, options=opts)
    assert set(res.parameters) == set(DRIVER_MODELS[model].identified)
    for name, value in res.parameters.items():
        assert value == pytest.approx(truth[name], rel=0.01), name
    assert res.ok and res.converged and res.xi_upsilon_deg < 1e-3


def test_coloured_noise_is_identified_with_an_arma_noise_model():
    res = fit_driver_model(_data('G_I', noise_deg=10.0, duration_s=100.0, seed=4), 'G_I',
                           options=FitOptions(max_iterations=8))
    assert res.noise_model.order == (2, 2) and res.iterations >= 2
    assert 8.0 < res.xi_upsilon_deg < 12.0
    assert res.xi_eps_deg < res.xi_upsilon_deg          # H'^-1 whitens a low-pass noise
    assert 0.0 <= res.ljung_box_pvalue <= 1.0
    for name in ('q_y', 'q_theta'):                     # within 3 standard errors
        assert abs(res.parameters[name] - TRUTH[name]) < 3.0 * res.standard_errors[name]
    assert len(res.history) == res.iterations
    assert pickle.loads(pickle.dumps(res)) == res


@pytest.mark.filterwarnings('ignore::driver_sim.errors.DriverSimWarning')
def test_information_criterion_order_choice_runs():
    res = fit_driver_model(_data('G_II', noise_deg=10.0, seed=2), 'G_II',
                           options=FitOptions(noise_order='bic', max_iterations=3))
    assert res.noise_model.order in FitOptions().order_grid


def test_delay_search_by_shifting_finds_the_true_delay():
    data = _data('G_I', noise_deg=1.0, colour='white', delay_s=0.15, seed=1)
    res = fit_driver_model(data, 'G_I', delay_candidates_s=[0.0, 0.05, 0.1, 0.15, 0.2, 0.25,
                                                             0.3],
                           options=FitOptions(noise_model='white'))
    assert res.delay_s == pytest.approx(0.15)
    assert res.delay_candidates_s[-1] == pytest.approx(0.3)
    assert res.parameters['q_y'] == pytest.approx(0.05, rel=0.1)


def test_delay_sweep_scores_every_delay_on_the_same_samples():
    data = _data('G_I', noise_deg=2.0, colour='white', seed=3)
    fits = fit_delay_sweep(data, 'G_I', [0.1, 0.2, 0.3], options=FitOptions(noise_model='white'))
    assert [f.delay_s for f in fits] == [0.1, 0.2, 0.3]
    assert len({f.n_samples for f in fits}) == 1
    assert min(fits, key=lambda f: f.xi_upsilon_deg).delay_s == pytest.approx(0.2)


def test_a_chained_sweep_reaches_the_independent_fits_with_fewer_evaluations():
    """fit_delay_sweep warm-starts each delay from the last (chain=True, the default): the
    estimates and Xi(eps) are those of independent fits to the search's tolerance, and the
    six-delay sweep of section 5.2 costs fewer evaluations (on Table 5.1 bags: 17 % less
    time, README "Identifying drivers")."""
    data = _data('G_I', noise_deg=10.0, duration_s=120.0, seed=7)
    delays = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', DriverSimWarning)
        chained = fit_delay_sweep(data, 'G_I', delays)
        alone = fit_delay_sweep(data, 'G_I', delays, chain=False)
    for c, a in zip(chained, alone, strict=True):
        assert c.delay_s == a.delay_s and c.n_samples == a.n_samples
        assert c.xi_eps_deg == pytest.approx(a.xi_eps_deg, rel=1e-3)
        for name in a.parameters:
            assert c.parameters[name] == pytest.approx(a.parameters[name], rel=0.03), name
    # the first delay has nothing to start from
    assert chained[0].parameters == alone[0].parameters
    assert chained[0].n_evals == alone[0].n_evals
    assert sum(f.n_evals for f in chained[1:]) < sum(f.n_evals for f in alone[1:])


def test_a_warm_start_of_another_model_is_refused():
    data = _data('G_I', noise_deg=2.0, colour='white', seed=3)
    g_ii = fit_driver_model(data, 'G_II', options=FitOptions(noise_model='white'))
    with pytest.raises(ConfigError, match='warm_start is a G_II fit, not G_I'):
        fit_driver_model(data, 'G_I', warm_start=g_ii)


def test_a_bound_hit_is_flagged_and_warned():
    opts = FitOptions(noise_model='white', bounds={'q_y': (1e-4, 0.02)})
    with pytest.warns(DriverSimWarning, match='a parameter ended on its search bound'):
        res = fit_driver_model(_data('G_I'), 'G_I', options=opts)
    assert 'at_bound' in res.flags and not res.ok
    assert res.parameters['q_y'] == pytest.approx(0.02, rel=1e-2)


def test_an_unfinished_iteration_and_a_large_error_are_flagged():
    opts = FitOptions(max_iterations=1, xi_upsilon_limit_deg=5.0)
    with pytest.warns(DriverSimWarning, match='stopped after 1 iterations'):
        res = fit_driver_model(_data('G_I', noise_deg=8.0, colour='white', seed=5), 'G_I',
                               options=opts)
    assert res.flags == ('not_converged', 'xi_upsilon_over_25deg')
    assert not res.converged


def test_no_finite_cost_raises_identification_error(monkeypatch):
    def broken(self, params):
        raise ModelError('no stabilising solution')
    monkeypatch.setattr(prediction.Predictor, 'predictions', broken)
    with pytest.raises(IdentificationError, match='no evaluated parameter set gave a finite'):
        fit_driver_model(_data('G_I'), 'G_I', options=FitOptions(noise_model='white'))


def test_the_naive_path_gives_the_same_answer():
    data = _data('G_III', noise_deg=5.0, seed=6)
    kw = dict(noise_model='white', standard_errors=False)
    fast = fit_driver_model(data, 'G_III', options=FitOptions(**kw))
    naive = fit_driver_model(data, 'G_III', options=FitOptions(
        **kw, solver='dense', reuse_products=False))
    for name in fast.parameters:
        assert_allclose(naive.parameters[name], fast.parameters[name], rtol=1e-3)


def test_a_trial_too_short_for_the_delay_and_warm_up_is_refused():
    data = from_simulation(simulate('G_IV'), skip_s=30.0)
    with pytest.raises(ConfigError, match=r'the trial has 200 samples \(10.0 s\) but the delay '
                                          r'\(6 steps\), the G_IV register \(4\)'):
        fit_driver_model(data, 'G_IV', delay_s=0.3)


def test_bad_options_are_refused():
    with pytest.raises(ConfigError, match="unknown noise_model 'pink'"):
        FitOptions(noise_model='pink')
    with pytest.raises(ConfigError, match="noise_order must be \\(nc, na\\) or 'aic'/'bic'"):
        FitOptions(noise_order='hqic')
    with pytest.raises(ConfigError, match='give fixed_noise_model exactly when'):
        FitOptions(noise_model='fixed')
    with pytest.raises(ConfigError, match=r"bounds\['q_y'\] must satisfy 0 < low < high"):
        FitOptions(bounds={'q_y': (1.0, 0.5)})
    with pytest.raises(ConfigError, match='base parameters are for G_I but the fit is of G_V'):
        fit_driver_model(_data('G_I'), 'G_V', base=DriverParams('G_I'))
    with pytest.raises(ConfigError, match="unknown driver model 'G_IX'"):
        fit_driver_model(_data('G_I'), 'G_IX')
    with pytest.raises(ConfigError, match='delays_s is empty'):
        fit_delay_sweep(_data('G_I'), 'G_I', [])


def test_wall_time_and_evaluations_are_reported():
    res = fit_driver_model(_data('G_II', noise_deg=3.0, seed=7), 'G_II',
                           options=FitOptions(noise_model='white'))
    assert res.wall_time_s > 0.0 and res.n_evals > 10
    assert np.isfinite(res.standard_errors['q_y']) and res.standard_errors['q_y'] > 0.0
    assert res.fixed == {}
    g4 = fit_driver_model(_data('G_IV', noise_deg=3.0, seed=7), 'G_IV',
                          options=FitOptions(noise_model='white'))
    assert g4.fixed == {'delay_states': 4.0}
