"""The local grid fitted to what the robot sees: the ladder of lattices, the choice among them, the
path check, and the route that falls back to the widest way."""

import numpy as np
import pytest
from helpers import door_map

from ddm_mujoco.nav.gridscale import drive_share, ladder, path_clear
from ddm_mujoco.nav.localgrid import RouteTrack
from ddm_mujoco.nav.planners import Observation, make_planner
from ddm_mujoco.nav.route import RouteError, plan_fitted_route, plan_route
from ddm_mujoco.world.lidar import raw_to_scan

ANG = np.deg2rad(np.arange(-180.0, 180.0, 0.5))
RADIUS = 0.25  # m, the diffbot's planning radius


def _wall_scan(pose, gap: float, wall_x: float = 3.0, gap_y: float = 0.5, max_range: float = 10.0):
    """Exact ranges against a wall along x = ``wall_x`` with an opening of ``gap`` m centred on y =
    ``gap_y`` (no wall at all with ``gap`` = inf)."""
    x, y, _ = pose
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(np.cos(ANG) > 1e-9, (wall_x - x) / np.cos(ANG), np.inf)
    yh = y + r * np.sin(ANG)
    raw = np.where((r <= max_range) & (np.abs(yh - gap_y) >= gap / 2), r, -1.0)
    return raw_to_scan(raw, ANG, max_range, 0.0, pose)


def _obs(scan, pose, dest=(14.5, 0.5)):
    route = RouteTrack.of(np.array([pose[:2], dest]))
    return Observation(scan, pose, route, 0.0, dest, 0.0)


def test_the_ladder_halves_down_to_the_footprint_and_never_looks_beyond_the_lidar():
    lv = ladder(
        resolution=1.0,
        perception=10.0,
        neighbour_radius=2.0,
        margin=0.6,
        min_margin=0.25,
        moving_margin=1.5,
        refine=2,
        finest=0.15,
        min_perception=3.0,
        max_range=5.0,
    )
    assert [round(v.resolution, 6) for v in lv] == [1.0, 0.5, 0.25, 0.15]
    assert [v.perception for v in lv] == [5.0, 5.0, 3.0, 3.0]  # 10 cells, at least 3 m, within 5 m
    for v in lv:  # the Path Finder radius and the margins scale with the cell
        s = v.resolution
        assert v.neighbour_radius == pytest.approx(2 * s) and v.margin == pytest.approx(0.6 * s)
        assert v.min_margin == pytest.approx(0.25 * s) and v.moving_margin == pytest.approx(1.5 * s)
    # passage points between the coarsest and the finest
    assert [v.refine for v in lv] == [0, 2, 2, 0]


def test_in_open_space_the_grid_is_the_coarse_lattice_and_no_denser_than_the_fixed_one():
    pose = (0.5, 0.5, 0.0)
    scan = _wall_scan(pose, np.inf)
    adaptive = make_planner("ddm", {}, RADIUS, 1.0)
    fixed = make_planner("ddm", {"adapt": False, "refine": 0}, RADIUS, 1.0)
    g, g0 = adaptive.local_grid(_obs(scan, pose)), fixed.local_grid(_obs(scan, pose))
    assert adaptive.level.resolution == 1.0 and adaptive.level.perception == 10.0
    assert len(g.points) <= len(g0.points)
    assert np.array_equal(g.points, g0.points)  # the same grid: nothing finer was needed


def test_a_robot_off_its_route_in_open_space_coarsens_back_to_the_coarse_lattice():
    """Open floor, the robot 5 m beside its route's start (route progress 0 wherever it goes back
    to the route): coming back gains as much as going along, so the fine lattice it was on gives
    way to a coarser one each cycle, down to the coarsest."""
    pose = (0.5, -4.5, 0.0)
    scan = _wall_scan(pose, np.inf)
    route = RouteTrack.of(np.array([[0.5, 0.5], [14.5, 0.5]]))
    obs = Observation(scan, pose, route, 0.0, (14.5, 0.5), 0.0)
    planner = make_planner("ddm", {}, RADIUS, 1.0)
    levels = planner.levels(scan.max_range)
    planner.level = levels[-1]
    seen = []
    for _ in range(len(levels)):
        planner.local_grid(obs)
        seen.append(planner.level.resolution)
    assert seen[-1] == 1.0 and seen == sorted(seen)  # one level coarser each cycle


@pytest.mark.parametrize("gap", [0.9, 1.2])
def test_a_gap_the_coarse_lattice_closes_keeps_connected_points_on_a_finer_one(gap):
    """A wall along the lattice column x = 3.5 with a 0.9 / 1.2 m gap centred on the lattice row
    y = 0.5: the 1 m lattice alone (its margin and its fallback margin, no passage points) has no
    point in the gap and its goal stays on the near side; the fitted grid has points in the gap
    where the robot fits, joined to the robot, its goal beyond the wall, and a path through it."""
    pose = (1.5, 0.5, 0.0)
    scan = _wall_scan(pose, gap, wall_x=3.5)
    fixed = make_planner("ddm", {"adapt": False, "refine": 0}, RADIUS, 1.0)  # the 1 m lattice only
    g0 = fixed.local_grid(_obs(scan, pose))
    assert g0.points[g0.goal][0] < 3.5
    pl = make_planner("ddm", {}, RADIUS, 1.0)
    g = pl.local_grid(_obs(scan, pose))
    assert g.points[g.goal][0] > 3.5 and pl.level.resolution < 1.0
    at_wall = g.points[np.abs(g.points[:, 0] - 3.5) <= pl.level.resolution / 2 + 1e-9]
    # in the gap, none elsewhere
    assert len(at_wall) and np.all(np.abs(at_wall[:, 1] - 0.5) < gap / 2)
    # connected: every point within a lattice step (1.5 cells) of another, the gap's included
    d = np.hypot(*(g.points[:, None, :] - g.points[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min(axis=1).max() <= 1.5 * pl.level.resolution + 1e-9
    plan = pl.plan(_obs(scan, pose))  # and the planner's path goes through the gap
    assert plan.path[-1][0] > 3.5
    crossing = plan.path[np.argmin(np.abs(plan.path[:, 0] - 3.5))]
    assert abs(crossing[1] - 0.5) < gap / 2 - RADIUS + 1e-9, plan.path


def test_the_path_check_sees_a_post_between_two_free_lattice_points():
    path = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    post = np.array([[1.0, 0.05]])  # 1 m from both ends of the first step, 5 cm from its middle
    assert not path_clear(path, post, 0.3, 2.0)
    assert path_clear(path, post + np.array([0.0, 0.5]), 0.3, 2.0)  # 0.55 m off the step
    assert path_clear(path, np.array([[3.0, 0.05]]), 0.3, 1.0)  # beyond the checked length
    assert not path_clear(path, np.array([[3.0, 0.05]]), 0.3, 3.0)


def test_the_route_falls_back_to_the_widest_margin_that_joins_start_and_destination():
    # 1.0 m: the robot's centre keeps at most 0.45 m (cell centres) from the jambs
    door = door_map(10)
    with pytest.raises(RouteError):
        plan_route(door, (2.0, 3.0), (8.0, 3.0), RADIUS + 0.25)
    pts, used = plan_fitted_route(door, (2.0, 3.0), (8.0, 3.0), RADIUS, 0.25)
    assert used == pytest.approx(0.45 - RADIUS, abs=1e-5)
    assert door.clearance(pts).min() >= RADIUS + used - 1e-9 and pts[-1].tolist() == [8.0, 3.0]
    _, used_wide = plan_fitted_route(door_map(20), (2.0, 3.0), (8.0, 3.0), RADIUS, 0.25)
    assert used_wide == 0.25  # a margin that fits is kept


def test_a_gap_narrower_than_the_footprint_is_still_refused_with_the_reason():
    narrow = door_map(4)  # 0.4 m: less than the 0.5 m-wide robot
    with pytest.raises(RouteError) as e:
        plan_fitted_route(narrow, (2.0, 3.0), (8.0, 3.0), RADIUS, 0.25)
    msg = str(e.value)
    assert "about 0.40 m wide" in msg and "bare footprint" in msg
    with pytest.raises(RouteError, match="at all"):
        plan_fitted_route(door_map(0), (2.0, 3.0), (8.0, 3.0), RADIUS, 0.25)


def test_a_finer_level_drives_at_v_where_nothing_near_needs_its_caution():
    """The finer level's speed share is a caution for what it may not show in time: a standing hit
    near the robot's circle, a mover whose prediction does not hold over the speed horizon. With
    neither (a person at 1 m/s: 3 m in 3 s, within the reach) the share is 1; 0.5 m from a post it
    is half of V, never below the level's own; a disc at 1.5 m/s (4.5 m in 3 s, beyond a 3 m
    reach) keeps the level's share; so does ``full_at`` 0."""
    assert drive_share(0.4, 5.0, [1.0], 3.0, 3.0, 1.0) == 1.0
    assert drive_share(0.4, 0.5, [], 3.0, 3.0, 1.0) == pytest.approx(0.5)
    assert drive_share(0.7, 0.5, [], 3.0, 3.0, 1.0) == pytest.approx(0.7)
    assert drive_share(0.4, 5.0, [1.0, 1.5], 3.0, 3.0, 1.0) == pytest.approx(0.4)
    assert drive_share(0.4, 5.0, [1.5], 3.0, 0.0, 1.0) == 1.0  # no reach: every prediction holds
    assert drive_share(0.4, 5.0, [], 3.0, 3.0, 0.0) == pytest.approx(0.4)


@pytest.mark.parametrize("x", [1.5, 2.6])
def test_through_a_gap_on_a_finer_level_the_plan_drives_faster_with_share_clearance(x):
    """The 0.9 m gap of the wall at x = 3.5 takes the robot to a finer level, which drives at its
    speed share of V with ``share_clearance = 0``; with ``share_clearance = 1`` (``ddm``'s) the
    plan's speed is V where the wall is more than 1 m from the robot's circle (x = 1.5: the gap's
    edges 2.05 m from its centre) and the share the clearance gives nearer it (x = 2.6: the edges
    at 1.01 m, 0.76 of V), never below the level's."""
    pose = (x, 0.5, 0.0)
    scan = _wall_scan(pose, 0.9, wall_x=3.5)
    plain = make_planner("ddm", {"share_clearance": 0.0}, RADIUS, 1.0)
    p0 = plain.plan(_obs(scan, pose))
    share = plain.level.speed_share
    assert plain.level.resolution < 1.0 and share < 1.0
    assert p0.speed == pytest.approx(share)
    fast = make_planner("ddm", {}, RADIUS, 1.0)
    assert fast.config.share_clearance == 1.0
    p1 = fast.plan(_obs(scan, pose))
    assert fast.level == plain.level
    clearance = np.hypot(3.5 - x, 0.45) - RADIUS  # to the gap's edges (the beams end on them)
    assert p1.speed == pytest.approx(max(share, min(1.0, clearance)), abs=0.01)
