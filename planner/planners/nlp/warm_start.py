"""Warm starts of the full-arm NLP: the RNS planner's plan where it is collision-free, else
joint interpolation projected on the null space.

The RNS plans of the paper (``rns-3phase``, ``rns-deploy-partial``) fold the arm through
fixed configurations; from other starts, or with another wrist, the folded arm can pass
through the base or itself (on the 24 cases of ``problems/suites/ptp-random.toml``,
rns-3phase is collision-free on one), and the NLP's unsigned clearance rows cannot push a
guess out of a collision. The fallback keeps the RNS plan's phases and durations and
follows the straight joint-space line q_i -> q_f: each reactionless phase moves
``qdot = P(q) u(t)``, u the line's rate over the phase's share of the total time (a
quintic profile), forward from q_i before the conventional phase and backward from q_f
after it; the conventional phase is the quintic joint interpolation between their ends.
Away from the ends this stays near the line, which is collision-free where joint
interpolation is.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from planner.errors import PlannerError
from planner.model.collision import CollisionModel
from planner.model.trajectory import Trajectory
from planner.planners.controllers import joint_interpolation, quintic_np, shifted
from planner.planners.kinds import picked_metrics
from planner.planners.maneuvers import make_plan
from planner.planners.nlp import reactionless, retime
from planner.planners.nlp.reactionless import NullSpace
from planner.record import Phase
from planner.record_file import load_record

PROJECTED = "projected joint interpolation"
CHECK_SAMPLES = 601  # configurations at which a warm start's clearance is measured (coal)
CONTROL_NODES = 41  # control nodes of a projected reactionless phase
WARM_DT = 0.01  # [s] RK4 step of a projected reactionless phase


@dataclass(frozen=True)
class WarmStart:
    """What the NLP starts from: phases, trajectory, and why this one.

    name : ``rns-3phase``-like planner name or :data:`PROJECTED`
    reason : why the RNS plan was not used ("" when it was)
    min_clearance_m : the trajectory's smallest clearance (coal, :data:`CHECK_SAMPLES` samples)
    picked : the record metrics of the fold angle or durations the RNS plan picked for a
        problem that left them out (:func:`planner.planners.kinds.picked_metrics`)
    """

    name: str
    phases: tuple[Phase, ...]
    traj: Trajectory
    reason: str = ""
    min_clearance_m: float | None = None
    picked: dict = field(default_factory=dict)


def rns_plan(problem, robot, options, planner_name: str) -> WarmStart:
    """The plan of the RNS planner ``planner_name`` (not simulated: only its geometry is used)."""
    coarse = dataclasses.replace(options, wheels=False, dt=max(options.dt, WARM_DT))
    plan = make_plan(problem, robot, coarse, planner_name)
    return WarmStart(planner_name, tuple(plan.phases), plan.traj, picked=picked_metrics(plan.extra))


def _projected_phase(ns: NullSpace, q_known, duration: float, rate, backward: bool) -> Trajectory:
    """qdot = P(q) u(t) over [0, duration], u = rate * s'(t) (quintic), from q_known at the start (or end)."""
    tn = np.linspace(0.0, duration, CONTROL_NODES)
    U = np.outer(quintic_np(tn, 0.0, duration)[1], rate)
    table = reactionless.integrate(ns, tn, U, q_known, WARM_DT, backward)
    return reactionless.trajectory(ns, tn, U, table)


def projected_interpolation(ns: NullSpace, q_i, q_f, phases: tuple[Phase, ...]) -> WarmStart:
    """The fallback warm start (module docstring) with the given phases (one conventional).

    q_i, q_f : (n,) arm angles [rad]; ns : the null space of the driven joints (its
    ``q_hold`` the angles of the others)
    """
    conv = [k for k, p in enumerate(phases) if not p.reactionless]
    if len(conv) != 1:
        raise PlannerError(f"a projected warm start needs one conventional phase, got {len(conv)}")
    c, total = conv[0], phases[-1].t1 - phases[0].t0
    d = ns.driven
    line = (np.asarray(q_f) - np.asarray(q_i))[d]
    parts, q = [], np.asarray(q_i)[d]
    for p in phases[:c]:
        tr = _projected_phase(ns, q, p.t1 - p.t0, line * (p.t1 - p.t0) / total, False)
        parts.append(shifted(tr, p.t0))
        q = tr.sample(np.array([tr.t1]))[0][0][d]
    after, q_end = [], np.asarray(q_f)[d]
    for p in reversed(phases[c + 1 :]):
        tr = _projected_phase(ns, q_end, p.t1 - p.t0, line * (p.t1 - p.t0) / total, True)
        after.insert(0, shifted(tr, p.t0))
        q_end = tr.sample(np.array([tr.t0]))[0][0][d]
    p = phases[c]
    start, end = (reactionless.embed(ns.q_hold, d, x[None])[0] for x in (q, q_end))
    parts += [joint_interpolation(start, end, p.t0, p.t1 - p.t0), *after]
    return WarmStart(PROJECTED, tuple(phases), Trajectory.concatenate(parts))


def min_clearance(ws: WarmStart, cmodel: CollisionModel) -> float:
    """Smallest clearance [m] of a warm start's trajectory at :data:`CHECK_SAMPLES` samples (coal)."""
    t = np.linspace(ws.traj.t0, ws.traj.t1, CHECK_SAMPLES)
    return float(cmodel.clearance(ws.traj.sample(t)[0])[0].min())


def from_record(path: str, problem, robot, rns: WarmStart, cmodel: CollisionModel) -> WarmStart:
    """A start of the user's own (``--warm-start RECORD``): :func:`record_start` of the record
    at ``path``."""
    return record_start(load_record(path, "--warm-start"), path, problem, robot, rns, cmodel)


def record_start(record: dict, path: str, problem, robot, rns: WarmStart, cmodel: CollisionModel, name=None):
    """A start from a record's plan: its joint path re-timed to the RNS plan's total time
    (:func:`planner.planners.nlp.retime.retimed_plan`; ``path`` names the record in errors
    and, without ``name``, in the start's name), on the record's phases when they have the
    RNS plan's structure (the same reactionless flags in the same order; their durations
    scaled to the total), else the RNS plan's."""
    p = problem.params
    t0, t1 = rns.phases[0].t0, rns.phases[-1].t1
    traj, label = retime.retimed_plan(record, path, robot.arm_joints, p.q_i, p.q_f, t1 - t0)
    traj = shifted(traj, t0)
    phases = rns.phases
    try:
        saved = [Phase(**ph) for ph in record.get("phases") or []]
    except TypeError:  # not the record's phases as written: the RNS plan's are used
        saved = []
    flags = [ph.reactionless for ph in saved]
    if flags == [ph.reactionless for ph in rns.phases] and saved[-1].t1 > saved[0].t0:
        scale = (t1 - t0) / (saved[-1].t1 - saved[0].t0)
        phases = tuple(
            dataclasses.replace(ph, t0=t0 + scale * (s.t0 - saved[0].t0), t1=t0 + scale * (s.t1 - saved[0].t0))
            for ph, s in zip(rns.phases, saved)
        )
    ws = WarmStart(name or label, phases, traj, picked=rns.picked)
    return dataclasses.replace(ws, min_clearance_m=min_clearance(ws, cmodel))


def choose(problem, robot, options, planner_name: str, driven: np.ndarray, cmodel: CollisionModel, clearance_m: float):
    """The user's ``--warm-start`` record (:func:`from_record`); else the RNS plan if it is
    collision-free by ``clearance_m``, else the projected interpolation with the RNS plan's
    phases; raises the RNS planner's error when it fails (its phases are what the NLP is
    built on)."""
    rns = rns_plan(problem, robot, options, planner_name)
    if options.warm_start is not None:
        return from_record(options.warm_start, problem, robot, rns, cmodel)
    clear = min_clearance(rns, cmodel)
    if clear >= clearance_m:
        return dataclasses.replace(rns, min_clearance_m=clear)
    p = problem.params
    ns = NullSpace(robot, driven, np.asarray(p.q_i))
    fallback = projected_interpolation(ns, p.q_i, p.q_f, rns.phases)
    reason = f"{planner_name}'s plan comes {clear:.3f} m close (< {clearance_m:g} m)"
    fallback_clear = min_clearance(fallback, cmodel)
    return dataclasses.replace(fallback, reason=reason, min_clearance_m=fallback_clear, picked=rns.picked)
