"""Sweeps that never lose finished work: journal, kill + resume, timeouts, retries, refusals."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from ddm_mujoco.bench import cases as bench
from ddm_mujoco.bench.sweep import JOURNAL, MANIFEST, Journal, run_cases
from ddm_mujoco.cli import main

SWEEP = [
    "bench",
    "--planners",
    "straight",
    "--family",
    "headon",
    "--seeds",
    "0-9",
    "--jobs",
    "2",
    "--quiet",
]


def _csv(path, drop=bench.TIMING):
    return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(open(path))]


def _lines(path):
    return path.read_text().splitlines() if path.exists() else []


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted sweep's results.csv (timing columns aside)."""
    out = tmp_path_factory.mktemp("ref") / "b"
    assert main([*SWEEP, "--out", str(out)]) == 0
    return _csv(out / "results.csv")


def _start(out, executor):
    env = {**os.environ, "MUJOCO_GL": "disable"}
    return subprocess.Popen(
        [sys.executable, "-m", "ddm_mujoco.cli", *SWEEP, "--executor", executor, "--out", str(out)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C reaches it even where this test runs with SIGINT ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


@pytest.mark.parametrize("executor", ["local", "ray"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_a_killed_sweep_keeps_its_rows_and_resume_finishes_it(tmp_path, reference, sig, executor):
    if executor == "ray":
        pytest.importorskip("ray")
    out = tmp_path / "b"
    proc = _start(out, executor)
    t0 = time.monotonic()
    while len(_lines(out / JOURNAL)) < 2:  # kill it after two episodes have finished
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() - t0 < 120
        time.sleep(0.02)
    proc.send_signal(sig)
    proc.wait(timeout=60)
    time.sleep(1.0)  # a killed parent's orphaned workers cannot write to the journal
    k = len(_lines(out / JOURNAL))
    rows = Journal(out / JOURNAL).read()
    assert 2 <= len(rows) == k < 10  # every line a complete row, none lost, not all done
    if sig == signal.SIGINT:  # Ctrl-C: exit 130, results.csv and summary.md from what exists
        assert proc.returncode == 130
        assert len(_csv(out / "results.csv")) == k
        assert (out / "summary.md").exists()
        assert json.loads((out / MANIFEST).read_text())["complete"] is False
    else:
        assert proc.returncode == -signal.SIGKILL
    with open(out / JOURNAL, "a") as f:  # and a partial line, as a kill mid-write leaves it
        f.write('{"case": ["headon", "stra')
    assert main([*SWEEP, "--executor", executor, "--out", str(out), "--resume"]) == 0
    m = json.loads((out / MANIFEST).read_text())
    assert m["runs"][-1]["cases"] == 10 - k and m["complete"] is True  # exactly the rest was run
    assert len(Journal(out / JOURNAL).read()) == 10 == len(_lines(out / JOURNAL))
    assert _csv(out / "results.csv") == reference


def test_an_existing_sweep_is_never_overwritten_and_resume_checks_the_case_list(tmp_path, capsys):
    out = tmp_path / "b"
    args = [
        "bench",
        "--planners",
        "straight",
        "--family",
        "headon",
        "--seeds",
        "0",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    before = (out / JOURNAL).read_text()
    assert main(args) == 2
    assert "--resume" in capsys.readouterr().err
    assert (out / JOURNAL).read_text() == before
    assert main([*args[:6], "0-1", *args[7:], "--resume"]) == 2
    err = capsys.readouterr().err
    assert "seeds: recorded [0], now [0, 1]" in err
    assert main([*args, "--resume", "--set", "planner.period=0.5"]) == 2
    assert "set: recorded {}" in capsys.readouterr().err
    assert main([*args, "--resume"]) == 0  # nothing left: runs no case
    assert json.loads((out / MANIFEST).read_text())["runs"][-1]["cases"] == 0
    assert main([*args, "--force"]) == 0
    m = json.loads((out / MANIFEST).read_text())
    assert len(m["runs"]) == 1 and m["cases"] == [["headon", "straight", 0]]
    assert m["versions"]["mujoco"] and m["versions"]["numpy"] and m["command"]
    assert main(["bench", "--out", str(tmp_path / "c"), "--set", "planner.nonsense=1"]) == 2
    assert "nonsense" in capsys.readouterr().err


def test_retry_errors_reruns_only_the_error_rows(tmp_path, monkeypatch):
    out = tmp_path / "b"
    args = [
        "bench",
        "--planners",
        "straight",
        "--family",
        "headon",
        "--seeds",
        "0-2",
        "--quiet",
        "--jobs",
        "2",
        "--out",
        str(out),
    ]
    real = bench.run_case

    def flaky(family, planner, seed, params=None):
        if seed == 1:
            raise RuntimeError("boom")
        return real(family, planner, seed, params)

    monkeypatch.setattr(bench, "run_case", flaky)  # the forked workers run the patch
    assert main(args) == 0
    assert [r["outcome"] == "error" for r in _csv(out / "results.csv")] == [False, True, False]
    monkeypatch.setattr(bench, "run_case", real)
    assert main([*args, "--resume"]) == 0  # error rows are rows
    assert json.loads((out / MANIFEST).read_text())["runs"][-1]["cases"] == 0
    assert main([*args, "--resume", "--retry-errors"]) == 0
    assert json.loads((out / MANIFEST).read_text())["runs"][-1]["cases"] == 1
    assert all(r["outcome"] != "error" for r in _csv(out / "results.csv"))


_REAL_CASE = bench.run_case


def _fake_case(family, planner, seed, params=None):
    """A stand-in episode: seed 1 hangs, seed 2's worker dies on the first try, seed 3's always."""
    marker = os.path.join(os.environ["SWEEP_TEST_DIR"], f"tried_{seed}")
    if seed == 1:
        time.sleep(600)
    if seed == 3 or (seed == 2 and not os.path.exists(marker)):
        open(marker, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return _REAL_CASE(family, planner, seed, params)


def test_a_hanging_episode_times_out_and_a_dead_worker_is_retried_once(tmp_path, monkeypatch):
    monkeypatch.setenv("SWEEP_TEST_DIR", str(tmp_path))
    monkeypatch.setattr(bench, "run_case", _fake_case)
    out = tmp_path / "b"
    t0 = time.monotonic()
    rc = main(
        [
            "bench",
            "--planners",
            "straight",
            "--family",
            "headon",
            "--seeds",
            "0-3",
            "--jobs",
            "2",
            "--quiet",
            "--episode-timeout",
            "3",
            "--out",
            str(out),
        ]
    )
    assert rc == 0 and time.monotonic() - t0 < 60
    rows = {int(r["seed"]): r for r in _csv(out / "results.csv", drop=())}
    # seed 2 on its second try
    assert rows[0]["outcome"] != "error" and rows[2]["outcome"] != "error"
    assert (
        rows[1]["outcome"] == "error"
        and "timeout" in rows[1]["error"]
        and "3 s" in rows[1]["error"]
    )
    assert (
        rows[3]["outcome"] == "error"
        and "died" in rows[3]["error"]
        and "2 times" in rows[3]["error"]
    )


def test_ray_tasks_time_out_and_lost_workers_become_error_rows():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        # lambdas travel to the Ray workers by value (this module is not importable there)
        rows = {}
        err = lambda c, e: {"error": e}  # noqa: E731
        run_cases(
            lambda s: time.sleep(s),
            [(0.1,), (600,), (1,)],
            rows.__setitem__,
            err,
            executor="ray",
            timeout=5,
            progress=False,
        )
        assert rows[0] is None and rows[2] is None  # time.sleep's row
        assert "timeout" in rows[1]["error"]
        rows = {}
        run_cases(
            lambda code: os._exit(code),
            [(1,)],
            rows.__setitem__,
            err,
            executor="ray",
            timeout=60,
            progress=False,
        )
        assert "error" in rows[0]  # the worker died on every try
    finally:
        ray.shutdown()
