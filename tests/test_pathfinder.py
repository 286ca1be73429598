"""Path Finder (Table I): reaches goals around obstacles, fails clearly when it cannot."""

import itertools

import numpy as np
import pytest
from helpers import disc_with_obstacle, index_of, lattice, u_shape

from ddm_mujoco.core.diffusion import diffusion_coordinates
from ddm_mujoco.core.pathfinder import TIE_REL, PathNotFoundError, find_path, greedy_path


def _steps_ok(pts, path, radius):
    seg = np.hypot(*np.diff(pts[path], axis=0).T)
    return np.all(seg <= radius + 1e-9) and len(set(path)) == len(path)


def _is_table_one(pts, H, path, goal, radius):
    """Each step of ``path`` goes to the unvisited neighbour (within ``radius``) nearest the goal
    in diffusion distance (Table I's argmin; of the neighbours within the tie tolerance of the
    nearest, the lowest index); how many steps went uphill."""
    d = np.sum((H - H[goal]) ** 2, axis=1)
    tie = TIE_REL * d.max()
    seen, uphill = set(), 0
    for a, b in itertools.pairwise(path):
        seen.add(a)
        nb = [
            j for j in np.flatnonzero(np.hypot(*(pts - pts[a]).T) <= radius + 1e-9) if j not in seen
        ]
        nb = np.array(nb)
        assert b == nb[d[nb] <= d[nb].min() + tie].min()
        uphill += int(d[b] > d[a] + tie)
    return uphill


def _shortest(pts, s, g, radius):
    """The grid's shortest path length from ``s`` to ``g`` with steps of at most ``radius``."""
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    tree = cKDTree(pts)
    A = tree.sparse_distance_matrix(tree, radius, output_type="coo_matrix").tocsr()
    return float(dijkstra(A, indices=s)[g])


def test_path_goes_around_a_disc_obstacle():
    pts = disc_with_obstacle(radius=10.0, obstacle=((3.0, 0.0), 2.5))
    s, g = index_of(pts, (0, 0)), index_of(pts, (7, 0))
    H = diffusion_coordinates(pts, sigma=1.0)
    for backtrack in (False, True):
        res = find_path(pts, H, s, g, 2.0, backtrack=backtrack)
        path = res.path
        assert res.success and path[0] == s and path[-1] == g and res.uphill_steps == 0
        assert _steps_ok(pts, path, 2.0)
        assert _is_table_one(pts, H, path, g, 2.0) == 0  # downhill all the way
        length = float(np.hypot(*np.diff(pts[path], axis=0).T).sum())
        assert length <= 1.5 * _shortest(pts, s, g, 2.0)  # round the disc, not a wander


def test_path_leaves_and_enters_a_u():
    pts = u_shape()
    s = index_of(pts, (18, 9.5))  # outside, behind the closed side of the U
    g = index_of(pts, (8, 9.5))  # inside the U
    H = diffusion_coordinates(pts, sigma=1.0)
    path = greedy_path(pts, H, s, g, radius=2.0)
    assert path[-1] == g and _steps_ok(pts, path, 2.0)
    assert _is_table_one(pts, H, path, g, 2.0) == find_path(pts, H, s, g, 2.0).uphill_steps
    length = float(np.hypot(*np.diff(pts[path], axis=0).T).sum())
    assert length <= 2.0 * _shortest(pts, s, g, 2.0)  # 1.7x: out of the U round its open side
    xy = pts[path]
    # It must go round the U through its open (left) side, never through the wall.
    assert xy[:, 0].min() < 5.0


def test_disconnected_start_and_goal_fail_clearly_without_hanging():
    pts = np.vstack([lattice(0, 5, 0, 5), lattice(12, 17, 0, 5)])
    s, g = index_of(pts, (0, 0)), index_of(pts, (17, 5))
    H = diffusion_coordinates(pts, sigma=1.0)
    res = find_path(pts, H, s, g, radius=2.0)
    assert not res.success and "dead end" in res.reason
    assert len(res.path) <= 36 and res.path[0] == s
    with pytest.raises(PathNotFoundError) as err:
        greedy_path(pts, H, s, g, radius=2.0)
    assert err.value.path == res.path


def test_start_equals_goal():
    pts = lattice(0, 3, 0, 3)
    H = diffusion_coordinates(pts, sigma=1.0)
    assert greedy_path(pts, H, 5, 5) == [5]


@pytest.mark.parametrize("start,goal", [(-1, 0), (0, 99), (2.0, 1)])
def test_index_out_of_range(start, goal):
    pts = lattice(0, 3, 0, 3)
    H = diffusion_coordinates(pts, sigma=1.0)
    with pytest.raises(ValueError, match="index"):
        greedy_path(pts, H, start, goal)


def test_h_shape_mismatch():
    pts = lattice(0, 3, 0, 3)
    with pytest.raises(ValueError, match="one row per point"):
        greedy_path(pts, np.zeros((3, 2)), 0, 1)


def _valid_walk(pts, path, radius):
    assert len(set(path)) == len(path)  # never revisits
    steps = np.hypot(*np.diff(pts[path], axis=0).T)
    assert np.all(steps <= radius + 1e-9)


def test_backtracking_walks_the_same_points_where_the_descent_is_strict():
    pts = disc_with_obstacle()
    H = diffusion_coordinates(pts, sigma=1.0, t=len(pts) // 2, r=max(2, len(pts) // 10))
    s, g = index_of(pts, (-5, 0)), index_of(pts, (5, 0))
    plain = find_path(pts, H, s, g, 2.0)
    assert plain.success and plain.uphill_steps == 0
    assert find_path(pts, H, s, g, 2.0, backtrack=True).path == plain.path


def test_backtracking_leaves_a_local_minimum_that_stalls_the_descent():
    # Euclidean distance to the goal as the descent's distance: a wall across the straight line
    # is a local minimum (a cul-de-sac) for the greedy walk.
    pts = lattice(0, 12, 0, 12, 0.5)
    wall = (np.abs(pts[:, 1] - 6) < 0.3) & (pts[:, 0] > 1.2)
    pts = pts[~wall]
    s, g = index_of(pts, (6, 1)), index_of(pts, (6, 11))
    plain = find_path(pts, pts, s, g, 0.75)
    assert plain.uphill_steps > 0  # Table I's walk wanders along the wall, uphill
    res = find_path(pts, pts, s, g, 0.75, backtrack=True)
    assert res.success and res.path[0] == s and res.path[-1] == g
    _valid_walk(pts, res.path, 0.75)
    assert np.any(pts[res.path][:, 0] < 1.2)  # it went round the end of the wall
    length = lambda p: np.hypot(*np.diff(pts[p], axis=0).T).sum()  # noqa: E731
    assert length(res.path) < length(plain.path)


def test_backtracking_reports_a_disconnected_goal_with_the_closest_partial_path():
    pts = np.vstack([lattice(0, 3, 0, 3, 1.0), lattice(10, 12, 0, 2, 1.0)])
    H = pts.copy()
    res = find_path(pts, H, 0, len(pts) - 1, 1.5, backtrack=True)
    assert not res.success and "not connected" in res.reason
    _valid_walk(pts, res.path, 1.5)
    assert np.allclose(pts[res.path[-1]], [3, 2])  # the reachable point closest to the goal


def test_a_tie_in_distance_goes_to_the_lower_index_whatever_the_rounding():
    # The grid is symmetric about y = 0, the goal on that line: the way round the disc above and
    # the way below are equally far (their distances differ only by rounding).
    pts = disc_with_obstacle(radius=10.0, obstacle=((3.0, 0.0), 2.5))
    s, g = index_of(pts, (0, 0)), index_of(pts, (7, 0))
    H = diffusion_coordinates(pts, sigma=1.0)
    rng = np.random.default_rng(0)
    for backtrack in (False, True):
        ref = find_path(pts, H, s, g, 2.0, backtrack=backtrack).path
        x, y = pts[ref[1]]
        assert y != 0 and ref[1] < index_of(pts, (x, -y))  # of the mirror pair, the lower index
        for _ in range(8):
            noisy = H * (1.0 + 1e-13 * rng.standard_normal(H.shape))
            assert find_path(pts, noisy, s, g, 2.0, backtrack=backtrack).path == ref


def _reference_best_first(pts, dist, s, g, radius, tie):
    """Best-first search written plainly (a KD-tree's ball query, a scan of the open points)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(pts)
    parent, seen, frontier, best = {s: s}, {s}, [s], s
    while frontier:
        dmin = min(dist[v] for v in frontier)
        i = min(v for v in frontier if dist[v] <= dmin + tie)
        frontier.remove(i)
        if dist[i] < dist[best] - tie:
            best = i
        if i == g:
            break
        for v in tree.query_ball_point(pts[i], radius):
            if v not in seen:
                seen.add(v)
                parent[v] = i
                frontier.append(v)
    end = g if g in seen else best
    path = [end]
    while path[-1] != s:
        path.append(parent[path[-1]])
    return path[::-1]


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_search_finds_the_plain_searchs_path(seed):
    rng = np.random.default_rng(seed)
    pts = lattice(0, 10, 0, 6, 0.5)
    pts = pts[rng.random(len(pts)) > 0.25]  # holes: dead ends and detours
    H = rng.standard_normal((len(pts), 3))
    s, g = 0, len(pts) - 1
    res = find_path(pts, H, s, g, 0.75, backtrack=True)
    dist = np.sum((H - H[g]) ** 2, axis=1)
    assert res.path == _reference_best_first(pts, dist, s, g, 0.75, TIE_REL * dist.max())
