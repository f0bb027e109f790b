# SPDX-License-Identifier: Apache-2.0
"""Tests of driver noise and the colouring filter M of Odhams (2006) eq. 4.23, section 4.2.1.2."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal
from scipy.linalg import solve_discrete_lyapunov

from driver_sim.core.noise import (
    NoiseGenerator,
    NoiseParams,
    driver_noise,
    noise_filter,
    noise_filter_m_continuous,
)
from driver_sim.errors import ConfigError

T = 0.05
TEN_DEG = np.deg2rad(10.0)   # Xi(eta) = 10 deg, section 4.2.1.2


def _four_significant(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    digits = 3 - np.floor(np.log10(np.abs(x))).astype(int)
    return np.array([round(v, int(d)) for v, d in zip(x, digits, strict=True)])


def test_m_s_reproduces_the_printed_eq_4_23_coefficients():
    """Eq. 4.23: (39.48 s^2 + 3157 s + 126200) / (3198 s^2 + 28410 s + 126200).

    Built from the description (1 Hz Butterworth poles, inverted 9 Hz Butterworth zeros,
    unit DC gain); the print has four significant digits.
    """
    num, den = noise_filter_m_continuous()
    assert_allclose(_four_significant(num), [39.48, 3157.0, 126200.0], rtol=1e-12)
    assert_allclose(_four_significant(den), [3198.0, 28410.0, 126200.0], rtol=1e-12)
    # the roots are the two Butterworth pairs
    wp, wz = 2 * np.pi * 1.0, 2 * np.pi * 9.0
    butter = np.exp(1j * np.pi * np.array([3, 5]) / 4)
    assert_allclose(np.sort_complex(np.roots(den)), np.sort_complex(wp * butter), rtol=1e-12)
    assert_allclose(np.sort_complex(np.roots(num)), np.sort_complex(wz * butter), rtol=1e-12)


def test_m_has_unit_dc_gain_continuous_and_discrete():
    num, den = noise_filter_m_continuous(1.3, 7.0)
    assert_allclose(num[-1] / den[-1], 1.0, rtol=1e-15)
    b, a = noise_filter(NoiseParams(), T)
    assert_allclose(np.sum(b) / np.sum(a), 1.0, rtol=1e-12)


def test_discrete_m_attenuates_38_db_at_10_hz():
    """Section 4.2.1.2: "a 38 dB attenuation in M(q) at 10 Hz" (Tustin at T = 0.05 s).

    At the Nyquist frequency Tustin maps s -> infinity, so |M| = 39.48/3198 (-38.2 dB).
    """
    b, a = noise_filter(NoiseParams(), T)
    _, h = signal.freqz(b, a, worN=[10.0], fs=1.0 / T)
    gain_db = 20 * np.log10(np.abs(h[0]))
    assert_allclose(gain_db, 20 * np.log10(39.4784176 / 3197.75183), rtol=1e-6)
    assert 37.5 < -gain_db < 38.5
    # below the 1 Hz corner it is nearly flat
    _, h = signal.freqz(b, a, worN=[0.1], fs=1.0 / T)
    assert abs(20 * np.log10(np.abs(h[0]))) < 0.01


def test_white_filter_is_identity():
    b, a = noise_filter(NoiseParams(colour='white'), T)
    assert b.tolist() == [1.0] and a.tolist() == [1.0]


@pytest.mark.parametrize('colour', ['M', 'white'])
def test_sample_scaling_gives_exactly_the_requested_rms(colour):
    """Section 4.2: the noise sequence is scaled to Xi(eta) exactly."""
    eta = driver_noise(2000, NoiseParams(rms_rad=TEN_DEG, colour=colour), T,
                       np.random.default_rng(0), scale='sample')
    assert eta.shape == (2000,)
    assert_allclose(np.sqrt(np.mean(eta ** 2)), TEN_DEG, rtol=1e-12)


def test_expected_scaling_is_white_noise_through_m_over_its_h2_norm():
    """eta = Xi(eta) / ||M||_2 * M(q) e with e the rng's normal draws.

    The H2 norm is computed here from the discrete Lyapunov equation of a state-space
    realisation of M(q), independently of the impulse-response sum used in core.
    """
    params = NoiseParams(rms_rad=TEN_DEG)
    b, a = noise_filter(params, T)
    A, B, C, D = signal.tf2ss(b, a)
    P = solve_discrete_lyapunov(A, B @ B.T)
    h2 = float(np.sqrt((C @ P @ C.T + D @ D.T)[0, 0]))
    eta = driver_noise(400, params, T, np.random.default_rng(1), scale='expected')
    e = np.random.default_rng(1).standard_normal(400)
    assert_allclose(eta, TEN_DEG / h2 * signal.lfilter(b, a, e), rtol=1e-9, atol=1e-15)


def test_expected_scaling_has_the_requested_rms_on_average():
    """'expected' divides by the H2 norm of M: a long sequence has RMS ~= Xi(eta)."""
    eta = driver_noise(200000, NoiseParams(rms_rad=TEN_DEG), T, np.random.default_rng(2),
                       scale='expected')
    assert_allclose(np.sqrt(np.mean(eta ** 2)), TEN_DEG, rtol=0.02)


@pytest.mark.parametrize('colour', ['M', 'white'])
def test_noise_generator_streams_the_expected_sequence(colour):
    """NoiseGenerator sample by sample == driver_noise(..., scale='expected'), same seed."""
    params = NoiseParams(rms_rad=TEN_DEG, colour=colour)
    batch = driver_noise(500, params, T, np.random.default_rng(9), scale='expected')
    gen = NoiseGenerator(params, T, np.random.default_rng(9))
    stream = np.array([gen.next() for _ in range(500)])
    assert_allclose(stream, batch, rtol=1e-12, atol=1e-15)


def test_white_expected_noise_is_the_scaled_normal_draws():
    eta = driver_noise(100, NoiseParams(rms_rad=0.2, colour='white'), T,
                       np.random.default_rng(4), scale='expected')
    assert_allclose(eta, 0.2 * np.random.default_rng(4).standard_normal(100), rtol=1e-15)


def test_zero_rms_gives_zeros_but_consumes_the_random_draws():
    """closed_loop: the rng is consumed even for zero noise, so runs stay comparable."""
    rng = np.random.default_rng(3)
    assert np.all(driver_noise(50, NoiseParams(rms_rad=0.0), T, rng) == 0.0)
    ref = np.random.default_rng(3)
    ref.standard_normal(50)
    assert rng.standard_normal() == ref.standard_normal()
    gen = NoiseGenerator(NoiseParams(rms_rad=0.0), T, np.random.default_rng(3))
    assert gen.next() == 0.0


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'rms_rad': -0.1}, 'noise rms must be finite and >= 0, got -0.1'),
    ({'rms_rad': np.nan}, 'noise rms must be finite'),
    ({'colour': 'pink'}, "unknown noise colour 'pink'; valid colours: white, M"),
    ({'pole_freq_hz': 0.0}, 'noise pole_freq_hz must be > 0'),
    ({'zero_freq_hz': -9.0}, 'noise zero_freq_hz must be > 0'),
])
def test_noise_params_reject_bad_values(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        NoiseParams(**kwargs)


def test_bad_scaling_and_period_are_rejected():
    with pytest.raises(ConfigError, match="unknown noise scaling 'rms'; valid: sample, expected"):
        driver_noise(10, NoiseParams(rms_rad=0.1), T, np.random.default_rng(0), scale='rms')
    with pytest.raises(ConfigError, match='sample_period_s must be > 0'):
        noise_filter(NoiseParams(), 0.0)
