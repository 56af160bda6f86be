"""Inputs that gave a silently wrong answer (a hostile review's cases): a URDF whose checks
and model read different values, a non-finite sample counted as a pass, a stray file in
the working directory standing in for a named robot, a name with a trailing newline."""

import subprocess
import sys

import numpy as np
import pytest
from conftest import one_line

import planner
from planner import cli
from planner.errors import PlannerError
from planner.model.paths import ROBOTS_DIR
from planner.model.validity import check
from planner.problems import load_problem
from planner.solving import solve

ETS7 = ROBOTS_DIR / "ets7-7dof.urdf"


def test_a_urdf_with_entities_is_refused(tmp_path, capsys):
    """ElementTree expands an internal entity and urdfdom does not: with a mass of ``&m;``
    the checks read 30 kg and Pinocchio's model none. Such a file is refused in one line."""
    text = ETS7.read_text()
    head, rest = text.split("?>", 1) if text.startswith("<?xml") else ("", text)
    start = rest.index('<mass value="')
    end = rest.index('"', start + len('<mass value="'))
    planted = (head + "?>" if head else "") + '\n<!DOCTYPE robot [<!ENTITY m "30.0">]>' + rest[:start]
    planted += '<mass value="&m;' + rest[end:]
    path = tmp_path / "entity.urdf"
    path.write_text(planted)
    code = cli.main(["info", str(path)])
    one_line(code, capsys.readouterr().err, str(path), "DOCTYPE declaration")
    with pytest.raises(PlannerError, match="without DOCTYPE or entities"):
        planner.load_robot(path)


def test_a_non_finite_sample_makes_a_plan_invalid():
    """A NaN rate (as an overflowed dynamics gives) has no ratio to its limit: the check
    names it as a violation instead of passing the plan."""
    problem = load_problem("ptp-3phase")
    record = solve(problem, "joint-interp")
    assert record["validity"]["valid"]
    robot = problem.load_robot()
    qdot = np.array(record["qdot"])
    qdot[len(qdot) // 2, 3] = np.nan
    block = check({**record, "qdot": qdot.tolist()}, robot, problem.resolved_limits(robot))
    assert block["valid"] is False
    assert any(v.startswith("rate: not finite") for v in block["violations"]), block["violations"]
    assert any(v.startswith("torque: not finite") for v in block["violations"])


def test_a_file_in_the_working_directory_does_not_replace_a_named_robot(tmp_path, monkeypatch):
    """A robot name resolves under problems/robots/ only: a file (or a directory) named
    like the robot in the working directory changes nothing."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ets7-7dof").write_text((ROBOTS_DIR / "planar-2dof.urdf").read_text())
    assert planner.load_robot("ets7-7dof").urdf == ETS7
    assert load_problem("ptp-3phase").urdf() == ETS7
    (tmp_path / "ets7-7dof").unlink()
    (tmp_path / "ets7-7dof").mkdir()
    assert planner.load_robot("ets7-7dof").urdf == ETS7


def test_a_problem_name_with_a_trailing_newline_is_refused(tmp_path):
    """``$`` matches before a final newline: a problem named "p\\n" passed and named its
    figures with the newline. The whole name must be a plain name."""
    with pytest.raises(PlannerError, match="expected a problem name"):
        load_problem("ptp-3phase\n")
    path = tmp_path / "p.toml"
    path.write_text(load_problem("ptp-3phase").path.read_text().replace('name = "ptp-3phase"', 'name = "p\\n"', 1))
    with pytest.raises(PlannerError, match="is not a valid problem name"):
        load_problem(path)


@pytest.mark.parametrize("command", [["list"], ["solve", "ptp-3phase", "--planner", "joint-interp", "--quiet"]])
def test_a_stdout_that_refuses_writes_is_one_line_and_leaves_no_record(tmp_path, command):
    """``> /dev/full`` was a traceback (exit 1) and the ``--out`` record was written anyway."""
    out = tmp_path / "r.json"
    argv = [*command, "--out", str(out)] if command[0] == "solve" else command
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-m", "planner", *argv], stdout=full, stderr=subprocess.PIPE, text=True, timeout=300
        )
    one_line(done.returncode, done.stderr, "stdout: cannot write the command's output (No space left on device)")
    assert not out.exists()


@pytest.mark.parametrize(
    "old, new, planner, key",
    [
        (
            "durations = [5.0, 20.0, 5.0]",
            "durations = [5.0, 20.0, 0.004]",
            "rns-3phase",
            "params.durations[2]: 0.004 s",
        ),
        (
            "durations = [5.0, 20.0, 5.0]",
            "durations = [1e-3, 1e-3, 1e-3]",
            "joint-interp",
            "params.durations[0]: 0.001 s",
        ),
    ],
)
def test_a_phase_too_short_for_its_record_is_refused(tmp_path, capsys, old, new, planner, key):
    """A 4 ms phase moved joint4 2.1 rad between two samples (500 rad/s against 1 rad/s) and
    the plan was valid with a rate ratio of 0.785; 3 ms of joint-interp had two samples and
    a ratio of 0.0. A phase needs ten samples of its record."""
    path = tmp_path / "short.toml"
    text = load_problem("ptp-3phase").path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    code = cli.main(["solve", str(path), "--planner", planner, "--quiet"])
    one_line(code, capsys.readouterr().err, f"{path}.{key}", "expected >= 0.1 s")


def test_motion_between_samples_is_a_rate_violation():
    """The positions' mean rate between two samples bounds the peak rate from below whatever
    the recorded rates say: a 2.1 rad jump of joint4 between samples 10 ms apart (recorded
    rates unchanged) is a rate violation of about 200 times the limit, not a valid plan."""
    problem = load_problem("ptp-3phase")
    record = solve(problem, "joint-interp")
    robot = problem.load_robot()
    limits = problem.resolved_limits(robot)
    q = np.array(record["q"])
    k = len(q) // 2
    q[k:, 3] += 2.1
    block = check({**record, "q": q.tolist()}, robot, limits)
    assert block["valid"] is False
    (line,) = [v for v in block["violations"] if v.startswith("rate between samples")]
    assert line.startswith(f"rate between samples {robot.arm_joints[3]}: ")
    dt = record["t"][k] - record["t"][k - 1]
    expected = (2.1 + q[k, 3] - 2.1 - q[k - 1, 3]) / dt / limits.velocity[3]
    assert block["max_rate_ratio"] == pytest.approx(expected, rel=1e-9)
    assert block["max_rate_ratio"] > 100
    # a smooth plan's mean rates between samples stay below its sampled peak: no new violation
    sampled = float((np.abs(np.array(record["qdot"])) / limits.velocity).max())
    assert check(record, robot, limits)["max_rate_ratio"] == pytest.approx(sampled, rel=1e-12)
