"""Free-floating simulation: joints, base attitude (unit quaternion) and wheels.

The base attitude never feeds back into the joint motion, so a run has two stages:
1. the joint trajectory, given as samples with a C1 interpolant or integrated from a
   joint-velocity law ``qdot = f(t, q)`` (RK4, :mod:`planner.model.trajectory`);
2. the base attitude on SO(3) by a 4th-order Runge-Kutta-Munthe-Kaas scheme, with
   the base rate from angular-momentum conservation (eq. 2; zero momentum solved in
   :mod:`planner.model.zero_momentum`, a given one in :mod:`planner.model.drift`):
   free-floating mode (wheels locked) ``omega_b = -M~_w^-1 M~_wm qdot``; RW mode, the
   wheel torque of eq. (26), held over each control step, drives the wheel momenta and
   ``[omega_b, phidot]`` solve the coupled momentum equations.

In RW mode the wheels are real hardware: each step's torque tracks the momentum that
holds the base (eq. 26), clipped at the wheel's torque limit and cut where the wheel
would pass its speed limit. Where they saturate, the wheel momentum lags the demand,
the base moves (the coupled equations say by how much) and the torque catches up when
the demand allows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.errors import PlannerError
from planner.model.attitude import cumulative_product, dexpinv_body, quat_exp
from planner.model.drift import (
    body_momentum,
    check_resolved,
    feedback_step,
    inertial_momentum,
    initial_momentum,
    rate_map_columns,
)
from planner.model.momentum import held_base_inertia, reduced_blocks
from planner.model.trajectory import Trajectory, accumulate, step_count
from planner.model.zero_momentum import base_rates, saturated_momenta, wheel_momentum_demand, wheel_rate_map


@dataclass(frozen=True)
class Simulation:
    """Output of :func:`simulate` on the grid ``t`` (N + 1,).

    Attributes
    ----------
    q, qdot : (N+1, n) arm angles [rad] and rates [rad/s]
    quat : (N+1, 4) base attitude [x, y, z, w], base-to-inertial
    omega : (N+1, 3) base angular velocity, base frame [rad/s]
    wheel_rate : (N+1, nr) wheel rates relative to the base [rad/s] (0 in free-floating mode)
    wheel_torque : (N, nr) wheel torque held over each step [N m] (0 in free-floating mode)
    wheel_angle : (N+1, nr) wheel angles relative to the base [rad] (integrated rates)
    saturated : (N,) steps where a wheel's torque or speed limit cut the demanded torque
    coupling : (N+1, 3) coupling angular momentum M~_wm qdot [N m s]
    mwm : (N+1, 3, n) M~_wm at the nodes
    energy : (N+1,) T = qdot^T (Lambda_m + Lambda_r) qdot / 2 [J] (eqs. 15, 24): the
        kinetic energy if the wheels held the base still
    motion_energy : (N+1,) the simulated system's own kinetic energy (base, arm and
        wheels at their simulated rates, zero linear momentum) [J]
    momentum : (3,) the system's angular momentum in the start attitude's base frame [N m s]
    drift_quat : (N+1, 4) the base attitude the momentum alone gives (the arm's coupling
        removed, :mod:`planner.model.drift`); the start attitude throughout at zero momentum
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    quat: np.ndarray
    omega: np.ndarray
    wheel_rate: np.ndarray
    wheel_torque: np.ndarray
    coupling: np.ndarray
    mwm: np.ndarray
    energy: np.ndarray
    wheels: bool
    wheel_angle: np.ndarray
    saturated: np.ndarray
    motion_energy: np.ndarray
    momentum: np.ndarray
    drift_quat: np.ndarray


def _wheel_motion(robot, nodes, mids, t: np.ndarray, wheel_limits, wheel_momentum):
    """RW mode: base rates at the nodes (N + 1, 3) and step midpoints (N, 3), wheel rates,
    torques (N, nr) and saturated steps (N,), from a planned ``wheel_momentum`` or from
    eq. (26)'s demand within ``wheel_limits`` (see :func:`simulate`). ``nodes``, ``mids``:
    (reduced inertias, joint rates) at the nodes and at the midpoints."""
    (A, qd), (Am, qdm) = nodes, mids
    n, nr, h = robot.n, robot.nr, t[1] - t[0]
    saturated = np.zeros(len(t) - 1, dtype=bool)
    w = None  # base and wheel rates at the nodes, once the momenta are final
    if wheel_momentum is not None:
        if wheel_limits is not None:
            raise PlannerError("simulate: wheel_limits apply to eq. (26)'s demand, not to a planned wheel_momentum")
        s_nodes = np.asarray(wheel_momentum(t), dtype=float).reshape(len(t), nr)
        torque = np.diff(s_nodes, axis=0) / h
    else:
        if wheel_limits is None:
            wheel_limits = (robot.wheel_effort_limit, robot.wheel_velocity_limit)
        effort, speed = (np.broadcast_to(np.asarray(x, dtype=float), (nr,)) for x in wheel_limits)
        if not (np.all(effort > 0) and np.all(speed > 0)):  # NaN fails too
            raise PlannerError(
                f"wheel_limits: expected positive torque [N m] and speed [rad/s] limits (np.inf: none), "
                f"got {effort.tolist()} and {speed.tolist()}"
            )
        s_nodes = wheel_momentum_demand(A, qd, n, nr)
        torque = np.diff(s_nodes, axis=0) / h
        w, phid = base_rates(A, qd, n, nr, s_nodes)
        if np.any(np.abs(torque) > effort) or np.any(np.abs(phid) > speed):
            # the wheel-rate map (an inverse per node) only where the demand exceeds a limit
            G, g = wheel_rate_map(A, qd, n, nr)
            s_nodes, torque, saturated = saturated_momenta(s_nodes, G, g, h, effort, speed)
            w = None
    if w is None:
        w, phid = base_rates(A, qd, n, nr, s_nodes)
    s_mid = 0.5 * (s_nodes[:-1] + s_nodes[1:])  # zero-order-hold torque: linear momentum ramp
    wm, _ = base_rates(Am, qdm, n, nr, s_mid)
    return w, phid, wm, torque, saturated


def _attitude(w: np.ndarray, wm: np.ndarray, h: float, quat0: np.ndarray) -> np.ndarray:
    """RKMK4 on SO(3), R_{k+1} = R_k exp(Omega_k), for base rates known at the nodes ``w``
    (N + 1, 3) and midpoints ``wm`` (N, 3): the quaternions (N + 1, 4)."""
    k1 = w[:-1]
    k2 = dexpinv_body(0.5 * h * k1, wm)
    k3 = dexpinv_body(0.5 * h * k2, wm)
    k4 = dexpinv_body(h * k3, w[1:])
    return cumulative_product(quat0, quat_exp(h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)))


def _momentum_attitude(robot, inertias, rates, h: float, quat0: np.ndarray, momentum: np.ndarray):
    """Free-floating mode with angular momentum: the attitude (N + 1, 4), its drift (N + 1, 4)
    and the base rates at the nodes (N + 1, 3), by :func:`planner.model.drift.feedback_step`.
    ``inertias``: reduced inertias at the nodes and midpoints; ``rates``: the arm-alone
    base rates there (zero momentum)."""
    P, Pm = (np.linalg.inv(reduced_blocks(A, robot.n, robot.nr)["Mw"]) for A in inertias)
    w, wm = rates
    inertial = inertial_momentum(quat0, momentum)
    step = feedback_step(h, inertial)
    quat = np.vstack([quat0, accumulate(step, quat0, rate_map_columns(P, w, Pm, wm))])
    drift = np.vstack([quat0, accumulate(step, quat0, rate_map_columns(P, 0 * w, Pm, 0 * wm))])
    return quat, drift, np.einsum("kij,kj->ki", P, body_momentum(quat, inertial)) + w


def simulate(
    robot,
    traj: Trajectory,
    dt: float = 1e-3,
    wheels: bool = False,
    quat0=(0.0, 0.0, 0.0, 1.0),
    wheel_limits=None,
    wheel_momentum: Callable[[np.ndarray], np.ndarray] | None = None,
    momentum=None,
) -> Simulation:
    """Simulate the base attitude (and wheels) along a joint trajectory.

    Parameters
    ----------
    robot : planner.Robot
    traj : Trajectory of the arm joints
    dt : integration and control step [s] (1 kHz default)
    wheels : False for free-floating mode (wheels locked), True for RW mode where the
        wheel torque of eq. (26), computed from the reference and held over each step,
        compensates the coupling momentum as far as the wheels' limits allow.
    quat0 : initial base attitude [x, y, z, w]
    wheel_limits : (effort [N m], speed [rad/s]), each (nr,) or a number; default the
        URDF's (``robot.wheel_effort_limit``, ``robot.wheel_velocity_limit``);
        ``(np.inf, np.inf)`` for ideal wheels
    wheel_momentum : RW mode with a planned wheel motion instead of eq. (26): ``ts (K,) ->
        (K, nr)`` generalized wheel momenta dT/dphidot [N m s] (an NLP plan's); each step's
        torque is its difference quotient, not limited (the validity check judges it)
    momentum : (3,) the system's angular momentum at the start, in the base frame of
        ``quat0`` [N m s] (free-floating mode; default zero): the base then drifts, and the
        attitude feeds back into its rate (:mod:`planner.model.drift`)
    """
    if wheels and robot.nr == 0:
        raise PlannerError(f"{robot.urdf.name}: RW mode needs reaction wheels; the robot has none")
    momentum = initial_momentum(momentum, wheels, wheel_momentum)
    quat0 = np.asarray(quat0, dtype=float)
    nsteps = step_count(traj.t1 - traj.t0, dt)
    h = (traj.t1 - traj.t0) / nsteps
    t = traj.t0 + h * np.arange(nsteps + 1)
    q, qd = traj.sample(t)
    qm, qdm = traj.sample(t[:-1] + h / 2)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise PlannerError("joint trajectory is not finite")
    n, nr = robot.n, robot.nr
    (A,) = robot.reduced_batch(q)
    (Am,) = robot.reduced_batch(qm)
    if wheels:
        w, phid, wm, torque, saturated = _wheel_motion(robot, (A, qd), (Am, qdm), t, wheel_limits, wheel_momentum)
    elif wheel_momentum is not None:
        raise PlannerError("simulate: a planned wheel_momentum needs wheels=True (RW mode)")
    else:
        w, phid = base_rates(A, qd, n, nr)
        wm, _ = base_rates(Am, qdm, n, nr)
        torque, saturated = np.zeros((nsteps, nr)), np.zeros(nsteps, dtype=bool)
    if np.any(momentum != 0):
        quat, drift, w = _momentum_attitude(robot, (A, Am), (w, wm), h, quat0, momentum)
        check_resolved(w, h)
    else:
        quat, drift = _attitude(w, wm, h, quat0), np.tile(quat0, (len(t), 1))
    b = reduced_blocks(A, n, nr)
    lam = held_base_inertia(A, n, nr)
    state = np.concatenate([w, qd, phid], axis=1)
    return Simulation(
        t=t,
        q=q,
        qdot=qd,
        quat=quat,
        omega=w,
        wheel_rate=phid,
        wheel_torque=torque,
        coupling=np.einsum("kij,kj->ki", b["Mwm"], qd),
        mwm=b["Mwm"],
        energy=0.5 * np.einsum("ki,kij,kj->k", qd, lam, qd),
        wheels=wheels,
        wheel_angle=np.concatenate([np.zeros((1, nr)), np.cumsum(0.5 * h * (phid[:-1] + phid[1:]), axis=0)]),
        saturated=saturated,
        motion_energy=0.5 * np.einsum("ki,kij,kj->k", state, A, state),
        momentum=momentum,
        drift_quat=drift,
    )


def pinocchio_momentum(robot, sim: Simulation, index) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centroidal momentum of the full Pinocchio model at samples ``index`` of ``sim``.

    The base linear velocity follows from zero linear momentum of the symbolic model;
    Pinocchio's own CRBA-free ``computeCentroidalMomentum`` then checks the whole state.

    Returns linear (K, 3) and angular (K, 3) momenta (world frame, about the CoM) and,
    for scale, the largest link momentum norm (K,) at each sample.
    """
    data = robot.model.createData()
    lin, ang, scale = [], [], []
    for k in np.atleast_1d(index):
        M = np.array(robot.f_full(sim.q[k]))
        rest = np.concatenate([sim.omega[k], sim.qdot[k], sim.wheel_rate[k]])
        v_b = -np.linalg.solve(M[:3, :3], M[:3, 3:] @ rest)
        qp = robot.pin_configuration(sim.q[k], sim.quat[k])
        v = robot.pin_velocity(v_b, sim.omega[k], sim.qdot[k], sim.wheel_rate[k])
        hg = pin.computeCentroidalMomentum(robot.model, data, qp, v)
        lin.append(np.array(hg.linear))
        ang.append(np.array(hg.angular))
        pin.forwardKinematics(robot.model, data, qp, v)
        link = [np.linalg.norm((robot.model.inertias[j] * data.v[j]).vector) for j in range(1, robot.model.njoints)]
        scale.append(max(link))
    return np.array(lin), np.array(ang), np.array(scale)
