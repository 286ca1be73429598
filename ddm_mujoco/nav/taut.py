"""A local path pulled taut within the grid it was found on.

The Path Finder walks from lattice point to lattice point, and the diffusion distance it descends
keeps its walk in the middle of the free space: around a person or a post it bends wide, and along
a row of the lattice it zigzags. :func:`taut` keeps the walk's way through the grid (the same side
of every hole) and joins each vertex straight to the farthest later vertex that a straight segment
reaches without leaving the grid, as a string pulled tight along the walk would: every sample of the
segment lies within ``INSIDE`` cells of a grid point (the grid is where the robot may be: seen,
free, and off the movers' predictions at the time it gets there) and keeps ``clearance`` from every
given hit.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# a point is inside the grid within this many cells of a grid point (a lattice cell's centre lies
# 0.71 cells from its corners)
INSIDE = 0.75
SAMPLE = 0.25  # cells between the samples of a segment


def fan_clearance(p0: np.ndarray, ends: np.ndarray, hits: np.ndarray) -> np.ndarray:
    """(K,): m from the nearest of ``hits`` (M >= 1, 2) to each segment from ``p0`` to ``ends``
    (K, 2)."""
    rel, d = hits - p0, ends - p0  # (M, 2), (K, 2)
    u = np.clip((rel @ d.T) / np.maximum(np.sum(d * d, axis=1), 1e-12), 0.0, 1.0)  # (M, K)
    gap = np.hypot(rel[:, None, 0] - u * d[None, :, 0], rel[:, None, 1] - u * d[None, :, 1])
    return gap.min(axis=0)


def _segments_inside(
    a: np.ndarray,
    ends: np.ndarray,
    tree: cKDTree,
    cell: float,
    hits: np.ndarray,
    clearance: float,
) -> np.ndarray:
    """(K,) bool: which segments from ``a`` to ``ends`` (K, 2) stay inside the grid of ``tree``
    and ``clearance`` m from every one of ``hits`` (M, 2)."""
    d = ends - a
    length = np.hypot(d[:, 0], d[:, 1])
    n = np.maximum(np.ceil(length / (SAMPLE * cell)).astype(int), 1)
    first = np.cumsum(n) - n
    who = np.repeat(np.arange(len(ends)), n)
    u = (np.arange(int(n.sum())) - np.repeat(first, n) + 1.0) / np.repeat(n, n)  # (0, 1]
    samples = a + u[:, None] * d[who]
    gap, _ = tree.query(samples, k=1, distance_upper_bound=INSIDE * cell)
    ok = ~np.logical_or.reduceat(~np.isfinite(gap), first)
    if len(hits) and ok.any():
        ok &= fan_clearance(a, ends, hits) >= clearance
    return ok


def taut(
    path: np.ndarray,
    grid: np.ndarray,
    cell: float,
    hits: np.ndarray,
    clearance: float,
) -> np.ndarray:
    """``path`` (k, 2), m, its first vertex the robot, pulled taut within ``grid`` (n, 2), the
    points of a lattice of ``cell`` m (passage points of a finer one among them): from each
    vertex on, straight to the farthest later vertex whose segment stays inside the grid and
    ``clearance`` m from every one of ``hits`` (M, 2); the next vertex where none does. The
    result's vertices are the path's, in order, first and last kept."""
    path = np.asarray(path, dtype=float)
    if not cell > 0 or not clearance >= 0:
        raise ValueError(f"taut: cell must be > 0 and clearance >= 0, got {cell!r}, {clearance!r}")
    if len(path) < 3:
        return path
    hits = np.asarray(hits, dtype=float).reshape(-1, 2)
    lo, hi = path.min(axis=0) - clearance, path.max(axis=0) + clearance
    hits = hits[np.all((hits >= lo) & (hits <= hi), axis=1)]
    tree = cKDTree(grid)
    keep = [0]
    i, last = 0, len(path) - 1
    while i < last:
        j = i + 1
        if last > i + 1:
            # the whole rest in one segment first (open space: one query), else every candidate
            if _segments_inside(path[i], path[last:], tree, cell, hits, clearance)[0]:
                j = last
            else:
                cand = np.arange(i + 2, last)
                ok = _segments_inside(path[i], path[cand], tree, cell, hits, clearance)
                if ok.any():
                    j = int(cand[np.flatnonzero(ok)[-1]])
        keep.append(j)
        i = j
    return path[keep]
