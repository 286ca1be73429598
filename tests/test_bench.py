"""The sweep runner: a small 2-planner x 2-family x 5-seed sweep, error rows, and Ray parity."""

import csv
from dataclasses import replace

import numpy as np
import pytest

from ddm_mujoco.bench import cases as bench
from ddm_mujoco.bench.families import FAMILIES, generate, solvable
from ddm_mujoco.cli import main
from ddm_mujoco.scenario import ROUTE_MARGIN
from ddm_mujoco.world.obstacles import ObstacleSpec


def test_small_sweep_writes_results_and_summary(tmp_path):
    out = tmp_path / "b"
    rc = main(
        [
            "bench",
            "--planners",
            "ddm,dwa",
            "--family",
            "open-static,headon",
            "--seeds",
            "0-4",
            "--jobs",
            "2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 20
    assert {r["planner"] for r in rows} == {"ddm", "dwa"}
    assert all(r["outcome"] in ("success", "collision", "timeout", "stuck") for r in rows)
    text = (out / "summary.md").read_text()
    assert "| open-static | ddm | 5 |" in text and "| headon | dwa | 5 |" in text
    assert "![" in text and "(summary.png)" in text  # the sweep's picture, beside its table
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_outcome_shares_count_every_episode_once():
    from ddm_mujoco.output.figures import OUTCOMES, outcome_shares

    rows = (
        [{"family": "a", "planner": "p", "outcome": "success", "time_to_goal": 10.0}] * 3
        + [{"family": "a", "planner": "p", "outcome": "collision"}]
        + [
            {"family": "b", "planner": "p", "outcome": "incomplete"},
            {"family": "b", "planner": "q", "outcome": "error"},
        ]
    )
    pairs, shares = outcome_shares(rows)
    assert pairs == [("a", "p"), ("b", "p"), ("b", "q")]
    total = sum(shares[k] for k in (*OUTCOMES, "other"))
    assert np.allclose(total, 1.0)
    assert shares["success"][0] == pytest.approx(0.75) and shares["collision"][0] == pytest.approx(
        0.25
    )
    assert shares["other"][1] == 1.0 and shares["error"][2] == 1.0


def test_a_failing_episode_is_an_error_row_and_the_sweep_goes_on(monkeypatch):
    import ddm_mujoco.bench.families as fam

    real = fam.generate_case

    def flaky(family, seed, planner="ddm"):
        if seed == 1:
            raise RuntimeError("boom")
        return real(family, seed, planner)

    monkeypatch.setattr(fam, "generate_case", flaky)  # worker processes fork with the patch
    rows = bench.run_sweep([("headon", "dwa", s) for s in (0, 1, 2)], jobs=2, progress=False)
    assert [r["outcome"] == "error" for r in rows] == [False, True, False]
    assert "boom" in rows[1]["error"]


def test_run_case_turns_exceptions_into_error_rows(monkeypatch):
    import ddm_mujoco.simulation as sim

    def explode(*a, **k):
        raise ValueError("planner exploded")

    monkeypatch.setattr(sim, "run_episode", explode)
    row = bench.run_case("headon", "ddm", 0)
    assert row["outcome"] == "error" and "planner exploded" in row["error"]


def test_families_are_seeded_and_reproducible():
    for fam in FAMILIES:
        a, b, c = generate(fam, 3), generate(fam, 3), generate(fam, 4)
        assert a.obstacles == b.obstacles
        assert a.obstacles != c.obstacles or len(a.obstacles) == 0
        for o in a.obstacles:
            top = 1.7 * FAMILIES[fam].speed[1] if fam.startswith("dynabarn") else 1.5
            low = 0.25 if fam == "indoor" else 0.3  # people and small furniture indoors
            assert low <= o.radius <= 2.5 and 0.0 <= o.max_speed <= top


def test_generated_cases_are_solvable_and_rejections_are_counted(monkeypatch):
    import ddm_mujoco.bench.families as fam

    need = 0.25 + ROUTE_MARGIN
    for seed in range(20):
        sc, k = fam.generate_case("open-static", seed)
        assert solvable(sc, need)
    wall = tuple(
        ObstacleSpec(f"w{i}", (10.0, y), radius=0.6) for i, y in enumerate(np.arange(0.5, 40, 1.0))
    )
    closed = replace(generate("open-static", 0), obstacles=wall)
    assert not solvable(closed, need)  # a row of discs 1 m apart across the hall: no way through
    assert solvable(replace(closed, obstacles=wall[:-3]), need)
    first = generate("open-static", 5)
    calls = []

    def picky(sc, clearance):
        calls.append(sc)
        return len(calls) > 2  # the first two draws "close the way"

    monkeypatch.setattr(fam, "solvable", picky)
    sc, k = fam.generate_case("open-static", 5)
    assert k == 2 and sc == calls[2] and sc.obstacles != first.obstacles


@pytest.mark.parametrize("level, mean", [("easy", 0.5), ("medium", 1.0), ("hard", 1.5)])
def test_dynabarn_worlds_follow_the_generator(level, mean):
    for seed in range(10):
        sc = generate(f"dynabarn-{level}", seed)
        assert sc.robot == "jackal" and sc.map is None and 2 <= len(sc.obstacles) <= 6
        for o in sc.obstacles:
            assert o.radius == 0.5 and o.motion == "patrol" and o.moving
            assert abs(np.mean(o.speed_profile) - mean) < 0.25 * mean
            assert np.hypot(o.position[0] - sc.start[0], o.position[1] - sc.start[1]) > 2.5
            ends = np.array([o.position, o.waypoints[-1]])
            assert (
                np.any(np.abs(ends) >= 4.99)
                or np.any(ends[:, 1] <= 0.01)
                or np.any(ends[:, 1] >= 9.99)
            )


def test_ray_executor_gives_the_same_rows_as_the_local_one():
    ray = pytest.importorskip("ray")
    cases = [("headon", "ddm", 0), ("open-static", "dwa", 1)]
    local = bench.run_sweep(cases, jobs=2, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = bench.run_sweep(cases, executor="ray", progress=False)
    finally:
        ray.shutdown()

    def strip(rows):
        return [{k: v for k, v in r.items() if k not in bench.TIMING} for r in rows]

    assert strip(local) == strip(remote)


def test_bench_sweeps_a_scenario_file_over_seeds(tmp_path, capsys):
    f = tmp_path / "walkers.toml"
    f.write_text(
        'name = "walkers"\nstart = [0.0, 0.0, 0.0]\ndestination = [20.0, 0.0]\n'
        "time_limit = 60.0\n[[obstacles]]\nposition = [10.0, 1.5]\nradius = 0.5\n"
        'motion = "random"\nspeed = 1.0\nregion = [4.0, -5.0, 16.0, 5.0]\n'
    )
    out = tmp_path / "b"
    assert (
        main(
            [
                "bench",
                "--planners",
                "straight",
                "--scenario-file",
                str(f),
                "--family",
                "headon",
                "--seeds",
                "0-2",
                "--jobs",
                "2",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert [(r["family"], r["seed"]) for r in rows] == [
        ("headon", "0"),
        ("headon", "1"),
        ("headon", "2"),
        ("walkers", "0"),
        ("walkers", "1"),
        ("walkers", "2"),
    ]
    walkers = [r for r in rows if r["family"] == "walkers"]
    assert all(r["outcome"] != "error" for r in walkers)
    # the seed moves the walker differently
    assert len({r["min_mover_clearance"] for r in walkers}) > 1
    (tmp_path / "bad.toml").write_text(
        'name = "x"\nstart = [0, 0, 0]\ndestination = [1, 1]\nspeeed = 1\n'
    )
    assert (
        main(["bench", "--scenario-file", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "c")])
        == 2
    )
    assert "bad.toml" in capsys.readouterr().err


def test_alternating_timing_takes_turns_and_reports_each_ways_rounds():
    """Round k starts with way k mod len(ways): a slow spell of the machine falls on every way;
    each way is timed once per round after the untimed warm-up, its last result kept."""
    from ddm_mujoco.bench.timing import alternating

    calls = []
    ways = {name: (lambda name=name: calls.append(name) or len(calls)) for name in "abc"}
    timed = alternating(ways, rounds=4, warmup=1)
    rounds = ["abc", "bca", "cab", "abc", "bca"]  # the warm-up round, then the four timed
    assert calls == [name for r in rounds for name in r]
    assert [len(timed[k].times) for k in "abc"] == [4, 4, 4]
    assert timed["c"].result == 14  # its last call was the 14th (b, c, a in the last round)
    for k in "abc":
        assert timed[k].best == min(timed[k].times) >= 0.0
        assert timed[k].median == pytest.approx(float(np.median(timed[k].times)))
    with pytest.raises(ValueError, match="rounds"):
        alternating(ways, rounds=0)


def test_a_study_file_names_its_command_version_and_machine(tmp_path):
    """``write_study`` makes the folder and writes the command, the package's version and the
    machine first, then the study's own fields as given."""
    import json

    from ddm_mujoco import __version__
    from ddm_mujoco.bench.timing import write_study

    path = write_study(tmp_path / "a" / "b.json", "python x.py --seeds 0-1", table=[1], rows=[])
    out = json.loads(path.read_text())
    assert list(out) == ["command", "version", "machine", "table", "rows"]
    assert out["command"] == "python x.py --seeds 0-1" and out["version"] == __version__
    assert out["machine"]["cpus"] >= 1 and out["table"] == [1] and out["rows"] == []
