"""Watching a run: the planner's overlay geoms, the MCAP log for Foxglove, the live viewer."""

import json
import os
import shutil
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from ddm_mujoco.cli import main
from ddm_mujoco.nav.planners import Plan
from ddm_mujoco.nav.tracking import Track
from ddm_mujoco.output.overlays import (
    BLUE,
    CYAN,
    GREEN,
    MAGENTA,
    ORANGE,
    PREDICTION_STEPS,
    RED,
    Overlay,
    OverlayStyle,
    draw_planner,
)
from ddm_mujoco.output.watcher import EpisodeStopped, Watcher
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode


def _geoms(scene, rgba, kind):
    out = []
    for i in range(scene.ngeom):
        g = scene.geoms[i]
        if g.type == kind and np.allclose(g.rgba, rgba, atol=1e-6):
            out.append(g)
    return out


def test_overlay_geoms_for_one_cycle_match_the_plan():
    scene = mujoco.MjvScene(mujoco.MjModel.from_xml_string("<mujoco/>"), maxgeom=500)
    grid = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0], [2.0, 1.0]])
    # one straight run, one corner
    path = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    plan = Plan(heading=0.0, speed=1.0, grid=grid, goal=(2.0, 1.0), path=path)
    mover = Track(
        id=3,
        position=np.array([4.0, 0.0]),
        velocity=np.array([0.0, 1.0]),
        radius=0.4,
        covariance=np.eye(4) * 0.01,
        age=2.0,
        moving=True,
        seen=0.0,
    )
    standing = Track(
        id=4,
        position=np.array([5.0, 5.0]),
        velocity=np.zeros(2),
        radius=0.3,
        covariance=np.eye(4) * 0.01,
        age=2.0,
        moving=False,
        seen=0.0,
    )
    route = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]])
    style = OverlayStyle()
    draw_planner(
        Overlay(scene),
        style,
        (0.0, 0.0, 0.0),
        route=route,
        trail=[(-1.0, 0.0)],
        plan=plan,
        tracks=(mover, standing),
    )
    G = mujoco.mjtGeom
    dots = _geoms(scene, CYAN, G.mjGEOM_BOX)
    assert sorted(tuple(np.round(g.pos[:2], 9)) for g in dots) == sorted(map(tuple, grid[1:]))
    red = _geoms(scene, RED, G.mjGEOM_LINE)
    assert len(red) == 2  # (0,0)-(2,0) and (2,0)-(2,1): the straight run is one segment
    (goal,) = _geoms(scene, GREEN, G.mjGEOM_SPHERE)
    assert np.allclose(goal.pos[:2], plan.goal)
    assert len(_geoms(scene, ORANGE, G.mjGEOM_LINE)) == 2
    preds = [g for g in range(scene.ngeom) if scene.geoms[g].type == G.mjGEOM_CYLINDER]
    assert len(preds) == len(PREDICTION_STEPS)  # the moving track only
    for g, (tau, alpha) in zip(preds, PREDICTION_STEPS, strict=True):
        geom = scene.geoms[g]
        assert np.allclose(geom.pos[:2], [4.0, tau]) and abs(geom.size[0] - 0.4) < 1e-6
        assert abs(geom.rgba[3] - alpha) < 1e-6
    assert len(_geoms(scene, MAGENTA, G.mjGEOM_LINE)) == 1  # its velocity
    robot = _geoms(scene, BLUE, G.mjGEOM_SPHERE)
    assert len(robot) == 1 and np.allclose(robot[0].pos[:2], [0.0, 0.0])
    assert all(abs(scene.geoms[i].pos[2] - style.z) < 0.1 for i in range(scene.ngeom))


class _Scans(Watcher):
    def __init__(self):
        self.scans, self.stop_at = [], None

    def cycle(self, sim, obs, plan, command, plan_ms):
        self.scans.append(obs.scan)

    def sample(self, sim, time, pose):
        if self.stop_at is not None and time >= self.stop_at:
            raise EpisodeStopped("asked to stop")


def _read_mcap(path):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    out, protobuf = {}, DecoderFactory()
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            decode = (
                json.loads
                if channel.message_encoding == "json"
                else protobuf.decoder_for(channel.message_encoding, schema)
            )
            out.setdefault(channel.topic, []).append(
                (schema.name, message.log_time, decode(message.data))
            )
    return out


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap")
    args = ["run", "crossing", "--no-video", "--quiet", "--set", "time_limit=4"]
    assert main([*args, "--out", str(out / "log"), "--log", str(out / "run.mcap")]) == 0
    assert main([*args, "--out", str(out / "plain")]) == 0
    return out


def test_mcap_log_holds_every_scan_and_the_trajectorys_poses(logged):
    topics = _read_mcap(logged / "run.mcap")
    m = json.loads((logged / "log" / "metrics.json").read_text())
    traj = np.loadtxt(logged / "log" / "trajectory.csv", delimiter=",", skiprows=1)
    scans = topics["/scan"]
    assert {s for s, _, _ in scans} == {"foxglove.LaserScan"} and len(scans) == m["cycles"]
    # the same episode again, its scans kept: equal to the logged ones, beam by beam
    rec = _Scans()
    sc = load_scenario(builtin_path("crossing"), {"time_limit": 4})
    run_episode(sc, watchers=[rec])
    assert len(rec.scans) == len(scans)
    for scan, (_, t_ns, msg) in zip(rec.scans, scans, strict=True):
        assert t_ns == round(scan.time * 1e9)
        logged_ranges = np.array(msg.ranges)
        assert np.array_equal(
            logged_ranges, np.where(scan.valid, scan.ranges, np.nan), equal_nan=True
        )
        assert (
            abs(msg.start_angle - scan.angles[0]) < 1e-12
            and abs(msg.end_angle - scan.angles[-1]) < 1e-12
        )
        assert abs(msg.pose.position.x - scan.origin[0]) < 1e-12
    poses = topics["/robot/pose"]
    assert len(poses) == len(traj)
    xy_yaw = np.array(
        [
            (
                p.pose.position.x,
                p.pose.position.y,
                2 * np.arctan2(p.pose.orientation.z, p.pose.orientation.w),
            )
            for _, _, p in poses
        ]
    )
    csv = {"rtol": 5e-6, "atol": 1e-12}  # trajectory.csv keeps 6 significant digits
    assert np.allclose(xy_yaw, traj[:, 1:4], **csv)
    assert np.allclose([t * 1e-9 for _, t, _ in poses], traj[:, 0], **csv)
    assert len(topics["/tf"]) == len(traj) and len(topics["/world"]) == 1
    status = topics["/planner/status"]
    assert len(status) == m["cycles"]
    plan_ms = np.array([s["plan_ms"] for _, _, s in status])
    assert np.isclose(np.percentile(plan_ms, 50), m["plan_time_ms"]["p50"])
    assert all(len(topics[k]) == m["cycles"] for k in ("/planner/plan", "/planner/grid", "/tracks"))
    # ground truth is its own topic, one disc per mover at every sample
    truth = topics["/truth/movers"]
    assert len(truth) == len(traj) and len(truth[0][2].entities[0].cylinders) == len(sc.obstacles)


def test_logging_leaves_the_episode_as_it_is(logged):
    a = np.loadtxt(logged / "log" / "trajectory.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(logged / "plain" / "trajectory.csv", delimiter=",", skiprows=1)
    assert np.array_equal(a[:, :8], b[:, :8], equal_nan=True)


def test_a_watcher_that_stops_the_episode_leaves_its_record_without_an_error():
    rec = _Scans()
    rec.stop_at = 1.0
    ep = run_episode(load_scenario(builtin_path("crossing")), watchers=[rec])
    m = ep.metrics
    assert m["stopped"] == "asked to stop" and m["error"] is None and m["complete"] is False
    assert m["outcome"] == "incomplete" and abs(m["sim_time"] - 1.0) < 0.06
    assert len(ep.trajectory) == round(1.0 / 0.05)


def test_view_without_a_display_exits_2_with_a_message(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "ddm_mujoco.cli",
            "view",
            "crossing",
            "--quiet",
            "--out",
            str(tmp_path / "o"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2 and "display" in p.stderr and "xvfb-run" in p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "o").exists()


XVFB = shutil.which("xvfb-run")
SCREEN = ["-s", "-screen 0 1280x720x24"]


@pytest.mark.skipif(XVFB is None, reason="needs xvfb-run (Debian's xvfb)")
def test_view_under_xvfb_runs_to_the_end_and_shows_the_robot_and_the_plan(tmp_path):
    from PIL import Image

    out, png = tmp_path / "view", tmp_path / "screen.png"
    p = subprocess.run(
        [
            XVFB,
            "-a",
            *SCREEN,
            sys.executable,
            "-m",
            "ddm_mujoco.cli",
            "view",
            "crossing",
            "--set",
            "time_limit=3",
            "--speed",
            "0",
            "--quiet",
            "--out",
            str(out),
            "--screenshot",
            str(png),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["complete"] and abs(m["sim_time"] - 3.0) < 1e-6 and m["stopped"] is None
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    # the window fills the top-left of the screen; the camera tracks the robot at its centre
    ys, xs = np.nonzero(img.sum(axis=2) > 0)
    cy, cx = (ys.min() + ys.max()) // 2, (xs.min() + xs.max()) // 2
    near = (slice(cy - 60, cy + 60), slice(cx - 60, cx + 60))
    robot = (r > 45) & (r < 95) & (g > 90) & (g < 135) & (b > 215)  # the chassis' blue
    assert robot[near].sum() > 100
    path = (r > 190) & (g < 60) & (b < 60)
    grid = (r < 60) & (g > 170) & (b > 190)
    assert path.sum() > 50 and grid.sum() > 50


CLOSE = """
import json, sys
from ddm_mujoco.output.viewer import LiveViewer
from ddm_mujoco.output.watcher import Watcher
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode

viewer = LiveViewer(speed=0)

class Closer(Watcher):  # closes the window at 1 s, as the user would
    def sample(self, sim, time, pose):
        if time >= 1.0 and viewer.handle is not None:
            viewer.handle.close()

ep = run_episode(load_scenario(builtin_path("crossing")), watchers=[viewer, Closer()])
print(json.dumps(ep.metrics))
"""


@pytest.mark.skipif(XVFB is None, reason="needs xvfb-run (Debian's xvfb)")
def test_closing_the_viewer_ends_the_run_with_its_metrics():
    env = dict(os.environ, MUJOCO_GL="glfw")
    p = subprocess.run(
        [XVFB, "-a", *SCREEN, sys.executable, "-c", CLOSE],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout.strip().splitlines()[-1])
    assert m["stopped"] == "the viewer's window was closed" and m["error"] is None
    assert 1.0 <= m["sim_time"] < 1.5 and m["complete"] is False


def test_bench_log_dir_writes_one_log_per_episode(tmp_path):
    text = builtin_path("crossing").read_text().replace("time_limit = 120.0", "time_limit = 2.0")
    scenario = tmp_path / "short.toml"
    scenario.write_text(text)
    out, logs = tmp_path / "sweep", tmp_path / "logs"
    assert (
        main(
            [
                "bench",
                "--planners",
                "ddm,straight",
                "--family",
                "",
                "--scenario-file",
                str(scenario),
                "--seeds",
                "0-1",
                "--jobs",
                "1",
                "--out",
                str(out),
                "--log-dir",
                str(logs),
                "--quiet",
            ]
        )
        == 0
    )
    rows = {
        (r["planner"], r["seed"]): r
        for r in (json.loads(line)["row"] for line in (out / "results.jsonl").open())
    }
    names = sorted(p.name for p in logs.iterdir())
    assert names == sorted(f"short_{p}_seed{s}.mcap" for p, s in rows)
    for (planner, seed), row in rows.items():
        scans = _read_mcap(logs / f"short_{planner}_seed{seed}.mcap")["/scan"]
        assert len(scans) == int(row["cycles"])
