# SPDX-License-Identifier: Apache-2.0
"""Tests of the speed-choice models, Odhams (2006) sections 1.2 and 2.2-2.4, Tables 2.1-2.10."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from driver_sim.core.path_error import (
    fit_lateral_error_surface,
    predict_speed_path_error,
    prediction_errors,
    risk_percentiles,
)
from driver_sim.core.road_generators import CH2_RADII_M, CH2_WIDTHS_M, chapter2_experiment
from driver_sim.core.speed_curves import (
    CurveObservation,
    constant_radius_sections,
    curve_observations,
)
from driver_sim.core.speed_models import (
    SPEED_MODELS,
    TABLE_2_1,
    fit_speed_model,
    lct_alpha_rad,
    surface_speed_mps,
)
from driver_sim.errors import ConfigError


def _curves(speed_of, *, lateral_error=None) -> list[CurveObservation]:
    """The 25 chapter-2 (R, W) combinations with speeds from `speed_of(R, W)`."""
    out = []
    for w in CH2_WIDTHS_M:
        for r in CH2_RADII_M:
            u = float(speed_of(r, w))
            err = np.zeros(0) if lateral_error is None else lateral_error(r, w)
            out.append(CurveObservation(r, w, u, u * u / r, err))
    return out


def test_surface_speed_of_table_2_1_by_hand() -> None:
    # eq. 2.3 with Table 2.1: 32.3 - 2750/66 + 8.45*2.4 + 255*2.4/66 = 20.18 m/s
    assert_allclose(surface_speed_mps(66.0, 2.4), 32.3 - 2750 / 66 + 8.45 * 2.4
                    + 255 * 2.4 / 66)
    assert_allclose(surface_speed_mps(66.0, 2.4), 20.18, atol=0.01)
    # within Figure 2.6's axes (10-70 m/s) over the experiment, faster when wider or straighter
    grid = surface_speed_mps(np.array(CH2_RADII_M)[:, None], np.array(CH2_WIDTHS_M))
    assert grid.min() > 10.0 and grid.max() < 70.0
    assert np.all(np.diff(grid, axis=0) > 0) and np.all(np.diff(grid, axis=1) > 0)
    assert_allclose(surface_speed_mps(np.inf, 3.0), 32.3 + 8.45 * 3.0)


@pytest.mark.parametrize(('model', 'truth', 'speed_of'), [
    ('surface', {'a4_mps': 30.0, 'b4_m2ps': -2500.0, 'c4_1ps': 9.0, 'd4_mps': 200.0},
     lambda r, w: 30 - 2500 / r + 9 * w + 200 * w / r),
    ('reymond_radius', {'gamma_max_mps2': 20.0, 'delta_c_max_1pm': 0.004},
     lambda r, w: 1 / np.sqrt(0.004 / 20 + 1 / (20 * r))),
    ('reymond_envelope', {'gamma_max_mps2': 20.0, 'delta_c_max_1pm': 0.004},
     lambda r, w: np.sqrt(20 / (1 / r + 0.004))),
    ('lct_radius', {'a7_mps': 5.0, 'lct_s': 1.5},
     lambda r, w: 5 + r * lct_alpha_rad(r, w - 2.0) / (1.1 * 1.5)),
    ('lct_width_no_offset', {'lct_s': 0.9},
     lambda r, w: r * lct_alpha_rad(r, w - 2.0) / (1.1 * 0.9)),
    ('de_fazio', {'a2_mps': 10.0, 'b2_1ps': 9.0}, lambda r, w: 10 + 9 * w),
    ('bottoms', {'a3_spm': 0.014, 'b3_spm': 0.006},
     lambda r, w: 1 / (0.014 + 0.006 * np.log(w / (w - 2)))),
    ('felipe_navin', {'a1_mps': -30.0, 'b1_mps': 15.0}, lambda r, w: -30 + 15 * np.log(r)),
])
def test_each_model_recovers_the_coefficients_it_generated(model, truth, speed_of) -> None:
    fits = fit_speed_model(_curves(speed_of), model)
    spec = SPEED_MODELS[model]
    assert len(fits) == (1 if spec.group_by is None else 5)
    for fit in fits:
        for name, value in truth.items():
            assert_allclose(fit.coefficients[name], value, rtol=1e-8)
        assert fit.rms_speed_error_mps < 1e-6
        assert fit.r2 is None if model.endswith('no_offset') else fit.r2 == pytest.approx(1.0)


def test_lct_alpha_matches_the_geometry_of_figure_1_8() -> None:
    # Independent check of eq. 1.13: march along the tighter circle and find where the
    # vehicle reaches the inner edge R - W_a/2, with the curve centre at the origin.
    for R, wa in ((66.0, 0.4), (262.0, 2.2), (129.0, 1.2)):
        dR = 0.1 * R / 1.1
        r = R - dR
        centre = np.array([0.0, R - r])      # tangent to the centre line at (0, R)

        def gap(a, r=r, centre=centre, R=R, wa=wa):
            p = centre + r * np.array([np.sin(a), np.cos(a)])
            return np.hypot(*p) - (R - wa / 2)

        assert_allclose(lct_alpha_rad(R, wa), brentq(gap, 1e-9, np.pi), rtol=1e-9)


def test_lct_and_width_models_on_table_2_1_speeds_agree_with_tables_2_4_2_6_2_8() -> None:
    # One subject's data gave Tables 2.1-2.9. The speeds of the Table 2.1 surface, fitted
    # with this reading of eqs. 1.12-1.13 / 2.5 (alpha with W - W_v), give the T_LC of
    # Tables 2.4 and 2.8 and the slopes b2 of Table 2.6 within 25 %.
    curves = _curves(lambda r, w: surface_speed_mps(r, w))
    table_2_4 = {2.4: 0.73, 2.8: 1.03, 3.2: 1.46, 3.6: 1.42, 4.2: 2.22}
    table_2_8 = {262.0: 2.67, 190.0: 1.93, 129.0: 1.86, 94.0: 1.43, 66.0: 1.00}
    table_2_6 = {66.0: 11.4, 94.0: 10.7, 129.0: 8.54, 190.0: 9.91, 262.0: 8.75}
    for model, table, coef in (('lct_radius', table_2_4, 'lct_s'),
                               ('lct_width', table_2_8, 'lct_s'),
                               ('de_fazio', table_2_6, 'b2_1ps')):
        for fit in fit_speed_model(curves, model):
            key = float(fit.group.split('=')[1])
            assert fit.coefficients[coef] == pytest.approx(table[key], rel=0.25), (model, key)
    # and the surface refits itself exactly, r^2 = 1 (the subject's data: 0.81)
    surf = fit_speed_model(curves, 'surface')[0]
    assert_allclose([surf.coefficients[k] for k in TABLE_2_1],
                    list(TABLE_2_1.values()), rtol=1e-9)


def test_constant_radius_sections_of_the_chapter_2_road() -> None:
    road = chapter2_experiment(rng=np.random.default_rng(3))
    secs = constant_radius_sections(road)
    assert len(secs) == 25
    for sec, curve in zip(secs, road.metadata['curves']):
        assert_allclose(sec['radius_m'], curve['radius_m'], rtol=1e-9)
        assert sec['width_m'] == curve['width_m'] and sec['direction'] == curve['direction']
        # 150 degrees at constant radius, after a 15-degree transition of length 2 R (15 deg)
        assert_allclose(sec['s_end_m'] - sec['s_start_m'], curve['radius_m'] * np.deg2rad(150))
        assert_allclose(sec['s_start_m'] - curve['s_start_m'],
                        2 * curve['radius_m'] * np.deg2rad(15))


def test_curve_observations_take_time_means_inside_the_constant_radius_part() -> None:
    road = chapter2_experiment(rng=np.random.default_rng(3), widths_m=(3.2,), radii_m=(94.0,))
    sec = constant_radius_sections(road)[0]
    s = np.linspace(0.0, road.s_m[-1], 20001)
    speed = 25.0 + 0.001 * s
    err = np.where((s >= sec['s_start_m']) & (s < sec['s_end_m']), 0.3, 5.0)
    obs = curve_observations(road, s, speed, err)
    assert len(obs) == 1
    inside = (s >= sec['s_start_m']) & (s < sec['s_end_m'])
    assert_allclose(obs[0].mean_speed_mps, speed[inside].mean())
    assert_allclose(obs[0].lateral_accel_mps2, np.mean(speed[inside] ** 2) / 94.0)
    assert np.all(obs[0].lateral_error_m == 0.3)
    omega = speed / 94.0 * 1.1
    with_yaw = curve_observations(road, s, speed, err, yaw_rate_radps=-omega)[0]
    assert_allclose(with_yaw.lateral_accel_mps2, np.mean(speed[inside] ** 2 * 1.1 / 94.0))
    assert curve_observations(road, s[:5], speed[:5], err[:5]) == []   # not reached


def test_risk_percentiles_are_the_fraction_inside_the_tolerance_eq_2_7() -> None:
    # |e| uniform on [0, 1) m: a tolerance (W - 2)/2 of 0.2 m holds 20 % of the samples, one
    # of 1.1 m (W = 4.2 m) all of them
    curves = _curves(lambda r, w: 30.0, lateral_error=lambda r, w: np.linspace(0, 1, 1000,
                                                                                endpoint=False))
    lam = risk_percentiles(curves)
    assert_allclose([lam[w] for w in CH2_WIDTHS_M],
                    [min(100 * (w - 2) / 2, 100) for w in CH2_WIDTHS_M], atol=0.11)
    # and at that percentile the pooled errors reach the tolerance, which is eq. 2.7
    assert curves[0].lateral_error_percentile_m(lam[2.4]) == pytest.approx(0.2, abs=2e-3)


def test_path_error_prediction_inverts_the_lateral_error_surface_eq_2_6_2_8() -> None:
    surface = {'a5_m': 0.05, 'b5_m2': 2.0, 'c5_s': 0.004, 'd5_m_s': 0.6}
    R, W = np.array([66.0, 129.0, 262.0]), np.array([2.4, 3.2, 4.2])
    U = predict_speed_path_error(R, W, surface)
    rho = surface['a5_m'] + surface['b5_m2'] / R + surface['c5_s'] * U + surface['d5_m_s'] * U / R
    assert_allclose(rho, (W - 2.0) / 2)
    # a fit to per-curve percentiles that follow eq. 2.6 exactly recovers it
    curves = _curves(lambda r, w: 20 + 0.1 * r + 3 * w,
                     lateral_error=lambda r, w: np.full(50, 0.05 + 2 / r
                                                        + (0.004 + 0.6 / r)
                                                        * (20 + 0.1 * r + 3 * w)))
    fit = fit_lateral_error_surface(curves, 95.0)
    assert_allclose([fit[k] for k in surface], list(surface.values()), rtol=1e-7)


def test_prediction_errors_table_2_10_shape() -> None:
    rng = np.random.default_rng(0)
    curves = _curves(lambda r, w: surface_speed_mps(r, w) + rng.normal(0, 2.0),
                     lateral_error=lambda r, w: rng.normal(0, 0.1 * w, 400))
    out = prediction_errors(curves)
    # the surface is fitted by least squares, so its mean error is zero (Table 2.10: 0.00)
    assert abs(out['surface']['mean_mps']) < 1e-9
    assert 0.5 < out['surface']['std_mps'] < 3.0
    assert out['path_error']['n_curves'] > 0


def test_bad_input_names_the_problem() -> None:
    curves = _curves(lambda r, w: 30.0)
    with pytest.raises(ConfigError, match="unknown speed-choice model 'taragin'; valid: "
                                          'surface, surface_no_interaction'):
        fit_speed_model(curves, 'taragin')
    with pytest.raises(ConfigError, match='surface needs at least 5 curves per fit, got 3'):
        fit_speed_model(curves[:3], 'surface')
    assert fit_speed_model(curves[:3], 'surface', allow_empty=True) == []
    narrow = [CurveObservation(66.0, 1.8, 20.0, 6.0, np.zeros(0))] * 5
    with pytest.raises(ConfigError, match=r'exceed the vehicle width 2.0 m, got \[1.8'):
        fit_speed_model(narrow, 'de_fazio')
    with pytest.raises(ConfigError, match='exceed the vehicle width'):   # not hidden
        fit_speed_model(narrow[:2], 'de_fazio', allow_empty=True)
    with pytest.raises(ConfigError, match='mean_speed_mps must be finite and > 0, got 0.0'):
        CurveObservation(66.0, 2.4, 0.0, 0.0, np.zeros(0))
    with pytest.raises(ConfigError, match='percentile must be in'):
        fit_lateral_error_surface(curves, 120.0)
