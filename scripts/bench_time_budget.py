"""Where a planner's time goes: the seconds an episode takes beyond the route at V, split by the
plan's mode and by the part of the route the robot is on.

Every planning cycle of a successful episode is one interval of the trajectory: its plan's mode
(following the path at V, following it below V on a finer level of the grid, yielding,
sidestepping, evading, ...), how long it lasted and how far the robot got along the route in it
(its projection on the route, m). The time lost in a cycle is its length less the route progress
over V: summed over the episode, the episode's time less its route progress over V (the route's
length short of the goal tolerance). A step sideways makes no progress: a detour's way back to
the route is lost time too. The same sums are split by the third of the route the robot was on
when the cycle began (leaving the start, the middle, the approach to the destination).

    python scripts/bench_time_budget.py --family crowdnav-circle --seeds 0-99 [--jobs 2]

Prints, per family, the mean time of the successes, the route's time at V and the lost seconds
per episode by mode and by third; writes JSON (default
``benchmarks/results/time_budget.json``) with the table and every episode's sums.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ddm_mujoco.bench.cases import parallel_map, parse_seeds
from ddm_mujoco.bench.families import generate_case
from ddm_mujoco.bench.timing import write_study
from ddm_mujoco.nav.localgrid import RouteTrack
from ddm_mujoco.nav.planners.base import PlanMode
from ddm_mujoco.simulation import run_episode

BELOW_V = "following the path below V"  # following on a finer level at its speed share
THIRDS = ("first third", "middle third", "last third")


def _mode(plan, speed: float) -> str:
    """The cycle's mode, following split at V (its plan's speed below V: a finer level's share)."""
    if plan.mode is PlanMode.FOLLOWING and plan.speed < speed - 1e-9:
        return BELOW_V
    return plan.mode.value


def budget(family: str, seed: int, planner: str) -> dict:
    """One episode of ``family``: its outcome, time and, when it succeeds, the seconds spent,
    the route progress (m) and the seconds lost, by mode and by third of the route."""
    sc, _ = generate_case(family, seed, planner)
    ep = run_episode(sc, keep_plans=True)
    m = ep.metrics
    row = {"family": family, "seed": seed, "outcome": m["outcome"], "time": m["time_to_goal"]}
    if m["outcome"] != "success":
        return row
    V = sc.speed
    t = ep.trajectory[:, 0]
    route = RouteTrack.of(ep.route)
    s = route.project(ep.trajectory[:, 1:3])[1]  # route progress at every step, m
    end = float(m["time_to_goal"])
    spent, progress, lost, by_third = (defaultdict(float) for _ in range(4))
    starts = [tp for tp, _ in ep.plans] + [end]
    for (tp, plan), t1 in zip(ep.plans, starts[1:], strict=True):
        t1 = min(t1, end)
        if t1 <= tp:
            continue
        a, b = np.searchsorted(t, [tp, t1])
        b = min(b, len(t) - 1)
        ds = float(s[b] - s[a])
        k = _mode(plan, V)
        loss = (t1 - tp) - ds / V
        spent[k] += t1 - tp
        progress[k] += ds
        lost[k] += loss
        by_third[THIRDS[min(2, int(3 * s[a] / max(route.length, 1e-9)))]] += loss
    row.update(
        route_time=route.length / V,
        spent=dict(spent),
        progress=dict(progress),
        lost=dict(lost),
        lost_by_third=dict(by_third),
    )
    return row


def summarise(family: str, rows: list[dict]) -> dict:
    """The family's line: successes, mean time, route time, and per episode the seconds spent and
    lost by mode (with the mode's route progress, m/s) and lost by third."""
    ok = [r for r in rows if r["outcome"] == "success"]
    n = len(ok)
    modes = sorted(
        {k for r in ok for k in r["spent"]}, key=lambda k: -sum(r["lost"].get(k, 0) for r in ok)
    )
    line = {
        "family": family,
        "episodes": len(rows),
        "successes": n,
        "time": float(np.mean([r["time"] for r in ok])) if n else None,
        "route_time": float(np.mean([r["route_time"] for r in ok])) if n else None,
        "modes": {},
        "lost_by_third": {},
    }
    for k in modes:
        spent = sum(r["spent"].get(k, 0.0) for r in ok)
        line["modes"][k] = {
            "seconds": spent / n,
            "lost": sum(r["lost"].get(k, 0.0) for r in ok) / n,
            "progress_m_per_s": sum(r["progress"].get(k, 0.0) for r in ok) / max(spent, 1e-9),
        }
    for k in THIRDS:
        line["lost_by_third"][k] = sum(r["lost_by_third"].get(k, 0.0) for r in ok) / max(n, 1)
    return line


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--family", action="append", default=None, help="(repeatable)")
    ap.add_argument("--seeds", default="0-99")
    ap.add_argument("--planner", default="ddm")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default="benchmarks/results/time_budget.json")
    a = ap.parse_args()
    families = a.family or ["crowdnav-circle"]
    cases = [(f, s, a.planner) for f in families for s in parse_seeds(a.seeds)]
    rows = parallel_map(
        budget,
        cases,
        jobs=a.jobs,
        progress=False,
        on_error=lambda c, e: {"family": c[0], "seed": c[1], "outcome": "error", "error": e},
    )
    table = [summarise(f, [r for r in rows if r["family"] == f]) for f in families]
    for line in table:
        if not line["successes"]:
            print(f"{line['family']}: no success")
            continue
        print(
            f"\n{line['family']}: {line['successes']} of {line['episodes']} succeed in "
            f"{line['time']:.2f} s; the route at V takes {line['route_time']:.2f} s"
        )
        print(f"  {'mode':28s} {'s / episode':>11s} {'lost s':>7s} {'progress m/s':>12s}")
        for k, v in line["modes"].items():
            print(f"  {k:28s} {v['seconds']:11.2f} {v['lost']:7.2f} {v['progress_m_per_s']:12.2f}")
        thirds = ", ".join(f"{k} {v:.2f}" for k, v in line["lost_by_third"].items())
        print(f"  lost s by the route's thirds: {thirds}")
    command = (
        "python scripts/bench_time_budget.py "
        + " ".join(f"--family {f}" for f in families)
        + f" --seeds {a.seeds}"
        + (f" --planner {a.planner}" if a.planner != "ddm" else "")
        + (f" --jobs {a.jobs}" if a.jobs > 1 else "")
    )
    print(f"wrote {write_study(a.out, command, table=table, rows=rows)}")


if __name__ == "__main__":
    main()
