"""Scenario files (TOML, read with ``tomllib``): map, start, destination, robot speed, planner and
its parameters, obstacles with shapes and motion scripts, time limit, physics step, seed.

Unknown keys and bad values are :class:`ScenarioError` naming the file, the key and the problem
(with the closest valid key suggested). Built-in scenarios ship in ``ddm_mujoco/scenarios``.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path

from ddm_mujoco.nav.planners.ddm import DDMConfig
from ddm_mujoco.nav.planners.dwa import DWAConfig
from ddm_mujoco.nav.planners.mppi import MPPIConfig
from ddm_mujoco.nav.tracking import TrackerConfig
from ddm_mujoco.schema import (
    CROWD,
    FAULTS,
    LIDAR,
    OBSTACLES,
    PLANNER,
    ROBOT,
    ROUTE,
    ROUTE_MARGIN,
    TOP,
    TRACKING,
)
from ddm_mujoco.world import constants as C
from ddm_mujoco.world.crowd import PERSON_RADIUS, CrowdConfig
from ddm_mujoco.world.faults import FaultConfig
from ddm_mujoco.world.maps import MapError, OccupancyMap, load_map
from ddm_mujoco.world.obstacles import MOTION_KEYS, MOTIONS, PEOPLE, ObstacleSpec

# The keys of each table: the schema's (ddm_mujoco/schema.py), the one description of them.
TOP_KEYS = TOP.names
ROUTE_KEYS = ROUTE.names
FAULT_KEYS = FAULTS.names
TRACKING_KEYS = TRACKING.names
ROBOT_KEYS = ROBOT.names
LIDAR_KEYS = LIDAR.names
PLANNER_KEYS = PLANNER.names
# Typed keys: the built-in planners' boolean and integer config fields (annotations are strings).
_PLANNER_FIELDS = [f for cfg in (DDMConfig, DWAConfig, MPPIConfig) for f in fields(cfg)]
PLANNER_BOOL_KEYS = {f.name for f in _PLANNER_FIELDS if f.type in (bool, "bool")}
PLANNER_INT_KEYS = {f.name for f in _PLANNER_FIELDS if f.type in (int, "int")}
PLANNER_SIGNED_KEYS = {"min_speed"}  # mppi's fastest reverse, m/s (<= 0)
OBSTACLE_KEYS = OBSTACLES.names
CROWD_KEYS = CROWD.names


ROBOT_CLEARANCE = 0.3  # m: start and destination must be this far from walls and obstacles


class ScenarioError(ValueError):
    pass


@dataclass(frozen=True)
class Scenario:
    name: str
    map: OccupancyMap | None
    start: tuple[float, float, float]  # x m, y m, yaw rad
    destination: tuple[float, float]  # m
    description: str = ""
    time_limit: float = 300.0  # s of simulated time
    timestep: float = 0.005  # s, physics step
    seed: int = 0
    goal_tolerance: float = 0.5  # m
    stuck_time: float = 30.0  # s without 0.5 m of progress ends the run as "stuck"
    speed: float = 1.0  # m/s, robot speed V
    robot: str = "diffbot"  # robot preset: diffbot (models/robot.xml) or jackal
    lidar_beams: int = 360
    lidar_range: float = 10.0  # m
    lidar_fov: float = 360.0  # degrees
    planner: str = "ddm"
    planner_params: dict = field(default_factory=dict)
    obstacles: tuple[ObstacleSpec, ...] = ()
    faults: FaultConfig = field(default_factory=FaultConfig)
    tracking: TrackerConfig = field(default_factory=TrackerConfig)  # perception of moving obstacles
    crowd: CrowdConfig = field(default_factory=CrowdConfig)  # how people (orca, social_force) react
    route: tuple[tuple[float, float], ...] | None = None  # a given global path (else A* / line)
    # Route mode ``mapping``: no prior map; A* replanned every cycle on an occupancy grid the
    # robot builds from its own scans (the map, if any, still makes the walls).
    mapping: bool = False
    route_margin: float = ROUTE_MARGIN  # m beyond the robot radius kept free by the global path
    source: str = "<scenario>"

    def __post_init__(self):
        if not self.route_margin >= 0:
            raise ValueError(f"route.margin must be >= 0 m, got {self.route_margin!r}")


def _suggest(key: str, valid) -> str:
    m = difflib.get_close_matches(key, sorted(valid), n=1)
    return f" (did you mean {m[0]!r}?)" if m else f" (valid: {', '.join(sorted(valid))})"


def check_planner_keys(params: dict) -> None:
    """Planner parameters given outside a file (``--set``, ``barn_scenario``) must be keys of a
    scenario's ``[planner]`` table."""
    bad = sorted(set(params) - PLANNER_KEYS)
    if bad:
        raise ScenarioError(f"unknown planner parameter(s) {', '.join(bad)}; "
                            f"valid: {', '.join(sorted(PLANNER_KEYS))}")


def _check_keys(table: dict, valid: set, where: str, src: str) -> None:
    for k in table:
        if k not in valid:
            raise ScenarioError(f"{src}: unknown key {where}{k!r}{_suggest(k, valid)}")


def _num(v, key, src, *, positive=False, nonneg=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{src}: {key} must be a number, got {v!r}")
    v = float(v)
    if v != v or v in (float("inf"), float("-inf")):
        raise ScenarioError(f"{src}: {key} must be finite, got {v!r}")
    if positive and not v > 0:
        raise ScenarioError(f"{src}: {key} must be > 0, got {v!r}")
    if nonneg and not v >= 0:
        raise ScenarioError(f"{src}: {key} must be >= 0, got {v!r}")
    return v


def _int(v, key, src, lo: int = 0) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ScenarioError(f"{src}: {key} must be an integer >= {lo}, got {v!r}")
    return v


def _bool(v, key, src) -> bool:
    if not isinstance(v, bool):
        raise ScenarioError(f"{src}: {key} must be true or false, got {v!r}")
    return v


def _preset(v, src: str) -> str:
    if not isinstance(v, str) or v not in C.ROBOT_PRESETS:
        raise ScenarioError(f"{src}: robot.preset {v!r} is not one of {', '.join(C.ROBOT_PRESETS)}")
    return v


def _table(data: dict, key: str, src: str) -> dict:
    v = data.get(key, {})
    if not isinstance(v, dict):
        raise ScenarioError(f"{src}: {key} must be a table ([{key}]), got {v!r}")
    return v


def _config_table(data: dict, name: str, cls, keys: set, src: str):
    """The configuration ``cls`` (a frozen dataclass) from the table ``[name]``: every value typed
    by its field's annotation (true/false, an integer, a finite number), the ranges checked by
    ``cls`` itself; a ScenarioError naming the key otherwise."""
    tab = _table(data, name, src)
    _check_keys(tab, keys, f"{name}.", src)
    types = {f.name: f.type for f in fields(cls)}
    kw = {}
    for k, v in tab.items():
        key = f"{name}.{k}"
        if types[k] in (bool, "bool"):
            kw[k] = _bool(v, key, src)
        elif types[k] in (int, "int"):
            if isinstance(v, bool) or not isinstance(v, int):
                raise ScenarioError(f"{src}: {key} must be an integer, got {v!r}")
            kw[k] = v
        else:
            kw[k] = _num(v, key, src)
    try:
        return cls(**kw)
    except ValueError as e:
        raise ScenarioError(f"{src}: {e}") from None


def _points(v, key, src) -> tuple[tuple[float, ...], ...]:
    """A non-empty list of [x, y] points."""
    if not isinstance(v, list) or not v:
        raise ScenarioError(f"{src}: {key} must be a non-empty list of [x, y] points, got {v!r}")
    return tuple(_vec(w, 2, key, src) for w in v)


def _vec(v, n, key, src) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(f"{src}: {key} must be a list of {n} numbers, got {v!r}")
    return tuple(_num(x, key, src) for x in v)


def builtin_names() -> list[str]:
    d = resources.files("ddm_mujoco.scenarios")
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def builtin_path(name: str) -> Path:
    if name not in builtin_names():
        raise ScenarioError(f"unknown scenario {name!r}; valid: {', '.join(builtin_names())}")
    return Path(str(resources.files("ddm_mujoco.scenarios") / f"{name}.toml"))


def load_scenario(path: str | Path, overrides: dict | None = None) -> Scenario:
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"scenario file not found: {p}")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{p}: malformed TOML: {e}") from None
    for dotted, value in (overrides or {}).items():
        _apply_override(data, dotted, value, str(p))
    return parse_scenario(data, str(p), base_dir=p.parent)


def parse_overrides(items) -> dict:
    """``--set KEY=VALUE`` items as {dotted key: value}: each value read as TOML (``0.5``,
    ``true``, ``[1, 2]``, ``"text"``), else kept as the text typed; a ScenarioError without ``=``."""
    out = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = text
    return out


def _apply_override(data: dict, dotted: str, value, src: str) -> None:
    parts = dotted.split(".")
    node = data
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"{src}: --set {dotted}: {part!r} is not a table")
    node[parts[-1]] = value


def parse_scenario(data: dict, src: str = "<scenario>", base_dir: Path | None = None) -> Scenario:
    _check_keys(data, TOP_KEYS, "", src)
    for k in ("name", "start", "destination"):
        if k not in data:
            raise ScenarioError(f"{src}: missing key {k!r}")
    for k in ("name", "description"):
        if (k in data and not isinstance(data[k], str)) or (k == "name" and not data[k]):
            raise ScenarioError(f"{src}: {k} must be a{' non-empty' if k == 'name' else ''} string, "
                                f"got {data[k]!r}")
    mp = None
    if "map" in data:
        mname = data["map"]
        if not isinstance(mname, str):
            raise ScenarioError(f"{src}: map must be a map name or a path, got {mname!r}")
        cand = C.map_path(mname)
        if not cand.is_file():
            cand = (base_dir or Path(".")) / mname
        try:
            mp = load_map(cand)
        except MapError as e:
            raise ScenarioError(f"{src}: map {mname!r}: {e}") from None
    start = _vec(data["start"], 3, "start", src)
    dest = _vec(data["destination"], 2, "destination", src)
    robot = _table(data, "robot", src)
    lidar = _table(data, "lidar", src)
    planner = dict(_table(data, "planner", src))
    _check_keys(robot, ROBOT_KEYS, "robot.", src)
    _check_keys(lidar, LIDAR_KEYS, "lidar.", src)
    _check_keys(planner, PLANNER_KEYS, "planner.", src)
    pname = planner.pop("name", "ddm")
    if not isinstance(pname, str) or not pname:
        raise ScenarioError(f"{src}: planner.name must be a planner's name (a string), got {pname!r}")
    params = {}
    for k, v in planner.items():
        if k in PLANNER_BOOL_KEYS:
            params[k] = _bool(v, f"planner.{k}", src)
        elif k in PLANNER_INT_KEYS:
            params[k] = _int(v, f"planner.{k}", src)
        else:
            params[k] = _num(v, f"planner.{k}", src, nonneg=k not in PLANNER_SIGNED_KEYS)
    for k in ("period", "resolution", "perception", "neighbour_radius", "t_factor", "r_factor"):
        if k in params and not params[k] > 0:
            raise ScenarioError(f"{src}: planner.{k} must be > 0, got {params[k]!r}")
    if params.get("period", 1.0) < 0.05 - 1e-12:
        raise ScenarioError(f"{src}: planner.period must be >= 0.05 s, got {params['period']}")
    if params.get("perception", 10.0) < params.get("neighbour_radius", 2.0):
        raise ScenarioError(f"{src}: planner.perception must be >= planner.neighbour_radius")
    rtab = _table(data, "route", src)
    _check_keys(rtab, ROUTE_KEYS, "route.", src)
    route_margin = _num(rtab.get("margin", ROUTE_MARGIN), "route.margin", src, nonneg=True)
    faults = _config_table(data, "faults", FaultConfig, FAULT_KEYS, src)
    tracking = _config_table(data, "tracking", TrackerConfig, TRACKING_KEYS, src)
    crowd = _config_table(data, "crowd", CrowdConfig, CROWD_KEYS, src)
    obstacles = []
    if not isinstance(data.get("obstacles", []), list):
        raise ScenarioError(f"{src}: obstacles must be an array of tables ([[obstacles]])")
    for i, o in enumerate(data.get("obstacles", [])):
        where = f"obstacles[{i}]."
        if not isinstance(o, dict):
            raise ScenarioError(f"{src}: obstacles[{i}] must be a table")
        _check_keys(o, OBSTACLE_KEYS, where, src)
        if "position" not in o:
            raise ScenarioError(f"{src}: missing key {where}position")
        motion = o.get("motion", "static")
        if motion not in MOTIONS:
            raise ScenarioError(f"{src}: {where}motion {motion!r} is not one of {', '.join(MOTIONS)}")
        idle = sorted(set(o) & {k for ks in MOTION_KEYS.values() for k in ks} - set(MOTION_KEYS[motion]))
        if idle:
            own = MOTION_KEYS[motion]
            takes = f"takes {', '.join(own)}" if own else "takes no motion keys"
            raise ScenarioError(f"{src}: {where}{idle[0]} does nothing for a {motion} obstacle (a {motion} "
                                f"obstacle {takes})")
        if "name" in o and not (isinstance(o["name"], str) and o["name"]):
            raise ScenarioError(f"{src}: {where}name must be a non-empty string, got {o['name']!r}")
        kw = dict(name=str(o.get("name", f"o{i}")), position=_vec(o["position"], 2, where + "position", src),
                  motion=motion)
        if motion in PEOPLE:
            kw["radius"] = PERSON_RADIUS  # unless the file says otherwise (below)
        if "goal" in o:
            kw["goal"] = _vec(o["goal"], 2, where + "goal", src)
        for k in ("goals", "waypoints"):
            if k in o:
                kw[k] = _points(o[k], where + k, src)
        if "loop" in o:
            kw["loop"] = _bool(o["loop"], where + "loop", src)
        if "v_pref" in o:
            kw["v_pref"] = _num(o["v_pref"], where + "v_pref", src, nonneg=True)
        if "speed_profile" in o:
            sp = o["speed_profile"]
            if not isinstance(sp, list) or not sp:
                raise ScenarioError(f"{src}: {where}speed_profile must be a non-empty list of speeds, "
                                    f"got {sp!r}")
            kw["speed_profile"] = tuple(_num(v, where + "speed_profile", src, nonneg=True) for v in sp)
        for k in ("radius", "height", "turn_interval", "speed_interval"):
            if k in o:
                kw[k] = _num(o[k], where + k, src, positive=True)
        if "speed" in o:
            kw["speed"] = _num(o["speed"], where + "speed", src, nonneg=True)
        if "heading" in o:
            kw["heading"] = _num(o["heading"], where + "heading", src)
        if "region" in o:
            kw["region"] = _vec(o["region"], 4, where + "region", src)
        try:
            obstacles.append(ObstacleSpec(**kw))
        except ValueError as e:
            raise ScenarioError(f"{src}: {where[:-1]}: {e}") from None
    for o in obstacles:
        if o.moving:
            continue
        for what, p in (("start", start[:2]), ("destination", dest)):
            gap = ((p[0] - o.position[0]) ** 2 + (p[1] - o.position[1]) ** 2) ** 0.5 - o.radius
            if gap < ROBOT_CLEARANCE:
                raise ScenarioError(
                    f"{src}: {what} {tuple(p)} is inside (or within {ROBOT_CLEARANCE} m of) "
                    f"static obstacle {o.name!r}"
                )
    if mp is not None:
        x0, y0, x1, y1 = mp.bounds
        for what, p in (("start", start[:2]), ("destination", dest)):
            if not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1):
                raise ScenarioError(f"{src}: {what} {tuple(p)} is outside the map {mp.bounds}")
            if float(mp.clearance(list(p))[0]) < ROBOT_CLEARANCE:
                raise ScenarioError(f"{src}: {what} {tuple(p)} is inside a wall of map {mp.name!r}")
    try:
        return Scenario(
            name=str(data["name"]), map=mp, start=start, destination=dest,
            description=str(data.get("description", "")),
            time_limit=_num(data.get("time_limit", 300.0), "time_limit", src, positive=True),
            timestep=_num(data.get("timestep", 0.005), "timestep", src, positive=True),
            seed=_int(data.get("seed", 0), "seed", src),
            goal_tolerance=_num(data.get("goal_tolerance", 0.5), "goal_tolerance", src, positive=True),
            stuck_time=_num(data.get("stuck_time", 30.0), "stuck_time", src, positive=True),
            speed=_num(robot.get("speed", 1.0), "robot.speed", src, positive=True),
            robot=_preset(robot.get("preset", "diffbot"), src),
            lidar_beams=_int(lidar.get("beams", 360), "lidar.beams", src, lo=3),
            lidar_range=_num(lidar.get("range", 10.0), "lidar.range", src, positive=True),
            lidar_fov=_num(lidar.get("fov", 360.0), "lidar.fov", src, positive=True),
            planner=str(pname), planner_params=params, obstacles=tuple(obstacles), faults=faults,
            tracking=tracking, crowd=crowd,
            mapping=_bool(data.get("mapping", False), "mapping", src), route_margin=route_margin,
            source=src,
        )
    except ScenarioError:  # already names the file
        raise
    except ValueError as e:
        raise ScenarioError(f"{src}: {e}") from None
