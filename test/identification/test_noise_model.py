# SPDX-License-Identifier: Apache-2.0
"""ARMA noise model H' = C/A: recovery, minimum phase, order choice, errors."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from driver_sim.core.noise import NoiseParams, noise_filter
from driver_sim.errors import ConfigError
from driver_sim.identification.noise_model import (
    WHITE_NOISE_MODEL,
    NoiseModel,
    fit_noise_model,
    select_noise_model,
)


def _m_noise(n: int, seed: int = 0) -> tuple[np.ndarray, NoiseModel]:
    b, a = noise_filter(NoiseParams(), 0.05)
    e = np.random.default_rng(seed).standard_normal(n)
    return signal.lfilter(b, a, e), NoiseModel.from_filter(b, a)


@pytest.mark.parametrize('estimator', ['hr_pem', 'hannan_rissanen'])
def test_a_two_two_model_recovers_the_noise_filter_m(estimator):
    x, truth = _m_noise(20000)
    fitted = fit_noise_model(x, (2, 2), estimator=estimator)
    assert fitted.order == (2, 2)
    assert_allclose(fitted.ar, truth.ar, atol=0.03)
    assert_allclose(fitted.ma, truth.ma, atol=0.05)


def test_refinement_whitens_at_least_as_well_as_the_statsmodels_start():
    x, truth = _m_noise(4000, seed=3)
    y = signal.lfilter([1.0, -0.5], [1.0, -0.9], x)     # a [4/4]-like spectrum
    scores = {}
    for est in ('hannan_rissanen', 'hr_pem'):
        model = fit_noise_model(y, (4, 4), estimator=est)
        scores[est] = np.mean(model.whiten(y)[40:] ** 2)
    assert scores['hr_pem'] <= scores['hannan_rissanen'] * (1 + 1e-9)


def test_c_is_made_minimum_phase():
    model = NoiseModel.from_filter([1.0, -2.5], [1.0])      # zero at 2.5, outside
    assert model.adjusted_roots == 1
    assert_allclose(model.ma, [1.0, -0.4])                  # reflected to 1/2.5
    assert np.all(np.abs(np.roots(model.ma)) < 1.0)
    e = np.random.default_rng(2).standard_normal(5000)
    x = signal.lfilter([1.0, -2.5], [1.0], e)
    fitted = fit_noise_model(x, (1, 0))
    assert np.all(np.abs(np.roots(fitted.ma)) <= 0.99 + 1e-12)


def test_white_model_whitening_is_the_identity():
    x = np.arange(10.0)
    assert WHITE_NOISE_MODEL.is_white and WHITE_NOISE_MODEL.order == (0, 0)
    assert_allclose(WHITE_NOISE_MODEL.whiten(x), x)


def test_information_criterion_prefers_a_small_model_for_white_noise():
    x = np.random.default_rng(5).standard_normal(4000)
    chosen = select_noise_model(x, criterion='bic')
    assert sum(chosen.order) <= 2
    y, _ = _m_noise(4000)
    chosen_m = select_noise_model(y, criterion='aic')
    assert chosen_m.order[1] >= 2                           # M has two poles


def test_bad_arguments_are_refused():
    x = np.zeros(1000)
    with pytest.raises(ConfigError, match=r'order must be two integers \(nc, na\) >= 0'):
        fit_noise_model(x, (-1, 2))
    with pytest.raises(ConfigError, match="unknown noise estimator 'armax'"):
        fit_noise_model(x, (2, 2), estimator='armax')
    with pytest.raises(ConfigError, match=r'needs at least 120 samples of upsilon'):
        fit_noise_model(np.zeros(50), (2, 2))
    with pytest.raises(ConfigError, match="unknown criterion 'hqic'"):
        select_noise_model(x, criterion='hqic')
    with pytest.raises(ConfigError, match='b\\[0\\], a\\[0\\] != 0'):
        NoiseModel.from_filter([0.0, 1.0], [1.0])
