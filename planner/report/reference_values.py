"""Which values of a record a reference entry regresses, and with which tolerance.

The optimal cost, the deviations, energies and RW torque, the problem's scalar extra
metrics and the validity block's numbers, each with a relative tolerance that depends on
the kind of run (:func:`tolerance`) and an absolute floor that depends on the unit.
"""

from __future__ import annotations

import re

from planner.planners.nlp.pointtopoint import END_TOL_RAD
from planner.report.paper import metric_value
from planner.report.reference import RefValue

# metrics whose value is noise, not a result, or restates a regressed one: never regressed.
# max_reactionless_residual and the NLP's switch_mismatch_rad, rl_integration_defect_rad and
# rl_control_correction_rad_s (its reactionless controls' landing) are round-off or
# integration error (1e-15..1e-4; the planners' own tests bound them); argmin_q can jump
# between symmetric, equal minima of a sweep on round-off. nlp-reactionless's
# landing_defect_rad and landing_steps are the Newton residual and step count of its
# landing, which stops anywhere below endpoint.LANDING_TOL_RAD.
# max_rotation_deg and final_rotation_deg are functions of the same base_quat samples as
# max_dev_deg and final_dev_deg, which are regressed: a change of the plan shows there, and
# the angle's own code is checked against scipy (tests/test_saved_records.py).
_SKIP_METRICS = frozenset(
    {
        "max_rotation_deg",
        "final_rotation_deg",
        "max_reactionless_residual",
        "switch_mismatch_rad",
        "rl_integration_defect_rad",
        "rl_control_correction_rad_s",
        "argmin_q",
        "landing_defect_rad",
        "landing_steps",
    }
)

# an NLP plan's end error to q_f: the landed controls integrated at the record's step, so an
# iterate's; every value below the end tolerance is the same result
_ITERATE_FLOORS = {"final_joint_error_rad": (END_TOL_RAD, "rad", "any end error below the planner's end tolerance")}

# the validity block's numbers that are regressed (the violations follow from them)
_VALIDITY_VALUES = (
    "min_clearance_m",
    "joint_limit_margin_rad",
    "max_rate_ratio",
    "max_accel_ratio",
    "max_torque_ratio",
    "max_rw_torque_ratio",
    "max_rw_speed_ratio",
)

# absolute floors by metric name (first match): below these a difference has no physical meaning
_FLOORS = (
    (r"_deg$", 1e-6, "deg", "attitudes below 1e-6 deg are round-off of a reactionless motion"),
    (r"(ratio|reduction)$", 1e-9, "", "a dimensionless ratio; 1e-9 is round-off"),
    (r"^T_", 1e-9, "J", "energies below 1e-9 J (J s) are round-off"),
    (r"torque", 1e-9, "N m", "torques below 1e-9 N m are round-off (zero in free-floating mode)"),
    (r"_rad$", 1e-9, "rad", "angles below 1e-9 rad are round-off"),
    (r"_mm$", 1e-6, "mm", "lengths below 1e-6 mm are round-off"),
    (r"saturated_s$", 2e-3, "s", "a saturated time counts 1 ms control steps: one step either way is 1e-3 s"),
    (r"clearance_m$", 1e-5, "m", "coal's GJK stops at a 1e-6 m tolerance (and warm-starts between calls)"),
    (r"", 1e-9, "", "values below 1e-9 are round-off"),
)


def _iterations(record: dict) -> int:
    return int(record.get("solver", {}).get("iterations") or 0)


def tolerance(record: dict, path: str) -> tuple[float, float, str]:
    """(rtol, atol, one-line reason) of a regressed value.

    Counts must match exactly. Runs of an iterative solver (IPOPT: ``solver.iterations``
    > 0) get rtol 1e-4 on the cost and 1e-3 on metrics: another platform's BLAS may stop
    at a neighbouring iterate. Every other run (closed-form laws, grid sweeps: fixed
    steps, no iteration) is reproducible to round-off: rtol 1e-6. The absolute floor
    depends on the unit (``_FLOORS``).
    """
    if isinstance(_raw(record, path), int):
        return 0.0, 0.0, "a count: must match exactly"
    atol, unit, why = _floor(path, _iterations(record) > 0)
    floor = f"floor {atol:g}{' ' + unit if unit else ''}: {why}"
    kind = record.get("solver", {}).get("return_status") or "run"
    if _iterations(record) > 0:
        rtol = 1e-4 if path == "solver.cost" else 1e-3
        return (
            rtol,
            atol,
            f"iterative optimum ({kind}); another platform may stop at a neighbouring iterate: rtol {rtol:g}; {floor}",
        )
    return (
        1e-6,
        atol,
        f"deterministic {kind} computation (fixed steps, no iteration): round-off only, rtol 1e-6; {floor}",
    )


def _floor(path: str, iterative: bool) -> tuple[float, str, str]:
    key = path.split(".")[-1].split("[")[0]
    if iterative and key in _ITERATE_FLOORS:
        return _ITERATE_FLOORS[key]
    for pattern, atol, unit, why in _FLOORS:
        if re.search(pattern, key):
            return atol, unit, why
    raise AssertionError("unreachable: the last floor matches everything")


def values_of(record: dict) -> list[RefValue]:
    """The regressed values of a record, with tolerances and reasons.

    The optimal cost (``solver.cost``), the deviations, energies and RW torque, every
    scalar extra metric of the problem (C_err means, energy ratios, ...) and the validity
    block's clearance, margin and ratios.
    """
    paths = []
    if metric_value(record, "solver.cost") is not None:
        paths.append("solver.cost")
    for key, val in record.get("metrics", {}).items():
        if key in _SKIP_METRICS:
            continue
        if isinstance(val, list) and 0 < len(val) <= 3 and all(isinstance(x, (int, float)) for x in val):
            paths += [f"metrics.{key}[{i}]" for i in range(len(val))]
        elif isinstance(val, (int, float)) and not isinstance(val, bool):
            paths.append(f"metrics.{key}")
    paths += [f"validity.{key}" for key in _VALIDITY_VALUES if key in (record.get("validity") or {})]
    out = []
    for path in paths:
        value = metric_value(record, path)
        if value is None:
            continue
        rtol, atol, reason = tolerance(record, path)
        out.append(RefValue(path, value, rtol, atol, reason))
    return out


def _raw(record: dict, path: str):
    key = path.split("[")[0].split(".")
    node = record
    for part in key:
        node = node[part]
    return node[int(path.split("[")[1][:-1])] if "[" in path else node
