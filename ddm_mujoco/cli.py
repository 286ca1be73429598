"""The ``ddm-mujoco`` command line."""

from __future__ import annotations

import os

# One BLAS thread: the planner's matrices are small, and on 2 cores OpenBLAS's thread pool makes
# eigensolves 10x slower at random (measured). Must be set before numpy is imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import sys


def _cmd_plan_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    return 0 if run_demo(resolution=args.resolution) else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ddm-mujoco",
        description="Dynamic Diffusion Maps local planning for a mobile robot in MuJoCo",
    )
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("plan-demo", help="plan on a disc grid with obstacles (planner core only)")
    d.add_argument("--resolution", type=float, default=1.0, help="grid resolution, m")
    d.set_defaults(func=_cmd_plan_demo)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
