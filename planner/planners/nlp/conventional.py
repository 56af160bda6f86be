"""Conventional phases: the driven joints by quintic Hermite collocation, and their robot function.

A conventional phase is the transcription of :mod:`planner.planners.nlp.transcription` over the
driven joints. Every interval has its own (q, qdot) variables at s = 1/4, 1/2, 3/4, tied
to the interpolant by linear rows: the limits are bounds there, and the robot functions
(momentum balance, energy) and the clearance rows see one small block per point.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.model.momentum import held_base_inertia
from planner.planners.nlp.problem import NLPProblem, PointFunctions, compile_point, symbolic_point
from planner.planners.nlp.reactionless import embed, split_momentum
from planner.planners.nlp.transcription import Transcription

INTERIOR = (0.25, 0.5, 0.75)  # interior evaluation points of an interval


def energy_value(robot, driven: np.ndarray, q_hold: np.ndarray) -> ca.Function:
    """u = (q, qdot) (2m,) -> qdot^T (Lambda_m + Lambda_r) qdot / 2000 (1,) [kJ] (SX): the
    kinetic energy with the wheels holding the base (eq. 15), for the energy objective."""
    m = len(driven)
    sel = [int(i) for i in driven]
    qa, va = ca.SX.sym("q", m), ca.SX.sym("v", m)
    lam = held_base_inertia(robot.f_reduced(embed(q_hold, driven, qa)), robot.n, robot.nr)
    y = 0.5e-3 * ca.dot(va, lam[sel, sel] @ va)
    return ca.Function("nlp_energy", [ca.vertcat(qa, va)], [y])


def energy_function(robot, driven: np.ndarray, q_hold: np.ndarray, compiled: bool = True) -> PointFunctions:
    """:func:`energy_value` with its exact derivatives, compiled (``compiled`` False: the
    same functions in CasADi's virtual machine)."""
    value = energy_value(robot, driven, q_hold)
    return compile_point(value) if compiled else symbolic_point(value)


def balance_rows(E, V, W, m: int):
    """(M~_w omega_b + M~_wm qdot) / 100 (3, N) from momentum values E (9 + 3m, N), rates V, W."""
    cols = []
    for j in range(V.shape[1]):
        mw, mwm = split_momentum(E[:, j], m)
        cols.append(mw @ W[:, j] + mwm @ V[:, j])
    return ca.horzcat(*cols)


@dataclass(frozen=True)
class ConvVariables:
    """A conventional phase in the NLP: its transcription and interior points.

    samples : per s in INTERIOR, (Q, V) SX (m, K - 1) and their guesses (numpy)
    slice : of x, the transcription's variables (for the read-back)
    """

    tr: Transcription
    samples: dict
    guesses: dict
    slice: slice


def add_phase(nlp: NLPProblem, tr: Transcription, guess, limits: dict, rest: tuple[bool, bool]) -> ConvVariables:
    """Variables, interior points and limit rows of one conventional phase.

    guess : callable t (K,) -> (q, qdot, qddot) (m, K) of the warm start, t the node times
    limits : 'lower', 'upper', 'velocity', 'acceleration' (m, 1) (tightened by the margins)
    rest : the arm is at rest at the (start, end)
    """
    K, nominal = tr.K, tr.phases[0].duration
    t = tr.node_times([nominal])
    qg, vg, ag = guess(t)
    lo, hi, vlim, alim = (limits[k] for k in ("lower", "upper", "velocity", "acceleration"))
    vlo, vhi = np.repeat(-vlim, K, axis=1), np.repeat(vlim, K, axis=1)
    for flag, col in zip(rest, (0, -1)):
        if flag:
            vlo[:, col] = vhi[:, col] = 0.0
    first = nlp.var(tr.Q, np.clip(qg, lo, hi), lo, hi)
    nlp.var(tr.V, np.clip(vg, vlo, vhi), vlo, vhi)
    last = nlp.var(tr.Acc, np.clip(ag, -alim, alim), -alim, alim)
    if tr.free_T:
        last = nlp.var(ca.vertcat(*tr.free_T), nominal, *tr.duration_bounds())
    samples, guesses = {}, {}
    for s in INTERIOR:
        Qs, Vs = ca.SX.sym(f"q{s}", tr.m, K - 1), ca.SX.sym(f"v{s}", tr.m, K - 1)
        q_s, v_s, _ = guess(t[:-1] + s * np.diff(t))
        nlp.var(Qs, np.clip(q_s, lo, hi), lo, hi)
        nlp.var(Vs, np.clip(v_s, -vlim, vlim), -vlim, vlim)
        name = tr.phases[0].name
        nlp.con(Qs - tr.at(s), linear=not tr.free_T, label=f"{name}: quintic samples")
        nlp.con(Vs - tr.at(s, 1), linear=not tr.free_T, label=f"{name}: quintic samples")
        nlp.con(tr.at(s, 2), -alim, alim, linear=not tr.free_T, label=f"{name}: acceleration limit")
        samples[s], guesses[s] = (Qs, Vs), (q_s, v_s)
    guesses[0.0] = (qg, vg)
    return ConvVariables(tr, samples, guesses, slice(first.start, last.stop))


def jerk_integral(tr: Transcription):
    """int |d^3 x / dt^3|^2 dt over the transcription (Simpson on s = 0, 1/2, 1: exact for the quartic)."""
    jerk2 = sum(ca.sum1(tr.at(s, 3) ** 2) * wgt for s, wgt in ((0.0, 1.0), (0.5, 4.0), (1.0, 1.0)))
    return ca.sum2(tr.h / 6 * jerk2)


def points(cv: ConvVariables):
    """Every evaluation point of the phase in time order: (Q, V) SX (m, 4 (K - 1) + 1) and guesses."""
    tr = cv.tr
    order = [(tr.Q[:, :-1], tr.V[:, :-1], *cv.guesses[0.0])] + [(*cv.samples[s], *cv.guesses[s]) for s in INTERIOR]
    Q = ca.horzcat(*[ca.horzcat(*[o[0][:, k] for o in order]) for k in range(tr.K - 1)], tr.Q[:, -1])
    V = ca.horzcat(*[ca.horzcat(*[o[1][:, k] for o in order]) for k in range(tr.K - 1)], tr.V[:, -1])
    qg = np.column_stack([*[np.column_stack([o[2][:, k] for o in order]) for k in range(tr.K - 1)], order[0][2][:, -1]])
    vg = np.column_stack([*[np.column_stack([o[3][:, k] for o in order]) for k in range(tr.K - 1)], order[0][3][:, -1]])
    return Q, V, qg, vg
