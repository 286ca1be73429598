"""The 2-D lidar: a ring of MuJoCo rangefinders, evaluated only when a scan is taken.

Rangefinders run inside every ``mj_step`` and with 360 beams dominate its cost, so the simulation
disables the sensor stage (``mjDSBL_SENSOR``) and :func:`take_scan` computes the position-stage
sensors on demand, from the current state.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np

from ddm_mujoco.world.build import WorldInfo


@dataclass(frozen=True)
class Scan:
    """One lidar scan in the robot frame."""

    angles: np.ndarray  # rad, beam directions relative to the robot heading
    ranges: np.ndarray  # m; a beam without a hit reads the full range
    hit: np.ndarray  # bool: the beam hit something within range
    valid: np.ndarray  # bool: the reading is usable (faults make it False; unknown, not free)
    max_range: float  # m
    time: float  # s, simulation time of the scan
    origin: tuple[float, float, float]  # world x, y (m) and yaw (rad) of the lidar

    @cached_property
    def full_ring(self) -> bool:
        """Whether the beams go all the way round (no blind sector)."""
        a = self.angles
        return len(a) > 1 and float(a[-1] - a[0]) + abs(float(a[1] - a[0])) >= 2 * np.pi - 1e-9

    @cached_property
    def hit_points(self) -> np.ndarray:
        """(hits, 2): world x, y of the beam hits, m (computed once; read-only)."""
        x, y, yaw = self.origin
        a = yaw + self.angles[self.hit]
        r = self.ranges[self.hit]
        pts = np.column_stack([x + r * np.cos(a), y + r * np.sin(a)])
        pts.flags.writeable = False
        return pts

    @cached_property
    def seen_ranges(self) -> np.ndarray:
        """(beams,) m: the readings, -inf where a reading is invalid (unknown, never free; computed
        once; read-only)."""
        r = np.where(self.valid, self.ranges, -np.inf)
        r.flags.writeable = False
        return r


def raw_to_scan(raw: np.ndarray, angles: np.ndarray, max_range: float, time: float, origin) -> Scan:
    """Turn rangefinder readings into a :class:`Scan`. This is the one place where MuJoCo's
    "no hit" (-1) becomes "free to the full range"."""
    raw = np.asarray(raw, dtype=float)
    finite = np.isfinite(raw)
    no_hit = finite & (raw < 0)
    hit = finite & (raw >= 0) & (raw < max_range)
    ranges = np.where(no_hit | (finite & (raw >= max_range)), max_range, raw)
    ranges = np.where(finite, ranges, np.nan)
    return Scan(
        angles=angles,
        ranges=ranges,
        hit=hit,
        valid=finite,
        max_range=max_range,
        time=time,
        origin=origin,
    )


def disable_sensors_between_scans(model: mujoco.MjModel) -> None:
    """Switch MuJoCo's sensor stage off (a scan switches it on for one call)."""
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def take_scan(model: mujoco.MjModel, data: mujoco.MjData, info: WorldInfo) -> Scan:
    """Evaluate the rangefinders at the current state (kinematics first) and return the scan."""
    flag = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    was_disabled = bool(model.opt.disableflags & flag)
    if was_disabled:
        model.opt.disableflags &= ~flag
    try:
        mujoco.mj_kinematics(model, data)
        mujoco.mj_sensorPos(model, data)
    finally:
        if was_disabled:
            model.opt.disableflags |= flag
    raw = data.sensordata[info.lidar_sensor_adr].copy()
    xy = data.site_xpos[info.lidar_site][:2]
    R = data.site_xmat[info.lidar_site].reshape(3, 3)
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    return raw_to_scan(
        raw,
        info.lidar_angles,
        info.lidar_range,
        float(data.time),
        (float(xy[0]), float(xy[1]), yaw),
    )
