# SPDX-License-Identifier: Apache-2.0
"""Tests of the 2DOF bicycle model, Odhams (2006) eqs. 2.1, 3.4, 3.5 and Tables A.6.1/A.6.2."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from driver_sim.core.vehicle_model import (
    DEFAULT_VEHICLE,
    TABLE_A61_VEHICLE,
    TABLE_A62_VEHICLE,
    VehicleParams,
    bicycle_matrices,
    discretize_zoh,
    steady_yaw_rate_gain,
)
from driver_sim.errors import ConfigError


def test_default_vehicle_is_table_a62():
    """Table A.6.2: C_f = C_r = 152386 N/rad, a = 1.2, b = 1.4, M = 1673, I = 2811, K_sw = 16."""
    p = DEFAULT_VEHICLE
    assert p is TABLE_A62_VEHICLE
    assert (p.cornering_stiffness_front_npr, p.cornering_stiffness_rear_npr) == (152386.0,
                                                                                 152386.0)
    assert (p.cg_to_front_axle_m, p.cg_to_rear_axle_m) == (1.2, 1.4)
    assert (p.mass_kg, p.yaw_inertia_kgm2, p.steering_ratio) == (1673.0, 2811.0, 16.0)
    assert p.vehicle_width_m == 2.0
    assert_allclose(p.wheelbase_m, 2.6, rtol=1e-15)
    # Table A.6.2 gives the column values per degree; the parameters are per radian
    assert_allclose(p.column_stiffness_nm_per_rad * np.pi / 180.0, 0.08, rtol=1e-12)
    assert_allclose(p.column_damping_nms_per_rad * np.pi / 180.0, 0.004, rtol=1e-12)


def test_table_a61_vehicle_is_neutral_steer():
    """Table A.6.1: a = b = 1.31 m, I = 2550 kg m^2, so a C_f - b C_r = 0."""
    p = TABLE_A61_VEHICLE
    assert (p.cg_to_front_axle_m, p.cg_to_rear_axle_m, p.yaw_inertia_kgm2) == (1.31, 1.31,
                                                                               2550.0)
    assert_allclose(p.wheelbase_m, 2.62, rtol=1e-15)
    assert p.cg_to_front_axle_m * p.cornering_stiffness_front_npr == \
        p.cg_to_rear_axle_m * p.cornering_stiffness_rear_npr


def test_bicycle_matrices_match_eq_3_5_written_out_for_table_a62_at_20_mps():
    """Eq. 3.4/3.5 evaluated by hand for Table A.6.2 at U = 20 m/s."""
    U = 20.0
    Cf = Cr = 152386.0
    a, b, M, Iz, K = 1.2, 1.4, 1673.0, 2811.0, 16.0
    A11 = -(Cf + Cr) / (M * U)                  # -9.1085...
    A12 = -(a * Cf - b * Cr) / (M * U) - U      # 0.2 * 152386 / 33460 - 20
    A21 = -(a * Cf - b * Cr) / (Iz * U)
    A22 = -(a * a * Cf + b * b * Cr) / (Iz * U)
    B1 = Cf / (M * K)
    B2 = a * Cf / (Iz * K)
    expected_A = np.array([[A11, A12, 0, 0], [A21, A22, 0, 0], [1, 0, 0, U], [0, 1, 0, 0]])
    expected_B = np.array([[B1], [B2], [0], [0]])
    A, B = bicycle_matrices(U, TABLE_A62_VEHICLE)
    assert A.shape == (4, 4) and B.shape == (4, 1)
    assert_allclose(A, expected_A, rtol=1e-14, atol=1e-14)
    assert_allclose(B, expected_B, rtol=1e-14)
    # a few entries as plain numbers, so a typo in the formulas above is caught too
    assert_allclose(A[0, 0], -304772.0 / 33460.0, rtol=1e-12)
    assert_allclose(A[0, 1], 30477.2 / 33460.0 - 20.0, rtol=1e-12)
    assert_allclose(A[1, 1], -(1.44 + 1.96) * 152386.0 / 56220.0, rtol=1e-12)
    assert_allclose(B[1, 0], 1.2 * 152386.0 / (2811.0 * 16.0), rtol=1e-12)


def test_b_carries_one_over_steering_ratio():
    """Eq. 2.1 / 3.1: delta_f = delta / K_sw, so B scales with 1/K_sw and A does not change."""
    A1, B1 = bicycle_matrices(25.0, DEFAULT_VEHICLE)
    A2, B2 = bicycle_matrices(25.0, dataclasses.replace(DEFAULT_VEHICLE, steering_ratio=8.0))
    assert_allclose(A1, A2, rtol=0)
    assert_allclose(B2, 2.0 * B1, rtol=1e-15)
    # with K_sw = 1 the B entries are the front-axle force/moment per rad of wheel angle
    _, B = bicycle_matrices(25.0, dataclasses.replace(DEFAULT_VEHICLE, steering_ratio=1.0))
    assert_allclose(B[:, 0], [152386.0 / 1673.0, 1.2 * 152386.0 / 2811.0, 0, 0], rtol=1e-14)


@pytest.mark.parametrize('T', [0.002, 0.05, 0.2])
def test_discretize_zoh_equals_scipy_cont2discrete(T):
    """Section 3.1.1: A_d, B_d as MATLAB c2d(..., 'zoh') (here scipy's cont2discrete)."""
    A, B = bicycle_matrices(20.0)
    Ad, Bd = discretize_zoh(A, B, T)
    ref = signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), T, method='zoh')
    assert_allclose(Ad, ref[0], rtol=1e-12, atol=1e-14)
    assert_allclose(Bd, ref[1], rtol=1e-12, atol=1e-16)


def test_discretize_zoh_of_double_integrator_is_closed_form():
    """x'' = u held over T: Ad = [[1, T], [0, 1]], Bd = [T^2/2, T]."""
    Ad, Bd = discretize_zoh([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], 0.3)
    assert_allclose(Ad, [[1.0, 0.3], [0.0, 1.0]], rtol=1e-15)
    assert_allclose(Bd, [[0.045], [0.3]], rtol=1e-14)


def test_discretize_zoh_rejects_bad_period_and_shapes():
    with pytest.raises(ConfigError, match=r'sample_period_s must be > 0, got 0\.0'):
        discretize_zoh(np.eye(2), np.ones((2, 1)), 0.0)
    with pytest.raises(ConfigError, match='sample_period_s'):
        discretize_zoh(np.eye(2), np.ones((2, 1)), float('nan'))
    with pytest.raises(ConfigError, match='A must be square'):
        discretize_zoh(np.ones((2, 3)), np.ones((2, 1)), 0.05)


@pytest.mark.parametrize('U', [5.0, 20.0, 50.0])
def test_neutral_steer_vehicle_has_steady_yaw_gain_u_over_l_ksw(U):
    """Table A.6.1 (neutral steer, a C_f = b C_r): omega/delta = U / (L K_sw) exactly."""
    p = TABLE_A61_VEHICLE
    assert_allclose(steady_yaw_rate_gain(U, p), U / (p.wheelbase_m * p.steering_ratio),
                    rtol=1e-13)


def test_understeer_vehicle_has_lower_steady_yaw_gain_than_neutral():
    """Table A.6.2 has b > a with equal C: understeer, gain U / (K_sw (L + K_us U^2))."""
    p = TABLE_A62_VEHICLE
    U = 30.0
    L, M = p.wheelbase_m, p.mass_kg
    Cf, Cr = p.cornering_stiffness_front_npr, p.cornering_stiffness_rear_npr
    a, b = p.cg_to_front_axle_m, p.cg_to_rear_axle_m
    k_us = M * (b * Cr - a * Cf) / (L * Cf * Cr)       # understeer gradient [rad/(m/s^2)]
    expected = U / (p.steering_ratio * (L + k_us * U * U))
    assert_allclose(steady_yaw_rate_gain(U, p), expected, rtol=1e-12)
    assert steady_yaw_rate_gain(U, p) < U / (L * p.steering_ratio)


@pytest.mark.parametrize('speed', [0.0, -1.0, float('nan'), float('inf')])
def test_bicycle_matrices_reject_non_positive_speed(speed):
    with pytest.raises(ConfigError, match='speed_mps must be finite and > 0'):
        bicycle_matrices(speed)


@pytest.mark.parametrize(('field', 'value'), [
    ('mass_kg', -1.0), ('mass_kg', 0.0), ('yaw_inertia_kgm2', float('nan')),
    ('steering_ratio', 0.0), ('cornering_stiffness_front_npr', float('inf')),
    ('rolling_resistance_n', -0.1)])
def test_vehicle_params_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(ConfigError, match=f'{field} must be finite and'):
        VehicleParams(**{field: value})


def test_vehicle_params_allow_zero_for_optional_terms():
    p = VehicleParams(rolling_resistance_n=0.0, column_damping_nms_per_rad=0.0,
                      column_inertia_kgm2=0.0)
    assert p.rolling_resistance_n == 0.0
