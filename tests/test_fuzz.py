"""Every key of every built-in scenario (and every header field of a map file and every field of a
BARN world file), set to values of the wrong type, range and shape: loading either succeeds or is
a ScenarioError (MapError, BarnError) that names the key; never another exception. Through the
command line (a scenario file, ``--set``) a refused value is exit 2 with one line naming the key,
no traceback and no output folder. Load only, no episode."""

from __future__ import annotations

import json
import math
import tomllib
from copy import deepcopy

import pytest
from helpers import to_toml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ddm_mujoco import schema
from ddm_mujoco.cli import main
from ddm_mujoco.scenario import (
    ScenarioError,
    builtin_names,
    builtin_path,
    load_scenario,
    parse_overrides,
    parse_scenario,
)
from ddm_mujoco.world.maps import MapError, parse_map

BAD = [
    math.nan,
    math.inf,
    -math.inf,
    -1.0,
    0,
    0.0,
    1e12,
    -1e12,
    2.5,
    "x",
    "",
    True,
    False,
    [],
    [1.0],
    [1.0, 2.0, 3.0, 4.0, 5.0],
    [[1.0, 2.0], "x"],
    [math.nan, 0.0],
    {"a": 1},
    {},
]
TABLES = {t.name: t for t in schema.TABLES if t.name and t.name != "obstacles"}


def _scenarios() -> dict[str, dict]:
    return {n: tomllib.loads(builtin_path(n).read_text()) for n in builtin_names()}


SCENARIOS = _scenarios()


def _paths() -> list[tuple[str, tuple]]:
    """(scenario, key path) for every key a built-in scenario has, and every key the schema
    describes for its tables and obstacles (present or not)."""
    out = []
    for name, data in SCENARIOS.items():
        out += [(name, (k,)) for k in schema.TOP.names if k not in TABLES and k != "obstacles"]
        for t, table in TABLES.items():
            out += [(name, (t, k)) for k in table.names]
        for i, _ in enumerate(data.get("obstacles", [])):
            out += [(name, ("obstacles", i, k)) for k in schema.OBSTACLES.names]
    return out


PATHS = _paths()


def _set(data: dict, path: tuple, value) -> dict:
    data = deepcopy(data)
    node = data
    for p in path[:-1]:
        node = node.setdefault(p, {}) if isinstance(p, str) else node[p]
    node[path[-1]] = value
    return data


# derandomize: the same 400 draws in every run (CI must not pass or fail by chance)
@settings(
    max_examples=400, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(st.sampled_from(PATHS), st.sampled_from(BAD))
def test_a_bad_value_anywhere_is_refused_naming_the_key_or_loads(where, value):
    name, path = where
    data = _set(SCENARIOS[name], path, value)
    try:
        parse_scenario(data, f"{name}.toml", base_dir=builtin_path(name).parent)
    except ScenarioError as e:
        named = [str(path[-1])]
        if path[0] == "obstacles":  # or the obstacle, when the value makes it cover the start
            o = data["obstacles"][path[1]]
            named += [f"obstacles[{path[1]}]", repr(o.get("name", f"o{path[1]}"))]
        assert any(n in str(e) for n in named), (path, value, str(e))


_STRINGS = {k.name for t in schema.TABLES for k in t.keys if k.type == "string"}


@pytest.mark.parametrize("name", sorted(SCENARIOS))
@pytest.mark.parametrize("value", [math.nan, "x"])
def test_every_key_of_every_built_in_scenario_refuses_nan_and_a_string(name, value):
    """Exhaustively (the first obstacle of each scenario): NaN is never a valid value, nor is a
    string for a key that is not a string (a name, a map, a preset)."""
    for where in (p for p in PATHS if p[0] == name and (p[1][0] != "obstacles" or p[1][1] == 0)):
        path = where[1]
        if value == "x" and path[-1] in _STRINGS:
            continue
        data = _set(SCENARIOS[name], path, value)
        with pytest.raises(ScenarioError) as e:
            parse_scenario(data, f"{name}.toml", base_dir=builtin_path(name).parent)
        assert str(path[-1]) in str(e.value), (path, value, str(e.value))


MAP = """resolution: 0.5
origin: 0.0 0.0
wall_height: 1.5
---
####
#..#
####
"""


@pytest.mark.parametrize("field", ["resolution", "origin", "wall_height"])
@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0", "x", "1 2 3", ""])
def test_a_bad_map_header_field_is_a_map_error_naming_it(field, value):
    lines = MAP.splitlines()
    text = (
        "\n".join(f"{field}: {value}" if ln.startswith(field + ":") else ln for ln in lines) + "\n"
    )
    with pytest.raises(MapError) as e:
        parse_map(text)
    assert field in str(e.value), str(e.value)


# -- through the command line: exit 2, the key named, no traceback, nothing in --out ------------
CLI_BAD = [math.nan, math.inf, -1.0, 0, 1e12, "x", [1.0, 2.0, 3.0, 4.0, 5.0], {"a": 1}, True]
CLI_PLANNER_KEYS = (
    "name",
    "period",
    "resolution",
    "margin",
    "perception",
    "adapt",
    "refine",
    "alpha",
)


def _cli_paths(name: str) -> list[tuple]:
    """paper-static's keys (and those the schema gives it), its tables as a whole, a sample of
    [planner] keys, and every key of its first obstacle."""
    out = [(k,) for k in schema.TOP.names]
    for t, table in TABLES.items():
        keys = CLI_PLANNER_KEYS if t == "planner" else sorted(table.names)
        out += [(t, k) for k in keys]
    out += [("obstacles", 0, k) for k in sorted(schema.OBSTACLES.names)] + [("obstacles", 0)]
    return out


def _refused(name: str):
    """(key path, value, data) of every variant that loading refuses."""
    for path in _cli_paths(name):
        for value in CLI_BAD:
            data = _set(SCENARIOS[name], path, value)
            try:
                parse_scenario(data, f"{name}.toml", base_dir=builtin_path(name).parent)
            except ScenarioError:
                yield path, value, data


def test_every_refused_variant_of_a_scenario_file_is_exit_2_naming_the_key(tmp_path, capsys):
    """The variants of paper-static that loading refuses, each run as `ddm-mujoco run
    --scenario-file`: exit 2, one error line naming the key, no traceback, no --out folder."""
    n = 0
    for path, value, data in _refused("paper-static"):
        f = tmp_path / f"v{n}.toml"
        f.write_text(to_toml(data))
        out = tmp_path / f"out{n}"
        rc = main(["run", "--scenario-file", str(f), "--no-video", "--quiet", "--out", str(out)])
        err = capsys.readouterr().err
        key = str(path[-1]) if isinstance(path[-1], str) else f"obstacles[{path[1]}]"
        assert rc == 2 and "Traceback" not in err and not out.exists(), (path, value, rc, err)
        assert err.startswith("ddm-mujoco: error: ") and err.count("\n") == 1, (path, value, err)
        named = (
            [key, f"obstacles[{path[1]}]", "s1"]
            if path[0] == "obstacles" and len(path) > 1
            else [key]
        )
        assert any(k in err for k in named), (path, value, err)
        assert str(f) in err, (path, value, err)
        n += 1
    assert n > 150  # most bad values are refused; the rest load (a seed of 0, a radius of 1e12 ...)


SET_TEXTS = ["nan", "inf", "-1", "0", "1e12", "x", "[1, 2, 3, 4, 5]", "{a = 1}", "true", ""]


def test_a_bad_set_value_is_exit_2_naming_the_key(tmp_path, capsys):
    """`ddm-mujoco run paper-static --set KEY=VALUE` for every key of the top level and the
    tables (a sample of [planner]'s) with each bad text that loading refuses."""
    keys = [k for k in schema.TOP.names if k not in TABLES and k != "obstacles"]
    keys += [
        f"{t}.{k}"
        for t, table in TABLES.items()
        for k in (CLI_PLANNER_KEYS if t == "planner" else sorted(table.names))
    ]
    n = 0
    for key in keys:
        for text in SET_TEXTS:
            item = f"{key}={text}"
            try:
                load_scenario(builtin_path("paper-static"), parse_overrides([item]))
                continue  # a value it takes: no episode here
            except ScenarioError:
                pass
            out = tmp_path / f"out{n}"
            rc = main(
                ["run", "paper-static", "--set", item, "--no-video", "--quiet", "--out", str(out)]
            )
            err = capsys.readouterr().err
            assert rc == 2 and "Traceback" not in err and not out.exists(), (item, rc, err)
            assert key.split(".")[-1] in err, (item, err)
            n += 1
    # not --set's form; and a speed the robot's wheels cannot drive (refused when the run starts)
    for item in (
        "planner.margin",
        "=1",
        "nosuchkey=1",
        "planner.nosuch=1",
        "robot.speed.x=1",
        "robot.speed=1e12",
    ):
        rc = main(
            [
                "run",
                "paper-static",
                "--set",
                item,
                "--no-video",
                "--quiet",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        err = capsys.readouterr().err
        assert rc == 2 and "Traceback" not in err and not (tmp_path / "o").exists(), (item, err)
        n += 1
    assert n > 100


def _barn_paths(world: dict) -> list[tuple]:
    return [(k,) for k in world] + [(k, c) for k in ("start", "goal") for c in world[k]]


def test_a_bad_barn_world_field_is_a_barn_error_naming_it(tmp_path):
    """Every field of a BARN world file (and of its start and goal) set to each bad value:
    loading succeeds or is a BarnError naming the file and the field; never another exception."""
    from helpers import barn_world_dict

    from ddm_mujoco.bench.barn import BarnError, load_barn_world

    world = barn_world_dict()
    n = 0
    for path in _barn_paths(world):
        for value in BAD:
            f = tmp_path / "world_000.json"
            f.write_text(json.dumps(_set(world, path, value)))
            try:
                load_barn_world(f)
            except BarnError as e:
                assert str(f) in str(e) and ".".join(path) in str(e), (path, value, str(e))
                n += 1
    assert n > 150
