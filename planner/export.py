"""A trajectory record's samples as a table for other tools: CSV or NPZ, units in the names.

``planner export RECORD --format csv|npz --out FILE``. The columns: time, joint angles and
rates, the base quaternion (x, y, z, w), the base-attitude deviation as roll/pitch/yaw
(ZYX of R(0)^T R(t)) and as one rotation angle, the wheels' rates and, in RW mode, their
torques. A drifting base (a record with ``drift_quat``) adds the drift's quaternion, and its
deviation columns are from the drift (R_d(t)^T R(t)), which their names say.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from planner.errors import PlannerError
from planner.model.attitude import deviation_deg, rotation_angle_deg
from planner.model.validity import ANALYSIS_MODE
from planner.record import write_bytes_atomic, write_text_atomic

EXPORT_FORMATS = ("csv", "npz")
QUATERNION_AXES = ("x", "y", "z", "w")
DEVIATION_AXES = ("roll", "pitch", "yaw")


def record_table(record: dict) -> tuple[list[str], np.ndarray]:
    """Column names (each with its unit) and the (N, columns) samples of a trajectory record."""
    if record.get("mode") == ANALYSIS_MODE:
        raise PlannerError(f"{record['problem']} / {record['planner']}: an analysis record has no samples to export")
    joints = list(record["joint_names"])
    wheels = list(record.get("wheel_names") or [])
    quat = np.asarray(record["base_quat"], dtype=float)
    names = ["t [s]"]
    blocks = [np.asarray(record["t"], dtype=float)[:, None]]
    names += [f"q {j} [rad]" for j in joints] + [f"qdot {j} [rad/s]" for j in joints]
    blocks += [np.asarray(record["q"], dtype=float), np.asarray(record["qdot"], dtype=float)]
    names += [f"base quat {a}" for a in QUATERNION_AXES]
    blocks.append(quat)
    drift = record.get("drift_quat")  # a drifting base: deviations from its drift
    if drift is not None:
        names += [f"drift quat {a}" for a in QUATERNION_AXES]
        blocks.append(np.asarray(drift, dtype=float))
    ref = "" if drift is None else " from the drift"
    names += [f"base {a}{ref} [deg]" for a in DEVIATION_AXES] + [f"base rotation angle{ref} [deg]"]
    blocks += [deviation_deg(quat, drift), rotation_angle_deg(quat, drift)[:, None]]
    if wheels and record.get("wheel_rate"):
        names += [f"wheel rate {w} [rad/s]" for w in wheels]
        blocks.append(np.asarray(record["wheel_rate"], dtype=float))
    if wheels and record.get("rw_torque"):
        names += [f"wheel torque {w} [N m]" for w in wheels]
        blocks.append(np.asarray(record["rw_torque"], dtype=float))
    return names, np.hstack(blocks)


def export_record(record: dict, path: str | Path, fmt: str) -> Path:
    """Write a trajectory record's table (see :func:`record_table`) to ``path``, atomically.

    Parameters
    ----------
    record : dict
        A trajectory record (:func:`planner.saved.load_record`).
    path : str or Path
        The output file.
    fmt : {"csv", "npz"}
        CSV: one header line of column names, then one line per sample (``%.17g``, so the
        numbers read back exactly). NPZ: ``columns`` (the names), ``data`` (N, columns) and
        ``record`` (the record's problem, planner, mode and robot as JSON).
    """
    if fmt not in EXPORT_FORMATS:
        raise PlannerError(f"--format {fmt}: expected one of {', '.join(EXPORT_FORMATS)}")
    names, data = record_table(record)
    if fmt == "csv":
        buf = io.StringIO()
        np.savetxt(buf, data, delimiter=",", fmt="%.17g", header=",".join(names), comments="")
        return write_text_atomic(path, buf.getvalue())
    about = {k: record.get(k) for k in ("problem", "planner", "mode", "robot")}
    buf = io.BytesIO()
    np.savez(buf, columns=np.array(names), data=data, record=np.array(json.dumps(about)))
    return write_bytes_atomic(path, buf.getvalue())
