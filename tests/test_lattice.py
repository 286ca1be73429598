"""The compiled lattice loops against the plain numpy / scipy computations they replace: the
same numbers bit for bit (grids, and hence episodes, must not change)."""

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from ddm_mujoco.nav.lattice import LINK, Lattice
from ddm_mujoco.nav.localgrid import RouteTrack, seen_free
from ddm_mujoco.world.lidar import Scan


def _scan(rng, beams: int, fov: float, origin) -> Scan:
    angles = -fov / 2 + fov * np.arange(beams) / (beams if fov >= 2 * np.pi else beams - 1)
    ranges = rng.uniform(0.3, 8.0, beams)
    valid = rng.random(beams) > 0.05
    ranges[~valid] = np.nan
    return Scan(angles, ranges, valid & (ranges < 8.0), valid, 8.0, 0.0, origin)


def _seen_free_numpy(scan: Scan, xy: np.ndarray):
    """The vectorised computation the kernel stands for."""
    ox, oy, oyaw = scan.origin
    dx, dy = xy[:, 0] - ox, xy[:, 1] - oy
    dist = np.hypot(dx, dy)
    ang = scan.angles
    step = ang[1] - ang[0]
    lo = np.floor(np.mod(np.arctan2(dy, dx) - oyaw - ang[0], 2 * np.pi) / step).astype(int)
    n, hi = len(ang), lo + 1
    if scan.full_ring:
        lo, hi = lo % n, hi % n
        inside = np.ones(len(xy), dtype=bool)
    else:
        inside = (lo >= 0) & (hi < n)
        lo, hi = np.clip(lo, 0, n - 1), np.clip(hi, 0, n - 1)
    r = np.where(scan.valid, scan.ranges, -np.inf)
    return dist, np.where(inside, np.minimum(r[lo], r[hi]), -np.inf)


@pytest.mark.parametrize("fov", [2 * np.pi, np.deg2rad(270.0)])
def test_seen_free_is_the_vectorised_computation_bit_for_bit(fov):
    rng = np.random.default_rng(3)
    scan = _scan(rng, 360, fov, (1.3, -0.7, 0.4))
    xy = rng.uniform(-9.0, 9.0, (4000, 2))
    xy[:10] = [1.3, -0.7]  # at the lidar itself
    dist, free = seen_free(scan, xy)
    want_dist, want_free = _seen_free_numpy(scan, xy)
    assert np.array_equal(dist, want_dist) and np.array_equal(free, want_free)
    _, near_free = seen_free(scan, xy, reach=5.0)
    assert np.array_equal(near_free[dist <= 5.0], want_free[dist <= 5.0])
    assert np.all(near_free[dist > 5.0] == -np.inf)


@pytest.mark.parametrize("res, radius", [(1.0, 0.85), (0.5, 0.6), (0.15, 0.35), (0.25, 1.0)])
def test_near_marks_the_cells_a_kd_tree_finds_within_the_radius(res, radius):
    rng = np.random.default_rng(7)
    lat = Lattice.around(2.2, -3.1, res, 4.0)
    pts = rng.uniform(-3.0, 7.5, (300, 2)) - np.array([0.0, 5.0])  # some outside its square
    P = lat.centres()
    d, _ = cKDTree(pts).query(P, k=1)
    assert np.array_equal(lat.near(pts, radius), d <= radius)
    # a point exactly one radius from a cell centre marks it (inclusive)
    c = P[len(P) // 2]
    o = np.array([[c[0] + radius, c[1]]])
    exact = o[0, 0] - c[0]  # the distance as floats give it
    assert lat.near(o, exact)[len(P) // 2] and not lat.near(o, 0.999 * exact)[len(P) // 2]
    assert not lat.near(np.zeros((0, 2)), radius).any()


def test_the_connected_cells_are_the_components_the_robot_links_to():
    rng = np.random.default_rng(11)
    res = 0.5
    x, y = 0.3, 0.1
    lat = Lattice.around(x, y, res, 5.0)
    P = lat.centres()
    for share in (0.35, 0.55, 0.75):
        keep = rng.random(len(P)) < share
        got = lat.connected(keep, x, y)
        image = keep.reshape(lat.rows, lat.cols)
        label, _ = ndimage.label(image, structure=np.ones((3, 3), dtype=bool))
        own = label.ravel()
        linked = keep & (np.hypot(P[:, 0] - x, P[:, 1] - y) <= LINK * res)
        want = keep & np.isin(own, own[linked])
        assert np.array_equal(got, np.vstack([[x, y], P[want]]))
        # every kept point is a lattice neighbour of another one or linked to the robot
        if len(got) > 2:
            nn, _ = cKDTree(got).query(got, k=2)
            assert nn[:, 1].max() <= LINK * res


def test_route_projection_is_the_nearest_segment_by_hypot_ties_to_the_first():
    rng = np.random.default_rng(5)
    route = RouteTrack.of(np.cumsum(rng.uniform(-1.0, 1.5, (60, 2)), axis=0))
    xy = np.vstack([rng.uniform(-10, 40, (3000, 2)), route.points])  # the vertices: ties
    d, s = route.project(xy)
    a, ab = route.points[:-1], np.diff(route.points, axis=0)
    L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    x, y = xy[:, :1], xy[:, 1:]
    u = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / L2, 0.0, 1.0)
    h = np.hypot(x - (a[:, 0] + u * ab[:, 0]), y - (a[:, 1] + u * ab[:, 1]))
    k = np.argmin(h, axis=1)
    rows = np.arange(len(xy))
    assert np.array_equal(d, h[rows, k])
    assert np.array_equal(s, route.s[:-1][k] + u[rows, k] * np.sqrt(L2[k]))
    assert np.all(d[-len(route.points) :] == 0.0)
    with pytest.raises(ValueError, match="one point"):
        RouteTrack.of(np.array([[0.0, 0.0]])).project(xy)


def test_path_lengths_are_the_shortest_paths_of_the_links_graph():
    from scipy.sparse.csgraph import dijkstra

    rng = np.random.default_rng(13)
    for res, (x, y) in ((1.0, (0.37, -0.21)), (0.25, (2.05, 1.1))):
        lat = Lattice.around(x, y, res, 6.0 * res)
        P = lat.centres()
        keep = rng.random(len(P)) < 0.6
        got, length = lat.path_lengths(keep, x, y)
        pts = np.vstack([[x, y], P[keep]])
        tree = cKDTree(pts)
        A = tree.sparse_distance_matrix(tree, LINK * res, output_type="coo_matrix").tocsr()
        want = dijkstra(A, directed=False, indices=0)
        reached = np.isfinite(want)
        assert np.array_equal(got, pts[reached]) and np.array_equal(length, want[reached])
        assert np.array_equal(got, lat.connected(keep, x, y))
        # a path is at least the straight line to its end
        assert np.all(length >= np.hypot(*(got - [x, y]).T) - 1e-12)


def test_sight_lines_are_clear_exactly_where_a_kd_tree_finds_no_obstacle_within_tol():
    from ddm_mujoco.nav.localgrid import SIGHT_CELL, SIGHT_TOL, _buckets, _lines_clear

    rng = np.random.default_rng(17)
    obstacles = rng.uniform(-5.0, 5.0, (400, 2))
    a = rng.uniform(-6.0, 6.0, (300, 2))
    b = a + rng.normal(0.0, 1.5, (300, 2))
    b[:5] = a[:5]  # lines of no length: the point itself
    length = np.hypot(*(b - a).T)
    got = _lines_clear(a, b, length, 0.5 * SIGHT_TOL, SIGHT_TOL, *_buckets(obstacles, SIGHT_CELL))
    tree = cKDTree(obstacles)
    for k in range(len(a)):
        m = int(np.ceil(length[k] / (0.5 * SIGHT_TOL))) + 2
        u = np.arange(m) * (1.0 / (m - 1))
        u[-1] = 1.0
        ax, ay, bx, by = a[k, 0], a[k, 1], b[k, 0], b[k, 1]
        seg = np.column_stack([ax + u * (bx - ax), ay + u * (by - ay)])
        d, _ = tree.query(seg, k=1)
        assert got[k] == (d.min() > SIGHT_TOL)
    assert got.any() and not got.all()
