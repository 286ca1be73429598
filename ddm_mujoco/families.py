"""Parameterised scenario families for benchmarks: every case is generated from (family, seed)
and is reproducible. Parameters span obstacle count (0-20), radius (0.3-2.5 m), speed (0-1.5 m/s),
motion (static, random, linear crossing, head-on, patrol) and map (open hall, corridor, the
paper's hall)."""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from . import constants as C
from .maps import load_map
from .obstacles import ObstacleSpec
from .scenario import Scenario


@dataclass(frozen=True)
class Family:
    name: str
    map: str  # built-in map name
    start: tuple[float, float, float]
    destination: tuple[float, float]
    motion: str  # static | random | crossing | headon | patrol
    count: tuple[int, int]  # obstacles, inclusive range
    radius: tuple[float, float]  # m
    speed: tuple[float, float]  # m/s
    time_limit: float  # s
    description: str


FAMILIES = {f.name: f for f in [
    Family("open-static", "open40", (3.5, 3.5, 0.785), (36.5, 36.5), "static", (4, 20), (0.3, 2.5),
           (0.0, 0.0), 150.0, "open 40 m hall, 4-20 static discs"),
    Family("open-random", "open40", (3.5, 3.5, 0.785), (36.5, 36.5), "random", (4, 12), (0.3, 1.5),
           (0.5, 1.5), 150.0, "open 40 m hall, 4-12 discs moving at random"),
    Family("crossing", "open40", (3.5, 3.5, 0.785), (36.5, 36.5), "crossing", (1, 6), (0.3, 1.5),
           (0.5, 1.5), 150.0, "open hall, discs timed to cross the robot's line"),
    Family("headon", "corridor", (3.5, 6.0, 0.0), (56.5, 6.0), "headon", (1, 3), (0.3, 1.2),
           (0.5, 1.5), 150.0, "10 m-wide corridor, 1-3 discs coming head-on"),
    Family("patrol", "open40", (3.5, 3.5, 0.785), (36.5, 36.5), "patrol", (2, 8), (0.3, 1.5),
           (0.5, 1.5), 150.0, "open hall, discs patrolling across the robot's line"),
    Family("hall-random", "hall", (23.5, 38.5, 0.0), (27.5, 103.5), "random", (3, 8), (1.0, 2.5),
           (0.5, 1.5), 400.0, "the paper's hall, 3-8 discs moving at random"),
]}


def generate(family: str, seed: int, planner: str = "ddm") -> Scenario:
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; valid: {', '.join(FAMILIES)}")
    f = FAMILIES[family]
    rng = np.random.default_rng([zlib.crc32(family.encode()), seed])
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
            wp_ok = all(float(mp.clearance(np.array(w))[0]) >= r + 0.2 for w in kw.get("waypoints", ()))
            if clear and far and wp_ok:
                break
        else:
            continue
        if f.motion == "static":
            kw["speed"] = 0.0
        obstacles.append(ObstacleSpec(position=(float(p[0]), float(p[1])), **kw))
    return Scenario(name=f"{family}#{seed}", map=mp, start=f.start, destination=f.destination,
                    description=f.description, time_limit=f.time_limit, seed=seed,
                    planner=planner, obstacles=tuple(obstacles), source=f"family {family}")

