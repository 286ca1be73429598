"""Dynamic Diffusion Maps local planner (the paper's Fig. 1 loop body)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..diffusion import diffusion_coordinates
from ..localgrid import build_grid
from ..pathfinder import find_path
from .base import Observation, Plan


@dataclass(frozen=True)
class DDMConfig:
    resolution: float = 1.0  # m, local grid spacing (the paper's)
    perception: float = 10.0  # m, perception radius (the paper's)
    neighbour_radius: float = 2.0  # m, Path Finder neighbour circle (the paper's)
    margin: float = 0.25  # m, kept free beyond the robot radius around every beam hit
    speed: float = 1.0  # m/s, V (the paper's)
    t_factor: float = 0.5  # t = t_factor * n (the paper's n/2)
    r_factor: float = 0.1  # r = r_factor * n (the paper's 0.1 n)

    def __post_init__(self):
        for k in ("resolution", "perception", "neighbour_radius", "speed", "t_factor", "r_factor"):
            if not getattr(self, k) > 0:
                raise ValueError(f"planner.{k} must be > 0, got {getattr(self, k)!r}")
        if self.margin < 0:
            raise ValueError(f"planner.margin must be >= 0, got {self.margin!r}")
        if self.perception < self.neighbour_radius:
            raise ValueError("planner.perception must be at least planner.neighbour_radius")


class DDMPlanner:
    def __init__(self, config: DDMConfig, robot_radius: float, name: str = "ddm"):
        self.config = config
        self.robot_radius = robot_radius
        self.name = name
        self._last: Plan | None = None

    def plan(self, obs: Observation) -> Plan:
        c = self.config
        grid = build_grid(obs.scan, obs.pose, obs.route, obs.s_robot, obs.destination,
                          resolution=c.resolution, perception=c.perception,
                          inflation=self.robot_radius + c.margin)
        pts = grid.points
        if len(pts) < 2 or grid.goal == 0:
            return self._fallback(pts, "empty local grid")
        n = len(pts)
        H = diffusion_coordinates(pts, sigma=c.resolution**2, t=max(1, int(c.t_factor * n)),
                                  r=min(n, max(2, int(c.r_factor * n))))
        res = find_path(pts, H, 0, grid.goal, c.neighbour_radius, tree=cKDTree(pts))
        path = pts[res.path]
        goal = (float(pts[grid.goal][0]), float(pts[grid.goal][1]))
        if len(res.path) < 2:
            return self._fallback(pts, "path finder: " + res.reason)
        d = path[1] - path[0]
        plan = Plan(heading=float(np.arctan2(d[1], d[0])), speed=c.speed, grid=pts, goal=goal,
                    path=path, failed=not res.success, note=res.reason)
        self._last = plan
        return plan

    def _fallback(self, pts, why: str) -> Plan:
        """Stop and rotate in place toward the route (the loop supplies the direction);
        counted as a planner failure."""
        return Plan(heading=None, speed=0.0, grid=pts, failed=True, note=why)
