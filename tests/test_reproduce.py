"""The committed results reproduce, seed for seed, with the versions they were made with.

A few rows of the committed sweeps (successes and failures, scripted movers, ORCA people, a BARN
world) are run again and must give the same outcome and time. The test runs where the installed
mujoco, numpy and scipy are the ones the sweep's manifest records (``pip install -e ".[dev]" -c
constraints.txt`` installs them) and says why it skips elsewhere.
"""

import json
from importlib.metadata import version
from pathlib import Path

import pytest
from helpers import barn_missing, shared_barn

from ddm_mujoco.bench.cases import run_barn_case, run_case

RESULTS = Path(__file__).resolve().parent.parent / "benchmarks" / "results"
PINNED = ("mujoco", "numpy", "scipy")


def _sweep(name: str):
    folder = RESULTS / name
    manifest = json.loads((folder / "manifest.json").read_text())
    rows = [json.loads(line)["row"] for line in (folder / "results.jsonl").open()]
    wrong = {
        p: (manifest["versions"].get(p), version(p))
        for p in PINNED
        if manifest["versions"].get(p) != version(p)
    }
    if wrong:
        pytest.skip(
            f"{name} was made with other versions ({wrong}: made with, installed); "
            f"pip install -e '.[dev]' -c constraints.txt installs those it was made with"
        )
    return rows


BENCH = [
    ("bench_people", "dynabarn-medium", 5),
    ("bench_people", "dynabarn-medium", 11),
    ("bench_people", "dynabarn-hard", 3),
    ("bench_people", "indoor", 14),  # its route planned again from another room
    ("crowdnav", "crowdnav-square", 33),  # a person drawn beside the robot, confirmed early
    ("crowdnav", "crowdnav-circle", 99),
    ("crowdnav", "crowdnav-circle-20", 63),  # a collision in the jam
]


@pytest.mark.parametrize(("sweep", "family", "seed"), BENCH)
def test_a_committed_bench_row_reproduces(sweep, family, seed):
    (row,) = [r for r in _sweep(sweep) if r["family"] == family and r["seed"] == seed]
    again = run_case(family, row["planner"], seed)
    assert again["outcome"] == row["outcome"], (
        again.get("error"),
        again["outcome"],
        row["outcome"],
    )
    assert again["sim_time"] == pytest.approx(row["sim_time"], abs=1e-9)
    assert again["path_length"] == pytest.approx(row["path_length"], rel=1e-9)
    assert again["collisions"] == row["collisions"]


@pytest.mark.parametrize("world", [94, 190])
def test_a_committed_barn_row_reproduces(world):
    name = f"world_{world:03d}.json"
    if barn_missing(name):
        pytest.skip(barn_missing(name))
    (row,) = [r for r in _sweep("barn_fitted") if r["world"] == world]
    again = run_barn_case(
        str(shared_barn() / name), row["planner"], row["run"], row["route"], row["robot"]
    )
    assert again["outcome"] == row["outcome"] and again["time"] == pytest.approx(
        row["time"], abs=1e-9
    )
