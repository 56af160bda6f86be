"""Kinetic energy under zero base-attitude deviation (paper section 5).

* Lambda = Lambda_m + Lambda_r (eq. 15): the joint-space inertia of the kinetic energy
  when reaction wheels hold the base still, batched over configurations, and the
  link-wise form of eqs. (9), (22)-(23) as an independent cross-check.
* The local minimum-energy motion (eq. 16): the smallest singular vector of Lambda.
* C_err (eq. 17): direction cosine between that motion and the reactionless motion
  (the cofactor null vector of the coupling inertia of a subchain with a 1-D RNS).
* T_sum, T_max (eqs. 24-25) of any record. The wheel compensation of eq. (26) is the
  simulator's (:func:`planner.model.zero_momentum.wheel_momentum_demand`).

Notation as in :mod:`planner.model.momentum`: ``A`` is the reduced inertia over
``[omega_b, qdot, phidot]``; ``W = M~_wr M~_r^-1 M~_wr^T`` is the wheels' capacity to
absorb angular momentum (``I_r E`` for three equal orthogonal wheels).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from planner.analysis.jacobi import JACOBI_SWEEPS, smallest_eigenpair_sx, smallest_eigenvalue_sx
from planner.errors import PlannerError
from planner.model.guards import DIV_GUARD
from planner.model.momentum import reduced_blocks, skew
from planner.model.rns import cofactor_null_vector
from planner.model.robot import load_robot
from planner.record import absolute_path


# ----------------------------------------------------------------- Lambda (eq. 15)
def wheel_capacity_pinv(A: np.ndarray, n: int, nr: int) -> np.ndarray:
    """W^+ (3, 3), the pseudo-inverse of ``W = M~_wr M~_r^-1 M~_wr^T`` [1 / (kg m^2)].

    A pseudo-inverse so that fewer than three wheels work: a planar arm needs only the
    wheel about the plane normal; the wheels then absorb the momentum they can
    (minimum-norm wheel rates), which is all of it when M~_wm has no other rows.
    """
    if nr == 0:
        raise PlannerError("Lambda_r needs reaction wheels; the robot has none")
    b = reduced_blocks(A, n, nr)
    w = b["Mwr"] @ np.linalg.solve(b["Mr"], np.swapaxes(b["Mwr"], -1, -2))
    return np.linalg.pinv(w, rcond=1e-12, hermitian=True)


def lambdas_batch(A: np.ndarray, n: int, nr: int) -> tuple[np.ndarray, np.ndarray]:
    """Lambda_m and Lambda_r of eq. (15) from reduced inertias.

    Parameters
    ----------
    A : (N, 3+n+nr, 3+n+nr) or (3+n+nr, 3+n+nr)
        Reduced inertias (``robot.reduced_batch``); base linear motion eliminated.
    n, nr : int
        Arm and wheel joint counts.

    Returns
    -------
    lam_m, lam_r : (N, n, n) [kg m^2]
        ``Lambda_m = M~_m`` and ``Lambda_r = M~_wm^T W^+ M~_wm`` (``= I_r^-1 M~_wm^T M~_wm``
        for three equal orthogonal wheels).
    """
    b = reduced_blocks(np.asarray(A, dtype=float), n, nr)
    wp = wheel_capacity_pinv(np.asarray(A, dtype=float), n, nr)
    mwm = b["Mwm"]
    return b["Mm"].copy(), np.swapaxes(mwm, -1, -2) @ wp @ mwm


def lambda_batch(A: np.ndarray, n: int, nr: int) -> np.ndarray:
    """Lambda = Lambda_m + Lambda_r (eq. 15), shape (N, n, n) [kg m^2]."""
    lam_m, lam_r = lambdas_batch(A, n, nr)
    return lam_m + lam_r


def robot_lambda(robot, Q) -> np.ndarray:
    """Lambda (eq. 15) of ``robot`` at configurations ``Q`` (N, n) [rad] -> (N, n, n)."""
    (A,) = robot.reduced_batch(np.atleast_2d(np.asarray(Q, dtype=float)))
    return lambda_batch(A, robot.n, robot.nr)


def constant_wheel_capacity_pinv(robot, probes: int = 4, seed: int = 0) -> np.ndarray:
    """W^+ (3, 3) of a robot whose wheels sit on the base (W independent of q).

    Raises PlannerError when W changes with the configuration (wheels on the arm):
    the compiled maps below embed W^+ as a constant.
    """
    rng = np.random.default_rng(seed)
    Q = np.vstack([np.zeros(robot.n), rng.uniform(-np.pi, np.pi, (probes, robot.n))])
    (A,) = robot.reduced_batch(Q)
    wp = wheel_capacity_pinv(A, robot.n, robot.nr)
    if np.abs(wp - wp[0]).max() > 1e-9 * max(np.abs(wp[0]).max(), DIV_GUARD):
        raise PlannerError(f"{robot.urdf.name}: wheel coupling M~_wr changes with q; wheels must be on the base")
    return wp[0]


def linkwise_lambda_function(robot) -> ca.Function:
    """q (n,) -> (Lambda_m, Lambda_r) from link quantities, eqs. (9), (22)-(23).

    Lambda_m = sum_i (m_i J_vi^T J_vi + J_wi^T I_i J_wi) - m_C J_C^T J_C and
    Lambda_r = M~_wm^T W^+ M~_wm with M~_wm of eq. (9). The ``m_C`` terms are the base
    linear motion, which eqs. (22)-(23) leave out "for simplicity"; eq. (23) as printed
    also shows only the ``i = j`` products of the square of eq. (9): the full quadratic
    form needs the ``i != j`` cross terms too, which this function keeps.
    """
    s = robot.sym
    n = robot.n
    m_c = robot.mass
    lam_m = ca.SX.zeros(n, n)
    coupling = ca.SX.zeros(3, n)
    momentum = ca.SX.zeros(3, n)  # m_C J_C = sum m_i J_vi
    first = ca.SX.zeros(3, 1)  # m_C r_C = sum m_i r_i (base and wheels sit at fixed points)
    for com, jv, jw, mass, inertia in zip(s.link_com, s.link_jv, s.link_jw, s.link_mass, s.link_inertia):
        lam_m += mass * (jv.T @ jv) + jw.T @ inertia @ jw
        coupling += inertia @ jw + mass * (skew(com) @ jv)
        momentum += mass * jv
        first += mass * com
    # bodies the arm does not move (base, wheels) still add to m_C r_C
    static = _static_first_moment(robot)
    first += ca.DM(static)
    coupling -= skew(first / m_c) @ momentum  # eq. (9): - m_C [r_C x] J_C
    lam_m -= (momentum.T @ momentum) / m_c
    wp = ca.DM(constant_wheel_capacity_pinv(robot))
    lam_r = coupling.T @ wp @ coupling
    return ca.Function("linkwise_lambda", [s.q], [lam_m, lam_r, coupling], ["q"], ["Lm", "Lr", "Mwm"])


def _static_first_moment(robot) -> np.ndarray:
    """sum m_i r_i (3,) [kg m] of the bodies the arm does not move, in the base frame."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.pin_configuration(np.zeros(robot.n)))
    moved = set()
    for jid in robot.arm_ids:
        moved |= {j for j in range(1, model.njoints) if jid in model.supports[j]}
    total = np.zeros(3)
    for jid in range(1, model.njoints):
        if jid in moved:
            continue
        inertia = model.inertias[jid]
        total += inertia.mass * (data.oMi[jid].act(inertia.lever))
    return total


# ---------------------------------------------------------------- C_err (eqs. 16-17)
def reactionless_direction(mwm_sub: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit reactionless motion of a subchain with a 1-D reaction null space.

    Parameters
    ----------
    mwm_sub : (N, k-1, k)
        The nonzero rows of M~_wm restricted to the subchain's k joints.

    Returns
    -------
    v : (N, k) unit cofactor null vector (eq. 5)
    size : (N,) its norm ``sqrt(det(M M^T))`` (Cauchy-Binet) [(kg m^2)^(k-1)]: zero
        exactly where the coupling inertia is singular.
    """
    nvec = cofactor_null_vector(mwm_sub)
    size = np.linalg.norm(nvec, axis=-1)
    return nvec / np.maximum(size, DIV_GUARD)[..., None], size


def cerr(v_min: np.ndarray, v_rlm: np.ndarray) -> np.ndarray:
    """C_err of eq. (17): ``|v_min^T v_rlm|`` of unit vectors (N, k) -> (N,)."""
    return np.abs(np.einsum("...i,...i->...", v_min, v_rlm))


def davis_kahan_bound(trace_lam_m, gap):
    """Upper bound of ``sqrt(1 - C_err^2)`` (sine of the angle) from the Davis-Kahan theorem.

    Lambda = Sigma + Lambda_m with Sigma = M~_wm^T W^+ M~_wm, whose null vector is the
    reactionless motion, separated from the rest of Sigma's spectrum by the gap
    ``delta`` (its smallest nonzero eigenvalue, [kg m^2]). The Yu-Wang-Samworth variant
    gives ``sin(angle) <= 2 |Lambda_m|_2 / delta``; ``trace(Lambda_m) >= |Lambda_m|_2``
    keeps it a bound. It shows why C_err is near 1 except where the coupling inertia
    is singular (``delta -> 0``). Works on numpy arrays and CasADi SX alike.
    """
    if isinstance(trace_lam_m, (ca.SX, ca.MX)):
        return ca.fmin(1.0, 2.0 * trace_lam_m / ca.fmax(gap, DIV_GUARD))
    return np.minimum(1.0, 2.0 * np.asarray(trace_lam_m) / np.maximum(gap, DIV_GUARD))


# ------------------------------------------------------ compiled subchain map
@dataclass(frozen=True)
class SubchainMap:
    """A map x (k,) -> C_err and its diagnostics for a subchain with frozen joints.

    Attributes
    ----------
    joints : (k,) arm-joint indices swept
    rows : coupling rows kept (the nonzero rows of M~_wm restricted to ``joints``)
    function : casadi Function x -> (cerr, sigma_min, sv_min, det, bound), scalars;
        see :func:`subchain_map`
    """

    joints: tuple[int, ...]
    rows: tuple[int, ...]
    function: ca.Function

    OUTPUTS = ("cerr", "sigma_min", "sv_min", "det", "bound")


def coupling_rows(robot, joints, q_fixed, probes: int = 16, seed: int = 0, rtol: float = 1e-12) -> tuple[int, ...]:
    """Rows of M~_wm[:, joints] that are not identically zero (checked at random configurations).

    A planar arm about z couples only the z row; C_err needs exactly ``k - 1`` rows.
    """
    rng = np.random.default_rng(seed)
    Q = np.tile(np.asarray(q_fixed, dtype=float), (probes, 1))
    Q[:, list(joints)] = rng.uniform(-np.pi, np.pi, (probes, len(joints)))
    _, mwm = robot.momentum_batch(Q)
    sub = np.abs(mwm[:, :, list(joints)]).max(axis=(0, 2))
    rows = tuple(int(i) for i in np.flatnonzero(sub > rtol * max(sub.max(), DIV_GUARD)))
    if len(rows) != len(joints) - 1:
        raise PlannerError(
            f"C_err needs a 1-D reaction null space: {len(joints)} joints but {len(rows)} coupled axes "
            f"(rows {list(rows)}) in {robot.urdf.name}"
        )
    return rows


def subchain_map(robot, joints, q_fixed, name: str = "cerr_map", sweeps: int = JACOBI_SWEEPS) -> SubchainMap:
    """CasADi map of C_err on a subchain ``joints`` (the other joints frozen at ``q_fixed``).

    Everything per point is straight-line code, so the compiled batch evaluator does
    the whole analysis (numpy only slices the results):

    * Lambda restricted to the subchain (eq. 15) and its smallest eigenpair by
      :func:`planner.analysis.jacobi.jacobi_eigh_sx` (eq. 16: Lambda is SPD, its SVD is its eigen-decomposition);
    * the reactionless motion: the cofactor null vector of the coupled rows of M~_wm;
    * ``cerr`` (eq. 17), ``sigma_min`` [kg m^2] (smallest eigenvalue of Lambda),
      ``sv_min`` [kg m^2] (smallest singular value of the coupled rows: zero at a
      coupling singularity), ``det`` (norm of the cofactor vector, sqrt(det(M M^T))
      by Cauchy-Binet) and ``bound`` (:func:`davis_kahan_bound` with the exact gap).

    Parameters
    ----------
    robot : planner.Robot
    joints : sequence of int, (k,)
        Arm-joint indices swept (for example ``robot.positioning_index``).
    q_fixed : (n,) [rad]
        Configuration of the frozen joints (entries at ``joints`` are ignored).
    """
    joints = tuple(int(j) for j in joints)
    k = len(joints)
    rows = coupling_rows(robot, joints, q_fixed)
    wp = constant_wheel_capacity_pinv(robot)
    x = ca.SX.sym("x", k)
    q = [ca.SX(float(v)) for v in np.asarray(q_fixed, dtype=float)]
    for i, j in enumerate(joints):
        q[j] = x[i]
    A = ca.substitute(robot.sym.A, robot.sym.q, ca.vertcat(*q))
    b = reduced_blocks(A, robot.n, robot.nr)
    mp = b["Mwm"][:, list(joints)]
    lam_m = b["Mm"][list(joints), list(joints)]
    lam = lam_m + mp.T @ ca.DM(wp) @ mp
    sigma, v_min = smallest_eigenpair_sx(lam, sweeps)
    mr = mp[list(rows), :]
    nvec = cofactor_null_vector(mr)
    det = ca.norm_2(nvec)
    c_err = ca.fabs(ca.dot(v_min, nvec)) / ca.fmax(det, DIV_GUARD)
    mmt = mr @ mr.T
    sv2 = smallest_eigenvalue_sx(mmt, sweeps)
    # Sigma = mr^T W+_rr mr has the nonzero eigenvalues of G = C^T mr mr^T C (C C^T = W+_rr)
    w_rr = wp[np.ix_(rows, rows)]
    scale = w_rr[0, 0]
    if np.allclose(w_rr, scale * np.eye(len(rows)), rtol=1e-12, atol=0.0):  # equal orthogonal wheels: 1 / I_r
        gap = scale * sv2
    else:
        chol = ca.DM(np.linalg.cholesky(w_rr))
        gap = smallest_eigenvalue_sx(chol.T @ mmt @ chol, sweeps)
    bound = davis_kahan_bound(ca.trace(lam_m), gap)
    outs = [c_err, sigma, ca.sqrt(ca.fmax(sv2, 0.0)), det, bound]
    fun = ca.Function(name, [x], outs, ["x"], list(SubchainMap.OUTPUTS))
    return SubchainMap(joints=joints, rows=rows, function=fun)


def cerr_from_outputs(outputs) -> dict:
    """Name the outputs of a :class:`SubchainMap` batch evaluation: dict of (N,) arrays."""
    return {key: np.asarray(val).reshape(-1) for key, val in zip(SubchainMap.OUTPUTS, outputs)}


# ------------------------------------------------------- T_sum, T_max (eqs. 24-25)
def energy_series(robot, q, qdot) -> np.ndarray:
    """T(t) = qdot^T Lambda qdot / 2 (eq. 15) at samples q, qdot (K, n) -> (K,) [J]."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    qdot = np.atleast_2d(np.asarray(qdot, dtype=float))
    lam = robot_lambda(robot, q)
    return 0.5 * np.einsum("ki,kij,kj->k", qdot, lam, qdot)


def energy_costs(t, energy) -> tuple[float, float]:
    """T_sum = integral of T dt (eq. 24, trapezoid) [J s] and T_max = max T (eq. 25) [J]."""
    t = np.asarray(t, dtype=float)
    energy = np.asarray(energy, dtype=float)
    if t.size < 2:
        raise PlannerError("T_sum needs at least two samples")
    return float(np.trapezoid(energy, t)), float(energy.max())


def record_robot(record: dict):
    """The robot of a record (its URDF path and joint names)."""
    path = absolute_path(record["robot"])
    return load_robot(path, list(record["joint_names"]), record.get("wheel_names"))


def record_energy(record: dict, robot=None) -> dict:
    """T_sum [J s] and T_max [J] of eqs. (24)-(25) recomputed from a record's ``t``, ``q``, ``qdot``.

    The energy is that of eq. (15): the arm's kinetic energy plus the wheels' when they
    hold the base still (eq. 26), whichever mode the record was simulated in; for a
    reactionless motion Lambda_r qdot = 0 and only the arm's energy remains.
    """
    robot = robot if robot is not None else record_robot(record)
    t = np.asarray(record["t"], dtype=float)
    if t.size < 2:
        raise PlannerError(f"record {record.get('problem')}/{record.get('planner')} has no trajectory")
    energy = energy_series(robot, record["q"], record["qdot"])
    t_sum, t_max = energy_costs(t, energy)
    return {"T_sum": t_sum, "T_max": t_max}
