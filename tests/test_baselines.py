"""Baselines written from their published descriptions: A* on the local grid, DWA."""

import numpy as np
from helpers import index_of, u_shape
from scipy.sparse.csgraph import shortest_path
from scipy.spatial import cKDTree

from ddm_mujoco.nav.localgrid import RouteTrack
from ddm_mujoco.nav.planners import Observation, make_planner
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


ROOM = "resolution: 1.0\norigin: -10 -10\n---\n" + "\n".join(
    ["#" * 20] + ["#" + "." * 18 + "#"] * 18 + ["#" * 20]) + "\n"


def test_dwa_stops_in_front_of_a_wall_it_cannot_pass():
    model, info = build_world(WorldSpec(map=parse_map(ROOM), start=(4.0, 0.0, 0.0)))
    ph = Physics(model, info, np.random.default_rng(0))
    dwa = make_planner("dwa", {}, info.robot_radius, 1.0)
    route = RouteTrack.of(np.array([[4.0, 0.0], [30.0, 0.0]]))  # straight through the wall
    steps = round(0.25 / model.opt.timestep)
    for _ in range(60):  # 15 s
        fwd, _, w = ph.body_velocity()
        obs = Observation(ph.scan(), ph.pose(), route, 0.0, (30.0, 0.0), ph.time, (fwd, w))
        p = dwa.plan(obs)
        ph.set_unicycle(*p.command)
        ph.step(steps)
    x = ph.pose()[0]
    assert ph.monitor.count == 0
    assert x < 9.0 - info.robot_radius - 0.1  # stopped short of the wall at x = 9
    assert abs(ph.body_velocity()[0]) < 0.05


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
