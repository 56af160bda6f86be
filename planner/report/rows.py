"""The text of a report section's tables: cells, the comparison table's rows, the paper's
numbers beside ours, per-item metric tables, figure captions and the same-motion tables.

Every function returns strings (heads and rows); :mod:`planner.report.render` lays them out
as HTML and Markdown.
"""

from __future__ import annotations

from pathlib import Path

from planner.model.validity import clearance_text, not_checked_note, verdict
from planner.report.motion import HEAD as MOTION_HEAD
from planner.report.motion import group_title, motion_groups, motion_rows
from planner.report.paper import PaperValue, paper_values
from planner.report.sections import Run, Section
from planner.report.tables import METRIC_COLUMNS, cell, metric_cells, metric_headers, metric_keys

_STANDARD = tuple(key for key, _, _ in METRIC_COLUMNS)  # in their own columns, not "other metrics"
_AXIS = ("roll", "pitch", "yaw")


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
        return cell(v)
    if isinstance(v, list) and 0 < len(v) <= 4 and all(isinstance(x, (int, float)) for x in v):
        return cell(v)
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
    keys = metric_keys([run.record for run in section.runs if run.record])
    head = [
        "planner",
        "mode",
        *metric_headers(keys),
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
            rows.append([run.label] + ["-"] * (len(keys) + 3) + [_status(run), "-", "-", "", "", paper])
            continue
        v = run.record.get("validity")
        m, s = run.record.get("metrics", {}), run.record.get("solver", {})
        rows.append(
            [
                run.label,
                str(run.record.get("mode", "-")),
                *metric_cells(m, keys=keys),
                cell(s.get("cost")),
                cell(s.get("solve_time_s"), ".3f") + (" (cached)" if run.cached else ""),
                _status(run),
                verdict(v),
                clearance_text(v),
                "; ".join((v or {}).get("violations", [])),
                ", ".join(f"{k} {cell(x)}" for k, x in _extras(run.record)),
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
        rows.append([v.label, v.source, v.display(), cell(ours) + unit, agrees, _plans_valid(recs, planners)])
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
    blocks = [(recs.get(n) or {}).get("validity") or {} for n in planners]
    if not all(b.get("valid") is True for b in blocks):
        return "-"
    union = {check: [] for b in blocks for check in b.get("not_checked") or {}}
    return "yes" + not_checked_note({"not_checked": union})


def _more(lines: list[str]) -> str:
    return f" (+{len(lines) - 1} more)" if len(lines) > 1 else ""


def figure_caption(section: Section, fig: Path) -> str:
    """A figure's caption: its file name and the validity of every plan drawn in it."""
    plans = []
    for planner, rec in section.records().items():  # the plans the figures draw
        block = rec.get("validity") or {}
        if block.get("valid") is True:
            plans.append(f"{planner} valid{not_checked_note(block)}")
        elif block.get("valid") is False:
            plans.append(f"{planner} NOT VALID ({block['violations'][0]}{_more(block['violations'])})")
    return fig.name + (f"; plans: {'; '.join(plans)}" if plans else "")


def summary_rows(section: Section) -> tuple[list[str], list[list[str]]]:
    """The summary.md table: planners x (mode, max and final deviation and rotation angle, T_sum, T_max, RW
    torque, solve time) + paper."""
    head, rows = main_rows(section)
    keep = [
        head.index(h)
        for h in head
        if h.split(" [")[0]
        in (
            "planner",
            "mode",
            "max dev r/p/y",
            "max rot",
            "final dev r/p/y",
            "final rot",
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
    lines = [f"- {name}: " + ", ".join(f"{k} {cell(x)}" for k, x in extra) for name, extra in items if extra]
    return ["Other metrics:", "", *lines, ""] if lines else []


def motion_tables(sections: list[Section]) -> list[tuple[str, list[str], list[list[str]]]]:
    """(title, head, rows) of each group of problems that plan the same motion
    (:mod:`planner.report.motion`): their plans side by side."""
    return [
        (group_title(g), list(MOTION_HEAD), [[_cell(c) or "-" for c in r] for r in motion_rows(g)])
        for g in motion_groups(sections)
    ]
