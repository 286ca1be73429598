"""Write the built-in ``office`` scenario: one floor plan of the ``indoor`` family's generator
(``ddm_mujoco.world.floorplan``), its map as ``models/maps/office.txt`` and the scenario, with its
furniture and people, as ``ddm_mujoco/scenarios/office.toml``.

    python scripts/make_office.py            # the committed office (seed 36)
    python scripts/make_office.py --seed 3 --map-out /tmp/office.txt --toml-out /tmp/office.toml

The map is written at the generator's 5 cm; the robot's start room and the destination room both
open onto the corridor through doorways (of the plan's 0.9-1.5 m); the default seed was picked
(among seeds 0-59) for three people in the corridor and a 0.9 m doorway on the way, the narrowest
the generator draws.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ddm_mujoco.world.floorplan import floor_plan
from ddm_mujoco.world.maps import format_map

ROOT = Path(__file__).resolve().parents[1]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(round(v, 4))
    if isinstance(v, str):
        return f'"{v}"'
    return str(v)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seed", type=int, default=36)
    ap.add_argument("--map-out", default=str(ROOT / "models" / "maps" / "office.txt"))
    ap.add_argument("--toml-out", default=str(ROOT / "ddm_mujoco" / "scenarios" / "office.toml"))
    a = ap.parse_args(argv)
    fp = floor_plan(np.random.default_rng(a.seed), name="office")
    Path(a.map_out).write_text(
        format_map(
            fp.map.occupied,
            fp.map.resolution,
            fp.map.origin,
            fp.map.wall_height,
            comment=f"The office floor plan: python scripts/make_office.py --seed {a.seed} "
            "(indoor generator)",
        )
    )
    _, _, y0, y1 = fp.corridor
    lines = [
        'name = "office"',
        f'description = "An office floor (scripts/make_office.py --seed {a.seed}): rooms on '
        "both sides of a "
        f"{y1 - y0:.2f} m corridor, doorways {min(fp.doors):.2f}-{max(fp.doors):.2f} m, furniture, "
        f'{sum(o.moving for o in fp.obstacles)} people walking the corridor."',
        'map = "office"',
        f"start = {_toml_value(fp.start)}",
        f"destination = {_toml_value(fp.destination)}",
        "time_limit = 180.0",
    ]
    for o in fp.obstacles:
        lines += [
            "",
            "[[obstacles]]",
            f'name = "{o.name}"',
            f"position = {_toml_value(o.position)}",
            f"radius = {_toml_value(o.radius)}",
            f'motion = "{o.motion}"',
        ]
        if o.moving:
            lines += [f"speed = {_toml_value(o.speed)}", f"waypoints = {_toml_value(o.waypoints)}"]
    Path(a.toml_out).write_text("\n".join(lines) + "\n")
    print(f"wrote {a.map_out} and {a.toml_out}: doorways {fp.doors}, corridor {y1 - y0:.2f} m")


if __name__ == "__main__":
    main()
