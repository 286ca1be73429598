"""The local grid's scale, fitted every cycle to what the robot sees.

One configuration of ``ddm`` has to serve an open hall, an office with 0.9 m doorways and a BARN
field of posts 0.6 m apart. No single lattice does: the paper's 1 m lattice within 10 m keeps no
point in a doorway, and a 0.15 m lattice within 10 m has 14,000 points. So the planner holds a
ladder of lattices (:func:`ladder`): the configured one (coarsest), then halved down to a floor
set by the robot's footprint (``finest``, default 0.6 x the planning radius), each with the
configuration scaled to its cell size (Path Finder radius and margins in proportion, reach in
proportion but never below ``min_perception`` nor beyond the lidar's range). Every cycle the grid
is built on the coarsest level first, and a finer level is built and taken only while the grid in
hand does not lead far enough and the finer one leads at least one coarse cell farther along the
route (:func:`choose`): in open space the coarse grid leads half its reach or more and nothing
else is built (the cost of a cycle is the paper's); where a passage closes the coarse grid (a
doorway, posts, a gap between people) the fine grid opens it.

A finer level is also taken when the coarse grid's path does not keep the robot clear (a step
between two free lattice points can pass a post or a corner between them: :func:`path_clear`,
used by the planner). On a finer level the robot drives at ``speed_share`` of V (the square root
of its reach over the coarsest's): it sees less far there. Coarsening goes one level a cycle.

Intermediate levels add passage points of a lattice ``2^refine`` finer along narrow passages
(:func:`ddm_mujoco.nav.localgrid.passage_points`); where they add any the lattice is mixed and the
density-normalised kernel (``alpha``) keeps the diffusion distance honest there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

FINEST_PER_RADIUS = 0.6  # the finest lattice's cell is this share of the robot's planning radius
LEAD_SHARE = 0.5  # a grid whose goal leads this share of its reach along the route is enough


@dataclass(frozen=True)
class GridLevel:
    """One lattice of the ladder and the settings scaled to it."""

    resolution: float  # m, lattice spacing
    perception: float  # m, how far the grid reaches
    neighbour_radius: float  # m, Path Finder neighbour circle
    margin: float  # m kept free beyond the robot radius around every hit
    min_margin: float  # m, the margin tried when ``margin`` closes the way (0: none)
    moving_margin: float  # m, extra room around hits of moving obstacles
    refine: int  # passage points of a 2^refine finer lattice (0: none)
    # of V the robot drives at on this lattice: sqrt(its reach / the coarsest's), slower where it
    # sees less far (people step out of doorways into a 3 m grid sooner than into a 10 m one)
    speed_share: float = 1.0

    def __post_init__(self):
        for k in ("resolution", "perception", "neighbour_radius"):
            if not getattr(self, k) > 0:
                raise ValueError(f"GridLevel.{k} must be > 0, got {getattr(self, k)!r}")
        for k in ("margin", "min_margin", "moving_margin"):
            if getattr(self, k) < 0:
                raise ValueError(f"GridLevel.{k} must be >= 0, got {getattr(self, k)!r}")
        if not 0 < self.speed_share <= 1:
            raise ValueError(f"GridLevel.speed_share must be in (0, 1], got {self.speed_share!r}")


def ladder(
    *,
    resolution: float,
    perception: float,
    neighbour_radius: float,
    margin: float,
    min_margin: float,
    moving_margin: float,
    refine: int,
    finest: float,
    min_perception: float,
    max_range: float,
) -> tuple[GridLevel, ...]:
    """The levels from coarse (the configured ``resolution``) to fine: halved while at least
    ``finest``, and ``finest`` itself last when halving would skip it by more than a quarter.
    Everything in metres; ``max_range``: the lidar's range (no level reaches beyond it)."""
    cells = [resolution]
    while cells[-1] / 2 >= finest * (1 - 1e-9):
        cells.append(cells[-1] / 2)
    if cells[-1] > 1.25 * finest:
        cells.append(finest)
    last = len(cells) - 1
    reach = [
        min(perception, max_range, max(perception * c / resolution, min_perception)) for c in cells
    ]
    out = []
    for k, res in enumerate(cells):
        s = res / resolution
        out.append(
            GridLevel(
                resolution=res,
                perception=max(reach[k], neighbour_radius * s),
                neighbour_radius=neighbour_radius * s,
                margin=margin * s,
                min_margin=min_margin * s,
                moving_margin=moving_margin * s,
                refine=refine if 0 < k < last else 0,
                speed_share=float(np.sqrt(reach[k] / reach[0])),
            )
        )
    return tuple(out)


def drive_share(
    share: float,
    clearance: float,
    mover_speeds,
    horizon: float,
    reach: float,
    full_at: float,
) -> float:
    """The share of V to drive at on a level whose ``speed_share`` is ``share``. A finer level is
    slower because it sees less far: the caution is for what it may not show in time, a post or a
    corner near the robot and a mover whose prediction does not hold. So where the nearest
    standing hit is ``clearance`` m from the robot's circle and every moving track
    (``mover_speeds``, m/s) travels at most ``reach`` m in the speed control's ``horizon`` s (its
    prediction holds over it; ``reach`` 0: every prediction counts to the horizon), the share
    rises with the clearance to 1 at ``full_at`` m; otherwise, and with ``full_at`` 0, it is
    ``share``."""
    if full_at <= 0 or share >= 1.0:
        return share
    if reach > 0 and any(v * horizon > reach for v in mover_speeds):
        return share
    return max(share, min(1.0, clearance / full_at))


def lead(grid, origin: float, level: GridLevel) -> float:
    """m the grid's goal leads beyond the robot, in the goal's score (route progress less distance
    from the route): ``origin`` is the robot's own score (inf: the goal is the destination; -inf:
    the grid has no goal, or no point but the robot and a destination out of a step's reach)."""
    if grid.goal == 0:
        return float("-inf")
    if grid.goal_is_destination:
        pts = grid.points
        if len(pts) <= 2 and np.hypot(*(pts[-1] - pts[0])) > level.neighbour_radius:
            return float("-inf")
        return float("inf")
    return float(grid.score) - origin


def choose(levels: tuple[GridLevel, ...], build: Callable, origin: float, remaining: float):
    """(level, grid): ``build(level)`` from the coarsest level on, stopping at the first grid whose
    goal leads ``LEAD_SHARE`` of its reach (or the ``remaining`` way, m) beyond ``origin``, the
    robot's own score (its route progress less its distance from the route: a robot off its route
    gains as much by coming back to it as by going along it). Of the
    grids built, the one that leads farthest is taken, a finer one where it leads at least as far
    less its own cell: where no lattice leads far the space is confined and the finer lattice
    follows it more closely."""
    level = grid = None
    top = float("-inf")  # the farthest lead of the grids built
    for lv in levels:
        g = build(lv)
        lg = lead(g, origin, lv)
        if grid is None or lg > top - lv.resolution:
            level, grid = lv, g
        top = max(top, lg)
        if lg >= min(LEAD_SHARE * lv.perception, remaining):
            break
    return level, grid


def path_clear(path: np.ndarray, hits: np.ndarray, clearance: float, length: float) -> bool:
    """Whether the path's first ``length`` m (its straight steps) keep ``clearance`` m from every
    hit (all in metres)."""
    if not len(hits) or len(path) < 2:
        return True
    a, b = path[:-1], path[1:]
    step = np.hypot(*(b - a).T)
    start = np.concatenate([[0.0], np.cumsum(step)[:-1]])
    a, b = a[start < length], b[start < length]
    near = hits[np.hypot(*(hits - path[0]).T) < length + clearance]
    if not len(near):
        return True
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    x, y = near[:, :1], near[:, 1:]  # (N, M) arrays per coordinate, as in RouteTrack.project
    ax, ay, abx, aby = a[:, 0], a[:, 1], ab[:, 0], ab[:, 1]
    u = np.clip(((x - ax) * abx + (y - ay) * aby) / L2, 0.0, 1.0)
    d = np.hypot(x - ax - u * abx, y - ay - u * aby)
    return bool(d.min() >= clearance)
