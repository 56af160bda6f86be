"""IPOPT on an assembled NLP (:meth:`planner.planners.nlp.problem.NLPProblem.assemble`):
one solve, or a continuation in one NLP parameter, watched by a
:class:`~planner.planners.nlp.monitor.Monitor` (progress, log, best iterate)."""

from __future__ import annotations

import ctypes
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from planner.planners.nlp.monitor import BestIterate, Monitor, quiet
from planner.terminate import raise_if_signalled

# the BLAS that IPOPT's MUMPS calls: CasADi's own OpenBLAS, apart from NumPy's
CASADI_OPENBLAS = Path(ca.__file__).parent / "libcasadi-tp-openblas.so.0"


def single_thread_ipopt_blas() -> bool:
    """Run IPOPT's BLAS on one thread; whether CasADi's OpenBLAS was found (Linux wheels).

    With its threads an NLP's iterates, and sometimes the local optimum it ends in,
    depend on the machine's core count; one thread gives the same plan everywhere. Only
    CasADi's private OpenBLAS is set: the process's NumPy and its environment are left
    as the user has them."""
    if not CASADI_OPENBLAS.is_file():
        return False
    ctypes.CDLL(str(CASADI_OPENBLAS)).openblas_set_num_threads(1)
    return True


@dataclass(frozen=True)
class SolveResult:
    """What IPOPT returned, over every stage of a continuation (see :func:`solve_nlp`).

    x, cost, status, success, inf_pr, inf_du : of the last stage run
    iterations, ipopt_time_s : summed over the stages
    stages : per stage, the jerk weight and IPOPT's iterations, cost and status
    best : the last stage's best iterate (:class:`~planner.planners.nlp.monitor.BestIterate`):
        what a failed solve has to show
    elastic : per solve of an elastic phase (:func:`planner.planners.nlp.elastic.recover`)
        that this solve followed, or, on a failure, ended with: its weight, rows,
        iterations, status and largest slack left; () without one
    """

    x: np.ndarray
    cost: float
    status: str
    success: bool
    inf_pr: float
    inf_du: float
    iterations: int
    ipopt_time_s: float
    stages: tuple[dict, ...]
    best: BestIterate | None = None
    elastic: tuple[dict, ...] = ()


def at_value(built, parameter: str, value: float):
    """``built`` (a frozen dataclass with ``bounds`` and ``param_names``) with its NLP
    parameter ``parameter`` set to ``value`` in ``bounds['p']``."""
    p = np.array(built.bounds["p"], dtype=float)
    p[list(built.param_names).index(parameter)] = value
    return dataclasses.replace(built, bounds={**built.bounds, "p": p})


def _stage_options(ipopt: dict, k: int, stages: int) -> dict:
    """IPOPT's options for stage ``k`` of a continuation of ``stages`` stages before the problem's own."""
    opts = dict(ipopt)
    if k < stages:  # only the basin matters here: a loose tolerance
        opts.update(tol=1e-3, acceptable_tol=1e-2)
    if k:  # warm start: the previous stage's solution is close, keep the barrier small
        opts.update(warm_start_init_point="yes", mu_init=1e-5)
    return opts


def solve_nlp(
    built, ipopt: dict, homotopy: tuple[float, ...] = (), parameter: str = "w_jerk", monitor: Monitor | None = None
) -> SolveResult:
    """Solve with IPOPT (exact Hessian), after a continuation in one NLP parameter.

    Parameters
    ----------
    built : an object with ``nlp``, ``bounds``, ``functions`` (see
        :meth:`NLPProblem.assemble`) and ``param_names`` (the parameters in p's order)
    ipopt : IPOPT options
    homotopy : values of ``parameter`` solved first, in turn, each to a loose tolerance
        and from the previous stage's primal and dual solution (warm-started stages
        start at mu = 1e-5); then the problem's own value. The derivative functions are
        built once, since the value is an input.
    parameter : name of the continued parameter
    monitor : progress line and log of the solve (default: nothing shown)

    Returns
    -------
    SolveResult; it stops at the first stage IPOPT does not solve (``success`` False).
    """
    monitor = monitor if monitor is not None else quiet()
    single_thread_ipopt_blas()
    base = {"print_time": False, "record_time": True, "calc_lam_p": False, **built.functions}
    args = dict(built.bounds)
    nx, ng = built.nlp["x"].numel(), built.nlp["g"].numel() if "g" in built.nlp else 0
    # nlpsol's default bounds where none are given
    lbg, ubg = (
        np.broadcast_to(np.asarray(args.get(k, d), dtype=float), ng) for k, d in (("lbg", -np.inf), ("ubg", np.inf))
    )
    index = list(built.param_names).index(parameter)
    final = float(args["p"][index])
    stages, last, wall = [], None, 0.0
    for k, value in enumerate((*homotopy, final)):
        opts = _stage_options(ipopt, k, len(homotopy))
        best = BestIterate(lbg, ubg, float(opts.get("constr_viol_tol", 1e-4)))
        callback = best.callback(nx, ng)  # referenced here for the solve's length
        solver = ca.nlpsol(
            "nlp", "ipopt", built.nlp, {**base, "iteration_callback": callback, "ipopt": monitor.ipopt_options(opts)}
        )
        args["p"] = np.array(args["p"], dtype=float)
        args["p"][index] = value
        if len(homotopy):
            monitor.note(f"{parameter} {value:g}, stage {k + 1} of {len(homotopy) + 1}")
        with monitor.watching():
            sol = solver(**args)
        # a SIGTERM / Ctrl-C in IPOPT's iterations is no solver failure (CasADi has printed
        # its own KeyboardInterruptException warning line by then)
        raise_if_signalled()
        stats = solver.stats()
        monitor.finish(stats.get("return_status", "unknown"))
        iters = stats.get("iterations", {})
        last = (sol, stats, iters)
        wall += float(stats.get("t_wall_total", float("nan")))
        stages.append(
            {
                parameter: value,
                "iterations": int(stats.get("iter_count", 0)),
                "cost": float(sol["f"]),
                "return_status": stats.get("return_status", "unknown"),
            }
        )
        if not stats.get("success", False):
            break
        args.update(x0=sol["x"], lam_x0=sol["lam_x"], lam_g0=sol["lam_g"])
    sol, stats, iters = last
    return SolveResult(
        x=np.array(sol["x"]).ravel(),
        cost=float(sol["f"]),
        status=stats.get("return_status", "unknown"),
        success=bool(stats.get("success", False)),
        inf_pr=float(iters["inf_pr"][-1]) if iters.get("inf_pr") else float("nan"),
        inf_du=float(iters["inf_du"][-1]) if iters.get("inf_du") else float("nan"),
        iterations=sum(st["iterations"] for st in stages),
        ipopt_time_s=wall,
        stages=tuple(stages),
        best=best,
    )
