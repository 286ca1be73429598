"""The tuning record of ``dwa``: ROS's default weights against one change at a time.

    python scripts/tune_dwa.py --data ../shared/barn --out benchmarks/results/tune_dwa.json

Each variant runs on every 5th shared BARN world (50 worlds; mapping route, Jackal) and on
seeds 0-9 of ``open-random``, ``dynabarn-medium`` and ``indoor``. Prints a table (success /
collision per set) and writes JSON with every episode's outcome.
"""

from __future__ import annotations

import argparse
import json

from ddm_mujoco.bench.barn import barn_scenario, load_barn_world, world_files
from ddm_mujoco.bench.cases import parallel_map, run_case
from ddm_mujoco.simulation import run_episode

VARIANTS = (
    ("ROS defaults", {}),
    ("occdist_scale 0.05", {"occdist_scale": 0.05}),
    ("path_bias 16", {"path_bias": 16.0}),
    ("goal_bias 48", {"goal_bias": 48.0}),
    ("horizon 2.5 s", {"horizon": 2.5}),
    ("padding 0.02 m", {"padding": 0.02}),
    ("no recoveries", {"recovery": False}),
)
FAMILIES = ("open-random", "dynabarn-medium", "indoor")


def barn_one(path: str, params: dict) -> dict:
    w = load_barn_world(path)
    m = run_episode(barn_scenario(w, "dwa", params=params)).metrics
    return {
        "world": w.index,
        "outcome": m["outcome"],
        "nav_metric": w.nav_metric(m["outcome"] == "success", m.get("time_to_goal")),
    }


def rates(rows: list[dict]) -> tuple[float, float]:
    n = max(len(rows), 1)
    return (
        sum(r["outcome"] == "success" for r in rows) / n,
        sum(r["outcome"] == "collision" for r in rows) / n,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--data", default="../shared/barn", help="folder of BARN world files")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 of each family")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="tune_dwa.json")
    a = ap.parse_args()
    worlds = [str(p) for p in world_files(a.data, "0-299")[::5]]
    out = []
    for name, params in VARIANTS:
        barn = parallel_map(barn_one, [(p, params) for p in worlds], jobs=a.jobs, progress=False)
        fam = parallel_map(
            run_case,
            [(f, "dwa", s, params) for f in FAMILIES for s in range(a.seeds)],
            jobs=a.jobs,
            progress=False,
        )
        out.append(
            {
                "variant": name,
                "params": params,
                "barn": barn,
                "families": [{k: r.get(k) for k in ("family", "seed", "outcome")} for r in fam],
            }
        )
    head = f"{'variant':<20} {'BARN (50)':>14} " + " ".join(f"{f:>18}" for f in FAMILIES)
    print(head)
    for v in out:
        s, _ = rates(v["barn"])
        nav = sum(r["nav_metric"] for r in v["barn"]) / max(len(v["barn"]), 1)
        cells = []
        for f in FAMILIES:
            fs, fc = rates([r for r in v["families"] if r["family"] == f])
            cells.append(f"{fs:.2f} / {fc:.2f}".rjust(18))
        print(f"{v['variant']:<20} {s:>6.2f} ({nav:.3f}) " + " ".join(cells))
    with open(a.out, "w") as fh:
        json.dump(
            {"worlds": worlds, "families": FAMILIES, "seeds": a.seeds, "variants": out},
            fh,
            indent=1,
        )
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
