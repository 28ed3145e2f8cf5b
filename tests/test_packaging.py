"""Packaging, the layering rule (README, Layout), and the command line."""

from __future__ import annotations

import ast
import csv
import importlib.resources
import os
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from cbmc.cli import main

ROOT = Path(__file__).resolve().parents[1]
# the repository's top-level folders and the import names they install under
INSTALLED_AS = {
    "cbmc": "cbmc",
    "robots": "cbmc.robots",
    "learners": "cbmc.learners",
    "motionframes": "cbmc.motionframes",
    "data": "cbmc.data",
}
LEAVES = {"cbmc.robots", "cbmc.learners", "cbmc.motionframes", "cbmc.data"}
# modules of cbmc/ that import nothing of cbmc, which the leaves may share
SHARED = {"cbmc.compiled"}


def imported_modules(path: Path) -> set[str]:
    """Every absolute module name ``path`` imports (``a.b`` of ``from a.b import c``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{alias.name}" for alias in node.names}
    return names


def within(name: str, packages: set[str]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in packages)


def python_files() -> list[Path]:
    return [p for folder in INSTALLED_AS for p in (ROOT / folder).rglob("*.py")]


def test_pyproject_installs_every_folder_under_the_one_import_name():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    setup = config["tool"]["setuptools"]
    assert config["project"]["name"] == "cbmc-pouring"
    assert setup["package-dir"] == {name: folder for folder, name in INSTALLED_AS.items()}
    assert all(name == "cbmc" or name.startswith("cbmc.") for name in setup["packages"])
    # every folder with Python files is listed, so none is left out of a wheel
    for folder, name in INSTALLED_AS.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder).parts
            assert ".".join((name, *rel)) in setup["packages"], init


def test_no_module_imports_a_bare_top_level_folder_name():
    bare = {"robots", "learners", "motionframes", "data"}
    for path in python_files() + list((ROOT / "tests").rglob("*.py")):
        for name in imported_modules(path):
            assert name.split(".")[0] not in bare, f"{path}: imports {name}"


def test_shipped_files_are_package_data():
    assert (importlib.resources.files("cbmc.motionframes") / "README.md").is_file()
    assert (importlib.resources.files("cbmc.motionframes") / "schema.json").is_file()
    assert (importlib.resources.files("cbmc.data") / "demos.csv").is_file()
    assert (importlib.resources.files("cbmc.data") / "sequences.h5").is_file()


@pytest.mark.parametrize("leaf", ["robots", "learners", "motionframes", "data"])
def test_leaf_packages_never_import_cbmc_core_or_runner(leaf):
    for path in (ROOT / leaf).rglob("*.py"):
        for name in imported_modules(path):
            if within(name, {"cbmc"}):
                assert within(name, LEAVES | SHARED), f"{path}: imports {name}"


@pytest.mark.parametrize("module", sorted(SHARED))
def test_shared_modules_import_nothing_of_cbmc(module):
    path = ROOT / (module.replace(".", "/") + ".py")
    assert path.is_file()
    assert not {name for name in imported_modules(path) if within(name, {"cbmc"})}


EDGE = {"cbmc.cli", "cbmc.arguments", "cbmc.__main__"}  # the command line
RUNNER = {"cbmc.runner"}


def module_name(path: Path) -> str:
    """The import name of a file under cbmc/ (``cbmc/runner/pour.py`` -> cbmc.runner.pour)."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def test_controller_core_imports_neither_runner_nor_robots_nor_learners():
    for path in (ROOT / "cbmc").rglob("*.py"):
        name = module_name(path)
        if within(name, RUNNER | EDGE):
            continue
        for imported in imported_modules(path):
            assert not within(imported, RUNNER | EDGE | {"cbmc.robots", "cbmc.learners"}), (
                f"core module {name} imports {imported}"
            )


def test_runner_never_imports_the_command_line():
    for path in (ROOT / "cbmc" / "runner").rglob("*.py"):
        for imported in imported_modules(path):
            assert not within(imported, EDGE), f"{module_name(path)} imports {imported}"


def test_kinematic_run_goes_through_every_pouring_phase(capsys):
    assert main(["kinematic"]) == 0
    out = capsys.readouterr().out
    for phase in ("move-above-pancakemaker", "tilt-bottle-down", "tilt-bottle-back"):
        assert re.search(rf"phase {phase} +[0-9.]+ s - +[0-9.]+ s: converged", out), out
    assert "all phases done" in out and "0 cycles without a solution" in out


def test_kinematic_run_that_runs_out_of_time_fails(capsys):
    assert main(["kinematic", "--duration", "1"]) == 1
    assert "stopped after 1 s" in capsys.readouterr().out


def test_unknown_solver_is_a_clear_cli_error(capsys):
    assert main(["kinematic", "--solver", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cbmc: error: unknown or uninstalled QP solver 'nope'")


def test_solvers_lists_native_backends(capsys):
    assert main(["solvers"]) == 0
    assert capsys.readouterr().out.split()[:3] == ["osqp", "daqp", "proxqp"]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built from this checkout, as `pip install <checkout>` builds it."""
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    (path,) = out.glob("cbmc_pouring-*.whl")
    return path


def test_wheel_claims_only_the_cbmc_import_name_and_ships_its_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names}
    assert {t for t in tops if not t.endswith(".dist-info")} == {"cbmc"}
    for shipped in (
        "cbmc/data/demos.csv",
        "cbmc/data/sequences.h5",
        "cbmc/motionframes/pour.yaml",
        "cbmc/motionframes/schema.json",
        "cbmc/robots/plant.py",
        "cbmc/learners/random_forest.py",
    ):
        assert shipped in names


@pytest.mark.slow
def test_installed_wheel_trains_on_its_own_table_from_another_folder(wheel, tmp_path):
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    script = (
        "import sys, cbmc.data, cbmc.cli;"
        "print(cbmc.data.__file__);"
        "sys.exit(cbmc.cli.main(['train', '--out', 'rf.joblib']))"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=elsewhere, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0].startswith(str(site))
    with open(site / "cbmc" / "data" / "demos.csv", newline="") as f:  # the installed table
        usable = [
            r for r in csv.DictReader(f) if r["valid"] == "True" and float(r["spilled_ml"]) == 0
        ]
    assert f"fitted on {len(usable)} demonstrations" in done.stdout
    assert (elsewhere / "rf.joblib").stat().st_size > 0


def test_the_command_line_imports_no_mujoco_before_it_chooses_a_renderer():
    """MuJoCo picks its OpenGL backend when first imported; `cbmc run/pour --video` sets
    MUJOCO_GL=egl once its arguments are read, so importing the CLI must not import MuJoCo
    (else the video fails: no OpenGL platform library)."""
    done = subprocess.run(
        [sys.executable, "-c", "import sys, cbmc.cli; print('mujoco' in sys.modules)"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert done.stdout.strip() == "False"
