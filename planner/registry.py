"""The one planner registry: planner name -> plain function, and problem kinds.

A planner is ``fn(problem, robot, options) -> record`` (see :mod:`planner.record`).
Each module that contributes planners exports ``PLANNERS`` (name -> function) and
``KINDS`` (problem kind -> params dataclass); they are merged here, once.
``APPLICABLE`` says which run options (``--wheels``, ``--objective``, ``--grid``,
``--scheduler``, ``--ipopt``, ``--warm-start``) each planner takes; :func:`solve` refuses any other.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planner.errors import PlannerError
from planner.ipopt_options import check_pairs
from planner.model.simulate import MAX_SIM_STEPS
from planner.model.validity import ANALYSIS_MODE, check, not_applicable

# modules that contribute planners and problem kinds, in registry order
_MODULES = (
    "planner.planners.maneuvers",
    "planner.analysis.analyses",
    "planner.analysis.energy_compare",
    "planner.planners.nlp.fullarm",
    "planner.planners.nlp.pointtopoint",
)

# run options (Options fields set by CLI flags) and their flags
FLAGS = {
    "wheels": "--wheels",
    "objective": "--objective",
    "grid": "--grid",
    "scheduler": "--scheduler",
    "ipopt": "--ipopt",
    "warm_start": "--warm-start",
}
_NLP = frozenset({"objective", "ipopt"})
_SWEEP = frozenset({"grid", "scheduler"})
_RW = frozenset({"wheels"})  # RW mode: eq. (26) for the trajectory planners, planned wheels for the NLP
# the run options each planner takes; any other one given is refused (not ignored)
APPLICABLE: dict[str, frozenset] = {
    "rns-inspection": _RW,
    "wrist-inverse-jacobian": _RW,
    "rns-3phase": _RW,
    "joint-interp": _RW,
    "inverse-jacobian": _RW,
    "transpose-jacobian": _RW,
    "rns-deploy": _RW,
    "rns-deploy-partial": _RW,
    "cerr-map": _SWEEP,
    "cerr-param-variation": _SWEEP,
    "energy-compare": frozenset(),
    "nlp-3phase": _NLP | _RW,  # --wheels: the wheel torques as decision variables (planner.planners.nlp.wheels)
    "nlp-deploy": _NLP | _RW,
    # one objective (motion); no wheels to plan: the base stays at rest; --warm-start: a plan of
    # the same motion (planner.planners.nlp.retime)
    "nlp-reactionless": frozenset({"ipopt", "warm_start"}),
}

# the planners whose RW mode is eq. (26), the wheels holding the base (energy-compare's premise)
HOLDS_BASE = frozenset(name for name, taken in APPLICABLE.items() if taken == _RW)


@dataclass(frozen=True)
class Options:
    """Run options (CLI flags); a planner takes only those of ``APPLICABLE[planner]`` (plus
    ``dt`` and ``progress``): :func:`solve` refuses the others, and a non-positive ``dt``.

    wheels : RW mode for conventional planners (eq. 26 holds the base)
    objective : NLP objective override ('attitude' or 'energy')
    grid : points per joint for sweeps (small runs); None: the problem's grid
    scheduler : dask.distributed scheduler address for sweeps; None: local run
    dt : simulation step [s]
    ipopt : extra IPOPT options as (key, value) pairs
    warm_start : a result record (JSON path) whose plan the NLP starts from, re-timed
    progress : show progress bars
    """

    wheels: bool = False
    objective: str | None = None
    grid: int | None = None
    scheduler: str | None = None
    dt: float = 1e-3
    ipopt: tuple = field(default_factory=tuple)
    warm_start: str | None = None
    progress: bool = False

    def __post_init__(self):
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)) or not math.isfinite(self.dt):
            raise PlannerError(f"Options.dt: expected a finite step [s], got {self.dt!r}")
        if self.dt <= 0:
            raise PlannerError(f"Options.dt: expected a positive step [s], got {self.dt!r}")
        if self.grid is not None and (isinstance(self.grid, bool) or not isinstance(self.grid, int)):
            raise PlannerError(f"--grid: expected an integer, got {self.grid!r}")
        if self.warm_start is not None and (not isinstance(self.warm_start, str) or not self.warm_start):
            raise PlannerError(f"--warm-start: expected the path of a result record, got {self.warm_start!r}")


def given_options(options: Options) -> list[str]:
    """The run options of ``options`` that differ from their defaults (the flags given)."""
    default = Options()
    return [name for name in FLAGS if getattr(options, name) != getattr(default, name)]


def takers(option: str) -> list[str]:
    """The planners that take run option ``option``."""
    return sorted(name for name, opts in APPLICABLE.items() if option in opts)


def check_applicable(planner: str, options: Options) -> None:
    """Refuse a run option given to a planner it does not apply to (one line naming both)."""
    for name in given_options(options):
        if name not in APPLICABLE.get(planner, ()):
            raise PlannerError(
                f"planner '{planner}' does not take {FLAGS[name]} (it applies to: {', '.join(takers(name)) or 'none'})"
            )


def restrict(options: Options, planner: str) -> Options:
    """``options`` with every run option that does not apply to ``planner`` reset to its default."""
    default = Options()
    keep = APPLICABLE.get(planner, frozenset())
    return dataclasses.replace(options, **{n: getattr(default, n) for n in FLAGS if n not in keep})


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
    if set(planners) != set(APPLICABLE):
        raise RuntimeError(f"registry.APPLICABLE and the planners differ: {sorted(set(planners) ^ set(APPLICABLE))}")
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


def check_steps(problem, options: Options) -> None:
    """Refuse a motion whose simulation would exceed ``MAX_SIM_STEPS`` steps of ``options.dt``."""
    total = getattr(problem.params, "total_time", None)
    if total is None or total / options.dt <= MAX_SIM_STEPS:
        return
    key = "durations" if hasattr(problem.params, "durations") else "duration"
    raise PlannerError(
        f"{problem.path}.params.{key}: {total:g} s at a {options.dt:g} s step is {total / options.dt:.3g} "
        f"simulation steps, over the limit of {MAX_SIM_STEPS:.0e} (planner.model.simulate.MAX_SIM_STEPS)"
    )


TRAJECTORY_KEYS = ("q", "qdot", "base_quat", "wheel_rate")


def check_finite(record: dict, where: str, name: str) -> None:
    """Refuse a plan that diverged (an overflow from, e.g., a huge gain or angle): the first
    non-finite sample of ``name``'s record, ``where`` naming the problem, instead of a record
    of NaNs reported as a success. Records without samples (analyses) have nothing to check."""
    t = np.asarray(record.get("t") or (), dtype=float)
    for key in (k for k in TRAJECTORY_KEYS if k in record and len(t)):
        bad = ~np.isfinite(np.asarray(record[key], dtype=float).reshape(len(t), -1)).all(axis=1)
        if bad.any():
            raise PlannerError(
                f"{where}: {name} diverged: {key} is not finite from t = {t[np.argmax(bad)]:.3f} s; expected "
                "parameters that keep the motion finite (check the gains, angles and durations in [params])"
            )


def run_planner(fn: Callable, problem, robot, options: Options, where: str, name: str) -> dict:
    """``fn(problem, robot, options)``, refused by :func:`check_finite` if it diverged (numpy's
    overflow warnings, which would only precede that one line, are silenced)."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        record = fn(problem, robot, options)
    check_finite(record, where, name)
    return record


def solve(problem, planner: str | None = None, options: Options | None = None) -> dict:
    """Run one planner on a problem and return its record.

    ``solver.solve_time_s`` is the wall time of the whole planner call (planning and
    re-simulation), the same span for every planner. The record's ``validity`` block is
    computed afterwards from its samples alone (:func:`planner.model.validity.check`).
    """
    from planner.problems import load_problem

    options = options or Options()
    prob = problem if not isinstance(problem, str) else load_problem(problem)
    name = planner or prob.default_planner
    fn = get_planner(name)
    if name not in prob.planners:
        raise PlannerError(
            f"planner '{name}' does not apply to problem '{prob.name}'; applicable: {', '.join(prob.planners)}"
        )
    check_applicable(name, options)
    options = dataclasses.replace(options, ipopt=check_pairs(options.ipopt))
    check_steps(prob, options)
    robot = prob.load_robot()
    start = time.perf_counter()
    record = run_planner(fn, prob, robot, options, str(prob.path), name)
    record["solver"]["solve_time_s"] = time.perf_counter() - start
    if record.get("mode") == ANALYSIS_MODE:
        record.setdefault("validity", not_applicable())
    else:
        record["validity"] = check(record, robot, prob.resolved_limits(robot))
    record.setdefault("options", {"wheels": options.wheels, "objective": options.objective, "grid": options.grid})
    return record
