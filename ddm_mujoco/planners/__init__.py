"""Local planners behind one interface: ``plan(Observation) -> Plan``.

``ddm-paper``: the paper to the letter (T = 1 s, 1 m grid, t = n/2, r = 0.1 n, R = 2 m, a margin
of 0.25 m around hits). ``ddm``: the product default (see the README for what it changes).
``straight``: follows the global path blindly.
"""

from __future__ import annotations

from .astar import AStarPlanner
from .base import Observation, Plan, heading_to_unicycle
from .ddm import DDMConfig, DDMPlanner
from .dwa import DWAConfig, DWAPlanner
from .guard import Footprint
from .straight import StraightConfig, StraightPlanner

PLANNERS = ("ddm", "ddm-paper", "astar", "dwa", "straight")

# Planning period (s) each planner runs at unless the scenario says otherwise.
DEFAULT_PERIOD = {"ddm": 0.25, "ddm-paper": 1.0, "astar": 0.25, "dwa": 0.25, "straight": 0.25}
# What `ddm` changes relative to the paper (keys of DDMConfig).
DDM_PRODUCT = {"margin": 0.6, "moving_margin": 1.5, "escape": True, "backtrack": True, "lookahead": 1.0,
               "guard": True, "predict": True, "speed_control": True}


def make_planner(name: str, params: dict, robot_radius: float, speed: float,
                 footprint: Footprint | None = None):
    """``robot_radius``: the circle the planner keeps free; ``footprint``: the robot's outline
    for the footprint guard (``planner.guard``; without it the guard uses that circle)."""
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; valid: {', '.join(PLANNERS)}")
    if name == "straight":
        keep = {k: v for k, v in params.items() if k in ("lookahead",)}
        return StraightPlanner(StraightConfig(speed=speed, **keep))
    if name == "dwa":
        keep = {k: v for k, v in params.items() if k in DWAConfig.__dataclass_fields__}
        keep.setdefault("period", DEFAULT_PERIOD["dwa"])
        return DWAPlanner(DWAConfig(speed=speed, **keep), robot_radius)
    # astar sees exactly what ddm sees: the same grid, margins, goal and fallbacks.
    base = dict(DDM_PRODUCT) if name in ("ddm", "astar") else {}
    base.update({k: v for k, v in params.items()
                 if k in DDMConfig.__dataclass_fields__ and k != "speed"})
    cls = AStarPlanner if name == "astar" else DDMPlanner
    return cls(DDMConfig(speed=speed, **base), robot_radius, name=name, footprint=footprint)


__all__ = ["DEFAULT_PERIOD", "PLANNERS", "Observation", "Plan", "heading_to_unicycle",
           "make_planner"]
