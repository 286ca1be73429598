"""The local grid ``ddm`` fits to what it sees, drawn in three places: open space (the paper's
hall), a BARN world and a 0.9 m doorway. Each scene is driven with the default ``ddm`` (no planner
keys) until the given time; that cycle's grid, path, local goal and lidar hits are drawn and the
lattice it chose is written beside the picture.

    # benchmarks/results/grid_scale.png + .json
    python scripts/plot_grid_scale.py --barn ../shared/barn
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ddm_mujoco.nav.localgrid import scan_points
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import Simulation


def snapshot(sc, at: float) -> dict:
    """Drive ``sc`` with its planner until simulated time ``at`` (s); that cycle's grid and
    lattice."""
    sim = Simulation(sc)
    obs = sim.reset()
    while True:
        plan = sim.planner.plan(obs)
        if obs.time >= at - 1e-9:
            break
        obs, _ = sim.step(plan)
        if obs is None:
            raise RuntimeError(f"{sc.name} ended before {at} s")
    lv = sim.planner.level
    return {
        "scene": sc.name,
        "time": round(obs.time, 3),
        "pose": [float(v) for v in obs.pose],
        "resolution": lv.resolution,
        "perception": lv.perception,
        "neighbour_radius": lv.neighbour_radius,
        "margin": lv.margin,
        "points": len(plan.grid),
        "grid": np.asarray(plan.grid).tolist(),
        "path": np.asarray(plan.path).tolist(),
        "goal": list(plan.goal) if plan.goal is not None else None,
        "hits": scan_points(obs.scan).tolist(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--barn", default="../shared/barn", help="folder of BARN world files")
    ap.add_argument("--world", type=int, default=3, help="BARN world index")
    ap.add_argument("--at", type=float, default=3.0, help="s: when the BARN world is drawn")
    ap.add_argument("--out", default="benchmarks/results/grid_scale.png")
    a = ap.parse_args()
    from ddm_mujoco.bench.barn import barn_scenario, load_barn_world

    scenes = [
        (load_scenario(builtin_path("paper-static")), 4.0, "open space (paper-static)"),
        (
            barn_scenario(load_barn_world(Path(a.barn) / f"world_{a.world:03d}.json")),
            a.at,
            f"BARN world {a.world}",
        ),
        (load_scenario(builtin_path("doorway")), 5.0, "a 0.9 m doorway (doorway)"),
    ]
    shots = [snapshot(sc, t) for sc, t, _ in scenes]
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.2))
    for ax, s, (_, _, title) in zip(axes, shots, scenes, strict=True):
        g, h, p = np.array(s["grid"]), np.array(s["hits"]).reshape(-1, 2), np.array(s["path"])
        ax.scatter(h[:, 0], h[:, 1], s=3, c="k", label="lidar hits")
        ax.scatter(g[:, 0], g[:, 1], s=6, c="tab:cyan", label="grid points")
        if len(p):
            ax.plot(p[:, 0], p[:, 1], "-", c="tab:red", lw=2, label="local path")
        if s["goal"] is not None:
            ax.plot(*s["goal"], "o", c="tab:green", ms=9, label="local goal")
        ax.plot(s["pose"][0], s["pose"][1], "o", c="tab:blue", ms=9, label="robot")
        r = s["perception"]
        ax.set_xlim(s["pose"][0] - r - 0.5, s["pose"][0] + r + 0.5)
        ax.set_ylim(s["pose"][1] - r - 0.5, s["pose"][1] + r + 0.5)
        ax.set_aspect("equal")
        ax.set_title(
            f"{title}\n{s['resolution']:.2f} m lattice within {r:.1f} m, "
            f"R = {s['neighbour_radius']:.2f} m: {s['points']} points",
            fontsize=10,
        )
    axes[0].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    out = Path(a.out)
    fig.savefig(out, dpi=110)
    summary = [{k: v for k, v in s.items() if k not in ("grid", "path", "hits")} for s in shots]
    out.with_suffix(".json").write_text(
        json.dumps(
            {
                "command": f"python scripts/plot_grid_scale.py --barn {a.barn} "
                f"--world {a.world} --at {a.at:g}",
                "scenes": summary,
            },
            indent=1,
        )
        + "\n"
    )
    for s in summary:
        print(
            f"{s['scene']:>14s} t={s['time']:5.2f} s: {s['resolution']:.3f} m lattice within "
            f"{s['perception']:.1f} m, {s['points']} points"
        )


if __name__ == "__main__":
    main()
