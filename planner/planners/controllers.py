"""Joint-velocity laws of the paper's maneuvers as CasADi functions ``(t, q) -> qdot``.

Every law is built from the robot's symbolic kinematics (``robot.sym``) and handed to
:func:`planner.model.simulate.integrate_law`. Shared pieces:

* fifth-order (quintic) rest-to-rest profiles, symbolic and numeric;
* damped least squares (DLS) with the damping switched on only near a singularity;
* the elbow law of eqs. (10)-(11) along the 1-D reaction null space of the
  positioning subchain, with a geometric pre-trace that finds how far the path can
  go before an algorithmic singularity or a turning point of the fold joint;
* the inspection law of eq. (7) and the conventional inverse / transpose Jacobian laws.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.guards import DIV_GUARD
from planner.model.momentum import reduced_blocks, skew
from planner.model.rns import cofactor_null_vector
from planner.model.simulate import Trajectory, integrate_law

# ----------------------------------------------------------------- profiles


def quintic_sx(t, t0: float, duration: float):
    """Quintic rest-to-rest profile s(t) in [0, 1] and its rate [1/s] (CasADi SX).

    s = 10 tau^3 - 15 tau^4 + 6 tau^5 with tau = (t - t0) / duration clipped to [0, 1].
    """
    tau = ca.fmin(ca.fmax((t - t0) / duration, 0.0), 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    sd = 30 * tau**2 * (1 - tau) ** 2 / duration
    return s, sd


def quintic_np(t, t0: float, duration: float):
    """Numeric twin of :func:`quintic_sx`: s (K,) and sdot (K,) [1/s] at times ``t`` (K,)."""
    tau = np.clip((np.asarray(t, dtype=float) - t0) / duration, 0.0, 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2 / duration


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


def _axis_rotation_sx(axis: np.ndarray, angle):
    k = skew(ca.DM(axis))
    return ca.DM.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * ca.mtimes(k, k)


def _embed(robot, index, values):
    """Full joint-rate vector (n,) with ``values`` at ``index`` and zero elsewhere (SX)."""
    qd = ca.SX.zeros(robot.n)
    for k, i in enumerate(index):
        qd[int(i)] = values[k]
    return qd


# --------------------------------------------------------- eqs. (10)-(11)


@dataclass(frozen=True)
class FoldPath:
    """A reactionless path of the positioning subchain driven by its fold (elbow) joint.

    traj : the motion on [0, duration] (eqs. 10-11)
    target : the fold angle asked for [rad]
    reached : the fold angle the path reaches at the end [rad]
    limited : True when the path stops short of ``target`` (singularity or turning point)
    min_singular_value : smallest singular value of M~_wm,P along the pre-traced path [kg m^2]
    max_gain : largest |dq_P / dtheta_fold| = |n| / |n_fold| along it
    fold : index of the fold joint in the arm
    """

    traj: Trajectory
    target: float
    reached: float
    limited: bool
    min_singular_value: float
    max_gain: float
    fold: int

    def info(self, prefix: str) -> dict:
        """Record fields describing the path, keys prefixed by ``prefix``."""
        return {
            f"{prefix}_fold_target_rad": self.target,
            f"{prefix}_fold_reached_rad": self.reached,
            f"{prefix}_fold_limited": self.limited,
            f"{prefix}_min_singular_value": self.min_singular_value,
            f"{prefix}_max_path_gain": self.max_gain,
        }


def _null_vector_sx(robot):
    return cofactor_null_vector(coupling_sx(robot)[:, [int(i) for i in robot.positioning_index]])


def fold_index(robot, fold_joint: str | None) -> tuple[int, int]:
    """Index of the fold joint in the arm and within the positioning subchain (default: its last joint)."""
    name = fold_joint or robot.positioning_joints[-1]
    if name not in robot.positioning_joints:
        raise PlannerError(
            f"fold joint '{name}' is not in the positioning subchain ({', '.join(robot.positioning_joints)})"
        )
    k = robot.positioning_joints.index(name)
    return int(robot.positioning_index[k]), k


def elbow_law(robot, k_fold: int, theta0: float, theta1: float, duration: float, k_p: float) -> ca.Function:
    """Eqs. (10)-(11): qdot_P = theta_f,ref / n_f * n, theta_f,ref = theta_f,des' + k_p (theta_f,des - theta_f).

    ``n`` is the cofactor null vector of M~_wm,P (the positioning columns of the whole
    arm's coupling matrix at the current q); the wrist joints stay frozen. The desired
    fold angle moves from ``theta0`` to ``theta1`` [rad] with a quintic profile over
    ``duration`` [s]; ``k_p`` [1/s] is the feedback gain.
    """
    t = ca.SX.sym("t")
    q = robot.sym.q
    nvec = _null_vector_sx(robot)
    s, sd = quintic_sx(t, 0.0, duration)
    i_fold = int(robot.positioning_index[k_fold])
    ref = (theta1 - theta0) * sd + k_p * (theta0 + (theta1 - theta0) * s - q[i_fold])
    qd = _embed(robot, robot.positioning_index, ref / nvec[k_fold] * nvec)
    return ca.Function("elbow_law", [t, q], [qd], ["t", "q"], ["qdot"])


def _path_law(robot, k_fold: int, span: float, gain_cap: float) -> ca.Function:
    """Geometric RNS path dq/dsigma = span * n / n_f, sigma in [0, 1] (the fold angle moves by ``span``).

    |n_f| is floored at |n| / ``gain_cap`` so the trace stays finite past a turning point
    (n_f -> 0); nodes beyond the cut are discarded by :func:`fold_path` anyway.
    """
    sig = ca.SX.sym("sigma")
    nvec = _null_vector_sx(robot)
    nf = nvec[k_fold]
    floor = ca.norm_2(nvec) / gain_cap
    safe = ca.if_else(ca.fabs(nf) < floor, ca.if_else(nf < 0, -floor, floor), nf)
    qd = _embed(robot, robot.positioning_index, span * nvec / safe)
    return ca.Function("rns_path", [sig, robot.sym.q], [qd])


def fold_path(
    robot,
    q0,
    fold_joint: str | None,
    target: float,
    duration: float,
    k_p: float,
    min_singular_value: float,
    max_gain: float,
    trace_step: float,
    dt: float,
) -> FoldPath:
    """Reactionless fold/unfold motion from ``q0`` toward fold angle ``target`` (paper 4.2.2, 4.3).

    The 1-D reaction null space of the positioning subchain ends where M~_wm,P loses
    rank (an algorithmic singularity: the null space becomes 2-D and the path
    branches) and cannot be parametrised by the fold angle where n_f -> 0 (the fold
    angle turns back). The path is first traced geometrically in the fold angle (step
    ``trace_step`` [rad]); it is cut at the first node where the smallest singular
    value of M~_wm,P drops below ``min_singular_value`` [kg m^2] or the gain
    |n| / |n_f| exceeds ``max_gain``. The time law of eqs. (10)-(11) then drives the fold
    angle to the reachable end with a quintic profile over ``duration`` [s].
    """
    q0 = robot.check_q(q0, "initial configuration")
    i_fold, k_fold = fold_index(robot, fold_joint)
    theta0 = float(q0[i_fold])
    span = target - theta0
    if abs(span) < 1e-9:
        raise PlannerError(f"the fold joint is already at its target {np.rad2deg(target):.2f} deg")
    nodes = max(2, int(np.ceil(abs(span) / trace_step)))
    pre = integrate_law(_path_law(robot, k_fold, span, 10.0 * max_gain), q0, 0.0, 1.0, 1.0 / nodes)
    sig = np.linspace(0.0, 1.0, nodes + 1)
    qs, _ = pre.sample(sig)
    _, mwm = robot.momentum_batch(qs)
    mp = mwm[:, :, robot.positioning_index]
    sv = np.linalg.svd(mp, compute_uv=False)[:, -1]
    nv = cofactor_null_vector(mp)
    gain = np.linalg.norm(nv, axis=1) / np.maximum(np.abs(nv[:, k_fold]), DIV_GUARD)
    bad = np.flatnonzero((sv < min_singular_value) | (gain > max_gain) | ~np.isfinite(gain))
    if bad.size and bad[0] == 0:
        raise PlannerError(
            f"the reactionless path cannot start: sigma_min(M~_wm,P) = {sv[0]:.3g} kg m^2, "
            f"|n|/|n_fold| = {gain[0]:.3g} at the initial configuration"
        )
    last = bad[0] - 1 if bad.size else nodes
    reached = float(qs[last, i_fold])
    law = elbow_law(robot, k_fold, theta0, reached, duration, k_p)
    traj = integrate_law(law, q0, 0.0, duration, dt)
    return FoldPath(
        traj=traj,
        target=float(target),
        reached=reached,
        limited=bool(bad.size),
        min_singular_value=float(sv[: last + 1].min()),
        max_gain=float(gain[: last + 1].max()),
        fold=i_fold,
    )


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
    rot_des = ca.mtimes(_axis_rotation_sx(axis, angle * s), ca.DM(r0))
    return rot_des, angle * sd * ca.DM(axis)


def inspection_law(
    robot,
    q0,
    axis,
    angle: float,
    duration: float,
    k_g: float,
    weight,
    k_o: float,
    damping: float,
    threshold: float,
    camera: str = "camera",
    wrist: str = "wrist",
) -> ca.Function:
    """Eq. (7): reactionless end-tip orientation control with wrist-position stabilisation.

    qdot = G^+ [0; omega_ref] + k_g P_G (A J_Wv)^T dx_W with G = [M~_wm; J_w] (6, n).
    The momentum rows are scaled by |M~_wm(q0)| (this leaves the exact solution
    unchanged and balances the DLS damping); omega_ref = omega_d + k_o e_o adds
    orientation feedback [1/s] to the paper's feed-forward; dx_W = x_W(q0) - x_W.
    ``weight`` is the diagonal of A.
    """
    t = ca.SX.sym("t")
    sym = robot.sym
    q0 = robot.check_q(q0, "initial configuration")
    mwm = coupling_sx(robot)
    scale = float(np.linalg.norm(robot.momentum_matrices(q0)[1], 2))
    jac = ca.vertcat(mwm / scale, sym.frame_jw[camera])
    rot_des, w_des = _orientation_reference(robot, camera, q0, axis, angle, duration, t)
    w_ref = w_des + k_o * orientation_error_sx(sym.frame_rot[camera], rot_des)
    task, jpj = dls_solve(jac, ca.vertcat(ca.SX.zeros(3), w_ref), damping, threshold)
    proj = ca.SX.eye(robot.n) - jpj
    xw0 = ca.DM(np.asarray(robot.frame(q0, wrist)[0]).ravel())
    dx = xw0 - sym.frame_pos[wrist]
    grad = ca.mtimes(ca.mtimes(ca.diag(ca.DM(weight)), sym.frame_jv[wrist]).T, dx)
    qd = task + k_g * ca.mtimes(proj, grad)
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
    qd = _embed(robot, robot.wrist_index, sol)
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
    qd = _embed(robot, robot.positioning_index, sol)
    return ca.Function("inverse_jacobian_law", [t, sym.q], [qd], ["t", "q"], ["qdot"])


def transpose_jacobian_law(robot, q0, target, duration: float, gain: float, frame: str = "camera") -> ca.Function:
    """TJ-C: qdot_P = K J_P^T (x_d(t) - x), the same straight quintic line; ``gain`` K [1/(m^2 s)]."""
    t = ca.SX.sym("t")
    sym = robot.sym
    x_d, _ = _task_reference(robot, frame, robot.check_q(q0, "initial configuration"), target, duration, t)
    jv = sym.frame_jv[frame][:, [int(i) for i in robot.positioning_index]]
    qd = _embed(robot, robot.positioning_index, gain * ca.mtimes(jv.T, x_d - sym.frame_pos[frame]))
    return ca.Function("transpose_jacobian_law", [t, sym.q], [qd], ["t", "q"], ["qdot"])


def frame_positions(robot, frame: str, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions (K, 3) [m] and rotations (K, 3, 3) of ``frame`` at configurations ``qs`` (K, n)."""
    f = robot.f_frame(frame)
    fm = f.map(len(qs))
    pos, rot = fm(np.asarray(qs, dtype=float).T)[:2]
    pos = np.array(pos).T
    rot = np.array(rot).reshape(3, len(qs), 3).transpose(1, 0, 2)  # map stacks (3, 3) blocks side by side
    return pos, rot


# ------------------------------------------------------------- geometry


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
