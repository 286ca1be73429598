"""Obstacle motion: the scripts ``static``, ``random``, ``patrol``, ``linear``, and people who react
(``orca``, ``social_force``: :mod:`ddm_mujoco.world.crowd`).

Moving obstacles are MuJoCo mocap bodies (vertical cylinders). Mocap bodies do not collide with
static geoms, so the scripts keep them inside the free space themselves: a ``random`` obstacle
bounces off walls (exact distance to the map's wall boxes and static obstacles) and off its region
bounds. Every script is deterministic given the seeded ``numpy.random.Generator`` it is built with.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ddm_mujoco.world.crowd import PEOPLE, SOCIAL_FORCE_TOP, Crowd, CrowdConfig, RobotState
from ddm_mujoco.world.maps import clearance_to_walls

SCRIPTS = ("static", "random", "patrol", "linear")
MOTIONS = (*SCRIPTS, *PEOPLE)
# The keys each motion reads beyond name, position, radius, height and motion (a scenario that
# gives an obstacle a key its motion ignores is refused: it would do nothing).
MOTION_KEYS = {
    "static": (),
    "random": ("speed", "heading", "region", "turn_interval"),
    "patrol": ("speed", "waypoints", "speed_profile", "speed_interval"),
    "linear": ("speed", "heading"),
    **{m: ("goal", "goals", "loop", "v_pref") for m in PEOPLE},
}


@dataclass(frozen=True)
class ObstacleSpec:
    """One obstacle of a scenario."""

    name: str
    position: tuple[float, float]  # m, initial centre
    radius: float = 2.5  # m (the paper's; a person's, orca / social_force: 0.3, CrowdNav's)
    height: float = 1.5  # m
    motion: str = "static"  # one of MOTIONS
    speed: float = 1.0  # m/s (the paper's)
    heading: float | None = None  # rad, initial direction for random/linear (None: random)
    waypoints: tuple[tuple[float, float], ...] = ()  # patrol: visited in order, then back
    region: tuple[float, float, float, float] | None = None  # random: (xmin, ymin, xmax, ymax)
    turn_interval: float = 5.0  # s, random: mean time between direction changes
    # patrol: piecewise-constant speeds (m/s), each held ``speed_interval`` s, cycled; () =
    # ``speed``
    speed_profile: tuple[float, ...] = ()
    speed_interval: float = 1.0  # s
    # orca / social_force: the person walks to ``goal``, then to each of ``goals`` in turn, and
    # stays at the last (``loop``: walks back to where it started and round again)
    goal: tuple[float, float] | None = None  # m
    goals: tuple[tuple[float, float], ...] = ()  # m
    loop: bool = False
    v_pref: float = 1.0  # m/s, orca / social_force: preferred walking speed (CrowdNav's)

    def __post_init__(self):
        if self.motion not in MOTIONS:
            raise ValueError(
                f"obstacle {self.name!r}: unknown motion {self.motion!r}; valid: {MOTIONS}"
            )
        if not self.radius > 0:
            raise ValueError(f"obstacle {self.name!r}: radius must be > 0, got {self.radius}")
        if not self.height > 0:
            raise ValueError(f"obstacle {self.name!r}: height must be > 0, got {self.height}")
        if not self.speed >= 0:
            raise ValueError(f"obstacle {self.name!r}: speed must be >= 0, got {self.speed}")
        if not self.turn_interval > 0:
            raise ValueError(f"obstacle {self.name!r}: turn_interval must be > 0")
        if any(not v >= 0 for v in self.speed_profile):
            raise ValueError(f"obstacle {self.name!r}: speed_profile values must be >= 0")
        if not self.speed_interval > 0:
            raise ValueError(f"obstacle {self.name!r}: speed_interval must be > 0")
        if self.motion == "patrol" and len(self.waypoints) < 1:
            raise ValueError(f"obstacle {self.name!r}: patrol needs at least one waypoint")
        if not self.v_pref >= 0:
            raise ValueError(f"obstacle {self.name!r}: v_pref must be >= 0, got {self.v_pref}")
        if self.motion in PEOPLE and not self.goal_list:
            raise ValueError(
                f"obstacle {self.name!r}: a {self.motion} person needs a goal (or goals)"
            )
        if self.region is not None:
            x0, y0, x1, y1 = self.region
            if not (x1 > x0 and y1 > y0):
                raise ValueError(f"obstacle {self.name!r}: region must be (xmin, ymin, xmax, ymax)")

    @property
    def moving(self) -> bool:
        """Whether it ever moves."""
        return self.motion != "static" and self.max_speed > 0

    @property
    def person(self) -> bool:
        """Whether this obstacle is a person who reacts (``orca``, ``social_force``)."""
        return self.motion in PEOPLE

    @property
    def goal_list(self) -> tuple[tuple[float, float], ...]:
        """A person's goals in order: ``goal``, then ``goals``."""
        return ((self.goal,) if self.goal is not None else ()) + tuple(self.goals)

    @property
    def max_speed(self) -> float:
        """m/s, the fastest this obstacle ever moves."""
        if self.person:
            return self.v_pref * (SOCIAL_FORCE_TOP if self.motion == "social_force" else 1.0)
        return max((self.speed, *self.speed_profile))

    def speed_at(self, t: float) -> float:
        """m/s at time ``t`` (the profile's current entry, else ``speed``)."""
        if not self.speed_profile:
            return self.speed
        return self.speed_profile[int(t / self.speed_interval) % len(self.speed_profile)]


@dataclass
class MotionScripts:
    """Positions of all moving obstacles, advanced together every physics step."""

    specs: list[ObstacleSpec]
    wall_boxes: np.ndarray  # (B, 4) boxes the obstacles must stay out of
    bounds: tuple[float, float, float, float]  # the map's outer rectangle
    rng: np.random.Generator
    static_discs: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (S, 3) x, y, r
    crowd_config: CrowdConfig = field(default_factory=CrowdConfig)  # how the people react
    pos: np.ndarray = field(init=False)
    vel: np.ndarray = field(init=False)
    t: float = field(init=False, default=0.0)

    def __post_init__(self):
        k = len(self.specs)
        self.pos = np.array([s.position for s in self.specs], dtype=float).reshape(k, 2)
        self.vel = np.zeros((k, 2))
        self.radius = np.array([s.radius for s in self.specs], dtype=float)
        self._next_turn = np.full(k, np.inf)
        self._random = np.array([s.motion == "random" for s in self.specs], dtype=bool)
        self._linear = np.array([s.motion == "linear" for s in self.specs], dtype=bool)
        people = np.array([s.person for s in self.specs], dtype=bool)
        self._people_idx = np.flatnonzero(people)
        self.crowd = (
            Crowd(
                [self.specs[i] for i in self._people_idx],
                self.crowd_config,
                self.wall_boxes,
                self.bounds,
                self.static_discs,
            )
            if self._people_idx.size
            else None
        )
        self._steps = 0  # physics steps taken (the people decide every ``_every`` of them)
        self._every = 0  # set from the first step's dt
        patrols = [i for i, s in enumerate(self.specs) if s.motion == "patrol" and s.moving]
        self._leg = np.zeros(k, dtype=int)
        self._budget = np.zeros(k)  # m each obstacle can still travel before a wall check
        self._patrol_pts: dict[int, np.ndarray] = {}  # patrol: the there-and-back loop
        self._regions = np.array(
            [s.region if s.region is not None else self.bounds for s in self.specs], dtype=float
        ).reshape(k, 4)
        for i, s in enumerate(self.specs):
            if s.motion in ("random", "linear"):
                h = s.heading if s.heading is not None else self.rng.uniform(-np.pi, np.pi)
                self.vel[i] = s.speed * np.array([np.cos(h), np.sin(h)])
            if s.motion == "random":
                self._next_turn[i] = self.rng.exponential(s.turn_interval)
            if s.motion == "patrol" and s.moving:
                self._route_for_patrol(i)
        self._random_idx = np.flatnonzero(self._random)
        # What goes straight between events (a random turn, a wall check, a person's decision).
        self._straight = np.flatnonzero(self._random | self._linear | people)
        self._straight_move = self._linear | people  # what step() moves straight on
        # The same as selectors: a plain slice when they are every obstacle (the usual case;
        # basic indexing costs a fraction of fancy indexing on these few rows).
        self._random_sel = slice(None) if self._random_idx.size == k else self._random_idx
        self._straight_sel = slice(None) if self._straight.size == k else self._straight
        self._has_straight = bool(self._straight_move.any())
        self._first_turn = float(self._next_turn.min()) if k else np.inf  # s, the next random turn
        # The patrol loops stacked, for the array step: loop i is rows start[i] .. start[i] +
        # len[i].
        self._patrol_idx = np.array(patrols, dtype=int)
        loops = [self._patrol_pts[i] for i in patrols]
        self._patrol_len = np.array([len(p) for p in loops], dtype=int)
        self._patrol_start = np.concatenate([[0], np.cumsum(self._patrol_len)[:-1]]).astype(int)
        self._patrol_stack = np.vstack(loops) if loops else np.zeros((0, 2))

    def _route_for_patrol(self, i: int) -> None:
        s = self.specs[i]
        pts = [tuple(s.position), *[tuple(w) for w in s.waypoints]]
        loop = pts + pts[-2:0:-1]  # there and back again
        self._patrol_pts[i] = np.array(loop, dtype=float)

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance from centres to walls and static obstacles (surface to centre)."""
        return clearance_to_walls(xy, self.wall_boxes, self.bounds, self.static_discs)

    def _ok(self, idx: np.ndarray, xy: np.ndarray) -> np.ndarray:
        return self._ok_room(idx, xy)[0]

    def _ok_room(self, idx: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whether obstacles ``idx`` at ``xy`` are inside their regions and clear of walls and
        static obstacles, and how far each may travel from there before it could touch one."""
        reg = self._regions[idx]
        r = self.radius[idx]
        x, y = xy[:, 0], xy[:, 1]
        clear = self.clearance(xy)
        inside = (
            (x - r >= reg[:, 0])
            & (x + r <= reg[:, 2])
            & (y - r >= reg[:, 1])
            & (y + r <= reg[:, 3])
        )
        edge = (
            np.minimum(
                np.minimum(x - reg[:, 0], reg[:, 2] - x), np.minimum(y - reg[:, 1], reg[:, 3] - y)
            )
            - r
        )
        return inside & (clear >= r), np.maximum(np.minimum(edge, clear - r), 0.0)

    def step(self, dt: float, robot: RobotState | None = None) -> None:
        """Advance every obstacle by ``dt`` seconds (``robot``: what the people see of it, when
        they decide in this step)."""
        if self.crowd is not None and self._decision_due(dt):
            idx = self._people_idx
            self.vel[idx] = self.crowd.decide(self.pos[idx], self.vel[idx], robot)
        self._steps += 1
        self.t += dt
        if self._random_idx.size:
            self._step_random(dt)
        if self._has_straight:
            self.pos[self._straight_move] += self.vel[self._straight_move] * dt
        if self._patrol_idx.size:
            self._step_patrols(dt)

    def _decision_due(self, dt: float) -> bool:
        if not self._every:
            self._every = max(1, round(self.crowd_config.period / dt))
        return self._steps % self._every == 0

    def advance(self, dt: float, n: int, robot: RobotState | None = None) -> np.ndarray:
        """Positions (n, k, 2) after each of ``n`` steps of ``dt``: exactly ``n`` calls of
        :meth:`step`, with the stretches in which no random walk turns or needs a wall check, no
        person decides (and no patrol moves) done as one array operation (the same sequential
        sums)."""
        out = np.empty((n, len(self.specs), 2))
        j = 0
        while j < n:
            m = self._straight_stretch(dt, n - j, out[j:])
            if m:
                j += m
            else:
                self.step(dt, robot)
                out[j] = self.pos
                j += 1
        return out

    def _straight_stretch(self, dt: float, most: int, out: np.ndarray) -> int:
        """Up to ``most`` next steps in which every moving obstacle goes straight on (no patrol
        moves, no random walk turns or needs a wall check, no person decides), done at once,
        positions into ``out``; how many (0: the next step needs :meth:`step`)."""
        if self._patrol_idx.size:
            return 0
        if self.crowd is not None:
            if self._decision_due(dt):
                return 0
            most = min(most, self._every - self._steps % self._every)
        # self.t after each step, summed as step sums it, up to the step at which a turn is due.
        t, first, times = self.t, self._first_turn, []
        while len(times) < most:
            t += dt
            if t >= first:
                break
            times.append(t)
        m = len(times)
        idx = self._random_idx
        if m and idx.size:
            sel = self._random_sel
            vel = self.vel[sel]
            step = np.hypot(vel[:, 0], vel[:, 1]) * dt
            left = np.empty((m + 1, idx.size))
            left[0] = self._budget[sel]
            left[1:] = -step
            np.cumsum(left, axis=0, out=left)  # each step's budget, as _step_random subtracts
            ok = (left[1:] >= step).all(axis=1)
            if not ok.all():
                m = int(np.argmin(ok))  # the first step that needs a wall check
            if m:
                self._budget[sel] = left[m]
        if not m:
            return 0
        self._steps += m
        self.t = times[m - 1]
        out[:m] = self.pos
        if self._straight.size:
            mv = self._straight_sel
            track = np.empty((m + 1, self._straight.size, 2))
            track[0] = self.pos[mv]
            track[1:] = self.vel[mv] * dt
            np.cumsum(track, axis=0, out=track)
            out[:m, mv] = track[1:]
            self.pos[mv] = track[m]
        return m

    def _step_random(self, dt: float) -> None:
        idx = self._random_idx
        if self.t >= self._first_turn:  # some obstacle turns now (in index order, as drawn)
            for i in idx[self._next_turn[idx] <= self.t]:
                s = self.specs[i]
                h = self.rng.uniform(-np.pi, np.pi)
                self.vel[i] = s.speed * np.array([np.cos(h), np.sin(h)])
                self._next_turn[i] = self.t + self.rng.exponential(s.turn_interval)
            self._first_turn = float(self._next_turn[idx].min())
        nxt = self.pos[idx] + self.vel[idx] * dt
        step = np.hypot(self.vel[idx, 0], self.vel[idx, 1]) * dt
        self._budget[idx] -= step
        need = self._budget[idx] < step
        if not need.any():
            self.pos[idx] = nxt
            return
        ok = np.ones(idx.size, dtype=bool)
        chk = idx[need]
        # Whether the checked ones may go on, and how far each may travel before it could touch a
        # wall or region edge.
        ok[need], self._budget[chk] = self._ok_room(chk, nxt[need])
        for j in np.flatnonzero(~ok):
            i = idx[j]
            v = self.vel[i]
            # Bounce: reflect x, then y, then both; stay put if even that is blocked.
            for cand in (np.array([-v[0], v[1]]), np.array([v[0], -v[1]]), -v):
                p = self.pos[i] + cand * dt
                if self._ok(np.array([i]), p[None, :])[0]:
                    self.vel[i] = cand
                    self.pos[i] = p
                    break
            else:
                self.vel[i] = -v
        self.pos[idx[ok]] = nxt[ok]

    def _step_patrols(self, dt: float) -> None:
        """Every patrol one step, together: those that stay on their leg in one array operation
        (the arithmetic of :meth:`_step_patrol`, element by element), the few that reach a
        waypoint one by one."""
        idx = self._patrol_idx
        speed = np.array([self.specs[i].speed_at(self.t - dt) for i in idx])
        left = speed * dt
        target = self._patrol_stack[self._patrol_start + (self._leg[idx] + 1) % self._patrol_len]
        delta = target - self.pos[idx]
        dist = np.hypot(delta[:, 0], delta[:, 1])
        on_leg = (dist > left) & (left > 0)
        for i in idx[~on_leg & (left > 0)]:
            self._step_patrol(int(i), dt)
        if on_leg.any():
            j = idx[on_leg]
            u = delta[on_leg] / dist[on_leg, None]
            self.pos[j] = self.pos[j] + u * left[on_leg, None]
            self.vel[j] = u * speed[on_leg, None]

    def _step_patrol(self, i: int, dt: float) -> None:
        pts = self._patrol_pts[i]
        if len(pts) < 2:
            return
        speed = self.specs[i].speed_at(self.t - dt)
        left = speed * dt
        while left > 0:
            target = pts[(self._leg[i] + 1) % len(pts)]
            delta = target - self.pos[i]
            dist = float(np.hypot(*delta))
            if dist <= left:
                self.pos[i] = target
                self._leg[i] = (self._leg[i] + 1) % len(pts)
                left -= dist
                if dist == 0 and left > 0 and len(pts) == 1:
                    break
            else:
                self.pos[i] = self.pos[i] + delta / dist * left
                self.vel[i] = delta / dist * speed
                left = 0
