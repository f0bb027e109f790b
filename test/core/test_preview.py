# SPDX-License-Identifier: Apache-2.0
"""Tests of the preview-offset algorithm of Odhams (2006) section 3.4.2, eqs. 3.28-3.33."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.preview import lateral_axis_crossing, preview_offsets
from driver_sim.core.road import Road
from driver_sim.errors import ConfigError

U, T, NP = 20.0, 0.05, 80
UT = U * T


def _preview(road, x, y, yaw, **kw):
    kw.setdefault('preview_points', NP)
    return preview_offsets(road, x, y, yaw, speed_mps=U, sample_period_s=T, **kw)


def test_straight_road_offsets_are_road_minus_vehicle_lateral_position():
    """Eqs. 3.28-3.33 with yaw 0: every chord angle is 0, y_pi = y_road - y_vehicle."""
    road = Road([0.0, 500.0], [0.0, 0.0], 3.0, x0_m=-10.0, y0_m=1.3)
    pv = _preview(road, 40.0, -0.4, 0.0)
    assert pv.offsets_m.shape == (NP + 1,)
    assert_allclose(pv.offsets_m, 1.7, rtol=1e-14)
    assert_allclose(pv.s_p0_m, 50.0, rtol=1e-14)
    assert_allclose(pv.points_x_m, UT * np.arange(NP + 1), atol=1e-12)
    assert_allclose(pv.points_y_m, 1.7, rtol=1e-14)


@pytest.mark.parametrize('direction', [1, -1])
def test_constant_radius_arc_gives_the_closed_form_of_eq_3_33(direction):
    """On a circle, chord i turns psi_i = (i - 1/2) U T / R, so eq. 3.33 sums to
    y_pn = sum_i U T psi_i = (U T)^2 n^2 / (2 R)."""
    radius = 150.0
    s = np.linspace(0.0, 0.8 * np.pi * radius, 9)
    road = Road(s, direction * s / radius, 3.0)
    s_v = 30.0
    x, y = road.position_at(s_v)
    pv = _preview(road, float(x), float(y), float(road.heading_at(s_v)))
    n = np.arange(NP + 1)
    assert_allclose(pv.s_p0_m, s_v, rtol=1e-12)
    assert_allclose(pv.offsets_m, direction * UT ** 2 * n ** 2 / (2.0 * radius),
                    rtol=1e-9, atol=1e-12)
    # the previewed points themselves are exactly on the circle, U T apart along it
    phi = n * UT / radius
    assert_allclose(pv.points_x_m, radius * np.sin(phi), atol=1e-9)
    assert_allclose(pv.points_y_m, direction * radius * (1.0 - np.cos(phi)), atol=1e-9)


def test_previewed_point_zero_is_on_the_vehicle_lateral_axis():
    """Eq. 3.29: S_p0 is where the road crosses x = 0 of the vehicle frame (solved exactly)."""
    radius = 60.0
    s = np.linspace(0.0, np.pi * radius, 30)
    road = Road(s, s / radius, 3.0)
    for s_v, e, yaw_err in ((20.0, 1.0, 0.2), (90.0, -2.0, -0.3), (150.0, 0.5, 0.0)):
        x, y = road.position_at(s_v)
        psi = float(road.heading_at(s_v))
        xv, yv = float(x) - e * np.sin(psi), float(y) + e * np.cos(psi)
        pv = _preview(road, xv, yv, psi + yaw_err)
        assert abs(pv.points_x_m[0]) < 1e-9
        assert_allclose(pv.points_y_m[0], pv.offsets_m[0], rtol=1e-15)


def _ninety_degree_bend() -> Road:
    return Road([0.0, 100.0, 100.0 + 10.0 * np.pi, 400.0], [0.0, 0.0, np.pi / 2, np.pi / 2],
                3.0)


def test_ninety_degree_bend_gives_finite_offsets_growing_at_u_t_pi_over_2():
    """Figure 3.24: points spaced along the track, not the optical lever, stay finite.

    Beyond the bend every chord is at pi/2 to the vehicle, so eq. 3.33 adds U T pi/2 per
    point; the offsets are bounded by n U T pi/2.
    """
    road = _ninety_degree_bend()
    pv = _preview(road, 80.0, 0.0, 0.0)
    assert np.all(np.isfinite(pv.offsets_m))
    after = pv.s_p0_m + UT * np.arange(NP + 1) > 100.0 + 10.0 * np.pi + UT
    assert after.sum() > 20
    incr = np.diff(pv.offsets_m)[after[1:]]
    assert_allclose(incr, UT * np.pi / 2, rtol=1e-12)
    assert np.all(np.diff(pv.offsets_m) >= -1e-15)
    assert pv.offsets_m.max() <= NP * UT * np.pi / 2


def _hairpin(radius: float = 5.0) -> Road:
    """Out along +x, U-turn of `radius` at S = 50, back along -x."""
    return Road([0.0, 50.0, 50.0 + np.pi * radius, 250.0], [0.0, 0.0, np.pi, np.pi], 3.0)


@pytest.mark.parametrize('radius', [5.0, 10.0])
def test_hairpin_offsets_are_finite_bounded_and_continuous_in_yaw(radius):
    """A 180-degree hairpin: chords beyond it point backwards (psi = pi, eq. 3.32).

    The unwrapped chord angles keep eq. 3.33 continuous: a yaw change of 1e-12 rad must
    not flip the sign of atan2 on the way back (it moved y_p80 from +186 m to -84 m
    before the fix).
    """
    road = _hairpin(radius)
    ref = _preview(road, 45.0, 0.0, 0.0)
    assert np.all(np.isfinite(ref.offsets_m))
    assert np.max(np.abs(ref.offsets_m)) <= NP * UT * np.pi
    incr = np.diff(ref.offsets_m)
    assert_allclose(incr[-10:], UT * np.pi, rtol=1e-12)
    for dyaw in (1e-12, -1e-12, 1e-6, -1e-6):
        pv = _preview(road, 45.0, 0.0, dyaw)
        assert_allclose(pv.offsets_m, ref.offsets_m, rtol=0, atol=1e-4)


def _meander() -> Road:
    """+x at y = 0 (S 0..100), left U-turn (r 4) to -x at y = 8 (40 m), right U-turn (r 1)
    to +x at y = 10: the first and last legs run the same way 10 m apart."""
    s = np.cumsum([0.0, 100.0, 4.0 * np.pi, 40.0, np.pi, 200.0])
    return Road(s, [0.0, 0.0, np.pi, np.pi, 0.0, 0.0], 3.0)


def test_s_hint_selects_the_crossing_on_the_leg_being_driven():
    """A vehicle 6 m left of the first leg, nearer the other legs of a meander.

    Its lateral axis (x = 70) crosses the first leg at S = 70 and the third at
    S = 165.7 (the oncoming second leg is never taken: the crossing must run forward).
    Without a hint the nearest spine point (second leg) puts the search window on the
    third leg; the hint keeps it on the first.
    """
    road = _meander()
    third = 100.0 + 4.0 * np.pi + 40.0 + np.pi + 10.0
    assert_allclose(lateral_axis_crossing(road, 70.0, 6.0, 0.0, s_hint_m=69.0), 70.0,
                    rtol=1e-12)
    assert_allclose(lateral_axis_crossing(road, 70.0, 6.0, 0.0), third, rtol=1e-12)
    pv = _preview(road, 70.0, 6.0, 0.0, s_hint_m=69.0)
    assert_allclose(pv.offsets_m[0], -6.0, rtol=1e-12)
    pv = _preview(road, 70.0, 6.0, 0.0)
    assert_allclose(pv.offsets_m[0], 4.0, rtol=1e-12)


def test_oncoming_leg_of_a_hairpin_is_not_a_crossing():
    """Nearer the way back of a hairpin, the vehicle still previews its own leg."""
    road = _hairpin(5.0)
    assert_allclose(lateral_axis_crossing(road, 30.0, 6.0, 0.0), 30.0, rtol=1e-12)


def test_no_crossing_falls_back_to_the_perpendicular_foot():
    """A vehicle across the road: its lateral axis is parallel to the spine."""
    road = Road([0.0, 500.0], [0.0, 0.0], 3.0)
    assert_allclose(lateral_axis_crossing(road, 120.0, 2.0, np.pi / 2), 120.0, rtol=1e-12)


def test_small_angle_offsets_match_the_lqr_track_model():
    """Eq. 3.16 rotation: y_pi ~= y_ri - y - i U T theta for a gently curving road.

    y_ri are the ground-frame road offsets at x = x_v + i U T (eqs. 3.6, 3.10). With road
    and vehicle angles of ~0.02 rad the small-angle terms are O(angle^2 distance): achieved
    2.4e-4 m over 80 m of preview (largest offset 0.86 m); asserted 2e-3 m.
    """
    s = np.arange(0.0, 600.0, 4.0)
    road = Road(s, 0.02 * np.sin(2 * np.pi * s / 150.0), 3.0)
    xv, yv, theta = 100.0, 0.3, 0.01
    pv = _preview(road, xv, yv, theta)
    fine = np.linspace(0.0, 590.0, 200001)
    fx, fy = road.position_at(fine)
    i = np.arange(NP + 1)
    y_r = np.interp(xv + i * UT, fx, fy)
    model = y_r - yv - i * UT * theta
    assert np.max(np.abs(model)) > 0.4
    assert_allclose(pv.offsets_m, model, rtol=0, atol=2e-3)


@pytest.mark.parametrize(('kw', 'bad'), [
    ({'speed_mps': 0.0}, '0.0'), ({'sample_period_s': -0.05}, '-0.05'),
    ({'preview_points': 0}, '0')])
def test_preview_rejects_non_positive_settings(kw, bad):
    args = {'speed_mps': U, 'sample_period_s': T, 'preview_points': NP, **kw}
    with pytest.raises(ConfigError, match=f'preview needs speed_mps > 0.*{bad}'):
        preview_offsets(_hairpin(), 0.0, 0.0, 0.0, **args)
