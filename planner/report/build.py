"""``planner report``: every named problem with every applicable planner, as HTML and Markdown.

Output (``DIR``, default ``results/report/``)::

    index.html          a section per problem: comparison table (paper column), paper claims, figures
    summary.md          per problem: planners x (max/final deviation, T_sum, T_max, solve time) + paper
                        (both begin with a table per motion q_i -> q_f that several problems plan,
                        their plans side by side: planner.report.motion)
    records/*.json      one record per (problem, planner), with the cache key under "report"
    figures/PROBLEM/    PNG figures
    views/PROBLEM.html  3D view of every planner with a trajectory (planner.report.views), one file each

A record is reused when its cache key is unchanged (:mod:`planner.report.cache`: problem
name, planner, options, the bytes of the problem's input files and of every
``planner/**/*.py``, so any code change reruns everything; a change to one problem file
reruns that problem). Figures of a problem are redrawn only when one of its records
changed (:mod:`planner.report.figures`). The runs are planned and solved by
:mod:`planner.report.sections`, the pages written by :mod:`planner.report.render`.

A failed run (or failed figures) is shown in its table row; the whole report is still
written, then :class:`planner.errors.PlannerError` names what failed (CLI exit status 2).
"""

from __future__ import annotations

import json
import os
import time
from datetime import UTC, datetime
from pathlib import Path

from planner.errors import PlannerError
from planner.problems import list_problems, load_problem
from planner.record import refuse_protected, write_text_atomic
from planner.report.cache import record_path, source_hash
from planner.report.figures import section_figures
from planner.report.files import RECORDS_MANIFEST, check_places, read_manifest, remove_stale_tmp
from planner.report.grid import FULL_POINTS_LIMIT, REDUCED_GRID
from planner.report.render import write_html, write_summary
from planner.report.sections import Section, log, plan_sections, run_all
from planner.report.views import FAILED_NOTE as VIEW_FAILED
from planner.report.views import section_view


def run_report(out: Path, full: bool = False, progress: bool = True, *, problems=None) -> list[Section]:
    """Run every named problem with every applicable planner and write the report.

    Parameters
    ----------
    out : Path
        Output directory (created); records are cached there between runs.
    full : bool
        Run sweeps on the problem's own grid (6.25e6 configurations for the 4-DoF sweep),
        and the problems' ``full_only`` planners; otherwise sweeps above
        ``FULL_POINTS_LIMIT`` points run on ``REDUCED_GRID`` per joint and the ``full_only``
        planners are left out (the header and their sections say so).
    progress : bool
        One line per run on stderr, and the planners' own progress bars.
    problems : list of str or Path, optional
        Problem names or TOML paths; default every problem under ``problems/``.

    Returns
    -------
    list of Section
        Per problem, its runs (records or errors) and figures.

    Raises
    ------
    PlannerError
        After writing the whole report, when a run failed (each failure is in its table row).
    """
    out = _output_dir(Path(out))
    start = time.perf_counter()
    code = source_hash()
    names = list(problems) if problems is not None else list_problems()
    if not names:
        raise PlannerError("no problems to report: problems/ holds no *.toml")
    loaded = [load_problem(n) for n in names]
    for p in loaded:  # before any work: an RW run needs wheels
        if p.rw_planners and p.load_robot().nr == 0:
            raise PlannerError(f"{p.path}.rw_planners: robot {p.robot} has no reaction wheels; expected no RW runs")
    check_places(out, [p.name for p in loaded])
    remove_stale_tmp(out, [p.name for p in loaded])
    sections = plan_sections(loaded, full)
    total = sum(len(s.runs) for s in sections)
    try:
        run_all(sections, full, progress, code, out)
    finally:  # a report stopped half way (Ctrl-C, SIGTERM) lists the records it wrote: a later one may prune them
        _list_records(out, sections)
    for s in sections:
        section_figures(s, out, progress)
        s.view = section_view(s, out, progress)
    _prune(out, sections)
    wall = time.perf_counter() - start
    solved = sum(1 for s in sections for r in s.runs if r.record is not None and not r.cached)
    cached = sum(1 for s in sections for r in s.runs if r.cached)
    failed = [f"{s.problem.name}/{r.label}" for s in sections for r in s.runs if r.error]
    failed += [f"{s.problem.name} (figures)" for s in sections if any(n.startswith("figures failed") for n in s.notes)]
    failed += [f"{s.problem.name} (3D view)" for s in sections if any(n.startswith(VIEW_FAILED) for n in s.notes)]
    header = [
        f"Generated {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} in {wall:.1f} s: "
        f"{total} runs ({solved} solved, {cached} reused from the cache, {len(failed)} failed{': ' + ', '.join(failed) if failed else ''}).",
        "Sweeps: "
        + (
            "full grids (--full)."
            if full
            else f"grids above {FULL_POINTS_LIMIT:.0e} points reduced to {REDUCED_GRID} per joint; `planner report --full` for the paper's grids."
        ),
        *left_out(loaded, full),
        "Deviation: ZYX Euler angles of R(0)^T R(t), roll/pitch/yaw (of R_d(t)^T R(t), R_d the drift, where the system carries momentum). T_sum, T_max: eqs. (24)-(25). solve time: wall time of the planner call.",
    ]
    write_html(sections, out, header, full)
    write_summary(sections, out, header, full)
    log(progress, f"report: {out / 'index.html'}, {out / 'summary.md'} ({wall:.1f} s)")
    if failed:
        raise PlannerError(f"report written to {out}, but {len(failed)} part(s) failed: {', '.join(failed)}")
    return sections


def left_out(problems, full: bool) -> list[str]:
    """The header line naming the runs a report without ``full`` left out (``full_only``)."""
    runs = [f"{p.name}/{n}" for p in problems for n in p.full_only]
    if full or not runs:
        return []
    return [f"Left out (solves of tens of minutes): {', '.join(runs)}; `planner report --full` runs them."]


def _output_dir(out: Path) -> Path:
    """The report directory, created; one PlannerError line when it cannot be."""
    if (out.is_symlink() or out.exists()) and not out.is_dir():
        raise PlannerError(f"report --out {out}: exists and is not a directory")
    refuse_protected(out, "report --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PlannerError(f"report --out {out}: cannot create the directory: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise PlannerError(f"report --out {out}: the directory is not writable")
    return out


def _record_names(out: Path, sections: list[Section]) -> set[str]:
    """The file names of every run's record in ``out/records``, and of the runs a report
    without --full leaves out (``full_only``): an earlier --full report's records of those
    (tens of minutes of solving each) stay."""
    every = plan_sections([s.problem for s in sections], full=True)
    return {record_path(out, s.problem.name, r.stem).name for s in every for r in s.runs}


def _list_records(out: Path, sections: list[Section]) -> None:
    """Add the records of ``sections`` that exist to ``records/RECORDS_MANIFEST`` (none removed)."""
    records = out / "records"
    listed = read_manifest(records / RECORDS_MANIFEST, "records", ".json")[1]
    ours = sorted(set(listed) | {n for n in _record_names(out, sections) if (records / n).is_file()})
    if records.is_dir() and ours != sorted(listed):
        write_text_atomic(records / RECORDS_MANIFEST, json.dumps({"records": ours}), "report manifest")


def _prune(out: Path, sections: list[Section]) -> None:
    """Remove records and figures the report wrote earlier that are no longer part of it.

    Only files the report itself wrote are removed: records listed in
    ``records/RECORDS_MANIFEST`` and figures listed in a problem's figure manifest.
    """
    records = out / "records"
    manifest = records / RECORDS_MANIFEST
    keep = _record_names(out, sections)
    listed = read_manifest(manifest, "records", ".json")[1]
    for name in set(listed) - keep:
        path = records / name
        if path.is_file() and not path.is_symlink():
            path.unlink()
    ours = sorted(n for n in keep if (records / n).is_file())
    if records.is_dir() and ours != sorted(listed):
        write_text_atomic(manifest, json.dumps({"records": ours}), "report manifest")
    for s in sections:
        figs = {f.resolve() for f in s.figures}
        for png in s.written:
            if png.is_file() and not png.is_symlink() and png.resolve() not in figs:
                png.unlink()
