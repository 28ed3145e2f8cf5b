"""Packaging, the layering rule of DESIGN.md, and the command line."""

from __future__ import annotations

import ast
import importlib.resources
import re
from pathlib import Path

import pytest

from cbmc.cli import main

ROOT = Path(__file__).resolve().parents[1]
# the runner layer may bring cbmc, robots and learners together
RUNNER_LAYER = {
    "cli.py",
    "demo.py",
    "demos.py",
    "__main__.py",
    "episode.py",
    "teleop.py",
    "video.py",
    "monitors.py",
    "pour.py",
}
RUNNER_PACKAGES = {"evaluation"}  # cbmc/evaluation/: campaigns bring all three together


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_motion_frames_folder_is_installed_as_package_data():
    folder = importlib.resources.files("motionframes")
    assert (folder / "README.md").is_file()


@pytest.mark.parametrize("leaf", ["robots", "learners", "motionframes"])
def test_leaf_packages_never_import_cbmc(leaf):
    for path in (ROOT / leaf).rglob("*.py"):
        assert "cbmc" not in imported_packages(path), path


def test_controller_core_imports_neither_robots_nor_learners():
    for path in (ROOT / "cbmc").rglob("*.py"):
        if path.name in RUNNER_LAYER or RUNNER_PACKAGES & set(path.parts):
            continue
        assert not imported_packages(path) & {"robots", "learners"}, path


def test_demo_runs_every_pouring_phase(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    for phase in ("move-above-pancakemaker", "tilt-bottle-down", "tilt-bottle-back"):
        assert re.search(rf"phase {phase} +[0-9.]+ s - +[0-9.]+ s: converged", out), out
    assert "all phases done" in out and "0 cycles without a solution" in out


def test_demo_that_runs_out_of_time_fails(capsys):
    assert main(["demo", "--duration", "1"]) == 1
    assert "stopped after 1 s" in capsys.readouterr().out


def test_unknown_solver_is_a_clear_cli_error(capsys):
    assert main(["demo", "--solver", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cbmc: error: unknown or uninstalled QP solver 'nope'")


def test_solvers_lists_native_backends(capsys):
    assert main(["solvers"]) == 0
    assert capsys.readouterr().out.split()[:3] == ["osqp", "daqp", "proxqp"]
