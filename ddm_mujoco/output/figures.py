"""Pictures of a sweep, written beside its ``summary.md`` as ``summary.png``: the outcome shares per
planner and family (stacked bars) and the distribution of time to goal over the successful runs
(box plots), for ``bench`` (one group per family) and ``barn`` (one group in all)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUTCOMES = ("success", "collision", "timeout", "stuck", "error")  # bar segments, bottom up
COLOURS = {
    "success": "#2e7d32",
    "collision": "#c62828",
    "timeout": "#f9a825",
    "stuck": "#6d4c41",
    "error": "#616161",
    "other": "#bdbdbd",
}
FIGURE = "summary.png"


def outcome_shares(rows: list[dict], group: str = "family") -> tuple[list[tuple[str, str]], dict]:
    """The (group, planner) pairs in first-seen order and, per outcome of ``OUTCOMES`` plus
    ``other`` (anything else, e.g. an interrupted run), the share of each pair's episodes: the
    shares of a pair sum to 1."""
    pairs = list(dict.fromkeys((str(r.get(group, "")), str(r["planner"])) for r in rows))
    shares = {k: np.zeros(len(pairs)) for k in (*OUTCOMES, "other")}
    for i, (g, p) in enumerate(pairs):
        rs = [r for r in rows if str(r.get(group, "")) == g and str(r["planner"]) == p]
        for r in rs:
            o = r.get("outcome")
            shares[o if o in OUTCOMES else "other"][i] += 1.0 / len(rs)
    return pairs, shares


def _time(r: dict, key: str) -> float | None:
    v = r.get(key)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


def plot_sweep(
    rows: list[dict],
    path: Path,
    *,
    group: str = "family",
    time_key: str = "time_to_goal",
    title: str = "",
) -> Path:
    """Write the sweep's figure to ``path`` (PNG) and return it. ``group``: the column the bars
    are grouped by (``family`` for bench, none for barn); ``time_key``: the time-to-goal column."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs, shares = outcome_shares(rows, group)
    labels = [f"{g}\n{p}" if g else p for g, p in pairs]
    width = max(6.0, 0.55 * len(pairs) + 2.0)
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(width, 7.5), constrained_layout=True)
    x = np.arange(len(pairs))
    bottom = np.zeros(len(pairs))
    for k in (*OUTCOMES, "other"):
        if shares[k].any():
            ax.bar(x, shares[k], bottom=bottom, color=COLOURS[k], label=k, width=0.8)
            bottom += shares[k]
    ax.set_xticks(x, labels, fontsize=7, rotation=90 if len(pairs) > 12 else 0)
    ax.set_ylim(0, 1)
    ax.set_ylabel("share of episodes")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    ax.set_title(title or "outcomes per planner" + (" and family" if group else ""))
    times: list[list[float]] = [[] for _ in pairs]
    where = {pr: i for i, pr in enumerate(pairs)}
    for r in rows:
        t = _time(r, time_key)
        if r.get("outcome") == "success" and t is not None:
            times[where[(str(r.get(group, "")), str(r["planner"]))]].append(t)
    has = [i for i, ts in enumerate(times) if ts]
    if has:
        bx.boxplot([times[i] for i in has], positions=x[has], widths=0.6, showfliers=True)
    bx.set_xticks(x, labels, fontsize=7, rotation=90 if len(pairs) > 12 else 0)
    bx.set_xlim(-0.6, len(pairs) - 0.4)
    bx.set_ylabel("time to goal, s (successes)")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
