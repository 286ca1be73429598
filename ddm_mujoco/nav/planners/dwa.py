"""``dwa``: the Dynamic Window Approach (Fox, Burgard and Thrun, 1997) on the lidar hit points.

Each cycle: the dynamic window is the set of (v, omega) reachable within one planning period
under the acceleration limits (and within the speed limits); each sample is rolled out as a
circular arc for ``horizon`` seconds and is admissible when the robot could still stop before the
nearest hit on it (``v <= sqrt(2 * dist * acc_v)``) and never comes closer than robot radius +
margin. The score is ``alpha * heading + beta * dist + gamma * velocity`` (each term normalised
over the admissible set, as in the paper): heading = alignment with the local goal at the end of
the arc, dist = clearance along it (capped), velocity = v / v_max. The local goal is the same
Grid & Goal point the other planners use. Vectorised with numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddm_mujoco.nav.kinematics import arcs
from ddm_mujoco.nav.localgrid import build_grid
from ddm_mujoco.nav.planners.base import Observation, Plan
from ddm_mujoco.nav.prediction import PredictionConfig, dynamic_clearance, static_hits


@dataclass(frozen=True)
class DWAConfig:
    speed: float = 1.0  # m/s, v_max
    max_omega: float = 2.0  # rad/s
    acc_v: float = 1.5  # m/s^2
    acc_omega: float = 4.0  # rad/s^2
    period: float = 0.25  # s, control period: the window is what is reachable in it
    horizon: float = 2.0  # s, roll-out length
    sim_dt: float = 0.1  # s, roll-out step
    n_v: int = 9  # samples of v in the window
    n_omega: int = 21  # samples of omega in the window
    alpha: float = 0.8  # weight of heading
    beta: float = 0.2  # weight of clearance
    gamma: float = 0.3  # weight of velocity (0.1 left the robot parked in front of obstacles)
    margin: float = 0.25  # m beyond the robot radius that must stay clear
    clearance_cap: float = 3.0  # m, clearance counts up to this
    resolution: float = 1.0  # m, of the Grid & Goal used to choose the local goal
    perception: float = 10.0  # m
    predict: bool = True  # roll the arcs out against the moving tracks' predicted positions

    def __post_init__(self):
        for k in ("speed", "max_omega", "acc_v", "acc_omega", "period", "horizon", "sim_dt",
                  "clearance_cap", "resolution", "perception"):
            if not getattr(self, k) > 0:
                raise ValueError(f"planner.{k} must be > 0, got {getattr(self, k)!r}")
        if self.n_v < 2 or self.n_omega < 2:
            raise ValueError("planner.n_v and planner.n_omega must be >= 2")


class DWAPlanner:
    name = "dwa"

    def __init__(self, config: DWAConfig, robot_radius: float):
        self.config = config
        self.robot_radius = robot_radius
        self.prediction = PredictionConfig()

    @property
    def clearance(self) -> float:
        """m: how far from every hit the planner keeps its grid (the mapping route uses it too)."""
        return self.robot_radius + self.config.margin

    def plan(self, obs: Observation) -> Plan:
        c = self.config
        grid = build_grid(obs.scan, obs.pose, obs.route, obs.s_robot, obs.destination,
                          resolution=c.resolution, perception=c.perception,
                          inflation=self.robot_radius + c.margin, memory=obs.memory)
        if grid.goal == 0:  # nothing visible toward the destination: aim along the route
            k = min(int(np.searchsorted(obs.route.s, obs.s_robot + 3.0)), len(obs.route.points) - 1)
            goal = obs.route.points[k]
        else:
            goal = grid.points[grid.goal]
        cmd, path, ok = self.choose(obs.pose, obs.velocity, obs.blockers, goal,
                                    obs.movers if c.predict else ())
        return Plan(heading=None, speed=cmd[0], grid=grid.points, goal=(float(goal[0]), float(goal[1])),
                    path=path, failed=not ok, command=cmd, note="" if ok else "no admissible velocity")

    def choose(self, pose, velocity, hits: np.ndarray, goal, movers=()):
        """Best (v, omega), its predicted path, and whether any sample was admissible. ``movers``:
        moving tracks, checked at their predicted positions along the arcs (their own hits are
        left out of the frozen ones)."""
        c = self.config
        x, y, th = pose
        v0, w0 = velocity
        vs = np.linspace(max(0.0, v0 - c.acc_v * c.period), min(c.speed, v0 + c.acc_v * c.period), c.n_v)
        ws = np.linspace(max(-c.max_omega, w0 - c.acc_omega * c.period),
                         min(c.max_omega, w0 + c.acc_omega * c.period), c.n_omega)
        V, W = (a.ravel() for a in np.meshgrid(vs, ws))
        t = np.arange(1, round(c.horizon / c.sim_dt) + 1) * c.sim_dt
        X, Y, TH = arcs(pose, V, W, t)
        reach = c.speed * c.horizon + self.robot_radius + c.clearance_cap
        near = hits[np.hypot(hits[:, 0] - x, hits[:, 1] - y) < reach] if len(hits) else hits
        near = static_hits(near, movers)
        if len(near) or movers:
            d = np.full(X.shape, np.inf)
            if len(near):
                d = np.hypot(X[..., None] - near[:, 0], Y[..., None] - near[:, 1]).min(axis=2)
            if movers:
                d = np.minimum(d, dynamic_clearance(np.stack([X, Y], axis=2), t, movers, self.prediction))
            d = d - self.robot_radius
            first_bad = d < c.margin
            hit_any = first_bad.any(axis=1)
            # Distance travelled before the first point closer than the margin.
            idx = np.where(hit_any, first_bad.argmax(axis=1), len(t) - 1)
            dist_to_obstacle = np.where(hit_any, V * t[idx], np.inf)
            clearance = np.minimum(d.min(axis=1), c.clearance_cap)
        else:
            hit_any = np.zeros(V.size, dtype=bool)
            dist_to_obstacle = np.full(V.size, np.inf)
            clearance = np.full(V.size, c.clearance_cap)
        admissible = V <= np.sqrt(2.0 * np.maximum(dist_to_obstacle - 0.05, 0.0) * c.acc_v)
        admissible &= ~hit_any | (V == 0)
        if not admissible.any():
            err = np.arctan2(goal[1] - y, goal[0] - x) - th
            err = float(np.arctan2(np.sin(err), np.cos(err)))
            return (0.0, float(np.clip(2.0 * err, -c.max_omega, c.max_omega))), np.zeros((0, 2)), False
        gx, gy = goal
        err = np.arctan2(gy - Y[:, -1], gx - X[:, -1]) - TH[:, -1]
        heading = 1.0 - np.abs(np.arctan2(np.sin(err), np.cos(err))) / np.pi
        terms = [heading, clearance, V / c.speed]
        score = np.zeros(V.size)
        for wgt, term in zip((c.alpha, c.beta, c.gamma), terms, strict=True):
            tt = term[admissible]
            span = tt.max() - tt.min()
            score += wgt * ((term - tt.min()) / span if span > 1e-12 else np.zeros_like(term))
        score[~admissible] = -np.inf
        k = int(np.argmax(score))
        path = np.column_stack([np.r_[x, X[k]], np.r_[y, Y[k]]])
        return (float(V[k]), float(W[k])), path, True
