"""Sensor faults: the robot survives them, treats invalid readings as unknown, never crashes."""

import numpy as np
import pytest

from ddm_mujoco.scenario import ScenarioError, builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode
from ddm_mujoco.world.faults import FaultConfig, SensorFaults
from ddm_mujoco.world.lidar import raw_to_scan

ANG = np.deg2rad(np.arange(360.0))


def scan_at(t, r=5.0):
    return raw_to_scan(np.full(360, r), ANG, 10.0, t, (0.0, 0.0, 0.0))


def test_invalid_readings_become_unknown():
    f = SensorFaults(FaultConfig(dropout=0.2, nan_rate=0.1, inf_rate=0.1), np.random.default_rng(0))
    s = f.apply(scan_at(0.0))
    bad = ~s.valid
    assert 0.25 < bad.mean() < 0.5
    assert np.all(np.isnan(s.ranges[bad])) and not s.hit[bad].any()
    assert f.corrupted == bad.sum()


def test_noise_only_touches_hits_and_stays_in_range():
    f = SensorFaults(FaultConfig(noise_std=0.05), np.random.default_rng(0))
    s = f.apply(scan_at(0.0))
    assert 0.03 < np.std(s.ranges - 5.0) < 0.07
    free = f.apply(raw_to_scan(np.full(360, -1.0), ANG, 10.0, 0.1, (0, 0, 0)))
    assert np.all(free.ranges == 10.0)


def test_frozen_and_delayed_scans():
    f = SensorFaults(FaultConfig(freeze_every=1.0, freeze_cycles=3), np.random.default_rng(0))
    times = [f.apply(scan_at(0.25 * k)).time for k in range(8)]
    assert times == [0.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0, 1.75]
    d = SensorFaults(FaultConfig(delay_cycles=2), np.random.default_rng(0))
    times = [d.apply(scan_at(0.25 * k)).time for k in range(5)]
    assert times == [0.0, 0.0, 0.0, 0.25, 0.5]


@pytest.mark.parametrize(
    "faults",
    [
        {"noise_std": 0.03},
        {"dropout": 0.1},
        {"nan_rate": 0.05, "inf_rate": 0.05},
        {"freeze_every": 4.0, "freeze_cycles": 3},
        {"delay_cycles": 1},
    ],
)
def test_robot_reaches_the_goal_through_mild_faults(faults):
    over = {"time_limit": 90.0, **{f"faults.{k}": v for k, v in faults.items()}}
    sc = load_scenario(builtin_path("crossing"), over)
    m = run_episode(sc).metrics
    assert m["outcome"] == "success", m["outcome"]
    assert m["sensor_faults"] is not None and not m["nan_in_state"]
    # The faults did happen, as often as asked (every cycle's scan of 360 beams goes through them).
    got = m["sensor_faults"]
    readings = 360 * m["cycles"]
    invalid = 1.0 - (1.0 - faults.get("dropout", 0.0)) * (1.0 - faults.get("nan_rate", 0.0)) * (
        1.0 - faults.get("inf_rate", 0.0)
    )
    assert got["corrupted_readings"] == pytest.approx(invalid * readings, rel=0.1, abs=0)
    if "freeze_every" in faults:  # 3 frozen cycles every 4 s of scans
        expect = faults["freeze_cycles"] * m["sim_time"] / faults["freeze_every"]
        assert got["frozen_cycles"] == pytest.approx(expect, abs=faults["freeze_cycles"] + 1)
    else:
        assert got["frozen_cycles"] == 0


def test_a_blind_robot_never_drives_into_the_unknown():
    sc = load_scenario(
        builtin_path("crossing"), {"time_limit": 40.0, "stuck_time": 15.0, "faults.dropout": 1.0}
    )
    m = run_episode(sc).metrics
    assert m["outcome"] in ("stuck", "timeout") and m["collisions"] == 0
    assert m["path_length"] < 0.5 and m["planner_failures"] == m["cycles"]


@pytest.mark.parametrize(
    "over,match",
    [
        ({"faults.dropout": 1.5}, "probability"),
        ({"faults.delay_cycles": 1.5}, "integer"),
        ({"faults.noise": 0.1}, "did you mean 'noise_std'"),
    ],
)
def test_bad_fault_settings(over, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(builtin_path("crossing"), over)
