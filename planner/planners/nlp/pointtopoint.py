"""The fully reactionless point-to-point planner ``nlp-reactionless`` (kind ``ptp-reactionless``).

The paper's 3-phase method needs its conventional phase II because the positioning
subchain's reaction null space is one-dimensional. Over all seven joints of ets7-7dof
the null space of M~_wm is four-dimensional, and with its Lie brackets it spans every
direction, so a path that is reactionless at every instant joins any two configurations
of a connected non-singular region (Chow's theorem). ``nlp-reactionless`` plans one
reactionless phase q_i -> q_f: the exact null-space dynamics qdot = P(q) u of
:mod:`planner.planners.nlp.reactionless` (RK4 multiple shooting), the clearance, joint angle,
rate and acceleration limits and the singularity guard of the 3-phase NLP, and the
objective ``motion`` (int |qdot|^2 dt / T, the least joint motion).

Such a path wanders: it reaches q_f through small loops whose net effect is a bracket
direction. Neither the straight line nor an RNS plan is near one, and IPOPT started on
the exact dynamics from the line crawls. The coupling continuation
(``[nlp] coupling_homotopy``) starts from the joint interpolation, which is feasible
when each reactionless stage may keep the base momentum a c (a = 1, c a penalised
variable), and lowers a in turn, each stage from the previous optimum, to the exact
plan at a = 0. With ``--warm-start RECORD`` (a plan of the same motion, e.g. of a longer
duration) the NLP starts from that plan re-timed to the problem's duration
(:mod:`planner.planners.nlp.retime`), which already satisfies the exact dynamics: no continuation.
The record integrates the last stage's control exactly, as for every
reactionless phase, so it is reactionless to round-off and ends where that integration
lands (``final_joint_error_rad``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from planner.errors import PlannerError, SolverError
from planner.model.collision import CollisionModel
from planner.model.trajectory import Trajectory
from planner.planners.controllers import joint_interpolation
from planner.planners.kinds import final_joint_error, finite_q
from planner.planners.maneuvers import validate_params
from planner.planners.nlp import endpoint, repair, retime
from planner.planners.nlp.fullarm import check_guard, driven_joints, make_builder, monitor_of, solve
from planner.planners.nlp.plan_record import PlanSetup, Solved, attach_failed_record, history_entry, record_of
from planner.planners.nlp.settings import ArmSettings, ipopt_options, mesh_intervals
from planner.planners.nlp.warm_start import WarmStart, min_clearance
from planner.record import Phase
from planner.record_file import load_record

LINE = "joint interpolation"
LANDED = "the landed plan, limits tightened"
# IPOPT from a re-timed plan (--warm-start): the guess already meets the dynamics, so start
# with a small barrier and keep the guess off its bounds by little (the defaults, mu 0.1
# and a 1e-2 push, threw a 90 s re-timing of the 120 s plan to inf_pr 96 in two
# iterations, measured); --ipopt pairs still override these
RETIMED_IPOPT = {
    "mu_init": 1e-4,
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
}
END_TOL_RAD = 1e-4  # [rad] a plan ends within this of q_f (the study's 'reached', issue 16's acceptance)
PHASE_NAME = "reactionless q_i -> q_f"
# [nlp] keys of the 3-phase NLPs that have no meaning for one reactionless phase: refused
_NOT_TAKEN = {
    "clearance_homotopy": "its continuation is coupling_homotopy",
    "refine": "its continuation is coupling_homotopy",
    "quarter_points": "it samples the attitude deviation of conventional phases, and this plan has none",
    "torque_eighths": "it places torque rows in conventional phases, and this plan has none",
}
# the named problem's settings when it has no [nlp] table: 120 s at 1 rad/s needs a fine
# mesh (the path loops) and the coupling continuation
DEFAULT_SETTINGS = ArmSettings(
    objective="motion",
    intervals=(80,),
    substeps=8,
    w_jerk=0.1,
    free_durations=False,
    coupling_homotopy=(1.0, 0.3, 0.1, 0.03, 0.01, 0.003, 0.001),
    rate_smoothing=1e-3,
)


@dataclass(frozen=True)
class ReactionlessPTPParams:
    """Kind ``ptp-reactionless``: q_i -> q_f with the base attitude never disturbed.

    q_i, q_f : initial and final configurations [rad] (``*_deg``)
    duration : motion time [s] (joint-interp, the baseline, runs over the same time)
    """

    q_i: tuple[float, ...]
    q_f: tuple[float, ...]
    duration: float = field(default=120.0, metadata={"min": 1e-3})

    def __post_init__(self):
        finite_q(self.q_i, "q_i")
        finite_q(self.q_f, "q_f")

    @property
    def total_time(self) -> float:
        return float(self.duration)

    def extras(self, robot, sim) -> dict:
        return endpoint_metrics(sim.q, self.q_f)


def endpoint_metrics(q: np.ndarray, q_f) -> dict:
    """Final joint error to q_f [rad] (max over joints) and the joint travel
    sum_j int |qdot_j| dt [rad] of the samples q (N, n)."""
    return {
        "final_joint_error_rad": final_joint_error(q, q_f),
        "joint_travel_rad": float(np.abs(np.diff(q, axis=0)).sum()),
    }


def _settings(problem, options) -> ArmSettings:
    settings = problem.nlp if problem.nlp is not None else DEFAULT_SETTINGS
    if settings.objective != "motion":
        raise PlannerError(
            f"{problem.path}.nlp.objective: nlp-reactionless expected 'motion' (its plan leaves the base "
            f"at rest by construction), got '{settings.objective}'"
        )
    for key, why in _NOT_TAKEN.items():
        if getattr(settings, key):
            raise PlannerError(f"{problem.path}.nlp.{key}: nlp-reactionless does not take it ({why})")
    return settings


def plan(problem, robot, options, *, name: str) -> dict:
    """Fully reactionless plan q_i -> q_f (module docstring).

    The landing moves the path (by up to the NLP's integration drift) and the NLP bounds
    each RK4 step's mean acceleration, not its peak; when the executed samples exceed the
    rate or acceleration limit, the margin is tightened by the excess and the plan
    re-solved from the landed one (at most :data:`MAX_REPAIRS` times; the record's
    ``limit_repairs`` lists them: the excess, the IPOPT iterations of the plan it
    repaired and the new margins). The record is the last solve's when that one is within
    the limits, else the solve's that exceeds them least (:func:`planner.planners.nlp.repair.least_excess`;
    ``limit_repair_kept`` says which).

    Parameters
    ----------
    problem : a ``ptp-reactionless`` problem (its ``[nlp]`` table, else :data:`DEFAULT_SETTINGS`)
    robot, options : as for every planner (``options.ipopt`` pairs override the settings' ones;
        ``options.warm_start`` a record to start from, see :func:`_warm_start`)
    name : the record's planner name

    Returns a SPEC record with one reactionless phase; raises SolverError (with IPOPT's
    return status and the stage's coupling) if a stage of the continuation fails.
    """
    settings = _settings(problem, options)
    params = validate_params(problem, robot)
    limits = problem.resolved_limits(robot)
    cmodel = CollisionModel(robot, limits.exclude_pairs)
    driven = driven_joints(robot, settings, str(problem.path))
    ws, settings, ipopt = _warm_start(params, robot, options, settings)
    setup = PlanSetup(name, settings, ws, cmodel, monitor=monitor_of(options, f"{name} on {problem.name}"))
    record = _solved(problem, robot, options, setup, ipopt, driven)
    records, ratios, repairs = [record], [repair.limit_ratios(record, limits)], []
    for _ in range(repair.MAX_REPAIRS):
        tightened = repair.tightened_margins(settings, *ratios[-1])
        if tightened is None:
            break
        repairs.append(repair.entry(ratios[-1], record["solver"]["iterations"], tightened))
        settings = dataclasses.replace(tightened, coupling_homotopy=())
        landed = Trajectory.from_samples(record["t"], record["q"], record["qdot"])
        ws = WarmStart(f"{ws.name}, then {LANDED}", ws.phases, landed)
        setup = dataclasses.replace(setup, settings=settings, ws=ws)
        setup.monitor.note(f"limit repair {len(repairs)}")
        record = _solved(problem, robot, options, setup, dict(RETIMED_IPOPT), driven)
        records.append(record)
        ratios.append(repair.limit_ratios(record, limits))
    kept = repair.least_excess(ratios)
    record = records[kept]
    record["metrics"]["limit_repairs"] = repairs
    record["metrics"]["limit_repair_kept"] = f"solve {kept + 1} of {len(records)}"
    return record


def _solved(problem, robot, options, setup: PlanSetup, ipopt: dict, driven) -> dict:
    """One solve from ``setup.ws`` (``ipopt``: options over the settings'), the landing and the
    record (:func:`plan`)."""
    params, name, settings, cmodel = problem.params, setup.name, setup.settings, setup.cmodel
    ws = dataclasses.replace(setup.ws, min_clearance_m=min_clearance(setup.ws, cmodel))
    check_guard(problem, robot, settings, ws, driven)
    intervals = mesh_intervals(settings, ws.phases, str(problem.path))
    builder = make_builder(problem, robot, settings, ws, cmodel)
    built = builder.build(intervals)
    homotopy, parameter = settings.coupling_homotopy, "coupling"
    if not homotopy:  # the exact dynamics from the start
        homotopy, parameter = (), "w_jerk"
    ipopt = {**ipopt_options(settings, options), **ipopt, **dict(options.ipopt)}
    setup = dataclasses.replace(setup, ws=ws)
    try:
        res = solve(
            built,
            ipopt,
            homotopy,
            parameter,
            f"{name} on {problem.name}",
            setup.monitor,
            elastic=settings.elastic,
            user_ipopt=options.ipopt,
        )
    except SolverError as exc:  # the best iterate as it is, not landed: its record says how far it ends
        attach_failed_record(
            exc, problem, robot, options, setup, Solved(builder, built, exc.result, []), (intervals,) * 2
        )
        if exc.record is not None:
            exc.record["metrics"].update(endpoint_metrics(np.asarray(exc.record["q"]), params.q_f))
        raise
    history = [history_entry(intervals, intervals, res)]
    res, landing = _landed(builder, built, res, options.dt, settings.substeps)
    record = record_of(problem, robot, options, setup, Solved(builder, built, res, history))
    record["metrics"].update(
        **endpoint_metrics(np.asarray(record["q"]), params.q_f),
        continuation=[dict(stage) for stage in res.stages],
        landing_error_before_rad=landing.error_before_rad,
        landing_steps=landing.steps,
        landing_defect_rad=landing.defect_rad,
    )
    return record


def _warm_start(params, robot, options, settings: ArmSettings) -> tuple[WarmStart, ArmSettings, dict]:
    """Joint interpolation and the settings' continuation; or, with ``--warm-start``, the
    record's plan re-timed to the duration, the exact dynamics from the start and
    :data:`RETIMED_IPOPT`. Returns (warm start, settings, IPOPT options it sets)."""
    T = params.total_time
    phases = (Phase(PHASE_NAME, 0.0, T, True),)
    if options.warm_start is None:
        return WarmStart(LINE, phases, joint_interpolation(params.q_i, params.q_f, 0.0, T)), settings, {}
    record = load_record(options.warm_start, "--warm-start")
    traj, label = retime.retimed_plan(record, options.warm_start, robot.arm_joints, params.q_i, params.q_f, T)
    return WarmStart(label, phases, traj), dataclasses.replace(settings, coupling_homotopy=()), dict(RETIMED_IPOPT)


def _landed(builder, built, res, dt: float, substeps: int):
    """The solution with its control corrected so that the exact integration at ``dt``
    ends on q_f (:func:`planner.planners.nlp.endpoint.land`), and the Landing."""
    v = built.phases[0].vars
    m = len(built.driven)
    U = res.x[v.slices["U"]].reshape(-1, m)
    Q_nodes = res.x[v.slices["Q"]].reshape(-1, m)[::substeps]
    # one phase: its duration is the total, fixed, even when durations are free
    t_nodes = built.phases[0].nominal * np.arange(v.intervals + 1) / v.intervals
    landing = endpoint.land(builder.ns, t_nodes, U, Q_nodes, dt, substeps, endpoint.LANDING_TOL_RAD)
    x = res.x.copy()
    x[v.slices["U"]] = landing.U.ravel()
    return dataclasses.replace(res, x=x), landing


PLANNERS = {"nlp-reactionless": partial(plan, name="nlp-reactionless")}
PLANNER_KINDS = {"nlp-reactionless": frozenset({"ptp-reactionless"})}
KINDS = {"ptp-reactionless": ReactionlessPTPParams}
