"""Footprint guard: check a velocity command against the robot's real footprint before it is sent.

The local grid keeps a circle free around every path point, but a box robot's corners reach beyond
its planning circle when it turns (the Jackal's half diagonal is 0.333 m, its planning radius
0.254 m). The guard rolls the command (v, omega) forward over ``horizon`` seconds and tests the
footprint (box or disc, grown by ``margin``) against the obstacle points the robot knows (this
scan's hits and, in ``mapping`` mode, the mapped obstacles it cannot see now). When the command
would touch one, it takes the first safe command of a fixed list: slower, turning in place, the
other way round, straight on, stopping. :func:`back_up` is the way out when it keeps stopping: a
short reverse arc whose footprint stays clear of every known point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddm_mujoco.nav.kinematics import arcs


@dataclass(frozen=True)
class Footprint:
    """The robot's outline in its own frame: a box (half extents) or, with ``box`` None, a disc."""

    radius: float  # m, disc radius (or the box's circumscribed radius)
    box: tuple[float, float] | None = None  # m, half length (x, forward) and half width (y)


def in_footprint(fp: Footprint, dx, dy, yaw, margin: float) -> np.ndarray:
    """Whether offsets (dx, dy) (world frame, m) from a pose of heading ``yaw`` lie in the
    footprint grown by ``margin`` (arrays broadcast against each other)."""
    if fp.box is None:
        return np.hypot(dx, dy) < fp.radius + margin
    c, s = np.cos(yaw), np.sin(yaw)
    bx, by = c * dx + s * dy, -s * dx + c * dy
    return (np.abs(bx) < fp.box[0] + margin) & (np.abs(by) < fp.box[1] + margin)


def inside(fp: Footprint, poses: np.ndarray, pts: np.ndarray, margin: float) -> np.ndarray:
    """(K, M): whether point m lies in the footprint grown by ``margin`` at pose k."""
    return in_footprint(
        fp,
        pts[None, :, 0] - poses[:, None, 0],
        pts[None, :, 1] - poses[:, None, 1],
        poses[:, None, 2],
        margin,
    )


def touches(fp: Footprint, poses: np.ndarray, pts: np.ndarray, margin: float) -> np.ndarray:
    """For each pose (K, 3), whether any point of ``pts`` (M, 2) lies in the grown footprint."""
    if not len(pts):
        return np.zeros(len(poses), dtype=bool)
    return inside(fp, poses, pts, margin).any(axis=1)


def rollout(pose, v: float, w: float, horizon: float, steps: int) -> np.ndarray:
    """Unicycle poses (steps, 3) at horizon/steps, 2 horizon/steps, ..., horizon."""
    t = np.linspace(horizon / steps, horizon, steps)
    X, Y, TH = arcs(pose, [v], [w], t)
    if abs(w) < 1e-6:
        TH = np.full((1, steps), float(pose[2]))
    return np.column_stack([X[0], Y[0], TH[0]])


def in_reach(fp: Footprint, pose: np.ndarray, pts, margin: float, travel: float) -> np.ndarray:
    """The points a roll-out of ``travel`` m could touch, less those already inside the grown
    footprint (a touch in progress)."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    pts = pts[np.hypot(*(pts - pose[:2]).T) < fp.radius + margin + travel] if len(pts) else pts
    if len(pts):
        pts = pts[~inside(fp, pose[None], pts, margin)[0]]
    return pts


def guard(
    fp: Footprint,
    pose,
    v: float,
    w: float,
    pts: np.ndarray,
    *,
    horizon: float = 0.5,
    margin: float = 0.02,
    steps: int = 10,
) -> tuple[float, float, bool]:
    """(v, omega) to send and whether it was changed. Points already inside the grown footprint
    at the start (a touch in progress) are left out, so the guard never freezes the robot
    against them; the planner's own margins deal with those."""
    pose = np.asarray(pose, dtype=float)
    pts = in_reach(fp, pose, pts, margin, abs(v) * horizon)
    if not len(pts):
        return v, w, False
    back = -w if abs(w) > 1e-6 else 1.0  # turning in place the other way round
    for k, (cv, cw) in enumerate(
        ((v, w), (0.5 * v, w), (0.0, w), (0.0, back), (v, 0.0), (0.5 * v, 0.0))
    ):
        if not touches(fp, rollout(pose, cv, cw, horizon, steps), pts, margin).any():
            return cv, cw, k > 0
    return 0.0, 0.0, True


BACKUP_TURNS = (0.0, 0.5, -0.5)  # rad/s: reverse straight, or turning one way or the other
BACKUP_SPEED = 0.3  # m/s of the back-up manoeuvre ...
BACKUP_TIME = 1.5  # s ... and how long it lasts at most (about 0.45 m)
KEEPOUT_AHEAD = 0.15  # m beyond the footprint's front: where the spot it could not pass is ...
KEEPOUT_RADIUS = 0.3  # m ... and how far round it the mapping route keeps out


def spot_ahead(fp: Footprint, pose) -> tuple[float, float, float]:
    """(x, y, radius): the spot just ahead of the footprint, which the robot found it cannot pass
    when it has to back up (``Plan.keepout``: the mapping route keeps out of it from then on)."""
    ahead = (fp.box[0] if fp.box is not None else fp.radius) + KEEPOUT_AHEAD
    return (
        float(pose[0] + ahead * np.cos(pose[2])),
        float(pose[1] + ahead * np.sin(pose[2])),
        KEEPOUT_RADIUS,
    )


def back_up(
    fp: Footprint,
    pose,
    pts: np.ndarray,
    speed: float,
    *,
    horizon: float = 1.0,
    margin: float = 0.02,
    steps: int = 10,
) -> tuple[float, float] | None:
    """(v < 0, omega): the first reverse command of ``BACKUP_TURNS`` at ``speed`` m/s whose
    footprint, rolled out over ``horizon`` s, touches none of ``pts`` (those already inside it
    left out, as in :func:`guard`); None when every one would."""
    pose = np.asarray(pose, dtype=float)
    pts = in_reach(fp, pose, pts, margin, speed * horizon)
    for w in BACKUP_TURNS:
        if (
            not len(pts)
            or not touches(fp, rollout(pose, -speed, w, horizon, steps), pts, margin).any()
        ):
            return -speed, w
    return None
