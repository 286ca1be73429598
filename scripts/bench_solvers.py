"""The large-grid solver of the fast diffusion maps, measured against alternatives.

The fast method factors the shifted matrix ``sigma_s I - P'`` once per call and solves blocks of 4
right-hand sides with it some 20-60 times. For grids above ``DENSE_LIMIT`` points that factor is
a banded Cholesky of the points ordered row by row (SuperLU, ``scipy.sparse.linalg.splu`` after
the library's nested-dissection permutation, where the band would be wide). This script times, on
the lattice of a perception disc at several resolutions:

* ``banded``: the library's own route, ``_ShiftedSolver.from_points``: the kernel's pairs row by
  row assembled into LAPACK's band storage, ``dpbtrf`` / ``dpbtrs`` (the factor time includes the
  kernel and the assembly);
* ``superlu``: ``_ShiftedSolver`` given the truncated P' as a sparse matrix: SuperLU
  (nested-dissection order; the factor time from the sparse matrix, without the kernel);
* ``cholespy``: a sparse Cholesky (``cholespy.CholeskySolverD``, its own fill-reducing order),
  when the package is installed (it is not a dependency);
* ``dense``: ``numpy.linalg.eigh`` of the whole matrix, for scale (small grids only).

Each row gives the factor time, one 4-column solve, the solution's relative residual, how many
block solves one ``diffusion_map`` call of that grid makes (counted) and so the call's solver time
(factor + solves x that count; the Lanczos iteration's own work is the same for every solver).
Times are medians of rounds alternating the solvers (``ddm_mujoco.bench.timing.alternating``).
Prints a table and writes JSON (default ``bench_solvers.json``) with the machine and versions.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import scipy.sparse as sp

from ddm_mujoco.bench.timing import alternating, machine
from ddm_mujoco.core.diffusion import (
    _ShiftedSolver,
    default_t,
    diffusion_map,
    one_blas_thread,
)
from ddm_mujoco.core.kernel import KERNEL_CUTOFF, sparse_kernel


def lattice(resolution: float, radius: float = 10.0) -> np.ndarray:
    k = np.arange(-radius, radius + resolution / 2, resolution)
    X, Y = np.meshgrid(k, k)
    P = np.column_stack([X.ravel(), Y.ravel()])
    return P[np.hypot(*P.T) <= radius]


def shifted(pts: np.ndarray, sigma: float):
    K = sparse_kernel(pts, sigma)
    d = np.asarray(K.sum(axis=1)).ravel()
    isd = sp.diags(1.0 / np.sqrt(d))
    Pp = (isd @ K @ isd).tocsr()
    shift = 1.0 + 1.0 / default_t(len(pts))
    return Pp, shift


def _median(fn, rounds: int, warmup: int = 1) -> tuple[float, object]:
    t = alternating({"one": fn}, rounds, warmup)["one"]
    return t.median, t.result


def measure(resolution: float, repeats: int) -> list[dict]:
    pts = lattice(resolution)
    n = len(pts)
    sigma = resolution**2
    Pp, shift = shifted(pts, sigma)
    A = (shift * sp.identity(n, format="csr") - Pp).tocsr()
    B = np.random.default_rng(0).standard_normal((n, 4))
    rows = []
    calls = {"n": 0}
    real = _ShiftedSolver.__call__

    def counting(self, *args, **kwargs):
        calls["n"] += 1
        return real(self, *args, **kwargs)

    _ShiftedSolver.__call__ = counting
    try:
        diffusion_map(pts, sigma=sigma)
    finally:
        _ShiftedSolver.__call__ = real
    solves = calls["n"]

    def residual(X):
        return float(np.linalg.norm(A @ X - B) / np.linalg.norm(B))

    ways = {
        "banded": lambda: _ShiftedSolver.from_points(pts, sigma, shift)[0],
        "superlu": lambda: _ShiftedSolver(Pp, shift, pts, np.sqrt(KERNEL_CUTOFF * sigma)),
    }
    factors = alternating(ways, repeats)
    solves4 = alternating({k: (lambda s=f.result: s(B)) for k, f in factors.items()}, repeats)
    for method in ways:
        t_f, t_s = factors[method].median, solves4[method].median
        rows.append(
            {
                "resolution": resolution,
                "n": n,
                "method": method,
                "factor_ms": 1e3 * t_f,
                "solve4_ms": 1e3 * t_s,
                "residual": residual(solves4[method].result),
                "solves_per_call": solves,
                "call_solver_ms": 1e3 * (t_f + solves * t_s),
            }
        )
    try:
        from cholespy import CholeskySolverD, MatrixType
    except ImportError:
        CholeskySolverD = None
    if CholeskySolverD is not None:
        C = A.tocoo()
        ii, jj, xx = C.row.astype(np.int32), C.col.astype(np.int32), C.data.astype(np.float64)
        t_f, ch = _median(lambda: CholeskySolverD(n, ii, jj, xx, MatrixType.COO), repeats)
        Bc = np.ascontiguousarray(B)

        def solve():
            X = np.zeros_like(Bc)
            ch.solve(Bc, X)
            return X

        t_s, X = _median(solve, repeats)
        rows.append(
            {
                "resolution": resolution,
                "n": n,
                "method": "cholespy",
                "factor_ms": 1e3 * t_f,
                "solve4_ms": 1e3 * t_s,
                "residual": residual(X),
                "solves_per_call": solves,
                "call_solver_ms": 1e3 * (t_f + solves * t_s),
            }
        )
    if n <= 5000:
        M = Pp.toarray()
        t_e, _ = _median(lambda: np.linalg.eigh(M), 1, warmup=0)
        rows.append(
            {
                "resolution": resolution,
                "n": n,
                "method": "dense eigh",
                "factor_ms": 1e3 * t_e,
                "solve4_ms": None,
                "residual": None,
                "solves_per_call": None,
                "call_solver_ms": 1e3 * t_e,
            }
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--resolutions", default="0.5,0.25,0.1")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="bench_solvers.json")
    a = ap.parse_args()
    rows = []
    with one_blas_thread():
        for res in (float(r) for r in a.resolutions.split(",")):
            rows += measure(res, a.repeats)
    print(
        f"{'res m':>6} {'n':>7} {'method':>11} {'factor ms':>10} {'solve x4 ms':>12} "
        f"{'residual':>9} "
        f"{'solves':>7} {'per call ms':>12}"
    )
    for r in rows:
        s = "-" if r["solve4_ms"] is None else f"{r['solve4_ms']:.2f}"
        e = "-" if r["residual"] is None else f"{r['residual']:.1e}"
        k = "-" if r["solves_per_call"] is None else str(r["solves_per_call"])
        print(
            f"{r['resolution']:6.2f} {r['n']:7d} {r['method']:>11} {r['factor_ms']:10.2f} "
            f"{s:>12} {e:>9} "
            f"{k:>7} {r['call_solver_ms']:12.1f}"
        )
    with open(a.out, "w") as f:
        json.dump({"meta": machine(), "rows": rows, "note": __doc__}, f, indent=2)
        f.write("\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
