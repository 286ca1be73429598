"""``dwa``: the Dynamic Window Approach (Fox, Burgard and Thrun, 1997) as ROS's ``move_base`` runs
it (``dwa_local_planner`` with a costmap and recovery behaviours), written here from those
descriptions.

Each cycle the dynamic window is the set of (v, omega) reachable within one planning period under
the acceleration limits (and within the speed limits); every sample is rolled out as a circular arc
for ``horizon`` seconds. A sample is out when the robot's real footprint (the box, or the disc),
grown by ``padding``, touches a known obstacle point at any pose of its arc (this scan's hits and,
in ``mapping`` mode, the mapped memory), or when the robot's circle comes within ``mover_margin``
of a moving track's predicted disc at the same time. The others are scored as ROS's DWA scores
them, lower is better::

    path_bias * (d_path(end) + d_path(front)) / 2 + goal_bias * (d_goal(end) + d_goal(front)) / 2
      + occdist_scale * max cost along the arc

``end`` is the arc's last pose, ``front`` the point ``forward_point`` m ahead of it (ROS's
alignment and goal-front terms), ``d_path`` the distance to the route's nearest free point (one
no known obstacle point comes within the inscribed radius + padding of: ROS's path cells),
``d_goal`` to the local goal (the route's point ``perception`` m on from the robot's progress,
where the route leaves the local window), and the cost the costmap's inflation cost at the arc's
poses: 253 within the inscribed radius,
``252 exp(-cost_scaling (d - inscribed))`` out to ``inflation_radius`` (d: distance from the
robot's centre to the nearest obstacle point or predicted disc), 0 beyond.

Recovery behaviours (``move_base``'s, with Nav2's back-up): when no sample moves the robot for
``patience`` s, or it has made less than ``progress_distance`` m of way in ``progress_time`` s,
the planner turns a full circle in place (where its footprint can turn, always to the side it
started on: where it cannot go on it stops turning; the Jackal's lidar sees the blind rear that
way and the map fills in), then backs up for up to 1.5 s along a reverse arc
that keeps the footprint off every known point (only with a full lidar ring or a mapped memory:
never blind). There is nothing to clear: the costmap is rebuilt from this scan and the mapped
memory every cycle, and the map clears cells its beams pass through.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ddm_mujoco.nav.kinematics import arcs
from ddm_mujoco.nav.planners.base import Observation, Plan, PlanMode
from ddm_mujoco.nav.planners.guard import (
    BACKUP_SPEED,
    BACKUP_TIME,
    Footprint,
    back_up,
    in_footprint,
    in_reach,
    inside,
    rollout,
    spot_ahead,
)
from ddm_mujoco.nav.prediction import PredictionConfig, along, dynamic_clearance

INSCRIBED = 253.0  # within the inscribed radius of an obstacle
ROTATE_SPEED = 1.0  # rad/s, the rotate recovery's turn rate


@dataclass(frozen=True)
class DWAConfig:
    """The Dynamic Window Approach's settings (ROS base_local_planner's names and defaults)."""

    speed: float = 1.0  # m/s, v_max
    max_omega: float = 2.0  # rad/s
    acc_v: float = 1.5  # m/s^2
    acc_omega: float = 4.0  # rad/s^2
    period: float = 0.25  # s, control period: the window is what is reachable in it
    horizon: float = 1.7  # s, roll-out length (ROS's sim_time)
    sim_dt: float = 0.1  # s, roll-out step
    n_v: int = 9  # samples of v in the window
    n_omega: int = 21  # samples of omega in the window
    path_bias: float = 32.0  # per m of the arc's distance from the route (ROS's path_distance_bias)
    goal_bias: float = 24.0  # per m of the arc's distance to the local goal (goal_distance_bias)
    occdist_scale: float = 0.01  # per unit of costmap cost (0-253) at the arc's worst pose
    forward_point: float = 0.325  # m ahead of the arc's end: the alignment / goal-front point
    padding: float = 0.05  # m the footprint grows by against obstacle points (footprint_padding)
    margin: float = 0.25  # m beyond the robot radius that the mapping route keeps from obstacles
    mover_margin: float = 0.25  # m beyond the robot radius kept from the moving tracks' predictions
    mover_horizon: float = 3.0  # s the arcs are checked against the predictions (held commands)
    mover_scale: float = 0.1  # per unit of inflation cost of the predicted discs (0-253) ...
    mover_inflation: float = 1.5  # m ... out to this distance from a predicted disc ...
    mover_scaling: float = 3.0  # 1/m ... decaying at this rate
    inflation_radius: float = 0.55  # m, the costmap's inflation out from an obstacle point
    cost_scaling: float = 10.0  # 1/m, the inflation cost's decay (cost_scaling_factor)
    perception: float = 10.0  # m: the local window; the local goal is this far along the route
    predict: bool = True  # roll the arcs out against the moving tracks' predicted positions
    patience: float = 2.0  # s without an admissible moving sample before the recoveries
    progress_time: float = 8.0  # s: less than progress_distance of way in it starts them too
    progress_distance: float = 0.3  # m
    recovery: bool = True  # rotate in place and back up when stuck (move_base's recoveries)

    def __post_init__(self):
        for k in (
            "speed",
            "max_omega",
            "acc_v",
            "acc_omega",
            "period",
            "horizon",
            "sim_dt",
            "perception",
            "patience",
            "progress_time",
            "mover_horizon",
        ):
            if not getattr(self, k) > 0:
                raise ValueError(f"planner.{k} must be > 0, got {getattr(self, k)!r}")
        for k in (
            "path_bias",
            "goal_bias",
            "occdist_scale",
            "forward_point",
            "padding",
            "margin",
            "mover_margin",
            "mover_scale",
            "mover_inflation",
            "mover_scaling",
            "inflation_radius",
            "cost_scaling",
            "progress_distance",
        ):
            if not getattr(self, k) >= 0:
                raise ValueError(f"planner.{k} must be >= 0, got {getattr(self, k)!r}")
        for k in ("n_v", "n_omega"):
            v = getattr(self, k)
            if isinstance(v, bool) or int(v) != v or v < 2:
                raise ValueError(f"planner.{k} must be an integer >= 2, got {v!r}")
            object.__setattr__(self, k, int(v))


def inflation_cost(d: np.ndarray, inscribed: float, radius: float, scaling: float) -> np.ndarray:
    """The costmap's inflation cost at distance ``d`` (m) from the nearest obstacle: 253 within
    the ``inscribed`` radius, ``252 exp(-scaling (d - inscribed))`` out to ``radius``, 0 beyond
    (ROS's inflation layer with its cost_scaling_factor)."""
    d = np.asarray(d, dtype=float)
    decay = 252.0 * np.exp(-scaling * np.maximum(d - inscribed, 0.0))
    return np.where(d <= inscribed, INSCRIBED, np.where(d <= radius, decay, 0.0))


class DWAPlanner:
    """ROS-style Dynamic Window Approach: sampled (v, omega) arcs scored on a costmap of the
    hits."""

    name = "dwa"

    def __init__(self, config: DWAConfig, robot_radius: float, footprint: Footprint | None = None):
        self.config = config
        self.robot_radius = robot_radius
        self.footprint = footprint or Footprint(robot_radius)
        # The footprint's inscribed radius: the box's half width, or the disc's radius.
        self.inscribed = min(self.footprint.box) if self.footprint.box else self.footprint.radius
        self.prediction = PredictionConfig()
        self._moving_at = -np.inf  # the last time an admissible sample moved the robot
        self._way: deque = deque()  # (time, x, y) of the last progress_time s
        self._rotate_left = 0.0  # rad still to turn in the rotate recovery ...
        self._rotate_dir = 0.0  # rad/s ... and the side it turns to (0: not chosen yet)
        self._backing_until = -np.inf  # s: the back-up recovery's end

    @property
    def clearance(self) -> float:
        """m: the clearance the mapping route keeps from obstacles."""
        return self.robot_radius + self.config.margin

    def plan(self, obs: Observation) -> Plan:
        """The best admissible arc's command toward the route point ``perception`` m ahead (or a
        recovery: a turn in place, then a back-up)."""
        c = self.config
        # The local goal: where the route leaves the local window (``perception`` m along it).
        goal = along(obs.route.points, np.array([obs.s_robot + c.perception]), obs.route.s)[0]
        movers = obs.movers if c.predict else ()
        hits = obs.standing if movers else obs.blockers
        # Within the arcs' reach of the destination the goal term pulls the arcs' ends onto it, not
        # their noses (ROS's planner does the same near the goal: a nose point ahead of the robot
        # is content with the robot standing forward_point short of the goal).
        dest = np.asarray(obs.destination, dtype=float)
        final = bool(
            np.hypot(*(goal - dest)) < 1e-6
            and np.hypot(*(dest - np.asarray(obs.pose[:2]))) < c.speed * c.horizon + c.forward_point
        )
        cmd, path, ok = self.choose(
            obs.pose, obs.velocity, hits, goal, movers, obs.route, obs.s_robot, final=final
        )
        note, mode = (
            ("", PlanMode.FOLLOWING) if ok else ("no admissible velocity", PlanMode.STOPPED)
        )
        rec = self._recover(obs, hits, moving=ok and cmd[0] > 0.05)
        keepout = None
        if rec is not None:
            cmd, note, started = rec
            mode = PlanMode.BACKING_UP if cmd[0] < 0 else PlanMode.RECOVERING
            path = np.zeros((0, 2))
            # The spot it could not pass is kept out of the mapping route.
            keepout = spot_ahead(self.footprint, obs.pose) if started else None
        return Plan(
            heading=None,
            speed=cmd[0],
            goal=(float(goal[0]), float(goal[1])),
            path=path,
            failed=not ok,
            command=cmd,
            note=note,
            keepout=keepout,
            mode=mode,
        )

    def _recover(self, obs: Observation, hits: np.ndarray, moving: bool):
        """((v, omega), note, whether the recoveries start now) while one runs, else None."""
        c = self.config
        t, (x, y, _) = obs.time, obs.pose
        if moving and self._rotate_left <= 0:  # (after a back-up the clock starts at its end)
            self._moving_at = max(self._moving_at, t)
        if self._moving_at == -np.inf:
            self._moving_at = t
        self._way.append((t, x, y))
        while self._way and self._way[0][0] < t - c.progress_time - 1e-9:
            self._way.popleft()
        if not c.recovery:
            return None
        t0, x0, y0 = self._way[0]
        no_way = (
            t - t0 >= c.progress_time - c.period and np.hypot(x - x0, y - y0) < c.progress_distance
        )
        started = (
            self._rotate_left <= 0
            and t >= self._backing_until
            and (t - self._moving_at >= c.patience or no_way)
        )
        if started:
            self._rotate_left = 2 * np.pi  # start the recoveries: a full turn, then a back-up
            self._rotate_dir = 0.0
        if self._rotate_left > 0:
            pose = np.asarray(obs.pose, dtype=float)
            sides = (self._rotate_dir,) if self._rotate_dir else (ROTATE_SPEED, -ROTATE_SPEED)
            for w in sides:  # once turning, only on the same side (else it wiggles in a wedge)
                if not self._collisions(pose, rollout(pose, 0.0, w, 0.5, 10)[None], hits, 0.5)[0][
                    0
                ]:
                    self._rotate_dir = w
                    self._rotate_left -= ROTATE_SPEED * c.period
                    if self._rotate_left <= 0:
                        self._start_backup(t)
                    return (0.0, w), "recovery: rotate", started
            self._rotate_left = 0.0  # it cannot turn (on): straight to the back-up
            self._start_backup(t)
        if t < self._backing_until:
            if obs.scan.full_ring or obs.memory is not None:  # never reverse blind
                rev = back_up(self.footprint, obs.pose, hits, BACKUP_SPEED)  # the guard's 2 cm
                if rev is not None:
                    return rev, "recovery: back up", started
            self._backing_until = -np.inf
            self._reset(t)
        return None

    def _start_backup(self, t: float) -> None:
        self._backing_until = t + BACKUP_TIME
        self._reset(t + BACKUP_TIME)

    def _reset(self, t: float) -> None:
        """The recoveries are over (or about to be): the patience and progress clocks restart."""
        self._moving_at = t
        self._way.clear()

    def choose(
        self,
        pose,
        velocity,
        hits: np.ndarray,
        goal,
        movers=(),
        route=None,
        s_robot: float = 0.0,
        final: bool = False,
    ):
        """Best (v, omega), its predicted path, and whether any sample was admissible. ``hits``:
        the static obstacle points; ``movers``: moving tracks, checked at their predicted
        positions along the arcs; ``route`` (a ``RouteTrack``): the path the arcs keep near;
        ``final``: ``goal`` is the destination, within reach (the goal term takes the arcs' ends,
        not their nose points)."""
        c = self.config
        x, y, _ = pose
        v0, w0 = velocity
        vs = np.linspace(
            max(0.0, v0 - c.acc_v * c.period),
            min(c.speed, max(v0, 0.0) + c.acc_v * c.period),
            c.n_v,
        )
        ws = np.linspace(
            max(-c.max_omega, w0 - c.acc_omega * c.period),
            min(c.max_omega, w0 + c.acc_omega * c.period),
            c.n_omega,
        )
        V, W = (a.ravel() for a in np.meshgrid(vs, ws))
        V = np.append(V, 0.0)  # standing still is always a sample
        W = np.append(W, 0.0)
        T = round(c.horizon / c.sim_dt)
        t_all = np.arange(1, max(T, round(c.mover_horizon / c.sim_dt)) + 1) * c.sim_dt
        X_all, Y_all, TH_all = arcs(pose, V, W, t_all)  # out to the movers' horizon
        X, Y, TH = X_all[:, :T], Y_all[:, :T], TH_all[:, :T]
        K = X.shape[0]
        pose_arr = np.asarray(pose, dtype=float)
        bad, dist, tree = self._collisions(
            pose_arr, np.stack([X, Y, TH], axis=2), hits, c.speed * c.horizon + c.inflation_radius
        )
        ok = ~bad
        if not ok.any():
            return (0.0, 0.0), np.zeros((0, 2)), False
        static = inflation_cost(dist, self.inscribed, c.inflation_radius, c.cost_scaling)
        cost = c.occdist_scale * static.max(axis=1)
        if movers:  # ROS's costmap has no time: here a predicted disc is an obstacle at its time
            dm = dynamic_clearance(np.stack([X_all, Y_all], axis=2), t_all, movers, self.prediction)
            close = dm < self.robot_radius + c.mover_margin
            meets = close.any(axis=1)
            if (ok & ~meets).any():
                ok &= ~meets
            else:  # every arc meets a predicted disc: the one that meets it latest, then the one
                # that keeps farthest from it (an evasion)
                first = np.where(meets, close.argmax(axis=1), len(t_all))
                k = np.flatnonzero(ok)[np.lexsort((-dm[ok].min(axis=1), -first[ok]))[0]]
                ok = np.zeros(K, dtype=bool)
                ok[k] = True
            cost += c.mover_scale * inflation_cost(
                dm, self.inscribed, c.mover_inflation, c.mover_scaling
            ).max(axis=1)
        ends = np.column_stack([X[:, -1], Y[:, -1]])
        front = ends + c.forward_point * np.column_stack([np.cos(TH[:, -1]), np.sin(TH[:, -1])])
        gx, gy = goal
        nose = ends if final else front
        d_goal = np.hypot(ends[:, 0] - gx, ends[:, 1] - gy) + np.hypot(
            nose[:, 0] - gx, nose[:, 1] - gy
        )
        cost += c.goal_bias * 0.5 * d_goal
        free = self._free_route(route, s_robot, tree)
        if len(free):
            rt = cKDTree(free)
            cost += c.path_bias * 0.5 * (rt.query(ends)[0] + rt.query(front)[0])
        cost[~ok] = np.inf
        k = int(np.argmin(cost))
        path = np.column_stack([np.r_[x, X[k]], np.r_[y, Y[k]]])
        return (float(V[k]), float(W[k])), path, True

    def _collisions(self, pose: np.ndarray, poses: np.ndarray, hits: np.ndarray, reach: float):
        """For arcs of poses (K, T, 3) from ``pose``: whether each touches an obstacle point with
        the padded footprint (K,), the distance from each pose to the nearest point (K, T; inf
        beyond the inflation radius), and a KD-tree of the points within ``reach`` that were
        checked (None: there were none)."""
        c, fp = self.config, self.footprint
        K, T = poses.shape[:2]
        poses = poses.reshape(-1, 3)
        near = in_reach(fp, pose, hits, c.padding, reach)
        # Points already within the padding: an arc must not bring them into the bare footprint.
        touching = in_reach(fp, pose, hits, 0.0, reach)
        if len(touching):
            touching = touching[inside(fp, pose[None], touching, c.padding)[0]]
        bad = np.zeros(K, dtype=bool)
        dist = np.full(K * T, np.inf)
        tree = None
        if len(near):
            tree = cKDTree(near)
            bound = max(fp.radius, c.inflation_radius) + c.padding + 1e-6
            dist, _ = tree.query(poses[:, :2], distance_upper_bound=bound)
            # Poses whose nearest point is within the footprint's reach get the exact footprint
            # test.
            close = np.flatnonzero(dist < fp.radius + c.padding)
            if len(close):
                lists = tree.query_ball_point(poses[close, :2], fp.radius + c.padding)
                counts = np.fromiter((len(p) for p in lists), dtype=int, count=len(lists))
                flat = np.fromiter(
                    (i for p in lists for i in p), dtype=int, count=int(counts.sum())
                )
                which = np.repeat(close, counts)
                hit = in_footprint(
                    fp,
                    near[flat, 0] - poses[which, 0],
                    near[flat, 1] - poses[which, 1],
                    poses[which, 2],
                    c.padding,
                )
                bad[np.unique(which[hit]) // T] = True
        if len(touching):
            bad |= inside(fp, poses, touching, 0.0).any(axis=1).reshape(K, T).any(axis=1)
        return bad, dist.reshape(K, T), tree

    def _free_route(self, route, s_robot: float, tree) -> np.ndarray:
        """The route's points from 0.5 m behind the robot to beyond the arcs' reach (every 0.1 m)
        that no known obstacle point comes within the inscribed radius + padding of (a prior route
        may run through obstacles the map did not have); ``tree``: the obstacle points' KD-tree."""
        if route is None or len(route.points) < 2:
            return np.zeros((0, 2))
        c = self.config
        reach = c.speed * c.horizon + c.forward_point + 1.0
        s = np.arange(max(s_robot - 0.5, 0.0), min(s_robot + reach, route.length) + 0.1, 0.1)
        pts = along(route.points, s, route.s)
        if tree is not None:
            pts = pts[tree.query(pts)[0] >= self.inscribed + c.padding]
        return pts
