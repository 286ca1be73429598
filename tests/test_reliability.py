"""Determinism across processes, numerical robustness, degenerate situations, parser fuzzing."""

import multiprocessing as mp
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ddm_mujoco.core.diffusion import diffusion_coordinates
from ddm_mujoco.core.pathfinder import find_path
from ddm_mujoco.scenario import ScenarioError, builtin_path, load_scenario, parse_scenario
from ddm_mujoco.simulation import run_episode


def _episode(seed):
    sc = load_scenario(builtin_path("crowd"), {"time_limit": 12.0})
    ep = run_episode(sc, seed=seed)
    m = dict(ep.metrics)
    for k in ("wall_time", "real_time_factor", "plan_time_ms"):
        m.pop(k)
    return m, ep.trajectory[:, :6].tobytes()


def test_same_seed_is_bit_identical_in_process_and_in_a_worker_process():
    here = _episode(4)
    again = _episode(4)
    with mp.get_context("spawn").Pool(1) as pool:
        there = pool.apply(_episode, (4,))
    assert here == again == there
    assert _episode(5)[1] != here[1]


def test_collinear_points_tiny_and_huge_sigma():
    line = np.column_stack([np.arange(40.0), np.zeros(40)])
    for sigma in (1e-6, 1.0, 1e6):
        H = diffusion_coordinates(line, sigma=sigma)
        assert np.all(np.isfinite(H))
    H = diffusion_coordinates(line, sigma=1.0)
    res = find_path(line, H, 0, 39, radius=1.5)
    assert res.success and res.path == list(range(40))


def test_a_moving_obstacle_ramming_a_standing_robot_is_a_metric_not_an_exception():
    sc = load_scenario(
        builtin_path("empty"),
        {
            "time_limit": 15.0,
            "robot.speed": 0.05,
            "obstacles": [
                {
                    "name": "ram",
                    "position": [-6.0, 0.0],
                    "radius": 1.0,
                    "motion": "linear",
                    "speed": 1.5,
                    "heading": 0.0,
                }
            ],
        },
    )
    m = run_episode(sc, planner="ddm-paper").metrics
    # ddm-paper does not dodge; the 1.5 m/s disc hits the crawling robot: one event, on record
    assert m["outcome"] == "collision" and m["complete"] and m["error"] is None
    assert [e["obstacle"] for e in m["collision_events"]] == ["mover:ram"]
    assert not m["nan_in_state"]


keys = st.sampled_from(
    [
        "name",
        "start",
        "destination",
        "time_limit",
        "timestep",
        "seed",
        "map",
        "robot",
        "planner",
        "obstacles",
        "lidar",
        "faults",
        "bogus",
    ]
)
values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-5, 200)
    | st.floats(-1e3, 1e3)
    | st.just(float("nan"))
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)


base = st.fixed_dictionaries(
    {"name": st.just("f"), "start": st.just([0.0, 0.0, 0.0]), "destination": st.just([5.0, 0.0])}
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(base, st.dictionaries(keys, values, max_size=6))
def test_parser_raises_only_scenario_errors(required, data):
    data = {**required, **{k: v for k, v in data.items() if v is not None}}
    try:
        parse_scenario(data, "fuzz.toml")
    except ScenarioError as e:
        assert "fuzz.toml" in str(e)


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=200))
def test_malformed_toml_is_a_scenario_error(tmp_path_factory, text):
    f = tmp_path_factory.mktemp("fz") / "s.toml"
    f.write_text(text)
    try:
        load_scenario(f)
    except ScenarioError:
        pass
    except tomllib.TOMLDecodeError:  # pragma: no cover - must never escape
        pytest.fail("TOML error escaped")


def test_a_boxed_in_robot_ends_stuck():
    ring = [
        {"name": f"b{k}", "position": [1.6 * np.cos(a), 1.6 * np.sin(a)], "radius": 0.7}
        for k, a in enumerate(np.linspace(0, 2 * np.pi, 9)[:-1])
    ]
    sc = load_scenario(
        builtin_path("empty"), {"time_limit": 60.0, "stuck_time": 12.0, "obstacles": ring}
    )
    m = run_episode(sc).metrics
    # no gap of the ring fits the robot: it ends stuck, without touching the ring
    assert m["outcome"] == "stuck" and m["collisions"] == 0
    assert 12.0 < m["sim_time"] < 12.0 + 2.0 and not m["nan_in_state"]


@settings(max_examples=80, deadline=None)
@given(
    st.lists(
        st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=3),
        min_size=0,
        max_size=12,
    ),
    st.floats(allow_nan=True, allow_infinity=True),
)
def test_planner_core_raises_only_value_errors(raw, sigma):
    try:
        pts = np.array(raw, dtype=float)
    except ValueError:
        return  # ragged lists are not arrays
    try:
        H = diffusion_coordinates(pts, sigma=sigma)
    except ValueError:
        return
    assert np.all(np.isfinite(H))


def test_ctrl_c_on_the_command_line_keeps_the_files(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "o"
    # A slow robot: the episode lasts far longer than the wait below, however fast the loop runs.
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ddm_mujoco.cli",
            "run",
            "paper-dynamic",
            "--no-video",
            "--quiet",
            "--out",
            str(out),
            "--set",
            "robot.speed=0.2",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, MUJOCO_GL="egl"),
        # Ctrl-C as in a terminal: a shell's background job (as CI may be) ignores SIGINT, and a
        # child inherits that; the run rightly leaves an ignored SIGINT ignored.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    t0 = time.monotonic()
    while not out.exists() and time.monotonic() - t0 < 60:  # the scenario is loaded ...
        time.sleep(0.1)
    time.sleep(3.0)  # ... and the episode is under way
    assert p.poll() is None, p.communicate()  # still running when the signal comes
    p.send_signal(signal.SIGINT)
    out_text, err = p.communicate(timeout=60)
    assert p.returncode == 130, (p.returncode, out_text, err)
    import json

    m = json.loads((out / "metrics.json").read_text())
    assert m["complete"] is False and m["outcome"] == "incomplete" and m["sim_time"] > 0
    assert (out / "trajectory.csv").stat().st_size > 0 and (out / "trajectory.png").exists()


def test_a_reader_that_stops_reading_ends_the_command_quietly():
    """``ddm-mujoco list | head -1``: standard output's reader goes away (here before the command
    writes a line); the command stops with 141 (128 + SIGPIPE) as a Unix tool does, without a
    traceback."""
    import os
    import subprocess
    import sys

    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first line
    p = subprocess.run(
        [sys.executable, "-m", "ddm_mujoco.cli", "list"],
        stdout=w,
        stderr=subprocess.PIPE,
        text=True,
        timeout=120,
    )
    os.close(w)
    assert p.returncode == 141, p.stderr
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr


def test_ctrl_c_while_the_outputs_are_written_keeps_metrics_and_trajectory(tmp_path, monkeypatch):
    """A Ctrl-C that lands after the run, while its plot is drawn: exit 130, and metrics.json and
    trajectory.csv are there, whole."""
    import json

    from ddm_mujoco import cli
    from ddm_mujoco.output import outputs

    def interrupted(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(outputs, "plot_trajectory", interrupted)
    out = tmp_path / "o"
    try:
        rc = cli.main(["run", "empty", "--no-video", "--quiet", "--out", str(out)])
    except KeyboardInterrupt:
        pytest.fail("the Ctrl-C escaped the command")
    assert rc == 130
    m = json.loads((out / "metrics.json").read_text())
    assert m["complete"] is True and m["outcome"] == "success"
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) > 100 and rows[-1].count(",") == rows[0].count(",")


@pytest.mark.parametrize(
    "obstacle, message",
    [
        (
            {"motion": "patrol", "waypoints": True},
            r"obstacles\[0\]\.waypoints must be a non-empty list",
        ),
        (
            {"motion": "patrol", "waypoints": float("inf")},
            r"obstacles\[0\]\.waypoints must be a non-empty list",
        ),
        ({"speed": 1e12}, r"obstacles\[0\]\.speed does nothing for a static obstacle"),
        ({"heading": 1e12}, r"obstacles\[0\]\.heading does nothing for a static obstacle"),
        (
            {"motion": "random", "waypoints": [[1.0, 1.0]]},
            r"obstacles\[0\]\.waypoints does nothing for a random",
        ),
        (
            {"motion": "linear", "region": [0, 0, 9, 9]},
            r"obstacles\[0\]\.region does nothing for a linear",
        ),
        ({"name": 3}, r"obstacles\[0\]\.name must be a string, got 3"),
        ({"name": ""}, r"obstacles\[0\]\.name must be a non-empty string"),
    ],
)
def test_an_obstacle_key_of_the_wrong_shape_or_for_another_motion_is_refused(obstacle, message):
    data = {
        "name": "s",
        "start": [0.0, 0.0, 0.0],
        "destination": [5.0, 0.0],
        "obstacles": [{"position": [2.0, 2.0], **obstacle}],
    }
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(data, "s.toml")


@pytest.mark.parametrize(
    "key, value",
    [
        ("name", 0),
        ("name", [1, 2, 3]),
        ("name", {"a": 1}),
        ("name", ""),
        ("description", float("nan")),
        ("description", 3),
    ],
)
def test_a_name_or_description_that_is_not_a_string_is_refused(key, value):
    data = {"name": "s", "start": [0.0, 0.0, 0.0], "destination": [5.0, 0.0], key: value}
    with pytest.raises(ScenarioError, match=rf"s\.toml: {key} must be a"):
        parse_scenario(data, "s.toml")


def test_every_built_in_scenario_loads():
    from ddm_mujoco.scenario import builtin_names

    for name in builtin_names():
        assert load_scenario(builtin_path(name)).name == name


def test_a_swallowed_ctrl_c_is_remembered_by_every_enclosing_block():
    import signal

    from ddm_mujoco import interrupts

    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal
    try:
        _swallowed_ctrl_c_is_remembered(interrupts)
    finally:
        signal.signal(signal.SIGINT, before)


def _swallowed_ctrl_c_is_remembered(interrupts) -> None:
    import os
    import signal
    import time

    with interrupts.remembered() as outer:
        with interrupts.remembered() as inner:
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1.0)  # the handler runs here
                raise AssertionError("no KeyboardInterrupt")
            except KeyboardInterrupt:
                pass  # as a library that swallows it would
        assert inner() and outer()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    with interrupts.remembered() as fresh:
        assert not fresh()


def test_a_ctrl_c_that_comes_out_of_plan_as_another_error_is_a_ctrl_c_not_a_crash(monkeypatch):
    """SIGINT inside a compiled call comes back as ``SystemError`` ("a result with an exception
    set"): the episode ends interrupted, without a planner error, as on any Ctrl-C."""
    import os
    import signal
    import time

    from ddm_mujoco.nav.planners.ddm import DDMPlanner

    plan = DDMPlanner.plan
    calls = []

    def interrupted_plan(self, obs):
        calls.append(obs.time)
        if len(calls) < 5:
            return plan(self, obs)
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # the handler runs here
        except KeyboardInterrupt as e:
            raise SystemError("<built-in function> returned a result with an exception set") from e
        raise AssertionError("no KeyboardInterrupt")

    monkeypatch.setattr(DDMPlanner, "plan", interrupted_plan)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal
    try:
        ep = run_episode(load_scenario(builtin_path("empty")))
    finally:
        signal.signal(signal.SIGINT, before)
    assert len(calls) == 5
    assert ep.metrics["complete"] is False and ep.metrics["outcome"] == "incomplete"
    assert ep.metrics["error"] is None, ep.metrics["error"]
