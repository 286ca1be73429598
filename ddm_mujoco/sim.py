"""The closed loop (the paper's Fig. 1): Route once; then every sample time T: Sensors -> Grid &
Goal -> Diffusion Maps -> Path Finder -> Move, the robot driven by its wheel motors for T of
physics time."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ddm_mujoco import interrupts
from ddm_mujoco.nav.planners.base import PlannerCrashed
from ddm_mujoco.output.watcher import EpisodeStopped, WatcherError
from ddm_mujoco.scenario import Scenario
from ddm_mujoco.simulation import MEMORY_RADIUS, PROGRESS_STEP, SAMPLE, Simulation, world_of

__all__ = ["MEMORY_RADIUS", "PROGRESS_STEP", "SAMPLE", "Episode", "run_episode", "world_of"]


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
