"""Run outputs: metrics.json (written so that a crash never leaves half a file), trajectory CSV,
and a trajectory plot in the style of the paper's Figs. 6/7."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

TRAJ_HEADER = "t,x,y,yaw,wheel_left,wheel_right,goal_x,goal_y,plan_ms"


def write_json_atomic(path: Path, obj) -> None:
    """Write ``obj`` as JSON to ``path`` through a temporary file (never half a file)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=float))
    os.replace(tmp, path)


def write_trajectory(path: Path, traj: np.ndarray) -> None:
    """Write the trajectory as ``trajectory.csv`` (columns TRAJ_HEADER)."""
    np.savetxt(path, traj, delimiter=",", header=TRAJ_HEADER, comments="", fmt="%.6g")


def plot_trajectory(path: Path, sc, ep) -> None:
    """Draw the map, obstacles, route and the robot's path of episode ``ep`` to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    fig, ax = plt.subplots(figsize=(6.5, 7))
    if sc.map is not None:
        for b in sc.map.boxes:
            ax.add_patch(Rectangle((b.cx - b.hx, b.cy - b.hy), 2 * b.hx, 2 * b.hy, color="0.45"))
        xmin, ymin, xmax, ymax = sc.map.bounds
    else:
        xy = np.vstack([ep.trajectory[:, 1:3], ep.route])
        xmin, ymin = xy.min(axis=0) - 5
        xmax, ymax = xy.max(axis=0) + 5
    for o in sc.obstacles:
        if not o.moving:
            ax.add_patch(Circle(o.position, o.radius, color="purple", alpha=0.8))
    if ep.obstacle_tracks.size:
        for k, o in enumerate(o for o in sc.obstacles if o.moving):
            tr = ep.obstacle_tracks[:, k, :]
            ax.plot(tr[:, 0], tr[:, 1], color="purple", lw=0.6, alpha=0.5)
            ax.add_patch(Circle(tr[-1], o.radius, color="purple", alpha=0.35))
    ax.plot(ep.route[:, 0], ep.route[:, 1], color="orange", lw=1.5, label="global path")
    ax.plot(ep.trajectory[:, 1], ep.trajectory[:, 2], color="blue", lw=1.2, label="trajectory")
    ax.plot(*sc.start[:2], "s", color="orange", ms=8, label="start")
    ax.plot(*sc.destination, "D", color="orange", ms=8, label="destination")
    m = ep.metrics
    ax.set_title(f"{m['scenario']} / {m['planner']} / seed {m['seed']}: {m['outcome']}")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
