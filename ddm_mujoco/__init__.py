"""ddm_mujoco: Dynamic Diffusion Maps local planning for a mobile robot, simulated in MuJoCo.

The planner core (``kernel``, ``diffusion``, ``pathfinder``) is pure numpy/scipy; the simulator
(``world``, ``simulation``, ``sim``, ...) builds on MuJoCo. The public API is importable from here
(``from ddm_mujoco import Simulation``); names load on first use, so importing the package does not
import MuJoCo (the CLI chooses the OpenGL backend before that).
"""

from importlib import import_module

__version__ = "0.1.0"

_API = {  # public name -> module that defines it
    "Simulation": "simulation", "StepInfo": "simulation",
    "run_episode": "sim", "Episode": "sim",
    "Scenario": "scenario", "load_scenario": "scenario", "builtin_names": "scenario",
    "Observation": "planners", "Plan": "planners", "LocalPlanner": "planners",
    "PlannerContext": "planners", "make_planner": "planners",
    "diffusion_coordinates": "diffusion", "diffusion_map": "diffusion",
    "find_path": "pathfinder", "Tracker": "tracking", "Track": "tracking",
    "generate": "families", "FAMILIES": "families",
}
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        return getattr(import_module(f".{_API[name]}", __name__), name)
    raise AttributeError(f"module 'ddm_mujoco' has no attribute {name!r}")
