"""Rendering: a short run renders to mp4 with the overlays; --no-video never touches OpenGL."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ddm_mujoco.cli import main


def colour_mask(frames, rgb_test):
    return np.array(
        [
            rgb_test(f[..., 0].astype(int), f[..., 1].astype(int), f[..., 2].astype(int)).sum()
            for f in frames
        ]
    )


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = tmp_path_factory.mktemp("render") / "run"
    rc = main(
        [
            "run",
            "crossing",
            "--set",
            "time_limit=4",
            "--out",
            str(out),
            "--quiet",
            "--size",
            "320x240",
            "--fps",
            "10",
            "--report",
        ]
    )
    assert rc == 0
    return out


def test_short_run_renders_frames_of_the_right_count_and_size(rendered):
    import imageio.v3 as iio

    frames = iio.imread(rendered / "episode.mp4", index=None)
    m = json.loads((rendered / "metrics.json").read_text())
    assert frames.shape[1:] == (240, 320, 3)
    assert len(frames) == m["video_frames"] == round(m["sim_time"] * 10)
    assert all(f.std() > 10 for f in frames)  # not blank


def test_overlay_colours_appear(rendered):
    import imageio.v3 as iio

    frames = iio.imread(rendered / "episode.mp4", index=None)[2:]
    red = colour_mask(frames, lambda r, g, b: (r > 190) & (g < 80) & (b < 80))
    cyan = colour_mask(frames, lambda r, g, b: (r < 90) & (g > 170) & (b > 180))
    green = colour_mask(frames, lambda r, g, b: (r < 110) & (g > 160) & (b < 110))
    assert (red > 5).all() and (cyan > 20).all() and (green > 5).all()


def test_report_embeds_video_plot_and_metrics(rendered):
    html = (rendered / "report.html").read_text()
    assert "src='episode.mp4'" in html and "src='trajectory.png'" in html
    assert "outcome" in html and "real_time_factor" in html


def test_no_video_never_creates_a_gl_context(tmp_path):
    env = dict(os.environ, MUJOCO_GL="no-such-backend")
    out = tmp_path / "o"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "ddm_mujoco.cli",
            "run",
            "empty",
            "--no-video",
            "--quiet",
            "--set",
            "time_limit=2",
            "--out",
            str(out),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    assert (out / "metrics.json").exists() and not (out / "episode.mp4").exists()


def test_bad_gl_backend_with_video_is_a_clear_error(tmp_path):
    env = dict(os.environ, MUJOCO_GL="no-such-backend")
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "ddm_mujoco.cli",
            "run",
            "empty",
            "--quiet",
            "--set",
            "time_limit=1",
            "--out",
            str(tmp_path / "o"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2
    assert "MUJOCO_GL" in p.stderr and "--no-video" in p.stderr and "Traceback" not in p.stderr
