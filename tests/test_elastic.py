"""The elastic phase (planner.planners.nlp.elastic): its derivatives are those of the elastic
NLP, its optimum is the NLP's when the rows can be met (the l1 penalty is exact), and it
says so when they cannot."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest
from test_nlp import _check_derivatives
from test_nlp_arm import _collision_model

from planner.errors import SolverError
from planner.options import Options
from planner.planners.nlp import elastic
from planner.planners.nlp.fullarm import make_builder, solve
from planner.planners.nlp.monitor import quiet
from planner.planners.nlp.settings import ArmSettings
from planner.planners.nlp.solver import solve_nlp
from planner.planners.nlp.warm_start import rns_plan
from planner.problems import load_problem

QUIET = {"print_level": 0, "sb": "yes"}


@dataclass(frozen=True)
class Toy:
    """The attributes of an assembled NLP that the solver and the elastic phase read."""

    nlp: dict
    bounds: dict
    functions: dict
    param_names: tuple
    labels: tuple
    clearance_rows: int = 0


def toy(g_rows, lbg, ubg, x0, custom=True, target=(2.0, 1.0), scale=1.0) -> Toy:
    """min scale |x - target|^2 + relax x0 over the rows ``g_rows(x)``; with ``custom`` the
    derivatives are given as nlpsol options, as the planners' NLPs give theirs."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("relax")
    f = scale * ((x[0] - target[0]) ** 2 + (x[1] - target[1]) ** 2) + p * x[0]
    g = ca.vertcat(*g_rows(x))
    functions = {}
    if custom:
        lf, lg = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
        functions = {
            "grad_f": ca.Function("grad_f", [x, p], [f, ca.gradient(f, x)]),
            "jac_g": ca.Function("jac_g", [x, p], [g, ca.jacobian(g, x)]),
            "hess_lag": ca.Function("hess_lag", [x, p, lf, lg], [ca.triu(ca.hessian(lf * f + ca.dot(lg, g), x)[0])]),
        }
    bounds = {
        "x0": np.asarray(x0, dtype=float),
        "lbx": np.full(2, -10.0),
        "ubx": np.full(2, 10.0),
        "lbg": np.asarray(lbg, dtype=float),
        "ubg": np.asarray(ubg, dtype=float),
        "p": np.array([0.0]),
    }
    labels = tuple(f"row {k}" for k in range(g.numel()))
    return Toy({"x": x, "p": p, "f": f, "g": g}, bounds, functions, ("relax",), labels)


def disc(x):
    """Inside the unit disc, on the line x0 - x1 = 0.2."""
    return [x[0] ** 2 + x[1] ** 2, x[0] - x[1]]


def test_the_start_s_violated_rows_are_found_with_their_side():
    built = toy(disc, [-np.inf, 0.2], [1.0, 0.2], [2.0, 2.0])
    rows, signs, viol = elastic.violated_rows(built, built.bounds["x0"], 1e-6)
    # |x|^2 = 8 above its 1; x0 - x1 = 0 below its 0.2
    assert rows.tolist() == [0, 1] and signs.tolist() == [-1.0, 1.0]
    assert viol == pytest.approx([7.0, 0.2])


def test_the_elastic_derivatives_are_those_of_the_elastic_nlp():
    """The wrapped custom functions (the NLP's own plus the slacks' linear terms) against
    CasADi's AD of the elastic f and g, at a random point and random multipliers."""
    built = toy(disc, [-np.inf, 0.2], [1.0, 0.2], [2.0, 2.0])
    rows, signs, viol = elastic.violated_rows(built, built.bounds["x0"], 1e-6)
    el = elastic.elastic_nlp(built, rows, signs, 7.0, built.bounds["x0"], viol)
    assert el.bounds["x0"].tolist() == [2.0, 2.0, 7.0, 0.2]
    assert el.bounds["lbx"][2:].tolist() == [0.0, 0.0]
    rng = np.random.default_rng(0)
    xs, p, lf, lg = rng.normal(size=4), np.array([0.3]), 0.7, rng.normal(size=2)
    xm, pm = el.nlp["x"], el.nlp["p"]
    lfm, lgm = ca.MX.sym("lf"), ca.MX.sym("lg", 2)
    ad = ca.Function(
        "ad",
        [xm, pm, lfm, lgm],
        [
            el.nlp["f"],
            ca.gradient(el.nlp["f"], xm),
            el.nlp["g"],
            ca.jacobian(el.nlp["g"], xm),
            ca.triu(ca.hessian(lfm * el.nlp["f"] + ca.dot(lgm, el.nlp["g"]), xm)[0]),
        ],
    )
    f, grad, g, jac, hess = (np.array(v) for v in ad(xs, p, lf, lg))
    f2, grad2 = (np.array(v) for v in el.functions["grad_f"](xs, p))
    g2, jac2 = (np.array(v) for v in el.functions["jac_g"](xs, p))
    hess2 = np.array(el.functions["hess_lag"](xs, p, lf, lg))
    for a, b in ((f, f2), (grad.ravel(), grad2.ravel()), (g, g2), (jac, jac2), (hess, hess2)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    # the slacks: weight in the gradient, the rows' signs in the Jacobian
    assert grad2.ravel()[2:].tolist() == [7.0, 7.0]
    assert jac2[:, 2:].tolist() == [[-1.0, 0.0], [0.0, 1.0]]


@pytest.mark.parametrize("custom", [True, False])
def test_from_an_infeasible_start_the_elastic_phase_ends_at_the_nlp_s_optimum(custom):
    """Exact penalty: from a start that violates both rows, the elastic phase drives its
    slacks to zero and the NLP's solve from there is the optimum a feasible start reaches."""
    built = toy(disc, [-np.inf, 0.2], [1.0, 0.2], [2.0, 2.0], custom)
    ref = solve_nlp(toy(disc, [-np.inf, 0.2], [1.0, 0.2], [0.1, -0.1], custom), QUIET, (), "relax")
    assert ref.success
    res = elastic.recover(built, QUIET, "relax", quiet())
    assert res.success and res.elastic
    assert res.elastic[-1]["max_slack"] <= elastic.SLACK_GATE and not res.elastic[-1]["slack_left"]
    assert res.elastic[-1]["rows"] == 2
    np.testing.assert_allclose(res.x, ref.x, atol=1e-6)
    assert res.iterations == sum(e["iterations"] for e in res.elastic) + res.stages[-1]["iterations"]


def test_rows_that_cannot_be_met_end_in_a_failure_that_says_the_elastic_phase_left_them():
    """Inside the unit disc with x0 >= 2: no weight drives the slacks to zero; the
    SolverError keeps IPOPT's status of the first solve and names the phase's slack."""
    built = toy(lambda x: [x[0] ** 2 + x[1] ** 2, x[0]], [-np.inf, 2.0], [1.0, np.inf], [0.0, 0.0])
    with pytest.raises(SolverError) as err:
        solve(built, QUIET, (), "relax", "toy")
    res = err.value.result
    assert err.value.status in elastic.ELASTIC_STATUSES and not res.success
    assert len(res.elastic) == len(elastic.ELASTIC_WEIGHTS)
    assert res.elastic[-1]["max_slack"] > 0.1
    assert "an elastic phase from the start" in str(err.value) and "left a slack" in str(err.value)
    # its point is the elastic phase's (the least violation the penalty allows), with the
    # NLP's own cost and violation there, and every solve's iterations
    x = res.x
    assert res.inf_pr == pytest.approx(max(np.sum(x**2) - 1.0, 2.0 - x[0]), rel=1e-6)
    assert res.cost == pytest.approx((x[0] - 2) ** 2 + (x[1] - 1) ** 2, rel=1e-9)
    assert res.iterations == res.stages[0]["iterations"] + sum(e["iterations"] for e in res.elastic)
    assert f"after {res.iterations} iterations in all" in str(err.value)


def test_without_elastic_the_infeasible_solve_fails_at_once():
    built = toy(lambda x: [x[0] ** 2 + x[1] ** 2, x[0]], [-np.inf, 2.0], [1.0, np.inf], [0.0, 0.0])
    with pytest.raises(SolverError) as err:
        solve(built, QUIET, (), "relax", "toy", elastic="off")
    assert not err.value.result.elastic and "elastic" not in str(err.value)


def test_first_runs_the_elastic_phase_in_place_of_the_first_solve():
    built = toy(disc, [-np.inf, 0.2], [1.0, 0.2], [2.0, 2.0])
    ref = solve(built, QUIET, (), "relax", "toy", elastic="off")
    res = solve(built, QUIET, (), "relax", "toy", elastic="first")
    assert not ref.elastic and res.elastic
    np.testing.assert_allclose(res.x, ref.x, atol=1e-6)
    # a start that violates no row has nothing to relax: one plain solve
    feasible = toy(disc, [-np.inf, 0.2], [1.0, 0.2], [0.1, -0.1])
    assert elastic.recover(feasible, QUIET, "relax", quiet()) is None
    assert not solve(feasible, QUIET, (), "relax", "toy", elastic="first").elastic


def cubic(x):
    """x0^3 - 3 x0 - 3 = 0: one root, x0 = 2.1038; its violation has a local minimum at x0 = -1."""
    return [x[0] ** 3 - 3 * x[0] - 3]


def test_where_ipopt_s_restoration_ends_infeasible_the_elastic_phase_finds_the_feasible_optimum():
    """From x0 = -1.5 IPOPT's restoration phase climbs the row's violation to its local
    minimum at x0 = -1 and stops with Infeasible_Problem_Detected; the elastic phase starts
    feasible, the cost carries it past that point, and it ends at the root, where the NLP's
    optimum lies (the only feasible x0)."""
    built = toy(cubic, [0.0], [0.0], [-1.5, 0.0], target=(3.0, 0.0), scale=10.0)
    with pytest.raises(SolverError) as err:
        solve(built, QUIET, (), "relax", "toy", elastic="off")
    assert err.value.status == "Infeasible_Problem_Detected"
    assert err.value.result.x[0] == pytest.approx(-1.0, abs=1e-3)
    res = solve(built, QUIET, (), "relax", "toy")
    assert res.success and res.elastic and res.elastic[-1]["max_slack"] <= elastic.DEFAULT_VIOLATION_TOL
    root = max(np.roots([1.0, 0.0, -3.0, -3.0]).real)
    assert res.x[0] == pytest.approx(root, abs=1e-6) and res.x[1] == pytest.approx(0.0, abs=1e-6)


def test_a_failed_continuation_stage_is_mended_at_its_value_and_the_continuation_goes_on():
    """The cubic's stage at relax 0.5 ends infeasible; the elastic phase runs at 0.5 and the
    continuation goes on from its point to the NLP's own value 0: every stage is in the result."""
    built = toy(cubic, [0.0], [0.0], [-1.5, 0.0], target=(3.0, 0.0), scale=10.0)
    res = solve(built, QUIET, (0.5,), "relax", "toy")
    assert res.success and res.elastic
    assert [st["relax"] for st in res.stages] == [0.5, 0.5, 0.0]
    assert res.stages[0]["return_status"] == "Infeasible_Problem_Detected"
    root = max(np.roots([1.0, 0.0, -3.0, -3.0]).real)
    assert res.x[0] == pytest.approx(root, abs=1e-6)


def test_first_falls_back_to_the_plain_solve_when_the_elastic_phase_fails():
    built = toy(lambda x: [x[0] ** 2 + x[1] ** 2, x[0]], [-np.inf, 2.0], [1.0, np.inf], [0.0, 0.0])
    with pytest.raises(SolverError) as err:
        solve(built, QUIET, (), "relax", "toy", elastic="first")
    res = err.value.result
    # IPOPT's status of the plain solve, not one the elastic phase made up
    assert err.value.status == "Infeasible_Problem_Detected" != elastic.ELASTIC_STATUS
    assert len(res.elastic) == len(elastic.ELASTIC_WEIGHTS) and res.elastic[-1]["slack_left"]
    assert res.iterations == res.stages[-1]["iterations"] + sum(e["iterations"] for e in res.elastic)


def test_the_elastic_derivatives_of_a_planner_s_nlp_wrap_its_compiled_ones():
    """ptp-3phase's NLP on a small mesh (compiled point functions behind memos): the elastic
    functions at (x, s) are the NLP's plus the slacks' linear terms, and consistent with
    finite differences."""
    problem = load_problem("ptp-3phase")
    robot = problem.load_robot()
    settings = ArmSettings(intervals=(2, 3, 2), substeps=1)
    ws = rns_plan(problem, robot, Options(), "rns-3phase")
    built = make_builder(problem, robot, settings, ws, _collision_model(problem, robot)).build(settings.intervals)
    x0 = built.bounds["x0"]
    rows, signs, viol = elastic.violated_rows(built, x0, 1e-6)
    assert len(rows) > 0  # the warm start's RK4 rows at least
    el = elastic.elastic_nlp(built, rows, signs, 10.0, x0, viol)
    nx, ng, p = len(x0), built.nlp["g"].numel(), built.bounds["p"]
    xs = el.bounds["x0"]
    f, grad = (np.array(v).ravel() for v in built.functions["grad_f"](x0, p))
    g, jac = built.functions["jac_g"](x0, p)
    fe, grad_e = (np.array(v).ravel() for v in el.functions["grad_f"](xs, p))
    ge, jac_e = el.functions["jac_g"](xs, p)
    assert fe[0] == pytest.approx(f[0] + 10.0 * viol.sum(), rel=1e-12)
    np.testing.assert_array_equal(grad_e[:nx], grad)
    np.testing.assert_array_equal(grad_e[nx:], 10.0)
    shifted = np.array(g).ravel()
    shifted[rows] += signs * viol
    np.testing.assert_allclose(np.array(ge).ravel(), shifted, rtol=0, atol=1e-12)
    # the start is feasible in the relaxed rows: each sits on the bound it violated
    bound = np.where(signs > 0, built.bounds["lbg"][rows], built.bounds["ubg"][rows])
    np.testing.assert_allclose(np.array(ge).ravel()[rows], bound, atol=1e-9)
    jac_e = np.array(ca.densify(jac_e))
    np.testing.assert_array_equal(jac_e[:, :nx], np.array(ca.densify(jac)))
    expected = np.zeros((ng, len(rows)))
    expected[rows, np.arange(len(rows))] = signs
    np.testing.assert_array_equal(jac_e[:, nx:], expected)
    uncurved = np.array(["torque limit" in lab for lab in built.labels])
    _check_derivatives(el.functions, el.bounds, ng, uncurved)


def test_first_is_for_a_plan_s_first_solve_only():
    """A finer mesh and a limit repair start from an optimum: "first" falls back there."""
    first, off = ArmSettings(elastic="first"), ArmSettings(elastic="off")
    assert (elastic.elastic_mode(first, True), elastic.elastic_mode(first, False)) == ("first", "fallback")
    assert elastic.elastic_mode(off, False) == "off" and elastic.elastic_mode(ArmSettings(), True) == "fallback"


def test_the_run_s_ipopt_pairs_go_over_the_elastic_solves_options(monkeypatch):
    """A user's ``--ipopt bound_push=...`` reaches the elastic solves as well as the NLP's
    solve after them (each over the options the phase sets itself)."""
    seen = []

    def spy(built, ipopt, *args, **kwargs):
        seen.append(dict(ipopt))
        return solve_nlp(built, ipopt, *args, **kwargs)

    monkeypatch.setattr(elastic, "solve_nlp", spy)
    built = toy(disc, [-np.inf, 0.2], [1.0, 0.2], [2.0, 2.0])
    res = elastic.recover(built, QUIET, "relax", quiet(), user_ipopt=(("bound_push", 0.01),))
    assert res.success and len(seen) == len(res.elastic) + 1
    assert all(opts["bound_push"] == 0.01 for opts in seen)
    assert all(opts["bound_frac"] == elastic.ELASTIC_IPOPT["bound_frac"] for opts in seen)
