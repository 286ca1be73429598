"""Sensor faults injected into lidar scans: Gaussian range noise, dropouts, NaN/inf readings, a
frozen scan (the same scan repeated), a delayed scan.

The planner must treat invalid readings as unknown (never as free space) and survive stale scans.
Faults draw from their own generator, so turning them on does not change the obstacles' motion.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from ddm_mujoco.world.lidar import Scan


@dataclass(frozen=True)
class FaultConfig:
    """Sensor faults injected into the scans (noise, dropouts, spikes, frozen scans)."""

    noise_std: float = 0.0  # m, Gaussian range noise on valid hits
    dropout: float = 0.0  # probability that a reading is lost (NaN: unknown)
    nan_rate: float = 0.0  # probability of a NaN reading
    inf_rate: float = 0.0  # probability of a +inf reading
    freeze_every: float = 0.0  # s, start a frozen-scan episode this often (0: never)
    freeze_cycles: int = 0  # cycles the same scan is repeated in each frozen episode
    delay_cycles: int = 0  # the planner gets the scan from this many cycles ago

    def __post_init__(self):
        for k in ("dropout", "nan_rate", "inf_rate"):
            v = getattr(self, k)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"faults.{k} must be a probability in [0, 1], got {v!r}")
        for k in ("noise_std", "freeze_every"):
            if not getattr(self, k) >= 0:
                raise ValueError(f"faults.{k} must be >= 0, got {getattr(self, k)!r}")
        for k in ("freeze_cycles", "delay_cycles"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"faults.{k} must be an integer >= 0, got {v!r}")

    @property
    def active(self) -> bool:
        """Whether any fault is switched on."""
        return any(
            (
                self.noise_std,
                self.dropout,
                self.nan_rate,
                self.inf_rate,
                self.freeze_every and self.freeze_cycles,
                self.delay_cycles,
            )
        )


class SensorFaults:
    """Applies a FaultConfig to each scan with a seeded generator, counting what it did."""

    def __init__(self, config: FaultConfig, rng: np.random.Generator):
        self.config = config
        self.rng = rng
        self._queue: deque[Scan] = deque()
        self._frozen: Scan | None = None
        self._frozen_left = 0
        self._next_freeze = config.freeze_every if config.freeze_every > 0 else np.inf
        self.frozen_cycles = 0  # how many cycles got a frozen scan (reported in the metrics)
        self.corrupted = 0  # readings made invalid

    def apply(self, scan: Scan) -> Scan:
        """The scan as the faulty sensor reports it."""
        c = self.config
        raw = scan.ranges.copy()
        hit = scan.hit.copy()
        n = raw.size
        if c.noise_std > 0:
            noisy = raw + self.rng.normal(0.0, c.noise_std, n)
            raw = np.where(hit, np.clip(noisy, 0.0, scan.max_range), raw)
        bad = np.zeros(n, dtype=bool)
        for rate, value in ((c.dropout, np.nan), (c.nan_rate, np.nan), (c.inf_rate, np.inf)):
            if rate > 0:
                m = self.rng.random(n) < rate
                raw[m] = value
                bad |= m
        self.corrupted += int(bad.sum())
        valid = scan.valid & np.isfinite(raw)
        out = replace(scan, ranges=np.where(valid, raw, np.nan), hit=hit & valid, valid=valid)
        # A frozen sensor keeps delivering its last scan.
        if self._frozen_left > 0:
            self._frozen_left -= 1
            self.frozen_cycles += 1
            out = self._frozen
        elif scan.time >= self._next_freeze and c.freeze_cycles > 0:
            self._frozen = out
            self._frozen_left = c.freeze_cycles - 1
            self._next_freeze = scan.time + c.freeze_every
            self.frozen_cycles += 1
        if c.delay_cycles > 0:
            self._queue.append(out)
            if len(self._queue) > c.delay_cycles:
                return self._queue.popleft()
            return self._queue[0]
        return out
