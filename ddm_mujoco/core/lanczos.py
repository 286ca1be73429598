"""The block Lanczos iteration's steps, compiled (numba), for :mod:`ddm_mujoco.core.diffusion`.

One step of the iteration is a handful of small dense operations on blocks of four columns: the
products with the basis of Gram-Schmidt (twice), the norms, a QR of the new block and the copy of
its coefficients into the banded storage of ``T = W^T M W``; the Rayleigh-Ritz test computes the
Ritz values' residual bounds from the eigenvectors of ``T``. As numpy calls each of them costs
more in call overhead than in arithmetic (a few microseconds against one for a 300 x 4 block), so
they are compiled once per machine (``numba.njit(cache=True)``): the products with the basis are
numba's ``np.dot`` (the BLAS that SciPy ships, dgemm), the QR of a block Householder reflections
written out (a 300 x 4 block is too small for LAPACK's blocking to pay). With the banded
factor the steps between two Rayleigh-Ritz tests run in one compiled call (:func:`grow`, the
solves :func:`ddm_mujoco.core.banded.solve4`, a direction already in the basis continued with a
fixed pseudo-random one, :func:`fresh`); the sparse LU's solves and the banded eigensolver of
``T`` (``dsbevd``) are called from :mod:`ddm_mujoco.core.diffusion`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ddm_mujoco.core import banded


@njit(cache=True)
def column_norms(X: np.ndarray) -> np.ndarray:
    """The 2-norms of X's columns."""
    out = np.empty(X.shape[1])
    for c in range(X.shape[1]):
        s = 0.0
        for i in range(X.shape[0]):
            s += X[i, c] * X[i, c]
        out[c] = np.sqrt(s)
    return out


# Up to this many entries of the basis (8 bytes each: 1 MiB, within a core's cache here) a block of
# four columns is orthogonalised by the fused loops of ``_project4``, beyond by BLAS (dgemm):
# measured, at n = 221 and 40 columns 10 against 20 us, at 1,147 and 56 70 against 136 us, at
# 4,595 and 60 386 against 343 us.
FUSED_ENTRIES = 1 << 17


@njit(cache=True)
def orthogonalize(Wk: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Remove from the ``n x b`` block X (in place) its components in the orthonormal columns of
    ``Wk`` (Gram-Schmidt twice); returns the coefficients, summed (``k x b``)."""
    C = _pass(Wk, X)
    return C + _pass(Wk, X)


@njit(cache=True)
def _pass(Wk: np.ndarray, X: np.ndarray) -> np.ndarray:
    """One Gram-Schmidt pass (in place): ``C = Wk^T X``, ``X -= Wk C``; returns C. Four columns
    against a basis of at most ``FUSED_ENTRIES`` entries by :func:`_project4`, else by BLAS."""
    if X.shape[1] == 4 and Wk.shape[0] * Wk.shape[1] <= FUSED_ENTRIES:
        return _project4(Wk, X)
    C = np.dot(Wk.T, X)
    X -= np.dot(Wk, C)
    return C


@njit(cache=True, fastmath={"reassoc", "contract"})
def _project4(Wk: np.ndarray, X: np.ndarray) -> np.ndarray:
    """One Gram-Schmidt pass of a block of four columns (in place) against the basis ``Wk``:
    ``C = Wk^T X``, ``X -= Wk C``, each column of the basis read once per product for the four
    columns together (small blocks: BLAS's call and blocking cost more than the arithmetic).
    Returns C."""
    n, k = Wk.shape
    C = np.empty((k, 4))
    for j in range(k):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for i in range(n):
            w = Wk[i, j]
            s0 += w * X[i, 0]
            s1 += w * X[i, 1]
            s2 += w * X[i, 2]
            s3 += w * X[i, 3]
        C[j, 0] = s0
        C[j, 1] = s1
        C[j, 2] = s2
        C[j, 3] = s3
    for j in range(k):
        a0, a1, a2, a3 = C[j, 0], C[j, 1], C[j, 2], C[j, 3]
        for i in range(n):
            w = Wk[i, j]
            X[i, 0] -= w * a0
            X[i, 1] -= w * a1
            X[i, 2] -= w * a2
            X[i, 3] -= w * a3
    return C


@njit(cache=True)
def project(Wk: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A new block X (``n x b``, in place) taken off the basis ``Wk`` by :func:`orthogonalize`:
    (X's column norms before, the coefficients, the norms of what is left)."""
    scale = column_norms(X)
    C = orthogonalize(Wk, X)
    return scale, C, column_norms(X)


@njit(cache=True)
def _reflect(V: np.ndarray, j: int, tau: float, A: np.ndarray, c: int) -> None:
    """Apply the reflector ``I - tau v v^T`` (``v = V[j:, j]``) to ``A[j:, c]``."""
    s = 0.0
    for i in range(j, A.shape[0]):
        s += V[i, j] * A[i, c]
    s *= tau
    for i in range(j, A.shape[0]):
        A[i, c] -= s * V[i, j]


@njit(cache=True)
def qr(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``X = Q R`` for a tall block X (``n x b``) by Householder reflections: Q (F-ordered) with
    orthonormal columns, R upper triangular (``b x b``). A column with nothing left gets a zero
    on R's diagonal and a unit column of Q orthogonal to the others."""
    n, b = X.shape
    # work arrays column-major, as the loops run down the columns
    A = np.empty((b, n)).T
    A[:, :] = X
    V = np.zeros((b, n)).T
    tau = np.zeros(b)
    for j in range(b):
        norm = 0.0
        for i in range(j, n):
            norm += A[i, j] * A[i, j]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        alpha = A[j, j]
        beta = -norm if alpha >= 0.0 else norm
        vv = 0.0
        for i in range(j, n):
            V[i, j] = A[i, j]
        V[j, j] = alpha - beta
        for i in range(j, n):
            vv += V[i, j] * V[i, j]
        tau[j] = 2.0 / vv
        A[j, j] = beta
        for i in range(j + 1, n):
            A[i, j] = 0.0
        for c in range(j + 1, b):
            _reflect(V, j, tau[j], A, c)
    R = np.zeros((b, b))
    for j in range(b):
        for i in range(j + 1):
            R[i, j] = A[i, j]
    Q = np.zeros((b, n)).T  # Q = H_0 ... H_{b-1} I[:, :b], F-ordered
    for c in range(b):
        Q[c, c] = 1.0
    for j in range(b - 1, -1, -1):
        if tau[j] == 0.0:
            continue
        for c in range(b):
            _reflect(V, j, tau[j], Q, c)
    return Q, R


@njit(cache=True)
def _times(G: np.ndarray, B: np.ndarray) -> np.ndarray:
    """G B for a small square B (the products of the block's coefficients)."""
    out = np.zeros((G.shape[0], B.shape[1]))
    for i in range(G.shape[0]):
        for c in range(B.shape[1]):
            s = 0.0
            for q in range(B.shape[0]):
                s += G[i, q] * B[q, c]
            out[i, c] = s
    return out


@njit(cache=True)
def advance(
    Wk: np.ndarray,
    Wnext: np.ndarray,
    m: int,
    X: np.ndarray,
    C: np.ndarray,
    scale: np.ndarray,
    dead: np.ndarray,
    band: np.ndarray,
    small_rest: float,
) -> tuple[np.ndarray, float]:
    """Append the orthogonalised image X of the basis' last block (``Wk = W[:, :m + b]``, its
    coefficients C) to the basis: its QR ``X = Q B`` (the columns in ``dead`` are fresh directions,
    no part of M's image: their B columns are zero); once more against the basis where little was
    left of a column (``Q = Wk G + Q2 R2``: the coefficients become ``C + G B``, B becomes
    ``R2 B``); Q into ``Wnext = W[:, m + b : m + 2 b]``, the block's column of T into ``band``.
    Returns (B, the sum of squares of the coefficients above the band)."""
    n, b = X.shape
    Q, B = qr(X)
    again = False
    for c in range(b):
        if dead[c]:
            for i in range(b):
                B[i, c] = 0.0
            again = True
        elif abs(B[c, c]) < small_rest * scale[c]:
            again = True
    if again:
        G = orthogonalize(Wk, Q)
        Q, R2 = qr(Q)
        GB = _times(G, B)
        for c in range(b):
            for i in range(GB.shape[0]):
                C[i, c] += GB[i, c]
        B = _times(R2, B)
    dropped = 0.0
    bw = band.shape[0] - 1
    for c in range(b):
        j = m + c
        i0 = max(0, j - bw)
        for i in range(i0, j + 1):
            band[bw + i - j, j] = C[i, c]
        for i in range(i0):
            dropped += C[i, c] * C[i, c]
    for c in range(b):
        for i in range(n):
            Wnext[i, c] = Q[i, c]
    return B, dropped


@njit(cache=True)
def ritz_residuals(
    mu: np.ndarray,
    Z: np.ndarray,
    B: np.ndarray,
    dropped: np.ndarray,
    dropped_sq: float,
    shift: float,
    t: int,
    r: int,
    coord_rel: float,
) -> tuple[int, np.ndarray]:
    """The Rayleigh-Ritz test of the basis' ``m`` columns: ``mu`` ascending with eigenvectors
    ``Z`` (``m x m``) of the block tridiagonal part of ``W^T M W``, B the last QR's. Ritz pair j
    (descending) is the pair ``theta = shift - 1/mu`` of P'. Returns (how many pairs are kept:
    those with ``|theta|^t >= coord_rel * theta_2^t``, at most r; the weighted residual bounds of
    those pairs and the next): ``shift ||e|| / mu`` with ``||e|| <= ||B z_m||`` + the norms the
    relation left out (``dropped`` per column, times the pair's weight on it; what rounding left
    above T's band, at most ``sqrt(2 dropped_sq)``), weighted by ``min(1, |theta|^t /
    theta_2^t)`` (a pair's error moves distances in proportion)."""
    m = mu.size
    b = B.shape[0]
    theta = np.empty(m)
    for j in range(m):
        theta[j] = shift - 1.0 / mu[m - 1 - j]
    ref = abs(theta[1] ** t) if m > 1 else 1.0
    k = 2
    if m < 2:
        k = m
    elif ref != 0.0:
        k = 0
        for j in range(m):
            if abs(theta[j] ** t) >= coord_rel * ref:
                k += 1
        k = max(2, k)
    k = min(k, r)
    check = min(k + 1, m)
    above = np.sqrt(2.0 * dropped_sq)
    res = np.empty(check)
    for j in range(check):
        col = m - 1 - j
        e = 0.0
        for i in range(b):
            s = 0.0
            for c in range(b):
                s += B[i, c] * Z[m - b + c, col]
            e += s * s
        e = np.sqrt(e) + above
        for i in range(m):
            e += dropped[i] * abs(Z[i, col])
        res[j] = shift * e / mu[col] * min(abs(theta[j] ** t) / max(ref, 1e-300), 1.0)
    return k, res


@njit(cache=True)
def fresh(n: int, col: int) -> np.ndarray:
    """A fixed pseudo-random direction (uniform in [-1, 1)) for column ``col`` of the basis: the
    splitmix64 sequence from a seed that is the column's index, so the same on every machine and
    call, whatever state a caller's generators are in."""
    out = np.empty(n)
    golden = np.uint64(0x9E3779B97F4A7C15)
    z = golden * np.uint64(col + 1)
    for i in range(n):
        z += golden
        x = z
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        x = x ^ (x >> np.uint64(31))
        out[i] = float(x >> np.uint64(11)) * (2.0 / 9007199254740992.0) - 1.0
    return out


@njit(cache=True)
def renew(
    Wk: np.ndarray,
    X: np.ndarray,
    scale: np.ndarray,
    rest: np.ndarray,
    dropped: np.ndarray,
    m: int,
) -> np.ndarray:
    """The columns of a new block X (projected off the basis ``Wk`` by :func:`project`) with
    nothing left of them (``rest <= 1e-8 scale``: a direction already in the basis, as the start
    block's ``sqrt(d)``, P''s top eigenvector) replaced by :func:`fresh` directions, the block
    orthogonalised once more (in place); what was left of such a column goes into ``dropped[m +
    c]``. Returns which columns were replaced."""
    b = X.shape[1]
    dead = np.zeros(b, dtype=np.bool_)
    for c in range(b):
        if rest[c] <= 1e-8 * scale[c]:
            dead[c] = True
            dropped[m + c] = rest[c]
            X[:, c] = fresh(X.shape[0], m + c)
    if dead.any():
        orthogonalize(Wk, X)
    return dead


@njit(cache=True)
def grow(
    ab: np.ndarray,
    W: np.ndarray,
    m: int,
    stop: int,
    band: np.ndarray,
    dropped: np.ndarray,
    dropped_sq: float,
    small_rest: float,
) -> tuple[int, np.ndarray, float]:
    """Block Lanczos steps of four columns from a basis of ``m`` columns while ``m < stop``, the
    solves with the banded factor ``ab`` (:func:`ddm_mujoco.core.banded.solve4`): each step the
    solve, Gram-Schmidt twice (:func:`project`), fresh directions for the columns already in the
    basis (:func:`renew`) and :func:`advance`, as the step that ``diffusion._step`` writes out,
    without returning to Python between steps. Returns (m, the last step's B, ``dropped_sq`` with
    the steps' coefficients above the band added)."""
    b = 4
    Bn = np.zeros((b, b))
    while m < stop:
        X = banded.solve4(ab, W[:, m : m + b])
        k = m + b
        # W[:, :k] is contiguous (W is column-major) but typed as any layout here: said so, np.dot
        # takes it as it is (the same products, bit for bit) instead of copying it at each one
        Wk = np.asfortranarray(W[:, :k])
        scale, C, rest = project(Wk, X)
        dead = renew(Wk, X, scale, rest, dropped, m)
        Bn, more = advance(Wk, W[:, k : k + b], m, X, C, scale, dead, band, small_rest)
        dropped_sq += more
        m = k
    return m, Bn, dropped_sq
