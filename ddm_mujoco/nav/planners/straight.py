"""``straight``: follows the global path blindly (pure pursuit). It exists to show that the contact
monitor sees collisions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddm_mujoco.nav.planners.base import Observation, Plan


@dataclass(frozen=True)
class StraightConfig:
    """The straight planner's cruise speed and how far ahead on the route it steers."""

    speed: float = 1.0  # m/s
    lookahead: float = 2.0  # m

    def __post_init__(self):
        if not self.speed > 0 or not self.lookahead > 0:
            raise ValueError("planner.speed and planner.lookahead must be > 0")


class StraightPlanner:
    """Follows the global route blindly (no obstacle avoidance): a baseline."""

    name = "straight"

    def __init__(self, config: StraightConfig):
        self.config = config

    def plan(self, obs: Observation) -> Plan:
        """Steer at the route point ``lookahead`` m past the robot's progress, at full speed."""
        r = obs.route
        s = min(obs.s_robot + self.config.lookahead, r.length)
        k = int(np.searchsorted(r.s, s))
        k = min(max(k, 1), len(r.points) - 1)
        u = (s - r.s[k - 1]) / max(r.s[k] - r.s[k - 1], 1e-9)
        target = r.points[k - 1] + u * (r.points[k] - r.points[k - 1])
        x, y, _ = obs.pose
        return Plan(
            heading=float(np.arctan2(target[1] - y, target[0] - x)),
            speed=self.config.speed,
            goal=(float(target[0]), float(target[1])),
        )
