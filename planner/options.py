"""Run options: what the command-line flags of ``planner solve`` / ``planner report`` set.

Which planner takes which option is a table of :mod:`planner.registry` (``APPLICABLE``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from planner.errors import PlannerError

# run options (Options fields set by CLI flags) and their flags
FLAGS = {
    "wheels": "--wheels",
    "objective": "--objective",
    "grid": "--grid",
    "scheduler": "--scheduler",
    "ipopt": "--ipopt",
    "warm_start": "--warm-start",
    "verbose": "--verbose",
}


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
    verbose : IPOPT's own log on stderr (never on stdout)
    progress : show progress bars
    solver_progress : a progress line of each IPOPT solve on stderr (iteration, objective,
        infeasibilities, elapsed time; see :mod:`planner.planners.nlp.monitor`)
    free_floating_plan : RW mode of the NLP planners (no flag): the record of the same
        problem's free-floating run of the same planner and options, which the plan with
        wheels starts from instead of solving it again (the report passes its own run's);
        the plan is the same either way
    """

    wheels: bool = False
    objective: str | None = None
    grid: int | None = None
    scheduler: str | None = None
    dt: float = 1e-3
    ipopt: tuple = field(default_factory=tuple)
    warm_start: str | None = None
    verbose: bool = False
    progress: bool = False
    solver_progress: bool = False
    free_floating_plan: dict | None = None

    def __post_init__(self):
        if isinstance(self.dt, bool) or not isinstance(self.dt, (int, float)) or not math.isfinite(self.dt):
            raise PlannerError(f"Options.dt: expected a finite step [s], got {self.dt!r}")
        if self.dt <= 0:
            raise PlannerError(f"Options.dt: expected a positive step [s], got {self.dt!r}")
        if self.free_floating_plan is not None and not isinstance(self.free_floating_plan, dict):
            raise PlannerError(
                f"Options.free_floating_plan: expected a record (dict), got {self.free_floating_plan!r:.60}"
            )
        if self.grid is not None and (isinstance(self.grid, bool) or not isinstance(self.grid, int)):
            raise PlannerError(f"--grid: expected an integer, got {self.grid!r}")
        if self.warm_start is not None and (not isinstance(self.warm_start, str) or not self.warm_start):
            raise PlannerError(f"--warm-start: expected the path of a result record, got {self.warm_start!r}")


def given_options(options: Options) -> list[str]:
    """The run options of ``options`` that differ from their defaults (the flags given)."""
    default = Options()
    return [name for name in FLAGS if getattr(options, name) != getattr(default, name)]
