"""Saved records as inputs: a record file read back and checked, and its problem and robot.

What ``planner plot``, ``planner export`` and ``planner animate --record`` read. A record
is the JSON ``planner solve --out`` writes; this checks it against that contract (the
keys, their types and the shapes of its samples) so that a wrong or truncated file is one
line naming the file and key, never a traceback from the plotting code. A record names
its robot by path (``problems/robots/NAME.urdf`` for a named robot); its problem by name.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from planner.analysis.energy import record_robot
from planner.errors import PlannerError
from planner.model.validity import ANALYSIS_MODE
from planner.problems import list_problems, load_problem
from planner.record import RECORD_FORMAT, absolute_path

__all__ = ["load_record", "record_problem", "record_robot"]

# what every record carries, and what a trajectory record carries besides
COMMON_KEYS = {"problem": str, "planner": str, "metrics": dict, "solver": dict}
TRAJECTORY_KEYS = {"robot": str, "joint_names": list, "t": list, "q": list, "qdot": list, "base_quat": list}
QUATERNION = 4


def load_record(path: str | Path) -> dict:
    """Read and check a record file (see the module docstring).

    Returns
    -------
    dict
        The record as written; a record without ``format`` (written before the key existed,
        the same contract) is read as format 1.

    Raises
    ------
    PlannerError
        One line naming the file (and key): not found, not JSON, not an object, a format
        this version does not read, a missing or mistyped key, samples of the wrong shape
        or not numbers, a robot file that is not there.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PlannerError(f"{path}: record file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PlannerError(f"{path}: cannot read the record ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        record = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlannerError(f"{path}: not a JSON record ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(record, dict):
        raise PlannerError(f"{path}: expected a JSON object (a record of planner solve --out)")
    fmt = record.get("format", 1)
    if fmt != RECORD_FORMAT:
        raise PlannerError(
            f"{path}.format: {fmt!r}; this version reads record format {RECORD_FORMAT} (re-run planner solve --out)"
        )
    keys = COMMON_KEYS if record.get("mode") == ANALYSIS_MODE else {**COMMON_KEYS, **TRAJECTORY_KEYS}
    for key, kind in keys.items():
        if key not in record:
            raise PlannerError(f"{path}: missing key '{key}'; expected a record of planner solve --out")
        if not isinstance(record[key], kind):
            raise PlannerError(f"{path}.{key}: expected a {kind.__name__}, got {type(record[key]).__name__}")
    if record.get("mode") != ANALYSIS_MODE:
        _check_samples(path, record)
    return record


def _samples(path: Path, record: dict, key: str, columns: int) -> np.ndarray:
    """``record[key]`` as an (N, columns) float array (N = len(t)); one line otherwise."""
    try:
        values = np.asarray(record[key], dtype=float)
    except (TypeError, ValueError):
        values = None
    expected = (len(record["t"]), columns)
    if values is not None and values.shape != expected:
        raise PlannerError(f"{path}.{key}: shape {values.shape}; expected {expected} (samples x columns)")
    if values is None or not np.isfinite(values).all():  # JSON null: a NaN or inf the record could not store
        raise PlannerError(f"{path}.{key}: expected numbers, with no null (a NaN or inf when it was written)")
    return values


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_samples(path: Path, record: dict) -> None:
    n = len(record["joint_names"])
    try:
        t = np.asarray(record["t"], dtype=float)
    except (TypeError, ValueError):
        raise PlannerError(f"{path}.t: expected numbers") from None
    if t.ndim != 1 or len(t) < 2 or not np.all(np.diff(t) >= 0):
        raise PlannerError(f"{path}.t: expected at least two non-decreasing times [s]")
    _samples(path, record, "q", n)
    _samples(path, record, "qdot", n)
    _samples(path, record, "base_quat", QUATERNION)
    if "drift_quat" in record:
        _samples(path, record, "drift_quat", QUATERNION)
    momentum = record.get("initial_momentum", [0.0, 0.0, 0.0])
    if not (isinstance(momentum, list) and len(momentum) == 3 and all(_is_number(v) for v in momentum)):
        raise PlannerError(f"{path}.initial_momentum: expected three numbers [N m s], got {momentum!r}")
    for key in ("wheel_rate", "wheel_qdot", "rw_torque"):
        if record.get(key):
            _samples(path, record, key, len(record.get("wheel_names") or record.get("wheel_joint_names") or []))
    if not absolute_path(record["robot"]).is_file():
        raise PlannerError(f"{path}.robot: {record['robot']}: URDF file not found")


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
