"""Ground-truth tracks: an oracle that measures what perception costs (``[tracking] oracle``).

The planners normally know moving obstacles only through :mod:`ddm_mujoco.nav.tracking`, from the
scans. With ``tracking.oracle = true`` the loop gives them instead, every cycle, the true state of
every moving obstacle the scan shows: at least ``tracking.min_points`` beams of the scan end on its
disc, so the lidar's range, field of view and occlusion apply as they do to the tracker. Each such
track has the obstacle's exact centre, velocity, radius and turn rate; it is moving when faster
than ``tracking.min_speed``; its age counts from when it came into view. Detection, association
and estimation are perfect, and no track is new: each states the uncertainty the tracker's filter
states for a target it has followed for long (:func:`~ddm_mujoco.nav.tracking.steady_covariance`,
with the scans' period), so the predictions the planners make from it grow as from a well-tracked
person's: the future motion is as unknown as to the tracker. What the oracle removes is the
tracker's error: late or missed detections, wrong associations, the estimates' lag and noise.

It is an oracle, for benchmarks (a planner with and without it: how much of the outcome is the
planner's and how much the perception's); a robot never has it.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ddm_mujoco.nav.tracking import Track, TrackerConfig, steady_covariance
from ddm_mujoco.world.lidar import Scan

ON_DISC = 0.02  # m: a beam whose hit lies within the disc's radius plus this ends on the disc
DEFAULT_PERIOD = 0.25  # s between scans assumed at the first scan (the planners' usual period)


class Truth(Protocol):
    """Where the moving obstacles are (the obstacle scripts, :class:`~ddm_mujoco.world.obstacles.
    MotionScripts`, have these)."""

    pos: np.ndarray  # (k, 2) m, centres
    vel: np.ndarray  # (k, 2) m/s
    radius: np.ndarray  # (k,) m


def beams_on_discs(scan: Scan, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(k,) int: how many of ``scan``'s hits lie on each disc (``centres`` (k, 2), ``radii``
    (k,), m), i.e. within its radius + ON_DISC of its centre."""
    hits = scan.hit_points
    if not len(hits) or not len(centres):
        return np.zeros(len(centres), dtype=int)
    d = np.hypot(hits[None, :, 0] - centres[:, :1], hits[None, :, 1] - centres[:, 1:])
    return (d <= radii[:, None] + ON_DISC).sum(axis=1)


class OracleTracker:
    """The true tracks of the moving obstacles a scan shows (see the module's docstring), read
    from ``truth`` at each scan's time: ``update(scan)`` returns them, as
    :meth:`ddm_mujoco.nav.tracking.Tracker.update` returns its own."""

    def __init__(self, truth: Truth, config: TrackerConfig | None = None):
        self.truth = truth
        self.config = config or TrackerConfig()
        self._since: dict[int, float] = {}  # obstacle index -> time it came into view
        self._last: dict[int, tuple[float, float]] = {}  # index -> (time, heading) when fast
        self._time: float | None = None  # s, the last scan's
        self._cov: tuple[float, np.ndarray] | None = None  # (scan period, steady covariance)
        self.tracks: tuple[Track, ...] = ()

    def update(self, scan: Scan) -> tuple[Track, ...]:
        """The tracks at ``scan.time`` of the obstacles the scan shows, where ``truth`` has them
        now."""
        c, t = self.config, float(scan.time)
        positions, velocities, radii = self.truth.pos, self.truth.vel, self.truth.radius
        cov = self._covariance(t)
        shown = beams_on_discs(scan, positions, radii) >= c.min_points
        out = []
        for i in np.flatnonzero(shown):
            i = int(i)
            since = self._since.setdefault(i, t)
            v = np.array(velocities[i], dtype=float)
            speed = float(np.hypot(*v))
            moving = speed > c.min_speed
            out.append(
                Track(
                    id=i,
                    position=np.array(positions[i], dtype=float),
                    velocity=v if moving else np.zeros(2),
                    radius=float(radii[i]),
                    covariance=cov.copy(),
                    age=t - since,
                    moving=moving,
                    seen=t,
                    filter_velocity=v,
                    turn_rate=self._turn_rate(i, t, v, speed) if moving else 0.0,
                )
            )
        for i in np.flatnonzero(~shown):
            self._since.pop(int(i), None)
            self._last.pop(int(i), None)
        self.tracks = tuple(out)
        return self.tracks

    def _covariance(self, t: float) -> np.ndarray:
        """The tracks' covariance at a scan at ``t`` s: the tracker's steady one for the period
        since the last scan (the first scan: for the period to come, unknown yet, taken as the
        planners' 0.25 s until the second scan says)."""
        dt = DEFAULT_PERIOD if self._time is None or t <= self._time else t - self._time
        self._time = t
        if self._cov is None or abs(self._cov[0] - dt) > 1e-9:
            self._cov = (dt, steady_covariance(self.config, dt))
        return self._cov[1]

    def _turn_rate(self, i: int, t: float, v: np.ndarray, speed: float) -> float:
        """rad/s the velocity of obstacle ``i`` turned since the last scan it was fast in (as the
        tracker estimates it: only above twice ``min_speed``; clipped to ``max_turn_rate``)."""
        c = self.config
        if speed <= 2 * c.min_speed:
            self._last.pop(i, None)
            return 0.0
        h = float(np.arctan2(v[1], v[0]))
        before = self._last.get(i)
        self._last[i] = (t, h)
        if before is None or t <= before[0]:
            return 0.0
        turned = float(np.arctan2(np.sin(h - before[1]), np.cos(h - before[1])))
        return float(np.clip(turned / (t - before[0]), -c.max_turn_rate, c.max_turn_rate))
