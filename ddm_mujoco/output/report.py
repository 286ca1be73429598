"""``ddm-mujoco report DIR...``: a self-contained ``report.html`` per run folder that shows the
video, the trajectory plot and the metrics table (relative paths: it opens from disk)."""

from __future__ import annotations

import html
import json
from pathlib import Path


def _rows(m: dict, prefix: str = "") -> list[tuple[str, str]]:
    out = []
    for k, v in m.items():
        if k == "collision_events":
            continue
        if isinstance(v, dict):
            out += _rows(v, f"{prefix}{k}.")
        elif isinstance(v, float):
            out.append((prefix + k, f"{v:.4g}"))
        else:
            out.append((prefix + k, str(v)))
    return out


def write_report(run_dir: str | Path) -> Path:
    """Write ``report.html`` (metrics, trajectory plot, the video if any) in a run folder."""
    d = Path(run_dir)
    mfile = d / "metrics.json"
    if not mfile.is_file():
        raise FileNotFoundError(f"{mfile}: no metrics.json (is {d} a run folder?)")
    m = json.loads(mfile.read_text())
    title = html.escape(f"{m.get('scenario')} / {m.get('planner')} / seed {m.get('seed')}")
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{title}</title>",
        "<style>body{font-family:sans-serif;margin:2em;max-width:1400px}"
        "table{border-collapse:collapse}td{border:1px solid #ccc;padding:2px 8px}"
        ".media{display:flex;gap:2em;flex-wrap:wrap;align-items:flex-start}</style></head><body>",
        f"<h1>{title}: {html.escape(str(m.get('outcome')))}</h1><div class='media'>",
    ]
    if (d / "episode.mp4").is_file():
        parts.append("<video src='episode.mp4' controls width='640'></video>")
    if (d / "trajectory.png").is_file():
        parts.append("<img src='trajectory.png' width='560' alt='trajectory'>")
    parts.append("</div><h2>Metrics</h2><table>")
    parts += [f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in _rows(m)]
    parts.append("</table>")
    ev = m.get("collision_events") or []
    if ev:
        parts.append(
            "<h2>Collisions</h2><table><tr><td>onset s</td><td>obstacle</td>"
            "<td>penetration m</td><td>peak force N</td></tr>"
        )
        parts += [
            f"<tr><td>{e['onset']:.2f}</td><td>{html.escape(e['obstacle'])}</td>"
            f"<td>{e['max_penetration']:.4f}</td><td>{e['peak_force']:.1f}</td></tr>"
            for e in ev
        ]
        parts.append("</table>")
    parts.append("</body></html>")
    out = d / "report.html"
    out.write_text("\n".join(parts))
    return out
