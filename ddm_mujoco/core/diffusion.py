"""Diffusion coordinates of a grid (the paper's section II, eqs. 3-10).

``H = V_r Lambda_r^t`` with ``V = D^-1/2 S`` the right eigenvectors of ``P = D^-1 K`` obtained from
the symmetric ``P' = D^-1/2 K D^-1/2 = S Lambda S^T``. Row distances of ``H`` are t-step diffusion
distances: ``||H_i - H_j||^2 = sum_k (P^t_ik - P^t_jk)^2 / d_k`` (exactly, when r = n).

Two methods give the same distances:

* ``"dense"``: the plain method, the paper to the letter: the full kernel, a full symmetric
  eigendecomposition of ``P'``, the ``r`` largest eigenvalues. O(n^3).
* ``"fast"`` (the default): only eigenpairs whose ``lambda^t`` is not negligible (with t = n/2 most
  of the paper's r = 0.1 n coordinates underflow), found by block Lanczos iteration on the
  shift-inverted operator ``(sigma_s I - P')^-1`` with ``sigma_s = 1 + 1/t`` just above the top
  eigenvalue (plain Lanczos on P' converges badly because the top eigenvalues crowd against 1).
  The shifted matrix is SPD, so it is factored once: the kernel truncated where it is below 1e-13,
  the points ordered row by row (or column by column, whichever gives the narrower band), is
  banded, and LAPACK's banded Cholesky factors it; where the band would be wide (an irregular
  point set) and n large, a sparse LU in a geometric nested-dissection order. The block Lanczos
  steps are compiled (:mod:`ddm_mujoco.core.lanczos`). Up to ``SMALL_LIMIT`` points a
  full ``eigh`` is faster and is used. Pairs are kept while ``|lambda_k|^t >= COORD_REL *
  lambda_2^t``; the dropped ones change squared distances by < 1e-10 relative to the largest
  distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ddm_mujoco.core import banded, lanczos
from ddm_mujoco.core.kernel import (
    KERNEL_CUTOFF,
    check_points,
    check_sigma,
    dense_kernel,
    kernel_pairs,
)

COORD_REL = 1e-6  # keep eigenpairs with |lambda|^t >= COORD_REL * lambda_2^t
# The fast method's factor is banded while the band (points ordered row by row or column by
# column; bounded by the points within the kernel's reach along that axis) is at most this share of
# n, or n is at most DENSE_LIMIT (there a band as wide as n costs what a dense Cholesky does, from
# the kernel's pairs instead of the full kernel); wider, a sparse LU in nested-dissection order.
BAND_FRACTION = 0.4
DENSE_LIMIT = 500
# Up to this many points the fast method is a full dense eigh, faster there: on discs, corridors
# and random sets the iteration is faster from 81-90 points on, 1.2-1.4x at 100, 1.7-2.2x at
# 140 (scripts/bench_small_limit.py, benchmarks/results/bench_small_limit.json)
SMALL_LIMIT = 96
RESIDUAL_TOL = 1e-10  # Ritz residual ||P' u - theta u||, weighted by |theta|^t / theta_2^t
DEFAULT_MAX_POINTS = 250_000  # larger grids are refused instead of running out of memory
BLOCK = 4  # block size of the Krylov iteration
RR_FROM = 8  # first Rayleigh-Ritz check once the basis has RR_FROM blocks
# Ritz residuals fall about this much (natural log) per basis vector: the first check's residual
# and this rate place the second check (measured between consecutive checks on the planner's grids
# in paper-dynamic, an office and a crowd: medians -0.48 to -0.67)
RATE_GUESS = -0.5
MAX_BLOCKS = 20  # the basis holds at most max(MAX_BLOCKS blocks, 2 r + 1 block) vectors
SMALL_REST = 1e-3  # a new column this small against its image is orthogonalised a third time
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

    return _OneBlasThread(controller or ThreadpoolController())


class _OneBlasThread:
    """The BLAS libraries of a ``threadpoolctl`` controller on one thread inside the context, each
    set back to its own number on leaving. Only the thread counts are read and set (a few
    microseconds), where threadpoolctl's own ``limit`` reads every library's full information on
    entering (~20 us a call, measured)."""

    def __init__(self, controller):
        self._libs = controller.select(user_api="blas").lib_controllers
        self._changed: list = []

    def __enter__(self):
        for lib in self._libs:
            n = lib.get_num_threads()
            if n is not None and n != 1:
                lib.set_num_threads(1)
                self._changed.append((lib, n))
        return self

    def __exit__(self, *exc) -> None:
        while self._changed:
            lib, n = self._changed.pop()
            lib.set_num_threads(n)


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
                lam, S, d = _dense_kept(pts, s, t, r, alpha)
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


def _dense_kept(pts: np.ndarray, sigma: float, t: int, r: int, alpha: float = 0.0):
    """The dense method's eigenpairs with a non-negligible ``lambda^t``: (lambda, S, d)."""
    lam, S, d = _dense_eigenpairs(pts, sigma, r, alpha)
    return (*_negligible_dropped(lam, S, t), d)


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
    """Solves ``(shift I - P') X = B`` for blocks B.

    Built by :meth:`from_points`: the points ordered row by row (or column by column) make the
    truncated kernel banded (a kernel entry joins points closer than the cutoff, so at most a strip
    of rows apart), and LAPACK's banded Cholesky factors it in O(n b^2) without fill-in beyond the
    band. Where the band would be wide (an irregular point set) and n large, the sparse P' is
    handed to the constructor: SuperLU in a nested-dissection order."""

    def __init__(self, Pp, shift: float, pts: np.ndarray, width: float):
        n = Pp.shape[0]
        self._band = None
        A = shift * sp.identity(n, format="csr") - Pp
        self._order(nested_dissection_order(pts, width))
        A = A[self._perm][:, self._perm].tocsc()
        self._lu = spla.splu(
            A, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
        )

    def _order(self, perm: np.ndarray) -> None:
        """The factor's order of the points (and its inverse)."""
        self._perm = perm
        self._inv = np.empty_like(perm)
        self._inv[perm] = np.arange(perm.size)

    @classmethod
    def from_points(cls, pts: np.ndarray, sigma: float, shift: float, alpha: float = 0.0):
        """The solver of ``pts``' own P' and its degrees ``d``: (solver, d).

        The kernel truncated at ``KERNEL_CUTOFF * sigma``, the points row by row or column by
        column (the narrower band); where that band is at most ``BAND_FRACTION`` of n or n at most
        ``DENSE_LIMIT``, the shifted matrix is assembled in LAPACK's band storage straight from
        the kernel's pairs (no sparse matrix is built). Otherwise a sparse LU."""
        n = pts.shape[0]
        width = np.sqrt(KERNEL_CUTOFF * sigma)
        # by x, by y: the most points that follow one within the kernel's reach
        bounds = (
            banded.band_bound(pts[:, 0].copy(), width),
            banded.band_bound(pts[:, 1].copy(), width),
        )
        axis = int(bounds[1] <= bounds[0])
        wide = bounds[axis] > BAND_FRACTION * n and n > DENSE_LIMIT
        kp = kernel_pairs(pts, sigma, axis=axis)
        lo, hi, w = kp.lo, kp.hi, kp.values
        band = kp.band
        diag = np.ones(n)
        if alpha:
            q = (1.0 + np.bincount(lo, w, n) + np.bincount(hi, w, n)) ** -alpha
            w = w * q[lo] * q[hi]
            diag = q * q
        d_out = np.empty(n)
        if wide:
            d = diag + np.bincount(lo, w, n) + np.bincount(hi, w, n)  # degrees, row by row
            isd = 1.0 / np.sqrt(d)
            off = w * isd[lo] * isd[hi]  # P' off the diagonal
            d_out[kp.order] = d
            i, j = kp.order[lo], kp.order[hi]
            Pp = sp.csr_matrix(
                (
                    np.concatenate([off, off, diag * isd * isd]),
                    (np.concatenate([i, j, kp.order]), np.concatenate([j, i, kp.order])),
                ),
                shape=(n, n),
            )
            return cls(Pp, shift, pts, width), d_out  # the sparse LU
        self = cls.__new__(cls)
        self._lu = None
        self._order(kp.order)
        ab, d = banded.assemble(lo, hi, w, diag, band, shift)
        d_out[kp.order] = d
        self._band = _checked(*sla.lapack.dpbtrf(ab, lower=0, overwrite_ab=1))
        return self, d_out

    @property
    def band(self) -> np.ndarray | None:
        """The banded Cholesky factor (``dpbtrf``'s upper band storage) where blocks of four
        columns are solved with it by :func:`banded.solve4` (a band of at least one diagonal off
        the main one); None otherwise (the sparse LU, a diagonal matrix)."""
        return self._band if self._band is not None and self._band.shape[0] > 1 else None

    @property
    def order(self) -> np.ndarray | None:
        """The order of the rows the solver works in: the banded factor's; None for the sparse
        LU (its own order stays inside the solve)."""
        return self._perm if self._band is not None else None

    def __call__(self, B: np.ndarray, ordered: bool = False) -> np.ndarray:
        """X with ``(shift I - P') X = B``; ``ordered``: B's rows (and X's) in :attr:`order`."""
        if self._band is not None:
            if not ordered:
                return self(B[self._perm], ordered=True)[self._inv]
            if B.shape[1] == 4 and self.band is not None:
                return banded.solve4(self._band, B)  # the four columns in one pass
            return sla.lapack.dpbtrs(self._band, B, lower=0)[0]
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
    if len(cols) < b:
        # Deterministic pseudo-random columns break any symmetry the polynomials share with the
        # grid.
        rng = np.random.default_rng(12345)
        while len(cols) < b:
            cols.append(rng.standard_normal(x.size))
    return np.column_stack(cols) * np.sqrt(d)[:, None]


def _next_check(m: int, worst: float, last: tuple[int, float] | None, b: int) -> int:
    """Basis size of the next Rayleigh-Ritz check after one at ``m`` whose largest weighted residual
    was ``worst`` (``last``: the check before, (size, worst)). Ritz residuals fall about
    geometrically with the basis size: the next check goes where the rate between the last two
    checks (after the first check, ``RATE_GUESS``) meets the tolerance, at least one block on, so
    a call makes ~2 checks instead of one per block. Only when the check is made changes, not what
    it tests."""
    if last is None:
        rate = RATE_GUESS
    elif 0.0 < worst < last[1]:
        rate = np.log(worst / last[1]) / (m - last[0])  # per basis vector, < 0
    else:
        return m + b
    if not worst > RESIDUAL_TOL:
        return m + b
    need = np.log(RESIDUAL_TOL / worst) / rate
    return m + b * max(1, int(np.ceil(need / b)))


def _step(solve, W, m, b, band, dropped, dropped_sq):
    """One block Lanczos step from a basis of ``m`` columns (see :func:`_krylov_eigenpairs`):
    the block's image ``solve(W[:, m : m + b])``, orthogonalised twice against the basis; a column
    with nothing left of it (a direction already in the basis) continued with a fresh one
    (:func:`lanczos.fresh`: fixed, so that results depend on no caller state), as
    :func:`lanczos.grow` does; appended by :func:`lanczos.advance`. Returns (m + b, the step's B,
    ``dropped_sq`` with its coefficients above the band)."""
    X = np.asfortranarray(solve(W[:, m : m + b], ordered=True))
    k = m + b
    Wk = W[:, :k]
    scale, C, rest = lanczos.project(Wk, X)
    dead = lanczos.renew(Wk, X, scale, rest, dropped, m)
    Bn, more = lanczos.advance(Wk, W[:, k : k + b], m, X, C, scale, dead, band, SMALL_REST)
    return k, Bn, dropped_sq + more


def _krylov_eigenpairs(
    pts: np.ndarray,
    sigma: float,
    t: int,
    r: int,
    alpha: float = 0.0,
    start: np.ndarray | None = None,
):
    """The kept eigenpairs (lambda, S, d) by block Lanczos on ``M = (shift I - P')^-1``.

    ``start``: the first block (n x BLOCK) instead of the polynomials of :func:`_start_block`
    (scripts/bench_eigensolvers.py measures warm starts).

    With the basis W orthonormal (Gram-Schmidt twice against all of it), ``M W_m = W_m T_m +
    W_{m+1} B E_m^T`` where ``T_m = W_m^T M W_m`` is read off the orthogonalisation's coefficients:
    Rayleigh-Ritz needs no product with P'. A Ritz pair (mu, u = W_m z) of M is the pair
    (theta = shift - 1/mu, u) of P', and ``P' u - theta u = A e / mu`` with ``e = M u - mu u =
    W_{m+1} B z_m`` (z_m: z's last block) and ``A = shift I - P'``: as P' is positive semidefinite
    (a Gaussian kernel is positive definite, and so is the density-normalised one), ``||A|| <=
    shift`` (within 1e-12 where the kernel is truncated) and ``||P' u - theta u|| <= shift ||B z_m||
    / mu``, the residual tested. Where a new block had a direction already in the basis (the start
    block holds P''s top eigenvector ``sqrt(d)`` itself; a small component of the grid is exhausted)
    that direction is continued with a fresh one and what little was left of it is dropped from
    the relation: its norm, times the Ritz vector's weight on that column, is added to ``||e||``.
    T is block tridiagonal (M is symmetric): its band is kept and diagonalised by a banded
    eigensolver, and what rounding left above the band is added to ``||e||`` too. The steps'
    small operations are compiled (:mod:`ddm_mujoco.core.lanczos`).
    """
    n = pts.shape[0]
    shift = 1.0 + 1.0 / t
    solve, d = _ShiftedSolver.from_points(pts, sigma, shift, alpha)
    b = min(BLOCK, n)
    max_dim = b * (min(n - b, max(MAX_BLOCKS * b, 2 * r + b)) // b)
    if max_dim < 2 * b:
        return _dense_kept(pts, sigma, t, r, alpha)
    # The iteration runs in the solver's order of the points (no gathers per solve). The basis W
    # (column-major: W[:, :m] is contiguous) and the block tridiagonal part of T = W^T M W in
    # LAPACK's upper band storage (``band[b + i - j, j] = T[i, j]``, ``j - b <= i <= j``),
    # preallocated.
    order = solve.order
    if start is None:
        start = _start_block(pts, d, b)
    X0 = np.asfortranarray(start[:, :b] if order is None else start[order, :b])
    W = np.empty((n, max_dim + b), order="F")
    band = np.zeros((b + 1, max_dim + b), order="F")
    dropped_sq = 0.0  # sum of squares of T's computed entries above the band (zero exactly)
    W[:, :b] = lanczos.qr(X0)[0]
    m = 0  # the blocks W[:, :m] have their images in T[:m + b, :m]
    Bn = None  # the last QR's B: M W_m = W_m T_m + W_{m+1} B E_m^T
    check_at = min(max_dim, RR_FROM * b)  # too small to hold the answer before
    last = None
    dropped = np.zeros(max_dim + b)  # per column of W: the norm its image left out of the relation
    fast = solve.band is not None and b == 4
    while True:
        if fast and m < check_at:  # the steps up to the check in one compiled call
            m, Bn, dropped_sq = lanczos.grow(
                solve.band, W, m, check_at, band, dropped, dropped_sq, SMALL_REST
            )
        elif m < check_at:  # a step of the sparse LU's (or a diagonal matrix's) from here
            m, Bn, dropped_sq = _step(solve, W, m, b, band, dropped, dropped_sq)
        if m < check_at:
            continue
        # Rayleigh-Ritz on the block tridiagonal part of W^T M W (a banded eigensolver); what
        # rounding left above the band is added to the residuals (its 2-norm, at most sqrt(2) its
        # Frobenius norm).
        mu, Z, info = sla.lapack.dsbevd(band[:, :m], lower=0, overwrite_ab=0)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded Rayleigh-Ritz eigensolver failed ({info})")
        k, res = lanczos.ritz_residuals(mu, Z, Bn, dropped, dropped_sq, shift, t, r, COORD_REL)
        if np.all(res <= RESIDUAL_TOL) or m >= max_dim:
            if not np.all(res <= RESIDUAL_TOL) and n <= 4 * DENSE_LIMIT:
                # The Krylov space reached its cap unconverged: the exact method, where it is
                # affordable.
                return _dense_kept(pts, sigma, t, r, alpha)
            if not np.all(res <= 1e2 * RESIDUAL_TOL):
                raise RuntimeError(
                    f"diffusion eigenpairs did not converge (n={n}, residual {res.max():.2e})"
                )
            S = W[:, :m] @ Z[:, : -k - 1 : -1]
            if order is not None:
                S[order] = S.copy()
            return shift - 1.0 / mu[: -k - 1 : -1], S, d
        worst = float(res.max())
        check_at = min(max_dim, _next_check(m, worst, last, b))
        last = (m, worst)
