"""Route: the global path, planned once with A* (8-connected, octile heuristic) on the prior map
inflated by the robot radius (plus a margin)."""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy.ndimage import distance_transform_edt

from ddm_mujoco.world.maps import OccupancyMap


class RouteError(ValueError):
    """No route: start/destination blocked or unreachable on the prior map."""


def inflate(m: OccupancyMap, radius: float) -> np.ndarray:
    """Cells whose centre is within ``radius`` (m) of an occupied cell (or the map edge)."""
    free = ~m.occupied
    padded = np.pad(free, 1, constant_values=False)
    dist = distance_transform_edt(padded)[1:-1, 1:-1] * m.resolution
    return dist <= radius + 0.5 * m.resolution


def astar_search(start, goal, neighbours, heuristic):
    """Generic A*: ``neighbours(node)`` yields ``(next, cost)``; ``heuristic(node)`` must not
    overestimate. Returns the node path from start to goal, or None when goal is unreachable."""
    g = {start: 0.0}
    came = {}
    heap = [(heuristic(start), 0.0, 0, start)]
    closed = set()
    tie = 1  # insertion counter: equal keys pop first-in first-out, never comparing nodes
    while heap:
        _, gc, _, c = heapq.heappop(heap)
        if c in closed:
            continue
        if c == goal:
            path = [c]
            while c in came:
                c = came[c]
                path.append(c)
            return path[::-1]
        closed.add(c)
        for nxt, cost in neighbours(c):
            if nxt in closed:
                continue
            ng = gc + cost
            if ng < g.get(nxt, math.inf):
                g[nxt] = ng
                came[nxt] = c
                heapq.heappush(heap, (ng + heuristic(nxt), ng, tie, nxt))
                tie += 1
    return None


def astar(
    blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]
) -> list[tuple[int, int]]:
    """Cells (row, col) from start to goal on an 8-connected grid; octile heuristic; no corner
    cutting through blocked cells."""
    ny, nx = blocked.shape
    sq2 = math.sqrt(2.0)
    moves = [
        (-1, 0, 1.0),
        (1, 0, 1.0),
        (0, -1, 1.0),
        (0, 1, 1.0),
        (-1, -1, sq2),
        (-1, 1, sq2),
        (1, -1, sq2),
        (1, 1, sq2),
    ]

    def h(c):
        dy, dx = abs(c[0] - goal[0]), abs(c[1] - goal[1])
        return (dx + dy) + (sq2 - 2) * min(dx, dy)

    def neighbours(c):
        for dy, dx, cost in moves:
            r, q = c[0] + dy, c[1] + dx
            if not (0 <= r < ny and 0 <= q < nx) or blocked[r, q]:
                continue
            if dy and dx and (blocked[c[0] + dy, c[1]] or blocked[c[0], c[1] + dx]):
                continue
            yield (r, q), cost

    path = astar_search(start, goal, neighbours, h)
    if path is None:
        raise RouteError(f"destination cell {goal} is not reachable from start cell {start}")
    return path


def plan_route(m: OccupancyMap, start_xy, goal_xy, clearance: float) -> np.ndarray:
    """The global path as world points (m), start and destination included."""
    blocked = inflate(m, clearance)

    def cell(p, what):
        c = map_cell(m, p)
        if c is None:
            raise RouteError(f"{what} {tuple(p)} is outside the map")
        if blocked[c]:
            raise RouteError(
                f"{what} {tuple(p)} is inside an obstacle (or within {clearance} m of one: "
                "robot radius + route.margin)"
            )
        return c

    a, b = cell(start_xy, "start"), cell(goal_xy, "destination")
    try:
        cells = astar(blocked, a, b)
    except RouteError:
        raise RouteError(_why_unreachable(m, a, b, clearance)) from None
    pts = cell_centres(m, cells)
    pts[0] = start_xy
    pts[-1] = goal_xy
    return pts


def cell_centres(m: OccupancyMap, cells) -> np.ndarray:
    """(N, 2) world points (m) of the centres of map cells given as (row, col)."""
    res, (ox, oy) = m.resolution, m.origin
    return np.array([[ox + (q + 0.5) * res, oy + (r + 0.5) * res] for r, q in cells])


def map_cell(m: OccupancyMap, p) -> tuple[int, int] | None:
    """The (row, col) of the map cell holding point ``p`` (m), None outside the map."""
    c = (
        math.floor((p[1] - m.origin[1]) / m.resolution),
        math.floor((p[0] - m.origin[0]) / m.resolution),
    )
    return c if 0 <= c[0] < m.occupied.shape[0] and 0 <= c[1] < m.occupied.shape[1] else None


def cell_clearance(m: OccupancyMap) -> np.ndarray:
    """(rows, cols) m: the largest route clearance each cell is free for (``inflate`` blocks a cell
    for every clearance at least this)."""
    padded = np.pad(~m.occupied, 1, constant_values=False)
    return distance_transform_edt(padded)[1:-1, 1:-1] * m.resolution - 0.5 * m.resolution


def widest_way(m: OccupancyMap, a: tuple[int, int], b: tuple[int, int]):
    """The largest clearance with which cells ``a`` and ``b`` are joined through 8-connected free
    cells, and the bottleneck's cell (row, col): midway between the parts around ``a`` and ``b``
    where they come closest at any larger clearance. (None, None) when they are not joined."""
    from scipy.ndimage import label

    c = cell_clearance(m)
    eight = np.ones((3, 3), dtype=bool)

    def joined(th):
        lab, _ = label(c > th, structure=eight)
        return lab[a] != 0 and lab[a] == lab[b], lab

    levels = np.unique(c[~m.occupied])
    lo, hi = 0, len(levels) - 1
    if not len(levels) or not joined(levels[0] - 1e-9)[0]:
        return None, None
    while lo < hi:  # largest k with joined(levels[k] - 1e-9)
        mid = (lo + hi + 1) // 2
        if joined(levels[mid] - 1e-9)[0]:
            lo = mid
        else:
            hi = mid - 1
    best = float(levels[lo])
    _, lab = joined(best + 1e-9)  # just too tight: the parts around a and b fall apart
    part_a = (lab == lab[a]) if lab[a] else np.zeros_like(c, dtype=bool)
    part_b = (lab == lab[b]) if lab[b] else np.zeros_like(c, dtype=bool)
    part_a[a] = part_b[b] = True
    d, (ri, ci) = distance_transform_edt(~part_b, return_indices=True)
    # where the parts come closest
    k = np.unravel_index(np.argmin(np.where(part_a, d, np.inf)), c.shape)
    return best, ((k[0] + ri[k]) // 2, (k[1] + ci[k]) // 2)


def _why_unreachable(m: OccupancyMap, a, b, clearance: float) -> str:
    best, at = widest_way(m, a, b)
    if best is None:
        return (
            f"the destination is not reachable from the start on map {m.name!r} at all (no free "
            "path joins them)"
        )
    x, y = cell_centres(m, [at])[0]
    where = f" near ({x:.2f}, {y:.2f})"
    return (
        f"the destination is not reachable with the route clearance {clearance:.2f} m (robot "
        "radius "
        f"+ route.margin) on map {m.name!r}: the widest way there keeps {best:.2f} m from the "
        f"walls (a passage about {2 * best + m.resolution:.2f} m wide{where}); lower "
        f"route.margin by {clearance - best:.2f} m or more, or use a smaller robot"
    )


ROUTE_FLOOR = 0.05  # m beyond the robot radius: the least margin a route falls back to


def plan_fitted_route(
    m: OccupancyMap, start_xy, goal_xy, radius: float, margin: float, floor: float = ROUTE_FLOOR
) -> tuple[np.ndarray, float]:
    """The route with ``margin`` (m beyond the robot ``radius``) where that margin joins start and
    destination, else with the largest margin that does, down to ``floor``: (points, margin used).
    Raises :class:`RouteError` (saying where the way is narrowest) when even ``radius + floor``
    closes it."""
    try:
        return plan_route(m, start_xy, goal_xy, radius + margin), margin
    except RouteError as first:
        a, b = map_cell(m, start_xy), map_cell(m, goal_xy)
        best = widest_way(m, a, b)[0] if a is not None and b is not None else None
        if best is None or best - 1e-6 < radius + floor:
            msg = str(first)
            if best is not None:
                msg += (
                    f"; the robot's bare footprint ({radius:.2f} m + {floor:.2f} m) does not pass "
                    "either"
                )
            raise RouteError(msg) from None
        used = min(margin, best - 1e-6 - radius)
        return plan_route(m, start_xy, goal_xy, radius + used), used


# m: a robot within its route clearance of a wall starts its new route from a free cell this near
REJOIN_SEARCH = 1.0


def line_of_sight(m: OccupancyMap, a, b) -> bool:
    """Whether the straight segment from ``a`` to ``b`` (m) crosses no occupied cell of ``m``
    (sampled every half cell)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = max(2, int(np.ceil(2 * np.hypot(*(b - a)) / m.resolution)) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    rows = np.floor((pts[:, 1] - m.origin[1]) / m.resolution).astype(int)
    cols = np.floor((pts[:, 0] - m.origin[0]) / m.resolution).astype(int)
    inside = (rows >= 0) & (rows < m.occupied.shape[0]) & (cols >= 0) & (cols < m.occupied.shape[1])
    return bool(np.all(inside) and not m.occupied[rows, cols].any())


def rejoin_route(m: OccupancyMap, xy, goal_xy, clearance: float) -> np.ndarray | None:
    """A route from where the robot stands (``xy``, m) to the destination on ``m`` inflated by
    ``clearance`` (m): A* from the robot's cell, or where that is within ``clearance`` of a wall
    from the nearest free cell within ``REJOIN_SEARCH`` m; None when no route joins them."""
    blocked = inflate(m, clearance)
    a, b = map_cell(m, xy), map_cell(m, goal_xy)
    if a is None or b is None or blocked[b]:
        return None
    if blocked[a]:
        free = np.argwhere(~blocked)
        if not len(free):
            return None
        d = np.hypot(*(free - np.array(a)).T)
        k = int(np.argmin(d))
        if d[k] * m.resolution > REJOIN_SEARCH:
            return None
        a = (int(free[k][0]), int(free[k][1]))
    try:
        cells = astar(blocked, a, b)
    except RouteError:
        return None
    pts = cell_centres(m, cells)
    pts[-1] = goal_xy
    return np.vstack([np.asarray(xy, dtype=float)[None], pts])


def path_length(pts: np.ndarray) -> float:
    """m along the polyline ``pts`` (0 for fewer than two points)."""
    return float(np.sum(np.hypot(*np.diff(np.asarray(pts), axis=0).T))) if len(pts) > 1 else 0.0
