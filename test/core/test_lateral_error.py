# SPDX-License-Identifier: Apache-2.0
"""Tests of lateral error: exact (App. C), intrinsic online (App. D), lane departure (2.1.6)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import optimize, special

from driver_sim.core.closed_loop import simulate_closed_loop
from driver_sim.core.driver_model import DriverParams
from driver_sim.core.lateral_error import (
    IntrinsicLateralError,
    exact_lateral_error,
    exact_trajectory_errors,
    lane_departure,
    lane_margin_m,
)
from driver_sim.core.lqr_driver import VirtualDriverParams
from driver_sim.core.noise import NoiseParams
from driver_sim.core.road import Road, project_point, project_trajectory
from driver_sim.core.road_generators import RandomRoadParams, curve_180, random_road
from driver_sim.core.vehicle_dynamics import VehicleIntegrator, initial_state
from driver_sim.errors import ConfigError, DriverSimWarning

pytestmark = pytest.mark.filterwarnings(f'ignore::{DriverSimWarning.__module__}.'
                                        f'{DriverSimWarning.__name__}')


class ExactCurve180:
    """The 180-degree curve of Figure 2.4 with exact clothoid transitions.

    Written independently of ``core.road``: positions are complex numbers, the
    transitions are evaluated with ``scipy.special.fresnel``. Along the spine: inward
    straight along +x from the origin, transition (psi = d a sigma^2, 15 deg), arc of
    radius R (150 deg), transition, outward straight.
    """

    def __init__(self, radius: float, direction: int = 1, straight_in: float = 100.0,
                 transition_deg: float = 15.0) -> None:
        self.R, self.d, self.s_in = radius, direction, straight_in
        trans = np.deg2rad(transition_deg)
        self.l_t = 2.0 * radius * trans                 # curvature rises 0 -> 1/R over l_t
        self.a = 1.0 / (2.0 * radius * self.l_t)
        self.l_c = radius * (np.pi - 2.0 * trans)
        self.psi1 = direction * trans
        p1 = self.s_in + self._clothoid(self.l_t)
        self.centre = p1 + direction * radius * np.exp(1j * (self.psi1 + np.pi / 2))
        self.psi2 = self.psi1 + direction * (np.pi - 2.0 * trans)
        p2 = self.centre - direction * radius * np.exp(1j * (self.psi2 + np.pi / 2))
        self.psi3 = direction * np.pi
        self.p3 = p2 + np.exp(1j * self.psi3) * np.conj(self._clothoid(self.l_t))
        self.s = np.cumsum([0.0, straight_in, self.l_t, self.l_c, self.l_t])

    def _clothoid(self, w: float) -> complex:
        """int_0^w exp(i d a u^2) du."""
        scale = np.sqrt(np.pi / (2.0 * self.a))
        sf, cf = special.fresnel(w / scale)
        return complex(scale * (cf + 1j * self.d * sf))

    def point(self, s: float) -> tuple[complex, float]:
        """Spine position and heading at distance s."""
        _, s1, s2, s3, s4 = self.s
        if s <= s1:
            return complex(s, 0.0), 0.0
        if s <= s2:
            sig = s - s1
            return self.s_in + self._clothoid(sig), self.d * self.a * sig ** 2
        if s <= s3:
            psi = self.psi1 + self.d * (s - s2) / self.R
            return self.centre - self.d * self.R * np.exp(1j * (psi + np.pi / 2)), psi
        if s <= s4:
            w = s4 - s     # the outward transition is the inward one run backwards
            return (self.p3 - np.exp(1j * self.psi3) * np.conj(self._clothoid(w)),
                    self.psi3 - self.d * self.a * w ** 2)
        return self.p3 + (s - s4) * np.exp(1j * self.psi3), self.psi3

    def lateral_error(self, q: complex) -> tuple[float, float]:
        """Appendix C: (e_y, S) of point q, positive to the left.

        Straight: the lateral offset. Constant curvature: radius minus the distance from
        the arc centre. Transition: iterate for the point P whose perpendicular passes
        through q (Figure C.1). The nearest valid candidate wins.
        """
        _, s1, s2, s3, s4 = self.s
        cands = []
        if 0.0 <= q.real <= s1:
            cands.append((abs(q.imag), q.imag, q.real))
        local = (q - self.p3) * np.exp(-1j * self.psi3)
        if local.real >= 0.0:
            cands.append((abs(local.imag), local.imag, s4 + local.real))
        psi = np.angle(np.exp(1j * (np.angle(q - self.centre) + self.d * np.pi / 2)))
        turned = self.d * (np.unwrap([self.psi1, psi])[1] - self.psi1)
        if 0.0 <= turned <= self.l_c / self.R:
            e = self.d * (self.R - abs(q - self.centre))
            cands.append((abs(e), e, s2 + self.R * turned))
        for lo, hi in ((s1, s2), (s3, s4)):
            def along(s: float) -> float:
                p, h = self.point(s)
                return float(((q - p) * np.exp(-1j * h)).real)
            if along(lo) * along(hi) < 0.0:
                s = optimize.brentq(along, lo, hi, xtol=1e-13)
                p, h = self.point(s)
                e = float(((q - p) * np.exp(-1j * h)).imag)
                cands.append((abs(e), e, s))
        _, e, s = min(cands)
        return e, s


@pytest.mark.parametrize(('radius', 'direction', 'spacing', 'tol'), [
    (66.0, 1, 0.5, 1e-3), (66.0, -1, 0.5, 1e-3), (66.0, 1, 0.1, 5e-5), (262.0, -1, 0.5, 4e-4)])
def test_exact_lateral_error_matches_an_independent_appendix_c(radius, direction, spacing,
                                                               tol):
    """App. C on exact clothoids vs the projection on `curve_180`'s arc-spline road.

    The road represents each clothoid by arcs of `spacing` metres, which moves the curve
    by O(spacing^2 / R): achieved 6.1e-4 m (R = 66 m, 0.5 m), 2.5e-5 m (0.1 m: the
    expected 25x smaller), 1.6e-4 m (R = 262 m). The independent implementation itself
    recovers the offsets it was built with to 1e-12 m.
    """
    exact = ExactCurve180(radius, direction)
    road = curve_180(radius, 3.0, direction=direction, node_spacing_m=spacing)
    assert_allclose(road.s_m[-2], exact.s[-1], rtol=1e-12)
    rng = np.random.default_rng(0)
    for s in rng.uniform(0.0, exact.s[-1] + 80.0, 300):
        p, h = exact.point(s)
        e_true = rng.uniform(-3.0, 3.0)
        q = p + e_true * np.exp(1j * (h + np.pi / 2))
        e_c, s_c = exact.lateral_error(q)
        assert_allclose([e_c, s_c], [e_true, s], rtol=0, atol=1e-9)
        yaw = h + rng.uniform(-0.2, 0.2)
        got = exact_lateral_error(road, q.real, q.imag, yaw)
        assert abs(got.lateral_error_m - e_c) < tol
        assert abs(got.s_m - s_c) < tol
        assert_allclose(got.heading_error_rad, yaw - h, atol=10 * tol / radius + 1e-12)


def test_exact_lateral_error_wraps_heading_error_and_uses_the_hint():
    road = Road([0.0, 100.0, 100.0 + 5.0 * np.pi, 200.0 + 5.0 * np.pi],
                [0.0, 0.0, np.pi, np.pi], 3.0)
    got = exact_lateral_error(road, 50.0, 5.5, 2 * np.pi + 0.1, s_hint_m=50.0)
    assert_allclose([got.s_m, got.lateral_error_m, got.heading_error_rad], [50.0, 5.5, 0.1],
                    atol=1e-12)
    got = exact_lateral_error(road, 50.0, 5.5, 0.1)        # nearest: the way back
    assert_allclose([got.lateral_error_m, got.heading_error_rad], [4.5, 0.1 - np.pi],
                    atol=1e-12)


class _FlippedSignLateralError(IntrinsicLateralError):
    """App. D with the curvature term of eq. D.9's denominator taking the wrong sign."""

    def _rates(self, s: float, e: float, psi: float, speed: float) -> tuple[float, float]:
        rel = psi - float(self.road.heading_at(s))
        denom = 1.0 + float(self.road.curvature_at(s)) * e
        return speed * np.cos(rel) / denom, speed * np.sin(rel)


def _drive_500hz(road: Road, duration_s: float, noise_deg: float, seed: int,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """App. D vs exact foot along a closed-loop run replayed at 500 Hz.

    The run is `simulate_closed_loop` (G_I {0.05, 5}, 20 m/s, 25 substeps); its 20 Hz
    wheel angles are replayed through the same 500 Hz integrator to get every substep.
    Returns |e_D - e_exact|, |S_D - S_exact| and the flipped-sign |e| error per substep.
    """
    U, h = 20.0, 0.002
    params = VirtualDriverParams(driver=DriverParams('G_I', q_y=0.05, q_theta=5.0),
                                 noise=NoiseParams(rms_rad=np.deg2rad(noise_deg)))
    run = simulate_closed_loop(road, params, speed_mps=U, duration_s=duration_s,
                               rng=np.random.default_rng(seed), substeps=25)
    plant = VehicleIntegrator(step_s=h, speed_mps=U)
    state = initial_state(speed_mps=U)
    good = IntrinsicLateralError.from_pose(road, 0.0, 0.0)
    bad = _FlippedSignLateralError.from_pose(road, 0.0, 0.0)
    good.update(0.0, 0.0, U, 0.0)
    bad.update(0.0, 0.0, U, 0.0)
    n = run.time_s.size * 25
    e_err, s_err, bad_err = np.empty(n), np.empty(n), np.empty(n)
    hint = 0.0
    for k, delta in enumerate(run.steer_wheel_angle_rad):
        # the replay is the simulation itself at the common instants
        assert_allclose(state[:5], [run.x_m[k], run.y_m[k], run.yaw_rad[k],
                                    run.lateral_velocity_mps[k], run.yaw_rate_radps[k]],
                        rtol=0, atol=1e-12)
        for j in range(25):
            state = plant.step(state, delta)
            a = good.update(state[3], state[2], U, h)
            b = bad.update(state[3], state[2], U, h)
            exact = project_point(road, state[0], state[1], s_hint_m=hint)
            hint = float(exact.s_m)
            i = 25 * k + j
            e_err[i] = abs(a.lateral_error_m - float(exact.lateral_error_m))
            s_err[i] = abs(a.s_m - hint)
            bad_err[i] = abs(b.lateral_error_m - float(exact.lateral_error_m))
    assert np.sqrt(np.mean(run.lateral_error_m ** 2)) > 0.2   # the vehicle does wander
    return e_err, s_err, bad_err


@pytest.mark.parametrize('seed', [0, 1])
def test_intrinsic_lateral_error_tracks_the_exact_projection_on_random_roads(seed):
    """App. D (eqs. D.5-D.11) at 500 Hz on a random road (Table 4.1 road, 10 deg M noise).

    Achieved over 20 s (seeds 0, 1): |e_D - e_exact| <= 2.8e-4 m, |S_D - S_exact| <=
    6.7e-4 m (the curvature steps every 4 m cost Heun's method its second order);
    asserted 1e-3 m and 3e-3 m. The wrong curvature sign drifts by 0.78 m and 1.28 m.
    """
    road = random_road(700.0, RandomRoadParams(cutoff_cycles_per_m=0.05),
                       rng=np.random.default_rng(100 + seed))
    e_err, s_err, bad_err = _drive_500hz(road, 20.0, 10.0, seed)
    assert e_err.max() < 1e-3
    assert s_err.max() < 3e-3
    assert bad_err.max() > 0.3
    assert bad_err.max() > 100.0 * e_err.max()


@pytest.mark.parametrize('direction', [1, -1])
def test_intrinsic_lateral_error_tracks_the_exact_projection_on_180_degree_curves(direction):
    """App. D through a 66 m 180-degree curve (section 2.1.7), noise-free G_I corner cutting.

    Achieved: |e_D - e_exact| <= 4.5e-6 m, |S_D - S_exact| <= 1.5e-5 m; asserted 5e-5 m and
    1e-4 m. Flipping the sign of the curvature term of the denominator (D.9) gives errors
    of tens of metres: the sign matters.
    """
    road = curve_180(66.0, 3.0, direction=direction, straight_in_m=50.0, straight_out_m=200.0)
    e_err, s_err, bad_err = _drive_500hz(road, 17.0, 0.0, 0)
    assert e_err.max() < 5e-5
    assert s_err.max() < 1e-4
    assert bad_err.max() > 1.0
    assert bad_err.max() > 1e4 * e_err.max()


def test_intrinsic_lateral_error_on_a_concentric_circle_is_closed_form():
    """Eq. D.9 on a left arc: driving at constant e_0 inside it, dS/dt = V R / (R - e_0)."""
    radius, e0, V, h = 80.0, 1.5, 15.0, 0.002
    road = Road(np.linspace(0.0, 2.0 * np.pi * radius, 50), np.linspace(0.0, 2 * np.pi, 50),
                3.0)
    est = IntrinsicLateralError(road, 0.0, e0)
    omega = V / (radius - e0)
    est.update(0.0, 0.0, V, 0.0)
    for k in range(1, 1001):
        got = est.update(0.0, omega * k * h, V, h)
    t = 1000 * h
    assert_allclose(got.lateral_error_m, e0, atol=1e-9)
    assert_allclose(got.s_m, V * t * radius / (radius - e0), rtol=1e-9)
    assert_allclose(got.heading_error_rad, 0.0, atol=1e-9)


def test_intrinsic_lateral_error_uses_velocity_direction_with_sideslip():
    """Eqs. D.6, D.8: V = sqrt(U^2 + v^2), psi = theta + atan(v / U); exact on a straight."""
    road = Road([0.0, 1000.0], [0.0, 0.0], 3.0)
    est = IntrinsicLateralError.from_pose(road, 0.0, 0.0)
    U, v, yaw = 20.0, 0.5, -0.01
    est.update(v, yaw, U, 0.0)
    for _ in range(500):
        got = est.update(v, yaw, U, 0.002)
    psi, V = yaw + np.arctan2(v, U), np.hypot(U, v)
    assert_allclose(got.lateral_error_m, V * np.sin(psi) * 1.0, rtol=1e-12)
    assert_allclose(got.s_m, V * np.cos(psi) * 1.0, rtol=1e-12)
    assert_allclose(got.heading_error_rad, yaw, rtol=0, atol=1e-15)


def test_intrinsic_lateral_error_zero_step_only_reevaluates_and_rejects_nan():
    road = Road([0.0, 100.0], [0.0, 0.0], 3.0, y0_m=1.0)
    est = IntrinsicLateralError.from_pose(road, 10.0, 0.25)
    assert_allclose([est.s_m, est.lateral_error_m], [10.0, -0.75], atol=1e-12)
    got = est.update(0.3, 0.2, 20.0, 0.0)
    assert (got.s_m, got.lateral_error_m) == (est.s_m, est.lateral_error_m)
    assert_allclose(got.heading_error_rad, 0.2, rtol=1e-15)
    with pytest.raises(ConfigError, match=r'initial \(s_m, lateral_error_m\) must be finite'):
        IntrinsicLateralError(road, np.nan, 0.0)


@pytest.mark.parametrize('width', [2.4, 3.0, 4.2])
def test_lane_departure_is_strictly_beyond_half_the_spare_width(width):
    """Section 2.1.6: buzzers when |e| > (W - W_v) / 2, W_v = 2 m."""
    margin = (width - 2.0) / 2.0
    assert_allclose(lane_margin_m(width, 2.0), margin, rtol=1e-15)
    e = np.array([0.0, margin - 1e-9, margin, margin + 1e-9, -(margin - 1e-9),
                  -(margin + 1e-9)])
    assert lane_departure(e, width, 2.0).tolist() == [False, False, False, True, False, True]


def test_lane_departure_broadcasts_widths():
    e = np.array([0.3, 0.3, -0.9])
    w = np.array([2.4, 3.2, 3.6])
    assert lane_departure(e, w, 2.0).tolist() == [True, False, True]


def test_a_trajectory_beside_a_road_passing_near_itself_keeps_to_its_own_leg():
    """A hairpin (legs 8 m apart) driven 5 m off the return leg, towards the outward one:
    each foot stays within the window of the last (the outward leg is nearer but far along
    the road), exactly as project_point point by point; points 0.5 m apart so that a block of
    them spans both legs."""
    s_nodes = np.linspace(0.0, 300.0 + 4.0 * np.pi, 601)
    heading = np.interp(s_nodes, [0.0, 150.0, 150.0 + 4.0 * np.pi], [0.0, 0.0, np.pi])
    road = Road(s_nodes, heading, np.full(s_nodes.size, 3.2))
    s = np.arange(200.0, 290.0, 0.5)
    x, y = road.position_at(s)
    y = y - 5.0                              # the return leg runs at y = 8, outward y = 0
    proj = project_trajectory(road, x, y, s_start_m=200.0)
    hint = 200.0
    for k in range(s.size):
        one = project_point(road, float(x[k]), float(y[k]), s_hint_m=hint)
        hint = float(one.s_m)
        assert proj.s_m[k] == one.s_m and proj.lateral_error_m[k] == one.lateral_error_m
    assert_allclose(proj.s_m, s, atol=1e-9)
    assert_allclose(proj.lateral_error_m, 5.0, atol=1e-9)
    assert project_point(road, float(x[-1]), float(y[-1])).lateral_error_m == \
        pytest.approx(3.0, abs=0.05)         # a global search takes the outward leg


def test_trajectory_errors_are_the_pointwise_exact_errors_along_a_run():
    """One call for a whole run = exact_lateral_error at each pose, hint by hint."""
    road = curve_180(94.0, 3.2)
    s = np.linspace(5.0, road.s_m[-1] - 5.0, 200)
    x, y = road.position_at(s)
    left = road.heading_at(s) + np.pi / 2
    x, y = x + 0.4 * np.cos(left) * np.sin(s / 30.0), y + 0.4 * np.sin(left) * np.sin(s / 30.0)
    yaw = road.heading_at(s) + 0.05 * np.cos(s / 17.0)
    err = exact_trajectory_errors(road, x, y, yaw, s_start_m=float(road.s_m[0]))
    hint = float(road.s_m[0])
    for k in range(s.size):
        one = exact_lateral_error(road, float(x[k]), float(y[k]), float(yaw[k]), s_hint_m=hint)
        hint = one.s_m
        assert err.s_m[k] == one.s_m and err.lateral_error_m[k] == one.lateral_error_m
        assert err.heading_error_rad[k] == pytest.approx(one.heading_error_rad, abs=1e-15)
    assert_allclose(err.lateral_error_m, 0.4 * np.sin(s / 30.0), atol=1e-6)
    assert_allclose(err.heading_error_rad, 0.05 * np.cos(s / 17.0), atol=1e-12)
    assert_allclose(err.lane_width_m, 3.2)
