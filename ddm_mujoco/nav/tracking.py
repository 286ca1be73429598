"""Tracking moving obstacles from the lidar scans alone (never from MuJoCo's ground truth).

Every scan:

1. **Segments**: the scan's hits, in beam order, split where consecutive hits are farther apart
   than ``segment_gap`` (plus the beam spacing at that range) or a beam has no valid hit.
2. **Discs**: each compact segment (extent up to ``2 max_radius``) becomes a disc: an algebraic
   circle fit of its points when the fit is sound (radius within bounds, centre beyond the points
   as seen from the lidar, small residual), else the disc whose near side is the segment. Long or
   badly fitting segments are structure (walls) and are not tracked.
3. **Motion evidence**: a segment counts as moving in this scan when enough of its hits lie where
   an earlier scan (``motion_window`` older) saw free space: walls and static obstacles stay where
   they were, and surfaces that newly come into view were hidden before, so neither gives evidence.
   At the start of an episode, before any scan is that old, a segment whose surface is within
   ``early_reach`` of the lidar is tested against the first scan from half a ``motion_window`` on
   (a person starting a metre away walks into the robot within a second; farther ones wait);
   that early evidence confirms the track as moving at once (``early_confirm``).
4. **Association**: discs and predicted tracks are matched by ``linear_sum_assignment`` on centre
   distance, within a gate that grows with the track's uncertainty and radius.
5. **Filter**: a constant-velocity Kalman filter per track (white-acceleration process noise);
   radius estimate smoothed; a track dies after ``max_unseen`` seconds of scans that looked
   toward it and did not see it. A scan whose beams do not look toward a track's predicted centre
   (the lidar's blind sector, beyond its range, an invalid reading) says nothing of it: the track
   coasts on its prediction (up to ``max_hidden`` seconds unseen in all), which keeps an obstacle
   the robot turned away from. A track hidden behind a nearer hit counts its misses (in a crowd,
   people kept longer behind others made the planner hesitate). The turn rate of
   each moving track's velocity is estimated too (smoothed), for turning predictions.

A track is *moving* once it has shown motion evidence in ``evidence_cycles`` scans and its speed
is significant; the planners use only moving tracks. Static tracks are reported at rest.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.signal import find_peaks

from ddm_mujoco.nav.localgrid import ScanHistory, newly_occupied
from ddm_mujoco.world.lidar import Scan


@dataclass(frozen=True)
class TrackerConfig:
    """How moving obstacles are tracked from scans (segmentation, gating, filters, lifetimes)."""

    segment_gap: float = 0.25  # m, consecutive hits farther apart than this (+ beam spacing) split
    split_prominence: float = 0.1  # m, a range peak this prominent inside a segment splits it
    max_radius: float = 3.0  # m, larger discs are structure
    min_points: int = 3  # hits a segment needs to be tracked
    fit_residual: float = 0.04  # m, RMS residual above which the circle fit is not trusted
    gate: float = 0.8  # m, association gate (plus 3 sigma and half the radius)
    process_noise: float = 0.5  # m/s^2 per sqrt(s), white-acceleration noise of the filter
    measurement_noise: float = 0.05  # m, std of a disc centre measurement
    max_unseen: float = 1.5  # s of scans that look toward a track without a match before it dies
    max_hidden: float = 3.0  # s without a match in all (out of view included) before a track dies
    motion_window: float = 0.5  # s, age of the earlier scan for motion evidence
    # m: at the start of an episode, segments whose surface is this close to the lidar get motion
    # evidence against the first scan from half a motion window on; 0: none before a full window
    early_reach: float = 2.0
    # whether that early evidence confirms a track as moving at once (instead of counting as one
    # of ``evidence_cycles`` scans): a person drawn 0.2 m from the robot walks into it within
    # half a second
    early_confirm: bool = True
    motion_tol: float = 0.15  # m: a hit counts as newly occupied this far inside seen-free space
    motion_fraction: float = 0.25  # share of a segment's hits newly occupied for evidence
    evidence_cycles: int = 2  # scans with motion evidence before a track counts as moving
    min_speed: float = 0.2  # m/s, slower tracks are not moving
    max_speed: float = 4.0  # m/s, faster is an association error: the track restarts
    # weight of each scan's turn of the velocity in the turn-rate estimate
    turn_smoothing: float = 0.3
    max_turn_rate: float = 1.5  # rad/s, the turn-rate estimate is clipped to this
    # a scan whose velocity turned by less than this share of the estimate replaces it (a turn
    # that ends is dropped at once; the filter's lag after a corner reads as a turn); 0: never
    turn_settle: float = 0.5
    # The planners get the true state of every moving obstacle the scan shows instead of these
    # tracks: an oracle for measuring what the tracker's errors cost, never a robot's perception
    # (ddm_mujoco.oracle)
    oracle: bool = False

    def __post_init__(self):
        for k in (
            "segment_gap",
            "split_prominence",
            "max_radius",
            "fit_residual",
            "gate",
            "process_noise",
            "measurement_noise",
            "max_unseen",
            "motion_window",
            "motion_tol",
            "max_speed",
            "max_turn_rate",
            "max_hidden",
        ):
            if not getattr(self, k) > 0:
                raise ValueError(f"tracking.{k} must be > 0, got {getattr(self, k)!r}")
        if not 0 < self.turn_smoothing <= 1:
            raise ValueError(
                f"tracking.turn_smoothing must be in (0, 1], got {self.turn_smoothing!r}"
            )
        if not 0 <= self.turn_settle <= 1:
            raise ValueError(f"tracking.turn_settle must be in [0, 1], got {self.turn_settle!r}")
        if not 0 < self.motion_fraction <= 1:
            raise ValueError(
                f"tracking.motion_fraction must be in (0, 1], got {self.motion_fraction!r}"
            )
        for k in ("min_points", "evidence_cycles"):
            if getattr(self, k) < 1:
                raise ValueError(f"tracking.{k} must be >= 1, got {getattr(self, k)!r}")
        if self.min_speed < 0:
            raise ValueError(f"tracking.min_speed must be >= 0, got {self.min_speed!r}")
        if not self.early_reach >= 0:
            raise ValueError(f"tracking.early_reach must be >= 0, got {self.early_reach!r}")
        if self.max_hidden < self.max_unseen:
            raise ValueError(
                f"tracking.max_hidden must be >= tracking.max_unseen "
                f"({self.max_unseen!r}), got {self.max_hidden!r}"
            )


@dataclass(frozen=True)
class Track:
    """One tracked obstacle, as the planners see it (world frame)."""

    id: int
    position: np.ndarray  # (2,) m, disc centre
    velocity: np.ndarray  # (2,) m/s (zero for a static track)
    radius: float  # m
    covariance: np.ndarray  # (4, 4) of x, y, vx, vy (m, m/s)
    age: float  # s since the track started
    moving: bool
    seen: float  # s, time of the last matched scan
    filter_velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))  # the filter's, m/s
    turn_rate: float = 0.0  # rad/s, how fast the velocity turns (0 for a static track)

    @property
    def speed(self) -> float:
        """m/s, the estimated speed."""
        return float(np.hypot(*self.velocity))

    def predict(self, tau, turn: bool = False) -> np.ndarray:
        """Centres (len(tau), 2) at ``tau`` seconds after the last scan: constant velocity, or
        with ``turn`` the velocity turning at ``turn_rate`` (constant speed and turn rate)."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        w = self.turn_rate if turn else 0.0
        if abs(w) < 1e-6:
            return self.position[None, :] + tau[:, None] * self.velocity[None, :]
        vx, vy = self.velocity
        a, b = np.sin(w * tau) / w, (1.0 - np.cos(w * tau)) / w  # integral of the turning velocity
        return self.position[None, :] + np.column_stack([a * vx - b * vy, a * vy + b * vx])

    def sigma(self, tau, q: float = 0.0) -> np.ndarray:
        """Position std (m) of the prediction at ``tau`` s: from the covariance, plus the
        white-acceleration growth ``q^2 tau^3 / 3`` per axis."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        P = self.covariance
        var = (P[0, 0] + P[1, 1] + 2 * tau * (P[0, 2] + P[1, 3]) + tau**2 * (P[2, 2] + P[3, 3])) / 2
        return np.sqrt(np.maximum(var, 0.0) + q**2 * tau**3 / 3)


@dataclass(frozen=True)
class Segment:
    """A run of neighbouring hits of one scan, with the disc fitted to it."""

    points: np.ndarray  # (m, 2) world hits in beam order
    centre: np.ndarray  # (2,) disc centre
    radius: float  # m
    moving_evidence: bool
    early: bool = False  # the evidence came from an early scan (``early_reach``)


def segments(scan: Scan, config: TrackerConfig) -> list[np.ndarray]:
    """Index arrays of the beams of each segment (hits only, in beam order, wrap-around joined)."""
    return _segments(scan, config)[0]


def _segments(scan: Scan, config: TrackerConfig):
    """The segments, and every beam's end point (world x, y; NaN without a hit)."""
    ok = scan.hit & scan.valid
    n = len(ok)
    x, y, yaw = scan.origin
    a = yaw + scan.angles
    r = np.where(ok, scan.ranges, np.nan)
    px, py = x + r * np.cos(a), y + r * np.sin(a)
    step = abs(float(scan.angles[1] - scan.angles[0])) if n > 1 else 0.0
    gap = np.hypot(np.diff(px), np.diff(py))
    limit = config.segment_gap + 2.5 * step * np.fmin(r[:-1], r[1:])
    joined = ok[:-1] & ok[1:] & (gap <= limit)
    idx = np.flatnonzero(ok)
    if not idx.size:
        return [], px, py
    out = np.split(idx, np.flatnonzero(~joined[idx[:-1]]) + 1)
    if scan.full_ring and len(out) > 1 and out[0][0] == 0 and out[-1][-1] == n - 1:
        j = np.hypot(px[0] - px[-1], py[0] - py[-1]) <= config.segment_gap + 2.5 * step * min(
            r[0], r[-1]
        )
        if j:
            out[0] = np.concatenate([out.pop(), out[0]])
    # Beams whose range is a local maximum (most segments have none: only those are examined).
    peak = np.zeros(n, dtype=bool)
    peak[1:-1] = (r[1:-1] > r[:-2]) & (r[1:-1] >= r[2:])
    out_split = []
    for idx in out:
        wraps = idx.size > 1 and idx[-1] - idx[0] != idx.size - 1
        if idx.size >= 3 and (wraps or peak[idx[1:-1]].any()):
            out_split.extend(split_at_peaks(idx, scan.ranges, config.split_prominence))
        else:
            out_split.append(idx)
    return out_split, px, py


def split_at_peaks(idx: np.ndarray, ranges: np.ndarray, prominence: float) -> list[np.ndarray]:
    """``idx`` (a segment's beams) split at each interior range peak at least ``prominence`` m
    above the lowest range on both of its sides (two obstacles meeting in view)."""
    if idx.size < 3:
        return [idx]
    peaks, _ = find_peaks(ranges[idx], prominence=prominence)
    return np.split(idx, peaks + 1) if peaks.size else [idx]


def fit_disc(pts: np.ndarray, origin, config: TrackerConfig) -> tuple[np.ndarray, float] | None:
    """The disc a segment is the near side of: (centre, radius), or None for structure."""
    centroid = pts.mean(axis=0)
    extent = float(np.hypot(*(pts[-1] - pts[0])))
    if extent > 2 * config.max_radius:
        return None
    o = np.asarray(origin[:2], dtype=float)
    if len(pts) >= 3:
        q = pts - centroid
        A = np.column_stack([2 * q, np.ones(len(q))])
        b = np.sum(q * q, axis=1)
        sol, *_ = np.linalg.lstsq(A, b, rcond=None)
        c = sol[:2]
        rad = float(np.sqrt(max(sol[2] + c @ c, 0.0)))
        centre = centroid + c
        res = float(np.sqrt(np.mean((np.hypot(*(pts - centre).T) - rad) ** 2)))
        beyond = np.hypot(*(centre - o)) > np.hypot(*(centroid - o))
        if 0.02 <= rad <= config.max_radius and beyond and res <= config.fit_residual:
            return centre, rad
        if rad > config.max_radius and res <= config.fit_residual and extent > config.max_radius:
            return None  # a straight run: a wall
        if res > config.fit_residual * 3 and extent > 1.0:
            return None  # a corner or a bend: structure
    rad = max(extent / 2, 0.05)
    near = pts[np.argmin(np.hypot(*(pts - o).T))]
    u = near - o
    u = u / max(float(np.hypot(*u)), 1e-9)
    return near + u * rad, rad


def in_view(scan: Scan, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(k,) bool: whether ``scan`` looked toward discs at ``centres`` (k, 2) with ``radii``: the
    beam nearest each centre's bearing exists (not in a blind sector), its reading is valid and
    the disc's near side is within range. A disc behind a nearer hit counts as in view: the scan
    looked and did not see it."""
    a = scan.angles
    if len(centres) == 0 or len(a) == 0:
        return np.zeros(len(centres), dtype=bool)
    ox, oy, yaw = scan.origin
    rel = centres - np.array([ox, oy])
    dist = np.hypot(rel[:, 0], rel[:, 1])
    step = float(a[1] - a[0]) if len(a) > 1 else 2 * np.pi
    # bearing from the first beam, counted the way the beams go round, from half a beam before it
    bearing = np.mod(np.arctan2(rel[:, 1], rel[:, 0]) - yaw - a[0] + step / 2, 2 * np.pi)
    i = np.floor(bearing / step).astype(int)
    if scan.full_ring:
        i = np.mod(i, len(a))
    ok = i < len(a)  # beyond the last beam: the blind sector
    return ok & scan.valid[np.clip(i, 0, len(a) - 1)] & (dist - radii < scan.max_range)


def _cv(dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    g = np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]) * q**2
    Q = np.zeros((4, 4))
    Q[np.ix_([0, 2], [0, 2])] = g
    Q[np.ix_([1, 3], [1, 3])] = g
    return F, Q


_H = np.eye(2, 4)
_I4 = np.eye(4)


def steady_covariance(config: TrackerConfig, dt: float, iterations: int = 500) -> np.ndarray:
    """(4, 4): the covariance of x, y, vx, vy (m, m/s) the tracker's filter holds after a match
    with scans ``dt`` s apart once it has followed a target for long: the fixed point of the
    filter's predict-update recursion (its process and measurement noise)."""
    F, Q = _cv(dt, config.process_noise)
    R = np.eye(2) * config.measurement_noise**2
    P = np.diag([config.measurement_noise**2] * 2 + [1.5**2] * 2)
    for _ in range(iterations):
        prior = F @ P @ F.T + Q
        K = prior @ _H.T @ np.linalg.inv(_H @ prior @ _H.T + R)
        nxt = (_I4 - K @ _H) @ prior
        if np.allclose(nxt, P, rtol=1e-12, atol=0.0):
            return nxt
        P = nxt
    return P


class Tracker:
    """Multi-target tracker over successive scans. ``update(scan)`` returns the confirmed tracks."""

    def __init__(self, config: TrackerConfig | None = None):
        self.config = config or TrackerConfig()
        self._x = np.zeros((0, 4))
        self._P = np.zeros((0, 4, 4))
        self._radius = np.zeros(0)
        self._id = np.zeros(0, dtype=int)
        self._born = np.zeros(0)
        self._seen = np.zeros(0)
        self._hits = np.zeros(0, dtype=int)
        self._evidence = np.zeros(0, dtype=int)
        # rad, the filter velocity's direction at the last match (nan: none)
        self._heading = np.zeros(0)
        self._omega = np.zeros(0)  # rad/s, turn-rate estimate
        self._matched = np.zeros(0)  # s, time of the last match (for the turn rate)
        self._blind = np.zeros(0)  # s since the last match that no scan could have seen the track
        self._next_id = 0
        # the first scans of an episode: near segments compare with the first from half a window
        early = self.config.motion_window / 2 if self.config.early_reach > 0 else None
        self._history = ScanHistory(self.config.motion_window, early=early)
        self._time: float | None = None
        self._model = None  # (dt, F, Q) of the last prediction step
        self.tracks: tuple[Track, ...] = ()

    def detect(self, scan: Scan) -> list[Segment]:
        """The scan's hits split into segments, each with its fitted disc (walls left out)."""
        c = self.config
        before = self._history.push(scan)
        segs, px, py = _segments(scan, c)
        kept = []
        for idx in segs:
            if len(idx) < c.min_points:
                continue
            pts = np.column_stack([px[idx], py[idx]])
            disc = fit_disc(pts, scan.origin, c)
            if disc is not None:
                kept.append((pts, disc))
        if not kept:
            return []
        ev = np.zeros(len(kept), dtype=bool)
        early = False
        if before is not None:  # one motion test for the points of all discs
            new = newly_occupied(np.vstack([p for p, _ in kept]), before, c.motion_tol)
            n = np.array([len(p) for p, _ in kept])
            starts = np.concatenate([[0], np.cumsum(n)[:-1]])
            ev = np.add.reduceat(new.astype(int), starts) / n >= c.motion_fraction
            early = scan.time - before.time < self._history.window
            if early:  # an early scan: the near ones
                x, y, _ = scan.origin
                gap = np.array([np.hypot(d[0][0] - x, d[0][1] - y) - d[1] for _, d in kept])
                ev &= gap < c.early_reach
        return [
            Segment(p, d[0], d[1], bool(e), early=bool(e) and early)
            for (p, d), e in zip(kept, ev, strict=True)
        ]

    def update(self, scan: Scan) -> tuple[Track, ...]:
        """Associate this scan's segments with the tracks, update their filters, start and drop
        tracks; the tracks now."""
        c = self.config
        t = scan.time
        dets = self.detect(scan)
        dt = 0.0 if self._time is None else max(t - self._time, 0.0)
        self._time = t
        if len(self._x) and dt > 0:  # predict every track to this scan
            if self._model is None or self._model[0] != dt:  # the scans come at a fixed period
                self._model = (dt, *_cv(dt, c.process_noise))
            _, F, Q = self._model
            self._x = self._x @ F.T
            self._P = F @ self._P @ F.T + Q
        m = len(dets)
        k = len(self._x)
        assigned = np.full(m, -1)
        if m and k:
            z = np.array([d.centre for d in dets])
            rd = np.array([d.radius for d in dets])
            D = np.hypot(z[:, None, 0] - self._x[None, :, 0], z[:, None, 1] - self._x[None, :, 1])
            sig = np.sqrt(np.maximum(self._P[:, 0, 0] + self._P[:, 1, 1], 0.0) / 2)
            gate = c.gate + 3 * sig[None, :] + 0.5 * np.maximum(rd[:, None], self._radius[None, :])
            cost = np.where(D <= gate, D, 1e6)
            rows, cols = linear_sum_assignment(cost)
            ok = cost[rows, cols] < 1e6
            assigned[rows[ok]] = cols[ok]
        R = np.eye(2) * c.measurement_noise**2
        for i in np.flatnonzero(assigned >= 0):
            j = assigned[i]
            d = dets[i]
            P = self._P[j]
            S = _H @ P @ _H.T + R
            K = P @ _H.T @ np.linalg.inv(S)
            self._x[j] = self._x[j] + K @ (d.centre - self._x[j, :2])
            self._P[j] = (_I4 - K @ _H) @ P
            self._radius[j] = 0.7 * self._radius[j] + 0.3 * d.radius
            self._seen[j] = t
            self._hits[j] += 1
            self._evidence[j] += self._evidence_of(d)
            if np.hypot(*self._x[j, 2:]) > c.max_speed:  # a wrong match: start over from here
                self._x[j] = [*d.centre, 0.0, 0.0]
                self._P[j] = self._initial_P(d.radius)
                self._born[j] = t
                self._hits[j] = 1
                self._heading[j], self._omega[j] = np.nan, 0.0
        matched = assigned[assigned >= 0]
        if matched.size:
            self._turn(matched, t)
        if k and dt > 0:  # a miss by a scan that did not look toward a track does not count
            missed = np.ones(k, dtype=bool)
            missed[matched] = False
            hidden = missed & ~in_view(scan, self._x[:, :2], self._radius)
            self._blind[hidden] += dt
        self._blind[matched] = 0.0
        new = [i for i in range(m) if assigned[i] < 0]
        if new:
            self._x = np.vstack([self._x, [[*dets[i].centre, 0.0, 0.0] for i in new]])
            self._P = np.concatenate(
                [self._P, np.stack([self._initial_P(dets[i].radius) for i in new])]
            )
            self._radius = np.concatenate([self._radius, [dets[i].radius for i in new]])
            self._id = np.concatenate(
                [self._id, np.arange(self._next_id, self._next_id + len(new))]
            )
            self._next_id += len(new)
            self._born = np.concatenate([self._born, np.full(len(new), t)])
            self._seen = np.concatenate([self._seen, np.full(len(new), t)])
            self._hits = np.concatenate([self._hits, np.ones(len(new), dtype=int)])
            self._evidence = np.concatenate(
                [self._evidence, [self._evidence_of(dets[i]) for i in new]]
            )
            self._heading = np.concatenate([self._heading, np.full(len(new), np.nan)])
            self._omega = np.concatenate([self._omega, np.zeros(len(new))])
            self._matched = np.concatenate([self._matched, np.full(len(new), t)])
            self._blind = np.concatenate([self._blind, np.zeros(len(new))])
        unseen = t - self._seen
        alive = (unseen - self._blind <= c.max_unseen) & (unseen <= c.max_hidden)
        for name in (
            "_x",
            "_P",
            "_radius",
            "_id",
            "_born",
            "_seen",
            "_hits",
            "_evidence",
            "_heading",
            "_omega",
            "_matched",
            "_blind",
        ):
            setattr(self, name, getattr(self, name)[alive])
        self.tracks = self._report(t)
        return self.tracks

    def _evidence_of(self, d: Segment) -> int:
        """The scans of motion evidence a matched segment counts for: one, or with
        ``early_confirm`` all ``evidence_cycles`` for early evidence (a near segment in the
        episode's first scans)."""
        if d.early and self.config.early_confirm:
            return self.config.evidence_cycles
        return int(d.moving_evidence)

    def _turn(self, j: np.ndarray, t: float) -> None:
        """Update the turn-rate estimates of the tracks ``j`` (matched at ``t``) from how far each
        one's velocity turned since its last match (only while it moves clearly faster than its
        velocity uncertainty; a restarted or slow track starts over): smoothed, except that a turn
        below ``turn_settle`` of the estimate replaces it (a disc that went straight on after a
        corner is predicted straight again within a scan or two)."""
        c = self.config
        v = self._x[j, 2:]
        sv = np.sqrt(np.maximum(self._P[j, 2, 2] + self._P[j, 3, 3], 0.0) / 2)
        fast = np.hypot(v[:, 0], v[:, 1]) > np.maximum(2 * c.min_speed, 3 * sv)
        h = np.arctan2(v[:, 1], v[:, 0])
        dt = t - self._matched[j]
        ok = fast & np.isfinite(self._heading[j]) & (dt > 0)
        turned = np.arctan2(np.sin(h - self._heading[j]), np.cos(h - self._heading[j]))
        raw = np.where(ok, turned / np.where(dt > 0, dt, 1.0), 0.0)
        w = (1 - c.turn_smoothing) * self._omega[j] + c.turn_smoothing * raw
        w = np.where(np.abs(raw) < c.turn_settle * np.abs(self._omega[j]), raw, w)
        self._omega[j] = np.where(
            ok, np.clip(w, -c.max_turn_rate, c.max_turn_rate), np.where(fast, self._omega[j], 0.0)
        )
        self._heading[j] = np.where(fast, h, np.nan)
        self._matched[j] = np.where(fast, t, self._matched[j])

    def _initial_P(self, radius: float) -> np.ndarray:
        s = self.config.measurement_noise + 0.05 * radius
        return np.diag([s**2, s**2, 1.5**2, 1.5**2])

    def _report(self, t: float) -> tuple[Track, ...]:
        c = self.config
        out = []
        for j in range(len(self._x)):
            if self._hits[j] < 2:
                continue
            v = self._x[j, 2:].copy()
            sp = float(np.hypot(*v))
            sv = float(np.sqrt(max(self._P[j, 2, 2] + self._P[j, 3, 3], 0.0) / 2))
            moving = bool(self._evidence[j] >= c.evidence_cycles and sp > max(c.min_speed, sv))
            out.append(
                Track(
                    id=int(self._id[j]),
                    position=self._x[j, :2].copy(),
                    velocity=v if moving else np.zeros(2),
                    radius=float(self._radius[j]),
                    covariance=self._P[j].copy(),
                    age=float(t - self._born[j]),
                    moving=moving,
                    seen=float(self._seen[j]),
                    filter_velocity=v,
                    turn_rate=float(self._omega[j]) if moving else 0.0,
                )
            )
        return tuple(out)
