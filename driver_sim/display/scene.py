# SPDX-License-Identifier: Apache-2.0
"""The road world of thesis section 2.1.5 as arrays, in chunks along the spine.

"The function was passed a 'spine' vector for the desired road centre line, from which the
function created a road whose left hand lane centre was defined by the spine vector. [...]
Each world included a road, verges, barriers, and trees of random height, to give visual
flow" (section 2.1.5; section 2.1.3: the growth rate of approaching trees is a speed cue).

Lateral offsets d are measured from the spine, positive to the left (ISO 8855), with the
local lane width W(s): the left lane spans [-W/2, W/2], the right lane [-3W/2, -W/2]; solid
edge lines at +W/2 and -3W/2, the dashed centre line at -W/2; verges beyond the edges, then
barriers, then trees. The world is cut into chunks of ``chunk_length_m`` so an engine draws
only those within view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from driver_sim.core.road import Road
from driver_sim.display.mesh import Mesh, concat, strip
from driver_sim.display.params import DisplayParams
from driver_sim.errors import RoadError

__all__ = ['COLORS', 'FLAT_LAYERS', 'LAYERS', 'MAX_ROAD_LENGTH_M', 'Scene', 'SceneChunk',
           'SceneLayout',
           'Trees', 'build_scene']

#: Layers of a chunk, in draw order. The flat ones (ground to lines) are drawn in this order
#: without depth test (coplanar layers z-fight in the software renderer); the rest are
#: depth-tested.
LAYERS = ('verge', 'road', 'lines', 'barrier', 'tree')
FLAT_LAYERS = ('verge', 'road', 'lines')

COLORS: dict[str, tuple[float, float, float, float]] = {
    'sky': (0.55, 0.72, 0.92, 1.0),
    'grass': (0.22, 0.45, 0.16, 1.0),
    'verge': (0.40, 0.55, 0.25, 1.0),
    'road': (0.33, 0.33, 0.35, 1.0),
    'line': (0.95, 0.95, 0.95, 1.0),
    'barrier': (0.75, 0.76, 0.78, 1.0),
    'post': (0.45, 0.45, 0.48, 1.0),
    'trunk': (0.38, 0.25, 0.13, 1.0),
    'crown': (0.10, 0.36, 0.12, 1.0),
}

#: Longest road a scene is built for [m] (the 24 km chapter-2 course fits 8 times).
MAX_ROAD_LENGTH_M = 200_000.0


@dataclass(frozen=True, slots=True)
class SceneLayout:
    """Cross-section of the world (not thesis values: the thesis gives none).

    Attributes
    ----------
    line_width_m, shoulder_m, verge_m : float
        Painted line width; tarmac beyond the edge lines; verge from there to the barrier.
    barrier_bottom_m, barrier_top_m, post_spacing_m : float
        Barrier rail heights and post spacing.
    dash_m, dash_period_m : float
        Centre-line dash length and period.
    tree_gap_m : (float, float)
        Trees stand this far beyond the barriers (uniform) [m].
    tree_height_m : (float, float)
        Tree heights (uniform: "trees of random height") [m].
    sample_m : float
        Spine sampling of the strips [m].
    margin_before_m, margin_after_m : float
        World drawn before the road's start and past its end (the spine runs on straight).
    """

    line_width_m: float = 0.15
    shoulder_m: float = 0.3
    verge_m: float = 3.0
    barrier_bottom_m: float = 0.45
    barrier_top_m: float = 0.8
    post_spacing_m: float = 4.0
    dash_m: float = 3.0
    dash_period_m: float = 12.0
    tree_gap_m: tuple[float, float] = (2.0, 25.0)
    tree_height_m: tuple[float, float] = (4.0, 16.0)
    sample_m: float = 2.0
    margin_before_m: float = 100.0
    margin_after_m: float = 1000.0


@dataclass(frozen=True)
class Trees:
    """Every tree of the world: spine distance, ground position, height [m]."""

    s_m: npt.NDArray[np.float64]
    x_m: npt.NDArray[np.float64]
    y_m: npt.NDArray[np.float64]
    height_m: npt.NDArray[np.float64]


@dataclass(frozen=True)
class SceneChunk:
    """The world between two spine distances: one mesh per layer of `LAYERS`."""

    index: int
    s0_m: float
    s1_m: float
    meshes: dict[str, Mesh]


class Scene:
    """The world of one road; chunk meshes are built when first asked for.

    Built by `build_scene`: the spine samples, dashes, posts and trees of the whole road
    are computed at once (vectorised); the triangles of a chunk only when it comes into
    view, so a 24 km course is ready as fast as a 4 km one.

    Attributes
    ----------
    road : Road
        The road it was built from.
    trees : Trees
        Every tree.
    chunk_length_m : float
        Length of each chunk [m].
    bounds_m : (n_chunks + 1,) ndarray
        Spine distances where the chunks begin and end, from ``s0 - margin_before_m``.
    """

    def __init__(self, road: Road, trees: Trees, chunk_length_m: float,
                 bounds_m: npt.NDArray[np.float64], build: Any, layout: SceneLayout) -> None:
        self.road, self.trees, self.chunk_length_m = road, trees, chunk_length_m
        self.bounds_m, self.layout = bounds_m, layout
        self._build = build
        self._cache: dict[int, SceneChunk] = {}

    @property
    def n_chunks(self) -> int:
        """Number of chunks."""
        return int(self.bounds_m.size - 1)

    def chunk(self, j: int) -> SceneChunk:
        """Chunk `j` (built on first use, then kept)."""
        got = self._cache.get(j)
        if got is None:
            if not 0 <= j < self.n_chunks:
                raise IndexError(f'chunk {j} of a scene of {self.n_chunks}')
            got = self._cache[j] = self._build(j)
        return got

    def visible(self, s_m: float, ahead_m: float, behind_m: float = 60.0) -> list[int]:
        """Indices of the chunks overlapping [s_m - behind_m, s_m + ahead_m]."""
        lo = int(np.searchsorted(self.bounds_m, s_m - behind_m, side='right')) - 1
        hi = int(np.searchsorted(self.bounds_m, s_m + ahead_m, side='left'))
        return list(range(max(lo, 0), min(hi, self.n_chunks)))


def _offset_points(road: Road, s: npt.NDArray[np.float64], d: npt.NDArray[np.float64],
                   z: float = 0.0) -> npt.NDArray[np.float64]:
    """Ground points at lateral offset d (left +) from the spine at s: (n, 3)."""
    x, y = road.position_at(s)
    psi = road.heading_at(s)
    return np.stack([x - d * np.sin(psi), y + d * np.cos(psi), np.full_like(s, z)], axis=1)


def _tree_meshes(x: npt.NDArray[np.float64], y: npt.NDArray[np.float64],
                 h: npt.NDArray[np.float64]) -> Mesh:
    """Trunks (4-sided prisms) and crowns (6-sided cones), one colour shade per face."""
    n = x.size
    if n == 0:
        return concat([])
    verts, cols, tris = [], [], []
    base = 0
    trunk_h, trunk_r, crown_r = 0.3 * h, 0.04 * h + 0.1, 0.28 * h
    for sides, kind in ((4, 'trunk'), (6, 'crown')):
        a = 2.0 * np.pi * np.arange(sides) / sides
        a0, a1 = a, np.roll(a, -1)
        shade = 0.75 + 0.25 * np.cos(a + 0.5 * (a1 - a0) - 0.8)       # fixed "sun"
        col = np.asarray(COLORS[kind][:3])
        if kind == 'trunk':
            r = trunk_r[:, None]
            bot = np.zeros((n, 1))
            top = trunk_h[:, None]
            # face k: 4 corners (a0 bottom, a1 bottom, a1 top, a0 top)
            px = np.stack([r * np.cos(a0), r * np.cos(a1), r * np.cos(a1), r * np.cos(a0)], 2)
            py = np.stack([r * np.sin(a0), r * np.sin(a1), r * np.sin(a1), r * np.sin(a0)], 2)
            pz = np.stack([bot + 0 * a0, bot + 0 * a1, top + 0 * a1, top + 0 * a0], 2)
            face_tris = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
        else:
            r = crown_r[:, None]
            bot = 0.25 * h[:, None]
            tip = h[:, None]
            zero = np.zeros((n, sides))
            px = np.stack([r * np.cos(a0), r * np.cos(a1), zero], 2)
            py = np.stack([r * np.sin(a0), r * np.sin(a1), zero], 2)
            pz = np.stack([bot + zero, bot + zero, tip + zero], 2)
            face_tris = np.array([[0, 1, 2]], np.int32)
        k = px.shape[2]                                  # corners per face
        v = np.stack([px + x[:, None, None], py + y[:, None, None], pz], 3).reshape(-1, 3)
        c = np.broadcast_to(np.concatenate([col * shade[:, None], np.ones((sides, 1))], 1)
                            [None, :, None, :], (n, sides, k, 4)).reshape(-1, 4)
        starts = base + k * np.arange(n * sides, dtype=np.int32)
        t = (starts[:, None, None] + face_tris[None]).reshape(-1, 3)
        verts.append(v)
        cols.append(c)
        tris.append(t)
        base += v.shape[0]
    return Mesh(np.concatenate(verts).astype(np.float32), np.concatenate(cols).astype(np.float32),
                np.concatenate(tris).astype(np.int32))


def _place_trees(road: Road, s0: float, s1: float, params: DisplayParams, layout: SceneLayout,
                 rng: np.random.Generator) -> Trees:
    """Trees on both sides, Poisson-spaced along the spine, random gap and height."""
    parts = []
    for side in (1.0, -1.0):
        n_max = int(1.5 * (s1 - s0) / params.tree_spacing_m) + 10
        s = s0 + np.cumsum(rng.exponential(params.tree_spacing_m, n_max))
        s = s[s < s1]
        gap = rng.uniform(*layout.tree_gap_m, n_max)[:s.size]
        height = rng.uniform(*layout.tree_height_m, n_max)[:s.size]
        w = road.width_at(s)
        edge = np.where(side > 0, 0.5 * w, -1.5 * w) + side * (layout.shoulder_m
                                                                + layout.verge_m)
        parts.append((s, edge + side * gap, height))
    s = np.concatenate([p[0] for p in parts])
    d = np.concatenate([p[1] for p in parts])
    h = np.concatenate([p[2] for p in parts])
    order = np.argsort(s, kind='stable')
    s, d, h = s[order], d[order], h[order]
    p = _offset_points(road, s, d)
    return Trees(s, p[:, 0], p[:, 1], h)


def _quads(c: npt.NDArray[np.float64], color: tuple[float, ...]) -> Mesh:
    """Quads from corners c: (n, 4, 3), corners in order around each quad."""
    n = c.shape[0]
    q = 4 * np.arange(n, dtype=np.int32)[:, None]
    tris = np.concatenate([q + np.array([0, 1, 2], np.int32), q + np.array([0, 2, 3], np.int32)])
    return Mesh(c.reshape(-1, 3).astype(np.float32),
                np.broadcast_to(np.asarray(color, np.float32), (4 * n, 4)).copy(), tris)


def _dashes(road: Road, start: float, end: float, layout: SceneLayout
            ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Corners (n, 4, 3) of every centre-line dash (at -W/2) and each dash's start s."""
    a = np.arange(math.ceil(start / layout.dash_period_m) * layout.dash_period_m, end,
                  layout.dash_period_m)
    b = np.minimum(a + layout.dash_m, end)
    lw = 0.5 * layout.line_width_m
    c = -0.5 * road.width_at(a)
    corners = np.stack([_offset_points(road, a, c + lw), _offset_points(road, b, c + lw),
                        _offset_points(road, b, c - lw), _offset_points(road, a, c - lw)], 1)
    return corners, a


def _posts(road: Road, start: float, end: float, d_of: Any, layout: SceneLayout
           ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Corners (n, 4, 3) of the barrier posts on both sides, and each post's s."""
    sp = np.arange(math.ceil(start / layout.post_spacing_m) * layout.post_spacing_m, end,
                   layout.post_spacing_m)
    out, ss = [], []
    for side in (1.0, -1.0):
        d = d_of(sp, side)
        lo = _offset_points(road, sp - 0.08, d)
        hi = _offset_points(road, sp + 0.08, d)
        top = layout.barrier_top_m
        out.append(np.stack([lo, hi, hi + [0, 0, top], lo + [0, 0, top]], 1))
        ss.append(sp)
    s = np.concatenate(ss)
    order = np.argsort(s, kind='stable')
    return np.concatenate(out)[order], s[order]


def build_scene(road: Road, params: DisplayParams, *, rng: np.random.Generator,
                layout: SceneLayout = SceneLayout()) -> Scene:
    """Build the world of `road` (section 2.1.5), cut into chunks.

    Parameters
    ----------
    road : Road
        The road; its spine is the centre of the left lane, W its width.
    params : DisplayParams
        ``chunk_length_m`` and ``tree_spacing_m`` are used.
    rng : numpy.random.Generator
        Places the trees: seed it from the trial's road seed, so the same trial looks the
        same every time.
    layout : SceneLayout, optional
        Cross-section.

    Returns
    -------
    Scene
        Its chunks are built on first use (`Scene.chunk`).

    Raises
    ------
    RoadError
        If the road is longer than `MAX_ROAD_LENGTH_M`.
    """
    if not road.length_m <= MAX_ROAD_LENGTH_M:
        raise RoadError(f'road {road.name!r} is {road.length_m:.0f} m long; the display builds '
                        f'roads of at most {MAX_ROAD_LENGTH_M:.0f} m: split the session')
    start = float(road.s_m[0]) - layout.margin_before_m
    chunk_m = params.chunk_length_m
    n_chunks = int(math.ceil((float(road.s_m[-1]) + layout.margin_after_m - start) / chunk_m))
    end = start + n_chunks * chunk_m
    per = max(int(math.ceil(chunk_m / layout.sample_m)), 1)       # samples per chunk
    s = np.linspace(start, end, n_chunks * per + 1)
    x, y = road.position_at(s)
    psi = road.heading_at(s)
    nx, ny = -np.sin(psi), np.cos(psi)
    w = road.width_at(s)
    out = layout.shoulder_m
    lw = 0.5 * layout.line_width_m
    left_edge, right_edge = 0.5 * w, -1.5 * w

    def at(d: npt.NDArray[np.float64], z: float = 0.0) -> npt.NDArray[np.float64]:
        return np.stack([x + d * nx, y + d * ny, np.full_like(s, z)], 1)

    def barrier_d(sq: npt.NDArray[np.float64], side: float) -> npt.NDArray[np.float64]:
        wq = road.width_at(sq)
        return np.where(side > 0, 0.5 * wq, -1.5 * wq) + side * (out + layout.verge_m)

    lb, rb = left_edge + out + layout.verge_m, right_edge - out - layout.verge_m
    edges = {  # layer -> list of (left polyline, right polyline, colour)
        'verge': [(at(left_edge + out), at(lb), COLORS['verge']),
                  (at(right_edge - out), at(rb), COLORS['verge'])],
        'road': [(at(left_edge + out), at(right_edge - out), COLORS['road'])],
        'lines': [(at(e + lw), at(e - lw), COLORS['line']) for e in (left_edge, right_edge)],
        'barrier': [(at(d, layout.barrier_top_m), at(d, layout.barrier_bottom_m),
                     COLORS['barrier']) for d in (lb, rb)],
    }
    dash_c, dash_s = _dashes(road, start, end, layout)
    post_c, post_s = _posts(road, start, end, barrier_d, layout)
    trees = _place_trees(road, start, end, params, layout, rng)
    bounds = np.asarray(start + chunk_m * np.arange(n_chunks + 1), dtype=np.float64)
    dash_i, post_i, tree_i = (np.searchsorted(v, bounds) for v in (dash_s, post_s, trees.s_m))

    def build(j: int) -> SceneChunk:
        sl = slice(j * per, (j + 1) * per + 1)
        meshes = {layer: [strip(a[sl], b[sl], col) for a, b, col in parts]
                  for layer, parts in edges.items()}
        meshes['lines'].append(_quads(dash_c[dash_i[j]:dash_i[j + 1]], COLORS['line']))
        meshes['barrier'].append(_quads(post_c[post_i[j]:post_i[j + 1]], COLORS['post']))
        a, b = tree_i[j], tree_i[j + 1]
        tree = _tree_meshes(trees.x_m[a:b], trees.y_m[a:b], trees.height_m[a:b])
        return SceneChunk(j, float(bounds[j]), float(bounds[j + 1]),
                          {**{k: concat(v) for k, v in meshes.items()}, 'tree': tree})

    return Scene(road, trees, chunk_m, bounds, build, layout)
