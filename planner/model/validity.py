"""Physical validity of a record (SPEC "Physical validity"), on the record's own samples.

Shares nothing with the planners: it reads a record's ``t``, ``q``, ``qdot`` (and the
wheels' rates in RW mode), the Pinocchio model and the :class:`planner.limits.Limits`,
and computes clearance by coal distances, limit margins and ratios, rates both as recorded
and as the positions' mean rates between samples (motion between samples is not hidden by
the recorded rates), accelerations by differencing the recorded rates, and joint torques by inverse dynamics of the
free-floating system (zero gravity, zero momentum) with Pinocchio's CRBA and RNEA.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planner.errors import PlannerError
from planner.limits import not_given
from planner.model.collision import CollisionModel, configurations
from planner.model.drift import body_momentum, inertial_momentum

ANALYSIS_MODE = "analysis"
WINDOW = 16  # samples per clearance window; windows whose lower bound clears are not evaluated densely


# relative slack of a ratio check: a saturated wheel rides its torque limit, and the
# torque that inverse dynamics recovers from its differenced recorded rates is off by
# up to 5e-7 of it (measured on ptp-3phase rns-3phase in RW mode)
LIMIT_TOLERANCE = 1e-5


def _worst(values: np.ndarray, t: np.ndarray, names, limit: np.ndarray, what: str, unit: str) -> list[str]:
    """One violation line per joint whose |value| exceeds its limit: the worst instant."""
    lines = []
    ratio = np.abs(values) / limit
    for k in np.flatnonzero(ratio.max(axis=0) > 1.0 + LIMIT_TOLERANCE):
        i = int(ratio[:, k].argmax())
        lines.append(
            f"{what} {names[k]}: {abs(values[i, k]):.4g} {unit} at t = {t[i]:.3f} s > limit {limit[k]:.4g} {unit}"
        )
    return lines


def _ratio(values: np.ndarray, limit: np.ndarray) -> float | None:
    if values.size == 0 or not np.any(np.isfinite(limit)):
        return None
    return float((np.abs(values) / limit).max())


def rates_between(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean joint rates between consecutive distinct samples (M, n) [rad/s] and the start
    time of each interval (M,) [s]: what the positions alone say about the motion between
    samples, a lower bound on its peak rate whatever the recorded rates claim."""
    keep = np.r_[True, np.diff(t) > 0]  # a sample repeated at a phase boundary spans no time
    ts, qs = t[keep], q[keep]
    if len(ts) < 2:
        return np.zeros((0, q.shape[1])), ts[:0]
    return np.diff(qs, axis=0) / np.diff(ts)[:, None], ts[:-1]


def accelerations(t: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """Joint accelerations (N, n) [rad/s^2] by second-order differences of the recorded rates."""
    if len(t) < 3:
        return np.zeros_like(qdot)
    # a sample repeated at a phase boundary would divide by zero: difference the distinct
    # times and give the repeats their first sample's value
    ts, first, inverse = np.unique(t, return_index=True, return_inverse=True)
    if len(ts) < 3:
        return np.zeros_like(qdot)
    return np.gradient(qdot[first], ts, axis=0, edge_order=2)[inverse]


def inverse_dynamics(robot, q, qdot, qddot, phidot=None, phiddot=None, momentum=None) -> np.ndarray:
    """Joint torques (N, n + nr) [N m] of the free-floating robot along a motion.

    No external wrench acts on the base and the linear momentum is zero: the base twist is
    M_bb^-1 ([0, L_b] - M_bm [qdot, phidot]) with the angular momentum ``momentum`` L_b
    (N, 3) in the base frame [N m s] (default zero), and the base acceleration makes the
    base rows of RNEA vanish. Pinocchio's free-flyer velocity in the base frame; gravity zero.
    """
    model = robot.model.copy()
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    nr = robot.nr
    idx = robot.velocity_index()[6:]
    N = len(q)
    phidot = np.zeros((N, nr)) if phidot is None else phidot
    phiddot = np.zeros((N, nr)) if phiddot is None else phiddot
    qp = configurations(robot, q)
    joint_v = np.hstack([qdot, phidot])
    joint_a = np.hstack([qddot, phiddot])
    M = np.empty((N, model.nv, model.nv))
    for i in range(N):
        M[i] = pin.crba(model, data, qp[i])
    M = np.triu(M) + np.swapaxes(np.triu(M, 1), 1, 2)  # CRBA fills the upper triangle
    M_bb, M_bj = M[:, :6, :6], M[:, :6][:, :, idx]
    v = np.zeros((N, model.nv))
    v[:, idx] = joint_v
    spatial = np.zeros((N, 6))
    if momentum is not None:
        spatial[:, 3:] = momentum
    v[:, :6] = np.linalg.solve(M_bb, spatial[..., None] - M_bj @ joint_v[:, :, None])[..., 0]
    a = np.zeros((N, model.nv))
    a[:, idx] = joint_a
    rows = np.empty((N, model.nv))
    for i in range(N):
        rows[i] = pin.rnea(model, data, qp[i], v[i], a[i])
    a_base = -np.linalg.solve(M_bb, rows[:, :6, None])
    return rows[:, idx] + (np.swapaxes(M_bj, 1, 2) @ a_base)[..., 0]


def clearance(cmodel: CollisionModel, t: np.ndarray, q: np.ndarray):
    """The exact smallest clearance over the samples, with its pair and sample.

    Pair distances are evaluated at window ends; a window is evaluated at every sample
    only when its Lipschitz lower bound (per pair: ``cmodel.pair_lipschitz`` times the
    joint ranges in the window) could hide a sample below the smallest clearance found.
    Returns (min [m], index of its pair in ``cmodel.pairs``, its sample index, d (N,)
    with NaN at samples that did not need evaluating).
    """
    N = len(t)
    d = np.full(N, np.nan)
    pair = np.zeros(N, dtype=int)
    if not cmodel.pairs:
        return float("inf"), 0, 0, np.full(N, np.inf)
    ends = np.unique(np.r_[np.arange(0, N, WINDOW), N - 1])
    per_pair = cmodel.pair_distances(q[ends])
    d[ends], pair[ends] = per_pair.min(axis=1), per_pair.argmin(axis=1)
    lows = []
    for w, (a, b) in enumerate(zip(ends[:-1], ends[1:])):
        span = q[a : b + 1].max(axis=0) - q[a : b + 1].min(axis=0)
        low = np.maximum(per_pair[w], per_pair[w + 1]) - cmodel.pair_lipschitz @ span
        lows.append((float(low.min()), a, b))
    for low, a, b in sorted(lows):
        if low >= np.nanmin(d):
            break
        inner = np.arange(a + 1, b)
        if inner.size:
            d[inner], pair[inner] = cmodel.clearance(q[inner])
    i = int(np.nanargmin(d))
    return float(d[i]), int(pair[i]), i, d


# [rad] beyond this a continuous joint's angle has lost its precision (sin and cos of 1e20
# are noise): refused as no configuration
MAX_JOINT_ANGLE_RAD = 1e6


def check_joint_limits(robot, lower, upper, q, where: str, fmt: str = ".2f") -> None:
    """Refuse a configuration ``q`` (n,) [rad] outside ``lower``/``upper`` (n,) [rad], or
    beyond :data:`MAX_JOINT_ANGLE_RAD` (a continuous joint has no limits): one line naming
    ``where``, the first joint out and its limits, in degrees formatted by ``fmt``."""
    for k in np.flatnonzero(np.abs(q) > MAX_JOINT_ANGLE_RAD):
        raise PlannerError(
            f"{where}: joint {robot.arm_joints[k]} = {q[k]:.3g} rad; expected an angle within "
            f"+-{MAX_JOINT_ANGLE_RAD:g} rad"
        )
    for k in np.flatnonzero((q < lower) | (q > upper)):
        raise PlannerError(
            f"{where}: joint {robot.arm_joints[k]} = {np.rad2deg(q[k]):{fmt}} deg is outside its limits "
            f"[{np.rad2deg(lower[k]):{fmt}}, {np.rad2deg(upper[k]):{fmt}}] deg"
        )


def check_configuration(robot, limits, q, where: str, cmodel: CollisionModel | None = None) -> None:
    """Refuse a problem's configuration outside the joint limits or in collision.

    Raises PlannerError naming ``where`` (file and key), the joint and its limit, or the
    colliding pair and its penetration depth.
    """
    q = np.asarray(q, dtype=float)
    check_joint_limits(robot, limits.lower, limits.upper, q, where)
    cmodel = cmodel or CollisionModel(robot, limits.exclude_pairs)
    d, pidx = cmodel.clearance(q[None, :])
    if d[0] < 0:
        pair = cmodel.pairs[int(pidx[0])]
        raise PlannerError(
            f"{where}: the configuration is in collision: {pair.a} and {pair.b} overlap by {-d[0]:.3f} m"
        )


def not_checked(limits, robot, wheels: bool, cmodel: CollisionModel) -> dict[str, list[str]]:
    """The checks :func:`check` cannot make on a robot's plans.

    Parameters
    ----------
    limits : planner.limits.Limits
    robot : planner.model.robot.Robot
    wheels : bool
        RW mode: the wheel checks count.
    cmodel : CollisionModel

    Returns
    -------
    dict
        {check: the joints without its limit (:func:`planner.limits.not_given`), and for
        ``clearance`` the bodies without collision geometry}; empty when every check is made.
    """
    out = not_given(limits, robot, wheels)
    if cmodel.bare:
        out["clearance"] = list(cmodel.bare)
    return out


def not_checked_note(block: dict | None) -> str:
    """`` (acceleration, torque not checked)`` for a validity block that could not make those
    checks (its ``not_checked``), else ``""``."""
    missing = (block or {}).get("not_checked") or {}
    return f" ({', '.join(missing)} not checked)" if missing else ""


def verdict(block: dict | None) -> str:
    """Short text of a validity block for tables: ``yes``, ``NO (k)`` (k violations) or ``-``;
    with the checks it could not make, e.g. ``yes (acceleration not checked)``."""
    if not block or block.get("valid") is None:
        return "-"
    return ("yes" if block["valid"] else f"NO ({len(block['violations'])})") + not_checked_note(block)


def clearance_text(block: dict | None) -> str:
    """Smallest clearance, its pair and the margin it is checked against, e.g. ``0.025 m
    link5-link7 (margin 0.02)`` (``-`` without one)."""
    if not block or block.get("min_clearance_m") is None:
        return "-"
    text = f"{block['min_clearance_m']:.3f} m {'-'.join(block.get('clearance_pair') or [])}".strip()
    margin = block.get("clearance_margin_m")
    return text if margin is None else f"{text} (margin {margin:.3g})"


def not_applicable() -> dict:
    """The validity block of an analysis record (a sweep or a table: no trajectory to check)."""
    return {"valid": None, "violations": [], "note": "analysis record: no trajectory of its own"}


def record_dynamics(record: dict, robot):
    """The accelerations and torques of a record's samples, as :func:`check` judges them:
    qddot (N, n) and, in RW mode (``mode == "rw"``), phiddot (N, nr) by
    :func:`accelerations` (else None), and tau (N, n + nr) [N m] by :func:`inverse_dynamics`
    (the wheels' rates enter the arm's torques)."""
    t = np.asarray(record["t"], dtype=float)
    q = np.asarray(record["q"], dtype=float)
    qdot = np.asarray(record["qdot"], dtype=float)
    wheels = record.get("mode") == "rw" and robot.nr > 0
    phidot = np.asarray(record["wheel_rate"], dtype=float) if wheels else None
    qddot = accelerations(t, qdot)
    phiddot = accelerations(t, phidot) if wheels else None
    return qddot, phiddot, inverse_dynamics(robot, q, qdot, qddot, phidot, phiddot, record_momentum(record))


def record_momentum(record: dict) -> np.ndarray | None:
    """The angular momentum (N, 3) [N m s] in the base frame at a record's samples, from its
    ``initial_momentum`` (start attitude's base frame; absent: zero) and ``base_quat``; None at zero."""
    initial = np.asarray(record.get("initial_momentum") or np.zeros(3), dtype=float)
    if not np.any(initial):
        return None
    quat = np.asarray(record["base_quat"], dtype=float)
    return body_momentum(quat, inertial_momentum(quat[0], initial))


def _non_finite(quantities: dict, t: np.ndarray) -> list[str]:
    """One violation per quantity (N, k) with a NaN or infinite sample: a ratio of such a
    sample is no number, and a check that cannot be made is no pass."""
    out = []
    for name, values in quantities.items():
        bad = ~np.isfinite(np.asarray(values, dtype=float)).reshape(len(t), -1).all(axis=1)
        if bad.any():
            out.append(
                f"{name}: not finite (NaN or inf) at {int(bad.sum())} sample(s) from t = {t[np.argmax(bad)]:.3f} s"
            )
    return out


def check(record: dict, robot, limits, cmodel: CollisionModel | None = None) -> dict:
    """The ``validity`` block of a trajectory record (SPEC "Physical validity").

    Parameters
    ----------
    record : dict
        A result record with ``t`` (N,) [s], ``q``, ``qdot`` (N, n) [rad, rad/s] and, in RW
        mode (``mode == "rw"``), ``wheel_rate`` (N, nr) [rad/s].
    robot : planner.model.robot.Robot
    limits : planner.limits.Limits
    cmodel : CollisionModel, optional
        Reused between records of one robot; built from ``limits`` otherwise.
    """
    t = np.asarray(record["t"], dtype=float)
    q = np.asarray(record["q"], dtype=float)
    qdot = np.asarray(record["qdot"], dtype=float)
    wheels = record.get("mode") == "rw" and robot.nr > 0
    phidot = np.asarray(record["wheel_rate"], dtype=float) if wheels else None
    qddot, _, tau = record_dynamics(record, robot)
    names = robot.arm_joints
    margin = np.minimum(q - limits.lower, limits.upper - q)
    violations = []
    for k in np.flatnonzero(margin.min(axis=0) < 0):
        i = int(margin[:, k].argmin())
        side = "lower" if q[i, k] < limits.lower[k] else "upper"
        bound = limits.lower[k] if side == "lower" else limits.upper[k]
        violations.append(
            f"position {names[k]}: {q[i, k]:.4f} rad at t = {t[i]:.3f} s beyond the {side} limit {bound:.4f} rad"
        )
    violations += _worst(qdot, t, names, limits.velocity, "rate", "rad/s")
    between, t_between = rates_between(t, q)
    violations += _worst(between, t_between, names, limits.velocity, "rate between samples", "rad/s")
    violations += _worst(qddot, t, names, limits.acceleration, "acceleration", "rad/s^2")
    violations += _worst(tau[:, : robot.n], t, names, limits.effort, "torque", "N m")
    quantities = {"position": q, "rate": qdot, "acceleration": qddot, "torque": tau}
    if wheels:
        quantities["wheel speed"] = phidot
    violations += _non_finite(quantities, t)
    cmodel = cmodel or CollisionModel(robot, limits.exclude_pairs)
    dmin, pidx, imin, _ = clearance(cmodel, t, q)
    pair = [cmodel.pairs[pidx].a, cmodel.pairs[pidx].b] if cmodel.pairs else None
    t_clear = float(t[imin]) if cmodel.pairs else None
    if dmin < limits.clearance_m:
        violations.append(
            f"clearance {pair[0]}-{pair[1]}: {dmin:.4f} m at t = {t[imin]:.3f} s < margin {limits.clearance_m:.4g} m"
        )
    block = {
        "min_clearance_m": dmin,
        "clearance_pair": pair,
        "clearance_t": t_clear,
        "clearance_margin_m": limits.clearance_m,
        "joint_limit_margin_rad": float(margin.min()),
        "max_rate_ratio": _ratio(np.vstack([qdot, between]), limits.velocity),
        "max_accel_ratio": _ratio(qddot, limits.acceleration),
        "max_torque_ratio": _ratio(tau[:, : robot.n], limits.effort),
    }
    block["not_checked"] = not_checked(limits, robot, wheels, cmodel)
    if wheels:
        wheel_names = robot.wheel_joints
        block["max_rw_torque_ratio"] = _ratio(tau[:, robot.n :], limits.wheel_effort)
        block["max_rw_speed_ratio"] = _ratio(phidot, limits.wheel_velocity)
        violations += _worst(tau[:, robot.n :], t, wheel_names, limits.wheel_effort, "wheel torque", "N m")
        violations += _worst(phidot, t, wheel_names, limits.wheel_velocity, "wheel speed", "rad/s")
    return {"valid": not violations, **block, "violations": violations}
