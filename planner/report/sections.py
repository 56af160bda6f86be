"""The report's run plan: a Section per problem, holding a Run per (problem, planner), and
running them: a record cached under an unchanged key (:mod:`planner.report.cache`) is
reused, the others are solved on several cores (:mod:`planner.report.pool`).
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from pathlib import Path

from planner.record import read_record, write_record
from planner.registry import RW_FROM_FREE_FLOATING, restrict
from planner.report.cache import cache_key, cached_record, record_path
from planner.report.grid import run_options
from planner.report.pool import Outcome, solve_all
from planner.report.reference import load_entries, variant_of


@dataclass
class Run:
    """One (problem, planner) run of a report; ``wheels``: in RW mode (the problem's ``rw_planners``)."""

    problem: object
    planner: str
    record: dict | None = None
    error: str | None = None
    cached: bool = False
    wall_s: float = 0.0
    wheels: bool = False

    @property
    def label(self) -> str:
        """The run's name in tables and logs: the planner, ``+ wheels`` in RW mode."""
        return f"{self.planner} + wheels" if self.wheels else self.planner

    @property
    def stem(self) -> str:
        """The run's record file name without the problem and suffix."""
        return f"{self.planner}__rw" if self.wheels else self.planner


@dataclass
class Section:
    """One problem of a report: its runs, figures and notes."""

    problem: object
    runs: list[Run] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    written: list[Path] = field(default_factory=list)
    view: Path | None = None  # DIR/views/PROBLEM.html (planner.report.views)

    def records(self) -> dict[str, dict]:
        """The free-floating runs' records by planner (figures, the paper's numbers)."""
        return {r.planner: r.record for r in self.runs if r.record is not None and not r.wheels}


def plan_sections(problems, full: bool = False) -> list[Section]:
    """A Section per problem: a Run per planner of ``planners``, then one in RW mode per planner
    of ``rw_planners``; without ``full``, none of ``full_only`` (the section's note says so)."""
    sections = []
    for p in problems:
        skip = () if full else p.full_only
        runs = [Run(p, name) for name in p.planners if name not in skip]
        runs += [Run(p, name, wheels=True) for name in p.rw_planners if name not in skip]
        notes = [left_out_note(p, skip)] if skip else []
        sections.append(Section(p, runs, notes=notes))
    return sections


def left_out_note(problem, planners) -> str:
    """The note of a section whose ``planners`` the report left out (``full_only``)."""
    names = ", ".join(f"`{n}`" for n in planners)
    return (
        f"Left out: {names} (solves of tens of minutes); `planner report --full` runs them, "
        f"`planner solve {problem.name} --planner {planners[0]}` one of them."
    )


def log(progress: bool, text: str) -> None:
    """Print one progress line on stderr when ``progress``."""
    if progress:
        print(text, file=sys.stderr, flush=True)


def _store(run: Run, outcome: Outcome, options, key: str, out: Path, progress: bool) -> None:
    """Keep a solved run's record (written, then read back in its JSON form) or its error."""
    path = record_path(out, run.problem.name, run.stem)
    run.wall_s = outcome.wall_s
    if outcome.record is None:
        run.error = outcome.error
        path.unlink(missing_ok=True)  # no stale record of an earlier run stands in for it
        if progress and outcome.trace:  # a bug: show where
            print(outcome.trace, file=sys.stderr, end="")
        return
    rec = outcome.record
    rec["report"] = {"cache_key": key, "options": dataclasses.asdict(options) | {"progress": None}}
    write_record(rec, path, "report record")
    run.record = read_record(path)  # the JSON form (NaN -> None), as a cached run sees it


def run_all(sections: list[Section], full: bool, progress: bool, code: str, out: Path) -> None:
    """Every run of the report: cached records reused, the others solved (on several cores)."""
    total = sum(len(s.runs) for s in sections)
    jobs, costs, pending, waits = [], [], [], {}
    # the reference's solve times order the work (the longest first); unknown runs last
    expected = {(e.problem, e.planner, e.variant): e.solve_time_s for e in load_entries()}
    for i, (s, run) in enumerate(((sec, r) for sec in sections for r in sec.runs), start=1):
        options = dataclasses.replace(restrict(run_options(s.problem, full, progress), run.planner), wheels=run.wheels)
        key = cache_key(s.problem, run.planner, options, code)
        cached = cached_record(record_path(out, s.problem.name, run.stem), key)
        if cached is not None:
            run.record, run.cached = cached, True
            log(progress, f"[{i}/{total}] {s.problem.name} / {run.label}: cached")
            continue
        log(progress, f"[{i}/{total}] {s.problem.name} / {run.label} ...")
        job = (str(s.problem.path), run.planner, options)
        if run.planner in RW_FROM_FREE_FLOATING and run.wheels:
            job = _with_free_floating_plan(s, run, job, pending, waits, len(jobs))
        jobs.append(job)
        costs.append(expected.get((s.problem.name, run.planner, variant_of(options.wheels, options.grid)), 0.0))
        pending.append((i, s, run, options, key))

    def done(k: int, outcome: Outcome) -> None:
        i, s, run, options, key = pending[k]
        _store(run, outcome, options, key, out, progress)
        what = f"FAILED: {run.error}" if run.error else "solved"
        log(progress, f"[{i}/{total}] {s.problem.name} / {run.label}: {what} ({run.wall_s:.2f} s)")

    solve_all(jobs, costs, done, waits=waits)


def _with_free_floating_plan(section: Section, run: Run, job: tuple, pending: list, waits: dict, index: int):
    """The job of an RW run whose plan starts from the free-floating run's
    (:data:`planner.registry.RW_FROM_FREE_FLOATING`): given that run's record when it is
    cached; else, when that run is one of the ``pending`` (per job: its index in the log,
    section, run, options and key), job ``index`` waits for it (``waits``, :func:`solve_all`)
    and then gets its record, or solves the free-floating plan itself when it failed. The
    record's cache key is that of the run without it: the plan is the same either way."""
    free = next(r for r in section.runs if r.planner == run.planner and not r.wheels)
    path, planner, options = job

    def given(_outcome=None) -> tuple:
        if free.record is None:
            return job
        return path, planner, dataclasses.replace(options, free_floating_plan=free.record)

    if free.record is None:
        prerequisite = next((k for k, p in enumerate(pending) if p[2] is free), None)
        if prerequisite is not None:
            waits[index] = (prerequisite, given)
    return given()
