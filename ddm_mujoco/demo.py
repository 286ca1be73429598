"""``ddm-mujoco plan-demo``: the planner core alone on a disc grid with circular obstacles."""

from __future__ import annotations

import time

import numpy as np

from ddm_mujoco.core.diffusion import diffusion_map
from ddm_mujoco.core.pathfinder import find_path


def disc_grid(radius: float, resolution: float, obstacles) -> np.ndarray:
    """Lattice points within ``radius`` (m) of the origin, outside every ``((x, y), r)`` disc."""
    xs = np.arange(-radius, radius + 1e-9, resolution)
    X, Y = np.meshgrid(xs, xs)
    pts = np.column_stack([X.ravel(), Y.ravel()])
    keep = np.hypot(pts[:, 0], pts[:, 1]) <= radius
    for (ox, oy), r in obstacles:
        keep &= np.hypot(pts[:, 0] - ox, pts[:, 1] - oy) > r
    return pts[keep]


def run_demo(resolution: float = 1.0, radius: float = 10.0, out=print) -> bool:
    """Plan across a disc lattice with two obstacles and print the path; whether it reached the
    goal."""
    obstacles = [((4.0, 0.0), 2.5), ((-2.0, 5.0), 1.5)]
    pts = disc_grid(radius, resolution, obstacles)
    start = int(np.argmin(np.hypot(pts[:, 0], pts[:, 1])))
    goal = int(np.argmin(np.hypot(pts[:, 0] - 8.0, pts[:, 1])))
    t0 = time.perf_counter()
    dm = diffusion_map(pts, sigma=resolution**2)
    t1 = time.perf_counter()
    res = find_path(pts, dm.H, start, goal, radius=2.0)
    t2 = time.perf_counter()
    out(f"grid: disc radius {radius} m, resolution {resolution} m, obstacles {obstacles}")
    out(f"n = {len(pts)}, t = {dm.t}, r = {dm.r}, r_eff = {dm.H.shape[1]}")
    sx, sy, gx, gy = *pts[start], *pts[goal]
    out(f"start ({sx:g}, {sy:g}) -> goal ({gx:g}, {gy:g}) (behind the obstacle at (4, 0))")
    out("path: " + " ".join(f"({x:g},{y:g})" for x, y in pts[res.path]))
    out(f"success: {res.success}{'' if res.success else ' (' + res.reason + ')'}")
    out(f"time: diffusion {1e3 * (t1 - t0):.2f} ms, path {1e3 * (t2 - t1):.2f} ms")
    return res.success
