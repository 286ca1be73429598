"""Small grids for the planner-core tests, and where the shared data lies."""

import os
import subprocess
from pathlib import Path

import numpy as np


def shared_barn() -> Path:
    """The BARN worlds: ``$DDM_SHARED/barn``, else ``shared/barn`` beside the checkout (the git
    work tree's parent, as CI lays it out), else beside this tests folder's parent."""
    if os.environ.get("DDM_SHARED"):
        return Path(os.environ["DDM_SHARED"]) / "barn"
    here = Path(__file__).resolve().parent
    try:
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"],
            cwd=here,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        root = Path(top)
    except (OSError, subprocess.CalledProcessError):
        root = here.parent
    return root.parent / "shared" / "barn"


def barn_missing(world: str = "world_001.json") -> str:
    """Why a test that needs the BARN world ``world`` is skipped ("" when it is there)."""
    path = shared_barn() / world
    return (
        "" if path.is_file() else f"BARN world {path} is not present (set DDM_SHARED to its folder)"
    )


def lattice(xmin, xmax, ymin, ymax, res=1.0):
    xs = np.arange(xmin, xmax + 1e-9, res)
    ys = np.arange(ymin, ymax + 1e-9, res)
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def disc_with_obstacle(radius=6.0, res=1.0, obstacle=((2.5, 0.0), 1.6)):
    pts = lattice(-radius, radius, -radius, radius, res)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= radius]
    (ox, oy), orad = obstacle
    return pts[np.hypot(pts[:, 0] - ox, pts[:, 1] - oy) > orad]


def u_shape(res=1.0):
    """A 20 x 20 m square with a 3 m-thick U-shaped wall opening to the left (thicker than the
    2 m neighbour radius, so no step can hop over it); the goal sits inside the U."""
    pts = lattice(0, 19, 0, 19, res)
    x, y = pts[:, 0], pts[:, 1]
    arms = (x >= 5) & (x <= 14) & ((np.abs(y - 4) < 1.6) | (np.abs(y - 15) < 1.6))
    base = (np.abs(x - 13) < 1.6) & (y >= 4) & (y <= 15)
    wall = arms | base
    return pts[~wall]


def index_of(pts, xy):
    return int(np.argmin(np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])))


def cup_points(gap: float, depth: float = 0.6, step: float = 0.02):
    """Points of a cup opening toward -x around the origin: a wall 0.3 m ahead and two side walls
    ``gap`` / 2 to either side, ``depth`` m long (x from 0.3 - depth to 0.3)."""
    ys = np.arange(-gap / 2, gap / 2 + 1e-9, step)
    xs = np.arange(0.3 - depth, 0.3 + 1e-9, step)
    return np.vstack(
        [
            np.column_stack([np.full_like(ys, 0.3), ys]),
            np.column_stack([xs, np.full_like(xs, gap / 2)]),
            np.column_stack([xs, np.full_like(xs, -gap / 2)]),
        ]
    )


def scan_of_points(pts, fov: float, time: float, max_range: float = 10.0):
    """A lidar scan from the origin facing +x (2 beams per degree over ``fov`` degrees: a full
    ring, or centred ahead) whose ranges are the nearest of ``pts`` within 0.6 degrees of each
    beam."""
    from ddm_mujoco.world.lidar import raw_to_scan

    n = int(fov * 2)
    ang = (
        np.deg2rad(np.arange(n) * 0.5)
        if fov == 360.0
        else np.deg2rad(np.linspace(-fov / 2, fov / 2, n))
    )
    rel = np.arctan2(pts[:, 1], pts[:, 0])
    r = np.full(n, -1.0)
    for k in range(n):
        near = np.abs(np.angle(np.exp(1j * (rel - ang[k])))) < np.deg2rad(0.6)
        if near.any():
            r[k] = float(np.hypot(*pts[near].T).min())
    return raw_to_scan(r, ang, max_range, time, (0.0, 0.0, 0.0))


def plans_in_a_cup(planner, fov: float, cycles: int, period: float = 0.25):
    """``planner``'s plans over ``cycles`` cycles of ``period`` s with the robot standing at the
    origin, facing +x, in a cup 0.5 m wide and 1 m deep (:func:`cup_points`), the route straight
    ahead 5 m, a lidar of ``fov`` degrees."""
    from ddm_mujoco.nav.localgrid import RouteTrack
    from ddm_mujoco.nav.planners import Observation

    cup = cup_points(0.5, depth=1.0)
    route = RouteTrack.of(np.array([[0.0, 0.0], [5.0, 0.0]]))
    return [
        planner.plan(
            Observation(
                scan_of_points(cup, fov, period * k),
                (0.0, 0.0, 0.0),
                route,
                0.0,
                (5.0, 0.0),
                period * k,
            )
        )
        for k in range(cycles)
    ]


def jackal_box():
    """The Jackal's footprint: a box 0.508 x 0.43 m."""
    from ddm_mujoco.nav.planners.guard import Footprint

    return Footprint(np.hypot(0.254, 0.215), (0.254, 0.215))


def door_map(gap_cells: int):
    """10 x 6 m at 0.1 m: a wall across x = 5 with a door of ``gap_cells`` cells centred on
    y = 3."""
    from ddm_mujoco.world.maps import parse_map

    rows = []
    lo = 30 - gap_cells // 2
    for r in range(60):
        row = ["."] * 100
        if not lo <= r < lo + gap_cells:
            row[50] = "#"
        rows.append("".join(row))
    return parse_map("resolution: 0.1\n---\n" + "\n".join(rows[::-1]) + "\n")


def toml_value(v) -> str:
    """``v`` as a TOML value (inline tables and arrays; nan and inf as TOML spells them)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == np.inf else "-inf" if v == -np.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"no TOML for {v!r}")


def to_toml(data: dict) -> str:
    """A scenario as a TOML file (every table inline: tomllib reads back the same dict)."""
    return "".join(f"{k} = {toml_value(v)}\n" for k, v in data.items())


def barn_world_dict(index: int = 0) -> dict:
    """A BARN world file's contents: two rows of cylinders with a 1.2 m gap in front of the
    start, BARN's layout otherwise."""
    obs = [[x / 10, 6.0] for x in range(-45, -30)] + [[x / 10, 6.0] for x in range(-18, 0)]
    return {
        "world_index": index,
        "obstacle_radius": 0.075,
        "obstacle_height": 1.0,
        "obstacles_xy": obs,
        "start": {"x": -2.25, "y": 3.0, "yaw": 1.57},
        "goal": {"x": -2.25, "y": 13.0},
        "goal_tolerance": 1.0,
        "time_limit": 100.0,
        "reference_path": [[-2.25, 3.0], [-2.25, 13.0]],
        "reference_path_length": 10.0,
        "optimal_time": 5.0,
    }
