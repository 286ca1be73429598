"""BLAS threading and the diffusion maps, in a process with no BLAS environment variable.

    python scripts/bench_blas_threads.py --out benchmarks/results/bench_blas_threads.json

Times ``diffusion_coordinates`` on the grids of ``scripts/bench_planner.py``: the fast method,
which limits BLAS to one thread itself (through a reused ``threadpoolctl`` controller, as the ddm
planner does, and through a new one per call, as a plain function call does); the same call with
that limit switched off (what a library user got before); and a plain dense ``eigh`` of the same
matrix, on the paper's 1 m grid and a 0.5 m one. Median and p95 over many calls: a thread pool's
slowdowns on small kernels come at random, so a best-of hides them. Prints a table, writes JSON.
"""

from __future__ import annotations

import os

if any(k in os.environ for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")):
    raise SystemExit(
        "run this without OPENBLAS_NUM_THREADS / OMP_NUM_THREADS / MKL_NUM_THREADS set"
    )

import argparse
import contextlib
import json
import platform
import time

import numpy as np
from threadpoolctl import ThreadpoolController

from ddm_mujoco.core import diffusion
from ddm_mujoco.core.diffusion import _normalized_dense, diffusion_coordinates
from ddm_mujoco.demo import disc_grid


def timed(fn, calls: int) -> dict:
    ts = []
    for _ in range(calls):
        t0 = time.perf_counter()
        fn()
        ts.append(1e3 * (time.perf_counter() - t0))
    return {
        "median_ms": float(np.median(ts)),
        "p95_ms": float(np.percentile(ts, 95)),
        "max_ms": float(np.max(ts)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--out", default="bench_blas_threads.json")
    a = ap.parse_args()
    ctl = ThreadpoolController()
    rows = []
    for res in (1.0, 0.5):
        pts = disc_grid(10.0, res, [((4.0, 0.0), 2.5), ((-2.0, 5.0), 1.5)])  # as bench_planner.py
        n = len(pts)
        kw = {"sigma": res**2, "t": n // 2, "r": max(2, n // 10)}
        row = {"resolution": res, "n": n, "blas_threads": ctl.info()[0]["num_threads"]}
        row["fast, reused controller (ddm planner)"] = timed(
            lambda pts=pts, kw=kw: diffusion_coordinates(pts, blas=ctl, **kw), a.calls
        )
        row["fast, controller per call"] = timed(
            lambda pts=pts, kw=kw: diffusion_coordinates(pts, **kw), a.calls
        )
        real = diffusion.one_blas_thread
        diffusion.one_blas_thread = lambda controller=None: contextlib.nullcontext()
        try:
            row["fast, no thread limit (before)"] = timed(
                lambda pts=pts, kw=kw: diffusion_coordinates(pts, **kw), a.calls
            )
        finally:
            diffusion.one_blas_thread = real
        Pp, _ = _normalized_dense(pts, res**2)
        row["dense eigh, no thread limit"] = timed(
            lambda Pp=Pp: np.linalg.eigh(Pp), max(20, a.calls // 4)
        )
        rows.append(row)
    out = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "calls": a.calls,
        "rows": rows,
    }
    print(f"{'res m':>6} {'n':>5} {'variant':40s} {'median ms':>10} {'p95 ms':>8}")
    for row in rows:
        for k, v in row.items():
            if isinstance(v, dict):
                print(
                    f"{row['resolution']:6.2f} {row['n']:5d} {k:40s} {v['median_ms']:10.2f} "
                    f"{v['p95_ms']:8.2f}"
                )
    with open(a.out, "w") as f:
        json.dump(out, f, indent=2)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
