"""``astar``: A* replanned every cycle on the same local grid the DDM planner sees (same free
points, same neighbour radius, same local goal), edge cost = Euclidean length. It isolates what
diffusion maps add over a shortest path."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ddm_mujoco.nav.planners.ddm import DDMPlanner
from ddm_mujoco.nav.route import astar_search


def grid_astar(points: np.ndarray, start: int, goal: int, radius: float) -> list[int] | None:
    """Shortest path on the graph joining points closer than ``radius`` (Euclidean costs and
    heuristic)."""
    nbrs = cKDTree(points).query_ball_point(points, radius)
    gx, gy = points[goal]

    def neighbours(i):
        xi, yi = points[i]
        for j in nbrs[i]:
            if j != i:
                yield j, math.hypot(points[j, 0] - xi, points[j, 1] - yi)

    return astar_search(
        start, goal, neighbours, lambda i: math.hypot(points[i, 0] - gx, points[i, 1] - gy)
    )


class AStarPlanner(DDMPlanner):
    """Grid & Goal and fallbacks exactly as the DDM planner configured the same way; only the
    path search differs."""

    def search(
        self, pts: np.ndarray, goal: int, mixed: bool = False
    ) -> tuple[list[int], bool, str]:
        """A* over the lattice's neighbour graph from the robot (point 0) to ``goal``."""
        path = grid_astar(pts, 0, goal, self.level.neighbour_radius)
        if path is None:
            return [0], False, "goal not reachable on the local grid"
        return path, True, ""
