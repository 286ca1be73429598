"""BARN: world files in, results.csv with the challenge's metric out. A tiny synthetic world made
here; one real world from ../shared/barn when that folder is present."""

import csv
import json
from pathlib import Path

import pytest
from helpers import barn_missing, barn_world_dict, shared_barn

from ddm_mujoco.bench.barn import (
    BarnError,
    barn_scenario,
    load_barn_world,
    world_files,
    world_indices,
)
from ddm_mujoco.cli import main

SHARED = shared_barn()


def synthetic_world(folder: Path, index: int = 0) -> Path:
    """Two rows of cylinders with a 1.2 m gap in front of the start, BARN's layout otherwise."""
    p = folder / f"world_{index:03d}.json"
    p.write_text(json.dumps(barn_world_dict(index)))
    return p


def test_loader_and_scenario(tmp_path):
    w = load_barn_world(synthetic_world(tmp_path))
    assert w.obstacles.shape == (33, 2) and w.radius == 0.075
    sc = barn_scenario(w)
    assert len(sc.obstacles) == 33 and sc.destination == (-2.25, 13.0) and sc.map is None
    assert barn_scenario(w, route="reference").route == ((-2.25, 3.0), (-2.25, 13.0))
    assert sc.mapping and not barn_scenario(w, route="straight").mapping  # mapping by default
    assert barn_scenario(w, params={"footprint": 0.3}).planner_params["footprint"] == 0.3
    with pytest.raises(BarnError, match="unknown planner parameter"):
        barn_scenario(w, params={"footprnt": 0.3})


@pytest.mark.parametrize("time,want", [(5.0, 0.5), (10.0, 0.5), (20.0, 0.25), (80.0, 0.125)])
def test_nav_metric_values(tmp_path, time, want):
    w = load_barn_world(synthetic_world(tmp_path))
    assert w.nav_metric(True, time) == pytest.approx(want)
    assert w.nav_metric(False, time) == 0.0


def test_barn_command_writes_results(tmp_path):
    synthetic_world(tmp_path, 0)
    synthetic_world(tmp_path, 1)
    out = tmp_path / "out"
    rc = main(
        [
            "barn",
            "--data",
            str(tmp_path),
            "--worlds",
            "0-5",
            "--planner",
            "ddm",
            "--jobs",
            "1",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert [r["world"] for r in rows] == ["0", "1"]
    for r in rows:
        assert r["success"] == "True" and r["collided"] == "False"
        assert 0.0 < float(r["nav_metric"]) <= 0.5
    assert "| ddm | 2 |" in (out / "summary.md").read_text()


def test_bad_worlds_are_clear_errors(tmp_path):
    with pytest.raises(BarnError, match="not found"):
        world_files(tmp_path / "nope", "0-3")
    with pytest.raises(BarnError, match="none of the worlds"):
        world_files(tmp_path, "0-3")
    with pytest.raises(BarnError, match="cannot read"):
        world_indices("a-b")
    bad = tmp_path / "world_007.json"
    bad.write_text('{"obstacle_radius": 0.075}')
    with pytest.raises(BarnError, match=r"world_007\.json: missing key 'obstacles_xy'"):
        load_barn_world(bad)
    assert main(["barn", "--data", str(tmp_path / "nope"), "--quiet"]) == 2
    synthetic_world(tmp_path, 3)
    for bad in ("planner.footprnt=0.3", "time_limit=5"):
        assert (
            main(
                [
                    "barn",
                    "--data",
                    str(tmp_path),
                    "--worlds",
                    "3",
                    "--set",
                    bad,
                    "--quiet",
                    "--out",
                    str(tmp_path / "o"),
                ]
            )
            == 2
        )


@pytest.mark.skipif(bool(barn_missing("world_001.json")), reason=barn_missing("world_001.json"))
def test_one_real_world_loads_and_runs():
    w = load_barn_world(SHARED / "world_001.json")
    assert len(w.obstacles) > 100 and w.optimal_time > 0
    from ddm_mujoco.simulation import run_episode

    m = run_episode(barn_scenario(w)).metrics
    # as in benchmarks/results/barn/results.csv
    assert m["outcome"] == "success" and m["collisions"] == 0


def test_a_barn_sweep_is_journaled_and_never_overwritten(tmp_path, capsys):
    synthetic_world(tmp_path, 3)
    out = tmp_path / "o"
    args = [
        "barn",
        "--data",
        str(tmp_path),
        "--worlds",
        "3",
        "--planner",
        "straight",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 1 and len((out / "results.jsonl").read_text().splitlines()) == 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["kind"] == "barn" and manifest["settings"]["worlds"] == ["world_003.json"]
    assert main(args) == 2
    assert "--resume" in capsys.readouterr().err
    assert main([*args, "--runs", "2", "--resume"]) == 2
    assert "runs: recorded 1, now 2" in capsys.readouterr().err
    assert main([*args, "--runs", "2", "--force"]) == 0
    assert len(list(csv.DictReader(open(out / "results.csv")))) == 2
