"""``planner animate``: solve planners of a problem and write their 3D view (one HTML file)."""

from __future__ import annotations

import sys
from pathlib import Path

from planner.errors import PlannerError
from planner.options import Options
from planner.problems import load_problem
from planner.record import check_output_file, refuse_protected
from planner.registry import ANALYSES
from planner.solving import check_planner, solve
from planner.view.scene import write_view

HTML_SUFFIXES = (".html", ".htm")


def check_view_out(out) -> Path:
    """``--out`` of a 3D view, refused before any work: not an .html name, or a place
    ``solve --out`` would refuse (never onto a symlink, FIFO or device; not an input)."""
    out = Path(out)
    if out.suffix.lower() not in HTML_SUFFIXES:
        raise PlannerError(f"--out {out}: expected an .html file name")
    check_output_file(out)
    refuse_protected(out, "--out")
    return out


def animate(problem, planners, out, *, wheels: bool = False, progress: bool = False) -> Path:
    """``planner animate``: solve planners of a problem and write their view to ``out``.

    Parameters
    ----------
    problem : str or Path or planner.problems.Problem
        A problem name, a TOML path or a loaded problem.
    planners : list of str or None
        Planner names, shown side by side; None or empty: the problem's default planner.
    out : str or Path
        The HTML file to write (``.html`` or ``.htm``); nothing is written when any
        step fails.
    wheels : bool
        RW mode (the wheels hold the base, eq. 26).
    progress : bool
        The planners' progress bars (only when stderr is a terminal).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    PlannerError
        Unknown problem or planner, a planner given twice, a record without a trajectory,
        a bad output path, a failed solve.
    """
    out = check_view_out(out)
    prob = problem if hasattr(problem, "planners") else load_problem(problem)
    names = list(planners or [prob.default_planner])
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise PlannerError(f"--planner {twice[0]} given more than once")
    options = Options(wheels=wheels, progress=progress and sys.stderr.isatty())
    for name in names:  # before any solve: each name, and an analysis (no motion to show)
        check_planner(prob, name, options)
        if name in ANALYSES:
            motion = [p for p in prob.planners if p not in ANALYSES]
            raise PlannerError(
                f"{prob.path}: planner '{name}' is an analysis, with no trajectory to show; "
                f"expected a motion planner of {prob.name} ({', '.join(motion) or 'it has none'})"
            )
    records = [solve(prob, name, options) for name in names]
    robot = prob.load_robot()
    title = f"{prob.name}: {', '.join(names)}" + (" (RW mode)" if wheels else "")
    return write_view(records, robot, out, title=title, limits=prob.resolved_limits(robot))
