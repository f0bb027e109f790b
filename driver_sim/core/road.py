# SPDX-License-Identifier: Apache-2.0
"""Roads in intrinsic coordinates (S, psi) with width, Odhams (2006) sections 2.1.5, 4.2.2.

A road is a list of nodes ``(S_i, psi_i, W_i)``: distance along the spine [m], spine
heading [rad] and lane width [m]. Between nodes the heading is linear in S, so the
curvature is constant on each segment and the spine is a chain of circular arcs and
straights (an "arc spline"). Positions, headings and the perpendicular foot of any point
are then exact closed forms, which is what the online lateral-error integrator of
Appendix D and the preview algorithm of section 3.4.2 are checked against.

The width of segment i (``[S_i, S_i+1)``) is ``W_i``: widths change in steps, as in the
chapter-2 experiment where "width was changed at the end of the straight". The spine is
the centre of the left-hand lane (section 2.1.5). Beyond its ends the road is continued
straight, so previews past the end stay finite.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.core.conventions import wrap_angle_rad
from driver_sim.errors import RoadError

__all__ = ['Projection', 'Road', 'project_point', 'project_trajectory']

FloatArray = npt.NDArray[np.float64]


def _sinc(u: FloatArray) -> FloatArray:
    """sin(u)/u, 1 at 0."""
    return np.asarray(np.sinc(u / np.pi))


@dataclass(frozen=True)
class Road:
    """A road spine in intrinsic coordinates.

    Parameters
    ----------
    s_m : (n,) array_like
        Distance along the spine of each node [m], strictly increasing, n >= 2.
    heading_rad : (n,) array_like
        Spine heading psi_t at each node [rad], anticlockwise from ground x, unwrapped.
    width_m : (n,) array_like or float
        Lane width W of the segment starting at each node [m], > 0.
    x0_m, y0_m : float
        Ground position of the first node [m].
    name : str
        Short description (``'random_psd'``, ``'curve_180'``, ...).
    metadata : dict
        How the road was made (generator, seed, parameters); serialised with it.

    Raises
    ------
    RoadError
        If any value is non-finite, distances do not increase, or widths are not > 0.
    """

    s_m: FloatArray
    heading_rad: FloatArray
    width_m: FloatArray
    x0_m: float = 0.0
    y0_m: float = 0.0
    name: str = 'road'
    metadata: dict[str, Any] = field(default_factory=dict)
    x_m: FloatArray = field(init=False, repr=False)
    y_m: FloatArray = field(init=False, repr=False)
    curvature_1pm: FloatArray = field(init=False, repr=False)
    _lists: tuple[list[float], ...] = field(init=False, repr=False, compare=False)
    _xy_lists: tuple[list[float], ...] = field(init=False, repr=False, compare=False)

    @classmethod
    def from_message(cls, msg: Any) -> Road:
        """The road of a ``driver_sim_msgs/Road`` message: any object with its fields
        (``s_m``, ``heading_rad``, ``width_m``, ``x0_m``, ``y0_m``, ``name``,
        ``metadata_json``), an rclpy message in a node or a rosbags one from a bag."""
        import json

        return cls(np.asarray(msg.s_m), np.asarray(msg.heading_rad), np.asarray(msg.width_m),
                   msg.x0_m, msg.y0_m, msg.name, json.loads(msg.metadata_json or '{}'))

    def __post_init__(self) -> None:
        s = np.asarray(self.s_m, dtype=float).ravel()
        psi = np.asarray(self.heading_rad, dtype=float).ravel()
        w = np.broadcast_to(np.asarray(self.width_m, dtype=float), s.shape).copy()
        if s.size < 2:
            raise RoadError(f'a road needs at least 2 nodes, got {s.size}')
        for label, arr in (('s_m', s), ('heading_rad', psi), ('width_m', w)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise RoadError(f'road {label} has a non-finite value {float(arr[bad[0]])!r} at '
                                f'node {bad[0]}; fix or regenerate the road')
        if psi.shape != s.shape:
            raise RoadError(f'heading_rad has {psi.size} values for {s.size} nodes')
        if np.any(np.diff(s) <= 0.0):
            i = int(np.flatnonzero(np.diff(s) <= 0.0)[0])
            raise RoadError(f'road s_m must increase strictly, but node {i + 1} has '
                            f's={float(s[i + 1])!r} after s={float(s[i])!r}')
        if np.any(w <= 0.0):
            i = int(np.flatnonzero(w <= 0.0)[0])
            raise RoadError(f'road width_m must be > 0, got {float(w[i])!r} at node {i}')
        if not (np.isfinite(self.x0_m) and np.isfinite(self.y0_m)):
            raise RoadError(f'road origin must be finite, got ({self.x0_m!r}, {self.y0_m!r})')
        ds = np.diff(s)
        dpsi = np.diff(psi)
        chord = ds * _sinc(0.5 * dpsi)
        mid = psi[:-1] + 0.5 * dpsi
        x = self.x0_m + np.concatenate(([0.0], np.cumsum(chord * np.cos(mid))))
        y = self.y0_m + np.concatenate(([0.0], np.cumsum(chord * np.sin(mid))))
        for name, value in (('s_m', s), ('heading_rad', psi), ('width_m', w), ('x_m', x),
                            ('y_m', y), ('curvature_1pm', dpsi / ds)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, 'x0_m', float(self.x0_m))
        object.__setattr__(self, 'y0_m', float(self.y0_m))
        object.__setattr__(self, '_lists', (s.tolist(), psi.tolist(), (dpsi / ds).tolist(),
                                            w.tolist()))
        object.__setattr__(self, '_xy_lists', (x.tolist(), y.tolist()))

    @property
    def length_m(self) -> float:
        """Spine length from the first to the last node [m]."""
        return float(self.s_m[-1] - self.s_m[0])

    def _segment(self, s: FloatArray) -> npt.NDArray[np.intp]:
        return np.clip(np.searchsorted(self.s_m, s, side='right') - 1, 0, self.s_m.size - 2)

    def _curvature_ext(self, seg: npt.NDArray[np.intp], s: FloatArray) -> FloatArray:
        """Segment curvature, 0 beyond the ends (straight continuation)."""
        k = self.curvature_1pm[seg]
        return np.where((s < self.s_m[0]) | (s > self.s_m[-1]), 0.0, k)

    def _index(self, s: float) -> int:
        """Segment of a scalar distance (clamped to the first and last segments)."""
        s_list = self._lists[0]
        return min(max(bisect.bisect_right(s_list, s) - 1, 0), len(s_list) - 2)

    def local(self, s_m: float) -> tuple[float, float, float]:
        """Heading, curvature and width at one distance, without numpy (500 Hz loops).

        Parameters
        ----------
        s_m : float
            Distance along the spine [m].

        Returns
        -------
        heading_rad, curvature_1pm, width_m : float
            As `heading_at`, `curvature_at` and `width_at` (same conventions beyond the ends).
        """
        s_list, psi, kappa, width = self._lists
        s = float(s_m)
        i = self._index(s)
        if s > s_list[-1]:
            return psi[-1], 0.0, width[i]
        if s < s_list[0]:
            return psi[0], 0.0, width[i]
        return psi[i] + kappa[i] * (s - s_list[i]), kappa[i], width[i]

    def point(self, s_m: float) -> tuple[float, float, float]:
        """Exact position and heading at one distance, without numpy (see `position_at`).

        Parameters
        ----------
        s_m : float
            Distance along the spine [m].

        Returns
        -------
        x_m, y_m, heading_rad : float
            Ground position and spine heading.
        """
        s_list, psi, kappa, _ = self._lists
        s = float(s_m)
        if s > s_list[-1]:
            i, k, ds = len(s_list) - 1, 0.0, s - s_list[-1]
        else:
            i = self._index(s)
            k = kappa[i] if s >= s_list[0] else 0.0
            ds = s - s_list[i]
        half = 0.5 * k * ds
        chord = ds * (math.sin(half) / half if half != 0.0 else 1.0)
        mid = psi[i] + half
        x, y = self._xy_lists
        return x[i] + chord * math.cos(mid), y[i] + chord * math.sin(mid), psi[i] + 2.0 * half

    def heading_at(self, s_m: npt.ArrayLike) -> FloatArray:
        """Spine heading psi_t at distance `s_m` [rad] (constant beyond the ends)."""
        s = np.asarray(s_m, dtype=float)
        sc = np.clip(s, self.s_m[0], self.s_m[-1])
        seg = self._segment(sc)
        return np.asarray(self.heading_rad[seg] + self.curvature_1pm[seg] * (sc - self.s_m[seg]))

    def curvature_at(self, s_m: npt.ArrayLike) -> FloatArray:
        """Curvature d psi_t / d S_t at `s_m` [1/m], positive to the left, 0 beyond the ends."""
        s = np.asarray(s_m, dtype=float)
        return np.asarray(self._curvature_ext(self._segment(s), s))

    def width_at(self, s_m: npt.ArrayLike) -> FloatArray:
        """Lane width W at `s_m` [m]."""
        s = np.asarray(s_m, dtype=float)
        return np.asarray(self.width_m[self._segment(s)])

    def position_at(self, s_m: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Exact ground position of the spine at `s_m`.

        Parameters
        ----------
        s_m : array_like
            Distances along the spine [m]; beyond the ends the spine continues straight.

        Returns
        -------
        x_m, y_m : ndarray
            Ground coordinates [m], same shape as `s_m`.
        """
        s = np.asarray(s_m, dtype=float)
        seg = self._segment(s)
        ds = s - self.s_m[seg]
        beyond = s > self.s_m[-1]
        seg = np.where(beyond, self.s_m.size - 1, seg)
        ds = np.where(beyond, s - self.s_m[-1], ds)
        k = np.where(beyond | (s < self.s_m[0]), 0.0,
                     self.curvature_1pm[np.minimum(seg, self.s_m.size - 2)])
        dpsi = k * ds
        chord = ds * _sinc(0.5 * dpsi)
        mid = self.heading_rad[seg] + 0.5 * dpsi
        return (np.asarray(self.x_m[seg] + chord * np.cos(mid)),
                np.asarray(self.y_m[seg] + chord * np.sin(mid)))

    def with_metadata(self, **items: Any) -> Road:
        """Return a copy with `items` added to the metadata."""
        return Road(self.s_m, self.heading_rad, self.width_m, self.x0_m, self.y0_m,
                    self.name, {**self.metadata, **items})

    @classmethod
    def from_xy(cls, x_m: npt.ArrayLike, y_m: npt.ArrayLike, width_m: npt.ArrayLike | float,
                *, name: str = 'road', metadata: dict[str, Any] | None = None) -> Road:
        """Build a road through ground points (the inverse of `x_m`, `y_m`).

        The heading at each interior node is that of the circle through it and its two
        neighbours, the arc lengths those of these circles; both are exact when the
        points lie on an arc spline of slowly varying curvature.

        Parameters
        ----------
        x_m, y_m : (n,) array_like
            Ground points along the spine [m], n >= 3, distinct.
        width_m : (n,) array_like or float
            Lane width [m].
        name : str, optional
            Road name.
        metadata : dict, optional
            Extra metadata.

        Returns
        -------
        Road
            A road whose nodes lie on the given points to the accuracy above.

        Raises
        ------
        RoadError
            On non-finite or repeated points, or fewer than 3 points.
        """
        x = np.asarray(x_m, dtype=float).ravel()
        y = np.asarray(y_m, dtype=float).ravel()
        if x.size < 3 or x.size != y.size:
            raise RoadError(f'from_xy needs >= 3 matching x, y points, got {x.size}, {y.size}')
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise RoadError('from_xy: the points contain NaN or inf; clean them first')
        dx, dy = np.diff(x), np.diff(y)
        chord = np.hypot(dx, dy)
        if np.any(chord <= 0.0):
            raise RoadError(f'from_xy: point {int(np.argmin(chord)) + 1} repeats its '
                            'predecessor; remove duplicate points')
        chord_dir = np.unwrap(np.arctan2(dy, dx))
        # On the circle through three points the chord directions are psi_i - k L_a / 2
        # and psi_i + k L_b / 2, so the length-weighted mean recovers psi_i.
        la, lb = chord[:-1], chord[1:]
        psi = np.empty(x.size)
        psi[1:-1] = (lb * chord_dir[:-1] + la * chord_dir[1:]) / (la + lb)
        psi[0] = 2.0 * chord_dir[0] - psi[1]
        psi[-1] = 2.0 * chord_dir[-1] - psi[-2]
        dpsi = np.diff(psi)
        ds = chord / _sinc(0.5 * dpsi)
        s = np.concatenate(([0.0], np.cumsum(ds)))
        widths = np.broadcast_to(np.asarray(width_m, dtype=np.float64), s.shape)
        return cls(s, psi, widths, float(x[0]), float(y[0]), name, dict(metadata or {}))


@dataclass(frozen=True, slots=True)
class Projection:
    """Foot of the perpendicular from points to a road spine.

    Attributes
    ----------
    s_m : ndarray
        Distance along the spine of the foot [m].
    lateral_error_m : ndarray
        Signed distance from the spine [m], positive to the left.
    road_heading_rad : ndarray
        Spine heading psi_t at the foot [rad].
    """

    s_m: FloatArray
    lateral_error_m: FloatArray
    road_heading_rad: FloatArray


def _nearest_on_segments(road: Road, seg: npt.NDArray[np.intp], qx: float | FloatArray,
                         qy: float | FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closest point on each segment in `seg` to the points (qx, qy), broadcast: (distance^2,
    s, signed error)."""
    s0 = road.s_m[seg]
    L = road.s_m[seg + 1] - s0
    k = road.curvature_1pm[seg]
    psi0 = road.heading_rad[seg]
    px, py = road.x_m[seg], road.y_m[seg]
    straight = np.abs(k * L) < 1e-9
    # straight segments: clamp the projection on the tangent
    t_line = np.clip((qx - px) * np.cos(psi0) + (qy - py) * np.sin(psi0), 0.0, L)
    # arcs: centre c = P_i + N_i / k, closest circle point along c->Q
    ks = np.where(straight, 1.0, k)
    cx = px - np.sin(psi0) / ks
    cy = py + np.cos(psi0) / ks
    dx, dy = qx - cx, qy - cy
    alpha = np.where(ks > 0.0, np.arctan2(dx, -dy), np.arctan2(-dx, dy))
    half = 0.5 * ks * L
    t_arc = np.clip((wrap_angle_rad(alpha - psi0 - half) + half) / ks, 0.0, L)
    t = np.where(straight, t_line, t_arc)
    dpsi = k * t
    chord = t * _sinc(0.5 * dpsi)
    mid = psi0 + 0.5 * dpsi
    fx, fy = px + chord * np.cos(mid), py + chord * np.sin(mid)
    heading = psi0 + dpsi
    ex, ey = qx - fx, qy - fy
    signed = -ex * np.sin(heading) + ey * np.cos(heading)
    return ex * ex + ey * ey, s0 + t, signed


def _window(road: Road, s_hint_m: float, window_m: float) -> tuple[int, int]:
    """Segments ``lo:hi`` that `project_point` searches around a hint (never empty)."""
    nseg = road.s_m.size - 1
    lo = int(np.searchsorted(road.s_m, s_hint_m - window_m, side='right')) - 1
    hi = int(np.searchsorted(road.s_m, s_hint_m + window_m, side='left'))
    lo, hi = max(lo, 0), min(max(hi, lo + 1), nseg)
    if hi <= lo:
        lo = min(lo, nseg - 1)
        hi = lo + 1
    return lo, hi


def project_point(road: Road, x_m: float, y_m: float, *, s_hint_m: float | None = None,
                  window_m: float = 60.0) -> Projection:
    """Exact perpendicular foot of one point on the road (Appendix C, any road).

    Parameters
    ----------
    road : Road
        The road.
    x_m, y_m : float
        Ground position [m].
    s_hint_m : float, optional
        Search only segments within `window_m` of this distance (use the previous foot
        when following a vehicle, so that a road passing near itself is not confused).
    window_m : float, optional
        Half-width of the search window [m].

    Returns
    -------
    Projection
        Scalar arrays (shape ``()``).
    """
    lo, hi = (0, road.s_m.size - 1) if s_hint_m is None else _window(road, s_hint_m, window_m)
    d2, s, e = _nearest_on_segments(road, np.arange(lo, hi), float(x_m), float(y_m))
    i = int(np.argmin(d2))
    return Projection(np.asarray(s[i]), np.asarray(e[i]), road.heading_at(s[i]))


_BLOCK = 128     # points projected at once by project_trajectory


def project_trajectory(road: Road, x_m: npt.ArrayLike, y_m: npt.ArrayLike, *,
                       s_start_m: float | None = None, window_m: float = 60.0) -> Projection:
    """Exact perpendicular feet of a trajectory, following it along the road.

    The result is that of `project_point` on each point in turn with the previous foot
    as its hint, to the bit. It is computed a block of points at a time over the union of
    their windows; a point whose nearest segment there lies outside its own window (a
    road passing near itself) and every later point of its block are redone one by one.

    Parameters
    ----------
    road : Road
        The road.
    x_m, y_m : (n,) array_like
        Successive ground positions [m] (a vehicle's path).
    s_start_m : float, optional
        Where to look for the first point; a global search when None.
    window_m : float, optional
        Each point is searched within this distance of the previous foot [m].

    Returns
    -------
    Projection
        Arrays of shape (n,).
    """
    x = np.asarray(x_m, dtype=float).ravel()
    y = np.asarray(y_m, dtype=float).ravel()
    s_out, e_out = np.empty(x.size), np.empty(x.size)
    hint = s_start_m
    i = 0
    while i < x.size:
        if hint is None:            # the first point without a hint: a global search
            p = project_point(road, x[i], y[i])
            s_out[i], e_out[i] = p.s_m, p.lateral_error_m
            hint, i = float(p.s_m), i + 1
            continue
        j = min(i + _BLOCK, x.size)
        travel = float(np.sum(np.hypot(np.diff(x[i - 1 if i else 0:j]),
                                       np.diff(y[i - 1 if i else 0:j]))))
        lo, _ = _window(road, hint - 2.0 * travel, window_m)
        _, hi = _window(road, hint + 2.0 * travel, window_m)
        seg = np.arange(lo, hi)
        d2, s, e = _nearest_on_segments(road, seg[None, :], x[i:j, None], y[i:j, None])
        best = np.argmin(d2, axis=1)
        rows = np.arange(j - i)
        s_blk, e_blk, seg_blk = s[rows, best], e[rows, best], seg[best]
        done = j - i
        for k in range(j - i):      # is each point's answer the one its own window gives?
            w_lo, w_hi = _window(road, hint, window_m)
            if not (lo <= w_lo and w_hi <= hi and w_lo <= seg_blk[k] < w_hi):
                done = k
                break
            hint = float(s_blk[k])
        s_out[i:i + done], e_out[i:i + done] = s_blk[:done], e_blk[:done]
        i += done
        if i < j:                   # redo this point alone, then block on from the next
            p = project_point(road, x[i], y[i], s_hint_m=hint, window_m=window_m)
            s_out[i], e_out[i] = p.s_m, p.lateral_error_m
            hint, i = float(p.s_m), i + 1
    return Projection(s_out, e_out, road.heading_at(s_out))
