"""Limit repairs (planner.planners.nlp.repair): the ratios, the tightened margins, the kept solve."""

import numpy as np
import pytest

from planner.options import Options
from planner.planners.nlp import repair
from planner.planners.nlp.settings import ArmSettings
from planner.problems import load_problem
from planner.solving import solve
from planner.suite import load_suite


def test_limit_ratios_are_the_samples_over_the_limits():
    """A sine of amplitude A and frequency w: peak rate A, peak acceleration A w (analytic)."""
    t = np.linspace(0.0, 10.0, 10001)
    A, w = 0.5, 2.0
    qdot = np.stack([A * np.sin(w * t), 0.1 * np.ones_like(t)], axis=1)
    limits = type("L", (), {"velocity": np.array([1.0, 0.2]), "acceleration": np.array([2.0, 1.0])})()
    rate, accel = repair.limit_ratios({"t": t, "qdot": qdot}, limits)
    assert rate == pytest.approx(max(A / 1.0, 0.1 / 0.2), rel=1e-6)
    assert accel == pytest.approx(A * w / 2.0, rel=1e-4)


def test_margins_are_tightened_by_the_excess_only():
    s = ArmSettings(objective="motion", rate_margin=0.03, accel_margin=0.1)
    assert repair.tightened_margins(s, 0.94, 0.997) is None
    t = repair.tightened_margins(s, 0.94, 1.17)
    assert t.rate_margin == s.rate_margin
    # the new bound is the old one over the excess, less the slack
    assert 1.0 - t.accel_margin == pytest.approx(0.9 / 1.17 * (1.0 - repair.REPAIR_SLACK))
    capped = repair.tightened_margins(s, 3.0, 1.0)
    assert capped.rate_margin == repair.MAX_MARGIN
    assert repair.tightened_margins(capped, 3.0, 1.0) is None


def test_the_kept_solve_is_the_last_within_limits_else_the_least_excess():
    # the measured case: a 120 s re-timing at 1.065, repaired to 1.026, then 1.133
    assert repair.least_excess([(0.71, 1.065), (0.71, 1.026), (0.71, 1.133)]) == 1
    assert repair.least_excess([(0.71, 1.065), (0.71, 0.99)]) == 1  # repaired: the last
    assert repair.least_excess([(0.9, 0.98)]) == 0
    # within limits, the last is kept even when an earlier solve had smaller ratios
    assert repair.least_excess([(0.5, 1.2), (0.97, 0.999)]) == 1
    assert repair.least_excess([(1.3, 0.5), (0.6, 1.1)]) == 1  # the rate counts too


def test_torque_excess_tightens_the_torque_margin_only():
    s = ArmSettings(torque_margin=0.05)
    t = repair.tightened_margins(s, 0.9, 0.95, 1.08)
    assert (t.rate_margin, t.accel_margin) == (s.rate_margin, s.accel_margin)
    assert 1.0 - t.torque_margin == pytest.approx(0.95 / 1.08 * (1.0 - repair.REPAIR_SLACK))
    assert repair.entry((0.9, 0.95, 1.08), 120, t)["torque_margin"] == t.torque_margin


@pytest.mark.parametrize("wheels", [False, True])
def test_the_torque_ratio_is_the_validity_checks(wheels):
    """With the robot, the third ratio is the record's own max_torque_ratio (a joint
    interpolation of ptp-3phase, free-floating and in RW mode, where the wheels' rates
    enter the arm's torques)."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    rec = solve(problem, "joint-interp", Options(wheels=wheels))
    assert (rec["mode"] == "rw") == wheels
    ratios = repair.limit_ratios(rec, problem.resolved_limits(robot), robot)
    assert len(ratios) == 3 and ratios[2] > 0.0
    assert ratios[2] == pytest.approx(rec["validity"]["max_torque_ratio"], rel=1e-9)
    assert ratios[1] == pytest.approx(rec["validity"]["max_accel_ratio"], rel=1e-9)


@pytest.mark.slow
def test_a_plan_over_a_limit_is_repaired_within_it():
    """ptp-random-19 with IPOPT's adaptive barrier and the acceptable-level stop (the
    suite's table otherwise): the first solve's samples exceed joint4's acceleration limit
    in reactionless phase III (1.036 x, measured 2026-12-18); a repair re-solves with a
    tighter acceleration margin, and the kept plan is valid by the validity block.
    About 4 minutes on the 2-core box."""
    case = {c.name: c for c in load_suite("ptp-random").cases}["ptp-random-19"]
    ipopt = (("mu_strategy", "adaptive"), ("acceptable_iter", 15))
    rec = solve(case, "nlp-3phase", Options(ipopt=ipopt))
    repairs = rec["metrics"]["limit_repairs"]
    assert repairs and repairs[0]["max_accel_ratio"] > 1.0, repairs
    assert repairs[0]["accel_margin"] > case.nlp.accel_margin
    assert "failed" not in repairs[-1]
    assert rec["validity"]["valid"], rec["validity"]["violations"]
    assert rec["metrics"]["limit_repair_kept"] == f"solve {len(repairs) + 1} of {len(repairs) + 1}"
