# SPDX-License-Identifier: Apache-2.0
"""Residual diagnostics and the full parameter covariance of a fit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from statsmodels.tsa.stattools import acf as sm_acf
from statsmodels.tsa.stattools import ccf as sm_ccf

from driver_sim.errors import ConfigError
from driver_sim.identification.diagnostics import (
    Z_99,
    ResidualDiagnostics,
    autocorrelation,
    cross_correlation,
    residual_diagnostics,
)
from driver_sim.identification.validation import validate


def test_autocorrelation_is_statsmodels_acf():
    rng = np.random.default_rng(1)
    x = np.zeros(3000)
    for t in range(1, x.size):                  # AR(1), a = 0.8
        x[t] = 0.8 * x[t - 1] + rng.standard_normal()
    np.testing.assert_allclose(autocorrelation(x, 25), sm_acf(x, nlags=25, fft=False),
                               atol=1e-12)
    assert autocorrelation(x, 1)[1] == pytest.approx(0.8, abs=0.05)
    with pytest.raises(ConfigError, match='non-constant'):
        autocorrelation(np.ones(10), 3)


def test_cross_correlation_lags_are_error_after_input():
    rng = np.random.default_rng(2)
    u = rng.standard_normal(2000)
    e = np.roll(u, 3)                             # e_t = u_{t-3}: e three samples after u
    r = cross_correlation(e, u, 10)
    assert int(np.argmax(r)) - 10 == 3 and r.max() == pytest.approx(1.0, abs=0.01)
    # statsmodels' ccf(x, y)[k] = corr(x_{t+k}, y_t): the same convention for k >= 0
    np.testing.assert_allclose(r[10:], sm_ccf(e, u, adjusted=False)[:11], atol=1e-12)


def test_a_white_sequence_stays_within_its_99_percent_bounds():
    rng = np.random.default_rng(3)
    e = rng.standard_normal(4000)
    d = residual_diagnostics(e, {'u': rng.standard_normal(4000)})
    assert d.bound_99 == pytest.approx(Z_99 / math.sqrt(4000))
    assert d.acf_outside <= 0.08 and d.xcorr_outside('u') <= 0.08
    assert len(d.acf) == 25 and len(d.xcorr['u']) == 51
    assert ResidualDiagnostics.from_dict(d.to_dict()) == d


@pytest.fixture(scope='module')
def fits():
    """Figure 4.7 conditions (tau = 0, coloured noise): the [2/2] noise model whitens eps,
    H' = 1 leaves it coloured (section 4.2.1.2)."""
    return (validate('G_I', 20.0, 2, 5, delay_s=0.0).fits,
            validate('G_I', 20.0, 2, 5, noise_model='white', delay_s=0.0).fits)


def test_each_fit_has_its_residual_diagnostics_and_the_whitening_shows(fits):
    arma, white = fits
    for f in arma + white:
        d = f.diagnostics
        assert d is not None and d.n_samples == f.n_samples
        assert d.bound_99 == pytest.approx(Z_99 / math.sqrt(f.n_samples))
        assert set(d.xcorr) == {'y_p0', 'y_p_mid', 'y_p_end', 'lateral_velocity', 'yaw_rate'}
    assert max(f.diagnostics.acf_outside for f in arma) <= 0.2
    assert min(f.diagnostics.acf_outside for f in white) >= 0.5
    assert min(abs(f.diagnostics.acf[0]) for f in white) > 5 * white[0].diagnostics.bound_99


def test_the_full_covariance_is_stored_with_the_standard_errors_its_diagonal(fits):
    for f in fits[0]:
        names = list(f.parameters)
        cov = np.array([[f.covariance[a][b] for b in names] for a in names])
        np.testing.assert_allclose(cov, cov.T, rtol=1e-12)
        assert np.all(np.linalg.eigvalsh(cov) > 0)
        for n in names:
            assert math.sqrt(f.covariance[n][n]) == pytest.approx(f.standard_errors[n])
        rho = f.correlation['q_y']['q_theta']
        assert -1.0 < rho < 0.0             # q_y and q_theta trade off (lateral vs heading)
        assert f.correlation['q_y']['q_y'] == pytest.approx(1.0)
