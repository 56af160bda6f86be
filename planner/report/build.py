"""``planner report``: every named problem with every applicable planner, as HTML and Markdown.

Output (``DIR``, default ``results/report/``)::

    index.html          a section per problem: comparison table (paper column), paper claims, figures
    summary.md          per problem: planners x (max/final deviation, T_sum, T_max, solve time) + paper
                        (both begin with a table per motion q_i -> q_f that several problems plan,
                        their plans side by side: planner.report.motion)
    records/*.json      one record per (problem, planner), with the cache key under "report"
    figures/PROBLEM/    PNG figures
    views/PROBLEM.html  3D view of every planner with a trajectory (planner.report.views), one file each

A record is reused when its cache key is unchanged: problem name, planner, options, the
bytes of the problem's input files (its TOML, its robot URDF and any problem or robot its
TOML names, see :func:`input_files`) and the bytes of every ``planner/**/*.py`` (so any code
change reruns everything; a change to one problem file reruns that problem). Figures of
a problem are redrawn only when one of its records changed.

A failed run (or failed figures) is shown in its table row; the whole report is still
written, then :class:`planner.errors.PlannerError` names what failed (CLI exit status 2).
"""

from __future__ import annotations

import dataclasses
import hashlib
import html
import json
import math
import os
import re
import sys
import time
import traceback
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from planner.config import read_toml
from planner.errors import PlannerError
from planner.model.robot import ROBOTS_DIR, resolve_urdf
from planner.model.validity import clearance_text, verdict
from planner.problems import PROBLEMS_DIR, list_problems, load_problem
from planner.record import read_record, relative_path, write_record, write_text_atomic
from planner.registry import restrict
from planner.report.energy_plots import plot_analysis
from planner.report.files import (
    FIGURES_MANIFEST,
    RECORDS_MANIFEST,
    STALE_TMP_S,  # noqa: F401 (report.STALE_TMP_S: its home before report_files)
    check_places,
    read_manifest,
)
from planner.report.files import remove_stale_tmp as _remove_stale_tmp
from planner.report.grid import FULL_POINTS_LIMIT, REDUCED_GRID, reduced_grid, run_options, sweep_shape
from planner.report.motion import HEAD as MOTION_HEAD
from planner.report.motion import group_title, motion_groups, motion_rows
from planner.report.paper import PaperValue, paper_values
from planner.report.plots import plot_compare
from planner.report.pool import Outcome, one_line, solve_all
from planner.report.reference import load_entries, variant_of
from planner.report.views import FAILED_NOTE as VIEW_FAILED
from planner.report.views import section_view, summary_links, view_html

PACKAGE_DIR = Path(__file__).resolve().parents[1]

_STANDARD = ("max_dev_deg", "final_dev_deg", "T_sum", "T_max", "max_rw_torque", "max_reactionless_residual")
_AXIS = ("roll", "pitch", "yaw")


# ---------------------------------------------------------------- runs and cache


def _sha256(*chunks: bytes) -> str:
    h = hashlib.sha256()
    for c in chunks:
        h.update(len(c).to_bytes(8, "little"))
        h.update(c)
    return h.hexdigest()


def source_hash() -> str:
    """Hash of every ``.py`` file under ``planner/``, subpackages included (paths and contents)."""
    files = sorted(PACKAGE_DIR.rglob("*.py"))
    return _sha256(*(c for p in files for c in (p.relative_to(PACKAGE_DIR).as_posix().encode(), p.read_bytes())))


def _strings(node):
    if isinstance(node, str):
        yield node
    elif isinstance(node, dict):
        for v in node.values():
            yield from _strings(v)
    elif isinstance(node, list):
        for v in node:
            yield from _strings(v)


def input_files(problem) -> list[Path]:
    """Files a problem's result depends on: its TOML, its robot URDF, and every file its
    TOML names in a string value: another problem (``problems/NAME.toml``, e.g. the
    maneuvers an energy comparison re-runs), a robot (``problems/robots/NAME.urdf``) or a
    path relative to the TOML."""

    files = [Path(problem.path).resolve()]
    try:
        files.append(resolve_urdf(problem.robot_path()).resolve())
    except PlannerError:
        pass  # a robot built by the planner from params: the TOML stands for it
    for text in _strings(read_toml(problem.path)):
        if not text or "\n" in text or len(text) > 200:
            continue
        for cand in (PROBLEMS_DIR / f"{text}.toml", ROBOTS_DIR / f"{text}.urdf", Path(problem.path).parent / text):
            if cand.is_file():
                files.append(cand.resolve())
    return sorted(set(files))


def input_hash(problem) -> str:
    """Hash of the problem's input files (:func:`input_files`): names and contents."""
    return _sha256(*(c for p in input_files(problem) for c in (p.name.encode(), p.read_bytes())))


def cache_key(problem, planner: str, options, code: str) -> str:
    """The key a cached record must carry to be reused (``options.progress`` excluded)."""
    opts = {k: v for k, v in dataclasses.asdict(options).items() if k != "progress"}
    blob = json.dumps([problem.name, planner, opts, input_hash(problem), code], sort_keys=True, default=str)
    return _sha256(blob.encode())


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


def _record_path(out: Path, problem: str, stem: str) -> Path:
    """A run's record file; ``stem`` is :attr:`Run.stem` (the planner, ``__rw`` in RW mode)."""
    return out / "records" / f"{problem}__{stem}.json"


def _cached(path: Path, key: str) -> dict | None:
    if not path.is_file():
        return None
    try:
        rec = read_record(path)
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or not isinstance(rec.get("report"), dict):  # [] or null: not a record
        return None
    return rec if rec["report"].get("cache_key") == key else None


def _log(progress: bool, text: str) -> None:
    if progress:
        print(text, file=sys.stderr, flush=True)


def _store(run: Run, outcome: Outcome, options, key: str, out: Path, progress: bool) -> None:
    """Keep a solved run's record (written, then read back in its JSON form) or its error."""
    path = _record_path(out, run.problem.name, run.stem)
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


def _run_all(sections: list[Section], full: bool, progress: bool, code: str, out: Path) -> None:
    """Every run of the report: cached records reused, the others solved (on several cores)."""
    total = sum(len(s.runs) for s in sections)
    jobs, costs, pending = [], [], []
    # the reference's solve times order the work (the longest first); unknown runs last
    expected = {(e.problem, e.planner, e.variant): e.solve_time_s for e in load_entries()}
    for i, (s, run) in enumerate(((sec, r) for sec in sections for r in sec.runs), start=1):
        options = dataclasses.replace(restrict(run_options(s.problem, full, progress), run.planner), wheels=run.wheels)
        key = cache_key(s.problem, run.planner, options, code)
        cached = _cached(_record_path(out, s.problem.name, run.stem), key)
        if cached is not None:
            run.record, run.cached = cached, True
            _log(progress, f"[{i}/{total}] {s.problem.name} / {run.label}: cached")
            continue
        _log(progress, f"[{i}/{total}] {s.problem.name} / {run.label} ...")
        jobs.append((str(s.problem.path), run.planner, options))
        costs.append(expected.get((s.problem.name, run.planner, variant_of(options.wheels, options.grid)), 0.0))
        pending.append((i, s, run, options, key))

    def done(k: int, outcome: Outcome) -> None:
        i, s, run, options, key = pending[k]
        _store(run, outcome, options, key, out, progress)
        what = f"FAILED: {run.error}" if run.error else "solved"
        _log(progress, f"[{i}/{total}] {s.problem.name} / {run.label}: {what} ({run.wall_s:.2f} s)")

    solve_all(jobs, costs, done)


# ---------------------------------------------------------------- figures


def _trajectory(rec: dict) -> bool:
    return len(rec.get("t") or ()) > 1 and len(rec.get("q") or ()) > 1


def plot_section(records: list[dict], problem, outdir: Path) -> list[Path]:
    """Figures of one problem.

    Records that carry a trajectory are drawn together by ``planner.report.plots.plot_compare``
    (deviation per planner, joints, coupling momentum, snapshots); records without one
    (sweeps, energy comparisons) by ``planner.report.energy_plots.plot_analysis``, one by one.
    """
    paths: list[Path] = []
    moving = [r for r in records if _trajectory(r)]
    if moving:
        paths += plot_compare(moving, problem, outdir)
    for rec in records:
        if not _trajectory(rec):
            paths += plot_analysis(rec, problem, outdir)
    return [Path(p) for p in paths]


def _figures(section: Section, out: Path, progress: bool) -> None:
    name = section.problem.name
    outdir = out / "figures" / name
    manifest = outdir / FIGURES_MANIFEST
    recs = list(section.records().values())  # the free-floating plans
    key = _sha256(*(r["report"]["cache_key"].encode() for r in recs))
    old, names = read_manifest(manifest, "files", ".png")  # plain names: a path could point anywhere
    files = [outdir / f for f in names]
    section.written = files  # figures an earlier report wrote: the only ones _prune may delete
    if old.get("key") == key and files and all(f.is_file() and not f.is_symlink() for f in files):
        section.figures = files
        return
    manifest.unlink(missing_ok=True)
    if not recs:
        return
    start = time.perf_counter()
    try:
        paths = plot_section(recs, section.problem, outdir)
    except Exception as exc:  # figures are optional to the tables: say what failed
        section.notes.append(f"figures failed: {one_line(exc)}")
        if progress and not isinstance(exc, PlannerError):  # a bug: show where
            traceback.print_exc(file=sys.stderr)
        return
    section.figures = [p for p in paths if p.suffix.lower() == ".png" and p.parent == outdir and p.is_file()]
    files = [p.name for p in section.figures]
    write_text_atomic(manifest, json.dumps({"key": key, "files": files}), "report figure manifest")
    _log(progress, f"    figures {name}: {len(section.figures)} in {time.perf_counter() - start:.1f} s")


# ---------------------------------------------------------------- tables


def _num(v, spec: str = ".4g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def _vec(v) -> str:
    if not isinstance(v, list) or not v:
        return "-"
    return " / ".join(_num(x, ".3g") for x in v)


def metric_label(path: str) -> str:
    """Readable name of a metric path: ``max_dev_deg[1]`` -> ``max pitch dev``."""
    base, _, idx = path.partition("[")
    base = base.removeprefix("metrics.")
    if base in ("max_dev_deg", "final_dev_deg") and idx:
        return f"{base.split('_')[0]} {_AXIS[int(idx[:-1])]} dev"
    return base + (f"[{idx}" if idx else "")


def _claim_text(v: PaperValue) -> str:
    if v.combine == "value":
        return f"{metric_label(v.metric)} {v.display()}"
    return f"{v.label}: {v.display()}"


def paper_column(problem, planner: str) -> str:
    """The paper's numbers that belong to one planner row ("" when the paper gives none)."""
    vals = [v for v in paper_values(problem.name) if (v.planner or problem.default_planner) == planner]
    return "; ".join(_claim_text(v) for v in vals)


def _status(run: Run) -> str:
    if run.error:
        return f"error: {run.error}"
    s = run.record.get("solver", {})
    return str(s.get("status", "-")) + (
        "" if s.get("return_status") in (None, "closed_form") else f" ({s['return_status']})"
    )


def _extras(rec: dict) -> list[tuple[str, float]]:
    """Scalar metrics beyond the standard ones (C_err means, ratios, wrist deflection, ...)."""
    out = []
    for k, v in rec.get("metrics", {}).items():
        if k in _STANDARD or isinstance(v, bool) or v is None:
            continue
        if isinstance(v, (int, float)):
            out.append((k, v))
    return out


def _cell(v) -> str | None:
    """A table cell for a scalar, a short numeric vector or a string; None for anything else."""
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, (int, float)):
        return _num(v)
    if isinstance(v, list) and 0 < len(v) <= 4 and all(isinstance(x, (int, float)) for x in v):
        return _vec(v)
    return None


def row_tables(rec: dict) -> list[tuple[str, list[str], list[list[str]]]]:
    """Tables of a record's per-item metrics: every metric that is a list of flat rows (dicts),
    such as per-condition energy figures or per-slice C_err; columns are the rows' scalar fields."""
    tables = []
    for key, val in rec.get("metrics", {}).items():
        if not (isinstance(val, list) and val and all(isinstance(r, dict) for r in val)):
            continue
        head = []
        for r in val:
            head += [k for k, v in r.items() if k not in head and _cell(v) is not None]
        if head:
            rows = [[_cell(r.get(k)) or "-" for k in head] for r in val]
            tables.append((f"{rec.get('planner', '')}: {key}", head, rows))
    return tables


def main_rows(section: Section) -> tuple[list[str], list[list[str]]]:
    """Head and rows of a problem's comparison table (strings)."""
    head = [
        "planner",
        "mode",
        "max dev r/p/y [deg]",
        "final dev r/p/y [deg]",
        "T_sum [J s]",
        "T_max [J]",
        "max RW torque [N m]",
        "RL residual",
        "cost",
        "solve time [s]",
        "status",
        "valid",
        "clearance",
        "violations",
        "other metrics",
        "paper",
    ]
    rows = []
    for run in section.runs:
        paper = "" if run.wheels else paper_column(section.problem, run.planner)
        if run.record is None:
            rows.append([run.label] + ["-"] * 9 + [_status(run), "-", "-", "", "", paper])
            continue
        v = run.record.get("validity")
        m, s = run.record.get("metrics", {}), run.record.get("solver", {})
        rows.append(
            [
                run.label,
                str(run.record.get("mode", "-")),
                _vec(m.get("max_dev_deg")),
                _vec(m.get("final_dev_deg")),
                _num(m.get("T_sum")),
                _num(m.get("T_max")),
                _num(m.get("max_rw_torque")),
                _num(m.get("max_reactionless_residual"), ".2e"),
                _num(s.get("cost")),
                _num(s.get("solve_time_s"), ".3f") + (" (cached)" if run.cached else ""),
                _status(run),
                verdict(v),
                clearance_text(v),
                "; ".join((v or {}).get("violations", [])),
                ", ".join(f"{k} {_num(x)}" for k, x in _extras(run.record)),
                paper,
            ]
        )
    return head, rows


def claim_rows(section: Section) -> tuple[list[str], list[list[str]]]:
    """Head and rows of the paper-vs-ours table of a problem."""
    head = ["paper's statement", "source", "paper", "ours", "agrees", "our plans valid"]
    rows = []
    recs = section.records()
    for v in paper_values(section.problem.name):
        ours = v.ours(recs, section.problem.default_planner)
        agrees = {True: "yes", False: "no", None: "-"}[v.holds(ours)]
        unit = f" {v.unit}" if v.unit and ours is not None else ""
        planners = (v.planner or section.problem.default_planner, *v.versus)
        rows.append([v.label, v.source, v.display(), _num(ours) + unit, agrees, _plans_valid(recs, planners)])
    return head, rows


def _plans_valid(recs: dict[str, dict], planners) -> str:
    """Validity of the plans behind one number: ``yes``, or each invalid plan with its first violation."""
    bad = []
    for name in planners:
        block = (recs.get(name) or {}).get("validity") or {}
        if block.get("valid") is False:
            bad.append(f"{name} NOT VALID: {block['violations'][0]}" + _more(block["violations"]))
    if bad:
        return "; ".join(bad)
    known = [(recs.get(n) or {}).get("validity", {}).get("valid") for n in planners]
    return "yes" if all(k is True for k in known) else "-"


def _more(lines: list[str]) -> str:
    return f" (+{len(lines) - 1} more)" if len(lines) > 1 else ""


def figure_caption(section: Section, fig: Path) -> str:
    """A figure's caption: its file name and the validity of every plan drawn in it."""
    plans = []
    for planner, rec in section.records().items():  # the plans the figures draw
        block = rec.get("validity") or {}
        if block.get("valid") is True:
            plans.append(f"{planner} valid")
        elif block.get("valid") is False:
            plans.append(f"{planner} NOT VALID ({block['violations'][0]}{_more(block['violations'])})")
    return fig.name + (f"; plans: {'; '.join(plans)}" if plans else "")


def summary_rows(section: Section) -> tuple[list[str], list[list[str]]]:
    """The summary.md table: planners x (mode, max and final deviation, T_sum, T_max, RW torque, solve time) + paper."""
    head, rows = main_rows(section)
    keep = [
        head.index(h)
        for h in head
        if h.split(" [")[0]
        in (
            "planner",
            "mode",
            "max dev r/p/y",
            "final dev r/p/y",
            "T_sum",
            "T_max",
            "max RW torque",
            "solve time",
            "status",
            "valid",
            "paper",
        )
    ]
    return [head[i] for i in keep], [[r[i] for i in keep] for r in rows]


def other_metrics(section: Section) -> list[str]:
    """Markdown list of every planner's metrics beyond the summary table's (all of them, uncut)."""
    items = [(run.label, _extras(run.record)) for run in section.runs if run.record is not None]
    lines = [f"- {name}: " + ", ".join(f"{k} {_num(x)}" for k, x in extra) for name, extra in items if extra]
    return ["Other metrics:", "", *lines, ""] if lines else []


def motion_tables(sections: list[Section]) -> list[tuple[str, list[str], list[list[str]]]]:
    """(title, head, rows) of each group of problems that plan the same motion
    (:mod:`planner.report.motion`): their plans side by side."""
    return [
        (group_title(g), list(MOTION_HEAD), [[_cell(c) or "-" for c in r] for r in motion_rows(g)])
        for g in motion_groups(sections)
    ]


def _md_table(head, rows) -> str:
    def cell(x):
        return str(x).replace("|", "\\|").replace("\n", " ") or " "

    lines = ["| " + " | ".join(map(cell, head)) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(map(cell, r)) + " |" for r in rows]
    return "\n".join(lines)


def inline_html(text: str) -> str:
    """Escaped text with Markdown code spans (`like this`) as ``<code>``."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(str(text), quote=False))


def _html_table(head, rows, cls: str) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f"<td>{inline_html(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


# ---------------------------------------------------------------- documents

_CSS = """
body{font-family:sans-serif;margin:2em;max-width:1400px}
table{border-collapse:collapse;margin:0.5em 0 1em 0;font-size:0.9em}
th,td{border:1px solid #bbb;padding:3px 6px;text-align:left;vertical-align:top}
th{background:#eee} td:last-child{color:#036}
figure{display:inline-block;margin:0.5em;vertical-align:top} figure img{max-width:640px;border:1px solid #ddd}
figcaption{font-size:0.8em;color:#555} .note{color:#a40}
"""


def section_notes(section: Section, full: bool) -> list[str]:
    """Notes shown above a problem's table: reduced sweep grid, failed figures."""
    notes = list(section.notes)
    grid = reduced_grid(section.problem)
    if grid is not None and not full:
        full_grid, dims = sweep_shape(section.problem)
        notes.insert(
            0,
            f"reduced grid: {grid} points per joint ({float(grid) ** dims:.3g} configurations) instead of "
            f"{full_grid} ({float(full_grid) ** dims:.3g}); `planner report --full` runs the paper's grid",
        )
    return notes


def write_html(sections: list[Section], out: Path, header: list[str], full: bool) -> Path:
    """DIR/index.html: a section per problem with its tables and figures."""
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>planner report</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Reactionless motion planning: planner comparison</h1>",
    ]
    parts += [f"<p>{inline_html(h)}</p>" for h in header]
    parts.append(
        "<ul>"
        + "".join(
            f"<li><a href='#{html.escape(s.problem.name)}'>{html.escape(s.problem.name)}</a></li>" for s in sections
        )
        + "</ul>"
    )
    for title, head, rows in motion_tables(sections):
        parts.append(f"<h2>{html.escape(title)}</h2>" + _html_table(head, rows, "motion"))
    for s in sections:
        p = s.problem
        parts.append(f"<section id='{html.escape(p.name)}'><h2>{html.escape(p.name)}</h2>")
        parts.append(
            f"<p>{inline_html(p.description)}<br><small>{html.escape(relative_path(p.path))}; robot {html.escape(str(p.robot))}; "
            f"default planner {html.escape(p.default_planner)}</small></p>"
        )
        parts += [f"<p class='note'>{inline_html(n)}</p>" for n in section_notes(s, full)]
        parts.append(_html_table(*main_rows(s), "compare"))
        head, rows = claim_rows(s)
        if rows:
            parts.append("<h3>The paper's numbers beside ours</h3>" + _html_table(head, rows, "paper"))
        for title, head, rows in (t for r in s.runs if r.record for t in row_tables(r.record)):
            parts.append(f"<h3>{html.escape(title)}</h3>" + _html_table(head, rows, "items"))
        for fig in s.figures:
            rel = fig.resolve().relative_to(out.resolve()).as_posix()
            parts.append(
                f"<figure><img src='{html.escape(rel)}' alt='{html.escape(fig.stem)}'>"
                f"<figcaption>{html.escape(figure_caption(s, fig))}</figcaption></figure>"
            )
        parts.append(view_html(s, out))
        parts.append("</section>")
    parts.append("</body></html>")
    return write_text_atomic(out / "index.html", "\n".join(parts), "report")


def write_summary(sections: list[Section], out: Path, header: list[str], full: bool) -> Path:
    """DIR/summary.md: per problem, the summary table, notes and the paper's statements."""
    lines = ["# Planner comparison", ""] + [f"{h}  " for h in header] + [""]
    for title, head, rows in motion_tables(sections):
        lines += [f"## {title}", "", _md_table(head, rows), ""]
    for s in sections:
        lines += [f"## {s.problem.name}", ""]
        if s.problem.description:
            lines += [s.problem.description, ""]
        lines += [f"*{n}*" for n in section_notes(s, full)]
        lines += ["", _md_table(*summary_rows(s)), ""]
        lines += other_metrics(s)
        lines += summary_links(s, out)
        for run in s.runs:
            block = (run.record or {}).get("validity") or {}
            if block.get("valid") is False:
                lines += [f"{run.label} is NOT physically valid:", ""]
                lines += [f"- {line}" for line in block["violations"]] + [""]
        head, rows = claim_rows(s)
        if rows:
            lines += ["Paper vs ours:", "", _md_table(head, rows), ""]
        for title, head, rows in (t for r in s.runs if r.record for t in row_tables(r.record)):
            lines += [f"{title}:", "", _md_table(head, rows), ""]
    return write_text_atomic(out / "summary.md", "\n".join(lines), "report")


# ---------------------------------------------------------------- entry point


def run_report(out: Path, full: bool = False, progress: bool = True, *, problems=None) -> list[Section]:
    """Run every named problem with every applicable planner and write the report.

    Parameters
    ----------
    out : Path
        Output directory (created); records are cached there between runs.
    full : bool
        Run sweeps on the problem's own grid (6.25e6 configurations for the 4-DoF sweep);
        otherwise sweeps above ``FULL_POINTS_LIMIT`` points run on ``REDUCED_GRID`` per joint.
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
    _remove_stale_tmp(out, [p.name for p in loaded])
    sections = [
        Section(p, [Run(p, name) for name in p.planners] + [Run(p, name, wheels=True) for name in p.rw_planners])
        for p in loaded
    ]
    total = sum(len(s.runs) for s in sections)
    _run_all(sections, full, progress, code, out)
    for s in sections:
        _figures(s, out, progress)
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
        "Deviation: ZYX Euler angles of R(0)^T R(t), roll/pitch/yaw. T_sum, T_max: eqs. (24)-(25). solve time: wall time of the planner call.",
    ]
    write_html(sections, out, header, full)
    write_summary(sections, out, header, full)
    _log(progress, f"report: {out / 'index.html'}, {out / 'summary.md'} ({wall:.1f} s)")
    if failed:
        raise PlannerError(f"report written to {out}, but {len(failed)} part(s) failed: {', '.join(failed)}")
    return sections


def _output_dir(out: Path) -> Path:
    """The report directory, created; one PlannerError line when it cannot be."""
    if (out.is_symlink() or out.exists()) and not out.is_dir():
        raise PlannerError(f"report --out {out}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PlannerError(f"report --out {out}: cannot create the directory: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise PlannerError(f"report --out {out}: the directory is not writable")
    return out


def _prune(out: Path, sections: list[Section]) -> None:
    """Remove records and figures the report wrote earlier that are no longer part of it.

    Only files the report itself wrote are removed: records listed in
    ``records/RECORDS_MANIFEST`` and figures listed in a problem's figure manifest.
    """
    records = out / "records"
    manifest = records / RECORDS_MANIFEST
    keep = {_record_path(out, s.problem.name, r.stem).name for s in sections for r in s.runs}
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
