"""A failed IPOPT solve said in one line: its status, the most violated row group, and
what the user can change about it."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from planner.errors import SolverError
from planner.planners.nlp.solver import at_value

# the row groups (their labels contain the key) and what a user changes when one stays
# violated; the first key found in a label wins
ROW_ADVICE = (
    (
        "clearance",
        "start from a collision-free plan, bound the collision geometry tighter ([nlp] flat_ends = true, "
        "and tight_base = true on a box base), or lower [limits] clearance_m",
    ),
    ("torque limit", "lengthen [params] durations, or raise [limits] effort"),
    ("acceleration limit", "lengthen [params] durations, or raise [limits] acceleration"),
    ("angle limit", "move q_i or q_f away from the joint limits, or widen [limits] lower/upper"),
    ("singularity guard", "lower [nlp] min_singular_value, or move q_i/q_f away from singular configurations"),
    ("wheel", "raise [limits] wheel torque/speed, or plan without --wheels"),
    ("configuration", "check q_i and q_f against the limits and the warm start"),
)
STATUS_ADVICE = {
    "Maximum_Iterations_Exceeded": "raise [nlp.ipopt] max_iter (or --ipopt max_iter=N)",
    "Maximum_WallTime_Exceeded": "raise or drop --ipopt max_wall_time",
    "Maximum_CpuTime_Exceeded": "raise or drop --ipopt max_cpu_time",
}
DYNAMICS_ADVICE = "raise [nlp.ipopt] max_iter, or refine the mesh ([nlp] intervals)"
# [rad] a switch mismatch beyond this is no longer round-off of the RK4 steps: the
# conventional phases' blends then move the executed plan visibly off the NLP's optimum
SWITCH_MISMATCH_RAD = 0.01


def invalid_advice(record: dict) -> str:
    """What to change about an NLP plan that is not physically valid, read off its record's
    metrics ('' when nothing NLP-specific explains it): a reactionless phase whose exact
    integration lands more than :data:`SWITCH_MISMATCH_RAD` from the NLP's RK4 states
    (its control's landing, :mod:`planner.planners.nlp.readback`, did not reach them)
    leaves the difference to the conventional phases' blends, which the NLP never saw."""
    mismatch = record.get("metrics", {}).get("switch_mismatch_rad")
    if not isinstance(mismatch, (int, float)) or not mismatch > SWITCH_MISMATCH_RAD:
        return ""
    return (
        f"its reactionless phases, integrated exactly, land {mismatch:.3g} rad from the NLP's RK4 states "
        "even with their controls landed, and "
        "the conventional phases' blends carry the difference: raise [nlp] substeps (or intervals)"
    )


def row_values(nlp: dict, bounds: dict, x: np.ndarray) -> np.ndarray:
    """g at ``x`` (and the parameters ``bounds['p']``), (ng,)."""
    return np.array(ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])(x, bounds["p"])).ravel()


def violations(nlp: dict, bounds: dict, x: np.ndarray) -> np.ndarray:
    """Per row of g, how far ``x`` lies outside its bounds (0 within)."""
    g = row_values(nlp, bounds, x)
    return np.maximum(np.maximum(bounds["lbg"] - g, g - bounds["ubg"]), 0.0)


def worst_violation(nlp: dict, bounds: dict, labels, x: np.ndarray) -> tuple[str, str]:
    """The most violated constraint group at ``x``: (its label, how far and which of its
    rows), or ('', 'no constraint violated').

    nlp, bounds : as :meth:`planner.planners.nlp.problem.NLPProblem.assemble` returns them;
    labels : one per row of g.
    """
    viol = violations(nlp, bounds, x)
    if not viol.size or viol.max() <= 0.0:
        return "", "no constraint violated"
    k = int(np.argmax(viol))
    rows = [i for i, lab in enumerate(labels) if lab == labels[k]]
    return labels[
        k
    ], f"most violated: {labels[k] or 'unlabelled'} by {viol[k]:.3g} (row {rows.index(k)} of {len(rows)})"


def advice(status: str, label: str) -> str:
    """What to change after a solve that stopped with IPOPT ``status``, ``label`` the most
    violated row group's label ('' when none is violated)."""
    if status in STATUS_ADVICE:
        return STATUS_ADVICE[status]
    for key, text in ROW_ADVICE:
        if key in label:
            return text
    return DYNAMICS_ADVICE


def best_x(res) -> np.ndarray:
    """The iterate a failed solve ``res`` (a SolveResult) is shown by: the best one IPOPT
    visited (:class:`~planner.planners.nlp.monitor.BestIterate`), else its last."""
    return res.best.x if res.best is not None and res.best.x is not None else res.x


def elastic_text(entries) -> str:
    """What an elastic phase (its ``elastic`` entries, see
    :func:`planner.planners.nlp.elastic.recover`) did: '' without one."""
    if not entries:
        return ""
    last = entries[-1]
    ran = f"; an elastic phase from the start ({len(entries)} weight(s) up to {last['weight']:g} on {last['rows']} violated rows)"
    if last["slack_left"]:
        return f"{ran} left a slack of {last['max_slack']:.3g} ({last['return_status']})"
    return f"{ran} met the rows, and the NLP's solve from its point stopped"


def solver_error(name: str, built, res, parameter: str) -> SolverError:
    """The SolverError of a failed solve ``res`` of ``built`` (see
    :func:`planner.planners.nlp.fullarm.solve`): IPOPT's status, iterations, primal
    infeasibility, the most violated row group at its best iterate (:func:`best_x`), and
    what to change; its ``result`` is ``res``."""
    stage = res.stages[-1]
    staged = at_value(built, parameter, stage[parameter])
    label, worst = worst_violation(built.nlp, staged.bounds, built.labels, best_x(res))
    at = (
        f"at its best iterate (iteration {res.best.iteration}),"
        if res.best is not None and res.best.x is not None
        else "there"
    )
    count = f"{res.iterations} iterations in all" if res.elastic else f"{stage['iterations']} iterations"
    exc = SolverError(
        f"{name} ({parameter} {stage[parameter]:g}, {built.clearance_rows} clearance rows): IPOPT "
        f"stopped with {res.status} after {count} (primal infeasibility "
        f"{res.inf_pr:.3g}; {at} {worst}{elastic_text(res.elastic)}; to change: {advice(res.status, label)})",
        res.status,
    )
    exc.result = res
    return exc


def best_result(res):
    """``res`` (a failed SolveResult) at its best iterate: x, cost and primal infeasibility
    (the largest bound violation of g, unscaled) of that iterate; its dual infeasibility is
    not known there (NaN)."""
    if res.best is None or res.best.x is None:
        return res
    return dataclasses.replace(res, x=res.best.x, cost=res.best.cost, inf_pr=res.best.violation, inf_du=float("nan"))
