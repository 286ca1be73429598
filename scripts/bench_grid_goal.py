"""Grid & Goal's cost per planning cycle in a closed loop: a built-in scenario driven by its
planner for ``--time`` s of simulated time, the planner's ``local_grid`` (every level it builds
in a cycle, and the choice among them) timed on one BLAS thread. Prints a table and writes JSON
(default ``bench_grid_goal.json``) with the machine and library versions.

    python scripts/bench_grid_goal.py --scenario paper-dynamic --seed 0 --time 60 --repeats 2

Runs are repeated (``--repeats``) and each run's median reported: compare versions by running
this from each checkout back to back, alternating. The first cycle of the first run is reported
on its own: it loads the compiled loops (``nav/lattice.py``), or compiles them with ``--cold``
(which deletes the package's numba cache first).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

import ddm_mujoco
from ddm_mujoco.bench.timing import versions
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import Simulation


def one_run(scenario, planner: str, seed: int) -> tuple[list[float], float]:
    """ms of ``local_grid`` per cycle over one episode, and the s the simulation took to set up
    (build and reset)."""
    t0 = time.perf_counter()
    sim = Simulation(scenario, seed=seed, planner=planner)
    try:
        obs = sim.reset()
        setup = time.perf_counter() - t0
        pl = sim.planner
        build, times = pl.local_grid, []

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            grid = build(*args, **kwargs)
            times.append(1e3 * (time.perf_counter() - t0))
            return grid

        pl.local_grid = timed
        while obs is not None:
            obs, _ = sim.step(pl.plan(obs))
    finally:
        sim.close()
    return times, setup


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="paper-dynamic", help="a built-in scenario")
    ap.add_argument("--planner", default="ddm", help="ddm or astar (both build the grid)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time", type=float, default=60.0, help="s of simulated time per run")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default="bench_grid_goal.json")
    ap.add_argument("--cold", action="store_true", help="delete the numba cache first")
    a = ap.parse_args()
    if a.time <= 0 or a.repeats < 1:
        ap.error("--time must be > 0 and --repeats >= 1")
    cache = [*Path(ddm_mujoco.__file__).parent.rglob("*.nb[ic]")]
    if a.cold:
        for f in cache:
            f.unlink()
    sc = dataclasses.replace(load_scenario(builtin_path(a.scenario)), time_limit=a.time)
    runs = []
    with threadpool_limits(1):
        for _ in range(a.repeats):
            t, setup = one_run(sc, a.planner, a.seed)
            runs.append(
                {
                    "cycles": len(t),
                    "p50_ms": statistics.median(t),
                    "mean_ms": statistics.mean(t),
                    "setup_s": setup,
                }
            )
            if len(runs) == 1:
                first_ms = t[0]
    out = {
        "command": (
            f"python scripts/bench_grid_goal.py --scenario {a.scenario} --planner {a.planner} "
            f"--seed {a.seed} --time {a.time:g} --repeats {a.repeats} --out {a.out}"
            + (" --cold" if a.cold else "")
        ),
        "scenario": a.scenario,
        "planner": a.planner,
        "seed": a.seed,
        "sim_time_s": a.time,
        "runs": runs,
        # the first run's first cycle (and its setup_s, the route's projection among it): the
        # compiled loops loaded from the cache, or compiled (``--cold``, or no cache yet)
        "first_cycle_ms": first_ms,
        "compiled_in_run": a.cold or not cache,
        "versions": versions(),
    }
    print(f"Grid & Goal per cycle: {a.scenario} seed {a.seed}, {a.planner}, {a.time:g} s")
    print("| run | cycles | p50 ms | mean ms |\n| ---: | ---: | ---: | ---: |")
    for k, r in enumerate(runs):
        print(f"| {k + 1} | {r['cycles']} | {r['p50_ms']:.3f} | {r['mean_ms']:.3f} |")
    how = "compiling" if out["compiled_in_run"] else "loading"
    later = [r["setup_s"] for r in runs[1:]]
    print(
        f"first run ({how} the compiled loops): setup {runs[0]['setup_s']:.2f} s, first cycle "
        f"{first_ms:.0f} ms"
        + (f"; later runs' setup {statistics.median(later):.2f} s" if later else "")
    )
    with open(a.out, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
