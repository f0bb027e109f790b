# SPDX-License-Identifier: Apache-2.0
"""The analytic path-error prediction against closed-loop Monte Carlo (issue 14, item 1).

The thesis's hypothesis (section 2.3, Figure 2.16) has a driver predict rho_95(y_p0) on a
curve from its speed; `core.predicted_path_error` makes the prediction from the linearised
loop (mean: the noise-free response; variance: the discrete Lyapunov equation). Here it is
checked against the nonlinear closed-loop simulation on the Figure 2.4 curves of section
2.1.7 (the five radii of the 25-curve experiment, 150-degree arcs with 15-degree
transitions), pooled over noise seeds.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.predicted_path_error import (
    PathErrorPredictor,
    folded_normal_percentile,
    mixture_percentile,
    preview_road_offsets,
)
from driver_sim.core.preview import preview_offsets
from driver_sim.core.road_generators import CH2_RADII_M, chapter2_experiment
from driver_sim.core.speed_curves import constant_radius_sections
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
from driver_sim.errors import ConfigError, DriverSimWarning
from driver_sim.io.params_file import params_for, virtual_driver_from_mapping

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')

SEEDS = 4


@functools.cache
def _typical(model: str) -> VirtualDriverParams:
    """Table 5.4's typical driver ({0.140, 19.4}, 0.2 s delay, 7.24 deg M noise)."""
    base = virtual_driver_from_mapping(params_for('params/drivers/typical.yaml',
                                                  'virtual_driver'), source='typical')[0]
    return replace(base, driver=base.driver.replace(model=model))


@functools.cache
def _curves():
    """One curve of each chapter-2 radius (Figure 2.4: 150-degree arc, 15-degree
    transitions), 150 m straights between them."""
    return chapter2_experiment(rng=np.random.default_rng(1), widths_m=(3.2,),
                               radii_m=CH2_RADII_M, straight_m=150.0)


@pytest.mark.parametrize('model', ['G_I', 'G_IV', 'G_VII'])
def test_mean_and_rho95_agree_with_closed_loop_simulation_within_10_percent(model):
    """Per curve: the mean lateral error of the noise-free simulation, the spread the noise
    adds, and rho_95(|e_y|) of the noisy drives, each within 10 % of the prediction.

    The noise's contribution is sampled over the whole drive of every seed (its deviation
    from the noise-free drive): one curve of a few seeds holds too few independent samples
    for its 95th percentile to be known to 10 % (bench/path_error.py makes the direct
    per-curve comparison with 40 seeds)."""
    params = _typical(model)
    road = _curves()
    sections = constant_radius_sections(road)
    assert_allclose(sorted(s['radius_m'] for s in sections), sorted(CH2_RADII_M))
    predictor = PathErrorPredictor(params)
    quiet = replace(params, noise=replace(params.noise, rms_rad=0.0))
    for speed in (15.0, 20.0, 25.0):
        duration = (float(road.s_m[-1]) - speed * (params.driver.preview_time_s + 1.0)) / speed
        clean = simulate_closed_loop(road, quiet, speed_mps=speed, duration_s=duration,
                                     rng=np.random.default_rng(0))
        settled = clean.time_s >= 10.0
        deviation = np.concatenate([
            (simulate_closed_loop(road, params, speed_mps=speed, duration_s=duration,
                                  rng=np.random.default_rng(seed)).lateral_error_m
             - clean.lateral_error_m)[settled] for seed in range(SEEDS)])
        pred_std = predictor.steady_state(speed, 0.0).std_m
        assert float(np.std(deviation)) == pytest.approx(pred_std, rel=0.10), (model, speed)
        for sec in sections:
            a, b = sec['s_start_m'], sec['s_end_m']
            path = clean.lateral_error_m[(clean.s_m >= a) & (clean.s_m < b)]
            sim_rho = float(np.percentile(np.abs(path[:, None] + deviation[None, ::7]), 95.0))
            pred = predictor.along_road(road, speed, a, b)
            where = f'{model} at {speed} m/s on R = {sec["radius_m"]:.0f} m'
            assert float(np.mean(pred.mean_m)) == pytest.approx(float(np.mean(path)),
                                                                rel=0.10), where
            assert pred.percentile_m(95.0) == pytest.approx(sim_rho, rel=0.10), where
            # the mean error is towards the inside of the curve (the preview controller
            # cuts the corner), and the steady state gives the same sign
            steady = predictor.steady_state(speed, sec['direction'] / sec['radius_m'])
            assert np.sign(steady.mean_m) == np.sign(np.mean(path)) == sec['direction']


def test_steady_state_equals_the_road_prediction_in_a_long_arc():
    """On a long arc the stepped prediction settles to the steady state exactly."""
    params = _typical('G_I')
    road = chapter2_experiment(rng=np.random.default_rng(0), widths_m=(3.2,),
                               radii_m=(500.0,), straight_m=200.0)
    sec = constant_radius_sections(road)[0]
    pred = PathErrorPredictor(params)
    along = pred.along_road(road, 20.0, sec['s_start_m'], sec['s_end_m'])
    steady = pred.steady_state(20.0, sec['direction'] / sec['radius_m'])
    middle = along.mean_m[along.s_m.size // 2]
    assert middle == pytest.approx(steady.mean_m, rel=1e-3)
    assert along.std_m == steady.std_m > 0.0
    assert steady.lateral_accel_mps2 == pytest.approx(20.0 ** 2 / 500.0)


def test_road_offsets_are_what_the_preview_algorithm_sees_from_the_spine():
    road = _curves()
    speed, T, n_p = 20.0, 0.05, 80
    s = np.array([100.0, 160.0, 230.0, 400.0, 1200.0])
    r = preview_road_offsets(road, s, speed, T, n_p)
    for i, si in enumerate(s):
        x, y = road.position_at(si)
        seen = preview_offsets(road, float(x), float(y), float(road.heading_at(si)),
                               speed_mps=speed, sample_period_s=T, preview_points=n_p,
                               s_hint_m=float(si))
        assert_allclose(r[i], seen.offsets_m, atol=2e-3)


def test_folded_normal_percentile():
    # zero mean: the two-sided normal quantile; no noise: |mean|
    assert folded_normal_percentile(0.0, 1.0, 95.0) == pytest.approx(1.959964, abs=1e-6)
    assert folded_normal_percentile(-0.3, 0.0, 95.0) == pytest.approx(0.3)
    # against a large sample
    rng = np.random.default_rng(3)
    y = rng.normal(0.4, 0.2, 400_000)
    assert folded_normal_percentile(0.4, 0.2, 90.0) == pytest.approx(
        np.percentile(np.abs(y), 90.0), rel=2e-3)
    both = np.concatenate([rng.normal(0.5, 0.1, 200_000), rng.normal(-0.1, 0.1, 200_000)])
    assert mixture_percentile([0.5, -0.1], 0.1, 60.0) == pytest.approx(
        np.percentile(np.abs(both), 60.0), rel=2e-3)
    assert np.isinf(folded_normal_percentile(0.0, np.inf, 95.0))
    with pytest.raises(ConfigError, match='percentile lambda must be in'):
        folded_normal_percentile(0.0, 1.0, 100.0)


def test_an_unstable_loop_predicts_infinite_error_never_nan():
    """Section 3.4.6: G_V with a 0.2 s delay is unstable at 50 m/s; the typical G_I
    driver of Table 5.4 loses stability above about 48 m/s (`core.speed_control`)."""
    params = replace(_typical('G_I'), driver=_typical('G_I').driver.replace(model='G_V'))
    pred = PathErrorPredictor(params).steady_state(50.0, 1.0 / 262.0)
    assert not pred.stable
    assert pred.percentile_m(95.0) == np.inf
    grid = PathErrorPredictor(_typical('G_I')).percentile_grid([20.0, 55.0], 1.0 / 262.0)
    assert np.isfinite(grid[0]) and grid[1] == np.inf


def test_noise_free_driver_has_zero_spread_and_white_noise_is_supported():
    params = _typical('G_I')
    quiet = replace(params, noise=NoiseParams(rms_rad=0.0))
    assert PathErrorPredictor(quiet).steady_state(20.0, 0.01).std_m == 0.0
    white = replace(params, noise=NoiseParams(rms_rad=0.1, colour='white'))
    coloured = replace(params, noise=NoiseParams(rms_rad=0.1, colour='M'))
    s_white = PathErrorPredictor(white).steady_state(20.0, 0.0).std_m
    s_m = PathErrorPredictor(coloured).steady_state(20.0, 0.0).std_m
    assert s_white > 0.0 and s_m > 0.0 and s_white != pytest.approx(s_m, rel=0.05)


def test_bad_speed_and_curvature_are_named():
    pred = PathErrorPredictor(_typical('G_I'), vehicle=DEFAULT_VEHICLE)
    with pytest.raises(ConfigError, match='speed > 0'):
        pred.steady_state(0.0, 0.01)
    with pytest.raises(ConfigError, match='curvature_1pm must be finite'):
        pred.steady_state(20.0, float('nan'))
