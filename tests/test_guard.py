"""Footprint guard: the maths of the rollout and the box test, and contacts in MuJoCo that the
guarded command avoids and the raw one makes."""

import numpy as np
import pytest
from helpers import cup_points, jackal_box, plans_in_a_cup

from ddm_mujoco.nav.localgrid import scan_points
from ddm_mujoco.nav.planners.guard import Footprint, back_up, guard, rollout, touches
from ddm_mujoco.world.build import LidarConfig, WorldSpec, build_world
from ddm_mujoco.world.obstacles import ObstacleSpec
from ddm_mujoco.world.physics import Physics


def test_rollout_is_the_exact_unicycle():
    p = rollout((1.0, 2.0, 0.3), 1.0, 0.0, 2.0, 4)
    assert np.allclose(p[-1], [1 + 2 * np.cos(0.3), 2 + 2 * np.sin(0.3), 0.3])
    # A quarter circle of radius v / w = 2 m from heading 0: ends at (2, 2) facing +y.
    q = rollout((0.0, 0.0, 0.0), 1.0, 0.5, np.pi, 8)
    assert np.allclose(q[-1], [2.0, 2.0, np.pi / 2])
    assert np.allclose(np.hypot(q[:, 0], q[:, 1] - 2.0), 2.0)


def test_box_footprint_follows_the_heading():
    fp = Footprint(np.hypot(0.25, 0.2), (0.25, 0.2))
    pts = np.array([[0.24, 0.0], [0.0, 0.24]])
    assert touches(fp, np.array([[0.0, 0.0, 0.0]]), pts[:1], 0.0)[0]
    assert not touches(fp, np.array([[0.0, 0.0, 0.0]]), pts[1:], 0.0)[0]  # beside, beyond 0.2
    assert touches(fp, np.array([[0.0, 0.0, np.pi / 2]]), pts[1:], 0.0)[0]  # turned toward it
    assert not touches(fp, np.array([[0.0, 0.0, 0.0]]), pts[1:], 0.03)[0]
    assert touches(fp, np.array([[0.0, 0.0, 0.0]]), pts[1:], 0.05)[0]  # the margin grows it
    disc = Footprint(0.25)
    assert touches(disc, np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.24]]), 0.0)[0]


def jackal_beside_a_post():
    """The Jackal at the origin facing +x; a 5 cm post 0.36 m away at 70 degrees, clear of the
    box (0.508 x 0.430 m) but inside the circle its corners sweep (0.333 m)."""
    post = ObstacleSpec(
        "post",
        (0.36 * np.cos(np.radians(70)), 0.36 * np.sin(np.radians(70))),
        radius=0.05,
        height=1.0,
    )
    model, info = build_world(
        WorldSpec(
            start=(0.0, 0.0, 0.0),
            obstacles=(post,),
            robot="jackal",
            lidar=LidarConfig(beams=720, fov=360.0, range=5.0),
        ),
        0,
    )
    return Physics(model, info, np.random.default_rng(0)), info


def turn(ph, v, w, seconds=0.5):
    ph.set_unicycle(v, w)
    ph.step(round(seconds / ph.model.opt.timestep))
    return ph.monitor.count


def test_turning_into_the_post_touches_it_and_the_guarded_turn_does_not():
    ph, info = jackal_beside_a_post()
    assert info.robot_box == pytest.approx((0.254, 0.215))
    fp = Footprint(info.robot_radius, info.robot_box)
    hits = scan_points(ph.scan())
    assert len(hits) > 3
    v, w, changed = guard(fp, ph.pose(), 0.0, 1.5, hits)
    assert changed and (v, w) == (0.0, -1.5)  # the other way round
    assert turn(ph, v, w) == 0
    raw, _ = jackal_beside_a_post()
    assert turn(raw, 0.0, 1.5) >= 1  # the corner hits the post


def test_a_clear_command_passes_unchanged():
    ph, info = jackal_beside_a_post()
    fp = Footprint(info.robot_radius, info.robot_box)
    assert guard(fp, ph.pose(), 0.5, -0.5, scan_points(ph.scan())) == (0.5, -0.5, False)


def test_back_up_reverses_out_of_a_cup_and_refuses_when_boxed_in():
    fp = jackal_box()
    cup = cup_points(0.5)
    assert guard(fp, (0.0, 0.0, 0.0), 1.0, 0.0, cup)[:2] == (0.0, 0.0)  # nothing forward or turning
    v, w = back_up(fp, (0.0, 0.0, 0.0), cup, 0.3)
    assert v == -0.3 and w == 0.0
    poses = rollout((0.0, 0.0, 0.0), v, w, 1.0, 10)
    assert not touches(fp, poses, cup, 0.02).any() and poses[-1, 0] == pytest.approx(-0.3)
    behind = np.column_stack([np.full(41, -0.45), np.linspace(-0.4, 0.4, 41)])  # a wall behind too
    assert back_up(fp, (0.0, 0.0, 0.0), np.vstack([cup, behind]), 0.3) is None


def test_ddm_backs_up_after_the_guard_held_it_still_and_only_where_it_sees_behind():
    """The Jackal's box in a cup 0.5 m wide, its end 0.3 m ahead: the guard holds it still (no
    forward command and no turn fits); after ``backup_after`` s the planner reverses where its
    360-degree ring sees behind; with a 270-degree lidar and no mapped memory it never does."""
    from ddm_mujoco.nav.planners import make_planner

    for fov, backs in ((360.0, True), (270.0, False)):
        pl = make_planner("ddm", {"backup_after": 1.0}, 0.254, 1.0, footprint=jackal_box())
        cmds = [p.command for p in plans_in_a_cup(pl, fov, 8)]
        assert all(c == (0.0, 0.0) for c in cmds[:4]), cmds  # held still for the first second
        assert all(c[0] < 0.0 for c in cmds[4:]) is backs, cmds  # then backing up (or still held)


@pytest.mark.parametrize("creep,backs", [((1e-5, 0.0), True), ((0.05, 0.0), False)])
def test_a_guarded_creep_counts_as_held_still(monkeypatch, creep, backs):
    """The guard may halve a small command into a creep that goes nowhere (astar crept at 1e-5
    m/s in BARN 283 and never backed up): a guarded command under STILL_SPEED and STILL_TURN holds
    the robot still, so the back-up comes after ``backup_after`` s; a guarded crawl above it does
    not."""
    import ddm_mujoco.nav.planners.ddm as ddm_module
    from ddm_mujoco.nav.planners import make_planner

    monkeypatch.setattr(ddm_module, "guard", lambda fp, pose, v, w, pts: (*creep, True))
    pl = make_planner("ddm", {"backup_after": 1.0}, 0.254, 1.0, footprint=jackal_box())
    cmds = [p.command for p in plans_in_a_cup(pl, 360.0, 8)]
    assert all(c == creep for c in cmds[:4]), cmds
    assert all(c[0] < 0.0 for c in cmds[4:]) is backs, cmds
