# SPDX-License-Identifier: Apache-2.0
"""The display's numerics without a renderer: scene, camera, speedometer, screens, tag."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from driver_sim.core.road_generators import chapter2_experiment, random_road, straight_road
from driver_sim.display.camera import PoseTracker, ViewState, eye_pose
from driver_sim.display.frame_tag import FrameTag
from driver_sim.display.params import DisplayParams
from driver_sim.display.scene import LAYERS, build_scene
from driver_sim.display.screens import SessionScreens
from driver_sim.display.speedometer import Dial
from driver_sim.display.timing import FrameTimingStats
from driver_sim.display.view import tree_rng
from driver_sim.errors import ConfigError, RoadError
from driver_sim.trial_info import TrialInfo

P = DisplayParams()


@pytest.mark.parametrize('which', ['table5_1_4km', 'chapter2_24km'])
def test_a_long_road_is_ready_to_draw_in_under_two_seconds(which):
    road = (random_road(4000.0, rng=np.random.default_rng(3)) if which == 'table5_1_4km'
            else chapter2_experiment(rng=np.random.default_rng(2006)))
    t0 = time.perf_counter()
    scene = build_scene(road, P, rng=tree_rng(7))
    visible = scene.visible(0.0, P.view_range_m)
    n = sum(scene.chunk(j).meshes['road'].n_triangles for j in visible)
    elapsed = time.perf_counter() - t0
    assert elapsed < 2.0, f'{which}: {elapsed:.2f} s'
    assert n > 0 and len(visible) < scene.n_chunks / 4
    assert scene.bounds_m[-1] >= road.s_m[-1]


def test_the_lanes_lines_and_barriers_sit_where_section_2_1_5_puts_them():
    W = 3.5
    scene = build_scene(straight_road(400.0, W), P, rng=tree_rng(0))
    chunk = scene.chunk(3)
    road_y = chunk.meshes['road'].vertices[:, 1]
    lay = scene.layout
    assert_allclose([road_y.max(), road_y.min()], [W / 2 + lay.shoulder_m,
                                                   -1.5 * W - lay.shoulder_m], atol=1e-5)
    ly = np.unique(np.round(chunk.meshes['lines'].vertices[:, 1], 3))
    half = lay.line_width_m / 2
    for centre in (W / 2, -W / 2, -1.5 * W):          # left edge, centre line, right edge
        assert np.any(np.isclose(ly, centre + half, atol=1e-3))
    barrier_y = np.abs(chunk.meshes['barrier'].vertices[:, 1])
    assert barrier_y.min() >= W / 2 + lay.shoulder_m + lay.verge_m - 0.01
    trees = scene.trees
    d = trees.y_m
    assert np.all((d > W / 2 + lay.shoulder_m + lay.verge_m)
                  | (d < -1.5 * W - lay.shoulder_m - lay.verge_m))
    assert trees.height_m.min() >= lay.tree_height_m[0]
    assert np.ptp(trees.height_m) > 5.0                  # "trees of random height"
    assert set(chunk.meshes) == set(LAYERS)


def test_the_same_road_seed_gives_the_same_trees_and_another_seed_others():
    road = straight_road(2000.0, 3.0)
    a = build_scene(road, P, rng=tree_rng(11)).trees
    b = build_scene(road, P, rng=tree_rng(11)).trees
    c = build_scene(road, P, rng=tree_rng(12)).trees
    assert_allclose(a.x_m, b.x_m)
    assert_allclose(a.height_m, b.height_m)
    assert a.x_m.size != c.x_m.size or not np.allclose(a.x_m, c.x_m)


def test_a_road_too_long_is_refused_by_name():
    road = straight_road(250_000.0, 3.0)
    with pytest.raises(RoadError, match="road 'straight' is 250000 m long"):
        build_scene(road, P, rng=tree_rng(0))


def test_only_the_chunks_within_view_are_drawn():
    scene = build_scene(straight_road(4000.0, 3.0), P, rng=tree_rng(0))
    vis = scene.visible(1000.0, 800.0, 60.0)
    assert scene.chunk(vis[0]).s0_m <= 940.0 < scene.chunk(vis[0]).s1_m
    assert scene.chunk(vis[-1]).s0_m <= 1800.0 <= scene.chunk(vis[-1]).s1_m


def test_the_eye_sits_at_the_seat_and_height_and_looks_along_the_yaw():
    p = DisplayParams(eye_height_m=1.1, seat_offset_m=-0.4, eye_forward_m=0.5)
    e = eye_pose(ViewState(0.0, 0, 0, 10.0, 5.0, math.pi / 2), p)
    assert_allclose([e.x_m, e.y_m, e.z_m, e.yaw_rad], [10.4, 5.5, 1.1, math.pi / 2])


def test_the_camera_interpolates_between_states_and_extrapolates_a_turn_past_the_newest():
    p = DisplayParams(seat_offset_m=0.0, max_extrapolation_s=0.1)
    tr = PoseTracker(p)
    assert tr.state_at(0.0) is None
    tr.add(ViewState(1.00, 1, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 20.0))
    tr.add(ViewState(1.01, 2, 0, 0.2, 0.0, 0.0, 0.0, 0.5, 20.0))
    mid, ex = tr.state_at(1.005)
    assert ex == 0.0 and mid.x_m == pytest.approx(0.1)
    ahead, ex = tr.state_at(1.05)
    assert ex == pytest.approx(0.04)
    r = 20.0 / 0.5                                       # constant turn: radius U / omega
    assert ahead.yaw_rad == pytest.approx(0.02)
    assert ahead.x_m == pytest.approx(0.2 + r * math.sin(0.02), rel=1e-9)
    assert ahead.y_m == pytest.approx(r * (1 - math.cos(0.02)), rel=1e-9)
    far, ex = tr.state_at(5.0)                           # a stalled stream: capped
    assert ex == pytest.approx(0.1)
    tr.add(ViewState(0.0, 0, 1, 0.0, 0.0, 0.0))          # another trial: forgets the old
    assert tr.previous is None


@pytest.mark.parametrize('unit', ['km/h', 'm/s'])
def test_the_dial_covers_every_speed_the_vehicle_reaches_and_inverts(unit):
    dial = Dial(unit, 65.0)
    assert dial.top >= dial.to_unit(65.0)
    for v in (0.0, 12.3, 33.3, 65.0):
        assert dial.speed_from_angle_mps(dial.needle_angle_rad(v)) == pytest.approx(v, abs=1e-9)
    assert dial.needle_angle_rad(0.0) == pytest.approx(1.25 * math.pi)
    assert dial.needle_angle_rad(1e3) == dial.needle_angle_rad(dial.top / dial.to_unit(1.0))
    with pytest.raises(ConfigError, match="one of km/h, m/s, got 'mph'"):
        Dial('mph')


def test_the_frame_tag_round_trips_a_counter():
    tag = FrameTag()
    img = np.zeros((20, 200, 3), np.uint8)
    for k, (x, y) in enumerate(tag.cells_px()):
        if tag.pattern(40_000)[k]:
            img[y:y + tag.cell_px, x:x + tag.cell_px] = 255
    assert tag.read(img) == 40_000
    assert tag.pattern(65_536 + 3).tolist()[:3] == [True, True, False]


def test_the_screens_count_down_to_the_next_trial_and_end_with_session_complete():
    sc = SessionScreens(countdown_s=3.0)
    assert 'Waiting' in sc.text(0.0)
    sc.on_start(TrialInfo(trial_index=0, trial_count=2, start_time_s=12.0))
    assert sc.text(10.0) == 'Trial 1\n\n2'
    sc.on_state(0, False)
    assert sc.text(12.5) is None
    sc.on_end(TrialInfo(trial_index=0, event='end', trial_count=2), 40.0)
    assert sc.text(40.5) == 'Next trial: 2\n\n3'
    assert sc.text(42.5) == 'Next trial: 2\n\n1'
    assert 'get ready' in sc.text(44.0)
    sc.on_start(TrialInfo(trial_index=1, trial_count=2, start_time_s=0.0))
    sc.on_state(1, False)
    assert sc.text(50.0) is None
    sc.on_end(TrialInfo(trial_index=1, event='end', trial_count=2), 60.0)
    assert sc.text(61.0).startswith('Session complete')


def test_the_timing_summary_warns_when_the_display_cannot_keep_50_hz():
    ok, slow = FrameTimingStats(), FrameTimingStats()
    for _ in range(30):
        ok.add(state_age_s=0.012, frame_interval_s=1 / 60, render_s=0.004)
        slow.add(state_age_s=0.030, frame_interval_s=1 / 40, render_s=0.02)
    assert ok.summary()[0] == 0
    level, message, values = slow.summary()
    assert level == 1 and 'below 50 Hz' in message and values['rate_hz'] == pytest.approx(40)
    assert values['state_age_p95_ms'] == pytest.approx(30.0)


def test_display_parameters_are_checked_by_name():
    with pytest.raises(ConfigError, match="display must be one of window, offscreen, none"):
        DisplayParams(display='vr')
    assert DisplayParams(three_screens=True).total_hfov_rad == pytest.approx(math.pi)
