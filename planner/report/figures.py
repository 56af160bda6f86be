"""A report section's figures (``DIR/figures/PROBLEM/*.png``), redrawn only when one of its
records changed: the key they were drawn for is kept in the problem's figure manifest.
"""

from __future__ import annotations

import json
import sys
import time
import traceback
from pathlib import Path

from planner.errors import PlannerError
from planner.record import write_text_atomic
from planner.report.cache import hash_chunks
from planner.report.energy_plots import plot_analysis
from planner.report.files import FIGURES_MANIFEST, read_manifest
from planner.report.plots import plot_compare
from planner.report.pool import one_line
from planner.report.sections import Section, log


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


def section_figures(section: Section, out: Path, progress: bool) -> None:
    """Draw a section's figures into ``section.figures`` (kept when its records are unchanged);
    a failure is a note of the section."""
    name = section.problem.name
    outdir = out / "figures" / name
    manifest = outdir / FIGURES_MANIFEST
    recs = list(section.records().values())  # the free-floating plans
    key = hash_chunks(*(r["report"]["cache_key"].encode() for r in recs))
    old, names = read_manifest(manifest, "files", ".png")  # plain names: a path could point anywhere
    files = [outdir / f for f in names]
    section.written = files  # figures an earlier report wrote: the only ones planner.report.build may prune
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
    log(progress, f"    figures {name}: {len(section.figures)} in {time.perf_counter() - start:.1f} s")
