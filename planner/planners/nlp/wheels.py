"""Reaction wheels in the NLP (``--wheels``): wheel momenta and torques as decision variables.

Wheels on the base have constant blocks of the reduced inertia, M~_wr (3, nr) and M~_r
(nr, nr), and none coupling them to the arm joints (:meth:`WheelModel.of` checks this at
seeded configurations). With s = dT/dphidot the wheels' generalized momenta (the variable
that RW mode in :func:`planner.model.simulate.simulate` integrates), zero momentum reads

    M~_w omega + M~_wm qdot + M~_wr phidot = 0,     M~_wr^T omega + M~_r phidot = s,

so phidot = M~_r^-1 (s - M~_wr^T omega), and the base balance of a conventional phase
gains the term M~_wr M~_r^-1 s - M~_wr M~_r^-1 M~_wr^T omega. The torque ds/dt is piecewise
linear in time between the mesh nodes: its node values are bounded by the effort limit, so
it is bounded between them too, and s is its exact integral (a quadratic per interval), at
every evaluation point. A reactionless phase needs no wheel: s = 0 there, so each
conventional phase starts and ends with the wheels at rest (as the plan does).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.momentum import reduced_blocks
from planner.planners.nlp.conventional import INTERIOR
from planner.planners.nlp.problem import NLPProblem
from planner.planners.nlp.reactionless import MOMENTUM_SCALE

# relative spread of the wheel blocks over seeded configurations above which the wheels are
# not base-mounted (the constant-block model would be wrong)
WHEEL_BLOCK_TOL = 1e-9
BLOCK_SAMPLES = 8  # seeded configurations the blocks are compared at


@dataclass(frozen=True)
class WheelModel:
    """The constant wheel blocks and the wheel limits.

    gain : M~_wr M~_r^-1 / MOMENTUM_SCALE (3, nr); coupling : M~_wr M~_r^-1 M~_wr^T /
    MOMENTUM_SCALE (3, 3) (the balance rows are momentum / MOMENTUM_SCALE);
    mr_inv : M~_r^-1 (nr, nr) [1/(kg m^2)]; back : M~_r^-1 M~_wr^T (nr, 3);
    effort [N m], speed [rad/s] : (nr,) wheel limits.
    """

    gain: np.ndarray
    coupling: np.ndarray
    mr_inv: np.ndarray
    back: np.ndarray
    effort: np.ndarray
    speed: np.ndarray

    @classmethod
    def of(cls, robot, limits) -> WheelModel:
        """The wheel model of ``robot`` under ``limits`` (PlannerError without wheels or where
        the blocks vary with the configuration)."""
        if robot.nr == 0:
            raise PlannerError(f"{robot.urdf.name}: RW mode needs reaction wheels; the robot has none")
        rng = np.random.default_rng(0)
        lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
        (A,) = robot.reduced_batch(rng.uniform(lo, hi, (BLOCK_SAMPLES, robot.n)))
        b = reduced_blocks(A, robot.n, robot.nr)
        mwr, mr, mrm = b["Mwr"], b["Mr"], A[:, 3 + robot.n :, 3 : 3 + robot.n]
        spread = max(np.ptp(mwr, axis=0).max(), np.ptp(mr, axis=0).max(), np.abs(mrm).max())
        if spread > WHEEL_BLOCK_TOL * np.abs(mr).max():
            raise PlannerError(
                f"{robot.urdf.name}: --wheels in the NLP needs balanced wheels on the base (constant wheel "
                f"inertia blocks); they vary by {spread:.3g} kg m^2 with the configuration (a rotor's mass off "
                "its spin axis, or a wheel that moves with the arm)"
            )
        mwr, mr = mwr[0], mr[0]
        mr_inv = np.linalg.inv(mr)
        return cls(
            gain=mwr @ mr_inv / MOMENTUM_SCALE,
            coupling=mwr @ mr_inv @ mwr.T / MOMENTUM_SCALE,
            mr_inv=mr_inv,
            back=mr_inv @ mwr.T,
            effort=np.asarray(limits.wheel_effort, dtype=float),
            speed=np.asarray(limits.wheel_velocity, dtype=float),
        )

    @property
    def nr(self) -> int:
        return len(self.effort)

    def balance_term(self, W, S):
        """The wheels' share of the balance rows (3, N) at base rates W [rad/s] and momenta S [N m s]."""
        return ca.DM(self.gain) @ S - ca.DM(self.coupling) @ W

    def rates(self, W, S):
        """Wheel rates phidot (nr, N) [rad/s] relative to the base."""
        return ca.DM(self.mr_inv) @ S - ca.DM(self.back) @ W


@dataclass(frozen=True)
class WheelVariables:
    """A conventional phase's wheels: node momenta and torques (nr, K), their slices of x,
    and the momenta at every evaluation point (``points[s]``, s = 0 the nodes)."""

    S: ca.SX
    Tau: ca.SX
    s_slice: slice
    tau_slice: slice
    points: dict


def add_phase(nlp: NLPProblem, name: str, K: int, h, model: WheelModel, margin: float) -> WheelVariables:
    """The wheel variables of a conventional phase of K nodes and interval lengths ``h``
    (SX (1, K - 1)): torques within (1 - margin) x the effort limit, momenta their exact
    integral, the wheels at rest at both ends. The guess is the free-floating plan (zero)."""
    nr = model.nr
    S, Tau = ca.SX.sym(f"s_{name}", nr, K), ca.SX.sym(f"tau_{name}", nr, K)
    cap = (model.speed / np.diag(model.mr_inv))[:, None]  # the momentum at full speed (base still)
    s_slice = nlp.var(S, 0.0, -cap, cap)
    tau_max = (model.effort * (1.0 - margin))[:, None]
    tau_slice = nlp.var(Tau, 0.0, -tau_max, tau_max)
    nlp.con(ca.horzcat(S[:, 0], S[:, -1]), linear=True, label=f"{name}: wheels at rest")
    hm = ca.repmat(h, nr, 1)
    t0, t1 = Tau[:, :-1], Tau[:, 1:]
    nlp.con(S[:, 1:] - S[:, :-1] - hm * (t0 + t1) / 2, label=f"{name}: wheel momentum")
    points = {0.0: S}
    for s in INTERIOR:  # s(sigma) = s_k + h (tau_k sigma + (tau_k+1 - tau_k) sigma^2 / 2)
        points[s] = S[:, :-1] + hm * (t0 * s + (t1 - t0) * s**2 / 2)
    return WheelVariables(S, Tau, s_slice, tau_slice, points)


def add_rate_rows(nlp: NLPProblem, model: WheelModel, W, S, margin: float, label: str) -> None:
    """|phidot| <= (1 - margin) x the speed limit at the points of base rates W and momenta S."""
    vmax = (model.speed * (1.0 - margin))[:, None]
    rate = model.rates(W, S)
    nlp.con(rate, -np.broadcast_to(vmax, rate.shape), np.broadcast_to(vmax, rate.shape), label=label)


def momentum_profile(pieces: list[tuple[np.ndarray, np.ndarray, np.ndarray]], nr: int):
    """ts -> (len(ts), nr) wheel momenta of the plan: per conventional phase (node times (K,),
    node momenta (nr, K), node torques (nr, K)) the exact quadratic; zero elsewhere."""

    def profile(ts):
        ts = np.asarray(ts, dtype=float)
        out = np.zeros((len(ts), nr))
        for t, S, Tau in pieces:
            inside = (ts >= t[0]) & (ts <= t[-1])
            k = np.clip(np.searchsorted(t, ts[inside], side="right") - 1, 0, len(t) - 2)
            h = t[k + 1] - t[k]
            sig = ((ts[inside] - t[k]) / h)[:, None]
            t0, t1 = Tau[:, k].T, Tau[:, k + 1].T
            out[inside] = S[:, k].T + h[:, None] * (t0 * sig + (t1 - t0) * sig**2 / 2)
        return out

    return profile
