"""An elastic phase: a solve IPOPT ended infeasible, started again with the rows its start
violates made elastic and their violation driven to zero.

A warm start can violate the NLP's rows although the validity check accepts it: the NLP's
clearance rows are conservative bounds on the collision geometry, its limit rows carry
margins, and the reactionless phases' RK4 states are the warm start's samples, not its
RK4 integration. IPOPT then starts in its restoration phase, which minimises the
infeasibility alone; where that ends at a local minimum of the infeasibility it stops with
Infeasible_Problem_Detected (or Restoration_Failed). The elastic phase solves instead

    min f(x) + rho * sum(s)   s.t.   lbg <= g(x) + S s <= ubg,   s >= 0,   lbx <= x <= ubx

with one slack per row the start violates (S its sign: +1 where g lies below lbg, -1
above ubg), each started at that row's violation: the start is feasible, and the objective
keeps the plan's shape while the penalty pulls it onto the rows. With rho above the rows'
largest multiplier the l1 penalty is exact: the elastic optimum has s = 0 and is a KKT
point of the NLP. rho is raised through :data:`ELASTIC_WEIGHTS` until every slack is within
IPOPT's ``constr_viol_tol``; the NLP itself is then solved from that point.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.planners.nlp.failure import row_values, violations
from planner.planners.nlp.monitor import Monitor
from planner.planners.nlp.repair import WARM_IPOPT
from planner.planners.nlp.solver import SolveResult, solve_nlp

# the statuses after which the elastic phase runs: IPOPT's restoration phase ended at a
# point it could not make feasible
ELASTIC_STATUSES = frozenset({"Infeasible_Problem_Detected", "Restoration_Failed"})
# penalty weights rho tried in turn, each from the last one's optimum (in the units of the
# cost per unit of row violation)
ELASTIC_WEIGHTS = (1e1, 1e3, 1e5)
DEFAULT_VIOLATION_TOL = 1e-4  # IPOPT's constr_viol_tol default: a slack within it is zero


@dataclass(frozen=True)
class ElasticNLP:
    """An NLP made elastic in some of its rows (see the module docstring), shaped as
    :func:`planner.planners.nlp.solver.solve_nlp` takes it.

    nlp, bounds, functions, param_names : as those of the NLP it relaxes, over (x, s)
    nx : how many of the variables are the NLP's own (the slacks follow)
    rows : (ns,) the relaxed rows; signs : (ns,) +1 (g below lbg) or -1 (g above ubg)
    """

    nlp: dict
    bounds: dict
    functions: dict
    param_names: tuple[str, ...]
    nx: int
    rows: np.ndarray
    signs: np.ndarray


def violated_rows(built, x: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows of ``built`` that ``x`` violates by more than ``tol``: (rows, signs, violations)."""
    bounds = built.bounds
    g = row_values(built.nlp, bounds, x)
    below, above = np.asarray(bounds["lbg"]) - g, g - np.asarray(bounds["ubg"])
    rows = np.flatnonzero(np.maximum(below, above) > tol)
    signs = np.where(below[rows] > above[rows], 1.0, -1.0)
    return rows, signs, np.maximum(below, above)[rows]


def elastic_nlp(built, rows: np.ndarray, signs: np.ndarray, weight: float, x: np.ndarray, s: np.ndarray) -> ElasticNLP:
    """``built`` made elastic in ``rows`` (with ``signs``) under the l1 weight ``weight``,
    started at the NLP's variables ``x`` (nx,) and the slacks ``s`` (ns,).

    The derivative functions wrap the NLP's own (its compiled point functions and their
    exact Hessian): the slacks enter linearly, so the gradient gains ``weight``, the
    Jacobian the constant selection S and the Hessian nothing."""
    nx, ns = built.nlp["x"].numel(), len(rows)
    ng = built.nlp["g"].numel()
    sel = ca.DM(ca.Sparsity.triplet(ng, ns, [int(r) for r in rows], list(range(ns))), signs.tolist())
    xs, pm = ca.MX.sym("xs", nx + ns), ca.MX.sym("p", built.nlp["p"].numel())
    xm, sm = xs[:nx], xs[nx:]
    fun = ca.Function("nlp", [built.nlp["x"], built.nlp["p"]], [built.nlp["f"], built.nlp["g"]])
    f, g = fun(xm, pm)
    penalty = weight * ca.sum1(sm)
    nlp = {"x": xs, "p": pm, "f": f + penalty, "g": g + ca.mtimes(sel, sm)}
    functions = {}
    if built.functions:
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
        fv, grad = built.functions["grad_f"](xm, pm)
        gv, jac = built.functions["jac_g"](xm, pm)
        hess = built.functions["hess_lag"](xm, pm, lam_f, lam_g)
        ones = weight * ca.DM.ones(ns, 1)
        functions = {
            "grad_f": ca.Function("grad_f", [xs, pm], [fv + penalty, ca.vertcat(ca.vec(grad), ones)]),
            "jac_g": ca.Function("jac_g", [xs, pm], [gv + ca.mtimes(sel, sm), ca.horzcat(jac, sel)]),
            "hess_lag": ca.Function("hess_lag", [xs, pm, lam_f, lam_g], [ca.diagcat(hess, ca.DM(ca.Sparsity(ns, ns)))]),
        }
        for fn in functions.values():  # the memos of the point functions live with them
            fn._held = built.functions
    bounds = {
        **built.bounds,
        "x0": np.concatenate([x, s]),
        "lbx": np.concatenate([built.bounds["lbx"], np.zeros(ns)]),
        "ubx": np.concatenate([built.bounds["ubx"], np.full(ns, np.inf)]),
    }
    return ElasticNLP(nlp, bounds, functions, tuple(built.param_names), nx, rows, signs)


def _entry(res: SolveResult, weight: float, nx: int, rows: np.ndarray) -> dict:
    """One ``elastic`` entry of a solve: the weight, the rows relaxed, IPOPT's result and the largest slack left."""
    return {
        "weight": weight,
        "rows": int(len(rows)),
        "iterations": res.iterations,
        "return_status": res.status,
        "max_slack": float(np.max(res.x[nx:], initial=0.0)),
    }


def recover(
    built, ipopt: dict, parameter: str, monitor: Monitor, failed: SolveResult | None = None
) -> SolveResult | None:
    """The NLP ``built`` solved by an elastic phase from its start (``parameter`` at the
    NLP's own value: no continuation), after the solve ``failed`` ended in one of
    :data:`ELASTIC_STATUSES`, or in its place (``failed`` None); None when the start
    violates no row (the elastic phase has nothing to relax).

    Returns the final solve's SolveResult, with every solve's iterations and time summed
    (``failed``'s included) and ``elastic``: per elastic solve, its weight, rows,
    iterations, status and largest slack left. When IPOPT does not solve an elastic
    solve, or the last weight leaves a slack, the result is a failure at the elastic
    phase's last point (its ``inf_pr`` the NLP's largest row violation there) with that
    solve's status, or ``failed``'s (else Infeasible_Problem_Detected) when only the slacks
    are left."""
    tol = float(ipopt.get("constr_viol_tol", DEFAULT_VIOLATION_TOL))
    x = np.asarray(built.bounds["x0"], dtype=float)
    rows, signs, s = violated_rows(built, x, tol)
    if not len(rows):
        return None
    entries = []
    spent = (failed.iterations, failed.ipopt_time_s) if failed is not None else (0, 0.0)
    why = f"IPOPT stopped with {failed.status}: " if failed is not None else ""
    monitor.note(f"{why}an elastic phase from the start, which violates {len(rows)} rows by up to {s.max():.3g}")
    for weight in ELASTIC_WEIGHTS:
        monitor.note(f"elastic phase, weight {weight:g}")
        el = elastic_nlp(built, rows, signs, weight, x, s)
        res = solve_nlp(el, ipopt, (), parameter, monitor)
        entries.append(_entry(res, weight, el.nx, rows))
        spent = (spent[0] + res.iterations, spent[1] + res.ipopt_time_s)
        x, s = res.x[: el.nx], res.x[el.nx :]
        if not res.success or entries[-1]["max_slack"] <= tol:
            break
    if not res.success or entries[-1]["max_slack"] > tol:
        # no weight drove the slacks to zero: near this start the rows cannot all be met;
        # the elastic optimum is the point to show (the least violation the cost allows)
        viol = float(violations(built.nlp, built.bounds, x).max())
        status = res.status if not res.success else failed.status if failed else "Infeasible_Problem_Detected"
        return dataclasses.replace(
            res,
            x=x,
            success=False,
            status=status,
            inf_pr=viol,
            best=None,
            iterations=spent[0],
            ipopt_time_s=spent[1],
            elastic=tuple(entries),
        )
    monitor.note("the NLP from the elastic phase's optimum")
    start = dataclasses.replace(built, bounds={**built.bounds, "x0": x})
    res = solve_nlp(start, {**ipopt, **WARM_IPOPT}, (), parameter, monitor)
    return dataclasses.replace(
        res, iterations=spent[0] + res.iterations, ipopt_time_s=spent[1] + res.ipopt_time_s, elastic=tuple(entries)
    )
