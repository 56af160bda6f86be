"""Interactive 3D view of plans: one self-contained HTML file (three.js inlined, no network).

``write_view(records, robot, path)`` draws the robot from the URDF's ``<visual>``
primitives (Pinocchio's VISUAL geometry model). Every pose is computed here, in Python:
per shown frame (every ``dt`` seconds of the record) Pinocchio's forward kinematics and
``updateGeometryPlacements`` give each geometry object's placement in the world frame,
whose origin is the system's centre of mass (fixed in a free-floating maneuver; the base
position is whatever keeps it there). The page only poses meshes, interpolating between
frames. Beside each view: the collision clearance (``planner.model.collision``) and the base
deviation (``planner.model.attitude.deviation_deg``) at the slider's time; reaction wheels are
drawn as markers (they have no visual geometry) that spin in RW mode. Several records of
one problem are shown side by side on one slider. The page's script is
``planner/view/assets/viewer.js``; the HTML around it is built by :mod:`planner.view.page`, the
shapes and poses by :mod:`planner.view.geometry`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.errors import PlannerError
from planner.limits import default_clearance
from planner.model.attitude import deviation_deg
from planner.model.collision import CollisionModel
from planner.model.validity import verdict
from planner.record import check_output_file, write_text_atomic
from planner.view.geometry import (
    FRAME_DT,
    base_positions,
    frame_indices,
    placements,
    quantise_poses,
    scene_shapes,
    visual_model,
    wheel_angles,
)
from planner.view.page import page_html

__all__ = [
    "FRAME_DT",
    "base_positions",
    "frame_indices",
    "placements",
    "plan_view",
    "scene_shapes",
    "view_data",
    "visual_model",
    "wheel_angles",
    "write_view",
]


# ---------------------------------------------------------------- one plan


def _check_record(record: dict, robot) -> None:
    name = record.get("planner", "?")
    if len(record.get("t") or ()) < 2 or len(record.get("q") or ()) != len(record.get("t") or ()):
        raise PlannerError(f"record of planner '{name}' has no trajectory (t, q) to show")
    if list(record.get("joint_names") or robot.arm_joints) != list(robot.arm_joints):
        raise PlannerError(
            f"record of planner '{name}' moves joints {record.get('joint_names')}, robot {robot.name} has "
            f"{list(robot.arm_joints)}"
        )
    if len(record.get("base_quat") or ()) != len(record["t"]):
        raise PlannerError(f"record of planner '{name}': base_quat has {len(record.get('base_quat') or ())} samples")


def plan_view(record: dict, robot, geom, drawn, collision, dt: float = FRAME_DT) -> dict:
    """The page's data of one record: frame times, quantised poses and the side panel's values.

    Parameters
    ----------
    record : dict
        A trajectory record (``t``, ``q``, ``base_quat``, ``wheel_rate``, ``phases``, ...).
    robot : planner.model.robot.Robot
    geom, drawn : the visual model and drawn objects (:func:`visual_model`, :func:`scene_shapes`)
    collision : planner.model.collision.CollisionModel
        Gives the clearance per frame (index into its ``pairs``).
    dt : float
        Frame spacing [s].

    Returns
    -------
    dict
        ``planner``, ``mode``, ``t`` (F,), ``pose`` (base64 int16, F x M x 7, scaled by
        ``pos_unit``), ``clearance`` (F,) [m] and ``pair`` (F,), ``dev`` (F, 3) [deg],
        ``wheel_rpm`` (F, nr) in RW mode, ``phases``, ``valid`` and ``violations``.
    """
    _check_record(record, robot)
    t = np.asarray(record["t"], dtype=float)
    q = np.asarray(record["q"], dtype=float)
    quat = np.asarray(record["base_quat"], dtype=float)
    quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    idx = frame_indices(t, dt)
    phi = wheel_angles(record, robot.nr)
    pos = base_positions(robot, q[idx], quat[idx], phi[idx])
    poses = placements(robot, geom, drawn, q[idx], quat[idx], pos, phi[idx])
    dist, pair = collision.clearance(q[idx])
    validity = record.get("validity") or {}
    out = {
        "planner": str(record.get("planner", "?")),
        "mode": str(record.get("mode", "free-floating")),
        "t": np.round(t[idx], 4).tolist(),
        **quantise_poses(poses),
        "clearance": [round(float(d), 5) if np.isfinite(d) else None for d in dist],
        "pair": [int(p) for p in pair],
        "dev": np.round(deviation_deg(quat, record.get("drift_quat"))[idx], 5).tolist(),
        "phases": [
            {
                "name": str(p["name"]),
                "t0": float(p["t0"]),
                "t1": float(p["t1"]),
                "reactionless": bool(p["reactionless"]),
            }
            for p in record.get("phases", [])
        ],
        "valid": verdict(validity),
        "violations": [str(v) for v in validity.get("violations", [])],
    }
    if record.get("mode") == "rw" and robot.nr:
        rates = np.asarray(record["wheel_rate"], dtype=float).reshape(len(t), -1)[idx]
        out["wheel_rpm"] = np.round(rates * 60.0 / (2.0 * np.pi), 1).tolist()
    return out


# ---------------------------------------------------------------- the file


def view_data(records: list[dict], robot, title: str, *, limits=None, dt: float = FRAME_DT) -> dict:
    """Everything the page shows, as one JSON-ready dict (see :func:`write_view`)."""

    if not records:
        raise PlannerError("no records to show")
    geom = visual_model(robot)
    shapes, drawn, skipped = scene_shapes(robot, geom)
    if not drawn:
        raise PlannerError(f"{robot.urdf}: no box, cylinder, sphere, capsule or mesh <visual> geometry to draw")
    collision = CollisionModel(robot, getattr(limits, "exclude_pairs", ()))
    return {
        "title": title,
        "robot": robot.name,
        "shapes": shapes,
        "skipped": skipped,
        "pairs": [[p.a, p.b] for p in collision.pairs],
        "clearance_limit": float(limits.clearance_m if limits is not None else default_clearance(robot)),
        "wheels": list(robot.wheel_joints),
        "plans": [plan_view(r, robot, geom, drawn, collision, dt) for r in records],
    }


def write_view(
    records: list[dict], robot, path, title: str = "maneuver", *, limits=None, dt: float = FRAME_DT, what: str = "--out"
) -> Path:
    """Write one self-contained HTML file showing the plans of ``records`` side by side.

    Parameters
    ----------
    records : list of dict
        Trajectory records of one robot (typically several planners on one problem);
        their views share one time slider.
    robot : planner.model.robot.Robot
        The robot the records move (drawn from its URDF's visual primitives).
    path : str or Path
        Output file; written atomically (a failed write leaves no file; an existing
        symlink, FIFO or device node there is refused, never replaced).
    title : str
        Page title.
    limits : planner.limits.Limits, optional
        The problem's limits: its ``exclude_pairs`` leave pairs out of the clearance and
        its ``clearance_m`` marks clearances below it; default the URDF's (no exclusions,
        0.02 m).
    dt : float
        Spacing of the computed frames [s] (the page interpolates between them).
    what : str
        How a message names ``path`` (``--out``, ``report view``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    PlannerError
        No records, a record without a trajectory or of another robot, no drawable geometry,
        a bad or unwritable ``path``.
    """
    check_output_file(path, what)  # before the work of drawing every frame
    html_text = page_html(view_data(records, robot, title, limits=limits, dt=dt))
    return write_text_atomic(path, html_text, what)
