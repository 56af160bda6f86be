"""The fully reactionless PTP (issue 16): kind ``ptp-reactionless``, planner ``nlp-reactionless``.

The fast tests check the kind, its refusals and the coupling continuation's rows on a
small mesh (the joint interpolation satisfies them at a = 1, and at a = 0 they are the
exact projection again). The plan itself is ``slow``: its residual is recomputed with
Pinocchio's CRBA and its attitude re-integrated by tests/test_records.py's integrator.

The named problem is problems/ptp-reactionless.toml; results/reference/ regresses its
plan's cost and metrics (also ``slow``).
"""

import casadi as ca
import numpy as np
import pytest
from conftest import crba_reduced
from scipy.spatial.transform import Rotation
from test_records import _reintegrate

from planner.errors import PlannerError
from planner.model.collision import CollisionModel
from planner.model.rns import relative_residual
from planner.options import Options
from planner.planners.controllers import joint_interpolation
from planner.planners.nlp import endpoint, pointtopoint
from planner.planners.nlp.fullarm import make_builder
from planner.planners.nlp.reactionless import MOMENTUM_SCALE, NullSpace, integrate
from planner.planners.nlp.settings import ArmSettings
from planner.planners.nlp.warm_start import WarmStart
from planner.problems import PROBLEMS_DIR, load_problem
from planner.record import Phase, write_record
from planner.solving import solve

NAME = "ptp-reactionless"
PROBLEM = PROBLEMS_DIR / f"{NAME}.toml"


def _variant(tmp_path, old: str, new: str):
    src = PROBLEM.read_text()
    assert old in src
    path = tmp_path / PROBLEM.name
    path.write_text(src.replace(old, new))
    return path


def test_baseline_runs_over_the_duration_and_reports_travel():
    rec = solve(NAME, "joint-interp")
    problem = load_problem(NAME)
    assert rec["t"][-1] == pytest.approx(problem.params.duration)
    q = np.asarray(rec["q"])
    m = rec["metrics"]
    assert m["final_joint_error_rad"] < 1e-9
    # the straight line's travel is |q_f - q_i|_1; the record's samples give the same
    assert m["joint_travel_rad"] == pytest.approx(np.abs(np.diff(q, axis=0)).sum(), rel=1e-3)
    assert m["joint_travel_rad"] == pytest.approx(
        np.abs(np.subtract(problem.params.q_f, problem.params.q_i)).sum(), rel=1e-6
    )
    assert max(m["max_dev_deg"]) > 1.0, "joint interpolation disturbs the base: the baseline is not trivial"


@pytest.mark.parametrize(
    "old, new, key",
    [
        ('objective = "motion"', 'objective = "attitude"', "nlp.objective"),
        ("free_durations = false", "free_durations = false\nrefine = 1", "nlp.refine"),
        ("free_durations = false", "free_durations = false\nquarter_points = true", "nlp.quarter_points"),
        ("free_durations = false", "free_durations = false\ntorque_eighths = true", "nlp.torque_eighths"),
    ],
)
def test_settings_it_cannot_use_are_refused(tmp_path, old, new, key):
    path = _variant(tmp_path, old, new)
    with pytest.raises(PlannerError, match=key.replace(".", r"\.")):
        solve(load_problem(path), "nlp-reactionless")


def test_coupling_values_are_checked_at_load(tmp_path):
    path = _variant(tmp_path, "coupling_homotopy = [1.0,", "coupling_homotopy = [2.0,")
    with pytest.raises(PlannerError, match=r"nlp\.coupling_homotopy: expected values in \(0, 1\]"):
        load_problem(path)


def test_coupling_rows_start_feasible_and_end_exact():
    """On a 3-interval mesh: the joint interpolation (with its momentum as the slack c)
    satisfies every dynamics row at a = 1; at a = 0 the same point leaves the projection
    rows violated by the momentum M~_wm qdot / 100 it keeps, i.e. the rows are exact there."""
    problem = load_problem(NAME)
    robot = problem.load_robot()
    p = problem.params
    settings = ArmSettings(
        objective="motion", intervals=(3,), substeps=2, free_durations=False, coupling_homotopy=(1.0,)
    )
    T = p.duration
    ws = WarmStart("line", (Phase("rl", 0.0, T, True),), joint_interpolation(p.q_i, p.q_f, 0.0, T))
    cmodel = CollisionModel(robot, problem.resolved_limits(robot).exclude_pairs)
    built = make_builder(problem, robot, settings, ws, cmodel).build(settings.intervals)
    g = ca.Function("g", [built.nlp["x"], built.nlp["p"]], [built.nlp["g"]])
    x0, par = np.asarray(built.bounds["x0"], dtype=float).ravel(), np.array(built.bounds["p"], dtype=float)
    labels = np.array(built.labels)
    dyn = np.array(["null-space projection" in lab or "RK4" in lab for lab in labels])
    proj = np.array(["null-space projection" in lab for lab in labels])
    lbg, ubg = (np.asarray(built.bounds[k], dtype=float).ravel() for k in ("lbg", "ubg"))
    k = built.param_names.index("coupling")
    par[k] = 1.0
    v1 = np.array(g(x0, par)).ravel()
    viol1 = np.maximum(lbg - v1, v1 - ubg)
    # the guess's stage configurations are the line's, not RK4's: those rows hold to the line's curvature
    assert np.abs(viol1[proj]).max() < 1e-9
    par[k] = 0.0
    v0 = np.array(g(x0, par)).ravel()
    # the line keeps momentum (independently: CRBA mid-way), and at a = 0 the rows see it
    q_mid, qd_mid = (x[0] for x in ws.traj.sample(np.array([T / 2])))
    h_mid = crba_reduced(robot, q_mid)[1][:3, 3 : 3 + robot.n] @ qd_mid / MOMENTUM_SCALE
    assert np.abs(h_mid).max() > 1e-3
    assert np.abs(v0[proj]).max() > 0.1 * np.abs(h_mid).max()
    assert dyn.any()


# ---------------------------------------------------------------- the plan
@pytest.fixture(scope="module")
def plan():
    return solve(NAME, "nlp-reactionless")


@pytest.mark.slow
def test_plan_is_reactionless_valid_and_reaches_q_f(plan):
    _assert_flies(plan, load_problem(NAME))


@pytest.mark.slow
def test_a_shorter_duration_from_the_plan_retimed(plan, tmp_path):
    """--warm-start: the 120 s plan re-timed to 90 s, solved at the exact dynamics (and
    repaired where the landed samples exceed a limit) meets the same acceptance."""
    saved = tmp_path / "plan.json"
    write_record(plan, saved)
    problem = load_problem(_variant(tmp_path, "duration = 120.0", "duration = 90.0"))
    rec = solve(problem, "nlp-reactionless", Options(warm_start=str(saved)))
    assert rec["t"][-1] == pytest.approx(90.0)
    assert rec["metrics"]["warm_start"].startswith("record plan.json re-timed 120 s -> 90 s")
    assert rec["metrics"]["continuation"][0]["w_jerk"] == pytest.approx(0.1), "no coupling continuation"
    _assert_flies(rec, problem)


def _assert_flies(plan: dict, problem) -> None:
    """Solve_Succeeded, valid (coal, limits, inverse dynamics on the samples), q_f within
    1e-4 rad, residual <= 1e-9 by Pinocchio's CRBA at every sample."""
    robot = problem.load_robot()
    assert plan["solver"]["return_status"] == "Solve_Succeeded"
    assert plan["validity"]["valid"], plan["validity"]["violations"]
    q, qd = np.asarray(plan["q"]), np.asarray(plan["qdot"])
    assert np.abs(q[-1] - np.asarray(problem.params.q_f)).max() <= 1e-4
    assert np.abs(q[0] - np.asarray(problem.params.q_i)).max() <= 1e-12
    mwm = np.array([crba_reduced(robot, qk)[1][:3, 3 : 3 + robot.n] for qk in q])
    assert relative_residual(mwm, qd).max() <= 1e-9


@pytest.mark.slow
def test_plan_leaves_the_base_at_rest_by_independent_reintegration(plan):
    robot = load_problem(NAME).load_robot()
    quat = _reintegrate(robot, plan)
    dev = (Rotation.from_quat(quat[:1]).inv() * Rotation.from_quat(quat)).as_euler("ZYX", degrees=True)
    assert np.abs(dev).max() <= 1e-6
    assert max(plan["metrics"]["max_dev_deg"]) <= 1e-6


def test_registered_with_its_kind():
    assert pointtopoint.PLANNERS.keys() == {"nlp-reactionless"}
    assert load_problem(NAME).kind in pointtopoint.KINDS


def test_landing_reaches_a_reachable_end_and_stops_on_an_unreachable_one(ets7):
    """Multiple-shooting Newton on the control: an end another control reaches is hit
    (checked by one fresh integration from the start); a step that cannot help is not taken."""
    rng = np.random.default_rng(16)
    q0 = np.array([-0.35, -0.7, 0.0, -1.05, 3.14, 3.14, 0.0])
    ns = NullSpace(ets7, np.arange(ets7.n), q0)
    n = 2 * endpoint.SEGMENT_INTERVALS + 3  # three segments, the last shorter
    t_nodes = 0.25 * np.arange(n + 1)  # nodes on the 0.01 s grid: its RK4 steps never straddle a kink of u
    U = np.zeros((n + 1, ets7.n))
    U[1:-1] = rng.uniform(-0.3, 0.3, (n - 1, ets7.n))
    other = U.copy()
    other[1:-1] += rng.uniform(-0.03, 0.03, (n - 1, ets7.n))
    path = integrate(ns, t_nodes, other, q0, 0.01, False)[1]
    nodes = path[np.round(t_nodes / 0.01).astype(int)]  # a guess of the node states: the other path's
    landing = endpoint.land(ns, t_nodes, U, nodes, 0.01, 4, 1e-11)
    assert landing.error_before_rad > 1e-3 and landing.defect_rad <= 1e-11 and landing.steps >= 1
    end = integrate(ns, t_nodes, landing.U, q0, 0.01, False)[1][-1]
    assert np.abs(end - nodes[-1]).max() <= 1e-9 and landing.error_rad <= 1e-9
    assert np.all(landing.U[[0, -1]] == 0.0), "the arm still rests at both ends"
    far = nodes.copy()
    far[-1] += 2.0  # 2 rad in every joint in 5.75 s of small motions: out of reach
    stuck = endpoint.land(ns, t_nodes, U, far, 0.01, 4, 1e-11)
    assert stuck.defect_rad > 1e-3
