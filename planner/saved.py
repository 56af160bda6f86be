"""Saved records as inputs: a record file read back and checked, and its problem and robot.

What ``planner plot``, ``planner export`` and ``planner animate --record`` read: the
record by :func:`planner.record_file.load_record` (the file checked against the record
contract), its problem and robot here. A record names its robot by path
(``problems/robots/NAME.urdf`` for a named robot); its problem by name.
"""

from __future__ import annotations

from pathlib import Path

from planner.analysis.energy import record_robot
from planner.errors import PlannerError
from planner.model.validity import ANALYSIS_MODE
from planner.problems import list_problems, load_problem
from planner.record import absolute_path
from planner.record_file import load_record

__all__ = ["load_record", "record_problem", "record_robot"]


def record_problem(record: dict, path: Path, given=None):
    """The problem of a record: ``given`` (a name or TOML path) or the named problem the
    record names; refused unless its robot is the record's (the same URDF file)."""
    name = record["problem"]
    if given is None and name not in list_problems():
        raise PlannerError(f"{path}.problem: '{name}' is no named problem; give its file with --problem FILE.toml")
    problem = load_problem(given if given is not None else name)
    if record.get("mode") != ANALYSIS_MODE and problem.urdf().resolve() != absolute_path(record["robot"]).resolve():
        raise PlannerError(
            f"{path}.robot: {record['robot']} is not the robot of problem {problem.name} ({problem.urdf()})"
        )
    return problem
