"""Planning time per cycle against grid size, every planner in one run; and what tracking and
prediction add per cycle at the paper's settings (``--tracking``).

The robot stands at the start of paper-dynamic (hall map, its obstacles in view); one scan is
taken and each planner plans from it at local-grid resolutions 1, 0.5, 0.25, 0.1 m (perception
10 m, neighbour radius 2 x resolution so the lattice neighbourhood is the same at every
resolution, sigma = resolution^2). Prints a table, writes JSON and a log-log PNG.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from ddm_mujoco.nav.localgrid import RouteTrack
from ddm_mujoco.nav.planners import Observation, heading_to_unicycle, make_planner
from ddm_mujoco.nav.route import plan_route
from ddm_mujoco.nav.tracking import Tracker
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import world_of
from ddm_mujoco.world.build import build_world
from ddm_mujoco.world.physics import Physics

PLANNERS = ("ddm", "ddm-paper", "astar", "dwa")


def tracking_cost(seconds: float = 120.0, scenario: str = "paper-dynamic") -> dict:
    """Drive ``scenario`` with the default ddm for ``seconds``; every cycle time the tracker's
    update and ddm's plan() with and without prediction + speed control on the same observation."""
    sc = load_scenario(builtin_path(scenario))
    model, info = build_world(world_of(sc))
    ph = Physics(model, info, np.random.default_rng(0))
    clearance = info.robot_radius + sc.route_margin
    route = RouteTrack.of(
        plan_route(sc.map, sc.start[:2], sc.destination, clearance)
        if sc.map is not None
        else np.array([sc.start[:2], sc.destination])
    )
    # the evasion's sprint, as the Simulation builds ddm
    top = info.max_wheel_speed * info.wheel_radius
    on = make_planner("ddm", {}, info.planning_radius, 1.0, top_speed=top)
    off = make_planner(
        "ddm", {"predict": False, "speed_control": False}, info.planning_radius, 1.0, top_speed=top
    )
    tracker = Tracker()
    t_track, t_on, t_off, n_movers = [], [], [], []
    steps = round(0.25 / model.opt.timestep)
    s_robot = 0.0
    while ph.time < seconds:
        scan = ph.scan()
        t0 = time.perf_counter()
        tracks = tracker.update(scan)
        t_track.append(time.perf_counter() - t0)
        pose = ph.pose()
        _, s = route.project(np.array(pose[:2]), s_min=s_robot - 2.0, s_max=s_robot + 5.0)
        s_robot = float(s[0])
        fwd, _, w = ph.body_velocity()
        obs = Observation(
            scan, pose, route, s_robot, sc.destination, ph.time, (fwd, w), None, tracks
        )
        t0 = time.perf_counter()
        off.plan(obs)
        t_off.append(time.perf_counter() - t0)
        # A fresh Observation: its cached blockers/movers must not make the second plan cheaper.
        obs = Observation(
            scan, pose, route, s_robot, sc.destination, ph.time, (fwd, w), None, tracks
        )
        t0 = time.perf_counter()
        p = on.plan(obs)
        t_on.append(time.perf_counter() - t0)
        n_movers.append(sum(t.moving for t in tracks))
        v, w = (
            p.command if p.command is not None else heading_to_unicycle(p.heading, pose[2], p.speed)
        )
        ph.set_unicycle(v, w)
        ph.step(steps)
    ms = {
        k: 1e3 * float(np.median(v))
        for k, v in (("tracker", t_track), ("ddm_predict", t_on), ("ddm_no_predict", t_off))
    }
    with_movers = [i for i, n in enumerate(n_movers) if n]
    extra = [1e3 * (t_on[i] - t_off[i]) for i in with_movers]
    return {
        "scenario": scenario,
        "cycles": len(t_track),
        "cycles_with_moving_tracks": len(with_movers),
        "tracker_ms_median": ms["tracker"],
        "tracker_ms_p95": 1e3 * float(np.percentile(t_track, 95)),
        "ddm_ms_median": ms["ddm_predict"],
        "ddm_no_predict_ms_median": ms["ddm_no_predict"],
        "prediction_extra_ms_median_when_movers": float(np.median(extra)) if extra else 0.0,
        "prediction_extra_ms_p95_when_movers": float(np.percentile(extra, 95)) if extra else 0.0,
        "ddm_ms_median_when_movers": float(np.median([1e3 * t_on[i] for i in with_movers]))
        if with_movers
        else 0.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--resolutions", default="1,0.5,0.25,0.1")
    ap.add_argument("--out", default="bench_scaling.json")
    ap.add_argument("--plot", default="bench_scaling.png")
    ap.add_argument("--budget", type=float, default=20.0, help="max seconds of timing per cell")
    ap.add_argument(
        "--tracking", action="store_true", help="only the tracking/prediction cost table"
    )
    ap.add_argument("--tracking-out", default="bench_tracking_cost.json")
    ap.add_argument(
        "--tracking-scenario",
        action="append",
        help="built-in scenario(s) to drive for the tracking cost (default paper-dynamic)",
    )
    ap.add_argument("--tracking-seconds", type=float, default=120.0)
    a = ap.parse_args()
    costs = [
        tracking_cost(a.tracking_seconds, name) for name in a.tracking_scenario or ["paper-dynamic"]
    ]
    cost = costs[0] if len(costs) == 1 else {"scenarios": costs}
    for c in costs:
        print(f"tracking + prediction at the paper's settings ({c['scenario']}, ddm):")
        for k, v in c.items():
            print(f"  {k}: {v:.3f}" if isinstance(v, float) else f"  {k}: {v}")
    with open(a.tracking_out, "w") as f:
        json.dump(cost, f, indent=2)
    if a.tracking:
        return
    sc = load_scenario(builtin_path("paper-dynamic"))
    model, info = build_world(world_of(sc))
    ph = Physics(model, info, np.random.default_rng(0))
    ph.step(int(20.0 / model.opt.timestep))  # let the obstacles move into place
    route = RouteTrack.of(
        plan_route(sc.map, sc.start[:2], sc.destination, info.robot_radius + sc.route_margin)
    )
    scan = ph.scan()
    obs = Observation(scan, ph.pose(), route, 0.0, sc.destination, ph.time, (0.0, 0.0))
    rows = []
    for res in [float(r) for r in a.resolutions.split(",")]:
        for name in PLANNERS:
            params = {"resolution": res, "neighbour_radius": 2.0 * res}
            pl = make_planner(name, params, info.planning_radius, 1.0)
            times, n = [], 0
            t_start = time.perf_counter()
            while len(times) < 15 and (time.perf_counter() - t_start < a.budget or not times):
                t0 = time.perf_counter()
                p = pl.plan(obs)
                times.append(time.perf_counter() - t0)
                n = len(p.grid)
            rows.append(
                {
                    "resolution": res,
                    "planner": name,
                    "grid_points": n,
                    "plan_ms_median": 1e3 * float(np.median(times)),
                    "plan_ms_min": 1e3 * float(np.min(times)),
                    "repeats": len(times),
                }
            )
            print(
                f"  {name:>9} at {res} m: n = {n}, {rows[-1]['plan_ms_median']:.1f} ms", flush=True
            )
    print(f"{'res m':>6} " + " ".join(f"{p + ' ms':>13}" for p in PLANNERS) + f" {'n':>7}")
    for res in dict.fromkeys(r["resolution"] for r in rows):
        rr = {r["planner"]: r for r in rows if r["resolution"] == res}
        print(
            f"{res:6.2f} "
            + " ".join(f"{rr[p]['plan_ms_median']:13.2f}" for p in PLANNERS)
            + f" {rr['ddm']['grid_points']:7d}"
        )
    with open(a.out, "w") as f:
        json.dump({"rows": rows, "note": __doc__}, f, indent=2)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for name in PLANNERS:
        rr = [r for r in rows if r["planner"] == name]
        ax.loglog(
            [r["grid_points"] for r in rr], [r["plan_ms_median"] for r in rr], "o-", label=name
        )
    ax.set_xlabel("local grid points n")
    ax.set_ylabel("planning time per cycle (ms)")
    ax.set_title("planning time vs grid size (resolution 1, 0.5, 0.25, 0.1 m)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(a.plot, dpi=110)
    print(f"wrote {a.out} and {a.plot}")


if __name__ == "__main__":
    main()
