"""Occupancy-grid maps: the text file format, merging occupied cells into boxes, free-space queries.

File format (``models/maps/*.txt``)::

    # comments start with '#'
    resolution: 1.0      # metres per cell
    origin: 0.0 0.0      # world (x, y) of the lower-left corner of the grid, m
    wall_height: 1.5     # m (optional, default 1.5)
    ---
    ##########           # rows, top (largest y) first; '#' occupied, '.' free
    #........#
    ##########

All rows must have the same width and use only ``#`` and ``.``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class MapError(ValueError):
    """A map file is malformed; the message names the file, the line and the problem."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned wall box: centre (m) and half extents (m)."""

    cx: float
    cy: float
    hx: float
    hy: float


@dataclass(frozen=True)
class OccupancyMap:
    """An occupancy-grid map: cells, resolution, origin and wall height, with exact clearance."""

    occupied: np.ndarray  # (ny, nx) bool, row 0 is the bottom row (smallest y)
    resolution: float  # m per cell
    origin: tuple[float, float]  # world (x, y) of the grid's lower-left corner, m
    wall_height: float = 1.5  # m
    name: str = "map"
    boxes: tuple[Box, ...] = field(default=(), compare=False)

    def __post_init__(self):
        if self.occupied.ndim != 2 or self.occupied.size == 0:
            raise MapError(f"map {self.name}: occupancy grid must be a non-empty 2-D array")
        if not self.resolution > 0:
            raise MapError(f"map {self.name}: resolution must be > 0, got {self.resolution}")
        if not self.wall_height > 0:
            raise MapError(f"map {self.name}: wall_height must be > 0, got {self.wall_height}")
        if not self.boxes:
            object.__setattr__(self, "boxes", tuple(merge_boxes(self)))

    @property
    def size(self) -> tuple[float, float]:
        """Width and height of the map, m."""
        ny, nx = self.occupied.shape
        return nx * self.resolution, ny * self.resolution

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax), m."""
        w, h = self.size
        return self.origin[0], self.origin[1], self.origin[0] + w, self.origin[1] + h

    def box_array(self) -> np.ndarray:
        """(B, 4) array of (cx, cy, hx, hy)."""
        return np.array([[b.cx, b.cy, b.hx, b.hy] for b in self.boxes], dtype=float).reshape(-1, 4)

    def outline_points(self, spacing: float) -> np.ndarray:
        """(M, 2) points along every wall box's outline, at most ``spacing`` m apart (corners
        included): the walls as points, for line-of-sight tests against them."""
        out = []
        for b in self.boxes:
            x0, x1, y0, y1 = b.cx - b.hx, b.cx + b.hx, b.cy - b.hy, b.cy + b.hy
            nx = max(1, int(np.ceil((x1 - x0) / spacing)))
            ny = max(1, int(np.ceil((y1 - y0) / spacing)))
            xs, ys = np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1)
            out += [
                np.column_stack([xs, np.full_like(xs, y0)]),
                np.column_stack([xs, np.full_like(xs, y1)]),
                np.column_stack([np.full_like(ys, x0), ys]),
                np.column_stack([np.full_like(ys, x1), ys]),
            ]
        return np.unique(np.vstack(out), axis=0) if out else np.zeros((0, 2))

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Exact distance (m) from points to the nearest wall box surface (0 inside a box),
        also counting the map's outer edge as a wall."""
        return clearance_to_boxes(np.atleast_2d(xy), self.box_array(), self.bounds)


def clearance_to_boxes(xy: np.ndarray, boxes: np.ndarray, bounds=None) -> np.ndarray:
    """Distance from each point of ``xy`` (N, 2) to the nearest of ``boxes`` (B, 4: cx, cy, hx, hy)
    and, when ``bounds`` (xmin, ymin, xmax, ymax) is given, to the edge of that rectangle."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    out = np.full(xy.shape[0], np.inf)
    if boxes.size:
        dx = np.abs(xy[:, None, 0] - boxes[None, :, 0]) - boxes[None, :, 2]
        dy = np.abs(xy[:, None, 1] - boxes[None, :, 1]) - boxes[None, :, 3]
        d = np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))
        out = d.min(axis=1)
    if bounds is not None:
        xmin, ymin, xmax, ymax = bounds
        x, y = xy[:, 0], xy[:, 1]
        edge = np.minimum(np.minimum(x - xmin, xmax - x), np.minimum(y - ymin, ymax - y))
        out = np.minimum(out, np.maximum(edge, 0.0))
    return out


def clearance_to_walls(xy: np.ndarray, boxes: np.ndarray, bounds, discs: np.ndarray) -> np.ndarray:
    """:func:`clearance_to_boxes` with static discs ``discs`` (S, 3: x, y, r) too (surface to point,
    0 inside one)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    d = clearance_to_boxes(xy, boxes, bounds)
    if len(discs):
        dd = (
            np.hypot(xy[:, None, 0] - discs[None, :, 0], xy[:, None, 1] - discs[None, :, 1])
            - discs[None, :, 2]
        )
        d = np.minimum(d, np.maximum(dd.min(axis=1), 0.0))
    return d


def merge_boxes(m: OccupancyMap) -> list[Box]:
    """Merge occupied cells into few boxes: horizontal runs per row, stacked while identical."""
    occ = m.occupied
    ny = occ.shape[0]
    res = m.resolution
    ox, oy = m.origin
    open_rects: dict[tuple[int, int], int] = {}  # (x0, x1) -> first row
    done: list[tuple[int, int, int, int]] = []  # x0, x1, y0, y1 (cells, half-open)
    for y in range(ny + 1):
        runs = set()
        if y < ny:
            row = np.concatenate([[False], occ[y], [False]])
            edges = np.flatnonzero(np.diff(row.astype(np.int8)))
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for key in list(open_rects):
            if key not in runs:
                done.append((key[0], key[1], open_rects.pop(key), y))
        for key in runs:
            open_rects.setdefault(key, y)
    boxes = []
    for x0, x1, y0, y1 in sorted(done, key=lambda r: (r[2], r[0])):
        boxes.append(
            Box(
                cx=ox + 0.5 * (x0 + x1) * res,
                cy=oy + 0.5 * (y0 + y1) * res,
                hx=0.5 * (x1 - x0) * res,
                hy=0.5 * (y1 - y0) * res,
            )
        )
    return boxes


def parse_map(text: str, source: str = "<string>") -> OccupancyMap:
    """Parse the text format above; errors name ``source`` and the line."""
    header: dict[str, str] = {}
    rows: list[str] = []
    in_grid = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not in_grid:
            line = line.split("#", 1)[0].strip() if not line.startswith("#") else ""
            if not line:
                continue
            if line == "---":
                in_grid = True
                continue
            if ":" not in line:
                raise MapError(f"{source}:{lineno}: expected 'key: value' or '---', got {raw!r}")
            key, value = (s.strip() for s in line.split(":", 1))
            if key not in ("resolution", "origin", "wall_height"):
                raise MapError(
                    f"{source}:{lineno}: unknown key {key!r} (valid: resolution, origin, "
                    "wall_height)"
                )
            header[key] = value
            continue
        if not line:
            continue
        bad = set(line) - {"#", "."}
        if bad:
            raise MapError(f"{source}:{lineno}: unexpected characters {sorted(bad)} in grid row")
        if rows and len(line) != len(rows[0]):
            raise MapError(
                f"{source}:{lineno}: grid row has {len(line)} cells, the first row has "
                f"{len(rows[0])}"
            )
        rows.append(line)
    if not in_grid or not rows:
        raise MapError(f"{source}: no grid (a line '---' followed by rows of '#' and '.')")
    if "resolution" not in header:
        raise MapError(f"{source}: missing key 'resolution'")

    def numbers(key: str, default: str) -> list[float]:
        try:
            vals = [float(v) for v in header.get(key, default).split()]
        except ValueError:
            vals = [float("nan")]
        if not vals or not all(np.isfinite(vals)):
            raise MapError(f"{source}: {key} must be finite numbers, got {header.get(key)!r}")
        return vals

    res_vals, origin_vals, height_vals = (
        numbers("resolution", ""),
        numbers("origin", "0 0"),
        numbers("wall_height", "1.5"),
    )
    for key, vals in (("resolution", res_vals), ("wall_height", height_vals)):
        if len(vals) != 1:
            raise MapError(f"{source}: {key} must be one number, got {header.get(key)!r}")
    resolution, wall_height = res_vals[0], height_vals[0]
    if len(origin_vals) != 2:
        raise MapError(f"{source}: 'origin' needs two numbers (x y), got {header.get('origin')!r}")
    occ = np.array([[c == "#" for c in r] for r in reversed(rows)], dtype=bool)
    try:
        return OccupancyMap(
            occupied=occ,
            resolution=resolution,
            origin=(origin_vals[0], origin_vals[1]),
            wall_height=wall_height,
            name=Path(source).stem,
        )
    except MapError as e:
        raise MapError(f"{source}: {e}") from None


def load_map(path: str | Path) -> OccupancyMap:
    """The map in file ``path``; a MapError naming the file and line for a bad one."""
    p = Path(path)
    if not p.is_file():
        raise MapError(f"map file not found: {p}")
    return parse_map(p.read_text(), source=str(p))


def format_map(
    occupied: np.ndarray, resolution: float, origin=(0.0, 0.0), wall_height=1.5, comment: str = ""
) -> str:
    """The text form of an occupancy grid (row 0 = bottom)."""
    lines = [f"# {c}" for c in comment.splitlines()]
    lines += [
        f"resolution: {resolution}",
        f"origin: {origin[0]} {origin[1]}",
        f"wall_height: {wall_height}",
        "---",
    ]
    lines += ["".join("#" if v else "." for v in row) for row in occupied[::-1]]
    return "\n".join(lines) + "\n"
