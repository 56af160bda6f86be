"""A record file read back and checked: the one reader of saved records.

A record is the JSON ``planner solve --out`` writes. :func:`load_record` checks a file
against that contract (the keys, their types and the shapes of its samples), so that a
wrong or truncated file is one line naming the file and key, never a traceback from the
code that reads it: ``planner plot``, ``export`` and ``animate --record``
(:mod:`planner.saved`) and the NLP's ``--warm-start RECORD``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from planner.errors import PlannerError
from planner.model.validity import ANALYSIS_MODE
from planner.record import RECORD_FORMAT, absolute_path

__all__ = ["load_record"]

# what every record carries, and what a trajectory record carries besides
COMMON_KEYS = {"problem": str, "planner": str, "metrics": dict, "solver": dict}
TRAJECTORY_KEYS = {"robot": str, "joint_names": list, "t": list, "q": list, "qdot": list, "base_quat": list}
QUATERNION = 4
UNIT_TOL = 1e-6  # a record's quaternions are of unit length to this


def load_record(path: str | Path, what: str = "") -> dict:
    """Read and check a record file (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The record (JSON).
    what : str
        The option that named the file (``--warm-start``), put before it in an error line.

    Returns
    -------
    dict
        The record as written; a record without ``format`` (written before the key existed,
        the same contract) is read as format 1.

    Raises
    ------
    PlannerError
        One line naming the file (and key): not found, not a regular file (a FIFO would
        block the read), not JSON, not an object, a format this version does not read, a
        missing or mistyped key, samples of the wrong shape or not numbers, a robot file
        that is not there.
    """
    path = Path(path)
    name = f"{what} {path}".strip()
    return check_record(_read_json(path, name), name, path)


def check_record(record, name: str, path: str | Path | None = None) -> dict:
    """``record`` (a JSON value: a file's, or a record handed over in memory) checked as
    :func:`load_record` checks a file's; ``name`` starts an error line about the whole
    record, ``path`` (default ``name``) one about a key. Returns the record."""
    path = name if path is None else path
    if not isinstance(record, dict):
        raise PlannerError(
            f"{name}: expected a JSON object (a record of planner solve --out), got {type(record).__name__}"
        )
    fmt = record.get("format", 1)
    if isinstance(fmt, bool) or fmt != RECORD_FORMAT:
        raise PlannerError(
            f"{path}.format: {fmt!r}; this version reads record format {RECORD_FORMAT} (re-run planner solve --out)"
        )
    keys = COMMON_KEYS if record.get("mode") == ANALYSIS_MODE else {**COMMON_KEYS, **TRAJECTORY_KEYS}
    for key, kind in keys.items():
        if key not in record:
            raise PlannerError(f"{name}: missing key '{key}'; expected a record of planner solve --out")
        if not isinstance(record[key], kind):
            raise PlannerError(f"{path}.{key}: expected a {kind.__name__}, got {type(record[key]).__name__}")
    if record.get("mode") != ANALYSIS_MODE:
        _check_samples(path, record)
    return record


def _read_json(path: Path, name: str):
    """The JSON value of a record file; one line naming it (``name``) when it cannot be one."""
    if path.exists() and not path.is_file():
        raise PlannerError(f"{name}: not a regular file; expected a JSON record (planner solve --out)")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PlannerError(f"{name}: record file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PlannerError(f"{name}: cannot read the record ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlannerError(f"{name}: not a JSON record ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise PlannerError(f"{name}: not a JSON record (nested too deep)") from None
    except ValueError as exc:  # an integer of more than 4300 digits (Python's int() limit)
        raise PlannerError(f"{name}: not a JSON record ({str(exc).splitlines()[0]})") from None


def _samples(path: str | Path, record: dict, key: str, columns: int) -> np.ndarray:
    """``record[key]`` as an (N, columns) float array (N = len(t)); one line otherwise."""
    try:
        values = np.asarray(record[key], dtype=float)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an integer beyond a float
        values = None
    expected = (len(record["t"]), columns)
    if values is not None and values.shape != expected:
        raise PlannerError(f"{path}.{key}: shape {values.shape}; expected {expected} (samples x columns)")
    if values is None or not np.isfinite(values).all():  # JSON null: a NaN or inf the record could not store
        raise PlannerError(f"{path}.{key}: expected numbers, with no null (a NaN or inf when it was written)")
    return values


def _is_number(value) -> bool:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond a float
        return False


def _unit(path: str | Path, key: str, quat: np.ndarray) -> None:
    """Refuse quaternions that are not of unit length (a zero one has no attitude)."""
    off = np.abs(np.linalg.norm(quat, axis=1) - 1.0)
    if off.max() > UNIT_TOL:
        k = int(off.argmax())
        raise PlannerError(f"{path}.{key}[{k}]: |q| = {np.linalg.norm(quat[k]):.6g}; expected unit quaternions")


def _check_phases(path: str | Path, record: dict) -> None:
    """``phases``, if present: a list of objects with ``name``, ``t0``, ``t1`` [s] and ``reactionless``."""
    phases = record.get("phases", [])
    kinds = {"name": str, "t0": (int, float), "t1": (int, float), "reactionless": bool}
    if not isinstance(phases, list):
        raise PlannerError(f"{path}.phases: expected a list of phases, got {type(phases).__name__}")
    for k, phase in enumerate(phases):
        ok = isinstance(phase, dict) and set(phase) == set(kinds)
        ok = ok and all(isinstance(phase[key], kind) for key, kind in kinds.items())
        if not ok or not (_is_number(phase["t0"]) and _is_number(phase["t1"])):
            raise PlannerError(
                f"{path}.phases[{k}]: expected {{name, t0 [s], t1 [s], reactionless (true/false)}}, got {phase!r:.80}"
            )


def _check_samples(path: str | Path, record: dict) -> None:
    n = len(record["joint_names"])
    if not all(isinstance(name, str) for name in record["joint_names"]):
        raise PlannerError(f"{path}.joint_names: expected the arm's joint names (strings)")
    try:
        t = np.asarray(record["t"], dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise PlannerError(f"{path}.t: expected numbers") from None
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or not np.all(np.diff(t) >= 0) or t[-1] <= t[0]:
        raise PlannerError(f"{path}.t: expected at least two non-decreasing times [s] over a positive span")
    _samples(path, record, "q", n)
    _samples(path, record, "qdot", n)
    _unit(path, "base_quat", _samples(path, record, "base_quat", QUATERNION))
    if "drift_quat" in record:
        _unit(path, "drift_quat", _samples(path, record, "drift_quat", QUATERNION))
    _check_phases(path, record)
    if not isinstance(record.get("validity", {}), dict):
        raise PlannerError(f"{path}.validity: expected an object, got {type(record['validity']).__name__}")
    momentum = record.get("initial_momentum", [0.0, 0.0, 0.0])
    if not (isinstance(momentum, list) and len(momentum) == 3 and all(_is_number(v) for v in momentum)):
        raise PlannerError(f"{path}.initial_momentum: expected three numbers [N m s], got {momentum!r}")
    for key in ("wheel_rate", "wheel_qdot", "rw_torque"):
        if record.get(key):
            _samples(path, record, key, len(record.get("wheel_names") or record.get("wheel_joint_names") or []))
    if not absolute_path(record["robot"]).is_file():
        raise PlannerError(f"{path}.robot: {record['robot']}: URDF file not found")
