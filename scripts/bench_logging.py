"""What watching a run costs: wall time of the same episodes with no watcher, with a watcher whose
hooks do nothing (the price of the hooks themselves) and with the MCAP log, in alternating order
(medians of --repeats). Episodes: paper-dynamic (360 beams, 4 movers) and crowdnav-circle (ORCA
crowd) for --seconds of simulated time each. Prints a table and writes JSON (default
``bench_logging.json``).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "disable")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import platform
import tempfile
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

from ddm_mujoco.bench.families import generate_case
from ddm_mujoco.output.mcaplog import McapLog
from ddm_mujoco.output.watcher import Watcher
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode

MODES = ("none", "no-op watcher", "mcap log")


def _scenarios(seconds: float):
    from dataclasses import replace

    yield "paper-dynamic", load_scenario(builtin_path("paper-dynamic"), {"time_limit": seconds})
    crowd, _ = generate_case("crowdnav-circle", 0, "ddm")
    yield "crowdnav-circle seed 0", replace(crowd, time_limit=min(seconds, crowd.time_limit))


def _run(sc, mode: str, folder: Path) -> tuple[float, int, np.ndarray]:
    watchers = {
        "none": [],
        "no-op watcher": [Watcher()],
        "mcap log": [McapLog(folder / "run.mcap")],
    }[mode]
    t0 = time.perf_counter()
    ep = run_episode(sc, watchers=watchers)
    wall = time.perf_counter() - t0
    size = (folder / "run.mcap").stat().st_size if mode == "mcap log" else 0
    return wall, size, ep.trajectory[:, :8]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument(
        "--seconds", type=float, default=60.0, help="simulated seconds per episode (at most)"
    )
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", default="bench_logging.json")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for name, sc in _scenarios(a.seconds):
            walls = {m: [] for m in MODES}
            size, ref, same = 0, None, True
            for _ in range(a.repeats):
                for mode in MODES:  # alternating, so a slow spell of the machine hits all three
                    wall, nbytes, traj = _run(sc, mode, Path(d))
                    walls[mode].append(wall)
                    size = max(size, nbytes)
                    ref = traj if ref is None else ref
                    same &= bool(np.array_equal(ref, traj, equal_nan=True))
            base = float(np.median(walls["none"]))
            for mode in MODES:
                med = float(np.median(walls[mode]))
                rows.append(
                    {
                        "episode": name,
                        "mode": mode,
                        "wall_s_median": med,
                        "wall_s_all": walls[mode],
                        "overhead": med / base - 1.0,
                        "mcap_mb": size / 1e6 if mode == "mcap log" else None,
                        "trajectories_identical": same,
                    }
                )
    print(f"{a.seconds:.0f} s simulated per episode, median of {a.repeats}, one BLAS thread")
    print(f"{'episode':>24} {'mode':>14} {'wall s':>7} {'overhead':>9} {'MB':>6} {'same':>5}")
    for r in rows:
        mb = "-" if r["mcap_mb"] is None else f"{r['mcap_mb']:.2f}"
        print(
            f"{r['episode']:>24} {r['mode']:>14} {r['wall_s_median']:7.2f} "
            f"{100 * r['overhead']:+8.1f}% {mb:>6} {r['trajectories_identical']!s:>5}"
        )
    meta = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        **{p: version(p) for p in ("mujoco", "numpy", "mcap", "protobuf")},
    }
    with open(a.out, "w") as f:
        json.dump(
            {"seconds": a.seconds, "repeats": a.repeats, "versions": meta, "rows": rows},
            f,
            indent=2,
        )
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
