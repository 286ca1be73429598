"""Drive the robot by hand through the stepping API, as in a notebook.

    python examples/drive_by_hand.py

A proportional controller on the pose steers the robot to the destination of the built-in
``empty`` scenario with (v, omega) commands, one planning period (0.25 s) at a time; then the same
scenario's own planner (``sim.planner``, the default ddm) does it for comparison.
"""

import numpy as np

from ddm_mujoco import Simulation

sim = Simulation.from_name("empty", seed=0)
obs = sim.reset()
while not sim.done:
    x, y, yaw = obs.pose
    gx, gy = obs.destination
    err = np.arctan2(
        np.sin(np.arctan2(gy - y, gx - x) - yaw), np.cos(np.arctan2(gy - y, gx - x) - yaw)
    )
    obs, info = sim.step((1.0 * max(np.cos(err), 0.0), 2.0 * err))  # (v m/s, omega rad/s)
by_hand = sim.metrics()
print(
    f"by hand: {by_hand['outcome']} in {by_hand['sim_time']:.1f} s, path "
    f"{by_hand['path_length']:.1f} m"
)

sim = Simulation.from_name("empty", seed=0)
obs = sim.reset()
while not sim.done:
    obs, info = sim.step(sim.planner.plan(obs))
planned = sim.metrics()
print(
    f"{planned['planner']}: {planned['outcome']} in {planned['sim_time']:.1f} s, "
    f"path {planned['path_length']:.1f} m"
)
