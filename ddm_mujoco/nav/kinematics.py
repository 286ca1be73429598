"""Differential-drive (unicycle) kinematics shared by the roll-outs of the guard, ``dwa`` and the
speed choice against predicted obstacles, and the Move law that turns a heading into wheel
commands."""

from __future__ import annotations

import numpy as np

K_TURN = 2.0  # 1/s, the Move law's turn-rate gain on the heading error
MAX_OMEGA = 2.0  # rad/s, the Move law's (and the robots' commanded) turn-rate limit


def move_law(err, speed, k_turn: float = K_TURN, max_omega: float = MAX_OMEGA):
    """Move (the paper's III.C) for heading errors ``err`` (rad): (v, omega) = (speed x
    cos^2(err), none beyond 90 degrees; k_turn x err within +-max_omega). Arrays or scalars."""
    return speed * np.maximum(np.cos(err), 0.0) ** 2, np.clip(k_turn * err, -max_omega, max_omega)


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
