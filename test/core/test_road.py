# SPDX-License-Identifier: Apache-2.0
"""Tests of the arc-spline road (sections 2.1.5, 4.2.2) and its exact projection (App. C)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.road import Road, project_point, project_trajectory
from driver_sim.core.road_generators import curve_180
from driver_sim.errors import RoadError

R = 50.0


def _circle_road(radius: float = R, turn_rad: float = 1.5 * np.pi, n: int = 7,
                 direction: int = 1) -> Road:
    """Constant curvature ``direction / radius`` from the origin heading +x, n nodes."""
    s = np.linspace(0.0, radius * turn_rad, n)
    return Road(s, direction * s / radius, 3.0)


def _circle_point(radius: float, phi: float, direction: int = 1) -> tuple[float, float]:
    """Spine point after turning by phi on a circle centred at (0, direction R)."""
    return radius * np.sin(phi), direction * radius * (1.0 - np.cos(phi))


def test_positions_on_a_constant_curvature_road_lie_on_the_circle():
    """Arc spline: heading linear in S, so the spine is exactly a circle of radius R."""
    for direction in (1, -1):
        road = _circle_road(direction=direction)
        s = np.linspace(0.0, road.length_m, 1001)
        x, y = road.position_at(s)
        ex, ey = _circle_point(R, s / R, direction)
        assert_allclose(x, ex, rtol=0, atol=1e-9)
        assert_allclose(y, ey, rtol=0, atol=1e-9)
        assert_allclose(np.hypot(x, y - direction * R), R, rtol=1e-12)
        assert_allclose(road.curvature_at(s[:-1]), direction / R, rtol=1e-12)
        assert_allclose(road.heading_at(s), direction * s / R, rtol=1e-12, atol=1e-15)


def test_position_is_continuous_at_nodes():
    rng = np.random.default_rng(0)
    s = np.concatenate(([0.0], np.cumsum(rng.uniform(1.0, 10.0, 40))))
    road = Road(s, np.cumsum(rng.normal(0.0, 0.2, s.size)), 3.0)
    inner = road.s_m[1:-1]
    for eps in (1e-7, -1e-7):
        x0, y0 = road.position_at(inner)
        x1, y1 = road.position_at(inner + eps)
        # |d position / dS| = 1: a jump would show as a distance far from |eps|
        assert_allclose(np.hypot(x1 - x0, y1 - y0), abs(eps), rtol=1e-5)
    # node coordinates are the positions at the node distances
    xn, yn = road.position_at(road.s_m)
    assert_allclose(xn, road.x_m, atol=1e-12)
    assert_allclose(yn, road.y_m, atol=1e-12)
    assert_allclose(road.heading_at(inner + 1e-9), road.heading_at(inner - 1e-9), atol=1e-9)


def test_lookups_of_heading_curvature_and_width():
    road = Road([0.0, 10.0, 30.0, 40.0], [0.0, 0.5, 0.5, -0.5], [3.0, 2.5, 4.0, 9.9])
    assert_allclose(road.heading_at([0.0, 5.0, 10.0, 20.0, 35.0, 40.0]),
                    [0.0, 0.25, 0.5, 0.5, 0.0, -0.5], atol=1e-15)
    assert_allclose(road.curvature_at([5.0, 20.0, 35.0]), [0.05, 0.0, -0.1], rtol=1e-14)
    # the width of segment i applies on [S_i, S_i+1): widths change in steps
    assert_allclose(road.width_at([0.0, 9.999, 10.0, 29.0, 30.0, 39.0]),
                    [3.0, 3.0, 2.5, 2.5, 4.0, 4.0])
    assert road.length_m == 40.0
    assert_allclose(road.curvature_1pm, [0.05, 0.0, -0.1], rtol=1e-14)


def test_road_continues_straight_beyond_its_ends():
    road = _circle_road(turn_rad=0.5 * np.pi)
    x_end, y_end = road.position_at(road.s_m[-1])
    psi_end = road.heading_rad[-1]
    d = np.array([1.0, 25.0, 100.0])
    x, y = road.position_at(road.s_m[-1] + d)
    assert_allclose(x, x_end + d * np.cos(psi_end), atol=1e-12)
    assert_allclose(y, y_end + d * np.sin(psi_end), atol=1e-12)
    x, y = road.position_at(-d)
    assert_allclose(x, -d, atol=1e-12)
    assert_allclose(y, 0.0, atol=1e-12)
    assert_allclose(road.heading_at([-5.0, road.s_m[-1] + 5.0]), [0.0, psi_end], atol=1e-15)
    assert_allclose(road.curvature_at([-5.0, road.s_m[-1] + 5.0]), 0.0)


@pytest.mark.parametrize(('kwargs', 'match'), [
    ({'s_m': [0.0, 1.0, np.nan], 'heading_rad': [0.0, 0.0, 0.0]},
     r'road s_m has a non-finite value nan at node 2'),
    ({'s_m': [0.0, 1.0, 2.0], 'heading_rad': [0.0, np.nan, 0.0]},
     r'road heading_rad has a non-finite value nan at node 1'),
    ({'s_m': [0.0, 1.0, 2.0], 'heading_rad': [0.0, 0.0, 0.0], 'width_m': [3.0, np.inf, 3.0]},
     r'road width_m has a non-finite value inf at node 1'),
    ({'s_m': [0.0, 2.0, 2.0], 'heading_rad': [0.0, 0.0, 0.0]},
     r'must increase strictly, but node 2 has s=2\.0 after s=2\.0'),
    ({'s_m': [0.0, 2.0, 1.0], 'heading_rad': [0.0, 0.0, 0.0]},
     r'node 2 has s=1\.0 after s=2\.0'),
    ({'s_m': [0.0, 1.0, 2.0], 'heading_rad': [0.0, 0.0, 0.0], 'width_m': [3.0, 3.0, 0.0]},
     r'road width_m must be > 0, got 0\.0 at node 2'),
    ({'s_m': [0.0, 1.0, 2.0], 'heading_rad': [0.0, 0.0, 0.0], 'width_m': -1.0},
     r'road width_m must be > 0, got -1\.0 at node 0'),
    ({'s_m': [0.0], 'heading_rad': [0.0]}, r'at least 2 nodes, got 1'),
    ({'s_m': [0.0, 1.0, 2.0], 'heading_rad': [0.0, 0.0]}, r'heading_rad has 2 values for 3'),
    ({'s_m': [0.0, 1.0], 'heading_rad': [0.0, 0.0], 'x0_m': np.nan}, r'origin must be finite'),
])
def test_malformed_roads_raise_road_error_naming_field_and_node(kwargs, match):
    kwargs.setdefault('width_m', 3.0)
    with pytest.raises(RoadError, match=match):
        Road(**kwargs)


def test_road_arrays_are_read_only():
    road = _circle_road()
    with pytest.raises(ValueError, match='read-only'):
        road.heading_rad[0] = 1.0


def test_from_xy_recovers_a_circle_exactly():
    """Points on an arc: the three-point circles are the arc, so S and psi are exact."""
    phi = np.linspace(0.0, 1.2 * np.pi, 60)
    x, y = _circle_point(R, phi, direction=-1)
    road = Road.from_xy(x, y, 3.0)
    assert_allclose(road.s_m, R * phi, rtol=1e-12, atol=1e-10)
    assert_allclose(road.heading_rad, -phi, atol=1e-12)
    assert_allclose(road.curvature_1pm, -1.0 / R, rtol=1e-9)
    assert_allclose(road.x_m, x, atol=1e-9)
    assert_allclose(road.y_m, y, atol=1e-9)


def test_from_xy_round_trips_a_straight():
    x = np.array([0.0, 1.0, 3.0, 7.0, 8.5])
    road = Road.from_xy(3.0 + x * np.cos(0.7), -1.0 + x * np.sin(0.7), 3.5)
    assert_allclose(road.s_m, x, atol=1e-12)
    assert_allclose(road.heading_rad, 0.7, atol=1e-12)
    assert (road.x0_m, road.y0_m) == (3.0, -1.0)


def test_from_xy_round_trips_a_180_degree_curve():
    """Round trip of the nodes of `curve_180` (Figure 2.4; clothoids as 0.5 m arcs).

    The three-point circles are exact on the arcs and off by L dkappa/4 where the curvature
    steps between nodes (the transitions), so the error is systematic there. Achieved for
    R = 66 m: S to 1.2e-8 m, psi to 2.7e-5 rad, nodes within 1.8e-3 m of the given points;
    asserted with about 3x margin.
    """
    road = curve_180(66.0, 3.0)
    back = Road.from_xy(road.x_m, road.y_m, 3.0)
    assert_allclose(back.s_m, road.s_m, rtol=0, atol=5e-8)
    assert_allclose(back.heading_rad, road.heading_rad, rtol=0, atol=1e-4)
    assert np.max(np.hypot(back.x_m - road.x_m, back.y_m - road.y_m)) < 5e-3


def test_from_xy_rejects_bad_points():
    with pytest.raises(RoadError, match='needs >= 3 matching'):
        Road.from_xy([0.0, 1.0], [0.0, 0.0], 3.0)
    with pytest.raises(RoadError, match='NaN or inf'):
        Road.from_xy([0.0, 1.0, np.nan], [0.0, 0.0, 0.0], 3.0)
    with pytest.raises(RoadError, match='point 2 repeats its predecessor'):
        Road.from_xy([0.0, 1.0, 1.0, 2.0], [0.0, 0.0, 0.0, 0.0], 3.0)


@pytest.mark.parametrize('direction', [1, -1])
def test_project_point_is_exact_on_a_circle(direction):
    """App. C, constant-curvature part: e_y = R - distance from the centre (left bend)."""
    road = _circle_road(direction=direction)
    rng = np.random.default_rng(1)
    for _ in range(50):
        phi = rng.uniform(0.05, 1.45 * np.pi)
        dist = rng.uniform(R - 10.0, R + 10.0)
        cy = direction * R
        qx, qy = dist * np.sin(phi), cy - direction * dist * np.cos(phi)
        p = project_point(road, qx, qy)
        assert_allclose(p.s_m, R * phi, rtol=1e-10)
        assert_allclose(p.lateral_error_m, direction * (R - dist), atol=1e-9)
        assert_allclose(p.road_heading_rad, direction * phi, atol=1e-11)


def test_project_point_on_a_straight_is_signed_positive_left():
    road = Road([0.0, 100.0], [0.6, 0.6], 3.0, x0_m=1.0, y0_m=2.0)
    c, s = np.cos(0.6), np.sin(0.6)
    for along, left in ((10.0, 1.5), (50.0, -2.25), (99.0, 0.0)):
        p = project_point(road, 1.0 + along * c - left * s, 2.0 + along * s + left * c)
        assert_allclose(p.s_m, along, rtol=1e-12)
        assert_allclose(p.lateral_error_m, left, atol=1e-12)


def _hairpin() -> Road:
    """Out along +x, a 5 m radius left U-turn at S = 100, back along -x 10 m to the left."""
    return Road([0.0, 100.0, 100.0 + 5.0 * np.pi, 200.0 + 5.0 * np.pi],
                [0.0, 0.0, np.pi, np.pi], 3.0)


def test_s_hint_keeps_the_projection_on_the_part_of_the_road_being_driven():
    """A road passing near itself: the nearest spine point is the other carriageway."""
    road = _hairpin()
    p = project_point(road, 50.0, 5.5)           # 4.5 m from the way back
    assert_allclose(p.s_m, 100.0 + 5.0 * np.pi + 50.0, rtol=1e-12)
    assert_allclose(p.lateral_error_m, 4.5, atol=1e-12)
    p = project_point(road, 50.0, 5.5, s_hint_m=48.0)
    assert_allclose(p.s_m, 50.0, rtol=1e-12)
    assert_allclose(p.lateral_error_m, 5.5, atol=1e-12)


def test_project_trajectory_follows_the_road_through_a_hairpin():
    road = _hairpin()
    s_true = np.linspace(1.0, road.length_m - 1.0, 400)
    x, y = road.position_at(s_true)
    psi = road.heading_at(s_true)
    offset = 4.0 * np.sin(s_true / 7.0)            # up to 4 m left and right of the spine
    x, y = x - offset * np.sin(psi), y + offset * np.cos(psi)
    proj = project_trajectory(road, x, y, s_start_m=0.0)
    # inside the 5 m U-turn an offset beyond the centre is not possible; skip it
    ok = (s_true < 100.0) | (s_true > 100.0 + 5.0 * np.pi)
    assert_allclose(proj.s_m[ok], s_true[ok], atol=1e-9)
    assert_allclose(proj.lateral_error_m[ok], offset[ok], atol=1e-9)
    assert_allclose(proj.road_heading_rad, road.heading_at(proj.s_m), rtol=1e-15)


def test_with_metadata_keeps_geometry_and_adds_items():
    road = _circle_road().with_metadata(seed=3)
    assert road.metadata == {'seed': 3}
    assert_allclose(road.x_m, _circle_road().x_m, rtol=0)
