"""Limits a URDF does not give: placeholders read as none, said by ``planner info`` and by one
warning line of ``planner solve``, listed as not checked in the validity block, and never a
NaN or infinite bound in the NLP."""

import dataclasses
import json
import re
import shutil
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from planner.errors import PlannerError
from planner.limits import LimitsTable, not_given, resolve
from planner.model.paths import resolve_urdf
from planner.model.robot import load_robot
from planner.model.trajectory import Trajectory
from planner.planners.nlp import angle_limits, fallbacks
from planner.planners.nlp.problem import NLPProblem
from planner.planners.nlp.settings import ArmSettings

PLACEHOLDERS = ("1e9", "1e10")  # what Pinocchio reads for a joint without <limit>, and another URDF's "unlimited"
README_PTP = """name = "my-ptp"
kind = "ptp"
robot = "my-arm.urdf"
default_planner = "rns-3phase"
planners = ["rns-3phase"]

[params]
q_i_deg = [-171, 35, 151, -56, 0, 60, 0]
q_f_deg = [139, 32, -92, -56, 0, 60, 0]
target = [2.3, 0.2, 1.4]
durations = [5.0, 20.0, 5.0]
fold_angle_deg = -145.0
rns = { fold_joint = "Actuator4", min_singular_value = 0.5 }
"""


def placeholder_urdf(tmp_path):
    """orbiter-7dof (no acceleration attribute) with every arm joint's rate and torque limit a
    placeholder: what a URDF written for a simulator gives."""
    text = resolve_urdf("orbiter-7dof").read_text()
    text = re.sub(r'velocity="[^"]*"', f'velocity="{PLACEHOLDERS[0]}"', text)
    text = re.sub(r'effort="[^"]*"', f'effort="{PLACEHOLDERS[1]}"', text)
    text = text.replace('<limit lower="-2.2"', '<limit acceleration="1e9" lower="-2.2"')  # a placeholder too
    path = tmp_path / "my-arm.urdf"
    path.write_text(text)
    return path


def run(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "planner", *args], cwd=cwd, capture_output=True, text=True, timeout=600
    )


def test_placeholder_limits_are_none_and_a_problems_limits_give_them(tmp_path):
    robot = load_robot(str(placeholder_urdf(tmp_path)))
    assert np.all(np.isinf(robot.velocity_limit)) and np.all(np.isinf(robot.effort_limit))
    arm = list(robot.arm_joints)
    assert not_given(resolve(robot, None), robot) == {"rate": arm, "acceleration": arm, "torque": arm}
    table = LimitsTable(velocity=1.0, acceleration=1.5, effort=(40.0,) * 6 + (np.inf,))
    with pytest.raises(PlannerError, match="expected finite numbers"):
        resolve(robot, table)
    table = LimitsTable(velocity=1.0, acceleration=1.5)
    assert not_given(resolve(robot, table), robot) == {"torque": arm}
    ets7 = load_robot("ets7-7dof")
    assert not_given(resolve(ets7, None), ets7) == {}


def test_info_says_which_limits_the_urdf_does_not_give(tmp_path):
    urdf = placeholder_urdf(tmp_path)
    out = run("info", str(urdf), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    line = next(x for x in out.stdout.splitlines() if x.startswith("not given"))
    assert "rate (every arm joint), acceleration (every arm joint), torque (every arm joint)" in line
    ets7 = run("info", "ets7-7dof", cwd=tmp_path)
    assert "not given" not in ets7.stdout
    assert (
        "limits       rate, acceleration and torque of every arm joint; torque and speed of every wheel" in ets7.stdout
    )


def _solve(tmp_path, limits: str):
    (tmp_path / "my-ptp.toml").write_text(README_PTP + limits)
    out = run("solve", "my-ptp.toml", "--out", "rec.json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    return out, json.loads((tmp_path / "rec.json").read_text())


def test_solve_warns_once_and_its_record_lists_the_checks_it_could_not_make(tmp_path):
    placeholder_urdf(tmp_path)
    out, rec = _solve(tmp_path, "")
    warnings = [x for x in out.stderr.splitlines() if x.startswith("planner: warning:")]
    assert len(warnings) == 1, out.stderr
    assert "my-ptp.toml" in warnings[0] and "my-arm.urdf" in warnings[0]
    assert all(f"{check} (every arm joint)" in warnings[0] for check in ("rate", "acceleration", "torque"))
    arm = [f"Actuator{k}" for k in range(1, 8)]
    block = rec["validity"]
    assert block["not_checked"] == {"rate": arm, "acceleration": arm, "torque": arm}
    assert block["max_rate_ratio"] is None and block["max_accel_ratio"] is None
    verdict = "yes" if block["valid"] else f"NO ({len(block['violations'])})"
    assert f"{verdict} (rate, acceleration, torque not checked)" in out.stdout
    # a refused solve is one error line, without the warning
    for args in (["--planner", "bogus"], ["--wheels"]):
        refused = run("solve", "my-ptp.toml", *args, cwd=tmp_path)
        assert refused.returncode == 2 and len(refused.stderr.splitlines()) == 1, refused.stderr
        assert refused.stderr.startswith("planner: error:")
    # the limits given in [limits]: no warning, every check made
    (tmp_path / "rec.json").unlink()
    out, rec = _solve(tmp_path, "\n[limits]\nvelocity = 1.0\nacceleration = 1.5\neffort = 40.0\n")
    assert "warning" not in out.stderr and rec["validity"]["not_checked"] == {}
    assert rec["validity"]["max_accel_ratio"] > 0


def test_a_body_without_collision_geometry_is_said_not_checked(tmp_path):
    urdf = tmp_path / "bare.urdf"
    text = resolve_urdf("orbiter-7dof").read_text()
    start = text.index('<link name="ForeArm_Link"')
    end = text.index("</link>", start)
    body = re.sub(r"<collision>.*?</collision>", "", text[start:end], flags=re.S)
    urdf.write_text(text[:start] + body + text[end:])
    out = run("info", str(urdf), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "no geometry  ForeArm_Link: no <collision> element, not checked for collision" in out.stdout
    shutil.copy(urdf, tmp_path / "my-arm.urdf")
    out, rec = _solve(tmp_path, "\n[limits]\nacceleration = 1.5\n")
    assert rec["validity"]["not_checked"] == {"clearance": ["ForeArm_Link"]}
    warning = out.stderr.splitlines()
    assert len(warning) == 1 and "not checked: clearance (ForeArm_Link)" in warning[0], out.stderr
    assert "yes (clearance not checked)" in out.stdout or "(clearance not checked)" in out.stdout


def test_info_on_unreadable_collision_geometry_still_lists_the_robot(tmp_path):
    text = resolve_urdf("orbiter-7dof").read_text()
    text = re.sub(
        r"<collision>\s*<geometry>.*?</geometry>",
        '<collision><geometry><mesh filename="nope/missing.stl"/></geometry>',
        text,
        count=1,
        flags=re.S,
    )
    (tmp_path / "mesh.urdf").write_text(text)
    out = run("info", str(tmp_path / "mesh.urdf"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert any(
        line.startswith("collision    ") and "cannot read collision geometry" in line
        for line in out.stdout.splitlines()
    )
    assert "M~_w diag" in out.stdout


def test_no_acceleration_limit_leaves_the_angle_limits_as_they_are_and_finite():
    """Between-point angle margins need an acceleration limit; without one (inf) a continuous
    joint's bounds stay infinite (not NaN) and a revolute joint's stay its limits (not its
    start and end angles)."""
    limits = {"lower": np.array([[-np.inf], [-2.0]]), "upper": np.array([[np.inf], [2.0]])}
    alim = np.array([[np.inf], [np.inf]])
    ends = np.array([[0.0, 1.0], [-0.5, 0.5]])
    out = angle_limits.tightened(limits, alim, ends, 0.5)
    assert np.array_equal(out["lower"], limits["lower"]) and np.array_equal(out["upper"], limits["upper"])
    finite = angle_limits.tightened(limits, np.array([[np.inf], [2.0]]), ends, 0.5)
    assert finite["lower"][1, 0] == pytest.approx(-2.0 + 2.0 * 0.25 / 8)


def test_an_nlp_bound_that_is_no_number_is_one_line_naming_its_row():
    nlp = NLPProblem({})
    x = ca.SX.sym("x", 2)
    nlp.var(x, 0.0, -1.0, 1.0)
    nlp.con(x[0], -1.0, 1.0, label="fine row")
    nlp.con(x[1], np.nan, 1.0, label="acceleration limit")
    with pytest.raises(PlannerError, match=r"row 1 \('acceleration limit'\) has bounds \[nan, 1\]"):
        nlp.assemble(x[0] ** 2)
    nlp = NLPProblem({})
    y = ca.SX.sym("y")
    nlp.var(y, 0.0, np.inf, np.inf)
    with pytest.raises(PlannerError, match=r"variable 0 has bounds \[inf, inf\]"):
        nlp.assemble(y**2)


def test_the_nlp_bounds_rates_and_accelerations_a_urdf_does_not_limit():
    """A joint without a rate or acceleration limit gets the NLP-only fallback: the warm
    start's peak flown in the shortest time the duration range allows, times the factor;
    given limits stay as they are, and a robot with every limit uses none."""

    class Warm:  # a warm start whose joint 0 moves as sin(t) over [0, 2 pi]: peak rate 1, acceleration 1
        traj = Trajectory.from_samples(
            np.linspace(0, 2 * np.pi, 400),
            np.column_stack([np.sin(np.linspace(0, 2 * np.pi, 400)), np.zeros(400)]),
            np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 400)), np.zeros(400)]),
        )

    settings = ArmSettings(duration_range=(0.5, 2.0))
    lim = dataclasses.replace(
        resolve(load_robot("planar-2dof"), None),
        velocity=np.array([np.inf, 1.0]),
        acceleration=np.array([np.inf, np.inf]),
    )
    velocity, acceleration, used = fallbacks.nlp_limits(lim, Warm, settings)
    factor = fallbacks.FALLBACK_FACTOR
    assert velocity[1] == 1.0 and velocity[0] == pytest.approx(factor * 1.0 / 0.5, rel=1e-3)
    assert np.allclose(acceleration, factor * 1.0 / 0.5**2, rtol=1e-2)
    assert set(used) == {"rate_rad_s", "acceleration_rad_s2"}
    assert np.isinf(lim.velocity[0]) and np.all(np.isinf(lim.acceleration)), "the problem's limits are left as they are"
    fixed = fallbacks.nlp_limits(lim, Warm, dataclasses.replace(settings, free_durations=False))
    assert fixed[0][0] == pytest.approx(factor * 1.0, rel=1e-3)
    ets7 = load_robot("ets7-7dof")
    assert fallbacks.nlp_limits(resolve(ets7, None), Warm, settings)[2] == {}
