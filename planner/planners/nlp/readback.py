"""From the NLP's optimum to the executed plan.

A reactionless phase is not read off the NLP's states: its control is integrated again
at the record's step (:func:`planner.planners.nlp.reactionless.integrate`), forward from the
phase's start node, or backward from the end node when it is the last phase (so that
the plan ends exactly at q_f). Integrated exactly, the NLP's control does not land on
the NLP's other end node: it misses it by the RK4 steps' error, and where the flow
contracts forward the backward integration from q_f grows that miss (deploy-partial
--wheels on the Pinocchio-torque branch: 8e-4 rad forward, 0.215 rad backward). So the
control is landed first (:func:`planner.planners.nlp.endpoint.land`, the fully
reactionless plan's Newton on the control): changed by a little (``rl_control_correction_rad_s``
in the record) so that its exact integration from the start node ends on the end node,
which leaves the backward integration on the start node too. (A plan of one reactionless
phase has no switch; nlp-reactionless lands it on q_f itself.)

A conventional phase is its quintic interpolant plus a quintic blend that takes it from
where its reactionless neighbours' integrations landed (``switch_mismatch_rad`` in the
record: round-off after a landing; :func:`planner.planners.nlp.failure.invalid_advice`
names it when it is not) with zero rate and acceleration at both ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import PlannerError
from planner.model.trajectory import Trajectory
from planner.planners.controllers import shifted
from planner.planners.nlp import endpoint, reactionless, wheels
from planner.planners.nlp.assembly import Built
from planner.record import Phase as RecordPhase


@dataclass(frozen=True)
class Solution:
    """The executed plan: trajectory, phases, node times, base quaternions, switch data."""

    traj: Trajectory
    phases: list
    node_t: np.ndarray
    node_quat: np.ndarray | None
    switches: list
    switch_mismatch_rad: float
    rl_defect_rad: float
    control_correction_rad_s: float = 0.0  # the largest change of a reactionless control by its landing
    wheel_momentum: object = None  # ts -> (len(ts), nr) planned wheel momenta (--wheels), or None


def _smoothstep(s, deriv: int = 0):
    """Quintic 0 -> 1 on [0, 1] with zero first and second derivatives at both ends."""
    if deriv == 0:
        return s**3 * (10 - 15 * s + 6 * s**2)
    return 30 * s**2 * (1 - s) ** 2


def _blended(traj: Trajectory, d0: np.ndarray, d1: np.ndarray, driven) -> Trajectory:
    """``traj`` plus a blend from offset d0 (at its start) to d1 (at its end) on the driven joints."""
    T = traj.t1 - traj.t0

    def sampler(ts):
        q, v = traj.sample(ts)
        s = np.clip((np.asarray(ts) - traj.t0) / T, 0.0, 1.0)[:, None]
        q, v = q.copy(), v.copy()
        q[:, driven] += d0 + (d1 - d0) * _smoothstep(s)
        v[:, driven] += (d1 - d0) * _smoothstep(s, 1) / T
        return q, v

    return Trajectory(traj.t0, traj.t1, sampler)


def _rl_tables(built: Built, ns, xopt, durations, dt):
    """Per reactionless phase: (t_nodes, U, table, Q, defect, correction) of the exact
    integration, in the phase's own time, with the control landed on the phase's end node
    (module docstring) where that brings the integration closer to it."""
    out, last = {}, len(built.phases) - 1
    for k, ph in enumerate(built.phases):
        if ph.kind != "rl":
            continue
        v = ph.vars
        m = len(built.driven)
        Q = xopt[v.slices["Q"]].reshape(-1, m)
        U_nlp = xopt[v.slices["U"]].reshape(-1, m)
        t_nodes = durations[k] * np.arange(v.intervals + 1) / v.intervals
        backward = k == last and k > 0
        table, defect = _table(ns, t_nodes, U_nlp, Q, dt, backward)
        U = U_nlp
        # one phase has no switch to land on (nlp-reactionless lands on q_f itself)
        landed = _landed(ns, t_nodes, U_nlp, Q[:: v.substeps], dt, v.substeps) if len(built.phases) > 1 else None
        if landed is not None:  # kept where its table misses the NLP's other end node by less
            table_l, defect_l = _table(ns, t_nodes, landed, Q, dt, backward)
            if defect_l < defect:
                table, defect, U = table_l, defect_l, landed
        out[k] = (t_nodes, U, table, Q, defect, float(np.abs(U - U_nlp).max()))
    return out


def _landed(ns, t_nodes, U, Q_nodes, dt: float, substeps: int) -> np.ndarray | None:
    """The control U (K, m) landed on the phase's end node, or None where the landing
    takes no step or its control's integration diverges."""
    try:
        landing = endpoint.land(ns, t_nodes, U, Q_nodes, dt, substeps, endpoint.LANDING_TOL_RAD)
    except PlannerError:  # the landed control's integration diverges: the NLP's is kept
        return None
    return landing.U if landing.steps else None


def _table(ns, t_nodes, U, Q, dt: float, backward: bool):
    """The exact integration of control U from the NLP's start node (or, ``backward``, its
    end node) and how far it lands from the other one [rad]."""
    table = reactionless.integrate(ns, t_nodes, U, Q[-1] if backward else Q[0], dt, backward)
    return table, float(np.abs((table[1][0] if backward else table[1][-1]) - (Q[0] if backward else Q[-1])).max())


def read_solution(built: Built, ns, xopt: np.ndarray, dt: float) -> Solution:
    """The optimum ``xopt`` as the executed plan (see the module docstring)."""
    durations = [ph.nominal if (k := duration_index(ph)) is None else float(xopt[k]) for ph in built.phases]
    rl = _rl_tables(built, ns, xopt, durations, dt)
    parts, phases, node_t, quats, switches, wheel_pieces = [], [], [], [], [], []
    t0, xi, mismatch = 0.0, np.array([0.0, 0.0, 0.0, 1.0]), 0.0
    m = len(built.driven)
    for k, ph in enumerate(built.phases):
        dur = durations[k]
        if ph.kind == "rl":
            t_nodes, U, table, *_ = rl[k]
            traj = reactionless.trajectory(ns, t_nodes, U, table)
            t = t_nodes
            q_nodes = np.tile(xi, (len(t), 1))
        else:
            tr = ph.vars.tr
            x = xopt[ph.vars.slice]
            traj = tr.trajectory(
                x,
                lambda qa, va: (
                    reactionless.embed(built.q_hold, built.driven, qa),
                    reactionless.embed(np.zeros_like(built.q_hold), built.driven, va),
                ),
            )
            qn = tr.unpack(x)[0]
            d0 = rl[k - 1][2][1][-1] - qn[0] if k - 1 in rl else np.zeros(m)
            d1 = rl[k + 1][2][1][0] - qn[-1] if k + 1 in rl else np.zeros(m)
            mismatch = max(mismatch, float(np.abs(d0).max()), float(np.abs(d1).max()))
            traj = _blended(traj, d0, d1, built.driven)
            t = tr.node_times([dur])
            wv = built.wheel_vars[k] if built.wheel_vars else None
            if wv is not None:  # vec() is column-major: (nr, K) from K blocks of nr
                nr = wv.S.shape[0]
                node = (xopt[sl].reshape(tr.K, nr).T for sl in (wv.s_slice, wv.tau_slice))
                wheel_pieces.append((t0 + t, *node))
            qs = built.quat_slices[k]
            q_nodes = np.tile(xi, (tr.K, 1)) if qs is None else xopt[qs].reshape(tr.K, 4)
            xi = q_nodes[-1]
        parts.append(shifted(traj, t0))
        phases.append(RecordPhase(ph.name, t0, t0 + dur, ph.kind == "rl"))
        node_t.append(t0 + t if not node_t else (t0 + t)[1:])
        quats.append(q_nodes if not quats else q_nodes[1:])
        if k < len(built.phases) - 1:
            switches.append(traj.sample(np.array([traj.t1]))[0][0].tolist())
        t0 += dur
    has_quat = any(qs is not None for qs in built.quat_slices)
    return Solution(
        Trajectory.concatenate(parts),
        phases,
        np.concatenate(node_t),
        np.concatenate(quats) if has_quat else None,
        switches,
        mismatch,
        max((r[4] for r in rl.values()), default=0.0),
        max((r[5] for r in rl.values()), default=0.0),
        wheels.momentum_profile(wheel_pieces, wheel_pieces[0][1].shape[0]) if wheel_pieces else None,
    )


def duration_index(ph) -> int | None:
    """Index in x of a free phase duration, or None."""
    if ph.kind == "rl":
        return ph.vars.slices.get("T")
    tr = ph.vars.tr
    return ph.vars.slice.stop - 1 if tr.free_T else None
