# SPDX-License-Identifier: Apache-2.0
"""Tests of the conventions module (STYLE R8): signs, state orderings, angle helpers."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from driver_sim.core.conventions import (
    DEG_PER_RAD,
    LATERAL_STATES,
    SIM_STATE_FIELDS,
    deg,
    rad,
    wrap_angle_rad,
)
from driver_sim.core.driver_model import DriverParams, get_driver_model
from driver_sim.core.vehicle_model import bicycle_matrices


def test_wrap_angle_maps_to_minus_pi_inclusive_pi_exclusive():
    a = np.array([0.0, np.pi, -np.pi, 3 * np.pi / 2, -3 * np.pi / 2, 7.0, -20.0])
    w = wrap_angle_rad(a)
    assert np.all(w >= -np.pi) and np.all(w < np.pi)
    assert_allclose(w, [0.0, -np.pi, -np.pi, -np.pi / 2, np.pi / 2, 7.0 - 2 * np.pi,
                        -20.0 + 6 * np.pi], atol=1e-12)
    assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert wrap_angle_rad(0.5).shape == ()


def test_degree_helpers_round_trip():
    assert_allclose(DEG_PER_RAD, 180.0 / np.pi, rtol=1e-15)
    assert_allclose(deg(np.pi / 2), 90.0, rtol=1e-15)
    assert_allclose(rad(11.5), 11.5 * np.pi / 180.0, rtol=1e-15)
    assert_allclose(rad(deg(0.3)), 0.3, rtol=1e-15)


def test_state_orderings_are_the_ones_the_models_use():
    """Eq. 3.3: x = [v, omega, y, theta]; simulation state [x, y, yaw, v, omega, U]."""
    assert LATERAL_STATES == ('v', 'omega', 'y', 'theta')
    assert get_driver_model('G_I').internal_model(20.0, DriverParams()).state_names == \
        LATERAL_STATES
    assert SIM_STATE_FIELDS == ('x_m', 'y_m', 'yaw_rad', 'lateral_velocity_mps',
                                'yaw_rate_radps', 'speed_mps')


def test_positive_wheel_angle_turns_left():
    """conventions: delta > 0 (anticlockwise wheel) gives a positive (left) yaw rate."""
    _, B = bicycle_matrices(20.0)
    assert B[0, 0] > 0.0 and B[1, 0] > 0.0
