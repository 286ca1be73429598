"""End-to-end: scenarios through the CLI, asserting on metrics.json."""

import json

import pytest

from ddm_mujoco.cli import main
from ddm_mujoco.scenario import ScenarioError, builtin_names, builtin_path, load_scenario


def run_cli(tmp_path, *args):
    out = tmp_path / "out"
    rc = main(["run", *args, "--out", str(out), "--quiet", "--no-video"])
    return rc, out


def test_empty_scenario_reaches_the_goal(tmp_path):
    rc, out = run_cli(tmp_path, "empty")
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["outcome"] == "success" and m["success"] and m["collisions"] == 0
    assert m["path_length"] == pytest.approx(20.0, rel=0.1)
    assert m["time_to_goal"] < 40
    assert (out / "trajectory.csv").stat().st_size > 0 and (out / "trajectory.png").exists()
    for key in ("scenario", "planner", "seed", "route_length", "min_clearance", "max_route_deviation",
                "plan_time_ms", "grid_points", "planner_failures", "sim_time", "wall_time",
                "real_time_factor"):
        assert key in m


def test_paper_static_seed_0_is_collision_free(tmp_path):
    rc, out = run_cli(tmp_path, "paper-static", "--seed", "0")
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["outcome"] == "success" and m["collisions"] == 0
    assert 100 <= m["route_length"] <= 150
    assert m["min_clearance"] > 0
    assert m["plan_time_ms"]["p50"] > 0 and m["grid_points"]["mean"] > 50


def test_straight_planner_collides_on_paper_static(tmp_path):
    rc, out = run_cli(tmp_path, "paper-static", "--planner", "straight", "--set", "time_limit=80")
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["collisions"] >= 1 and m["outcome"] == "collision"


def test_all_builtin_scenarios_load():
    names = builtin_names()
    for want in ("paper-static", "paper-dynamic", "corridor-headon", "crossing", "crowd", "empty"):
        assert want in names
    for n in names:
        load_scenario(builtin_path(n))


def test_unknown_key_suggests_the_closest(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\ntime_limt = 3\n')
    with pytest.raises(ScenarioError, match=r"time_limt.*did you mean 'time_limit'"):
        load_scenario(f)
    rc = main(["run", "--scenario-file", str(f), "--quiet", "--no-video", "--out", str(tmp_path / "o")])
    assert rc == 2


@pytest.mark.parametrize("body,match", [
    ('name = "x"\nstart = [0, 0]\ndestination = [5, 0]\n', "start must be a list of 3"),
    ('name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\ntimestep = 0\n', "timestep must be > 0"),
    ('name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[[obstacles]]\nposition = [1, 1]\n'
     'radius = -1\n', "radius must be > 0"),
    ('name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[planner]\nresolution = 0\n',
     "resolution must be > 0"),
    ('name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\nmap = "nope"\n', "not found"),
    ('name = "x"\nstart = [0, 0, 0\n', "malformed TOML"),
])
def test_bad_scenarios_name_file_key_and_problem(tmp_path, body, match):
    f = tmp_path / "bad.toml"
    f.write_text(body)
    with pytest.raises(ScenarioError, match=match) as e:
        load_scenario(f)
    assert "bad.toml" in str(e.value)
