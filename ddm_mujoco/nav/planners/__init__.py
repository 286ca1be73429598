"""Local planners behind one interface: ``plan(Observation) -> Plan``.

``BUILT_IN`` is the one table of the built-in planners: each entry's configuration class, how it
is built from a :class:`PlannerContext` (exactly as a plug-in is), its default period and the
configuration values it presets. ``ddm-paper``: the paper to the letter (T = 1 s, 1 m grid,
t = n/2, r = 0.1 n, R = 2 m, a margin of 0.25 m around hits). ``ddm``: the product (``DDM_PRODUCT``
says what it changes). ``astar``: ``ddm``'s grid, goal and fallbacks with A* in place of the
diffusion maps. ``dwa``: ROS's Dynamic Window Approach. ``mppi``: Model Predictive Path Integral
control with Nav2-style critics. ``orca``: the robot as an ORCA agent (RVO2) among the tracked
movers, CrowdNav's baseline policy. ``straight``: follows the global path blindly. Any other name
is a plug-in (:mod:`ddm_mujoco.nav.planners.plugins`: ``module:Class``, ``file.py:Class`` or an
installed entry point).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields

import numpy as np

from ddm_mujoco.nav.planners.astar import AStarPlanner
from ddm_mujoco.nav.planners.base import Observation, Plan, PlanMode, heading_to_unicycle
from ddm_mujoco.nav.planners.ddm import DDMConfig, DDMPlanner
from ddm_mujoco.nav.planners.dwa import DWAConfig, DWAPlanner
from ddm_mujoco.nav.planners.guard import Footprint
from ddm_mujoco.nav.planners.mppi import MPPIConfig, MPPIPlanner
from ddm_mujoco.nav.planners.orca import OrcaConfig, OrcaPlanner
from ddm_mujoco.nav.planners.plugins import (
    PLUGIN_PERIOD,
    LocalPlanner,
    PlannerContext,
    PluginError,
    installed,
    make_plugin,
)
from ddm_mujoco.nav.planners.straight import StraightConfig, StraightPlanner

# What `ddm` changes relative to the paper (keys of DDMConfig).
DDM_PRODUCT = {
    "margin": 0.6,
    "min_margin": 0.25,
    "moving_margin": 1.5,
    "escape": True,
    "backtrack": True,
    "lookahead": 1.0,
    "guard": True,
    "predict": True,
    "speed_control": True,
    "backup_after": 1.0,
    "adapt": True,
    "refine": 2,
    "alpha": 1.0,
    "movers_in_time": True,
    "sidesteps": 6,
    "sidestep_forward": True,
    "predict_speed_horizon": 3.0,
    "predict_reach": 3.0,
    "taut": True,
    "share_clearance": 1.0,
}
# The paper's grid and kernel stay ddm-paper's whatever a scenario sets: its one uniform lattice and
# alpha = 0 (a scenario's refined or fitted lattice, or density-normalised kernel, applies to ddm
# and astar).
PAPER_FIXED = ("refine", "alpha", "adapt")


@dataclass(frozen=True)
class PlannerEntry:
    """One built-in planner."""

    name: str
    config: type  # its configuration dataclass (the scenario's [planner] keys it reads)
    build: Callable[[PlannerContext, object], LocalPlanner]  # (context, config) -> the planner
    period: float  # s between plans unless the scenario's planner.period says otherwise
    preset: dict = field(default_factory=dict)  # config values it sets before the scenario's
    fixed: tuple[str, ...] = ()  # config keys a scenario cannot change for it
    evades: bool = False  # it may evade a mover up to the wheels' top speed (evade_speed)

    def make(self, context: PlannerContext):
        """The planner for ``context``: its config from the preset, then the context's params
        (the keys the config has, less ``fixed``)."""
        own = {f.name for f in fields(self.config)} - {"speed", *self.fixed}
        values = dict(self.preset)
        if self.evades and context.top_speed is not None:
            values["evade_speed"] = max(float(context.top_speed), context.speed)
        values.update({k: v for k, v in context.params.items() if k in own})
        return self.build(context, self.config(speed=context.speed, **values))


def _diffusion(cls):
    def build(context: PlannerContext, config: DDMConfig):
        return cls(config, context.robot_radius, name=context.name, footprint=context.footprint)

    return build


def _dwa(context: PlannerContext, config: DWAConfig):
    return DWAPlanner(config, context.robot_radius, footprint=context.footprint)


def _mppi(context: PlannerContext, config: MPPIConfig):
    rng = context.rng if context.rng is not None else np.random.default_rng(0)
    return MPPIPlanner(config, context.robot_radius, rng, footprint=context.footprint)


def _orca(context: PlannerContext, config: OrcaConfig):
    return OrcaPlanner(config, context.robot_radius)


def _straight(context: PlannerContext, config: StraightConfig):
    return StraightPlanner(config)


BUILT_IN = {
    e.name: e
    for e in (
        PlannerEntry("ddm", DDMConfig, _diffusion(DDMPlanner), 0.25, DDM_PRODUCT, evades=True),
        PlannerEntry("ddm-paper", DDMConfig, _diffusion(DDMPlanner), 1.0, fixed=PAPER_FIXED),
        # astar sees exactly what ddm sees: the same grid, margins, goal and fallbacks.
        PlannerEntry("astar", DDMConfig, _diffusion(AStarPlanner), 0.25, DDM_PRODUCT, evades=True),
        PlannerEntry("dwa", DWAConfig, _dwa, 0.25, {"period": 0.25}),
        PlannerEntry("mppi", MPPIConfig, _mppi, 0.25, {"period": 0.25}),
        PlannerEntry("orca", OrcaConfig, _orca, 0.25, {"period": 0.25}),
        PlannerEntry("straight", StraightConfig, _straight, 0.25),
    )
}
PLANNERS = tuple(BUILT_IN)
DEFAULT_PERIOD = {name: e.period for name, e in BUILT_IN.items()}  # s


def make_planner(
    name: str,
    params: dict,
    robot_radius: float,
    speed: float,
    footprint: Footprint | None = None,
    top_speed: float | None = None,
    rng: np.random.Generator | None = None,
):
    """The planner ``name`` (built-in or a plug-in) for a robot: ``robot_radius`` the circle the
    planner keeps free; ``footprint`` the robot's outline for the footprint guard (without it the
    guard uses that circle); ``top_speed`` m/s the robot's wheels can drive (``ddm`` and ``astar``
    evade up to it); ``rng`` the generator of a sampling planner (``mppi``; default: seeded 0)."""
    return build_planner(
        PlannerContext(name, robot_radius, speed, footprint, dict(params), top_speed, rng)
    )


def build_planner(context: PlannerContext):
    """The planner ``context.name`` names, built from ``context``: a built-in planner through its
    table entry, any other name as a plug-in."""
    if context.name in BUILT_IN:
        return BUILT_IN[context.name].make(context)
    return make_plugin(context.name, context)


def planning_period(name: str, planner, params: dict) -> float:
    """s between plans: the scenario's ``planner.period``, else the planner's default (a plug-in's
    ``period`` attribute, else ``PLUGIN_PERIOD``)."""
    if "period" in params:
        return float(params["period"])
    if name in BUILT_IN:
        return BUILT_IN[name].period
    return float(getattr(planner, "period", PLUGIN_PERIOD))


def check_planner(name: str) -> None:
    """Raise :class:`PluginError` (a ValueError) naming the problem unless ``name`` can be built."""
    if name not in BUILT_IN:
        from ddm_mujoco.nav.planners.plugins import load_factory

        load_factory(name)


def planner_names() -> list[tuple[str, str]]:
    """(name, where it comes from) of the built-in planners and the installed plug-ins."""
    return [(n, "built-in") for n in BUILT_IN] + [
        (n, ep.value) for n, ep in sorted(installed().items())
    ]


__all__ = [
    "BUILT_IN",
    "DEFAULT_PERIOD",
    "PLANNERS",
    "LocalPlanner",
    "Observation",
    "Plan",
    "PlanMode",
    "PlannerContext",
    "PlannerEntry",
    "PluginError",
    "build_planner",
    "check_planner",
    "heading_to_unicycle",
    "make_planner",
    "planner_names",
    "planning_period",
]
