"""Energy comparison of paper 5.5 as a named problem: reactionless vs RW-compensated planners.

Planner (``PLANNERS``): ``energy-compare``, T_sum and T_max (eqs. 24-25) of the
reactionless planners against RW-compensated conventional planners, per condition.
Each condition is a variant of a maneuver problem (``problems/inspection.toml``,
``problems/ptp-3phase.toml``); every planner and every condition is checked before the
first plan is computed, and an error names the energy-compare file and the condition's
key (``params.inspection[2].q0``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from tqdm import tqdm

from planner.analysis.analyses import analysis_record
from planner.analysis.energy import record_energy
from planner.errors import FieldError, PlannerError
from planner.model.collision import CollisionModel
from planner.model.guards import DIV_GUARD
from planner.model.trajectory import step_count
from planner.model.validity import check, check_configuration
from planner.options import Options
from planner.planners.kinds import carries_momentum
from planner.planners.maneuvers import HOLDS_BASE, validate_params
from planner.planners.maneuvers import PLANNERS as MANEUVERS
from planner.planners.running import run_planner
from planner.record import check_sampled, relative_path

# condition tables of the energy-compare file, by task
_CONDITION_KEYS = {"inspection": "inspection", "ptp": "ptp"}


@dataclass(frozen=True)
class InspectionCondition:
    """One inspection condition: initial configuration and camera rotation (overrides of the inspection params)."""

    name: str
    q0: tuple[float, ...]
    angle: float = math.pi
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def __post_init__(self):
        if not math.hypot(*self.axis) > 0:
            raise ValueError(f"axis: expected a nonzero rotation axis, got {list(self.axis)}")


@dataclass(frozen=True)
class PTPCondition:
    """One PTP condition: initial and final configurations (overrides of the ptp params)."""

    name: str
    q_i: tuple[float, ...]
    q_f: tuple[float, ...]


@dataclass(frozen=True)
class CompareParams:
    """``energy-compare``: reactionless vs RW-compensated conventional planners (5.5).

    Each condition is a variant of ``inspection_problem`` / ``ptp_problem`` with the
    condition's fields replaced; every run is in RW mode (eq. 26 holds the base), so T
    of eq. (15) is the energy actually spent. ``*_planners`` = (reactionless,
    conventional). ``ptp_durations``: phases I, II, III [s] (the paper runs PTP over 100 s).
    """

    inspection: tuple[InspectionCondition, ...]
    ptp: tuple[PTPCondition, ...]
    inspection_problem: str = "inspection"
    ptp_problem: str = "ptp-3phase"
    inspection_planners: tuple[str, str] = ("rns-inspection", "wrist-inverse-jacobian")
    ptp_planners: tuple[str, str] = ("rns-3phase", "joint-interp")
    ptp_durations: tuple[float, float, float] = field(default=(20.0, 60.0, 20.0), metadata={"min": 1e-3})
    # the params keys that name problems: loaded with this one (planner.problems)
    SUBPROBLEMS: ClassVar[tuple[str, ...]] = ("inspection_problem", "ptp_problem")

    def __post_init__(self):
        for key in ("inspection_planners", "ptp_planners"):
            a, b = getattr(self, key)
            if a == b:  # a comparison of a planner with itself is a typo, not a result
                raise FieldError(key, f"expected two different planners (reactionless, conventional), got {a!r} twice")
        for key in _CONDITION_KEYS.values():
            names = [c.name for c in getattr(self, key)]
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:  # rows and figures are labelled by name
                raise FieldError(key, f"condition name(s) {', '.join(map(repr, twice))} used more than once")


def _run_variant(base, planner: str, overrides: dict, options):
    """Run ``planner`` on ``base`` with params fields replaced; returns (record, robot)."""
    try:
        params = dataclasses.replace(base.params, **overrides)
    except TypeError as exc:
        raise PlannerError(f"{base.path}: a condition sets a key the problem does not have: {exc}") from None
    variant = dataclasses.replace(base, params=params)
    robot = variant.load_robot()
    run_opts = Options(wheels=True, dt=options.dt, progress=False)
    record = run_planner(MANEUVERS[planner], variant, robot, run_opts, f"{base.path} (condition {overrides})", planner)
    record["validity"] = check(record, robot, variant.resolved_limits(robot))
    return record, robot


def _check_planners(problem, key: str, planners, base) -> None:
    """Every planner of ``params.<key>`` applies to ``base`` and has an RW mode; ``base``
    starts without angular momentum (RW mode holds a base that carries none)."""
    if carries_momentum(base.params):
        raise PlannerError(
            f"{base.path}.params.momentum: problem '{base.name}' starts with angular momentum; every energy-compare "
            f"run ({problem.path}) is in RW mode, whose wheels hold a base that carries none; expected [0, 0, 0]"
        )
    for i, name in enumerate(planners):
        where = f"{problem.path}.params.{key}[{i}]"
        if name not in base.planners:
            raise PlannerError(
                f"{where}: planner '{name}' does not apply to problem '{base.name}' (applicable: {', '.join(base.planners)})"
            )
        if name not in HOLDS_BASE:
            rw = [p for p in base.planners if p in HOLDS_BASE]
            raise PlannerError(
                f"{where}: planner '{name}' has no RW mode of eq. (26) (every energy-compare run holds the base "
                f"with the wheels); such planners of '{base.name}': {', '.join(rw) or 'none'}"
            )


def _check_condition(where: str, base, overrides: dict, robot, limits, cmodel) -> None:
    """One condition: its keys exist in ``base``, its configurations fit the robot, the variant validates."""
    try:
        params = dataclasses.replace(base.params, **overrides)
    except TypeError as exc:
        raise PlannerError(f"{where}: sets a key that {base.path} does not have: {exc}") from None
    except (PlannerError, ValueError) as exc:
        raise PlannerError(f"{where}: {exc}") from None
    for key, value in overrides.items():
        if key.startswith("q"):
            q = robot.check_q(value, f"{where}.{key}")
            check_configuration(robot, limits, q, f"{where}.{key}", cmodel)
    try:
        validate_params(dataclasses.replace(base, params=params), robot)
    except PlannerError as exc:
        raise PlannerError(f"{where} (a variant of {base.name}): {exc}") from None


def check_jobs(problem, jobs: list, options) -> None:
    """Check every planner and condition of an energy comparison before any plan is computed.

    Parameters
    ----------
    problem : Problem
        The energy-compare problem (its file is named in every message).
    jobs : list of tuple
        (task, base problem, planners, condition name, overrides), as built by
        :func:`run_energy_compare`, in the order of the file's condition tables.
    options : Options
        The run options (their ``dt`` sets the simulation steps).
    """
    p = problem.params
    total = float(sum(p.ptp_durations))
    try:
        step_count(total, options.dt)
    except PlannerError as exc:
        raise PlannerError(f"{problem.path}.params.ptp_durations: {exc}") from None
    check_sampled(p.ptp_durations, options.dt, f"{problem.path}.params.ptp_durations")
    _check_planners(problem, "inspection_planners", p.inspection_planners, problem.subproblems["inspection_problem"])
    _check_planners(problem, "ptp_planners", p.ptp_planners, problem.subproblems["ptp_problem"])
    models: dict = {}
    counts = dict.fromkeys(_CONDITION_KEYS, 0)
    for task, base, _, _, overrides in jobs:
        if base.path not in models:
            robot = base.load_robot()
            limits = base.resolved_limits(robot)
            models[base.path] = (robot, limits, CollisionModel(robot, limits.exclude_pairs))
        where = f"{problem.path}.params.{_CONDITION_KEYS[task]}[{counts[task]}]"
        counts[task] += 1
        _check_condition(where, base, overrides, *models[base.path])


def compare_condition(task: str, base, planners: tuple[str, str], name: str, overrides: dict, options) -> dict:
    """T_sum and T_max (eqs. 24-25, recomputed from each record's q, qdot) of one condition.

    Ratios are conventional (RW-based) over reactionless; reductions 1 - reactionless / conventional.
    T_sum/T_max are the energy with the wheels holding the base (``T_sum_wheels_hold``
    in words); ``*_T_sum_motion`` is the simulated motion's own, with the wheels as they
    are; ``*_wheels_hold`` says whether the wheel class held the base (no saturation)
    and ``*_max_dev_deg`` how far the base moved where it did not.
    """
    row = {"task": task, "name": name, "rl_planner": planners[0], "rw_planner": planners[1]}
    row["conditions"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in overrides.items()}
    for tag, planner in zip(("rl", "rw"), planners):
        rec, robot = _run_variant(base, planner, overrides, options)
        costs = record_energy(rec, robot)
        m = rec["metrics"]
        row[f"{tag}_T_sum"] = costs["T_sum"]
        row[f"{tag}_T_max"] = costs["T_max"]
        row[f"{tag}_max_rw_torque"] = m["max_rw_torque"]
        row[f"{tag}_max_reactionless_residual"] = m["max_reactionless_residual"]
        row[f"{tag}_max_dev_deg"] = m["max_dev_deg"]
        # the wheel class of the URDF / [limits]: where it cannot hold the base, the base moves
        row[f"{tag}_rw_saturated_s"] = m["rw_saturated_s"]
        row[f"{tag}_wheels_hold"] = m["rw_saturated_s"] == 0.0
        row[f"{tag}_T_sum_motion"] = m["T_sum_motion"]
        row[f"{tag}_valid"] = rec["validity"]["valid"]
        row[f"{tag}_violations"] = rec["validity"]["violations"]
        row[f"{tag}_extra"] = {k: v for k, v in m.items() if k.startswith(("camera_", "final_", "wrist_", "phase"))}
    for key in ("T_sum", "T_max"):
        row[f"{key}_ratio"] = row[f"rw_{key}"] / max(row[f"rl_{key}"], DIV_GUARD)
        row[f"{key}_reduction"] = 1.0 - row[f"rl_{key}"] / max(row[f"rw_{key}"], DIV_GUARD)
    return row


def _saturated(rows: list[dict]) -> list[str]:
    """One line per plan whose wheels saturated: condition, planner, saturated time, peak deviation."""
    return [
        f"{r['task']} {r['name']} {r[f'{tag}_planner']}: wheels saturated {r[f'{tag}_rw_saturated_s']:.2f} s, "
        f"base moved {max(abs(x) for x in r[f'{tag}_max_dev_deg']):.3f} deg"
        for r in rows
        for tag in ("rl", "rw")
        if not r[f"{tag}_wheels_hold"]
    ]


def _aggregate(rows: list[dict], task: str, kind: str) -> dict:
    """``{task}_{T_sum,T_max}_{kind}``: the worst case (minimum) over the task's conditions, and the mean."""
    sel = [r for r in rows if r["task"] == task]
    out = {}
    for key in ("T_sum", "T_max"):
        vals = np.array([r[f"{key}_{kind}"] for r in sel]) if sel else np.array([np.nan])
        out[f"{task}_{key}_{kind}"] = float(vals.min())
        out[f"{task}_{key}_{kind}_mean"] = float(vals.mean())
    return out


def run_energy_compare(problem, robot, options) -> dict:
    """``energy-compare``: Figs. 18-19, inspection and PTP, reactionless vs RW-based, per condition."""
    p = problem.params
    ins, ptp = problem.subproblems["inspection_problem"], problem.subproblems["ptp_problem"]
    jobs = [
        ("inspection", ins, p.inspection_planners, c.name, {"q0": c.q0, "angle": c.angle, "axis": c.axis})
        for c in p.inspection
    ]
    jobs += [
        ("ptp", ptp, p.ptp_planners, c.name, {"q_i": c.q_i, "q_f": c.q_f, "durations": p.ptp_durations}) for c in p.ptp
    ]
    check_jobs(problem, jobs, options)
    rows = [compare_condition(*job, options) for job in tqdm(jobs, desc="energy-compare", disable=not options.progress)]
    metrics = {"conditions": rows, "wheels_cannot_hold": _saturated(rows)}
    metrics.update(_aggregate(rows, "inspection", "ratio"))
    metrics.update(_aggregate(rows, "ptp", "reduction"))
    record = analysis_record(problem, "energy-compare", relative_path(robot.urdf), robot, metrics)
    record["validity"] = _conditions_validity(rows)
    return record


def _conditions_validity(rows: list[dict]) -> dict:
    """Validity of the energy comparison: every condition's plans, each checked on its own samples."""
    violations = [
        f"{r['name']} {r[f'{tag}_planner']}: {line}"
        for r in rows
        for tag in ("rl", "rw")
        for line in r[f"{tag}_violations"]
    ]
    return {"valid": not violations, "plans_checked": 2 * len(rows), "violations": violations}


PLANNERS = {"energy-compare": run_energy_compare}
PLANNER_KINDS = {"energy-compare": frozenset({"energy-compare"})}
KINDS = {"energy-compare": CompareParams}
