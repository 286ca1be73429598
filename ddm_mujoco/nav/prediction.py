"""Planning against predicted obstacle positions (the moving tracks of
:mod:`ddm_mujoco.nav.tracking`).

Three uses, shared by the planners:

* :func:`blocked_in_time`: which local-grid points a tracked obstacle is predicted to occupy at the
  time the robot would get there (graph distance from the robot / V), over a window around that
  time, with a margin that grows with the prediction's uncertainty. Grid & Goal drops them.
* :func:`choose_speed`: the fastest fraction of V at which the robot can follow its local path for
  ``speed_horizon`` seconds without coming closer than the margin to any predicted obstacle; when
  none is, the evasion (the path's speeds and unicycle arcs forwards and in reverse, clear of the
  static hits) with the least predicted conflict, sooner conflicts weighing more.
* :func:`static_hits`: the hits that are not the moving tracks' own (those are where the tracks
  say they are).
* :func:`dynamic_clearance`: clearance of sampled trajectories (K, T, 2) to the predicted obstacles,
  for roll-out planners (``dwa``).

Predictions (``Track.predict``) are constant-velocity in the grid and, with ``turn``, follow the
track's turn rate in the speed check and the roll-outs; their std grows with the track's velocity
covariance and a white-acceleration term (``accel``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddm_mujoco.nav.kinematics import arcs, move_law


@dataclass(frozen=True)
class PredictionConfig:
    """How the planners plan against the tracks' predictions (horizons, margins, the evasion)."""

    horizon: float = 2.0  # s, predictions further ahead than this are not used by the grid
    window_before: float = 0.25  # s, the grid checks the obstacle from t_reach - this ...
    window_after: float = 0.5  # s, ... to t_reach + this (the robot may arrive late)
    margin: float = 0.3  # m kept between the robot's circle and a predicted obstacle's disc
    sigmas: float = 1.0  # the margin grows by this many prediction stds (the filter's covariance)
    accel: float = 0.0  # m/s^2, extra white-acceleration growth of the prediction's std
    speed_horizon: float = 2.0  # s, how far ahead the speed choice looks
    # m: beyond ``horizon`` s the speed choice uses a track's prediction only while the track has
    # travelled at most this far along it (0: every track's up to ``speed_horizon``); how far a
    # prediction holds is a distance: a fast disc on a curve leaves its line sooner in time
    reach: float = 0.0
    speeds: tuple[float, ...] = (1.0, 0.7, 0.45, 0.25, 0.0)  # fractions of V tried, fastest first
    backoff: float = 1.0  # m an evasion in reverse may drive (the robot may not see behind)
    dt: float = 0.1  # s, time step of the speed check
    turn: bool = True  # the speed check predicts tracks turning at their turn rate (else straight)
    # When the path at full speed is not clear of the predictions: also try heading this many
    # directions either side of the path's (SIDESTEP_STEP apart) at full speed, and take whichever
    # clear candidate gets closest to the path's end (0: slow down along the path or stop)
    sidesteps: int = 0
    # A sidestep must also end nearer the path's end than the robot is now: where no path speed
    # is clear, a sidestep that only moves away from the people is not taken (the slow-down or
    # the evasion decides instead)
    sidestep_forward: bool = False

    def __post_init__(self):
        for k in ("horizon", "speed_horizon", "dt", "backoff"):
            if not getattr(self, k) > 0:
                raise ValueError(f"planner.predict_{k} must be > 0, got {getattr(self, k)!r}")
        for k in ("window_before", "window_after", "margin", "sigmas", "accel", "reach"):
            if getattr(self, k) < 0:
                raise ValueError(f"planner.predict_{k} must be >= 0, got {getattr(self, k)!r}")
        if not 0 <= self.sidesteps <= 12:
            raise ValueError(f"sidesteps must be 0-12, got {self.sidesteps!r}")


MOVER_HIT_SLACK = 0.3  # m beyond a track's radius within which a hit is the track's own


def mover_hits(hits: np.ndarray, movers) -> np.ndarray:
    """(M,) bool: which of ``hits`` (M, 2) lie within a moving track's radius + ``MOVER_HIT_SLACK``
    (the track's own hits)."""
    own = np.zeros(len(hits), dtype=bool)
    for tr in movers:
        if len(hits):
            own |= np.hypot(*(hits - tr.position).T) < tr.radius + MOVER_HIT_SLACK
    return own


def static_hits(hits: np.ndarray, movers) -> np.ndarray:
    """``hits`` (M, 2) less those within a moving track's radius + ``MOVER_HIT_SLACK``."""
    return hits[~mover_hits(hits, movers)] if len(movers) and len(hits) else hits


def _arrays(tracks):
    p = np.array([t.position for t in tracks], dtype=float).reshape(-1, 2)
    v = np.array([t.velocity for t in tracks], dtype=float).reshape(-1, 2)
    r = np.array([t.radius for t in tracks], dtype=float)
    return p, v, r


def blocked_in_time(
    points: np.ndarray, reach_time: np.ndarray, tracks, robot_radius: float, c: PredictionConfig
) -> np.ndarray:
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
    # (n, k) arrays per coordinate (an (n, k, 2) array is broadcast two elements at a time)
    rx, ry = x[:, :1] - p[:, 0], x[:, 1:] - p[:, 1]
    vx, vy = v[:, 0], v[:, 1]
    vv = np.maximum(np.sum(v * v, axis=1), 1e-12)[None, :]
    u = np.clip((rx * vx + ry * vy) / vv, ta, tb)  # time of closest approach in window
    d = np.hypot(rx - u * vx, ry - u * vy)
    sig = np.column_stack([tr.sigma(u[:, k], c.accel) for k, tr in enumerate(tracks)])
    hit = d < robot_radius + r[None, :] + c.margin + c.sigmas * sig
    out[use] = hit.any(axis=1)
    return out


def _centres(p: np.ndarray, v: np.ndarray, w: np.ndarray | None, times: np.ndarray) -> np.ndarray:
    """(T, k, 2): the tracks' predicted centres at ``times``, each velocity turning at its turn
    rate ``w`` (k,) rad/s (None: straight), as ``Track.predict`` for all tracks at once."""
    tau = times[:, None]
    if w is None or not np.any(np.abs(w) >= 1e-6):
        return p[None, :, :] + tau[..., None] * v[None, :, :]
    turning = np.abs(w) >= 1e-6
    ws = np.where(turning, w, 1.0)[None, :]
    a = np.where(turning, np.sin(ws * tau) / ws, tau)  # the integral of the turning velocity
    b = np.where(turning, (1.0 - np.cos(ws * tau)) / ws, 0.0)
    return p[None] + np.stack([a * v[:, 0] - b * v[:, 1], a * v[:, 1] + b * v[:, 0]], axis=2)


def predicted_discs(tracks, times: np.ndarray, turn: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The tracks' predicted centres (T, k, 2) at ``times`` (T,), turning at their turn rates with
    ``turn``, and their radii (k,)."""
    p, v, r = _arrays(tracks)
    return _centres(p, v, np.array([t.turn_rate for t in tracks]) if turn else None, times), r


def dynamic_clearance(
    traj: np.ndarray, times: np.ndarray, tracks, c: PredictionConfig
) -> np.ndarray:
    """(K, T): distance from trajectory points (K, T, 2) at ``times`` (T,) to the nearest predicted
    obstacle surface, less ``sigmas`` prediction stds (inf without tracks). With ``c.reach``, a
    track's prediction counts beyond ``c.horizon`` only while the track has travelled at most
    ``c.reach`` m."""
    if not tracks:
        return np.full(traj.shape[:2], np.inf)
    centres, r = predicted_discs(tracks, times, c.turn)
    sig = np.column_stack([tr.sigma(times, c.accel) for tr in tracks])  # (T, k)
    d = np.hypot(
        traj[:, :, None, 0] - centres[None, :, :, 0], traj[:, :, None, 1] - centres[None, :, :, 1]
    )
    out = d - r[None, None, :] - c.sigmas * sig[None]
    if c.reach > 0:
        v = _arrays(tracks)[1]
        t = times[:, None]
        # beyond the horizon (to rounding: times are multiples of dt) and beyond the reach
        beyond = (t > c.horizon + 1e-9) & (t * np.hypot(v[:, 0], v[:, 1])[None, :] > c.reach)
        out = np.where(beyond[None], np.inf, out)
    return out.min(axis=2)


def along(path: np.ndarray, s: np.ndarray, arc: np.ndarray | None = None) -> np.ndarray:
    """Points at arc lengths ``s`` along a polyline (held at its end); ``arc``: the polyline's
    cumulative arc lengths, when the caller has them."""
    if len(path) < 2:
        return np.repeat(path[:1], len(s), axis=0)
    if arc is None:
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    s = np.clip(s, 0.0, arc[-1])
    return np.column_stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])])


FOLLOW_AHEAD = 0.5  # m: the roll-out steers at the path point this far beyond its progress


def _move(x, y, th, err, speeds, dt):
    """One Euler step of the Move law (:func:`~ddm_mujoco.nav.kinematics.move_law`)."""
    v, w = move_law(err, speeds)
    return x + v * np.cos(th) * dt, y + v * np.sin(th) * dt, th + w * dt, v


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


def follow(path: np.ndarray, pose, speeds: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(K, T, 2): where the robot is at ``times`` (T,) when it follows ``path`` at each of
    ``speeds`` (K,) m/s with the Move law (toward the path point ``FOLLOW_AHEAD`` beyond its
    progress): a robot facing away from its path turns before it moves."""
    speeds = np.asarray(speeds, dtype=float)
    K = len(speeds)
    x, y, th = np.full(K, float(pose[0])), np.full(K, float(pose[1])), np.full(K, float(pose[2]))
    s = np.zeros(K)
    end = path[-1]
    arc = (
        np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
        if len(path) > 1
        else None
    )
    out = np.empty((K, len(times), 2))
    t_prev = 0.0
    px, py = np.ascontiguousarray(path[:, 0]), np.ascontiguousarray(path[:, 1])
    for j, t in enumerate(times):
        if arc is None:  # a one-point path: its point (as :func:`along`)
            tx, ty = np.full(K, px[0]), np.full(K, py[0])
        else:  # :func:`along`, inline
            sa = np.clip(s + FOLLOW_AHEAD, 0.0, arc[-1])
            tx, ty = np.interp(sa, arc, px), np.interp(sa, arc, py)
        dx, dy = tx - x, ty - y
        err = np.where(np.hypot(dx, dy) > 1e-6, _wrap(np.arctan2(dy, dx) - th), 0.0)
        sp = np.where(np.hypot(end[0] - x, end[1] - y) > 0.05, speeds, 0.0)
        x, y, th, v = _move(x, y, th, err, sp, t - t_prev)
        s = s + v * (t - t_prev)
        t_prev = t
        out[:, j, 0], out[:, j, 1] = x, y
    return out


def steer(pose, headings: np.ndarray, speeds: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(K, T, 2): the robot under the Move law toward fixed world ``headings`` (K,) rad at
    ``speeds`` (K,) m/s (it turns, then drives)."""
    headings = np.asarray(headings, dtype=float)
    speeds = np.asarray(speeds, dtype=float)
    K = len(headings)
    x, y, th = np.full(K, float(pose[0])), np.full(K, float(pose[1])), np.full(K, float(pose[2]))
    out = np.empty((K, len(times), 2))
    t_prev = 0.0
    for j, t in enumerate(times):
        x, y, th, _ = _move(x, y, th, _wrap(headings - th), speeds, t - t_prev)
        t_prev = t
        out[:, j, 0], out[:, j, 1] = x, y
    return out


@dataclass(frozen=True)
class SpeedChoice:
    """The speed control's decision: a fraction of V along the path, or an evasion."""

    factor: float  # fraction of V along the path (ignored when ``heading`` or ``command`` is set)
    clearance: float  # m, least predicted clearance beyond robot radius + margin of the choice
    heading: float | None = None  # rad (world): evade by turning this way and driving ...
    speed: float = 0.0  # ... at this speed, m/s
    command: tuple[float, float] | None = None  # (v m/s, omega rad/s): evade in reverse instead
    sidestep: bool = False  # ``heading`` is a sidestep from a blocked path, not an evasion

    @property
    def evading(self) -> bool:
        """Whether it leaves the path (a heading or command of its own, not a sidestep)."""
        return (self.heading is not None or self.command is not None) and not self.sidestep


SIDESTEP_STEP = np.pi / 12  # rad between sidestep directions (15 degrees)
SIDESTEP_AHEAD = 1.0  # m: a sidestep turns from the direction to the path point this far along
EVADE_HEADINGS = 16  # directions (evenly spaced) the robot may turn to and drive off in
EVADE_SPEEDS = (1.0, 0.5)  # fractions of V for driving off (and the sprint, see choose_speed)
# fractions of V of held arcs (in reverse for <= ``backoff`` m) ...
ARC_SPEEDS = (-1.0, -0.5, 0.5, 1.0)
ARC_TURNS = (-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0)  # ... with these turn rates, rad/s
CONTACT_WEIGHT = 10.0  # cost per metre of predicted overlap of the real discs (beyond the margin)
CLEARANCE_CAP = 0.5  # m: among conflict-free evasions, more clearance than this buys nothing
# The last cycle's evasion is kept while its first predicted contact is at most HOLD_TIME s sooner
# and its cost at most HOLD_RATIO times (+ HOLD_COST) the best candidate's.
HOLD_TIME = 0.3  # s
HOLD_RATIO = 1.25
HOLD_COST = 0.05
# ... and while no conflict-free candidate ends HOLD_GAIN m nearer the point evasions make for
# (an evasion that has got clear is not driven on, away from the way)
HOLD_GAIN = 1.0  # m


def conflict_cost(
    clear: np.ndarray, times: np.ndarray, margin: float, tau: float = 1.0
) -> np.ndarray:
    """(K,) cost of trajectories from their predicted clearance (K, T) beyond robot radius +
    margin: the margin's and the real discs' overlap (the latter ``CONTACT_WEIGHT`` times), each
    discounted by exp(-t / ``tau``) (a conflict sooner is worse than one later, which the next
    cycles can still avoid); 0 for a conflict-free trajectory."""
    w = np.exp(-times / tau)[None, :]
    over = np.maximum(-clear, 0.0) + CONTACT_WEIGHT * np.maximum(-clear - margin, 0.0)
    return (w * over).sum(axis=1)


def _out_of_reach(
    xy, speed: float, tracks, need: float, horizon: float, c: PredictionConfig
) -> bool:
    """Whether no track can come within ``need`` of any point the robot reaches at ``speed`` in
    ``horizon`` s: then every path speed is safe (and the roll-outs would say so)."""
    p, v, r = _arrays(tracks)
    reach = (speed + np.hypot(v[:, 0], v[:, 1])) * horizon
    # The std is convex in time (a quadratic plus a cubic): its largest is at one end.
    sig = np.array([tr.sigma([0.0, horizon], c.accel).max() for tr in tracks])
    gap = np.hypot(p[:, 0] - xy[0], p[:, 1] - xy[1]) - r - c.sigmas * sig - reach - need
    return bool(np.all(gap > 0.0))


def _off_static(
    trajs: np.ndarray, o: np.ndarray, static_hits: np.ndarray, robot_radius: float, reach: float
) -> np.ndarray:
    """(K,) bool: which trajectories (K, T, 2) from ``o`` keep the robot's circle (+ 0.05 m) off
    every static hit within ``reach`` of ``o``."""
    if not len(static_hits):
        return np.ones(len(trajs), dtype=bool)
    near = static_hits[np.hypot(*(static_hits - o).T) < reach]
    if not len(near):
        return np.ones(len(trajs), dtype=bool)
    d = np.hypot(trajs[..., None, 0] - near[:, 0], trajs[..., None, 1] - near[:, 1]).min(
        axis=(1, 2)
    )
    return d >= robot_radius + 0.05


def _sidestep(
    path, pose, speed, trajs, clear, tracks, robot_radius, static_hits, times, c: PredictionConfig
) -> SpeedChoice | None:
    """A heading ``c.sidesteps`` steps either side of the path's direction (or within two of the
    robot's own) driven at ``speed``, clear of every prediction and of the static hits, that ends
    closer to the path's end than any clear speed along the path (``trajs``, ``clear``: those
    roll-outs) would, and with ``c.sidestep_forward`` closer than the robot is now; None when
    there is none (the caller's slow-down then decides)."""
    o = np.asarray(pose[:2], dtype=float)
    aim = along(path, np.array([SIDESTEP_AHEAD]))[0] - o
    base = float(np.arctan2(aim[1], aim[0])) if np.hypot(*aim) > 1e-6 else float(pose[2])
    k = np.arange(1, c.sidesteps + 1)
    # Either side of the path's direction, and on as the robot heads (a path that flips sides
    # between cycles must not turn the robot back and forth)
    H = np.concatenate(
        [base + SIDESTEP_STEP * np.concatenate([k, -k]), pose[2] + SIDESTEP_STEP * np.arange(-2, 3)]
    )
    side = steer(pose, H, np.full(len(H), speed), times)
    side_clear = dynamic_clearance(side, times, tracks, c) - (robot_radius + c.margin)
    ok_side = (side_clear.min(axis=1) >= 0) & _off_static(
        side, o, static_hits, robot_radius, speed * times[-1] + robot_radius + 0.5
    )
    ok_path = clear.min(axis=1) >= 0
    goal = path[-1]
    gap_path = np.where(ok_path, np.hypot(*(trajs[:, -1] - goal).T), np.inf)
    gap_side = np.where(ok_side, np.hypot(*(side[:, -1] - goal).T), np.inf)
    best_path = gap_path.min()
    if c.sidestep_forward:
        best_path = min(best_path, float(np.hypot(*(o - goal))))
    if not np.isfinite(gap_side).any() or gap_side.min() >= best_path:
        return None
    j = int(np.argmin(gap_side))
    return SpeedChoice(
        0.0, float(side_clear[j].min()), heading=float(H[j]), speed=float(speed), sidestep=True
    )


def choose_speed(
    path: np.ndarray,
    speed: float,
    tracks,
    robot_radius: float,
    static_hits: np.ndarray,
    c: PredictionConfig,
    yaw: float = 0.0,
    previous: SpeedChoice | None = None,
    sprint: float = 0.0,
    toward: np.ndarray | None = None,
) -> SpeedChoice:
    """The fastest safe fraction of ``speed`` along ``path`` (which starts at the robot, heading
    ``yaw``; rolled out with :func:`follow`, so a robot that must turn first is seen to). If none
    is safe over ``speed_horizon``, the evasion with the least :func:`conflict_cost` among the
    path's speeds, turning to one of ``EVADE_HEADINGS`` directions and driving off
    (:func:`steer`), and reversing for at most ``backoff`` m (the robot may not see behind), each
    keeping the robot's circle off every static hit. Driving off is also tried at ``sprint`` m/s
    when that is faster than ``speed`` (the robot's top speed: an obstacle faster than V can
    only be outrun above V). The first predicted contact decides (the later the better), then
    the cost, then the clearance (up to ``CLEARANCE_CAP``), then the end nearest ``toward`` (m;
    default the path's end); ``previous`` (the last cycle's evasion) is held unless another is
    clearly better: in contact more than ``HOLD_TIME`` later, at a clearly lower cost, or
    conflict-free and ending ``HOLD_GAIN`` nearer ``toward``."""
    times = np.arange(1, round(c.speed_horizon / c.dt) + 1) * c.dt
    need = robot_radius + c.margin
    if not tracks or _out_of_reach(path[0], speed, tracks, need, times[-1], c):
        return SpeedChoice(1.0, np.inf)
    o = path[0]
    pose = (float(o[0]), float(o[1]), float(yaw))
    trajs = follow(path, pose, speed * np.asarray(c.speeds), times)
    clear = dynamic_clearance(trajs, times, tracks, c) - need
    if c.sidesteps and len(path) > 1 and clear[0].min() < 0:
        side = _sidestep(
            path, pose, speed, trajs, clear, tracks, robot_radius, static_hits, times, c
        )
        if side is not None:
            return side
    for f, cl in zip(c.speeds, clear.min(axis=1), strict=True):
        if cl >= 0:
            return SpeedChoice(f, float(cl))
    drive = speed * np.asarray(EVADE_SPEEDS)
    if sprint > speed:
        drive = np.concatenate([[sprint], drive])
    H, F = np.meshgrid(np.arange(EVADE_HEADINGS) * 2 * np.pi / EVADE_HEADINGS, drive)
    H, F = H.ravel(), F.ravel()  # F: m/s
    RV, RW = np.meshgrid(speed * np.asarray(ARC_SPEEDS), ARC_TURNS)
    RV, RW = RV.ravel(), RW.ravel()
    tt = np.where(
        RV[:, None] < 0, np.minimum(times[None, :], c.backoff / np.abs(RV)[:, None]), times[None, :]
    )  # in reverse it stops after ``backoff`` m
    X, Y, _ = arcs(pose, RV, RW, tt)
    cand = np.concatenate([trajs, steer(pose, H, F, times), np.stack([X, Y], axis=2)])
    cl_all = np.concatenate([clear, dynamic_clearance(cand[len(trajs) :], times, tracks, c) - need])
    cost = conflict_cost(cl_all, times, c.margin)
    # the robot's circle must stay off every static hit the fastest candidate (a sprint) reaches
    off = _off_static(
        cand[len(trajs) :],
        o,
        static_hits,
        robot_radius,
        float(drive.max()) * c.speed_horizon + robot_radius + 0.5,  # drive holds V itself
    )
    cost[len(trajs) :][~off] = np.inf
    lo = cl_all.min(axis=1)
    aim = path[-1] if toward is None else np.asarray(toward, dtype=float)
    to_end = np.hypot(*(cand[:, -1] - aim).T)
    # The first predicted contact of the real discs: the later, the better (the next cycles can
    # still avoid it); an excluded candidate (a static hit) counts as contact at once.
    touch = cl_all < -c.margin
    first = np.where(touch.any(axis=1), times[np.argmax(touch, axis=1)], np.inf)
    first[np.isinf(cost)] = 0.0
    k = int(np.lexsort((to_end, -np.minimum(lo, CLEARANCE_CAP), cost, -first))[0])
    n_path, n_steer = len(trajs), len(H)  # candidates: path speeds, then headings, then arcs
    if previous is not None and previous.evading and k >= n_path:
        # Hold the last cycle's evasion unless another is clearly better: switching every cycle
        # leaves the robot turning on the spot in front of the obstacle it evades.
        if previous.command is not None:
            same = np.flatnonzero(
                np.isclose(RV, previous.command[0]) & np.isclose(RW, previous.command[1])
            )
            same = same + n_path + n_steer
        else:
            same = (
                np.flatnonzero(
                    np.isclose(np.cos(H - previous.heading), 1.0) & np.isclose(F, previous.speed)
                )
                + n_path
            )
        if same.size:
            j = int(same[0])
            if (
                np.isfinite(cost[j])
                and min(first[j], times[-1]) >= min(first[k], times[-1]) - HOLD_TIME
                and cost[j] <= HOLD_RATIO * cost[k] + HOLD_COST
                and not (cost[k] == 0.0 and to_end[k] < to_end[j] - HOLD_GAIN)
            ):
                k = j
    if k < n_path:
        return SpeedChoice(c.speeds[k], float(lo[k]))
    if k < n_path + n_steer:
        j = k - n_path
        return SpeedChoice(0.0, float(lo[k]), heading=float(H[j]), speed=float(F[j]))
    j = k - n_path - n_steer
    return SpeedChoice(0.0, float(lo[k]), command=(float(RV[j]), float(RW[j])))
