"""Scenario files (TOML, read with ``tomllib``): map, start, destination, robot speed, planner and
its parameters, obstacles with shapes and motion scripts, time limit, physics step, seed.

Unknown keys and bad values are :class:`ScenarioError` naming the file, the key and the problem
(with the closest valid key suggested). Built-in scenarios ship in ``ddm_mujoco/scenarios``.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path

from ddm_mujoco.nav.planners import BUILT_IN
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
    Table,
)
from ddm_mujoco.world import constants as C
from ddm_mujoco.world.crowd import PERSON_RADIUS, CrowdConfig
from ddm_mujoco.world.faults import FaultConfig
from ddm_mujoco.world.maps import MapError, OccupancyMap, load_map
from ddm_mujoco.world.obstacles import MOTION_KEYS, MOTIONS, PEOPLE, ObstacleSpec

# mppi's fastest reverse, m/s (<= 0); other planner numbers are >= 0
PLANNER_SIGNED_KEYS = {"min_speed"}
MIN_PERIOD = 0.05  # s, the shortest planning period
# The scenario field each key of [robot], [lidar] and [route] fills (the top level's fill their
# own).
SCENARIO_FIELD = {
    ("robot", "speed"): "speed",
    ("robot", "preset"): "robot",
    ("lidar", "beams"): "lidar_beams",
    ("lidar", "range"): "lidar_range",
    ("lidar", "fov"): "lidar_fov",
    ("route", "margin"): "route_margin",
}
_TABLE_KEYS = {k.name for k in TOP.keys if k.type in ("table", "array of tables")}

ROBOT_CLEARANCE = 0.3  # m: start and destination must be this far from walls and obstacles


class ScenarioError(ValueError):
    """A scenario that cannot be loaded: the message names the file, the key and the problem."""

    pass


@dataclass(frozen=True)
class Scenario:
    """Everything an episode is made from. Its ranges are checked here (messages name the file's
    keys); :func:`parse_scenario` reads a file's values into it, typed by the schema."""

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
        if not self.name:
            raise ValueError("name must be a non-empty string")
        if not self.planner:
            raise ValueError("planner.name must be a planner's name (a non-empty string)")
        for key, value in (
            ("time_limit", self.time_limit),
            ("timestep", self.timestep),
            ("goal_tolerance", self.goal_tolerance),
            ("stuck_time", self.stuck_time),
            ("robot.speed", self.speed),
            ("lidar.range", self.lidar_range),
        ):
            if not value > 0:
                raise ValueError(f"{key} must be > 0, got {value!r}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.robot not in C.ROBOT_PRESETS:
            raise ValueError(
                f"robot.preset {self.robot!r} is not one of {', '.join(C.ROBOT_PRESETS)}"
            )
        if int(self.lidar_beams) != self.lidar_beams or self.lidar_beams < 3:
            raise ValueError(f"lidar.beams must be an integer >= 3, got {self.lidar_beams!r}")
        if not 0 < self.lidar_fov <= 360:
            raise ValueError(f"lidar.fov must be in (0, 360] degrees, got {self.lidar_fov!r}")
        if not self.route_margin >= 0:
            raise ValueError(f"route.margin must be >= 0 m, got {self.route_margin!r}")


def _suggest(key: str, valid) -> str:
    m = difflib.get_close_matches(key, sorted(valid), n=1)
    return f" (did you mean {m[0]!r}?)" if m else f" (valid: {', '.join(sorted(valid))})"


def check_planner_keys(params: dict) -> None:
    """Planner parameters given outside a file (``--set``, ``barn_scenario``) must be keys of a
    scenario's ``[planner]`` table."""
    bad = sorted(set(params) - PLANNER.names)
    if bad:
        raise ScenarioError(
            f"unknown planner parameter(s) {', '.join(bad)}; "
            f"valid: {', '.join(sorted(PLANNER.names))}"
        )


def sweep_settings(params: dict) -> tuple[dict, dict]:
    """A sweep's ``--set`` parameters split into planner parameters (``check_planner_keys``) and
    ``[tracking]`` keys (given as ``tracking.KEY``), each read as the schema says and checked; a
    ScenarioError names the bad key."""
    pre = f"{TRACKING.name}."
    tracking = {k[len(pre) :]: v for k, v in params.items() if k.startswith(pre)}
    planner = {k: v for k, v in params.items() if not k.startswith(pre)}
    try:
        check_planner_keys(planner)
    except ScenarioError as e:
        raise ScenarioError(f"--set: {e}") from None
    read = _read(tracking, TRACKING, pre, "--set")
    _build(TrackerConfig, "--set", **read)
    return planner, read


def with_settings(scenario: Scenario, params: dict | None) -> Scenario:
    """``scenario`` with a sweep's ``--set`` parameters (see :func:`sweep_settings`): the planner
    parameters on top of its ``[planner]`` table, the tracking keys on its ``[tracking]``."""
    if not params:
        return scenario
    planner, tracking = sweep_settings(params)
    return replace(
        scenario,
        planner_params={**scenario.planner_params, **planner},
        tracking=replace(scenario.tracking, **tracking),
    )


def _check_keys(table: dict, valid: set, where: str, src: str) -> None:
    for k in table:
        if k not in valid:
            raise ScenarioError(f"{src}: unknown key {where}{k!r}{_suggest(k, valid)}")


# -- values typed by the schema ---------------------------------------------------------------
def _num(v, key, src) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{src}: {key} must be a number, got {v!r}")
    v = float(v)
    if v != v or v in (float("inf"), float("-inf")):
        raise ScenarioError(f"{src}: {key} must be finite, got {v!r}")
    return v


def _int(v, key, src) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ScenarioError(f"{src}: {key} must be an integer, got {v!r}")
    return v


def _bool(v, key, src) -> bool:
    if not isinstance(v, bool):
        raise ScenarioError(f"{src}: {key} must be true or false, got {v!r}")
    return v


def _str(v, key, src) -> str:
    if not isinstance(v, str):
        raise ScenarioError(f"{src}: {key} must be a string, got {v!r}")
    return v


def _vec(v, n, key, src) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise ScenarioError(f"{src}: {key} must be a list of {n} numbers, got {v!r}")
    return tuple(_num(x, key, src) for x in v)


def _points(v, key, src) -> tuple[tuple[float, ...], ...]:
    """A non-empty list of [x, y] points."""
    if not isinstance(v, list) or not v:
        raise ScenarioError(f"{src}: {key} must be a non-empty list of [x, y] points, got {v!r}")
    return tuple(_vec(w, 2, key, src) for w in v)


def _numbers(v, key, src) -> tuple[float, ...]:
    """A non-empty list of numbers."""
    if not isinstance(v, list) or not v:
        raise ScenarioError(f"{src}: {key} must be a non-empty list of numbers, got {v!r}")
    return tuple(_num(x, key, src) for x in v)


# Each schema type (schema.Key.type) and how a value of it is read.
_READERS = {
    "number": _num,
    "number | None": _num,
    "integer": _int,
    "boolean": _bool,
    "string": _str,
    "[x, y]": lambda v, k, s: _vec(v, 2, k, s),
    "[x, y] | None": lambda v, k, s: _vec(v, 2, k, s),
    "[x, y, yaw]": lambda v, k, s: _vec(v, 3, k, s),
    "tuple[number, number, number, number] | None": lambda v, k, s: _vec(v, 4, k, s),
    "tuple[[x, y], ...]": _points,
    "tuple[number, ...]": _numbers,
}


def _read(tab: dict, table: Table, where: str, src: str, skip=()) -> dict:
    """The keys ``tab`` holds (of the schema's ``table``), each read as its type says; unknown keys
    are a ScenarioError suggesting the closest valid one. Absent keys stay absent: their defaults
    are the dataclasses'."""
    _check_keys(tab, table.names, where, src)
    types = {k.name: k.type for k in table.keys}
    return {k: _READERS[types[k]](v, where + k, src) for k, v in tab.items() if k not in skip}


def _read_table(data: dict, table: Table, src: str) -> dict:
    """The keys the file's ``[table]`` holds, read as :func:`_read` does."""
    return _read(_table(data, table.name, src), table, f"{table.name}.", src)


def _table(data: dict, key: str, src: str) -> dict:
    v = data.get(key, {})
    if not isinstance(v, dict):
        raise ScenarioError(f"{src}: {key} must be a table ([{key}]), got {v!r}")
    return v


def _build(cls, src: str, where: str = "", **kw):
    """``cls(**kw)``, its range checks (``__post_init__``) as a ScenarioError naming the file."""
    try:
        return cls(**kw)
    except ValueError as e:
        raise ScenarioError(f"{src}: {where}{e}") from None


def builtin_names() -> list[str]:
    """The built-in scenarios' names (``ddm_mujoco/scenarios/*.toml``)."""
    d = resources.files("ddm_mujoco.scenarios")
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def builtin_path(name: str) -> Path:
    """The file of built-in scenario ``name``."""
    if name not in builtin_names():
        raise ScenarioError(f"unknown scenario {name!r}; valid: {', '.join(builtin_names())}")
    return Path(str(resources.files("ddm_mujoco.scenarios") / f"{name}.toml"))


def load_scenario(path: str | Path, overrides: dict | None = None) -> Scenario:
    """The scenario in the TOML file ``path``, with ``overrides`` (dotted keys, as ``--set``)."""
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
    ``true``, ``[1, 2]``, ``"text"``), else kept as the text typed; a ScenarioError without
    ``=``."""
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


# -- the file, table by table -----------------------------------------------------------------
def parse_scenario(data: dict, src: str = "<scenario>", base_dir: Path | None = None) -> Scenario:
    """A scenario file's contents (``data``, as ``tomllib`` reads it) as a :class:`Scenario`:
    every key typed by the schema, every range checked by the dataclass it fills; ``src`` names
    the file in messages and ``base_dir`` is where a map path is looked for."""
    values = _read(data, TOP, "", src, skip=_TABLE_KEYS)
    for k in ("name", "start", "destination"):
        if k not in data:
            raise ScenarioError(f"{src}: missing key {k!r}")
    mp = _load_map(values.pop("map"), src, base_dir) if "map" in values else None
    for table in (ROBOT, LIDAR, ROUTE):
        tab = _read_table(data, table, src)
        values.update({SCENARIO_FIELD[table.name, k]: v for k, v in tab.items()})
    planner, params = _read_planner(data, src)
    configs = {
        t.name: _build(cls, src, **_read_table(data, t, src))
        for t, cls in ((FAULTS, FaultConfig), (TRACKING, TrackerConfig), (CROWD, CrowdConfig))
    }
    sc = _build(
        Scenario,
        src,
        map=mp,
        planner=planner,
        planner_params=params,
        obstacles=_read_obstacles(data, src),
        source=src,
        **configs,
        **values,
    )
    _check_placement(sc, src)
    return sc


def _load_map(name: str, src: str, base_dir: Path | None) -> OccupancyMap:
    """A built-in map by name, else a map file relative to the scenario's folder."""
    path = C.map_path(name)
    if not path.is_file():
        path = (base_dir or Path(".")) / name
    try:
        return load_map(path)
    except MapError as e:
        raise ScenarioError(f"{src}: map {name!r}: {e}") from None


def _read_planner(data: dict, src: str) -> tuple[str, dict]:
    """``[planner]``: the planner's name and its parameters, typed by the schema; numbers >= 0
    (but for PLANNER_SIGNED_KEYS), a period of at least MIN_PERIOD, and for a built-in planner
    its config built from the keys it reads, so that its own range checks apply."""
    params = _read_table(data, PLANNER, src)
    name = params.pop("name", Scenario.planner)
    for k, v in params.items():
        if isinstance(v, float) and k not in PLANNER_SIGNED_KEYS and not v >= 0:
            raise ScenarioError(f"{src}: planner.{k} must be >= 0, got {v!r}")
    if params.get("period", MIN_PERIOD) < MIN_PERIOD - 1e-12:
        raise ScenarioError(
            f"{src}: planner.period must be >= {MIN_PERIOD} s, got {params['period']}"
        )
    if name in BUILT_IN:  # its config, from the keys it reads: its own range checks
        config = BUILT_IN[name].config
        own = {f.name for f in fields(config)} - {"speed"}
        _build(config, src, **{k: v for k, v in params.items() if k in own})
    return name, params


def _read_obstacles(data: dict, src: str) -> tuple[ObstacleSpec, ...]:
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise ScenarioError(f"{src}: obstacles must be an array of tables ([[obstacles]])")
    return tuple(_read_obstacle(o, i, src) for i, o in enumerate(obstacles))


def _read_obstacle(o, i: int, src: str) -> ObstacleSpec:
    """``[[obstacles]]`` number ``i``: its keys typed by the schema, a motion it names, no key that
    its motion would ignore; a person's radius CrowdNav's unless the file gives one."""
    where = f"obstacles[{i}]."
    if not isinstance(o, dict):
        raise ScenarioError(f"{src}: obstacles[{i}] must be a table")
    kw = _read(o, OBSTACLES, where, src)
    if "position" not in kw:
        raise ScenarioError(f"{src}: missing key {where}position")
    motion = kw.setdefault("motion", "static")
    if motion not in MOTIONS:
        raise ScenarioError(f"{src}: {where}motion {motion!r} is not one of {', '.join(MOTIONS)}")
    idle = sorted(
        set(kw) & {k for ks in MOTION_KEYS.values() for k in ks} - set(MOTION_KEYS[motion])
    )
    if idle:
        own = MOTION_KEYS[motion]
        takes = f"takes {', '.join(own)}" if own else "takes no motion keys"
        raise ScenarioError(
            f"{src}: {where}{idle[0]} does nothing for a {motion} obstacle (a {motion} "
            f"obstacle {takes})"
        )
    if not kw.setdefault("name", f"o{i}"):
        raise ScenarioError(f"{src}: {where}name must be a non-empty string, got ''")
    if motion in PEOPLE:
        kw.setdefault("radius", PERSON_RADIUS)
    return _build(ObstacleSpec, src, f"{where[:-1]}: ", **kw)


def _check_placement(sc: Scenario, src: str) -> None:
    """Start and destination clear of the static obstacles and, with a map, inside it and off
    its walls (by ROBOT_CLEARANCE)."""
    ends = (("start", sc.start[:2]), ("destination", sc.destination))
    for o in sc.obstacles:
        if o.moving:
            continue
        for what, p in ends:
            gap = ((p[0] - o.position[0]) ** 2 + (p[1] - o.position[1]) ** 2) ** 0.5 - o.radius
            if gap < ROBOT_CLEARANCE:
                raise ScenarioError(
                    f"{src}: {what} {tuple(p)} is inside (or within {ROBOT_CLEARANCE} m "
                    f"of) static obstacle {o.name!r}"
                )
    if sc.map is None:
        return
    x0, y0, x1, y1 = sc.map.bounds
    for what, p in ends:
        if not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1):
            raise ScenarioError(f"{src}: {what} {tuple(p)} is outside the map {sc.map.bounds}")
        if float(sc.map.clearance(list(p))[0]) < ROBOT_CLEARANCE:
            raise ScenarioError(f"{src}: {what} {tuple(p)} is inside a wall of map {sc.map.name!r}")
