# SPDX-License-Identifier: Apache-2.0
"""Reading the picture back: lines, road pixels, the needle, a tree."""

from __future__ import annotations

import math

import numpy as np

from driver_sim.core.road import Road
from driver_sim.display.camera import ViewState


def state_on(road: Road, s_m: float, *, speed_mps: float = 25.0, tick: int = 0,
             trial_index: int = 0, t_s: float = 0.0) -> ViewState:
    """A vehicle on the spine at s, heading along it."""
    x, y = road.position_at(s_m)
    return ViewState(t_s, tick, trial_index, float(x), float(y), float(road.heading_at(s_m)),
                     speed_mps=speed_mps)


def white(img: np.ndarray) -> np.ndarray:
    """Painted-line pixels."""
    return np.all(img > 225, axis=2)


def road_px(img: np.ndarray) -> np.ndarray:
    """Tarmac pixels (0.33, 0.33, 0.35)."""
    c = np.array([84, 84, 89])
    return np.all(np.abs(img.astype(int) - c) <= 6, axis=2)


def needle_speed_mps(img: np.ndarray, pivot_px: tuple[float, float], radius_px: float,
                     dial) -> float:  # noqa: ANN001
    """The speed the red needle points at: principal axis of its pixels, away from the
    pivot."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    ys, xs = np.nonzero((r > 180) & (g < 90) & (b < 90))
    dx, dy = xs - pivot_px[0], pivot_px[1] - ys           # y up
    keep = np.hypot(dx, dy) < 1.05 * radius_px
    dx, dy = dx[keep], dy[keep]
    assert dx.size > 20, 'no needle in the picture'
    pts = np.stack([dx, dy], 1).astype(float)
    centre = pts.mean(0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    axis = vt[0] if vt[0] @ centre > 0 else -vt[0]
    return float(dial.speed_from_angle_mps(math.atan2(axis[1], axis[0])))


def tree_height_px(img: np.ndarray) -> int:
    """Height of the bounding box of crown-green and trunk-brown pixels."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    crown = (r < 40) & (g > 50) & (g < 100) & (b < 45) & (g > r + 20)
    trunk = (r > 55) & (r < 105) & (g > 35) & (g < 72) & (b < 40) & (r > g + 15)
    ys = np.nonzero(crown | trunk)[0]
    return int(ys.max() - ys.min() + 1) if ys.size else 0
