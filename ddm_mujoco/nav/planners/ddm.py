"""Dynamic Diffusion Maps local planner (the paper's Fig. 1 loop body)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from threadpoolctl import ThreadpoolController

from ddm_mujoco.core.diffusion import DEFAULT_MAX_POINTS, diffusion_coordinates
from ddm_mujoco.core.pathfinder import find_path
from ddm_mujoco.nav.gridscale import (
    FINEST_PER_RADIUS,
    GridLevel,
    choose,
    drive_share,
    ladder,
    path_clear,
)
from ddm_mujoco.nav.localgrid import (
    GOAL_ROUTE_WEIGHT,
    RouteTrack,
    ScanHistory,
    build_grid,
    past_movers,
    scan_points,
)
from ddm_mujoco.nav.planners.base import (
    Observation,
    Plan,
    PlanMode,
    heading_to_unicycle,
    route_heading,
)
from ddm_mujoco.nav.planners.guard import (
    BACKUP_SPEED,
    BACKUP_TIME,
    Footprint,
    back_up,
    guard,
    spot_ahead,
)
from ddm_mujoco.nav.prediction import (
    PredictionConfig,
    blocked_in_time,
    choose_speed,
    mover_hits,
)
from ddm_mujoco.nav.taut import fan_clearance, taut
from ddm_mujoco.world.lidar import Scan

EVADE_AHEAD = 2.0  # m: an evasion makes for the route this far beyond the robot's progress


@dataclass(frozen=True)
class DDMConfig:
    """The Dynamic Diffusion Maps planner's settings (the defaults are the paper's)."""

    resolution: float = 1.0  # m, local grid spacing (the paper's)
    perception: float = 10.0  # m, perception radius (the paper's)
    neighbour_radius: float = 2.0  # m, Path Finder neighbour circle (the paper's)
    margin: float = 0.25  # m, kept free beyond the robot radius around every beam hit
    # m: when the grid at ``margin`` leads less than a cell along the route (a gap the lattice
    # cannot pass at that margin), the grid is built again at this margin and used if its goal
    # leads a cell farther (0 or >= margin: never)
    min_margin: float = 0.0
    speed: float = 1.0  # m/s, V (the paper's)
    t_factor: float = 0.5  # t = t_factor * n (the paper's n/2)
    r_factor: float = 0.1  # r = r_factor * n (the paper's 0.1 n)
    moving_margin: float = 0.0  # m, extra room kept around hits of moving obstacles (paper: 0)
    motion_window: float = 0.75  # s, age of the earlier scan that tells moving hits apart
    escape: bool = False  # with no grid or path: drive away from the nearest hits (paper: stop)
    escape_radius: float = 4.0  # m, hits closer than this push the escape direction
    footprint: float = 0.0  # m, radius the grid keeps free (0: the robot's planning radius)
    # m: steer at the farthest path point within this arc length whose straight segment from the
    # robot keeps ``footprint`` clear of every hit (0: at the path's second point, the paper's);
    # on a lattice coarser than two planning radii, points along the path up to 1.5 R as well
    lookahead: float = 0.0
    backtrack: bool = False  # Path Finder backs out of local minima (best-first; paper: stall)
    guard: bool = False  # check each command against the robot's real footprint (see guard.py)
    # s the guard may refuse every command before the robot backs up (0: never; it backs up only
    # where it knows what is behind it: a full-circle lidar, or the mapped memory)
    backup_after: float = 0.0
    # Moving tracks (Observation.tracks): drop grid points a tracked obstacle is predicted to cover
    # when the robot would get there (paper: no prediction) ...
    predict: bool = False
    # ... and drive at the fastest fraction of V that keeps clear of the predictions along the
    # local path, evading when none is (paper: always V)
    speed_control: bool = False
    predict_horizon: float = 2.0  # s, how far ahead the grid uses predictions
    predict_margin: float = 0.3  # m between the robot's circle and a predicted obstacle's disc
    predict_turn: bool = True  # the speed control predicts tracks turning at their turn rate
    # s, how far ahead the speed control rolls out the path's speeds and the evasions against the
    # predictions (``ddm``: 3 s, so that it slows before a crowd converges on its way)
    predict_speed_horizon: float = 2.0
    # m: beyond ``predict_horizon`` the speed control uses a track's prediction only while the
    # track has travelled at most this far along it (0: every track's up to
    # ``predict_speed_horizon``; ``ddm``: 3 m, a person walking at 1 m/s is looked at 3 s ahead, a
    # disc at 1.5 m/s 2 s ahead)
    predict_reach: float = 0.0
    # With ``predict``: the hits of moving tracks keep the grid off only where the tracks are
    # predicted to be when the robot would get there (in space and time), not inflated by the
    # margins as standing obstacles are (paper: every hit inflated alike)
    movers_in_time: bool = False
    # With ``movers_in_time``: the grid's sight test looks past the moving tracks' own hits (the
    # shadow a person casts counts as seen as far as the beams beside it reach; off: unseen, no
    # grid points there, as in the paper). Off for ``ddm`` too: faster among people, but more
    # collisions among DynaBARN's fast discs (docs/obstacles.md)
    see_past_movers: bool = False
    # With ``speed_control``: when the path at full speed is not clear of the predictions, also
    # try sidesteps of 15 degrees up to this many either side of it at full speed and take the
    # clear one that gets closest to the path's end (0: slow down along the path, the paper's V)
    sidesteps: int = 0
    # With sidesteps: a sidestep must also end nearer the path's end than the robot is now, so that
    # where no speed along the path is clear the robot slows or evades instead of driving off
    # beside people who walk the way it steps (paper: no sidesteps)
    sidestep_forward: bool = False
    # The Path Finder's walk pulled taut within the grid (nav/taut.py): each vertex joined straight
    # to the farthest later one the segment to which stays inside the grid and the robot radius +
    # ``min_margin`` (of the level) from every standing hit (paper: the walk from lattice point to
    # lattice point)
    taut: bool = False
    # Passages narrower than the lattice can follow (doorways) get the points of a lattice 2^refine
    # times finer along their middle (localgrid.passage_points; 0: none, the paper's lattice)
    refine: int = 0
    # Density-normalised kernel (Coifman & Lafon 2006): K_alpha = D^-alpha K D^-alpha before the
    # Markov normalisation, so that refined (denser) parts do not bend the diffusion distance
    # (0: the paper's kernel, 1: density-independent)
    alpha: float = 0.0
    # m/s, how fast an evasion may drive off (0: V, the paper's; ``ddm``: the robot's top speed)
    evade_speed: float = 0.0
    # The grid fits its scale to what the robot sees (nav/gridscale.py): ``resolution``,
    # ``perception``, ``neighbour_radius`` and the margins describe the coarsest lattice of a ladder
    # that halves down to ``finest``; each cycle takes the coarsest that leads along the route
    # (paper: one fixed lattice)
    adapt: bool = False
    # m, the finest lattice of the ladder (0: 0.6 x the robot's planning radius)
    finest: float = 0.0
    # m, the least reach of a finer level (never beyond the lidar's range)
    min_perception: float = 3.0
    # m: on a finer level the robot drives at V instead of the level's ``speed_share`` where no
    # standing hit is within this distance of its circle and every moving track's prediction holds
    # over the speed horizon (nav/gridscale.drive_share); nearer a standing hit the share rises
    # with the clearance (0: always the level's share, as on one fixed lattice; ``ddm``: 1 m)
    share_clearance: float = 0.0

    def __post_init__(self):
        for k in (
            "resolution",
            "perception",
            "neighbour_radius",
            "speed",
            "t_factor",
            "r_factor",
            "predict_horizon",
            "predict_speed_horizon",
        ):
            if not getattr(self, k) > 0:
                raise ValueError(f"planner.{k} must be > 0, got {getattr(self, k)!r}")
        for k in (
            "margin",
            "min_margin",
            "moving_margin",
            "motion_window",
            "footprint",
            "lookahead",
            "backup_after",
            "predict_margin",
            "predict_reach",
            "evade_speed",
            "finest",
            "min_perception",
            "share_clearance",
        ):
            if getattr(self, k) < 0:
                raise ValueError(f"planner.{k} must be >= 0, got {getattr(self, k)!r}")
        if float(self.refine) != int(self.refine) or not 0 <= self.refine <= 4:
            raise ValueError(f"planner.refine must be an integer 0-4, got {self.refine!r}")
        object.__setattr__(self, "refine", int(self.refine))
        if float(self.sidesteps) != int(self.sidesteps) or not 0 <= self.sidesteps <= 12:
            raise ValueError(f"planner.sidesteps must be an integer 0-12, got {self.sidesteps!r}")
        object.__setattr__(self, "sidesteps", int(self.sidesteps))
        if not 0.0 <= self.alpha <= 1.0:
            raise ValueError(f"planner.alpha must be in [0, 1], got {self.alpha!r}")
        if self.perception < self.neighbour_radius:
            raise ValueError("planner.perception must be at least planner.neighbour_radius")
        n = np.pi * (self.perception / self.resolution) ** 2  # lattice points within perception
        if n > DEFAULT_MAX_POINTS:
            raise ValueError(
                f"planner.resolution {self.resolution:g} m within planner.perception "
                f"{self.perception:g} m makes ~{n:,.0f} grid points; the diffusion maps take "
                f"at most {DEFAULT_MAX_POINTS:,}: coarsen the resolution or shrink the "
                "perception"
            )


# local_grid's default ``before``: this cycle's earlier scan from the history
_FROM_HISTORY = object()
PATH_CHECK_STEPS = 2  # the path's first this many Path Finder radii must keep the robot clear
STILL_TURN = 0.1  # rad/s: a guarded command turning slower than this ...
STILL_SPEED = 0.02  # m/s ... and driving slower than this holds the robot still
# On a coarse lattice (cells wider than COARSE_CELL planning radii) the steering point looks up to
# CARROT_REACH Path Finder radii along the path
COARSE_CELL = 2.0
CARROT_REACH = 1.5
CARROT_STEP = 0.1  # m between the steering point's candidates along the path
SETTLE_AGE = 1.0  # s: a still track younger than this may be a mover not yet seen to move


class DDMPlanner:
    """Dynamic Diffusion Maps (the paper's Fig. 1): Grid & Goal from the scan, diffusion maps of the
    lattice, the Path Finder to the local goal; with the product's additions (a fitted grid scale,
    speed control against tracked movers, the footprint guard) as its config turns them on."""

    def __init__(
        self,
        config: DDMConfig,
        robot_radius: float,
        name: str = "ddm",
        footprint: Footprint | None = None,
    ):
        self.config = config
        self.robot_radius = config.footprint or robot_radius
        self.name = name
        self.footprint = footprint or Footprint(self.robot_radius)
        self._history = ScanHistory(config.motion_window)
        self.prediction = PredictionConfig(
            horizon=config.predict_horizon,
            margin=config.predict_margin,
            turn=config.predict_turn,
            sidesteps=config.sidesteps,
            sidestep_forward=config.sidestep_forward,
            speed_horizon=config.predict_speed_horizon,
            reach=config.predict_reach,
        )
        # the last cycle's evasion (prediction.SpeedChoice), held while it is good
        self._evasion = None
        # s: time the guard started refusing every command (None: it is not)
        self._refused_since = None
        # the observation _open_share last judged and its share (computed once a cycle, and only
        # on a finer level)
        self._share_for: Observation | None = None
        self._share_here = 0.0
        self._backing_until = -np.inf  # s: backing up until then
        self._blas = ThreadpoolController()  # the diffusion maps run BLAS on one thread through it
        self._ladders: dict[float, tuple[GridLevel, ...]] = {}  # by the lidar's range
        self.level: GridLevel = self.levels(config.perception)[0]  # the last cycle's lattice

    def levels(self, max_range: float) -> tuple[GridLevel, ...]:
        """The lattices the grid may take for a lidar of range ``max_range`` (m), coarse to fine;
        one, the configuration as it is, unless ``adapt``."""
        c = self.config
        if max_range not in self._ladders:
            if c.adapt:
                finest = c.finest or FINEST_PER_RADIUS * self.robot_radius
                lv = ladder(
                    resolution=c.resolution,
                    perception=c.perception,
                    neighbour_radius=c.neighbour_radius,
                    margin=c.margin,
                    min_margin=c.min_margin,
                    moving_margin=c.moving_margin,
                    refine=c.refine,
                    finest=finest,
                    min_perception=c.min_perception,
                    max_range=max_range,
                )
            else:
                lv = (
                    GridLevel(
                        resolution=c.resolution,
                        perception=c.perception,
                        neighbour_radius=c.neighbour_radius,
                        margin=c.margin,
                        min_margin=c.min_margin,
                        moving_margin=c.moving_margin,
                        refine=c.refine,
                    ),
                )
            self._ladders[max_range] = lv
        return self._ladders[max_range]

    @property
    def clearance(self) -> float:
        """m: how far from every hit the planner keeps its grid at the least (its finest lattice's
        margin; the mapping route uses it too)."""
        return self.robot_radius + self.levels(self.config.perception)[-1].margin

    def cruise(self, obs: Observation) -> float:
        """m/s the robot drives at on the last cycle's lattice among ``obs``' surroundings (V on
        the coarsest; on a finer one its speed share, or more where :func:`drive_share`
        allows)."""
        share = self.level.speed_share
        if share < 1.0 and self.config.share_clearance > 0:
            if self._share_for is not obs:
                self._share_for, self._share_here = obs, self._open_share(obs)
            share = max(share, self._share_here)
        return self.config.speed * share

    def _open_share(self, obs: Observation) -> float:
        """The share of V a finer level may drive at in this cycle's surroundings
        (:func:`drive_share` with a share of 0; 0 without ``share_clearance``)."""
        c = self.config
        if c.share_clearance <= 0:
            return 0.0
        st = obs.standing
        near = np.hypot(st[:, 0] - obs.pose[0], st[:, 1] - obs.pose[1]).min() if len(st) else np.inf
        speeds = [tr.speed for tr in obs.movers]
        return drive_share(
            0.0,
            max(0.0, float(near) - self.robot_radius),
            speeds,
            c.predict_speed_horizon,
            c.predict_reach,
            c.share_clearance,
        )

    def candidate_levels(self, obs: Observation) -> tuple[GridLevel, ...]:
        """The lattices this cycle may take: the ladder from one level coarser than the last
        cycle's on (coarsening goes one level a cycle: no flapping between far levels)."""
        levels = self.levels(obs.scan.max_range)
        return levels[max(0, levels.index(self.level) - 1) :] if self.level in levels else levels

    def local_grid(
        self,
        obs: Observation,
        levels: tuple[GridLevel, ...] | None = None,
        before: Scan | object | None = _FROM_HISTORY,
        built: dict | None = None,
    ):
        """Grid & Goal on the lattice of ``levels`` (default: :meth:`candidate_levels`) fitted to
        this scan (``self.level`` says which). ``before``: the earlier scan that tells moving hits
        apart (default: this cycle's from the scan history). ``built``: grids already built this
        cycle, by level (filled in; a level is never built twice in a cycle)."""
        c = self.config
        if before is _FROM_HISTORY:
            before = self._history.push(obs.scan) if c.moving_margin > 0 else None
        built = {} if built is None else built
        movers = obs.movers if c.predict else ()
        blocked = own = sight = None
        if movers and c.movers_in_time:
            own = mover_hits(scan_points(obs.scan), movers)
            if c.see_past_movers and own.any():
                sight = past_movers(obs.scan, own)
        if movers:

            def blocked(pts, length):
                return blocked_in_time(
                    pts, length / c.speed, movers, self.robot_radius, self.prediction
                )

        def grid_at(lv: GridLevel, inflation: float):
            return build_grid(
                obs.scan,
                obs.pose,
                obs.route,
                obs.s_robot,
                obs.destination,
                resolution=lv.resolution,
                perception=lv.perception,
                inflation=inflation,
                moving_margin=lv.moving_margin,
                before=before,
                memory=obs.memory,
                blocked=blocked,
                walls=obs.sight_walls,
                refine=lv.refine,
                own=own,
                own_inflation=self.robot_radius + lv.min_margin,
                sight=sight,
            )

        def grid_on(lv: GridLevel):
            if lv not in built:
                grid = grid_at(lv, self.robot_radius + lv.margin)
                if 0 < lv.min_margin < lv.margin and grid.score < obs.s_robot + lv.resolution:
                    narrow = grid_at(lv, self.robot_radius + lv.min_margin)
                    if narrow.score > grid.score + lv.resolution:
                        grid = narrow
                built[lv] = grid
            return built[lv]

        levels = levels or self.candidate_levels(obs)
        origin = obs.s_robot - GOAL_ROUTE_WEIGHT * obs.route_offset  # the robot's own score
        self.level, grid = choose(levels, grid_on, origin, obs.route.length - origin)
        return grid

    def search(
        self, pts: np.ndarray, goal: int, mixed: bool = False
    ) -> tuple[list[int], bool, str]:
        """Diffusion Maps + Path Finder from point 0 to ``goal`` on the lattice of ``self.level``:
        (path, reached, reason). ``mixed``: the grid holds passage points of a finer lattice (with
        ``adapt``, the density-normalised kernel is used only then)."""
        c, lv = self.config, self.level
        n = len(pts)
        alpha = c.alpha if mixed or not c.adapt else 0.0
        H = diffusion_coordinates(
            pts,
            sigma=lv.resolution**2,
            t=max(1, int(c.t_factor * n)),
            r=min(n, max(2, int(c.r_factor * n))),
            alpha=alpha,
            blas=self._blas,
        )
        res = find_path(pts, H, 0, goal, lv.neighbour_radius, backtrack=c.backtrack)
        return res.path, res.success, res.reason

    def plan(self, obs: Observation) -> Plan:
        """This cycle's plan: the path's heading and speed (or an evasion, an escape, a back-up),
        checked by the footprint guard when ``guard`` is on."""
        p = self._plan(obs)
        if not self.config.guard:
            return p
        if p.command is not None:
            v, w = p.command
        else:
            v, w = heading_to_unicycle(
                p.heading, obs.pose[2], p.speed, fallback_heading=route_heading(obs)
            )
        # An evasion was chosen against the movers' predictions: only the static hits bind it.
        pts = obs.standing if p.mode is PlanMode.EVADING else obs.blockers
        v, w, changed = guard(self.footprint, obs.pose, v, w, pts)
        # The guard holds the robot still (or lets it creep: halving a tiny speed is no way out).
        stopped = changed and abs(v) < STILL_SPEED and abs(w) < STILL_TURN
        rev, started = self._back_up(obs, stopped)
        if rev is not None:  # the spot it could not pass is kept out of the mapping route
            return replace(
                p,
                command=rev,
                note=p.note + "; backing up",
                mode=PlanMode.BACKING_UP,
                keepout=spot_ahead(self.footprint, obs.pose) if started else None,
            )
        if not changed:
            return replace(p, command=(v, w))
        return replace(p, command=(v, w), note=p.note + "; guard", mode=PlanMode.GUARDED)

    def _back_up(self, obs: Observation, stopped: bool) -> tuple[tuple[float, float] | None, bool]:
        """A reverse command when the guard has refused every command for ``backup_after`` s (then
        for up to BACKUP_TIME s while the way back stays clear), where the robot knows what is
        behind it, else None; and whether this back-up starts now."""
        c = self.config
        if c.backup_after <= 0:
            return None, False
        t = obs.time
        if not stopped and t >= self._backing_until:
            self._refused_since = None
            return None, False
        if stopped and self._refused_since is None:
            self._refused_since = t
        due = self._refused_since is not None and t - self._refused_since >= c.backup_after - 1e-9
        if t >= self._backing_until and not due:
            return None, False
        # the rear is unknown: never reverse blind
        if not obs.scan.full_ring and obs.memory is None:
            return None, False
        started = t >= self._backing_until
        if started:
            self._backing_until = t + BACKUP_TIME
            self._refused_since = None
        rev = back_up(self.footprint, obs.pose, obs.blockers, BACKUP_SPEED)
        if rev is None:
            self._backing_until = -np.inf
        return rev, started and rev is not None

    def _plan(self, obs: Observation) -> Plan:
        levels = self.candidate_levels(obs)
        before = self._history.push(obs.scan) if self.config.moving_margin > 0 else None
        built: dict[GridLevel, object] = {}
        while True:
            grid = self.local_grid(obs, levels, before, built)
            pts = grid.points
            if len(pts) < 2 or grid.goal == 0:
                return self._fallback(obs, pts, "empty local grid")
            path_idx, reached, reason = self.search(pts, grid.goal, grid.refined > 0)
            # A coarse lattice is fine enough where its path keeps the robot clear: a step between
            # two free lattice points can pass a thin obstacle between them (a post, a corner).
            k = levels.index(self.level)
            lv = self.level
            if (
                k + 1 == len(levels)
                or len(path_idx) < 2
                or path_clear(
                    pts[path_idx],
                    self._standing(obs),
                    self.robot_radius + lv.min_margin,
                    PATH_CHECK_STEPS * lv.neighbour_radius,
                )
            ):
                break
            levels = levels[k + 1 :]
        if len(path_idx) < 2:
            return self._fallback(obs, pts, f"{self.name}: {reason}")
        path = pts[path_idx]
        if self.config.taut:
            path = taut(
                path, pts, lv.resolution, self._standing(obs), self.robot_radius + lv.min_margin
            )
        goal = (float(pts[grid.goal][0]), float(pts[grid.goal][1]))
        along = self._steers_along(obs)
        q, s_q = self._carrot(path, obs, along)
        if along and s_q > np.hypot(*(path[1] - path[0])) + 1e-9:
            # on a coarse lattice the path the robot drives: straight to the steering point, then
            # the path beyond it (the speed control checks it against the predictions)
            path = np.vstack([path[:1], q[None], path[RouteTrack.of(path).s > s_q]])
        d = q - path[0]
        plan = Plan(
            heading=float(np.arctan2(d[1], d[0])),
            speed=self.cruise(obs),
            grid=pts,
            goal=goal,
            path=path,
            failed=not reached,
            note=reason,
        )
        if self.config.speed_control and obs.movers:
            return self._yield(obs, plan)
        self._evasion = None
        return plan

    def _standing(self, obs: Observation) -> np.ndarray:
        """The hits the path must keep clear of: all of them, or with ``movers_in_time`` those
        of no moving track (the speed control keeps the robot off the movers)."""
        c = self.config
        if c.predict and c.movers_in_time and obs.movers:
            return obs.standing
        return obs.blockers

    def _yield(self, obs: Observation, plan: Plan) -> Plan:
        """Speed control against the moving tracks: ``plan`` slowed down along its path, or
        replaced by an evasion (when ``plan`` has no path: from where the robot stands)."""
        path = plan.path if len(plan.path) else np.array([obs.pose[:2]], dtype=float)
        ch = choose_speed(
            path,
            self.cruise(obs),
            obs.movers,
            self.robot_radius,
            obs.standing,
            self.prediction,
            yaw=obs.pose[2],
            previous=self._evasion,
            sprint=self.config.evade_speed,
            # evasions make for the route ahead (not for the local path's end, nor, when there
            # is no path, for where the robot stands)
            toward=obs.route.point_at(obs.s_robot + EVADE_AHEAD),
        )
        self._evasion = ch if ch.evading else None
        sep = "; " if plan.note else ""
        if ch.sidestep:
            return replace(
                plan,
                heading=ch.heading,
                speed=ch.speed,
                mode=PlanMode.SIDESTEPPING,
                note=plan.note + sep + PlanMode.SIDESTEPPING.value,
            )
        if ch.evading:
            speed = ch.speed if ch.command is None else abs(ch.command[0])
            return replace(
                plan,
                heading=ch.heading,
                speed=speed,
                command=ch.command,
                mode=PlanMode.EVADING,
                note=plan.note + sep + PlanMode.EVADING.value,
            )
        if ch.factor < 1.0:
            return replace(
                plan,
                speed=ch.factor * self.cruise(obs),
                mode=PlanMode.YIELDING,
                note=plan.note + sep + f"yielding at {ch.factor:.2f} V",
            )
        return plan

    def _carrot(
        self, path: np.ndarray, obs: Observation, along: bool | None = None
    ) -> tuple[np.ndarray, float]:
        """The point to steer at (see ``lookahead``) and its arc length along ``path`` (m).

        ``along`` (default :meth:`_steers_along`): the farthest point of the path polyline, every
        ``CARROT_STEP`` m of it up to ``max(lookahead, CARROT_REACH x R)``, whose straight
        segment from the robot keeps the robot's radius from every hit and, driven at V, clear of
        every moving track's prediction (a path along a lattice column beside the robot is steered
        along, not at its first point, so the heading does not swing from column to column
        between cycles). Else the farthest such path vertex within
        ``lookahead``; with ``lookahead`` 0 (the paper's) the path's second point."""
        track = RouteTrack.of(path)
        arc = track.s
        second = (path[1], float(arc[1]))
        L = self.config.lookahead
        if L <= 0 or len(path) < 3:
            return second
        if self._steers_along(obs) if along is None else along:
            L = max(L, CARROT_REACH * self.level.neighbour_radius)
            s = np.arange(min(L, arc[-1]), arc[1], -CARROT_STEP)
            cand = track.point_at(s)
            if self.config.predict and obs.movers and len(cand):
                keep = self._clear_of_movers(cand, path[0], obs.movers)
                s, cand = s[keep], cand[keep]
        else:
            far = int(np.searchsorted(arc, L, side="right"))  # points 1 .. far-1 are within L
            s, cand = arc[2:far][::-1], path[2:far][::-1]
        k = self._first_clear(cand, path[0], L, obs.blockers)
        return second if k is None else (cand[k], float(s[k]))

    def _steers_along(self, obs: Observation) -> bool:
        """Whether the robot steers at points along the path rather than at its vertices: on a
        coarse lattice (cells wider than COARSE_CELL planning radii: the robot drives between the
        lattice's columns, not along them) with ``lookahead`` on and no still track younger than
        SETTLE_AGE near (the tracker has not yet had the scans to tell whether it moves; taken to
        move at V). Near means able to reach the segment driven along the path while the robot
        drives it: closer than its length (CARROT_REACH x R) plus what the track covers meanwhile
        at V, plus both radii. Moving tracks do not stop it: each steering point's straight
        segment is checked against their predictions instead (:meth:`_clear_of_movers`)."""
        if self.config.lookahead <= 0 or self.level.resolution <= COARSE_CELL * self.robot_radius:
            return False
        if not self.config.predict:
            return True
        # the still tracks too young to tell (taken to move at V); the moving ones are checked
        # against each steering point's segment (:meth:`_clear_of_movers`)
        near = [t for t in obs.tracks if not t.moving and t.age < SETTLE_AGE]
        if not near:
            return True
        reach = CARROT_REACH * self.level.neighbour_radius
        p = np.array([t.position for t in near])
        x, y = obs.pose[0], obs.pose[1]
        gap = np.hypot(p[:, 0] - x, p[:, 1] - y) - np.array([t.radius for t in near])
        # the track covers the segment's length at V while the robot drives it
        return not np.any(gap < 2.0 * reach + self.robot_radius)

    def _clear_of_movers(self, targets: np.ndarray, p0: np.ndarray, movers) -> np.ndarray:
        """(K,) bool: which of ``targets`` the robot reaches from ``p0`` in a straight line, at V,
        clear of every moving track's prediction at the time it gets there (the test the grid's
        points pass: :func:`blocked_in_time`), sampled every CARROT_STEP m."""
        d = targets - p0
        length = np.hypot(d[:, 0], d[:, 1])
        n = np.maximum(np.ceil(length / CARROT_STEP).astype(int), 1)
        who = np.repeat(np.arange(len(targets)), n)
        ends = np.cumsum(n)
        u = (np.arange(ends[-1]) - np.repeat(ends - n, n) + 1.0) / np.repeat(n, n)  # (0, 1]
        pts = np.column_stack([p0[0] + u * d[who, 0], p0[1] + u * d[who, 1]])
        hit = blocked_in_time(
            pts, u * length[who] / self.config.speed, movers, self.robot_radius, self.prediction
        )
        return ~np.logical_or.reduceat(hit, ends - n)

    def _first_clear(self, targets: np.ndarray, p0: np.ndarray, reach: float, hits: np.ndarray):
        """Index of the first of ``targets`` whose straight segment from ``p0`` keeps the robot's
        radius from every hit within ``reach`` (+ that radius) of ``p0``; None if none does."""
        if not len(targets):
            return None
        near = hits[np.hypot(*(hits - p0).T) < reach + self.robot_radius] if len(hits) else hits
        if not len(near):
            return 0
        clear = np.flatnonzero(fan_clearance(p0, targets, near) > self.robot_radius)
        return int(clear[0]) if len(clear) else None

    def _fallback(self, obs: Observation, pts, why: str) -> Plan:
        """No grid or no path (counted as a planner failure). The paper's behaviour: stop and turn
        toward the route (the loop supplies that direction). With ``escape``: drive away from the
        hits within ``escape_radius``, weighted by 1/d^2, when the beam that way is clear."""
        c = self.config
        if c.speed_control and obs.movers:  # threatened by a mover: evade if that is safer
            p = self._yield(
                obs,
                Plan(
                    heading=None, speed=0.0, grid=pts, failed=True, note=why, mode=PlanMode.STOPPED
                ),
            )
            if p.mode is PlanMode.EVADING:
                return p
        if c.escape:
            hits = scan_points(obs.scan)
            xy = np.asarray(obs.pose[:2])
            d = np.hypot(*(hits - xy).T) if len(hits) else np.zeros(0)
            near = (d < c.escape_radius) & (d > 1e-6)
            if near.any():
                push = ((xy - hits[near]) / d[near, None] ** 3).sum(axis=0)
                if np.hypot(*push) > 1e-9:
                    heading = float(np.arctan2(push[1], push[0]))
                    rel = (
                        np.mod(heading - obs.scan.origin[2] - obs.scan.angles + np.pi, 2 * np.pi)
                        - np.pi
                    )
                    k = int(np.argmin(np.abs(rel)))
                    step = abs(float(obs.scan.angles[1] - obs.scan.angles[0]))
                    seen = abs(float(rel[k])) <= step  # never escape into a blind sector
                    if seen and obs.scan.valid[k] and obs.scan.ranges[k] > self.robot_radius + 0.5:
                        return Plan(
                            heading=heading,
                            speed=c.speed,
                            grid=pts,
                            failed=True,
                            note=why + "; escaping",
                            mode=PlanMode.ESCAPING,
                        )
        return Plan(heading=None, speed=0.0, grid=pts, failed=True, note=why, mode=PlanMode.STOPPED)
