"""The base attitude of a system that carries angular momentum (after a capture, a tumble).

No external torque acts, so the angular momentum ``L`` [N m s] about the centre of mass is
constant in the inertial frame. In the base frame it reads ``R^T L``, and the base's
momentum rows (eq. 2 with the wheels locked) become

    M~_w omega_b + M~_wm qdot = R^T L,   so   omega_b = M~_w^-1 R^T L + c,

where ``c = -M~_w^-1 M~_wm qdot`` is the rate the arm alone gives (zero momentum). Unlike
zero momentum, the attitude feeds back into the rate: the RKMK4 step here evaluates the
rate at each stage's attitude, compiled by CasADi (the simulator runs it over the steps).

The *drift* is the base's motion under the momentum with the arm's coupling removed
(``c = 0``): what a reactionless arm (``M~_wm qdot = 0``) leaves. A plan's attitude
deviation is measured from it, so that "reactionless" keeps its meaning: the arm adds no
base rotation beyond the drift the momentum already causes. With zero momentum the drift
is the start attitude.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planner.errors import FieldError, PlannerError
from planner.model.attitude import quat_to_rot

# the step's parameters per interval: the rate map (P row-major, 9; c, 3) at the start,
# the midpoint and the end of the interval
STAGE_WIDTH = 12
STEP_PARAMETERS = 3 * STAGE_WIDTH
SMALL_ANGLE = 1e-6  # [rad] below it exp's sin(a/2)/a takes its series (as attitude.quat_exp)
# [rad] the most a drifting base may turn in one step: RKMK4's local error is of its fifth power
MAX_STEP_ROTATION = 0.01


def _quat_mul(a, b):
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    return ca.vertcat(
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _quat_exp(v):
    angle = ca.norm_2(v)
    safe = ca.if_else(angle < SMALL_ANGLE, 1.0, angle)
    coef = ca.if_else(angle < SMALL_ANGLE, 0.5 - angle**2 / 48.0, ca.sin(safe / 2) / safe)
    return ca.vertcat(coef * v, ca.cos(angle / 2))


def _to_body(quat, vec):
    """R^T vec for the base-to-inertial rotation of ``quat`` [x, y, z, w]."""
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    rot = ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        ca.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        ca.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )
    return rot.T @ vec


def _dexpinv(u, w):
    c1 = ca.cross(u, w)
    return w + 0.5 * c1 + ca.cross(u, c1) / 12.0


def feedback_step(h: float, momentum) -> ca.Function:
    """One RKMK4 step ``(quat (4), p (36)) -> quat`` with the base rate fed back from the attitude.

    Parameters
    ----------
    h : float
        Step [s].
    momentum : (3,) array_like
        The system's angular momentum, inertial frame [N m s].

    The parameters ``p`` are, for the interval's start, midpoint and end in turn, the rate
    map ``omega_b = P R^T L + c``: ``P`` (3, 3) [1/(kg m^2)] row-major and ``c`` (3,)
    [rad/s] (see :func:`rate_map_columns`).
    """
    quat = ca.SX.sym("quat", 4)
    p = ca.SX.sym("p", STEP_PARAMETERS)
    moment = ca.DM(np.asarray(momentum, dtype=float).reshape(3, 1))

    def rate(stage, attitude):
        base = stage * STAGE_WIDTH
        rate_map = ca.reshape(p[base : base + 9], 3, 3).T
        return rate_map @ _to_body(attitude, moment) + p[base + 9 : base + 12]

    def at(omega):
        return _quat_mul(quat, _quat_exp(omega))

    k1 = rate(0, quat)
    k2 = _dexpinv(0.5 * h * k1, rate(1, at(0.5 * h * k1)))
    k3 = _dexpinv(0.5 * h * k2, rate(1, at(0.5 * h * k2)))
    k4 = _dexpinv(h * k3, rate(2, at(h * k3)))
    nxt = at(h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))
    return ca.Function("rkmk4_momentum", [quat, p], [nxt / ca.norm_2(nxt)])


def rate_map_columns(P: np.ndarray, c: np.ndarray, P_mid: np.ndarray, c_mid: np.ndarray) -> np.ndarray:
    """The parameters (N, 36) of :func:`feedback_step` for N steps.

    Parameters
    ----------
    P, c : (N + 1, 3, 3), (N + 1, 3)
        The rate map at the nodes.
    P_mid, c_mid : (N, 3, 3), (N, 3)
        The rate map at the step midpoints.
    """
    N = len(P_mid)

    def stage(rate_map, offset):
        return np.concatenate([rate_map.reshape(len(rate_map), 9), offset], axis=1)

    return np.concatenate([stage(P[:N], c[:N]), stage(P_mid, c_mid), stage(P[1:], c[1:])], axis=1)


def body_momentum(quat: np.ndarray, momentum) -> np.ndarray:
    """The inertial angular momentum ``momentum`` (3,) in the base frame at each attitude: (N, 3)."""
    return np.einsum("kji,j->ki", quat_to_rot(np.asarray(quat, dtype=float)), np.asarray(momentum, dtype=float))


def inertial_momentum(quat0, momentum_base) -> np.ndarray:
    """The angular momentum (3,) in the inertial frame from its value in the start attitude's base frame."""
    return quat_to_rot(np.asarray(quat0, dtype=float)) @ np.asarray(momentum_base, dtype=float)


def check_resolved(omega: np.ndarray, h: float) -> None:
    """FieldError (key ``momentum``) where the base turns more than :data:`MAX_STEP_ROTATION`
    in one step: the fed-back RKMK4 step would not resolve the tumble."""
    turn = float(np.linalg.norm(omega, axis=1).max()) * h
    if not turn <= MAX_STEP_ROTATION:
        raise FieldError(
            "momentum",
            f"the base turns {turn:.3g} rad in one {h:g} s simulation step (at most {MAX_STEP_ROTATION:g}), "
            "too fast for the integration to resolve; expected a smaller momentum (or a smaller dt)",
        )


def initial_momentum(momentum, wheels: bool, wheel_momentum) -> np.ndarray:
    """The ``momentum`` argument of :func:`planner.model.simulate.simulate` as (3,), refused where it does not apply."""
    value = np.zeros(3) if momentum is None else np.asarray(momentum, dtype=float)
    if value.shape != (3,) or not np.all(np.isfinite(value)):
        raise PlannerError(f"simulate: momentum must be three finite numbers [N m s], got {momentum!r}")
    if np.any(value != 0) and (wheels or wheel_momentum is not None):
        raise PlannerError(
            "simulate: an initial angular momentum applies to free-floating mode; in RW mode eq. (26)'s wheels "
            "hold a base that carries none"
        )
    return value
