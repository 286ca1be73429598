"""BARN (Benchmark Autonomous Robot Navigation, Perille et al. 2020) worlds in our simulator.

A world file (``world_NNN.json``, read from a folder given on the command line, never copied into
the repository) holds cylinder centres, their radius and height, the start pose, the goal, the
goal tolerance, the time limit and the dataset's reference path. Each world becomes a
:class:`~ddm_mujoco.scenario.Scenario` with the cylinders as static geoms (the dataset's
boundary cylinders included). Route modes: ``mapping`` (the default: A* replanned every cycle on
an occupancy grid built from the robot's own scans, see :mod:`ddm_mujoco.nav.mapping`), ``straight``
(the start-goal line) and ``reference`` (the dataset's path, for analysis only).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ddm_mujoco.bench.ranges import parse_indices
from ddm_mujoco.scenario import Scenario, ScenarioError, check_planner_keys
from ddm_mujoco.world.obstacles import ObstacleSpec

ROUTE_MODES = ("mapping", "straight", "reference")
# ``ddm`` and ``astar`` take no BARN settings: their grid fits itself to what the robot sees
# (nav/gridscale.py). The baselines keep theirs: ``dwa``'s reach and margin, and ``mppi``'s own grid
# with an obstacle cost over 0.2 m at weight 5 (its 0.5 m / 20 for open spaces priced every way
# through BARN's 0.15 m gaps alike: 3 of 11 sample worlds against 10 of 11).
BASELINE_BARN = {
    "dwa": {"perception": 3.0, "margin": 0.05},
    "mppi": {
        "resolution": 0.15,
        "perception": 3.0,
        "margin": 0.05,
        "inflation": 0.2,
        "w_obstacle": 5.0,
    },
}
BARN_LIDAR_RANGE = 5.0  # m (the Hokuyo reads 30 m; the planner looks 3 m ahead)
BARN_LIDAR = {"lidar_beams": 720, "lidar_fov": 270.0}  # the Jackal's Hokuyo UST-10LX


class BarnError(ValueError):
    """A BARN world file is missing or malformed; the message names the file and the key."""


@dataclass(frozen=True)
class BarnWorld:
    """One BARN world as read from its file (positions in the dataset's frame, m)."""

    index: int
    obstacles: np.ndarray  # (N, 2) cylinder centres, m
    radius: float  # m
    height: float  # m
    start: tuple[float, float, float]  # x m, y m, yaw rad
    goal: tuple[float, float]  # m
    goal_tolerance: float  # m
    time_limit: float  # s
    reference_path: np.ndarray  # (M, 2), m
    optimal_time: float  # s (reference length / 2 m/s)
    source: str

    def nav_metric(self, success: bool, time: float | None) -> float:
        """The challenge's score: success * optimal / clip(time, 2 optimal, 8 optimal)."""
        if not success or time is None:
            return 0.0
        o = self.optimal_time
        return float(o / np.clip(time, 2 * o, 8 * o))


def _get(d: dict, key: str, src: str, where: str = ""):
    """``d[key]``; a BarnError naming ``where`` + ``key`` when it is missing."""
    if key not in d:
        raise BarnError(f"{src}: missing key {where + key!r}")
    return d[key]


def _float(v, key: str, src: str, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise BarnError(f"{src}: {key} must be a finite number, got {v!r}")
    if positive and not v > 0:
        raise BarnError(f"{src}: {key} must be > 0, got {v!r}")
    return float(v)


def _field(d: dict, key: str, src: str, where: str = "", positive: bool = False) -> float:
    """The number ``d[key]`` (a BarnError naming ``where`` + ``key`` when missing or bad)."""
    return _float(_get(d, key, src, where), where + key, src, positive)


def _object(d: dict, key: str, src: str) -> dict:
    v = _get(d, key, src)
    if not isinstance(v, dict):
        raise BarnError(f"{src}: {key} must be an object with x, y (and yaw), got {str(v)[:60]}")
    return v


def _xy(d: dict, key: str, src: str) -> np.ndarray:
    """(N, 2) finite points from a list of [x, y] (an empty list: none)."""
    raw = _get(d, key, src)
    if raw == []:
        return np.zeros((0, 2))
    try:
        pts = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        pts = None
    if not isinstance(raw, list) or pts is None or pts.ndim != 2 or pts.shape[1] != 2:
        raise BarnError(f"{src}: {key} must be a list of [x, y] points, got {str(raw)[:60]}")
    if not np.all(np.isfinite(pts)):
        raise BarnError(f"{src}: {key} holds a coordinate that is not finite")
    return pts


def _index(d: dict, src: str) -> int:
    """The file's ``world_index`` (-1 when it has none)."""
    v = d.get("world_index", -1)
    if "world_index" in d and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
        raise BarnError(f"{src}: world_index must be an integer >= 0, got {v!r}")
    return v


def load_barn_world(path: str | Path) -> BarnWorld:
    """The world in ``path`` (``world_NNN.json``); a BarnError naming the file and the key for a
    missing or malformed one."""
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise BarnError(f"BARN world not found: {src}")
    try:
        d = json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise BarnError(f"{src}: not valid JSON: {e}") from None
    if not isinstance(d, dict):
        raise BarnError(f"{src}: expected a JSON object")
    obstacles = _xy(d, "obstacles_xy", src)
    start, goal = _object(d, "start", src), _object(d, "goal", src)
    return BarnWorld(
        index=_index(d, src),
        obstacles=obstacles,
        radius=_field(d, "obstacle_radius", src, positive=True),
        height=_field(d, "obstacle_height", src, positive=True),
        start=(
            _field(start, "x", src, "start."),
            _field(start, "y", src, "start."),
            _float(start.get("yaw", 0.0), "start.yaw", src),
        ),
        goal=(_field(goal, "x", src, "goal."), _field(goal, "y", src, "goal.")),
        goal_tolerance=_field(d, "goal_tolerance", src, positive=True),
        time_limit=_field(d, "time_limit", src, positive=True),
        reference_path=_xy(d, "reference_path", src),
        optimal_time=_field(d, "optimal_time", src, positive=True),
        source=src,
    )


def world_indices(spec: str) -> list[int]:
    """'0-299' or '3,7,11' (or a mix) -> sorted unique indices (a BarnError naming the part that
    cannot be read)."""
    try:
        return sorted(set(parse_indices(spec, "--worlds", "0-299 or 3,7,11")))
    except ValueError as e:
        raise BarnError(str(e)) from None


def world_files(data_dir: str | Path, spec: str) -> list[Path]:
    """The files of the requested worlds that the folder holds (the dataset has gaps)."""
    d = Path(data_dir)
    if not d.is_dir():
        raise BarnError(f"BARN data folder not found: {d}")
    files = [d / f"world_{i:03d}.json" for i in world_indices(spec)]
    files = [f for f in files if f.is_file()]
    if not files:
        raise BarnError(f"{d}: none of the worlds {spec!r} is there (files world_NNN.json)")
    return files


def barn_scenario(
    w: BarnWorld,
    planner: str = "ddm",
    route: str = "mapping",
    speed: float = 1.0,
    seed: int = 0,
    robot: str = "jackal",
    params: dict | None = None,
) -> Scenario:
    """``params``: planner parameters (keys of ``[planner]``; for ``dwa`` and ``mppi`` on top of
    :data:`BASELINE_BARN`)."""
    if route not in ROUTE_MODES:
        raise BarnError(f"unknown route mode {route!r}; valid: {', '.join(ROUTE_MODES)}")
    try:
        check_planner_keys(params or {})
    except ScenarioError as e:
        raise BarnError(str(e)) from None
    obstacles = tuple(
        ObstacleSpec(f"c{i}", (float(x), float(y)), radius=w.radius, height=w.height)
        for i, (x, y) in enumerate(w.obstacles)
    )
    ref = tuple(map(tuple, w.reference_path)) if route == "reference" else None
    return Scenario(
        name=f"barn-{w.index:03d}",
        map=None,
        start=w.start,
        destination=w.goal,
        description=f"BARN world {w.index}",
        time_limit=w.time_limit,
        seed=seed,
        goal_tolerance=w.goal_tolerance,
        stuck_time=20.0,
        speed=speed,
        lidar_range=BARN_LIDAR_RANGE,
        robot=robot,
        **(BARN_LIDAR if robot == "jackal" else {}),
        planner=planner,
        planner_params={**BASELINE_BARN.get(planner, {}), **(params or {})},
        obstacles=obstacles,
        route=ref,
        mapping=route == "mapping",
        source=w.source,
    )
