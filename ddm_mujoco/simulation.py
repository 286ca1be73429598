"""The closed loop as an object you step (the paper's Fig. 1): Route once; then every planning
period: Sensors -> (your planner) -> Move, the robot driven by its wheel motors for one period of
physics time.

    sim = Simulation.from_name("paper-dynamic", seed=0)
    obs = sim.reset()
    while not sim.done:
        obs, info = sim.step(sim.planner.plan(obs))   # or a (v, omega) pair, or your own Plan
    print(sim.metrics())

``sim.planner`` is the scenario's planner (built for this robot); a command can come from anywhere.
:func:`run_episode` is this loop with timing, hooks and a video, run to the episode's end.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ddm_mujoco import interrupts
from ddm_mujoco.nav.localgrid import RouteTrack, scan_points
from ddm_mujoco.nav.planners import (
    Observation,
    Plan,
    build_planner,
    heading_to_unicycle,
    planning_period,
)
from ddm_mujoco.nav.planners.base import PlannerCrashed, route_heading
from ddm_mujoco.nav.planners.guard import Footprint
from ddm_mujoco.nav.planners.plugins import PlannerContext
from ddm_mujoco.nav.route import line_of_sight, path_length, plan_fitted_route, rejoin_route
from ddm_mujoco.nav.tracking import Tracker
from ddm_mujoco.oracle import OracleTracker
from ddm_mujoco.output.watcher import EpisodeStopped, WatcherError
from ddm_mujoco.scenario import Scenario, builtin_path, load_scenario
from ddm_mujoco.world.build import LidarConfig, WorldSpec, build_world
from ddm_mujoco.world.faults import SensorFaults
from ddm_mujoco.world.physics import Physics

SAMPLE = 0.05  # s between trajectory samples and goal checks
PROGRESS_STEP = 0.5  # m of route progress that resets the stuck timer
# m between the points that stand for the prior map's walls (local goal sight test)
WALL_SPACING = 0.1
MEMORY_RADIUS = 3.0  # m, mapped obstacles this close to the robot are passed to the planner
# A route planned on the prior map is planned again from where the robot is when the robot is
# this far (m) from its route point and a wall stands between them (it has been carried into
# another room or round a corner: the local goal can no longer lead along the route) ...
REJOIN_OFFSET = 1.0
REJOIN_PERIOD = 2.0  # s ... at most once this often


def world_of(scenario: Scenario) -> WorldSpec:
    """The MuJoCo world a scenario describes (map, start, obstacles, timestep, lidar, robot)."""
    return WorldSpec(
        map=scenario.map,
        start=scenario.start,
        obstacles=scenario.obstacles,
        timestep=scenario.timestep,
        lidar=LidarConfig(
            beams=scenario.lidar_beams, fov=scenario.lidar_fov, range=scenario.lidar_range
        ),
        robot=scenario.robot,
    )


@dataclass(frozen=True)
class StepInfo:
    """What one step did."""

    time: float  # s of simulated time at its end
    command: tuple[float, float]  # (v m/s, omega rad/s) the wheels were driven with
    collisions: int  # collision events so far
    outcome: str | None  # "success", "timeout", "stuck" once the episode has ended, else None


class Simulation:
    """One episode of a scenario, stepped one planning period at a time.

    :meth:`reset` builds the episode in named phases (the world, the route, the planner, the
    physics, perception, the recording) and :meth:`step` runs one cycle (the command, the
    watchers, the physics with its samples, the judgement of progress, the next observation)."""

    def __init__(
        self,
        scenario: Scenario,
        *,
        seed: int | None = None,
        planner=None,
        video=None,
        video_path=None,
        progress=None,
        watchers=(),
    ):
        """``planner``: a planner name (default: the scenario's) or a planner object.
        ``video`` (``render.VideoConfig``) with ``video_path`` records an mp4 (closed by
        :meth:`close`); ``progress(t)`` is called at every trajectory sample. ``watchers``
        (:class:`~ddm_mujoco.output.watcher.Watcher`: the live viewer, the MCAP log) see every
        cycle and sample; :meth:`close` closes them."""
        self.scenario = scenario
        self.seed = scenario.seed if seed is None else seed
        self._planner_arg = planner
        self.planner_name = (
            planner
            if isinstance(planner, str)
            else (scenario.planner if planner is None else type(planner).__name__)
        )
        self._video, self._video_path, self._progress = video, video_path, progress
        self.watchers = tuple(watchers)
        self._started = self._closed = False
        self._declare_state()

    def _declare_state(self) -> None:
        """The episode's state, every attribute of it, empty: :meth:`reset` fills it in the order
        of its phases."""
        self.model = self.info = None  # MjModel, WorldInfo
        self.destination: np.ndarray | None = None  # m
        self.straight_time = 0.0  # s, the straight line from start to destination at V
        self.route: RouteTrack | None = None  # the global path the planner follows
        self.route_margin_used: float | None = None  # m, None: no route planned on a map
        self._route_pts: np.ndarray | None = None  # the route as planned (before any replanning)
        self.footprint: Footprint | None = None
        self.planner = None
        self.period = 0.0  # s between plans
        self.physics: Physics | None = None  # None until the world is built: nothing to report
        self.mapper = None  # the mapping route (route mode ``mapping``), else None
        self._route_first: RouteTrack | None = None  # the mapping route's first plan
        self._walls: np.ndarray | None = None  # points along the prior map's walls
        self.tracker: Tracker | OracleTracker | None = None  # OracleTracker: tracking.oracle
        self.faults: SensorFaults | None = None
        self.recorder = None  # the video's VideoRecorder, or None
        self._steps = self._sub = 1  # physics steps per period, and per trajectory sample
        self._traj: list = []  # trajectory rows (see trajectory)
        self._tracks: list = []  # the movers' true centres at each row
        self.plan_ms: list = []  # per cycle
        self.grid_points: list = []  # per cycle
        self.failures = 0  # cycles the planner could not plan
        self._s_robot = 0.0  # m of route progress at the current observation
        self._s_next: float | None = None  # route progress at the end of the last step
        self.outcome: str | None = None
        self._best_left, self._best_at = 0.0, 0.0  # least route left so far (m), and when (s)
        self.reroutes = 0  # times the prior-map route was planned again from the robot
        self._rejoin_after = 0.0  # s: no new route before then
        self._t_wall = 0.0  # perf_counter at the start
        self.observation: Observation | None = None

    @classmethod
    def from_name(cls, name: str, *, overrides: dict | None = None, **kw) -> Simulation:
        """A built-in scenario (``ddm-mujoco list``), with ``--set``-style ``overrides``."""
        return cls(load_scenario(builtin_path(name), overrides), **kw)

    # -- reset: the episode built in phases ---------------------------------------------------
    def reset(self) -> Observation:
        """Build the world, plan the route, and return the first observation."""
        self._build_world()
        self._plan_route()
        self._build_planner()
        # The physics after them: a bad route, speed or planner raises before there is anything to
        # report.
        self.physics = Physics(
            self.model, self.info, np.random.default_rng(self.seed), crowd=self.scenario.crowd
        )
        self._build_perception()
        self._build_recording()
        self._start_clock()
        self.observation = self._observe()
        for watcher in self.watchers:
            watcher.start(self)
        return self.observation

    def _build_world(self) -> None:
        scenario = self.scenario
        self.model, self.info = build_world(world_of(scenario), self.seed)
        self.destination = np.array(scenario.destination, dtype=float)
        start_xy = np.array(scenario.start[:2])
        self.straight_time = float(np.hypot(*(self.destination - start_xy))) / scenario.speed

    def _plan_route(self) -> None:
        """The scenario's own route, else A* on the prior map (the widest way where the margin
        closes it), else the straight line."""
        scenario, start_xy = self.scenario, np.array(self.scenario.start[:2])
        self.route_margin_used = (
            scenario.route_margin if scenario.map is not None and scenario.route is None else None
        )
        if scenario.route is not None:
            route_pts = np.array(scenario.route, dtype=float)
        elif scenario.map is not None:
            route_pts, self.route_margin_used = plan_fitted_route(
                scenario.map,
                start_xy,
                self.destination,
                self.info.robot_radius,
                scenario.route_margin,
            )
            if self.route_margin_used < scenario.route_margin:
                print(
                    f"ddm-mujoco: {scenario.name}: route.margin {scenario.route_margin:g} m "
                    "closes the way to the destination; the route keeps "
                    f"{self.route_margin_used:.2f} m (the widest way)",
                    file=sys.stderr,
                )
        else:
            route_pts = np.array([start_xy, self.destination])
        self._route_pts = route_pts
        self.route = RouteTrack.of(route_pts)

    def _build_planner(self) -> None:
        """The planner (built for this robot unless one was handed in) and its period; a speed
        the wheels cannot drive is refused."""
        scenario, info, arg = self.scenario, self.info, self._planner_arg
        self.footprint = Footprint(info.robot_radius, info.robot_box)
        top = info.max_wheel_speed * info.wheel_radius
        if scenario.speed > top + 1e-9:
            raise ValueError(
                f"robot.speed {scenario.speed:g} m/s is more than the {scenario.robot} "
                f"robot's wheels can drive ({top:.2f} m/s: wheel speed limit "
                f"{info.max_wheel_speed:g} rad/s x wheel radius {info.wheel_radius:g} m)"
            )
        self.planner = (
            build_planner(self.planner_context()) if arg is None or isinstance(arg, str) else arg
        )
        self.period = planning_period(self.planner_name, self.planner, scenario.planner_params)

    def _build_perception(self) -> None:
        """The mapping route (its own occupancy grid), the prior map's walls, the tracker and the
        sensor faults."""
        scenario, info = self.scenario, self.info
        self.mapper = self._route_first = None
        if scenario.mapping:
            from ddm_mujoco.nav.mapping import MappingConfig, MappingRoute

            # a planner's own, if any
            lethal = getattr(self.planner, "clearance", info.robot_inscribed)
            self.mapper = MappingRoute(
                MappingConfig(lethal=lethal),
                np.array(scenario.start[:2]),
                self.destination,
                bounds=scenario.map.bounds if scenario.map is not None else None,
            )
        # Without the mapping route the prior map's walls are known (the route was planned on them):
        # the local goal is never chosen across them either.
        self._walls = (
            scenario.map.outline_points(WALL_SPACING)
            if scenario.map is not None and not scenario.mapping
            else None
        )
        self.tracker = (  # the oracle reads the obstacle scripts' true state
            OracleTracker(self.physics.scripts, scenario.tracking)
            if scenario.tracking.oracle
            else Tracker(scenario.tracking)
        )
        self.faults = (
            SensorFaults(scenario.faults, np.random.default_rng([self.seed, 1]))
            if scenario.faults.active
            else None
        )

    def _build_recording(self) -> None:
        """Physics steps per period and per trajectory sample (finer for a video or a watcher
        that asks), and the video recorder."""
        scenario, dt, video = self.scenario, self.model.opt.timestep, self._video
        self._steps = max(1, round(self.period / dt))
        sample = SAMPLE if video is None else min(SAMPLE, 1.0 / video.fps)
        sample = min([sample, *(w.sample_period for w in self.watchers if w.sample_period)])
        self._sub = max(1, round(sample / dt))
        self.recorder = None
        if video is not None:
            from ddm_mujoco.output.render import VideoRecorder

            self.recorder = VideoRecorder(
                self.model,
                self._video_path,
                video,
                route=self._route_pts,
                bounds=scenario.map.bounds if scenario.map is not None else None,
                title=f"{scenario.name} / {self.planner_name} / seed {self.seed}",
            )

    def _start_clock(self) -> None:
        self._traj, self._tracks = [], []
        self.plan_ms, self.grid_points, self.failures = [], [], 0
        self._s_robot = 0.0
        self._s_next = None  # route progress at the end of the last step (the pose has not moved)
        self.outcome = None
        self._best_left, self._best_at = self.route.length, 0.0
        self._t_wall = time.perf_counter()
        self._started, self._closed = True, False

    @property
    def done(self) -> bool:
        """Whether the episode has ended (``outcome`` says how)."""
        return self.outcome is not None

    @property
    def time(self) -> float:
        """s of simulated time."""
        return float(self.physics.time)

    def planner_context(self) -> PlannerContext:
        """What a planner for this robot is built from (after :meth:`reset` has built the world):
        the scenario's planner keys, the robot's planning radius, footprint and top speed, and a
        generator seeded by the episode."""
        scenario, info = self.scenario, self.info
        return PlannerContext(
            self.planner_name,
            info.planning_radius,
            scenario.speed,
            self.footprint,
            dict(scenario.planner_params),
            top_speed=info.max_wheel_speed * info.wheel_radius,
            rng=np.random.default_rng([self.seed, 2]),
        )

    # -- sensing --------------------------------------------------------------------------------
    def _observe(self) -> Observation:
        """Sense: a scan (with its faults), the tracker's update, the mapping route's update or
        the prior map's walls near the robot, and the route progress."""
        physics = self.physics
        pose = physics.pose()
        scan = physics.scan()
        if self.faults is not None:
            scan = self.faults.apply(scan)
        # the tracks: the tracker's, from this scan and earlier ones; the oracle's, true states
        seen = self.tracker.update(scan)
        memory, mapped, walls = self._update_map(scan, pose)
        if self._s_next is None:
            _, s_p = self.route.project(
                np.array(pose[:2]), s_min=self._s_robot - 2.0, s_max=self._s_robot + 5.0
            )
            self._s_next = float(s_p[0])
        self._s_robot, self._s_next = self._s_next, None
        self._rejoin(pose)
        forward, _, yaw_rate = physics.body_velocity()
        dest = self.destination
        return Observation(
            scan=scan,
            pose=pose,
            route=self.route,
            s_robot=self._s_robot,
            destination=(float(dest[0]), float(dest[1])),
            time=physics.time,
            velocity=(forward, yaw_rate),
            memory=memory,
            tracks=seen,
            mapped=mapped,
            walls=walls,
        )

    def _update_map(self, scan, pose):
        """(memory, mapped, walls) of the observation: in ``mapping`` mode the route replanned
        with this scan on the robot's own map and the mapped cells near it; else the prior map's
        wall points within twice the lidar's range."""
        scenario = self.scenario
        if self.mapper is None:
            if self._walls is None:
                return None, None, None
            w = self._walls
            return (
                None,
                None,
                w[np.hypot(w[:, 0] - pose[0], w[:, 1] - pose[1]) <= 2 * scenario.lidar_range],
            )
        self.route = route = self.mapper.update(scan, pose)
        self._route_first = route if self._route_first is None else self._route_first
        self._s_next = 0.0
        memory = self.mapper.occupied_points(pose, MEMORY_RADIUS, scan)
        mapped = self.mapper.occupied_points(pose, 2 * scenario.lidar_range)
        if self.recorder is not None:
            self.recorder.set_route(route.points)
        self._count_from(route)
        return memory, mapped, None

    def _count_from(self, route: RouteTrack) -> None:
        """A new route longer than the least route left so far (a detour the map found, or the
        route planned again from the robot): the stuck timer counts from it."""
        if route.length > self._best_left + PROGRESS_STEP:
            self._best_left, self._best_at = route.length, self.physics.time

    def _rejoin(self, pose) -> None:
        """The prior-map route planned again from the robot (``rejoin_route``) when a wall
        stands between the robot and its route point more than REJOIN_OFFSET m away; the stuck
        timer counts from the new route as from a detour the map found."""
        scenario, physics = self.scenario, self.physics
        if self.mapper is not None or scenario.map is None or scenario.route is not None:
            return
        if physics.time < self._rejoin_after:
            return
        xy = np.array(pose[:2])
        on = self.route.point_at(self._s_robot)
        if np.hypot(*(xy - on)) <= REJOIN_OFFSET or line_of_sight(scenario.map, xy, on):
            return
        self._rejoin_after = physics.time + REJOIN_PERIOD
        pts = rejoin_route(
            scenario.map, xy, self.destination, self.info.robot_radius + self.route_margin_used
        )
        if pts is None:
            return
        self.route = RouteTrack.of(pts)
        self.reroutes += 1
        self._s_robot = float(self.route.project(xy, s_max=REJOIN_OFFSET)[1][0])
        if self.recorder is not None:
            self.recorder.set_route(pts)
        self._count_from(self.route)

    # -- step: one cycle ------------------------------------------------------------------------
    def step(self, command, *, plan_ms: float = 0.0) -> tuple[Observation | None, StepInfo]:
        """Drive one planning period with ``command``: a :class:`Plan` (heading + speed, turned
        into wheel speeds by the Move law, or its ``command``), or a ``(v, omega)`` pair (m/s,
        rad/s). Returns the next observation (None once the episode has ended) and what happened.
        ``plan_ms``: the planner's time for this command (kept in the metrics and trajectory)."""
        if not self._started:
            raise RuntimeError("Simulation.step before reset()")
        if self.done:
            raise RuntimeError(f"the episode has ended ({self.outcome}); reset() starts a new one")
        plan, (v, w) = self._command(command, plan_ms)
        for watcher in self.watchers:
            watcher.cycle(self, self.observation, plan, (v, w), plan_ms)
        self.physics.set_unicycle(v, w)
        self._advance(plan)
        if self.outcome is None:
            self._judge_progress()
        self.observation = None if self.done else self._observe()
        return self.observation, StepInfo(
            time=float(self.physics.time),
            command=(v, w),
            collisions=self.physics.monitor.count,
            outcome=self.outcome,
        )

    def _command(self, command, plan_ms: float) -> tuple[Plan, tuple[float, float]]:
        """Move: the plan (a ``(v, omega)`` pair becomes one) and its wheel command; the plan's
        time, grid size and failure are recorded and its kept-out spot goes to the map."""
        self.plan_ms.append(plan_ms)
        if not isinstance(command, Plan):
            v, w = (float(c) for c in command)
            self.grid_points.append(0)
            return Plan(heading=None, speed=abs(v), command=(v, w)), (v, w)
        plan, obs = command, self.observation
        self.grid_points.append(len(plan.grid))
        self.failures += int(plan.failed)
        if plan.keepout is not None and self.mapper is not None:
            self.mapper.keep_out(plan.keepout[:2], plan.keepout[2])
        if plan.command is not None:
            v, w = plan.command
        else:  # with no heading the robot turns toward the route ahead
            v, w = heading_to_unicycle(
                plan.heading, obs.pose[2], plan.speed, fallback_heading=route_heading(obs)
            )
        return plan, (float(v), float(w))

    def _advance(self, plan: Plan) -> None:
        """The physics for one period in sample-sized batches: a trajectory row, the watchers,
        the video and the goal and time limit at each sample."""
        physics, scenario, info, recorder = self.physics, self.scenario, self.info, self.recorder
        goal = plan.goal if plan.goal is not None else (np.nan, np.nan)
        wheels = physics.data.ctrl[info.left_motor], physics.data.ctrl[info.right_motor]
        hits = (
            scan_points(self.observation.scan)
            if recorder is not None and recorder.config.lidar_hits
            else None
        )
        for k in range(0, self._steps, self._sub):
            physics.step(min(self._sub, self._steps - k))
            x, y, yaw = physics.pose()
            self._traj.append(
                (physics.time, x, y, yaw, *wheels, goal[0], goal[1], self.plan_ms[-1])
            )
            self._tracks.append(physics.mover_positions().copy())
            for watcher in self.watchers:
                watcher.sample(self, physics.time, (x, y, yaw))
            if recorder is not None:
                status = f"{self.planner_name}: {physics.monitor.count} collisions"
                recorder.maybe_frame(
                    physics.data, (x, y, yaw), plan, hits, status, tracks=self.observation.tracks
                )
            if self._progress is not None:
                self._progress(physics.time)
            if (
                np.hypot(x - self.destination[0], y - self.destination[1])
                <= scenario.goal_tolerance
            ):
                self.outcome = "success"
                return
            if physics.time >= scenario.time_limit - 1e-9:
                self.outcome = "timeout"
                return

    def _judge_progress(self) -> None:
        """The stuck timer: the episode ends as ``stuck`` after ``stuck_time`` s without
        PROGRESS_STEP m less route to go."""
        physics, route = self.physics, self.route
        _, s_now = route.project(
            np.array(physics.pose()[:2]), s_min=self._s_robot - 2.0, s_max=self._s_robot + 5.0
        )
        self._s_next = float(s_now[0])
        left = route.length - self._s_next
        if left < self._best_left - PROGRESS_STEP:
            self._best_left, self._best_at = left, physics.time
        elif physics.time - self._best_at > self.scenario.stuck_time:
            self.outcome = "stuck"

    def close(self) -> None:
        """Close the video file (if any) and the watchers; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            if self.recorder is not None:
                self.recorder.close()
        finally:
            for watcher in self.watchers:
                watcher.close()

    # -- results --------------------------------------------------------------------------------
    @property
    def trajectory(self) -> np.ndarray:
        """(N, 9): t, x, y, yaw, wheel_l, wheel_r, goal_x, goal_y, plan_ms per sample."""
        return np.array(self._traj, dtype=float)

    def metrics(
        self, *, interrupted: bool = False, error: str | None = None, stopped: str | None = None
    ) -> dict:
        """The episode's metrics (``metrics.json``); ``interrupted``: it stopped before its end
        (Ctrl-C, ``error``, or the user's request ``stopped``), marked incomplete."""
        physics = self.physics
        wall = time.perf_counter() - self._t_wall
        self._ensure_sample()
        traj = self.trajectory
        outcome = "incomplete" if interrupted else self.outcome
        reached = outcome == "success"
        if physics.monitor.count and not interrupted:
            outcome = "collision"
        return {
            "scenario": self.scenario.name,
            "planner": self.planner_name,
            "seed": self.seed,
            "outcome": outcome,
            "success": outcome == "success",
            "reached_goal": reached,
            "collisions": physics.monitor.count,
            "collision_events": [e.to_dict() for e in physics.monitor.events],
            "time_to_goal": float(physics.time) if reached else None,
            **self._path_metrics(traj),
            **self._mover_metrics(),
            # time to goal over the straight line's time at V (None: not reached)
            "time_ratio": float(physics.time) / self.straight_time
            if reached and self.straight_time > 0
            else None,
            **self._cycle_metrics(wall),
            **self._health_metrics(traj),
            "complete": not interrupted,
            "error": error,
            "stopped": stopped,  # why the user ended it early (the viewer's window closed), or None
        }

    def _health_metrics(self, traj: np.ndarray) -> dict:
        """Video frames written, the sensor faults injected, and whether the state went NaN."""
        faults = self.faults
        return {
            "video_frames": self.recorder.frames if self.recorder is not None else 0,
            "sensor_faults": None
            if faults is None
            else {"corrupted_readings": faults.corrupted, "frozen_cycles": faults.frozen_cycles},
            "nan_in_state": bool(
                not np.all(np.isfinite(self.physics.data.qpos))
                or not np.all(np.isfinite(traj[:, :6]))
            ),
        }

    def _path_metrics(self, traj: np.ndarray) -> dict:
        """The path against the route (in ``mapping`` mode the first one, planned on the first
        scan) and the static clearance."""
        route = (
            self._route_first
            if self.mapper is not None and self._route_first is not None
            else RouteTrack.of(self._route_pts)
        )
        d_route, _ = route.project(traj[:, 1:3])
        monitor = self.physics.monitor
        return {
            # m beyond the robot radius the route keeps (less than route.margin where that closed
            # the way; None: no route planned on a map)
            "route_margin_used": self.route_margin_used,
            "path_length": path_length(traj[:, 1:3]),
            "route_length": route.length,
            "min_clearance": float(monitor.min_clearance)
            if np.isfinite(monitor.min_clearance)
            else None,
            "max_route_deviation": float(d_route.max()),
            "reroutes": self.reroutes,  # times the prior-map route was planned again from the robot
        }

    def _mover_metrics(self) -> dict:
        """Moving obstacles alone (as CrowdNav reports them): least clearance, seconds closer than
        physics.NEAR_MOVER to one, and CrowdNav's discomfort: the share of the episode spent
        closer than physics.DISCOMFORT (surface to surface)."""
        physics = self.physics
        return {
            "min_mover_clearance": float(physics.min_mover_clearance)
            if np.isfinite(physics.min_mover_clearance)
            else None,
            "time_near_movers": float(physics.time_near_movers),
            "discomfort_frequency": float(physics.discomfort_time / physics.time)
            if physics.time > 0
            else 0.0,
        }

    def _cycle_metrics(self, wall: float) -> dict:
        """Planning times, grid sizes, failures and cycles; simulated and wall time."""
        pm = np.array(self.plan_ms or [0.0])
        grid_n = self.grid_points or [0]
        sim_time = float(self.physics.time)
        return {
            "plan_time_ms": {
                "p50": float(np.percentile(pm, 50)),
                "p95": float(np.percentile(pm, 95)),
                "max": float(pm.max()),
            },
            "grid_points": {"mean": float(np.mean(grid_n)), "max": int(np.max(grid_n))},
            "planner_failures": self.failures,
            "cycles": len(self.plan_ms) or 1,
            "planning_period": self.period,
            "sim_time": sim_time,
            "wall_time": wall,
            "real_time_factor": sim_time / wall if wall > 0 else None,
        }

    def _ensure_sample(self) -> None:
        if not self._traj:  # stopped before the first sample
            x, y, yaw = self.physics.pose()
            self._traj.append((self.physics.time, x, y, yaw, 0.0, 0.0, np.nan, np.nan, 0.0))
            self._tracks.append(self.physics.mover_positions().copy())

    @property
    def obstacle_tracks(self) -> np.ndarray:
        """(N, K, 2) moving obstacle centres at the trajectory's times (ground truth)."""
        return np.array(self._tracks).reshape(len(self._tracks), -1, 2)

    @property
    def route_points(self) -> np.ndarray:
        """The global path: the planned one, or in ``mapping`` mode the last one planned."""
        return self.route.points if self.mapper is not None else self._route_pts


# -- an episode to its end ---------------------------------------------------------------------
@dataclass
class Episode:
    """What :func:`run_episode` returns: the metrics, the trajectory, the route and the movers."""

    metrics: dict
    trajectory: np.ndarray  # (N, 9): t, x, y, yaw, wheel_l, wheel_r, goal_x, goal_y, plan_ms
    route: np.ndarray
    obstacle_tracks: np.ndarray  # (N, K, 2) moving obstacle centres at trajectory times
    plans: list = field(default_factory=list)  # (time, Plan) per cycle when keep_plans
    tracks: list = field(default_factory=list)  # (time, tracks) per cycle when keep_plans


def run_episode(
    scenario: Scenario,
    *,
    seed: int | None = None,
    planner: str | None = None,
    keep_plans: bool = False,
    on_cycle=None,
    progress=None,
    video=None,
    video_path=None,
    watchers=(),
) -> Episode:
    """Run one episode: :class:`~ddm_mujoco.simulation.Simulation` stepped with its planner's
    plans, each timed. ``video`` (a ``render.VideoConfig``) with ``video_path`` records an mp4;
    without them nothing touches OpenGL. An exception or Ctrl-C still closes the video file and
    returns what was simulated, marked incomplete; so does a watcher's
    :class:`~ddm_mujoco.output.watcher.EpisodeStopped` (the viewer's window closed), with its
    reason in the metrics' ``stopped``. ``on_cycle(physics, plan)`` is called after every plan,
    before the robot moves; ``watchers`` go to the :class:`Simulation`."""
    sim = Simulation(
        scenario,
        seed=seed,
        planner=planner,
        video=video,
        video_path=video_path,
        progress=progress,
        watchers=watchers,
    )
    plans, track_log = [], []
    try:
        interrupted, crash, stopped = _run_to_end(sim, keep_plans, on_cycle, plans, track_log)
    finally:
        sim.close()
    metrics = sim.metrics(interrupted=interrupted, error=crash, stopped=stopped)
    return Episode(metrics, sim.trajectory, sim.route_points, sim.obstacle_tracks, plans, track_log)


def _run_to_end(sim: Simulation, keep_plans: bool, on_cycle, plans: list, track_log: list):
    """Drive ``sim`` to its end; (interrupted, the crash's message, why the user stopped it).
    What stops it before the world exists (a bad route, a viewer that cannot start) is raised."""
    try:
        with interrupts.remembered() as ctrl_c:
            _drive(sim, keep_plans, on_cycle, plans, track_log, ctrl_c)
    except WatcherError:  # a viewer or log that could not start: nothing ran
        raise
    except (EpisodeStopped, KeyboardInterrupt, Exception) as e:
        if sim.physics is None:  # before the world existed: nothing to report
            raise
        if isinstance(e, EpisodeStopped):  # the user ended it (closed the viewer)
            return True, None, str(e) or "stopped"
        if isinstance(e, KeyboardInterrupt):  # Ctrl-C: what was simulated, marked incomplete
            return True, None, None
        return True, f"{type(e).__name__}: {e}", None  # a crash: the same, with the error
    return False, None, None


def _drive(
    sim: Simulation, keep_plans: bool, on_cycle, plans: list, track_log: list, ctrl_c
) -> None:
    """Reset ``sim`` and step it with its planner's timed plans to the episode's end; a Ctrl-C
    that a library swallowed (``ctrl_c()`` true) is raised again at the next cycle, and one that
    came out of ``plan()`` as another exception is the Ctrl-C, not a planner crash."""
    obs = sim.reset()
    planner = sim.planner
    while obs is not None:
        if ctrl_c():
            raise KeyboardInterrupt
        t0 = time.perf_counter()
        try:
            plan = planner.plan(obs)
        except Exception as e:
            if ctrl_c():  # a Ctrl-C inside plan() that a compiled call turned into another error
                raise KeyboardInterrupt from e
            raise PlannerCrashed(
                f"planner {sim.planner_name!r} raised in plan() at t = {obs.time:.2f} s: "
                f"{type(e).__name__}: {e}"
            ) from e
        ms = 1e3 * (time.perf_counter() - t0)
        if keep_plans:
            plans.append((obs.time, plan))
            track_log.append((obs.time, obs.tracks))
        if on_cycle is not None:
            on_cycle(sim.physics, plan)
        obs, _ = sim.step(plan, plan_ms=ms)
