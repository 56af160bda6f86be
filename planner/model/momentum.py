"""Symbolic momentum equations of a free-floating robot, built from a Pinocchio model.

The base is held at the identity pose and every quantity is expressed in the base
frame. The joint tree of the Pinocchio model (placements, motion subspaces, body
inertias) is walked once to build CasADi SX expressions of

* the locked-base-pose inertia ``M`` over ``[v_b, omega_b, qdot_arm, phidot_wheels]``
  (the same matrix as Pinocchio's CRBA with the base at identity), and
* its reduced form (eq. 2): base linear velocity eliminated with ``p = 0``,
  ``A = M[3:, 3:] - M[3:, :3] M_v^-1 M[:3, 3:]`` over ``[omega_b, qdot, phidot]``,

from which M~_w, M~_wm, M~_wr, M~_m, M~_r, Lambda_m and Lambda_r (eq. 15) follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from planner.errors import PlannerError


def skew(v):
    """Skew-symmetric matrix ``[v x]`` of a 3-vector (CasADi or numpy)."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def axis_rotation(axis: np.ndarray, angle):
    """Rodrigues rotation matrix (3, 3) about a constant unit ``axis`` (3,) by a symbolic ``angle`` [rad] (CasADi)."""
    k = skew(ca.DM(axis))
    return ca.DM.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


def motion_axis(model: pin.Model, jid: int) -> tuple[str, np.ndarray]:
    """Kind ('revolute' or 'prismatic') and unit axis of a one-dof joint, in its frame."""
    jmodel = model.joints[jid]
    if jmodel.nv != 1:
        raise PlannerError(
            f"joint '{model.names[jid]}' ({jmodel.shortname()}) has {jmodel.nv} dofs; "
            "only one-dof revolute, continuous or prismatic joints are supported"
        )
    jdata = jmodel.createData()
    jmodel.calc(jdata, pin.neutral(model))
    s = np.asarray(jdata.S).reshape(6)
    lin, ang = s[:3], s[3:]
    if np.linalg.norm(ang) > 1e-12 and np.linalg.norm(lin) < 1e-12:
        return "revolute", ang / np.linalg.norm(ang)
    if np.linalg.norm(lin) > 1e-12 and np.linalg.norm(ang) < 1e-12:
        return "prismatic", lin / np.linalg.norm(lin)
    raise PlannerError(f"joint '{model.names[jid]}' ({jmodel.shortname()}) is neither revolute nor prismatic")


@dataclass(frozen=True)
class SymbolicKinematics:
    """SX expressions of one robot at the arm configuration ``q`` (wheels at rest).

    Attributes
    ----------
    q : ca.SX, (n,)
        Arm joint angles [rad], in the order of ``Robot.arm_joints``.
    M : ca.SX, (6 + n + nr, 6 + n + nr)
        Locked-base-pose inertia over ``[v_b, omega_b, qdot, phidot]``, base frame.
    A : ca.SX, (3 + n + nr, 3 + n + nr)
        Reduced inertia over ``[omega_b, qdot, phidot]`` (eq. 2 elimination).
    frame_pos, frame_rot, frame_jv, frame_jw : dict[str, ca.SX]
        Position (3,), rotation (3, 3), linear (3, n) and angular (3, n)
        Jacobians of the named frames in the base frame.
    joint_rot, joint_origin : dict[int, ca.SX]
        Per Pinocchio joint id: rotation (3, 3) and origin (3,) of the joint's frame
        (after its motion) in the base frame; the root is the identity.
    link_com, link_jv, link_jw, link_mass, link_inertia : list
        Per body with mass: CoM position (3,), CoM Jacobians (3, n), mass [kg]
        and rotational inertia about the CoM in the base frame (3, 3).
    """

    q: ca.SX
    M: ca.SX
    A: ca.SX
    n: int
    nr: int
    frame_pos: dict
    frame_rot: dict
    frame_jv: dict
    frame_jw: dict
    joint_pos: list
    joint_rot: dict
    joint_origin: dict
    link_com: list
    link_jv: list
    link_jw: list
    link_mass: list
    link_inertia: list


def _jacobians(chain: list, ndof: int, point):
    """Linear (3, ndof) and angular (3, ndof) Jacobians of a ``point`` moved by the joints of ``chain``."""
    jv = ca.SX.zeros(3, ndof)
    jw = ca.SX.zeros(3, ndof)
    for col, kind, axis, origin in chain:
        if kind == "revolute":
            jw[:, col] = axis
            jv[:, col] = ca.cross(axis, point - origin)
        else:
            jv[:, col] = axis
    return jv, jw


def _inertia(model: pin.Model, rot: dict, pos: dict, chain: dict, n: int, ndof: int) -> tuple[ca.SX, tuple[list, ...]]:
    """The locked-base-pose inertia M (6 + ndof square), summed over the bodies with mass, and the
    lists (link_com, link_jv, link_jw, link_mass, link_inertia) of :class:`SymbolicKinematics`."""
    big = 6 + ndof
    M = ca.SX.zeros(big, big)
    link_com, link_jv, link_jw, link_mass, link_inertia = [], [], [], [], []
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        mass = float(inertia.mass)
        if mass <= 0.0:
            continue
        r = rot[jid]
        com = pos[jid] + r @ ca.DM(inertia.lever)
        ic = r @ ca.DM(inertia.inertia) @ r.T
        jv, jw = _jacobians(chain[jid], ndof, com)
        # body velocity: v_com = v_b + omega x com + Jv qd ; omega_body = omega + Jw qd
        # i.e. v_com = [E, -[com x], Jv] x, omega_body = [0, E, Jw] x
        Pv = ca.horzcat(ca.SX.eye(3), -skew(com), jv)
        Pw = ca.horzcat(ca.SX.zeros(3, 3), ca.SX.eye(3), jw)
        M += mass * (Pv.T @ Pv) + Pw.T @ ic @ Pw
        if any(col < n for col, *_ in chain[jid]):  # bodies moved by the arm (eqs. 9, 22)
            link_com.append(com)
            link_jv.append(jv[:, :n])
            link_jw.append(jw[:, :n])
            link_mass.append(mass)
            link_inertia.append(ic)
    return M, (link_com, link_jv, link_jw, link_mass, link_inertia)


def _frame_kinematics(model: pin.Model, frames: list[str], rot: dict, pos: dict, chain: dict, n: int, ndof: int):
    """The dicts (frame_pos, frame_rot, frame_jv, frame_jw) of :class:`SymbolicKinematics`, by frame name."""
    frame_pos, frame_rot, frame_jv, frame_jw = {}, {}, {}, {}
    for name in frames:
        if not model.existFrame(name):
            raise PlannerError(f"frame '{name}' not found in the URDF")
        fr = model.frames[model.getFrameId(name)]
        jid = fr.parentJoint
        p = pos[jid] + rot[jid] @ ca.DM(fr.placement.translation)
        frame_pos[name] = p
        frame_rot[name] = rot[jid] @ ca.DM(fr.placement.rotation)
        jv, jw = _jacobians(chain[jid], ndof, p)
        frame_jv[name] = jv[:, :n]
        frame_jw[name] = jw[:, :n]
    return frame_pos, frame_rot, frame_jv, frame_jw


def build_symbolic(model: pin.Model, arm_ids: list[int], wheel_ids: list[int], frames: list[str]) -> SymbolicKinematics:
    """Walk the Pinocchio joint tree and build the SX momentum and kinematics expressions.

    Parameters
    ----------
    model : pinocchio.Model
        Model with a free-flyer root joint (joint index 1).
    arm_ids, wheel_ids : list of int
        Pinocchio joint indices of the arm and reaction-wheel joints.
    frames : list of str
        Frame names whose kinematics are wanted (for example ``wrist``, ``camera``).
    """
    n, nr = len(arm_ids), len(wheel_ids)
    q = ca.SX.sym("q", n)
    ndof = n + nr
    col_of = {jid: k for k, jid in enumerate(arm_ids)}
    col_of.update({jid: n + k for k, jid in enumerate(wheel_ids)})

    # pose of each joint frame in the base frame; the root (free-flyer) is the identity
    rot = {1: ca.SX.eye(3)}
    pos = {1: ca.SX.zeros(3)}
    # for each joint: list of (dof column, kind, world axis, world origin) of its ancestors
    chain = {1: []}
    for jid in range(2, model.njoints):
        parent = model.parents[jid]
        if parent < 1:
            raise PlannerError(f"joint '{model.names[jid]}' is not below the root link")
        placement = model.jointPlacements[jid]
        r_p, p_p = rot[parent], pos[parent]
        r0 = r_p @ ca.DM(placement.rotation)
        p0 = p_p + r_p @ ca.DM(placement.translation)
        kind, axis = motion_axis(model, jid)
        angle = q[col_of[jid]] if jid in arm_ids else 0.0  # wheels at rest
        world_axis = r0 @ ca.DM(axis)
        if kind == "revolute":
            rot[jid] = r0 @ axis_rotation(axis, angle)
            pos[jid] = p0
        else:
            rot[jid] = r0
            pos[jid] = p0 + world_axis * angle
        chain[jid] = chain[parent] + ([(col_of[jid], kind, world_axis, p0)] if jid in col_of else [])

    M, (link_com, link_jv, link_jw, link_mass, link_inertia) = _inertia(model, rot, pos, chain, n, ndof)
    Mv = M[:3, :3]
    A = M[3:, 3:] - M[3:, :3] @ ca.solve(Mv, M[:3, 3:])
    frame_pos, frame_rot, frame_jv, frame_jw = _frame_kinematics(model, frames, rot, pos, chain, n, ndof)
    joint_pos = [pos[jid] for jid in arm_ids]
    return SymbolicKinematics(
        q=q,
        M=M,
        A=A,
        n=n,
        nr=nr,
        frame_pos=frame_pos,
        frame_rot=frame_rot,
        frame_jv=frame_jv,
        frame_jw=frame_jw,
        joint_pos=joint_pos,
        joint_rot=rot,
        joint_origin=pos,
        link_com=link_com,
        link_jv=link_jv,
        link_jw=link_jw,
        link_mass=link_mass,
        link_inertia=link_inertia,
    )


def reduced_blocks(A, n: int, nr: int) -> dict:
    """Split the reduced inertia ``A`` (3 + n + nr square) into the named blocks of eqs. (2), (13).

    Returns ``Mw`` (3, 3), ``Mwm`` (3, n), ``Mwr`` (3, nr), ``Mm`` (n, n), ``Mr`` (nr, nr).
    Works on CasADi and numpy matrices alike.
    """
    if isinstance(A, np.ndarray):  # batched numpy (..., k, k)
        return {
            "Mw": A[..., :3, :3],
            "Mwm": A[..., :3, 3 : 3 + n],
            "Mwr": A[..., :3, 3 + n :],
            "Mm": A[..., 3 : 3 + n, 3 : 3 + n],
            "Mr": A[..., 3 + n :, 3 + n :],
        }
    return {
        "Mw": A[:3, :3],
        "Mwm": A[:3, 3 : 3 + n],
        "Mwr": A[:3, 3 + n :],
        "Mm": A[3 : 3 + n, 3 : 3 + n],
        "Mr": A[3 + n :, 3 + n :],
    }


def energy_inertia(A, n: int, nr: int):
    """Lambda_m and Lambda_r of eq. (15) from the reduced inertia: SX, or batched numpy (..., k, k).

    Lambda_r = M~_wm^T W^+ M~_wm with W = M~_wr M~_r^-1 M~_wr^T: the wheel kinetic energy
    needed to hold the base still (omega_b = 0), per unit joint rate. With B = M~_wr of full
    column rank, W^+ = B (B^T B)^-1 M~_r (B^T B)^-1 B^T: only nr x nr solves, so fewer than
    three wheels (a planar robot, W singular off the wheel axes) work too, in SX as in numpy.
    """
    b = reduced_blocks(A, n, nr)
    if nr == 0:
        raise PlannerError("Lambda_r needs reaction wheels; the robot has none")
    if isinstance(A, np.ndarray):
        wr, wm = b["Mwr"], b["Mwm"]
        proj = np.linalg.solve(np.swapaxes(wr, -1, -2) @ wr, np.swapaxes(wr, -1, -2) @ wm)  # (B^T B)^-1 B^T M~_wm
        return b["Mm"], np.swapaxes(proj, -1, -2) @ b["Mr"] @ proj
    proj = ca.solve(b["Mwr"].T @ b["Mwr"], b["Mwr"].T @ b["Mwm"])
    return b["Mm"], proj.T @ b["Mr"] @ proj


def held_base_inertia(A, n: int, nr: int):
    """Inertia of the kinetic energy with the wheels holding the base: Lambda_m + Lambda_r (eq. 15).

    T = qdot^T (Lambda_m + Lambda_r) qdot / 2 [J] for rates qdot [rad/s]. Without wheels
    nothing holds the base and this is the arm's own M~_m. SX or batched numpy, as
    :func:`energy_inertia`; (n, n) or (..., n, n).
    """
    if nr == 0:
        return reduced_blocks(A, n, nr)["Mm"]
    lam_m, lam_r = energy_inertia(A, n, nr)
    return lam_m + lam_r


def free_floating_torque(A, q, qdot, qddot, n: int, nr: int):
    """Arm joint torques (n,) [N m] of the free-floating robot at zero momentum, wheels locked (SX).

    With the base momentum zero the base motion is eliminated (Routh reduction: at zero
    momentum the gyroscopic term vanishes), and the arm moves as a system with the
    generalized inertia H(q) = M~_m - M~_wm^T M~_w^-1 M~_wm (eq. 2's blocks, wheels at
    rest): tau = H qddot + dH/dt qdot - 1/2 d(qdot^T H qdot)/dq.

    A : the reduced inertia (3 + n + nr square) as an SX expression of ``q`` (n,)
    qdot, qddot : SX (n,) joint rates [rad/s] and accelerations [rad/s^2]
    """
    b = reduced_blocks(A, n, nr)
    H = b["Mm"] - b["Mwm"].T @ ca.solve(b["Mw"], b["Mwm"])
    coriolis = ca.jtimes(H @ qdot, q, qdot) - ca.gradient(ca.dot(qdot, H @ qdot), q) / 2
    return H @ qddot + coriolis
