"""Fingerprints of a fixed set of episodes, to show that a change which should not alter behaviour
does not: every family (one seed), the built-in scenarios, BARN worlds, each planner, a plug-in and
the Gymnasium environment. Each episode's trajectory (time, pose, wheels, local goal) and the
movers' tracks are hashed bit for bit.

    python scripts/episode_hashes.py --out /tmp/before.json            # before the change
    # after: exit 1 on a difference
    python scripts/episode_hashes.py --check /tmp/before.json

Episodes are cut at ``--time-limit`` s of simulated time (a prefix of the full run, so a shorter
limit still catches a change that shows before it). BARN worlds need ``../shared/barn`` (or
``--barn DIR``); without it they are left out and the script says so.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from ddm_mujoco.bench.families import FAMILIES, generate_case
from ddm_mujoco.scenario import builtin_names, builtin_path, load_scenario
from ddm_mujoco.simulation import run_episode

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = f"{ROOT / 'examples' / 'potential_field.py'}:PotentialField"
BARN_WORLDS = (7, 94)
PLANNER_CASES = (
    ("open-random", 1, "astar"),
    ("open-random", 1, "dwa"),
    ("open-random", 1, "mppi"),
    ("crowdnav-circle", 0, "orca"),
    ("crossing", 2, "straight"),
    ("open-static", 0, PLUGIN),
)


def _digest(*arrays) -> str:
    h = hashlib.sha1()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _episode(sc, limit: float, planner: str | None = None) -> dict:
    """The fingerprint of ``sc`` run with ``planner`` (default: its own) for ``limit`` s."""
    ep = run_episode(replace(sc, time_limit=min(sc.time_limit, limit)), planner=planner)
    return {
        "outcome": ep.metrics["outcome"],
        "hash": _digest(ep.trajectory[:, :8], ep.obstacle_tracks),
    }


def _gym(steps: int) -> dict:
    """The fingerprint of ``steps`` seeded random actions in the Gymnasium environment."""
    import gymnasium as gym

    import ddm_mujoco.gym_env  # noqa: F401  (registers the ids)

    env = gym.make("ddm_mujoco/PaperDynamic-v0")
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    seen = [obs]
    for _ in range(steps):
        action = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        obs, _, term, trunc, _ = env.step(action)
        seen.append(obs)
        if term or trunc:
            break
    env.close()
    return {"outcome": f"{len(seen) - 1} steps", "hash": _digest(*seen)}


def cases(barn: Path | None, limit: float):
    """(name, thunk) for every fingerprinted episode; a thunk returns the fingerprint."""
    for fam in FAMILIES:
        yield f"family {fam} #0", lambda fam=fam: _episode(generate_case(fam, 0, "ddm")[0], limit)
    for name in builtin_names():
        yield (
            f"scenario {name}",
            lambda name=name: _episode(load_scenario(builtin_path(name)), limit),
        )
    for fam, seed, planner in PLANNER_CASES:
        label = "plug-in" if planner == PLUGIN else planner
        yield (
            f"{label} {fam} #{seed}",
            lambda fam=fam, seed=seed, planner=planner: _episode(
                generate_case(fam, seed, planner)[0], limit, planner
            ),
        )
    yield (
        "ddm-paper scenario paper-dynamic",
        lambda: _episode(load_scenario(builtin_path("paper-dynamic")), limit, "ddm-paper"),
    )
    if barn is not None:
        from ddm_mujoco.bench.barn import barn_scenario, load_barn_world

        for i in BARN_WORLDS:
            yield (
                f"barn world {i}",
                lambda i=i: _episode(
                    barn_scenario(load_barn_world(barn / f"world_{i:03d}.json"), "ddm", "mapping"),
                    limit,
                ),
            )
    yield "gym PaperDynamic-v0", lambda: _gym(200)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="write the fingerprints here (JSON)")
    ap.add_argument("--check", type=Path, help="compare with fingerprints written before")
    ap.add_argument(
        "--time-limit", type=float, default=25.0, help="s of simulated time per episode"
    )
    ap.add_argument("--barn", type=Path, default=ROOT.parent / "shared" / "barn")
    ap.add_argument("--only", help="run only the episodes whose name contains this")
    args = ap.parse_args(argv)
    barn = args.barn if args.barn.is_dir() else None
    if barn is None:
        print(f"no BARN worlds at {args.barn}: left out", file=sys.stderr)
    want = json.loads(args.check.read_text()) if args.check else {}
    got, differ = {}, []
    for name, thunk in cases(barn, args.time_limit):
        if args.only and args.only not in name:
            continue
        got[name] = thunk()
        was = {k: want[name][k] for k in ("outcome", "hash")} if name in want else None
        mark = ""
        if was is not None and was != got[name]:
            differ.append(name)
            mark = f"  DIFFERS (was {was})"
        print(f"{name:45s} {got[name]['outcome']:10s} {got[name]['hash']}{mark}", flush=True)
    if args.out:
        args.out.write_text(json.dumps(got, indent=1) + "\n")
    if args.check:
        missing = sorted(set(want) - set(got)) if not args.only else []
        new = [name for name in got if name not in want]  # nothing to compare them with
        compared = len(got) - len(new)
        print(
            f"{compared - len(differ)} of {compared} identical"
            + (f"; differ: {differ}" if differ else "")
            + (f"; not run: {missing}" if missing else "")
            + (f"; new (no fingerprint in {args.check.name}): {new}" if new else "")
        )
        return 1 if differ or missing else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
