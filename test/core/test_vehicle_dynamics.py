# SPDX-License-Identifier: Apache-2.0
"""Tests of the fixed-step vehicle integrator: eqs. 3.4, 3.5 (lateral), 3.27 (position), App. B."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.nms import NmsParams, nms_lead_state_space
from driver_sim.core.vehicle_dynamics import VehicleIntegrator, initial_state
from driver_sim.core.vehicle_model import (
    DEFAULT_VEHICLE,
    bicycle_matrices,
    discretize_zoh,
    steady_yaw_rate_gain,
)
from driver_sim.errors import ConfigError

U = 20.0


def _held_inputs(n: int, seed: int = 0, rms_rad: float = 0.2) -> np.ndarray:
    return rms_rad * np.random.default_rng(seed).standard_normal(n)


def _balancing_throttle(speed: float) -> float:
    """phi with phi P_max / U = A C_d U^2 + F_roll (eq. B.1 with dU/dt = 0)."""
    p = DEFAULT_VEHICLE
    return (p.drag_coefficient_kgpm * speed ** 2 + p.rolling_resistance_n) * speed / \
        p.max_power_w


def test_fixed_speed_path_equals_zoh_of_eq_3_4_for_v_omega_theta():
    """Eq. 3.4 restricted to [v, omega, theta] and discretised by ZOH (section 3.4.1, c2d)."""
    A, B = bicycle_matrices(U)
    A3 = np.zeros((3, 3))
    A3[:2, :2] = A[:2, :2]
    A3[2, 1] = 1.0
    B3 = np.array([B[0, 0], B[1, 0], 0.0])
    Ad, Bd = discretize_zoh(A3, B3[:, None], 0.05)
    plant = VehicleIntegrator(step_s=0.05, speed_mps=U)
    state = initial_state(speed_mps=U)
    z = np.zeros(3)
    for u in _held_inputs(200):
        state = plant.step(state, u)
        z = Ad @ z + Bd[:, 0] * u
        assert_allclose(state[[3, 4, 2]], z, rtol=1e-12, atol=1e-15)
    assert state[5] == U


def test_position_follows_eq_3_27_and_matches_linear_eq_3_4_for_small_angles():
    """Eq. 3.27 position reduces to the linear y' = v + U theta of eq. 3.4 for small angles."""
    A, B = bicycle_matrices(U)
    Ad, Bd = discretize_zoh(A, B, 0.05)
    plant = VehicleIntegrator(step_s=0.05, speed_mps=U)
    state = initial_state(speed_mps=U)
    z = np.zeros(4)
    inputs = _held_inputs(100, seed=2, rms_rad=1e-4)
    for u in inputs:
        state = plant.step(state, u)
        z = Ad @ z + Bd[:, 0] * u
    # second-order terms (theta^2, v theta) are ~1e-8 of the first-order motion here
    assert_allclose(state[1], z[2], rtol=1e-5)
    assert_allclose(state[0], U * 0.05 * inputs.size, rtol=1e-8)


def test_500hz_substeps_visit_the_same_states_as_one_20hz_step():
    """Module docstring: 25 steps of 0.002 s == 1 step of 0.05 s at common instants.

    Lateral states and yaw are exact ZOH transitions, equal to ~1e-13 (achieved 2.4e-15).
    Position is Simpson's rule on the exact mid-step state: over 20 s of vigorous random
    steering (0.2 rad RMS held inputs) the two paths differ by at most 3.4e-6 m;
    asserted < 1e-5 m.
    """
    coarse = VehicleIntegrator(step_s=0.05, speed_mps=U)
    fine = VehicleIntegrator(step_s=0.002, speed_mps=U)
    a = initial_state(speed_mps=U)
    b = a.copy()
    worst = np.zeros(6)
    for u in _held_inputs(400):
        a = coarse.step(a, u)
        for _ in range(25):
            b = fine.step(b, u)
        worst = np.maximum(worst, np.abs(a - b))
    assert np.all(worst[2:5] < 1e-12), worst
    assert np.all(worst[:2] < 1e-5), worst
    assert abs(b[1]) > 1.0   # the run really turned


def test_zero_steer_drives_a_straight_line_at_the_initial_yaw():
    yaw0 = 0.3
    plant = VehicleIntegrator(step_s=0.01, speed_mps=U)
    state = initial_state(speed_mps=U, x_m=5.0, y_m=-2.0, yaw_rad=yaw0)
    for _ in range(300):
        state = plant.step(state, 0.0)
    t = 3.0
    assert_allclose(state[:3], [5.0 + U * t * np.cos(yaw0), -2.0 + U * t * np.sin(yaw0), yaw0],
                    rtol=1e-13)
    assert_allclose(state[3:5], 0.0, atol=1e-15)


def test_constant_steer_settles_on_the_steady_state_circle():
    """Steady state of eq. 3.5: [v, omega] = -A^-1 B delta; the CG circles with R = V/omega.

    V = sqrt(U^2 + v^2) is the CG speed of eq. 3.27. Checked against the circle through
    three late positions; radius to 1e-9 relative.
    """
    delta = 0.3
    A, B = bicycle_matrices(U)
    v_ss, om_ss = -np.linalg.solve(A[:2, :2], B[:2, 0] * delta)
    assert_allclose(om_ss, steady_yaw_rate_gain(U) * delta, rtol=1e-13)
    radius = np.hypot(U, v_ss) / om_ss
    plant = VehicleIntegrator(step_s=0.05, speed_mps=U)
    state = initial_state(speed_mps=U)
    pts = []
    for k in range(800):
        state = plant.step(state, delta)
        if k >= 400 and k % 100 == 0:
            pts.append(state[:2].copy())
    assert_allclose(state[3:5], [v_ss, om_ss], rtol=1e-10)
    (x1, y1), (x2, y2), (x3, y3) = pts[0], pts[1], pts[3]
    # circumcentre of the three points
    d = 2.0 * (x1 * (y2 - y3) + x2 * (y3 - y1) + x3 * (y1 - y2))
    cx = ((x1 * x1 + y1 * y1) * (y2 - y3) + (x2 * x2 + y2 * y2) * (y3 - y1)
          + (x3 * x3 + y3 * y3) * (y1 - y2)) / d
    cy = ((x1 * x1 + y1 * y1) * (x3 - x2) + (x2 * x2 + y2 * y2) * (x1 - x3)
          + (x3 * x3 + y3 * y3) * (x2 - x1)) / d
    assert_allclose(np.hypot(x1 - cx, y1 - cy), radius, rtol=1e-9)
    assert_allclose(np.hypot(state[0] - cx, state[1] - cy), radius, rtol=1e-9)
    assert 100.0 < radius < 300.0 and cy > 0.0   # a left turn for delta > 0


def test_rk4_variable_speed_agrees_with_zoh_when_throttle_balances_drag():
    """App. B at constant speed reduces to the fixed-speed model; RK4 at 500 Hz vs exact ZOH."""
    h = 0.002
    zoh = VehicleIntegrator(step_s=h, speed_mps=U)
    rk4 = VehicleIntegrator(step_s=h)
    phi = _balancing_throttle(U)
    a = initial_state(speed_mps=U)
    b = a.copy()
    inputs = np.repeat(_held_inputs(100, seed=4, rms_rad=0.1), 25)   # 20 Hz held, 5 s
    for u in inputs:
        a = zoh.step(a, u)
        b = rk4.step(b, u, phi)
    assert_allclose(b[5], U, rtol=1e-12)
    assert_allclose(b[2:5], a[2:5], rtol=1e-9, atol=1e-11)
    assert_allclose(b[:2], a[:2], rtol=0, atol=1e-8)


def test_rk4_accelerates_from_standstill_as_eq_b1_in_closed_form():
    """Eq. B.1 below the power limit: dU/dt = g' - b U^2 (1 g traction), so U = c tanh(...)."""
    p = DEFAULT_VEHICLE
    rk4 = VehicleIntegrator(step_s=0.002)
    state = initial_state(speed_mps=0.0)
    for _ in range(1000):
        state = rk4.step(state, 0.0, 1.0)
    a = p.max_accel_mps2 - p.rolling_resistance_n / p.mass_kg
    b = p.drag_coefficient_kgpm / p.mass_kg
    expected = np.sqrt(a / b) * np.tanh(np.sqrt(a * b) * 2.0)
    # the rolling resistance fades below 0.1 m/s: worth < 1e-3 m/s here
    assert_allclose(state[5], expected, atol=2e-3)
    assert_allclose(state[:3], [state[0], 0.0, 0.0], atol=1e-12)


def test_rk4_braking_stops_without_rolling_backwards():
    rk4 = VehicleIntegrator(step_s=0.002)
    state = initial_state(speed_mps=1.0)
    speeds = []
    for _ in range(200):
        state = rk4.step(state, 0.0, -1.0)
        speeds.append(state[5])
    assert min(speeds) == 0.0 and speeds[-1] == 0.0
    assert np.all(np.diff(speeds) <= 0.0)


def test_kinematic_yaw_rate_below_one_mps():
    """Below KINEMATIC_BELOW_MPS the yaw rate relaxes to U delta / (K_sw L)."""
    speed, delta = 0.5, 1.0
    rk4 = VehicleIntegrator(step_s=0.002)
    state = initial_state(speed_mps=speed)
    phi = _balancing_throttle(speed)
    for _ in range(1500):
        state = rk4.step(state, delta, phi)
    p = DEFAULT_VEHICLE
    assert_allclose(state[5], speed, rtol=1e-9)
    assert_allclose(state[4], speed * delta / (p.steering_ratio * p.wheelbase_m), rtol=1e-6)
    assert abs(state[3]) < 1e-12


@pytest.mark.parametrize('speed', [U, None])
def test_nms_steer_filter_passes_dc_input_unchanged(speed):
    """N(0) = 1 (eq. 3.24): held input u gives a steady filter output u (eq. 3.37)."""
    A, B, C, D = nms_lead_state_space(NmsParams(freq_hz=1.0, damping=0.45))
    plant = VehicleIntegrator(step_s=0.01, speed_mps=speed, steer_filter=(A, B, C, D))
    assert plant.filter_states == 2 and plant.state_size == 8
    state = initial_state(speed_mps=U, filter_states=2)
    u, phi = 0.05, _balancing_throttle(U)
    for _ in range(1000):
        state = plant.step(state, u, phi)
    assert_allclose(plant.steer_angle(state, u), u, rtol=1e-9)
    assert_allclose(state[6:], [u, 0.0], atol=1e-10)
    # the vehicle sees u: its yaw rate is the steady 2DOF gain times u
    assert_allclose(state[4], steady_yaw_rate_gain(U) * u, rtol=1e-7)


def test_filter_first_sample_sees_only_the_feedthrough():
    """Eq. 3.35: delta_out = a x1 + b x2 + c_lead delta_nms; at rest only c_lead acts."""
    A, B, C, D = nms_lead_state_space(NmsParams())
    plant = VehicleIntegrator(step_s=0.01, speed_mps=U, steer_filter=(A, B, C, D))
    state = initial_state(speed_mps=U, filter_states=2)
    assert plant.steer_angle(state, 2.0) == pytest.approx(2.0 * D[0, 0], rel=1e-15)


def test_steer_offset_adds_to_the_wheel_angle():
    plant = VehicleIntegrator(step_s=0.05, speed_mps=U)
    s0 = initial_state(speed_mps=U)
    assert_allclose(plant.step(s0, 0.02, steer_offset=0.03), plant.step(s0, 0.05), rtol=1e-15)
    rk4 = VehicleIntegrator(step_s=0.05)
    assert_allclose(rk4.step(s0, 0.02, 0.1, steer_offset=0.03), rk4.step(s0, 0.05, 0.1),
                    rtol=1e-15)


@pytest.mark.parametrize('step', [0.0, -0.002, float('nan')])
def test_integrator_rejects_bad_step(step):
    with pytest.raises(ConfigError, match='step_s must be > 0'):
        VehicleIntegrator(step_s=step)
