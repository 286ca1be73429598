"""Path Finder (the paper's Table I): greedy descent of diffusion distance to a goal.

From the start index, repeatedly move to the neighbour (a point within ``radius`` of the current
one) with the smallest ``||row_g(H) - row_j(H)||^2`` until the goal is reached. Table I as written
can cycle or stall; here a point is never revisited, the walk stops after at most ``n`` steps, and a
failure is reported explicitly with the partial path.

With ``backtrack=True`` the descent becomes a greedy best-first search on the same distance: the
next point is the unvisited neighbour of *any* visited point that is closest to the goal, and the
path is read back through the points' parents. Where Table I's walk descends strictly it picks
exactly the same points; where it would stall in a local minimum of the diffusion distance, the
search backs out of it, so it finds a path whenever the goal is connected to the start.

Distances closer than ``TIE_REL`` of the largest distance to the goal count as equal, and a tie
goes to the lower point index. Symmetric grids (a goal straight ahead in open space) give exact
ties, which the computed distances break at the level of rounding; the rule makes the path the
same whichever eigensolver, BLAS build or order of summation produced the coordinates (they agree
to ~1e-12 of the largest distance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ddm_mujoco.core.kernel import pairs_within

DEFAULT_RADIUS = 2.0  # m, the paper's neighbour circle
TIE_REL = 1e-9  # distances closer than this share of the largest are a tie (the lower index wins)


class PathNotFoundError(RuntimeError):
    """The greedy walk could not reach the goal; ``path`` is the partial path walked."""

    def __init__(self, reason: str, path: list[int]):
        super().__init__(f"no path to the goal: {reason} (after {len(path)} points)")
        self.reason = reason
        self.path = path


@dataclass(frozen=True)
class PathResult:
    """What the Path Finder found: the path's point indices and whether it reached the goal."""

    path: list[int]  # indices into the points, start first
    success: bool
    reason: str  # "" on success
    uphill_steps: int  # moves that increased the diffusion distance to the goal


def _check_index(name: str, value, n: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} index must be an integer, got {value!r}")
    if not 0 <= int(value) < n:
        raise ValueError(f"{name} index {value} out of range for {n} points")
    return int(value)


def find_path(
    points: np.ndarray,
    H: np.ndarray,
    start: int,
    goal: int,
    radius: float = DEFAULT_RADIUS,
    *,
    backtrack: bool = False,
) -> PathResult:
    """Greedy diffusion-distance descent from ``start`` to ``goal``; never raises on failure."""
    pts = np.asarray(points, dtype=float)
    H = np.asarray(H, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2), got {pts.shape}")
    n = pts.shape[0]
    if H.ndim != 2 or H.shape[0] != n:
        raise ValueError(f"H must have one row per point ({n}), got shape {H.shape}")
    s = _check_index("start", start, n)
    g = _check_index("goal", goal, n)
    if not np.isfinite(radius) or radius <= 0:
        raise ValueError(f"neighbour radius must be > 0, got {radius!r}")
    dist = np.sum((H - H[g]) ** 2, axis=1)  # eq. (10) to the goal, for every point
    tie = TIE_REL * float(dist.max())
    if n == 1:
        return PathResult([s], True, "", 0)
    indptr, nbrs = _links(n, *pairs_within(pts, radius))
    if backtrack:
        path, reached = _best_first(indptr, nbrs, dist, s, g, tie)
        reason = "" if reached else "the goal is not connected to the start"
    else:
        path, reached = _descend(indptr, nbrs, dist, s, g, tie)
        reason = "" if reached else "dead end: every neighbour already visited"
    uphill = int(np.sum(np.diff(dist[path]) > tie))
    return PathResult(path.tolist(), reached, reason, uphill)


@njit(cache=True)
def _links(n: int, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The neighbours of every point (both ways of each pair) in compressed rows: point p's are
    ``nbrs[indptr[p] : indptr[p + 1]]``."""
    indptr = np.zeros(n + 1, dtype=np.intp)
    for k in range(i.size):
        indptr[i[k] + 1] += 1
        indptr[j[k] + 1] += 1
    for p in range(n):
        indptr[p + 1] += indptr[p]
    fill = indptr[:-1].copy()
    nbrs = np.empty(2 * i.size, dtype=np.intp)
    for k in range(i.size):
        nbrs[fill[i[k]]] = j[k]
        fill[i[k]] += 1
        nbrs[fill[j[k]]] = i[k]
        fill[j[k]] += 1
    return indptr, nbrs


@njit(cache=True)
def _descend(indptr, nbrs, dist, s: int, g: int, tie: float) -> tuple[np.ndarray, bool]:
    """Table I's walk: (the path, whether it reached the goal; else it met a dead end). It never
    revisits a point, so it ends within n steps."""
    n = dist.size
    visited = np.zeros(n, dtype=np.bool_)
    visited[s] = True
    path = np.empty(n, dtype=np.intp)
    path[0] = s
    steps = 1
    i = s
    while i != g:
        best = np.inf
        for q in range(indptr[i], indptr[i + 1]):
            v = nbrs[q]
            if not visited[v] and dist[v] < best:
                best = dist[v]
        if best == np.inf:
            return path[:steps], False
        j = n
        for q in range(indptr[i], indptr[i + 1]):  # the lowest index within the tie
            v = nbrs[q]
            if not visited[v] and dist[v] <= best + tie and v < j:
                j = v
        visited[j] = True
        path[steps] = j
        steps += 1
        i = j
    return path[:steps], True


@njit(cache=True)
def _best_first(indptr, nbrs, dist, s: int, g: int, tie: float) -> tuple[np.ndarray, bool]:
    """Greedy best-first search on the distance: (the path, whether it reached the goal). The
    next point is the open one nearest the goal, the lowest index among those within ``tie`` of
    the nearest; a point's parent is the point it was first seen from."""
    n = dist.size
    parent = np.full(n, -1, dtype=np.intp)
    seen = np.zeros(n, dtype=np.bool_)
    seen[s] = True
    frontier = np.empty(n, dtype=np.intp)  # the open points
    frontier[0] = s
    size = 1
    best = s  # the visited point closest to the goal, for the partial path on failure
    reached = False
    while size:
        dmin = np.inf
        for q in range(size):
            if dist[frontier[q]] < dmin:
                dmin = dist[frontier[q]]
        at = -1
        for q in range(size):
            v = frontier[q]
            if dist[v] <= dmin + tie and (at < 0 or v < frontier[at]):
                at = q
        i = frontier[at]
        size -= 1
        frontier[at] = frontier[size]
        if dist[i] < dist[best] - tie:
            best = i
        if i == g:
            reached = True
            break
        for q in range(indptr[i], indptr[i + 1]):
            v = nbrs[q]
            if not seen[v]:
                seen[v] = True
                parent[v] = i
                frontier[size] = v
                size += 1
    end = g if reached else best
    count = 1
    v = end
    while v != s:
        v = parent[v]
        count += 1
    path = np.empty(count, dtype=np.intp)
    v = end
    for q in range(count - 1, -1, -1):
        path[q] = v
        v = parent[v]
    return path, reached


def greedy_path(
    points: np.ndarray, H: np.ndarray, start: int, goal: int, radius: float = DEFAULT_RADIUS
) -> list[int]:
    """The local path as point indices; raises :class:`PathNotFoundError` with the partial path."""
    res = find_path(points, H, start, goal, radius)
    if not res.success:
        raise PathNotFoundError(res.reason, res.path)
    return res.path
