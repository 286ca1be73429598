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
from ddm_mujoco.nav.planners import Observation, Plan, heading_to_unicycle, make_planner, planning_period
from ddm_mujoco.nav.planners.base import PlannerCrashed, route_heading
from ddm_mujoco.nav.planners.guard import Footprint
from ddm_mujoco.nav.planners.plugins import PlannerContext
from ddm_mujoco.nav.route import path_length, plan_fitted_route
from ddm_mujoco.nav.tracking import Tracker
from ddm_mujoco.output.watcher import EpisodeStopped, WatcherError
from ddm_mujoco.scenario import Scenario, builtin_path, load_scenario
from ddm_mujoco.world.build import LidarConfig, WorldSpec, build_world
from ddm_mujoco.world.faults import SensorFaults
from ddm_mujoco.world.physics import Physics

SAMPLE = 0.05  # s between trajectory samples and goal checks
PROGRESS_STEP = 0.5  # m of route progress that resets the stuck timer
WALL_SPACING = 0.1  # m between the points that stand for the prior map's walls (local goal sight test)
MEMORY_RADIUS = 3.0  # m, mapped obstacles this close to the robot are passed to the planner


def world_of(sc: Scenario) -> WorldSpec:
    return WorldSpec(map=sc.map, start=sc.start, obstacles=sc.obstacles, timestep=sc.timestep,
                     lidar=LidarConfig(beams=sc.lidar_beams, fov=sc.lidar_fov, range=sc.lidar_range),
                     robot=sc.robot)


@dataclass(frozen=True)
class StepInfo:
    """What one step did."""

    time: float  # s of simulated time at its end
    command: tuple[float, float]  # (v m/s, omega rad/s) the wheels were driven with
    collisions: int  # collision events so far
    outcome: str | None  # "success", "timeout", "stuck" once the episode has ended, else None


class Simulation:
    """One episode of a scenario, stepped one planning period at a time."""

    def __init__(self, scenario: Scenario, *, seed: int | None = None, planner=None, video=None,
                 video_path=None, progress=None, watchers=()):
        """``planner``: a planner name (default: the scenario's) or a planner object.
        ``video`` (``render.VideoConfig``) with ``video_path`` records an mp4 (closed by
        :meth:`close`); ``progress(t)`` is called at every trajectory sample. ``watchers``
        (:class:`~ddm_mujoco.output.watcher.Watcher`: the live viewer, the MCAP log) see every
        cycle and sample; :meth:`close` closes them."""
        self.scenario = scenario
        self.seed = scenario.seed if seed is None else seed
        self._planner_arg = planner
        self.planner_name = planner if isinstance(planner, str) else (
            scenario.planner if planner is None else type(planner).__name__)
        self._video, self._video_path, self._progress = video, video_path, progress
        self.watchers = tuple(watchers)
        self._started = self._closed = False

    @classmethod
    def from_name(cls, name: str, *, overrides: dict | None = None, **kw) -> Simulation:
        """A built-in scenario (``ddm-mujoco list``), with ``--set``-style ``overrides``."""
        return cls(load_scenario(builtin_path(name), overrides), **kw)

    # -- the episode ------------------------------------------------------------------------
    def reset(self) -> Observation:
        """Build the world, plan the route, and return the first observation."""
        sc, seed = self.scenario, self.seed
        self.route_margin_used = sc.route_margin if sc.map is not None and sc.route is None else None
        model, info = build_world(world_of(sc), seed)
        self.model, self.info = model, info
        start_xy = np.array(sc.start[:2])
        self.destination = dest = np.array(sc.destination, dtype=float)
        self.straight_time = float(np.hypot(*(dest - start_xy))) / sc.speed  # s, the straight line at V
        if sc.route is not None:
            route_pts = np.array(sc.route, dtype=float)
        elif sc.map is not None:
            route_pts, self.route_margin_used = plan_fitted_route(sc.map, start_xy, dest, info.robot_radius,
                                                                  sc.route_margin)
            if self.route_margin_used < sc.route_margin:
                print(f"ddm-mujoco: {sc.name}: route.margin {sc.route_margin:g} m closes the way to the "
                      f"destination; the route keeps {self.route_margin_used:.2f} m (the widest way)",
                      file=sys.stderr)
        else:
            route_pts = np.array([start_xy, dest])
        self._route_pts = route_pts
        self.route = RouteTrack.of(route_pts)
        arg = self._planner_arg
        self.footprint = Footprint(info.robot_radius, info.robot_box)
        top = info.max_wheel_speed * info.wheel_radius
        if sc.speed > top + 1e-9:
            raise ValueError(f"robot.speed {sc.speed:g} m/s is more than the {sc.robot} "
                             f"robot's wheels can drive ({top:.2f} m/s: wheel speed limit "
                             f"{info.max_wheel_speed:g} rad/s x wheel radius {info.wheel_radius:g} m)")
        self.planner = make_planner(self.planner_name, sc.planner_params, info.planning_radius, sc.speed,
                                    footprint=self.footprint, top_speed=top,
                                    rng=np.random.default_rng([seed, 2])) \
            if arg is None or isinstance(arg, str) else arg
        # The physics last: a bad route, speed or planner raises before there is anything to report.
        self.physics = Physics(model, info, np.random.default_rng(seed), crowd=sc.crowd)
        self.mapper = self._route_first = None
        if sc.mapping:
            from ddm_mujoco.nav.mapping import MappingConfig, MappingRoute

            lethal = getattr(self.planner, "clearance", info.robot_inscribed)
            self.mapper = MappingRoute(MappingConfig(lethal=lethal), start_xy, dest,
                                       bounds=sc.map.bounds if sc.map is not None else None)
        # Without the mapping route the prior map's walls are known (the route was planned on them):
        # the local goal is never chosen across them either.
        self._walls = sc.map.outline_points(WALL_SPACING) if sc.map is not None and not sc.mapping else None
        self.tracker = Tracker(sc.tracking)
        self.faults = SensorFaults(sc.faults, np.random.default_rng([seed, 1])) if sc.faults.active else None
        self.period = planning_period(self.planner_name, self.planner, sc.planner_params)
        dt = model.opt.timestep
        self._steps = max(1, round(self.period / dt))
        video = self._video
        sample = SAMPLE if video is None else min(SAMPLE, 1.0 / video.fps)
        sample = min([sample, *(w.sample_period for w in self.watchers if w.sample_period)])
        self._sub = max(1, round(sample / dt))
        self.recorder = None
        if video is not None:
            from ddm_mujoco.output.render import VideoRecorder

            self.recorder = VideoRecorder(model, self._video_path, video, route=route_pts,
                                          bounds=sc.map.bounds if sc.map is not None else None,
                                          title=f"{sc.name} / {self.planner_name} / seed {seed}")
        self._traj, self._tracks = [], []
        self.plan_ms, self.grid_points, self.failures = [], [], 0
        self._s_robot = 0.0
        self._s_next = None  # route progress at the end of the last step (the pose has not moved)
        self.outcome = None
        self._best_left, self._best_at = self.route.length, 0.0  # least route left so far, and when
        self._t_wall = time.perf_counter()
        self._started, self._closed = True, False
        self.observation = self._observe()
        for watcher in self.watchers:
            watcher.start(self)
        return self.observation

    @property
    def done(self) -> bool:
        return self.outcome is not None

    @property
    def time(self) -> float:
        return float(self.physics.time)

    def planner_context(self) -> PlannerContext:
        """What a plug-in planner for this robot is built from (after :meth:`reset`)."""
        sc = self.scenario
        return PlannerContext(self.planner_name, self.info.planning_radius, sc.speed, self.footprint,
                              dict(sc.planner_params))

    def _observe(self) -> Observation:
        ph, sc = self.physics, self.scenario
        pose = ph.pose()
        scan = ph.scan()
        if self.faults is not None:
            scan = self.faults.apply(scan)
        seen = self.tracker.update(scan)  # perception: from this scan and earlier ones only
        memory = mapped = walls = None
        if self.mapper is not None:  # a new route from the robot, on the map with this scan in it
            self.route = route = self.mapper.update(scan, pose)
            self._route_first = route if self._route_first is None else self._route_first
            self._s_next = 0.0
            memory = self.mapper.occupied_points(pose, MEMORY_RADIUS, scan)
            mapped = self.mapper.occupied_points(pose, 2 * sc.lidar_range)
            if self.recorder is not None:
                self.recorder.set_route(route.points)
            if route.length > self._best_left + PROGRESS_STEP:  # the map found a detour: new count
                self._best_left, self._best_at = route.length, ph.time
        elif self._walls is not None:
            w = self._walls
            walls = w[np.hypot(w[:, 0] - pose[0], w[:, 1] - pose[1]) <= 2 * sc.lidar_range]
        if self._s_next is None:
            _, s_p = self.route.project(np.array(pose[:2]), s_min=self._s_robot - 2.0,
                                        s_max=self._s_robot + 5.0)
            self._s_next = float(s_p[0])
        self._s_robot, self._s_next = self._s_next, None
        fwd, _, yaw_rate = ph.body_velocity()
        dest = self.destination
        return Observation(scan, pose, self.route, self._s_robot, (float(dest[0]), float(dest[1])),
                           ph.time, (fwd, yaw_rate), memory, seen, mapped, walls)

    def step(self, command, *, plan_ms: float = 0.0) -> tuple[Observation | None, StepInfo]:
        """Drive one planning period with ``command``: a :class:`Plan` (heading + speed, turned
        into wheel speeds by the Move law, or its ``command``), or a ``(v, omega)`` pair (m/s,
        rad/s). Returns the next observation (None once the episode has ended) and what happened.
        ``plan_ms``: the planner's time for this command (kept in the metrics and trajectory)."""
        if not self._started:
            raise RuntimeError("Simulation.step before reset()")
        if self.done:
            raise RuntimeError(f"the episode has ended ({self.outcome}); reset() starts a new one")
        ph, sc, obs = self.physics, self.scenario, self.observation
        if isinstance(command, Plan):
            p = command
            self.plan_ms.append(plan_ms)
            self.grid_points.append(len(p.grid))
            self.failures += int(p.failed)
            if p.keepout is not None and self.mapper is not None:
                self.mapper.keep_out(p.keepout[:2], p.keepout[2])
            if p.command is not None:
                v, w = p.command
            else:  # with no heading the robot turns toward the route ahead
                v, w = heading_to_unicycle(p.heading, obs.pose[2], p.speed,
                                           fallback_heading=route_heading(obs))
        else:
            v, w = (float(c) for c in command)
            p = Plan(heading=None, speed=abs(v), command=(v, w))
            self.plan_ms.append(plan_ms)
            self.grid_points.append(0)
        goal = p.goal if p.goal is not None else (np.nan, np.nan)
        for watcher in self.watchers:
            watcher.cycle(self, obs, p, (float(v), float(w)), plan_ms)
        ph.set_unicycle(v, w)
        info = self.info
        wl, wr = ph.data.ctrl[info.left_motor], ph.data.ctrl[info.right_motor]
        rec = self.recorder
        hits = scan_points(obs.scan) if rec is not None and rec.config.lidar_hits else None
        dest = self.destination
        steps, sub = self._steps, self._sub
        for k in range(0, steps, sub):
            ph.step(min(sub, steps - k))
            x, y, yaw = ph.pose()
            self._traj.append((ph.time, x, y, yaw, wl, wr, goal[0], goal[1], self.plan_ms[-1]))
            self._tracks.append(ph.mover_positions().copy())
            for watcher in self.watchers:
                watcher.sample(self, ph.time, (x, y, yaw))
            if rec is not None:
                status = f"{self.planner_name}: {ph.monitor.count} collisions"
                rec.maybe_frame(ph.data, (x, y, yaw), p, hits, status, tracks=obs.tracks)
            if self._progress is not None:
                self._progress(ph.time)
            if np.hypot(x - dest[0], y - dest[1]) <= sc.goal_tolerance:
                self.outcome = "success"
                break
            if ph.time >= sc.time_limit - 1e-9:
                self.outcome = "timeout"
                break
        if self.outcome is None:
            route = self.route
            _, s_now = route.project(np.array(ph.pose()[:2]), s_min=self._s_robot - 2.0,
                                     s_max=self._s_robot + 5.0)
            self._s_next = float(s_now[0])
            left = route.length - self._s_next
            if left < self._best_left - PROGRESS_STEP:
                self._best_left, self._best_at = left, ph.time
            elif ph.time - self._best_at > sc.stuck_time:
                self.outcome = "stuck"
        self.observation = None if self.done else self._observe()
        return self.observation, StepInfo(float(ph.time), (float(v), float(w)), ph.monitor.count,
                                          self.outcome)

    def close(self) -> None:
        """Close the video file (if any) and the watchers; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            if getattr(self, "recorder", None) is not None:
                self.recorder.close()
        finally:
            for watcher in self.watchers:
                watcher.close()

    # -- results ----------------------------------------------------------------------------
    @property
    def trajectory(self) -> np.ndarray:
        """(N, 9): t, x, y, yaw, wheel_l, wheel_r, goal_x, goal_y, plan_ms per sample."""
        return np.array(self._traj, dtype=float)

    def metrics(self, *, interrupted: bool = False, error: str | None = None,
                stopped: str | None = None) -> dict:
        """The episode's metrics (``metrics.json``); ``interrupted``: it stopped before its end
        (Ctrl-C, ``error``, or the user's request ``stopped``), marked incomplete."""
        ph, sc = self.physics, self.scenario
        wall = time.perf_counter() - self._t_wall
        self._ensure_sample()
        traj_a = self.trajectory
        mon = ph.monitor
        outcome = "incomplete" if interrupted else self.outcome
        reached = outcome == "success"
        if mon.count and not interrupted:
            outcome = "collision"
        # Against the route (in ``mapping`` mode the first one, planned on the first scan).
        route_m = self.route
        if self.mapper is not None and self._route_first is not None:
            route_m = self._route_first
        d_route, _ = route_m.project(traj_a[:, 1:3])
        pm = np.array(self.plan_ms or [0.0])
        grid_n = self.grid_points or [0]
        faults = self.faults
        return {
            "scenario": sc.name,
            "planner": self.planner_name,
            "seed": self.seed,
            "outcome": outcome,
            "success": outcome == "success",
            "reached_goal": reached,
            "collisions": mon.count,
            "collision_events": [e.to_dict() for e in mon.events],
            "time_to_goal": float(ph.time) if reached else None,
            # m beyond the robot radius the route keeps (less than route.margin where that closed
            # the way; None: no route planned on a map)
            "route_margin_used": self.route_margin_used,
            "path_length": path_length(traj_a[:, 1:3]),
            "route_length": route_m.length,
            "min_clearance": float(mon.min_clearance) if np.isfinite(mon.min_clearance) else None,
            "max_route_deviation": float(d_route.max()),
            # Moving obstacles alone (as CrowdNav reports them): least clearance, and seconds spent
            # closer than physics.NEAR_MOVER to one.
            "min_mover_clearance": float(ph.min_mover_clearance) if np.isfinite(ph.min_mover_clearance)
            else None,
            "time_near_movers": float(ph.time_near_movers),
            # CrowdNav's discomfort: the share of the episode spent closer than physics.DISCOMFORT
            # (surface to surface) to a moving obstacle
            "discomfort_frequency": float(ph.discomfort_time / ph.time) if ph.time > 0 else 0.0,
            # time to goal over the straight line's time at V (None: not reached)
            "time_ratio": (float(ph.time) / self.straight_time) if reached and self.straight_time > 0
            else None,
            "plan_time_ms": {"p50": float(np.percentile(pm, 50)), "p95": float(np.percentile(pm, 95)),
                             "max": float(pm.max())},
            "grid_points": {"mean": float(np.mean(grid_n)), "max": int(np.max(grid_n))},
            "planner_failures": self.failures,
            "cycles": len(self.plan_ms) or 1,
            "planning_period": self.period,
            "sim_time": float(ph.time),
            "wall_time": wall,
            "real_time_factor": float(ph.time) / wall if wall > 0 else None,
            "video_frames": self.recorder.frames if self.recorder is not None else 0,
            "sensor_faults": {"corrupted_readings": faults.corrupted, "frozen_cycles": faults.frozen_cycles}
            if faults is not None else None,
            "nan_in_state": bool(not np.all(np.isfinite(ph.data.qpos))
                                 or not np.all(np.isfinite(traj_a[:, :6]))),
            "complete": not interrupted,
            "error": error,
            "stopped": stopped,  # why the user ended it early (the viewer's window closed), or None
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
    metrics: dict
    trajectory: np.ndarray  # (N, 9): t, x, y, yaw, wheel_l, wheel_r, goal_x, goal_y, plan_ms
    route: np.ndarray
    obstacle_tracks: np.ndarray  # (N, K, 2) moving obstacle centres at trajectory times
    plans: list = field(default_factory=list)  # (time, Plan) per cycle when keep_plans
    tracks: list = field(default_factory=list)  # (time, tracks) per cycle when keep_plans


def run_episode(sc: Scenario, *, seed: int | None = None, planner: str | None = None,
                keep_plans: bool = False, on_cycle=None, progress=None, video=None,
                video_path=None, watchers=()) -> Episode:
    """Run one episode: :class:`~ddm_mujoco.simulation.Simulation` stepped with its planner's
    plans, each timed. ``video`` (a ``render.VideoConfig``) with ``video_path`` records an mp4;
    without them nothing touches OpenGL. An exception or Ctrl-C still closes the video file and
    returns what was simulated, marked incomplete; so does a watcher's
    :class:`~ddm_mujoco.output.watcher.EpisodeStopped` (the viewer's window closed), with its
    reason in the metrics' ``stopped``. ``on_cycle(physics, plan)`` is called after every plan,
    before the robot moves; ``watchers`` go to the :class:`Simulation`."""
    sim = Simulation(sc, seed=seed, planner=planner, video=video, video_path=video_path,
                     progress=progress, watchers=watchers)
    plans, track_log = [], []
    interrupted, crash, stopped = False, None, None
    try:
        with interrupts.remembered() as ctrl_c:
            _drive(sim, keep_plans, on_cycle, plans, track_log, ctrl_c)
    except EpisodeStopped as e:  # the user ended it (closed the viewer)
        if not hasattr(sim, "physics"):
            raise
        interrupted, stopped = True, str(e) or "stopped"
    except WatcherError:  # a viewer or log that could not start: nothing ran
        raise
    except KeyboardInterrupt:  # Ctrl-C: stop here and report what was simulated, marked incomplete
        if not hasattr(sim, "physics"):
            raise
        interrupted = True
    except Exception as e:  # a crash: the same, with the error on record
        if not hasattr(sim, "physics"):  # before the world existed (a bad route): nothing to report
            raise
        interrupted = True
        crash = f"{type(e).__name__}: {e}"
    finally:
        sim.close()
    metrics = sim.metrics(interrupted=interrupted, error=crash, stopped=stopped)
    return Episode(metrics, sim.trajectory, sim.route_points, sim.obstacle_tracks, plans, track_log)


def _drive(sim: Simulation, keep_plans: bool, on_cycle, plans: list, track_log: list, ctrl_c) -> None:
    """Reset ``sim`` and step it with its planner's timed plans to the episode's end; a Ctrl-C
    that a library swallowed (``ctrl_c()`` true) is raised again at the next cycle."""
    obs = sim.reset()
    pl = sim.planner
    while obs is not None:
        if ctrl_c():
            raise KeyboardInterrupt
        t0 = time.perf_counter()
        try:
            p = pl.plan(obs)
        except Exception as e:
            raise PlannerCrashed(f"planner {sim.planner_name!r} raised in plan() at t = {obs.time:.2f} s: "
                                 f"{type(e).__name__}: {e}") from e
        ms = 1e3 * (time.perf_counter() - t0)
        if keep_plans:
            plans.append((obs.time, p))
            track_log.append((obs.time, obs.tracks))
        if on_cycle is not None:
            on_cycle(sim.physics, p)
        obs, _ = sim.step(p, plan_ms=ms)
