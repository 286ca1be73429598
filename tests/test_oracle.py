"""The ground-truth tracks (``tracking.oracle``): exact states of the movers the scan shows, none of
those it does not, and the sweep setting that turns them on."""

from types import SimpleNamespace

import numpy as np
import pytest

from ddm_mujoco.bench.families import generate_case
from ddm_mujoco.nav.tracking import Tracker, TrackerConfig, steady_covariance
from ddm_mujoco.oracle import OracleTracker, beams_on_discs
from ddm_mujoco.scenario import ScenarioError, sweep_settings, with_settings
from ddm_mujoco.simulation import Simulation
from ddm_mujoco.world.build import WorldSpec, build_world
from ddm_mujoco.world.obstacles import ObstacleSpec
from ddm_mujoco.world.physics import Physics

PERIOD = 0.25  # s between scans


def _scans(obstacles, seconds):
    """(scan, true positions, velocities, radii) every PERIOD, the robot standing at the origin."""
    model, info = build_world(WorldSpec(start=(0.0, 0.0, 0.0), obstacles=tuple(obstacles)), 0)
    ph = Physics(model, info, np.random.default_rng(0))
    steps = round(PERIOD / ph.model.opt.timestep)
    out = []
    for _ in range(int(seconds / PERIOD)):
        s = ph.scripts
        out.append((ph.scan(), s.pos.copy(), s.vel.copy(), s.radius.copy()))
        ph.step(steps)
    return out


def test_the_oracle_gives_each_mover_in_view_its_true_state_and_none_to_a_hidden_one():
    """A disc crossing in the open at 1 m/s is a track with its true centre and velocity, exactly,
    and the tracker's steady uncertainty; a disc walking behind a static pillar (in its shadow all
    the time) is no track; a disc creeping slower than ``min_speed`` is a track that does not count
    as moving. The beams that end on the open disc are as many as its angular width holds."""
    walker = ObstacleSpec("w", (-4.0, 3.0), radius=0.4, motion="linear", speed=1.0, heading=0.0)
    pillar = ObstacleSpec("p", (5.0, 0.0), radius=1.0)
    hidden = ObstacleSpec(
        "h", (8.0, -0.3), radius=0.3, motion="linear", speed=0.3, heading=np.pi / 2
    )
    creeper = ObstacleSpec("s", (0.0, -4.0), radius=0.5, motion="linear", speed=0.1, heading=0.0)
    truth = SimpleNamespace()
    oracle = OracleTracker(truth)
    checked = 0
    for scan, pos, vel, rad in _scans([walker, pillar, hidden, creeper], 3.0):
        truth.pos, truth.vel, truth.radius = pos, vel, rad
        tracks = {t.id: t for t in oracle.update(scan)}
        assert set(tracks) == {0, 2}, scan.time  # the movers' order: w, h, s
        w = tracks[0]
        assert np.array_equal(w.position, pos[0]) and np.array_equal(w.velocity, vel[0])
        assert np.allclose(w.velocity, (1.0, 0.0)) and w.moving and w.radius == 0.4
        assert np.array_equal(w.covariance, steady_covariance(TrackerConfig(), PERIOD))
        assert w.age == pytest.approx(scan.time)
        assert not tracks[2].moving and not tracks[2].velocity.any()
        d = float(np.hypot(*pos[0]))
        step = float(scan.angles[1] - scan.angles[0])
        width = 2 * np.arcsin(0.4 / d) / step  # beams within the disc's angular width
        n = int(beams_on_discs(scan, pos[:1], rad[:1])[0])
        assert abs(n - width) <= 2, (n, width)
        checked += 1
    assert checked == 12


def test_the_steady_covariance_is_the_filters_fixed_point_and_what_a_long_track_holds():
    """Predicting a scan ahead and updating with a match leaves the steady covariance as it is; a
    disc the tracker has followed in the open for 6 s holds it (within 1 %)."""
    c = TrackerConfig()
    P = steady_covariance(c, PERIOD)
    F = np.eye(4)
    F[0, 2] = F[1, 3] = PERIOD
    g = np.array([[PERIOD**3 / 3, PERIOD**2 / 2], [PERIOD**2 / 2, PERIOD]]) * c.process_noise**2
    Q = np.kron(g, np.eye(2))  # x, y, vx, vy: each axis its own white-acceleration block
    H = np.eye(2, 4)
    prior = F @ P @ F.T + Q
    K = prior @ H.T @ np.linalg.inv(H @ prior @ H.T + np.eye(2) * c.measurement_noise**2)
    assert np.allclose((np.eye(4) - K @ H) @ prior, P, rtol=1e-9, atol=1e-15)
    ob = ObstacleSpec("w", (-6.0, 3.0), radius=0.4, motion="linear", speed=1.0, heading=0.0)
    tracker = Tracker(c)
    for scan, *_ in _scans([ob], 6.0):
        tracks = tracker.update(scan)
    (tr,) = tracks
    assert np.allclose(tr.covariance, P, rtol=0.01, atol=1e-6)


def test_the_oracles_turn_rate_is_the_circling_discs():
    """A disc driven round a 3 m circle at 1.2 m/s turns at 0.4 rad/s: the oracle says so (within
    the chord's error of the 0.25 s between scans) once it has seen it for one scan."""
    R, v = 3.0, 1.2
    ang = np.linspace(0.0, 1.5 * np.pi, 49)
    way = tuple((R * np.cos(a), R * np.sin(a)) for a in ang[1:])
    ob = ObstacleSpec("c", (R, 0.0), radius=0.3, motion="patrol", speed=v, waypoints=way)
    truth = SimpleNamespace()
    oracle = OracleTracker(truth)
    rates = []
    for scan, pos, vel, rad in _scans([ob], 8.0):
        truth.pos, truth.vel, truth.radius = pos, vel, rad
        rates.append(oracle.update(scan)[0].turn_rate)
    assert rates[0] == 0.0
    assert np.allclose(rates[2:], v / R, atol=0.05), rates


def test_a_sweep_sets_tracking_keys_beside_planner_ones_and_refuses_bad_ones():
    sc, _ = generate_case("crowdnav-circle", 0)
    set_ = with_settings(sc, {"margin": 0.3, "tracking.oracle": True, "tracking.gate": 1.0})
    assert set_.tracking == TrackerConfig(oracle=True, gate=1.0)
    assert set_.planner_params == {**sc.planner_params, "margin": 0.3}
    assert with_settings(sc, {}) is sc
    sim = Simulation(set_)
    sim.reset()
    assert isinstance(sim.tracker, OracleTracker)
    for bad, says in (
        ({"tracking.gate": -1.0}, "tracking.gate must be > 0"),
        ({"tracking.orcale": True}, "did you mean 'oracle'"),
        ({"tracking.oracle": "yes"}, "tracking.oracle must be true or false"),
        ({"marginn": 0.3}, "unknown planner parameter"),
    ):
        with pytest.raises(ScenarioError, match=says):
            sweep_settings(bad)
