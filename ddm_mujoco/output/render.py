"""Offscreen rendering to mp4 through MuJoCo (EGL by default, OSMesa as a fallback), with the
planner drawn into the scene in the paper's colours.

Set ``MUJOCO_GL`` before ``mujoco`` is imported (the CLI sets ``egl`` unless told otherwise).
Nothing here is imported when a run has no video, so ``--no-video`` never creates a GL context.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ddm_mujoco.output.overlays import YELLOW, Overlay, OverlayStyle, draw_planner, simplify
from ddm_mujoco.world.constants import GL_HELP

CAMERAS = ("follow", "map", "chase")


class RenderError(RuntimeError):
    """The video cannot be rendered (no OpenGL backend, no ffmpeg, bad settings)."""

    pass


@dataclass(frozen=True)
class VideoConfig:
    """How the mp4 of an episode is rendered (frame rate, size, camera, overlays, quality)."""

    fps: float = 20.0  # frames per second of simulated time
    width: int = 640  # px (even)
    height: int = 480  # px (even)
    camera: str = "follow"  # follow | map | chase
    shadows: bool = False
    lidar_hits: bool = False
    follow_distance: float = 30.0  # m, height of the follow camera's view
    crf: int = 28  # H.264 constant rate factor: 18 near-lossless .. 35 small files

    def __post_init__(self):
        if self.camera not in CAMERAS:
            raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, got {self.camera!r}")
        if not (16 <= self.width <= 1920 and 16 <= self.height <= 1080):
            raise ValueError(
                f"video size must be within 16x16 .. 1920x1080, got {self.width}x{self.height}"
            )
        if self.width % 2 or self.height % 2:
            raise ValueError(
                f"video width and height must be even (yuv420p), got {self.width}x{self.height}"
            )
        if not 0 <= self.crf <= 51:
            raise ValueError(f"crf must be in 0..51, got {self.crf}")
        if not self.fps > 0:
            raise ValueError(f"fps must be > 0, got {self.fps}")
        if not 0 < self.follow_distance < float("inf"):
            raise ValueError(f"follow distance must be > 0 m, got {self.follow_distance}")


def _legend(img: np.ndarray, lines: list[str]) -> np.ndarray:
    """Text in the top-left corner, drawn with Pillow's built-in bitmap font (no GUI toolkit)."""
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    d = ImageDraw.Draw(im)
    h = 14 * len(lines) + 8
    w = 8 + 7 * max(len(s) for s in lines)
    d.rectangle([4, 4, 4 + w, 4 + h], fill=(255, 255, 255))
    for k, s in enumerate(lines):
        d.text((9, 8 + 14 * k), s, fill=(0, 0, 0))
    return np.asarray(im)


class VideoRecorder:
    """Renders frames at ``fps`` of simulated time and streams them to an mp4 (H.264, yuv420p)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | Path,
        config: VideoConfig,
        *,
        route: np.ndarray | None = None,
        title: str = "",
        bounds=None,
    ):
        import imageio.v2 as imageio

        self.config = config
        self.model = model
        self.path = Path(path)
        self.route = simplify(np.asarray(route, dtype=float)) if route is not None else None
        self.title = title
        self.bounds = bounds
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, config.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, config.height)
        try:
            self.renderer = mujoco.Renderer(
                model, height=config.height, width=config.width, max_geom=4000
            )
        except Exception as e:  # no GL backend
            raise RenderError(
                GL_HELP.format(gl=os.environ.get("MUJOCO_GL", "(unset)"), err=e)
            ) from e
        self.opt = mujoco.MjvOption()
        self.opt.sitegroup[:] = 0  # hide the lidar sites
        self.opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = False  # 360 rays would hide the floor
        self.cam = mujoco.MjvCamera()
        if config.camera == "chase":
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self.cam.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "chase")
        else:
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            self.cam.elevation = -90.0
            self.cam.azimuth = 90.0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = imageio.get_writer(
            str(self.path),
            fps=config.fps,
            codec="libx264",
            pixelformat="yuv420p",
            macro_block_size=2,
            quality=None,
            output_params=["-crf", str(config.crf), "-preset", "veryfast"],
            ffmpeg_log_level="error",
        )
        self.frames = 0
        self.next_time = 1.0 / config.fps  # frame k shows simulated time k / fps, k = 1, 2, ...
        self.trail: list[tuple[float, float]] = []

    def set_route(self, route: np.ndarray) -> None:
        """A new global path (the ``mapping`` route mode replans it every cycle)."""
        self.route = simplify(np.asarray(route, dtype=float))

    def maybe_frame(
        self, data: mujoco.MjData, pose, plan=None, scan_hits=None, status: str = "", tracks=()
    ) -> None:
        """Render a frame when the video's next frame time has come."""
        t = float(data.time)
        self.trail.append(pose[:2])
        if t + 1e-9 < self.next_time:
            return
        self.frame(data, pose, plan, scan_hits, status, tracks)
        self.next_time = (self.frames + 1) / self.config.fps

    def frame(self, data, pose, plan=None, scan_hits=None, status: str = "", tracks=()) -> None:
        """Render one frame with the planner's overlays and write it."""
        c = self.config
        if c.camera == "follow":
            self.cam.lookat[:] = [pose[0], pose[1], 0.0]
            self.cam.distance = c.follow_distance
        elif c.camera == "map" and self.bounds is not None:
            x0, y0, x1, y1 = self.bounds
            self.cam.lookat[:] = [(x0 + x1) / 2, (y0 + y1) / 2, 0.0]
            self.cam.distance = 1.0 * max(x1 - x0, (y1 - y0) * c.width / c.height)
        r = self.renderer
        r.update_scene(data, camera=self.cam, scene_option=self.opt)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = c.shadows
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = c.shadows
        px = max(2.0, c.height / 160)  # line width, pixels
        m_per_px = 2 * self.cam.distance * np.tan(np.deg2rad(22.5)) / c.height  # fovy 45 deg
        k = min(1.0, self.cam.distance / 30.0) if c.camera != "chase" else 1.0  # marker scale
        dot = max(0.15 * k, 2.0 * m_per_px) if c.camera != "chase" else 0.15
        ov = Overlay(r.scene)
        draw_planner(
            ov,
            OverlayStyle(line_px=px, dot=dot, marker=k),
            pose,
            route=self.route,
            trail=self.trail,
            plan=plan,
            tracks=tracks,
        )
        if c.lidar_hits and scan_hits is not None:
            for h in scan_hits:
                ov.dot(h, 0.3, 0.06, YELLOW)
        img = r.render()
        lines = [self.title, f"t = {data.time:6.1f} s"] + ([status] if status else [])
        self.writer.append_data(_legend(img, [s for s in lines if s]))
        self.frames += 1

    def close(self) -> None:
        """Finish the mp4 (the encoder flushed) and free the renderer."""
        try:
            self.writer.close()
        finally:
            self.renderer.close()
