# SPDX-License-Identifier: Apache-2.0
"""The display's per-frame logic, without ROS: states in, one drawn frame and its timing out.

`DriverView` holds the trial's scene, the two newest vehicle states, the between-trial
screens and the frame statistics; `DriverView.frame` draws one frame through an `Engine`
(or none: ``display: none``) and returns its `FrameRecord`. The driver_display node feeds
it from its topics and publishes the records; the tests and the benchmark feed it directly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from driver_sim.core.road import Road, project_point
from driver_sim.display.camera import EyePose, PoseTracker, ViewState, eye_pose
from driver_sim.display.params import DisplayParams
from driver_sim.display.scene import Scene, build_scene
from driver_sim.display.screens import SessionScreens
from driver_sim.display.timing import FrameTimingStats
from driver_sim.trial_info import TrialInfo

__all__ = ['DriverView', 'FrameRecord', 'Renderer', 'tree_rng']


def tree_rng(road_seed: int | None) -> np.random.Generator:
    """The trees' randomness of a trial: ``default_rng([road_seed, 1])`` (0 if unknown), so
    the same trial looks the same every time and trees do not repeat the road's draws."""
    return np.random.default_rng([int(road_seed or 0), 1])


class Renderer(Protocol):
    """What DriverView needs of a renderer (`driver_sim.display.engine.Engine`)."""

    def set_scene(self, scene: Scene) -> None:
        """Draw `scene` from now on."""

    def show(self, pose: EyePose | None, speed_mps: float, counter: int,
             text: str | None = None, s_m: float | None = None) -> None:
        """Set the next frame's content."""

    def render(self) -> float:
        """Draw and present the frame."""


@dataclass(frozen=True, slots=True)
class FrameRecord:
    """One presented frame.

    Attributes
    ----------
    frame : int
        Frame counter (the frame tag shows it modulo 2**16).
    state : ViewState or None
        The newest vehicle state the frame was drawn from (None: none yet, or a screen).
    presented_s : float
        When it was presented, on the caller's clock [s].
    state_age_s : float or None
        presented_s - the state's stamp.
    extrapolation_s : float
        How far the camera was moved on past the state [s].
    frame_interval_s : float
        Since the previous frame (0 for the first).
    render_s : float
        Drawing and presenting [s].
    text : str or None
        The screen's text, if one was shown instead of the road.
    """

    frame: int
    state: ViewState | None
    presented_s: float
    state_age_s: float | None
    extrapolation_s: float
    frame_interval_s: float
    render_s: float
    text: str | None


class DriverView:
    """Per-frame logic of the driver display.

    Parameters
    ----------
    params : DisplayParams
        What to show and how.
    engine : Engine or None
        The renderer (`driver_sim.display.engine.Engine`), None for ``display: none``.
    monotonic : callable, optional
        Wall clock for render durations (tests inject one).
    """

    def __init__(self, params: DisplayParams, engine: Renderer | None = None,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        self.params, self.engine, self._mono = params, engine, monotonic
        self.tracker = PoseTracker(params)
        self.screens = SessionScreens(params.countdown_s)
        self.stats = FrameTimingStats(window=int(2 * params.frame_rate_hz) + 1)
        self.scene: Scene | None = None
        self.road_trial: int | None = None
        self.frame_count = 0
        self._render_estimate_s = 0.0
        self._last_presented: float | None = None
        self._s_hint: float | None = None
        self._scene_key: tuple[int, int | None] | None = None

    def set_road(self, road: Road, trial_index: int, road_seed: int | None) -> None:
        """The road of `trial_index`; the scene is rebuilt if road or seed changed."""
        key = (trial_index, road_seed)
        if key == self._scene_key and self.scene is not None and self.scene.road is road:
            return
        self.scene = build_scene(road, self.params, rng=tree_rng(road_seed))
        self._scene_key, self.road_trial, self._s_hint = key, trial_index, None
        self.tracker.reset()
        if self.engine is not None:
            self.engine.set_scene(self.scene)

    def on_trial(self, info: TrialInfo, now_s: float) -> None:
        """A trial event."""
        if info.event == 'start':
            self.screens.on_start(info)
            self.tracker.reset()
            self._s_hint = None
        else:
            self.screens.on_end(info, now_s)

    def on_state(self, state: ViewState, trial_done: bool = False) -> None:
        """A vehicle state (states of a trial other than the road's are ignored)."""
        if self.road_trial is not None and state.trial_index != self.road_trial:
            return
        self.tracker.add(state)
        self.screens.on_state(state.trial_index, trial_done)

    def _s_of(self, x_m: float, y_m: float) -> float:
        assert self.scene is not None
        p = project_point(self.scene.road, x_m, y_m, s_hint_m=self._s_hint)
        self._s_hint = float(p.s_m)
        return self._s_hint

    def frame(self, now_s: float) -> FrameRecord:
        """Draw and present one frame; `now_s` on the states' clock (ROS time)."""
        start = self._mono()
        text = self.screens.text(now_s)
        target = now_s + self._render_estimate_s        # predicted presentation time
        got = self.tracker.state_at(target) if text is None else None
        state = self.tracker.newest if got is not None else None
        extrap = got[1] if got is not None else 0.0
        counter = self.frame_count
        if self.engine is not None:
            pose = eye_pose(got[0], self.params) if got is not None else None
            s_m = (self._s_of(pose.x_m, pose.y_m)
                   if pose is not None and self.scene is not None else None)
            speed = got[0].speed_mps if got is not None else 0.0
            self.engine.show(pose, speed, counter, text, s_m)
            self.engine.render()
        render_s = self._mono() - start
        self._render_estimate_s += 0.1 * (render_s - self._render_estimate_s)
        presented = now_s + render_s
        interval = presented - self._last_presented if self._last_presented is not None else 0.0
        age = presented - state.t_s if state is not None else None
        self.stats.add(state_age_s=age, frame_interval_s=interval if self.frame_count else None,
                       render_s=render_s)
        self._last_presented = presented
        self.frame_count += 1
        return FrameRecord(counter, state, presented, age, extrap, interval, render_s, text)
