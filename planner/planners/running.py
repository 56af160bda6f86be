"""Running a planner function: its record refused when the motion diverged.

Shared by :func:`planner.solving.solve` and the planners that run other planners
(:mod:`planner.analysis.energy_compare`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planner.errors import PlannerError
from planner.options import Options

TRAJECTORY_KEYS = ("q", "qdot", "base_quat", "wheel_rate")


def check_finite(record: dict, where: str, name: str) -> None:
    """Refuse a plan that diverged (an overflow from, e.g., a huge gain or angle): the first
    non-finite sample of ``name``'s record, ``where`` naming the problem, instead of a record
    of NaNs reported as a success. Records without samples (analyses) have nothing to check."""
    t = np.asarray(record.get("t") or (), dtype=float)
    for key in (k for k in TRAJECTORY_KEYS if k in record and len(t)):
        bad = ~np.isfinite(np.asarray(record[key], dtype=float).reshape(len(t), -1)).all(axis=1)
        if bad.any():
            raise PlannerError(
                f"{where}: {name} diverged: {key} is not finite from t = {t[np.argmax(bad)]:.3f} s; expected "
                "parameters that keep the motion finite (check the gains, angles and durations in [params])"
            )


def run_planner(fn: Callable, problem, robot, options: Options, where: str, name: str) -> dict:
    """``fn(problem, robot, options)``, refused by :func:`check_finite` if it diverged (numpy's
    overflow warnings, which would only precede that one line, are silenced)."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        record = fn(problem, robot, options)
    check_finite(record, where, name)
    return record
