"""Local planners behind one interface: ``plan(Observation) -> Plan``.

``ddm-paper``: the paper to the letter (T = 1 s, 1 m grid, t = n/2, r = 0.1 n, R = 2 m, a margin
of 0.25 m around hits). ``ddm``: the product default (see the README for what it changes).
``mppi``: Model Predictive Path Integral control with Nav2-style critics (:mod:`.mppi`).
``straight``: follows the global path blindly. Any other name is a plug-in (see
:mod:`ddm_mujoco.nav.planners.plugins`: ``module:Class``, ``file.py:Class`` or an installed entry point).
"""

from __future__ import annotations

import numpy as np

from ddm_mujoco.nav.planners.astar import AStarPlanner
from ddm_mujoco.nav.planners.base import Observation, Plan, heading_to_unicycle
from ddm_mujoco.nav.planners.ddm import DDMConfig, DDMPlanner
from ddm_mujoco.nav.planners.dwa import DWAConfig, DWAPlanner
from ddm_mujoco.nav.planners.guard import Footprint
from ddm_mujoco.nav.planners.mppi import MPPIConfig, MPPIPlanner
from ddm_mujoco.nav.planners.plugins import (
    PLUGIN_PERIOD,
    LocalPlanner,
    PlannerContext,
    PluginError,
    installed,
    make_plugin,
)
from ddm_mujoco.nav.planners.straight import StraightConfig, StraightPlanner

PLANNERS = ("ddm", "ddm-paper", "astar", "dwa", "mppi", "straight")

# Planning period (s) each planner runs at unless the scenario says otherwise.
DEFAULT_PERIOD = {"ddm": 0.25, "ddm-paper": 1.0, "astar": 0.25, "dwa": 0.25, "mppi": 0.25, "straight": 0.25}
# What `ddm` changes relative to the paper (keys of DDMConfig).
DDM_PRODUCT = {"margin": 0.6, "min_margin": 0.25, "moving_margin": 1.5, "escape": True, "backtrack": True,
               "lookahead": 1.0, "guard": True, "predict": True, "speed_control": True, "backup_after": 1.0,
               "adapt": True, "refine": 2, "alpha": 1.0, "movers_in_time": True, "sidesteps": 6}
# The paper's grid and kernel stay ddm-paper's whatever a scenario sets: its one uniform lattice and
# alpha = 0 (a scenario's refined or fitted lattice, or density-normalised kernel, applies to ddm and astar).
PAPER_FIXED = ("refine", "alpha", "adapt")


def make_planner(name: str, params: dict, robot_radius: float, speed: float,
                 footprint: Footprint | None = None, top_speed: float | None = None,
                 rng: np.random.Generator | None = None):
    """``robot_radius``: the circle the planner keeps free; ``footprint``: the robot's outline
    for the footprint guard (``planner.guard``; without it the guard uses that circle);
    ``top_speed``: m/s the robot's wheels can drive (``ddm`` and ``astar`` evade up to it);
    ``rng``: the generator of a sampling planner (``mppi``; default: seeded 0)."""
    if name not in PLANNERS:
        return make_plugin(name, PlannerContext(name, robot_radius, speed, footprint, dict(params)))
    if name == "straight":
        keep = {k: v for k, v in params.items() if k in ("lookahead",)}
        return StraightPlanner(StraightConfig(speed=speed, **keep))
    if name == "mppi":
        keep = {k: v for k, v in params.items() if k in MPPIConfig.__dataclass_fields__ and k != "speed"}
        keep.setdefault("period", DEFAULT_PERIOD["mppi"])
        return MPPIPlanner(MPPIConfig(speed=speed, **keep), robot_radius,
                           rng if rng is not None else np.random.default_rng(0), footprint=footprint)
    if name == "dwa":
        keep = {k: v for k, v in params.items() if k in DWAConfig.__dataclass_fields__}
        keep.setdefault("period", DEFAULT_PERIOD["dwa"])
        return DWAPlanner(DWAConfig(speed=speed, **keep), robot_radius, footprint=footprint)
    # astar sees exactly what ddm sees: the same grid, margins, goal and fallbacks.
    base = dict(DDM_PRODUCT) if name in ("ddm", "astar") else {}
    if base and top_speed is not None:
        base["evade_speed"] = max(float(top_speed), speed)
    base.update({k: v for k, v in params.items()
                 if k in DDMConfig.__dataclass_fields__ and k != "speed"
                 and not (name == "ddm-paper" and k in PAPER_FIXED)})
    cls = AStarPlanner if name == "astar" else DDMPlanner
    return cls(DDMConfig(speed=speed, **base), robot_radius, name=name, footprint=footprint)


def planning_period(name: str, planner, params: dict) -> float:
    """s between plans: the scenario's ``planner.period``, else the planner's default (a plug-in's
    ``period`` attribute, else ``PLUGIN_PERIOD``)."""
    if "period" in params:
        return float(params["period"])
    if name in DEFAULT_PERIOD:
        return DEFAULT_PERIOD[name]
    return float(getattr(planner, "period", PLUGIN_PERIOD))


def check_planner(name: str) -> None:
    """Raise :class:`PluginError` (a ValueError) naming the problem unless ``name`` can be built."""
    if name not in PLANNERS:
        from ddm_mujoco.nav.planners.plugins import load_factory

        load_factory(name)


def planner_names() -> list[tuple[str, str]]:
    """(name, where it comes from) of the built-in planners and the installed plug-ins."""
    return [(n, "built-in") for n in PLANNERS] + [(n, ep.value) for n, ep in sorted(installed().items())]


__all__ = ["DEFAULT_PERIOD", "PLANNERS", "LocalPlanner", "Observation", "Plan", "PlannerContext",
           "PluginError", "check_planner", "heading_to_unicycle", "make_planner", "planner_names",
           "planning_period"]
