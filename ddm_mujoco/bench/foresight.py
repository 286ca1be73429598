"""The movers' true future as the planner's predictions: an oracle for studies of what better
predictions could buy (``scripts/bench_foresight.py``), never part of the product's loop.

A mover that does not react to the robot (a scripted one, a person who does not see it) moves the
same whatever the robot does, so its trajectory recorded in one run of an episode is its future
in the next. :class:`Foresight` answers the two questions the planners ask of the predictions
(:func:`ddm_mujoco.nav.prediction.predicted_discs` and
:func:`~ddm_mujoco.nav.prediction.blocked_in_time`) from that recording, for the track nearest
each mover; :meth:`Foresight.installed` puts it in their place for a run.
"""

from __future__ import annotations

import contextlib
from unittest import mock

import numpy as np

import ddm_mujoco.nav.planners.ddm as ddm_module
import ddm_mujoco.nav.prediction as prediction

STEP = 0.05  # s between the samples of the future the grid's test looks at


class Foresight:
    """The movers' recorded trajectories, looked up by a track's position and the planner's time:
    the prediction functions of :mod:`ddm_mujoco.nav.prediction` with the true future."""

    def __init__(self, times: np.ndarray, centres: np.ndarray):
        self.times = times  # (N,) s
        self.centres = centres  # (N, K, 2) m: each mover's centre at those times
        self.now = 0.0  # s: the cycle being planned (set by :meth:`installed`'s planner)

    def ahead(self, position, taus) -> np.ndarray:
        """(T, 2): where the mover nearest ``position`` now is ``taus`` (T,) s from now."""
        i = min(int(np.searchsorted(self.times, self.now)), len(self.times) - 1)
        k = int(np.argmin(np.hypot(*(self.centres[i] - np.asarray(position)).T)))
        t = np.clip(self.now + np.asarray(taus, dtype=float), self.times[0], self.times[-1])
        return np.column_stack(
            [
                np.interp(t, self.times, self.centres[:, k, 0]),
                np.interp(t, self.times, self.centres[:, k, 1]),
            ]
        )

    def predicted_discs(self, tracks, times, turn=True):
        """:func:`prediction.predicted_discs` with the true future."""
        r = np.array([t.radius for t in tracks], dtype=float)
        return np.stack([self.ahead(t.position, times) for t in tracks], axis=1), r

    def blocked_in_time(self, points, reach_time, tracks, robot_radius, c):
        """:func:`prediction.blocked_in_time` with the true future, sampled every STEP s."""
        out = np.zeros(len(points), dtype=bool)
        use = np.isfinite(reach_time) & (reach_time <= c.horizon)
        if not tracks or not use.any():
            return out
        x, t_reach = points[use], reach_time[use]
        taus = np.arange(0.0, c.horizon + 1e-9, STEP)
        ta = np.clip(t_reach - c.window_before, 0.0, c.horizon)[:, None] - 1e-9
        tb = np.clip(t_reach + c.window_after, 0.0, c.horizon)[:, None] + 1e-9
        window = (taus[None, :] >= ta) & (taus[None, :] <= tb)
        hit = np.zeros(len(x), dtype=bool)
        for tr in tracks:
            f = self.ahead(tr.position, taus)
            d = np.hypot(x[:, None, 0] - f[None, :, 0], x[:, None, 1] - f[None, :, 1])
            reach = robot_radius + tr.radius + c.margin + c.sigmas * tr.sigma(taus, c.accel)
            hit |= np.any(window & (d < reach[None, :]), axis=1)
        out[use] = hit
        return out

    @contextlib.contextmanager
    def installed(self):
        """A context in which the DDM planner (and ``astar``) predicts with this foresight:
        the planner's time is taken from each observation it plans for."""
        plan = ddm_module.DDMPlanner.plan

        def timed_plan(planner, obs):
            self.now = obs.time
            return plan(planner, obs)

        with contextlib.ExitStack() as stack:
            stack.enter_context(mock.patch.object(ddm_module.DDMPlanner, "plan", timed_plan))
            stack.enter_context(
                mock.patch.object(prediction, "predicted_discs", self.predicted_discs)
            )
            stack.enter_context(
                mock.patch.object(prediction, "blocked_in_time", self.blocked_in_time)
            )
            stack.enter_context(
                mock.patch.object(ddm_module, "blocked_in_time", self.blocked_in_time)
            )
            yield self
