# SPDX-License-Identifier: Apache-2.0
"""Replay a recorded trial from the driver's eye, frame by frame, with no ROS (issue 11.5).

A `ReplayTrack` holds what a replay needs of a trial (road, road seed, the vehicle-state
and lateral-error streams as arrays; ``driver-sim replay`` reads them from a bag). `Replay`
renders it through the display's own per-frame logic (`DriverView`, the same scene, eye,
interpolation and speedometer as the subject's screen) at fixed video frame times, on a
clock it drives itself, so the same bag gives the same frames bit for bit. The optional
overlay (lateral error, steering-wheel angle, lane buzzer, time) is a box drawn into the
frame below the frame tag; its text and geometry are defined here, the engine only draws.

Frame times: ``t_k = t_0 + start_s + k / fps_hz`` while ``t_k <= min(t_0 + end_s, t_last)``,
where t_0 and t_last are the first and last vehicle-state stamps (the video's time 0 is the
first state). The eye at t_k is the display's interpolation between the two states around
it (`PoseTracker.state_at`), fed through `DriverView` exactly as the node feeds it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from driver_sim.core.param_meta import param
from driver_sim.core.road import Road
from driver_sim.display.camera import ViewState
from driver_sim.display.params import DisplayParams
from driver_sim.display.view import DriverView, Renderer
from driver_sim.errors import BagFormatError, ConfigError
from driver_sim.trial_info import TrialInfo

__all__ = ['RECORDED_VIEW_FIELDS', 'OverlayLayout', 'OverlaySample', 'Replay', 'ReplayParams',
           'ReplayRenderer', 'ReplayTrack', 'frame_times', 'overlay_layout', 'overlay_text',
           'replay_display_params']

FloatArray = npt.NDArray[np.float64]

#: The DisplayParams fields taken from the bag's recorded ``driver_display`` node
#: parameters, when there are any: what the subject saw (eye, field of view, dial, scene).
RECORDED_VIEW_FIELDS = ('three_screens', 'hfov_rad', 'eye_height_m', 'seat_offset_m',
                        'eye_forward_m', 'max_extrapolation_s', 'view_range_m',
                        'chunk_length_m', 'speed_unit', 'speedometer_max_mps', 'tree_spacing_m')

#: vehicle_state columns a replay needs.
_STATE_COLUMNS = ('time_s', 'tick', 'x_m', 'y_m', 'yaw_rad', 'lateral_velocity_mps',
                  'yaw_rate_radps', 'speed_mps', 'steer_wheel_angle_rad')


@dataclass(frozen=True, slots=True)
class ReplayParams:
    """How a trial is replayed (``driver-sim replay`` flags share these names).

    Attributes
    ----------
    fps_hz : float
        Video frames per second [Hz].
    start_s, end_s : float
        Part of the recording to render, from its first vehicle state [s] (end_s inf: to
        the last state).
    overlay : bool
        Draw lateral error, steering-wheel angle, buzzer state and time into the frame.
    """

    fps_hz: float = param(30.0, unit='Hz', doc='video frames per second', range=(1.0, 240.0))
    start_s: float = param(0.0, unit='s', doc='start, from the first vehicle state',
                           range=(0.0, math.inf))
    end_s: float = param(math.inf, unit='s', doc='end, from the first vehicle state; '
                         'default: the last state', range=(0.0, math.inf))
    overlay: bool = param(False, unit='', doc='draw lateral error, steer, buzzer and time')

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fps_hz) and 1.0 <= self.fps_hz <= 240.0):
            raise ConfigError(f'fps_hz must be in [1, 240], got {self.fps_hz!r}')
        if not (math.isfinite(self.start_s) and self.start_s >= 0.0):
            raise ConfigError(f'start_s must be finite and >= 0, got {self.start_s!r}')
        if not self.end_s >= self.start_s:       # equal: one frame, a still
            raise ConfigError(f'end_s must be >= start_s ({self.start_s:g} s), got '
                              f'{self.end_s!r}')


def frame_times(t0_s: float, t_last_s: float, params: ReplayParams) -> FloatArray:
    """The video's frame times on the recording's clock [s] (module docstring).

    Parameters
    ----------
    t0_s, t_last_s : float
        First and last vehicle-state stamps [s].
    params : ReplayParams
        fps_hz, start_s, end_s.

    Returns
    -------
    (n,) ndarray
        ``t0 + start_s + k / fps_hz``, k = 0, 1, ... up to the end (at least one frame).

    Raises
    ------
    ConfigError
        If start_s lies past the last state.
    """
    duration = t_last_s - t0_s
    if params.start_s > duration + 1e-9:
        raise ConfigError(f'start_s {params.start_s:g} s is past the end of the recording '
                          f'(vehicle_state covers 0 to {duration:.3f} s); give a smaller '
                          'start')
    span = min(params.end_s, duration) - params.start_s
    n = int(math.floor(span * params.fps_hz + 1e-6)) + 1
    return t0_s + params.start_s + np.arange(n) / params.fps_hz


def replay_display_params(recorded: Mapping[str, Any], *, width_px: int, height_px: int,
                          fps_hz: float) -> DisplayParams:
    """The offscreen display of a replay: the recorded view (`RECORDED_VIEW_FIELDS` of the
    ``driver_display`` node's parameters, if the bag has them) at the video's size.

    Parameters
    ----------
    recorded : mapping
        The trial's ``node_parameters['driver_display']`` ({} if none).
    width_px, height_px : int
        Video size [px].
    fps_hz : float
        Video frame rate [Hz].

    Returns
    -------
    DisplayParams
    """
    view = {k: recorded[k] for k in RECORDED_VIEW_FIELDS if k in recorded}
    return DisplayParams(display='offscreen', width_px=int(width_px), height_px=int(height_px),
                         frame_rate_hz=float(fps_hz), **view)


@dataclass(frozen=True)
class ReplayTrack:
    """A recorded trial as a replay needs it.

    Attributes
    ----------
    road : Road
        The road driven.
    road_seed : int or None
        The trial's road seed (the trees: `driver_sim.display.view.tree_rng`).
    trial_index : int
        The trial.
    states : dict
        vehicle_state columns (`_STATE_COLUMNS`), time-ordered, yaw unwrapped [SI].
    lateral_error : dict or None
        lateral_error columns ``time_s``, ``lateral_error_m``, ``lane_departure``, or None
        when the bag has none (the overlay then says n/a).
    """

    road: Road
    road_seed: int | None
    trial_index: int
    states: dict[str, np.ndarray]
    lateral_error: dict[str, np.ndarray] | None = None

    @classmethod
    def from_streams(cls, road: Road | None, road_seed: int | None, trial_index: int,
                     vehicle_state: Mapping[str, np.ndarray] | None,
                     lateral_error: Mapping[str, np.ndarray] | None = None, *,
                     source: str = 'the recording') -> ReplayTrack:
        """Check and take a trial's streams (as `driver_sim.io.trial_data.TrialData` holds
        them).

        Raises
        ------
        BagFormatError
            If the road or the vehicle states are missing (named, with what to do).
        """
        if road is None:
            raise BagFormatError(f'{source} has no road message: replay draws the scene from '
                                 'the road the recorder latched into the bag; replay a bag '
                                 'that recorded the road topic')
        if vehicle_state is None or np.asarray(vehicle_state.get('time_s', [])).size == 0:
            raise BagFormatError(f'{source} has no vehicle_state messages: replay places the '
                                 "driver's eye from them; replay a bag that recorded the "
                                 'vehicle_state topic')
        missing = [c for c in _STATE_COLUMNS if c not in vehicle_state]
        if missing:
            raise BagFormatError(f'{source}: vehicle_state lacks {", ".join(missing)}')
        t = np.asarray(vehicle_state['time_s'], dtype=float)
        order = np.argsort(t, kind='stable')
        states = {c: np.asarray(vehicle_state[c])[order] for c in _STATE_COLUMNS}
        states['yaw_rad'] = np.unwrap(states['yaw_rad'].astype(float))  # lerp across +-pi
        le = None
        if lateral_error is not None and np.asarray(lateral_error.get('time_s', [])).size:
            o = np.argsort(np.asarray(lateral_error['time_s'], dtype=float), kind='stable')
            le = {c: np.asarray(lateral_error[c])[o]
                  for c in ('time_s', 'lateral_error_m', 'lane_departure')}
        return cls(road, road_seed, int(trial_index), states, le)

    @property
    def t0_s(self) -> float:
        """The first vehicle state's stamp [s] (the video's time 0)."""
        return float(self.states['time_s'][0])

    @property
    def t_last_s(self) -> float:
        """The last vehicle state's stamp [s]."""
        return float(self.states['time_s'][-1])

    def view_state(self, i: int) -> ViewState:
        """Vehicle state `i` as the display takes it."""
        s = self.states
        return ViewState(float(s['time_s'][i]), int(s['tick'][i]), self.trial_index,
                         float(s['x_m'][i]), float(s['y_m'][i]), float(s['yaw_rad'][i]),
                         float(s['lateral_velocity_mps'][i]), float(s['yaw_rate_radps'][i]),
                         float(s['speed_mps'][i]))


@dataclass(frozen=True, slots=True)
class OverlaySample:
    """What the overlay shows at one frame.

    Attributes
    ----------
    time_s : float
        Since the first vehicle state [s].
    lateral_error_m : float or None
        e_y, linearly interpolated (None: no lateral_error stream).
    steer_wheel_angle_rad : float
        Applied steering-wheel angle, linearly interpolated [rad].
    buzzer : bool or None
        The lane buzzer (|e_y| > (W - W_v)/2, section 2.1.6) as last recorded (None: no
        lateral_error stream).
    """

    time_s: float
    lateral_error_m: float | None
    steer_wheel_angle_rad: float
    buzzer: bool | None

    @classmethod
    def at(cls, track: ReplayTrack, t_s: float) -> OverlaySample:
        """The sample at `t_s` on the recording's clock."""
        s = track.states
        steer = float(np.interp(t_s, s['time_s'], s['steer_wheel_angle_rad']))
        le = track.lateral_error
        if le is None:
            return cls(t_s - track.t0_s, None, steer, None)
        e = float(np.interp(t_s, le['time_s'], le['lateral_error_m']))
        k = int(np.searchsorted(le['time_s'], t_s, side='right')) - 1    # held, not blended
        return cls(t_s - track.t0_s, e, steer, bool(le['lane_departure'][max(k, 0)]))


def overlay_text(sample: OverlaySample) -> str:
    """The overlay's four lines (degrees only here, for people)."""
    e = 'n/a' if sample.lateral_error_m is None else f'{sample.lateral_error_m:+.2f} m'
    b = 'n/a' if sample.buzzer is None else ('ON' if sample.buzzer else 'off')
    return (f'time {sample.time_s:.2f} s\n'
            f'e_y {e}\n'
            f'steer {math.degrees(sample.steer_wheel_angle_rad):+.1f} deg\n'
            f'buzzer {b}')


@dataclass(frozen=True, slots=True)
class OverlayLayout:
    """Where the overlay is drawn, in pixels from the image's top-left corner.

    Attributes
    ----------
    x_px, y_px, width_px, height_px : int
        The box (everything the overlay draws lies inside it).
    line_px : int
        Line pitch [px]; the text is drawn at 0.8 of it.
    lamp_px : int
        Side of the buzzer lamp, on the last line's right [px] (red: on).
    """

    x_px: int
    y_px: int
    width_px: int
    height_px: int
    line_px: int
    lamp_px: int

    def text_origin_px(self) -> tuple[float, float]:
        """(x, y) of the first line's baseline start."""
        return self.x_px + 0.3 * self.line_px, self.y_px + 0.95 * self.line_px

    def lamp_px_xy(self) -> tuple[int, int]:
        """Top-left (x, y) of the buzzer lamp: the last (4th) line's right end."""
        pad = round(0.3 * self.line_px)
        return (self.x_px + self.width_px - self.lamp_px - pad,
                self.y_px + round(3.25 * self.line_px + 0.5 * (self.line_px - self.lamp_px)))

    def contains(self, shape: tuple[int, ...], *, margin_px: int = 1) -> npt.NDArray[np.bool_]:
        """A mask of the box in an image of `shape` ((h, w, ...)), `margin_px` wider on
        each side (the software rasteriser's edge pixels)."""
        mask = np.zeros(shape[:2], dtype=bool)
        y0, x0 = max(self.y_px - margin_px, 0), max(self.x_px - margin_px, 0)
        mask[y0:self.y_px + self.height_px + margin_px,
             x0:self.x_px + self.width_px + margin_px] = True
        return mask


def overlay_layout(width_px: int, height_px: int, *, tag_height_px: int = 8) -> OverlayLayout:
    """The overlay box of a `width_px` x `height_px` frame: top left, under the frame tag,
    sized with the height (a line is 1/28 of it, at least 12 px)."""
    line = max(12, round(height_px / 28))
    width = min(9 * line, width_px - 8)
    return OverlayLayout(x_px=4, y_px=tag_height_px + 4, width_px=width,
                         height_px=4 * line + line // 2, line_px=line,
                         lamp_px=max(6, round(0.7 * line)))


class ReplayRenderer(Renderer, Protocol):
    """What a replay needs of the engine (`driver_sim.display.engine.Engine`)."""

    def hud(self, text: str | None, layout: OverlayLayout | None = None,
            lamp: bool = False) -> None:
        """Draw `text` in the `layout` box from the next frame on (None: no box)."""

    def grab(self) -> npt.NDArray[np.uint8]:
        """The last presented frame, (height, width, 3) uint8, row 0 at the top."""


class Replay:
    """Render a `ReplayTrack` frame by frame.

    Parameters
    ----------
    track : ReplayTrack
        The recorded trial.
    params : ReplayParams
        Frame rate, part, overlay.
    display : DisplayParams
        The view (`replay_display_params`).

    Raises
    ------
    ConfigError
        If start_s lies past the recording (before any engine is opened).
    """

    def __init__(self, track: ReplayTrack, params: ReplayParams, display: DisplayParams) -> None:
        self.track, self.params, self.display = track, params, display
        self.times_s = frame_times(track.t0_s, track.t_last_s, params)
        self.layout = overlay_layout(display.width_px, display.height_px) \
            if params.overlay else None

    @property
    def n_frames(self) -> int:
        """Frames the replay renders."""
        return int(self.times_s.size)

    def frames(self, engine: ReplayRenderer) -> Iterator[npt.NDArray[np.uint8]]:
        """Render every frame through `engine`; yields each image ((h, w, 3) uint8).

        States are fed to a `DriverView` until the newest lies at or past the frame time,
        so the eye is interpolated between the two around it; the view's clock is the
        frame time itself (no render-time prediction: the result is the same on any
        machine and load).
        """
        track = self.track
        view = DriverView(self.display, engine, monotonic=lambda: 0.0)
        view.set_road(track.road, track.trial_index, track.road_seed)
        view.on_trial(TrialInfo(trial_index=track.trial_index, start_time_s=track.t0_s),
                      track.t0_s)
        stamps = track.states['time_s']
        n, i = stamps.size, 0
        engine.hud(None)
        for t in self.times_s.tolist():
            while i < n and (i == 0 or stamps[i - 1] < t):
                view.on_state(track.view_state(i))
                i += 1
            if self.layout is not None:
                sample = OverlaySample.at(track, t)
                engine.hud(overlay_text(sample), self.layout, bool(sample.buzzer))
            view.frame(t)
            yield engine.grab()

    def describe(self) -> dict[str, Any]:
        """The replay's settings, for summaries."""
        return {'frames': self.n_frames, 'fps_hz': self.params.fps_hz,
                'width_px': self.display.width_px, 'height_px': self.display.height_px,
                'start_s': float(self.times_s[0] - self.track.t0_s),
                'end_s': float(self.times_s[-1] - self.track.t0_s),
                'overlay': self.params.overlay,
                'view': {k: getattr(self.display, k) for k in RECORDED_VIEW_FIELDS}}
