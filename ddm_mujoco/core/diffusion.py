"""Diffusion coordinates of a grid (the paper's section II, eqs. 3-10).

``H = V_r Lambda_r^t`` with ``V = D^-1/2 S`` the right eigenvectors of ``P = D^-1 K`` obtained from
the symmetric ``P' = D^-1/2 K D^-1/2 = S Lambda S^T``. Row distances of ``H`` are t-step diffusion
distances: ``||H_i - H_j||^2 = sum_k (P^t_ik - P^t_jk)^2 / d_k`` (exactly, when r = n).

Two methods give the same distances:

* ``"dense"``: the plain method, the paper to the letter: the full kernel, a full symmetric
  eigendecomposition of ``P'``, the ``r`` largest eigenvalues. O(n^3).
* ``"fast"`` (the default): only eigenpairs whose ``lambda^t`` is not negligible (with t = n/2 most
  of the paper's r = 0.1 n coordinates underflow), found by block Krylov iteration on the
  shift-inverted operator ``(sigma_s I - P')^-1`` with ``sigma_s = 1 + 1/t`` just above the top
  eigenvalue (plain Lanczos converges badly because the top eigenvalues crowd against 1). The
  shifted matrix is SPD, so it is factored once: a dense Cholesky for small n, a sparse LU of the
  truncated kernel in a geometric nested-dissection order for large n. Pairs are kept while
  ``|lambda_k|^t >= COORD_REL * lambda_2^t``; the dropped ones change squared distances by < 1e-10
  relative to the largest distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ddm_mujoco.core.kernel import (
    KERNEL_CUTOFF,
    check_points,
    check_sigma,
    dense_kernel,
    sparse_kernel,
)

COORD_REL = 1e-6  # keep eigenpairs with |lambda|^t >= COORD_REL * lambda_2^t
DENSE_LIMIT = 500  # up to this many points the fast method factors a dense matrix
# Above it, the banded factor is used while the band (points ordered row by row) is at most this
# share of n; wider, a sparse LU in nested-dissection order is cheaper.
BAND_FRACTION = 0.35
SMALL_LIMIT = 48  # up to this many points the fast method is a full dense eigh
RESIDUAL_TOL = 1e-10  # Ritz residual ||P' u - theta u||, weighted by |theta|^t / theta_2^t
DEFAULT_MAX_POINTS = 250_000  # larger grids are refused instead of running out of memory
BLOCK = 4  # block size of the Krylov iteration
RR_FROM = 8  # first Rayleigh-Ritz check once the basis has RR_FROM blocks
METHODS = ("fast", "dense")


@dataclass(frozen=True)
class DiffusionMap:
    """Diffusion coordinates with what produced them."""

    H: np.ndarray  # (n, r_eff) diffusion coordinates
    eigenvalues: np.ndarray  # (r_eff,) eigenvalues of P', descending
    t: int  # diffusion steps
    r: int  # requested dimension (r_eff <= r)
    method: str


def default_t(n: int) -> int:
    """The paper's t = n/2 (integer, at least 1)."""
    return max(1, n // 2)


def default_r(n: int) -> int:
    """The paper's r = 0.1 n (at least 2, at most n)."""
    return min(n, max(2, int(0.1 * n)))


def _check_int(name: str, value, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)):
        raise ValueError(f"{name} must be an integer >= {lo}, got {value!r}")
    if not np.isfinite(value) or float(value) != int(value):
        raise ValueError(f"{name} must be an integer (>= {lo}), got {value!r}")
    if int(value) < lo:
        raise ValueError(f"{name} must be >= {lo}, got {value!r}")
    return int(value)


def diffusion_coordinates(
    points: np.ndarray,
    *,
    sigma: float,
    t: int | None = None,
    r: int | None = None,
    method: str = "fast",
    max_points: int = DEFAULT_MAX_POINTS,
    alpha: float = 0.0,
    blas=None,
) -> np.ndarray:
    """Diffusion coordinates ``H`` (shape ``(n, r_eff)``, ``r_eff <= r``) of 2-D grid points.

    ``sigma`` is the kernel variance (m^2, eq. 1), ``t`` the number of diffusion steps (default
    n/2), ``r`` the dimension (default 0.1 n). ``alpha`` in [0, 1]: the density normalisation of
    Coifman & Lafon (2006), ``K_alpha = D^-alpha K D^-alpha`` before the Markov normalisation
    (0: the paper's kernel; 1: distances that do not depend on how densely the points sample the
    space). ``blas``: a ``threadpoolctl.ThreadpoolController`` to reuse across calls (see
    :func:`one_blas_thread`). Raises ``ValueError`` on bad input.
    """
    return diffusion_map(
        points, sigma=sigma, t=t, r=r, method=method, max_points=max_points, alpha=alpha, blas=blas
    ).H


def one_blas_thread(controller=None):
    """A context in which BLAS runs on one thread. The fast method's kernels are small (a few
    hundred points): on 2 cores OpenBLAS's thread pool made them 5-10x slower, at random
    (measured), so the library limits them itself instead of relying on OPENBLAS_NUM_THREADS.
    Building a controller inspects the loaded libraries (~0.2 ms); pass one to reuse it."""
    from threadpoolctl import ThreadpoolController

    return (controller or ThreadpoolController()).limit(limits=1, user_api="blas")


def diffusion_map(
    points: np.ndarray,
    *,
    sigma: float,
    t: int | None = None,
    r: int | None = None,
    method: str = "fast",
    max_points: int = DEFAULT_MAX_POINTS,
    alpha: float = 0.0,
    blas=None,
) -> DiffusionMap:
    """Like :func:`diffusion_coordinates`, returning eigenvalues, t and r as well."""
    pts = check_points(points)
    s = check_sigma(sigma)
    n = pts.shape[0]
    if n > max_points:
        raise ValueError(
            f"{n} grid points exceed max_points={max_points}; coarsen the grid resolution or "
            "shrink the perception range"
        )
    t = default_t(n) if t is None else _check_int("t", t, 1)
    r = default_r(n) if r is None else min(n, _check_int("r", r, 1))
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    if (
        isinstance(alpha, bool)
        or not isinstance(alpha, (int, float, np.integer, np.floating))
        or not 0.0 <= float(alpha) <= 1.0
    ):
        raise ValueError(f"alpha must be a number in [0, 1], got {alpha!r}")
    alpha = float(alpha)
    if method == "dense":
        lam, S, d = _dense_eigenpairs(pts, s, r, alpha)
    else:
        with one_blas_thread(blas):
            if n <= SMALL_LIMIT:
                lam, S, d = _dense_eigenpairs(pts, s, r, alpha)
                lam, S = _negligible_dropped(lam, S, t)
            else:
                lam, S, d = _krylov_eigenpairs(pts, s, t, r, alpha)
    V = S / np.sqrt(d)[:, None]
    H = V * np.power(lam, t)[None, :]
    return DiffusionMap(H=H, eigenvalues=lam, t=t, r=r, method=method)


def _normalized_dense(
    pts: np.ndarray, sigma: float, alpha: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """``P' = D^-1/2 K D^-1/2`` as a dense matrix and the degrees ``d`` (built in place: one n x n
    array, no temporaries)."""
    K = dense_kernel(pts, sigma)
    if alpha:
        q = K.sum(axis=1) ** -alpha
        K *= q[:, None]
        K *= q[None, :]
    d = K.sum(axis=1)
    isd = 1.0 / np.sqrt(d)
    K *= isd[:, None]
    K *= isd[None, :]
    return K, d


def _dense_eigenpairs(pts: np.ndarray, sigma: float, r: int, alpha: float = 0.0):
    Pp, d = _normalized_dense(pts, sigma, alpha)
    lam, S = np.linalg.eigh(Pp)
    order = np.argsort(lam)[::-1][:r]
    return lam[order], S[:, order], d


def _wanted(lam: np.ndarray, t: int) -> int:
    """How many of the (descending) eigenvalues have a non-negligible t-th power."""
    if lam.size < 2:
        return lam.size
    powers = np.abs(np.power(lam, t))
    ref = powers[1]
    if ref == 0.0:
        return 2
    return max(2, int(np.count_nonzero(powers >= COORD_REL * ref)))


def _negligible_dropped(lam: np.ndarray, S: np.ndarray, t: int):
    k = _wanted(lam, t)
    return lam[:k], S[:, :k]


def nested_dissection_order(pts: np.ndarray, width: float, leaf: int = 64) -> np.ndarray:
    """A fill-reducing order for a matrix whose entries join points closer than ``width``.

    Recursive coordinate bisection: each box is split across its longer side by a slab of
    thickness ``width`` (the separator), the two halves are ordered first and the slab last.
    """
    out: list[np.ndarray] = []
    stack: list[tuple[np.ndarray, bool]] = [(np.arange(pts.shape[0]), False)]
    # Iterative post-order: (idx, expanded). A separator is emitted after both halves.
    while stack:
        idx, expanded = stack.pop()
        if expanded:
            out.append(idx)
            continue
        if idx.size <= leaf:
            out.append(idx)
            continue
        p = pts[idx]
        ext = p.max(axis=0) - p.min(axis=0)
        ax = int(ext[1] > ext[0])
        cut = float(np.median(p[:, ax]))
        lo = p[:, ax] < cut - width / 2
        hi = p[:, ax] >= cut + width / 2
        if not lo.any() or not hi.any():
            out.append(idx)
            continue
        sep = ~(lo | hi)
        stack.append((idx[sep], True))
        stack.append((idx[hi], False))
        stack.append((idx[lo], False))
    return np.concatenate(out)


class _ShiftedSolver:
    """Solves ``(shift I - P') X = B`` for blocks B; P' given dense or sparse.

    Dense: LAPACK's Cholesky. Sparse (a truncated kernel): the points ordered row by row make the
    matrix banded (a kernel entry joins points closer than the cutoff, so at most a strip of rows
    apart), and LAPACK's banded Cholesky factors it in O(n b^2) without fill-in beyond the band;
    where the band would be wide (an irregular point set), SuperLU in a nested-dissection order."""

    def __init__(
        self, Pp, shift: float, pts: np.ndarray, width: float, band_fraction: float = BAND_FRACTION
    ):
        n = Pp.shape[0]
        self._chol = self._band = self._lu = None
        if not sp.issparse(Pp):
            A = np.negative(Pp)
            A.flat[:: n + 1] += shift
            self._chol = _checked(*sla.lapack.dpotrf(A, lower=0, clean=0, overwrite_a=1))
            return
        A = shift * sp.identity(n, format="csr") - Pp
        self._perm = np.lexsort((pts[:, 0], pts[:, 1]))  # row by row: y, then x
        upper = sp.triu(A[self._perm][:, self._perm], format="coo")
        band = int((upper.col - upper.row).max(initial=0))
        if band <= band_fraction * n:
            ab = np.zeros((band + 1, n), order="F")
            ab[band + upper.row - upper.col, upper.col] = upper.data
            self._band = _checked(*sla.lapack.dpbtrf(ab, lower=0, overwrite_ab=1))
        else:
            self._perm = nested_dissection_order(pts, width)
            A = A[self._perm][:, self._perm].tocsc()
            self._lu = spla.splu(
                A, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
            )
        self._inv = np.empty_like(self._perm)
        self._inv[self._perm] = np.arange(n)

    def __call__(self, B: np.ndarray) -> np.ndarray:
        if self._chol is not None:
            x, _ = sla.lapack.dpotrs(self._chol, B, lower=0)
            return x
        if self._band is not None:
            x, _ = sla.lapack.dpbtrs(self._band, B[self._perm], lower=0)
            return x[self._inv]
        return self._lu.solve(np.ascontiguousarray(B[self._perm]))[self._inv]


def _checked(factor: np.ndarray, info: int) -> np.ndarray:
    """A Cholesky factor from LAPACK, or LinAlgError when the matrix was not positive definite."""
    if info != 0:
        raise np.linalg.LinAlgError(f"shifted diffusion matrix not positive definite ({info})")
    return factor


def _start_block(pts: np.ndarray, d: np.ndarray, b: int) -> np.ndarray:
    """Smooth functions of position (weighted by sqrt(d)) that overlap the top eigenvectors well."""
    c = pts - pts.mean(axis=0)
    scale = np.abs(c).max() or 1.0
    x, y = c[:, 0] / scale, c[:, 1] / scale
    polys = (
        lambda: np.ones_like(x),
        lambda: x,
        lambda: y,
        lambda: x * y,
        lambda: x * x - y * y,
        lambda: x * x + y * y,
        lambda: x**3,
        lambda: y**3,
        lambda: x * x * y,
        lambda: x * y * y,
    )
    cols = [f() for f in polys[:b]]
    # Deterministic pseudo-random columns break any symmetry the polynomials share with the grid.
    rng = np.random.default_rng(12345)
    while len(cols) < b:
        cols.append(rng.standard_normal(x.size))
    return np.column_stack(cols) * np.sqrt(d)[:, None]


def _orthonormal(X: np.ndarray) -> np.ndarray:
    """An orthonormal basis of X's columns (Householder QR, LAPACK called directly: numpy's
    ``qr`` costs 4x as much on these n x 4 blocks)."""
    qr, tau, _, _ = sla.lapack.dgeqrf(X)
    return sla.lapack.dorgqr(qr, tau)[0]


def _orthogonalize(X: np.ndarray, W: np.ndarray) -> None:
    """Remove from X (in place) its components in the orthonormal basis W (Gram-Schmidt, twice)."""
    for _ in range(2):
        X -= W @ (W.T @ X)


def _column_norms(X: np.ndarray) -> np.ndarray:
    """``np.linalg.norm(X, axis=0)`` of a real matrix, computed as it does (the same numbers)
    without its argument handling, a third of its cost on these n x 4 blocks."""
    return np.sqrt(np.add.reduce(X * X, axis=0))


def _next_block(solve, block, W, rng):
    """The next orthonormal Krylov block: (shift I - P')^-1 block, orthogonal to the basis W."""
    nxt = solve(block)
    scale = _column_norms(nxt)
    _orthogonalize(nxt, W)
    dead = _column_norms(nxt) <= 1e-8 * scale
    if dead.any():  # an invariant direction: continue with a fresh one instead
        nxt[:, dead] = rng.standard_normal((nxt.shape[0], int(dead.sum())))
        _orthogonalize(nxt, W)
    return _orthonormal(nxt)


def _next_check(m: int, worst: float, last: tuple[int, float] | None, b: int) -> int:
    """Basis size of the next Rayleigh-Ritz check after one at ``m`` whose largest weighted residual
    was ``worst`` (``last``: the check before, (size, worst)). Ritz residuals fall about
    geometrically with the basis size: the next check goes where the rate between the last two
    checks meets the tolerance (at least one block on), so a call makes ~3 checks instead of one per
    block. Only when the check is made changes, not what it tests."""
    if last is None or not 0.0 < worst < last[1]:
        return m + b
    rate = np.log(worst / last[1]) / (m - last[0])  # per basis vector, < 0
    need = np.log(RESIDUAL_TOL / worst) / rate
    return m + b * max(1, int(np.ceil(need / b)))


def _krylov_eigenpairs(
    pts: np.ndarray,
    sigma: float,
    t: int,
    r: int,
    alpha: float = 0.0,
    start: np.ndarray | None = None,
):
    """The kept eigenpairs (lambda, S, d). ``start``: the first block (n x BLOCK) instead of the
    polynomials of :func:`_start_block` (scripts/bench_eigensolvers.py measures warm starts)."""
    n = pts.shape[0]
    if n <= DENSE_LIMIT:
        Pp, d = _normalized_dense(pts, sigma, alpha)
    else:
        K = sparse_kernel(pts, sigma)
        if alpha:
            q = sp.diags(np.asarray(K.sum(axis=1)).ravel() ** -alpha)
            K = (q @ K @ q).tocsr()
        d = np.asarray(K.sum(axis=1)).ravel()
        isd = sp.diags(1.0 / np.sqrt(d))
        Pp = (isd @ K @ isd).tocsr()
    shift = 1.0 + 1.0 / t
    solve = _ShiftedSolver(Pp, shift, pts, np.sqrt(KERNEL_CUTOFF * sigma))
    b = min(BLOCK, n)
    max_dim = min(n, max(20 * b, 2 * r + b))
    rng = np.random.default_rng(12345)  # fixed: results must not depend on any caller state
    # The basis W and P' W, preallocated (column-major: W[:, :m] is contiguous).
    W = np.empty((n, max_dim), order="F")
    PW = np.empty((n, max_dim), order="F")
    W[:, :b] = _orthonormal(_start_block(pts, d, b) if start is None else start[:, :b])
    PW[:, :b] = Pp @ W[:, :b]
    m = b
    check_at = min(max_dim, RR_FROM * b)  # too small to hold the answer before
    last = None
    while True:
        if m >= check_at:
            Wm, PWm = W[:, :m], PW[:, :m]
            theta, Z = np.linalg.eigh(Wm.T @ PWm)
            theta, Z = theta[::-1], Z[:, ::-1]
            k = min(_wanted(theta, t), r)
            check = min(k + 1, theta.size)
            R = PWm @ Z[:, :check] - (Wm @ Z[:, :check]) * theta[None, :check]
            # A pair's error moves distances in proportion to its weight |theta|^t / theta_2^t.
            weight = np.abs(np.power(theta[:check], t)) / max(abs(theta[1] ** t), 1e-300)
            res = _column_norms(R) * np.minimum(weight, 1.0)
            if np.all(res <= RESIDUAL_TOL) or m >= max_dim:
                converged = bool(np.all(res <= RESIDUAL_TOL))
                if not converged and n <= 4 * DENSE_LIMIT:
                    # The Krylov space reached its cap unconverged: the exact method, where it is
                    # affordable (a residual short of the tolerance moved distances by 5e-8).
                    lam, S, d2 = _dense_eigenpairs(pts, sigma, r, alpha)
                    lam, S = _negligible_dropped(lam, S, t)
                    return lam, S, d2
                if not np.all(res <= 1e2 * RESIDUAL_TOL):
                    raise RuntimeError(
                        f"diffusion eigenpairs did not converge (n={n}, residual {res.max():.2e})"
                    )
                return theta[:k], Wm @ Z[:, :k], d
            worst = float(res.max())
            check_at = min(max_dim, _next_check(m, worst, last, b))
            last = (m, worst)
        block = _next_block(solve, W[:, m - b : m], W[:, :m], rng)[:, : max_dim - m]
        k_new = block.shape[1]
        W[:, m : m + k_new] = block
        PW[:, m : m + k_new] = Pp @ block
        m += k_new
