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
    for key in (
        "scenario",
        "planner",
        "seed",
        "route_length",
        "min_clearance",
        "max_route_deviation",
        "plan_time_ms",
        "grid_points",
        "planner_failures",
        "sim_time",
        "wall_time",
        "real_time_factor",
    ):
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
    for want in (
        "paper-static",
        "paper-dynamic",
        "corridor-headon",
        "crossing",
        "crowd",
        "empty",
        "office",
    ):
        assert want in names
    for n in names:
        load_scenario(builtin_path(n))


def test_unknown_key_suggests_the_closest(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\ntime_limt = 3\n')
    with pytest.raises(ScenarioError, match=r"time_limt.*did you mean 'time_limit'"):
        load_scenario(f)
    rc = main(
        ["run", "--scenario-file", str(f), "--quiet", "--no-video", "--out", str(tmp_path / "o")]
    )
    assert rc == 2


@pytest.mark.parametrize(
    "body,match",
    [
        ('name = "x"\nstart = [0, 0]\ndestination = [5, 0]\n', "start must be a list of 3"),
        (
            'name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\ntimestep = 0\n',
            "timestep must be > 0",
        ),
        (
            'name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[[obstacles]]\nposition = [1, '
            "1]\n"
            "radius = -1\n",
            "radius must be > 0",
        ),
        (
            'name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[planner]\nresolution = 0\n',
            "resolution must be > 0",
        ),
        (
            'name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[planner]\n'
            "predict_speed_horizon = 0\n",
            "predict_speed_horizon must be > 0",
        ),
        ('name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\nmap = "nope"\n', "not found"),
        ('name = "x"\nstart = [0, 0, 0\n', "malformed TOML"),
        (
            'name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[[obstacles]]\nposition = '
            "[5.5, 0]\n"
            "radius = 1\n",
            "destination .* inside",
        ),
        (
            'name = "x"\nmap = "hall"\nstart = [0.5, 0.5, 0]\ndestination = [27.5, 103.5]\n',
            "start .* inside a wall",
        ),
        (
            'name = "x"\nmap = "hall"\nstart = [23.5, 38.5, 0]\ndestination = [500, 3]\n',
            "outside the map",
        ),
        (
            'name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[planner]\nperception = 1\n',
            "perception must be at least planner.neighbour_radius",
        ),
        (
            'name = "x"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[planner]\nescape = 1\n',
            "escape must be true or false",
        ),
    ],
)
def test_bad_scenarios_name_file_key_and_problem(tmp_path, body, match):
    f = tmp_path / "bad.toml"
    f.write_text(body)
    with pytest.raises(ScenarioError, match=match) as e:
        load_scenario(f)
    assert "bad.toml" in str(e.value)


def test_unreachable_destination_is_exit_2_before_the_run(tmp_path):
    f = tmp_path / "walled.toml"
    (tmp_path / "box.txt").write_text("resolution: 1\n---\n#######\n#..#..#\n#..#..#\n#######\n")
    f.write_text('name = "w"\nmap = "box.txt"\nstart = [1.5, 1.5, 0]\ndestination = [4.5, 1.5]\n')
    rc = main(
        ["run", "--scenario-file", str(f), "--quiet", "--no-video", "--out", str(tmp_path / "o")]
    )
    assert rc == 2
    assert not (tmp_path / "o" / "metrics.json").exists()


def test_existing_out_is_not_overwritten_without_force(tmp_path):
    rc, _ = run_cli(tmp_path, "empty", "--set", "time_limit=2")
    assert rc == 0
    rc2, _ = run_cli(tmp_path, "empty", "--set", "time_limit=2")
    assert rc2 == 2
    rc3, _ = run_cli(tmp_path, "empty", "--set", "time_limit=2", "--force")
    assert rc3 == 0


def test_unknown_scenario_and_planner_list_the_valid_ones(tmp_path, capsys):
    assert main(["run", "nope", "--no-video", "--quiet"]) == 2
    assert "paper-dynamic" in capsys.readouterr().err
    assert main(["run", "empty", "--planner", "nope", "--no-video", "--quiet"]) == 2
    assert "ddm-paper" in capsys.readouterr().err
