"""Physics-level tests of the world: drive, lidar, contacts, obstacle scripts, determinism."""

import itertools

import numpy as np
import pytest

from ddm_mujoco.world.build import LidarConfig, WorldSpec, build_world
from ddm_mujoco.world.constants import map_path
from ddm_mujoco.world.lidar import raw_to_scan
from ddm_mujoco.world.maps import MapError, load_map, parse_map
from ddm_mujoco.world.obstacles import MotionScripts, ObstacleSpec
from ddm_mujoco.world.physics import Physics

WALL_MAP = """resolution: 1.0
origin: -10 -10
---
####################
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
#..................#
####################
"""


def make(world: WorldSpec, seed=0) -> Physics:
    model, info = build_world(world, seed)
    return Physics(model, info, np.random.default_rng(seed))


@pytest.mark.parametrize("v,omega", [(1.0, 0.0), (1.5, 0.0), (0.6, 0.5), (1.0, -0.8), (0.0, 1.0)])
def test_wheel_commands_give_commanded_speed_and_turn_rate(v, omega):
    ph = make(WorldSpec(floor_size=(60, 60)))
    ph.step(100)  # settle on the floor
    ph.set_unicycle(v, omega)
    ph.step(int(3.0 / ph.model.opt.timestep))
    fwd, lat, yaw_rate = np.mean(
        [ph.body_velocity() for _ in range(20) if ph.step(5) is None], axis=0
    )
    assert fwd == pytest.approx(v, abs=0.05 * max(abs(v), 0.2))
    assert yaw_rate == pytest.approx(omega, abs=0.05 * max(abs(omega), 0.2))
    assert abs(lat) < 0.02  # no sideways drift
    assert ph.tilt() < np.deg2rad(3)  # upright
    assert ph.monitor.count == 0


def test_beam_reads_a_wall_at_a_known_distance():
    m = parse_map(WALL_MAP)  # inner faces at x = +-9, y = +-9
    for x0, yaw in [(0.0, 0.0), (3.3, 0.0), (-2.0, np.pi / 2)]:
        ph = make(WorldSpec(map=m, start=(x0, 0.0, yaw), lidar=LidarConfig(range=30.0)))
        ph.step(50)
        scan = ph.scan()
        x, y, heading = ph.pose()
        fwd = 9.0 - x if yaw == 0.0 else 9.0 - y
        assert scan.ranges[0] == pytest.approx(fwd, abs=0.01)
        back = 9.0 + x if yaw == 0.0 else 9.0 + y
        assert scan.ranges[180] == pytest.approx(back, abs=0.01)
        # Every beam of a square room: distance to the square's boundary along the beam.
        a = heading + scan.angles
        tx = np.where(np.cos(a) > 1e-9, (9 - x) / np.maximum(np.cos(a), 1e-9), np.inf)
        tx = np.minimum(
            tx, np.where(np.cos(a) < -1e-9, (-9 - x) / np.minimum(np.cos(a), -1e-9), np.inf)
        )
        ty = np.where(np.sin(a) > 1e-9, (9 - y) / np.maximum(np.sin(a), 1e-9), np.inf)
        ty = np.minimum(
            ty, np.where(np.sin(a) < -1e-9, (-9 - y) / np.minimum(np.sin(a), -1e-9), np.inf)
        )
        np.testing.assert_allclose(scan.ranges, np.minimum(tx, ty), atol=0.01)


def test_empty_world_no_self_hits_and_no_hit_reads_range():
    ph = make(WorldSpec(floor_size=(60, 60)))
    ph.step(50)
    scan = ph.scan()
    assert not scan.hit.any()
    assert np.all(scan.ranges == scan.max_range)
    assert np.all(scan.ranges >= ph.info.robot_radius)


def test_no_hit_reading_becomes_range_in_one_place():
    s = raw_to_scan(np.array([-1.0, 3.0, 10.0, np.nan]), np.zeros(4), 10.0, 0.0, (0, 0, 0))
    assert list(s.ranges[:3]) == [10.0, 3.0, 10.0]
    assert list(s.hit) == [False, True, False, False]
    assert list(s.valid) == [True, True, True, False] and np.isnan(s.ranges[3])


def test_lidar_every_step_and_on_demand_agree():
    m = parse_map(WALL_MAP)
    a = make(WorldSpec(map=m, start=(1.0, 2.0, 0.3)))
    model, info = build_world(WorldSpec(map=m, start=(1.0, 2.0, 0.3)))
    b = Physics(model, info, np.random.default_rng(0), lidar_every_step=True)
    a.step(30)
    b.step(30)
    np.testing.assert_allclose(a.scan().ranges, b.scan().ranges, atol=1e-9)


def test_driving_into_a_wall_is_a_collision_with_that_wall():
    ph = make(WorldSpec(map=parse_map(WALL_MAP), start=(5.0, 0.0, 0.0)))
    ph.set_unicycle(1.0, 0.0)
    ph.step(int(6.0 / ph.model.opt.timestep))
    ev = ph.monitor.events
    assert len(ev) >= 1 and ev[0].obstacle == "wall"
    assert 3.0 < ev[0].onset < 4.5  # 3.75 m to go at 1 m/s after spin-up
    assert ev[0].peak_force > 0
    assert ph.monitor.min_clearance <= 0.0


@pytest.mark.parametrize("back", [0.02, 0.04, 0.3])
def test_contact_events_are_mujocos_touches_merged_within_the_rearm_time(back):
    """The robot drives into a static disc, backs off for ``back`` s and drives in again. Every
    event names the disc (never a robot geom), with a small positive penetration; the events are
    exactly the steps in which MuJoCo has a robot-disc contact, merged where the gap between two
    touches is shorter than REARM_TIME (step by step, ground truth from MjData.contact)."""
    from ddm_mujoco.world.contacts import REARM_TIME

    post = ObstacleSpec("post", (2.0, 0.0), radius=0.3, motion="static")
    ph = make(WorldSpec(floor_size=(20, 20), obstacles=(post,)))
    m, d, info = ph.model, ph.data, ph.info
    post_geom = next(g for g, label in info.geom_label.items() if label == "static:post")
    robot = set(int(g) for g in info.robot_geoms)
    touches = []
    for v, seconds in ((0.6, 3.5), (-0.6, back), (0.6, 1.5)):
        ph.set_unicycle(v, 0.0)
        for _ in range(int(seconds / m.opt.timestep)):
            ph.step(1)
            pairs = d.contact.geom[: d.ncon].tolist()
            if any({g0, g1} & robot and post_geom in (g0, g1) for g0, g1 in pairs):
                touches.append(float(d.time))
    expect = [[touches[0], touches[0]]]
    for t in touches[1:]:
        if t - expect[-1][1] < REARM_TIME - 1e-9:
            expect[-1][1] = t
        else:
            expect.append([t, t])
    ev = ph.monitor.events
    assert [e.onset for e in ev] == pytest.approx([a for a, _ in expect])
    assert [e.end for e in ev[:-1]] == pytest.approx([b for _, b in expect[:-1]])
    for e in ev:
        assert e.obstacle == "static:post" and e.geom == "static_post"
        assert 0.0 < e.max_penetration < 0.05 and e.peak_force > 0
    gap = max(b - a for a, b in itertools.pairwise(touches))
    if back == 0.02:  # contact broke for a few steps (0.06 s) and was made again: one event
        assert len(ev) == 1 and 2 * m.opt.timestep < gap < REARM_TIME
    if back >= 0.3:
        assert len(ev) == 2  # backed well off: a second collision


def test_mocap_obstacle_rams_a_standing_robot_and_pushes_it():
    ob = ObstacleSpec("ram", (-4.0, 0.0), radius=0.5, motion="linear", speed=1.0, heading=0.0)
    ph = make(WorldSpec(floor_size=(30, 30), obstacles=(ob,)))
    x0 = ph.pose()[0]
    ph.step(int(6.0 / ph.model.opt.timestep))
    assert ph.monitor.count >= 1
    assert ph.monitor.events[0].obstacle == "mover:ram"
    assert ph.pose()[0] - x0 > 1.0  # pushed along


def test_obstacle_passing_half_a_metre_away_is_no_collision():
    # Centre line at y = 1.25: the obstacle's surface passes 1.25 - 0.5 - 0.25 = 0.5 m from the
    # robot.
    ob = ObstacleSpec("pass", (-5.0, 1.25), radius=0.5, motion="linear", speed=1.0, heading=0.0)
    ph = make(WorldSpec(floor_size=(30, 30), obstacles=(ob,)))
    ph.step(int(10.0 / ph.model.opt.timestep))
    assert ph.monitor.count == 0
    assert ph.monitor.min_clearance == pytest.approx(0.5, abs=0.03)


def test_random_obstacle_stays_in_free_space_for_ten_minutes():
    hall = load_map(map_path("hall"))
    specs = [
        ObstacleSpec(f"r{i}", p, radius=2.5, motion="random", speed=1.0, turn_interval=3.0)
        for i, p in enumerate([(60.0, 35.0), (85.0, 60.0), (30.0, 95.0)])
    ]
    statics = np.array([[70.0, 30.0, 2.5]])
    ms = MotionScripts(
        specs, hall.box_array(), hall.bounds, np.random.default_rng(3), static_discs=statics
    )
    dt = 0.005
    worst = np.inf
    travelled = np.zeros(len(specs))
    prev = ms.pos.copy()
    for k in range(int(600 / dt)):
        ms.step(dt)
        if k % 10 == 0:  # exact check every 5 cm of travel
            c = ms.clearance(ms.pos) - ms.radius
            worst = min(worst, float(c.min()))
        travelled += np.hypot(*(ms.pos - prev).T)
        prev = ms.pos.copy()
    assert worst >= -1e-9
    assert np.all(travelled > 400)  # they kept moving (1 m/s for 600 s, minus bounces)


@pytest.mark.parametrize("linear", [True, False])  # random walks only: the slices' path
def test_batched_obstacle_steps_are_the_step_by_step_ones_bit_for_bit(linear):
    """``MotionScripts.advance`` (straight stretches as one array operation) gives exactly the
    positions, velocities, turn draws and wall budgets of one ``step`` at a time: random walks
    that turn and bounce off the hall's walls, with and without a linear mover."""
    hall = load_map(map_path("hall"))

    def scripts():
        specs = [
            ObstacleSpec(f"r{i}", p, radius=2.0, motion="random", speed=1.3, turn_interval=1.0)
            for i, p in enumerate([(60.0, 35.0), (85.0, 60.0), (30.0, 95.0)])
        ]
        if linear:
            specs.append(
                ObstacleSpec("l", (50.0, 50.0), radius=0.5, motion="linear", speed=0.7, heading=0.3)
            )
        return MotionScripts(specs, hall.box_array(), hall.bounds, np.random.default_rng(5))

    one, batch = scripts(), scripts()
    dt, bounced = 0.005, 0
    for chunk in (1, 10, 7, 50, 3) * 60:  # ~76 s
        step_by_step = []
        for _ in range(chunk):
            v = one.vel.copy()
            one.step(dt)
            bounced += int(np.any((np.sign(one.vel) != np.sign(v)) & (v != 0)))
            step_by_step.append(one.pos.copy())
        assert np.array_equal(batch.advance(dt, chunk), np.array(step_by_step))
        assert np.array_equal(batch.vel, one.vel) and np.array_equal(batch._budget, one._budget)
        assert batch.t == one.t
    assert bounced > 0  # the walls were met on the way


def test_mocap_rows_written_as_a_slice_or_by_index_give_the_same_run():
    """Physics writes the movers' mocap positions through a slice of MjData when their mocap ids
    are consecutive (as built) and by index otherwise: both runs are the same bit for bit."""
    from ddm_mujoco.world.physics import Physics

    obs = tuple(
        ObstacleSpec(f"m{i}", p, radius=0.5, motion="random", speed=1.0)
        for i, p in enumerate([(3.0, 0.5), (-3.0, -1.0), (0.0, 3.0)])
    )
    runs = []
    for by_index in (False, True):
        model, info = build_world(WorldSpec(map=parse_map(WALL_MAP), obstacles=obs), 0)
        ph = Physics(model, info, np.random.default_rng(3))
        assert ph._mocap_xy is not None  # the builder makes them consecutive
        if by_index:
            ph._mocap_xy = None
        ph.set_unicycle(0.6, 0.4)
        for _ in range(40):
            ph.step(10)
        runs.append((ph.data.qpos.copy(), ph.data.mocap_pos.copy(), ph.monitor.min_clearance))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2]


def test_clearances_of_many_steps_are_each_steps_clearance():
    """The batched clearance (robot footprint to wall box, static disc or mover surface) is, step
    by step, the distance worked out for that one position by hand."""
    import math

    from ddm_mujoco.world.contacts import ContactMonitor
    from ddm_mujoco.world.maps import clearance_to_boxes

    obs = (
        ObstacleSpec("m", (3.0, 0.5), radius=0.6, motion="random", speed=1.0),
        ObstacleSpec("s", (-4.0, 2.0), radius=0.8),
    )
    model, info = build_world(WorldSpec(map=parse_map(WALL_MAP), obstacles=obs), 0)
    mon = ContactMonitor(model, info)
    rng = np.random.default_rng(0)
    xy = rng.uniform(-8, 8, (40, 2))
    movers = rng.uniform(-8, 8, (40, 1, 2))
    many = mon.clearances(xy, movers)
    ((sx, sy, sr),) = info.static_discs
    near = [
        math.hypot(movers[j, 0, 0] - xy[j, 0], movers[j, 0, 1] - xy[j, 1]) - 0.6 - info.robot_radius
        for j in range(40)
    ]
    each = [
        min(
            min(
                float(clearance_to_boxes(xy[j : j + 1], info.wall_boxes)[0]),
                math.hypot(sx - xy[j, 0], sy - xy[j, 1]) - sr,
            )
            - info.robot_radius,
            near[j],
        )
        for j in range(40)
    ]
    assert np.allclose(many, each, rtol=0, atol=1e-12)
    assert np.allclose(mon.mover_clearances(xy, movers), near, rtol=0, atol=1e-12)
    assert mon.clearance(xy[7], movers[7]) == many[7]  # one position is a batch of one


def test_same_seed_gives_bit_identical_trajectories():
    def run(seed):
        obs = (
            ObstacleSpec("r", (3.0, 0.5), radius=0.6, motion="random", speed=1.0),
            ObstacleSpec("p", (-3.0, -3.0), radius=0.5, motion="patrol", waypoints=((3, -3),)),
        )
        ph = make(WorldSpec(map=parse_map(WALL_MAP), obstacles=obs), seed)
        ph.set_unicycle(0.8, 0.3)
        out = []
        for _ in range(300):
            ph.step(5)
            out.append(np.concatenate([ph.data.qpos, ph.scripts.pos.ravel()]))
        return np.array(out)

    a, b, c = run(1), run(1), run(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_map_boxes_are_few_and_cover_exactly_the_occupied_cells():
    hall = load_map(map_path("hall"))
    assert len(hall.boxes) < 30
    assert hall.size == (105.0, 120.0)
    cover = np.zeros_like(hall.occupied, dtype=int)
    for b in hall.boxes:
        x0, x1 = round(b.cx - b.hx), round(b.cx + b.hx)
        y0, y1 = round(b.cy - b.hy), round(b.cy + b.hy)
        cover[y0:y1, x0:x1] += 1
    assert np.array_equal(cover, hall.occupied.astype(int))


@pytest.mark.parametrize(
    "text,match",
    [
        ("resolution: 1\n---\n#.x\n", "unexpected characters"),
        ("resolution: 1\n---\n##\n#\n", "cells"),
        ("origin: 0 0\n---\n##\n", "resolution"),
        ("resolution: 1\nsize: 3\n---\n##\n", "unknown key 'size'"),
        ("resolution: 1\n", "no grid"),
        ("resolution: -1\n---\n#\n", "resolution must be > 0"),
    ],
)
def test_bad_map_files_name_the_problem(text, match):
    with pytest.raises(MapError, match=match):
        parse_map(text, source="bad.txt")


def test_missing_map_file():
    with pytest.raises(MapError, match="not found"):
        load_map("/nonexistent/map.txt")


@pytest.mark.parametrize("v,omega", [(2.0, 0.0), (1.0, 0.8), (0.0, 1.2)])
def test_jackal_preset_drives_as_commanded(v, omega):
    ph = make(
        WorldSpec(
            robot="jackal", floor_size=(60, 60), lidar=LidarConfig(beams=720, fov=270.0, range=5.0)
        )
    )
    ph.step(100)
    ph.set_unicycle(v, omega)
    ph.step(int(3.0 / ph.model.opt.timestep))
    fwd, lat, yaw_rate = np.mean(
        [ph.body_velocity() for _ in range(20) if ph.step(5) is None], axis=0
    )
    assert fwd == pytest.approx(v, abs=0.05 * max(abs(v), 0.2))
    assert yaw_rate == pytest.approx(omega, abs=0.05 * max(abs(omega), 0.2))
    assert abs(lat) < 0.02 and ph.tilt() < np.deg2rad(3)
    assert ph.info.robot_radius == pytest.approx(np.hypot(0.254, 0.215))
    scan = ph.scan()
    assert scan.ranges.size == 720 and not scan.hit.any()
    assert np.degrees(scan.angles[0]) == pytest.approx(-135)
    assert np.degrees(scan.angles[-1]) == pytest.approx(135)
