"""``orca``: the robot steered by ORCA (Optimal Reciprocal Collision Avoidance, van den Berg et al.,
ISRR 2011) through the RVO2 library, CrowdNav's ORCA baseline policy.

Every cycle the robot is one agent of a fresh RVO2 simulation: its preferred velocity points at the
route ``pursuit`` m past its progress at V (slowing within 1 m of the destination, as CrowdNav's
policy does); the other agents are the moving tracks (their tracked positions, velocities and
radii: what the scans show, or the true states with ``tracking.oracle``), each preferring to keep
its velocity; every other hit of the scan (and of the map's memory) within reach is an obstacle:
consecutive hits close together a chain of wall segments, a lone one a small square. ORCA's answer
for the robot, a holonomic velocity, becomes a heading and a speed (the Move law turns the robot
toward it while driving at cos^2 of the heading error).

ORCA shares the avoidance between agents: it assumes the others do their half. People who do not
see the robot (CrowdNav's invisible setting) do none, as in CrowdNav. It is a reactive policy with
no map: it follows the route and may stall in front of a wall the route passes close to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddm_mujoco.nav.planners.base import Observation, Plan, PlanMode
from ddm_mujoco.world.crowd import ORCA_RADIUS_PAD, add_rvo_agent, rvo_simulator

SLOW_WITHIN = 1.0  # m: within this of the destination the preferred speed falls with the distance
SEGMENT_GAP = 0.3  # m: two consecutive hits at most this far apart are one wall segment
HIT_HALF = 0.05  # m: half the side of the square obstacle a lone hit becomes
SIMPLIFY_TOL = 0.03  # m: a wall segment passes this close to every hit it stands for


@dataclass(frozen=True)
class OrcaConfig:
    """The ORCA policy's settings (CrowdNav's ORCA policy's values as defaults)."""

    speed: float = 1.0  # m/s, the preferred and top speed V
    period: float = 0.25  # s, control period: RVO2's time step
    pursuit: float = 2.0  # m past the robot's progress on the route: the preferred direction
    neighbor_dist: float = 10.0  # m, how far the robot looks for others
    max_neighbors: int = 10  # how many others it avoids at once
    time_horizon: float = 5.0  # s, how far ahead it avoids others
    time_horizon_obst: float = 5.0  # s, how far ahead it avoids static obstacles
    safety_space: float = 0.0  # m added to the robot's radius (CrowdNav's safety_space)

    def __post_init__(self):
        for k in ("speed", "period", "pursuit", "neighbor_dist", "time_horizon"):
            if not getattr(self, k) > 0:
                raise ValueError(f"planner.{k} must be > 0, got {getattr(self, k)!r}")
        if not self.time_horizon_obst > 0:
            raise ValueError(
                f"planner.time_horizon_obst must be > 0 s, got {self.time_horizon_obst!r}"
            )
        if isinstance(self.max_neighbors, bool) or not (
            int(self.max_neighbors) == self.max_neighbors and self.max_neighbors >= 1
        ):
            raise ValueError(
                f"planner.max_neighbors must be an integer >= 1, got {self.max_neighbors!r}"
            )
        if not self.safety_space >= 0:
            raise ValueError(f"planner.safety_space must be >= 0 m, got {self.safety_space!r}")


def _simplify(run: np.ndarray, tol: float) -> np.ndarray:
    """The vertices of a polyline through ``run`` (m, 2) that stays within ``tol`` of every
    point: each vertex the farthest point the straight line from the last reaches."""
    keep, i, m = [0], 0, len(run)
    while i < m - 1:
        j = i + 1
        while j + 1 < m:
            a, b = run[i], run[j + 1]
            d = b - a
            n = float(np.hypot(*d))
            mid = run[i + 1 : j + 1] - a
            off = np.abs(mid[:, 0] * d[1] - mid[:, 1] * d[0]) / max(n, 1e-12)
            if off.max() > tol:
                break
            j += 1
        keep.append(j)
        i = j
    return run[keep]


def hit_obstacles(
    hits: np.ndarray, ring: bool = False, gap: float = SEGMENT_GAP, half: float = HIT_HALF
) -> list:
    """The hits (M, 2), in the scan's beam order, as RVO2 obstacles: each run of consecutive hits
    (with ``ring``, a full ring's last and first too) at most ``gap`` apart a chain of line
    segments (two vertices each) within ``SIMPLIFY_TOL`` of its hits, a hit with neither
    neighbour that near a square of side 2 ``half`` (its corners counter-clockwise, RVO2's
    order)."""
    hits = np.asarray(hits, dtype=float).reshape(-1, 2)
    if not len(hits):
        return []
    joined = np.hypot(*(np.roll(hits, -1, axis=0) - hits).T) <= gap  # hit i and the next
    if not ring or len(hits) < 3:
        joined[-1] = False
    if joined.all():  # a closed ring of hits: open it at the widest gap
        k = int(np.argmax(np.hypot(*(np.roll(hits, -1, axis=0) - hits).T)))
        hits, joined = np.roll(hits, -(k + 1), axis=0), np.roll(joined, -(k + 1))
        joined[-1] = False
    # runs start after an unjoined hit; a joined wrap moves the last run onto the first
    starts = np.flatnonzero(~np.roll(joined, 1))
    if joined[-1]:
        hits, joined = np.roll(hits, -starts[0], axis=0), np.roll(joined, -starts[0])
        starts = starts - starts[0]
    ends = np.append(starts[1:], len(hits))
    corners = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]) * half
    out = []
    for a, b in zip(starts, ends, strict=True):
        run = hits[a:b]
        if len(run) == 1:
            out.append(run[0] + corners)
            continue
        v = _simplify(run, SIMPLIFY_TOL)
        out += [v[k : k + 2] for k in range(len(v) - 1)]
    return out


class OrcaPlanner:
    """The robot as an ORCA agent among the tracked movers and the scan's static hits."""

    name = "orca"

    def __init__(self, config: OrcaConfig, robot_radius: float):
        self.config = config
        self.robot_radius = float(robot_radius)

    def target(self, obs: Observation) -> np.ndarray:
        """(2,) m: the route point ``pursuit`` m past the robot's progress."""
        return obs.route.point_at(min(obs.s_robot + self.config.pursuit, obs.route.length))

    def preferred(self, obs: Observation, target: np.ndarray | None = None) -> np.ndarray:
        """(2,) m/s: toward ``target`` (default :meth:`target`) at V, slowing within
        ``SLOW_WITHIN`` of the destination."""
        c = self.config
        xy = np.array(obs.pose[:2], dtype=float)
        d = (self.target(obs) if target is None else target) - xy
        n = float(np.hypot(*d))
        if n < 1e-9:
            return np.zeros(2)
        left = float(np.hypot(*(np.asarray(obs.destination, dtype=float) - xy)))
        return d / n * c.speed * min(1.0, left / SLOW_WITHIN)

    def velocity(self, obs: Observation, pref: np.ndarray | None = None) -> np.ndarray:
        """(2,) m/s: ORCA's new velocity for the robot preferring ``pref`` (default
        :meth:`preferred`)."""
        c = self.config
        sim = rvo_simulator(c, self.robot_radius + ORCA_RADIUS_PAD, c.speed)
        xy = np.array(obs.pose[:2], dtype=float)
        hits = obs.standing
        if len(hits):
            reach = c.time_horizon_obst * c.speed + self.robot_radius + 2 * HIT_HALF
            within = np.hypot(*(hits - xy).T) < reach
            ring = bool(obs.scan.full_ring and within.all())
            for ob in hit_obstacles(hits[within], ring=ring):
                sim.add_obstacle([tuple(map(float, p)) for p in ob])
            sim.process_obstacles()
        # the measured speed, within the top speed (RVO2's constraints assume no agent is faster)
        v_fwd = float(np.clip(obs.velocity[0], -c.speed, c.speed))
        yaw = float(obs.pose[2])
        me = add_rvo_agent(
            sim,
            c,
            xy,
            self.robot_radius + c.safety_space + ORCA_RADIUS_PAD,
            c.speed,
            (v_fwd * np.cos(yaw), v_fwd * np.sin(yaw)),
        )
        for tr in obs.movers:
            v = (float(tr.velocity[0]), float(tr.velocity[1]))
            a = add_rvo_agent(
                sim,
                c,
                tr.position,
                float(tr.radius) + ORCA_RADIUS_PAD,
                max(tr.speed, 1e-3),
                v,
            )
            sim.set_agent_pref_velocity(a, v)
        if pref is None:
            pref = self.preferred(obs)
        sim.set_agent_pref_velocity(me, tuple(map(float, pref)))
        sim.do_step()
        return np.array(sim.get_agent_velocity(me).to_tuple(), dtype=float)

    def plan(self, obs: Observation) -> Plan:
        """Head where ORCA's velocity points at its speed (stop and turn toward the route when it
        is nil)."""
        goal = self.target(obs)
        pref = self.preferred(obs, goal)
        u = self.velocity(obs, pref)
        speed = float(np.hypot(*u))
        yielded = speed < float(np.hypot(*pref)) - 1e-6 or float(u @ pref) < speed**2 - 1e-6
        mode = PlanMode.EVADING if yielded else PlanMode.FOLLOWING
        if speed < 1e-6:
            return Plan(heading=None, speed=0.0, goal=(float(goal[0]), float(goal[1])), mode=mode)
        return Plan(
            heading=float(np.arctan2(u[1], u[0])),
            speed=speed,
            goal=(float(goal[0]), float(goal[1])),
            mode=mode,
        )
