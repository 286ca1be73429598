"""The Path Finder's walk pulled taut within its grid (nav/taut.py)."""

import itertools

import numpy as np
import pytest
from test_grid_route import disc_scan

from ddm_mujoco.nav.localgrid import RouteTrack
from ddm_mujoco.nav.taut import INSIDE, taut


def lattice(cell, x0, x1, y0, y1):
    xs, ys = np.meshgrid(np.arange(x0, x1 + 1e-9, cell), np.arange(y0, y1 + 1e-9, cell))
    return np.column_stack([xs.ravel(), ys.ravel()])


def length(path):
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


def fine_samples(path, step=0.01):
    out = []
    for a, b in itertools.pairwise(path):
        n = max(int(np.ceil(np.hypot(*(b - a)) / step)), 1)
        out.append(a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a))
    return np.vstack(out)


def is_subsequence(short, long):
    rows = [tuple(p) for p in long]
    at = [rows.index(tuple(p)) for p in short]
    return at == sorted(at) and at[0] == 0 and at[-1] == len(long) - 1


def test_a_staircase_across_an_open_lattice_is_one_straight_segment():
    grid = lattice(0.5, -1.0, 5.0, -1.0, 3.0)
    steps = [(0.0, 0.0), (0.5, 0.0), (0.5, 0.5), (1.0, 0.5), (1.5, 0.5), (1.5, 1.0), (2.0, 1.0)]
    path = np.array([*steps, (2.5, 1.0), (3.0, 1.5), (3.5, 1.5), (4.0, 2.0)])
    out = taut(path, grid, 0.5, np.zeros((0, 2)), 0.3)
    assert np.array_equal(out, path[[0, -1]])
    assert length(out) == pytest.approx(np.hypot(4.0, 2.0))
    assert length(out) < length(path)


def test_a_walk_round_a_hole_keeps_its_side_and_never_leaves_the_grid():
    cell, hole = 0.5, 1.2
    full = lattice(cell, -3.0, 3.0, -3.0, 3.0)
    grid = full[np.hypot(*full.T) >= hole]
    # round the top: out to the corner region and back, as a wide diffusion walk goes
    walk = [(-2.5, 0.0), (-2.5, 1.0), (-2.0, 2.0), (-1.0, 2.5), (0.0, 2.5)]
    walk += [(1.0, 2.5), (2.0, 2.0), (2.5, 1.0), (2.5, 0.0)]
    path = np.array(walk)
    out = taut(path, grid, cell, np.zeros((0, 2)), 0.3)
    assert is_subsequence(out, path) and len(out) < len(path)
    s = fine_samples(out)
    # inside the grid everywhere (within INSIDE cells of a grid point), so out of the hole
    gap = np.min(np.hypot(s[:, None, 0] - grid[None, :, 0], s[:, None, 1] - grid[None, :, 1]), 1)
    assert gap.max() <= INSIDE * cell + 1e-9
    assert np.hypot(*s.T).min() >= hole - INSIDE * cell
    assert s[:, 1].min() >= 0.0  # the same side of the hole as the walk
    # shorter than the walk, and no shorter than the way round the hole can be
    assert np.hypot(5.0, 0.0) < length(out) < length(path)


def test_a_hit_closer_than_the_clearance_keeps_the_bend():
    grid = lattice(0.5, -1.0, 3.0, -1.0, 3.0)
    path = np.array([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (2.0, 2.0)])
    hit = np.array([[1.2, 0.8]])  # 0.28 m from the diagonal (0, 0) - (2, 2)
    assert np.array_equal(taut(path, grid, 0.5, hit, 0.2), path[[0, -1]])
    out = taut(path, grid, 0.5, hit, 0.5)
    assert len(out) > 2
    a, b = out[:-1], out[1:]
    ab = b - a
    u = np.clip(np.sum((hit - a) * ab, axis=1) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    assert np.hypot(*(hit - a - u[:, None] * ab).T).min() >= 0.5


def test_bad_cell_or_clearance_is_refused():
    path = np.array([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)])
    with pytest.raises(ValueError, match="cell"):
        taut(path, path, 0.0, np.zeros((0, 2)), 0.3)
    with pytest.raises(ValueError, match="clearance"):
        taut(path, path, 0.5, np.zeros((0, 2)), -1.0)


def test_ddm_with_taut_drives_the_walk_pulled_straight():
    """In the open, toward a route off the lattice's axes: the Path Finder's walk on the 1 m
    lattice bends from row to row (``taut`` off); ``ddm``'s plan (``taut`` on) is its first and
    last point joined straight, and the heading points along it."""
    from ddm_mujoco.nav.planners import Observation, make_planner

    route = RouteTrack.of(np.array([[0.0, 0.0], [20.0, 7.0]]))
    obs = Observation(
        disc_scan((0.0, 0.0, 0.0), (50.0, 50.0), 1.0), (0.0, 0.0, 0.0), route, 0.0, (20.0, 7.0), 0.0
    )
    walk = make_planner("ddm", {"taut": False}, 0.3, 1.0).plan(obs)
    pulled = make_planner("ddm", {}, 0.3, 1.0).plan(obs)  # ``ddm`` pulls its walk taut
    assert len(walk.path) > 2 and len(pulled.path) == 2
    assert np.array_equal(pulled.path[0], walk.path[0]) and np.array_equal(
        pulled.path[-1], walk.path[-1]
    )
    d = pulled.path[1] - pulled.path[0]
    assert pulled.heading == pytest.approx(np.arctan2(d[1], d[0]))
    assert length(pulled.path) < length(walk.path)
