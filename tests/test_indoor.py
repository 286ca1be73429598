"""Indoor spaces: doorways the lattice misses, the density-normalised kernel, the prior map's
walls in the goal choice, and the generated floor plans."""

import numpy as np
import pytest

from ddm_mujoco.bench.families import generate_case
from ddm_mujoco.core.diffusion import diffusion_map
from ddm_mujoco.nav.localgrid import RouteTrack, build_grid, passage_points, scan_points
from ddm_mujoco.scenario import Scenario
from ddm_mujoco.simulation import run_episode
from ddm_mujoco.world.build import WorldSpec, build_world
from ddm_mujoco.world.floorplan import FloorPlanConfig, floor_plan
from ddm_mujoco.world.lidar import raw_to_scan
from ddm_mujoco.world.maps import OccupancyMap
from ddm_mujoco.world.physics import Physics

ANG = np.deg2rad(np.arange(-180.0, 180.0, 0.5))


def _door_scan(pose, lo, hi, wall_x=5.0):
    """Exact ranges against a thin wall along x = ``wall_x`` with an opening for y in [lo, hi]."""
    x, y, yaw = pose
    a = yaw + ANG
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(np.cos(a) > 1e-9, (wall_x - x) / np.cos(a), np.inf)
    yh = y + r * np.sin(a)
    raw = np.where((r <= 10.0) & ((yh < lo) | (yh > hi)), r, -1.0)
    return raw_to_scan(raw, ANG, 10.0, 0.0, pose)


@pytest.mark.parametrize("width", [0.9, 0.95])
def test_a_doorway_the_lattice_misses_keeps_connected_points_with_refine(width):
    """A doorway centred between two rows of the 0.5 m lattice: no lattice point keeps 0.35 m
    (radius 0.25 + min margin 0.1) from both jambs, so the grid stops at the wall; the passage
    points of the 4x finer lattice run through it, connected, every one 0.35 m clear."""
    pose = (3.0, 3.0, 0.0)
    lo, hi = 3.0 - width / 2, 3.0 + width / 2
    scan = _door_scan(pose, lo, hi)
    route = RouteTrack.of(np.array([[3.0, 3.0], [9.0, 3.0]]))
    kw = dict(resolution=0.5, perception=5.0, inflation=0.35)
    plain = build_grid(scan, pose, route, 0.0, (9.0, 3.0), **kw)
    assert plain.points[:, 0].max() < 5.0
    fine = build_grid(scan, pose, route, 0.0, (9.0, 3.0), refine=2, **kw)
    assert fine.points[:, 0].max() > 7.0 and fine.points[fine.goal][0] > 7.0
    hits = scan_points(scan)
    d = np.hypot(fine.points[1:, None, 0] - hits[:, 0], fine.points[1:, None, 1] - hits[:, 1]).min(
        axis=1
    )
    assert d.min() > 0.35
    door = fine.points[np.abs(fine.points[:, 0] - 5.0) < 0.1]
    assert len(door) and np.all((door[:, 1] > lo + 0.35) & (door[:, 1] < hi - 0.35))


def test_passage_points_lie_on_the_middle_of_a_gap_and_nowhere_along_a_plain_wall():
    wall = np.column_stack([np.linspace(-5, 5, 401), np.zeros(401)])
    assert len(passage_points(wall, (0.0, 1.0), 4.0, 0.5, 0.125, 0.35)) == 0
    # Two discs of radius 0.5 with a 1.0 m gap between them, centred on x = 0.
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    discs = np.vstack(
        [np.column_stack([c + 0.5 * np.cos(t), 0.5 * np.sin(t)]) for c in (-1.0, 1.0)]
    )
    pts = passage_points(discs, (0.0, 2.0), 4.0, 0.5, 0.125, 0.35)
    # (Ridges inside the discs' outlines are left to the grid's line-of-sight test.)
    out = np.hypot(np.abs(pts[:, 0]) - 1.0, pts[:, 1]) > 0.5
    gap = pts[out & (np.abs(pts[:, 1]) < 0.5)]
    assert len(gap) >= 4 and np.all(np.abs(gap[:, 0]) <= 0.0625 + 1e-9)  # the middle column


def _lattice(h, x0, x1, y0, y1):
    X, Y = np.meshgrid(np.arange(x0 + h / 2, x1, h), np.arange(y0 + h / 2, y1, h))
    return np.column_stack([X.ravel(), Y.ravel()])


def test_alpha_one_distances_do_not_depend_on_how_densely_the_grid_samples_space():
    """A 12 x 6 m lattice at 0.5 m, and the same with the left half refined to 0.25 m: the
    diffusion distances from a point of the right half to every common point, each profile
    scaled by its largest, agree within 0.03 with alpha = 1; the paper's kernel (alpha = 0) is
    bent by the denser half (0.29)."""
    U = _lattice(0.5, 0, 12, 0, 6)
    extra = _lattice(0.25, 0, 6, 0, 6)
    extra = extra[
        np.hypot(*(extra[:, None, :] - U[None, :, :]).transpose(2, 0, 1)).min(axis=1) > 1e-9
    ]
    R = np.vstack([U, extra])
    k = int(np.argmin(np.hypot(U[:, 0] - 11.75, U[:, 1] - 3.25)))
    dev = {}
    for alpha in (0.0, 1.0):
        Hu = diffusion_map(U, sigma=0.25, t=40, r=len(U), method="dense", alpha=alpha).H
        Hr = diffusion_map(R, sigma=0.25, t=40, r=len(R), method="dense", alpha=alpha).H
        du = np.linalg.norm(Hu - Hu[k], axis=1)
        dr = np.linalg.norm(Hr[: len(U)] - Hr[k], axis=1)
        dev[alpha] = float(np.abs(du / du.max() - dr / dr.max()).max())
    assert dev[1.0] < 0.03 and dev[0.0] > 0.2, dev


@pytest.mark.parametrize("n_side", [14, 22])  # ~200 points (dense factor) and ~700 (sparse)
def test_fast_method_with_alpha_matches_dense(n_side):
    rng = np.random.default_rng(3)
    pts = _lattice(1.0, 0, n_side, 0, n_side)
    pts = pts[np.hypot(*(pts - n_side / 2).T) <= n_side / 2]
    pts = np.vstack([pts, rng.uniform(2, 6, (40, 2))])  # a denser patch
    n = len(pts)
    a = diffusion_map(pts, sigma=1.0, t=n // 2, r=n // 10, alpha=1.0).H
    b = diffusion_map(pts, sigma=1.0, t=n // 2, r=n // 10, alpha=1.0, method="dense").H
    da = np.linalg.norm(a[:, None] - a[None], axis=2)
    db = np.linalg.norm(b[:, None] - b[None], axis=2)
    assert np.abs(da - db).max() <= 1e-9 * db.max()
    with pytest.raises(ValueError, match="alpha"):
        diffusion_map(pts, sigma=1.0, alpha=1.5)


def _office_map():
    """20 x 12 m at 0.1 m: a corridor (y 4-6) with a side room above it (x < 16.8, door at
    x 14.5-15.5) and the destination room beside it (x > 17, door at x 17.2-18.2)."""
    res = 0.1
    occ = np.zeros((120, 200), dtype=bool)

    def fill(x0, x1, y0, y1, v=True):
        occ[round(y0 / res) : round(y1 / res), round(x0 / res) : round(x1 / res)] = v

    fill(0, 20, 0, 0.2), fill(0, 20, 11.8, 12), fill(0, 0.2, 0, 12), fill(19.8, 20, 0, 12)
    fill(0, 20, 3.8, 4.0), fill(0, 20, 6.0, 6.2), fill(16.8, 17.0, 6.2, 11.8)
    fill(14.5, 15.5, 6.0, 6.2, False), fill(17.2, 18.2, 6.0, 6.2, False)
    return OccupancyMap(occ, res, (0.0, 0.0), name="office-test")


def test_the_local_goal_is_never_chosen_across_a_wall_of_the_prior_map():
    """In the corridor below the side room's door: a grid point in the side room is "further
    along" the route (whose last leg runs up inside the next room) than any corridor point, but
    its way to the route crosses the wall between the rooms. With the map's walls the goal stays
    in the corridor."""
    m = _office_map()
    pose = (15.0, 5.0, 0.0)
    model, info = build_world(WorldSpec(map=m, start=pose), 0)
    scan = Physics(model, info, np.random.default_rng(0)).scan()
    route = RouteTrack.of(np.array([[2.0, 5.0], [17.7, 5.0], [17.7, 9.0]]))
    kw = dict(resolution=0.5, perception=5.0, inflation=0.35, refine=2)  # refine: through the door
    blind = build_grid(scan, pose, route, 13.0, (17.7, 9.0), **kw)
    gx, gy = blind.points[blind.goal]
    assert gy > 6.2 and gx < 16.8  # without the walls: in the side room
    walls = m.outline_points(0.1)
    seen = build_grid(scan, pose, route, 13.0, (17.7, 9.0), walls=walls, **kw)
    gx, gy = seen.points[seen.goal]
    assert gy < 6.2 or gx > 17.0  # in the corridor or the destination room's doorway
    assert gx > 17.0 and abs(gx - 17.7) < 0.6  # at the route's corner, on its way in


@pytest.mark.parametrize("cells", [18, 20])  # 0.9 and 1.0 m
def test_a_narrow_doorway_is_passed_by_the_05_m_robot(cells):
    """The diffbot (0.5 m wide) crosses from one room into the next through a 0.9 / 1.0 m doorway
    in a 0.2 m wall, without touching it, with no planner settings at all: the grid fits itself to
    the doorway and the route falls back to the widest way (the default route.margin closes it)."""
    res = 0.05
    occ = np.zeros((120, 200), dtype=bool)
    occ[:4, :] = occ[-4:, :] = occ[:, :4] = occ[:, -4:] = True
    occ[:, 98:102] = True  # the wall x = 4.9-5.1
    occ[60 - cells // 2 : 60 + cells // 2, 98:102] = False  # the doorway, centred on y = 3
    m = OccupancyMap(occ, res, (0.0, 0.0), name="door")
    sc = Scenario(
        name="door", map=m, start=(2.0, 1.5, 0.0), destination=(8.0, 4.5), time_limit=60.0
    )
    ep = run_episode(sc)
    assert ep.metrics["outcome"] == "success" and ep.metrics["collisions"] == 0
    # the widest way: half the door less 0.25 m
    assert ep.metrics["route_margin_used"] < sc.route_margin
    assert ep.metrics["route_margin_used"] == pytest.approx(
        cells * res / 2 - 0.25 - res / 2, abs=1e-3
    )
    tr = ep.trajectory
    k = int(np.argmin(np.abs(tr[:, 1] - 5.0)))
    half = cells * res / 2
    assert 3.0 - half + 0.25 < tr[k, 2] < 3.0 + half - 0.25  # through the doorway, all of the robot


def test_floor_plans_are_solvable_reproducible_and_within_their_ranges():
    c = FloorPlanConfig()
    for seed in range(5):
        sc, _ = generate_case("indoor", seed)
        again, _ = generate_case("indoor", seed)
        assert (
            np.array_equal(sc.map.occupied, again.map.occupied) and sc.obstacles == again.obstacles
        )
        fp = floor_plan(np.random.default_rng(seed), c)
        assert all(c.door[0] - 1e-9 <= d <= c.door[1] + 1e-9 for d in fp.doors)
        _, _, y0, y1 = fp.corridor
        assert c.corridor[0] - 1e-9 <= y1 - y0 <= c.corridor[1] + 1e-9
        for o in fp.obstacles:  # people walk the corridor, furniture stands in the rooms
            if o.moving:
                assert y0 + o.radius < o.position[1] < y1 - o.radius
            else:
                assert m_clear(fp.map, o.position) >= o.radius + 0.5
    with pytest.raises(ValueError, match=r"floorplan\.door"):
        FloorPlanConfig(door=(0.9, 4.0))


def m_clear(m, p):
    return float(m.clearance(np.asarray(p, dtype=float))[0])
