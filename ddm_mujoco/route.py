"""Route: the global path, planned once with A* (8-connected, octile heuristic) on the prior map
inflated by the robot radius (plus a margin)."""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy.ndimage import distance_transform_edt

from .maps import OccupancyMap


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


def astar(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]]:
    """Cells (row, col) from start to goal on an 8-connected grid; octile heuristic; no corner
    cutting through blocked cells."""
    ny, nx = blocked.shape
    sq2 = math.sqrt(2.0)
    moves = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
             (-1, -1, sq2), (-1, 1, sq2), (1, -1, sq2), (1, 1, sq2)]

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
    res = m.resolution
    ox, oy = m.origin

    def cell(p, what):
        c = (math.floor((p[1] - oy) / res), math.floor((p[0] - ox) / res))
        if not (0 <= c[0] < blocked.shape[0] and 0 <= c[1] < blocked.shape[1]):
            raise RouteError(f"{what} {tuple(p)} is outside the map")
        if blocked[c]:
            raise RouteError(f"{what} {tuple(p)} is inside an obstacle (or within {clearance} m of one)")
        return c

    cells = astar(blocked, cell(start_xy, "start"), cell(goal_xy, "destination"))
    pts = np.array([[ox + (q + 0.5) * res, oy + (r + 0.5) * res] for r, q in cells])
    pts[0] = start_xy
    pts[-1] = goal_xy
    return pts


def path_length(pts: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(np.asarray(pts), axis=0).T))) if len(pts) > 1 else 0.0
