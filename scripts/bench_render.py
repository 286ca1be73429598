"""Render + encode speed: frames per second at a video size (default 640x480), software EGL here.

Runs paper-dynamic for --seconds of simulated time twice, without and with video, and reports
the rendering cost per frame from the difference (so the planner's and physics' share is not
counted as rendering). Prints a table and writes JSON (default ``bench_render.json``).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import tempfile
import time
from pathlib import Path

from ddm_mujoco.output.render import VideoConfig
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--sizes", default="640x480,1280x720")
    ap.add_argument("--camera", default="follow")
    ap.add_argument("--out", default="bench_render.json")
    a = ap.parse_args()
    sc = load_scenario(builtin_path("paper-dynamic"), {"time_limit": a.seconds})
    t0 = time.perf_counter()
    run_episode(sc)
    base = time.perf_counter() - t0
    rows = []
    for size in a.sizes.split(","):
        for shadows in (False, True):
            w, h = (int(v) for v in size.split("x"))
            cfg = VideoConfig(width=w, height=h, camera=a.camera, shadows=shadows)
            with tempfile.TemporaryDirectory() as d:
                path = Path(d) / "v.mp4"
                t1 = time.perf_counter()
                ep = run_episode(sc, video=cfg, video_path=path)
                wall = time.perf_counter() - t1
                mb = path.stat().st_size / 1e6
            frames = ep.metrics["video_frames"]
            per = (wall - base) / frames
            rows.append(
                {
                    "size": size,
                    "shadows": shadows,
                    "frames": frames,
                    "ms_per_frame": 1e3 * per,
                    "frames_per_s": 1.0 / per,
                    "mb_per_minute_of_video": mb / (frames / cfg.fps / 60),
                }
            )
    print(
        f"paper-dynamic, {a.seconds:.0f} s simulated, camera {a.camera}, no-video run {base:.1f} s"
    )
    print(
        f"{'size':>10} {'shadows':>8} {'frames':>7} {'ms/frame':>9} {'frames/s':>9} {'MB/min':>7}"
    )
    for r in rows:
        print(
            f"{r['size']:>10} {r['shadows']!s:>8} {r['frames']:7d} {r['ms_per_frame']:9.1f} "
            f"{r['frames_per_s']:9.1f} {r['mb_per_minute_of_video']:7.2f}"
        )
    with open(a.out, "w") as f:
        json.dump({"seconds": a.seconds, "camera": a.camera, "rows": rows}, f, indent=2)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
