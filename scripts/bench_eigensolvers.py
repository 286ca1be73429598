"""What else could find the diffusion maps' eigenpairs, measured against the library's fast method:
warm starts across planning cycles, and an AMG-preconditioned LOBPCG.

* ``--warm`` (default on): the grids one ``ddm`` episode of ``paper-dynamic`` hands to the diffusion
  maps (seed 0, the first ``--cycles`` cycles) are recorded; on each, the library's block Krylov
  iteration runs from its own start block (smooth polynomials of position) and from the previous
  cycle's eigenvectors (matched by lattice cell: the top four, four random mixtures of all of them,
  the same weighted by lambda^t), and the basis size at convergence is counted. The stopping test is
  the library's own in every case.
* ``--lobpcg``: ``scipy.sparse.linalg.lobpcg`` on ``sigma_s I - P'`` of the perception-disc grids of
  ``bench_planner.py`` at 0.5 and 0.25 m, preconditioned by a ``pyamg`` V-cycle (Ruge-Stueben and
  smoothed aggregation), started from 24 columns of the library's start functions, tolerance 1e-10;
  timed against the library's call. Needs ``pyamg`` (``pip install pyamg``; not a dependency).

Prints tables and writes JSON (default ``bench_eigensolvers.json``).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import ddm_mujoco.nav.planners.ddm as ddm_module
from ddm_mujoco.core import diffusion
from ddm_mujoco.core.diffusion import (
    _krylov_eigenpairs,
    _start_block,
    diffusion_map,
    one_blas_thread,
)
from ddm_mujoco.demo import disc_grid
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode

OBSTACLES = [((4.0, 0.0), 2.5), ((-2.0, 5.0), 1.5)]  # bench_planner.py's disc grids


def record_grids(cycles: int) -> list[tuple[np.ndarray, dict]]:
    """The (points, keyword arguments) of the first ``cycles`` diffusion-map calls of ddm in
    paper-dynamic, seed 0."""
    grids: list[tuple[np.ndarray, dict]] = []
    real = ddm_module.diffusion_coordinates

    def recording(points, **kw):
        if len(grids) < cycles:
            grids.append((np.array(points), {k: v for k, v in kw.items() if k != "blas"}))
        return real(points, **kw)

    ddm_module.diffusion_coordinates = recording
    try:
        sc = load_scenario(builtin_path("paper-dynamic"), {"time_limit": cycles * 0.25 + 1.0})
        run_episode(sc, seed=0, planner="ddm")
    finally:
        ddm_module.diffusion_coordinates = real
    return grids


def cell_keys(points: np.ndarray) -> np.ndarray:
    q = np.round(points / 1e-6).astype(np.int64)
    return q[:, 0] * (1 << 31) + q[:, 1]


def basis_size(pts: np.ndarray, kw: dict, start: np.ndarray | None) -> tuple[int, tuple]:
    """Basis size at convergence (counted from the block solves) and the eigenpairs."""
    calls = {"n": 0}
    real = diffusion._ShiftedSolver.__call__

    def counting(self, *args, **kwargs):
        calls["n"] += 1
        return real(self, *args, **kwargs)

    diffusion._ShiftedSolver.__call__ = counting
    try:
        out = _krylov_eigenpairs(
            pts, kw["sigma"], kw["t"], kw["r"], kw.get("alpha", 0.0), start=start
        )
    finally:
        diffusion._ShiftedSolver.__call__ = real
    return diffusion.BLOCK * calls["n"], out  # the Lanczos basis: one block per solve


def warm(cycles: int) -> dict:
    grids = record_grids(cycles)
    rng = np.random.default_rng(0)
    sizes: dict[str, list[int]] = {
        "polynomials (the library's)": [],
        "previous eigenvectors, top 4": [],
        "previous eigenvectors, 4 mixtures": [],
        "previous eigenvectors, 4 mixtures by lambda^t": [],
    }
    shared = []
    prev = None
    for pts, kw in grids:
        n = len(pts)
        m, (lam, S, _) = basis_size(pts, kw, None)
        sizes["polynomials (the library's)"].append(m)
        if prev is not None:
            keys, S_old, lam_old, t_old = prev
            _, ia, ib = np.intersect1d(cell_keys(pts), keys, return_indices=True)
            shared.append(len(ia) / n)
            X = np.zeros((n, S_old.shape[1]))
            X[ia] = S_old[ib]
            top = X[:, : diffusion.BLOCK]
            G = rng.standard_normal((S_old.shape[1], diffusion.BLOCK))
            mix, mix_t = X @ G, X @ (np.power(lam_old, t_old)[:, None] * G)
            sizes["previous eigenvectors, top 4"].append(basis_size(pts, kw, top)[0])
            sizes["previous eigenvectors, 4 mixtures"].append(basis_size(pts, kw, mix)[0])
            sizes["previous eigenvectors, 4 mixtures by lambda^t"].append(
                basis_size(pts, kw, mix_t)[0]
            )
        prev = (cell_keys(pts), S, lam, kw["t"])
    rows = [
        {
            "start": k,
            "calls": len(v),
            "basis_mean": float(np.mean(v)),
            "basis_median": float(np.median(v)),
            "basis_max": int(np.max(v)),
        }
        for k, v in sizes.items()
    ]
    return {
        "cycles": len(grids),
        "n_median": float(np.median([len(p) for p, _ in grids])),
        "shared_points_median": float(np.median(shared)),
        "rows": rows,
    }


def lobpcg(resolutions: list[float]) -> list[dict]:
    import pyamg
    import scipy.sparse as sp
    from scipy.sparse.linalg import lobpcg as scipy_lobpcg
    from scipy.spatial.distance import pdist

    from ddm_mujoco.core.kernel import sparse_kernel

    rows = []
    for res in resolutions:
        pts = disc_grid(10.0, res, OBSTACLES)
        n, sigma = len(pts), res**2
        t_lib = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            lib = diffusion_map(pts, sigma=sigma)
            t_lib = min(t_lib, time.perf_counter() - t0)
        rows.append(
            {
                "resolution": res,
                "n": n,
                "method": "library (banded Cholesky or SuperLU + block Krylov)",
                "setup_ms": None,
                "iterations": None,
                "ms": 1e3 * t_lib,
                "rel_err": 0.0,
            }
        )
        t_lib_ref = pdist(lib.H)
        for name, make in (
            ("LOBPCG + AMG (Ruge-Stueben)", pyamg.ruge_stuben_solver),
            ("LOBPCG + AMG (smoothed aggregation)", pyamg.smoothed_aggregation_solver),
        ):
            t0 = time.perf_counter()
            K = sparse_kernel(pts, sigma)
            d = np.asarray(K.sum(axis=1)).ravel()
            isd = sp.diags(1.0 / np.sqrt(d))
            Pp = (isd @ K @ isd).tocsr()
            t = lib.t
            shift = 1.0 + 1.0 / t
            A = (shift * sp.identity(n, format="csr") - Pp).tocsr()
            M = make(A, max_coarse=100).aspreconditioner(cycle="V")
            t1 = time.perf_counter()
            mu, S, hist = scipy_lobpcg(
                A,
                _start_block(pts, d, 24),
                M=M,
                largest=False,
                tol=1e-10,
                maxiter=200,
                retResidualNormsHistory=True,
            )
            t2 = time.perf_counter()
            lam = shift - mu
            order = np.argsort(lam)[::-1][: lib.H.shape[1]]
            H = S[:, order] / np.sqrt(d)[:, None] * np.power(lam[order], t)[None, :]
            err = float(np.max(np.abs(pdist(H) - t_lib_ref)) / t_lib_ref.max())
            rows.append(
                {
                    "resolution": res,
                    "n": n,
                    "method": name,
                    "setup_ms": 1e3 * (t1 - t0),
                    "iterations": len(hist),
                    "ms": 1e3 * (t2 - t0),
                    "rel_err": err,
                }
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--cycles", type=int, default=300, help="planning cycles recorded for --warm")
    ap.add_argument("--no-warm", action="store_true")
    ap.add_argument("--lobpcg", action="store_true")
    ap.add_argument("--resolutions", default="0.5,0.25")
    ap.add_argument("--out", default="bench_eigensolvers.json")
    a = ap.parse_args()
    out: dict = {"note": __doc__}
    with one_blas_thread():
        if not a.no_warm:
            out["warm"] = w = warm(a.cycles)
            print(
                f"warm starts: {w['cycles']} calls of ddm in paper-dynamic (n median "
                f"{w['n_median']:.0f}, "
                f"{100 * w['shared_points_median']:.1f} % of the points shared with the cycle "
                "before)"
            )
            print(f"{'start block':>46} {'basis mean':>10} {'median':>7} {'max':>5}")
            for r in w["rows"]:
                print(
                    f"{r['start']:>46} {r['basis_mean']:10.1f} {r['basis_median']:7.0f} "
                    f"{r['basis_max']:5d}"
                )
        if a.lobpcg:
            out["lobpcg"] = rows = lobpcg([float(x) for x in a.resolutions.split(",")])
            print(f"{'res m':>6} {'n':>6} {'method':>42} {'iters':>6} {'ms':>9} {'rel err':>8}")
            for r in rows:
                it = "-" if r["iterations"] is None else str(r["iterations"])
                print(
                    f"{r['resolution']:6.2f} {r['n']:6d} {r['method']:>42} {it:>6} {r['ms']:9.1f} "
                    f"{r['rel_err']:8.1e}"
                )
    with open(a.out, "w") as f:
        json.dump(out, f, indent=2)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
