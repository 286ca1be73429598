"""Contact monitor: robot-vs-(wall | static obstacle | moving obstacle) collisions, every physics
step, from MuJoCo's own contacts; plus the minimum geometric clearance over the run.

Floor contacts (wheels, casters) are not collisions. A collision event starts when a robot geom
first touches an obstacle geom and ends when no robot geom has touched it for ``REARM_TIME``: a
robot grazing a wall makes and breaks contact every few milliseconds, which is one collision.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from ddm_mujoco.world.build import WorldInfo
from ddm_mujoco.world.maps import clearance_to_boxes

REARM_TIME = 0.1  # s without contact before the same obstacle can start a new collision event


@dataclass
class Collision:
    """One collision event: when it began and ended, with what, how deep and how hard."""

    onset: float  # s
    obstacle: str  # "wall", "static:<name>", "mover:<name>"
    geom: str  # the obstacle geom's name
    end: float | None = None  # s; None while in contact
    max_penetration: float = 0.0  # m
    peak_force: float = 0.0  # N, normal force (mj_contactForce)

    def to_dict(self) -> dict:
        """The event as a dict (metrics.json)."""
        return asdict(self)


class ContactMonitor:
    """Collision events between the robot and anything else, from MuJoCo's contacts."""

    def __init__(self, model: mujoco.MjModel, info: WorldInfo):
        self.model = model
        self.info = info
        self.is_robot = np.zeros(model.ngeom, dtype=bool)
        self.is_robot[info.robot_geoms] = True
        self.obstacle_of = np.full(model.ngeom, -1, dtype=int)  # geom -> event key (the geom)
        for g in info.geom_label:
            self.obstacle_of[g] = g
        self._robot_list = self.is_robot.tolist()  # the same as lists, for update's few contacts
        self._obstacle_list = self.obstacle_of.tolist()
        self.events: list[Collision] = []
        self._active: dict[int, Collision] = {}
        self._last_touch: dict[int, float] = {}
        self._force = np.zeros(6)
        self._mover_radii = np.array([o.radius for o in info.moving], dtype=float)
        self.min_clearance = np.inf
        self.min_clearance_time = 0.0

    def update(self, data: mujoco.MjData) -> None:
        """Record this step's contacts (call after every mj_step). A handful of contacts at a
        time: plain Python lists beat numpy's per-call cost here."""
        ncon = data.ncon
        touching: set[int] = set()
        if ncon:
            robot, obstacle = self._robot_list, self._obstacle_list
            dist = None
            for c, (g0, g1) in enumerate(data.contact.geom[:ncon].tolist()):
                o0, o1 = obstacle[g0], obstacle[g1]
                if o1 >= 0 and robot[g0]:
                    key = o1
                elif o0 >= 0 and robot[g1]:
                    key = o0
                else:
                    continue
                if dist is None:
                    dist = data.contact.dist
                now = float(data.time)
                touching.add(key)
                self._last_touch[key] = now
                ev = self._active.get(key)
                if ev is None:
                    name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, key) or str(key)
                    ev = Collision(onset=now, obstacle=self.info.geom_label[key], geom=name)
                    self._active[key] = ev
                    self.events.append(ev)
                mujoco.mj_contactForce(self.model, data, c, self._force)
                ev.max_penetration = max(ev.max_penetration, float(-dist[c]))
                ev.peak_force = max(ev.peak_force, float(abs(self._force[0])))
        if self._active:
            for key in list(self._active):
                if key not in touching and data.time - self._last_touch[key] >= REARM_TIME:
                    self._active.pop(key).end = self._last_touch[key]

    def clearance(self, robot_xy, mover_xy) -> float:
        """Footprint-to-surface distance (m) to walls, static and moving obstacles (movers at
        ``mover_xy``, (k, 2), possibly none)."""
        movers = np.asarray(mover_xy, dtype=float).reshape(1, -1, 2)
        return float(self.clearances(np.asarray(robot_xy, dtype=float).reshape(1, 2), movers)[0])

    def clearances(self, robot_xy: np.ndarray, mover_xy: np.ndarray | None) -> np.ndarray:
        """Footprint-to-surface distances (m) from robot positions (n, 2) to walls, static
        obstacles and movers at (n, k, 2) (None: no movers), all at once."""
        xy = np.asarray(robot_xy, dtype=float).reshape(-1, 2)
        d = self.static_clearances(xy)
        return d if mover_xy is None else np.minimum(d, self.mover_clearances(xy, mover_xy))

    def static_clearances(self, robot_xy: np.ndarray) -> np.ndarray:
        """Footprint-to-surface distances (m) from robot positions (n, 2) to walls and static
        obstacles."""
        info = self.info
        xy = np.asarray(robot_xy, dtype=float).reshape(-1, 2)
        d = (
            clearance_to_boxes(xy, info.wall_boxes)
            if info.wall_boxes.size
            else np.full(len(xy), np.inf)
        )
        if info.static_discs.size:
            s = info.static_discs
            dd = (
                np.hypot(s[None, :, 0] - xy[:, None, 0], s[None, :, 1] - xy[:, None, 1])
                - s[None, :, 2]
            )
            d = np.minimum(d, dd.min(axis=1))
        return d - info.robot_radius

    def mover_clearances(self, robot_xy: np.ndarray, mover_xy: np.ndarray) -> np.ndarray:
        """Footprint-to-surface distances (m) from robot positions (n, 2) to the nearest of the
        movers at (n, k, 2) (inf without any)."""
        if not mover_xy.shape[1]:
            return np.full(len(robot_xy), np.inf)
        x, y = robot_xy[:, 0:1], robot_xy[:, 1:2]
        d = np.hypot(mover_xy[:, :, 0] - x, mover_xy[:, :, 1] - y) - self._mover_radii[None, :]
        return d.min(axis=1) - self.info.robot_radius

    @property
    def active(self) -> bool:
        """Whether a collision event is still open (a contact within ``REARM_TIME``)."""
        return bool(self._active)

    @property
    def count(self) -> int:
        """The number of collision events so far."""
        return len(self.events)
