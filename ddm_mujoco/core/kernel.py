"""Gaussian diffusion kernel of the paper's eq. (1): k(m_i, m_j) = exp(-||m_i - m_j||^2 / sigma).

Two forms: a dense ``n x n`` matrix, and a sparse one that keeps only the entries that are not
negligible (``||m_i - m_j||^2 <= KERNEL_CUTOFF * sigma``, found with a KD-tree). The cutoff is
chosen so that truncation changes diffusion distances by less than ~1e-10 relative at any grid
size: the dropped tail weights ``exp(-c) * c**1.5`` of the kernel's second moment, and with
t = n/2 the distances depend on ``t * (1 - lambda)`` which does not grow with n.
"""

from __future__ import annotations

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


def sparse_kernel(points: np.ndarray, sigma: float, cutoff: float = KERNEL_CUTOFF) -> sp.csr_matrix:
    """K with entries below ``exp(-cutoff)`` dropped, as a symmetric CSR matrix (diagonal
    included)."""
    pts = check_points(points)
    s = check_sigma(sigma)
    n = pts.shape[0]
    tree = cKDTree(pts)
    pairs = tree.query_pairs(np.sqrt(cutoff * s), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    w = np.exp(-np.sum((pts[i] - pts[j]) ** 2, axis=1) / s)
    diag = np.arange(n)
    rows = np.concatenate([i, j, diag])
    cols = np.concatenate([j, i, diag])
    vals = np.concatenate([w, w, np.ones(n)])
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
