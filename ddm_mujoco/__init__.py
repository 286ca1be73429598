"""ddm_mujoco: Dynamic Diffusion Maps local planning for a mobile robot, simulated in MuJoCo.

The planner core (``kernel``, ``diffusion``, ``pathfinder``) is pure numpy/scipy; the simulator
(``world``, ``sim``, ...) builds on MuJoCo.
"""

__version__ = "0.1.0"
