"""Tracking from scans against MuJoCo's ground truth, and planning against the predictions."""

from dataclasses import replace

import numpy as np
import pytest

from ddm_mujoco.nav.kinematics import arcs
from ddm_mujoco.nav.prediction import (
    HOLD_GAIN,
    PredictionConfig,
    blocked_in_time,
    choose_speed,
    dynamic_clearance,
    follow,
    steer,
)
from ddm_mujoco.nav.tracking import (
    Track,
    Tracker,
    TrackerConfig,
    fit_disc,
    segments,
    split_at_peaks,
)
from ddm_mujoco.scenario import builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode
from ddm_mujoco.world.build import WorldSpec, build_world
from ddm_mujoco.world.lidar import raw_to_scan
from ddm_mujoco.world.obstacles import ObstacleSpec
from ddm_mujoco.world.physics import Physics

PERIOD = 0.25  # s between scans, as ddm plans


def _standing_robot(obstacles, *, start=(0.0, 0.0, 0.0)):
    model, info = build_world(WorldSpec(start=start, obstacles=tuple(obstacles)), 0)
    return Physics(model, info, np.random.default_rng(0))


def _scans(ph, seconds):
    """(time, scan, true positions, true velocities) every PERIOD with the robot standing still."""
    out = []
    steps = round(PERIOD / ph.model.opt.timestep)
    for _ in range(int(seconds / PERIOD)):
        out.append((ph.time, ph.scan(), ph.scripts.pos.copy(), ph.scripts.vel.copy()))
        ph.step(steps)
    return out


def _seen(scan, centre, radius):
    """Beams that end on the disc's surface (what "in view" means)."""
    x, y, yaw = scan.origin
    a = yaw + scan.angles[scan.hit]
    r = scan.ranges[scan.hit]
    pts = np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])
    return int(np.count_nonzero(np.abs(np.hypot(*(pts - centre).T) - radius) < 0.05))


@pytest.mark.parametrize(
    ("radius", "speed", "start", "heading"),
    [(2.5, 1.0, (-13.0, 4.0), 0.0), (0.3, 1.5, (11.0, -3.0), np.pi)],
)
def test_velocity_error_within_a_second_of_coming_into_view(radius, speed, start, heading):
    ob = ObstacleSpec("m", start, radius=radius, motion="linear", speed=speed, heading=heading)
    ph = _standing_robot([ob])
    tracker = Tracker()
    first = None
    errors = []
    for t, scan, pos, vel in _scans(ph, 12.0):
        tracks = tracker.update(scan)
        if _seen(scan, pos[0], radius) < 3:
            continue
        first = t if first is None else first
        if t - first < 1.0 - 1e-9:
            continue
        near = [tr for tr in tracks if np.hypot(*(tr.position - pos[0])) < radius + 0.5]
        assert near, f"no track of the obstacle at t = {t:.2f} (in view since {first:.2f})"
        tr = min(near, key=lambda c: np.hypot(*(c.position - pos[0])))
        assert tr.moving
        errors.append(float(np.hypot(*(tr.velocity - vel[0]))))
        assert abs(tr.radius - radius) < 0.1 * radius + 0.05
        assert abs(tr.turn_rate) <= 0.1  # a straight line: no turn
    assert first is not None and len(errors) >= 8
    assert max(errors) <= 0.15, errors


def _tracked_ahead(ob: ObstacleSpec, seconds: float, t_from: float, config=None):
    """The robot standing, ``ob`` tracked for ``seconds``: per scan from ``t_from`` s, (time, the
    track nearest the obstacle, the obstacle's true centre 1 s later)."""
    ph = _standing_robot([ob])
    tracker = Tracker(config)
    scans = _scans(ph, seconds)
    horizon = round(1.0 / PERIOD)
    out = []
    for k, (t, scan, pos, _) in enumerate(scans[:-horizon]):
        tracks = tracker.update(scan)
        if t < t_from:
            continue
        tr = min(tracks, key=lambda c: np.hypot(*(c.position - pos[0])))
        out.append((t, tr, scans[k + horizon][2][0]))
    return out


def _moving_per_scan(ob, seconds, config=None):
    """Whether the tracker has a moving track at each scan of a standing robot, checking that a
    moving track has about the disc's true velocity."""
    ph = _standing_robot([ob])
    tracker = Tracker(config or TrackerConfig())
    moving = []
    for t, scan, _, vel in _scans(ph, seconds):
        tracks = tracker.update(scan)  # none at the first scan: a track shows from its second
        assert len(tracks) == (t > 0)
        moving.append(any(tr.moving for tr in tracks))
        for tr in tracks:
            if tr.moving:
                assert np.hypot(*(tr.velocity - vel[0])) < 0.3, (t, tr.velocity)
    return moving


def test_a_person_walking_at_the_robot_from_the_start_is_moving_within_half_a_second():
    """A disc whose surface is 2 m away at the start, walking at the robot at 1 m/s (contact within
    1.5 s): it is within ``early_reach`` when the second scan tests it against the first, so its
    track moves from the second scan (0.25 s) with about its velocity; with that evidence counted
    as one scan of ``evidence_cycles`` (``early_confirm = false``) from the third (0.5 s); with
    ``early_reach = 0`` it waits for a full motion window (0.75 s)."""
    ob = ObstacleSpec("p", (2.3, 0.0), radius=0.3, motion="linear", speed=1.0, heading=np.pi)
    assert _moving_per_scan(ob, 1.0) == [False, True, True, True]
    counted = _moving_per_scan(ob, 1.0, TrackerConfig(early_confirm=False))
    assert counted == [False, False, True, True]
    late = _moving_per_scan(ob, 1.0, TrackerConfig(early_reach=0.0))
    assert late == [False, False, False, True]


def test_early_evidence_confirms_a_near_person_at_the_second_scan():
    """A disc whose surface is 0.4 m away at the start walking at the robot at 1 m/s (contact at
    0.4 s): the second scan's early evidence confirms its track at once, so it is moving at 0.25 s
    with about its velocity; with ``early_confirm = false`` not before the third scan (0.5 s, too
    late to get out of its way)."""
    ob = ObstacleSpec("p", (0.7, 0.0), radius=0.3, motion="linear", speed=1.0, heading=np.pi)
    assert _moving_per_scan(ob, 0.5) == [False, True]
    assert _moving_per_scan(ob, 0.5, TrackerConfig(early_confirm=False)) == [False, False]


def test_a_far_person_at_the_start_waits_for_a_full_motion_window():
    """The same walk from 4 m (surface 3.7 m from the lidar, beyond ``early_reach``): no early
    evidence, the track moves from a full motion window on (0.75 s), with ``early_confirm`` or
    without; with ``early_reach = 5`` it is a near one (moving at 0.25 s, or at 0.5 s with
    ``early_confirm = false``)."""
    ob = ObstacleSpec("p", (4.0, 0.0), radius=0.3, motion="linear", speed=1.0, heading=np.pi)
    assert _moving_per_scan(ob, 1.0) == [False, False, False, True]
    counted = TrackerConfig(early_confirm=False)
    assert _moving_per_scan(ob, 1.0, counted) == [False, False, False, True]
    assert _moving_per_scan(ob, 1.0, TrackerConfig(early_reach=5.0)) == [False, True, True, True]
    near = TrackerConfig(early_reach=5.0, early_confirm=False)
    assert _moving_per_scan(ob, 1.0, near) == [False, False, True, True]


def test_turn_rate_of_a_disc_circling_the_robot_and_its_turning_prediction():
    """A disc driven round a 3 m circle at 1.2 m/s (0.4 rad/s): the tracker's turn rate matches
    within 0.1 rad/s once it has been tracked for 2 s, and the turning prediction 1 s ahead is
    nearer the truth than the straight one."""
    R, v = 3.0, 1.2
    ang = np.linspace(0.0, 1.5 * np.pi, 49)
    way = tuple((R * np.cos(a), R * np.sin(a)) for a in ang[1:])
    ob = ObstacleSpec("c", (R, 0.0), radius=0.3, motion="patrol", speed=v, waypoints=way)
    run = _tracked_ahead(ob, 10.0, 2.5)
    for t, tr, truth in run:
        assert tr.moving
        assert abs(tr.turn_rate - v / R) <= 0.1, (t, tr.turn_rate)
        turned = np.hypot(*(tr.predict(1.0, turn=True)[0] - truth))
        straight = np.hypot(*(tr.predict(1.0)[0] - truth))
        assert turned < straight and turned < 0.15, (t, turned, straight)
    assert len(run) >= 20


def _corner_run(config: TrackerConfig):
    """A disc at 1.4 m/s that turns 75 degrees at a corner and goes on straight: per scan from 1 s
    after the corner, the turn rate of its track and its turning prediction's miss 1 s ahead."""
    v, corner = 1.4, np.array([-1.0, -4.0])
    turn = np.radians(75.0)
    way = (tuple(corner), tuple(corner + 8.0 * np.array([np.cos(turn), np.sin(turn)])))
    ob = ObstacleSpec("k", (-7.0, -4.0), radius=0.3, motion="patrol", speed=v, waypoints=way)
    out = []
    for t, tr, truth in _tracked_ahead(ob, 9.0, 6.0 / v + 1.0, config):
        assert tr.moving
        out.append((t, tr.turn_rate, float(np.hypot(*(tr.predict(1.0, turn=True)[0] - truth)))))
    return out


def test_turn_rate_of_a_disc_that_changes_direction_once_settles_to_a_straight_line():
    """A disc that turns 75 degrees at a corner and goes on straight (as the ``random`` and
    ``patrol`` scripts do): the filter's velocity swings round over a few scans, which reads as a
    turn; 1 s after the corner the turn rate is back within 0.15 rad/s of zero and the turning
    prediction 1 s ahead within 0.2 m of the truth. With the smoothing alone
    (``turn_settle = 0``) the estimate still holds a third of a rad/s or more then."""
    run = _corner_run(TrackerConfig())
    assert len(run) >= 8
    for t, w, miss in run:
        assert abs(w) <= 0.15 and miss < 0.2, (t, w, miss)
    smoothed = _corner_run(TrackerConfig(turn_settle=0.0))
    assert abs(smoothed[0][1]) >= 0.3, smoothed[0]


def test_static_hall_gives_no_moving_track():
    """paper-static: walls and static obstacles of the hall map, the robot driving 180 s."""
    sc = load_scenario(builtin_path("paper-static"))
    ep = run_episode(sc, keep_plans=True)
    assert ep.metrics["outcome"] == "success"
    fastest = max((tr.speed for _, tracks in ep.tracks for tr in tracks), default=0.0)
    moving = sum(tr.moving for _, tracks in ep.tracks for tr in tracks)
    assert fastest <= 0.2 and moving == 0
    assert sum(len(tracks) for _, tracks in ep.tracks) > 0  # it did track the static discs


def test_crossing_obstacles_keep_their_identities():
    """Two discs cross in front of the robot in opposite directions at different depths; the near
    one hides the far one for a moment."""
    obs = [
        ObstacleSpec("near", (-6.0, 4.0), radius=0.5, motion="linear", speed=1.0, heading=0.0),
        ObstacleSpec("far", (6.0, 7.0), radius=0.5, motion="linear", speed=1.0, heading=np.pi),
    ]
    ph = _standing_robot(obs)
    tracker = Tracker()
    ids: list[set] = [set(), set()]
    for _t, scan, pos, _vel in _scans(ph, 11.0):
        tracks = tracker.update(scan)
        for k in range(2):
            if _seen(scan, pos[k], 0.5) < 3:
                continue
            near = [tr for tr in tracks if np.hypot(*(tr.position - pos[k])) < 0.6]
            if near:
                ids[k].add(min(near, key=lambda c: np.hypot(*(c.position - pos[k]))).id)
    assert len(ids[0]) == 1 and len(ids[1]) == 1 and ids[0] != ids[1], ids


def test_segments_and_disc_fit_are_exact_on_a_clean_arc():
    angles = np.deg2rad(np.arange(360.0))
    centre, r = np.array([5.0, 1.0]), 0.8
    # Exact ranges to the disc (nearest intersection) and nothing else in range.
    d = np.column_stack([np.cos(angles), np.sin(angles)])
    b = d @ centre
    disc = b**2 - (centre @ centre - r**2)
    raw = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0)), -1.0)
    raw = np.where(raw > 0, raw, -1.0)
    scan = raw_to_scan(raw, angles, 10.0, 0.0, (0.0, 0.0, 0.0))
    segs = segments(scan, TrackerConfig())
    assert len(segs) == 1
    idx = segs[0]
    pts = np.column_stack([raw[idx] * np.cos(angles[idx]), raw[idx] * np.sin(angles[idx])])
    c, rad = fit_disc(pts, (0.0, 0.0, 0.0), TrackerConfig())
    assert np.hypot(*(c - centre)) < 1e-6 and abs(rad - r) < 1e-6


def _disc_ranges(angles, discs):
    """Exact lidar ranges from the origin to the nearest of ``discs`` ((centre, radius) pairs)."""
    d = np.column_stack([np.cos(angles), np.sin(angles)])
    out = np.full(len(angles), np.inf)
    for centre, r in discs:
        c = np.asarray(centre, float)
        b = d @ c
        disc = b**2 - (c @ c - r**2)
        hit = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0)), np.inf)
        out = np.minimum(out, np.where(hit > 0, hit, np.inf))
    return np.where(np.isfinite(out), out, -1.0)


def test_two_discs_meeting_in_view_are_two_segments_and_two_exact_fits():
    """Two 0.8 m discs side by side 5 m ahead, 1.5 m apart (overlapping, as scripted discs may):
    their near sides join without a range jump the gap test sees, at a range peak where their
    surfaces cross (4.72 m, 0.5 m beyond the near sides). Split there, each side fits its own
    disc exactly."""
    angles = np.deg2rad(np.arange(-60.0, 60.0, 0.25))
    discs = [((5.0, 0.75), 0.8), ((5.0, -0.75), 0.8)]
    raw = _disc_ranges(angles, discs)
    scan = raw_to_scan(raw, angles, 10.0, 0.0, (0.0, 0.0, 0.0))
    joined = [i for i in segments(scan, TrackerConfig(split_prominence=100.0)) if len(i) > 2]
    assert len(joined) == 1  # without the split: one segment over both discs
    segs = [i for i in segments(scan, TrackerConfig()) if len(i) > 2]
    assert len(segs) == 2
    fits = []
    for idx in segs:
        idx = idx[1:-1]  # the peak beam may belong to either disc: leave the ends out
        pts = np.column_stack([raw[idx] * np.cos(angles[idx]), raw[idx] * np.sin(angles[idx])])
        fits.append(fit_disc(pts, (0.0, 0.0, 0.0), TrackerConfig()))
    for (c, rad), (centre, r) in zip(sorted(fits, key=lambda f: -f[0][1]), discs, strict=True):
        assert np.hypot(*(c - centre)) < 1e-6 and abs(rad - r) < 1e-6
    # A single disc's near side has one range minimum and no interior peak: never split.
    one = _disc_ranges(angles, discs[:1])
    ok = np.flatnonzero(one > 0)
    assert len(split_at_peaks(ok, one, 0.0)) == 1


def test_a_wall_is_structure_not_a_track():
    angles = np.deg2rad(np.linspace(-60, 60, 121))
    raw = 3.0 / np.cos(angles)  # the wall x = 3
    scan = raw_to_scan(np.where(raw < 10, raw, -1.0), angles, 10.0, 0.0, (0.0, 0.0, 0.0))
    tr = Tracker()
    for k in range(6):
        tracks = tr.update(raw_to_scan(scan.ranges, angles, 10.0, 0.25 * k, (0.0, 0.0, 0.0)))
    assert tracks == ()


def _track(p, v, r=0.5):
    P = np.diag([0.0025, 0.0025, 0.0025, 0.0025])
    return Track(0, np.array(p, float), np.array(v, float), r, P, 2.0, True, 0.0)


def test_track_prediction_and_its_uncertainty_grow_with_time():
    tr = _track((1.0, 2.0), (0.5, -1.0))
    assert np.allclose(tr.predict([0.0, 2.0]), [[1.0, 2.0], [2.0, 0.0]])
    s = tr.sigma([0.0, 1.0, 2.0])
    assert s[0] == pytest.approx(0.05) and np.all(np.diff(s) > 0)


def test_grid_points_in_a_crossers_way_are_blocked_at_arrival_time():
    """A disc crossing at 1 m/s from (-6, 4) along y = 4, the robot at the origin at 1 m/s: it
    reaches (0, 4) after 4 s, 1.5 m ahead of the disc (free); (-2, 4) after 4.5 s, when the disc is
    there (blocked); (-4, 4) after 5.7 s, 3.7 m behind the disc (free)."""
    c = PredictionConfig(horizon=6.0)
    tr = _track((-6.0, 4.0), (1.0, 0.0))
    pts = np.array([[0.0, 4.0], [-2.0, 4.0], [-4.0, 4.0], [0.0, -3.0]])
    t = np.hypot(*pts.T) / 1.0
    blocked = blocked_in_time(pts, t, [tr], 0.25, c)
    assert blocked.tolist() == [False, True, False, False]
    assert not blocked_in_time(pts, t, [], 0.25, c).any()
    # too far ahead
    assert not blocked_in_time(pts, t, [tr], 0.25, PredictionConfig(horizon=2.0)).any()


def _evasion(ch, speed=1.0, pose=(0.0, 0.0, 0.0)):
    """(T, 2) roll-out of an evading choice over the speed check's horizon."""
    c = PredictionConfig()
    times = np.arange(1, round(c.speed_horizon / c.dt) + 1) * c.dt
    if ch.heading is not None:
        return steer(pose, [ch.heading], [ch.speed], times)[0]
    v, w = ch.command
    tt = np.minimum(times, c.backoff / abs(v)) if v < 0 else times
    X, Y, _ = arcs(pose, [v], [w], tt[None, :])
    return np.column_stack([X[0], Y[0]])


def test_speed_choice_sees_a_disc_curving_into_the_path_only_with_its_turn_rate():
    """A disc 1.6 m right of the robot's straight path, moving along it at 1 m/s but turning
    toward it at 0.8 rad/s: straight, it passes 0.87 m clear; turning, it crosses the path ahead,
    and the robot yields."""
    P = np.diag([0.0025] * 4)
    tr = Track(
        0, np.array([1.0, -1.6]), np.array([1.0, 0.0]), 0.3, P, 2.0, True, 0.0, turn_rate=0.8
    )
    path = np.column_stack([np.linspace(0.0, 4.0, 9), np.zeros(9)])
    straight = choose_speed(path, 1.0, [tr], 0.3, np.zeros((0, 2)), PredictionConfig(turn=False))
    turning = choose_speed(path, 1.0, [tr], 0.3, np.zeros((0, 2)), PredictionConfig(turn=True))
    assert straight.factor == 1.0 and not straight.evading
    assert turning.factor < 1.0 or turning.evading
    # The turning prediction: a circle of radius v / w = 1.25 m through the disc's centre.
    c = np.array([1.0, -1.6 + 1.25])
    assert np.allclose(np.hypot(*(tr.predict(np.linspace(0, 3, 7), turn=True) - c).T), 1.25)


def test_speed_choice_yields_to_a_crosser_and_evades_a_rammer():
    c = PredictionConfig()
    path = np.array([[0.0, 0.0], [4.0, 0.0]])
    crosser = _track((1.5, -1.5), (0.0, 1.0))  # will be at (1.5, 0) in 1.5 s
    ch = choose_speed(path, 1.0, [crosser], 0.25, np.zeros((0, 2)), c)
    assert not ch.evading and ch.factor < 1.0 and ch.clearance >= 0
    free = choose_speed(path, 1.0, [_track((1.5, -5.0), (0.0, -1.0))], 0.25, np.zeros((0, 2)), c)
    assert free.factor == 1.0 and not free.evading
    rammer = _track((3.0, 0.0), (-1.5, 0.0))  # comes straight at the robot along its path
    times = np.arange(1, 21) * c.dt
    need = 0.25 + c.margin
    stand = dynamic_clearance(np.zeros((1, 20, 2)), times, [rammer], c).min() - need
    ch = choose_speed(path, 1.0, [rammer], 0.25, np.zeros((0, 2)), c)
    assert ch.evading
    traj = _evasion(ch)
    got = dynamic_clearance(traj[None], times, [rammer], c).min() - need
    assert got == pytest.approx(ch.clearance) and got > stand + 0.5  # out of its way
    # A robot facing away from its path turns before it moves: the roll-out says so.
    back = follow(path, (0.0, 0.0, np.pi), np.array([1.0]), times)[0]
    assert np.hypot(*back[2]) < 0.05 and back[-1, 0] > 0.3
    wall = np.column_stack([np.linspace(-3, 3, 61), np.full(61, -0.45)])  # a wall beside the robot
    ch2 = choose_speed(path, 1.0, [rammer], 0.25, wall, c)
    assert ch2.evading and ch2.command[0] < 0  # it backs away from the rammer, never into the wall
    traj = _evasion(ch2)
    assert np.min(np.hypot(traj[:, None, 0] - wall[:, 0], traj[:, None, 1] - wall[:, 1])) > 0.25


def test_a_longer_speed_horizon_slows_for_a_crosser_met_after_two_seconds():
    """A person 2.8 m to the side of the robot's way at x = 3 m walks across it at 1 m/s: at full
    speed the robot is 0.32 m clear of the margin for the first 2 s and in contact at 2.9 s. The
    speed control that looks 2 s ahead drives on at V; the one that looks 3 s ahead slows to a
    speed whose 3 s roll-out keeps the margin."""
    path = np.array([[0.0, 0.0], [6.0, 0.0]])
    crosser = _track((3.0, -2.8), (0.0, 1.0), r=0.3)
    need = 0.25 + PredictionConfig().margin
    times = np.arange(1, 31) * 0.1
    full = follow(path, (0.0, 0.0, 0.0), np.array([1.0]), times)
    clear = dynamic_clearance(full, times, [crosser], PredictionConfig())[0] - need
    assert clear[:20].min() > 0.3 and clear.min() < -PredictionConfig().margin  # contact at 2.9 s
    two = choose_speed(path, 1.0, [crosser], 0.25, np.zeros((0, 2)), PredictionConfig())
    assert two.factor == 1.0 and not two.evading
    c3 = PredictionConfig(speed_horizon=3.0)
    three = choose_speed(path, 1.0, [crosser], 0.25, np.zeros((0, 2)), c3)
    assert not three.evading and three.factor < 1.0
    slow = follow(path, (0.0, 0.0, 0.0), np.array([three.factor]), times)
    assert dynamic_clearance(slow, times, [crosser], c3).min() - need == pytest.approx(
        three.clearance
    )
    assert three.clearance >= 0.0


def test_the_speed_control_looks_past_the_horizon_only_within_a_tracks_reach():
    """Beyond ``horizon`` (2 s) a prediction counts while its track has travelled at most ``reach``
    (3 m): a person at 1 m/s who meets the robot's way at 2.9 s slows it; a disc at 2 m/s that
    meets it at 2.9 s has travelled 5.8 m by then, and the robot drives on at V."""
    path = np.array([[0.0, 0.0], [6.0, 0.0]])
    c = PredictionConfig(speed_horizon=3.0, reach=3.0)
    walker = _track((3.0, -2.8), (0.0, 1.0), r=0.3)
    disc = _track((3.0, -5.6), (0.0, 2.0), r=0.3)
    times = np.arange(1, 31) * 0.1
    full = follow(path, (0.0, 0.0, 0.0), np.array([1.0]), times)
    for tr in (walker, disc):  # both in contact with the robot at full speed near 2.9 s ...
        assert dynamic_clearance(full, times, [tr], PredictionConfig())[0].min() < 0.25
    # ... and clear of it for the first 2 s
    assert dynamic_clearance(full[:, :20], times[:20], [disc], c).min() > 0.6
    seen = dynamic_clearance(full, times, [disc], c)[0]
    assert np.all(np.isinf(seen[20:])) and np.all(np.isfinite(seen[:20]))
    assert np.all(np.isfinite(dynamic_clearance(full, times, [walker], c)))
    slowed = choose_speed(path, 1.0, [walker], 0.25, np.zeros((0, 2)), c)
    assert not slowed.evading and slowed.factor < 1.0
    on = choose_speed(path, 1.0, [disc], 0.25, np.zeros((0, 2)), c)
    assert on.factor == 1.0 and not on.evading
    no_reach = choose_speed(path, 1.0, [disc], 0.25, np.zeros((0, 2)), replace(c, reach=0.0))
    assert no_reach.factor < 1.0 or no_reach.evading


def test_an_evasion_outruns_a_chaser_faster_than_v_only_with_the_sprint():
    """Walls 0.7 m either side, a 0.5 m disc 1.5 m behind at 1.5 m/s: at V = 1 m/s every way
    ends in contact (sideways is a wall, back is the disc); driving off at 2 m/s keeps clear."""
    c = PredictionConfig()
    path = np.array([[0.0, 0.0], [6.0, 0.0]])
    xs = np.linspace(-3, 9, 121)
    walls = np.vstack(
        [
            np.column_stack([xs, np.full_like(xs, 0.7)]),
            np.column_stack([xs, np.full_like(xs, -0.7)]),
        ]
    )
    chaser = _track((-1.5, 0.0), (1.5, 0.0))
    plain = choose_speed(path, 1.0, [chaser], 0.25, walls, c)
    assert plain.clearance < 0  # the best at V (on along the path at V) still meets the disc
    fast = choose_speed(path, 1.0, [chaser], 0.25, walls, c, sprint=2.0)
    assert fast.evading and fast.speed == 2.0 and abs(np.cos(fast.heading) - 1.0) < 1e-9
    assert fast.clearance >= 0


def test_a_sprint_never_drives_into_a_wall_beyond_what_v_reaches():
    """The chaser's corridor closed by a wall 3.2 m ahead: beyond what the robot covers at V in
    the speed check's 2 s (plus its radius and 0.5 m), within what the sprint covers. Whatever
    evasion is chosen keeps the robot's circle (+ 0.05 m) off every hit, the end wall's too (here
    none does: the robot stays on its path, which ends before the wall)."""
    c = PredictionConfig()
    path = np.array([[0.0, 0.0], [3.0, 0.0]])
    xs = np.linspace(-3, 3.2, 63)
    ys = np.linspace(-0.7, 0.7, 15)
    walls = np.vstack(
        [
            np.column_stack([xs, np.full_like(xs, 0.7)]),
            np.column_stack([xs, np.full_like(xs, -0.7)]),
            np.column_stack([np.full_like(ys, 3.2), ys]),
        ]
    )
    chaser = _track((-1.5, 0.0), (1.5, 0.0))
    ch = choose_speed(path, 1.0, [chaser], 0.25, walls, c, sprint=2.0)
    if ch.evading:
        traj = _evasion(ch)
        gap = np.hypot(traj[:, None, 0] - walls[:, 0], traj[:, None, 1] - walls[:, 1]).min()
        assert gap >= 0.25 + 0.05 - 1e-9, ch
    else:
        assert ch.factor == 1.0  # the path's own speed: it keeps ahead of the chaser longest


def test_the_last_evasion_is_held_while_it_is_about_as_good():
    """A disc coming head-on, a hair to one side: turning away from it is best; the mirror-image
    evasion, chosen last cycle, is held (it is as good to within the hold's tolerance)."""
    c = PredictionConfig()
    path = np.array([[0.0, 0.0], [4.0, 0.0]])
    left_ram = _track((3.0, 0.02), (-1.5, 0.0))
    right_ram = _track((3.0, -0.02), (-1.5, 0.0))
    last = choose_speed(path, 1.0, [right_ram], 0.25, np.zeros((0, 2)), c)
    now = choose_speed(path, 1.0, [left_ram], 0.25, np.zeros((0, 2)), c)
    assert last.evading and now.evading and now != last  # mirror images
    held = choose_speed(path, 1.0, [left_ram], 0.25, np.zeros((0, 2)), c, previous=last)
    assert (held.heading, held.speed, held.command) == (last.heading, last.speed, last.command)
    # Not when it is clearly worse: the last evasion was into the disc's way.
    into = choose_speed(path, 1.0, [_track((3.0, 2.0), (-1.5, -1.5))], 0.25, np.zeros((0, 2)), c)
    assert (
        choose_speed(
            path, 1.0, [_track((3.0, -2.0), (-1.5, 1.5))], 0.25, np.zeros((0, 2)), c, previous=into
        )
        != into
    )


def test_an_evasion_that_has_got_clear_is_not_held_away_from_the_way_on():
    """A disc coming head-on at 1 m/s from 3 m: turning off either side and driving away keeps
    clear of it. The last cycle's evasion (south) is held, as good as the mirror image, until a
    clear evasion ends HOLD_GAIN m nearer the point evasions make for (north of the robot here);
    with no last evasion that point alone decides the side."""
    c = PredictionConfig()
    path = np.array([[0.0, 0.0], [4.0, 0.0]])
    ram, none = [_track((3.0, 0.0), (-1.0, 0.0))], np.zeros((0, 2))
    south = choose_speed(path, 1.0, ram, 0.25, none, c, toward=np.array([0.0, -3.0]))
    assert south.evading and np.sin(south.heading) < 0 and south.clearance >= 0
    held = choose_speed(path, 1.0, ram, 0.25, none, c, previous=south)
    assert (held.heading, held.speed) == (south.heading, south.speed)
    north = choose_speed(path, 1.0, ram, 0.25, none, c, previous=south, toward=np.array([0.0, 3.0]))
    assert north.evading and np.sin(north.heading) > 0 and north.clearance >= 0
    end_s, end_n = _evasion(south)[-1], _evasion(north)[-1]
    assert np.hypot(end_n[0], end_n[1] - 3.0) < np.hypot(end_s[0], end_s[1] - 3.0) - HOLD_GAIN


def test_mover_metrics_are_exact_for_a_pass_by():
    """A 0.5 m disc passes the standing 0.25 m robot 1 m from its centre at 1 m/s: least clearance
    1 - 0.5 - 0.25 = 0.25 m; closer than 0.3 m while sqrt(x^2 + 1) < 1.05, i.e. 0.640 s."""
    ob = ObstacleSpec("m", (-3.0, 1.0), radius=0.5, motion="linear", speed=1.0, heading=0.0)
    ph = _standing_robot([ob])
    ph.step(round(6.0 / ph.model.opt.timestep))
    assert ph.min_mover_clearance == pytest.approx(0.25, abs=0.01)
    assert ph.time_near_movers == pytest.approx(2 * np.sqrt(1.05**2 - 1), abs=0.02)
    assert ph.monitor.count == 0


def test_robot_yields_to_a_crossing_obstacle(tmp_path):
    """A disc timed to cross the robot's line where the robot will be: the default ddm waits or
    steers behind it and reaches the goal without touching it."""
    f = tmp_path / "yield.toml"
    f.write_text(
        'name = "yield"\nstart = [0, 0, 0]\ndestination = [16, 0]\ntime_limit = 60\n'
        '[[obstacles]]\nname = "c"\nposition = [8, -7]\nradius = 0.8\nmotion = "linear"\n'
        "speed = 1.0\nheading = 1.5707963\n"
    )
    sc = load_scenario(f)
    ep = run_episode(sc, keep_plans=True)
    m = ep.metrics
    assert m["outcome"] == "success" and m["collisions"] == 0
    assert m["min_mover_clearance"] > 0.2
    assert any(tr.moving for _, tracks in ep.tracks for tr in tracks)


def test_a_sidestep_passes_behind_a_crosser_the_path_would_wait_for():
    """A person crossing from the right 1.5 m ahead: along the path the robot can only slow down;
    with sidesteps it heads to the side the person comes from (behind it), clear of the prediction
    over the whole horizon, and ends closer to the path's end than any slower path speed would."""
    path = np.array([[0.0, 0.0], [6.0, 0.0]])
    crosser = _track((1.5, -1.0), (0.0, 1.0), r=0.3)
    no = choose_speed(path, 1.0, [crosser], 0.25, np.zeros((0, 2)), PredictionConfig())
    assert not no.evading and not no.sidestep and no.factor < 1.0
    c = PredictionConfig(sidesteps=6)
    ch = choose_speed(path, 1.0, [crosser], 0.25, np.zeros((0, 2)), c)
    assert ch.sidestep and not ch.evading and ch.heading < 0  # to the right: behind the crosser
    times = np.arange(1, round(c.speed_horizon / c.dt) + 1) * c.dt
    traj = steer((0.0, 0.0, 0.0), [ch.heading], [ch.speed], times)
    assert dynamic_clearance(traj, times, [crosser], c).min() >= 0.25 + c.margin
    slow = follow(path, (0.0, 0.0, 0.0), np.array([no.factor]), times)[0, -1]
    assert np.hypot(*(traj[0, -1] - path[-1])) < np.hypot(*(slow - path[-1]))
    # A wall on that side rules the sidestep out (the robot's circle stays off static hits).
    wall = np.column_stack([np.linspace(0, 3, 31), np.full(31, -0.4)])
    walled = choose_speed(path, 1.0, [crosser], 0.25, wall, c)
    assert not walled.sidestep and not walled.evading  # it waits for the crosser instead
    assert walled.speed == pytest.approx(0.0, abs=1e-9)


def test_a_forward_sidestep_is_never_one_that_only_moves_away_from_the_paths_end():
    """A person walking head-on down a 2 m path, 2.5 m ahead: no speed along the path is clear
    (standing, the robot is met at about 1.5 s). A sidestep of 60 degrees passes the person
    clear but ends farther from the path's end than the robot stands now; taken without
    ``sidestep_forward``, with it the robot does not sidestep (it evades or slows instead, and
    whatever it does keeps its distance-to-go from growing through a sidestep)."""
    path = np.array([[0.0, 0.0], [2.0, 0.0]])
    walker = _track((2.5, 0.0), (-1.0, 0.0), r=0.3)
    c = PredictionConfig(sidesteps=6, speed_horizon=3.0)
    times = np.arange(1, round(c.speed_horizon / c.dt) + 1) * c.dt
    along_path = follow(path, (0.0, 0.0, 0.0), np.asarray(c.speeds), times)
    assert (dynamic_clearance(along_path, times, [walker], c).min(axis=1) < 0.25 + c.margin).all()
    free = choose_speed(path, 1.0, [walker], 0.25, np.zeros((0, 2)), c)
    assert free.sidestep
    end = steer((0.0, 0.0, 0.0), [free.heading], [free.speed], times)[0, -1]
    assert np.hypot(*(end - path[-1])) > 2.0  # it ends farther from the path's end than now
    fwd = PredictionConfig(sidesteps=6, speed_horizon=3.0, sidestep_forward=True)
    held = choose_speed(path, 1.0, [walker], 0.25, np.zeros((0, 2)), fwd)
    assert not held.sidestep


def test_a_movers_hits_keep_the_grid_off_only_where_it_will_be_with_movers_in_time():
    """Grid & Goal with a tracked person's hits: as a standing obstacle they clear the margin around
    them; as a mover's own hits only the bare ``own_inflation`` (the prediction does the rest)."""
    from helpers import scan_of_points

    from ddm_mujoco.nav.localgrid import RouteTrack, build_grid, scan_points

    ang = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    person = np.column_stack([3.0 + 0.3 * np.cos(ang), 0.3 * np.sin(ang)])
    scan = scan_of_points(person, 360.0, 0.0)
    route = RouteTrack.of(np.array([[0.0, 0.0], [8.0, 0.0]]))
    hits = scan_points(scan)
    own = np.hypot(hits[:, 0] - 3.0, hits[:, 1]) < 0.6
    kw = dict(resolution=0.25, perception=5.0, inflation=0.85)
    as_static = build_grid(scan, (0.0, 0.0, 0.0), route, 0.0, (8.0, 0.0), **kw)
    as_mover = build_grid(
        scan, (0.0, 0.0, 0.0), route, 0.0, (8.0, 0.0), own=own, own_inflation=0.35, **kw
    )

    def nearest(g):
        return np.hypot(*(g.points[1:, None] - hits[None]).transpose(2, 0, 1)).min(axis=1).min()

    assert nearest(as_static) > 0.85 and 0.35 < nearest(as_mover) < 0.85
    assert len(as_mover.points) > len(as_static.points)


def _scan_270(time, yaw, discs, max_range=10.0):
    """A 270-degree scan (blind sector behind) from the origin facing ``yaw``: exact ranges to
    ``discs`` ((centre, radius) in the world)."""
    angles = np.deg2rad(np.arange(-135.0, 135.0 + 1e-9, 0.5))
    c, s = np.cos(-yaw), np.sin(-yaw)
    local = [((c * x - s * y, s * x + c * y), r) for (x, y), r in discs]
    return raw_to_scan(_disc_ranges(angles, local), angles, max_range, time, (0.0, 0.0, yaw))


def test_in_view_is_false_behind_the_robot_beyond_range_and_on_invalid_readings():
    from ddm_mujoco.nav.tracking import in_view

    near, far = ((1.5, 0.0), 0.3), ((4.0, 0.0), 0.4)
    scan = _scan_270(0.0, 0.0, [near])
    centres = np.array(
        [
            [4.0, 0.0],
            [1.5, 0.0],
            [-3.0, 0.0],
            [0.0, 3.0],
            [14.0, 1.0],
            [0.0, -3.0],
            [-2.0, 2.1],
            [-2.0, 1.9],
        ]
    )
    radii = np.full(len(centres), 0.4)
    # behind the near disc (looked, not seen); the near disc; in the blind sector; free beam to the
    # left; beyond the range; free beam to the right; just inside / outside the blind sector's edge
    # (the last beam is at 135 degrees)
    assert in_view(scan, centres, radii).tolist() == [
        True,
        True,
        False,
        True,
        False,
        True,
        True,
        False,
    ]
    # turned round, the blind sector is ahead (+x) and what was behind is in view
    back = _scan_270(0.0, np.pi, [far])
    assert in_view(back, centres[[0, 2]], radii[:2]).tolist() == [False, True]
    # an invalid reading (a fault) says nothing
    bad = raw_to_scan(
        np.where(np.abs(scan.angles) < 0.2, np.nan, scan.ranges),
        scan.angles,
        10.0,
        0.0,
        (0.0, 0.0, 0.0),
    )
    assert in_view(bad, np.array([[4.0, 0.0], [0.0, 3.0]]), np.full(2, 0.4)).tolist() == [
        False,
        True,
    ]


def test_a_track_out_of_view_coasts_to_max_hidden_and_one_in_view_dies_at_max_unseen():
    """A disc 3 m ahead is tracked; then the robot turns away (the disc in the 270-degree lidar's
    blind sector) or the disc vanishes in full view. Out of view the track outlives ``max_unseen``
    and dies at ``max_hidden``; in view it dies at ``max_unseen``."""
    cfg = TrackerConfig()
    disc = [((3.0, 0.0), 0.4)]
    dt = 0.1
    for case in ("turned away", "vanished"):
        tr = Tracker(cfg)
        for k in range(10):
            tracks = tr.update(_scan_270(k * dt, 0.0, disc))
        assert len(tracks) == 1 and np.hypot(*(tracks[0].position - [3.0, 0.0])) < 0.05
        t_last = 9 * dt
        alive_until = t_last
        for k in range(10, 60):
            t = k * dt
            scan = _scan_270(t, np.pi, disc) if case == "turned away" else _scan_270(t, 0.0, [])
            if tr.update(scan):
                alive_until = t
        limit = cfg.max_hidden if case == "turned away" else cfg.max_unseen
        assert limit - dt - 1e-9 <= alive_until - t_last <= limit + 1e-9, (case, alive_until)


def test_a_movers_shadow_is_in_the_grid_only_when_the_grid_sees_past_movers():
    """A person 3 m ahead casts a shadow the lidar cannot see into: with ``sight`` (the scan read
    past the person's own hits, :func:`past_movers`) the shadow's cells are grid points as far as
    the beams beside the person reach (a wall 6 m ahead), and no farther; without it, none."""
    from helpers import scan_of_points

    from ddm_mujoco.nav.localgrid import RouteTrack, build_grid, past_movers, scan_points

    ang = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    person = np.column_stack([3.0 + 0.3 * np.cos(ang), 0.3 * np.sin(ang)])
    wall = np.column_stack([np.full(121, 6.0), np.linspace(-6.0, 6.0, 121)])
    scan = scan_of_points(np.vstack([person, wall]), 360.0, 0.0)
    hits = scan_points(scan)
    own = np.hypot(hits[:, 0] - 3.0, hits[:, 1]) < 0.6
    seen = past_movers(scan, own)
    behind = np.flatnonzero(scan.hit)[own]
    # the person's beams read as far as the nearer of the wall's beams either side of them
    others = np.setdiff1d(np.arange(len(scan.ranges)), behind)
    a = np.angle(np.exp(1j * scan.angles[others]))
    flanks = (
        scan.ranges[others[a > 0][np.argmin(a[a > 0])]],
        scan.ranges[others[a < 0][np.argmax(a[a < 0])]],
    )
    assert 6.0 < min(flanks) < 6.1
    np.testing.assert_array_equal(seen.ranges[behind], min(flanks))
    assert np.array_equal(seen.ranges[others], scan.ranges[others])
    route = RouteTrack.of(np.array([[0.0, 0.0], [8.0, 0.0]]))
    kw = dict(resolution=0.25, perception=8.0, inflation=0.35, own=own, own_inflation=0.35)
    plain = build_grid(scan, (0.0, 0.0, 0.0), route, 0.0, (8.0, 0.0), **kw)
    past = build_grid(scan, (0.0, 0.0, 0.0), route, 0.0, (8.0, 0.0), sight=seen, **kw)

    def shadow(g):  # grid points straight behind the person
        p = g.points[1:]
        return p[(np.abs(p[:, 1]) < 0.2) & (p[:, 0] > 3.5)]

    assert len(shadow(plain)) == 0
    # the shadow reaches as far as the beams beside it, never through the wall behind
    assert len(shadow(past)) > 0 and shadow(past)[:, 0].max() < min(flanks)
    assert past.points[:, 0].max() < 6.0
    # every grid point of the plain grid is one of the other's (only the shadow is added)
    assert {tuple(p) for p in plain.points} <= {tuple(p) for p in past.points}


def test_past_movers_on_a_lidar_with_a_blind_sector_reads_the_one_clear_side():
    """A 270-degree lidar (its beams do not wrap round): a person at the edge of the field of view
    has a clear beam on one side only, and its beams read that one; a beam with an invalid
    neighbour keeps its own reading; beams of no mover are untouched."""
    from ddm_mujoco.nav.localgrid import past_movers

    angles = np.deg2rad(np.arange(-135.0, 135.0 + 1e-9, 1.0))
    n = len(angles)
    raw = np.full(n, 8.0)
    raw[-4:] = 2.0  # a person at the left edge of the field of view: the last four beams
    raw[10:13] = 3.0  # another person: beams 10-12, its left neighbour invalid
    raw[13] = np.nan
    raw[9] = 5.0
    raw[0] = 6.0  # the first beam: what a ring that wrapped round would read for the last ones
    scan = raw_to_scan(raw, angles, 10.0, 0.0, (0.0, 0.0, 0.0))
    assert not scan.full_ring
    own = np.zeros(int(scan.hit.sum()), dtype=bool)
    beam = np.flatnonzero(scan.hit)
    own[np.isin(beam, [*range(n - 4, n), 10, 11, 12])] = True
    seen = past_movers(scan, own)
    assert np.all(seen.ranges[-4:] == 8.0)  # the clear beam before them (none after)
    assert np.all(seen.ranges[10:13] == 3.0)  # the invalid beam after them keeps their reading
    rest = np.setdiff1d(np.arange(n), [*range(n - 4, n), 10, 11, 12])
    np.testing.assert_array_equal(seen.ranges[rest], scan.ranges[rest])
