"""Where the named problems and robots live, and how a robot is named.

In a source checkout (an editable install) they are its ``problems/`` directory; in an
installed wheel, the copy installed with the package (``planner/problem_files``). A robot
name resolves under the robots' directory only, never in the working directory.
"""

from __future__ import annotations

import os
from pathlib import Path

from planner.errors import PlannerError

REPO_ROOT = Path(__file__).resolve().parents[2]  # a source checkout's root (an editable install)
PROBLEMS_NAME = "problems"  # the named problems' directory, and how records name paths in it
INSTALLED_PROBLEMS = Path(__file__).resolve().parents[1] / "problem_files"  # a wheel's copy of it


def _problems_dir() -> Path:
    """``problems/`` of the source checkout this package runs from, else the copy installed
    with the package (``planner/problem_files``, package data of a wheel)."""
    checkout = REPO_ROOT / PROBLEMS_NAME
    if (REPO_ROOT / "pyproject.toml").is_file() and checkout.is_dir():
        return checkout
    return INSTALLED_PROBLEMS


PROBLEMS_DIR = _problems_dir()
ROBOTS_DIR = PROBLEMS_DIR / "robots"


def resolve_urdf(name_or_path: str | Path) -> Path:
    """URDF path of a path (a ``Path``, or text ending in ``.urdf`` or holding a separator) or
    of a robot name, under ``problems/robots/`` only (never a file in the working directory)."""
    path, text = Path(name_or_path), str(name_or_path)
    if isinstance(name_or_path, Path) or path.suffix == ".urdf" or "/" in text or os.sep in text:
        if path.exists() and not path.is_file():
            raise PlannerError(f"{path}: not a regular file; expected a URDF file")
        if not path.is_file():
            raise PlannerError(f"{path}: URDF file not found")
        return path.resolve()
    cand = ROBOTS_DIR / f"{name_or_path}.urdf"
    if not cand.is_file():
        known = sorted(p.stem for p in ROBOTS_DIR.glob("*.urdf"))
        raise PlannerError(f"robot '{name_or_path}' not found: no {cand}; known robots: {', '.join(known)}")
    return cand
