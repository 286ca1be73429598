"""Planner-core benchmark: diffusion_coordinates, fast vs the plain dense method, side by side.

Disc grids of perception radius 10 m with two circular obstacles at resolutions 1, 0.5, 0.25 and
0.1 m. Prints a table and writes JSON (default ``bench_planner.json``): per grid the medians of
rounds that alternate the two methods (``ddm_mujoco.bench.timing.alternating``), the machine and
library versions. Dense is skipped where it would take minutes (n > --dense-max). Run it without
any BLAS variable: the fast method limits BLAS to one thread itself; the dense one is timed on
one thread too (its steadiest, here).
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.spatial.distance import cdist
from threadpoolctl import ThreadpoolController

from ddm_mujoco.bench.timing import alternating, machine
from ddm_mujoco.core.diffusion import diffusion_map, one_blas_thread
from ddm_mujoco.demo import disc_grid

# The speed targets: n ~ 4,600 within 60 ms; at least 3x dense at n ~ 300 and 20x at n ~ 1,450
# (this 0.5 m grid's 1,147).
TARGETS_MS = {0.25: 60.0}
TARGET_SPEEDUP = {1.0: 3.0, 0.5: 20.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--resolutions", default="1,0.5,0.25,0.1")
    ap.add_argument("--dense-max", type=int, default=6000, help="largest n timed with dense")
    ap.add_argument("--rounds", type=int, default=0, help="rounds per grid (0: by its size)")
    ap.add_argument("--out", default="bench_planner.json")
    args = ap.parse_args()
    obstacles = [((4.0, 0.0), 2.5), ((-2.0, 5.0), 1.5)]
    blas = ThreadpoolController()
    rows = []
    for res in [float(x) for x in args.resolutions.split(",")]:
        pts = disc_grid(10.0, res, obstacles)
        n = len(pts)
        rounds = args.rounds or (20 if n < 1000 else (5 if n < 10000 else 2))
        # One BLAS controller for every call, as the planner keeps one (building it reads the
        # process's loaded libraries: ~2 ms a call here). The dense method on one thread too.
        ways = {"fast": lambda p=pts, s=res**2: diffusion_map(p, sigma=s, blas=blas)}
        if n <= args.dense_max:

            def dense(p=pts, s=res**2):
                with one_blas_thread(blas):
                    return diffusion_map(p, sigma=s, method="dense")

            ways["dense"] = dense
        timed = alternating(ways, rounds)
        fast = timed["fast"]
        row = {
            "resolution_m": res,
            "n": n,
            "r": fast.result.r,
            "r_eff": fast.result.H.shape[1],
            "rounds": rounds,
            "fast_ms": 1e3 * fast.median,
            "fast_best_ms": 1e3 * fast.best,
            "dense_ms": None,
            "speedup": None,
            "max_rel_err": None,
            "target_ms": TARGETS_MS.get(res),
            "target_speedup": TARGET_SPEEDUP.get(res),
        }
        if "dense" in timed:
            dense = timed["dense"]
            Df = cdist(fast.result.H, fast.result.H, "sqeuclidean")
            Dd = cdist(dense.result.H, dense.result.H, "sqeuclidean")
            row.update(
                dense_ms=1e3 * dense.median,
                speedup=dense.median / fast.median,
                max_rel_err=float(np.abs(Df - Dd).max() / Dd.max()),
            )
        rows.append(row)
        print(f"  measured resolution {res} m (n={n})", flush=True)
    hdr = (
        f"{'res m':>6} {'n':>6} {'r':>5} {'r_eff':>5} {'fast ms':>9} {'dense ms':>10} "
        f"{'speedup':>8} {'rel err':>8} {'target ms':>9} {'target x':>8}"
    )
    print("medians of alternating rounds (fast, dense, fast, ...)")
    print(hdr)
    for r in rows:
        dense = f"{r['dense_ms']:10.1f}" if r["dense_ms"] is not None else f"{'-':>10}"
        sp = f"{r['speedup']:7.1f}x" if r["speedup"] is not None else f"{'-':>8}"
        err = f"{r['max_rel_err']:8.1e}" if r["max_rel_err"] is not None else f"{'-':>8}"
        tm = f"{r['target_ms']:9.0f}" if r["target_ms"] else f"{'-':>9}"
        tx = f"{r['target_speedup']:7.0f}x" if r["target_speedup"] else f"{'-':>8}"
        print(
            f"{r['resolution_m']:6.2f} {r['n']:6d} {r['r']:5d} {r['r_eff']:5d} "
            f"{r['fast_ms']:9.2f} {dense} {sp} {err} {tm} {tx}"
        )
    with open(args.out, "w") as f:
        json.dump({"meta": machine(), "rows": rows}, f, indent=2)
        f.write("\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
