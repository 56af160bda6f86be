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
:data:`SLACK_GATE`; the NLP itself is then solved from that point.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.planners.nlp.failure import row_values, violations
from planner.planners.nlp.monitor import Monitor
from planner.planners.nlp.repair import WARM_IPOPT, warm_ipopt
from planner.planners.nlp.solver import SolveResult, at_value, solve_nlp

# the statuses after which the elastic phase runs: IPOPT's restoration phase ended at a
# point it could not make feasible
ELASTIC_STATUSES = frozenset({"Infeasible_Problem_Detected", "Restoration_Failed"})
# penalty weights rho tried in turn, each from the last one's optimum (in the units of the
# cost per unit of row violation)
ELASTIC_WEIGHTS = (1e1, 1e3, 1e5)
DEFAULT_VIOLATION_TOL = 1e-4  # IPOPT's constr_viol_tol default: rows violated beyond it get a slack
# a largest slack within this ends the phase: the NLP's own solve from that point closes
# the rest (an interior point leaves slacks of about mu / (rho - |lambda|), not zero)
SLACK_GATE = 1e-4
# the elastic solves keep their start's slacks: IPOPT's default push of 1e-2 into the
# bounds' interior would move every slack smaller than that, and its row off its bound
ELASTIC_IPOPT = {key: WARM_IPOPT[key] for key in ("bound_push", "bound_frac")}
ELASTIC_STATUS = "Elastic_Slack_Left"  # a failure of an elastic phase run without a solve before it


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
    """One ``elastic`` entry of a solve: the weight, the rows relaxed, IPOPT's result, the
    largest slack left and whether it is beyond :data:`SLACK_GATE`."""
    slack = float(np.max(res.x[nx:], initial=0.0))
    return {
        "weight": weight,
        "rows": int(len(rows)),
        "iterations": res.iterations,
        "return_status": res.status,
        "max_slack": slack,
        "slack_left": slack > SLACK_GATE,
    }


def _cost(built, x: np.ndarray) -> float:
    """The NLP's cost at ``x`` (its own f, not the elastic one)."""
    return float(ca.Function("f", [built.nlp["x"], built.nlp["p"]], [built.nlp["f"]])(x, built.bounds["p"]))


@dataclass(frozen=True)
class Phase:
    """What an elastic phase ran: per weight an entry (see :func:`_entry`), the summed
    iterations and IPOPT time, the last point's x (nx,) and the largest slack left there."""

    entries: tuple[dict, ...]
    iterations: int
    time_s: float
    x: np.ndarray
    slack: float
    last: SolveResult


def elastic_phase(
    built, ipopt: dict, parameter: str, monitor: Monitor, why: str = "", user_ipopt: tuple = ()
) -> Phase | None:
    """The elastic solves of ``built`` from its start, the weights of :data:`ELASTIC_WEIGHTS`
    in turn until the largest slack is within :data:`SLACK_GATE` or IPOPT does not solve
    one; None when the start violates no row by more than IPOPT's ``constr_viol_tol``.
    ``why`` starts the progress note; ``user_ipopt``, the run's ``--ipopt`` pairs, go over
    :data:`ELASTIC_IPOPT` as over ``ipopt``."""
    x = np.asarray(built.bounds["x0"], dtype=float)
    rows, signs, s = violated_rows(built, x, float(ipopt.get("constr_viol_tol", DEFAULT_VIOLATION_TOL)))
    if not len(rows):
        return None
    monitor.note(f"{why}an elastic phase from the start, which violates {len(rows)} rows by up to {s.max():.3g}")
    entries, iterations, time_s = [], 0, 0.0
    for weight in ELASTIC_WEIGHTS:
        monitor.note(f"elastic phase, weight {weight:g}")
        el = elastic_nlp(built, rows, signs, weight, x, s)
        res = solve_nlp(el, {**ipopt, **ELASTIC_IPOPT, **dict(user_ipopt)}, (), parameter, monitor)
        entries.append(_entry(res, weight, el.nx, rows))
        iterations, time_s = iterations + res.iterations, time_s + res.ipopt_time_s
        x, s = res.x[: el.nx], res.x[el.nx :]
        if not res.success or entries[-1]["max_slack"] <= SLACK_GATE:
            break
    return Phase(tuple(entries), iterations, time_s, x, entries[-1]["max_slack"], res)


def recover(
    built,
    ipopt: dict,
    parameter: str,
    monitor: Monitor,
    failed: SolveResult | None = None,
    homotopy: tuple[float, ...] = (),
    user_ipopt: tuple = (),
) -> SolveResult | None:
    """The NLP ``built`` solved by an elastic phase from its start, after the solve
    ``failed`` (of the continuation ``homotopy`` in ``parameter``) ended in one of
    :data:`ELASTIC_STATUSES`, or in its place (``failed`` None); None when the start
    violates no row (the elastic phase has nothing to relax).

    The phase runs at the parameter value of the stage that failed (the NLP's own without
    ``failed``); from its point the continuation goes on from that stage, warm
    (:func:`planner.planners.nlp.repair.warm_ipopt`; ``user_ipopt``: the run's ``--ipopt``
    pairs, over its options). ``ipopt``'s iteration and time limits hold for each solve.

    Returns the last solve's SolveResult, with every solve's iterations and time summed
    (``failed``'s included), ``failed``'s stages before its own, and ``elastic``: per
    elastic solve its weight, rows, iterations, status and largest slack left. When the
    slacks stay (beyond :data:`SLACK_GATE`) or IPOPT does not solve an elastic solve, the
    result is a failure at the less violated of the elastic phase's last point and
    ``failed``'s best iterate, with the NLP's cost and largest row violation there and
    ``failed``'s status (:data:`ELASTIC_STATUS` without one)."""
    values = (*homotopy, float(built.bounds["p"][list(built.param_names).index(parameter)]))
    k = len(failed.stages) - 1 if failed is not None else len(homotopy)
    staged = at_value(built, parameter, values[k])
    why = f"IPOPT stopped with {failed.status}: " if failed is not None else ""
    phase = elastic_phase(staged, ipopt, parameter, monitor, why, user_ipopt)
    if phase is None:
        return None
    before = failed.stages if failed is not None else ()
    spent = (
        phase.iterations + (failed.iterations if failed else 0),
        phase.time_s + (failed.ipopt_time_s if failed else 0.0),
    )
    if phase.slack > SLACK_GATE or not phase.last.success:
        return _left(staged, phase, failed, before, spent)
    monitor.note("the NLP from the elastic phase's point")
    start = dataclasses.replace(built, bounds={**built.bounds, "x0": phase.x})
    res = solve_nlp(start, warm_ipopt(ipopt, user_ipopt), values[k:-1], parameter, monitor)
    return dataclasses.replace(
        res,
        iterations=spent[0] + res.iterations,
        ipopt_time_s=spent[1] + res.ipopt_time_s,
        stages=(*before, *res.stages),
        elastic=phase.entries,
    )


def _left(staged, phase: Phase, failed: SolveResult | None, before: tuple, spent: tuple[int, float]) -> SolveResult:
    """The failure of an elastic phase that left slacks (see :func:`recover`; ``before``:
    ``failed``'s stages, ``spent``: the iterations and time of every solve)."""
    x, viol = phase.x, float(violations(staged.nlp, staged.bounds, phase.x).max())
    if failed is not None and failed.best is not None and failed.best.x is not None and failed.best.violation < viol:
        x, viol = failed.best.x, failed.best.violation
    return dataclasses.replace(
        phase.last,
        x=x,
        cost=_cost(staged, x),
        success=False,
        status=failed.status if failed is not None else ELASTIC_STATUS,
        inf_pr=viol,
        inf_du=float("nan"),
        best=None,
        iterations=spent[0],
        ipopt_time_s=spent[1],
        stages=(*before, *phase.last.stages),
        elastic=phase.entries,
    )


def elastic_mode(settings, first_solve: bool) -> str:
    """The elastic mode of a solve: ``[nlp] elastic``, but "first" only for a plan's first
    solve (a finer mesh or a limit repair starts from an optimum, where an elastic phase
    would relax the rows it tightened on purpose; those fall back as "fallback")."""
    return "fallback" if settings.elastic == "first" and not first_solve else settings.elastic
