# SPDX-License-Identifier: Apache-2.0
"""Triangle meshes as arrays: what the scene and the speedometer hand to the engine."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ['Mesh', 'concat', 'strip']

F32 = npt.NDArray[np.float32]
I32 = npt.NDArray[np.int32]


@dataclass(frozen=True)
class Mesh:
    """Vertices, per-vertex colours and triangles.

    Attributes
    ----------
    vertices : (n, 3) float32 ndarray
        Ground frame [m] (x, y to the left, z up), or screen units for 2-D overlays.
    colors : (n, 4) float32 ndarray
        RGBA in [0, 1].
    triangles : (m, 3) int32 ndarray
        Vertex indices.
    """

    vertices: F32
    colors: F32
    triangles: I32

    @property
    def n_triangles(self) -> int:
        """Number of triangles."""
        return int(self.triangles.shape[0])


def _empty() -> Mesh:
    return Mesh(np.zeros((0, 3), np.float32), np.zeros((0, 4), np.float32),
                np.zeros((0, 3), np.int32))


def concat(meshes: list[Mesh]) -> Mesh:
    """One mesh of several (indices shifted)."""
    meshes = [m for m in meshes if m.vertices.shape[0]]
    if not meshes:
        return _empty()
    offsets = np.cumsum([0] + [m.vertices.shape[0] for m in meshes[:-1]])
    return Mesh(np.concatenate([m.vertices for m in meshes]).astype(np.float32),
                np.concatenate([m.colors for m in meshes]).astype(np.float32),
                np.concatenate([m.triangles + o for m, o in zip(meshes, offsets)])
                .astype(np.int32))


def strip(left: npt.ArrayLike, right: npt.ArrayLike, color: tuple[float, ...]) -> Mesh:
    """A quad strip between two polylines of the same length.

    Parameters
    ----------
    left, right : (n, 3) array_like
        The strip's two edges, point k of one opposite point k of the other.
    color : tuple of float
        RGBA.

    Returns
    -------
    Mesh
        2 (n - 1) triangles.
    """
    a = np.asarray(left, dtype=np.float32)
    b = np.asarray(right, dtype=np.float32)
    n = a.shape[0]
    if n < 2:
        return _empty()
    verts = np.empty((2 * n, 3), np.float32)
    verts[0::2], verts[1::2] = a, b
    k = 2 * np.arange(n - 1, dtype=np.int32)[:, None]
    tris = np.concatenate([k + np.array([0, 1, 2], np.int32),
                           k + np.array([1, 3, 2], np.int32)])
    cols = np.broadcast_to(np.asarray(color, np.float32), (2 * n, 4)).copy()
    return Mesh(verts, cols, tris)
