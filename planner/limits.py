"""Physical limits of a plan: one source, the URDF, optionally tightened by a problem.

The URDF gives joint position, velocity and effort limits (and, as this project's
extension, an ``acceleration`` attribute on ``<limit>``), and the wheels' effort and
velocity limits. A problem's optional ``[limits]`` table may only tighten them, and
sets the collision margin and pairs excluded from the collision check. Every planner
and the validity check read :class:`Limits`; nothing else holds a limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import PlannerError

# the collision margin a problem's [limits] does not set: this fraction of the arm's length
# stretched out (robot.arm_length), e.g. 2.0 cm for the ETS-VII arm's 2.85 m, 1.4 cm for a
# 2 m arm: a margin scaled to the robot rather than one distance for every arm
CLEARANCE_FRACTION = 0.007
LIMIT_SLACK = 1e-9  # a tightened limit equal to the URDF's up to round-off is accepted


@dataclass(frozen=True)
class LimitsTable:
    """Schema of a problem's optional ``[limits]`` table (each entry tightens the URDF's).

    lower, upper : joint angle limits, one per arm joint [rad] (``lower_deg`` in degrees)
    velocity, acceleration, effort : per arm joint [rad/s, rad/s^2, N m]: one number for
        every joint or one per joint
    wheel_effort, wheel_velocity : per wheel [N m, rad/s], one number or one per wheel
    clearance_m : smallest allowed distance between checked collision pairs [m]; default
        :data:`CLEARANCE_FRACTION` of the arm's length
    exclude_pairs : link pairs left out of the collision check, e.g. [["link4", "link7"]]
    """

    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None
    velocity: float | tuple[float, ...] | None = None
    acceleration: float | tuple[float, ...] | None = None
    effort: float | tuple[float, ...] | None = None
    wheel_effort: float | tuple[float, ...] | None = None
    wheel_velocity: float | tuple[float, ...] | None = None
    clearance_m: float | None = None
    exclude_pairs: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Limits:
    """Resolved limits of one robot for one problem; arrays in arm-joint (n,) or wheel (nr,) order.

    Angles in rad, rates in rad/s, accelerations in rad/s^2, torques in N m, distances in m.
    ``inf`` means unlimited (continuous joints, a URDF without an acceleration attribute).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray
    wheel_effort: np.ndarray
    wheel_velocity: np.ndarray
    clearance_m: float
    exclude_pairs: tuple[tuple[str, str], ...] = ()


# the checks a plan's limits make, by Limits field (also the [limits] key that sets it):
# (field, the check's name, the robot's joints)
CHECKS = (
    ("velocity", "rate", "arm_joints"),
    ("acceleration", "acceleration", "arm_joints"),
    ("effort", "torque", "arm_joints"),
    ("wheel_effort", "wheel torque", "wheel_joints"),
    ("wheel_velocity", "wheel speed", "wheel_joints"),
)
WHEEL_CHECKS = tuple(check for _, check, joints in CHECKS if joints == "wheel_joints")


def not_given(limits: Limits, robot, wheels: bool = True) -> dict[str, list[str]]:
    """The limit checks ``limits`` cannot make, and the joints they miss.

    A joint has no limit where neither the URDF (none, 0 or a placeholder, see
    :data:`planner.model.robot.PLACEHOLDER_LIMIT`) nor the problem's ``[limits]`` gives a
    finite one.

    Parameters
    ----------
    limits : Limits
    robot : planner.model.robot.Robot
    wheels : bool
        Include the wheel checks (RW mode).

    Returns
    -------
    dict
        {check name: the joints without that limit}, in :data:`CHECKS` order; a check with
        every joint limited is left out.
    """
    out = {}
    for field, check, joints in CHECKS:
        if check in WHEEL_CHECKS and not wheels:
            continue
        names = getattr(robot, joints)
        missing = [names[i] for i in np.flatnonzero(~np.isfinite(np.asarray(getattr(limits, field), dtype=float)))]
        if missing:
            out[check] = missing
    return out


def _who(check: str, names: list[str], robot) -> str:
    """A check's joints (or bodies) as a phrase: 'every arm joint', 'every wheel', or their names."""
    joints = next((j for _, c, j in CHECKS if c == check), None)  # None: clearance, whose names are bodies
    if joints is not None and names == list(getattr(robot, joints)):
        return "every wheel" if joints == "wheel_joints" else "every arm joint"
    return ", ".join(names)


def not_given_text(missing: dict[str, list[str]], robot) -> str:
    """Checks and what they miss as one phrase.

    Parameters
    ----------
    missing : dict
        {check: joints or bodies}, as :func:`not_given` (or
        :func:`planner.model.validity.not_checked`) gives it.
    robot : planner.model.robot.Robot

    Returns
    -------
    str
        e.g. ``acceleration (every arm joint), torque (Joint_2), clearance (Link_3)``.
    """
    return ", ".join(f"{check} ({_who(check, names, robot)})" for check, names in missing.items())


def limit_keys(missing) -> list[str]:
    """The ``[limits]`` keys that set the checks of ``missing`` (check names)."""
    return [field for field, check, _ in CHECKS if check in missing]


def _tightened(
    urdf: np.ndarray, value, names, key: str, where: str, upper: bool = True, positive: bool = True
) -> np.ndarray:
    """The table's value for ``key`` checked against the URDF's (it may only tighten them).

    ``upper``: the value is an upper bound (else a lower one); ``positive``: it must be > 0
    (rates, accelerations, torques; not joint angles).
    """
    if value is None:
        return urdf
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise PlannerError(f"{where}.{key}: expected finite numbers, got {value!r}")
    if arr.ndim == 0:
        arr = np.full(urdf.shape, float(arr))
    elif arr.shape != urdf.shape:
        raise PlannerError(f"{where}.{key}: expected one number or {len(names)} (one per {', '.join(names)})")
    looser = arr > urdf + LIMIT_SLACK if upper else arr < urdf - LIMIT_SLACK
    if np.any(looser):
        i = int(np.flatnonzero(looser)[0])
        raise PlannerError(
            f"{where}.{key}: {names[i]} {arr[i]:g} is looser than the URDF's {urdf[i]:g}; [limits] may only tighten"
        )
    if not positive:
        return arr
    if np.any(arr <= 0):
        i = int(np.flatnonzero(arr <= 0)[0])
        raise PlannerError(f"{where}.{key}: {names[i]} {arr[i]:g}: expected a limit > 0")
    return arr


def default_clearance(robot) -> float:
    """The collision margin [m] of a problem whose ``[limits]`` sets none: :data:`CLEARANCE_FRACTION`
    of the arm's length stretched out."""
    return CLEARANCE_FRACTION * robot.arm_length


def resolve(robot, table: LimitsTable | None, where: str = "[limits]") -> Limits:
    """The robot's URDF limits tightened by a problem's ``[limits]`` table.

    Parameters
    ----------
    robot : planner.model.robot.Robot
    table : LimitsTable or None
        The problem's table; None: the URDF's limits and the default margin.
    where : str
        Prefix of error messages (file and table).
    """
    t = table or LimitsTable()
    arm, wheels = robot.arm_joints, robot.wheel_joints
    lower = _tightened(robot.lower, t.lower, arm, "lower", where, upper=False, positive=False)
    upper = _tightened(robot.upper, t.upper, arm, "upper", where, positive=False)
    bad = np.flatnonzero(lower > upper)
    if bad.size:
        raise PlannerError(f"{where}: joint {arm[bad[0]]} has lower {lower[bad[0]]:g} > upper {upper[bad[0]]:g} rad")
    for key in ("wheel_effort", "wheel_velocity"):
        if getattr(t, key) is not None and not wheels:
            raise PlannerError(f"{where}.{key}: {robot.name} has no reaction wheels; expected no wheel limit")
    links = robot.frames  # the URDF's links (joint names would match no collision pair)
    for i, pair in enumerate(t.exclude_pairs):
        unknown = [n for n in pair if n not in links]
        if unknown:
            raise PlannerError(
                f"{where}.exclude_pairs[{i}]: unknown link '{unknown[0]}'; expected two of {', '.join(links)}"
            )
        if pair[0] == pair[1]:
            raise PlannerError(f"{where}.exclude_pairs[{i}]: '{pair[0]}' paired with itself; expected two links")
    # + 0.0: a margin of -0.0 is 0 (and prints as 0)
    clearance_m = (default_clearance(robot) if t.clearance_m is None else t.clearance_m) + 0.0
    if not clearance_m >= 0:  # NaN too
        raise PlannerError(f"{where}.clearance_m: expected a margin >= 0 m, got {clearance_m:g}")
    return Limits(
        lower=lower,
        upper=upper,
        velocity=_tightened(robot.velocity_limit, t.velocity, arm, "velocity", where),
        acceleration=_tightened(robot.acceleration_limit, t.acceleration, arm, "acceleration", where),
        effort=_tightened(robot.effort_limit, t.effort, arm, "effort", where),
        wheel_effort=_tightened(robot.wheel_effort_limit, t.wheel_effort, wheels, "wheel_effort", where),
        wheel_velocity=_tightened(robot.wheel_velocity_limit, t.wheel_velocity, wheels, "wheel_velocity", where),
        clearance_m=clearance_m,
        exclude_pairs=tuple(tuple(p) for p in t.exclude_pairs),
    )
