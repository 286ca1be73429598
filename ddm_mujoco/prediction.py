"""Planning against predicted obstacle positions (the moving tracks of :mod:`ddm_mujoco.tracking`).

Three uses, shared by the planners:

* :func:`blocked_in_time`: which local-grid points a tracked obstacle is predicted to occupy at the
  time the robot would get there (graph distance from the robot / V), over a window around that
  time, with a margin that grows with the prediction's uncertainty. Grid & Goal drops them.
* :func:`choose_speed`: the fastest fraction of V at which the robot can follow its local path for
  ``speed_horizon`` seconds without coming closer than the margin to any predicted obstacle; when
  even standing still is not safe, the best "back off" command (unicycle roll-outs forwards and in
  reverse, clear of the static hits).
* :func:`static_hits`: the hits that are not the moving tracks' own (those are where the tracks
  say they are).
* :func:`dynamic_clearance`: clearance of sampled trajectories (K, T, 2) to the predicted obstacles,
  for roll-out planners (``dwa``).

Predictions are constant-velocity (``Track.predict``); their std grows with the track's velocity
covariance and a white-acceleration term (``accel``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import arcs


@dataclass(frozen=True)
class PredictionConfig:
    horizon: float = 2.0  # s, predictions further ahead than this are not used by the grid
    window_before: float = 0.25  # s, the grid checks the obstacle from t_reach - this ...
    window_after: float = 0.5  # s, ... to t_reach + this (the robot may arrive late)
    margin: float = 0.3  # m kept between the robot's circle and a predicted obstacle's disc
    sigmas: float = 1.0  # the margin grows by this many prediction stds (the filter's covariance)
    accel: float = 0.0  # m/s^2, extra white-acceleration growth of the prediction's std
    speed_horizon: float = 2.0  # s, how far ahead the speed choice looks
    speeds: tuple[float, ...] = (1.0, 0.7, 0.45, 0.25, 0.0)  # fractions of V tried, fastest first
    backoff: float = 1.0  # m, length of the back-off segments
    dt: float = 0.1  # s, time step of the speed check

    def __post_init__(self):
        for k in ("horizon", "speed_horizon", "dt", "backoff"):
            if not getattr(self, k) > 0:
                raise ValueError(f"planner.predict_{k} must be > 0, got {getattr(self, k)!r}")
        for k in ("window_before", "window_after", "margin", "sigmas", "accel"):
            if getattr(self, k) < 0:
                raise ValueError(f"planner.predict_{k} must be >= 0, got {getattr(self, k)!r}")


MOVER_HIT_SLACK = 0.3  # m beyond a track's radius within which a hit is the track's own


def static_hits(hits: np.ndarray, movers) -> np.ndarray:
    """``hits`` (M, 2) less those within a moving track's radius + ``MOVER_HIT_SLACK``."""
    for tr in movers:
        if not len(hits):
            break
        hits = hits[np.hypot(*(hits - tr.position).T) >= tr.radius + MOVER_HIT_SLACK]
    return hits


def _arrays(tracks):
    p = np.array([t.position for t in tracks], dtype=float).reshape(-1, 2)
    v = np.array([t.velocity for t in tracks], dtype=float).reshape(-1, 2)
    r = np.array([t.radius for t in tracks], dtype=float)
    return p, v, r


def blocked_in_time(points: np.ndarray, reach_time: np.ndarray, tracks, robot_radius: float,
                    c: PredictionConfig) -> np.ndarray:
    """(n,) bool: points a moving track is predicted to cover (grown by robot radius, margin and
    ``sigmas`` stds) at some time in [t - window_before, t + window_after], t = ``reach_time``
    (only points reached within ``horizon``)."""
    out = np.zeros(len(points), dtype=bool)
    use = np.isfinite(reach_time) & (reach_time <= c.horizon)
    if not tracks or not use.any():
        return out
    x = points[use]
    t = reach_time[use]
    ta = np.clip(t - c.window_before, 0.0, c.horizon)[:, None]
    tb = np.clip(t + c.window_after, 0.0, c.horizon)[:, None]
    p, v, r = _arrays(tracks)
    rel = x[:, None, :] - p[None, :, :]  # (n, k, 2)
    vv = np.maximum(np.sum(v * v, axis=1), 1e-12)[None, :]
    u = np.clip(np.sum(rel * v[None], axis=2) / vv, ta, tb)  # time of closest approach in window
    d = np.hypot(*(rel - u[..., None] * v[None]).transpose(2, 0, 1))
    sig = np.column_stack([tr.sigma(u[:, k], c.accel) for k, tr in enumerate(tracks)])
    hit = d < robot_radius + r[None, :] + c.margin + c.sigmas * sig
    out[use] = hit.any(axis=1)
    return out


def dynamic_clearance(traj: np.ndarray, times: np.ndarray, tracks, c: PredictionConfig) -> np.ndarray:
    """(K, T): distance from trajectory points (K, T, 2) at ``times`` (T,) to the nearest predicted
    obstacle surface, less ``sigmas`` prediction stds (inf without tracks)."""
    if not tracks:
        return np.full(traj.shape[:2], np.inf)
    p, v, r = _arrays(tracks)
    centres = p[None, :, :] + times[:, None, None] * v[None, :, :]  # (T, k, 2)
    sig = np.column_stack([tr.sigma(times, c.accel) for tr in tracks])  # (T, k)
    d = np.hypot(traj[:, :, None, 0] - centres[None, :, :, 0], traj[:, :, None, 1] - centres[None, :, :, 1])
    return (d - r[None, None, :] - c.sigmas * sig[None]).min(axis=2)


def along(path: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along a polyline (held at its end)."""
    if len(path) < 2:
        return np.repeat(path[:1], len(s), axis=0)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    s = np.clip(s, 0.0, arc[-1])
    return np.column_stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])])


@dataclass(frozen=True)
class SpeedChoice:
    factor: float  # fraction of V along the path (ignored when ``backoff`` is set)
    clearance: float  # m, least predicted clearance beyond robot radius + margin of the choice
    backoff: tuple[float, float] | None = None  # (v m/s, omega rad/s) to back off with instead


def choose_speed(path: np.ndarray, speed: float, tracks, robot_radius: float, static_hits: np.ndarray,
                 c: PredictionConfig, yaw: float = 0.0) -> SpeedChoice:
    """The fastest safe fraction of ``speed`` along ``path`` (which starts at the robot); if none
    is safe (an obstacle will reach the robot even if it stands), the unicycle command (forwards or
    in reverse, straight or turning, held for ``speed_horizon``, stopping after ``backoff`` m) that
    keeps the most predicted clearance and the robot's circle off every static hit, when it beats
    standing; else the speed with the most clearance."""
    times = np.arange(1, round(c.speed_horizon / c.dt) + 1) * c.dt
    need = robot_radius + c.margin
    if not tracks:
        return SpeedChoice(1.0, np.inf)
    trajs = np.stack([along(path, f * speed * times) for f in c.speeds])
    clear = dynamic_clearance(trajs, times, tracks, c).min(axis=1) - need
    for f, cl in zip(c.speeds, clear, strict=True):
        if cl >= 0:
            return SpeedChoice(f, float(cl))
    best = int(np.argmax(clear))
    V, W = np.meshgrid([-speed, -0.5 * speed, 0.5 * speed, speed], [-2.0, -1.0, 0.0, 1.0, 2.0])
    V, W = V.ravel(), W.ravel()
    tt = np.minimum(times[None, :], c.backoff / np.abs(V)[:, None])  # each stops after ``backoff`` m
    o = path[0]
    X, Y, _ = arcs((o[0], o[1], yaw), V, W, tt)
    trajs_b = np.stack([X, Y], axis=2)
    clear_b = dynamic_clearance(trajs_b, times, tracks, c).min(axis=1) - need
    if len(static_hits):  # the robot's circle must stay off every static hit
        near = static_hits[np.hypot(*(static_hits - o).T) < c.backoff + robot_radius + 0.5]
        if len(near):
            d = np.hypot(X[..., None] - near[:, 0], Y[..., None] - near[:, 1]).min(axis=(1, 2))
            clear_b[d < robot_radius + 0.05] = -np.inf
    kb = int(np.argmax(clear_b))
    if clear_b[kb] > clear[best] + 0.05:
        return SpeedChoice(0.0, float(clear_b[kb]), (float(V[kb]), float(W[kb])))
    return SpeedChoice(c.speeds[best], float(clear[best]))
