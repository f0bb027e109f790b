# SPDX-License-Identifier: Apache-2.0
"""The wheel device model against the closed form of J x'' + c x' + k x = T."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from driver_sim.can.emulator import (
    ColumnParams,
    HandParams,
    WheelEmulator,
    column_step_response,
    hand_profile,
)
from driver_sim.core.steering_column import column_torque_nm
from driver_sim.core.vehicle_model import DEFAULT_VEHICLE
from driver_sim.errors import ConfigError

J = DEFAULT_VEHICLE.column_inertia_kgm2
K_COL = DEFAULT_VEHICLE.column_stiffness_nm_per_rad        # 0.08 N m/deg
LAMBDA_COL = DEFAULT_VEHICLE.column_damping_nms_per_rad    # 0.004 N m s/deg


@pytest.mark.parametrize(('c', 'k'), [(LAMBDA_COL, K_COL), (2.0 * math.sqrt(K_COL * J), K_COL),
                                      (3.0, K_COL), (0.5, 0.0), (0.0, 0.0)],
                         ids=['table_a62_underdamped', 'critical', 'overdamped', 'no_spring',
                              'free'])
def test_closed_form_step_response_matches_scipy(c, k):
    t = np.linspace(0.0, 3.0, 301)
    angle, rate = column_step_response(t, torque_nm=0.5, inertia_kgm2=J,
                                       damping_nms_per_rad=c, stiffness_nm_per_rad=k)
    _, ref = signal.step(([0.5], [J, c, k]), T=t)
    _, ref_rate = signal.impulse(([0.5], [J, c, k]), T=t)
    assert_allclose(angle, ref, atol=1e-9 + 1e-6 * np.max(np.abs(ref)))
    assert_allclose(rate, ref_rate, atol=1e-9 + 1e-6 * np.max(np.abs(ref_rate)))


def test_table_a62_column_settles_at_t_over_k_col():
    angle, _ = column_step_response([20.0], torque_nm=0.5, inertia_kgm2=J,
                                    damping_nms_per_rad=LAMBDA_COL, stiffness_nm_per_rad=K_COL)
    assert angle[0] == pytest.approx(0.5 / K_COL, rel=1e-6)


def test_emulator_with_its_own_spring_integrates_the_closed_form():
    em = WheelEmulator(ColumnParams(inertia_kgm2=J, damping_nms_per_rad=LAMBDA_COL,
                                    stiffness_nm_per_rad=K_COL),
                       HandParams(mode='torque', profile='step', amplitude=0.5))
    t, angle = [], []
    for _ in range(1500):
        em.step(0.002, 0.0)
        t.append(em.t_s)
        angle.append(em.angle_rad)
    ref, _ = column_step_response(np.array(t), torque_nm=0.5, inertia_kgm2=J,
                                  damping_nms_per_rad=LAMBDA_COL, stiffness_nm_per_rad=K_COL)
    assert_allclose(angle, ref, atol=2e-3 * 0.5 / K_COL)


def test_motor_applying_the_vehicle_feel_gives_the_table_a62_response():
    """Motor torque from core.steering_column, held over each 2 ms frame (ZOH)."""
    em = WheelEmulator(ColumnParams(inertia_kgm2=J),
                       HandParams(mode='torque', profile='step', amplitude=0.5))
    t, angle = [], []
    for _ in range(1500):
        em.step(0.002, column_torque_nm(em.angle_rad, em.rate_radps))
        t.append(em.t_s)
        angle.append(em.angle_rad)
    ref, _ = column_step_response(np.array(t), torque_nm=0.5, inertia_kgm2=J,
                                  damping_nms_per_rad=LAMBDA_COL, stiffness_nm_per_rad=K_COL)
    x_ss = 0.5 / K_COL
    assert_allclose(angle, ref, atol=0.03 * x_ss)            # the 2 ms hold costs a little
    assert angle[-1] == pytest.approx(x_ss, rel=0.02)


def test_hands_off_wheel_accelerates_as_t_over_j():
    em = WheelEmulator(ColumnParams(inertia_kgm2=J), HandParams(mode='none'))
    for _ in range(50):
        em.step(0.002, 0.2)
    assert em.angle_rad == pytest.approx(0.2 * 0.1**2 / (2 * J), rel=1e-2)
    assert em.rate_radps == pytest.approx(0.2 * 0.1 / J, rel=1e-9)


def test_tracking_hand_holds_the_target_against_the_motor_spring():
    em = WheelEmulator(ColumnParams(inertia_kgm2=J), HandParams(mode='track'))
    em.set_target(0.3)
    for _ in range(1500):
        em.step(0.002, column_torque_nm(em.angle_rad, em.rate_radps))
    assert em.angle_rad == pytest.approx(0.3, abs=1e-3)       # the integral removes K e
    assert em.hand_torque_nm == pytest.approx(K_COL * 0.3, rel=0.02)


def test_scripted_angle_sine_is_followed_with_small_lag():
    hand = HandParams(mode='angle', profile='sine', amplitude=0.2, frequency_hz=0.5)
    em = WheelEmulator(ColumnParams(inertia_kgm2=J), hand)
    err = []
    for _ in range(2000):
        em.step(0.002, 0.0)
        err.append(em.angle_rad - hand_profile(hand, em.t_s)[0])
    assert np.max(np.abs(err[500:])) < 0.01


def test_coulomb_friction_holds_a_small_torque_and_end_stops_hold_the_wheel():
    em = WheelEmulator(ColumnParams(inertia_kgm2=J, friction_nm=0.3), HandParams())
    for _ in range(100):
        em.step(0.002, 0.25)
    assert em.angle_rad == 0.0 and em.rate_radps == 0.0
    em = WheelEmulator(ColumnParams(inertia_kgm2=J, max_angle_rad=1.0), HandParams())
    for _ in range(500):
        em.step(0.002, 2.0)
    assert em.angle_rad == 1.0 and em.rate_radps == 0.0


def test_profiles_start_at_their_start_time():
    step = HandParams(mode='torque', profile='step', amplitude=1.5, start_s=1.0)
    assert hand_profile(step, 0.99) == (0.0, 0.0) and hand_profile(step, 1.0) == (1.5, 0.0)
    sine = HandParams(mode='angle', profile='sine', amplitude=2.0, frequency_hz=1.0)
    assert hand_profile(sine, 0.25) == pytest.approx((2.0, 0.0), abs=1e-12)


@pytest.mark.parametrize(('cls', 'kwargs', 'match'), [
    (ColumnParams, {'inertia_kgm2': 0.0}, 'inertia_kgm2 must be > 0'),
    (ColumnParams, {'friction_nm': -1.0}, 'friction_nm must be finite and >= 0'),
    (HandParams, {'mode': 'feet'}, 'hand mode must be one of none, torque, angle, track'),
    (HandParams, {'profile': 'square'}, 'profile must be one of step, sine'),
    (HandParams, {'stiffness_nm_per_rad': -1.0}, 'stiffness_nm_per_rad'),
])
def test_bad_parameters_are_refused(cls, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        cls(**kwargs)
