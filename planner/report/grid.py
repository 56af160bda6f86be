"""The sweep grid of a default report run: a large C_err sweep runs on a reduced grid.

Shared by the report (``planner report`` without ``--full``) and the reference, whose CI
entries check the sweep code on the reduced grid.
"""

from __future__ import annotations

import sys

from planner.options import Options

# without --full, a sweep of more than FULL_POINTS_LIMIT configurations runs on
# REDUCED_GRID points per joint (20^4 = 1.6e5 configurations for the 4-DoF sweep)
FULL_POINTS_LIMIT = 1_000_000
REDUCED_GRID = 20

# params fields read as a sweep's points per joint (the value Options.grid overrides)
# and its swept joints (one lower bound per joint): the schema of planner.analysis.analyses
_GRID_FIELD = "grid"
_AXES_FIELD = "lower"


def sweep_shape(problem) -> tuple[int, int] | None:
    """(points per joint, swept joints) of the problem's own sweep; None: the problem sweeps nothing."""
    grid = getattr(problem.params, _GRID_FIELD, None)
    axes = getattr(problem.params, _AXES_FIELD, None)
    if isinstance(grid, bool) or not isinstance(grid, int) or not isinstance(axes, tuple):
        return None
    return grid, len(axes)


def sweep_points(problem) -> int | None:
    """Configurations the problem's own sweep evaluates; None: no sweep."""
    shape = sweep_shape(problem)
    return None if shape is None else shape[0] ** shape[1]


def reduced_grid(problem) -> int | None:
    """Points per joint for a default (not ``--full``) run, or None when the problem runs as given."""
    points = sweep_points(problem)
    return REDUCED_GRID if points is not None and points > FULL_POINTS_LIMIT else None


def run_options(problem, full: bool, progress: bool):
    """The :class:`planner.options.Options` of a report run of ``problem``."""
    grid = None if full else reduced_grid(problem)
    return Options(grid=grid, progress=progress and sys.stderr.isatty())  # progress bars: on a terminal only
