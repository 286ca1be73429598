"""The ``mapping`` route mode: an occupancy grid from the robot's own scans, and the route on it."""

import json

import numpy as np
import pytest
from helpers import barn_missing, shared_barn

from ddm_mujoco.bench.barn import barn_scenario, load_barn_world
from ddm_mujoco.nav.mapping import MappingConfig, MappingRoute
from ddm_mujoco.simulation import run_episode
from ddm_mujoco.world.lidar import Scan

SHARED = shared_barn()


def ring_scan(origin, discs_at, max_range=5.0, beams=720, radius=0.05):
    """A full-ring scan from ``origin`` (x, y, yaw), ray-cast exactly against discs of ``radius``
    centred at ``discs_at``."""
    ang = np.linspace(-np.pi, np.pi, beams, endpoint=False)
    ox, oy, yaw = origin
    u = np.column_stack([np.cos(ang + yaw), np.sin(ang + yaw)])  # (B, 2)
    p = np.asarray(discs_at, dtype=float).reshape(-1, 2) - [ox, oy]  # (D, 2)
    along = u @ p.T  # (B, D)
    perp = np.abs(u[:, :1] * p[:, 1] - u[:, 1:] * p[:, 0])
    t = np.where(
        (perp < radius) & (along > 0), along - np.sqrt(np.maximum(radius**2 - perp**2, 0)), np.inf
    )
    r = np.minimum(t.min(axis=1), max_range)
    hit = r < max_range
    return Scan(ang, r, hit, np.ones(beams, bool), max_range, 0.0, origin)


def wall(y, x0, x1, step=0.05):
    return [(x, y) for x in np.arange(x0, x1 + 1e-9, step)]


def test_hits_mark_cells_occupied_and_beams_clear_the_cells_they_cross():
    m = MappingRoute(MappingConfig(lethal=0.25), (0.0, 0.0), (0.0, 8.0))
    m.integrate(ring_scan((0.0, 0.0, 0.0), wall(2.0, -1.0, 1.0)))
    rows, cols, _ = m.cell_of(np.array([[0.0, 1.95], [0.0, 1.0], [0.0, 4.0], [2.5, 0.0]]))
    L = m.logodds[rows, cols]
    assert L[0] > 0  # the wall's near surface
    assert L[1] < 0  # seen free in front of it
    assert L[2] == 0  # behind the wall: never seen, unknown
    assert L[3] < 0  # free in a beam that hit nothing within range
    # Every occupied cell holds a hit: nothing is invented.
    occ = m.cell_centres(*np.nonzero(m.occupied))
    assert np.all(np.abs(occ[:, 1] - 2.0) <= m.resolution)


def flat_wall_scan(origin, y, x0, x1, max_range=5.0, beams=360):
    """A full-ring scan from ``origin`` (x, y, yaw) ray-cast exactly against the segment from
    (x0, y) to (x1, y)."""
    ang = np.linspace(-np.pi, np.pi, beams, endpoint=False)
    ox, oy, yaw = origin
    dy = np.sin(ang + yaw)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (y - oy) / dy
    x = ox + t * np.cos(ang + yaw)
    t = np.where((t > 0) & (x >= x0) & (x <= x1), t, np.inf)
    r = np.minimum(t, max_range)
    return Scan(ang, r, r < max_range, np.ones(beams, bool), max_range, 0.0, origin)


def test_a_wall_seen_at_a_grazing_angle_keeps_its_cells():
    """A 20 m wall mapped from 3 m away, then scanned from 0.5 m and 1 m beside it every 0.5 m
    along it (beams meet it at a few degrees and cross the cell its surface lies in for metres
    before their hits): no wall cell away from its ends is cleared, where ending the free space
    one cell short of every hit clears dozens."""

    def lost(one_cell_short: bool, beside: float) -> int:
        m = MappingRoute(MappingConfig(lethal=0.3), (0.0, 0.0), (0.0, 8.0), bounds=BOUNDS)
        assert m.resolution > 0.14  # the wall's surface y = 2.06 lies inside its cells
        if one_cell_short:
            m._shortfall = lambda scan: m.resolution
        for x in np.linspace(-8.0, 8.0, 9):
            m.integrate(flat_wall_scan((x, -0.94, 0.0), 2.06, -10.0, 10.0, max_range=10.0))
        centres = m.cell_centres(*np.nonzero(m.occupied))
        assert np.all(np.abs(centres[:, 1] - 2.06) < m.resolution)
        wall = m.occupied.copy()
        for x in np.linspace(-10.0, 10.0, 41):
            m.integrate(flat_wall_scan((x, 2.06 - beside, 0.3), 2.06, -10.0, 10.0, max_range=10.0))
        gone = m.cell_centres(*np.nonzero(wall & ~m.occupied))
        return int(np.count_nonzero(np.abs(gone[:, 0]) < 8.0))

    for beside in (0.5, 1.0):
        assert lost(False, beside) == 0
    assert lost(True, 0.5) > 20


BOUNDS = np.array([-14.0, -14.0, 14.0, 16.0])  # a 28 x 30 m map: cells of 0.145 m


def test_an_obstacle_that_moves_away_is_forgotten():
    m = MappingRoute(MappingConfig(lethal=0.25), (0.0, 0.0), (0.0, 8.0))
    there = ring_scan((0.0, 0.0, 0.0), [(0.0, 1.5)])
    gone = ring_scan((0.0, 0.0, 0.0), [(0.0, 3.0)])  # the beam now passes through (0, 1.5)
    for _ in range(3):
        m.integrate(there)
    r, c, _ = m.cell_of(np.array([[0.0, 1.46]]))  # the surface the beams saw
    assert m.occupied[r[0], c[0]]
    for _ in range(12):
        m.integrate(gone)
    assert not m.occupied[r[0], c[0]]


def test_the_route_goes_through_the_gap_with_the_lethal_clearance():
    lethal = 0.3
    m = MappingRoute(MappingConfig(lethal=lethal), (0.0, 0.0), (0.0, 8.0))
    blocks = wall(3.0, -3.0, 0.8) + wall(3.0, 2.2, 3.0)  # a 1.4 m gap between x = 0.8 and 2.2
    m.integrate(ring_scan((0.0, 0.0, 0.0), blocks))
    route = m.plan((0.0, 0.0))
    assert np.allclose(route[0], [0.0, 0.0]) and np.allclose(route[-1], [0.0, 8.0])
    at_wall = route[np.argmin(np.abs(route[:, 1] - 3.0))]
    assert 0.8 + lethal <= at_wall[0] <= 2.2 - lethal
    occ = m.cell_centres(*np.nonzero(m.occupied))
    d = np.min(np.hypot(*(route[:, None, :] - occ[None]).transpose(2, 0, 1)), axis=1)
    assert d.min() >= lethal
    # 8-connected
    assert np.hypot(*np.diff(route, axis=0).T).max() <= 1.5 * np.sqrt(2) * m.resolution


def test_no_way_through_or_off_the_grid_gives_the_straight_line():
    m = MappingRoute(MappingConfig(lethal=0.25, padding=1.0), (0.0, 0.0), (0.0, 8.0))
    m.integrate(ring_scan((0.0, 0.0, 0.0), wall(3.0, -1.0, 1.0, step=0.02), max_range=5.0))
    # The wall spans the whole grid (1 m of padding each side): no way around.
    assert len(m.plan((0.0, 0.0))) == 2
    assert np.allclose(m.plan((40.0, 0.0)), [[40.0, 0.0], [0.0, 8.0]])


def test_bad_mapping_config_is_a_clear_error():
    with pytest.raises(ValueError, match=r"mapping\.lethal "):
        MappingConfig(lethal=0.0)
    with pytest.raises(ValueError, match=r"mapping\.lethal_cost"):
        MappingConfig(lethal=0.3, lethal_cost=0.5)


def cul_de_sac(folder):
    """BARN layout with a cup open toward the start across the start-goal line: the straight
    route leads into it; the way on is around it."""
    cup = (
        [[x / 100, 7.0] for x in range(-330, -119, 15)]
        + [[-3.3, y / 100] for y in range(500, 700, 15)]
        + [[-1.2, y / 100] for y in range(500, 700, 15)]
    )
    border = [[x, y / 100] for x in (-4.425, -0.075) for y in range(7, 960, 15)]
    d = {
        "world_index": 0,
        "obstacle_radius": 0.075,
        "obstacle_height": 1.0,
        "obstacles_xy": cup + border,
        "start": {"x": -2.25, "y": 3.0, "yaw": 1.57},
        "goal": {"x": -2.25, "y": 13.0},
        "goal_tolerance": 1.0,
        "time_limit": 60.0,
        "reference_path": [[-2.25, 3.0], [-2.25, 13.0]],
        "reference_path_length": 10.0,
        "optimal_time": 5.0,
    }
    p = folder / "world_000.json"
    p.write_text(json.dumps(d))
    return load_barn_world(p)


def test_mapping_leaves_the_cul_de_sac_that_traps_the_straight_route(tmp_path):
    w = cul_de_sac(tmp_path)
    mapped = run_episode(barn_scenario(w, "ddm", "mapping"))
    assert mapped.metrics["outcome"] == "success" and mapped.metrics["collisions"] == 0
    # It went around the cup: beside it (|x + 2.25| > 1.05 m) somewhere between y = 5 and 7.
    tr = mapped.trajectory
    beside = (tr[:, 2] > 5.0) & (tr[:, 2] < 7.0)
    assert np.any(np.abs(tr[beside, 1] + 2.25) > 1.05)
    straight = run_episode(barn_scenario(w, "ddm", "straight"))
    assert straight.metrics["outcome"] != "success"


def test_scenario_key_mapping_turns_the_mode_on_and_is_checked():
    from ddm_mujoco.scenario import ScenarioError, builtin_path, load_scenario

    assert load_scenario(builtin_path("crossing"), {"mapping": True}).mapping
    assert not load_scenario(builtin_path("crossing")).mapping
    with pytest.raises(ScenarioError, match="mapping must be true or false"):
        load_scenario(builtin_path("crossing"), {"mapping": 1})


def test_a_scenario_with_a_prior_map_runs_in_mapping_mode_without_collisions():
    from ddm_mujoco.scenario import builtin_path, load_scenario

    sc = load_scenario(builtin_path("corridor-headon"), {"mapping": True, "time_limit": 100.0})
    m = run_episode(sc).metrics
    assert m["outcome"] == "success" and m["collisions"] == 0 and m["min_mover_clearance"] > 0.5


def _pocket_map() -> str:
    """28 x 30 m at 0.5 m: a U-shaped pocket 16 m deep (walls x = 8-8.5 and 19.5-20, bottom
    y = 5-5.5), open at y = 21; the destination lies behind its bottom wall."""
    res = 0.5
    occ = np.zeros((60, 56), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for x0, y0, x1, y1 in ((8.0, 5.0, 8.5, 21.0), (19.5, 5.0, 20.0, 21.0), (8.0, 5.0, 20.0, 5.5)):
        occ[int(y0 / res) : int(np.ceil(y1 / res)), int(x0 / res) : int(np.ceil(x1 / res))] = True
    return "resolution: 0.5\n---\n" + "\n".join(
        "".join("#" if c else "." for c in r) for r in occ[::-1]
    )


def test_a_pocket_deeper_than_the_perception_range_is_left(tmp_path):
    """The mapped route leaves the pocket by its opening and runs back down outside it; without
    the mapped walls in the goal choice the local goal sat inside the pocket beside the later part
    of the route (across the wall) and the robot dithered there until the time limit."""
    (tmp_path / "pocket.txt").write_text(_pocket_map() + "\n")
    (tmp_path / "pocket.toml").write_text(
        'name = "pocket"\nmap = "pocket.txt"\nstart = [14.0, 7.0, 1.5708]\ndestination = [14.0, '
        "2.5]\n"
        "time_limit = 150.0\nmapping = true\n"
    )
    from ddm_mujoco.scenario import load_scenario

    ep = run_episode(load_scenario(tmp_path / "pocket.toml"))
    assert ep.metrics["outcome"] == "success" and ep.metrics["collisions"] == 0
    assert ep.trajectory[:, 2].max() > 21.0  # it went out through the opening


def test_a_kept_out_spot_sends_the_route_through_another_gap_and_is_passable_when_no_other_is():
    """A wall with two gaps; the route takes the nearer one. A planner that could not pass it marks
    it (``keep_out``): the route goes through the other gap. With the other gap closed the route
    goes through the kept-out one again (the cost is high, not infinite)."""
    lethal = 0.25
    # 0.8 m gaps at x 0 and 3
    blocks = wall(3.0, -4.0, -0.4) + wall(3.0, 0.4, 2.6) + wall(3.0, 3.4, 6.0)
    m = MappingRoute(MappingConfig(lethal=lethal, padding=4.0), (0.0, 0.0), (0.0, 8.0))
    m.integrate(ring_scan((0.0, 0.0, 0.0), blocks, max_range=8.0))

    def crossing(route):
        return route[np.argmin(np.abs(route[:, 1] - 3.0))][0]

    assert abs(crossing(m.plan((0.0, 0.0)))) < 0.5
    m.keep_out((0.0, 3.0), 0.3)
    assert abs(crossing(m.plan((0.0, 0.0))) - 3.0) < 0.5
    closed = MappingRoute(MappingConfig(lethal=lethal, padding=4.0), (0.0, 0.0), (0.0, 8.0))
    closed.integrate(ring_scan((0.0, 0.0, 0.0), blocks + wall(3.0, 2.6, 3.4), max_range=8.0))
    closed.keep_out((0.0, 3.0), 0.3)
    route = closed.plan((0.0, 0.0))
    assert len(route) > 2 and abs(crossing(route)) < 0.5


@pytest.mark.skipif(bool(barn_missing("world_283.json")), reason=barn_missing("world_283.json"))
def test_barn_283_the_pocket_the_box_backs_out_of_is_kept_out_of_the_route():
    """BARN world 283 on one fixed 0.15 m lattice within 3 m (R 0.3 m, margin 0.05 m): the mapped
    route leads into a pocket wide enough for the planning circle but not for the Jackal's box;
    ``ddm`` following the Path Finder's walk (``taut`` off) backs out, marks the spot, and the
    route goes the other way to the goal, without a contact. The fitted grid (the default)
    passes the world without a contact too."""
    world = load_barn_world(SHARED / "world_283.json")
    fixed = {
        "adapt": False,
        "refine": 0,
        "alpha": 0.0,
        "resolution": 0.15,
        "perception": 3.0,
        "neighbour_radius": 0.3,
        "margin": 0.05,
        "moving_margin": 0.0,
        "taut": False,
    }
    ep = run_episode(barn_scenario(world, "ddm", params=fixed), keep_plans=True)
    assert ep.metrics["outcome"] == "success" and ep.metrics["collisions"] == 0
    assert any(p.keepout is not None for _, p in ep.plans)
    m = run_episode(barn_scenario(world, "ddm")).metrics
    assert m["outcome"] == "success" and m["collisions"] == 0
