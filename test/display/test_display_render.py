# SPDX-License-Identifier: Apache-2.0
"""The driver's view rendered headless (p3tinydisplay offscreen) and read back from pixels."""

from __future__ import annotations

import numpy as np
import pytest
from render_helpers import needle_speed_mps, road_px, state_on, tree_height_px, white

from driver_sim.core.road_generators import curve_180, straight_road
from driver_sim.display.camera import eye_pose
from driver_sim.display.params import DisplayParams
from driver_sim.display.scene import build_scene
from driver_sim.display.view import DriverView, tree_rng
from driver_sim.trial_info import TrialInfo

pytest.importorskip('panda3d')


def _draw(engine, road, s_m, *, speed_mps=25.0, counter=0, params=None):  # noqa: ANN001
    engine.set_scene(build_scene(road, params or engine.params, rng=tree_rng(1)))
    st = state_on(road, s_m, speed_mps=speed_mps)
    engine.show(eye_pose(st, engine.params), speed_mps, counter, None, s_m)
    engine.render()
    return engine.grab()


def _fit(xs: list[float], ys: list[float]) -> tuple[float, float]:
    b, a = np.polyfit(ys, xs, 1)                         # x = a + b y
    return a, b


def test_on_a_straight_road_the_lane_edges_meet_at_the_vanishing_point_in_the_centre(engine):
    img = _draw(engine, straight_road(3000.0, 3.5), 500.0)
    h, w, _ = img.shape
    mask = white(img)
    px, py = engine.needle_px()                          # the speedometer, bottom right
    yy, xx = np.mgrid[:h, :w]
    mask &= np.hypot(xx - px, yy - py) > engine.dial_radius * h / 2 + 6
    left, right = ([], []), ([], [])
    for y in range(h // 2 + 12, h):
        xs = np.nonzero(mask[y])[0]
        lo, hi = xs[xs < w / 2], xs[xs > w / 2]
        if lo.size:                                      # left lane's edge line, +W/2
            run = lo[lo < lo.min() + 15]
            left[0].append(run.mean())
            left[1].append(y)
        if hi.size and y < h // 2 + 70:                  # right lane's edge line, -3W/2
            # (it leaves the picture at about h/2 + 85)
            run = hi[hi > hi.max() - 15]
            right[0].append(run.mean())
            right[1].append(y)
    assert len(left[0]) > 100 and len(right[0]) > 30
    (a1, b1), (a2, b2) = _fit(*left), _fit(*right)
    y0 = (a2 - a1) / (b1 - b2)
    x0 = a1 + b1 * y0
    assert abs(x0 - w / 2) < 3.0 and abs(y0 - h / 2) < 3.0, (x0, y0)
    assert b1 < 0 < b2 and abs(b2 / b1) == pytest.approx(3.0, rel=0.05)   # 3W/2 vs W/2


@pytest.mark.parametrize('direction', [1, -1])
def test_a_bend_ahead_appears_on_its_side_of_the_centre(engine, direction):
    straight = _draw(engine, straight_road(3000.0, 3.5), 500.0)
    road = curve_180(100.0, 3.5, direction=direction)
    s_bend = road.metadata['straight_in_m']
    img = _draw(engine, road, s_bend - 60.0)
    h, w, _ = img.shape
    band = slice(h // 2 + 3, h // 2 + 11)                # the road 75-280 m ahead

    def mean_x(image: np.ndarray) -> float:
        ys, xs = np.nonzero(road_px(image[band]))
        return float(xs.mean())

    shift = mean_x(img) - mean_x(straight)
    assert shift * direction < -20.0, shift              # left bend: left of the straight
    assert (mean_x(img) - w / 2) * direction < 0.0       # ... and of the image centre


@pytest.mark.parametrize('speed_mps', [8.0, 20.0, 33.3, 47.0, 64.0])
def test_the_speedometer_read_back_from_its_needle_gives_the_speed_within_2_percent(
        engine, speed_mps):
    img = _draw(engine, straight_road(3000.0, 3.5), 500.0, speed_mps=speed_mps)
    radius_px = engine.dial_radius * engine.params.height_px / 2
    got = needle_speed_mps(img, engine.needle_px(), radius_px, engine.dial)
    assert got == pytest.approx(speed_mps, rel=0.02)


def test_a_tree_grows_in_the_image_as_it_is_approached(engine):
    """Section 2.1.3: "the growth rate of trees as they are approached" is a speed cue."""
    road = straight_road(3000.0, 3.5)
    sparse = DisplayParams(tree_spacing_m=900.0)         # a lonely tree or two
    for seed in range(50):                               # the first seed with a lone tree
        trees = build_scene(road, sparse, rng=tree_rng(seed)).trees   # near the road
        lone = [i for i in range(trees.s_m.size) if 600.0 < trees.s_m[i] < 2500.0
                and abs(trees.y_m[i]) < 12.0 and np.sum(abs(trees.s_m - trees.s_m[i]) < 300) == 1]
        if lone:
            break
    s_tree = float(trees.s_m[lone[0]])
    engine.set_scene(build_scene(road, sparse, rng=tree_rng(seed)))
    heights = []
    for d in (200.0, 100.0, 50.0):
        st = state_on(road, s_tree - d)
        engine.show(eye_pose(st, engine.params), 25.0, 0, None, s_tree - d)
        engine.render()
        heights.append(tree_height_px(engine.grab()))
    assert heights[0] > 5
    assert heights[1] > 1.6 * heights[0] and heights[2] > 1.6 * heights[1], heights


def test_each_presented_frame_carries_the_state_it_was_stamped_with(engine):
    """Frame tag read back = the frame's counter; its record names a state whose speed the
    needle shows: each state is shown by exactly the frame stamped with it."""
    road = straight_road(3000.0, 3.5)
    now = [100.0]
    view = DriverView(engine.params, engine)
    view.set_road(road, 0, 1)
    view.on_trial(TrialInfo(trial_index=0, start_time_s=0.0), now[0])
    radius_px = engine.dial_radius * engine.params.height_px / 2
    for k in range(12):
        speed = 10.0 + 4.0 * k
        view.on_state(state_on(road, 300.0 + 2.0 * k, speed_mps=speed, tick=1000 + k,
                               t_s=now[0]))
        record = view.frame(now[0] + 0.004)
        img = engine.grab()
        assert engine.tag.read(img) == record.frame % 65536
        assert record.state is not None and record.state.tick == 1000 + k
        shown = needle_speed_mps(img, engine.needle_px(), radius_px, engine.dial)
        assert shown == pytest.approx(record.state.speed_mps, rel=0.02)
        assert record.state_age_s == pytest.approx(0.004 + record.render_s)
        now[0] += 0.02


def test_between_trials_the_screen_shows_the_countdown_not_the_road(engine):
    road = straight_road(3000.0, 3.5)
    view = DriverView(engine.params, engine)
    view.set_road(road, 0, 1)
    view.on_trial(TrialInfo(trial_index=0, trial_count=3, start_time_s=0.0), 0.0)
    view.on_state(state_on(road, 100.0))
    assert view.frame(1.0).text is None
    view.on_trial(TrialInfo(trial_index=0, trial_count=3, event='end'), 2.0)
    record = view.frame(2.5)
    img = engine.grab()
    assert record.text == 'Next trial: 2\n\n3' and record.state is None
    assert road_px(img).mean() < 0.01                    # the road is covered
    assert white(img[img.shape[0] // 4:]).sum() > 200   # the text is drawn
