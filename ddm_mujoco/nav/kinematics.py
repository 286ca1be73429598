"""Differential-drive (unicycle) kinematics shared by the roll-outs of the guard, ``dwa`` and the
speed choice against predicted obstacles."""

from __future__ import annotations

import numpy as np


def arcs(pose, v, w, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unicycle motion from ``pose`` under commands ``v`` (K,) m/s and ``w`` (K,) rad/s, each held
    constant: x, y and heading (K, T) at times ``t`` (T,) or (K, T) s (|w| < 1e-6: straight)."""
    x, y, th = pose
    v = np.asarray(v, dtype=float)[:, None]
    w = np.asarray(w, dtype=float)[:, None]
    TH = th + w * t
    straight = np.abs(w) < 1e-6
    ws = np.where(straight, 1.0, w)
    X = np.where(straight, x + v * t * np.cos(th), x + (v / ws) * (np.sin(TH) - np.sin(th)))
    Y = np.where(straight, y + v * t * np.sin(th), y - (v / ws) * (np.cos(TH) - np.cos(th)))
    return X, Y, TH
