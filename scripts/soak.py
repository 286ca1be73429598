"""Soak: back-to-back paper-dynamic episodes (moving obstacles) in one process until --hours of
simulated time, reporting resident memory at the start, after the first episode and at the end,
and whether any state went NaN. Writes JSON (default ``soak.json``)."""

from __future__ import annotations

import argparse
import json
import time

from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode


def rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--scenario", default="paper-dynamic")
    ap.add_argument("--out", default="soak.json")
    a = ap.parse_args()
    sc = load_scenario(builtin_path(a.scenario))
    start_rss = rss_mb()
    sim, seed, rows, t0 = 0.0, 0, [], time.perf_counter()
    rss_after_first = None
    while sim < 3600 * a.hours:
        m = run_episode(sc, seed=seed).metrics
        sim += m["sim_time"]
        rows.append(
            {
                "seed": seed,
                "outcome": m["outcome"],
                "sim_time": m["sim_time"],
                "nan_in_state": m["nan_in_state"],
                "rss_mb": rss_mb(),
            }
        )
        rss_after_first = rss_after_first or rows[-1]["rss_mb"]
        seed += 1
    res = {
        "scenario": a.scenario,
        "episodes": len(rows),
        "sim_time_s": sim,
        "wall_s": time.perf_counter() - t0,
        "rss_start_mb": start_rss,
        "rss_after_first_episode_mb": rss_after_first,
        "rss_end_mb": rss_mb(),
        "any_nan": any(r["nan_in_state"] for r in rows),
        "outcomes": {o: sum(r["outcome"] == o for r in rows) for o in {r["outcome"] for r in rows}},
        "rows": rows,
    }
    print(
        f"{res['episodes']} episodes, {sim:.0f} s simulated in {res['wall_s']:.0f} s; RSS "
        f"{start_rss:.0f} MB at start, {rss_after_first:.0f} MB after the first episode, "
        f"{res['rss_end_mb']:.0f} MB at the end; NaN in state: {res['any_nan']}; "
        f"outcomes {res['outcomes']}"
    )
    with open(a.out, "w") as f:
        json.dump(res, f, indent=2)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
