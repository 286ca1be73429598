"""The stepping API: Simulation.reset/step driven by hand, and run_episode as that loop."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ddm_mujoco import Simulation, run_episode
from ddm_mujoco.scenario import builtin_path, load_scenario

ROOT = Path(__file__).resolve().parents[1]
TIMING = ("wall_time", "real_time_factor", "plan_time_ms")


def test_commands_drive_the_robot_at_the_commanded_speed_and_turn_rate():
    sim = Simulation.from_name("empty", seed=0)
    with pytest.raises(RuntimeError, match="before reset"):
        sim.step((1.0, 0.0))
    obs = sim.reset()
    assert sim.period == 0.25 and obs.pose[:2] == pytest.approx((0.0, 0.0), abs=1e-3)
    poses = []
    for _ in range(24):  # 6 s at 0.8 m/s straight ahead
        obs, info = sim.step((0.8, 0.0))
        poses.append((info.time, *obs.pose))
        assert info.command == (0.8, 0.0) and info.outcome is None
    t, x, y, _ = np.array(poses).T
    assert np.diff(t) == pytest.approx(0.25)
    steady = t >= 2.0  # after the wheels' spin-up
    speed = np.diff(x[steady]) / np.diff(t[steady])
    assert speed.mean() == pytest.approx(0.8, rel=0.03) and abs(y[-1]) < 0.05
    yaw0 = obs.pose[2]
    for _ in range(8):
        obs, _ = sim.step((0.0, 1.0))
    turned = np.unwrap([yaw0, obs.pose[2]])[1] - yaw0
    assert turned == pytest.approx(2.0, rel=0.1)  # 1 rad/s for 2 s (less the spin-up)


def test_the_episode_ends_at_the_destination_and_then_refuses_steps():
    sim = Simulation.from_name("empty", seed=0)
    obs = sim.reset()
    while not sim.done:
        obs, info = sim.step(sim.planner.plan(obs))
    assert obs is None and info.outcome == "success" and sim.metrics()["outcome"] == "success"
    assert np.hypot(*(sim.trajectory[-1, 1:3] - (20.0, 0.0))) <= 0.5
    with pytest.raises(RuntimeError, match="ended"):
        sim.step((1.0, 0.0))


def test_run_episode_is_the_simulation_stepped_with_its_planner():
    sc = load_scenario(builtin_path("yield"))  # a mover: tracking, prediction, speed control
    ep = run_episode(sc, seed=3)
    sim = Simulation(sc, seed=3)
    obs = sim.reset()
    while obs is not None:
        obs, _ = sim.step(sim.planner.plan(obs))
    mine = {k: v for k, v in sim.metrics().items() if k not in TIMING}
    assert mine == {k: v for k, v in ep.metrics.items() if k not in TIMING}
    assert np.array_equal(sim.trajectory[:, :8], ep.trajectory[:, :8], equal_nan=True)


def test_the_examples_run_and_importing_the_package_does_not_import_mujoco():
    env = {**os.environ, "MUJOCO_GL": "disable"}
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "drive_by_hand.py")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("success") == 2
    probe = (
        "import sys, ddm_mujoco; ddm_mujoco.diffusion_coordinates; print('mujoco' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "False"


def test_bad_settings_known_before_the_start_are_exit_2_with_the_reason(tmp_path, capsys):
    from ddm_mujoco.cli import main

    for setting, says in [
        ("time_limit=-1", "time_limit must be > 0"),
        ("robot.speed=5", "more than the diffbot robot's wheels can drive (2.00 m/s"),
        ("planner.resolution=0.02", "grid points; the diffusion maps take at most"),
    ]:
        assert (
            main(
                [
                    "run",
                    "empty",
                    "--no-video",
                    "--quiet",
                    "--out",
                    str(tmp_path / "x"),
                    "--set",
                    setting,
                ]
            )
            == 2
        )
        err = capsys.readouterr().err
        assert says in err and err.count("empty.toml") == 1, err
    assert not (tmp_path / "x" / "metrics.json").exists()  # nothing ran
