# SPDX-License-Identifier: Apache-2.0
"""Preview offsets in the vehicle frame, Odhams (2006) section 3.4.2, eqs. 3.28-3.33.

1. The road is rotated into the vehicle frame (eq. 3.28).
2. The road point on the vehicle's lateral axis (x = 0 in the vehicle frame) is found,
   ``S_p0``, ``y_p0`` (eq. 3.29). Here it is solved exactly on the arc-spline road
   (Newton's method bracketed by a node scan) instead of by linear interpolation.
3. Points are spaced ``U T`` along the *track* from ``S_p0`` (eq. 3.30) and located
   exactly (eq. 3.31).
4. The angles of the straight sections joining them are ``psi_pi = atan2(dy, dx)``
   (eq. 3.32; atan2 keeps bends beyond 90 degrees finite), unwrapped along the track so
   that hairpins of 180 degrees and more stay continuous.
5. ``y_pn = y_p0 + sum_i U T psi_pi`` (eq. 3.33): the same small-angle sum as the LQR's
   track model, so even a 90-degree bend gives finite offsets (Figure 3.24).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from driver_sim.core.road import Road, project_point
from driver_sim.errors import ConfigError

__all__ = ['PreviewResult', 'lateral_axis_crossing', 'next_search_hint_m', 'preview_offsets']

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PreviewResult:
    """Output of the preview algorithm.

    Attributes
    ----------
    offsets_m : (n_p + 1,) ndarray
        y_p0..y_pn [m], positive when the road is to the vehicle's left.
    s_p0_m : float
        Distance along the road of the point on the vehicle's lateral axis [m].
    points_x_m, points_y_m : (n_p + 1,) ndarray
        The previewed points in the vehicle frame [m] (eq. 3.31).
    """

    offsets_m: FloatArray
    s_p0_m: float
    points_x_m: FloatArray
    points_y_m: FloatArray


def _to_vehicle(road_x: FloatArray, road_y: FloatArray, x: float, y: float,
                yaw: float) -> tuple[FloatArray, FloatArray]:
    """Eq. 3.28."""
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = road_x - x, road_y - y
    return dx * c + dy * s, -dx * s + dy * c


def _newton_crossing(road: Road, x: float, y: float, yaw: float, hint: float,
                     window_m: float) -> float | None:
    """Newton's method from the hint on x_t(S) = 0; None if it does not settle nearby.

    With the previous S_p0 + U T as hint (a driver's next sample) this is the root the
    node scan would bracket, found without building the scan grid.
    """
    c, sn = math.cos(yaw), math.sin(yaw)
    s = hint
    for _ in range(8):
        px, py, psi = road.point(s)
        f = (px - x) * c + (py - y) * sn
        if abs(f) < 1e-10:
            return s if abs(s - hint) < window_m else None
        slope = math.cos(psi - yaw)
        if slope < 0.2:         # the road runs across the vehicle here: use the scan
            return None
        s -= f / slope
    return None


def lateral_axis_crossing(road: Road, x_m: float, y_m: float, yaw_rad: float, *,
                          s_hint_m: float | None = None, window_m: float = 60.0) -> float:
    """Distance S_p0 where the road crosses the vehicle's lateral axis (eq. 3.29).

    Parameters
    ----------
    road : Road
        The road.
    x_m, y_m, yaw_rad : float
        Vehicle position [m] and yaw [rad].
    s_hint_m : float, optional
        Expected S (e.g. the previous S_p0 plus the distance travelled); the search is
        limited to `window_m` around it. A global search when None.
    window_m : float, optional
        Search half-width [m].

    Returns
    -------
    float
        S_p0 [m]. Where no crossing exists in the window (the vehicle is across the
        road), the foot of the perpendicular is returned instead.
    """
    if s_hint_m is None:
        s_hint_m = float(project_point(road, x_m, y_m).s_m)
    else:
        s = _newton_crossing(road, x_m, y_m, yaw_rad, float(s_hint_m), window_m)
        if s is not None:
            return s
    lo, hi = s_hint_m - window_m, s_hint_m + window_m
    nodes = road.s_m[(road.s_m > lo) & (road.s_m < hi)]
    grid = np.unique(np.concatenate(([lo], nodes, [hi])))
    gx, gy = road.position_at(grid)
    xt, yt = _to_vehicle(gx, gy, x_m, y_m, yaw_rad)
    idx = np.flatnonzero((xt[:-1] <= 0.0) & (xt[1:] > 0.0))
    if idx.size == 0:
        return float(project_point(road, x_m, y_m, s_hint_m=s_hint_m, window_m=window_m).s_m)
    i = int(idx[np.argmin(np.abs(0.5 * (yt[idx] + yt[idx + 1])))])
    a, b = float(grid[i]), float(grid[i + 1])
    xa = float(xt[i])
    s = a - xa * (b - a) / (float(xt[i + 1]) - xa)
    for _ in range(8):   # Newton on x_t(S), d x_t / dS = cos(psi_t - yaw), kept in [a, b]
        px, py = road.position_at(s)
        f = float(_to_vehicle(px, py, x_m, y_m, yaw_rad)[0])
        if f > 0.0:
            b = s
        else:
            a = s
        if abs(f) < 1e-10:
            break
        slope = float(np.cos(road.heading_at(s) - yaw_rad))
        step = s - f / slope if abs(slope) > 1e-6 else 0.5 * (a + b)
        s = step if a < step < b else 0.5 * (a + b)
    return float(s)


def next_search_hint_m(s_p0_m: float, speed_mps: float, period_s: float) -> float:
    """Where the crossing S_p0 will be one period later, ``S_p0 + U T``: the search hint
    of the next preview (section 3.4.2; the driver step, the vehicle loop and the offline
    reconstruction of a recorded trial's previews all use it).

    Parameters
    ----------
    s_p0_m : float
        This instant's lateral-axis crossing (eq. 3.29) [m].
    speed_mps : float
        The measured forward speed U [m/s].
    period_s : float
        Time to the next preview [s].

    Returns
    -------
    float
        The hint [m].
    """
    return float(s_p0_m) + float(speed_mps) * float(period_s)


def preview_offsets(road: Road, x_m: float, y_m: float, yaw_rad: float, *, speed_mps: float,
                    sample_period_s: float, preview_points: int,
                    s_hint_m: float | None = None) -> PreviewResult:
    """Preview offsets y_p0..y_pn seen from the vehicle (section 3.4.2).

    Parameters
    ----------
    road : Road
        The road.
    x_m, y_m, yaw_rad : float
        Vehicle position [m] and yaw [rad] in the ground frame.
    speed_mps : float
        U [m/s]; points are ``U T`` apart along the track.
    sample_period_s : float
        T [s].
    preview_points : int
        n_p; n_p + 1 offsets are returned.
    s_hint_m : float, optional
        Expected S_p0, see `lateral_axis_crossing`.

    Returns
    -------
    PreviewResult
        Offsets, S_p0 and the previewed points.

    Raises
    ------
    ConfigError
        If the speed, period or number of points is not positive.
    """
    if not (speed_mps > 0.0 and sample_period_s > 0.0 and preview_points >= 1):
        raise ConfigError(f'preview needs speed_mps > 0, sample_period_s > 0 and '
                          f'preview_points >= 1, got {speed_mps!r}, {sample_period_s!r}, '
                          f'{preview_points!r}')
    s0 = lateral_axis_crossing(road, x_m, y_m, yaw_rad, s_hint_m=s_hint_m)
    ut = speed_mps * sample_period_s
    s_pts = s0 + ut * np.arange(preview_points + 1)
    gx, gy = road.position_at(s_pts)
    px, py = _to_vehicle(gx, gy, x_m, y_m, yaw_rad)
    # eq. 3.32; unwrapped so a track turning through +-pi relative to the vehicle (a
    # hairpin) does not jump by 2 pi with the rounding of a chord's dy
    seg_angle = np.unwrap(np.arctan2(np.diff(py), np.diff(px)))
    offsets = py[0] + ut * np.concatenate(([0.0], np.cumsum(seg_angle)))   # eq. 3.33
    return PreviewResult(offsets, s0, px, py)
