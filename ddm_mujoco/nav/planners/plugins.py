"""Planners from outside the package.

A planner is named by ``module:Class`` (an importable module), ``path/to/file.py:Class`` (a file,
loaded as a module), or the name of an installed entry point in the group ``ddm_mujoco.planners``
(a package declares ``[project.entry-points."ddm_mujoco.planners"] my-planner =
"my_pkg.planner:MyPlanner"`` and ``ddm-mujoco list --planners`` shows it).

The object named is a class (or any callable) taking one :class:`PlannerContext` and returning a
:class:`LocalPlanner`: anything with ``plan(Observation) -> Plan``. It may set ``period`` (s between
plans; default ``PLUGIN_PERIOD``; the scenario's ``planner.period`` wins).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from ddm_mujoco.nav.planners.base import Observation, Plan
from ddm_mujoco.nav.planners.guard import Footprint

ENTRY_POINT_GROUP = "ddm_mujoco.planners"
PLUGIN_PERIOD = 0.25  # s between plans for a plug-in that does not say


class PluginError(ValueError):
    """A planner name that cannot be loaded (the CLI exits 2 with the message)."""


@runtime_checkable
class LocalPlanner(Protocol):
    """What the loop calls every planning period."""

    def plan(self, obs: Observation) -> Plan: ...


@dataclass(frozen=True)
class PlannerContext:
    """What a plug-in planner is built from."""

    name: str  # the name it was given by
    robot_radius: float  # m, the circle around the robot to keep free (its planning radius)
    speed: float  # m/s, the robot's cruise speed V
    footprint: Footprint | None = None  # the robot's real outline (box or disc)
    params: dict = field(default_factory=dict)  # the scenario's [planner] keys
    top_speed: float | None = None  # m/s the robot's wheels can drive (None: unknown)
    rng: np.random.Generator | None = None  # seeded by the episode, for a planner that samples


def installed() -> dict:
    """Installed plug-ins: entry-point name -> entry point (group ``ENTRY_POINT_GROUP``)."""
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def load_factory(name: str):
    """The class (or callable) a plug-in planner name refers to."""
    if ":" in name:
        target, attr = name.rsplit(":", 1)
        if target.endswith(".py") or "/" in target or "\\" in target:
            module = _load_file(Path(target), name)
        else:
            try:
                module = importlib.import_module(target)
            except ImportError as e:
                raise PluginError(
                    f"planner {name!r}: cannot import module {target!r} ({e})"
                ) from None
        try:
            return getattr(module, attr)
        except AttributeError:
            raise PluginError(f"planner {name!r}: module {target!r} has no {attr!r}") from None
    eps = installed()
    if name not in eps:
        from ddm_mujoco.nav.planners import PLANNERS

        plugins = f"; installed plug-ins: {', '.join(sorted(eps))}" if eps else ""
        raise PluginError(
            f"unknown planner {name!r}; built-in: {', '.join(PLANNERS)}{plugins}; "
            "or give module:Class or path/to/file.py:Class"
        )
    try:
        return eps[name].load()
    except Exception as e:  # a broken installed package: say which
        raise PluginError(
            f"planner {name!r}: loading entry point {eps[name].value!r} failed: "
            f"{type(e).__name__}: {e}"
        ) from None


def _load_file(path: Path, name: str):
    if not path.is_file():
        raise PluginError(f"planner {name!r}: file {str(path)!r} not found")
    mod_name = "ddm_mujoco_plugin_" + "".join(
        c if c.isalnum() else "_" for c in str(path.resolve())
    )
    if mod_name in sys.modules:
        return sys.modules[mod_name]
    spec = importlib.util.spec_from_file_location(mod_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as e:
        del sys.modules[mod_name]
        raise PluginError(
            f"planner {name!r}: {path} failed to load: {type(e).__name__}: {e}"
        ) from None
    return module


def make_plugin(name: str, context: PlannerContext):
    """The plug-in planner ``name`` built from ``context``; a PluginError saying what went wrong."""
    factory = load_factory(name)
    if not callable(factory):
        raise PluginError(f"planner {name!r}: {type(factory).__name__} is not a class or callable")
    try:
        planner = factory(context)
    except Exception as e:
        raise PluginError(
            f"planner {name!r}: building it from a PlannerContext failed: {type(e).__name__}: {e}"
        ) from e
    if not isinstance(planner, LocalPlanner):
        raise PluginError(
            f"planner {name!r}: {type(planner).__name__} has no plan(observation) method"
        )
    return planner
