"""The reactionless fold path of the positioning subchain (eqs. 10-11, paper 4.2.2 and 4.3).

The 1-D reaction null space of the positioning subchain, driven by its fold (elbow)
joint: the time law of eqs. (10)-(11), and a geometric pre-trace that finds how far the
path can go before an algorithmic singularity or a turning point of the fold joint.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.errors import CacheError, FieldError, PlannerError
from planner.model.guards import DIV_GUARD
from planner.model.rns import cofactor_null_vector
from planner.model.trajectory import MAX_SIM_STEPS, Trajectory, integrate_law
from planner.planners.controllers import coupling_sx, embed_rates, quintic_sx
from planner.planners.kinds import RNSPathSettings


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
    qd = embed_rates(robot, robot.positioning_index, ref / nvec[k_fold] * nvec)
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
    qd = embed_rates(robot, robot.positioning_index, span * nvec / safe)
    return ca.Function("rns_path", [sig, robot.sym.q], [qd])


MOMENTUM_ROWS = 3  # the rows of M~_wm: the angular momentum's components


@dataclass(frozen=True)
class FoldTrace:
    """The geometric RNS path from ``q0`` toward a fold angle, cut where its guards stop it.

    q : (nodes + 1, n) configurations, uniform in the fold angle from ``q0``'s [rad]
    min_singular_value, gain : (nodes + 1,) sigma_min(M~_wm,P) [kg m^2] and |n| / |n_fold| per node
    last : index of the last node before a guard stops the path (``nodes`` if none does)
    fold : index of the fold joint in the arm
    """

    q: np.ndarray
    min_singular_value: np.ndarray
    gain: np.ndarray
    last: int
    fold: int

    @property
    def limited(self) -> bool:
        """Whether a guard cut the path before the fold angle asked for."""
        return self.last < len(self.q) - 1


def trace_fold(robot, q0, target: float, rns: RNSPathSettings) -> FoldTrace:
    """The RNS path from ``q0`` toward fold angle ``target`` [rad], traced geometrically in
    the fold angle (step ``rns.trace_step``) and cut at the first node where
    sigma_min(M~_wm,P) < ``rns.min_singular_value`` or |n| / |n_f| > ``rns.max_path_gain``.

    The path depends on the fold angle only, not on the target: a trace toward a farther
    target passes through every nearer one's nodes.
    """
    q0 = robot.check_q(q0, "initial configuration")
    if len(robot.positioning_index) != MOMENTUM_ROWS + 1:  # else no 1-D null space to follow
        raise FieldError(
            "joints.positioning",
            f"the fold path needs {MOMENTUM_ROWS + 1} positioning joints (a 1-D null space of the "
            f"{MOMENTUM_ROWS} x m M~_wm,P), got {len(robot.positioning_index)}",
        )
    i_fold, k_fold = fold_index(robot, rns.fold_joint)
    span = target - float(q0[i_fold])
    if abs(span) < 1e-9:
        raise PlannerError(f"the fold joint is already at its target {np.rad2deg(target):.2f} deg")
    nodes = max(2, int(np.ceil(abs(span) / rns.trace_step)))
    if nodes > MAX_SIM_STEPS:
        raise FieldError(
            "params.rns.trace_step_deg",
            f"{np.rad2deg(rns.trace_step):.3g} deg over the fold's {np.rad2deg(abs(span)):.4g} deg is {nodes:.3g} "
            f"trace steps, over the limit of {MAX_SIM_STEPS:.0e}",
        )
    pre = integrate_law(_path_law(robot, k_fold, span, 10.0 * rns.max_path_gain), q0, 0.0, 1.0, 1.0 / nodes)
    qs, _ = pre.sample(np.linspace(0.0, 1.0, nodes + 1))
    _, mwm = robot.momentum_batch(qs)
    mp = mwm[:, :, robot.positioning_index]
    sv = np.linalg.svd(mp, compute_uv=False)[:, -1]
    nv = cofactor_null_vector(mp)
    gain = np.linalg.norm(nv, axis=1) / np.maximum(np.abs(nv[:, k_fold]), DIV_GUARD)
    bad = np.flatnonzero((sv < rns.min_singular_value) | (gain > rns.max_path_gain) | ~np.isfinite(gain))
    if bad.size and bad[0] == 0:
        raise PlannerError(
            f"the reactionless path cannot start: sigma_min(M~_wm,P) = {sv[0]:.3g} kg m^2, "
            f"|n|/|n_fold| = {gain[0]:.3g} at the initial configuration"
        )
    return FoldTrace(q=qs, min_singular_value=sv, gain=gain, last=int(bad[0] - 1 if bad.size else nodes), fold=i_fold)


def fold_path(robot, q0, target: float, duration: float, rns: RNSPathSettings, dt: float) -> FoldPath:
    """Reactionless fold/unfold motion from ``q0`` toward fold angle ``target`` (paper 4.2.2, 4.3).

    The 1-D reaction null space of the positioning subchain ends where M~_wm,P loses
    rank (an algorithmic singularity: the null space becomes 2-D and the path
    branches) and cannot be parametrised by the fold angle where n_f -> 0 (the fold
    angle turns back). The path is first traced geometrically (:func:`trace_fold`) and
    cut where its guards stop it. The time law of eqs. (10)-(11) then drives the fold
    angle to the reachable end with a quintic profile over ``duration`` [s]. ``rns``: the fold
    joint, the gain k_p of eq. (11), the guards and ``trace_step`` (``[params.rns]``); ``dt``:
    the simulation step [s].
    """
    q0 = robot.check_q(q0, "initial configuration")
    trace = trace_fold(robot, q0, target, rns)
    last, i_fold = trace.last, trace.fold
    _, k_fold = fold_index(robot, rns.fold_joint)
    reached = float(trace.q[last, i_fold])
    law = elbow_law(robot, k_fold, float(q0[i_fold]), reached, duration, rns.k_p)
    traj = integrate_law(law, q0, 0.0, duration, dt)
    return FoldPath(
        traj=traj,
        target=float(target),
        reached=reached,
        limited=trace.limited,
        min_singular_value=float(trace.min_singular_value[: last + 1].min()),
        max_gain=float(trace.gain[: last + 1].max()),
        fold=i_fold,
    )


def path_from(key: str, rns: RNSPathSettings, fn, *args):
    """``fn(*args)``, a path traced from the params configuration ``key``: a path that cannot
    start raises FieldError naming ``params.KEY`` and the guards that stopped it; a
    FieldError with a key of its own (``joints.positioning``) and a CacheError pass as they are."""
    try:
        return fn(*args)
    except (FieldError, CacheError):
        raise
    except PlannerError as exc:
        raise FieldError(
            f"params.{key}",
            f"{exc} (params.rns: min_singular_value {rns.min_singular_value:g} kg m^2, "
            f"max_path_gain {rns.max_path_gain:g})",
        ) from None
