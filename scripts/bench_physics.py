"""Physics steps per second on the paper's hall map: rangefinders evaluated inside every mj_step
versus only on scan steps (sensor stage disabled, a scan every planning period), stepped as the
loop steps (``Physics.step`` over the 0.05 s between two trajectory samples); with
``--families``, the same (scan steps only) on the worlds of benchmark families (their moving
obstacles' scripts: random, patrol, DynaBARN curves).

Prints a table and writes JSON (default ``bench_physics.json``).
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from ddm_mujoco.simulation import SAMPLE
from ddm_mujoco.world.build import WorldSpec, build_world
from ddm_mujoco.world.constants import map_path
from ddm_mujoco.world.maps import load_map
from ddm_mujoco.world.obstacles import ObstacleSpec
from ddm_mujoco.world.physics import Physics


def world(timestep: float) -> WorldSpec:
    movers = tuple(
        ObstacleSpec(f"m{i}", p, motion="random")
        for i, p in enumerate([(60.0, 35.0), (85.0, 60.0), (30.0, 95.0), (70.0, 90.0)])
    )
    return WorldSpec(
        map=load_map(map_path("hall")), start=(23.5, 38.5, 0.0), obstacles=movers, timestep=timestep
    )


def measure(every_step: bool, seconds: float, period: float, timestep: float) -> dict:
    model, info = build_world(world(timestep))
    ph = Physics(model, info, np.random.default_rng(0), lidar_every_step=every_step)
    ph.set_unicycle(1.0, 0.05)
    steps = int(seconds / timestep)
    per_scan = max(1, round(period / timestep))
    chunk = max(1, round(SAMPLE / timestep))  # the loop's stretch between two trajectory samples
    t0 = time.perf_counter()
    for k in range(0, steps, chunk):
        if k % per_scan < chunk:
            ph.scan()
        ph.step(min(chunk, steps - k))
    wall = time.perf_counter() - t0
    # The bare mj_step cost for reference (no Python around it).
    d = mujoco.MjData(model)
    t1 = time.perf_counter()
    mujoco.mj_step(model, d, nstep=steps)
    bare = time.perf_counter() - t1
    return {
        "lidar": "every step" if every_step else "scan steps only",
        "steps": steps,
        "steps_per_s": steps / wall,
        "us_per_step": 1e6 * wall / steps,
        "bare_mj_step_us": 1e6 * bare / steps,
        "real_time_factor": seconds / wall,
    }


def measure_family(family: str, seed: int, seconds: float, period: float) -> dict:
    """us per physics step in a family's world (the robot on a fixed arc, a scan every period)."""
    from ddm_mujoco.bench.families import generate
    from ddm_mujoco.simulation import world_of

    sc = generate(family, seed)
    model, info = build_world(world_of(sc), seed)
    ph = Physics(model, info, np.random.default_rng(seed))
    ph.set_unicycle(0.5, 0.1)
    dt = model.opt.timestep
    steps, per_scan = int(seconds / dt), max(1, round(period / dt))
    t0 = time.perf_counter()
    for k in range(0, steps, per_scan):
        ph.step(min(per_scan, steps - k))
        ph.scan()
    wall = time.perf_counter() - t0
    return {
        "family": family,
        "seed": seed,
        "movers": len(info.moving),
        "timestep": dt,
        "steps": steps,
        "steps_per_s": steps / wall,
        "us_per_step": 1e6 * wall / steps,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated time per case, s")
    ap.add_argument("--period", type=float, default=1.0, help="scan period, s")
    ap.add_argument("--timestep", type=float, default=0.005, help="physics step, s")
    ap.add_argument("--out", default="bench_physics.json")
    ap.add_argument("--families", default="", help="comma-separated families (seed 0) to time too")
    a = ap.parse_args()
    rows = [measure(e, a.seconds, a.period, a.timestep) for e in (True, False)]
    fam = [
        measure_family(f.strip(), 0, a.seconds, a.period)
        for f in a.families.split(",")
        if f.strip()
    ]
    print(f"{'lidar':>16} {'steps/s':>9} {'us/step':>8} {'bare mj_step us':>16} {'RTF':>7}")
    for r in rows:
        print(
            f"{r['lidar']:>16} {r['steps_per_s']:9.0f} {r['us_per_step']:8.1f} "
            f"{r['bare_mj_step_us']:16.1f} {r['real_time_factor']:7.1f}"
        )
    if fam:
        print(f"{'family':>16} {'movers':>6} {'steps/s':>9} {'us/step':>8}")
        for r in fam:
            print(
                f"{r['family']:>16} {r['movers']:6d} {r['steps_per_s']:9.0f} "
                f"{r['us_per_step']:8.1f}"
            )
    with open(a.out, "w") as f:
        json.dump(
            {"timestep": a.timestep, "scan_period": a.period, "rows": rows, "families": fam},
            f,
            indent=2,
        )
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
