"""The one planner registry: planner name -> plain function, and problem kinds.

A planner is ``fn(problem, robot, options) -> record`` (see :mod:`planner.record`).
Each module that contributes planners exports ``PLANNERS`` (name -> function) and
``KINDS`` (problem kind -> params dataclass); they are merged here, once.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from .errors import PlannerError
from .validity import ANALYSIS_MODE, check, not_applicable

# modules that contribute planners and problem kinds, in registry order
_MODULES = ("planner.maneuvers", "planner.analyses", "planner.nlp")


@dataclass(frozen=True)
class Options:
    """Run options shared by every planner (CLI flags).

    wheels : RW mode for conventional planners (eq. 26 holds the base)
    objective : NLP objective override ('attitude' or 'energy')
    grid : points per joint for sweeps (small runs); None: the problem's grid
    scheduler : dask.distributed scheduler address for sweeps; None: local run
    dt : simulation step [s]
    ipopt : extra IPOPT options as (key, value) pairs
    progress : show progress bars
    """

    wheels: bool = False
    objective: str | None = None
    grid: int | None = None
    scheduler: str | None = None
    dt: float = 1e-3
    ipopt: tuple = field(default_factory=tuple)
    progress: bool = False


def _collect() -> tuple[dict, dict]:
    import importlib

    planners: dict[str, Callable] = {}
    kinds: dict[str, type] = {}
    for modname in _MODULES:
        mod = importlib.import_module(modname)
        for src, dst in ((mod.PLANNERS, planners), (mod.KINDS, kinds)):
            dup = set(src) & set(dst)
            if dup:
                raise RuntimeError(f"{modname} redefines {', '.join(sorted(dup))}")
            dst.update(src)
    return planners, kinds


def planners() -> dict[str, Callable]:
    """Planner name -> function."""
    return _collect()[0]


def planner_names() -> list[str]:
    return sorted(planners())


def problem_kinds() -> dict[str, type]:
    """Problem kind -> params dataclass."""
    return _collect()[1]


def get_planner(name: str) -> Callable:
    table = planners()
    if name not in table:
        raise PlannerError(f"unknown planner '{name}'; valid planners: {', '.join(sorted(table))}")
    return table[name]


def solve(problem, planner: str | None = None, options: Options | None = None) -> dict:
    """Run one planner on a problem and return its record.

    ``solver.solve_time_s`` is the wall time of the whole planner call (planning and
    re-simulation), the same span for every planner. The record's ``validity`` block is
    computed afterwards from its samples alone (:func:`planner.validity.check`).
    """
    from .problems import load_problem

    options = options or Options()
    prob = problem if not isinstance(problem, str) else load_problem(problem)
    name = planner or prob.default_planner
    fn = get_planner(name)
    if name not in prob.planners:
        raise PlannerError(
            f"planner '{name}' does not apply to problem '{prob.name}'; applicable: {', '.join(prob.planners)}"
        )
    robot = prob.load_robot()
    start = time.perf_counter()
    record = fn(prob, robot, options)
    record["solver"]["solve_time_s"] = time.perf_counter() - start
    if record.get("mode") == ANALYSIS_MODE:
        record.setdefault("validity", not_applicable())
    else:
        record["validity"] = check(record, robot, prob.resolved_limits(robot))
    record.setdefault("options", {"wheels": options.wheels, "objective": options.objective, "grid": options.grid})
    return record
