# SPDX-License-Identifier: Apache-2.0
"""The driver's eye from vehicle states, at a frame's presentation time (section 2.1.2).

The thesis moved "the driver's viewing position within a VRML virtual world" from the
position and yaw angle passed to the host computer. Here the eye is placed at
``eye_forward_m`` ahead of and ``seat_offset_m`` left of the centre of mass, at
``eye_height_m``, looking along the vehicle's yaw. States arrive at 100-500 Hz, frames at
50-60 Hz: the pose is interpolated between the two newest states when the presentation
time falls between them, else extrapolated from the newest with its speed, lateral
velocity and yaw rate held, by at most ``max_extrapolation_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from driver_sim.display.params import DisplayParams

__all__ = ['EyePose', 'PoseTracker', 'ViewState', 'eye_pose']


@dataclass(frozen=True, slots=True)
class ViewState:
    """What the display needs of one vehicle state (README "Conventions").

    Attributes
    ----------
    t_s : float
        The state's stamp [s].
    tick : int
        Integration steps since its trial started.
    trial_index : int
        Its trial.
    x_m, y_m, yaw_rad : float
        Centre of mass and yaw, ground frame.
    lateral_velocity_mps, yaw_rate_radps, speed_mps : float
        v, omega, U.
    """

    t_s: float
    tick: int
    trial_index: int
    x_m: float
    y_m: float
    yaw_rad: float
    lateral_velocity_mps: float = 0.0
    yaw_rate_radps: float = 0.0
    speed_mps: float = 0.0


@dataclass(frozen=True, slots=True)
class EyePose:
    """Eye position (ground frame, z up) [m] and the heading it looks along [rad]."""

    x_m: float
    y_m: float
    z_m: float
    yaw_rad: float


def eye_pose(state: ViewState, params: DisplayParams) -> EyePose:
    """The eye of the driver of `state`.

    Parameters
    ----------
    state : ViewState
        Vehicle state.
    params : DisplayParams
        ``eye_height_m``, ``seat_offset_m``, ``eye_forward_m``.

    Returns
    -------
    EyePose
    """
    c, s = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
    f, left = params.eye_forward_m, params.seat_offset_m
    return EyePose(state.x_m + f * c - left * s, state.y_m + f * s + left * c,
                   params.eye_height_m, state.yaw_rad)


def _advance(state: ViewState, dt_s: float) -> ViewState:
    """`state` moved on by dt with U, v and omega held (exact for a constant turn)."""
    yaw1 = state.yaw_rad + state.yaw_rate_radps * dt_s
    mid = state.yaw_rad + 0.5 * state.yaw_rate_radps * dt_s
    u, v = state.speed_mps, state.lateral_velocity_mps
    half = 0.5 * state.yaw_rate_radps * dt_s
    chord = math.sin(half) / half if half != 0.0 else 1.0
    dx = (u * math.cos(mid) - v * math.sin(mid)) * dt_s * chord
    dy = (u * math.sin(mid) + v * math.cos(mid)) * dt_s * chord
    return ViewState(state.t_s + dt_s, state.tick, state.trial_index, state.x_m + dx,
                     state.y_m + dy, yaw1, v, state.yaw_rate_radps, u)


class PoseTracker:
    """The two newest states of a trial and the eye pose at any time.

    Parameters
    ----------
    params : DisplayParams
        Eye placement and ``max_extrapolation_s``.
    """

    def __init__(self, params: DisplayParams) -> None:
        self.params = params
        self.previous: ViewState | None = None
        self.newest: ViewState | None = None

    def add(self, state: ViewState) -> None:
        """Take a new state (an older stamp than the newest, or another trial, resets)."""
        new = self.newest
        if new is not None and (state.trial_index != new.trial_index or state.t_s < new.t_s):
            self.previous = None
        elif new is not None and state.t_s > new.t_s:
            self.previous = new
        self.newest = state

    def reset(self) -> None:
        """Forget every state (a new trial)."""
        self.previous = self.newest = None

    def state_at(self, t_s: float) -> tuple[ViewState, float] | None:
        """The vehicle state at `t_s` and how far past the newest state it reaches [s].

        Between the two newest states: linear interpolation (0 extrapolation). After the
        newest: extrapolated by min(t - t_newest, max_extrapolation_s). Before both: the
        older one. None before any state.
        """
        new, old = self.newest, self.previous
        if new is None:
            return None
        if t_s >= new.t_s:
            dt = min(t_s - new.t_s, self.params.max_extrapolation_s)
            return _advance(new, dt), dt
        if old is None or t_s <= old.t_s:
            return (old or new), 0.0
        a = (t_s - old.t_s) / (new.t_s - old.t_s)

        def lerp(p: float, q: float) -> float:
            return p + a * (q - p)

        return ViewState(t_s, new.tick, new.trial_index, lerp(old.x_m, new.x_m),
                         lerp(old.y_m, new.y_m), lerp(old.yaw_rad, new.yaw_rad),
                         lerp(old.lateral_velocity_mps, new.lateral_velocity_mps),
                         lerp(old.yaw_rate_radps, new.yaw_rate_radps),
                         lerp(old.speed_mps, new.speed_mps)), 0.0

    def pose_at(self, t_s: float) -> EyePose | None:
        """The eye pose at `t_s` (see `state_at`); None before any state."""
        got = self.state_at(t_s)
        return None if got is None else eye_pose(got[0], self.params)
