"""The planner drawn into a MuJoCo scene in the paper's colours: the route, the robot's trail,
the local grid, the local path and goal, the tracked movers with their predictions and the robot.

The same geoms go into the mp4 (:mod:`~ddm_mujoco.output.render`) and into the live viewer's
user scene (:mod:`~ddm_mujoco.output.viewer`). Drawing needs an ``MjvScene`` only, no GL context.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import mujoco
import numpy as np

# The paper's colours.
CYAN = np.array([0.0, 0.85, 0.95, 1.0], dtype=np.float32)  # local grid
GREEN = np.array([0.1, 0.85, 0.1, 1.0], dtype=np.float32)  # local goal
RED = np.array([0.95, 0.05, 0.05, 1.0], dtype=np.float32)  # local path
ORANGE = np.array([1.0, 0.55, 0.0, 1.0], dtype=np.float32)  # global path
BLUE = np.array([0.1, 0.2, 1.0, 1.0], dtype=np.float32)  # robot trail
YELLOW = np.array([1.0, 0.9, 0.1, 1.0], dtype=np.float32)  # lidar hits
MAGENTA = np.array([0.95, 0.1, 0.75, 1.0], dtype=np.float32)  # tracks: velocity, predictions
# (s ahead, opacity) of drawn predictions
PREDICTION_STEPS = ((0.5, 0.35), (1.0, 0.22), (1.5, 0.12))
TRAIL_POINTS = 300  # the trail is thinned to about this many points
EYE = np.eye(3).ravel()


class Overlay:
    """Adds planner geoms to a scene, never beyond its ``maxgeom``."""

    def __init__(self, scene: mujoco.MjvScene):
        self.scene = scene
        self.dropped = 0

    def _next(self):
        if self.scene.ngeom >= self.scene.maxgeom:
            self.dropped += 1
            return None
        g = self.scene.geoms[self.scene.ngeom]
        self.scene.ngeom += 1
        return g

    def sphere(self, xy, z: float, r: float, rgba) -> None:
        """A sphere of radius ``r`` m at ``xy`` and height ``z``."""
        g = self._next()
        if g is not None:
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_SPHERE,
                np.array([r, r, r]),
                np.array([xy[0], xy[1], z]),
                EYE,
                rgba,
            )

    def dot(self, xy, z: float, r: float, rgba) -> None:
        """A flat square (12 triangles: a sphere costs ~70x more in software GL)."""
        g = self._next()
        if g is not None:
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_BOX,
                np.array([r, r, 0.01]),
                np.array([xy[0], xy[1], z]),
                EYE,
                rgba,
            )

    def disc(self, xy, z: float, r: float, rgba) -> None:
        """A flat translucent cylinder (a predicted obstacle position)."""
        g = self._next()
        if g is not None:
            mujoco.mjv_initGeom(
                g,
                mujoco.mjtGeom.mjGEOM_CYLINDER,
                np.array([r, r, 0.01]),
                np.array([xy[0], xy[1], z]),
                EYE,
                np.asarray(rgba, dtype=np.float32),
            )

    def polyline(self, pts, z: float, width_px: float, rgba) -> None:
        """Line segments (GL lines, ``width_px`` pixels wide)."""
        pts = simplify(np.asarray(pts, dtype=float))
        for a, b in itertools.pairwise(pts):
            g = self._next()
            if g is None:
                return
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), EYE, rgba)
            mujoco.mjv_connector(
                g,
                mujoco.mjtGeom.mjGEOM_LINE,
                width_px,
                np.array([a[0], a[1], z]),
                np.array([b[0], b[1], z]),
            )


def simplify(pts: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Drop repeated points and interior points on a straight run (A* paths are mostly that)."""
    if len(pts) < 3:
        return pts
    keep = np.ones(len(pts), dtype=bool)
    d1 = pts[1:-1] - pts[:-2]
    d2 = pts[2:] - pts[1:-1]
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    same_dir = np.sum(d1 * d2, axis=1) > 0
    keep[1:-1] = ~((np.abs(cross) <= tol) & same_dir)
    step = np.hypot(*np.diff(pts, axis=0).T)
    keep[1:] &= step > tol
    keep[-1] = True
    return pts[keep]


@dataclass(frozen=True)
class OverlayStyle:
    """Sizes of the drawn planner (a top-down video scales them with the camera's height)."""

    z: float = 1.6  # m, height of the overlays (1.6: above the obstacles' 1.5 m, for a top view)
    line_px: float = 2.0  # px, width of the route, trail and path lines
    dot: float = 0.08  # m, half-size of a grid point's square
    # scale of the local goal (radius 0.35 m x marker) and the robot's dot (0.3 m x)
    marker: float = 0.5

    def __post_init__(self):
        for k in ("line_px", "dot", "marker"):
            if not getattr(self, k) > 0:
                raise ValueError(f"overlay {k} must be > 0, got {getattr(self, k)!r}")


def thin_trail(trail, pose) -> np.ndarray:
    """The trail's points, thinned to about ``TRAIL_POINTS``, ending at the robot."""
    return np.asarray([*trail[:: max(1, len(trail) // TRAIL_POINTS)], pose[:2]], dtype=float)


def draw_planner(
    ov: Overlay,
    style: OverlayStyle,
    pose,
    *,
    route=None,
    trail=(),
    plan=None,
    tracks=(),
    robot: bool = True,
) -> None:
    """Draw the route (orange), the trail (blue), the plan's grid points (cyan squares, the
    robot's own point left out), local path (red) and local goal (green), every moving track's
    predicted discs ``PREDICTION_STEPS`` ahead (fading magenta) with its velocity (1 s of
    motion), and with ``robot`` the robot as a blue sphere at ``pose``."""
    z, px = style.z, style.line_px
    if route is not None:
        ov.polyline(route, z, px, ORANGE)
    ov.polyline(thin_trail(trail, pose), z + 0.01, px, BLUE)
    if plan is not None:
        for p in plan.grid[1:]:
            ov.dot(p, z + 0.02, style.dot, CYAN)
        if len(plan.path) > 1:
            ov.polyline(plan.path, z + 0.03, 1.5 * px, RED)
        if plan.goal is not None:
            ov.sphere(plan.goal, z + 0.05, 0.35 * style.marker, GREEN)
    for tr in tracks:  # moving tracks: predicted discs (fading) and a velocity arrow
        if not tr.moving:
            continue
        for tau, alpha in PREDICTION_STEPS:
            ov.disc(tr.predict(tau, turn=True)[0], z - 0.05, tr.radius, (*MAGENTA[:3], alpha))
        ov.polyline(np.array([tr.position, tr.position + tr.velocity]), z + 0.04, 1.5 * px, MAGENTA)
    if robot:  # the robot, as the paper's blue dot
        ov.sphere(pose[:2], z + 0.06, 0.3 * style.marker, BLUE)
