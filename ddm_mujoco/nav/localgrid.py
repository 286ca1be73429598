"""Grid & Goal (the paper's III.A, Fig. 2): the local grid from one lidar scan, and the local goal.

Grid points lie on a world-aligned lattice (successive cycles share points) within the perception
range, in line of sight (closer than the beam in their direction, the two nearest beams taken), and
farther than ``inflation`` from every beam hit. Beams with invalid readings make their direction
unknown: no point is taken there. The robot's own position is point 0 (the start), and only the
component connected to it is kept.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numba import njit
from scipy import ndimage
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from ddm_mujoco.nav.lattice import LINK, Lattice, beams, seen_free_kernel
from ddm_mujoco.world.lidar import Scan

GOAL_ROUTE_WEIGHT = 1.0  # m of progress along the route worth 1 m of distance from it


@dataclass(frozen=True)
class LocalGrid:
    """Grid & Goal's result: the free lattice points around the robot and the local goal among
    them."""

    points: np.ndarray  # (n, 2) world coordinates, m; row 0 is the robot
    goal: int  # index of the local goal (0 when the grid has only the robot)
    goal_is_destination: bool
    # the goal's route progress less its distance from the route (m; inf at the destination,
    # -inf with no goal): how far on the goal leads
    score: float = float("-inf")
    refined: int = 0  # passage points of a finer lattice among ``points`` (> 0: a mixed lattice)


@dataclass(frozen=True)
class RouteTrack:
    """The global path with cumulative arc length, for projections."""

    points: np.ndarray  # (m, 2)
    s: np.ndarray  # (m,) arc length at each point, m

    @staticmethod
    def of(points: np.ndarray) -> RouteTrack:
        """The route through ``points`` (m) with its arc lengths."""
        p = np.asarray(points, dtype=float)
        seg = np.hypot(*np.diff(p, axis=0).T) if len(p) > 1 else np.zeros(0)
        return RouteTrack(p, np.concatenate([[0.0], np.cumsum(seg)]))

    @property
    def length(self) -> float:
        """m, the route's length."""
        return float(self.s[-1])

    def point_at(self, s) -> np.ndarray:
        """The route's point(s) at arc length(s) ``s`` (m; clamped to the route): (2,) or (N, 2)."""
        s = np.asarray(s, dtype=float)
        return np.stack(
            [np.interp(s, self.s, self.points[:, 0]), np.interp(s, self.s, self.points[:, 1])],
            axis=-1,
        )

    @cached_property
    def _segments(self) -> tuple[np.ndarray, ...]:
        """Each segment's start x, y, its extent x, y and its squared length (m, m^2; computed
        once: every cycle projects onto the same route)."""
        a = self.points[:-1]
        ab = self.points[1:] - a
        L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
        return a[:, 0].copy(), a[:, 1].copy(), ab[:, 0].copy(), ab[:, 1].copy(), L2

    def project(self, xy: np.ndarray, s_min: float = -np.inf, s_max: float = np.inf):
        """Distance to the route and arc length of the closest point, for each of ``xy`` (N, 2),
        using only the part of the route with s in [s_min, s_max]."""
        xy = np.atleast_2d(xy)
        # the segments that reach into [s_min, s_max] (s is sorted: one run of them), else all
        lo = int(np.searchsorted(self.s[1:], s_min, side="left"))
        hi = int(np.searchsorted(self.s[:-1], s_max, side="right"))
        keep = slice(lo, hi) if lo < hi else slice(None)
        ax, ay, abx, aby, L2 = (v[keep] for v in self._segments)
        s0 = self.s[:-1][keep]
        if not len(ax):
            raise ValueError("a route of one point has no segments to project onto")
        xy = np.ascontiguousarray(xy, dtype=float)
        d, s = np.empty(len(xy)), np.empty(len(xy))
        _project(xy, ax, ay, abx, aby, L2, s0, d, s)
        return d, s


@njit(cache=True)
def _project(xy, ax, ay, abx, aby, L2, s0, d, s):
    """RouteTrack.project's loop: for each point of ``xy`` its distance ``d`` to the nearest of
    the segments (start ``ax``, ``ay``, extent ``abx``, ``aby``, squared length ``L2``, arc length
    ``s0`` at the start) and its arc length ``s`` there; the first segment where distances tie.
    Distances are ``hypot``'s, evaluated only on the segments whose squared distance is within a
    relative 1e-9 of the least (no other can be nearest)."""
    m = len(ax)
    u, ex, ey, q = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for p in range(len(xy)):
        x, y = xy[p, 0], xy[p, 1]
        least = np.inf
        for k in range(m):
            t = ((x - ax[k]) * abx[k] + (y - ay[k]) * aby[k]) / L2[k]
            t = min(max(t, 0.0), 1.0)
            u[k] = t
            ex[k] = x - (ax[k] + t * abx[k])
            ey[k] = y - (ay[k] + t * aby[k])
            q[k] = ex[k] * ex[k] + ey[k] * ey[k]
            least = min(least, q[k])
        best, h = 0, np.inf
        for k in range(m):
            if q[k] <= least * (1.0 + 1e-9):
                hk = np.hypot(ex[k], ey[k])
                if hk < h:
                    best, h = k, hk
        d[p] = h
        s[p] = s0[best] + u[best] * np.sqrt(L2[best])


def scan_points(scan: Scan) -> np.ndarray:
    """World coordinates of the beam hits (the scan's own read-only array)."""
    return scan.hit_points


def past_movers(scan: Scan, own: np.ndarray) -> Scan:
    """``scan`` as the grid's sight test reads it when the hits ``own`` (a bool per hit) are
    tracked movers': each of their beams reads as far as the nearer of the first beams on either
    side that hit no mover (never shorter than its own reading), so that the shadow a person casts
    counts as seen where the space around it is. An invalid neighbour keeps the beam's own
    reading."""
    through = np.zeros(len(scan.ranges), dtype=bool)
    through[np.flatnonzero(scan.hit)[own]] = True
    clear = np.flatnonzero(~through)
    if not through.any() or not len(clear):
        return scan
    seen = scan.seen_ranges
    b = np.flatnonzero(through)
    k = np.searchsorted(clear, b)  # the first clear beam after each shadowed one
    if scan.full_ring:
        right, left = clear[k % len(clear)], clear[k - 1]  # wrapping round the ring
    else:
        right = clear[np.minimum(k, len(clear) - 1)]
        left = clear[np.maximum(k - 1, 0)]
        right = np.where(right < b, left, right)  # no clear beam after: the one before only
        left = np.where(left > b, right, left)
    reach = np.minimum(seen[left], seen[right])
    ranges = scan.ranges.copy()
    ranges[b] = np.maximum(ranges[b], reach)
    return replace(scan, ranges=ranges)


def seen_free(scan: Scan, xy: np.ndarray, reach: float = np.inf):
    """For points ``xy`` (N, 2): their distance from the lidar, and how far the scan saw free
    space toward them (the shorter of the two beams around their bearing; -inf where a beam is
    invalid, the bearing is outside the field of view or the point is farther than ``reach``,
    m)."""
    xy = np.ascontiguousarray(xy, dtype=float).reshape(-1, 2)
    dist, free = np.empty(len(xy)), np.empty(len(xy))
    seen_free_kernel(xy, *beams(scan), float(reach), dist, free)
    return dist, free


def newly_occupied(hits: np.ndarray, before: Scan, tol: float = 0.3) -> np.ndarray:
    """Which hits lie where an earlier scan saw free space (in its line of sight, ``tol`` m short
    of its beam's reading): something moved there. Walls and static obstacles stay occupied and
    newly revealed surfaces were hidden before, so neither is flagged."""
    if not len(hits):
        return np.zeros(0, dtype=bool)
    dist, free = seen_free(before, hits)
    return (dist < free - tol) & (dist < before.max_range)


class ScanHistory:
    """Earlier scans, for telling moving hits apart: ``push(scan)`` keeps it and returns the newest
    scan at least ``window`` seconds older (None until there is one). With ``early`` (s): until
    there is one, the oldest scan at least ``early`` s older (the first scans of an episode)."""

    def __init__(self, window: float, early: float | None = None):
        self.window = window
        self.early = early
        self._scans: deque[Scan] = deque()  # oldest first

    def push(self, scan: Scan) -> Scan | None:
        """Keep ``scan``; the scan of about one motion window earlier (None before there is one,
        or, with ``early``, before there is one that old)."""
        h = self._scans
        h.append(scan)
        while len(h) > 1 and scan.time - h[1].time >= self.window:
            h.popleft()
        age = scan.time - h[0].time
        if age >= self.window or (self.early is not None and age >= self.early - 1e-9):
            return h[0]
        return None


def build_grid(
    scan: Scan,
    pose,
    route: RouteTrack,
    s_robot: float,
    destination,
    *,
    resolution: float,
    perception: float,
    inflation: float,
    moving_margin: float = 0.0,
    before: Scan | None = None,
    memory: np.ndarray | None = None,
    blocked=None,
    walls: np.ndarray | None = None,
    refine: int = 0,
    own: np.ndarray | None = None,
    own_inflation: float = 0.0,
    sight: Scan | None = None,
) -> LocalGrid:
    """The local grid and goal. With ``before`` (an earlier scan) and ``moving_margin`` > 0, hits
    where ``before`` saw free space (moving obstacles) are kept ``moving_margin`` m farther away.
    ``memory`` (M, 2): obstacle points remembered from earlier scans, kept ``inflation`` away too
    (they matter where this scan does not look: behind the robot, in shadows). ``blocked(points,
    path_length)``: a further test on the connected grid given each point's shortest grid-path
    length from the robot (m); the points it flags are dropped (predicted obstacle positions).
    ``walls`` (K, 2): obstacle points the route is known to avoid (the ``mapping`` route's mapped
    cells with the scan's hits, or the prior map's walls); a goal candidate whose straight line to
    its route point crosses one of them is progress measured through a wall and is passed over.
    ``refine`` > 0 adds the points of a lattice ``2^refine`` times finer along the middle of every
    passage narrower than the lattice can follow (:func:`passage_points`: doorways, gaps between
    obstacles), so that a gap the robot fits through keeps connected grid points. ``sight``: the
    scan as the line-of-sight test reads it (:func:`past_movers`; default ``scan``)."""
    x, y, _ = pose
    res = resolution
    lat = Lattice.around(x, y, res, perception)
    sight = scan if sight is None else sight  # what the line-of-sight tests read
    keep = lat.in_sight(sight, perception)  # in range and in line of sight
    hits = scan_points(scan)
    if own is not None and own.any():
        if own_inflation > 0 and keep.any():
            keep &= ~lat.near(hits[own], own_inflation)
        hits = hits[~own]
    blockers = hits if memory is None or not len(memory) else np.vstack([hits, memory])
    if len(blockers) and keep.any():
        keep &= ~lat.near(blockers, inflation)
    refined, F = 0, np.zeros((0, 2))
    if refine > 0 and len(blockers):
        F = passage_points(blockers, (x, y), perception, res, res / 2**refine, inflation)
        if len(F):
            fd, ff = seen_free(sight, F)
            F = F[fd < ff]
            refined = len(F)
    if moving_margin > 0 and before is not None and len(hits) and (keep.any() or len(F)):
        movers = hits[newly_occupied(hits, before)]  # moving hits no track accounts for
        if len(movers):
            keep &= ~lat.near(movers, inflation + moving_margin)
            if len(F):
                dmin, _ = cKDTree(movers).query(F, k=1)
                F = F[dmin > inflation + moving_margin]
    hits = hits if len(hits) else np.zeros((0, 2))
    # Keep the component connected to the robot (8-neighbour lattice links).
    if refined == 0:  # the lattice image (the grid-path lengths give the component too)
        if blocked is None:
            pts = lat.connected(keep, x, y)
        else:
            pts, length = lat.path_lengths(keep, x, y)
    else:  # a mixed lattice: the links' graph
        pts = lat.centres(np.flatnonzero(keep), head=(x, y))
        pts = np.vstack([pts, F]) if len(F) else pts
        if len(pts) > 1 and blocked is None:
            pts = _connected(pts, res)
        elif len(pts) > 1:
            tree = cKDTree(pts)
            A = tree.sparse_distance_matrix(tree, LINK * res, output_type="coo_matrix").tocsr()
            length = dijkstra(A, directed=False, indices=0)
            reached = np.isfinite(length)
            pts, length = pts[reached], length[reached]
    if len(pts) > 1 and blocked is not None:
        drop = blocked(pts, length)
        drop[0] = False
        if drop.any():
            pts = _connected(pts[~drop], res, on_lattice=refined == 0)
    dest = np.asarray(destination, dtype=float)
    if np.hypot(x - dest[0], y - dest[1]) <= perception and _sees(scan, dest, hits, inflation):
        dd = np.hypot(*(pts - dest).T)
        if dd[1:].min() <= 1.5 * res if len(pts) > 1 else True:
            return LocalGrid(np.vstack([pts, dest]), len(pts), True, float("inf"), refined)
    if len(pts) == 1:
        return LocalGrid(pts, 0, False, refined=refined)
    # Toward the destination: closest to the route and farthest along it (paper III.A), traded
    # off one metre of progress for one metre of distance from the route, so that a route point
    # hidden behind an obstacle gives way to the free points beside it.
    d_route, s = route.project(pts[1:], s_min=s_robot - 1.0, s_max=s_robot + 2 * perception)
    score = s - GOAL_ROUTE_WEIGHT * d_route
    if walls is None or not len(walls):  # a prior route may run through unknown obstacles
        best = int(np.argmax(score))
    else:
        best = _goal_in_sight_of_route(pts[1:], score, d_route, s, route, walls)
    return LocalGrid(pts, 1 + best, False, float(score[best]), refined)


SIGHT_TOL = 0.1  # m: an obstacle point this close to a candidate's line to the route blocks it
SIGHT_FIRST = 8  # best-scored candidates checked one batch first (usually one of them is clear)


def _goal_in_sight_of_route(pts, score, d_route, s, route: RouteTrack, obstacles) -> int:
    """Index of the best-scored point whose straight line to its route point passes no obstacle
    point, or that lies on its route (the best one when none does). Candidates are tested in
    order of score, in batches growing from ``SIGHT_FIRST``: usually one of the first is clear."""
    order = np.argsort(-score, kind="stable")
    on_route = np.flatnonzero(d_route[order] <= SIGHT_TOL)
    stop = int(on_route[0]) if len(on_route) else len(order)  # needs no sight test
    index = []  # the obstacles' buckets, built when a candidate is first tested

    def clear(ks):
        if not index:
            index.append(_buckets(np.ascontiguousarray(obstacles, dtype=float), SIGHT_CELL))
        proj = route.point_at(s[ks])
        return _lines_clear(
            np.ascontiguousarray(pts[ks]), proj, d_route[ks], 0.5 * SIGHT_TOL, SIGHT_TOL, *index[0]
        )

    first, size = 0, SIGHT_FIRST
    while first < stop:
        ks = order[first : min(stop, first + size)]
        ok = clear(ks)
        if ok.any():
            return int(ks[np.argmax(ok)])
        first, size = first + len(ks), 4 * size
    return int(order[stop]) if stop < len(order) else int(order[0])


SIGHT_CELL = 1.01 * SIGHT_TOL  # m: the obstacles' buckets (an obstacle within SIGHT_TOL of a
# sample lies in the sample's bucket or one of its 8 neighbours)


@njit(cache=True)
def _buckets(obs, h):
    """The obstacle points (N, 2) sorted into square buckets of side ``h`` (m): the first
    bucket's indices, the grid's size, each bucket's start in the sorted points and those points'
    x and y."""
    n = len(obs)
    bx = np.empty(n, dtype=np.int64)
    by = np.empty(n, dtype=np.int64)
    for p in range(n):
        bx[p] = int(np.floor(obs[p, 0] / h))
        by[p] = int(np.floor(obs[p, 1] / h))
    x0, y0 = bx.min(), by.min()
    nx, ny = bx.max() - x0 + 1, by.max() - y0 + 1
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for p in range(n):
        start[(bx[p] - x0) * ny + (by[p] - y0) + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    ox, oy = np.empty(n), np.empty(n)
    for p in range(n):
        c = (bx[p] - x0) * ny + (by[p] - y0)
        ox[fill[c]], oy[fill[c]] = obs[p, 0], obs[p, 1]
        fill[c] += 1
    return h, x0, y0, nx, ny, start, ox, oy


@njit(cache=True)
def _lines_clear(a, b, length, spacing, tol, h, x0, y0, nx, ny, start, ox, oy):
    """For each line from ``a[k]`` to ``b[k]`` (of ``length[k]`` m): whether every one of its
    ``ceil(length / spacing) + 2`` evenly spaced samples (both ends included) is farther than
    ``tol`` from every obstacle point of the buckets (distances as a KD-tree measures them)."""
    out = np.ones(len(a), dtype=np.bool_)
    for k in range(len(a)):
        m = int(np.ceil(length[k] / spacing)) + 2
        step = 1.0 / (m - 1)
        for q in range(m):
            u = 1.0 if q == m - 1 else q * step
            sx = a[k, 0] + u * (b[k, 0] - a[k, 0])
            sy = a[k, 1] + u * (b[k, 1] - a[k, 1])
            if not _sample_clear(sx, sy, tol, h, x0, y0, nx, ny, start, ox, oy):
                out[k] = False
                break
    return out


@njit(cache=True)
def _sample_clear(sx, sy, tol, h, x0, y0, nx, ny, start, ox, oy):
    """Whether the point (``sx``, ``sy``) is farther than ``tol`` from every obstacle point of its
    bucket and the 8 around it (``_buckets``)."""
    cx = int(np.floor(sx / h)) - x0
    cy = int(np.floor(sy / h)) - y0
    for i in range(max(cx - 1, 0), min(cx + 2, nx)):
        for j in range(max(cy - 1, 0), min(cy + 2, ny)):
            c = i * ny + j
            for p in range(start[c], start[c + 1]):
                dx, dy = sx - ox[p], sy - oy[p]
                if np.sqrt(dx * dx + dy * dy) <= tol:
                    return False
    return True


def passage_points(
    blockers: np.ndarray, centre, radius: float, res: float, fine: float, inflation: float
) -> np.ndarray:
    """Points of a ``fine`` lattice (world-aligned, within ``radius`` of ``centre``) on the middle
    line of the narrow passages among ``blockers``: where the distance to the nearest blocker is
    above ``inflation`` but below ``inflation + res`` (a passage the ``res`` lattice may miss) and
    is a ridge (a strict maximum across the passage, along x, y or a diagonal). A single wall or
    open space has no such ridge; a doorway or a gap between two obstacles has one."""
    cx, cy = centre
    i0, j0 = np.floor((cx - radius) / fine), np.floor((cy - radius) / fine)
    n = int(np.ceil(2 * radius / fine)) + 2
    gx = (i0 + np.arange(n) + 0.5) * fine
    gy = (j0 + np.arange(n) + 0.5) * fine
    occ = np.ones((n, n), dtype=bool)  # True: free cell (rows y, columns x)
    ix = np.floor(blockers[:, 0] / fine - i0).astype(int)
    iy = np.floor(blockers[:, 1] / fine - j0).astype(int)
    ok = (ix >= 0) & (ix < n) & (iy >= 0) & (iy < n)
    occ[iy[ok], ix[ok]] = False
    if occ.all():
        return np.zeros((0, 2))
    D = ndimage.distance_transform_edt(occ) * fine
    band = (D > inflation) & (D <= inflation + res)
    Dp = np.pad(D, 1, mode="edge")
    c = Dp[1:-1, 1:-1]
    ridge = np.zeros_like(band)
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):  # a strict maximum across one direction
        a = Dp[1 + dy : n + 1 + dy, 1 + dx : n + 1 + dx]
        b = Dp[1 - dy : n + 1 - dy, 1 - dx : n + 1 - dx]
        ridge |= (c > a) & (c >= b) | (c >= a) & (c > b)
    keep = band & ridge
    X, Y = np.meshgrid(gx, gy)
    pts = np.column_stack([X[keep], Y[keep]])
    return pts[np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) <= radius]


def _connected(pts: np.ndarray, res: float, on_lattice: bool = False) -> np.ndarray:
    """The points connected to point 0 through links shorter than ``LINK`` cells (on the lattice,
    its 8 neighbours). ``on_lattice``: every point but point 0 is a lattice point ((i + 1/2) x
    ``res``): the components are then labelled on the lattice's index image, the same sets as
    the links' graph gives, without a KD-tree."""
    if on_lattice and len(pts) > 2:
        ij = np.rint(pts[1:] / res - 0.5).astype(np.int64)
        if np.abs((ij + 0.5) * res - pts[1:]).max() <= 1e-9 * max(1.0, res):
            lo = ij.min(axis=0)
            ij -= lo
            image = np.zeros(tuple(ij.max(axis=0) + 1), dtype=bool)
            image[ij[:, 0], ij[:, 1]] = True
            label, count = ndimage.label(image, structure=np.ones((3, 3), dtype=bool))
            own = label[ij[:, 0], ij[:, 1]]
            near = np.hypot(*(pts[1:] - pts[0]).T) <= LINK * res  # point 0's links
            joined = np.zeros(count + 1, dtype=bool)  # the labels point 0 links to
            joined[own[near]] = True
            return pts[np.concatenate([[True], joined[own]])]
    tree = cKDTree(pts)
    A = tree.sparse_distance_matrix(tree, LINK * res, output_type="coo_matrix")
    _, label = connected_components(A, directed=False)
    return pts[label == label[0]]


def _sees(scan: Scan, xy, hits: np.ndarray, inflation: float) -> bool:
    """The point is in line of sight of the lidar and clear of every hit."""
    dist, free = seen_free(scan, np.asarray(xy, dtype=float).reshape(1, 2))
    if not dist[0] < free[0]:
        return False
    return not len(hits) or float(np.min(np.hypot(*(hits - np.asarray(xy)).T))) > inflation
