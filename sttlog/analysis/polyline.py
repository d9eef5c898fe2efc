"""Distance of points to a polyline (m): the flown positions' deviation from a planned path.

Exact (the nearest point of every segment), and fast without a spatial index: the segments
are taken in blocks of :data:`BLOCK` with their bounding boxes, and a block is searched only
if its box is nearer than the best distance found so far. Each point starts from the block
where the previous point's nearest segment was, so along a flown track (the points in time
order, the path beside them) almost every other block is skipped by its box.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sttlog.jit import njit

FloatArray = NDArray[np.float64]

#: Segments per bounding box.
BLOCK = 16


@njit(cache=True, nogil=True)
def _segment_d2(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Squared distance of (px, py) to the segment [a, b]."""
    dx = bx - ax
    dy = by - ay
    den = dx * dx + dy * dy
    t = 0.0
    if den > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / den
        t = min(max(t, 0.0), 1.0)
    fx = ax + t * dx - px
    fy = ay + t * dy - py
    return fx * fx + fy * fy


@njit(cache=True, nogil=True)
def _distances(pts: FloatArray, verts: FloatArray, block: int) -> FloatArray:
    n = pts.shape[0]
    m = verts.shape[0]
    out = np.empty(n)
    if m == 1:
        for i in range(n):
            out[i] = math.hypot(pts[i, 0] - verts[0, 0], pts[i, 1] - verts[0, 1])
        return out
    nseg = m - 1
    nb = (nseg + block - 1) // block
    box = np.empty((nb, 4))  # xmin, xmax, ymin, ymax of each block's segments
    for b in range(nb):
        lo = b * block
        hi = min(lo + block, nseg)
        x0 = verts[lo, 0]
        x1 = x0
        y0 = verts[lo, 1]
        y1 = y0
        for j in range(lo + 1, hi + 1):
            x0 = min(x0, verts[j, 0])
            x1 = max(x1, verts[j, 0])
            y0 = min(y0, verts[j, 1])
            y1 = max(y1, verts[j, 1])
        box[b, 0] = x0
        box[b, 1] = x1
        box[b, 2] = y0
        box[b, 3] = y1
    start = 0
    for i in range(n):
        px = pts[i, 0]
        py = pts[i, 1]
        best = math.inf
        arg = start
        for step in range(nb):
            b = (start + step) % nb
            dx = max(box[b, 0] - px, 0.0, px - box[b, 1])
            dy = max(box[b, 2] - py, 0.0, py - box[b, 3])
            if dx * dx + dy * dy >= best:
                continue
            hi = min(b * block + block, nseg)
            for j in range(b * block, hi):
                d2 = _segment_d2(px, py, verts[j, 0], verts[j, 1], verts[j + 1, 0],
                                 verts[j + 1, 1])
                if d2 < best:
                    best = d2
                    arg = b
        start = arg
        out[i] = math.sqrt(best)
    return out


def distances_to_polyline(points: FloatArray, vertices: FloatArray) -> FloatArray:
    """Distance (m) of each point to the polyline through ``vertices``.

    Parameters
    ----------
    points : (n, 2) m, finite; any planar frame (the paper's x north, y east here).
    vertices : (m, 2) m, m >= 1, finite, in the same frame.

    Returns
    -------
    (n,) m, the distance to the nearest point of the polyline's segments (to the one
    vertex when m = 1).
    """
    p = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    v = np.ascontiguousarray(vertices, dtype=float).reshape(-1, 2)
    if len(v) == 0:
        raise ValueError("distances_to_polyline: the polyline has no vertex")
    return np.asarray(_distances(p, v, BLOCK))
