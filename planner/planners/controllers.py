"""Joint-velocity laws of the paper's maneuvers as CasADi functions ``(t, q) -> qdot``.

Every law is built from the robot's symbolic kinematics (``robot.sym``) and handed to
:func:`planner.model.trajectory.integrate_law`. Shared pieces:

* fifth-order (quintic) rest-to-rest profiles, symbolic and numeric, and the joint-space
  trajectories built from them;
* damped least squares (DLS) with the damping switched on only near a singularity;
* the inspection law of eq. (7) and the conventional inverse / transpose Jacobian laws.

The elbow law of eqs. (10)-(11) is in :mod:`planner.planners.rns_path`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.momentum import axis_rotation, reduced_blocks
from planner.model.trajectory import Trajectory

# ----------------------------------------------------------------- profiles


def quintic_sx(t, t0: float, duration: float):
    """Quintic rest-to-rest profile s(t) in [0, 1] and its rate [1/s] (CasADi SX).

    s = 10 tau^3 - 15 tau^4 + 6 tau^5 with tau = (t - t0) / duration clipped to [0, 1].
    """
    tau = ca.fmin(ca.fmax((t - t0) / duration, 0.0), 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    sd = 30 * tau**2 * (1 - tau) ** 2 / duration
    return s, sd


def quintic_profile(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives in tau, tau in [0, 1]."""
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    return s, 30 * tau**2 * (1 - tau) ** 2, 60 * tau * (1 - tau) * (1 - 2 * tau)


def quintic_np(t, t0: float, duration: float):
    """Numeric twin of :func:`quintic_sx`: s (K,) and sdot (K,) [1/s] at times ``t`` (K,)."""
    s, ds, _ = quintic_profile(np.clip((np.asarray(t, dtype=float) - t0) / duration, 0.0, 1.0))
    return s, ds / duration


def joint_interpolation(q_a, q_b, t0: float, duration: float) -> Trajectory:
    """Straight joint-space line from ``q_a`` to ``q_b`` (n,) [rad] with a quintic profile over [t0, t0 + duration]."""
    q_a, q_b = np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float)

    def sampler(ts):
        s, sd = quintic_np(ts, t0, duration)
        return q_a + np.outer(s, q_b - q_a), np.outer(sd, q_b - q_a)

    return Trajectory(t0, t0 + duration, sampler)


def shifted(traj: Trajectory, t0: float) -> Trajectory:
    """The same motion starting at time ``t0`` [s]."""
    off = traj.t0 - t0
    return Trajectory(t0, traj.t1 - off, lambda ts: traj.sample(ts + off))


def reversed_in_time(traj: Trajectory, t0: float) -> Trajectory:
    """The motion played backwards from time ``t0``: q(t) = p(t_end - (t - t0)), qdot = -p'.

    A reactionless path stays reactionless when reversed (M~_wm (-qdot) = 0).
    """
    end = traj.t1

    def sampler(ts):
        q, qd = traj.sample(end - (ts - t0))
        return q, -qd

    return Trajectory(t0, t0 + traj.t1 - traj.t0, sampler)


# ------------------------------------------------------------ linear algebra


def dls_solve(jac, rhs, damping: float, threshold: float):
    """Damped least-squares solution x = J^T (J J^T + lambda^2 E)^-1 b (SX).

    The damping follows Nakamura and Hanafusa: lambda^2 = damping^2 (1 - w / threshold)^2
    when the manipulability w = sqrt(det(J J^T)) falls below ``threshold``, zero
    otherwise, so away from singularities the law is the exact pseudoinverse.

    Parameters
    ----------
    jac : SX (m, k) with m <= k, rows scaled to comparable units
    rhs : SX (m,)
    damping : largest damping (same units as the singular values of ``jac``)
    threshold : manipulability below which damping starts
    """
    jjt = ca.mtimes(jac, jac.T)
    w = ca.sqrt(ca.fmax(ca.det(jjt), 0.0))
    lam2 = ca.if_else(w < threshold, damping**2 * (1 - w / threshold) ** 2, 0.0)
    reg = jjt + lam2 * ca.SX.eye(jac.shape[0])
    return ca.mtimes(jac.T, ca.solve(reg, rhs)), ca.mtimes(jac.T, ca.solve(reg, jac))


def coupling_sx(robot):
    """Symbolic M~_wm(q) (3, n) of eq. (2)."""
    return reduced_blocks(robot.sym.A, robot.n, robot.nr)["Mwm"]


def orientation_error_sx(rot, rot_des):
    """Orientation error e = 1/2 sum_i r_i x r_des,i (3,) [rad] in the base frame (small-angle rotation vector)."""
    return 0.5 * sum(ca.cross(rot[:, i], rot_des[:, i]) for i in range(3))


def axis_rotation_np(axis, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) about unit ``axis`` by ``angle`` [rad]."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def embed_rates(robot, index, values):
    """Full joint-rate vector (n,) with ``values`` at ``index`` and zero elsewhere (SX)."""
    qd = ca.SX.zeros(robot.n)
    for k, i in enumerate(index):
        qd[int(i)] = values[k]
    return qd


# ------------------------------------------------------------ eq. (7) etc.


def _orientation_reference(robot, frame: str, q0, axis, angle: float, duration: float, t):
    """Desired rotation R_d(t) = Rot(axis, angle s(t)) R_0 and feed-forward rate omega_d (base frame)."""
    axis = np.asarray(axis, dtype=float)
    norm = np.linalg.norm(axis)
    if norm < 1e-12:
        raise PlannerError("rotation axis must be non-zero")
    axis = axis / norm
    r0 = np.asarray(robot.frame(q0, frame)[1])
    s, sd = quintic_sx(t, 0.0, duration)
    rot_des = ca.mtimes(axis_rotation(axis, angle * s), ca.DM(r0))
    return rot_des, angle * sd * ca.DM(axis)


@dataclass(frozen=True)
class InspectionSettings:
    """Gains, DLS and frames of the inspection law of eq. (7) (:func:`inspection_law`).

    k_g : gradient gain of the wrist-position stabilisation [1/(m^2 s)]
    weight : diagonal (3,) of A (eq. 8)
    k_o : orientation feedback gain [1/s] (0 = the paper's pure feed-forward)
    damping, threshold : DLS damping and the manipulability below which it starts (:func:`dls_solve`)
    camera : the frame that turns; wrist : the wrist centre held in place
    """

    k_g: float
    weight: tuple[float, float, float]
    k_o: float
    damping: float
    threshold: float
    camera: str = "camera"
    wrist: str = "wrist"


def inspection_law(robot, q0, axis, angle: float, duration: float, settings: InspectionSettings) -> ca.Function:
    """Eq. (7): reactionless end-tip orientation control with wrist-position stabilisation.

    qdot = G^+ [0; omega_ref] + k_g P_G (A J_Wv)^T dx_W with G = [M~_wm; J_w] (6, n).
    The momentum rows are scaled by |M~_wm(q0)| (this leaves the exact solution
    unchanged and balances the DLS damping); omega_ref = omega_d + k_o e_o adds
    orientation feedback [1/s] to the paper's feed-forward; dx_W = x_W(q0) - x_W.
    The camera turns by ``angle`` [rad] about ``axis`` (base frame) over ``duration`` [s].
    """
    t = ca.SX.sym("t")
    sym = robot.sym
    camera, wrist = settings.camera, settings.wrist
    q0 = robot.check_q(q0, "initial configuration")
    mwm = coupling_sx(robot)
    scale = float(np.linalg.norm(robot.momentum_matrices(q0)[1], 2))
    jac = ca.vertcat(mwm / scale, sym.frame_jw[camera])
    rot_des, w_des = _orientation_reference(robot, camera, q0, axis, angle, duration, t)
    w_ref = w_des + settings.k_o * orientation_error_sx(sym.frame_rot[camera], rot_des)
    task, jpj = dls_solve(jac, ca.vertcat(ca.SX.zeros(3), w_ref), settings.damping, settings.threshold)
    proj = ca.SX.eye(robot.n) - jpj
    xw0 = ca.DM(np.asarray(robot.frame(q0, wrist)[0]).ravel())
    dx = xw0 - sym.frame_pos[wrist]
    grad = ca.mtimes(ca.mtimes(ca.diag(ca.DM(settings.weight)), sym.frame_jv[wrist]).T, dx)
    qd = task + settings.k_g * ca.mtimes(proj, grad)
    return ca.Function("inspection_law", [t, sym.q], [qd], ["t", "q"], ["qdot"])


def wrist_orientation_law(
    robot, q0, axis, angle: float, duration: float, k_o: float, damping: float, threshold: float, camera: str = "camera"
) -> ca.Function:
    """Conventional inverse-Jacobian orientation control with the wrist joints only (paper Fig. 5b).

    qdot_W = J_w,W^-1 (omega_d + k_o e_o) (DLS near wrist singularities); the positioning
    subchain is frozen.
    """
    t = ca.SX.sym("t")
    sym = robot.sym
    q0 = robot.check_q(q0, "initial configuration")
    rot_des, w_des = _orientation_reference(robot, camera, q0, axis, angle, duration, t)
    w_ref = w_des + k_o * orientation_error_sx(sym.frame_rot[camera], rot_des)
    jw = sym.frame_jw[camera][:, [int(i) for i in robot.wrist_index]]
    sol, _ = dls_solve(jw, w_ref, damping, threshold)
    qd = embed_rates(robot, robot.wrist_index, sol)
    return ca.Function("wrist_ik_law", [t, sym.q], [qd], ["t", "q"], ["qdot"])


def _task_reference(robot, frame: str, q0, target, duration: float, t):
    x0 = np.asarray(robot.frame(q0, frame)[0]).ravel()
    delta = ca.DM(np.asarray(target, dtype=float) - x0)
    s, sd = quintic_sx(t, 0.0, duration)
    return ca.DM(x0) + delta * s, delta * sd


def inverse_jacobian_law(
    robot, q0, target, duration: float, gain: float, damping: float, threshold: float, frame: str = "camera"
) -> ca.Function:
    """IJ-C: qdot_P = J_P^+ (xdot_d + K e), e = x_d(t) - x, straight quintic line to ``target`` [m].

    Positioning subchain only (the minimum-norm pseudoinverse resolves its redundancy);
    ``gain`` K [1/s].
    """
    t = ca.SX.sym("t")
    sym = robot.sym
    x_d, xd_d = _task_reference(robot, frame, robot.check_q(q0, "initial configuration"), target, duration, t)
    jv = sym.frame_jv[frame][:, [int(i) for i in robot.positioning_index]]
    sol, _ = dls_solve(jv, xd_d + gain * (x_d - sym.frame_pos[frame]), damping, threshold)
    qd = embed_rates(robot, robot.positioning_index, sol)
    return ca.Function("inverse_jacobian_law", [t, sym.q], [qd], ["t", "q"], ["qdot"])


def transpose_jacobian_law(robot, q0, target, duration: float, gain: float, frame: str = "camera") -> ca.Function:
    """TJ-C: qdot_P = K J_P^T (x_d(t) - x), the same straight quintic line; ``gain`` K [1/(m^2 s)]."""
    t = ca.SX.sym("t")
    sym = robot.sym
    x_d, _ = _task_reference(robot, frame, robot.check_q(q0, "initial configuration"), target, duration, t)
    jv = sym.frame_jv[frame][:, [int(i) for i in robot.positioning_index]]
    qd = embed_rates(robot, robot.positioning_index, gain * ca.mtimes(jv.T, x_d - sym.frame_pos[frame]))
    return ca.Function("transpose_jacobian_law", [t, sym.q], [qd], ["t", "q"], ["qdot"])
