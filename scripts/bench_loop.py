"""Closed-loop targets: success / collision-free rates over seeds, and real-time factors.

    python scripts/bench_loop.py --scenario paper-dynamic --planners ddm,ddm-paper --seeds 0-49

Runs episodes in worker processes (default: all cores), prints a table per planner and writes
JSON with every episode's metrics (default ``bench_loop.json``). ``--set key=value`` overrides
scenario keys for every episode (e.g. ``planner.period=0.5``).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ddm_mujoco.bench.cases import parse_seeds
from ddm_mujoco.scenario import builtin_path, load_scenario, parse_overrides
from ddm_mujoco.simulation import run_episode


def one(job):
    scenario, planner, seed, overrides = job
    sc = load_scenario(builtin_path(scenario), overrides)
    try:
        m = run_episode(sc, seed=seed, planner=planner).metrics
    except Exception as e:  # recorded, never dropped
        m = {
            "scenario": scenario,
            "planner": planner,
            "seed": seed,
            "outcome": "error",
            "success": False,
            "collisions": None,
            "error": f"{type(e).__name__}: {e}",
        }
    m.pop("collision_events", None)
    return m


def summary(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["outcome"] != "error"]
    rtf = [r["real_time_factor"] for r in ok]
    return {
        "episodes": len(rows),
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "collision_free_rate": float(np.mean([r.get("collisions") == 0 for r in rows])),
        "outcomes": {
            o: sum(r["outcome"] == o for r in rows)
            for o in ("success", "collision", "timeout", "stuck", "error")
        },
        "mean_time_to_goal": float(np.mean([r["time_to_goal"] for r in ok if r["success"]]))
        if any(r["success"] for r in ok)
        else None,
        "min_clearance_median": float(
            np.median([r["min_clearance"] for r in ok if r["min_clearance"] is not None])
        )
        if ok
        else None,
        "plan_ms_p50": float(np.median([r["plan_time_ms"]["p50"] for r in ok])) if ok else None,
        "rtf_median": float(np.median(rtf)) if rtf else None,
        "rtf_min": float(np.min(rtf)) if rtf else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenario", default="paper-dynamic")
    ap.add_argument("--planners", default="ddm,ddm-paper")
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default="bench_loop.json")
    a = ap.parse_args()
    overrides = parse_overrides(a.set)
    planners = a.planners.split(",")
    jobs = [(a.scenario, p, s, overrides) for p in planners for s in parse_seeds(a.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=a.jobs) as ex:
        rows = list(ex.map(one, jobs))
    wall = time.perf_counter() - t0
    result = {
        "scenario": a.scenario,
        "seeds": a.seeds,
        "overrides": overrides,
        "wall_s": wall,
        "summary": {},
        "episodes": rows,
    }
    print(
        f"{a.scenario}, seeds {a.seeds}, overrides {overrides or '-'} ({wall:.0f} s wall, "
        f"{a.jobs} workers)"
    )
    print(
        f"{'planner':>10} {'n':>4} {'success':>8} {'coll-free':>9} {'timeout':>7} {'stuck':>5} "
        f"{'error':>5} {'t_goal s':>8} {'clear m':>7} {'plan ms':>7} {'RTF med':>7} {'RTF min':>7}"
    )
    for p in planners:
        s = summary([r for r in rows if r["planner"] == p])
        result["summary"][p] = s
        o = s["outcomes"]

        def fmt(v, f):
            return f.format(v) if v is not None else "-"

        print(
            f"{p:>10} {s['episodes']:4d} {s['success_rate']:8.2f} {s['collision_free_rate']:9.2f} "
            f"{o['timeout']:7d} {o['stuck']:5d} {o['error']:5d} "
            f"{fmt(s['mean_time_to_goal'], '{:8.1f}'):>8} "
            f"{fmt(s['min_clearance_median'], '{:7.2f}'):>7} "
            f"{fmt(s['plan_ms_p50'], '{:7.2f}'):>7} {fmt(s['rtf_median'], '{:7.1f}'):>7} "
            f"{fmt(s['rtf_min'], '{:7.1f}'):>7}"
        )
    with open(a.out, "w") as f:
        json.dump(result, f, indent=2, default=float)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
