"""Baselines written from their published descriptions: A* on the local grid, DWA."""

import numpy as np
import pytest
from helpers import index_of, jackal_box, plans_in_a_cup, scan_of_points, u_shape
from scipy.sparse.csgraph import shortest_path
from scipy.spatial import cKDTree

from ddm_mujoco.nav.localgrid import RouteTrack
from ddm_mujoco.nav.planners import Observation, PlanMode, heading_to_unicycle, make_planner
from ddm_mujoco.nav.planners.astar import grid_astar
from ddm_mujoco.world.build import WorldSpec, build_world
from ddm_mujoco.world.maps import parse_map
from ddm_mujoco.world.physics import Physics


def test_astar_finds_the_shortest_grid_path_around_a_u():
    pts = u_shape()
    s, g = index_of(pts, (18, 9.5)), index_of(pts, (8, 9.5))
    path = grid_astar(pts, s, g, 2.0)
    L = float(np.sum(np.hypot(*np.diff(pts[path], axis=0).T)))
    tree = cKDTree(pts)
    A = tree.sparse_distance_matrix(tree, 2.0, output_type="coo_matrix").tocsr()
    best = shortest_path(A, indices=s)[g]
    assert path[0] == s and path[-1] == g
    assert abs(L - best) < 1e-9
    assert pts[path][:, 0].min() < 5.0  # round the open side of the U


def test_astar_reports_unreachable():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [10.0, 0.0]])
    assert grid_astar(pts, 0, 2, 2.0) is None


ROOM = (
    "resolution: 1.0\norigin: -10 -10\n---\n"
    + "\n".join(["#" * 20] + ["#" + "." * 18 + "#"] * 18 + ["#" * 20])
    + "\n"
)


def test_dwa_stops_in_front_of_a_wall_it_cannot_pass_then_recovers_without_touching_it():
    """The route runs straight through a wall: DWA drives up to it, stops short (no arc that
    reaches it is admissible), then runs move_base's recoveries (a full turn in place, a back-up)
    and never touches it."""
    model, info = build_world(WorldSpec(map=parse_map(ROOM), start=(4.0, 0.0, 0.0)))
    ph = Physics(model, info, np.random.default_rng(0))
    dwa = make_planner("dwa", {}, info.robot_radius, 1.0)
    route = RouteTrack.of(np.array([[4.0, 0.0], [30.0, 0.0]]))  # straight through the wall
    steps = round(0.25 / model.opt.timestep)
    xs, modes, cmds = [], [], []
    for _ in range(80):  # 20 s
        fwd, _, w = ph.body_velocity()
        obs = Observation(ph.scan(), ph.pose(), route, 0.0, (30.0, 0.0), ph.time, (fwd, w))
        p = dwa.plan(obs)
        cmds.append(p.command)
        modes.append(p.mode)
        ph.set_unicycle(*p.command)
        ph.step(steps)
        xs.append(ph.pose()[0])
    assert ph.monitor.count == 0
    assert max(xs) < 9.0 - info.robot_radius - dwa.config.padding  # short of the wall at x = 9
    assert max(c[0] for c in cmds) > 0.8  # it drove toward the wall first
    rotate = [k for k, m in enumerate(modes) if m is PlanMode.RECOVERING]
    back = [k for k, m in enumerate(modes) if m is PlanMode.BACKING_UP]
    assert rotate and back and max(rotate) < min(back)  # the full turn, then the back-up
    assert len(rotate) * 0.25 * 1.0 == pytest.approx(2 * np.pi, abs=0.25)
    assert all(cmds[k][0] < 0 for k in back)


def test_inflation_cost_is_the_costmap_inflation_layer():
    from ddm_mujoco.nav.planners.dwa import INSCRIBED, inflation_cost

    d = np.array([0.0, 0.1, 0.2, 0.3, 0.5, 0.55, 0.6, 5.0])
    c = inflation_cost(d, 0.2, 0.55, 10.0)
    assert np.all(c[:3] == INSCRIBED) and INSCRIBED == 253
    assert c[3] == pytest.approx(252 * np.exp(-1.0)) and c[4] == pytest.approx(252 * np.exp(-3.0))
    assert c[5] > 0 and c[6] == 0 and c[7] == 0
    assert np.all(np.diff(c) <= 0)


def _slot(width: float, x: float = 0.8, step: float = 0.02):
    """Points of a wall at ``x`` from y = -3 to 3 with a slot ``width`` m wide round y = 0."""
    ys = np.arange(-3.0, 3.0 + 1e-9, step)
    ys = ys[np.abs(ys) >= width / 2]
    return np.column_stack([np.full_like(ys, x), ys])


def test_dwa_checks_the_real_box_a_slot_the_box_fits_and_the_circle_does_not():
    """A 0.6 m slot 0.8 m ahead: the Jackal's box (0.43 m wide, + 2 x 5 cm padding) fits through,
    the disc of its half diagonal (0.333 m) does not. DWA with the box drives an arc through it
    whose footprint touches no point; with the disc it keeps short of the wall."""
    from ddm_mujoco.nav.planners.guard import Footprint, rollout, touches

    wall = _slot(0.6)
    route = RouteTrack.of(np.array([[0.0, 0.0], [5.0, 0.0]]))
    box = jackal_box()
    disc = Footprint(np.hypot(0.254, 0.215))
    for fp, through in ((box, True), (disc, False)):
        dwa = make_planner("dwa", {}, 0.254, 1.0, footprint=fp)
        (v, w), path, ok = dwa.choose((0.0, 0.0, 0.0), (1.0, 0.0), wall, (5.0, 0.0), (), route, 0.0)
        assert ok
        end = path[-1, 0]
        if through:
            assert v > 0.5 and end > 0.8 + 0.3
            poses = rollout((0.0, 0.0, 0.0), v, w, dwa.config.horizon, 34)
            assert not touches(box, poses, wall, dwa.config.padding).any()
        else:
            assert end < 0.8 - disc.radius


def test_dwa_drives_the_jackal_through_a_slot_only_its_box_fits():
    """In MuJoCo: a wall of posts with a 0.6 m slot; DWA with the box footprint takes the Jackal
    through it to the goal without a contact."""
    from ddm_mujoco.world.build import LidarConfig
    from ddm_mujoco.world.obstacles import ObstacleSpec

    ys = [y for y in np.arange(-3.0, 3.0 + 1e-9, 0.1) if abs(y) >= 0.35]
    posts = tuple(
        ObstacleSpec(f"p{k}", (2.0, float(y)), radius=0.05, height=1.0) for k, y in enumerate(ys)
    )
    model, info = build_world(
        WorldSpec(
            start=(0.0, 0.0, 0.0),
            obstacles=posts,
            robot="jackal",
            lidar=LidarConfig(beams=720, fov=270.0, range=5.0),
        ),
        0,
    )
    ph = Physics(model, info, np.random.default_rng(0))
    from ddm_mujoco.nav.planners.guard import Footprint

    dwa = make_planner(
        "dwa",
        {"margin": 0.05},
        info.planning_radius,
        1.0,
        footprint=Footprint(info.robot_radius, info.robot_box),
    )
    route = RouteTrack.of(np.array([[0.0, 0.0], [5.0, 0.0]]))
    steps = round(0.25 / model.opt.timestep)
    for _ in range(40):
        fwd, _, w = ph.body_velocity()
        s = float(ph.pose()[0])  # progress along the route
        obs = Observation(ph.scan(), ph.pose(), route, s, (5.0, 0.0), ph.time, (fwd, w))
        ph.set_unicycle(*dwa.plan(obs).command)
        ph.step(steps)
        if np.hypot(ph.pose()[0] - 5.0, ph.pose()[1]) < 0.5:
            break
    assert ph.monitor.count == 0
    assert np.hypot(ph.pose()[0] - 5.0, ph.pose()[1]) < 0.5


def _mppi_drive(planner, ph, route, dest, seconds):
    """Drive ``ph`` with ``planner`` for ``seconds``; (commands, poses) per cycle."""
    steps = round(0.25 / ph.model.opt.timestep)
    cmds, poses = [], []
    for _ in range(int(seconds / 0.25)):
        fwd, _, w = ph.body_velocity()
        obs = Observation(ph.scan(), ph.pose(), route, 0.0, dest, ph.time, (fwd, w))
        p = planner.plan(obs)
        cmds.append(p.command)
        poses.append(ph.pose())
        ph.set_unicycle(*p.command)
        ph.step(steps)
    return np.array(cmds), np.array(poses)


def test_mppi_stops_in_front_of_a_wall_it_cannot_pass_and_keeps_its_limits():
    """The route runs straight through a wall: MPPI's trajectories that touch it are out, so the
    robot stops short of it without contact; every command lies within the speed and turn-rate
    limits."""
    model, info = build_world(WorldSpec(map=parse_map(ROOM), start=(4.0, 0.0, 0.0)))
    ph = Physics(model, info, np.random.default_rng(0))
    mppi = make_planner("mppi", {}, info.robot_radius, 1.0, rng=np.random.default_rng(1))
    c = mppi.config
    route = RouteTrack.of(np.array([[4.0, 0.0], [30.0, 0.0]]))
    cmds, poses = _mppi_drive(mppi, ph, route, (30.0, 0.0), 15.0)
    assert ph.monitor.count == 0
    assert poses[:, 0].max() < 9.0 - info.robot_radius
    assert np.all((cmds[:, 0] >= c.min_speed - 1e-9) & (cmds[:, 0] <= c.speed + 1e-9))
    assert np.all(np.abs(cmds[:, 1]) <= c.max_omega + 1e-9)
    assert cmds[:, 0].max() > 0.5  # it did drive toward the wall first


def test_mppi_is_seeded_by_its_generator_and_reaches_an_open_goal():
    def run(seed):
        model, info = build_world(WorldSpec(start=(0.0, 0.0, 0.0)))
        ph = Physics(model, info, np.random.default_rng(0))
        mppi = make_planner("mppi", {}, info.robot_radius, 1.0, rng=np.random.default_rng(seed))
        route = RouteTrack.of(np.array([[0.0, 0.0], [8.0, 3.0]]))
        return _mppi_drive(mppi, ph, route, (8.0, 3.0), 12.0)

    a, pa = run(5)
    b, pb = run(5)
    c, _ = run(6)
    assert np.array_equal(a, b) and np.array_equal(pa, pb)
    assert not np.array_equal(a, c)
    assert np.hypot(pa[-1, 0] - 8.0, pa[-1, 1] - 3.0) < 0.6  # arrived (and stays there)


def test_dwa_and_mppi_keys_are_scenario_keys_with_their_types(tmp_path):
    import pytest

    from ddm_mujoco.scenario import ScenarioError, load_scenario

    f = tmp_path / "s.toml"
    base = 'name = "s"\nstart = [0, 0, 0]\ndestination = [5, 0]\n[planner]\nname = "mppi"\n'
    f.write_text(base + "samples = 300\nmin_speed = -0.2\ninflation = 0.2\n")
    sc = load_scenario(f)
    assert sc.planner_params == {"samples": 300, "min_speed": -0.2, "inflation": 0.2}
    pl = make_planner("mppi", sc.planner_params, 0.25, 1.0)
    assert pl.config.samples == 300 and pl.config.min_speed == -0.2
    f.write_text(base + "samples = 2.5\n")
    with pytest.raises(ScenarioError, match=r"planner\.samples must be an integer"):
        load_scenario(f)
    f.write_text(base + "n_v = 7\n")
    assert load_scenario(f).planner_params == {"n_v": 7}
    f.write_text(base + "recovery = false\npath_bias = 16\n")  # dwa's switch is a boolean
    assert load_scenario(f).planner_params == {"recovery": False, "path_bias": 16.0}
    assert make_planner("dwa", load_scenario(f).planner_params, 0.25, 1.0).config.recovery is False
    f.write_text(base + "recovery = 1\n")
    with pytest.raises(ScenarioError, match=r"planner\.recovery must be true or false"):
        load_scenario(f)


def test_dwa_recovery_backs_out_of_a_cup_only_where_it_sees_behind():
    """The Jackal's box in a cup 0.5 m wide (no arc forward, no room to turn): after ``patience``
    s without a moving sample the recoveries start, the turn in place is skipped (the box's
    corners would touch) and it backs up along a clear reverse arc, with a 360-degree ring;
    with a 270-degree lidar and no mapped memory it never reverses."""
    for fov, backs in ((360.0, True), (270.0, False)):
        dwa = make_planner("dwa", {"margin": 0.05}, 0.254, 1.0, footprint=jackal_box())
        plans = plans_in_a_cup(dwa, fov, 14)
        patience = round(dwa.config.patience / 0.25)
        assert all(p.command[0] >= 0 and p.mode is PlanMode.FOLLOWING for p in plans[:patience])
        later = plans[patience:]
        assert all(p.mode is not PlanMode.RECOVERING for p in plans)
        assert all(p.command[0] < 0 for p in later) is backs, [p.command for p in later]
        if backs:
            assert later[0].keepout is not None  # the spot ahead is kept out of a mapping route
            kx, ky, kr = later[0].keepout
            assert kx == pytest.approx(0.254 + 0.15) and ky == pytest.approx(0.0) and kr > 0


def test_dwa_turn_recovery_keeps_to_one_side_and_backs_up_where_it_cannot_go_on():
    """The Jackal's box with a post 0.32 m to its left: it can turn about 34 degrees either way.
    The turn-in-place recovery starts to one side; where it cannot turn on it stops turning and
    backs up, instead of turning back the other way (turning back and forth kept it wedged in
    BARN world 163)."""
    box = jackal_box()
    post = np.array([[0.0, 0.32]])
    route = RouteTrack.of(np.array([[0.0, 0.0], [5.0, 0.0]]))
    dwa = make_planner("dwa", {}, 0.254, 1.0, footprint=box)
    yaw, cmds = 0.0, []
    for k in range(20):
        t = 0.25 * k
        obs = Observation(
            scan_of_points(post, 360.0, t), (0.0, 0.0, yaw), route, 0.0, (5.0, 0.0), t
        )
        rec = dwa._recover(obs, post, moving=False)  # no arc moves it: the recoveries are due
        cmds.append(None if rec is None else rec[0])
        if rec is not None:
            yaw += rec[0][1] * 0.25
    turns = [c[1] for c in cmds if c is not None and c[0] == 0.0 and c[1] != 0.0]
    assert turns and len({np.sign(w) for w in turns}) == 1  # one side only
    assert abs(yaw) < np.radians(40)  # it never turned into the post
    k = max(i for i, c in enumerate(cmds) if c is not None and c[0] == 0.0 and c[1] != 0.0)
    assert cmds[k + 1] is not None and cmds[k + 1][0] < 0  # then it backs up


def test_orca_in_the_open_drives_at_its_preferred_velocity_toward_the_route():
    """With nothing in sight ORCA's velocity is the preferred one: V toward the route point
    ``pursuit`` m ahead; within 1 m of the destination it slows with the distance."""
    from helpers import scan_of_points

    orca = make_planner("orca", {}, 0.3, 1.0)
    route = RouteTrack.of(np.array([[0.0, 0.0], [3.0, 4.0], [10.0, 4.0]]))
    scan = scan_of_points(np.zeros((0, 2)), 360.0, 0.0)
    obs = Observation(scan, (0.0, 0.0, 0.0), route, 0.0, (10.0, 4.0), 0.0)
    u = orca.velocity(obs)
    assert np.allclose(u, [0.6, 0.8], atol=1e-6)  # toward (1.2, 1.6), 2 m along the first leg
    p = orca.plan(obs)
    assert p.mode is PlanMode.FOLLOWING and abs(p.speed - 1.0) < 1e-6
    assert abs(p.heading - np.arctan2(0.8, 0.6)) < 1e-6
    near = Observation(scan, (9.5, 4.0, 0.0), route, route.length - 0.5, (10.0, 4.0), 0.0)
    assert np.allclose(orca.velocity(near), [0.5, 0.0], atol=1e-6)


def test_orca_stops_short_of_a_wall_across_its_route_without_touching_it():
    """The route runs through a wall: ORCA's obstacle constraints (the scan's hits as squares, none
    to be reached within ``time_horizon_obst``) slow the robot as it nears the wall, so that it
    comes to rest in front of it and never touches it."""
    model, info = build_world(WorldSpec(map=parse_map(ROOM), start=(4.0, 0.0, 0.0)))
    ph = Physics(model, info, np.random.default_rng(0))
    orca = make_planner("orca", {}, info.robot_radius, 1.0)
    route = RouteTrack.of(np.array([[4.0, 0.0], [30.0, 0.0]]))
    steps = round(0.25 / model.opt.timestep)
    xs = []
    for _ in range(100):  # 25 s
        fwd, _, w = ph.body_velocity()
        x = ph.pose()[0]
        obs = Observation(ph.scan(), ph.pose(), route, x - 4.0, (30.0, 0.0), ph.time, (fwd, w))
        p = orca.plan(obs)
        v, om = heading_to_unicycle(p.heading, ph.pose()[2], p.speed)
        ph.set_unicycle(v, om)
        ph.step(steps)
        xs.append(ph.pose()[0])
    assert ph.monitor.count == 0
    assert max(xs) < 9.0 - info.robot_radius  # the wall's face is at x = 9
    assert max(xs) > 8.0  # it drove up to it
    assert abs(xs[-1] - xs[-5]) < 0.05  # and (nearly) stands there


@pytest.mark.parametrize("visible", [True, False])
def test_orca_passes_people_who_see_it_and_grazes_people_who_do_not(visible):
    """CrowdNav's circle crossing, seed 0: ORCA shares every avoidance with the other agents, so
    among people who see the robot it crosses without contact; people who do not see it take no
    share of the avoidance and touch it (as CrowdNav reports for its ORCA policy)."""
    from ddm_mujoco.bench.families import generate
    from ddm_mujoco.simulation import run_episode

    fam = "crowdnav-circle-visible" if visible else "crowdnav-circle"
    m = run_episode(generate(fam, 0), seed=0, planner="orca").metrics
    if visible:
        assert m["outcome"] == "success" and m["collisions"] == 0
        assert m["min_mover_clearance"] > 0.0
    else:
        assert m["collisions"] > 0 and m["min_mover_clearance"] < 0.0


def test_orca_sees_the_scans_hits_as_walls_within_their_tolerance():
    """Consecutive hits become a chain of segments that passes within SIMPLIFY_TOL of each of
    them (a straight wall one segment, a ring of hits one chain of chords), a lone hit a small
    counter-clockwise square."""
    from ddm_mujoco.nav.planners.orca import HIT_HALF, SIMPLIFY_TOL, hit_obstacles

    def dist_to(seg, p):
        a, b = seg
        t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        return float(np.hypot(*(a + t * (b - a) - p)))

    wall = np.column_stack([np.full(50, 2.0), np.linspace(-1.0, 1.0, 50)])
    obs = hit_obstacles(np.vstack([wall, [[5.0, 5.0]]]))
    assert len(obs) == 2 and np.allclose(obs[0], [[2.0, -1.0], [2.0, 1.0]])
    sq = obs[1]
    assert np.allclose(sq.mean(axis=0), [5.0, 5.0])
    assert np.allclose(np.ptp(sq, axis=0), 2 * HIT_HALF)
    area = 0.5 * np.sum(sq[:, 0] * np.roll(sq[:, 1], -1) - np.roll(sq[:, 0], -1) * sq[:, 1])
    assert area > 0  # counter-clockwise
    a = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
    ring = 3.0 * np.column_stack([np.cos(a), np.sin(a)])
    chain = hit_obstacles(ring, ring=True)
    assert all(len(s) == 2 for s in chain) and len(chain) < 40
    assert max(min(dist_to(s, p) for s in chain) for p in ring) <= SIMPLIFY_TOL + 1e-9
    # one chain, opened at one gap between two beams' hits (0.05 m here: no way through)
    ends = {tuple(np.round(v, 9)) for s in chain for v in s}
    assert len(ends) == len(chain) + 1
