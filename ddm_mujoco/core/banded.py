"""The shifted diffusion matrix in LAPACK's band storage, and solves with its banded Cholesky
factor for blocks of four right-hand sides, compiled (numba).

:func:`assemble` builds ``shift I - P'`` straight from the kernel's pairs of points ordered row by
row (the sums of the degrees in the order numpy's ``bincount`` makes them, so the matrix is the
same bit for bit).

The shifted diffusion matrix ``A = U^T U`` is factored by LAPACK's ``dpbtrf`` in its upper band
storage (``ab[kd + i - j, j] = U[i, j]``, ``j - kd <= i <= j``); the block Lanczos iteration of
:mod:`ddm_mujoco.core.diffusion` then solves ``A X = B`` for a block B of four columns at every
step. LAPACK's ``dpbtrs`` does that one column at a time (``dtbsv``), reading the whole factor
twice per column: at a band of a few hundred the factor is megabytes and the solve is bound by
reading it. :func:`solve4` reads it twice per block instead, the four columns together:

- ``U^T Y = B`` row by row as dot products along the factor's contiguous columns, two rows at a
  time (the rows' common part in one pass over Y);
- ``U X = Y`` column by column as updates of the rows above it, two columns at a time.

The sums run in another order than LAPACK's (vectorised: ``fastmath`` with reassociation and
contraction only), so X agrees with ``dpbtrs``'s to rounding (``tests/test_diffusion.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_FAST = {"reassoc", "contract"}


@njit(cache=True, fastmath=_FAST)
def _forward(ab: np.ndarray, Y: np.ndarray) -> None:
    """``U^T Y = B`` in place (Y holds B, F-ordered ``n x 4``)."""
    kd = ab.shape[0] - 1
    n = ab.shape[1]
    j = 0
    while j + 1 < n:
        # rows j (a) and j + 1 (b): their sums over the rows i < j both reach
        i0 = max(0, j + 1 - kd)
        L = j - i0
        ca = ab[kd - L : kd, j]
        cb = ab[kd - 1 - L : kd - 1, j + 1]
        y0 = Y[i0:j, 0]
        y1 = Y[i0:j, 1]
        y2 = Y[i0:j, 2]
        y3 = Y[i0:j, 3]
        a0 = a1 = a2 = a3 = 0.0
        b0 = b1 = b2 = b3 = 0.0
        for t in range(L):
            u = ca[t]
            v = cb[t]
            p = y0[t]
            a0 += u * p
            b0 += v * p
            p = y1[t]
            a1 += u * p
            b1 += v * p
            p = y2[t]
            a2 += u * p
            b2 += v * p
            p = y3[t]
            a3 += u * p
            b3 += v * p
        i = j - kd  # row j's column of U reaches one row further up than row j + 1's common part
        if i >= 0:
            u = ab[0, j]
            a0 += u * Y[i, 0]
            a1 += u * Y[i, 1]
            a2 += u * Y[i, 2]
            a3 += u * Y[i, 3]
        da = ab[kd, j]
        db = ab[kd, j + 1]
        uab = ab[kd - 1, j + 1]  # U[j, j + 1]
        ya0 = (Y[j, 0] - a0) / da
        ya1 = (Y[j, 1] - a1) / da
        ya2 = (Y[j, 2] - a2) / da
        ya3 = (Y[j, 3] - a3) / da
        Y[j, 0] = ya0
        Y[j, 1] = ya1
        Y[j, 2] = ya2
        Y[j, 3] = ya3
        Y[j + 1, 0] = (Y[j + 1, 0] - b0 - uab * ya0) / db
        Y[j + 1, 1] = (Y[j + 1, 1] - b1 - uab * ya1) / db
        Y[j + 1, 2] = (Y[j + 1, 2] - b2 - uab * ya2) / db
        Y[j + 1, 3] = (Y[j + 1, 3] - b3 - uab * ya3) / db
        j += 2
    if j < n:  # the last row of an odd n
        i0 = max(0, j - kd)
        for c in range(4):
            a = 0.0
            for i in range(i0, j):
                a += ab[kd - j + i, j] * Y[i, c]
            Y[j, c] = (Y[j, c] - a) / ab[kd, j]


@njit(cache=True, fastmath=_FAST)
def _backward(ab: np.ndarray, Y: np.ndarray) -> None:
    """``U X = Y`` in place (F-ordered ``n x 4``)."""
    kd = ab.shape[0] - 1
    n = ab.shape[1]
    j = n - 1
    while j >= 1:
        # columns j (a) and j - 1 (b): solved, then taken from the rows above both reach
        da = ab[kd, j]
        db = ab[kd, j - 1]
        uab = ab[kd - 1, j]  # U[j - 1, j]
        xa0 = Y[j, 0] / da
        xa1 = Y[j, 1] / da
        xa2 = Y[j, 2] / da
        xa3 = Y[j, 3] / da
        xb0 = (Y[j - 1, 0] - uab * xa0) / db
        xb1 = (Y[j - 1, 1] - uab * xa1) / db
        xb2 = (Y[j - 1, 2] - uab * xa2) / db
        xb3 = (Y[j - 1, 3] - uab * xa3) / db
        Y[j, 0] = xa0
        Y[j, 1] = xa1
        Y[j, 2] = xa2
        Y[j, 3] = xa3
        Y[j - 1, 0] = xb0
        Y[j - 1, 1] = xb1
        Y[j - 1, 2] = xb2
        Y[j - 1, 3] = xb3
        i0 = max(0, j - kd)
        L = j - 1 - i0
        ca = ab[kd - 1 - L : kd - 1, j]
        cb = ab[kd - L : kd, j - 1]
        y0 = Y[i0 : j - 1, 0]
        y1 = Y[i0 : j - 1, 1]
        y2 = Y[i0 : j - 1, 2]
        y3 = Y[i0 : j - 1, 3]
        for t in range(L):
            u = ca[t]
            v = cb[t]
            y0[t] -= u * xa0 + v * xb0
            y1[t] -= u * xa1 + v * xb1
            y2[t] -= u * xa2 + v * xb2
            y3[t] -= u * xa3 + v * xb3
        i = j - 1 - kd  # column j - 1 reaches one row further up
        if i >= 0:
            v = ab[0, j - 1]
            Y[i, 0] -= v * xb0
            Y[i, 1] -= v * xb1
            Y[i, 2] -= v * xb2
            Y[i, 3] -= v * xb3
        j -= 2
    if j == 0:
        d = ab[kd, 0]
        for c in range(4):
            Y[0, c] /= d


@njit(cache=True)
def solve4(ab: np.ndarray, B: np.ndarray) -> np.ndarray:
    """X with ``U^T U X = B`` for the upper band factor ``ab`` (``dpbtrf``'s, ``kd + 1 x n``) and
    an ``n x 4`` block B; B is left as it is."""
    Y = np.empty((B.shape[1], B.shape[0])).T  # F-ordered
    Y[:, :] = B
    _forward(ab, Y)
    _backward(ab, Y)
    return Y


@njit(cache=True)
def assemble(
    lo: np.ndarray, hi: np.ndarray, w: np.ndarray, diag: np.ndarray, band: int, shift: float
) -> tuple[np.ndarray, np.ndarray]:
    """``shift I - P'`` in upper band storage (``ab[band + i - j, j]``, F-ordered ``band + 1 x
    n``) from the kernel's pairs ``lo < hi`` (positions in the row-by-row order) with values w and
    the kernel's diagonal ``diag``; with the degrees ``d = diag + the pairs' sums`` (in that
    order). ``P' = D^-1/2 K D^-1/2``."""
    n = diag.size
    s_lo = np.zeros(n)
    s_hi = np.zeros(n)
    for p in range(lo.size):
        s_lo[lo[p]] += w[p]
    for p in range(hi.size):
        s_hi[hi[p]] += w[p]
    d = np.empty(n)
    isd = np.empty(n)
    for i in range(n):
        d[i] = diag[i] + s_lo[i] + s_hi[i]
        isd[i] = 1.0 / np.sqrt(d[i])
    ab = np.zeros((n, band + 1)).T  # F-ordered
    for p in range(lo.size):
        ab[band + lo[p] - hi[p], hi[p]] = -(w[p] * isd[lo[p]] * isd[hi[p]])
    for i in range(n):
        ab[band, i] = shift - diag[i] * isd[i] * isd[i]
    return ab, d


@njit(cache=True)
def band_bound(u: np.ndarray, width: float) -> int:
    """An upper bound of the band of points ordered by the coordinate ``u`` under a kernel of
    reach ``width``: the most points that follow one within ``width`` in u, without finding the
    pairs."""
    y = np.sort(u)
    ends = np.searchsorted(y, y + width, side="right")
    most = 0
    for i in range(y.size):
        most = max(most, ends[i] - (i + 1))
    return most
