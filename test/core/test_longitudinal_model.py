# SPDX-License-Identifier: Apache-2.0
"""Tests of the longitudinal model of Odhams (2006) Appendix B, eq. B.1."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.longitudinal_model import (
    STANDSTILL_SPEED_MPS,
    longitudinal_accel_mps2,
    top_speed_mps,
    tyre_force_n,
)
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE

P = DEFAULT_VEHICLE
M, G = P.mass_kg, 9.81


def _cubic_root(rolling_n: float) -> float:
    """Real root of ``P_max / U = A C_d U^2 + F_roll``, i.e. ``4 U^3 + F_roll U - 1e6 = 0``."""
    roots = np.roots([P.drag_coefficient_kgpm, 0.0, rolling_n, -P.max_power_w])
    real = roots[np.abs(roots.imag) < 1e-9].real
    return float(real[real > 0][0])


def test_top_speed_is_about_65_mps_and_solves_the_cubic():
    """Section 2.1.4 / App. B: drag "limiting the vehicle speed to approximately 65 m/s".

    With A C_d = 4 and P_max = 1000 kW the top speed solves 1e6/U = 4 U^2 + F_roll
    (62.67 m/s with F_roll = 0.015 M g; 62.996 m/s without rolling resistance).
    """
    u = top_speed_mps()
    assert 60.0 < u < 66.0
    assert_allclose(u, _cubic_root(P.rolling_resistance_n), rtol=1e-9)
    no_roll = dataclasses.replace(P, rolling_resistance_n=0.0)
    assert_allclose(top_speed_mps(no_roll), 250000.0 ** (1.0 / 3.0), rtol=1e-9)
    assert_allclose(longitudinal_accel_mps2(u, 1.0), 0.0, atol=1e-9)


def test_traction_limit_is_one_g_at_low_speed():
    """App. B: "longitudinal force cannot exceed that necessary to produce ... 1g"."""
    for u in (0.0, 0.05, 1.0, 10.0, 50.0):
        assert_allclose(tyre_force_n(u, 1.0), M * G, rtol=1e-15)
        assert_allclose(tyre_force_n(u, -1.0), -M * G, rtol=1e-15)
    # above P_max / (M g) = 60.9 m/s the engine power, not traction, limits the force
    assert_allclose(tyre_force_n(62.0, 1.0), 1e6 / 62.0, rtol=1e-15)
    # eq. B.1 at 1 m/s, full throttle: (M g - A C_d U^2 - F_roll) / M
    assert_allclose(longitudinal_accel_mps2(1.0, 1.0),
                    (M * G - 4.0 - P.rolling_resistance_n) / M, rtol=1e-14)


def test_part_throttle_force_is_power_over_speed():
    """Eq. B.1: F_engine = phi P_max / U below the traction limit."""
    assert_allclose(tyre_force_n(30.0, 0.2), 0.2e6 / 30.0, rtol=1e-15)
    expected = (0.2e6 / 30.0 - 4.0 * 900.0 - P.rolling_resistance_n) / M
    assert_allclose(longitudinal_accel_mps2(30.0, 0.2), expected, rtol=1e-14)


def test_throttle_outside_unit_range_is_clipped():
    assert longitudinal_accel_mps2(30.0, 3.0) == longitudinal_accel_mps2(30.0, 1.0)
    assert longitudinal_accel_mps2(30.0, -3.0) == longitudinal_accel_mps2(30.0, -1.0)


def test_braking_decelerates_with_drag_and_rolling_resistance():
    """Negative phi brakes; full braking saturates at 1 g plus drag and rolling resistance."""
    assert_allclose(longitudinal_accel_mps2(20.0, -1.0),
                    (-M * G - 4.0 * 400.0 - P.rolling_resistance_n) / M, rtol=1e-14)
    assert_allclose(longitudinal_accel_mps2(40.0, -0.1),
                    (-0.1e6 / 40.0 - 4.0 * 1600.0 - P.rolling_resistance_n) / M, rtol=1e-14)
    # coasting: only drag and rolling resistance
    assert_allclose(longitudinal_accel_mps2(20.0, 0.0),
                    -(1600.0 + P.rolling_resistance_n) / M, rtol=1e-14)


@pytest.mark.parametrize('throttle', [-1.0, -0.3, 0.0])
def test_vehicle_does_not_roll_backwards_at_standstill(throttle):
    """App. B model as stated in the module: at standstill only positive force moves it."""
    assert longitudinal_accel_mps2(0.0, throttle) == 0.0
    assert longitudinal_accel_mps2(-0.5, throttle) == 0.0


def test_rolling_resistance_fades_below_standstill_speed():
    u = 0.5 * STANDSTILL_SPEED_MPS
    coast = longitudinal_accel_mps2(u, 0.0)
    assert_allclose(coast, -(4.0 * u * u + 0.5 * P.rolling_resistance_n) / M, rtol=1e-12)
    assert longitudinal_accel_mps2(0.0, 0.5) > 0.0
