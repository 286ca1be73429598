"""What better predictions could buy `ddm` among movers that do not react to the robot: an oracle
study (the planner's predictions replaced, never the product's behaviour).

Every episode is run with the planner's predictions of the moving obstacles taken from:

* ``tracker``: the tracker's tracks from the scans (the product);
* ``oracle``: the movers' true positions and velocities now (``tracking.oracle``), extrapolated at
  constant velocity as the product extrapolates a track;
* ``future``: the movers' true future: each track's prediction at ``t + tau`` is where the mover
  nearest it really is then (recorded in a first run of the same episode: a mover that does not
  react to the robot moves the same whatever the robot does, which the replay checks);

each with the uncertainty margin as the product grows it (one prediction std, from the track's
filter covariance) and with no std at all (``-nostd``: the margin ``predict_margin`` alone). The
true future is :class:`ddm_mujoco.bench.foresight.Foresight`, put in the place of the planner's
predictions for the run only. Families whose people see the
robot are refused (their future depends on it).

    python scripts/bench_foresight.py --family crowdnav-circle --seeds 0-99 [--jobs 2]

Prints a table (success, collision, mean time of the successes per family and mode) and writes
JSON (default ``benchmarks/results/bench_foresight.json``).
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import os
import sys
from collections import Counter
from pathlib import Path
from unittest import mock

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ddm_mujoco.bench.cases import parse_seeds
from ddm_mujoco.bench.families import generate_case
from ddm_mujoco.bench.foresight import Foresight
from ddm_mujoco.bench.timing import write_study
from ddm_mujoco.nav.tracking import Track
from ddm_mujoco.scenario import with_settings
from ddm_mujoco.simulation import run_episode

MODES = ("tracker", "oracle", "future", "tracker-nostd", "oracle-nostd", "future-nostd")


def _no_std(self, tau, q: float = 0.0) -> np.ndarray:
    """``Track.sigma`` of a prediction with no uncertainty (the ``-nostd`` modes)."""
    return np.zeros(np.atleast_1d(np.asarray(tau, dtype=float)).shape)


def episode(family: str, seed: int, mode: str) -> dict:
    """One episode of ``family`` with the predictions of ``mode`` (one of MODES)."""
    sc, _ = generate_case(family, seed, "ddm")
    if sc.crowd.visible:
        raise SystemExit(f"{family}: its people see the robot; their future depends on it")
    kind, _, std = mode.partition("-")
    if kind != "tracker":
        sc = with_settings(sc, {"tracking.oracle": True})
    with contextlib.ExitStack() as stack:
        if std == "nostd":
            stack.enter_context(mock.patch.object(Track, "sigma", _no_std))
        sight = None
        if kind == "future":
            first = run_episode(sc)
            sight = stack.enter_context(
                Foresight(first.trajectory[:, 0], first.obstacle_tracks).installed()
            )
        ep = run_episode(sc)
    m = ep.metrics
    row = {
        "family": family,
        "seed": seed,
        "mode": mode,
        "outcome": m["outcome"],
        "time": m["time_to_goal"],
    }
    if sight is not None:  # the replay's movers against the recording: 0 when they did not react
        n = min(len(ep.obstacle_tracks), len(sight.centres))
        row["replay_deviation_m"] = float(np.abs(ep.obstacle_tracks[:n] - sight.centres[:n]).max())
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--family", action="append", default=None, help="(repeatable)")
    ap.add_argument("--seeds", default="0-99")
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default="benchmarks/results/bench_foresight.json")
    a = ap.parse_args()
    families = a.family or ["crowdnav-circle"]
    modes = a.modes.split(",")
    for m in modes:
        if m not in MODES:
            raise SystemExit(f"--modes: unknown mode {m!r}; valid: {', '.join(MODES)}")
    cases = [(f, s, m) for f in families for m in modes for s in parse_seeds(a.seeds)]
    if a.jobs > 1:
        with multiprocessing.get_context("fork").Pool(a.jobs) as pool:
            rows = pool.starmap(episode, cases, chunksize=1)
    else:
        rows = [episode(*c) for c in cases]
    table = []
    print(f"{'family':24s} {'mode':16s} {'n':>4s} {'success':>8s} {'collision':>9s} {'time s':>7s}")
    for fam in families:
        for mode in modes:
            rs = [r for r in rows if r["family"] == fam and r["mode"] == mode]
            c = Counter(r["outcome"] for r in rs)
            times = [r["time"] for r in rs if r["outcome"] == "success"]
            line = {
                "family": fam,
                "mode": mode,
                "n": len(rs),
                "success": c["success"] / len(rs),
                "collision": c["collision"] / len(rs),
                "time": float(np.mean(times)) if times else None,
                "replay_deviation_m": max(
                    (r.get("replay_deviation_m", 0.0) for r in rs), default=0.0
                ),
            }
            table.append(line)
            t = f"{line['time']:.1f}" if times else "-"
            print(
                f"{fam:24s} {mode:16s} {len(rs):4d} {line['success']:8.2f} "
                f"{line['collision']:9.2f} {t:>7s}"
            )
    command = (
        "python scripts/bench_foresight.py "
        + " ".join(f"--family {f}" for f in families)
        + f" --seeds {a.seeds}"
        + (f" --modes {a.modes}" if modes != list(MODES) else "")
        + (f" --jobs {a.jobs}" if a.jobs > 1 else "")
    )
    print(f"wrote {write_study(a.out, command, table=table, rows=rows)}")


if __name__ == "__main__":
    main()
