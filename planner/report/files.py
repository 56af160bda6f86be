"""The report's own files in ``DIR``: which names its manifests may list, which directories
it writes in, and the temporary files an interrupted write of its leaves behind.

A manifest lists the files the report wrote (the only ones it ever deletes), so a name
read from one must stay inside its directory: a plain file name, never a path.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from planner.errors import PlannerError
from planner.record import check_output_file, temp_glob

# the report's list of the records it wrote (DIR/records/RECORDS_MANIFEST): only those are
# ever pruned, never a file someone else put there
RECORDS_MANIFEST = ".report-written"
# a problem's figures and the key they were drawn for (DIR/figures/PROBLEM/FIGURES_MANIFEST)
FIGURES_MANIFEST = "manifest.json"
# a temporary file of an interrupted write (record.write_text_atomic) older than this is stale
STALE_TMP_S = 600.0

# per directory of the report (relative to DIR; "*" a problem's name), the files it writes
_WRITTEN = {
    ".": ("index.html", "summary.md"),
    "records": ("*.json", RECORDS_MANIFEST),
    "views": ("*.html", ".*.key"),
    "figures/*": ("*.png", FIGURES_MANIFEST),
}


def plain_names(names, suffix: str) -> list[str]:
    """The entries of a manifest's list that are plain file names ending in ``suffix``.

    Parameters
    ----------
    names : object
        The list read from a manifest (anything else gives no names).
    suffix : str
        The suffix every name must have (``".png"``, ``".json"``).

    Returns
    -------
    list of str
        The strings without a path separator or NUL that are not ``.``, ``..`` or absolute
        and end in ``suffix``: names that stay inside the manifest's directory.
    """
    if not isinstance(names, list):
        return []
    return [
        n
        for n in names
        if isinstance(n, str)
        and n not in (".", "..")
        and "\0" not in n
        and "/" not in n
        and os.sep not in n
        and not os.path.isabs(n)
        and Path(n).suffix == suffix
    ]


def read_manifest(path: Path, key: str, suffix: str) -> tuple[dict, list[str]]:
    """A manifest's JSON object ({} when unreadable) and the plain names (:func:`plain_names`) under ``key``."""
    if path.is_symlink() or not path.is_file():  # a FIFO would block the read
        return {}, []
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}, []
    data = data if isinstance(data, dict) else {}
    return data, plain_names(data.get(key), suffix)


def report_dirs(out: Path, problems) -> list[Path]:
    """The directories the report writes in: ``DIR`` itself, ``records/``, ``views/``,
    ``figures/`` and ``figures/PROBLEM/`` of each problem name in ``problems``."""
    figures = out / "figures"
    return [out, out / "records", out / "views", figures, *(figures / name for name in problems)]


def check_places(out: Path, problems) -> None:
    """Refuse, before any work, a directory of the report (:func:`report_dirs`) that is a
    symlink or not a directory (its files would be written outside ``DIR``), and a
    ``DIR/index.html`` or ``DIR/summary.md`` that :func:`planner.record.check_output_file`
    refuses (a symlink, FIFO, device node or directory: never replaced)."""
    for d in report_dirs(out, problems)[1:]:
        if d.is_symlink() or (d.exists() and not d.is_dir()):
            kind = "a symlink" if d.is_symlink() else "not a directory"
            raise PlannerError(f"report --out {out}: {d} is {kind}; expected a directory the report writes in")
    for name in _WRITTEN["."]:
        check_output_file(out / name, "report")


def remove_stale_tmp(out: Path, problems=()) -> None:
    """Remove temporary files of the report's own writes that an interrupted run left.

    Only in the directories the report writes (:func:`report_dirs`), only names of a
    temporary file of a file the report writes there (``.NAME.XXXX.tmp``, see
    :func:`planner.record.temp_glob`), only regular files (no symlinks) older than
    ``STALE_TMP_S``.
    """
    now = time.time()
    for rel, names in _WRITTEN.items():
        dirs = [out / "figures" / p for p in problems] if rel == "figures/*" else [out / rel]
        for d in dirs:
            if d.is_symlink() or not d.is_dir():
                continue
            for tmp in (t for name in names for t in d.glob(temp_glob(name))):
                try:
                    if not tmp.is_symlink() and tmp.is_file() and now - tmp.stat().st_mtime > STALE_TMP_S:
                        tmp.unlink()
                except OSError:
                    pass  # removed meanwhile
