"""The true-future oracle of bench/foresight.py: for a mover at constant velocity it must predict
what the constant-velocity prediction predicts, and it replaces the planner's predictions only
inside its context."""

import numpy as np
import pytest

import ddm_mujoco.nav.planners.ddm as ddm_module
import ddm_mujoco.nav.prediction as prediction
from ddm_mujoco.bench.foresight import STEP, Foresight
from ddm_mujoco.nav.prediction import PredictionConfig
from ddm_mujoco.nav.tracking import Track

V = np.array([1.0, 0.5])  # m/s, the walker's velocity
P0 = np.array([-3.0, -1.0])  # m, where it starts
STILL = np.array([4.0, 4.0])  # m, a second mover that stands


def _recording(t_end: float = 10.0) -> Foresight:
    times = np.arange(0.0, t_end + 1e-9, STEP)
    walker = P0[None, :] + times[:, None] * V[None, :]
    still = np.repeat(STILL[None, :], len(times), axis=0)
    return Foresight(times, np.stack([walker, still], axis=1))


def _track(position, velocity) -> Track:
    return Track(
        0,
        np.asarray(position, float),
        np.asarray(velocity, float),
        0.3,
        np.eye(4) * 1e-4,
        2.0,
        True,
        0.0,
    )


def test_the_true_future_of_a_constant_velocity_walker_is_its_constant_velocity_prediction():
    sight = _recording()
    sight.now = 2.0
    here = P0 + 2.0 * V + np.array([0.05, -0.04])  # the track sits a little off the walker
    taus = np.linspace(0.0, 3.0, 31)
    centres, r = sight.predicted_discs([_track(here, V)], taus)
    np.testing.assert_allclose(centres[:, 0], P0 + (2.0 + taus)[:, None] * V, atol=1e-12)
    assert r.tolist() == [0.3]
    # the track nearest the standing mover gets the standing mover's future
    still, _ = sight.predicted_discs([_track(STILL + 0.1, (0.0, 0.0))], taus)
    np.testing.assert_allclose(still[:, 0], np.repeat(STILL[None, :], len(taus), axis=0))


def test_its_grid_test_agrees_with_the_analytic_one_away_from_the_boundary():
    """Points the walker covers (grown by the radii and margin) at the robot's arrival window are
    blocked in both; they may differ only where the closest approach is within the sampling's
    reach (v x STEP) of the boundary."""
    sight = _recording()
    sight.now = 1.0
    c = PredictionConfig()
    tr = _track(P0 + 1.0 * V, V)
    g = np.arange(-4.0, 4.01, 0.25)
    pts = np.array([(x, y) for x in g for y in g])
    reach = np.hypot(*pts.T) / 1.0  # arrival at 1 m/s from the origin
    ours = sight.blocked_in_time(pts, reach, [tr], 0.25, c)
    theirs = prediction.blocked_in_time(pts, reach, [tr], 0.25, c)
    assert ours.any() and (~ours).any()
    # distance of each point to the walker's segment over its window, analytically
    ta = np.clip(reach - c.window_before, 0.0, c.horizon)
    tb = np.clip(reach + c.window_after, 0.0, c.horizon)
    u = np.linspace(0.0, 1.0, 2001)[None, :]
    tt = ta[:, None] + u * (tb - ta)[:, None]
    cx, cy = tr.position[0] + tt * V[0], tr.position[1] + tt * V[1]
    d = np.hypot(pts[:, :1] - cx, pts[:, 1:] - cy)
    gap = d - (0.25 + 0.3 + c.margin + c.sigmas * tr.sigma(tt.ravel()).reshape(tt.shape))
    near = np.abs(gap).min(axis=1) < np.hypot(*V) * STEP
    sure = ~near & (reach <= c.horizon)
    assert sure.sum() > 100
    np.testing.assert_array_equal(ours[sure], theirs[sure])


def test_it_replaces_the_predictions_only_inside_its_context():
    sight = _recording()
    before = (prediction.predicted_discs, prediction.blocked_in_time, ddm_module.blocked_in_time)
    with sight.installed():
        assert prediction.predicted_discs == sight.predicted_discs
        assert ddm_module.blocked_in_time == sight.blocked_in_time
        assert prediction.blocked_in_time == sight.blocked_in_time
    assert (prediction.predicted_discs, prediction.blocked_in_time, ddm_module.blocked_in_time) == (
        before
    )


@pytest.mark.parametrize("now", [0.0, 9.9])
def test_beyond_the_recording_the_mover_holds_its_last_place(now):
    sight = _recording(t_end=10.0)
    sight.now = now
    end = sight.ahead(P0 + now * V, [5.0])[0]
    np.testing.assert_allclose(end, P0 + min(now + 5.0, 10.0) * V, atol=1e-12)
