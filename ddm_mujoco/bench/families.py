"""Parameterised scenario families for benchmarks: every case is generated from (family, seed)
and is reproducible. Parameters span obstacle count (0-20), radius (0.3-2.5 m), speed (0-1.5 m/s),
motion (static, random, linear crossing, head-on, patrol, DynaBARN curves) and map (open hall,
corridor, the paper's hall, an open arena).

Only solvable cases are generated: a draw whose static obstacles leave no path with the robot's
route clearance (radius + the scenario's ``route_margin``; for ``indoor``, radius +
``INDOOR_SOLVABLE_MARGIN``) between start and destination is rejected and the case drawn again from
the next generator of the seed (:func:`generate_case` says how many were).

The ``dynabarn-*`` families follow the DynaBARN generator (Nair, Xiao et al., "DynaBARN:
Benchmarking Metric Ground Navigation in Dynamic Environments", SSRR 2022): the Jackal crosses a
10 x 10 m arena from (0, 0) to (0, 10) while 2-6 cylinders of radius 0.5 m move from border to
border along random cubic curves, there and back, at piecewise-constant speeds drawn around the
level's mean (easy 0.5 m/s, medium 1.0, hard 1.5).

The ``crowdnav-*`` families follow CrowdNav's test protocol (Chen, Liu, Kreiss, Alahi, "Crowd-Robot
Interaction", ICRA 2019): people of radius 0.3 m walk at 1 m/s with ORCA, each from a point to the
point opposite; ``circle``: the points lie on a circle of radius 4 m (each drawn with up to 0.5 m of
noise in x and y), ``square``: people cross a 10 m square from one side to the other. A draw closer
than the two radii plus 0.2 m (CrowdNav's discomfort distance) to another person, or to the robot,
at the start or at the goal, is drawn again. The robot crosses from (0, -4) to (0, 4) within 25 s to
a goal tolerance of 0.3 m. ``-visible``: the people see the robot and avoid it too (else they walk
as if it were not there, CrowdNav's default).

The ``indoor`` family draws office floor plans (:mod:`ddm_mujoco.world.floorplan`): rooms on both
sides of a corridor 1.2-2.5 m wide, doorways 0.9-1.5 m, dead ends, furniture, and 1-3 people
walking the corridor (when it is at least 1.6 m wide, keeping to one side); the robot goes from a
room on one side to a room on the other.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ddm_mujoco.scenario import Scenario
from ddm_mujoco.world import constants as C
from ddm_mujoco.world.build import preset_planning_radius
from ddm_mujoco.world.crowd import CrowdConfig
from ddm_mujoco.world.floorplan import floor_plan
from ddm_mujoco.world.maps import load_map
from ddm_mujoco.world.obstacles import ObstacleSpec

SOLVABLE_CELL = 0.1  # m, cell size of the solvability check
MAX_DRAWS = 50  # draws of one case before the family is declared unsatisfiable
DYNABARN_ARENA = (-5.0, 0.0, 5.0, 10.0)  # x0, y0, x1, y1 of the arena, m
# The indoor generator draws only floor plans whose doorways the robot passes with this much room
# beyond its radius (a 0.9 m doorway keeps 0.2 m on each side of the 0.5 m-wide diffbot); the route
# itself is the scenario's, falling back to the widest way (nav.route.plan_fitted_route).
INDOOR_SOLVABLE_MARGIN = 0.1  # m


@dataclass(frozen=True)
class Family:
    """A seeded scenario generator: where the robot goes, the obstacles' kind, count and speeds."""

    name: str
    map: str | None  # built-in map name (None: an open floor)
    start: tuple[float, float, float]
    destination: tuple[float, float]
    motion: str  # static | random | crossing | headon | patrol
    count: tuple[int, int]  # obstacles, inclusive range
    radius: tuple[float, float]  # m
    speed: tuple[float, float]  # m/s
    time_limit: float  # s
    description: str
    robot: str = "diffbot"  # robot preset
    # The route mode ``mapping``: the route is replanned on the robot's own occupancy grid (a ROS
    # global planner on a rolling costmap) instead of on the prior map alone. For static obstacles
    # the prior map does not show: a route that never learns of them runs into the discs' clusters
    # and leaves every planner at a dead end (open-static seeds 1, 3, 17 without it).
    mapping: bool = False
    visible: bool = False  # crowdnav: the people see the robot


CROWDNAV_CIRCLE = 4.0  # m, circle_radius
CROWDNAV_SQUARE = 10.0  # m, square_width
CROWDNAV_DISCOMFORT = 0.2  # m, discomfort_dist
CROWDNAV_DRAWS = 10_000  # draws of one person's start and goal before the case is drawn again


FAMILIES = {
    f.name: f
    for f in [
        Family(
            "open-static",
            "open40",
            (3.5, 3.5, 0.785),
            (36.5, 36.5),
            "static",
            (4, 20),
            (0.3, 2.5),
            (0.0, 0.0),
            150.0,
            "open 40 m hall, 4-20 static discs (mapping route)",
            mapping=True,
        ),
        Family(
            "open-random",
            "open40",
            (3.5, 3.5, 0.785),
            (36.5, 36.5),
            "random",
            (4, 12),
            (0.3, 1.5),
            (0.5, 1.5),
            150.0,
            "open 40 m hall, 4-12 discs moving at random",
        ),
        Family(
            "crossing",
            "open40",
            (3.5, 3.5, 0.785),
            (36.5, 36.5),
            "crossing",
            (1, 6),
            (0.3, 1.5),
            (0.5, 1.5),
            150.0,
            "open hall, discs timed to cross the robot's line",
        ),
        Family(
            "headon",
            "corridor",
            (3.5, 6.0, 0.0),
            (56.5, 6.0),
            "headon",
            (1, 3),
            (0.3, 1.2),
            (0.5, 1.5),
            150.0,
            "10 m-wide corridor, 1-3 discs coming head-on",
        ),
        Family(
            "patrol",
            "open40",
            (3.5, 3.5, 0.785),
            (36.5, 36.5),
            "patrol",
            (2, 8),
            (0.3, 1.5),
            (0.5, 1.5),
            150.0,
            "open hall, discs patrolling across the robot's line",
        ),
        Family(
            "hall-random",
            "hall",
            (23.5, 38.5, 0.0),
            (27.5, 103.5),
            "random",
            (3, 8),
            (1.0, 2.5),
            (0.5, 1.5),
            400.0,
            "the paper's hall, 3-8 discs moving at random",
        ),
        *[
            Family(
                f"dynabarn-{level}",
                None,
                (0.0, 0.0, np.pi / 2),
                (0.0, 10.0),
                "dynabarn",
                (2, 6),
                (0.5, 0.5),
                (mean, mean),
                60.0,
                f"DynaBARN {level}: Jackal, 2-6 discs (r 0.5 m) on random curves at ~{mean} m/s",
                "jackal",
            )
            for level, mean in (("easy", 0.5), ("medium", 1.0), ("hard", 1.5))
        ],
        *[
            Family(
                f"crowdnav-{layout}{'' if n == 5 else f'-{n}'}{'-visible' if visible else ''}",
                None,
                (0.0, -CROWDNAV_CIRCLE, np.pi / 2),
                (0.0, CROWDNAV_CIRCLE),
                f"crowd-{layout}",
                (n, n),
                (0.3, 0.3),
                (1.0, 1.0),
                25.0,
                f"CrowdNav {layout} crossing: {n} ORCA people at 1 m/s, the robot "
                f"{'visible' if visible else 'invisible'} to them",
                visible=visible,
            )
            for layout, n, visible in (
                ("circle", 5, False),
                ("circle", 5, True),
                ("square", 5, False),
                ("square", 5, True),
                ("circle", 10, False),
                ("circle", 10, True),
                ("circle", 20, False),
                ("circle", 20, True),
            )
        ],
        Family(
            "indoor",
            None,
            (0.0, 0.0, 0.0),
            (0.0, 0.0),
            "indoor",
            (1, 3),
            (0.25, 0.25),
            (0.4, 1.0),
            180.0,
            "office floor plans: rooms, a 1.2-2.5 m corridor, 0.9-1.5 m doorways, up to 3 "
            "people walking",
        ),
    ]
}


def generate(family: str, seed: int, planner: str = "ddm") -> Scenario:
    """The scenario of ``family`` for ``seed`` (the first solvable draw)."""
    return generate_case(family, seed, planner)[0]


def generate_case(family: str, seed: int, planner: str = "ddm") -> tuple[Scenario, int]:
    """The case and how many draws were rejected as unsolvable before it."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; valid: {', '.join(FAMILIES)}")
    f = FAMILIES[family]
    margin = INDOOR_SOLVABLE_MARGIN if f.motion == "indoor" else None
    for k in range(MAX_DRAWS):
        key = [zlib.crc32(family.encode()), seed] + ([k] if k else [])
        sc = _draw(f, seed, planner, np.random.default_rng(key))
        if solvable(
            sc, preset_planning_radius(f.robot) + (sc.route_margin if margin is None else margin)
        ):
            return sc, k
    raise RuntimeError(f"family {family!r}, seed {seed}: no solvable case in {MAX_DRAWS} draws")


def solvable(sc: Scenario, clearance: float, cell: float = SOLVABLE_CELL) -> bool:
    """Whether start and destination are joined by free space at least ``clearance`` from every
    wall and static obstacle (8-connected cells of ``cell`` m)."""
    static = [o for o in sc.obstacles if not o.moving]
    if sc.map is None and not static:
        return True
    if sc.map is not None:
        x0, y0, x1, y1 = sc.map.bounds
    else:
        pts = np.array([sc.start[:2], sc.destination, *[o.position for o in static]])
        (x0, y0), (x1, y1) = pts.min(axis=0) - 5.0, pts.max(axis=0) + 5.0
    xs = np.arange(x0 + cell / 2, x1, cell)
    ys = np.arange(y0 + cell / 2, y1, cell)
    X, Y = np.meshgrid(xs, ys)
    P = np.column_stack([X.ravel(), Y.ravel()])
    d = sc.map.clearance(P) if sc.map is not None else np.full(len(P), np.inf)
    for o in static:
        d = np.minimum(d, np.hypot(P[:, 0] - o.position[0], P[:, 1] - o.position[1]) - o.radius)
    free = (d >= clearance).reshape(X.shape)
    label, _ = ndimage.label(free, structure=np.ones((3, 3)))

    def cell_of(p):
        row = min(max(int((p[1] - y0) / cell), 0), len(ys) - 1)
        return row, min(max(int((p[0] - x0) / cell), 0), len(xs) - 1)

    a, b = label[cell_of(sc.start)], label[cell_of(sc.destination)]
    return bool(a) and a == b


def _dynabarn(f: Family, rng: np.random.Generator, n: int) -> list[ObstacleSpec]:
    """Cylinders on random cubic curves from one border of the arena to the opposite one, there and
    back, at piecewise-constant speeds around the level's mean."""
    x0, y0, x1, y1 = DYNABARN_ARENA
    mean = f.speed[0]
    start = np.array(f.start[:2])
    out = []
    for i in range(n):
        r = f.radius[0]
        across = rng.random() < 0.75  # left <-> right (else bottom <-> top)
        lo, hi = (y0 + 1.5, y1 - 1.5) if across else (x0 + 1.0, x1 - 1.0)
        a, b = (x0, x1) if across else (y0 - 1.0, y1 + 1.0)
        knots = np.linspace(a, b, 4)
        coef = np.polyfit(knots, rng.uniform(lo, hi, 4), 3)
        u = np.linspace(a, b, 41)
        w = np.clip(np.polyval(coef, u), lo - 1.0, hi + 1.0)
        curve = np.column_stack([u, w] if across else [w, u])
        if rng.random() < 0.5:
            curve = curve[::-1]
        speeds = np.clip(rng.normal(mean, 0.25 * mean, 30), 0.3 * mean, 1.7 * mean)
        for _ in range(100):  # a starting point on the curve away from the robot
            k = int(rng.integers(0, len(curve) - 1))
            if np.hypot(*(curve[k] - start)) > r + 2.5:
                break
        out.append(
            ObstacleSpec(
                name=f"o{i}",
                position=tuple(map(float, curve[k])),
                radius=r,
                height=1.0,
                motion="patrol",
                speed=float(speeds[0]),
                waypoints=tuple(map(tuple, curve[k + 1 :].tolist())),
                speed_profile=tuple(float(v) for v in speeds),
                speed_interval=float(rng.uniform(1.0, 3.0)),
            )
        )
    return out


def _crowdnav(f: Family, rng: np.random.Generator) -> tuple[ObstacleSpec, ...]:
    """CrowdNav's people for ``f`` (``crowd-circle`` or ``crowd-square``): starts and goals drawn
    as CrowdNav draws them, rejected within the two radii + the discomfort distance of another
    person's (or the robot's) start or goal."""
    r, v = f.radius[0], f.speed[0]
    robot_r = preset_planning_radius(f.robot)
    starts, goals, radii = [np.array(f.start[:2])], [np.array(f.destination)], [robot_r]
    out = []
    for i in range(f.count[0]):
        for _ in range(CROWDNAV_DRAWS):
            if f.motion == "crowd-circle":
                a = rng.random() * 2 * np.pi
                noise = (rng.random(2) - 0.5) * v
                p = CROWDNAV_CIRCLE * np.array([np.cos(a), np.sin(a)]) + noise
                g = -p
            else:
                sign = -1.0 if rng.random() > 0.5 else 1.0
                p = np.array(
                    [
                        rng.random() * CROWDNAV_SQUARE * 0.5 * sign,
                        (rng.random() - 0.5) * CROWDNAV_SQUARE,
                    ]
                )
                g = np.array(
                    [
                        rng.random() * CROWDNAV_SQUARE * 0.5 * -sign,
                        (rng.random() - 0.5) * CROWDNAV_SQUARE,
                    ]
                )
            need = np.array(radii) + r + CROWDNAV_DISCOMFORT
            if (np.hypot(*(np.array(starts) - p).T) >= need).all() and (
                np.hypot(*(np.array(goals) - g).T) >= need
            ).all():
                break
        else:
            raise RuntimeError(f"family {f.name}: no room for person {i} in {CROWDNAV_DRAWS} draws")
        starts.append(p)
        goals.append(g)
        radii.append(r)
        out.append(
            ObstacleSpec(
                name=f"p{i}",
                position=(float(p[0]), float(p[1])),
                radius=r,
                height=1.7,
                motion="orca",
                goal=(float(g[0]), float(g[1])),
                v_pref=v,
            )
        )
    return tuple(out)


def _case(f: Family, seed: int, planner: str, **kw) -> Scenario:
    """Case ``seed`` of family ``f``: what every family's cases share, then ``kw``."""
    common = dict(
        name=f"{f.name}#{seed}",
        map=None,
        start=f.start,
        destination=f.destination,
        description=f.description,
        time_limit=f.time_limit,
        seed=seed,
        planner=planner,
        source=f"family {f.name}",
    )
    return Scenario(**{**common, **kw})


def _draw(f: Family, seed: int, planner: str, rng: np.random.Generator) -> Scenario:
    if f.motion == "dynabarn":
        n = int(rng.integers(f.count[0], f.count[1] + 1))
        return _case(
            f,
            seed,
            planner,
            robot="jackal",
            lidar_beams=720,
            lidar_fov=270.0,
            goal_tolerance=1.0,
            stuck_time=20.0,
            obstacles=tuple(_dynabarn(f, rng, n)),
        )
    if f.motion.startswith("crowd-"):
        return _case(
            f,
            seed,
            planner,
            goal_tolerance=0.3,
            obstacles=_crowdnav(f, rng),
            crowd=CrowdConfig(visible=f.visible),
        )
    if f.motion == "indoor":
        fp = floor_plan(rng, name=f"{f.name}#{seed}")
        return _case(
            f,
            seed,
            planner,
            map=fp.map,
            start=fp.start,
            destination=fp.destination,
            obstacles=fp.obstacles,
        )
    mp = load_map(C.map_path(f.map))
    n = int(rng.integers(f.count[0], f.count[1] + 1))
    s = np.array(f.start[:2])
    g = np.array(f.destination)
    line = g - s
    L = float(np.hypot(*line))
    u = line / L
    perp = np.array([-u[1], u[0]])
    obstacles = []
    for i in range(n):
        r = float(rng.uniform(*f.radius))
        v = float(rng.uniform(*f.speed))
        kw: dict = {"name": f"o{i}", "radius": r, "speed": v}
        for _ in range(200):
            if f.motion in ("static", "random"):
                x0, y0, x1, y1 = mp.bounds
                p = rng.uniform([x0 + r + 1, y0 + r + 1], [x1 - r - 1, y1 - r - 1])
                kw.update(motion=f.motion)
            elif f.motion == "crossing":
                along = rng.uniform(0.25, 0.85) * L
                side = rng.choice([-1.0, 1.0])
                off = max(v * along, r + 3.0)  # arrives at the line when the robot does (at 1 m/s)
                p = s + u * along + perp * side * off
                h = float(np.arctan2(*(-side * perp)[::-1]))
                kw.update(motion="linear", heading=h)
            elif f.motion == "headon":
                p = g - u * rng.uniform(2.0, 8.0) + perp * rng.uniform(-2.5, 2.5)
                kw.update(motion="linear", heading=float(np.arctan2(-u[1], -u[0])))
            else:  # patrol across the line
                along = rng.uniform(0.2, 0.9) * L
                half = rng.uniform(4.0, 9.0)
                p = s + u * along + perp * half
                kw.update(motion="patrol", waypoints=(tuple(s + u * along - perp * half),))
            clear = float(mp.clearance(p)[0]) >= r + 0.2
            far = min(np.hypot(*(p - s)), np.hypot(*(p - g))) > r + 2.0
            wp_ok = all(
                float(mp.clearance(np.array(w))[0]) >= r + 0.2 for w in kw.get("waypoints", ())
            )
            if clear and far and wp_ok:
                break
        else:
            continue
        if f.motion == "static":
            kw["speed"] = 0.0
        obstacles.append(ObstacleSpec(position=(float(p[0]), float(p[1])), **kw))
    return _case(f, seed, planner, map=mp, obstacles=tuple(obstacles), mapping=f.mapping)
