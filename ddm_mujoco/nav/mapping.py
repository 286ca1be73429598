"""The ``mapping`` route mode: a global path replanned every cycle on an occupancy grid that the
robot builds from its own scans (no prior map), as a ROS global planner on a rolling costmap does.

Each scan updates log-odds per cell: a beam hit raises its cell, a beam passing through lowers the
cells it crosses (stopping one cell short of the hit), so obstacles that move away are forgotten.
A beam that meets its surface at a grazing angle runs within one cell of it for
``resolution / sin(incidence)`` before its hit: its free space ends there (at most SHORTFALL_MAX
short), or such beams would clear the cells of a wall seen along it one by one and leave holes
that a line of sight passes through. The incidence comes from the chord between the neighbouring
beams' hits.
Unknown cells count as free (optimistic planning). The route is a Dijkstra path over the
8-connected grid, where each cell costs its size times 1 + a penalty that grows toward obstacles
(within ``inflation`` of the lethal clearance), cells closer than ``lethal`` to an occupied cell
cost ``lethal_cost`` times more (passable, so the robot can always leave a tight spot) and
occupied cells are impassable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ddm_mujoco.nav.localgrid import RouteTrack, scan_points, seen_free
from ddm_mujoco.world.lidar import Scan


@dataclass(frozen=True)
class MappingConfig:
    """The occupancy grid of route mode ``mapping`` and the clearance its route keeps."""

    lethal: float  # m, clearance the route needs (the robot's inscribed radius)
    resolution: float = 0.1  # m, finest cell size (coarser where the area would need more cells)
    max_cells: int = 40_000  # cells at most (one Dijkstra on 40k cells takes about 10 ms)
    inflation: float = 0.5  # m beyond ``lethal`` over which the obstacle penalty decays to 0
    penalty: float = 4.0  # extra cost factor right at the lethal clearance
    lethal_cost: float = 50.0  # cost factor of cells within ``lethal`` of an obstacle
    hit: float = 0.9  # log-odds added to a cell a beam ends in
    miss: float = 0.4  # log-odds removed from a cell a beam passes through
    clamp: float = 4.0  # log-odds are kept within +-clamp (so a cell can change its mind)
    padding: float = 3.0  # m, the grid covers the start-destination box grown by this

    def __post_init__(self):
        for k in ("lethal", "resolution", "hit", "miss", "clamp"):
            if not getattr(self, k) > 0:
                raise ValueError(f"mapping.{k} must be > 0, got {getattr(self, k)!r}")
        if self.max_cells < 100:
            raise ValueError(f"mapping.max_cells must be >= 100, got {self.max_cells!r}")
        for k in ("inflation", "penalty", "padding"):
            if getattr(self, k) < 0:
                raise ValueError(f"mapping.{k} must be >= 0, got {getattr(self, k)!r}")
        if self.lethal_cost < 1:
            raise ValueError(f"mapping.lethal_cost must be >= 1, got {self.lethal_cost!r}")


SURFACE_GAP = 2.0  # m: hits of adjacent beams closer than this lie on one surface
SHORTFALL_MAX = 2.0  # m: a grazing beam's free space ends at most this far short of its hit

# 8-connected moves (row, col, length in cells), one direction of each undirected pair.
_MOVES = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0)))


class MappingRoute:
    """The occupancy grid and the route on it. ``update(scan, pose)`` integrates one scan and
    returns the route from the robot to the destination as a :class:`RouteTrack`."""

    def __init__(self, config: MappingConfig, start_xy, destination_xy, bounds=None):
        """The grid covers the start-destination box grown by ``padding`` and ``bounds``
        (x0, y0, x1, y1; e.g. the walls' extent) when given."""
        c = config
        self.config = c
        a, b = np.asarray(start_xy, dtype=float), np.asarray(destination_xy, dtype=float)
        lo, hi = np.minimum(a, b) - c.padding, np.maximum(a, b) + c.padding
        if bounds is not None:
            lo, hi = np.minimum(lo, bounds[:2]), np.maximum(hi, bounds[2:])
        w, h = hi - lo
        self.resolution = max(c.resolution, math.sqrt(w * h / c.max_cells))
        self.origin = lo  # world x, y of the grid's lower-left corner, m
        # rows y, cols x
        self.shape = (math.ceil(h / self.resolution), math.ceil(w / self.resolution))
        self.logodds = np.zeros(self.shape)
        self.keepout = np.zeros(self.shape, dtype=bool)  # cells the robot found it cannot pass
        self.destination = b
        self.scans = 0
        self._edges = self._grid_edges()

    def _grid_edges(self):
        """The 8-connected graph's edges, once per grid: cells a-b, the two cells beside a diagonal
        (a itself for straight moves) and the length in metres."""
        ny, nx = self.shape
        idx = np.arange(ny * nx).reshape(ny, nx)
        parts = []
        for dr, dc, length in _MOVES:
            r1, c0, c1 = ny - dr, max(0, -dc), nx - max(0, dc)
            a = idx[0:r1, c0:c1].ravel()
            b = idx[dr : r1 + dr, c0 + dc : c1 + dc].ravel()
            side1 = idx[0:r1, c0 + dc : c1 + dc].ravel() if dr and dc else a
            side2 = idx[dr : r1 + dr, c0:c1].ravel() if dr and dc else a
            parts.append((a, b, side1, side2, np.full(a.size, length * self.resolution)))
        return tuple(np.concatenate(col) for col in zip(*parts, strict=True))

    @property
    def occupied(self) -> np.ndarray:
        """(ny, nx) bool: the cells believed occupied (positive log-odds)."""
        return self.logodds > 0

    def cell_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row, column and inside-the-grid flag of world points (N, 2)."""
        q = np.floor((np.atleast_2d(xy) - self.origin) / self.resolution).astype(int)
        inside = (
            (q[:, 0] >= 0) & (q[:, 0] < self.shape[1]) & (q[:, 1] >= 0) & (q[:, 1] < self.shape[0])
        )
        return q[:, 1], q[:, 0], inside

    def cell_centres(self, rows, cols) -> np.ndarray:
        """(k, 2) world centres (m) of the cells at ``rows``, ``cols``."""
        r = self.resolution
        return np.column_stack(
            [
                self.origin[0] + (np.asarray(cols) + 0.5) * r,
                self.origin[1] + (np.asarray(rows) + 0.5) * r,
            ]
        )

    def _counts(self, xy: np.ndarray) -> np.ndarray:
        rows, cols, inside = self.cell_of(xy)
        flat = rows[inside] * self.shape[1] + cols[inside]
        return np.bincount(flat, minlength=self.logodds.size).reshape(self.shape) > 0

    def integrate(self, scan: Scan) -> None:
        """Mark the cells of the scan's hits occupied and the cells its beams cross free."""
        c = self.config
        ox, oy, oyaw = scan.origin
        ok = scan.valid
        hit_cells = self._counts(scan_points(scan))
        # Free space: sample each valid beam up to where it comes within one cell of the surface
        # it ends on (at least one cell short of its hit).
        step = 0.5 * self.resolution
        ts = np.arange(step, scan.max_range, step)
        reach = np.where(scan.hit, scan.ranges - self._shortfall(scan), scan.ranges)[ok]
        ang = oyaw + scan.angles[ok]
        mask = ts[None, :] < reach[:, None]
        xs = ox + np.cos(ang)[:, None] * ts[None, :]
        ys = oy + np.sin(ang)[:, None] * ts[None, :]
        free_cells = self._counts(np.column_stack([xs[mask], ys[mask]])) & ~hit_cells
        L = self.logodds
        L[free_cells] -= c.miss
        L[hit_cells] += c.hit
        np.clip(L, -c.clamp, c.clamp, out=L)
        self.scans += 1

    def _shortfall(self, scan: Scan) -> np.ndarray:
        """Per beam, how far short of its hit its free space ends (m): where it comes within one
        cell of the surface it hits, ``resolution / sin(incidence)``, between one cell and
        SHORTFALL_MAX. The surface's direction at a hit is the chord between the hits of the
        beams on either side (those within SURFACE_GAP of it; one cell where neither is)."""
        x, y, yaw = scan.origin
        a = yaw + scan.angles
        r = np.where(scan.hit, scan.ranges, np.nan)
        p = np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])
        nan = np.full((1, 2), np.nan)
        before = np.roll(p, 1, axis=0) if scan.full_ring else np.vstack([nan, p[:-1]])
        after = np.roll(p, -1, axis=0) if scan.full_ring else np.vstack([p[1:], nan])
        near_b = np.hypot(*(before - p).T) < SURFACE_GAP  # False where either has no hit
        near_a = np.hypot(*(after - p).T) < SURFACE_GAP
        chord = np.where(near_a[:, None], after, p) - np.where(near_b[:, None], before, p)
        length = np.hypot(*chord.T)
        res = self.resolution
        with np.errstate(invalid="ignore", divide="ignore"):
            sin_i = np.abs(np.cos(a) * chord[:, 1] - np.sin(a) * chord[:, 0]) / length
            short = np.where(length > 0, res / sin_i, res)
        return np.clip(np.nan_to_num(short, nan=res, posinf=SHORTFALL_MAX), res, SHORTFALL_MAX)

    def cost(self) -> np.ndarray:
        """Per-cell cost factor (inf for occupied cells)."""
        c = self.config
        occ = self.occupied
        if not occ.any():
            cost = np.ones(self.shape)
        else:
            dist = distance_transform_edt(~occ) * self.resolution
            ramp = np.clip(1.0 - (dist - c.lethal) / max(c.inflation, 1e-9), 0.0, 1.0)
            cost = 1.0 + c.penalty * ramp**2
            cost[dist < c.lethal] = c.lethal_cost
        cost[self.keepout] = c.lethal_cost  # passable only where there is no other way
        cost[occ] = np.inf
        return cost

    def keep_out(self, xy, radius: float) -> None:
        """Cells whose centres lie within ``radius`` m of ``xy``: a spot the robot found it cannot
        pass (``Plan.keepout``). From now on they cost as much as a lethal cell: the route goes
        another way where there is one."""
        rows, cols = np.indices(self.shape)
        centres = self.cell_centres(rows.ravel(), cols.ravel())
        near = np.hypot(centres[:, 0] - xy[0], centres[:, 1] - xy[1]) <= radius
        self.keepout |= near.reshape(self.shape)

    def plan(self, xy) -> np.ndarray:
        """World points from ``xy`` to the destination (the straight line when either end is off
        the grid or the destination cannot be reached)."""
        xy = np.asarray(xy, dtype=float)
        straight = np.array([xy, self.destination])
        rows, cols, inside = self.cell_of(np.array([xy, self.destination]))
        if not inside.all():
            return straight
        cost = self.cost()
        ny, nx = self.shape
        src, dst = rows[0] * nx + cols[0], rows[1] * nx + cols[1]
        cost.flat[src] = min(cost.flat[src], self.config.lethal_cost)  # the robot's own cell
        cost.flat[dst] = min(cost.flat[dst], self.config.lethal_cost)
        cf = cost.ravel()
        a, b, c1, c2, length = self._edges
        w = 0.5 * length * (cf[a] + cf[b])
        w[np.isinf(cf[c1]) | np.isinf(cf[c2])] = np.inf  # no corner cutting past an occupied cell
        keep = np.isfinite(w)
        g = coo_matrix((w[keep], (a[keep], b[keep])), shape=(ny * nx, ny * nx)).tocsr()
        dist, pred = dijkstra(g, directed=False, indices=src, return_predecessors=True)
        if not np.isfinite(dist[dst]):
            return straight
        cells = [dst]
        while cells[-1] != src:
            cells.append(pred[cells[-1]])
        cells = np.array(cells[::-1])
        pts = self.cell_centres(cells // nx, cells % nx)
        pts[0], pts[-1] = xy, self.destination
        return pts

    def update(self, scan: Scan, pose) -> RouteTrack:
        """Integrate ``scan`` and plan the route from ``pose`` to the destination on the map."""
        self.integrate(scan)
        return RouteTrack.of(self.plan(pose[:2]))

    def occupied_points(self, xy, radius: float, scan: Scan | None = None) -> np.ndarray:
        """Centres of occupied cells within ``radius`` of ``xy`` (the map's memory of obstacles).
        With ``scan``: only those the scan does not show (outside its field of view, behind its
        invalid beams or in the shadow of nearer hits); what it shows, its own hits give exactly."""
        rows, cols = np.nonzero(self.occupied)
        pts = self.cell_centres(rows, cols)
        pts = pts[np.hypot(*(pts - np.asarray(xy[:2])).T) <= radius]
        if scan is not None and len(pts):
            dist, free = seen_free(scan, pts)
            pts = pts[~(dist < free + 2 * self.resolution)]
        return pts
