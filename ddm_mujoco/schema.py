"""The scenario file's keys in one description: every table, and for each key its type, unit,
default and meaning. The scenario loader takes its key sets from here (a key the loader accepts is a
key described here) and the documentation's reference page is generated from it
(:func:`reference_markdown`), so neither can drift from the other.

Tables whose keys are a configuration's fields (``[planner]``, ``[tracking]``, ``[faults]``,
``[[obstacles]]``) are read from those dataclasses: the field's name, annotation, default and the
comment beside it (or the comment lines just above it) in the source.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import MISSING, dataclass, fields

from ddm_mujoco.nav.planners import BUILT_IN
from ddm_mujoco.nav.tracking import TrackerConfig
from ddm_mujoco.world.crowd import CrowdConfig
from ddm_mujoco.world.faults import FaultConfig
from ddm_mujoco.world.obstacles import ObstacleSpec

ROUTE_MARGIN = 0.25  # m beyond the robot radius kept free by the global path (route.margin)
# Units a field's comment may start with ("m/s, robot speed V" -> m/s).
_UNITS = ("m/s^2", "m/s", "rad/s^2", "rad/s", "rad", "1/m", "m", "s", "degrees", "Hz")


@dataclass(frozen=True)
class Key:
    """One key of a scenario file."""

    name: str
    type: str  # TOML type: number, integer, boolean, string, [x, y], table, ...
    unit: str  # SI unit, "" when the key has none
    default: object  # the value used when the key is absent (None: required or none)
    meaning: str
    planners: tuple[str, ...] = ()  # [planner] keys: the built-in planners that read it


@dataclass(frozen=True)
class Table:
    """One table of a scenario file ("" is the file's top level)."""

    name: str
    title: str
    keys: tuple[Key, ...]

    @property
    def names(self) -> set[str]:
        """The table's key names."""
        return {k.name for k in self.keys}


def field_comments(cls) -> dict[str, str]:
    """The comment of each field of dataclass ``cls`` in its source: the one beside the field, or
    the comment lines right above it."""
    out: dict[str, str] = {}
    above: list[str] = []
    for line in inspect.getsource(cls).splitlines():
        s = line.strip()
        if s.startswith("#"):
            above.append(s.lstrip("#").strip())
            continue
        m = re.match(r"([a-z_][a-z0-9_]*)\s*:[^#]*(?:#\s*(.*))?$", s)
        if m and not s.startswith(("def ", "class ", "return")):
            out[m.group(1)] = " ".join([*above, m.group(2) or ""]).strip()
        above = []
    return out


def split_unit(comment: str) -> tuple[str, str]:
    """(unit, meaning) of a field comment that starts with its unit ("m/s, robot speed")."""
    for u in _UNITS:
        m = re.match(rf"{re.escape(u)}(?:[,:]\s*|\s+|$)(.*)", comment)
        if m and not comment[len(u) : len(u) + 1].isalnum():
            return u, m.group(1).strip()
    return "", comment


def _type_name(annotation) -> str:
    t = str(annotation)
    return {"float": "number", "int": "integer", "bool": "boolean", "str": "string"}.get(
        t, t.replace("tuple[float, float]", "[x, y]").replace("float", "number")
    )


def config_keys(cls, skip=(), planners: tuple[str, ...] = ()) -> list[Key]:
    """The keys of a configuration dataclass ``cls`` (its fields less ``skip``)."""
    comments = field_comments(cls)
    out = []
    for f in fields(cls):
        if f.name in skip:
            continue
        default = f.default if f.default is not MISSING else None
        unit, meaning = split_unit(comments.get(f.name, ""))
        out.append(Key(f.name, _type_name(f.type), unit, default, meaning, planners))
    return out


def format_value(v) -> str:
    """A default or value as the reference pages show it (`-` for none)."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "`true`" if v else "`false`"
    if isinstance(v, str):
        return f'`"{v}"`'
    if isinstance(v, tuple):
        return "`[]`" if not v else f"`{list(v)}`"
    return f"`{v:g}`" if isinstance(v, float) else f"`{v}`"


def _planner_keys() -> tuple[Key, ...]:
    """``[planner]``: its name and period, then the config fields of every built-in planner of
    the planner table (a key that several planners read is listed once, with all of them)."""
    periods = ", ".join(f"{e.period:g} s for {n}" for n, e in BUILT_IN.items())
    keys = {
        "name": Key(
            "name",
            "string",
            "",
            "ddm",
            f"the planner: {', '.join(BUILT_IN)}, an "
            "installed plug-in, module:Class or path/to/file.py:Class",
        ),
        "period": Key(
            "period",
            "number",
            "s",
            None,
            f"planning period T (at least 0.05 s; default: the planner's own: {periods})",
        ),
    }
    readers: dict[type, list] = {}
    for entry in BUILT_IN.values():
        readers.setdefault(entry.config, []).append(entry)
    for cls, entries in readers.items():
        who = tuple(e.name for e in entries)
        for k in config_keys(cls, skip=("speed", "period")):
            presets = {
                e.name: e.preset[k.name]
                for e in entries
                if k.name in e.preset and e.preset[k.name] != k.default
            }
            if presets:
                said = ", ".join(f"`{n}`" for n in presets)
                k = Key(
                    k.name,
                    k.type,
                    k.unit,
                    k.default,
                    f"{k.meaning} ({said}: {format_value(next(iter(presets.values())))})",
                    who,
                )
            if k.name in keys:
                keys[k.name] = Key(
                    k.name,
                    k.type,
                    k.unit,
                    keys[k.name].default,
                    keys[k.name].meaning,
                    keys[k.name].planners + who,
                )
            else:
                keys[k.name] = Key(k.name, k.type, k.unit, k.default, k.meaning, who)
    return tuple(keys.values())


TOP = Table(
    "",
    "top level",
    (
        Key(
            "name",
            "string",
            "",
            None,
            "the scenario's name (required): the output folder and the title",
        ),
        Key("description", "string", "", "", "one line shown by `ddm-mujoco list`"),
        Key(
            "map",
            "string",
            "",
            None,
            "a built-in map name or a map file's path (relative to the scenario "
            "file); none: an open floor",
        ),
        Key("start", "[x, y, yaw]", "m, m, rad", None, "the robot's start pose (required)"),
        Key("destination", "[x, y]", "m", None, "where the robot goes (required)"),
        Key("time_limit", "number", "s", 300.0, "simulated time before the run ends as a timeout"),
        Key("timestep", "number", "s", 0.005, "physics step"),
        Key(
            "seed",
            "integer",
            "",
            0,
            "seeds the obstacles' scripts, sensor faults and sampling planners",
        ),
        Key(
            "goal_tolerance",
            "number",
            "m",
            0.5,
            "distance to the destination that counts as arrived",
        ),
        Key(
            "stuck_time",
            "number",
            "s",
            30.0,
            "time without 0.5 m of route progress that ends the run as stuck",
        ),
        Key(
            "mapping",
            "boolean",
            "",
            False,
            "route mode `mapping`: the route is replanned every cycle on an "
            "occupancy grid the robot builds from its own scans (no prior map for the route)",
        ),
        Key("robot", "table", "", None, "[robot]"),
        Key("lidar", "table", "", None, "[lidar]"),
        Key("route", "table", "", None, "[route]"),
        Key("planner", "table", "", None, "[planner]"),
        Key("tracking", "table", "", None, "[tracking]"),
        Key("faults", "table", "", None, "[faults]"),
        Key("crowd", "table", "", None, "[crowd]"),
        Key("obstacles", "array of tables", "", None, "[[obstacles]]"),
    ),
)
ROBOT = Table(
    "robot",
    "[robot]",
    (
        Key(
            "speed", "number", "m/s", 1.0, "robot speed V (at most what the preset's wheels drive)"
        ),
        Key(
            "preset",
            "string",
            "",
            "diffbot",
            "the robot: diffbot (0.25 m radius disc) or jackal (a 0.51 x 0.43 m box)",
        ),
    ),
)
LIDAR = Table(
    "lidar",
    "[lidar]",
    (
        Key("beams", "integer", "", 360, "beams of the ring (at least 3)"),
        Key("range", "number", "m", 10.0, "the rangefinders' cutoff: no reading beyond it"),
        Key("fov", "number", "degrees", 360.0, "field of view, centred ahead"),
    ),
)
ROUTE = Table(
    "route",
    "[route]",
    (
        Key(
            "margin",
            "number",
            "m",
            ROUTE_MARGIN,
            "kept free beyond the robot radius by the global path; "
            "where it closes the way the route keeps the widest margin that passes (down to "
            "0.05 m, "
            "`route_margin_used` in metrics.json)",
        ),
    ),
)
PLANNER = Table("planner", "[planner]", _planner_keys())
TRACKING = Table("tracking", "[tracking]", tuple(config_keys(TrackerConfig)))
FAULTS = Table("faults", "[faults]", tuple(config_keys(FaultConfig)))
CROWD = Table("crowd", "[crowd]", tuple(config_keys(CrowdConfig)))
OBSTACLES = Table(
    "obstacles",
    "[[obstacles]]",
    tuple(
        Key("name", "string", "", "o<index>", "the obstacle's name (in collision events)")
        if k.name == "name"
        else k
        for k in config_keys(ObstacleSpec)
    ),
)
TABLES = (TOP, ROBOT, LIDAR, ROUTE, PLANNER, TRACKING, FAULTS, CROWD, OBSTACLES)


def reference_markdown() -> str:
    """The reference page of every scenario key (Markdown)."""
    lines = [
        "# Scenario keys",
        "",
        "Generated from `ddm_mujoco/schema.py` at every documentation build: every key a scenario "
        "file may hold, with its type, unit, default and meaning. `--set KEY=VALUE` takes the same "
        "dotted names (`planner.margin=0.3`).",
        "",
    ]
    for t in TABLES:
        lines += [f"## {t.title}", ""]
        planner = t is PLANNER
        head = "| key | type | unit | default | meaning |" + (" planners |" if planner else "")
        lines += [head, "| --- | --- | --- | --- | --- |" + (" --- |" if planner else "")]
        for k in t.keys:
            meaning = k.meaning.replace("|", "\\|") or "-"
            row = (
                f"| `{t.name + '.' if t.name else ''}{k.name}` | {k.type} | {k.unit or '-'} | "
                f"{format_value(k.default)} | {meaning} |"
            )
            if planner:
                row += f" {', '.join(k.planners) or 'all'} |"
            lines.append(row)
        lines.append("")
    return "\n".join(lines)
