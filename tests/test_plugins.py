"""Planners from outside the package: module:Class, file.py:Class and installed entry points,
through run, bench and barn (examples/potential_field.py is the plug-in)."""

import csv
import json
from pathlib import Path

import pytest

from ddm_mujoco.cli import main
from ddm_mujoco.nav.planners import (
    LocalPlanner,
    PlannerContext,
    PluginError,
    make_planner,
    planning_period,
)
from ddm_mujoco.nav.planners import plugins as plugins_mod

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PF = f"{EXAMPLES / 'potential_field.py'}:PotentialField"


def test_a_file_plugin_runs_and_keeps_its_period(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "empty", "--planner", PF, "--no-video", "--quiet", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["outcome"] == "success" and m["collisions"] == 0 and m["planner"] == PF
    assert m["planning_period"] == 0.25
    pl = make_planner(PF, {}, 0.3, 1.0)
    assert isinstance(pl, LocalPlanner) and planning_period(PF, pl, {"period": 0.5}) == 0.5


def test_a_module_plugin_runs_in_bench_and_barn(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))  # forked workers inherit it
    name = "potential_field:PotentialField"
    out = tmp_path / "b"
    assert (
        main(
            [
                "bench",
                "--planners",
                f"straight,{name}",
                "--family",
                "open-static",
                "--seeds",
                "0-1",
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
    assert [r["planner"] for r in rows] == ["straight", "straight", name, name]
    assert all(r["outcome"] in ("success", "collision", "timeout", "stuck") for r in rows)
    from test_barn import synthetic_world

    synthetic_world(tmp_path, 3)
    assert (
        main(
            [
                "barn",
                "--data",
                str(tmp_path),
                "--worlds",
                "3",
                "--planner",
                name,
                "--quiet",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 0
    )
    (row,) = csv.DictReader(open(tmp_path / "o" / "results.csv"))
    assert row["planner"] == name and row["outcome"] != "error"


class _FakeEntryPoint:
    def __init__(self, name, value, obj):
        self.name, self.value, self._obj = name, value, obj

    def load(self):
        return self._obj


def test_an_installed_plugin_is_listed_and_runs_by_name(tmp_path, monkeypatch, capsys):
    from potential_field import PotentialField  # examples/ is on sys.path (fixture below)

    fake = [_FakeEntryPoint("potential-field", "my_pkg.pf:PotentialField", PotentialField)]
    monkeypatch.setattr(
        plugins_mod,
        "entry_points",
        lambda group: fake if group == plugins_mod.ENTRY_POINT_GROUP else [],
    )
    assert main(["list", "--planners"]) == 0
    listed = capsys.readouterr().out
    assert "potential-field" in listed and "my_pkg.pf:PotentialField" in listed and "ddm " in listed
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "empty",
                "--planner",
                "potential-field",
                "--no-video",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert json.loads((out / "metrics.json").read_text())["outcome"] == "success"


@pytest.fixture(autouse=True)
def _examples_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))


def test_bad_plugin_names_are_clear_errors(tmp_path, capsys):
    for name, says in [
        ("nosuch", "unknown planner 'nosuch'"),
        ("no_such_module_xyz:Planner", "cannot import module"),
        (f"{EXAMPLES / 'potential_field.py'}:Nope", "has no 'Nope'"),
        ("missing/file.py:P", "not found"),
    ]:
        assert (
            main(
                [
                    "run",
                    "empty",
                    "--planner",
                    name,
                    "--no-video",
                    "--quiet",
                    "--out",
                    str(tmp_path / "x"),
                ]
            )
            == 2
        )
        assert says in capsys.readouterr().err
    with pytest.raises(PluginError, match="no plan"):
        make_planner("builtins:repr", {}, 0.3, 1.0)  # builds a str
    with pytest.raises(PluginError, match="building it from a PlannerContext failed"):
        make_planner(f"{EXAMPLES / 'potential_field.py'}:PlannerContext", {}, 0.3, 1.0)
    with pytest.raises(PluginError, match="not a class or callable"):
        make_planner(f"{EXAMPLES / 'potential_field.py'}:__doc__", {}, 0.3, 1.0)
    assert PlannerContext("x", 0.3, 1.0).params == {}


FAILING = '''
from ddm_mujoco.nav.planners import Plan


class Failing:
    """Drives ahead for two cycles, then raises."""

    def __init__(self, context):
        self.cycles = 0

    def plan(self, obs):
        self.cycles += 1
        if self.cycles > 2:
            raise ZeroDivisionError("the third cycle divides by zero")
        return Plan(heading=0.0, speed=0.5)
'''


def test_a_plugin_that_raises_in_plan_ends_its_episode_as_an_error_naming_it(tmp_path, capsys):
    path = tmp_path / "failing.py"
    path.write_text(FAILING)
    name = f"{path}:Failing"
    says = (
        f"PlannerCrashed: planner {name!r} raised in plan() at t = 0.50 s: ZeroDivisionError: "
        "the third cycle divides by zero"
    )
    # run: exit 1, the files written with the error and what was simulated up to it
    out = tmp_path / "run"
    assert (
        main(["run", "empty", "--planner", name, "--no-video", "--quiet", "--out", str(out)]) == 1
    )
    assert says in capsys.readouterr().err
    m = json.loads((out / "metrics.json").read_text())
    assert m["error"] == says and not m["complete"] and m["cycles"] == 2
    assert m["sim_time"] == pytest.approx(0.5) and m["path_length"] > 0.05
    # bench: the plug-in's rows are error rows saying so; the other planner's rows go on
    sweep = tmp_path / "bench"
    assert (
        main(
            [
                "bench",
                "--planners",
                f"{name},straight",
                "--family",
                "open-static",
                "--seeds",
                "0-1",
                "--jobs",
                "1",
                "--quiet",
                "--out",
                str(sweep),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader((sweep / "results.csv").open()))
    assert [(r["planner"], r["outcome"]) for r in rows if r["planner"] == name] == [
        (name, "error")
    ] * 2
    assert all(r["error"] == says for r in rows if r["planner"] == name)
    assert [
        r["outcome"] != "error" and r["error"] == "" for r in rows if r["planner"] == "straight"
    ] == [True, True]


def test_the_planner_table_is_what_list_shows_and_each_entry_builds_its_own_config(capsys):
    """Every built-in planner comes from BUILT_IN: ``ddm-mujoco list --planners`` shows exactly
    its entries; each builds from a PlannerContext, as a plug-in does, a planner whose config is
    its entry's (the preset, then the scenario's keys it reads, less the fixed ones)."""
    from ddm_mujoco import schema
    from ddm_mujoco.nav.planners import BUILT_IN, DEFAULT_PERIOD, PLANNERS, build_planner

    assert main(["list", "--planners"]) == 0
    listed = [
        line.split()[0] for line in capsys.readouterr().out.splitlines() if "built-in" in line
    ]
    assert listed == list(BUILT_IN) == list(PLANNERS) == list(DEFAULT_PERIOD)
    readers = {p for k in schema.PLANNER.keys for p in k.planners}
    assert readers == set(BUILT_IN)  # the scenario's [planner] keys come from the table too
    params = {"margin": 0.42, "refine": 1, "n_v": 7, "samples": 33}
    for name, entry in BUILT_IN.items():
        planner = build_planner(PlannerContext(name, 0.3, 0.8, params=params, top_speed=2.0))
        config = planner.config
        assert type(config) is entry.config and config.speed == 0.8
        for k in params:
            if hasattr(config, k) and k not in entry.fixed:
                assert getattr(config, k) == params[k], (name, k)
        for k in entry.fixed:
            assert getattr(config, k) == getattr(entry.config(), k), (name, k)  # the paper's
        if entry.evades:
            assert config.evade_speed == 2.0
    assert (
        BUILT_IN["ddm"].preset["alpha"] == 1.0
        and build_planner(PlannerContext("ddm-paper", 0.3, 1.0, params={"alpha": 1.0})).config.alpha
        == 0.0
    )
