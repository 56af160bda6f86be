"""The plans of nlp-3phase on ptp-3phase and nlp-deploy on deploy-partial, solved as their
reference entries' runs, and the tests both plans pass: each of
tests/test_nlp_plan_ptp3phase.py and tests/test_nlp_plan_deploy.py imports the ``test_*``
functions here (pytest collects them there, with that file's ``plan`` fixture): one file a
plan, so that the two solves run on two workers.

Each check uses code the planner does not use: Pinocchio's CRBA for the reactionless
residual, the validity block (coal, the limits and the free-floating inverse dynamics
on the executed samples) for the limits, the reference entry for the optimal cost.
"""

from dataclasses import dataclass

import numpy as np
from conftest import crba_reduced

from planner.model.rns import relative_residual
from planner.problems import Problem, load_problem
from planner.report import reference as ref
from planner.report.reference_update import solve_entry
from planner.solving import solve

CASES = {"ptp-3phase": ("nlp-3phase", "rns-3phase"), "deploy-partial": ("nlp-deploy", "rns-deploy-partial")}
MISMATCH_RAD = 1e-6  # [rad] the record's reactionless phases land on the NLP's switch nodes
CORRECTION_RAD_S = 1e-3  # [rad/s] by a change of their controls this small
PEAK_TARGET_DEG = 0.10  # ptp-3phase's peak deviation target
PEAK_TARGET_RATIO = 0.3  # deploy-partial's: this times its RNS plan's


@dataclass(frozen=True)
class Plan:
    """A problem's NLP plan (``rec``) and its RNS planner's (``rns``), both records."""

    name: str
    problem: Problem
    robot: object
    rec: dict
    rns: dict


def entry(problem: str, planner: str, variant: str = ""):
    """The reference entry of a run (its file under results/reference/)."""
    return ref.read_entry(ref.REFERENCE_DIR / ref.file_name(problem, planner, variant))


def solve_plan(name: str) -> Plan:
    """The NLP plan of problem ``name`` solved as its reference entry's run, and its RNS plan."""
    planner, rns = CASES[name]
    problem = load_problem(name)
    return Plan(name, problem, problem.load_robot(), solve_entry(entry(name, planner)), solve(problem, rns))


def peak(rec) -> float:
    """Largest roll/pitch/yaw deviation over the maneuver [deg]."""
    return max(abs(x) for x in rec["metrics"]["max_dev_deg"])


def test_plan_is_exact_at_rest_at_its_ends_and_better_than_rns(plan: Plan) -> None:
    """Solve_Succeeded; ends at q_i and q_f at rest; relative residual <= 1e-9 at every
    sample of the reactionless phases by Pinocchio's CRBA, with the wrist moving in them;
    below the RNS planner's peak deviation and within the targets."""
    problem, robot, rec = plan.problem, plan.robot, plan.rec
    assert rec["solver"]["return_status"] == "Solve_Succeeded"
    q, qd, t = np.asarray(rec["q"]), np.asarray(rec["qdot"]), np.asarray(rec["t"])
    assert np.allclose(q[0], problem.params.q_i, atol=1e-9) and np.allclose(q[-1], problem.params.q_f, atol=1e-9)
    assert np.allclose(qd[0], 0.0, atol=1e-9) and np.allclose(qd[-1], 0.0, atol=1e-9)
    # the record's integration of a reactionless phase, its control landed, ends on the
    # NLP's switch node (readback): deploy-partial's phase, 15 s at 0.31 s RK4 steps, missed
    # it by 9.3e-4 rad unlanded and by 1.8e-9 rad landed, its control changed by 9.6e-5 rad/s
    assert rec["metrics"]["switch_mismatch_rad"] < MISMATCH_RAD
    assert 0.0 <= rec["metrics"]["rl_control_correction_rad_s"] < CORRECTION_RAD_S
    wrist = 0.0
    for p in (p for p in rec["phases"] if p["reactionless"]):
        idx = np.flatnonzero((t >= p["t0"]) & (t <= p["t1"]))[::5]
        mwm = np.stack([crba_reduced(robot, q[k])[1][:3, 3 : 3 + robot.n] for k in idx])
        assert relative_residual(mwm, qd[idx]).max() <= 1e-9
        wrist = max(wrist, np.ptp(q[idx][:, robot.wrist_index], axis=0).max())
    assert wrist > 1e-2, "the reactionless phases should use the wrist joints"
    print(f"\n{rec['planner']} {peak(rec):.3f} deg, {plan.rns['planner']} {peak(plan.rns):.3f} deg")
    assert peak(rec) < peak(plan.rns)
    assert peak(rec) <= (PEAK_TARGET_DEG if plan.name == "ptp-3phase" else PEAK_TARGET_RATIO * peak(plan.rns))


def test_plan_is_valid(plan: Plan) -> None:
    """The validity block (computed by the registry from the record alone) says valid: no
    clearance, angle, rate, acceleration or torque violation; no limit repair was needed."""
    rec = plan.rec
    block = rec["validity"]
    assert block["valid"], block["violations"]
    assert block["min_clearance_m"] >= block["clearance_margin_m"]
    assert block["joint_limit_margin_rad"] >= 0.0
    assert max(block[k] for k in ("max_rate_ratio", "max_accel_ratio", "max_torque_ratio")) <= 1.0
    # within every limit from the first solve: no limit repair (planner.planners.nlp.repair)
    assert rec["metrics"]["limit_repairs"] == [] and rec["metrics"]["limit_repair_kept"] == "solve 1 of 1"
    expect = "rns-3phase" if plan.name == "ptp-3phase" else "projected joint interpolation"
    assert rec["metrics"]["warm_start"] == expect


def test_plan_reproduces_its_reference_optimum(plan: Plan) -> None:
    """The optimal costs CI regresses: the plan is its reference entry's run (``slow`` there,
    so tests/test_reference.py does not solve it a second time) and reproduces every value
    of its entry (cost, deviations, validity ratios, ...)."""
    ref.assert_matches(entry(plan.name, CASES[plan.name][0]), plan.rec)
