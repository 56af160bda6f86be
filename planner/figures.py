"""A command's figures: the ``--plot`` (or ``--out``) directory checked before any work,
and figures written so that a failure leaves none of them behind."""

from __future__ import annotations

from pathlib import Path

from planner.errors import PlannerError
from planner.record import check_output_dir, refuse_protected


def check_plot_dir(path, what: str = "--plot") -> None:
    """Refuse, before any work, a ``--plot`` directory that is an existing non-directory or
    symlink, below a file or in an unwritable place."""
    if path:
        check_output_dir(path, what)
        refuse_protected(path, what)


def write_figures(fn, path, *args, what: str = "--plot") -> list:
    """Figures by ``fn(*args, path)``; an OS error (an unwritable place) is one PlannerError
    line, and a failed call removes the figures it had written (none is left behind)."""
    place = Path(path)
    before = set(place.iterdir()) if place.is_dir() else set()
    try:
        return fn(*args, path)
    except (OSError, PlannerError) as exc:
        for new in set(place.iterdir()) - before if place.is_dir() else ():
            if new.is_file() and not new.is_symlink():
                new.unlink()
        if isinstance(exc, PlannerError):
            raise
        raise PlannerError(f"{what} {path}: cannot write figures: {exc.strerror or exc}") from None
