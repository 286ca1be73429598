"""People who react: obstacles that walk to their goals and avoid each other, the walls and (when
the robot is ``visible``) the robot.

Two models, chosen per obstacle by its ``motion``:

* ``orca``: Optimal Reciprocal Collision Avoidance (van den Berg et al., ISRR 2011) through the
  RVO2 library (the ``pyrvo`` bindings), as CrowdNav moves its humans. Walls and static obstacles
  are RVO2 polygons.
* ``social_force``: the Helbing-Molnar social force model (Phys. Rev. E 51, 1995): a relaxation
  towards the preferred velocity, exponential repulsion from other people (weighted by what lies
  ahead) and from walls and static obstacles; numpy, vectorised over the crowd.

People decide a new velocity every ``period`` s (from the positions and velocities then) and walk
straight at it until the next decision, as mocap bodies inside the physics step. A person whose
next stretch would bring it within its radius of a wall slides along the wall instead (mocap bodies
pass through static geoms; nothing else would stop them). Decisions are deterministic: the same
scenario gives the same crowd step for step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddm_mujoco.world.maps import clearance_to_walls

PEOPLE = ("orca", "social_force")
PERSON_RADIUS = 0.3  # m, a person's default radius (CrowdNav's)
SOCIAL_FORCE_TOP = 1.3  # a social-force person walks at most this many times its v_pref (Helbing)
ORCA_RADIUS_PAD = 0.01  # m added to every radius in RVO2 (as CrowdNav does)
DISC_SIDES = 12  # a static disc is this polygon in RVO2 (circumscribed)
SLOW_NEAR_GOAL = 1.0  # m: within this of its last goal a person slows down (CrowdNav's ORCA policy)


def rvo_simulator(c, radius: float, max_speed: float):
    """A fresh RVO2 simulation (``pyrvo``) stepping ``c.period`` s, with ``c``'s ORCA settings
    (``neighbor_dist``, ``max_neighbors``, ``time_horizon``, ``time_horizon_obst``) and ``radius``
    m, ``max_speed`` m/s as its agents' defaults."""
    import pyrvo  # imported where it is used

    return pyrvo.RVOSimulator(
        c.period,
        c.neighbor_dist,
        int(c.max_neighbors),
        c.time_horizon,
        c.time_horizon_obst,
        radius,
        max_speed,
    )


def add_rvo_agent(sim, c, position, radius: float, max_speed: float, velocity) -> int:
    """Add an agent at ``position`` (m) moving at ``velocity`` (m/s) to ``sim`` with ``c``'s ORCA
    settings, ``radius`` m and ``max_speed`` m/s; its id."""
    return sim.add_agent(
        tuple(map(float, position)),
        c.neighbor_dist,
        int(c.max_neighbors),
        c.time_horizon,
        c.time_horizon_obst,
        float(radius),
        float(max_speed),
        tuple(map(float, velocity)),
    )


@dataclass(frozen=True)
class CrowdConfig:
    """How people react (the scenario's ``[crowd]`` table)."""

    # people see the robot and avoid it (CrowdNav's visible robot); false: they walk as if it were
    # not there (CrowdNav's default, invisible robot)
    visible: bool = False
    period: float = 0.1  # s between a person's decisions
    neighbor_dist: float = 10.0  # m, orca: how far a person looks for others (CrowdNav's)
    max_neighbors: int = 10  # orca: how many others a person avoids at once (CrowdNav's)
    time_horizon: float = 5.0  # s, orca: how far ahead a person avoids others (CrowdNav's)
    time_horizon_obst: float = 5.0  # s, orca: how far ahead a person avoids walls (CrowdNav's)
    # s, social_force: tau, how fast a person takes its preferred velocity
    relaxation_time: float = 0.5
    # m/s^2, social_force: repulsion between two people at contact, decaying with the gap between
    # them (Helbing-Molnar's potential 2.1 m^2/s^2 over its range 0.3 m)
    people_strength: float = 7.0
    people_range: float = 0.3  # m, social_force: the decay length of that repulsion
    # m/s^2, social_force: repulsion of a wall or static obstacle at contact (it lets a person
    # through a 0.9 m doorway)
    wall_strength: float = 5.0
    wall_range: float = 0.1  # m, social_force: the decay length of a wall's repulsion
    # social_force: weight of someone behind (0) against ahead (1): people react to what they see
    anisotropy: float = 0.35

    def __post_init__(self):
        for k in (
            "period",
            "neighbor_dist",
            "time_horizon",
            "time_horizon_obst",
            "relaxation_time",
            "people_range",
            "wall_range",
        ):
            if not getattr(self, k) > 0:
                raise ValueError(f"crowd.{k} must be > 0, got {getattr(self, k)!r}")
        for k in ("people_strength", "wall_strength"):
            if not getattr(self, k) >= 0:
                raise ValueError(f"crowd.{k} must be >= 0, got {getattr(self, k)!r}")
        if not 0.0 <= self.anisotropy <= 1.0:
            raise ValueError(f"crowd.anisotropy must be in [0, 1], got {self.anisotropy!r}")
        if (
            isinstance(self.max_neighbors, bool)
            or int(self.max_neighbors) != self.max_neighbors
            or self.max_neighbors < 1
        ):
            raise ValueError(
                f"crowd.max_neighbors must be an integer >= 1, got {self.max_neighbors!r}"
            )


@dataclass(frozen=True)
class RobotState:
    """What a visible robot shows the people: where it is and how it moves."""

    position: np.ndarray  # (2,) m
    velocity: np.ndarray  # (2,) m/s, world frame
    radius: float  # m


def box_normals(
    xy: np.ndarray, boxes: np.ndarray, discs: np.ndarray, bounds: tuple[float, float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """For points ``xy`` (k, 2): the distance (k, W) to each wall box (centre, half sizes), static
    disc (x, y, r) and edge of ``bounds``, and the unit vectors (k, W, 2) pointing from each of them
    to the point."""
    k = len(xy)
    d_parts, n_parts = [], []
    if len(boxes):
        lo, hi = boxes[:, :2] - boxes[:, 2:], boxes[:, :2] + boxes[:, 2:]
        q = np.clip(xy[:, None, :], lo[None], hi[None])  # nearest point of each box
        v = xy[:, None, :] - q
        d = np.hypot(v[..., 0], v[..., 1])
        d_parts.append(d)
        n_parts.append(v / np.maximum(d, 1e-9)[..., None])
    if len(discs):
        v = xy[:, None, :] - discs[None, :, :2]
        c = np.hypot(v[..., 0], v[..., 1])
        d_parts.append(np.maximum(c - discs[None, :, 2], 0.0))
        n_parts.append(v / np.maximum(c, 1e-9)[..., None])
    x0, y0, x1, y1 = bounds
    d_parts.append(np.column_stack([xy[:, 0] - x0, x1 - xy[:, 0], xy[:, 1] - y0, y1 - xy[:, 1]]))
    n_parts.append(
        np.broadcast_to(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), (k, 4, 2))
    )
    return np.concatenate(d_parts, axis=1), np.concatenate(n_parts, axis=1)


class Crowd:
    """The people of a scenario (obstacle specs whose motion is one of ``PEOPLE``): their goals and
    the velocity each decides at every decision."""

    def __init__(
        self,
        specs,
        config: CrowdConfig,
        wall_boxes: np.ndarray,
        bounds: tuple[float, float, float, float],
        static_discs: np.ndarray,
    ):
        self.specs = list(specs)
        self.config = config
        self.wall_boxes = np.asarray(wall_boxes, dtype=float).reshape(-1, 4)
        self.bounds = bounds
        self.static_discs = np.asarray(static_discs, dtype=float).reshape(-1, 3)
        k = len(self.specs)
        self.radius = np.array([s.radius for s in self.specs], dtype=float)
        self.v_pref = np.array([s.v_pref for s in self.specs], dtype=float)
        self.top = np.where(
            [s.motion == "social_force" for s in self.specs],
            SOCIAL_FORCE_TOP * self.v_pref,
            self.v_pref,
        )
        self._orca = np.array([s.motion == "orca" for s in self.specs], dtype=bool)
        # Each person's goals in order (with ``loop``, its start closes the loop).
        self._goals = [
            np.array([*s.goal_list, *([s.position] if s.loop else [])], dtype=float)
            for s in self.specs
        ]
        self._leg = np.zeros(k, dtype=int)
        self._agent: dict[int, int] = {}  # person index -> RVO2 agent id (orca people)
        self._robot_agent: int | None = None  # the visible robot's RVO2 agent
        self._rvo = self._build_rvo() if self._orca.any() else None

    def _build_rvo(self):
        c = self.config
        sim = rvo_simulator(c, PERSON_RADIUS + ORCA_RADIUS_PAD, 1.0)
        for bx, by, hx, hy in self.wall_boxes:  # counter-clockwise
            sim.add_obstacle(
                [(bx - hx, by - hy), (bx + hx, by - hy), (bx + hx, by + hy), (bx - hx, by + hy)]
            )
        ang = np.arange(DISC_SIDES) * 2 * np.pi / DISC_SIDES
        for x, y, r in self.static_discs:
            rr = r / np.cos(np.pi / DISC_SIDES)
            sim.add_obstacle([(float(x + rr * np.cos(a)), float(y + rr * np.sin(a))) for a in ang])
        sim.process_obstacles()
        for i in np.flatnonzero(self._orca):
            s = self.specs[i]
            self._agent[int(i)] = add_rvo_agent(
                sim, c, s.position, float(s.radius) + ORCA_RADIUS_PAD, s.v_pref, (0.0, 0.0)
            )
        # the robot as one more agent (its own velocity; RVO2's answer for it is unused)
        if c.visible:
            self._robot_agent = add_rvo_agent(sim, c, (1e6, 1e6), PERSON_RADIUS, 10.0, (0.0, 0.0))
        return sim

    def preferred(self, pos: np.ndarray) -> np.ndarray:
        """(k, 2) preferred velocities toward the goals (moving on to the next goal of whoever has
        reached one): v_pref toward it, slowing within SLOW_NEAR_GOAL of a last goal."""
        out = np.zeros((len(self.specs), 2))
        for i, g in enumerate(self._goals):  # every person has a goal (ObstacleSpec checks)
            while True:
                d = g[min(self._leg[i], len(g) - 1)] - pos[i]
                dist = float(np.hypot(*d))
                last = self._leg[i] >= len(g) - 1 and not self.specs[i].loop
                if dist < self.radius[i] and not last:
                    self._leg[i] = (
                        (self._leg[i] + 1) % len(g) if self.specs[i].loop else self._leg[i] + 1
                    )
                    continue
                break
            if dist > 1e-9:
                scale = min(1.0, dist / SLOW_NEAR_GOAL) if last else 1.0
                out[i] = d / dist * self.v_pref[i] * scale
        return out

    def decide(self, pos: np.ndarray, vel: np.ndarray, robot: RobotState | None) -> np.ndarray:
        """(k, 2): the velocity each person walks at until the next decision, from the people's
        positions ``pos`` and velocities ``vel`` now; ``robot`` is seen only when ``visible``."""
        robot = robot if self.config.visible else None
        pref = self.preferred(pos)
        new = np.array(vel, dtype=float, copy=True)
        if self._orca.any():
            new[self._orca] = self._orca_step(pos, vel, pref, robot)[self._orca]
        sf = ~self._orca
        if sf.any():
            new[sf] = self._social_force(pos, vel, pref, robot)[sf]
        return self._slide_along_walls(pos, new)

    def _orca_step(self, pos, vel, pref, robot: RobotState | None) -> np.ndarray:
        sim = self._rvo
        out = np.zeros_like(pos)
        for i, a in self._agent.items():
            sim.set_agent_position(a, (float(pos[i, 0]), float(pos[i, 1])))
            sim.set_agent_velocity(a, (float(vel[i, 0]), float(vel[i, 1])))
            sim.set_agent_pref_velocity(a, (float(pref[i, 0]), float(pref[i, 1])))
        if self._robot_agent is not None:
            far = robot is None
            p = (1e6, 1e6) if far else (float(robot.position[0]), float(robot.position[1]))
            v = (0.0, 0.0) if far else (float(robot.velocity[0]), float(robot.velocity[1]))
            sim.set_agent_position(self._robot_agent, p)
            sim.set_agent_velocity(self._robot_agent, v)
            sim.set_agent_pref_velocity(self._robot_agent, v)
            if not far:
                sim.set_agent_radius(self._robot_agent, float(robot.radius))
        sim.do_step()
        for i, a in self._agent.items():
            out[i] = sim.get_agent_velocity(a).to_tuple()
        return out

    def _social_force(self, pos, vel, pref, robot: RobotState | None) -> np.ndarray:
        c = self.config
        f = (pref - vel) / c.relaxation_time
        others, o_radius = pos, self.radius
        if robot is not None:
            others = np.vstack([pos, robot.position[None, :]])
            o_radius = np.concatenate([self.radius, [robot.radius]])
        rel = pos[:, None, :] - others[None, :, :]  # (k, m, 2) from each other to each person
        d = np.hypot(rel[..., 0], rel[..., 1])
        n = rel / np.maximum(d, 1e-9)[..., None]
        push = c.people_strength * np.exp(
            (self.radius[:, None] + o_radius[None, :] - d) / c.people_range
        )
        k = len(pos)
        push[np.arange(k), np.arange(k)] = 0.0  # nobody pushes itself
        # Anisotropy: someone ahead (in the walking direction) counts fully, someone behind less.
        e = pref / np.maximum(np.hypot(pref[:, 0], pref[:, 1]), 1e-9)[:, None]
        cos_phi = -np.einsum("ij,imj->im", e, n)
        w = c.anisotropy + (1.0 - c.anisotropy) * (1.0 + cos_phi) / 2.0
        f += ((push * w)[..., None] * n).sum(axis=1)
        dw, nw = box_normals(pos, self.wall_boxes, self.static_discs, self.bounds)
        wall = c.wall_strength * np.exp((self.radius[:, None] - dw) / c.wall_range)
        f += (wall[..., None] * nw).sum(axis=1)
        new = vel + f * c.period
        cap = np.minimum(1.0, self.top / np.maximum(np.hypot(new[:, 0], new[:, 1]), 1e-9))
        return new * cap[:, None]

    def _clearance(self, xy: np.ndarray) -> np.ndarray:
        return clearance_to_walls(xy, self.wall_boxes, self.bounds, self.static_discs)

    def _slide_along_walls(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """``vel`` less, for a person whose next stretch would end within its radius of a wall,
        box or static disc, the component into it (and zero if even that is not enough, unless it
        gains room: a person already too close may walk away)."""
        dt = self.config.period
        bad = np.flatnonzero(self._clearance(pos + vel * dt) < self.radius)
        if not bad.size:
            return vel
        vel = vel.copy()
        dw, nw = box_normals(pos[bad], self.wall_boxes, self.static_discs, self.bounds)
        now = self._clearance(pos[bad])
        for j, i in enumerate(bad):
            v = vel[i]
            for w in np.flatnonzero(dw[j] < self.radius[i] + np.hypot(*v) * dt):
                into = float(v @ nw[j, w])
                if into < 0:
                    v = v - into * nw[j, w]
            c = float(self._clearance((pos[i] + v * dt)[None])[0])
            vel[i] = v if c >= min(self.radius[i], now[j]) else 0.0
        return vel
