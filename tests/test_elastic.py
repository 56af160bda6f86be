"""The elastic phase (planner.planners.nlp.elastic): its derivatives are those of the elastic
NLP, its optimum is the NLP's when the rows can be met (the l1 penalty is exact), and it
says so when they cannot."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

from planner.errors import SolverError
from planner.planners.nlp import elastic
from planner.planners.nlp.fullarm import solve
from planner.planners.nlp.monitor import quiet
from planner.planners.nlp.solver import solve_nlp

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
    res = elastic.recover(built, QUIET, "relax", quiet(), ref)
    assert res.success and res.elastic
    assert res.elastic[-1]["max_slack"] <= elastic.DEFAULT_VIOLATION_TOL
    assert res.elastic[-1]["rows"] == 2
    np.testing.assert_allclose(res.x, ref.x, atol=1e-6)
    assert res.iterations == ref.iterations + sum(e["iterations"] for e in res.elastic) + res.stages[-1]["iterations"]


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
    assert "an elastic phase from the start" in str(err.value)
    # its point is the elastic phase's: the least violation the penalty allows, reported as the NLP's
    assert res.inf_pr == pytest.approx(max(np.sum(res.x**2) - 1.0, 2.0 - res.x[0]), rel=1e-6)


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
