"""People who react (``orca``, ``social_force``): they pass each other, avoid a visible robot and
walk through an invisible one, stay out of walls, walk no faster than the contact monitor assumes,
and repeat step for step; the CrowdNav families draw what CrowdNav draws."""

from __future__ import annotations

import numpy as np
import pytest

from ddm_mujoco.bench.families import (
    CROWDNAV_CIRCLE,
    CROWDNAV_DISCOMFORT,
    CROWDNAV_SQUARE,
    FAMILIES,
    generate,
)
from ddm_mujoco.scenario import ScenarioError, parse_scenario
from ddm_mujoco.simulation import Simulation
from ddm_mujoco.world import constants as C
from ddm_mujoco.world.crowd import SOCIAL_FORCE_TOP, CrowdConfig, RobotState
from ddm_mujoco.world.maps import clearance_to_boxes, load_map
from ddm_mujoco.world.obstacles import MotionScripts, ObstacleSpec

DT = 0.005
OPEN = (-20.0, -20.0, 20.0, 20.0)


def walk(specs, steps, *, boxes=None, bounds=OPEN, robot=None, config=None):
    """Positions (steps, k, 2) of ``specs`` walking for ``steps`` physics steps."""
    boxes = np.zeros((0, 4)) if boxes is None else boxes
    ms = MotionScripts(
        list(specs),
        boxes,
        bounds,
        np.random.default_rng(0),
        crowd_config=config or CrowdConfig(visible=robot is not None),
    )
    return ms.advance(DT, steps, robot)


def person(name, start, goal, motion="orca", **kw):
    return ObstacleSpec(name=name, position=start, radius=0.3, motion=motion, goal=goal, **kw)


@pytest.mark.parametrize("motion", ["orca", "social_force"])
def test_two_people_walking_head_on_pass_without_contact(motion):
    P = walk(
        [
            person("a", (-4.0, 0.0), (4.0, 0.0), motion),
            person("b", (4.0, 0.02), (-4.0, 0.0), motion),
        ],
        3000,
    )
    gap = np.hypot(*(P[:, 0] - P[:, 1]).T) - 0.6
    assert gap.min() > 0.0  # never overlap ...
    assert P[-1, 0, 0] > 3.5 and P[-1, 1, 0] < -3.5  # ... and both get across
    # Each leaves the straight line to pass: neither walks through the other's start line.
    assert np.abs(P[:, 0, 1]).max() > 0.2 and np.abs(P[:, 1, 1]).max() > 0.2


@pytest.mark.parametrize("motion", ["orca", "social_force"])
def test_people_walk_no_faster_than_their_top_speed(motion):
    specs = [
        person(
            f"p{i}",
            (4.0 * np.cos(a), 4.0 * np.sin(a)),
            (-4.0 * np.cos(a), -4.0 * np.sin(a)),
            motion,
        )
        for i, a in enumerate(np.linspace(0, 2 * np.pi, 6, endpoint=False))
    ]
    P = walk(specs, 2000)
    speed = np.hypot(*np.diff(P, axis=0).transpose(2, 0, 1)) / DT
    top = SOCIAL_FORCE_TOP if motion == "social_force" else 1.0
    assert speed.max() <= top * 1.0 + 1e-9  # the contact monitor's closing speed assumes it
    assert all(s.max_speed == pytest.approx(top) for s in specs)
    assert speed.max() > 0.5  # and they do walk
    alone = walk([person("x", (0.0, 0.0), (8.0, 0.0), motion)], 600)
    v = np.hypot(*np.diff(alone[:, 0], axis=0).T) / DT
    # alone: at its v_pref
    assert v[-1] == pytest.approx(1.0, abs=1e-6 if motion == "orca" else 0.01)


def test_a_person_at_its_goal_stays_and_a_looping_one_comes_back():
    stay = person("s", (0.0, 0.0), (3.0, 0.0))
    loop = person("l", (0.0, 5.0), (3.0, 5.0), loop=True)
    P = walk([stay, loop], 2400)  # 12 s at 1 m/s
    assert np.hypot(*(P[-1, 0] - (3.0, 0.0))) < 0.35
    assert np.hypot(*(P[-400:, 0] - P[-1, 0]).T).max() < 0.05  # standing
    # The looping one walks out to its goal (within its radius of it) and back to its start, again
    # and again: 2.7 m legs, four of them in 12 s.
    dx = np.diff(P[:, 1, 0])
    turns = np.count_nonzero(np.diff(np.sign(dx[np.abs(dx) > 1e-6])) != 0)
    assert turns >= 3 and P[:, 1, 0].max() > 2.6 and P[:, 1, 0].min() < 0.4


def test_a_visible_robot_in_the_way_is_avoided_an_invisible_one_is_not():
    robot = RobotState(np.array([0.0, 0.0]), np.zeros(2), 0.25)
    for visible in (True, False):
        P = walk(
            [person("p", (-4.0, 0.05), (4.0, 0.05))],
            2000,
            robot=robot,
            config=CrowdConfig(visible=visible),
        )
        gap = np.hypot(*P[:, 0].T).min() - 0.55
        if visible:
            assert gap > 0.0  # stepped aside
            assert np.abs(P[:, 0, 1]).max() > 0.3
        else:
            assert gap < -0.45  # walked straight through where the robot stands
            assert np.abs(P[:, 0, 1] - 0.05).max() < 1e-9


def _standing_robot_scenario(visible: bool) -> dict:
    return {
        "name": "stand",
        "start": [0.0, 0.0, 0.0],
        "destination": [6.0, 6.0],
        "time_limit": 12.0,
        "crowd": {"visible": visible},
        "obstacles": [{"motion": "orca", "position": [-4.0, 0.05], "goal": [4.0, 0.0]}],
    }


@pytest.mark.parametrize("visible", [True, False])
def test_people_move_inside_the_physics_step_and_touch_the_robot_only_when_blind(visible):
    sim = Simulation(parse_scenario(_standing_robot_scenario(visible)), planner="straight")
    sim.reset()
    while not sim.done:
        sim.step((0.0, 0.0))  # the robot stands in the person's way
    m = sim.metrics()
    T = sim.obstacle_tracks
    assert T[-1, 0, 0] > 3.0  # the person got past
    if visible:
        assert m["collisions"] == 0 and m["min_mover_clearance"] > 0.0
    else:
        assert m["collisions"] >= 1 and m["min_mover_clearance"] < 0.0
        assert m["discomfort_frequency"] > 0.0


def test_social_force_people_stay_out_of_walls():
    """Through the doorway map's 0.9 m door and along its walls, every step clear of every wall by
    the person's radius (mocap bodies would pass through the walls; nothing else stops them)."""
    mp = load_map(C.map_path("doorway"))
    boxes = mp.box_array()
    specs = [
        person("a", (3.0, 2.7), (9.5, 2.7), "social_force"),
        person("b", (9.5, 2.9), (3.0, 2.5), "social_force"),
        person("c", (1.0, 0.8), (5.5, 4.6), "social_force", goals=((1.0, 4.6),), loop=True),
        person("d", (3.0, 4.5), (3.0, 0.2), "social_force"),
    ]  # a goal inside the wall
    P = walk(specs, 6000, boxes=boxes, bounds=mp.bounds)
    for k in range(len(specs)):
        clear = clearance_to_boxes(P[:, k], boxes, mp.bounds)
        assert clear.min() >= 0.3 - 1e-9, specs[k].name
    assert P[-1, 0, 0] > 8.0 and P[-1, 1, 0] < 4.0  # both went through the door


@pytest.mark.parametrize("motion", ["orca", "social_force"])
def test_a_seed_gives_the_same_crowd_step_for_step(motion):
    sc = generate("crowdnav-circle", 3)
    specs = [
        ObstacleSpec(name=o.name, position=o.position, radius=o.radius, motion=motion, goal=o.goal)
        for o in sc.obstacles
    ]
    robot = RobotState(np.array([0.0, -4.0]), np.array([0.0, 1.0]), 0.25)
    a = walk(specs, 1500, robot=robot)
    b = walk(specs, 1500, robot=robot)
    assert np.array_equal(a, b)
    # Advanced in stretches or step by step: the same positions, bit for bit.
    ms = MotionScripts(
        list(specs),
        np.zeros((0, 4)),
        OPEN,
        np.random.default_rng(0),
        crowd_config=CrowdConfig(visible=True),
    )
    c = np.array([ms.advance(DT, 1, robot)[0] for _ in range(1500)])
    assert np.array_equal(a, c)


@pytest.mark.parametrize("family", ["crowdnav-circle", "crowdnav-square", "crowdnav-circle-20"])
def test_crowdnav_families_draw_as_crowdnav_does(family):
    f = FAMILIES[family]
    for seed in range(5):
        sc = generate(family, seed)
        people = sc.obstacles
        assert len(people) == f.count[0] and all(
            o.motion == "orca" and o.radius == 0.3 for o in people
        )
        assert sc.goal_tolerance == 0.3 and sc.time_limit == 25.0 and sc.map is None
        starts = np.array([sc.start[:2], *[o.position for o in people]])
        goals = np.array([sc.destination, *[o.goal for o in people]])
        radii = np.array([0.25, *[o.radius for o in people]])
        for pts in (starts, goals):
            d = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
            need = radii[:, None] + radii[None] + CROWDNAV_DISCOMFORT
            np.fill_diagonal(d, np.inf)
            assert (d >= need - 1e-9).all()
        p, g = starts[1:], goals[1:]
        if "circle" in family:
            assert np.allclose(g, -p)  # the point opposite
            assert np.all(np.abs(np.hypot(*p.T) - CROWDNAV_CIRCLE) <= 0.5 * np.sqrt(2) + 1e-9)
        else:
            # crosses from one side to the other
            assert np.all(np.sign(p[:, 0]) != np.sign(g[:, 0]))
            assert np.all(np.abs(np.concatenate([p, g])) <= CROWDNAV_SQUARE / 2)
    # CrowdNav's two settings of every crowd: people who do not see the robot, and "-visible"
    seen = FAMILIES[family + "-visible"]
    assert not f.visible and seen.visible
    assert (seen.count, seen.radius, seen.speed) == (f.count, f.radius, f.speed)
    assert seen.motion == f.motion


@pytest.mark.parametrize(
    "change, key",
    [
        ({"speed": 1.0}, "speed"),  # a person walks at v_pref
        ({"goal": [1.0]}, "goal"),
        ({"goals": "x"}, "goals"),
        ({"loop": 1}, "loop"),
        ({"v_pref": -1.0}, "v_pref"),
        ({"goal": None}, "goal"),
    ],
)
def test_bad_person_keys_are_refused_naming_the_key(change, key):
    o = {"motion": "orca", "position": [-4.0, 0.0], "goal": [4.0, 0.0], **change}
    if change.get("goal", 0) is None:
        del o["goal"]
    with pytest.raises(ScenarioError, match=key):
        parse_scenario(
            {"name": "x", "start": [0.0, 0.0, 0.0], "destination": [5.0, 5.0], "obstacles": [o]}
        )


@pytest.mark.parametrize(
    "crowd, key",
    [
        ({"visible": "yes"}, "visible"),
        ({"period": 0.0}, "period"),
        ({"max_neighbors": 0}, "max_neighbors"),
        ({"anisotropy": 2.0}, "anisotropy"),
        ({"neighbour": 1.0}, "neighbour"),
    ],
)
def test_bad_crowd_keys_are_refused_naming_the_key(crowd, key):
    with pytest.raises(ScenarioError, match=key):
        parse_scenario(
            {"name": "x", "start": [0.0, 0.0, 0.0], "destination": [5.0, 5.0], "crowd": crowd}
        )


def test_a_person_defaults_to_crowdnavs_radius_and_speed():
    o = {"motion": "social_force", "position": [-4.0, 0.0], "goal": [4.0, 0.0]}
    sc = parse_scenario(
        {"name": "x", "start": [0.0, 0.0, 0.0], "destination": [5.0, 5.0], "obstacles": [o]}
    )
    o = sc.obstacles[0]
    assert o.radius == 0.3 and o.v_pref == 1.0 and o.moving and o.person
    assert sc.crowd == CrowdConfig() and not sc.crowd.visible
