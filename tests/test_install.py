"""The package as a library a user installs: a wheel (not the editable checkout) finds the
named problems, and importing it leaves the process's thread settings alone."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# what a wheel is built from: the package, the problems it ships, the build's own files
SOURCES = ("planner", "problems", "pyproject.toml", "README.md")
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def test_the_packages_listed_for_a_build_are_every_package():
    """pyproject.toml lists the packages explicitly (problems/ is mapped into one): a new
    subpackage missing from the list would be missing from every wheel."""
    listed = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    found = sorted(".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "planner").rglob("__init__.py"))
    assert sorted(p for p in listed if p != "planner.problem_files") == found


def test_import_leaves_the_thread_settings_alone():
    """``import planner`` set OMP_NUM_THREADS and OPENBLAS_NUM_THREADS for the whole
    process (a notebook's own NumPy slowed down); an NLP solve sets CasADi's private
    OpenBLAS, IPOPT's, to one thread instead."""
    script = (
        "import os, ctypes\n"
        "import planner, planner.cli, planner.solving\n"
        "from planner.planners.nlp import solver\n"
        f"print([v for v in {THREAD_VARIABLES!r} if v in os.environ])\n"
        "lib = ctypes.CDLL(str(solver.CASADI_OPENBLAS))\n"
        "lib.openblas_set_num_threads(2)\n"
        "print(solver.single_thread_ipopt_blas(), lib.openblas_get_num_threads())\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:2] == ["[]", "True 1"]


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory):
    """A fresh venv with the package installed from a wheel built from a copy of the
    sources; its dependencies are this environment's (no download)."""
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"
    src.mkdir()
    for name in SOURCES:
        copy = shutil.copytree if (REPO / name).is_dir() else shutil.copy2
        copy(
            REPO / name,
            src / name,
            **({"ignore": shutil.ignore_patterns("__pycache__")} if copy is shutil.copytree else {}),
        )
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run(
        [*pip, "wheel", "--no-deps", "--no-build-isolation", str(src), "-w", str(root / "dist")],
        check=True,
        timeout=300,
    )
    (wheel,) = (root / "dist").glob("planner-*.whl")
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    # as a site directory: its own .pth files add the dependencies' paths (pinocchio's cmeel
    # prefix); the editable install's finder it registers comes after the wheel's copy
    Path(purelib, "deps.pth").write_text(f"import site; site.addsitedir({sysconfig.get_paths()['purelib']!r})\n")
    subprocess.run([*pip, "--python", str(python), "install", "--no-deps", str(wheel)], check=True, timeout=300)
    return venv


def _run(venv: Path, *argv: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run(
        [str(venv / "bin" / "planner"), *argv], capture_output=True, text=True, env=env, cwd=cwd, timeout=600
    )


def test_a_wheel_lists_and_solves_the_named_problems(wheel_venv, tmp_path):
    """problems/ was found relative to the repository only: an installed wheel found none."""
    where = subprocess.run(
        [str(wheel_venv / "bin" / "python"), "-c", "import planner; print(planner.__file__)"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=True,
    ).stdout.strip()
    assert Path(where).is_relative_to(wheel_venv), where  # the wheel's copy, not the checkout
    listed = _run(wheel_venv, "list", cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    names = {line.split()[0] for line in listed.stdout.splitlines() if line and not line.startswith(" ")}
    assert {p.stem for p in (REPO / "problems").glob("*.toml")} <= names
    out = tmp_path / "r.json"
    solved = _run(wheel_venv, "solve", "ptp-3phase", "--planner", "joint-interp", "--out", str(out), cwd=tmp_path)
    assert solved.returncode == 0, solved.stderr
    record = json.loads(out.read_text())
    assert record["robot"] == "problems/robots/ets7-7dof.urdf"  # named as from the checkout
    assert record["validity"]["valid"] is True
    info = _run(wheel_venv, "info", "ets7-7dof", cwd=tmp_path)
    assert info.returncode == 0 and "ets7" in info.stdout, info.stderr
