"""The planner interface: scan + pose + route in, velocity command out."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property

import numpy as np

from ddm_mujoco.nav.kinematics import K_TURN, MAX_OMEGA, move_law
from ddm_mujoco.nav.localgrid import RouteTrack, scan_points
from ddm_mujoco.nav.prediction import static_hits
from ddm_mujoco.world.lidar import Scan


class PlannerCrashed(RuntimeError):
    """A planner's ``plan()`` raised: the message names the planner, the time and the error (the
    episode ends there as an error; a sweep records it as the case's error row and goes on)."""


@dataclass(frozen=True)
class Observation:
    """What a planner sees each cycle: the scan, the pose, the route, tracks and mapped
    obstacles."""

    scan: Scan
    pose: tuple[float, float, float]  # x m, y m, yaw rad
    route: RouteTrack
    s_robot: float  # m, progress along the route
    destination: tuple[float, float]  # m
    time: float  # s
    velocity: tuple[float, float] = (0.0, 0.0)  # measured forward speed m/s, yaw rate rad/s
    # Obstacles remembered by the ``mapping`` route mode's occupancy grid near the robot (world
    # x, y of occupied cell centres, m), beyond what this scan shows; None without a map.
    memory: np.ndarray | None = None
    # Obstacles tracked from the scans (``tracking.Track``: position, velocity, radius,
    # covariance); the planners use the moving ones to predict where they will be.
    tracks: tuple = ()
    # In ``mapping`` mode: every mapped obstacle cell within twice the lidar range (world x, y, m),
    # seen now or earlier; the local goal is never chosen across them (nor across this scan's
    # hits). None without a map.
    mapped: np.ndarray | None = None
    # Without ``mapping``: points along the prior map's walls within twice the lidar range (every
    # 0.1 m); the local goal is never chosen across them. None without a prior map.
    walls: np.ndarray | None = None

    @cached_property
    def movers(self) -> tuple:
        """The tracks that move (computed once)."""
        return tuple(t for t in self.tracks if t.moving)

    @cached_property
    def sight_walls(self) -> np.ndarray | None:
        """The points a local goal's way to its route point must not pass (computed once): the
        mapped cells with this scan's hits in mapping mode, else the prior map's walls."""
        if self.mapped is not None and len(self.mapped):
            return np.vstack([self.mapped, self.blockers])
        return self.walls

    @cached_property
    def route_offset(self) -> float:
        """m: the robot's distance from its route within 1 m of its progress (computed once)."""
        d, _ = self.route.project(
            np.array(self.pose[:2], dtype=float), s_min=self.s_robot - 1.0, s_max=self.s_robot + 1.0
        )
        return float(d[0])

    @cached_property
    def standing(self) -> np.ndarray:
        """(M, 2): the blockers less the moving tracks' own hits (computed once; the planners keep
        the movers out by their predictions)."""
        return static_hits(self.blockers, self.movers)

    @cached_property
    def blockers(self) -> np.ndarray:
        """(M, 2): this scan's hits and the mapped obstacles it does not show (computed once)."""
        hits = scan_points(self.scan)
        if self.memory is not None and len(self.memory):
            hits = np.vstack([hits, self.memory])
        return hits


class PlanMode(Enum):
    """What a plan does: the one thing the loop and the planners decide by (``Plan.note`` is
    for display only)."""

    FOLLOWING = "following the path"
    YIELDING = "yielding"  # slowed down along its path for a mover
    SIDESTEPPING = "sidestepping"  # off its path to pass behind a mover
    EVADING = "evading"  # away from a mover's predicted way
    ESCAPING = "escaping"  # no path: away from the nearest hits
    STOPPED = "stopped"  # no path: stop and turn toward the route
    GUARDED = "guarded"  # the footprint guard changed the command
    BACKING_UP = "backing up"  # out of a spot it cannot pass
    RECOVERING = "recovering"  # a recovery behaviour (dwa's rotate)


@dataclass(frozen=True)
class Plan:
    """What a planner decided, with what it looked at (for metrics, plots and video overlays)."""

    heading: float | None  # rad, world frame; None: no direction (rotate/stop)
    speed: float  # m/s
    grid: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # local grid points
    goal: tuple[float, float] | None = None  # local goal, m
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # local path, m
    failed: bool = False  # the planner could not plan this cycle (counted in the metrics)
    note: str = ""  # for display: why, in words
    command: tuple[float, float] | None = None  # (v m/s, omega rad/s) to use as is (DWA)
    # (x m, y m, radius m): a spot the robot found it cannot pass (it has to back out); in
    # ``mapping`` mode the route keeps out of it from then on.
    keepout: tuple[float, float, float] | None = None
    mode: PlanMode = PlanMode.FOLLOWING


def heading_to_unicycle(
    heading: float | None,
    yaw: float,
    speed: float,
    *,
    k_turn: float = K_TURN,
    max_omega: float = MAX_OMEGA,
    fallback_heading: float | None = None,
):
    """Move (III.C, :func:`~ddm_mujoco.nav.kinematics.move_law`): turn toward the heading while
    driving at ``speed`` scaled by how well the robot is aligned (cos^2 of the error, never
    backwards). With no heading, rotate in place toward ``fallback_heading`` (or stop)."""
    target = heading if heading is not None else fallback_heading
    if target is None:
        return 0.0, 0.0
    err = float(np.arctan2(np.sin(target - yaw), np.cos(target - yaw)))
    v, omega = move_law(err, speed, k_turn, max_omega)
    return (float(v) if heading is not None else 0.0), float(omega)


def route_heading(obs: Observation, ahead: float = 2.0) -> float:
    """Direction (rad, world) from the robot to the route point ``ahead`` m past its progress:
    where the robot turns when a planner gives no heading."""
    r = obs.route
    k = min(int(np.searchsorted(r.s, obs.s_robot + ahead)), len(r.points) - 1)
    p = r.points[k]
    return float(np.arctan2(p[1] - obs.pose[1], p[0] - obs.pose[0]))
