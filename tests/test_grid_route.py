"""Grid & Goal from a scan, the A* route, and the loop's defined behaviours."""

import itertools

import numpy as np
import pytest
from helpers import door_map

from ddm_mujoco.nav.localgrid import (
    SIGHT_TOL,
    RouteTrack,
    _connected,
    _goal_in_sight_of_route,
    build_grid,
    newly_occupied,
)
from ddm_mujoco.nav.route import RouteError, astar, path_length, plan_route
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode
from ddm_mujoco.world.constants import map_path
from ddm_mujoco.world.lidar import raw_to_scan
from ddm_mujoco.world.maps import load_map, parse_map

ANG = np.deg2rad(np.arange(360.0))


def disc_scan(origin, centre, radius, max_range=10.0, t=0.0):
    """Exact ranges of a ring of beams against one disc obstacle."""
    ox, oy, yaw = origin
    a = yaw + ANG
    d = np.array([np.cos(a), np.sin(a)]).T
    f = np.array([ox - centre[0], oy - centre[1]])
    b = d @ f
    disc = b**2 - (f @ f - radius**2)
    r = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), -1.0)
    r = np.where((r > 0) & (r < max_range), r, -1.0)
    return raw_to_scan(r, ANG, max_range, t, origin)


def test_grid_excludes_the_obstacle_and_its_margin_and_keeps_line_of_sight():
    scan = disc_scan((0.0, 0.0, 0.0), (4.0, 0.0), 1.5)
    route = RouteTrack.of(np.array([[0.0, 0.0], [20.0, 0.0]]))
    g = build_grid(
        scan,
        (0.0, 0.0, 0.0),
        route,
        0.0,
        (20.0, 0.0),
        resolution=1.0,
        perception=10.0,
        inflation=0.5,
    )
    p = g.points
    assert np.allclose(p[0], [0, 0])
    assert np.all(np.hypot(*p[1:].T) <= 10.0)
    assert np.all(np.hypot(p[:, 0] - 4, p[:, 1]) > 1.5 + 0.5 - 1e-9)
    # Nothing in the shadow straight behind the obstacle.
    assert not np.any((p[:, 0] > 6) & (np.abs(p[:, 1]) < 0.5))
    # Lattice aligned to the world: coordinates are k + 0.5.
    assert np.allclose(np.mod(p[1:], 1.0), 0.5)
    # The goal is toward the destination, beside the obstacle rather than in front of it.
    gx, gy = p[g.goal]
    assert gx > 5 and abs(gy) > 1.0


@pytest.mark.parametrize("res", [0.1524, 0.25, 0.5, 1.0])
def test_the_component_labelled_on_the_lattice_is_the_link_graphs(res):
    """Free lattice points (a random half of a disc's) and the robot anywhere among them: the
    points labelled connected on the lattice's index image are exactly, and in the same order,
    those the graph of links shorter than 1.5 cells connects to the robot."""
    rng = np.random.default_rng(7)
    for _ in range(25):
        c = rng.uniform(-20.0, 20.0, 2)
        i = np.arange(np.floor((c[0] - 6 * res) / res), np.ceil((c[0] + 6 * res) / res) + 1)
        j = np.arange(np.floor((c[1] - 6 * res) / res), np.ceil((c[1] + 6 * res) / res) + 1)
        X, Y = np.meshgrid((i + 0.5) * res, (j + 0.5) * res)
        P = np.column_stack([X.ravel(), Y.ravel()])
        P = P[rng.random(len(P)) < 0.55]
        pts = np.vstack([c + rng.uniform(-0.5, 0.5, 2) * res, P])
        fast = _connected(pts, res, on_lattice=True)
        assert np.array_equal(fast, _connected(pts, res))
        assert 1 <= len(fast) <= len(pts)


def _segment_distance(p, a, b):
    """Distance from p to the segment ab, and the segment parameter of the closest point."""
    ab = b - a
    u = min(1.0, max(0.0, float(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-12))))
    return float(np.hypot(*(p - (a + u * ab)))), u


def test_the_route_projection_is_the_nearest_point_of_the_route_window():
    """For random routes, points and windows [s_min, s_max]: the distance is the least distance to
    the segments that reach into the window (point by point, by the plain formula), and the arc
    length returned is that of a route point at that distance."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        route = RouteTrack.of(np.cumsum(rng.normal(0.0, 1.0, (int(rng.integers(2, 30)), 2)), 0))
        xy = rng.normal(0.0, 4.0, (int(rng.integers(1, 20)), 2))
        s_min, s_max = rng.uniform(-1.0, route.length), rng.uniform(0.0, route.length + 1.0)
        d, s = route.project(xy, s_min, s_max)
        window = [
            k for k in range(len(route.s) - 1) if route.s[k + 1] >= s_min and route.s[k] <= s_max
        ] or list(range(len(route.s) - 1))
        for p, dp, sp in zip(xy, d, s, strict=True):
            best = min(_segment_distance(p, route.points[k], route.points[k + 1]) for k in window)
            assert dp == pytest.approx(best[0], abs=1e-12)
            assert np.hypot(*(route.point_at(sp) - p)) == pytest.approx(dp, abs=1e-9)


def test_the_local_goal_is_the_best_scored_point_in_sight_of_its_route_point():
    """Random candidates, scores and wall points: the goal chosen is the first in order of score
    whose straight line to its route point keeps more than SIGHT_TOL from every wall point
    (sampled every 1 cm here), or that lies on the route; the best-scored one when none does."""
    rng = np.random.default_rng(11)
    route = RouteTrack.of(np.array([[0.0, 0.0], [20.0, 0.0]]))
    for _ in range(60):
        pts = rng.uniform([0.0, -4.0], [20.0, 4.0], (int(rng.integers(1, 60)), 2))
        pts[rng.random(len(pts)) < 0.05, 1] = 0.05  # a few on the route
        walls = rng.uniform([0.0, -4.0], [20.0, 4.0], (int(rng.integers(1, 40)), 2))
        d_route, s = route.project(pts)
        score = s - d_route + rng.normal(0.0, 0.5, len(pts))
        want = None
        for k in np.argsort(-score, kind="stable"):
            q = route.point_at(s[k])
            u = np.linspace(0.0, 1.0, 2 + int(np.ceil(d_route[k] / 0.01)))[:, None]
            line = pts[k] + u * (q - pts[k])
            gap = np.hypot(*(line[:, None, :] - walls[None]).transpose(2, 0, 1)).min()
            if d_route[k] <= SIGHT_TOL or gap > SIGHT_TOL + 0.01:
                want = int(k)
                break
            if gap <= SIGHT_TOL - 0.01:
                continue
            want = None  # within a sample spacing of the tolerance: either answer is right
            break
        got = _goal_in_sight_of_route(pts, score, d_route, s, route, walls)
        if want is not None:
            assert got == want


def test_visible_destination_becomes_the_goal():
    scan = disc_scan((0.0, 0.0, 0.0), (50.0, 50.0), 1.0)
    route = RouteTrack.of(np.array([[0.0, 0.0], [5.2, 1.3]]))
    g = build_grid(
        scan,
        (0.0, 0.0, 0.0),
        route,
        0.0,
        (5.2, 1.3),
        resolution=1.0,
        perception=10.0,
        inflation=0.5,
    )
    assert g.goal_is_destination and np.allclose(g.points[g.goal], [5.2, 1.3])


def test_invalid_beams_are_unknown_not_free():
    raw = np.full(360, -1.0)
    raw[80:100] = np.nan  # a dead sector to the left
    scan = raw_to_scan(raw, ANG, 10.0, 0.0, (0.0, 0.0, 0.0))
    route = RouteTrack.of(np.array([[0.0, 0.0], [20.0, 0.0]]))
    g = build_grid(
        scan, (0, 0, 0), route, 0.0, (20, 0), resolution=1.0, perception=10.0, inflation=0.5
    )
    bearing = np.degrees(np.arctan2(g.points[1:, 1], g.points[1:, 0]))
    assert not np.any((bearing > 81) & (bearing < 98))


def test_moving_hits_are_told_apart_from_static_ones():
    before = disc_scan((0.0, 0.0, 0.0), (5.0, 3.0), 1.0)
    now = disc_scan((0.5, 0.0, 0.0), (5.0, 1.5), 1.0)  # the robot and the obstacle both moved
    from ddm_mujoco.nav.localgrid import scan_points

    hits = scan_points(now)
    moving = newly_occupied(hits, before)
    assert moving.mean() > 0.3  # the part of the disc that moved into free space
    static_now = disc_scan((0.5, 0.0, 0.0), (5.0, 3.0), 1.0)  # nothing moved, robot did
    assert not newly_occupied(scan_points(static_now), before).any()


def test_remembered_obstacles_keep_the_grid_away_where_the_scan_does_not_look():
    scan = disc_scan((0.0, 0.0, 0.0), (50.0, 50.0), 1.0)
    route = RouteTrack.of(np.array([[0.0, 0.0], [20.0, 0.0]]))
    kw = dict(resolution=0.25, perception=4.0, inflation=0.5)
    free = build_grid(scan, (0.0, 0.0, 0.0), route, 0.0, (20.0, 0.0), **kw).points
    mem = np.array([[2.0, 1.0]])
    held = build_grid(scan, (0.0, 0.0, 0.0), route, 0.0, (20.0, 0.0), memory=mem, **kw).points
    near = np.hypot(*(free - mem[0]).T) <= 0.5
    assert near.sum() > 5 and len(held) == len(free) - near.sum()
    assert np.all(np.hypot(*(held - mem[0]).T) > 0.5)


def _arc_point(path, s):
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    return np.array([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])])


def test_lookahead_steers_at_the_farthest_point_along_the_path_the_robot_can_reach_straight():
    from ddm_mujoco.nav.planners import Observation, make_planner
    from ddm_mujoco.nav.planners.ddm import CARROT_REACH, CARROT_STEP

    pl = make_planner("ddm", {"lookahead": 2.0, "footprint": 0.3}, 0.3, 1.0)
    reach = max(2.0, CARROT_REACH * pl.level.neighbour_radius)  # 3 m on the 1 m lattice (R = 2)
    path = np.array([[0.0, 0.0], [0.5, 0.5], [1.0, 0.0], [1.5, 0.0], [2.0, 0.0], [3.0, 0.0]])
    route = RouteTrack.of(np.array([[0.0, 0.0], [20.0, 0.0]]))

    def obs(scan):
        return Observation(scan, (0.0, 0.0, 0.0), route, 0.0, (20.0, 0.0), 0.0)

    # Open space: the point of the polyline ``reach`` m along it, between two of its vertices.
    q, s_q = pl._carrot(path, obs(disc_scan((0.0, 0.0, 0.0), (50.0, 50.0), 1.0)))
    assert s_q == pytest.approx(reach)
    assert np.allclose(q, _arc_point(path, reach)) and np.allclose(
        q, [2.0 + reach - 2.414, 0.0], atol=1e-3
    )
    # A disc just below the segment to (1.5, 0): the point taken keeps the robot's radius from
    # every hit, and the next candidate along the path does not.
    o = obs(disc_scan((0.0, 0.0, 0.0), (0.9, -0.45), 0.25))
    q, s_q = pl._carrot(path, o)

    def clearance(target):
        hits = o.blockers
        u = np.clip(hits @ target / (target @ target), 0.0, 1.0)
        return np.min(np.hypot(*(hits - u[:, None] * target).T))

    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    assert np.allclose(q, _arc_point(path, s_q))  # on the path, where it says
    assert clearance(q) > 0.3 and clearance(_arc_point(path, s_q + CARROT_STEP)) <= 0.3
    assert arc[1] <= s_q < arc[3]  # on the detour, short of (1.5, 0)
    # On a finer lattice: the farthest path vertex within the look-ahead (index 3 at 1.91 m)
    # in open space, the second point where the disc is in the way.
    pl.level = pl.levels(10.0)[1]
    q, s_q = pl._carrot(path, obs(disc_scan((0.0, 0.0, 0.0), (50.0, 50.0), 1.0)))
    assert np.array_equal(q, path[3]) and s_q == pytest.approx(arc[3])
    assert np.array_equal(pl._carrot(path, o)[0], path[1])
    # The paper's rule (lookahead 0): always the second point.
    paper = make_planner("ddm-paper", {}, 0.3, 1.0)
    assert np.array_equal(
        paper._carrot(path, obs(disc_scan((0.0, 0.0, 0.0), (50.0, 50.0), 1.0)))[0], path[1]
    )


def test_between_two_lattice_columns_the_steering_point_stays_near_straight_ahead():
    """The robot at x = 0 between the 1 m lattice's columns x = -0.5 and 0.5: a path up either
    column leaves it 0.32 rad off straight ahead at the column's first point; the steering point
    along the path, 0.17 rad (the heading no longer swings by 0.6 rad when the path changes
    column from one cycle to the next), unless the straight segment to it crosses a person's
    predicted way."""
    from dataclasses import replace

    from ddm_mujoco.nav.planners import Observation, make_planner
    from ddm_mujoco.nav.tracking import Track

    pl = make_planner("ddm", {}, 0.3, 1.0)
    route = RouteTrack.of(np.array([[0.0, -4.0], [0.0, 4.0]]))
    o = Observation(
        disc_scan((0.0, -4.0, np.pi / 2), (50.0, 50.0), 1.0),
        (0.0, -4.0, np.pi / 2),
        route,
        0.0,
        (0.0, 4.0),
        0.0,
    )
    for side in (-0.5, 0.5):
        path = np.array([[0.0, -4.0], [side, -2.5], [side, -0.5], [side, 1.5], [0.0, 4.0]])
        d = pl._carrot(path, o)[0] - path[0]
        off = abs(np.arctan2(d[0], d[1]))
        assert off < 0.2 < 0.3 < abs(np.arctan2(side, 1.5))
    # A person walking at 1 m/s, 12 m or 5 m away toward where the robot starts, keeps clear of
    # the straight segment to the steering point at the times the robot drives it; one crossing
    # the way 2.5 m ahead does not, and the robot steers at the path's vertex (its lattice point
    # keeps clear of the predictions).
    path = np.array([[0.0, -4.0], [0.5, -2.5], [0.5, -0.5], [0.5, 1.5], [0.0, 4.0]])
    # A still track 5 m away: one seen for 2 s is a post; one seen for 0.25 s may be a person the
    # tracker has not yet seen move.
    for pos, vel, age, along in (
        ((12.0, -4.0), (-1.0, 0.0), 2.0, True),
        ((5.0, -4.0), (-1.0, 0.0), 2.0, True),
        ((3.0, -1.5), (-1.0, 0.0), 2.0, False),
        ((5.0, -4.0), (0.0, 0.0), 2.0, True),
        ((5.0, -4.0), (0.0, 0.0), 0.25, False),
    ):
        moving = vel != (0.0, 0.0)
        person = Track(0, np.array(pos), np.array(vel), 0.3, np.eye(4) * 0.01, age, moving, 0.0)
        seen = replace(o, tracks=(person,))
        assert pl._steers_along(seen) is (age > 1.0 or moving)
        q = pl._carrot(path, seen)[0]
        assert bool(abs(np.arctan2(q[0], q[1] + 4.0)) < 0.2) is along
        assert along or np.array_equal(q, path[1])  # the lattice's vertex 1 m ahead
        if moving:  # the segment driven is clear of the person's predictions exactly when taken
            free = pl._carrot(path, o)[0]
            assert bool(pl._clear_of_movers(free[None], path[0], seen.movers)[0]) is along


def test_a_gap_the_lattice_closes_at_the_margin_opens_at_min_margin():
    """A wall across x = 3 with a 1.3 m gap centred on the lattice row y = 0.5: the lattice points
    beside the gap are 0.82 m from its jambs, inside ddm's 0.25 + 0.6 m, outside 0.25 + 0.25 m.
    At the full margin the goal stays on the near side; ``min_margin`` passes it through."""
    from ddm_mujoco.nav.planners import Observation, make_planner

    pose = (1.5, 0.5, 0.0)  # a cell short of the wall: at the margin nothing leads on
    angles = np.deg2rad(np.arange(-180.0, 180.0, 0.5))
    with np.errstate(divide="ignore"):
        r = np.where(np.cos(angles) > 1e-9, (3.0 - pose[0]) / np.cos(angles), np.inf)
    y_hit = 0.5 + r * np.sin(angles)
    raw = np.where((r <= 10.0) & (np.abs(y_hit - 0.5) >= 0.65), r, -1.0)
    scan = raw_to_scan(raw, angles, 10.0, 0.0, pose)
    route = RouteTrack.of(np.array([[0.5, 0.5], [8.5, 0.5]]))
    obs = Observation(scan, pose, route, 1.0, (8.5, 0.5), 0.0)
    for min_margin, through in ((0.0, False), (0.25, True)):
        pl = make_planner("ddm", {"min_margin": min_margin, "adapt": False, "refine": 0}, 0.25, 1.0)
        g = pl.local_grid(obs)
        assert bool(g.points[g.goal][0] > 3.0) is through, (min_margin, g.points[g.goal])
        if through:  # kept 0.5 m from every hit, and no farther out than it needs to
            hits = np.column_stack(
                [
                    pose[0] + scan.ranges[scan.hit] * np.cos(angles[scan.hit]),
                    pose[1] + scan.ranges[scan.hit] * np.sin(angles[scan.hit]),
                ]
            )
            d = np.hypot(
                g.points[1:, None, 0] - hits[:, 0], g.points[1:, None, 1] - hits[:, 1]
            ).min(axis=1)
            assert d.min() > 0.5 and d.min() < 0.85


def test_astar_is_octile_optimal_in_the_open_and_avoids_walls():
    blocked = np.zeros((20, 20), dtype=bool)
    p = astar(blocked, (0, 0), (5, 12))
    L = sum(np.hypot(a[0] - b[0], a[1] - b[1]) for a, b in itertools.pairwise(p))
    assert L == pytest.approx(5 * np.sqrt(2) + 7)
    blocked[:15, 10] = True
    p = astar(blocked, (0, 0), (0, 19))
    assert all(not blocked[c] for c in p) and max(r for r, _ in p) >= 15


def test_hall_route_length_and_the_paper_waypoint():
    hall = load_map(map_path("hall"))
    r = plan_route(hall, (23.5, 38.5), (27.5, 103.5), 0.5)
    assert 100 <= path_length(r) <= 150
    assert np.min(np.hypot(r[:, 0] - 80, r[:, 1] - 40)) < 6
    assert hall.clearance(r).min() >= 0.5 - 1e-9


def test_route_errors_name_the_problem():
    m = parse_map("resolution: 1\n---\n#####\n#.#.#\n#####\n")
    with pytest.raises(RouteError, match="not reachable"):
        plan_route(m, (1.5, 1.5), (3.5, 1.5), 0.0)
    with pytest.raises(RouteError, match="inside an obstacle"):
        plan_route(m, (0.5, 0.5), (3.5, 1.5), 0.0)
    with pytest.raises(RouteError, match="outside the map"):
        plan_route(m, (9.5, 9.5), (3.5, 1.5), 0.0)


def test_ctrl_c_keeps_what_was_simulated_and_marks_it_incomplete():
    sc = load_scenario(builtin_path("empty"))
    calls = []

    def interrupt(ph, plan):
        calls.append(ph.time)
        if len(calls) == 8:
            raise KeyboardInterrupt

    ep = run_episode(sc, on_cycle=interrupt)
    assert ep.metrics["complete"] is False and ep.metrics["outcome"] == "incomplete"
    assert ep.trajectory[-1, 0] == pytest.approx(calls[-1], abs=1e-6)


def test_unreachable_destination_fails_before_the_simulation_starts():
    from dataclasses import replace

    box = parse_map(
        "resolution: 1\norigin: -3 -3\n---\n"
        + "\n".join(["######", "#....#", "#....#", "#....#", "#....#", "######"])
        + "\n"
    )
    sc = replace(load_scenario(builtin_path("empty")), map=box, destination=(20.0, 0.0))
    with pytest.raises(RouteError, match="outside the map"):
        run_episode(sc)


def test_a_crash_mid_run_keeps_what_was_simulated_with_the_error():
    sc = load_scenario(builtin_path("empty"))
    calls = []

    def crash(ph, plan):
        calls.append(ph.time)
        if len(calls) == 5:
            raise ZeroDivisionError("simulated planner bug")

    ep = run_episode(sc, on_cycle=crash)
    m = ep.metrics
    assert m["complete"] is False and m["outcome"] == "incomplete"
    assert "simulated planner bug" in m["error"] and m["sim_time"] > 0


def test_an_unreachable_destination_says_how_wide_the_way_is_and_route_margin_opens_it(tmp_path):
    from ddm_mujoco.nav.route import widest_way
    from ddm_mujoco.scenario import ScenarioError

    door = door_map(8)  # a 0.8 m door: the robot's centre can keep 0.4 m from both jambs
    with pytest.raises(RouteError) as e:
        plan_route(door, (2.0, 3.0), (8.0, 3.0), 0.25 + 0.25)  # robot radius + the default margin
    msg = str(e.value)
    assert "0.35 m from the walls" in msg and "about 0.80 m wide" in msg and "route.margin" in msg
    import re

    x, y = map(float, re.search(r"near \(([-\d.]+), ([-\d.]+)\)", msg).groups())
    assert abs(x - 5.05) <= 0.1 and abs(y - 3.0) <= 0.1  # the doorway
    best, at = widest_way(door, (30, 20), (30, 80))
    assert best == pytest.approx(0.35) and at[1] == 50  # cell-centre clearance: 0.4 - half a cell
    r = plan_route(door, (2.0, 3.0), (8.0, 3.0), 0.25 + 0.1)  # route.margin = 0.1 fits
    assert door.clearance(r).min() >= 0.35 - 1e-9
    closed = door_map(0)
    with pytest.raises(RouteError, match="at all"):
        plan_route(closed, (2.0, 3.0), (8.0, 3.0), 0.1)
    (tmp_path / "s.toml").write_text(
        'name = "d"\nstart = [1, 1, 0]\ndestination = [3, 3]\n[route]\nmargin = -0.1\n'
    )
    with pytest.raises(ScenarioError, match=r"route\.margin"):
        load_scenario(tmp_path / "s.toml")
    (tmp_path / "s.toml").write_text(
        'name = "d"\nstart = [1, 1, 0]\ndestination = [3, 3]\n[route]\nmargn = 0.1\n'
    )
    with pytest.raises(ScenarioError, match="did you mean 'margin'"):
        load_scenario(tmp_path / "s.toml")
    (tmp_path / "s.toml").write_text('name = "d"\nstart = [1, 1, 0]\ndestination = [3, 3]\n')
    sc = load_scenario(tmp_path / "s.toml", {"route.margin": 0.1})
    assert sc.route_margin == 0.1


def test_an_open_floor_trip_off_the_lattice_columns_takes_the_straight_line_time():
    """8 m straight ahead from x = 0, midway between two columns of ``ddm``'s 1 m lattice: the
    robot drives it in the straight line's 8 s at V = 1 m/s within 0.5 s (steering at a lattice
    point swung its heading from column to column each cycle and cost a second), and its lateral
    excursion stays under a quarter of a cell."""
    from dataclasses import replace

    sc = replace(
        load_scenario(builtin_path("empty")),
        start=(0.0, -4.0, np.pi / 2),
        destination=(0.0, 4.0),
        time_limit=25.0,
        goal_tolerance=0.3,
    )
    ep = run_episode(sc)
    assert ep.metrics["outcome"] == "success"
    assert ep.metrics["time_to_goal"] < 8.5
    assert np.abs(ep.trajectory[:, 1]).max() < 0.25


def test_line_of_sight_is_false_across_a_wall_and_true_through_its_door():
    from ddm_mujoco.nav.route import line_of_sight

    m = door_map(10)  # a wall at x = 5.0-5.1 with a 1 m door centred on y = 3
    assert line_of_sight(m, (1.0, 3.0), (9.0, 3.0))  # through the door
    assert not line_of_sight(m, (1.0, 1.0), (9.0, 1.0))  # through the wall
    assert line_of_sight(m, (1.0, 1.0), (4.0, 5.0))  # within the first room
    assert not line_of_sight(m, (1.0, 1.0), (11.0, 1.0))  # leaves the map


def test_a_route_planned_again_from_the_wrong_room_goes_back_through_the_door():
    """The robot at (6, 1), beyond the wall from a route point (4, 1): the new route starts where
    it stands, keeps the clearance from the wall everywhere past its first cell and crosses the
    wall only through the 1 m door; from within the clearance of the wall (5.3, 1) it starts from
    the nearest free cell; from inside the wall itself nothing is returned."""
    from ddm_mujoco.nav.route import REJOIN_SEARCH, rejoin_route

    m = door_map(10)
    clearance = 0.4
    for start in ((6.0, 1.0), (5.3, 1.0)):
        pts = rejoin_route(m, start, (1.0, 5.0), clearance)
        assert pts is not None and np.allclose(pts[0], start) and np.allclose(pts[-1], (1.0, 5.0))
        crossing = pts[np.abs(pts[:, 0] - 5.05) < 0.1]
        assert len(crossing) and np.all(np.abs(crossing[:, 1] - 3.0) < 0.5)
        wall = np.column_stack([np.full(61, 5.05), np.linspace(0, 6, 61)])
        wall = wall[np.abs(wall[:, 1] - 3.0) > 0.5]
        d = np.hypot(*(pts[2:, None, :] - wall[None]).transpose(2, 0, 1)).min()
        assert d >= clearance - 0.05 - 1e-9  # cells of 0.1 m
        assert np.hypot(*(pts[1] - pts[0])) <= REJOIN_SEARCH + 0.1
    assert rejoin_route(m, (5.05, 1.0), (1.0, 5.0), 1.5) is None


def test_the_simulation_plans_its_route_again_when_a_wall_stands_between_robot_and_route():
    """The doorway scenario: a pose in the second room beside the route's start (a wall between)
    gives a new route from there (counted in ``reroutes``, at most once per REJOIN_PERIOD); a pose
    0.5 m off the route in the same room does not; the metrics keep the route as planned."""
    from ddm_mujoco.simulation import REJOIN_PERIOD, Simulation

    sim = Simulation(load_scenario(builtin_path("doorway")))
    sim.reset()
    planned = sim.route
    x0, y0 = planned.points[0]
    sim._rejoin((x0 + 0.5, y0, 0.0))
    assert sim.route is planned and sim.reroutes == 0
    other = (x0 + 7.0, y0 + 0.5, 0.0)  # in the second room
    assert not line_of_sight_on(sim, other[:2], planned.points[0])
    sim._rejoin(other)
    assert sim.reroutes == 1 and np.allclose(sim.route.points[0], other[:2])
    assert np.allclose(sim.route.points[-1], sim.destination)
    assert sim._s_robot == pytest.approx(0.0, abs=1e-9)
    again = sim.route
    sim._s_robot = 0.0
    sim.route = planned
    sim._rejoin(other)  # within REJOIN_PERIOD of the last: nothing
    assert sim.route is planned and sim.reroutes == 1 and REJOIN_PERIOD > 0
    assert again.length > 0
    m = sim.metrics()
    assert m["reroutes"] == 1 and m["route_length"] == pytest.approx(
        RouteTrack.of(sim._route_pts).length
    )
    sim.close()


def line_of_sight_on(sim, a, b):
    from ddm_mujoco.nav.route import line_of_sight

    return line_of_sight(sim.scenario.map, a, b)
