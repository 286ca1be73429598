"""``astar``: A* replanned every cycle on the same local grid the DDM planner sees (same free
points, same neighbour radius, same local goal), edge cost = Euclidean length. It isolates what
diffusion maps add over a shortest path."""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy.spatial import cKDTree

from .ddm import DDMPlanner


def grid_astar(points: np.ndarray, start: int, goal: int, radius: float) -> list[int] | None:
    """Shortest path on the graph joining points closer than ``radius`` (Euclidean heuristic)."""
    tree = cKDTree(points)
    nbrs = tree.query_ball_point(points, radius)
    g = {start: 0.0}
    came: dict[int, int] = {}
    goal_xy = points[goal]

    def h(i):
        return float(math.hypot(*(points[i] - goal_xy)))

    heap = [(h(start), start)]
    closed = set()
    while heap:
        _, i = heapq.heappop(heap)
        if i in closed:
            continue
        if i == goal:
            path = [i]
            while i in came:
                i = came[i]
                path.append(i)
            return path[::-1]
        closed.add(i)
        pi = points[i]
        for j in nbrs[i]:
            if j == i or j in closed:
                continue
            ng = g[i] + float(math.hypot(*(points[j] - pi)))
            if ng < g.get(j, math.inf):
                g[j] = ng
                came[j] = i
                heapq.heappush(heap, (ng + h(j), j))
    return None


class AStarPlanner(DDMPlanner):
    """Grid & Goal and fallbacks exactly as the DDM planner configured the same way; only the
    path search differs."""

    def search(self, pts: np.ndarray, goal: int) -> tuple[list[int], bool, str]:
        path = grid_astar(pts, 0, goal, self.config.neighbour_radius)
        if path is None:
            return [0], False, "goal not reachable on the local grid"
        return path, True, ""
