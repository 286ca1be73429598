"""Regenerate models/maps/hall.txt: the paper's hall/corridor map (in the spirit of its Fig. 3).

105 x 120 m at 1 m per cell. Start (23.5, 38.5) and destination (27.5, 103.5): a long wall at
y = 44-52 m closes the direct way north except at its east end, so the route runs east past
(80, 40) and then north-west through the hall around a block of rooms. Corridors are at least
10 m wide, so a 2.5 m-radius obstacle can be passed.
"""

from pathlib import Path

import numpy as np

from ddm_mujoco.world.maps import format_map

W, H = 105, 120


def build() -> np.ndarray:
    occ = np.zeros((H, W), dtype=bool)  # occ[y, x], row 0 at y = 0
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True

    def block(x0, x1, y0, y1):
        occ[y0:y1, x0:x1] = True

    block(0, 76, 44, 52)  # the long wall: the way north is at x > 76
    block(34, 70, 16, 22)  # a wall south of the start corridor
    block(40, 60, 68, 86)  # a block of rooms in the hall
    block(88, 92, 64, 104)  # a partition on the east side of the hall
    block(10, 20, 64, 72)  # pillars in the west of the hall
    block(66, 72, 100, 108)
    block(8, 14, 20, 26)  # a pillar in the south-west room
    return occ


if __name__ == "__main__":
    out = Path(__file__).resolve().parent.parent / "models" / "maps" / "hall.txt"
    out.write_text(
        format_map(build(), 1.0, comment="ddm_mujoco hall map, made by scripts/make_hall_map.py")
    )
    print(f"wrote {out}")
