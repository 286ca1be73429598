"""What watches an episode while it runs: the live viewer and the MCAP log are watchers.

A :class:`Watcher` is handed to :class:`~ddm_mujoco.simulation.Simulation` (``watchers=``) and
called at three moments of the loop; it only reads. A watcher that needs the physics sampled more
often than the trajectory (a display) says so with ``sample_period``; the others leave the
episode exactly as it runs without them.
"""

from __future__ import annotations


class EpisodeStopped(Exception):
    """Raised by a watcher to end the episode early on the user's request (the viewer's window
    was closed). The run stops there and writes what it has, marked incomplete, without an error."""


class WatcherError(RuntimeError):
    """A watcher could not start (no display for the viewer, a log file that cannot be written):
    the run ends before its first step with this error, and nothing is reported."""


class Watcher:
    """The hooks a watcher may implement; each does nothing by default."""

    sample_period: float | None = None  # s of sim time between samples it needs; None: any

    def start(self, sim) -> None:
        """After :meth:`Simulation.reset`: the world, the route and the first observation exist."""

    def cycle(self, sim, obs, plan, command: tuple[float, float], plan_ms: float) -> None:
        """A planning cycle: ``obs`` went to the planner, which returned ``plan`` in ``plan_ms``
        ms; the wheels are about to be driven with ``command`` (v m/s, omega rad/s)."""

    def sample(self, sim, time: float, pose: tuple[float, float, float]) -> None:
        """A trajectory sample at ``time`` (s): ``pose`` is the one written to the trajectory."""

    def close(self) -> None:
        """The episode is over (ended, stopped or crashed); called once."""
