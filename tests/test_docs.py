"""The documentation: the generated reference pages list everything the code has, the site builds
in strict mode, and the project speaks of itself as it is now."""

import importlib.util
import re
import shutil
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_scenario_key_the_loader_takes_is_on_the_reference_page():
    from ddm_mujoco import schema
    from ddm_mujoco.nav.planners.ddm import DDMConfig
    from ddm_mujoco.nav.planners.dwa import DWAConfig
    from ddm_mujoco.nav.planners.mppi import MPPIConfig
    from ddm_mujoco.nav.planners.orca import OrcaConfig
    from ddm_mujoco.nav.tracking import TrackerConfig
    from ddm_mujoco.scenario import ScenarioError, parse_scenario
    from ddm_mujoco.world.crowd import CrowdConfig
    from ddm_mujoco.world.faults import FaultConfig
    from ddm_mujoco.world.obstacles import ObstacleSpec

    page = _hooks().scenario_keys_page()
    listed = set(re.findall(r"^\| `([a-z_.]+)` \|", page, re.M))
    expected = {f"{t.name}.{k}" if t.name else k for t in schema.TABLES for k in t.names}
    for prefix, cls in (
        ("planner", DDMConfig),
        ("planner", DWAConfig),
        ("planner", MPPIConfig),
        ("planner", OrcaConfig),
        ("tracking", TrackerConfig),
        ("faults", FaultConfig),
        ("crowd", CrowdConfig),
        ("obstacles", ObstacleSpec),
    ):
        expected |= {f"{prefix}.{f.name}" for f in fields(cls) if f.name != "speed"}
    assert expected - listed == set()
    assert listed - expected == set()
    # and the loader knows each key listed: a value of the wrong type is refused for being
    # that, never as an unknown key
    base = {"name": "s", "start": [0.0, 0.0, 0.0], "destination": [5.0, 0.0]}
    tables = {t.name for t in schema.TABLES}
    for key in sorted(listed - tables):
        table, _, k = key.rpartition(".")
        if table == "obstacles":
            data = {**base, "obstacles": [{"position": [2.0, 2.0], k: {"x": 1}}]}
        else:
            data = {**base, table: {k: {"x": 1}}} if table else {**base, k: {"x": 1}}
        with pytest.raises(ScenarioError) as e:
            parse_scenario(data, "s.toml")
        assert "unknown key" not in str(e.value), (key, str(e.value))


def test_the_planner_and_cli_pages_list_every_field_command_and_option():
    from ddm_mujoco.cli import build_parser
    from ddm_mujoco.nav.planners.ddm import DDMConfig
    from ddm_mujoco.nav.planners.dwa import DWAConfig
    from ddm_mujoco.nav.planners.mppi import MPPIConfig
    from ddm_mujoco.nav.planners.orca import OrcaConfig

    hooks = _hooks()
    page = hooks.planner_parameters_page()
    for cls in (DDMConfig, DWAConfig, MPPIConfig, OrcaConfig):
        for f in fields(cls):
            assert f.name == "speed" or f"| `{f.name}` |" in page, (cls.__name__, f.name)
    cli = hooks.cli_page()
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, sp in sub.choices.items():
        assert f"## `ddm-mujoco {name}`" in cli
        for a in sp._actions:
            for opt in a.option_strings:
                assert opt in ("-h", "--help") or f"`{opt}" in cli, (name, opt)


def test_the_results_page_names_every_sweep_and_its_command():
    hooks = _hooks()
    page = hooks.results_page(ROOT)
    sets = hooks.result_sets(ROOT)
    assert sets, "no committed sweep under benchmarks/results"
    for d in sets:
        rel = d.relative_to(ROOT).as_posix()
        assert f"`{rel}/summary.md`" in page
        command = (d / "summary.md").read_text().splitlines()[0]
        assert command in page


@pytest.mark.skipif(
    shutil.which("mkdocs") is None and importlib.util.find_spec("mkdocs") is None,
    reason="mkdocs is not installed (the dev and docs extras install it)",
)
def test_the_documentation_site_builds_in_strict_mode(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    site = tmp_path / "site"
    for page in (
        "index.html",
        "reference/scenario-keys/index.html",
        "results/index.html",
        "reference/api/index.html",
        "method/index.html",
    ):
        assert (site / page).is_file(), page
    assert "planner.adapt" in (site / "reference/scenario-keys/index.html").read_text()
    assert (site / "results/files/grid_scale.png").is_file()


def test_the_project_speaks_of_itself_as_it_is_now():
    """No tracked Markdown or Python file outside CHANGELOG.md speaks of sessions or issues."""
    files = subprocess.run(
        ["git", "ls-files", "*.md", "*.py"], cwd=ROOT, capture_output=True, text=True
    ).stdout.split()
    if not files:
        pytest.skip("not a git checkout")
    pattern = re.compile(r"session [0-9]|issue [0-9]+", re.I)
    bad = [
        f
        for f in files
        if f != "CHANGELOG.md"
        and (ROOT / f).is_file()
        and pattern.search((ROOT / f).read_text(errors="replace"))
    ]
    assert bad == []


def test_the_scenario_examples_in_the_documentation_load(tmp_path):
    from ddm_mujoco.scenario import load_scenario

    blocks = [
        b
        for page in sorted((ROOT / "docs").glob("*.md"))
        for b in re.findall(r"```toml\n(.*?)```", page.read_text(), re.S)
    ]
    assert blocks
    for k, block in enumerate(blocks):
        f = tmp_path / f"example{k}.toml"
        f.write_text(block)
        assert load_scenario(f).name
