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

import heapq
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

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
    tree: cKDTree | None = None,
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
    tree = cKDTree(pts) if tree is None else tree
    if backtrack:
        return _best_first(pts, dist, s, g, radius, tree, tie)
    visited = np.zeros(n, dtype=bool)
    visited[s] = True
    path = [s]
    uphill = 0
    i = s
    while i != g:
        if len(path) > n:  # cannot happen without revisits; kept as a hard bound
            return PathResult(path, False, "step limit reached", uphill)
        nb = np.asarray(tree.query_ball_point(pts[i], radius), dtype=np.intp)
        nb = nb[~visited[nb]]
        if nb.size == 0:
            return PathResult(path, False, "dead end: every neighbour already visited", uphill)
        d = dist[nb]
        j = int(nb[d <= d.min() + tie].min())
        if dist[j] > dist[i] + tie:
            uphill += 1
        visited[j] = True
        path.append(j)
        i = j
    return PathResult(path, True, "", uphill)


def _pop_lowest(heap: list[tuple[float, int]], tie: float) -> int:
    """Take from ``heap`` the point nearest the goal, the lowest index among those within ``tie``
    of the nearest."""
    d0, i = heapq.heappop(heap)
    if not heap or heap[0][0] > d0 + tie:
        return i
    near = [(d0, i)]
    while heap and heap[0][0] <= d0 + tie:
        near.append(heapq.heappop(heap))
    near.sort(key=lambda e: e[1])
    for e in near[1:]:
        heapq.heappush(heap, e)
    return near[0][1]


def _best_first(
    pts, dist, s: int, g: int, radius: float, tree: cKDTree, tie: float = 0.0
) -> PathResult:
    parent = np.full(len(pts), -1, dtype=np.intp)
    seen = np.zeros(len(pts), dtype=bool)
    seen[s] = True
    heap = [(float(dist[s]), s)]
    best = s  # the visited point closest to the goal, for the partial path on failure
    while heap:
        i = _pop_lowest(heap, tie)
        if dist[i] < dist[best] - tie:
            best = i
        if i == g:
            break
        nb = np.asarray(tree.query_ball_point(pts[i], radius), dtype=np.intp)
        nb = nb[~seen[nb]]
        seen[nb] = True
        parent[nb] = i
        for j in nb:
            heapq.heappush(heap, (float(dist[j]), int(j)))
    end = g if seen[g] else best
    path = [end]
    while path[-1] != s:
        path.append(int(parent[path[-1]]))
    path.reverse()
    uphill = int(np.sum(np.diff(dist[path]) > tie))
    if end != g:
        return PathResult(path, False, "the goal is not connected to the start", uphill)
    return PathResult(path, True, "", uphill)


def greedy_path(
    points: np.ndarray, H: np.ndarray, start: int, goal: int, radius: float = DEFAULT_RADIUS
) -> list[int]:
    """The local path as point indices; raises :class:`PathNotFoundError` with the partial path."""
    res = find_path(points, H, start, goal, radius)
    if not res.success:
        raise PathNotFoundError(res.reason, res.path)
    return res.path
