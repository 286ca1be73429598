"""Tracker accuracy against MuJoCo's ground truth (the obstacle scripts), per scenario.

For every planning cycle, each moving obstacle that the scan sees (at least 3 beams end on it) is
matched with the nearest moving track (within its radius + 0.5 m). Reported: how often a seen
obstacle has a moving track (recall), position and velocity errors of matched tracks, the velocity
error once an obstacle has been in view for 1 s, identity switches, and "false movers": moving
tracks with no moving obstacle near them, and the fastest track (of any kind) away from movers.
And the predictions the planners make from the matched tracks (constant speed and turn rate, as
the speed control predicts): their error 1 s and 2 s ahead against where the obstacle is then,
the predictions' std (per axis, the one the margins grow by) and the share of errors beyond
twice it (0.135 for a calibrated 2-D Gaussian).

    python scripts/bench_tracking.py [--scenario paper-dynamic --family patrol ...] [--seeds 0-4]

Writes benchmarks/results/bench_tracking.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

from dataclasses import replace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ddm_mujoco.bench.cases import parse_seeds
from ddm_mujoco.bench.families import generate
from ddm_mujoco.nav.localgrid import scan_points
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode

PREDICT_AHEAD = (1.0, 2.0)  # s ahead the predictions are checked
# the predictions' statistics per horizon: (quantity, suffix) of each column
PRED_STATS = (("err", "_p50"), ("err", "_p90"), ("sd", "_p50"), ("beyond_2sd", ""))


def pred_columns(stats=PRED_STATS) -> list[str]:
    """The names of the predictions' ``stats`` columns, for every horizon of PREDICT_AHEAD."""
    return [f"pred_{k}_{h:g}s{p}" for h in PREDICT_AHEAD for k, p in stats]


def evaluate(sc, seed: int, planner: str = "ddm") -> dict:
    truth = []

    def on_cycle(ph, plan):  # ground truth at the scan's instant (the state has not moved since)
        truth.append(
            (
                ph.time,
                ph.scripts.pos.copy(),
                ph.scripts.vel.copy(),
                ph.scripts.radius.copy(),
                scan_points(ph.scan()),
            )
        )

    ep = run_episode(sc, seed=seed, planner=planner, keep_plans=True, on_cycle=on_cycle)
    first_seen: dict[int, float] = {}
    last_id: dict[int, int] = {}
    vel_err, pos_err, vel_err_1s, recall = [], [], [], []
    times = np.array([t for t, _ in ep.tracks])
    pred = {h: ([], []) for h in PREDICT_AHEAD}  # s ahead -> (errors m, stds m)
    switches = 0
    false_movers = 0
    static_speed = 0.0
    cycles = 0
    for (t, tracks), (_, pos, vel, rad, hits) in zip(ep.tracks, truth, strict=True):
        cycles += 1
        movers = [tr for tr in tracks if tr.moving]
        for k in range(len(pos)):
            d_hits = np.hypot(*(hits - pos[k]).T) - rad[k] if len(hits) else np.zeros(0)
            if np.count_nonzero(np.abs(d_hits) < 0.05) < 3:
                first_seen.pop(k, None)
                continue
            first_seen.setdefault(k, t)
            cand = [tr for tr in movers if np.hypot(*(tr.position - pos[k])) < rad[k] + 0.5]
            recall.append(bool(cand))
            if not cand:
                continue
            tr = min(cand, key=lambda c: np.hypot(*(c.position - pos[k])))
            e = float(np.hypot(*(tr.velocity - vel[k])))
            vel_err.append(e)
            pos_err.append(float(np.hypot(*(tr.position - pos[k]))))
            if t - first_seen[k] >= 1.0 - 1e-9:
                vel_err_1s.append(e)
            for h, (errs, sds) in pred.items():
                j = int(np.searchsorted(times, t + h - 1e-9))
                if j < len(truth) and abs(times[j] - t - h) < 1e-6:
                    errs.append(float(np.hypot(*(tr.predict(h, turn=True)[0] - truth[j][1][k]))))
                    sds.append(float(tr.sigma(h)[0]))
            if k in last_id and last_id[k] != tr.id:
                switches += 1
            last_id[k] = tr.id
        for tr in tracks:
            near = len(pos) and np.min(np.hypot(*(pos - tr.position).T) - rad) < 0.7
            if not near:
                static_speed = max(static_speed, tr.speed)
                false_movers += int(tr.moving)

    def q(v, p):
        return float(np.percentile(v, p)) if v else None

    return {
        "scenario": sc.name,
        "seed": seed,
        "cycles": cycles,
        "outcome": ep.metrics["outcome"],
        "recall": float(np.mean(recall)) if recall else None,
        "pos_err_p50": q(pos_err, 50),
        "vel_err_p50": q(vel_err, 50),
        "vel_err_p95": q(vel_err, 95),
        "vel_err_1s_p50": q(vel_err_1s, 50),
        "vel_err_1s_p95": q(vel_err_1s, 95),
        "id_switches": switches,
        "false_moving_track_cycles": false_movers,
        "max_speed_away_from_movers": static_speed,
        **dict(
            zip(
                pred_columns(),
                [
                    v
                    for errs, sds in pred.values()
                    for v in (
                        q(errs, 50),
                        q(errs, 90),
                        q(sds, 50),
                        float(np.mean(np.array(errs) > 2 * np.array(sds))) if errs else None,
                    )
                ],
                strict=True,
            )
        ),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", action="append", default=None)
    ap.add_argument("--family", action="append", default=None)
    ap.add_argument("--seeds", default="0-2")
    ap.add_argument("--out", default="benchmarks/results/bench_tracking.json")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="tracking.KEY=VALUE",
        help="a tracker parameter for every episode (e.g. tracking.process_noise=0.5)",
    )
    args = ap.parse_args()
    seeds = parse_seeds(args.seeds)
    tkw = {}
    for item in args.set:
        k, v = item.split("=", 1)
        if not k.startswith("tracking."):
            raise SystemExit(f"--set takes tracking.KEY=VALUE, got {item!r}")
        tkw[k[len("tracking.") :]] = float(v)
    cases = []
    for name in args.scenario or ([] if args.family else ["paper-dynamic", "paper-static"]):
        sc = load_scenario(builtin_path(name))
        cases += [(sc, s) for s in (seeds if name != "paper-static" else seeds[:1])]
    for fam in args.family or []:
        cases += [(generate(fam, s), s) for s in seeds]
    if tkw:
        cases = [(replace(sc, tracking=replace(sc.tracking, **tkw)), s) for sc, s in cases]
    rows = [evaluate(sc, s) for sc, s in cases]
    cols = [
        "scenario",
        "seed",
        "cycles",
        "outcome",
        "recall",
        "pos_err_p50",
        "vel_err_p50",
        "vel_err_p95",
        "vel_err_1s_p50",
        "vel_err_1s_p95",
        "id_switches",
        "false_moving_track_cycles",
        "max_speed_away_from_movers",
        *pred_columns(),
    ]
    print("| " + " | ".join(cols) + " |")
    print("|" + " --- |" * len(cols))

    def cell(v):
        return "-" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v))

    for r in rows:
        print("| " + " | ".join(cell(r[c]) for c in cols) + " |")
    groups = {}
    for r in rows:
        groups.setdefault(r["scenario"].split("#")[0], []).append(r)
    if any(len(g) > 1 for g in groups.values()):  # several seeds: the mean over episodes
        agg = [
            "recall",
            "vel_err_p50",
            "vel_err_p95",
            "vel_err_1s_p95",
            *pred_columns((("err", "_p50"), ("sd", "_p50"))),
        ]
        print(
            "\n| scenario | episodes | "
            + " | ".join(f"mean {c}" for c in agg)
            + " | id switches | false-mover cycles |"
        )
        print("|" + " --- |" * (len(agg) + 4))
        for name, g in groups.items():
            means = [np.mean([r[c] for r in g if r[c] is not None]) for c in agg]
            switches = sum(r["id_switches"] for r in g)
            false = sum(r["false_moving_track_cycles"] for r in g)
            print(
                f"| {name} | {len(g)} | "
                + " | ".join(f"{m:.3f}" for m in means)
                + f" | {switches} | {false} |"
            )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
