"""Numeric geometry of arm configurations: frame poses, the arm polyline and the base box."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import casadi as ca
import numpy as np


def frame_positions(robot, frame: str, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions (K, 3) [m] and rotations (K, 3, 3) of ``frame`` at configurations ``qs`` (K, n)."""
    f = robot.f_frame(frame)
    fm = f.map(len(qs))
    pos, rot = fm(np.asarray(qs, dtype=float).T)[:2]
    pos = np.array(pos).T
    rot = np.array(rot).reshape(3, len(qs), 3).transpose(1, 0, 2)  # map stacks (3, 3) blocks side by side
    return pos, rot


def base_box(urdf: Path) -> np.ndarray:
    """Size (3,) [m] of the root link's visual box, centred on the base frame; zeros if the URDF has none."""
    tree = ET.parse(urdf).getroot()
    children = {j.find("child").get("link") for j in tree.iter("joint") if j.find("child") is not None}
    for link in tree.iter("link"):
        if link.get("name") in children:
            continue
        box = link.find("visual/geometry/box")
        if box is not None:
            return np.array([float(v) for v in box.get("size").split()])
    return np.zeros(3)


def arm_points(robot, qs: np.ndarray) -> np.ndarray:
    """Arm polyline (K, n + 1, 3) [m]: joint origins in chain order, then the end effector (last frame)."""
    sym = robot.sym
    pts = list(sym.joint_pos) + [sym.frame_pos[robot.end_effector]]
    f = ca.Function("arm_points", [sym.q], [ca.horzcat(*pts)]).map(len(qs))
    out = np.array(f(np.asarray(qs, dtype=float).T))  # (3, K * m)
    return out.reshape(3, len(qs), len(pts)).transpose(1, 2, 0)
