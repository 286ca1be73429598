"""``mppi``: Model Predictive Path Integral control (Williams et al., "Information-theoretic MPC
for model-based reinforcement learning", ICRA 2017), with critics modelled on Nav2's MPPI
controller; written here from those descriptions, vectorised with numpy.

Every cycle ``samples`` control sequences (v, omega) over ``horizon`` s (``dt`` steps) are drawn
around the previous cycle's optimal sequence (shifted by one period), limited by the robot's
speed and acceleration limits (from its measured velocity), and rolled out with the unicycle
model. Each trajectory is scored by the critics:

* obstacles: a trajectory whose circle (robot radius + ``margin``) touches a known obstacle point
  (this scan's hits and, in ``mapping`` mode, the mapped memory) at any step is out (collision
  cost); nearer than ``inflation`` beyond that, a quadratic cost;
* moving obstacles: the same against the tracks' predicted discs at the same time (turning
  predictions, as ``ddm``'s speed control), with ``mover_inflation``;
* path follow: mean distance of the trajectory to the global route (weak: a prior route may run
  through obstacles it does not know);
* goal: distance of the last point to the local goal, the same Grid & Goal point ``ddm`` steers
  for (free, in sight, toward the destination along the route);
* path angle: the last heading against the direction to the goal;
* prefer forward: reverse speed costs;
* control: the MPPI importance term ``gamma * lambda * u^T Sigma^-1 eps``.

The new sequence is the softmax-weighted (temperature ``temperature``) average of the samples;
its first control is sent (then checked by the footprint guard, as for ``ddm``). The noise comes
from the generator the planner is given (the Simulation seeds it from the episode's seed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ddm_mujoco.nav.localgrid import build_grid
from ddm_mujoco.nav.planners.base import Observation, Plan, PlanMode
from ddm_mujoco.nav.planners.guard import Footprint, guard
from ddm_mujoco.nav.prediction import along, predicted_discs

COLLISION = 1e6  # cost of a trajectory that touches an obstacle
COSTMAP_CELL = 0.05  # m, cell of the local distance field the obstacle critic reads


@dataclass(frozen=True)
class MPPIConfig:
    """Model Predictive Path Integral control's settings (Nav2's critics and weights)."""

    speed: float = 1.0  # m/s, v_max (the scenario's V)
    min_speed: float = -0.3  # m/s, the fastest reverse
    max_omega: float = 2.0  # rad/s
    acc_v: float = 2.0  # m/s^2
    acc_omega: float = 4.0  # rad/s^2
    period: float = 0.25  # s between plans
    samples: int = 1000  # control sequences per cycle
    horizon: float = 2.5  # s
    dt: float = 0.1  # s, roll-out step
    noise_v: float = 0.3  # m/s, std of the sampled speed perturbation
    noise_omega: float = 0.8  # rad/s, std of the sampled turn-rate perturbation
    temperature: float = 0.3  # softmax temperature (lambda)
    gamma: float = 0.015  # weight of the importance (control) term, as Nav2's (1: the textbook's)
    margin: float = 0.1  # m beyond the robot radius that must stay clear of obstacle points
    inflation: float = 0.5  # m beyond that over which the obstacle cost decays to 0
    mover_inflation: float = 0.8  # m, the same for the predicted discs of moving tracks
    resolution: float = 1.0  # m, of the Grid & Goal that chooses the local goal
    perception: float = 10.0  # m
    w_obstacle: float = 20.0  # weights of the critics
    w_mover: float = 40.0
    w_path: float = 0.5
    w_goal: float = 5.0
    w_angle: float = 1.0
    w_forward: float = 5.0
    predict: bool = True  # the tracks' predictions are a critic (else only their hits are)
    guard: bool = True  # the footprint guard checks the command (as for ``ddm``)

    def __post_init__(self):
        for k in (
            "speed",
            "max_omega",
            "acc_v",
            "acc_omega",
            "period",
            "horizon",
            "dt",
            "noise_v",
            "noise_omega",
            "temperature",
            "resolution",
            "perception",
        ):
            if not getattr(self, k) > 0:
                raise ValueError(f"planner.{k} must be > 0, got {getattr(self, k)!r}")
        for k in (
            "gamma",
            "margin",
            "inflation",
            "mover_inflation",
            "w_obstacle",
            "w_mover",
            "w_path",
            "w_goal",
            "w_angle",
            "w_forward",
        ):
            if getattr(self, k) < 0:
                raise ValueError(f"planner.{k} must be >= 0, got {getattr(self, k)!r}")
        if not self.min_speed <= 0:
            raise ValueError(f"planner.min_speed must be <= 0 m/s, got {self.min_speed!r}")
        if isinstance(self.samples, bool) or int(self.samples) != self.samples or self.samples < 2:
            raise ValueError(f"planner.samples must be an integer >= 2, got {self.samples!r}")
        object.__setattr__(self, "samples", int(self.samples))
        if self.horizon < self.dt:
            raise ValueError("planner.horizon must be at least planner.dt")


class MPPIPlanner:
    """MPPI: noisy control sequences rolled out, weighted by their cost, averaged into the next
    one."""

    name = "mppi"

    def __init__(
        self,
        config: MPPIConfig,
        robot_radius: float,
        rng: np.random.Generator,
        footprint: Footprint | None = None,
    ):
        self.config = config
        self.robot_radius = robot_radius
        self.footprint = footprint or Footprint(robot_radius)
        self.rng = rng
        self.steps = max(1, round(config.horizon / config.dt))
        self.U = np.zeros((self.steps, 2))  # the optimal control sequence (v, omega) per step
        self._grid = None  # the last cycle's Grid & Goal

    @property
    def clearance(self) -> float:
        """m kept from every obstacle point (the mapping route uses it too)."""
        return self.robot_radius + self.config.margin

    def plan(self, obs: Observation) -> Plan:
        """The first command of the updated control sequence (the footprint guard on top)."""
        c = self.config
        K, T = c.samples, self.steps
        shift = max(1, round(c.period / c.dt))  # warm start: last cycle's sequence, one period on
        self.U = np.vstack([self.U[shift:], np.repeat(self.U[-1:], min(shift, T), axis=0)])[:T]
        eps = self.rng.standard_normal((K, T, 2)) * np.array([c.noise_v, c.noise_omega])
        eps[0] = 0.0  # the mean itself is one of the samples
        V, W = self._limited(
            self.U[None, :, 0] + eps[..., 0], self.U[None, :, 1] + eps[..., 1], obs.velocity
        )
        eps = np.stack([V - self.U[None, :, 0], W - self.U[None, :, 1]], axis=2)
        X, Y, TH = self._rollout(obs.pose, V, W)
        movers = obs.movers if c.predict else ()
        hits = obs.standing if movers else obs.blockers  # the movers' own left out
        goal = self._goal(obs)
        cost, ok = self._costs(obs, X, Y, TH, V, movers, goal, hits)
        sig = np.array([c.noise_v, c.noise_omega]) ** 2
        cost = cost + c.gamma * c.temperature * np.einsum("tc,ktc->k", self.U / sig, eps)
        best = cost.min()
        w = np.exp(-(cost - best) / c.temperature)
        w /= w.sum()
        self.U = self.U + np.einsum("k,ktc->tc", w, eps)
        self.U[:, 0] = np.clip(self.U[:, 0], c.min_speed, c.speed)
        self.U[:, 1] = np.clip(self.U[:, 1], -c.max_omega, c.max_omega)
        Vb, Wb = self._limited(self.U[None, :, 0], self.U[None, :, 1], obs.velocity)
        Xb, Yb, _ = self._rollout(obs.pose, Vb, Wb)
        v, om = float(Vb[0, 0]), float(Wb[0, 0])
        note, mode = (
            ("", PlanMode.FOLLOWING) if ok.any() else ("every sample collides", PlanMode.STOPPED)
        )
        if c.guard:
            v, om, changed = guard(self.footprint, obs.pose, v, om, hits)
            if changed:
                note, mode = note + "; guard", PlanMode.GUARDED
        path = np.column_stack([np.r_[obs.pose[0], Xb[0]], np.r_[obs.pose[1], Yb[0]]])
        return Plan(
            heading=None,
            speed=v,
            grid=self._grid.points,
            goal=(float(goal[0]), float(goal[1])),
            path=path,
            failed=not ok.any(),
            note=note.lstrip("; "),
            command=(v, om),
            mode=mode,
        )

    def _limited(self, V, W, velocity):
        """Controls (K, T) within the speed limits and reachable step by step from ``velocity``
        under the acceleration limits."""
        c = self.config
        V = np.clip(V, c.min_speed, c.speed)
        W = np.clip(W, -c.max_omega, c.max_omega)
        out_v, out_w = np.empty_like(V), np.empty_like(W)
        v, w = np.full(V.shape[0], float(velocity[0])), np.full(V.shape[0], float(velocity[1]))
        dv, dw = c.acc_v * c.dt, c.acc_omega * c.dt
        for t in range(V.shape[1]):
            v = v + np.clip(V[:, t] - v, -dv, dv)
            w = w + np.clip(W[:, t] - w, -dw, dw)
            out_v[:, t], out_w[:, t] = v, w
        return out_v, out_w

    def _rollout(self, pose, V, W):
        """Unicycle poses (K, T) after each step."""
        dt = self.config.dt
        x, y, th = (np.full(V.shape[0], float(p)) for p in pose)
        X, Y, TH = np.empty_like(V), np.empty_like(V), np.empty_like(V)
        for t in range(V.shape[1]):
            x = x + V[:, t] * np.cos(th) * dt
            y = y + V[:, t] * np.sin(th) * dt
            th = th + W[:, t] * dt
            X[:, t], Y[:, t], TH[:, t] = x, y, th
        return X, Y, TH

    def _goal(self, obs: Observation) -> np.ndarray:
        """The local goal of Grid & Goal (as ``ddm``'s); 3 m along the route when it has none."""
        c = self.config
        self._grid = build_grid(
            obs.scan,
            obs.pose,
            obs.route,
            obs.s_robot,
            obs.destination,
            resolution=c.resolution,
            perception=c.perception,
            inflation=self.clearance,
            memory=obs.memory,
            walls=obs.sight_walls,
        )
        if self._grid.goal:
            return self._grid.points[self._grid.goal]
        return along(obs.route.points, np.array([obs.s_robot + 3.0]), obs.route.s)[0]

    @staticmethod
    def _distance_field(pose, hits: np.ndarray, pts: np.ndarray, extent: float):
        """Distance (m) from each of ``pts`` (N, 2) to the nearest of ``hits``, read off a local
        distance transform of the hits within ``extent`` of the robot at ``pose``."""
        x, y = pose[0], pose[1]
        if len(hits):
            hits = hits[(np.abs(hits[:, 0] - x) < extent) & (np.abs(hits[:, 1] - y) < extent)]
        if not len(hits):
            return np.full(len(pts), np.inf)
        n = int(np.ceil(2 * extent / COSTMAP_CELL))
        x0, y0 = x - extent, y - extent
        free = np.ones((n, n), dtype=bool)
        ix = np.clip(((hits[:, 0] - x0) / COSTMAP_CELL).astype(int), 0, n - 1)
        iy = np.clip(((hits[:, 1] - y0) / COSTMAP_CELL).astype(int), 0, n - 1)
        free[iy, ix] = False
        D = ndimage.distance_transform_edt(free) * COSTMAP_CELL
        px = ((pts[:, 0] - x0) / COSTMAP_CELL).astype(int)
        py = ((pts[:, 1] - y0) / COSTMAP_CELL).astype(int)
        inside = (px >= 0) & (px < n) & (py >= 0) & (py < n)
        out = np.full(len(pts), np.inf)
        out[inside] = D[py[inside], px[inside]]
        return out

    def _costs(self, obs: Observation, X, Y, TH, V, movers, goal, hits):
        c = self.config
        K, T = X.shape
        reach = abs(c.speed) * c.horizon + self.robot_radius + c.inflation + 0.5
        d = self._distance_field(
            obs.pose, hits, np.column_stack([X.ravel(), Y.ravel()]), reach
        ).reshape(K, T)
        d = d - self.clearance
        hit = (d < 0).any(axis=1)
        cost = c.w_obstacle * (np.clip(1.0 - d / c.inflation, 0.0, 1.0) ** 2).sum(axis=1) * c.dt
        if movers:
            centres, r = predicted_discs(movers, np.arange(1, T + 1) * c.dt)  # (T, k, 2), (k,)
            dm = (
                np.hypot(
                    X[..., None] - centres[None, :, :, 0], Y[..., None] - centres[None, :, :, 1]
                )
                - r[None, None, :]
            ).min(axis=2) - self.robot_radius
            hit |= (dm < 0).any(axis=1)
            cost += (
                c.w_mover
                * (np.clip(1.0 - dm / c.mover_inflation, 0.0, 1.0) ** 2).sum(axis=1)
                * c.dt
            )
        route = obs.route
        s0, s1 = obs.s_robot - 1.0, obs.s_robot + reach
        rp = along(route.points, np.arange(max(s0, 0.0), min(s1, route.length) + 0.1, 0.1), route.s)
        sub = np.column_stack([X[:, ::3].ravel(), Y[:, ::3].ravel()])
        dpath, _ = cKDTree(rp).query(sub)
        cost += c.w_path * dpath.reshape(K, -1).mean(axis=1)
        cost += c.w_goal * np.hypot(X[:, -1] - goal[0], Y[:, -1] - goal[1])
        ang = np.arctan2(goal[1] - Y[:, -1], goal[0] - X[:, -1])  # the way on from the last point
        far = np.hypot(goal[0] - X[:, -1], goal[1] - Y[:, -1]) > 0.3
        err = np.arctan2(np.sin(TH[:, -1] - ang), np.cos(TH[:, -1] - ang))
        cost += c.w_angle * np.where(far, np.abs(err), 0.0)
        cost += c.w_forward * np.maximum(-V, 0.0).sum(axis=1) * c.dt
        cost = np.where(hit, cost + COLLISION, cost)
        return cost, ~hit
