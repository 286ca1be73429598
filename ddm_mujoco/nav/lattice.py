"""The local grid's lattice as an image, with its loops compiled (numba).

Grid & Goal keeps the cells of a world-aligned lattice (centres at ``(i + 1/2) x resolution``)
that are in range, in the lidar's line of sight, clear of every obstacle point by a margin and
connected to the robot. On the image of the cells around the robot each of these is index
arithmetic: an obstacle point is compared with the cells of the small square around it only (no
KD-tree), and the component connected to the robot is a flood fill over the 8 neighbours. The
loops are compiled once per machine (``numba.njit(cache=True)``) and give the same numbers as the
vectorised numpy they stand for: the same operations in the same order (``hypot``, ``arctan2``,
``fmod``), so grids are identical bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

LINK = 1.5  # lattice cells: points closer than this are linked (a lattice's 8 neighbours)


@njit(cache=True)
def _mod(a: float, b: float) -> float:
    """``np.mod`` of two floats (the remainder with the sign of ``b``), as numpy computes it."""
    m = np.fmod(a, b)  # exact, however computed
    if m != 0.0:
        if (b < 0.0) != (m < 0.0):
            m += b
    else:
        m = math.copysign(0.0, b)
    return m


@njit(cache=True)
def _free_toward(dx, dy, oyaw, ang0, step, full_ring, r):
    """How far the scan saw free space toward the offset (``dx``, ``dy``) from the lidar: the
    shorter reading ``r`` of the two beams around its bearing (``r``: the ranges, -inf where
    invalid; beam k at ``ang0 + k step`` from the heading ``oyaw``; -inf outside the field of
    view unless ``full_ring``)."""
    n = len(r)
    lo = int(np.floor(_mod(np.arctan2(dy, dx) - oyaw - ang0, 2 * np.pi) / step))
    hi = lo + 1
    if full_ring:
        lo, hi = lo % n, hi % n
    elif lo < 0 or hi >= n:
        return -np.inf
    return min(r[lo], r[hi])


@njit(cache=True)
def seen_free_kernel(xy, ox, oy, oyaw, ang0, step, full_ring, r, reach, dist, free):
    """For each point of ``xy`` (N, 2): its distance from the lidar at (``ox``, ``oy``) into
    ``dist`` and how far the scan saw free space toward it into ``free`` (``_free_toward``;
    -inf farther than ``reach``)."""
    for p in range(len(xy)):
        dx = xy[p, 0] - ox
        dy = xy[p, 1] - oy
        dist[p] = np.hypot(dx, dy)
        if dist[p] > reach:
            free[p] = -np.inf
        else:
            free[p] = _free_toward(dx, dy, oyaw, ang0, step, full_ring, r)


@njit(cache=True)
def _in_sight(i0, j0, rows, cols, res, ox, oy, oyaw, ang0, step, full_ring, r, reach, keep):
    """Set ``keep`` (flat cells) where a cell's centre is within ``reach`` of the lidar at
    (``ox``, ``oy``) and closer than the scan saw free space toward it."""
    for j in range(rows):
        dy = ((j0 + j) + 0.5) * res - oy
        for i in range(cols):
            dx = ((i0 + i) + 0.5) * res - ox
            dist = np.hypot(dx, dy)
            if dist <= reach:
                keep[j * cols + i] = dist < _free_toward(dx, dy, oyaw, ang0, step, full_ring, r)


@njit(cache=True)
def _centres(i0, j0, cols, res, cells, out):
    """Into ``out`` (len(cells), 2): the centres of the flat cell indices ``cells``."""
    for p in range(len(cells)):
        j, i = divmod(cells[p], cols)
        out[p, 0] = ((i0 + i) + 0.5) * res
        out[p, 1] = ((j0 + j) + 0.5) * res


@njit(cache=True)
def _cells_around(x, y, reach, i0, j0, res, rows, cols):
    """(j_lo, j_hi, i_lo, i_hi): the rows and columns (ranges, clipped to the image) holding
    every cell whose centre lies within ``reach`` m of (x, y)."""
    k = int(reach // res) + 1
    bi = int(np.floor(x / res - 0.5) - i0)
    bj = int(np.floor(y / res - 0.5) - j0)
    return max(bj - k, 0), min(bj + k + 2, rows), max(bi - k, 0), min(bi + k + 2, cols)


@njit(cache=True)
def _mark_near(i0, j0, rows, cols, res, obstacles, radius, out):
    """Set ``out`` (flat cells) where a cell's centre is within ``radius`` (inclusive) of one of
    ``obstacles`` (N, 2), by ``sqrt(dx^2 + dy^2)`` as a KD-tree measures it."""
    for p in range(len(obstacles)):
        ox, oy = obstacles[p, 0], obstacles[p, 1]
        j_lo, j_hi, i_lo, i_hi = _cells_around(ox, oy, radius, i0, j0, res, rows, cols)
        for cj in range(j_lo, j_hi):
            dy = ((j0 + cj) + 0.5) * res - oy
            for ci in range(i_lo, i_hi):
                dx = ((i0 + ci) + 0.5) * res - ox
                if np.sqrt(dx * dx + dy * dy) <= radius:
                    out[cj * cols + ci] = True


@njit(cache=True)
def _flood(keep, rows, cols, i0, j0, res, x, y, link):
    """The kept cells (flat, ascending) connected through their 8 neighbours to those within
    ``link`` m of (x, y) (by ``hypot``)."""
    seen = np.zeros(rows * cols, dtype=np.bool_)
    queue = np.empty(rows * cols, dtype=np.int64)
    tail = 0
    j_lo, j_hi, i_lo, i_hi = _cells_around(x, y, link, i0, j0, res, rows, cols)
    for j in range(j_lo, j_hi):
        dy = ((j0 + j) + 0.5) * res - y
        for i in range(i_lo, i_hi):
            c = j * cols + i
            if keep[c] and np.hypot(((i0 + i) + 0.5) * res - x, dy) <= link:
                seen[c] = True
                queue[tail] = c
                tail += 1
    head = 0
    while head < tail:
        c = queue[head]
        head += 1
        j, i = divmod(c, cols)
        for nj in range(max(j - 1, 0), min(j + 2, rows)):
            for ni in range(max(i - 1, 0), min(i + 2, cols)):
                d = nj * cols + ni
                if keep[d] and not seen[d]:
                    seen[d] = True
                    queue[tail] = d
                    tail += 1
    return np.flatnonzero(seen)


@njit(cache=True)
def _step_length(i0, j0, res, a_i, a_j, b_i, b_j):
    """m between the centres of cells (a_i, a_j) and (b_i, b_j), as a KD-tree measures it."""
    dx = ((i0 + a_i) + 0.5) * res - ((i0 + b_i) + 0.5) * res
    dy = ((j0 + a_j) + 0.5) * res - ((j0 + b_j) + 0.5) * res
    return np.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _heap_push(heap_d, heap_c, size, d, c):
    k = size
    heap_d[k], heap_c[k] = d, c
    while k > 0:
        up = (k - 1) // 2
        if heap_d[up] <= heap_d[k]:
            break
        heap_d[up], heap_d[k] = heap_d[k], heap_d[up]
        heap_c[up], heap_c[k] = heap_c[k], heap_c[up]
        k = up
    return size + 1


@njit(cache=True)
def _heap_pop(heap_d, heap_c, size):
    d, c = heap_d[0], heap_c[0]
    size -= 1
    heap_d[0], heap_c[0] = heap_d[size], heap_c[size]
    k = 0
    while True:
        a, b, m = 2 * k + 1, 2 * k + 2, k
        if a < size and heap_d[a] < heap_d[m]:
            m = a
        if b < size and heap_d[b] < heap_d[m]:
            m = b
        if m == k:
            break
        heap_d[m], heap_d[k] = heap_d[k], heap_d[m]
        heap_c[m], heap_c[k] = heap_c[k], heap_c[m]
        k = m
    return d, c, size


@njit(cache=True)
def _path_lengths(keep, rows, cols, i0, j0, res, x, y, link):
    """Shortest path lengths (m) from (x, y) over the kept cells' 8-neighbour links, the robot
    linked to the kept cells within ``link`` m of it (each link as long as a KD-tree measures
    it; Dijkstra): (cells, lengths) of the cells reached, cells ascending."""
    ncell = rows * cols
    dist = np.full(ncell, np.inf)
    done = np.zeros(ncell, dtype=np.bool_)
    heap_d = np.empty(9 * ncell + 9)
    heap_c = np.empty(9 * ncell + 9, dtype=np.int64)
    size = 0
    j_lo, j_hi, i_lo, i_hi = _cells_around(x, y, link, i0, j0, res, rows, cols)
    for j in range(j_lo, j_hi):
        dy = ((j0 + j) + 0.5) * res - y
        for i in range(i_lo, i_hi):
            c = j * cols + i
            if keep[c]:
                dx = ((i0 + i) + 0.5) * res - x
                d = np.sqrt(dx * dx + dy * dy)
                if d <= link and d < dist[c]:
                    dist[c] = d
                    size = _heap_push(heap_d, heap_c, size, d, c)
    while size > 0:
        d, c, size = _heap_pop(heap_d, heap_c, size)
        if done[c]:
            continue
        done[c] = True
        j, i = divmod(c, cols)
        for nj in range(max(j - 1, 0), min(j + 2, rows)):
            for ni in range(max(i - 1, 0), min(i + 2, cols)):
                e = nj * cols + ni
                if keep[e] and not done[e]:
                    de = d + _step_length(i0, j0, res, i, j, ni, nj)
                    if de < dist[e]:
                        dist[e] = de
                        size = _heap_push(heap_d, heap_c, size, de, e)
    cells = np.flatnonzero(done)
    return cells, dist[cells]


def beams(scan) -> tuple:
    """What the compiled sight tests read of a :class:`~ddm_mujoco.world.lidar.Scan`: the lidar's
    x, y (m) and yaw (rad), the first beam's angle and the step between beams (rad), whether
    the beams go all the way round, and the readings (-inf where invalid)."""
    ox, oy, oyaw = scan.origin
    ang = scan.angles
    return (
        float(ox), float(oy), float(oyaw), float(ang[0]), float(ang[1] - ang[0]), scan.full_ring,
        scan.seen_ranges,
    )  # fmt: skip


@dataclass(frozen=True)
class Lattice:
    """The cells of the world-aligned lattice over a square around the robot, as an image (rows
    y, columns x); a boolean per cell (flat, row by row) says which are kept."""

    i0: float  # lattice index of the first column
    j0: float  # lattice index of the first row
    rows: int
    cols: int
    resolution: float  # m

    @staticmethod
    def around(x: float, y: float, res: float, reach: float) -> Lattice:
        """The cells of the lattice of spacing ``res`` (m) over the square of half-side
        ``reach`` (m) around (x, y) (m)."""
        i0, i1 = math.floor((x - reach) / res), math.ceil((x + reach) / res)
        j0, j1 = math.floor((y - reach) / res), math.ceil((y + reach) / res)
        return Lattice(float(i0), float(j0), j1 - j0 + 1, i1 - i0 + 1, res)

    def in_sight(self, scan, reach: float) -> np.ndarray:
        """(cells,) bool: the cells whose centre is within ``reach`` (m) of the lidar of ``scan``
        (a :class:`~ddm_mujoco.world.lidar.Scan`) and closer than both beams around its bearing
        (``localgrid.seen_free``'s test, cell by cell)."""
        keep = np.zeros(self.rows * self.cols, dtype=bool)
        _in_sight(
            self.i0, self.j0, self.rows, self.cols, self.resolution, *beams(scan), float(reach),
            keep,
        )  # fmt: skip
        return keep

    def centres(self, cells: np.ndarray | None = None, head=None) -> np.ndarray:
        """(m, 2) m: the centres of the flat cell indices ``cells`` (default: every cell), in
        their order; after the point ``head`` (x, y) (m) where given."""
        if cells is None:
            cells = np.arange(self.rows * self.cols)
        first = 0 if head is None else 1
        out = np.empty((first + len(cells), 2))
        if head is not None:
            out[0] = head
        _centres(self.i0, self.j0, self.cols, self.resolution, cells.astype(np.int64), out[first:])
        return out

    def near(self, obstacles: np.ndarray, radius: float) -> np.ndarray:
        """(cells,) bool: the cells whose centre lies within ``radius`` (m, inclusive) of one of
        ``obstacles`` (N, 2), m."""
        out = np.zeros(self.rows * self.cols, dtype=bool)
        if len(obstacles):
            pts = np.ascontiguousarray(obstacles, dtype=float)
            _mark_near(
                self.i0, self.j0, self.rows, self.cols, self.resolution, pts, float(radius), out
            )
        return out

    def path_lengths(self, keep: np.ndarray, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
        """The robot (x, y) (m) and the centres of the kept cells it reaches through the links
        of :meth:`connected` (as :meth:`connected` gives them), and each one's shortest path
        length from the robot along those links (m; 0 for the robot)."""
        res = self.resolution
        cells, length = _path_lengths(
            keep, self.rows, self.cols, self.i0, self.j0, res, float(x), float(y), LINK * res
        )
        return self.centres(cells, head=(x, y)), np.concatenate([[0.0], length])

    def connected(self, keep: np.ndarray, x: float, y: float) -> np.ndarray:
        """The robot (x, y) (m) and the centres of the kept cells (``keep``: (cells,) bool)
        connected to it through the 8-neighbour links, the robot linked to the kept cells within
        ``LINK`` cells of it: (1 + m, 2) m, row by row after the robot."""
        res = self.resolution
        cells = _flood(
            keep, self.rows, self.cols, self.i0, self.j0, res, float(x), float(y), LINK * res
        )
        return self.centres(cells, head=(x, y))
