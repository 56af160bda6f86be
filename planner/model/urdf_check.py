"""Physical sanity checks of a URDF, read with ElementTree independently of Pinocchio.

Pinocchio (urdfdom) accepts physically impossible values and even drops some silently:
a base ``<mass value="nan"/>`` made the ETS-VII total mass 240 kg instead of 2792 kg.
``check_urdf_physics`` rejects such a file with a one-line ``PlannerError`` before the
model is built.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from planner.errors import PlannerError

TRIANGLE_RTOL = 1e-9  # relative to the trace: thin rods (I, I, ~0) sit on the bound
INERTIA_KEYS = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
LIMIT_KEYS = ("lower", "upper", "velocity", "effort", "acceleration")
LIMIT_DEFAULT = 0.0  # urdfdom's value of an absent lower/upper attribute
PRISMATIC = "prismatic"
AXIS_MIN_NORM = 1e-9  # a joint <axis xyz> shorter than this has no direction
AXIS_TYPES = ("revolute", "continuous", "prismatic")  # the joints whose <axis> urdfdom reads


def _tag(elem: ET.Element, keys=None) -> str:
    """The element as written, e.g. ``<mass value="nan">`` (only the given attributes)."""
    keys = elem.keys() if keys is None else keys
    attrs = "".join(f' {k}="{elem.get(k)}"' for k in keys if elem.get(k) is not None)
    return f"<{elem.tag}{attrs}>"


def _number(text: str | None) -> float:
    """The attribute as a float; NaN when it is absent or not a number."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def _check_inertial(where: str, inertial: ET.Element) -> None:
    """Mass finite and > 0 kg; inertia finite, positive definite, triangle inequality."""
    mass = inertial.find("mass")
    if mass is None:
        raise PlannerError(f"{where} {_tag(inertial)}: expected a <mass value> child (kg)")
    value = _number(mass.get("value"))
    if not (math.isfinite(value) and value > 0):
        raise PlannerError(f"{where} {_tag(mass)}: expected a finite mass > 0 kg")
    inertia = inertial.find("inertia")
    if inertia is None:
        raise PlannerError(f"{where} {_tag(inertial)}: expected an <inertia {' '.join(INERTIA_KEYS)}> child (kg m^2)")
    tag = _tag(inertia, INERTIA_KEYS)
    ixx, iyy, izz, ixy, ixz, iyz = (_number(inertia.get(k)) for k in INERTIA_KEYS)
    if not all(map(math.isfinite, (ixx, iyy, izz, ixy, ixz, iyz))):
        raise PlannerError(f"{where} {tag}: expected finite {', '.join(INERTIA_KEYS)} (kg m^2)")
    moments = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    shown = ", ".join(f"{v:.6g}" for v in moments)
    if not moments[0] > 0:
        raise PlannerError(f"{where} {tag}: expected a positive definite inertia; principal moments {shown} kg m^2")
    trace = float(moments.sum())
    if 2 * moments[-1] > trace * (1 + TRIANGLE_RTOL):
        raise PlannerError(
            f"{where} {tag}: principal moments {shown} kg m^2 violate the triangle inequality "
            "(each must be <= the sum of the other two)"
        )


def _check_limit(where: str, joint_type: str | None, limit: ET.Element) -> None:
    """Limits finite, lower <= upper, velocity and effort >= 0, acceleration > 0 if given."""
    tag = _tag(limit, LIMIT_KEYS)
    unit, force = ("m", "N") if joint_type == PRISMATIC else ("rad", "N m")
    units = {"lower": unit, "upper": unit, "velocity": f"{unit}/s", "effort": force}
    values = {}
    for key, default in (("lower", LIMIT_DEFAULT), ("upper", LIMIT_DEFAULT), ("velocity", None), ("effort", None)):
        text = limit.get(key)
        if text is None:
            values[key] = default
            continue
        values[key] = _number(text)
        if not math.isfinite(values[key]):
            raise PlannerError(f"{where} {tag}: expected a finite {key} ({units[key]})")
        if key in ("velocity", "effort") and values[key] < 0:
            raise PlannerError(f"{where} {tag}: expected a {key} >= 0 {units[key]}")
    if values["lower"] > values["upper"]:
        raise PlannerError(f"{where} {tag}: lower > upper")
    accel = limit.get("acceleration")
    if accel is not None and not (math.isfinite(_number(accel)) and _number(accel) > 0):
        raise PlannerError(f"{where} {tag}: expected a finite acceleration > 0 {unit}/s^2")


def check_urdf_physics(path: Path, root: ET.Element) -> None:
    """Reject a URDF whose masses, inertias or joint limits are physically impossible.

    Parameters
    ----------
    path : Path
        The URDF file, named as given in every message.
    root : xml.etree.ElementTree.Element
        Its ``<robot>`` element.

    Raises
    ------
    PlannerError
        One line naming the file, the link or joint and the element, when

        * a link's ``<inertial>`` lacks ``<mass>`` or ``<inertia>``, or its mass is not a
          finite number > 0 kg (a link without ``<inertial>`` is a massless frame: fine;
          a massless base is refused by :func:`planner.model.urdf_parse.free_flyer_model`);
        * its inertia ``ixx iyy izz ixy ixz iyz`` (kg m^2) is not finite, not positive
          definite, or its principal moments violate the triangle inequality
          ``I1 <= I2 + I3`` (relative tolerance ``TRIANGLE_RTOL`` of the trace);
        * a joint ``<limit>`` has ``lower > upper`` (rad, or m for prismatic joints; absent
          ones are 0 as in urdfdom), a non-finite ``lower``, ``upper``, ``velocity``
          (rad/s or m/s) or ``effort`` (N m or N), a negative velocity or effort, or an
          ``acceleration`` (rad/s^2 or m/s^2, a project extension) that is not finite > 0;
        * a moving joint's ``<axis xyz>`` is not three finite numbers or has zero length
          (a fixed joint's axis is ignored, as urdfdom does: exporters write "0 0 0" there).
    """
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            _check_inertial(f"{path}: link '{link.get('name')}'", inertial)
    for joint in root.findall("joint"):
        where = f"{path}: joint '{joint.get('name')}'"
        limit = joint.find("limit")
        if limit is not None:
            _check_limit(where, joint.get("type"), limit)
        if joint.get("type") in AXIS_TYPES:
            _check_axis(where, joint)


def check_mimic(path: Path, root: ET.Element, modelled) -> None:
    """Refuse a ``<mimic>`` coupling that involves a joint of ``modelled`` (the arm and wheel
    joints, which the models take as independent); joints outside them (a gripper's
    fingers) may mimic each other."""
    for joint in root.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and {joint.get("name"), mimic.get("joint")} & set(modelled):
            raise PlannerError(
                f"{path}: joint '{joint.get('name')}' {_tag(mimic)}: an arm or wheel joint in a mimic "
                "coupling is not modelled; expected independent joints"
            )


def _check_axis(where: str, joint: ET.Element) -> None:
    """An ``<axis xyz>`` of three finite numbers and non-zero length (absent: urdfdom's x)."""
    axis = joint.find("axis")
    if axis is None or axis.get("xyz") is None:
        return
    try:
        xyz = [float(v) for v in axis.get("xyz").split()]
    except ValueError:
        xyz = []
    if len(xyz) != 3 or not all(map(math.isfinite, xyz)):
        raise PlannerError(f"{where} {_tag(axis)}: expected three finite numbers")
    if math.hypot(*xyz) < AXIS_MIN_NORM:
        raise PlannerError(f"{where} {_tag(axis)}: expected a non-zero axis")


# markup that ElementTree (the physics check) and urdfdom (Pinocchio's model) read differently
DECLARATIONS = (b"<!DOCTYPE", b"<!ENTITY")


def refuse_declarations(urdf: Path) -> None:
    """Refuse a URDF with a DOCTYPE or entity declarations: ElementTree expands internal
    entities and urdfdom does not, so the file's checks and the model built from it would
    read different values (a mass of ``&m;`` checked as 30 kg, modelled as none)."""
    try:
        head = urdf.read_bytes()
    except OSError as exc:
        raise PlannerError(f"{urdf}: cannot read: {exc.strerror or exc}") from None
    for mark in DECLARATIONS:
        if mark in head.upper():
            raise PlannerError(
                f"{urdf}: a {mark.decode()[2:]} declaration; expected a URDF without DOCTYPE or entities "
                "(Pinocchio's parser does not expand them, so its model would differ from the file's values)"
            )
