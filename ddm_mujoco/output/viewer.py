"""The episode live in MuJoCo's own viewer (``mujoco.viewer.launch_passive``), with the planner
drawn into the viewer's user scene as the video draws it (:mod:`~ddm_mujoco.output.overlays`).

The simulation runs in the caller's thread and hands each trajectory sample to the viewer, paced
to real time times ``speed``. The viewer's mouse controls move the camera (it tracks the robot;
double-click or ``Esc`` frees it), ``Space`` pauses and resumes, closing the window ends the run
(:class:`~ddm_mujoco.output.watcher.EpisodeStopped`): what was simulated is still written.

MuJoCo's viewer needs a display: ``DISPLAY`` (X11, or ``xvfb-run`` without a screen) or
``WAYLAND_DISPLAY``, and ``MUJOCO_GL=glfw`` (``ddm-mujoco view`` sets it).
"""

from __future__ import annotations

import os
import threading
import time as _time

import numpy as np

from ddm_mujoco.output.overlays import Overlay, OverlayStyle, draw_planner
from ddm_mujoco.output.watcher import EpisodeStopped, Watcher, WatcherError

SPACE = 32  # GLFW key code
STYLE = OverlayStyle(z=0.06, line_px=3.0, dot=0.05, marker=0.8)  # on the floor, under the robot


class ViewerError(WatcherError):
    """The viewer cannot open (no display, no GLFW)."""


def check_display(env=None) -> None:
    """Raise :class:`ViewerError` unless there is a display to open a window on."""
    env = os.environ if env is None else env
    if not env.get("DISPLAY") and not env.get("WAYLAND_DISPLAY"):
        raise ViewerError(
            "no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY are unset); "
            "on a machine without a screen run it under Xvfb: "
            "xvfb-run -a ddm-mujoco view ..."
        )


class LiveViewer(Watcher):
    """Show the episode in MuJoCo's passive viewer. ``speed``: sim seconds per wall second (0:
    as fast as it runs); ``fps``: samples drawn per sim second (the trajectory is sampled as often);
    ``screenshot``: a PNG of the screen written when the episode ends (needs X11)."""

    def __init__(self, *, speed: float = 1.0, fps: float = 30.0, screenshot=None, ui: bool = False):
        if not (speed >= 0 and np.isfinite(speed)):
            raise ValueError(f"viewer speed must be >= 0 (0: unpaced), got {speed!r}")
        if not (fps > 0 and np.isfinite(fps)):
            raise ValueError(f"viewer fps must be > 0, got {fps!r}")
        self.speed, self.sample_period = float(speed), 1.0 / float(fps)
        self.screenshot, self.ui = screenshot, ui
        self.handle = None
        self.paused = False
        self.frames = 0
        self._plan = self._tracks = self._route = None
        self._status = "-\n-\n-"
        self._trail: list = []

    def _key(self, keycode: int) -> None:  # the viewer's thread
        if keycode == SPACE:
            self.paused = not self.paused

    def start(self, sim) -> None:
        """Open the viewer's window on the episode's model."""
        check_display()
        import mujoco
        import mujoco.viewer

        before = set(threading.enumerate())
        try:
            h = mujoco.viewer.launch_passive(
                sim.model,
                sim.physics.data,
                key_callback=self._key,
                show_left_ui=self.ui,
                show_right_ui=self.ui,
            )
        except Exception as e:  # GLFW without a usable display
            raise ViewerError(f"the viewer did not open: {type(e).__name__}: {e}") from e
        self.handle = h
        self._threads = [t for t in threading.enumerate() if t not in before]  # the viewer's
        with h.lock():
            h.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            h.cam.trackbodyid = sim.info.robot_body
            h.cam.distance, h.cam.elevation, h.cam.azimuth = 14.0, -65.0, 90.0
            h.opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = False  # 360 rays hide the floor
        self._title = f"{sim.scenario.name} / {sim.planner_name} / seed {sim.seed}"
        self._route = sim.route.points
        self._wall0, self._sim0 = _time.perf_counter(), sim.time

    def cycle(self, sim, obs, plan, command, plan_ms) -> None:
        """Keep the cycle's plan, tracks and route for the overlays and the legend."""
        self._plan, self._tracks, self._route = plan, obs.tracks, sim.route.points
        self._status = (
            f"{command[0]:.2f} m/s  {command[1]:+.2f} rad/s\n{plan_ms:.1f} ms\n"
            f"{plan.mode.value}" + (f"\n{plan.note}" if plan.note else "")
        )

    def sample(self, sim, time, pose) -> None:
        """Draw the scene at this sample, paced to real time x ``speed`` (or held while paused)."""
        h = self.handle
        self._trail.append(pose[:2])
        self._pace(time)
        with h.lock():
            scn = h.user_scn
            scn.ngeom = 0
            draw_planner(
                Overlay(scn),
                STYLE,
                pose,
                route=self._route,
                trail=self._trail,
                plan=self._plan,
                tracks=self._tracks or (),
                robot=False,
            )
        self._legend(time)
        h.sync()
        self.frames += 1
        if not h.is_running():
            raise EpisodeStopped("the viewer's window was closed")

    def _legend(self, time: float) -> None:
        import mujoco

        self.handle.set_texts(
            [
                (
                    None,
                    mujoco.mjtGridPos.mjGRID_TOPLEFT,  # locks the viewer itself
                    f"{self._title}\ntime\ncommand\nplanning\nmode",
                    f"\n{time:.1f} s{'  paused (Space resumes)' if self.paused else ''}"
                    f"\n{self._status}",
                )
            ]
        )

    def _pace(self, time: float) -> None:
        """Wait for real time (times ``speed``); hold while paused; stop if the window closed."""
        h = self.handle
        if self.paused:
            self._legend(time)
        while self.paused and h.is_running():
            t0 = _time.perf_counter()
            h.sync()
            _time.sleep(0.02)
            self._wall0 += _time.perf_counter() - t0
        if not h.is_running():
            raise EpisodeStopped("the viewer's window was closed")
        if self.speed > 0:
            wait = self._wall0 + (time - self._sim0) / self.speed - _time.perf_counter()
            if wait > 0:
                _time.sleep(wait)

    def close(self) -> None:
        """Close the window and join the viewer's thread (optionally saving the screenshot
        first)."""
        h, self.handle = self.handle, None
        if h is None:
            return
        try:
            if self.screenshot and h.is_running():
                grab_screen(self.screenshot)
        finally:
            h.close()
            for t in self._threads:  # let its window go before the process ends
                t.join(timeout=5.0)


def grab_screen(path) -> None:
    """The X11 screen as a PNG, cropped to what is drawn (under Xvfb: the viewer's window)."""
    from PIL import ImageGrab

    _time.sleep(0.3)  # let the window draw the last sync
    img = ImageGrab.grab(xdisplay=os.environ.get("DISPLAY"))
    box = img.getbbox()
    (img.crop(box) if box else img).save(path)
