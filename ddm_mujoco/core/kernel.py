"""Gaussian diffusion kernel of the paper's eq. (1): k(m_i, m_j) = exp(-||m_i - m_j||^2 / sigma).

Three forms: a dense ``n x n`` matrix; the entries that are not negligible
(``||m_i - m_j||^2 <= KERNEL_CUTOFF * sigma``, found by a compiled sweep over the points sorted by
y: each point against those that follow it within the reach in y) as pairs of points ordered
row by row (:func:`kernel_pairs`, what the banded factor of the fast method is assembled from);
and those entries as a sparse matrix in the points' own order (:func:`sparse_kernel`). The cutoff is
chosen so that truncation changes diffusion distances by less than ~1e-10 relative at any grid
size: the dropped tail weights ``exp(-c) * c**1.5`` of the kernel's second moment, and with
t = n/2 the distances depend on ``t * (1 - lambda)`` which does not grow with n.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.spatial.distance import cdist

KERNEL_CUTOFF = 30.0  # entries with ||d||^2 > KERNEL_CUTOFF * sigma (k < 1e-13) are dropped


def check_points(points: np.ndarray) -> np.ndarray:
    """Return ``points`` as a float ``(n, 2)`` array, or raise ``ValueError`` saying what is
    wrong."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2), got {pts.shape}")
    if pts.shape[0] < 2:
        raise ValueError(f"need at least 2 grid points, got {pts.shape[0]}")
    if not np.all(np.isfinite(pts)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=1))[0])
        raise ValueError(f"points contain non-finite coordinates (first at row {bad})")
    return pts


def check_sigma(sigma: float) -> float:
    """``sigma`` as a float, or a ValueError unless it is finite and > 0."""
    s = float(sigma)
    if not np.isfinite(s) or s <= 0.0:
        raise ValueError(f"sigma must be a finite number > 0, got {sigma!r}")
    return s


def dense_kernel(points: np.ndarray, sigma: float) -> np.ndarray:
    """The full kernel matrix K of eq. (2)."""
    pts = check_points(points)
    K = cdist(pts, pts, "sqeuclidean")
    K /= -check_sigma(sigma)
    return np.exp(K, out=K)  # in place: one n x n array


@dataclass(frozen=True)
class KernelPairs:
    """The kernel's kept entries off the diagonal (the diagonal is 1), the points ordered row by
    row: by y, then by x (or, with ``axis=0``, column by column: by x, then by y). In that order a
    kernel entry joins points at most a few lattice rows apart, so the matrix is banded
    (:attr:`band`)."""

    order: np.ndarray  # (n,) point indices, row by row
    lo: np.ndarray  # (m,) each pair's first point, a position in ``order``
    hi: np.ndarray  # (m,) its second point's position (> lo)
    values: np.ndarray  # (m,) exp(-||d||^2 / sigma)

    @property
    def n(self) -> int:
        return self.order.size

    @property
    def band(self) -> int:
        """The largest ``hi - lo``: the matrix's half bandwidth in this order."""
        return int((self.hi - self.lo).max(initial=0))


@njit(cache=True)
def _pairs_within(x: np.ndarray, y: np.ndarray, reach2: float) -> tuple[np.ndarray, np.ndarray]:
    """The pairs ``i < j`` with ``(x_i - x_j)^2 + (y_i - y_j)^2 <= reach2`` of points sorted by y,
    then x, in order of i, then j; with their squared distances. Points of equal y form a row;
    each point is compared with the points of the rows within the reach above it whose x is
    within the reach (a binary search per row), so a lattice costs about the pairs it has."""
    n = x.size
    reach = np.sqrt(reach2)
    starts = np.flatnonzero(y[1:] != y[:-1]) + 1
    rows = np.concatenate((np.zeros(1, np.intp), starts, np.full(1, n, np.intp)))  # row starts, n
    out = np.empty((2, 0), dtype=np.intp)
    d2 = np.empty(0)
    for fill in range(2):  # count, then fill
        k = 0
        row = 0
        for i in range(n):
            while rows[row + 1] <= i:
                row += 1
            r = row
            while r < rows.size - 1:
                a, b = rows[r], rows[r + 1]
                dy = y[a] - y[i]
                if dy > reach:
                    break
                if r == row:
                    a = i + 1
                else:
                    lo_x = x[i] - reach
                    while a < b:  # the first point of the row with x >= x_i - reach
                        mid = (a + b) // 2
                        if x[mid] < lo_x:
                            a = mid + 1
                        else:
                            b = mid
                    b = rows[r + 1]
                for j in range(a, b):
                    dx = x[i] - x[j]
                    if dx > reach:
                        continue
                    if -dx > reach:
                        break
                    q = dx * dx + dy * dy
                    if q <= reach2:
                        if fill:
                            out[0, k] = i
                            out[1, k] = j
                            d2[k] = q
                        k += 1
                r += 1
        if not fill:
            out = np.empty((2, k), dtype=np.intp)
            d2 = np.empty(k)
    return out, d2


def pairs_within(points: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of distinct points at most ``reach`` apart (``dx^2 + dy^2 <= reach^2``) as two
    index arrays ``(i, j)`` into ``points``, each pair once."""
    pts = check_points(points)
    order = np.lexsort((pts[:, 0], pts[:, 1]))
    pairs, _ = _pairs_within(pts[order, 0], pts[order, 1], float(reach) ** 2)
    return order[pairs[0]], order[pairs[1]]


def kernel_pairs(
    points: np.ndarray, sigma: float, cutoff: float = KERNEL_CUTOFF, axis: int = 1
) -> KernelPairs:
    """The kernel entries above ``exp(-cutoff)`` between distinct points, points row by row
    (``axis=1``: sorted by y, then x) or column by column (``axis=0``: by x, then y)."""
    pts = check_points(points)
    s = check_sigma(sigma)
    if axis not in (0, 1):
        raise ValueError(f"axis must be 0 or 1, got {axis!r}")
    order = np.lexsort((pts[:, 1 - axis], pts[:, axis]))
    u, v = pts[order, 1 - axis], pts[order, axis]
    pairs, d2 = _pairs_within(u, v, cutoff * s)
    d2 /= -s
    return KernelPairs(order=order, lo=pairs[0], hi=pairs[1], values=np.exp(d2, out=d2))


def sparse_kernel(points: np.ndarray, sigma: float, cutoff: float = KERNEL_CUTOFF) -> sp.csr_matrix:
    """K with entries below ``exp(-cutoff)`` dropped, as a symmetric CSR matrix (diagonal
    included) in the points' own order."""
    kp = kernel_pairs(points, sigma, cutoff)
    n = kp.n
    i, j = kp.order[kp.lo], kp.order[kp.hi]
    diag = np.arange(n)
    rows = np.concatenate([i, j, diag])
    cols = np.concatenate([j, i, diag])
    vals = np.concatenate([kp.values, kp.values, np.ones(n)])
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
