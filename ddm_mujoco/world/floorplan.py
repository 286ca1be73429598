"""Generated office floor plans: rooms on both sides of a corridor, joined by doorways.

A plan is drawn on a fine occupancy grid (``RESOLUTION`` m cells) inside outer walls:

* one straight corridor across the floor (``corridor`` m wide), from outer wall to outer wall
  (a dead end at each end);
* rooms above and below it, side by side (``room`` m wide), each with one doorway onto the
  corridor (``door`` m wide, anywhere along its corridor wall) and, now and then, a second one into
  its neighbour; rooms with one doorway are dead ends;
* furniture: static discs in the rooms, clear of their doorways and walls.

The robot starts in a room below the corridor and goes to a room above it, on the far side of
the floor, so the way passes at least two doorways and a stretch of corridor. People walk back
and forth along corridors at least ``person_clearance`` wide, end to end, keeping to one side
(patrols). Everything comes from the caller's
``numpy.random.Generator``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddm_mujoco.world.maps import OccupancyMap
from ddm_mujoco.world.obstacles import ObstacleSpec

RESOLUTION = 0.05  # m per cell: doorways of 0.9-1.5 m are drawn to 5 cm
WALL = 0.2  # m, wall thickness
DOOR_INSET = 0.3  # m, a doorway's edge stays this far from the room's side walls
FURNITURE_DOOR_GAP = 1.2  # m at least between furniture and a doorway's centre
# Corridor lengths a person walks, end to end (a patrol turns back at its first point after its
# last waypoint: enough legs that this happens after the episode, not mid-corridor)
PERSON_LEGS = 12


@dataclass(frozen=True)
class FloorPlanConfig:
    """The ranges an office floor plan is drawn from (size, corridor, rooms, doors, people)."""

    width: tuple[float, float] = (18.0, 26.0)  # m, floor width (x) drawn from this range
    depth: tuple[float, float] = (5.0, 7.0)  # m, room depth (y) on each side of the corridor
    corridor: tuple[float, float] = (1.2, 2.5)  # m, corridor width
    room: tuple[float, float] = (3.5, 6.0)  # m, room width along the corridor
    door: tuple[float, float] = (0.9, 1.5)  # m, doorway width
    second_door: float = 0.4  # chance a room also opens into its right-hand neighbour
    furniture: tuple[int, int] = (0, 2)  # static discs per room
    furniture_radius: tuple[float, float] = (0.25, 0.5)  # m
    people: tuple[int, int] = (1, 3)  # people walking the corridor
    person_radius: float = 0.25  # m
    person_speed: tuple[float, float] = (0.4, 1.0)  # m/s
    person_clearance: float = 1.6  # m: people walk only corridors at least this wide ...
    person_wall_gap: float = 0.1  # m: ... keeping to one side, this far from its wall

    def __post_init__(self):
        for k in ("width", "depth", "corridor", "room", "door", "furniture_radius", "person_speed"):
            lo, hi = getattr(self, k)
            if not 0 < lo <= hi:
                raise ValueError(f"floorplan.{k} must be a range 0 < low <= high, got {(lo, hi)!r}")
        for k in ("furniture", "people"):
            lo, hi = getattr(self, k)
            if not 0 <= lo <= hi:
                raise ValueError(
                    f"floorplan.{k} must be a count range 0 <= low <= high, got {(lo, hi)!r}"
                )
        if not 0 <= self.second_door <= 1:
            raise ValueError(f"floorplan.second_door must be in [0, 1], got {self.second_door!r}")
        if self.door[1] > self.room[0] - 2 * DOOR_INSET - WALL:
            raise ValueError("floorplan.door: the widest doorway must fit the narrowest room")
        for k in ("person_radius", "person_clearance", "person_wall_gap"):
            if not getattr(self, k) > 0:
                raise ValueError(f"floorplan.{k} must be > 0, got {getattr(self, k)!r}")


@dataclass(frozen=True)
class Room:
    """One room of a floor plan: its inner extent and its door."""

    x0: float  # m, inner extent
    x1: float
    y0: float
    y1: float
    doors: int  # doorways it has of its own (1 and no neighbour's: a dead end)
    door: float  # m, width of its doorway onto the corridor

    @property
    def centre(self) -> tuple[float, float]:
        """(x, y) m, the room's centre."""
        return round(0.5 * (self.x0 + self.x1), 3), round(0.5 * (self.y0 + self.y1), 3)


@dataclass(frozen=True)
class FloorPlan:
    """A drawn office floor: the map, its rooms, furniture and the people's walks."""

    map: OccupancyMap
    rooms_below: tuple[Room, ...]
    rooms_above: tuple[Room, ...]
    corridor: tuple[float, float, float, float]  # x0, x1, y0, y1 of the corridor's free space, m
    doors: tuple[float, ...]  # the doorways' widths, m
    start: tuple[float, float, float]  # x, y (m), yaw (rad)
    destination: tuple[float, float]
    start_room: Room
    destination_room: Room
    obstacles: tuple[ObstacleSpec, ...]  # furniture (static) and people (patrols)


def _cells(v: float) -> int:
    return round(v / RESOLUTION)


def _snap(v: float) -> float:
    return round(float(np.round(v / RESOLUTION) * RESOLUTION), 6)


def _rooms(rng, width: float, c: FloorPlanConfig) -> list[tuple[float, float]]:
    """Rooms' inner x extents, side by side between the outer walls, WALL apart."""
    spans, x, end = [], WALL, width - WALL
    while end - x > c.room[1]:
        w = _snap(rng.uniform(*c.room))
        if end - (x + w + WALL) < c.room[0]:  # what would be left is too narrow: halve the rest
            w = _snap((end - x - WALL) / 2)
        spans.append((x, x + w))
        x += w + WALL
    spans.append((x, end))
    return spans


def floor_plan(
    rng: np.random.Generator, c: FloorPlanConfig | None = None, name: str = "floorplan"
) -> FloorPlan:
    """One floor plan drawn from ``rng`` (see the module's description)."""
    c = c or FloorPlanConfig()
    width = _snap(rng.uniform(*c.width))
    d_below, d_above = _snap(rng.uniform(*c.depth)), _snap(rng.uniform(*c.depth))
    cw = _snap(rng.uniform(*c.corridor))
    # y: wall | rooms below | wall | corridor | wall | rooms above | wall
    yb0, yb1 = WALL, WALL + d_below
    yc0, yc1 = yb1 + WALL, yb1 + WALL + cw
    ya0, ya1 = yc1 + WALL, yc1 + WALL + d_above
    depth = ya1 + WALL
    occ = np.zeros((_cells(depth), _cells(width)), dtype=bool)

    def fill(x0, x1, y0, y1, value=True):
        occ[_cells(y0) : _cells(y1), _cells(x0) : _cells(x1)] = value

    fill(0, width, 0, WALL)
    fill(0, width, depth - WALL, depth)
    fill(0, WALL, 0, depth)
    fill(width - WALL, width, 0, depth)
    fill(0, width, yb1, yc0)  # the corridor's walls
    fill(0, width, yc1, ya0)
    cx0, cx1 = WALL, width - WALL  # the corridor runs wall to wall: a dead end at each end
    doors: list[float] = []
    door_at: list[tuple[float, float]] = []  # doorway centres, m
    furniture: list[ObstacleSpec] = []
    out: dict[str, list[Room]] = {}
    for side, (y0, y1), wall_y in (
        ("below", (yb0, yb1), (yb1, yc0)),
        ("above", (ya0, ya1), (yc1, ya0)),
    ):
        spans = _rooms(rng, width, c)
        rooms = []
        for k, (x0, x1) in enumerate(spans):
            if k < len(spans) - 1:
                fill(x1, x1 + WALL, y0, y1)  # the wall to the next room
            # The doorway onto the corridor, anywhere along the room's corridor wall.
            dw = _snap(rng.uniform(*c.door))
            a = _snap(rng.uniform(x0 + DOOR_INSET, x1 - DOOR_INSET - dw))
            fill(a, a + dw, *wall_y, value=False)
            doors.append(dw)
            door_at.append((a + dw / 2, 0.5 * (wall_y[0] + wall_y[1])))
            n_doors = 1
            if k < len(spans) - 1 and rng.random() < c.second_door:  # into the next room
                dw2 = _snap(rng.uniform(*c.door))
                b = _snap(rng.uniform(y0 + DOOR_INSET, y1 - DOOR_INSET - dw2))
                fill(x1, x1 + WALL, b, b + dw2, value=False)
                doors.append(dw2)
                door_at.append((x1 + WALL / 2, b + dw2 / 2))
                n_doors += 1
            rooms.append(Room(x0, x1, y0, y1, n_doors, dw))
        out[side] = rooms
    # Start and destination: rooms on opposite sides, far apart along the corridor.
    below, above = out["below"], out["above"]
    a = below[int(rng.integers(len(below)))]
    far = [r for r in above if abs(r.centre[0] - a.centre[0]) >= width / 3] or above
    b = far[int(rng.integers(len(far)))]
    start = (*a.centre, float(rng.uniform(-np.pi, np.pi)))
    dest = b.centre
    for side in ("below", "above"):
        for k, r in enumerate(out[side]):
            for j in range(int(rng.integers(c.furniture[0], c.furniture[1] + 1))):
                rad = float(rng.uniform(*c.furniture_radius))
                for _ in range(50):
                    lo, hi = (
                        [r.x0 + rad + 0.6, r.y0 + rad + 0.6],
                        [r.x1 - rad - 0.6, r.y1 - rad - 0.6],
                    )
                    p = rng.uniform(lo, hi)
                    near = np.array([start[:2], dest, *door_at])
                    gap = np.hypot(near[:, 0] - p[0], near[:, 1] - p[1]) - rad
                    if gap[:2].min() > 1.0 and gap[2:].min() > FURNITURE_DOOR_GAP:
                        furniture.append(
                            ObstacleSpec(
                                f"{side}{k}f{j}",
                                (float(p[0]), float(p[1])),
                                radius=rad,
                                motion="static",
                                speed=0.0,
                            )
                        )
                        break
    ycm = 0.5 * (yc0 + yc1)
    n_people = int(rng.integers(c.people[0], c.people[1] + 1))
    if cw < c.person_clearance:  # one person would fill the corridor: nobody walks it
        n_people = 0
    people = []
    ends = (cx0 + c.person_radius + 0.3, cx1 - c.person_radius - 0.3)  # they turn at the dead ends
    for j in range(n_people):
        lane = ycm + rng.choice([-1.0, 1.0]) * (cw / 2 - c.person_radius - c.person_wall_gap)
        x = float(rng.uniform(*ends))
        first = int(rng.integers(2))  # the end it walks to first
        way = tuple((float(ends[(first + k) % 2]), float(lane)) for k in range(PERSON_LEGS))
        people.append(
            ObstacleSpec(
                f"person{j}",
                (x, float(lane)),
                radius=c.person_radius,
                motion="patrol",
                speed=float(rng.uniform(*c.person_speed)),
                waypoints=way,
            )
        )
    m = OccupancyMap(occ, RESOLUTION, (0.0, 0.0), name=name)
    return FloorPlan(
        m,
        tuple(out["below"]),
        tuple(out["above"]),
        (cx0, cx1, yc0, yc1),
        tuple(doors),
        start,
        dest,
        a,
        b,
        tuple(furniture) + tuple(people),
    )
