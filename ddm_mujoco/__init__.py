"""ddm_mujoco: Dynamic Diffusion Maps local planning for a mobile robot, simulated in MuJoCo.

Layers, bottom up (a module imports from its own layer and below): ``core`` (the paper's
mathematics, numpy/scipy only), ``world`` (everything MuJoCo) and ``nav`` (from a scan to a
command: route, Grid & Goal, tracking, prediction, planners), ``output`` and ``scenario``;
``simulation`` (the loop as an object, and ``run_episode``); ``bench``; ``cli``. The
public API is importable from here (``from ddm_mujoco import Simulation``); names load on first
use, so importing the package does not import MuJoCo (the CLI chooses the OpenGL backend first).
"""

from importlib import import_module

__version__ = "0.14.1"

_API = {  # public name -> module that defines it
    "Simulation": "simulation",
    "StepInfo": "simulation",
    "run_episode": "simulation",
    "Episode": "simulation",
    "Scenario": "scenario",
    "load_scenario": "scenario",
    "builtin_names": "scenario",
    "Observation": "nav.planners",
    "Plan": "nav.planners",
    "LocalPlanner": "nav.planners",
    "PlannerContext": "nav.planners",
    "make_planner": "nav.planners",
    "diffusion_coordinates": "core.diffusion",
    "diffusion_map": "core.diffusion",
    "find_path": "core.pathfinder",
    "Tracker": "nav.tracking",
    "Track": "nav.tracking",
    "generate": "bench.families",
    "FAMILIES": "bench.families",
    "Watcher": "output.watcher",
    "EpisodeStopped": "output.watcher",
    "LiveViewer": "output.viewer",
    "McapLog": "output.mcaplog",
}
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        return getattr(import_module(f".{_API[name]}", __name__), name)
    raise AttributeError(f"module 'ddm_mujoco' has no attribute {name!r}")
