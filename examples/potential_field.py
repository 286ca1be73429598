"""A potential-field local planner as a ddm-mujoco plug-in (about 40 lines).

    ddm-mujoco run empty --planner examples/potential_field.py:PotentialField --no-video
    ddm-mujoco bench --planners ddm,examples/potential_field.py:PotentialField --family open-static

The robot is pulled toward the route point ``ahead`` m past its progress and pushed away from every
lidar hit closer than ``reach`` (Khatib's 1/d - 1/reach repulsion). It returns a heading and a
speed; the loop turns them into wheel commands. Parameters come from the scenario's [planner]
table when they are keys there (``speed``), otherwise from the class defaults.
"""

import numpy as np

from ddm_mujoco.nav.localgrid import scan_points
from ddm_mujoco.nav.planners import Observation, Plan, PlannerContext


class PotentialField:
    period = 0.25  # s between plans
    ahead = 2.0  # m: the attracting route point's distance past the robot's progress
    reach = 2.5  # m: hits farther than this do not push
    gain = 1.5  # weight of the repulsion against the unit attraction

    def __init__(self, context: PlannerContext):
        self.speed = context.speed
        self.radius = context.robot_radius

    def plan(self, obs: Observation) -> Plan:
        xy = np.asarray(obs.pose[:2])
        r = obs.route
        k = min(int(np.searchsorted(r.s, obs.s_robot + self.ahead)), len(r.points) - 1)
        pull = r.points[k] - xy
        force = pull / max(np.hypot(*pull), 1e-9)
        hits = scan_points(obs.scan)
        if len(hits):
            d = np.hypot(*(xy - hits).T)
            near = (d < self.reach) & (d > 1e-6)
            w = (1.0 / d[near] - 1.0 / self.reach) / d[near] ** 2
            force = force + self.gain * ((xy - hits[near]) * w[:, None]).sum(axis=0) / max(
                near.sum(), 1
            )
        closest = float(d.min()) if len(hits) else np.inf
        speed = self.speed * float(np.clip((closest - self.radius) / 1.0, 0.2, 1.0))
        return Plan(
            heading=float(np.arctan2(force[1], force[0])), speed=speed, note="potential field"
        )
