"""Gaussian diffusion kernel of the paper's eq. (1): k(m_i, m_j) = exp(-||m_i - m_j||^2 / sigma).

Three forms: a dense ``n x n`` matrix; the entries that are not negligible
(``||m_i - m_j||^2 <= KERNEL_CUTOFF * sigma``, found with a KD-tree) as pairs of points ordered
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
from scipy.spatial import cKDTree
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
    row: by y, then by x. In that order a kernel entry joins points at most a few lattice rows
    apart, so the matrix is banded (:attr:`band`)."""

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


def kernel_pairs(points: np.ndarray, sigma: float, cutoff: float = KERNEL_CUTOFF) -> KernelPairs:
    """The kernel entries above ``exp(-cutoff)`` between distinct points, points row by row."""
    pts = check_points(points)
    s = check_sigma(sigma)
    order = np.lexsort((pts[:, 0], pts[:, 1]))
    x, y = pts[order, 0], pts[order, 1]  # one array per coordinate: fast gathers
    pairs = cKDTree(np.column_stack([x, y])).query_pairs(np.sqrt(cutoff * s), output_type="ndarray")
    lo, hi = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    dx, dy = x[lo] - x[hi], y[lo] - y[hi]
    return KernelPairs(order=order, lo=lo, hi=hi, values=np.exp(-(dx * dx + dy * dy) / s))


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
