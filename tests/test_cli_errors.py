"""Bad input through ``python -m planner solve``: non-zero exit, one line on stderr, no traceback, no file."""

import os
import subprocess
import sys

import pytest

from planner.problems import PROBLEMS_DIR
from planner.registry import planner_names


def _solve(*args, out):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "planner", "solve", *args, "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def _assert_clean_failure(proc, out, *needles):
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout
    assert not out.exists()
    assert not list(out.parent.glob(f".{out.name}*"))  # no temporary left behind either
    for needle in needles:
        assert needle in lines[0]
    return lines[0]


def _copy(tmp_path, name, old, new):
    src = (PROBLEMS_DIR / f"{name}.toml").read_text()
    assert old in src
    path = tmp_path / f"{name}.toml"
    path.write_text(src.replace(old, new, 1))
    return path


def test_unknown_problem(tmp_path):
    out = tmp_path / "rec.json"
    proc = _solve("no-such-problem", out=out)
    _assert_clean_failure(proc, out, "no-such-problem", "ptp-3phase")


def test_unknown_planner_lists_valid_ones(tmp_path):
    out = tmp_path / "rec.json"
    proc = _solve("ptp-3phase", "--planner", "no-such-planner", out=out)
    line = _assert_clean_failure(proc, out, "no-such-planner")
    for name in planner_names():
        assert name in line


def test_planner_of_another_problem(tmp_path):
    out = tmp_path / "rec.json"
    proc = _solve("inspection", "--planner", "rns-3phase", out=out)
    _assert_clean_failure(proc, out, "rns-3phase", "rns-inspection")


@pytest.mark.parametrize(
    "name, old, new, needles",
    [
        ("ptp-3phase", "[params]", "[params", ("malformed TOML",)),
        ("deploy-partial", "fold_angle_deg = -180.0", "fold_angle_deg = -180.0\nspeed = 3", ("unknown key", "speed")),
        ("inspection", "q0_deg = [90, -30, 0,", "q0_deg = [90, nan, 0,", ("q0", "finite")),
        ("deploy-full", 'fold_joint = "joint4"', 'fold_joint = "joint9"', ("rns.fold_joint", "joint9")),
        ("ptp-3phase", "q_f_deg = [-120, 50, 0, -60, 180, 180, 0]", "q_f_deg = [-120, 50, 0]", ("params.q_f", "shape")),
    ],
)
def test_bad_problem_file(tmp_path, name, old, new, needles):
    path = _copy(tmp_path, name, old, new)
    out = tmp_path / "rec.json"
    proc = _solve(str(path), out=out)
    line = _assert_clean_failure(proc, out, *needles)
    assert str(path) in line


def test_good_file_writes_record(tmp_path):
    """The same command on an unmodified copy succeeds and writes the record (the failures above are the input's)."""
    path = _copy(tmp_path, "deploy-full", "duration = 60.0", "duration = 40.0")
    out = tmp_path / "rec.json"
    proc = _solve(str(path), out=out)
    assert proc.returncode == 0, proc.stderr
    assert out.is_file()
