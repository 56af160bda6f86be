"""The report's pages: ``DIR/index.html`` (a section per problem: tables, figures, 3D view)
and ``DIR/summary.md`` (the summary table per problem), from the rows of
:mod:`planner.report.rows`.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

from planner.record import relative_path, write_text_atomic
from planner.report.grid import reduced_grid, sweep_shape
from planner.report.rows import (
    claim_rows,
    figure_caption,
    main_rows,
    motion_tables,
    other_metrics,
    row_tables,
    summary_rows,
)
from planner.report.sections import Section
from planner.report.tables import table_notes
from planner.report.views import summary_links, view_html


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
        notes = table_notes([run.record for run in s.runs if run.record])
        parts += [f"<p class='note'>{html.escape(n)}</p>" for n in notes]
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
