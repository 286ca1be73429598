"""The closed loop (the paper's Fig. 1): Route once; then every sample time T: Sensors -> Grid &
Goal -> Diffusion Maps -> Path Finder -> Move, the robot driven by its wheel motors for T of
physics time."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .faults import SensorFaults
from .localgrid import RouteTrack, scan_points
from .physics import Physics
from .planners import Observation, Plan, heading_to_unicycle, make_planner, planning_period
from .planners.base import route_heading
from .planners.guard import Footprint
from .route import path_length, plan_route
from .scenario import Scenario
from .tracking import Tracker
from .world import LidarConfig, WorldSpec, build_world

SAMPLE = 0.05  # s between trajectory samples and goal checks
PROGRESS_STEP = 0.5  # m of route progress that resets the stuck timer
MEMORY_RADIUS = 3.0  # m, mapped obstacles this close to the robot are passed to the planner


@dataclass
class Episode:
    metrics: dict
    trajectory: np.ndarray  # (N, 9): t, x, y, yaw, wheel_l, wheel_r, goal_x, goal_y, plan_ms
    route: np.ndarray
    obstacle_tracks: np.ndarray  # (N, K, 2) moving obstacle centres at trajectory times
    plans: list = field(default_factory=list)  # (time, Plan) per cycle when keep_plans
    tracks: list = field(default_factory=list)  # (time, tracks) per cycle when keep_plans


def world_of(sc: Scenario) -> WorldSpec:
    return WorldSpec(map=sc.map, start=sc.start, obstacles=sc.obstacles, timestep=sc.timestep,
                     lidar=LidarConfig(beams=sc.lidar_beams, fov=sc.lidar_fov, range=sc.lidar_range),
                     robot=sc.robot)


def run_episode(sc: Scenario, *, seed: int | None = None, planner: str | None = None,
                keep_plans: bool = False, on_cycle=None, progress=None, video=None,
                video_path=None) -> Episode:
    """Run one episode. ``video`` (a ``render.VideoConfig``) with ``video_path`` records an mp4;
    without them nothing touches OpenGL. An exception or Ctrl-C still closes the video file."""
    seed = sc.seed if seed is None else seed
    pname = planner or sc.planner
    model, info = build_world(world_of(sc), seed)
    ph = Physics(model, info, np.random.default_rng(seed))
    start_xy = np.array(sc.start[:2])
    dest = np.array(sc.destination, dtype=float)
    if sc.route is not None:
        route_pts = np.array(sc.route, dtype=float)
    elif sc.map is not None:
        route_pts = plan_route(sc.map, start_xy, dest, info.robot_radius + sc.route_margin)
    else:
        route_pts = np.array([start_xy, dest])
    route = RouteTrack.of(route_pts)
    pl = make_planner(pname, sc.planner_params, info.planning_radius, sc.speed,
                      footprint=Footprint(info.robot_radius, info.robot_box))
    mapper = route_first = None
    if sc.mapping:
        from .mapping import MappingConfig, MappingRoute

        mapper = MappingRoute(MappingConfig(lethal=getattr(pl, "clearance", info.robot_inscribed)),
                              start_xy, dest, bounds=sc.map.bounds if sc.map is not None else None)
    tracker = Tracker(sc.tracking)
    faults = SensorFaults(sc.faults, np.random.default_rng([seed, 1])) if sc.faults.active else None
    period = planning_period(pname, pl, sc.planner_params)
    dt = model.opt.timestep
    steps = max(1, round(period / dt))
    sample = SAMPLE if video is None else min(SAMPLE, 1.0 / video.fps)
    sub = max(1, round(sample / dt))
    rec = None
    if video is not None:
        from .render import VideoRecorder

        rec = VideoRecorder(model, video_path, video, route=route_pts,
                            bounds=sc.map.bounds if sc.map is not None else None,
                            title=f"{sc.name} / {pname} / seed {seed}")
    traj, tracks, plan_ms, grid_n, plans, track_log = [], [], [], [], [], []
    failures = 0
    s_robot = 0.0
    s_next = None  # route progress at the end of the last cycle (the pose has not moved since)
    outcome = None
    best_left, best_at = route.length, 0.0  # least route length left so far, and when
    t_wall = time.perf_counter()
    interrupted = False
    crash = None
    try:
        while outcome is None:
            pose = ph.pose()
            scan = ph.scan()
            if faults is not None:
                scan = faults.apply(scan)
            seen = tracker.update(scan)  # perception: from this scan and earlier ones only
            memory = None
            if mapper is not None:  # a new route from the robot, on the map with this scan in it
                route = mapper.update(scan, pose)
                route_first = route if route_first is None else route_first
                s_next = 0.0
                memory = mapper.occupied_points(pose, MEMORY_RADIUS, scan)
                if rec is not None:
                    rec.set_route(route.points)
                if route.length > best_left + PROGRESS_STEP:  # the map found a detour: new count
                    best_left, best_at = route.length, ph.time
            if s_next is None:
                _, s_p = route.project(np.array(pose[:2]), s_min=s_robot - 2.0, s_max=s_robot + 5.0)
                s_next = float(s_p[0])
            s_robot, s_next = s_next, None
            fwd, _, yaw_rate = ph.body_velocity()
            obs = Observation(scan, pose, route, s_robot, (float(dest[0]), float(dest[1])), ph.time,
                              (fwd, yaw_rate), memory, seen)
            t0 = time.perf_counter()
            p: Plan = pl.plan(obs)
            plan_ms.append(1e3 * (time.perf_counter() - t0))
            grid_n.append(len(p.grid))
            failures += int(p.failed)
            if keep_plans:
                plans.append((ph.time, p))
                track_log.append((ph.time, seen))
            if on_cycle is not None:
                on_cycle(ph, p)
            goal = p.goal if p.goal is not None else (np.nan, np.nan)
            fb = route_heading(obs)  # with no heading the robot turns toward the route ahead
            if p.command is not None:
                v, w = p.command
            else:
                v, w = heading_to_unicycle(p.heading, pose[2], p.speed, fallback_heading=fb)
            ph.set_unicycle(v, w)
            wl, wr = ph.data.ctrl[info.left_motor], ph.data.ctrl[info.right_motor]
            hits = scan_points(scan) if rec is not None and rec.config.lidar_hits else None
            for k in range(0, steps, sub):
                ph.step(min(sub, steps - k))
                x, y, yaw = ph.pose()
                traj.append((ph.time, x, y, yaw, wl, wr, goal[0], goal[1], plan_ms[-1]))
                tracks.append(ph.mover_positions().copy())
                if rec is not None:
                    status = f"{pname}: {ph.monitor.count} collisions"
                    rec.maybe_frame(ph.data, (x, y, yaw), p, hits, status, tracks=seen)
                if progress is not None:
                    progress(ph.time)
                if np.hypot(x - dest[0], y - dest[1]) <= sc.goal_tolerance:
                    outcome = "success"
                    break
                if ph.time >= sc.time_limit - 1e-9:
                    outcome = "timeout"
                    break
            if outcome is None:
                _, s_now = route.project(np.array(ph.pose()[:2]), s_min=s_robot - 2.0,
                                         s_max=s_robot + 5.0)
                s_next = float(s_now[0])
                left = route.length - s_next
                if left < best_left - PROGRESS_STEP:
                    best_left, best_at = left, ph.time
                elif ph.time - best_at > sc.stuck_time:
                    outcome = "stuck"
    except KeyboardInterrupt:
        # Ctrl-C: stop here and report what was simulated, marked incomplete.
        interrupted = True
        outcome = "incomplete"
    except Exception as e:  # a crash: the same, with the error on record
        interrupted = True
        outcome = "incomplete"
        crash = f"{type(e).__name__}: {e}"
    finally:
        if rec is not None:
            rec.close()
    wall = time.perf_counter() - t_wall
    if not traj:  # interrupted before the first sample
        x, y, yaw = ph.pose()
        traj.append((ph.time, x, y, yaw, 0.0, 0.0, np.nan, np.nan, 0.0))
        tracks.append(ph.mover_positions().copy())
        plan_ms = plan_ms or [0.0]
        grid_n = grid_n or [0]
    traj_a = np.array(traj, dtype=float)
    mon = ph.monitor
    reached = outcome == "success"
    if mon.count and not interrupted:
        outcome = "collision"
    # Against the route (in ``mapping`` mode the first one, planned on the first scan).
    route_m = route_first if mapper is not None and route_first is not None else route
    d_route, _ = route_m.project(traj_a[:, 1:3])
    pm = np.array(plan_ms)
    metrics = {
        "scenario": sc.name,
        "planner": pname,
        "seed": seed,
        "outcome": outcome,
        "success": outcome == "success",
        "reached_goal": reached,
        "collisions": mon.count,
        "collision_events": [e.to_dict() for e in mon.events],
        "time_to_goal": float(ph.time) if reached else None,
        "path_length": path_length(traj_a[:, 1:3]),
        "route_length": route_m.length,
        "min_clearance": float(mon.min_clearance) if np.isfinite(mon.min_clearance) else None,
        "max_route_deviation": float(d_route.max()),
        # Moving obstacles alone (as CrowdNav reports them): least clearance, and seconds spent
        # closer than physics.NEAR_MOVER to one.
        "min_mover_clearance": float(ph.min_mover_clearance) if np.isfinite(ph.min_mover_clearance)
        else None,
        "time_near_movers": float(ph.time_near_movers),
        "plan_time_ms": {"p50": float(np.percentile(pm, 50)), "p95": float(np.percentile(pm, 95)),
                         "max": float(pm.max())},
        "grid_points": {"mean": float(np.mean(grid_n)), "max": int(np.max(grid_n))},
        "planner_failures": failures,
        "cycles": len(plan_ms),
        "planning_period": period,
        "sim_time": float(ph.time),
        "wall_time": wall,
        "real_time_factor": float(ph.time) / wall if wall > 0 else None,
        "video_frames": rec.frames if rec is not None else 0,
        "sensor_faults": {"corrupted_readings": faults.corrupted, "frozen_cycles": faults.frozen_cycles}
        if faults is not None else None,
        "nan_in_state": bool(not np.all(np.isfinite(ph.data.qpos))
                             or not np.all(np.isfinite(traj_a[:, :6]))),
        "complete": not interrupted,
        "error": crash,
    }
    tr = np.array(tracks).reshape(len(tracks), -1, 2)
    if mapper is not None:  # the last route planned on the map
        route_pts = route.points
    return Episode(metrics, traj_a, route_pts, tr, plans, track_log)
