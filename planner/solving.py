"""Solving a problem: one planner on one problem, its record with the validity block.

:func:`solve` is what ``planner solve``, the report, the suite and the reference run.
"""

from __future__ import annotations

import dataclasses
import time

from planner.errors import PlannerError, SolverError
from planner.info import missing_limits_warning
from planner.ipopt_options import check_pairs
from planner.model.collision import CollisionModel
from planner.model.trajectory import step_count
from planner.model.validity import ANALYSIS_MODE, check, not_applicable, not_checked
from planner.options import Options
from planner.planners.kinds import carries_momentum, picked_text
from planner.planners.running import check_finite, run_planner
from planner.problems import load_problem
from planner.record import check_sampled
from planner.registry import ANALYSES, DRIFTING, check_applicable, check_kind, get_planner


def check_steps(problem, options: Options) -> None:
    """Refuse a motion whose simulation would exceed ``MAX_SIM_STEPS`` steps of ``options.dt``,
    or with a phase too short for its record's samples (:func:`planner.record.check_sampled`)."""
    total = getattr(problem.params, "total_time", None)
    if total is None:
        return
    key = "durations" if hasattr(problem.params, "durations") else "duration"
    try:
        step_count(total, options.dt)
    except PlannerError as exc:
        raise PlannerError(f"{problem.path}.params.{key}: {exc}") from None
    durations = getattr(problem.params, key)
    check_sampled(list(durations) if key == "durations" else [durations], options.dt, f"{problem.path}.params.{key}")


def check_wheels(problem, robot, options: Options) -> None:
    """Refuse RW mode (``--wheels``) on a robot without reaction wheels, before any planner runs."""
    if options.wheels and robot.nr == 0:
        raise PlannerError(f"--wheels: RW mode needs reaction wheels; {problem.name}'s robot {robot.name} has none")


def limits_warning(problem, robot, planners, options: Options) -> str | None:
    """The warning line of a solve whose validity check cannot make every check
    (:func:`planner.info.missing_limits_warning`).

    Parameters
    ----------
    problem : planner.problems.Problem
    robot : planner.model.robot.Robot
        The problem's robot.
    planners : sequence of str
        The planners to run; None is returned when every one is an analysis (no
        trajectory to check).
    options : Options
        ``wheels``: the wheel checks count.

    Returns
    -------
    str or None
    """
    if all(name in ANALYSES for name in planners):
        return None
    limits = problem.resolved_limits(robot)
    missing = not_checked(limits, robot, options.wheels, CollisionModel(robot, limits.exclude_pairs))
    return missing_limits_warning(str(problem.path), missing, robot)


def check_momentum(problem, name: str, options: Options) -> None:
    """Refuse an initial angular momentum (``[params] momentum``) where it is not modelled:
    a planner outside :data:`planner.registry.DRIFTING`, or RW mode (``--wheels``)."""
    if not carries_momentum(problem.params):
        return
    key = f"{problem.path}.params.momentum"
    if name not in DRIFTING:
        raise PlannerError(
            f"{key}: planner '{name}' plans at zero angular momentum; expected momentum = [0, 0, 0] or one of "
            f"{', '.join(sorted(DRIFTING))}"
        )
    if options.wheels:
        raise PlannerError(
            f"{key}: --wheels: RW mode's wheels (eq. 26) hold a base that carries no momentum; expected "
            "free-floating mode (no --wheels) or momentum = [0, 0, 0]"
        )


def check_planner(problem, name: str, options: Options):
    """The planner ``name`` (a function) if it applies to ``problem`` and takes every given
    option; PlannerError naming the valid ones otherwise."""
    fn = get_planner(name)
    if name not in problem.planners:
        raise PlannerError(
            f"planner '{name}' does not apply to problem '{problem.name}'; applicable: {', '.join(problem.planners)}"
        )
    check_kind(name, problem.kind, str(problem.path))
    check_applicable(name, options)
    check_momentum(problem, name, options)
    return fn


def solve(problem, planner: str | None = None, options: Options | None = None, warn=None) -> dict:
    """Run one planner on a problem and return its record.

    ``warn``: called with :func:`limits_warning`'s line, once the problem, planner and
    options are accepted and before the planner runs, when the plan's validity check
    cannot make every check, and with :func:`picked_line`'s when the planner picked a
    fold angle or durations the problem left out (None: neither).

    ``solver.solve_time_s`` is the wall time of the whole planner call (planning and
    re-simulation), the same span for every planner. The record's ``validity`` block is
    computed afterwards from its samples alone (:func:`planner.model.validity.check`).
    A SolverError may carry ``record``: the failed solve's best iterate (``solver.success``
    False), finished the same way.
    """
    options = options or Options()
    prob = problem if not isinstance(problem, str) else load_problem(problem)
    name = planner or prob.default_planner
    fn = check_planner(prob, name, options)
    options = dataclasses.replace(options, ipopt=check_pairs(options.ipopt))
    check_steps(prob, options)
    robot = prob.load_robot()
    check_wheels(prob, robot, options)
    if warn is not None and (line := limits_warning(prob, robot, [name], options)):
        warn(line)
    start = time.perf_counter()
    try:
        record = run_planner(fn, prob, robot, options, str(prob.path), name)
    except SolverError as exc:  # the best iterate's record, if the planner made one, is checked too
        if exc.record is not None:
            try:
                check_finite(exc.record, str(prob.path), name)
                exc.record = _finished(exc.record, prob, robot, options, start)
            except Exception:  # noqa: BLE001 (the record is an extra: the SolverError says what failed)
                exc.record = None
        raise
    if warn is not None and (line := picked_line(prob, record)):
        warn(line)
    return _finished(record, prob, robot, options, start)


def picked_line(problem, record: dict) -> str | None:
    """The line saying what ``record``'s planner picked for ``problem`` where its file left
    the fold angle or the durations out (:func:`planner.planners.kinds.picked_text`); None if nothing."""
    text = picked_text(record.get("metrics", {}))
    return f"planner: {problem.path}: {text}" if text else None


def _finished(record: dict, prob, robot, options: Options, start: float) -> dict:
    """``record`` with its solve time (since ``start``), validity block and run options."""
    record["solver"]["solve_time_s"] = time.perf_counter() - start
    if record.get("mode") == ANALYSIS_MODE:
        record.setdefault("validity", not_applicable())
    else:
        record["validity"] = check(record, robot, prob.resolved_limits(robot))
    record.setdefault("options", {"wheels": options.wheels, "objective": options.objective, "grid": options.grid})
    return record
