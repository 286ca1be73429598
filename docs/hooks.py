"""The documentation site's build hook (``hooks:`` in ``mkdocs.yml``): the generated pages.

The reference pages come from the code (scenario keys from ``ddm_mujoco/schema.py``, planner
parameters from the config dataclasses, the command line from its argument parser) and the results
page from the committed result files (``benchmarks/results``). They are added to every build as
generated files (nothing is written into ``docs/``), so they cannot drift from what they describe.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

RESULTS = "benchmarks/results"  # the committed result files, relative to the repository root


def scenario_keys_page() -> str:
    from ddm_mujoco.schema import reference_markdown

    return reference_markdown()


def planner_parameters_page() -> str:
    """Every built-in planner's parameters, one table per configuration."""
    from ddm_mujoco.nav.planners import DDM_PRODUCT, DEFAULT_PERIOD, PAPER_FIXED
    from ddm_mujoco.nav.planners.ddm import DDMConfig
    from ddm_mujoco.nav.planners.dwa import DWAConfig
    from ddm_mujoco.nav.planners.mppi import MPPIConfig
    from ddm_mujoco.nav.planners.orca import OrcaConfig
    from ddm_mujoco.nav.planners.straight import StraightConfig
    from ddm_mujoco.schema import config_keys, format_value

    lines = [
        "# Planner parameters",
        "",
        "Generated from the planners' configuration dataclasses (their fields and the comments "
        "beside them) at every documentation build. Each is a key of a scenario's `[planner]` "
        "table and of `--set planner.KEY=VALUE`; `speed` is `robot.speed`.",
        "",
        "Default planning periods: "
        + ", ".join(f"`{k}` {v:g} s" for k, v in DEFAULT_PERIOD.items())
        + ".",
        "",
    ]
    sections = [
        (
            "`ddm`, `ddm-paper`, `astar`: `DDMConfig`",
            DDMConfig,
            "The column *default* is the paper's (`ddm-paper`); *ddm* is what `ddm` and `astar` "
            "use "
            "unless a scenario sets the key. `ddm-paper` keeps "
            f"{', '.join(f'`{k}`' for k in PAPER_FIXED)} "
            "at the paper's values whatever a scenario sets.",
        ),
        ("`dwa`: `DWAConfig`", DWAConfig, ""),
        ("`mppi`: `MPPIConfig`", MPPIConfig, ""),
        ("`orca`: `OrcaConfig`", OrcaConfig, ""),
        ("`straight`: `StraightConfig`", StraightConfig, ""),
    ]
    for title, cls, note in sections:
        lines += [f"## {title}", ""] + ([note, ""] if note else [])
        ddm = cls is DDMConfig
        lines += [
            "| key | type | unit | default |" + (" ddm |" if ddm else "") + " meaning |",
            "| --- | --- | --- | --- |" + (" --- |" if ddm else "") + " --- |",
        ]
        for k in config_keys(cls, skip=("speed",)):
            row = f"| `{k.name}` | {k.type} | {k.unit or '-'} | {format_value(k.default)} |"
            if ddm:
                row += f" {format_value(DDM_PRODUCT[k.name]) if k.name in DDM_PRODUCT else ''} |"
            lines.append(row + f" {k.meaning.replace('|', chr(92) + '|') or '-'} |")
        lines.append("")
    return "\n".join(lines)


def _actions(p: argparse.ArgumentParser) -> list[str]:
    rows = ["| option | meaning | default |", "| --- | --- | --- |"]
    for a in p._actions:
        if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        name = ", ".join(a.option_strings) or a.dest
        if a.metavar or (a.option_strings and a.nargs != 0):
            name += f" {a.metavar or a.dest.upper()}"
        default = "" if a.default in (None, False, argparse.SUPPRESS) else f"`{a.default}`"
        rows.append(f"| `{name}` | {(a.help or '').replace('|', chr(92) + '|')} | {default} |")
    return rows


def cli_page() -> str:
    """Every command of ``ddm-mujoco`` with its options, from the argument parser."""
    from ddm_mujoco.cli import build_parser

    p = build_parser()
    lines = [
        "# Command line",
        "",
        "Generated from `ddm_mujoco/cli.py`'s argument parser at every "
        "documentation build. Bad input exits with status 2 and a message naming the file, the "
        "key and the problem; Ctrl-C exits 130 with everything written so far kept.",
        "",
        "```",
        p.format_usage().strip(),
        "```",
        "",
    ]
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    for name, sp in sub.choices.items():
        lines += [
            f"## `ddm-mujoco {name}`",
            "",
            helps.get(name, "") or "",
            "",
            "```",
            sp.format_usage().strip(),
            "```",
            "",
            *_actions(sp),
            "",
        ]
    return "\n".join(lines)


def result_sets(root: Path) -> list[Path]:
    """The sweep folders (a ``summary.md`` each) under ``root``/benchmarks/results, by path."""
    base = root / RESULTS
    return sorted(p.parent for p in base.rglob("summary.md")) if base.is_dir() else []


def result_files(root: Path) -> list[Path]:
    """The benchmark scripts' JSON files under ``root``/benchmarks/results (and its subfolders
    that hold no sweep)."""
    base = root / RESULTS
    if not base.is_dir():
        return []
    return sorted(p for p in base.rglob("*.json") if not (p.parent / "summary.md").is_file())


def _versions(manifest: Path) -> str:
    if not manifest.is_file():
        return "versions not recorded"
    v = json.loads(manifest.read_text()).get("versions", {})
    return ", ".join(
        f"{k} {v[k]}" for k in ("ddm-mujoco", "mujoco", "numpy", "scipy", "python") if k in v
    )


def results_page(root: Path, figure_uri=lambda p: p) -> str:
    """One page of every committed sweep: its command, the versions it ran with, its summary table
    and figure, each naming the file it comes from; then the benchmark scripts' JSON files.
    ``figure_uri(path)``: where the page finds a figure file (relative to the page)."""
    lines = [
        "# Results",
        "",
        f"Generated at every documentation build from the committed result files in "
        f"`{RESULTS}/`. Each section is one sweep: the command that made it (re-run it to "
        "reproduce the numbers), the versions it ran with (from its `manifest.json`), its "
        "`summary.md` and figure. Compare rows within a table; timings depend on the machine "
        "(these: 2 cores).",
        "",
    ]
    for d in result_sets(root):
        rel = d.relative_to(root).as_posix()
        body = (d / "summary.md").read_text().strip().splitlines()
        lines += [
            f"## {d.relative_to(root / RESULTS).as_posix()}",
            "",
            f"From `{rel}/summary.md` and `{rel}/results.csv`; {_versions(d / 'manifest.json')}.",
            "",
        ]
        for line in body:
            if line.startswith("![") and "summary.png" in line:
                continue
            lines.append(line)
        if (d / "summary.png").is_file():
            lines += ["", f"![{rel}/summary.png]({figure_uri(d / 'summary.png')})"]
        lines.append("")
    files = result_files(root)
    if files:
        lines += [
            "## Benchmark scripts' files",
            "",
            "Written by the scripts in `scripts/` (each names its command in its docstring "
            "and, where it records one, in the file):",
            "",
            "| file | command |",
            "| --- | --- |",
        ]
        for f in files:
            try:
                cmd = (
                    json.loads(f.read_text()).get("command", "")
                    if f.stat().st_size < 5_000_000
                    else ""
                )
            except (json.JSONDecodeError, AttributeError):
                cmd = ""
            lines.append(f"| `{f.relative_to(root).as_posix()}` | {f'`{cmd}`' if cmd else '-'} |")
        lines.append("")
    return "\n".join(lines)


PAGES = {
    "reference/scenario-keys.md": scenario_keys_page,
    "reference/planner-parameters.md": planner_parameters_page,
    "reference/cli.md": cli_page,
}


def on_files(files, config):
    """MkDocs hook: add the generated pages and every figure of ``benchmarks/results`` (as
    ``results/files/<its path there>``) to the build."""
    from mkdocs.structure.files import File

    root = Path(config["config_file_path"]).resolve().parent
    for uri, make in PAGES.items():
        files.append(File.generated(config, uri, content=make()))
    base = root / RESULTS
    for png in sorted(base.rglob("*.png")) if base.is_dir() else []:
        uri = f"results/files/{png.relative_to(base).as_posix()}"
        files.append(File.generated(config, uri, abs_src_path=str(png)))
    page = results_page(root, lambda p: f"files/{p.relative_to(base).as_posix()}")
    files.append(File.generated(config, "results/index.md", content=page))
    return files
