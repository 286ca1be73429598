"""Draw one moment of an MCAP log (``ddm-mujoco run --log``) from its messages alone, top-down, the
way Foxglove's 3-D panel lays them out: walls and static obstacles (/world), the route, the scan
(/scan, placed at its pose), the grid points, the local path and goal, the tracks with their
velocities and predictions, the true movers (/truth/movers, dashed) and the robot (/robot/pose).
A reader's example too: everything comes from ``mcap`` + ``mcap_protobuf`` decoding.

    python scripts/mcap_snapshot.py run.mcap --time 6.0 --out snapshot.png
"""

from __future__ import annotations

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Rectangle
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def _yaw(q) -> float:
    return float(2 * np.arctan2(q.z, q.w))


def latest(path: str, t: float) -> dict:
    """The last message of each topic at or before ``t`` seconds (/world: the first)."""
    out, protobuf = {}, DecoderFactory()
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(ending_at=int(t * 1e9)):
            dec = (
                json.loads
                if channel.message_encoding == "json"
                else protobuf.decoder_for(channel.message_encoding, schema)
            )
            out[channel.topic] = dec(message.data)
    return out


def draw(msgs: dict, ax, view: float) -> None:
    pose = msgs["/robot/pose"].pose
    rx, ry = pose.position.x, pose.position.y
    for ent in msgs["/world"].entities:
        for c in ent.cubes:
            w, h = c.size.x, c.size.y
            yaw = np.rad2deg(_yaw(c.pose.orientation))
            ax.add_patch(
                Rectangle(
                    (c.pose.position.x - w / 2, c.pose.position.y - h / 2),
                    w,
                    h,
                    angle=yaw,
                    rotation_point="center",
                    color="0.55",
                )
            )
        for c in ent.cylinders:
            ax.add_patch(
                Circle(
                    (c.pose.position.x, c.pose.position.y),
                    c.size.x / 2,
                    color=(c.color.r, c.color.g, c.color.b),
                    alpha=c.color.a,
                )
            )
    for ent in msgs["/planner/route"].entities:
        for ln in ent.lines:
            ax.plot([p.x for p in ln.points], [p.y for p in ln.points], color="orange", lw=1.5)
    scan = msgs["/scan"]
    n = len(scan.ranges)
    a = np.linspace(scan.start_angle, scan.end_angle, n) + _yaw(scan.pose.orientation)
    r = np.array(scan.ranges)
    ok = np.isfinite(r)
    ax.scatter(
        scan.pose.position.x + r[ok] * np.cos(a[ok]),
        scan.pose.position.y + r[ok] * np.sin(a[ok]),
        s=4,
        color="goldenrod",
        zorder=9,
        label="/scan",
    )
    grid = np.frombuffer(msgs["/planner/grid"].data, dtype="<f4").reshape(-1, 3)
    ax.scatter(grid[:, 0], grid[:, 1], s=5, marker="s", color="c", zorder=2, label="/planner/grid")
    for ent in msgs["/planner/plan"].entities:
        for ln in ent.lines:
            ax.plot([p.x for p in ln.points], [p.y for p in ln.points], color="red", lw=2, zorder=4)
        for s in ent.spheres:
            ax.add_patch(
                Circle(
                    (s.pose.position.x, s.pose.position.y), s.size.x / 2, color="green", zorder=5
                )
            )
    for ent in msgs.get("/tracks", type("E", (), {"entities": []})).entities:
        for c in ent.cylinders:
            ax.add_patch(
                Circle(
                    (c.pose.position.x, c.pose.position.y),
                    c.size.x / 2,
                    color=(c.color.r, c.color.g, c.color.b),
                    alpha=max(c.color.a, 0.15),
                    zorder=3,
                )
            )
        for ar in ent.arrows:
            yaw, length = _yaw(ar.pose.orientation), ar.shaft_length + ar.head_length
            ax.arrow(
                ar.pose.position.x,
                ar.pose.position.y,
                length * np.cos(yaw),
                length * np.sin(yaw),
                width=0.03,
                color="m",
                zorder=6,
            )
    truth = msgs.get("/truth/movers")
    for ent in truth.entities if truth is not None else []:
        for c in ent.cylinders:
            ax.add_patch(
                Circle(
                    (c.pose.position.x, c.pose.position.y),
                    c.size.x / 2,
                    fill=False,
                    ls="--",
                    color="k",
                    lw=0.8,
                    zorder=6,
                )
            )
    yaw = _yaw(pose.orientation)
    ax.add_patch(Circle((rx, ry), 0.3, color="royalblue", zorder=7))
    ax.plot([rx, rx + 0.5 * np.cos(yaw)], [ry, ry + 0.5 * np.sin(yaw)], color="k", lw=1.5, zorder=8)
    ax.set_xlim(rx - view, rx + view)
    ax.set_ylim(ry - view, ry + view)
    ax.set_aspect("equal")


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("mcap")
    ap.add_argument("--time", type=float, required=True, help="s of simulated time")
    ap.add_argument("--view", type=float, default=6.0, help="half width of the picture, m")
    ap.add_argument("--out", default="snapshot.png")
    a = ap.parse_args()
    msgs = latest(a.mcap, a.time)
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    draw(msgs, ax, a.view)
    status = msgs.get("/planner/status", {})
    ax.set_title(
        f"{a.mcap.split('/')[-1]} at t = {status.get('time', a.time):.2f} s: "
        f"{status.get('plan_ms', float('nan')):.1f} ms, {status.get('tracks', 0)} tracks",
        fontsize=9,
    )
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
