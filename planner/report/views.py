"""The report's 3D views: ``DIR/views/PROBLEM.html`` per problem with trajectories, and links.

One view per problem shows every planner that has a trajectory record, side by side on
one time slider (:func:`planner.view.scene.write_view`). A view is rewritten only when one of
its records or the viewer's page assets changed (its key, a hash of both, is kept in
``DIR/views/.PROBLEM.key``). ``index.html`` links the view and embeds it in an
``<iframe>``; ``summary.md`` links it and the problem's figures.
"""

from __future__ import annotations

import hashlib
import html
import math
import sys
import time
import traceback
from pathlib import Path

from planner.errors import PlannerError
from planner.record import write_text_atomic
from planner.view.page import ASSETS
from planner.view.scene import write_view

VIEWS_DIR = "views"
FAILED_NOTE = "3D view failed"


def _moving(rec: dict | None) -> bool:
    return bool(rec) and len(rec.get("t") or ()) > 1 and len(rec.get("q") or ()) > 1


def view_records(section) -> list[dict]:
    """The section's free-floating records that carry a trajectory, in the problem's planner order."""
    return [rec for rec in section.records().values() if _moving(rec)]


def view_path(out: Path, problem_name: str) -> Path:
    """``DIR/views/PROBLEM.html``."""
    return Path(out) / VIEWS_DIR / f"{problem_name}.html"


def _key(records: list[dict]) -> str:
    h = hashlib.sha256()
    for rec in records:
        h.update(str((rec.get("report") or {}).get("cache_key") or rec.get("planner")).encode())
    for asset in sorted(ASSETS.iterdir()):
        h.update(asset.name.encode() + asset.read_bytes())
    for module in sorted(ASSETS.parent.glob("*.py")):
        h.update(module.name.encode() + module.read_bytes())
    return h.hexdigest()


def _regular(path: Path) -> bool:
    """A regular file, not a symlink: the view is reused only from files the report wrote."""
    return not path.is_symlink() and path.is_file()


def section_view(section, out: Path, progress: bool = False) -> Path | None:
    """Write (or reuse) the section's view; None when it has no trajectory or the view failed.

    A failure is added to ``section.notes`` as ``"3D view failed: ..."``; the rest of the
    report goes on.
    """
    records = view_records(section)
    path = view_path(out, section.problem.name)
    stamp = path.with_name(f".{path.stem}.key")
    if not records:
        return None
    key = _key(records)
    if _regular(path) and _regular(stamp) and stamp.read_text() == key:
        return path
    start = time.perf_counter()
    try:
        robot = section.problem.load_robot()
        planners = ", ".join(r.get("planner", "?") for r in records)
        write_view(
            records,
            robot,
            path,
            title=f"{section.problem.name}: {planners}",
            limits=section.problem.resolved_limits(robot),
            what="report view",
        )
        write_text_atomic(stamp, key, "report view key")
    except Exception as exc:  # the view is optional to the tables: say what failed
        stamp.unlink(missing_ok=True)
        first = (str(exc).strip().splitlines() or [""])[0]
        section.notes.append(f"{FAILED_NOTE}: {type(exc).__name__}: {first}")
        if progress and not isinstance(exc, PlannerError):  # a bug: show where
            traceback.print_exc(file=sys.stderr)
        return None
    if progress:
        print(f"    3D view {section.problem.name}: {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
    return path


def view_html(section, out: Path) -> str:
    """The section's 3D-view block of ``index.html``: a link and the view in an ``<iframe>``."""
    path = getattr(section, "view", None)
    if path is None:
        return ""
    rel = html.escape(Path(path).resolve().relative_to(Path(out).resolve()).as_posix())
    count = len(view_records(section))
    height = 140 + 420 * math.ceil(count / 2) + 22 * count  # two views per row in the report's width
    return (
        f"<h3>3D view</h3><p><a href='{rel}'>{rel}</a>: every planner above with a trajectory, side by side on "
        "one time slider (collision clearance and base deviation beside each view; drag to rotate).</p>"
        f"<iframe src='{rel}#t=0' title='3D view of {html.escape(section.problem.name)}' loading='lazy' "
        f"style='width:100%;height:{height}px;border:1px solid #ccc'></iframe>"
    )


def summary_links(section, out: Path) -> list[str]:
    """Markdown lines of ``summary.md`` linking the section's 3D view and figures (relative to ``out``)."""
    root = Path(out).resolve()
    lines = []
    path = getattr(section, "view", None)
    if path is not None:
        rel = Path(path).resolve().relative_to(root).as_posix()
        lines += [f"3D view: [{rel}]({rel})", ""]
    if section.figures:
        lines += ["Figures:", ""]
        for fig in section.figures:
            rel = Path(fig).resolve().relative_to(root).as_posix()
            lines.append(f"- [{Path(fig).name}]({rel})")
        lines.append("")
    return lines
