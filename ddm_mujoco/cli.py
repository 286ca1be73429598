"""The ``ddm-mujoco`` command line.

Every command either returns its exit status or raises :class:`UsageError` for input it cannot
take (a bad scenario file, key, planner, range or output folder); :func:`main` prints that one
line and exits 2 (``--debug`` shows the traceback of the error beneath instead).
"""

from __future__ import annotations

import argparse
import os
import sys


class UsageError(Exception):
    """Bad command-line input: printed as one error line, exit status 2. Raised ``from`` the
    error beneath (a ScenarioError, PluginError, ...), which ``--debug`` shows instead."""


# -- plan-demo, report, list ------------------------------------------------------------------
def _cmd_plan_demo(args: argparse.Namespace) -> int:
    from ddm_mujoco.demo import run_demo

    return 0 if run_demo(resolution=args.resolution) else 1


def _cmd_report(args: argparse.Namespace) -> int:
    from ddm_mujoco.output.report import write_report

    missing = []
    for d in args.dirs:
        try:
            print(write_report(d))
        except FileNotFoundError as e:
            missing.append(str(e))
    if missing:
        raise UsageError("; ".join(missing))
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from ddm_mujoco.scenario import builtin_names, builtin_path, load_scenario

    if args.planners:
        from ddm_mujoco.nav.planners import planner_names

        for name, where in planner_names():
            print(f"{name:18s} {where}")
        return 0
    for name in builtin_names():
        print(f"{name:18s} {load_scenario(builtin_path(name)).description}")
    return 0


# -- bench and barn: sweeps -------------------------------------------------------------------
def _names(text: str) -> list[str]:
    return [p.strip() for p in text.split(",") if p.strip()]


def _check_planners(names) -> None:
    """UsageError unless every planner name can be built (built-in, module:Class, file.py:Class
    or an installed plug-in)."""
    from ddm_mujoco.nav.planners import PluginError, check_planner

    for name in names:
        try:
            check_planner(name)
        except PluginError as e:
            raise UsageError(str(e)) from e


def _sweep_set(items, tracking: bool = False) -> dict:
    """``--set planner.KEY=VALUE`` items of a sweep as planner parameters; with ``tracking``,
    ``tracking.KEY=VALUE`` items too (kept as ``tracking.KEY``)."""
    from ddm_mujoco.scenario import ScenarioError, parse_overrides, sweep_settings

    try:
        pairs = parse_overrides(items)
    except ScenarioError as e:
        raise UsageError(str(e)) from e
    tables = ("planner.", "tracking.") if tracking else ("planner.",)
    bad = [k for k in pairs if not k.startswith(tables)]
    if bad:
        wanted = " or ".join(f"{t}KEY=VALUE" for t in tables)
        raise UsageError(f"--set takes {wanted} here, got {bad[0]!r}")
    params = {k.removeprefix("planner."): v for k, v in pairs.items()}
    try:
        sweep_settings(params)
    except ScenarioError as e:
        raise UsageError(str(e)) from e
    return params


def _durable(args, out, sweep, fn, error_row, write_outputs) -> int:
    """Run ``sweep`` into ``out`` through :mod:`ddm_mujoco.bench.sweep` (journal, resume,
    timeouts)."""
    from ddm_mujoco.bench.sweep import SweepError, run_sweep_to

    try:
        rows, complete = run_sweep_to(
            out,
            sweep,
            _logged(fn, args),
            error_row,
            write_outputs,
            resume=args.resume,
            force=args.force,
            retry_errors=args.retry_errors,
            command=_command_line(args),
            executor=args.executor,
            jobs=args.jobs,
            timeout=args.episode_timeout or None,
            ray_address=args.ray_address,
            progress=not args.quiet,
        )
    except SweepError as e:
        raise UsageError(str(e)) from e
    except KeyboardInterrupt:
        print(
            f"ddm-mujoco: interrupted; the finished episodes are in {out} (finish with --resume)",
            file=sys.stderr,
        )
        return 130
    if not complete:
        print(f"ddm-mujoco: {len(sweep.cases) - len(rows)} case(s) without a row", file=sys.stderr)
        return 1
    return 0


def _logged(fn, args: argparse.Namespace):
    """The case function, writing each episode's MCAP log into ``--log-dir`` when it is given."""
    if not args.log_dir:
        return fn
    import functools
    from pathlib import Path

    return functools.partial(fn, log_dir=str(Path(args.log_dir).resolve()))


def _command_line(args: argparse.Namespace) -> str:
    """The command as typed (for summaries and the manifest)."""
    import shlex

    return "ddm-mujoco " + " ".join(map(shlex.quote, args.argv))


def _bench_inputs(args: argparse.Namespace) -> tuple[list, list, list, dict]:
    """``bench``'s families and scenario files, planners, seeds and ``--set`` parameters, each
    checked (a bad scenario file is refused before any episode runs)."""
    from pathlib import Path

    from ddm_mujoco.bench.cases import SCENARIO_FILE, parse_seeds
    from ddm_mujoco.bench.families import FAMILIES
    from ddm_mujoco.scenario import ScenarioError, load_scenario

    family_arg = (
        args.family if args.family is not None else ("" if args.scenario_file else "open-random")
    )
    families = _names(family_arg)
    bad = [f for f in families if f not in FAMILIES]
    if bad:
        raise UsageError(f"unknown family {bad}; families: {', '.join(FAMILIES)}")
    planners = _names(args.planners)
    _check_planners(planners)
    try:
        seeds = parse_seeds(args.seeds)
    except ValueError as e:
        raise UsageError(str(e)) from e
    params = _sweep_set(args.set, tracking=True)
    for f in args.scenario_file or []:
        try:
            load_scenario(f)
        except ScenarioError as e:
            raise UsageError(str(e)) from e
    files = [SCENARIO_FILE + str(Path(f).resolve()) for f in args.scenario_file or []]
    return families + files, planners, seeds, params


def _bench_sweep(args: argparse.Namespace):
    """``bench``'s sweep: every (family or scenario file, planner, seed) case."""
    from ddm_mujoco.bench.cases import SCENARIO_FILE
    from ddm_mujoco.bench.sweep import Sweep

    sources, planners, seeds, params = _bench_inputs(args)
    cases = [
        (f, p, s, params) if params else (f, p, s) for f in sources for p in planners for s in seeds
    ]
    spec = {
        "planners": planners,
        "families": [f for f in sources if not f.startswith(SCENARIO_FILE)],
        "scenario_files": [f for f in sources if f.startswith(SCENARIO_FILE)],
        "seeds": seeds,
        "set": params,
    }
    return Sweep("bench", spec, cases)


def _cmd_bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ddm_mujoco.bench.cases import error_row, run_case, summarize, write_results, write_summary

    sweep = _bench_sweep(args)
    out, cmd = Path(args.out), _command_line(args)

    def write_outputs(rows):
        write_results(rows, out / "results.csv")
        write_summary(summarize(rows), out / "summary.md", cmd)
        _sweep_figure(
            rows,
            out,
            group="family",
            time_key="time_to_goal",
            caption="outcomes per family and planner, times to goal",
        )

    rc = _durable(args, out, sweep, run_case, error_row, write_outputs)
    if rc in (0, 1):
        print((out / "summary.md").read_text())
    return rc


def _barn_inputs(args: argparse.Namespace) -> tuple[list, list, dict]:
    """``barn``'s planners, world files and ``--set`` parameters, each checked."""
    from ddm_mujoco.bench.barn import ROUTE_MODES, BarnError, world_files

    if args.route not in ROUTE_MODES:
        raise UsageError(f"--route must be one of {', '.join(ROUTE_MODES)}, got {args.route!r}")
    if args.runs < 1:
        raise UsageError(f"--runs must be >= 1, got {args.runs}")
    planners = _names(args.planner)
    _check_planners(planners)
    try:
        files = world_files(args.data, args.worlds)
    except BarnError as e:
        raise UsageError(str(e)) from e
    return planners, files, _sweep_set(args.set)


def _barn_sweep(args: argparse.Namespace):
    """``barn``'s sweep: every (world, planner, run) case."""
    from pathlib import Path

    from ddm_mujoco.bench.sweep import Sweep

    planners, files, params = _barn_inputs(args)
    vdir = str(Path(args.out) / "videos") if args.video else None
    cases = [
        (str(f), p, k, args.route, args.robot, vdir, params)
        for p in planners
        for f in files
        for k in range(args.runs)
    ]
    spec = {
        "planners": planners,
        "worlds": [Path(f).name for f in files],
        "runs": args.runs,
        "route": args.route,
        "robot": args.robot,
        "video": bool(args.video),
        "set": params,
    }
    return Sweep("barn", spec, cases)


def _cmd_barn(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ddm_mujoco.bench.cases import barn_error_row, run_barn_case, write_barn

    sweep = _barn_sweep(args)
    out, cmd = Path(args.out), _command_line(args)
    text = []

    def write_outputs(rows):
        summary = write_barn(rows, out, cmd)  # the figure's link goes at the end of summary.md
        figure = _sweep_figure(
            rows, out, group="", time_key="time", caption="outcomes per planner, times to goal"
        )
        text[:] = [summary + figure]

    rc = _durable(args, out, sweep, run_barn_case, barn_error_row, write_outputs)
    if rc in (0, 1) and text:
        print(text[0])
    return rc


def _sweep_figure(rows: list[dict], out, *, group: str, time_key: str, caption: str) -> str:
    """Draw OUT/summary.png after the tables are written and link it at the end of
    OUT/summary.md; returns the lines added ("" with a warning when it could not be drawn: a
    picture never costs the sweep its tables)."""
    from ddm_mujoco.output.figures import FIGURE, plot_sweep

    if not rows:
        return ""
    try:
        plot_sweep(rows, out / FIGURE, group=group, time_key=time_key)
    except Exception as e:  # the results are written already; say so and go on
        print(f"ddm-mujoco: warning: no {FIGURE}: {type(e).__name__}: {e}", file=sys.stderr)
        return ""
    link = f"\n![{caption}]({FIGURE})\n"
    with open(out / "summary.md", "a") as f:
        f.write(link)
    return link


# -- run and view: one episode ----------------------------------------------------------------
def _run_scenario(args: argparse.Namespace):
    """The scenario that ``run`` / ``view`` were given, and its output folder (a UsageError on a
    bad file, key, planner or an occupied ``--out``)."""
    from pathlib import Path

    from ddm_mujoco.nav.planners import PluginError, check_planner
    from ddm_mujoco.scenario import ScenarioError, builtin_path, load_scenario, parse_overrides

    try:
        path = Path(args.scenario_file) if args.scenario_file else builtin_path(args.scenario)
        scenario = load_scenario(path, parse_overrides(args.set))
        check_planner(args.planner or scenario.planner)
    except (ScenarioError, PluginError) as e:
        raise UsageError(str(e)) from e
    out = Path(args.out or f"videos/{scenario.name}")
    if args.out and (out / "metrics.json").exists() and not args.force:
        raise UsageError(
            f"{out} already holds a run (metrics.json); "
            "use --force to overwrite it or choose another --out"
        )
    return scenario, out


def _log_watchers(args: argparse.Namespace) -> list:
    if not args.log:
        return []
    from ddm_mujoco.output.mcaplog import McapLog

    return [McapLog(args.log)]


def _video(args: argparse.Namespace, out):
    """The video settings of ``run`` and the mp4's path (None, None with ``--no-video``)."""
    from pathlib import Path

    if args.no_video:
        return None, None
    from ddm_mujoco.output.render import VideoConfig

    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
        video = VideoConfig(
            fps=args.fps,
            width=w,
            height=h,
            camera=args.camera,
            shadows=args.shadows,
            lidar_hits=args.lidar_hits,
            crf=args.crf,
            follow_distance=args.follow_distance,
        )
    except ValueError as e:
        raise UsageError(f"video: {e}") from e
    return video, Path(args.video) if args.video else out / "episode.mp4"


def _cmd_run(args: argparse.Namespace) -> int:
    scenario, out = _run_scenario(args)
    video, video_path = _video(args, out)
    return _episode(
        args, scenario, out, video=video, video_path=video_path, watchers=_log_watchers(args)
    )


def _cmd_view(args: argparse.Namespace) -> int:
    from ddm_mujoco.output.viewer import LiveViewer, ViewerError, check_display

    scenario, out = _run_scenario(args)
    try:
        check_display()
        viewer = LiveViewer(speed=args.speed, fps=args.fps, screenshot=args.screenshot, ui=args.ui)
    except (ViewerError, ValueError) as e:
        raise UsageError(str(e)) from e
    return _episode(args, scenario, out, watchers=[viewer, *_log_watchers(args)])


def _progress_bar(args: argparse.Namespace, scenario):
    """``progress(t)`` for the episode and the bar's ``close`` (nothing with ``--quiet``)."""
    if args.quiet:
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(
        total=scenario.time_limit,
        unit="sim s",
        desc=scenario.name,
        file=sys.stderr,
        bar_format="{desc}: {n:.0f}/{total:.0f} sim s [{elapsed}, {rate_fmt}]",
    )

    def progress(t):
        bar.n = t
        if int(t * 20) % 20 == 0:
            bar.refresh()

    return progress, bar.close


def _simulate(args: argparse.Namespace, scenario, *, video, video_path, watchers):
    """The episode (a UsageError for what is refused before the first physics step: the route,
    the speed, the grid; a viewer or log that cannot start; a video that cannot render)."""
    from ddm_mujoco.nav.route import RouteError
    from ddm_mujoco.output.watcher import WatcherError
    from ddm_mujoco.simulation import run_episode

    progress, close_bar = _progress_bar(args, scenario)
    try:
        return run_episode(
            scenario,
            seed=args.seed,
            planner=args.planner,
            progress=progress,
            video=video,
            video_path=video_path,
            watchers=watchers,
        )
    except (RouteError, ValueError) as e:
        raise UsageError(f"{scenario.source}: {e}") from e
    except WatcherError as e:
        raise UsageError(str(e)) from e
    except Exception as e:
        if video is not None and type(e).__name__ == "RenderError":
            raise UsageError(str(e)) from e
        raise
    finally:
        close_bar()


def _episode(
    args: argparse.Namespace, scenario, out, *, video=None, video_path=None, watchers=()
) -> int:
    """Run the episode, write ``metrics.json``, ``trajectory.csv`` and ``trajectory.png`` (and
    ``report.html`` with ``--report``) into ``out`` and print its line."""
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        ep = _simulate(args, scenario, video=video, video_path=video_path, watchers=watchers)
    except UsageError:  # refused before the first step: leave no empty folder behind
        if created and not any(out.iterdir()):
            out.rmdir()
        raise
    if not _write_run(args, scenario, ep, out):
        return 130
    return _episode_status(ep.metrics, out)


def _write_run(args: argparse.Namespace, scenario, ep, out) -> bool:
    """Write the run's files; False when a Ctrl-C came while they were written (the metrics and
    the trajectory are then written whole again)."""
    from ddm_mujoco.output.outputs import plot_trajectory, write_json_atomic, write_trajectory

    def write_record():  # the two files a run is read back from
        write_json_atomic(out / "metrics.json", ep.metrics)
        write_trajectory(out / "trajectory.csv", ep.trajectory)

    try:
        write_record()
        plot_trajectory(out / "trajectory.png", scenario, ep)
        if getattr(args, "report", False):
            from ddm_mujoco.output.report import write_report

            write_report(out)
    except KeyboardInterrupt:
        write_record()
        print(
            f"ddm-mujoco: interrupted while writing the outputs; metrics and trajectory in {out}",
            file=sys.stderr,
        )
        return False
    return True


def _episode_status(m: dict, out) -> int:
    """Print how the episode ended; its exit status (1 crashed, 130 interrupted, else 0)."""
    if m.get("error"):
        print(
            f"ddm-mujoco: error: the run crashed at t = {m['sim_time']:.1f} s: {m['error']}; "
            f"partial results in {out}",
            file=sys.stderr,
        )
        return 1
    if m.get("stopped"):
        print(
            f"ddm-mujoco: {m['stopped']} at t = {m['sim_time']:.1f} s; the run so far is in {out}",
            file=sys.stderr,
        )
        return 0
    if not m["complete"]:
        print(
            f"ddm-mujoco: interrupted at t = {m['sim_time']:.1f} s; partial results in {out}",
            file=sys.stderr,
        )
        return 130

    def num(v, fmt):
        return "-" if v is None else fmt.format(v)

    print(
        f"{m['scenario']} / {m['planner']} / seed {m['seed']}: {m['outcome']}, "
        f"{m['collisions']} collisions, time to goal {num(m['time_to_goal'], '{:.1f}')} s, "
        f"path {m['path_length']:.1f} m (route {m['route_length']:.1f} m), "
        f"min clearance {num(m['min_clearance'], '{:.2f}')} m, "
        f"RTF {m['real_time_factor']:.0f} -> {out}"
    )
    return 0


# -- the parser -------------------------------------------------------------------------------
def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ddm-mujoco")
    except PackageNotFoundError:
        return "(not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every ``ddm-mujoco`` subcommand."""
    p = argparse.ArgumentParser(
        prog="ddm-mujoco",
        description="Dynamic Diffusion Maps local planning for a mobile robot in MuJoCo",
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("plan-demo", help="plan on a disc grid with obstacles (planner core only)")
    d.add_argument("--resolution", type=float, default=1.0, help="grid resolution, m")
    d.set_defaults(func=_cmd_plan_demo)
    _add_bench(sub)
    _add_barn(sub)
    rp = sub.add_parser("report", help="write report.html in run folders")
    rp.add_argument("dirs", nargs="+")
    rp.set_defaults(func=_cmd_report)
    ls = sub.add_parser("list", help="list the built-in scenarios (--planners: the planners)")
    ls.add_argument(
        "--planners",
        action="store_true",
        help="the built-in planners and the installed plug-ins (entry points)",
    )
    ls.set_defaults(func=_cmd_list)
    _add_run(sub)
    _add_view(sub)
    return p


def _add_bench(sub) -> None:
    b = sub.add_parser("bench", help="sweep planners x scenario families x seeds")
    b.add_argument(
        "--planners",
        default="ddm,ddm-paper,astar,dwa",
        help="comma-separated: built-in, installed plug-ins, module:Class, file.py:Class",
    )
    b.add_argument(
        "--family",
        default=None,
        help="family name(s), comma-separated (default open-random unless --scenario-file)",
    )
    b.add_argument(
        "--scenario-file",
        action="append",
        metavar="TOML",
        help="a scenario file to sweep over the seeds too (repeatable)",
    )
    b.add_argument("--seeds", default="0-9", help="e.g. 0-49 or 1,4,7")
    b.add_argument(
        "--set",
        action="append",
        metavar="planner.KEY=VALUE",
        help="planner parameter, or tracking.KEY=VALUE (tracking.oracle=true: the movers' true "
        "states, an oracle), for every episode (repeatable)",
    )
    b.add_argument("--out", default="bench_out")
    _sweep_args(b)
    b.set_defaults(func=_cmd_bench)


def _add_barn(sub) -> None:
    bn = sub.add_parser("barn", help="run BARN worlds (data read from --data, never copied)")
    bn.add_argument("--data", required=True, help="folder of world_NNN.json files")
    bn.add_argument("--worlds", default="0-299", help="e.g. 0-299 or 3,7,11")
    bn.add_argument("--planner", default="ddm", help="planner name(s), comma-separated")
    bn.add_argument(
        "--set",
        action="append",
        metavar="planner.KEY=VALUE",
        help="override a planner parameter, e.g. planner.footprint=0.25 (repeatable)",
    )
    bn.add_argument(
        "--route",
        default="mapping",
        help="mapping (A* on a map built from the robot's scans, replanned every cycle; "
        "the default), straight (start-goal line) or reference (the dataset's path)",
    )
    bn.add_argument("--runs", type=int, default=1)
    bn.add_argument("--robot", default="jackal", help="robot preset: jackal (default) or diffbot")
    bn.add_argument(
        "--video", action="store_true", help="render OUT/videos/world_NNN_PLANNER_runK.mp4"
    )
    bn.add_argument("--out", default="barn_out")
    _sweep_args(bn)
    bn.set_defaults(func=_cmd_barn)


def _add_run(sub) -> None:
    r = sub.add_parser("run", help="run a scenario (default: paper-dynamic)")
    _scenario_args(r)
    r.add_argument("--video", default=None, help="mp4 path (default OUT/episode.mp4)")
    r.add_argument("--no-video", action="store_true", help="no rendering at all (no GL context)")
    r.add_argument("--camera", default="follow", help="follow (top-down on the robot), map, chase")
    r.add_argument("--fps", type=float, default=20.0, help="video frames per second of sim time")
    r.add_argument("--size", default="640x480", help="video WIDTHxHEIGHT, even, up to 1920x1080")
    r.add_argument("--shadows", action="store_true", help="shadows and reflections (slower)")
    r.add_argument("--lidar-hits", action="store_true", help="draw the lidar hits")
    r.add_argument("--crf", type=int, default=28, help="H.264 quality, 18 (best) .. 35 (smallest)")
    r.add_argument(
        "--follow-distance",
        type=float,
        default=30.0,
        metavar="M",
        help="height of the follow camera's view, m",
    )
    r.add_argument("--report", action="store_true", help="also write OUT/report.html")
    _episode_args(r)
    r.set_defaults(func=_cmd_run)


def _add_view(sub) -> None:
    v = sub.add_parser("view", help="run a scenario live in MuJoCo's viewer (needs a display)")
    _scenario_args(v)
    v.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="sim seconds per wall second (default 1: real time; 0: as fast as it runs)",
    )
    v.add_argument("--fps", type=float, default=30.0, help="viewer updates per sim second")
    v.add_argument(
        "--screenshot",
        default=None,
        metavar="PNG",
        help="save the screen when the episode ends (X11, e.g. under xvfb-run)",
    )
    v.add_argument("--ui", action="store_true", help="show the viewer's side panels")
    _episode_args(v)
    v.set_defaults(func=_cmd_view)


def _scenario_args(p: argparse.ArgumentParser) -> None:
    """The scenario arguments ``run`` and ``view`` share."""
    p.add_argument("scenario", nargs="?", default="paper-dynamic")
    p.add_argument("--scenario-file", help="a scenario TOML file instead of a built-in name")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument(
        "--planner",
        default=None,
        help="ddm, ddm-paper, astar, dwa, mppi, orca, straight, an installed plug-in "
        "(list --planners), module:Class or path/to/file.py:Class",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. planner.period=0.5 (repeatable)",
    )
    p.add_argument("--out", default=None, help="output folder (default videos/SCENARIO)")


def _episode_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--log",
        default=None,
        metavar="MCAP",
        help="write the episode to an MCAP file for Foxglove (scans, poses, plans, tracks)",
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing --out run")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--debug", action="store_true", help="tracebacks instead of short errors")


def _sweep_args(p: argparse.ArgumentParser) -> None:
    """The arguments ``bench`` and ``barn`` share: workers, resuming, logs, timeouts."""
    from ddm_mujoco.bench.sweep import DEFAULT_TIMEOUT

    p.add_argument("--jobs", type=int, default=0, help="worker processes (default: all cores)")
    p.add_argument("--executor", default="local", choices=["local", "ray"])
    p.add_argument("--ray-address", default=None, help="an existing Ray cluster (ray executor)")
    p.add_argument("--quiet", action="store_true")
    p.add_argument(
        "--resume",
        action="store_true",
        help="finish the sweep in --out: run only the cases without a row",
    )
    p.add_argument(
        "--retry-errors", action="store_true", help="with --resume: rerun error rows too"
    )
    p.add_argument("--force", action="store_true", help="overwrite the sweep in an existing --out")
    p.add_argument(
        "--log-dir",
        default=None,
        metavar="DIR",
        help="write every episode to an MCAP file in DIR (for Foxglove; off by default)",
    )
    p.add_argument(
        "--episode-timeout",
        type=float,
        default=DEFAULT_TIMEOUT,
        metavar="S",
        help=f"wall seconds before an episode becomes an error row (0: none; "
        f"default {DEFAULT_TIMEOUT:g})",
    )


def _choose_gl(args: argparse.Namespace) -> None:
    """MUJOCO_GL must be set before mujoco is imported: EGL (unless the user chose another
    backend) for runs that render, and rendering switched off entirely for everything else, so
    that --no-video never touches OpenGL whatever MUJOCO_GL says."""
    renders = (getattr(args, "command", None) == "run" and not args.no_video) or (
        getattr(args, "command", None) == "barn" and args.video
    )
    if getattr(args, "command", None) == "view":
        os.environ["MUJOCO_GL"] = "glfw"  # the viewer's window
    elif renders:
        os.environ.setdefault("MUJOCO_GL", "egl")
    else:
        os.environ["MUJOCO_GL"] = "disable"


def _stdout_gone() -> bool:
    """Whether standard output's reader has gone (a broken pipe there, not in a pipe of our
    own such as a video encoder's): the pipe's write end then polls as an error."""
    import select

    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # replaced by an object without a descriptor
        return False
    if not hasattr(select, "poll"):
        return False
    poll = select.poll()
    poll.register(fd, select.POLLOUT)
    return any(events & select.POLLERR for _, events in poll.poll(0))


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default: ``sys.argv[1:]``); the exit status (2: bad input)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    _choose_gl(args)
    try:
        status = args.func(args)
        sys.stdout.flush()  # a reader that went away is met here, not at the interpreter's exit
        return status
    except BrokenPipeError:
        if not _stdout_gone():
            raise
        # ``ddm-mujoco list | head``: stop quietly, as a Unix tool does (128 + SIGPIPE); what is
        # left in the buffer goes to the null device, so that the exit's own flush succeeds
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, sys.stdout.fileno())
        os.close(null)
        return 141
    except UsageError as e:
        if getattr(args, "debug", False) and e.__cause__ is not None:
            raise e.__cause__ from None
        print(f"ddm-mujoco: error: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        if "MUJOCO_GL" not in str(e) or getattr(args, "debug", False):
            raise
        from ddm_mujoco.world.constants import GL_HELP

        print(
            "ddm-mujoco: error: " + GL_HELP.format(gl=os.environ.get("MUJOCO_GL"), err=e),
            file=sys.stderr,
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
