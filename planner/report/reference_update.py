"""Writing the regression reference: the runs it holds, their solves and ``planner reference update``.

:func:`update_reference` is the only writer of ``results/reference/`` (the format in
:mod:`planner.report.reference`).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from planner import solving
from planner.errors import PlannerError
from planner.options import Options
from planner.problems import list_problems, load_problem
from planner.record import write_text_atomic
from planner.report.grid import reduced_grid
from planner.report.reference import REFERENCE_DIR, Entry, entry_toml, file_name, variant_of
from planner.report.reference_values import values_of

# an entry whose solve took longer than this at update time is marked slow (CI skips it)
SLOW_S = 10.0
# a solve longer than this is not re-run for a warm time: compiling the robot functions
# (about 77 s per robot, measured) is then a small part of it, and the re-run doubles a long update
REPEAT_MAX_S = 600.0


def entry_options(options: dict, progress: bool = False):
    """The :class:`planner.options.Options` of a stored ``[options]`` table."""
    return Options(
        wheels=bool(options.get("wheels", False)),
        objective=options.get("objective"),
        grid=options.get("grid"),
        progress=progress,
    )


def solve_entry(entry: Entry, problem=None, progress: bool = False) -> dict:
    """A fresh solve of the run behind ``entry``; ``problem`` overrides the named problem (tests)."""
    return solving.solve(
        problem if problem is not None else entry.problem, entry.planner, entry_options(entry.options, progress)
    )


def planned_runs() -> list[tuple[str, str, str, dict]]:
    """Every run the reference holds: (problem, planner, variant, options), over the registry.

    One run per (problem, planner) with the problem's own settings, and one in RW mode
    (variant ``wheels``) per planner of the problem's ``rw_planners``; a problem whose full
    sweep is large (see :func:`planner.report.grid.reduced_grid`) gets a second, reduced-grid
    run, so that CI checks the sweep code on a grid it can afford.
    """

    runs = []
    for name in list_problems():
        prob = load_problem(name)
        grid = reduced_grid(prob)
        for planner in prob.planners:
            runs.append((name, planner, "", {}))
            if grid is not None:
                runs.append((name, planner, variant_of(grid=grid), {"grid": grid}))
        runs += [(name, planner, variant_of(wheels=True), {"wheels": True}) for planner in prob.rw_planners]
    return runs


def make_entry(problem: str, planner: str, variant: str, options: dict, record: dict) -> Entry:
    """An entry from a fresh record."""
    solve_time = float(record["solver"]["solve_time_s"])
    return Entry(problem, planner, variant, options, solve_time > SLOW_S, solve_time, tuple(values_of(record)))


def warm_solve(problem: str, planner: str, options) -> dict:
    """A solve whose ``solver.solve_time_s`` is a warm one: decides whether the entry is slow.

    The first solve on an empty compile cache also compiles the robot functions (tens of
    seconds for the NLP planners); when it took longer than ``SLOW_S`` (and not longer than
    ``REPEAT_MAX_S``), the run is repeated, now warm, and the second record (same values,
    warm time) is returned.
    """
    record = solving.solve(problem, planner, options)
    if SLOW_S < float(record["solver"]["solve_time_s"]) <= REPEAT_MAX_S:
        record = solving.solve(problem, planner, options)
    return record


def _selected(run, only) -> bool:
    if not only:
        return True
    problem, planner, variant, _ = run
    ids = {problem, f"{problem}/{planner}", f"{problem}/{planner}[{variant}]" if variant else f"{problem}/{planner}"}
    return any(o in ids for o in only)


def update_reference(only: list[str] | None = None, progress: bool = True, directory: Path | None = None) -> list[Path]:
    """Re-solve and rewrite the reference entries (the only writer of ``results/reference/``).

    Parameters
    ----------
    only : list of str, optional
        Entries to update, each ``problem``, ``problem/planner`` or ``problem/planner[variant]``;
        None or empty: every entry, and files of runs that no longer exist are removed.
    progress : bool
        One line per run on stderr (and the planners' own progress bars).
    directory : Path, optional
        Where to write (default ``results/reference/``).

    Returns
    -------
    list of Path
        The files written.
    """
    directory = Path(directory or REFERENCE_DIR)
    planned = planned_runs()
    if only is not None and not only:
        raise PlannerError("reference update --only: expected at least one problem/planner entry")
    for entry in only or ():  # a misspelt entry would silently leave its run out
        if not any(_selected(r, [entry]) for r in planned):
            raise PlannerError(f"reference update --only {entry}: matches no (problem, planner) run")
    runs = [r for r in planned if _selected(r, only)]
    written = []
    start = time.perf_counter()
    for i, (problem, planner, variant, options) in enumerate(runs, 1):
        label = f"{problem}/{planner}" + (f"[{variant}]" if variant else "")
        if progress:
            print(f"[{i}/{len(runs)}] {label} ...", file=sys.stderr, flush=True)
        record = warm_solve(problem, planner, entry_options(options, progress))
        entry = make_entry(problem, planner, variant, options, record)
        path = directory / file_name(problem, planner, variant)
        write_text_atomic(path, entry_toml(entry), "reference entry")
        written.append(path)
        if progress:
            flag = " (slow)" if entry.slow else ""
            print(
                f"[{i}/{len(runs)}] {label}: {len(entry.values)} values, {entry.solve_time_s:.2f} s{flag} -> {path.name}",
                file=sys.stderr,
                flush=True,
            )
    if not only:
        for stale in set(directory.glob("*.toml")) - set(written):
            stale.unlink()
    if progress:
        print(f"reference update: {len(written)} entries in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return written
