"""Where the fast method should hand a small grid to a full dense ``eigh``: the two side by side.

Below ``diffusion.SMALL_LIMIT`` points the fast method answers with the dense method's kept
eigenpairs (a full ``eigh`` of ``P'``); above it with the block Krylov iteration. This times both
on the same grids, alternating round by round (``ddm_mujoco.bench.timing.alternating``, one BLAS
thread): discs of a 1 m lattice with an obstacle cut out, corridors four points wide, and uniform
random point sets, 40 to 200 points, t = n/2, r = n/10, sigma = 1 m^2. Prints a table (medians)
with the smallest n of each shape from which the iteration is faster, and writes JSON (default
``bench_small_limit.json``).

    python scripts/bench_small_limit.py --out benchmarks/results/bench_small_limit.json
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from threadpoolctl import ThreadpoolController

from ddm_mujoco.bench.timing import alternating, machine
from ddm_mujoco.core import diffusion
from ddm_mujoco.demo import disc_grid


def disc(n: int) -> np.ndarray:
    """About ``n`` points of a 1 m lattice in a disc with a disc-shaped hole (``demo.disc_grid``),
    and a point off the lattice (the robot's)."""
    radius = np.sqrt(n / (np.pi * 15 / 16))
    return np.vstack([[0.13, 0.07], disc_grid(radius, 1.0, [((radius / 2, 0.0), radius / 4)])])


def corridor(n: int) -> np.ndarray:
    """A corridor four lattice points wide, about ``n`` points long in all."""
    x = np.arange(max(1, n // 4), dtype=float)
    return np.vstack([[0.1, 0.2], [(a, b) for a in x for b in (0.0, 1.0, 2.0, 3.0)]])


def scattered(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` uniform random points at about a lattice's density."""
    side = 0.9 * np.sqrt(n)
    return rng.uniform(0.0, side, size=(n, 2))


def grid(shape: str, size: int, rng: np.random.Generator) -> np.ndarray:
    if shape == "disc":
        return disc(size)
    if shape == "corridor":
        return corridor(size)
    return scattered(size, rng)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", default="40,60,80,90,100,120,140,160,200")
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="bench_small_limit.json")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    blas = ThreadpoolController()
    rows = []
    for shape in ("disc", "corridor", "random"):
        for size in (int(s) for s in args.sizes.split(",")):
            pts = grid(shape, size, rng)
            n = len(pts)
            t, r = max(1, n // 2), max(2, n // 10)
            with diffusion.one_blas_thread(blas):
                timed = alternating(
                    {
                        "dense": lambda p=pts, t=t, r=r: diffusion._dense_kept(p, 1.0, t, r),
                        "krylov": lambda p=pts, t=t, r=r: diffusion._krylov_eigenpairs(
                            p, 1.0, t, r
                        ),
                    },
                    args.rounds,
                )
            rows.append(
                {
                    "shape": shape,
                    "n": n,
                    "dense_ms": timed["dense"].median * 1e3,
                    "krylov_ms": timed["krylov"].median * 1e3,
                }
            )
    print(f"SMALL_LIMIT = {diffusion.SMALL_LIMIT} (up to it the fast method is the dense eigh)")
    print(f"{'shape':>9} {'n':>5} {'dense ms':>9} {'krylov ms':>10} {'dense/krylov':>13}")
    for row in rows:
        ratio = row["dense_ms"] / row["krylov_ms"]
        print(
            f"{row['shape']:>9} {row['n']:5d} {row['dense_ms']:9.3f} {row['krylov_ms']:10.3f} "
            f"{ratio:12.2f}x"
        )
    faster_from = {}
    for shape in ("disc", "corridor", "random"):
        mine = [row for row in rows if row["shape"] == shape]
        # the smallest n from which the iteration wins at every larger size measured
        wins = [row["krylov_ms"] < row["dense_ms"] for row in mine]
        first = next((k for k in range(len(mine)) if all(wins[k:])), None)
        faster_from[shape] = mine[first]["n"] if first is not None else None
        print(f"{shape}: the iteration is faster from n = {faster_from[shape]}")
    out = {
        "command": "python scripts/bench_small_limit.py "
        + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items() if k != "out"),
        "small_limit": diffusion.SMALL_LIMIT,
        "faster_from": faster_from,
        "machine": machine(),
        "rows": rows,
    }
    with open(args.out, "w") as f:
        json.dump(out, f, indent=1)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
