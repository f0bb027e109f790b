# SPDX-License-Identifier: Apache-2.0
"""Tests of the road generators: eq. 4.24 random roads (section 4.2.2) and section 2.1.7 curves."""

from __future__ import annotations

from itertools import product

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate, signal

from driver_sim.core.road_generators import (
    CH2_RADII_M,
    CH2_WIDTHS_M,
    RandomRoadParams,
    chapter2_experiment,
    curve_180,
    random_road,
    straight_road,
)
from driver_sim.errors import ConfigError

#: Table 4.1 / Table 5.1 caption road: kappa = 5e-5, gamma = -2, 4 m spacing.
VALIDATION_ROAD = RandomRoadParams(psd_magnitude=5e-5, psd_exponent=-2.0,
                                   cutoff_cycles_per_m=0.05, spacing_m=4.0)


def _phi_filtered(chi: np.ndarray, p: RandomRoadParams) -> np.ndarray:
    """Eq. 4.24, one-sided, flat below 3e-4 cycles/m, times |H|^2 of the 10th-order Butterworth.

    Written out here independently of ``road_generators._psd``.
    """
    base = p.psd_magnitude * np.maximum(chi, 3e-4) ** p.psd_exponent
    return base / (1.0 + (chi / p.cutoff_cycles_per_m) ** 20)


def test_same_seed_gives_the_identical_road_and_different_seeds_differ():
    a = random_road(2000.0, rng=np.random.default_rng(7))
    b = random_road(2000.0, rng=np.random.default_rng(7))
    c = random_road(2000.0, rng=np.random.default_rng(8))
    assert_allclose(a.heading_rad, b.heading_rad, rtol=0, atol=0)
    assert np.max(np.abs(a.heading_rad - c.heading_rad)) > 0.1


def test_random_road_nodes_are_4_m_apart_from_the_origin_along_x():
    """Section 4.2.2.3: 4 m spacing; the road starts at the origin heading +x."""
    road = random_road(1001.0, VALIDATION_ROAD, rng=np.random.default_rng(0))
    assert_allclose(np.diff(road.s_m), 4.0, rtol=1e-15)
    assert road.s_m[-1] >= 1001.0 and road.s_m[-1] - 4.0 < 1001.0
    assert (road.heading_rad[0], road.x0_m, road.y0_m) == (0.0, 0.0, 0.0)
    assert road.metadata['cutoff_cycles_per_m'] == 0.05
    assert road.metadata['generator'] == 'random'
    assert np.all(road.width_m == 3.5)


def test_heading_psd_matches_eq_4_24_times_butterworth():
    """Eq. 4.24, Phi(chi) = kappa chi^gamma (one-sided, thesis_readings), |H|^2 of section 4.2.2.3.

    Welch estimate averaged over 16 roads of 40 km, compared in the band
    1e-3 .. 0.5 chi_cut (197 bins). Achieved: mean ratio 1.012, mean |ratio - 1| = 0.077,
    every bin within 0.79..1.29; asserted: mean within 10 %, mean |ratio - 1| < 25 %.
    Above 2 chi_cut the estimate is < 1e-6 of the unfiltered spectrum (10th order);
    asserted < 1 %.
    """
    rng = np.random.default_rng(42)
    spectra = []
    for _ in range(16):
        road = random_road(40000.0, VALIDATION_ROAD, rng=rng)
        f, pxx = signal.welch(road.heading_rad, fs=1.0 / 4.0, nperseg=2048)
        spectra.append(pxx)
    pxx = np.mean(spectra, axis=0)
    band = (f >= 1e-3) & (f <= 0.5 * 0.05)
    ratio = pxx[band] / _phi_filtered(f[band], VALIDATION_ROAD)
    assert band.sum() > 100
    assert abs(np.mean(ratio) - 1.0) < 0.10, np.mean(ratio)
    assert np.mean(np.abs(ratio - 1.0)) < 0.25
    high = f >= 0.1
    base = 5e-5 * f[high] ** -2.0
    assert np.all(pxx[high] < 0.01 * base)


def test_heading_increment_variance_equals_the_psd_integral():
    """Var(psi(S + dx) - psi(S)) = int_0^Nyq Phi |H|^2 4 sin^2(pi chi dx) d chi (eq. 4.24).

    Achieved 0.6 % over 8 roads of 40 km; asserted to 3 %.
    """
    rng = np.random.default_rng(5)
    var = np.mean([np.var(np.diff(random_road(40000.0, VALIDATION_ROAD, rng=rng).heading_rad))
                   for _ in range(8)])
    integrand = lambda chi: (_phi_filtered(chi, VALIDATION_ROAD)  # noqa: E731
                             * 4.0 * np.sin(np.pi * chi * 4.0) ** 2)
    expected = integrate.quad(integrand, 0.0, 0.125, points=[3e-4, 0.05], limit=500)[0]
    assert_allclose(var, expected, rtol=0.03)


def test_psd_magnitude_scales_the_heading_variance():
    a = random_road(4000.0, VALIDATION_ROAD, rng=np.random.default_rng(3))
    p4 = RandomRoadParams(psd_magnitude=4 * 5e-5, cutoff_cycles_per_m=0.05)
    b = random_road(4000.0, p4, rng=np.random.default_rng(3))
    assert_allclose(b.heading_rad, 2.0 * a.heading_rad, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'cutoff_cycles_per_m': 0.2},
     r'must be below the Nyquist wavenumber 1/\(2 spacing\) = 0\.125'),
    ({'cutoff_cycles_per_m': 0.1, 'spacing_m': 5.0}, 'Nyquist'),
    ({'psd_magnitude': 0.0}, 'psd_magnitude must be finite and > 0'),
    ({'spacing_m': -4.0}, 'spacing_m must be finite and > 0'),
    ({'width_m': np.nan}, 'width_m must be finite and > 0'),
    ({'psd_exponent': np.inf}, 'psd_exponent must be finite'),
    ({'filter_order': 0}, 'filter_order must be an integer >= 1'),
    ({'filter_order': 2.5}, 'filter_order must be an integer >= 1'),
])
def test_random_road_params_reject_bad_values(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        RandomRoadParams(**kwargs)


def test_random_road_rejects_non_positive_length():
    with pytest.raises(ConfigError, match='road length_m must be > 0'):
        random_road(0.0, rng=np.random.default_rng(0))


@pytest.mark.parametrize('radius', [66.0, 262.0])
def test_curve_180_geometry(radius):
    """Section 2.1.7, Figure 2.4: 15 deg linear-curvature transitions, 150 deg at 1/R."""
    road = curve_180(radius, 3.2, straight_in_m=100.0, straight_out_m=150.0)
    k = road.curvature_1pm
    assert_allclose(road.heading_rad[-1] - road.heading_rad[0], np.pi, rtol=1e-13)
    constant = np.isclose(k, 1.0 / radius, rtol=1e-9)
    s0, s1 = road.s_m[:-1], road.s_m[1:]
    # the constant part is one run of segments turning 150 deg over R (150 deg in rad)
    idx = np.flatnonzero(constant)
    assert np.all(np.diff(idx) == 1)
    assert_allclose(np.sum((s1 - s0)[constant]), radius * np.deg2rad(150.0), rtol=1e-12)
    # straights at both ends
    assert k[0] == 0.0 and k[-1] == 0.0
    assert_allclose(road.s_m[1], 100.0, rtol=1e-15)
    assert_allclose(s1[-1] - s0[-1], 150.0, rtol=1e-12)
    # transitions: segment curvature (the mean over the segment) is linear in the
    # segment mid-point, rising 0 -> 1/R over L_t = 2 R (15 deg in rad)
    l_t = 2.0 * radius * np.deg2rad(15.0)
    inward = np.arange(1, idx[0])
    outward = np.arange(idx[-1] + 1, k.size - 1)
    mid_in = 0.5 * (s0[inward] + s1[inward]) - 100.0
    assert_allclose(k[inward], mid_in / (l_t * radius), rtol=1e-9)
    mid_out = 0.5 * (s0[outward] + s1[outward]) - s0[outward[0]]
    assert_allclose(k[outward], (1.0 - mid_out / l_t) / radius, rtol=1e-9, atol=1e-12)
    for part in (inward, outward):
        turn = np.sum(k[part] * (s1 - s0)[part])
        assert_allclose(turn, np.deg2rad(15.0), rtol=1e-12)
    assert road.metadata['radius_m'] == radius and road.metadata['direction'] == 1


def test_curve_180_direction_minus_one_mirrors_the_left_curve():
    left = curve_180(94.0, 3.0)
    right = curve_180(94.0, 3.0, direction=-1)
    assert_allclose(right.s_m, left.s_m, rtol=0)
    assert_allclose(right.heading_rad, -left.heading_rad, rtol=0)
    assert_allclose(right.x_m, left.x_m, atol=1e-12)
    assert_allclose(right.y_m, -left.y_m, atol=1e-12)
    # the 180-degree curve returns parallel to the start, 2 R plus the transitions' offset up
    assert left.y_m[-1] > 2 * 94.0 and right.y_m[-1] < -2 * 94.0


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'radius_m': 0.0}, 'radius_m must be > 0'),
    ({'width_m': -1.0}, 'width_m must be > 0'),
    ({'direction': 0}, r'direction must be 1 \(left\) or -1 \(right\), got 0'),
    ({'transition_deg': 90.0}, r'transition_deg must be in \(0, 90\)'),
    ({'node_spacing_m': 0.0}, 'node_spacing_m must be > 0'),
    ({'straight_in_m': 0.0}, 'straight_in_m must be > 0'),
])
def test_curve_180_rejects_bad_values(kwargs, match):
    args = {'radius_m': 66.0, 'width_m': 3.0, **kwargs}
    with pytest.raises(ConfigError, match=match):
        curve_180(args.pop('radius_m'), args.pop('width_m'), **args)


def test_chapter2_experiment_drives_every_width_radius_pair_once():
    """Section 2.1.7: 25 curves, all combinations of 5 widths and 5 radii, random order."""
    road = chapter2_experiment(rng=np.random.default_rng(11))
    curves = road.metadata['curves']
    assert len(curves) == 25
    pairs = sorted((c['width_m'], c['radius_m']) for c in curves)
    assert pairs == sorted(product(CH2_WIDTHS_M, CH2_RADII_M))
    assert CH2_WIDTHS_M == (2.4, 2.8, 3.2, 3.6, 4.2)
    assert CH2_RADII_M == (66.0, 94.0, 129.0, 190.0, 262.0)


def test_chapter2_experiment_order_is_seeded():
    def order(seed):
        road = chapter2_experiment(rng=np.random.default_rng(seed))
        return [(c['width_m'], c['radius_m']) for c in road.metadata['curves']]
    assert order(3) == order(3)
    assert order(3) != order(4)


def test_chapter2_experiment_layout():
    """400 m straights between curves, alternating directions, width changing at curve starts."""
    road = chapter2_experiment(rng=np.random.default_rng(0))
    curves = road.metadata['curves']
    assert_allclose(curves[0]['s_start_m'], 400.0)
    for prev, nxt in zip(curves[:-1], curves[1:], strict=True):
        assert_allclose(nxt['s_start_m'] - prev['s_end_m'], 400.0, rtol=1e-12)
        mid = 0.5 * (prev['s_end_m'] + nxt['s_start_m'])
        assert road.curvature_at(mid) == 0.0
        # the straight keeps the width of the curve before it; it changes where the next
        # curve's inward transition begins
        assert road.width_at(nxt['s_start_m'] - 1e-6) == prev['width_m']
        assert road.width_at(nxt['s_start_m'] + 1e-6) == nxt['width_m']
    assert road.width_at(10.0) == curves[0]['width_m']
    assert_allclose(road.s_m[-1] - curves[-1]['s_end_m'], 400.0, rtol=1e-12)
    for j, c in enumerate(curves):
        assert c['direction'] == (1 if j % 2 == 0 else -1)
        turn = road.heading_at(c['s_end_m']) - road.heading_at(c['s_start_m'])
        assert_allclose(turn, c['direction'] * np.pi, rtol=1e-12)
        mid = 0.5 * (c['s_start_m'] + c['s_end_m'])
        assert_allclose(road.curvature_at(mid), c['direction'] / c['radius_m'], rtol=1e-9)
        assert road.width_at(mid) == c['width_m']


def test_straight_road():
    road = straight_road(500.0, 3.5)
    assert_allclose(road.position_at(250.0), (250.0, 0.0), atol=1e-12)
    assert road.length_m == 500.0 and road.width_at(1.0) == 3.5
    with pytest.raises(ConfigError, match='road length_m must be > 0'):
        straight_road(-1.0, 3.5)
