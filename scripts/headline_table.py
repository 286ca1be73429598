"""The headline results table: every planner on BARN, the dynamic families (pooled) and the indoor
family, from committed sweep folders (``results.csv``). Prints the Markdown table and writes JSON.

    python scripts/headline_table.py --barn benchmarks/results/barn_fitted
    benchmarks/results/barn_planners \
        --bench benchmarks/results/bench_fitted benchmarks/results/bench_planners \
        --out benchmarks/results/headline.json
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path

DYNAMIC = (
    "open-random",
    "crossing",
    "headon",
    "patrol",
    "hall-random",
    "dynabarn-easy",
    "dynabarn-medium",
    "dynabarn-hard",
)
ORDER = ("ddm", "ddm-paper", "astar", "dwa", "mppi", "orca")


def _rows(folders: list[str]) -> list[dict]:
    """The rows of every folder; ``DIR:p1,p2`` takes only planners p1 and p2 from DIR (a planner
    re-run in a later sweep is taken from that one alone)."""
    out = []
    for d in folders:
        path, _, only = d.partition(":")
        keep = set(only.split(",")) if only else None
        with open(Path(path) / "results.csv", newline="") as f:
            out += [r for r in csv.DictReader(f) if keep is None or r["planner"] in keep]
    return out


def _truth(v: str) -> bool:
    return v.strip().lower() in ("true", "1")


def cell(rows: list[dict], time_key: str) -> dict | None:
    """success, collision share, mean time of the successes (s), median of the planning p50 (ms)."""
    if not rows:
        return None
    ok = [r for r in rows if _truth(r["success"])]
    times = [float(r[time_key]) for r in ok if r.get(time_key)]
    plan = [float(r["plan_ms_p50"]) for r in rows if r.get("plan_ms_p50")]
    collided = [
        r
        for r in rows
        if (r.get("collided") and _truth(r["collided"]))
        or (r.get("collisions") and r["collisions"] not in ("", "0"))
    ]
    return {
        "n": len(rows),
        "success": len(ok) / len(rows),
        "collision": len(collided) / len(rows),
        "time": statistics.fmean(times) if times else None,
        "plan_ms": statistics.median(plan) if plan else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--barn", nargs="+", required=True, help="barn sweep folders (DIR or DIR:planner,...)"
    )
    ap.add_argument(
        "--bench", nargs="+", required=True, help="bench sweep folders (DIR or DIR:planner,...)"
    )
    ap.add_argument("--out", default="benchmarks/results/headline.json")
    a = ap.parse_args()
    barn, bench = _rows(a.barn), _rows(a.bench)
    table = {}
    for p in ORDER:
        table[p] = {
            "BARN": cell([r for r in barn if r["planner"] == p], "time"),
            "dynamic": cell(
                [r for r in bench if r["planner"] == p and r["family"] in DYNAMIC], "time_to_goal"
            ),
            "indoor": cell(
                [r for r in bench if r["planner"] == p and r["family"] == "indoor"], "time_to_goal"
            ),
        }

    def fmt(c):
        if c is None:
            return "- | - | - | -"
        t = "-" if c["time"] is None else f"{c['time']:.1f}"
        return f"{c['success']:.3f} | {c['collision']:.3f} | {t} | {c['plan_ms']:.1f}"

    head = (
        "| planner | BARN success | collision | time s | plan ms | dynamic success | collision | "
        "time s | plan ms | indoor success | collision | time s | plan ms |"
    )
    lines = [head, "| --- |" + " ---: |" * 12]
    for p, c in table.items():
        if any(c.values()):
            lines.append(f"| `{p}` | {fmt(c['BARN'])} | {fmt(c['dynamic'])} | {fmt(c['indoor'])} |")
    text = "\n".join(lines)
    print(text)
    cmd = (
        "python scripts/headline_table.py --barn "
        + " ".join(a.barn)
        + " --bench "
        + " ".join(a.bench)
        + f" --out {a.out}"
    )
    Path(a.out).write_text(
        json.dumps(
            {"command": cmd, "dynamic_families": DYNAMIC, "table": table, "markdown": text},
            indent=1,
        )
        + "\n"
    )


if __name__ == "__main__":
    main()
