"""The report's cache: a record is reused when the key it was solved under is unchanged.

The key (:func:`cache_key`) covers the problem name, planner, options, the bytes of the
problem's input files (its TOML, its robot URDF and any problem or robot its TOML names,
see :func:`input_files`) and the bytes of every ``planner/**/*.py`` (:func:`source_hash`),
so any code change reruns everything and a change to one problem file reruns that problem.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from planner.config import read_toml
from planner.errors import PlannerError
from planner.model.paths import ROBOTS_DIR, resolve_urdf
from planner.problems import PROBLEMS_DIR
from planner.record import read_record

PACKAGE_DIR = Path(__file__).resolve().parents[1]


def hash_chunks(*chunks: bytes) -> str:
    """SHA-256 of byte strings, each prefixed by its length (so that no two sequences collide)."""
    h = hashlib.sha256()
    for c in chunks:
        h.update(len(c).to_bytes(8, "little"))
        h.update(c)
    return h.hexdigest()


def source_hash() -> str:
    """Hash of every ``.py`` file under ``planner/``, subpackages included (paths and contents)."""
    files = sorted(PACKAGE_DIR.rglob("*.py"))
    return hash_chunks(*(c for p in files for c in (p.relative_to(PACKAGE_DIR).as_posix().encode(), p.read_bytes())))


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
    return hash_chunks(*(c for p in input_files(problem) for c in (p.name.encode(), p.read_bytes())))


def cache_key(problem, planner: str, options, code: str) -> str:
    """The key a cached record must carry to be reused (``options.progress`` excluded)."""
    opts = {k: v for k, v in dataclasses.asdict(options).items() if k != "progress"}
    blob = json.dumps([problem.name, planner, opts, input_hash(problem), code], sort_keys=True, default=str)
    return hash_chunks(blob.encode())


def record_path(out: Path, problem: str, stem: str) -> Path:
    """A run's record file; ``stem`` is :attr:`planner.report.sections.Run.stem` (the planner, ``__rw`` in RW mode)."""
    return out / "records" / f"{problem}__{stem}.json"


def cached_record(path: Path, key: str) -> dict | None:
    """The record at ``path`` when it carries ``key``; None when missing, unreadable, not a report record or stale."""
    if not path.is_file():
        return None
    try:
        rec = read_record(path)
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or not isinstance(rec.get("report"), dict):  # [] or null: not a record
        return None
    return rec if rec["report"].get("cache_key") == key else None
