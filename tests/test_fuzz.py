"""Every key of every built-in scenario (and every header field of a map file), set to values of
the wrong type, range and shape: loading either succeeds or is a ScenarioError (MapError) that
names the key; never another exception. Load only, no episode."""

from __future__ import annotations

import math
import tomllib
from copy import deepcopy

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ddm_mujoco import schema
from ddm_mujoco.scenario import ScenarioError, builtin_names, builtin_path, parse_scenario
from ddm_mujoco.world.maps import MapError, parse_map

BAD = [math.nan, math.inf, -math.inf, -1.0, 0, 0.0, 1e12, -1e12, 2.5, "x", "", True, False, [],
       [1.0], [1.0, 2.0, 3.0, 4.0, 5.0], [[1.0, 2.0], "x"], [math.nan, 0.0], {"a": 1}, {}]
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
@settings(max_examples=400, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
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
    text = "\n".join(f"{field}: {value}" if ln.startswith(field + ":") else ln for ln in lines) + "\n"
    with pytest.raises(MapError) as e:
        parse_map(text)
    assert field in str(e.value), str(e.value)
