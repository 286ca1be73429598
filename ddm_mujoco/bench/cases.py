"""``ddm-mujoco bench``: sweeps of planners x scenario families x seeds, in parallel worker
processes (or as Ray tasks on an existing cluster), into ``results.csv`` and ``summary.md``.

A failed episode (an exception, a timeout, a worker that died twice) becomes an error row with its
message; the sweep goes on. The CLI runs sweeps through :mod:`ddm_mujoco.bench.sweep`, which
journals every row as it finishes and can resume.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ddm_mujoco.bench.ranges import parse_indices
from ddm_mujoco.bench.sweep import DEFAULT_TIMEOUT, run_cases

COLUMNS = [
    "family",
    "planner",
    "seed",
    "outcome",
    "success",
    "collisions",
    "time_to_goal",
    "path_length",
    "route_length",
    "min_clearance",
    "min_mover_clearance",
    "time_near_movers",
    "discomfort_frequency",
    "time_ratio",
    "max_route_deviation",
    "rejected_draws",
    "plan_ms_p50",
    "plan_ms_p95",
    "plan_ms_max",
    "grid_points_mean",
    "grid_points_max",
    "planner_failures",
    "cycles",
    "sim_time",
    "wall_time",
    "real_time_factor",
    "error",
]
# The columns of a row that metrics.json holds under the same name (the rest: the case, the
# flattened plan times and grid sizes, the error).
FROM_METRICS = tuple(
    c
    for c in COLUMNS
    if c not in ("family", "planner", "seed", "rejected_draws", "error")
    and not c.startswith(("plan_ms_", "grid_points_"))
)
TIMING = ("wall_time", "real_time_factor", "plan_ms_p50", "plan_ms_p95", "plan_ms_max")


SCENARIO_FILE = "file:"  # a case's "family" that names a scenario file instead: file:PATH


def case_family(family: str) -> str:
    """The ``family`` column of a case: the family, or a scenario file's stem."""
    return Path(family[len(SCENARIO_FILE) :]).stem if family.startswith(SCENARIO_FILE) else family


def log_watchers(log_dir: str | None, *name_parts) -> list:
    """An MCAP log ``LOG_DIR/<name parts>.mcap`` for the episode (none without ``log_dir``)."""
    if not log_dir:
        return []
    import re

    from ddm_mujoco.output.mcaplog import McapLog

    name = "_".join(re.sub(r"[^A-Za-z0-9.-]+", "-", str(p)) for p in name_parts)
    return [McapLog(Path(log_dir) / f"{name}.mcap")]


def run_case(
    family: str, planner: str, seed: int, params: dict | None = None, *, log_dir: str | None = None
) -> dict:
    """One episode as a flat row (never raises). ``family``: a family name, or ``file:PATH`` of a
    scenario file (run with ``seed``: what the scenario randomises varies with it). ``params``:
    planner parameters on top of the case's (keys of a scenario's ``[planner]``) and ``[tracking]``
    keys as ``tracking.KEY`` (:func:`ddm_mujoco.scenario.with_settings`). ``log_dir``:
    write the episode to ``LOG_DIR/FAMILY_PLANNER_seedN.mcap``."""
    from dataclasses import replace

    from ddm_mujoco.bench.families import generate_case
    from ddm_mujoco.scenario import load_scenario, with_settings
    from ddm_mujoco.simulation import run_episode

    row = {"family": case_family(family), "planner": planner, "seed": seed}
    try:
        if family.startswith(SCENARIO_FILE):
            scenario = replace(
                load_scenario(family[len(SCENARIO_FILE) :]), planner=planner, seed=seed
            )
            rejected = 0
        else:
            scenario, rejected = generate_case(family, seed, planner)
        scenario = with_settings(scenario, params)
        row["rejected_draws"] = rejected
        m = run_episode(
            scenario, watchers=log_watchers(log_dir, case_family(family), planner, f"seed{seed}")
        ).metrics
    except Exception as e:  # recorded, never dropped
        return {**row, "outcome": "error", "success": False, "error": f"{type(e).__name__}: {e}"}
    if m.get("error"):  # it crashed on the way (a planner that raised): the run's own message
        return {**row, "outcome": "error", "success": False, "error": m["error"]}
    row.update({k: m[k] for k in FROM_METRICS})
    row.update(
        plan_ms_p50=m["plan_time_ms"]["p50"],
        plan_ms_p95=m["plan_time_ms"]["p95"],
        plan_ms_max=m["plan_time_ms"]["max"],
        grid_points_mean=m["grid_points"]["mean"],
        grid_points_max=m["grid_points"]["max"],
        error="",
    )
    return row


def parse_seeds(text: str) -> list[int]:
    """``--seeds``: '0-49' or '1,4,7' (or a mix), in the order given (a ValueError naming the part
    that cannot be read)."""
    return parse_indices(text, "--seeds", "0-49 or 1,4,7")


def error_row(case: tuple, message: str) -> dict:
    """The row of a bench case that did not finish (timed out, its worker died)."""
    return {
        "family": case_family(case[0]),
        "planner": case[1],
        "seed": case[2],
        "outcome": "error",
        "success": False,
        "error": message,
    }


def run_sweep(
    cases: list[tuple[str, str, int]],
    *,
    jobs: int = 0,
    executor: str = "local",
    ray_address: str | None = None,
    progress: bool = True,
    timeout: float | None = DEFAULT_TIMEOUT,
) -> list[dict]:
    """Run every (family, planner, seed) case in memory (``sweep.run_sweep_to`` journals them);
    rows come back in the order of ``cases``."""
    rows: list[dict | None] = [None] * len(cases)
    run_cases(
        run_case,
        cases,
        rows.__setitem__,
        error_row,
        executor=executor,
        jobs=jobs,
        timeout=timeout,
        ray_address=ray_address,
        progress=progress,
    )
    return [r for r in rows if r is not None]


def parallel_map(
    fn,
    cases: list[tuple],
    *,
    jobs: int = 0,
    progress: bool = True,
    on_error=None,
    timeout: float | None = DEFAULT_TIMEOUT,
) -> list[dict]:
    """``fn(*case)`` for every case in worker processes; results in the order of ``cases``. A
    case whose worker dies (twice) or times out gives ``on_error(case, message)``."""
    rows: list[dict | None] = [None] * len(cases)
    run_cases(
        fn,
        cases,
        rows.__setitem__,
        on_error or (lambda c, e: {"error": e}),
        jobs=jobs,
        timeout=timeout,
        progress=progress,
    )
    return [r for r in rows if r is not None]


def write_results(rows: Iterable[dict], path: Path) -> None:
    """Write ``rows`` as ``results.csv`` (the COLUMNS, in order; a missing value is empty)."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})


def _mean(vals) -> float | None:
    vals = [v for v in vals if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return float(np.mean(vals)) if vals else None


def summarize(rows: list[dict]) -> list[dict]:
    """One summary row per (family, planner): rates of each outcome, times, clearances, plan
    times."""
    out = []
    for fam in dict.fromkeys(r["family"] for r in rows):
        for pl in dict.fromkeys(r["planner"] for r in rows):
            rs = [r for r in rows if r["family"] == fam and r["planner"] == pl]
            if not rs:
                continue
            ok = [r for r in rs if r["outcome"] != "error"]
            succ = [r for r in ok if r["success"]]
            out.append(
                {
                    "family": fam,
                    "planner": pl,
                    "episodes": len(rs),
                    "success": len(succ) / len(rs),
                    "collision": sum(r["outcome"] == "collision" for r in rs) / len(rs),
                    "timeout": sum(r["outcome"] == "timeout" for r in rs) / len(rs),
                    "stuck": sum(r["outcome"] == "stuck" for r in rs) / len(rs),
                    "errors": len(rs) - len(ok),
                    "time_to_goal": _mean(r["time_to_goal"] for r in succ),
                    "path_ratio": _mean(r["path_length"] / r["route_length"] for r in succ),
                    "min_clearance": _mean(r["min_clearance"] for r in ok),
                    "min_mover_clearance": _mean(r.get("min_mover_clearance") for r in ok),
                    "time_near_movers": _mean(r.get("time_near_movers") for r in ok),
                    "discomfort_frequency": _mean(r.get("discomfort_frequency") for r in ok),
                    "time_ratio": _mean(r.get("time_ratio") for r in succ),
                    "plan_ms_p50": _mean(r["plan_ms_p50"] for r in ok),
                    "plan_ms_p95": _mean(r["plan_ms_p95"] for r in ok),
                }
            )
    return out


def write_summary(summary: list[dict], path: Path, command: str = "") -> None:
    """Write the summary rows as ``summary.md``'s Markdown table, under the command that made it."""

    def f(v, fmt):
        return "-" if v is None else fmt.format(v)

    lines = []
    if command:
        lines += [f"`{command}`", ""]
    lines += [
        "| family | planner | n | success | collision | timeout | stuck | errors | "
        "time to goal s | time ratio | path / route | min clearance m | min mover clearance m | "
        "s near movers | discomfort | plan ms p50 | plan ms p95 |",
        "| --- | --- |" + " ---: |" * 15,
    ]
    for s in summary:
        lines.append(
            f"| {s['family']} | {s['planner']} | {s['episodes']} | {s['success']:.2f} | "
            f"{s['collision']:.2f} | {s['timeout']:.2f} | {s['stuck']:.2f} | {s['errors']} | "
            f"{f(s['time_to_goal'], '{:.1f}')} | {f(s.get('time_ratio'), '{:.2f}')} | "
            f"{f(s['path_ratio'], '{:.2f}')} | "
            f"{f(s['min_clearance'], '{:.2f}')} | {f(s.get('min_mover_clearance'), '{:.2f}')} | "
            f"{f(s.get('time_near_movers'), '{:.2f}')} | "
            f"{f(s.get('discomfort_frequency'), '{:.3f}')} | "
            f"{f(s['plan_ms_p50'], '{:.2f}')} | "
            f"{f(s['plan_ms_p95'], '{:.2f}')} |"
        )
    path.write_text("\n".join(lines) + "\n")


BARN_COLUMNS = [
    "world",
    "run",
    "planner",
    "robot",
    "route",
    "success",
    "collided",
    "timeout",
    "time",
    "nav_metric",
    "outcome",
    "collisions",
    "plan_ms_p50",
    "grid_points_mean",
    "wall_time",
    "error",
]


def run_barn_case(
    path: str,
    planner: str,
    run: int,
    route: str,
    robot: str = "jackal",
    video_dir: str | None = None,
    params: dict | None = None,
    *,
    log_dir: str | None = None,
) -> dict:
    """One BARN episode as a row of results.csv (never raises); ``log_dir``: write it to
    ``LOG_DIR/world_NNN_PLANNER_runK.mcap``."""
    from ddm_mujoco.bench.barn import barn_scenario, load_barn_world
    from ddm_mujoco.simulation import run_episode

    row = {
        "world": Path(path).stem.split("_")[-1],
        "run": run,
        "planner": planner,
        "route": route,
        "robot": robot,
    }
    try:
        w = load_barn_world(path)
        row["world"] = w.index
        video = video_path = None
        if video_dir:
            from ddm_mujoco.output.render import VideoConfig

            video = VideoConfig(follow_distance=10.0)
            video_path = Path(video_dir) / f"world_{w.index:03d}_{planner}_run{run}.mp4"
        scenario = barn_scenario(w, planner, route, seed=run, robot=robot, params=params)
        m = run_episode(
            scenario,
            video=video,
            video_path=video_path,
            watchers=log_watchers(log_dir, f"world_{w.index:03d}", planner, f"run{run}"),
        ).metrics
        error = m.get("error")
    except Exception as e:
        error = f"{type(e).__name__}: {e}"
    if error:  # recorded, never dropped (a crash on the way: the run's own message)
        return {
            **row,
            "outcome": "error",
            "success": False,
            "collided": False,
            "timeout": False,
            "nav_metric": 0.0,
            "error": error,
        }
    ok = m["outcome"] == "success"
    return {
        **row,
        "success": ok,
        "collided": m["collisions"] > 0,
        "timeout": m["outcome"] in ("timeout", "stuck"),
        "time": m["sim_time"],
        "nav_metric": w.nav_metric(ok, m["time_to_goal"]),
        "outcome": m["outcome"],
        "collisions": m["collisions"],
        "plan_ms_p50": m["plan_time_ms"]["p50"],
        "grid_points_mean": m["grid_points"]["mean"],
        "wall_time": m["wall_time"],
        "error": "",
    }


def barn_error_row(case: tuple, message: str) -> dict:
    """The row of a BARN case that did not finish (timed out, its worker died)."""
    path, planner, run, route, robot = case[:5]
    return {
        "world": Path(path).stem.split("_")[-1],
        "run": run,
        "planner": planner,
        "route": route,
        "robot": robot,
        "outcome": "error",
        "success": False,
        "collided": False,
        "timeout": False,
        "nav_metric": 0.0,
        "error": message,
    }


def barn_summary(rows: list[dict]) -> list[dict]:
    """One summary row per planner of a BARN sweep: outcome rates, mean BARN metric, plan times."""
    out = []
    for pl in dict.fromkeys(r["planner"] for r in rows):
        rs = [r for r in rows if r["planner"] == pl]
        out.append(
            {
                "planner": pl,
                "episodes": len(rs),
                "success": float(np.mean([bool(r["success"]) for r in rs])),
                "collision": float(np.mean([bool(r["collided"]) for r in rs])),
                "timeout": float(np.mean([bool(r["timeout"]) for r in rs])),
                "errors": sum(r["outcome"] == "error" for r in rs),
                "nav_metric": float(np.mean([r["nav_metric"] for r in rs])),
                "plan_ms_p50": _mean(r.get("plan_ms_p50") for r in rs),
            }
        )
    return out


def write_barn(rows: list[dict], out: Path, command: str = "") -> str:
    """Write a BARN sweep's ``results.csv`` and ``summary.md`` into ``out``; the summary's text."""
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=BARN_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in BARN_COLUMNS})
    lines = ([f"`{command}`", ""] if command else []) + [
        "| planner | episodes | success | collision | timeout | errors | mean nav metric | plan "
        "ms p50 |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for s in barn_summary(rows):
        pm = "-" if s["plan_ms_p50"] is None else f"{s['plan_ms_p50']:.1f}"
        lines.append(
            f"| {s['planner']} | {s['episodes']} | {s['success']:.3f} | "
            f"{s['collision']:.3f} | {s['timeout']:.3f} | {s['errors']} | "
            f"{s['nav_metric']:.4f} | {pm} |"
        )
    text = "\n".join(lines) + "\n"
    (out / "summary.md").write_text(text)
    return text
