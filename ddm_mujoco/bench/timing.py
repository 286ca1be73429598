"""Timing for the speed benchmarks: alternating runs, medians, and the machine they ran on.

Timings on a shared or virtual machine drift by tens of per cent within a minute. Two ways of
doing one job timed one after the other compare the machine's moods as much as the ways, so
:func:`alternating` runs them in turns, one call of each per round (the order rotating from
round to round), and reports each one's median and minimum over the rounds: a drift slows
every way alike. :func:`machine` records what the numbers were measured on, and
:func:`write_study` writes a study's JSON with it.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

PACKAGES = ("mujoco", "numpy", "scipy", "numba")


@dataclass(frozen=True)
class Timing:
    """One way's times over the rounds of :func:`alternating`."""

    times: tuple[float, ...]  # s, one per round
    result: object  # what the last call returned

    @property
    def median(self) -> float:  # s
        return float(np.median(self.times))

    @property
    def best(self) -> float:  # s
        return float(min(self.times))


def alternating(
    ways: Mapping[str, Callable[[], object]], rounds: int, warmup: int = 1
) -> dict[str, Timing]:
    """Time every way ``rounds`` times in turns (round k starts with way k mod len(ways)),
    after ``warmup`` untimed rounds."""
    if rounds < 1 or warmup < 0:
        raise ValueError(f"rounds must be >= 1 and warmup >= 0, got {rounds}, {warmup}")
    names = list(ways)
    times: dict[str, list[float]] = {k: [] for k in names}
    results: dict[str, object] = {}
    for k in range(warmup + rounds):
        for name in names[k % len(names) :] + names[: k % len(names)]:
            t0 = time.perf_counter()
            results[name] = ways[name]()
            if k >= warmup:
                times[name].append(time.perf_counter() - t0)
    return {k: Timing(tuple(times[k]), results[k]) for k in names}


def _processor() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def versions() -> dict:
    """Python, the platform and the versions of this package (as imported: an editable install's
    metadata keeps the version it was installed at) and of those the timings depend on."""
    from ddm_mujoco import __version__

    out = {"python": platform.python_version(), "platform": platform.platform()}
    out["ddm-mujoco"] = __version__
    for name in PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def machine() -> dict:
    """:func:`versions` with the processor, its core count and the BLAS libraries loaded."""
    from threadpoolctl import threadpool_info

    blas = [
        {k: lib.get(k) for k in ("internal_api", "version", "num_threads", "architecture")}
        for lib in threadpool_info()
        if lib.get("user_api") == "blas"
    ]
    return {**versions(), "processor": _processor(), "cpus": os.cpu_count(), "blas": blas}


def write_study(path: str | Path, command: str, **fields) -> Path:
    """Write a study's JSON to ``path`` (its folder made): the ``command`` that made it, the
    package's version, :func:`machine`, then ``fields`` (its table, its rows) as given."""
    from ddm_mujoco import __version__

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = {"command": command, "version": __version__, "machine": machine(), **fields}
    path.write_text(json.dumps(out, indent=1))
    return path
