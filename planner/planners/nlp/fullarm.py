"""The NLP planners ``nlp-3phase`` and ``nlp-deploy``: warm start, solve, record.

The paper (4.2.1) calls the optimal 3-phase path desirable but difficult and settles for
the folded-arm heuristic. Here the whole plan is optimised: the phase structure (names,
durations, which phases are reactionless) comes from the RNS planner of the same problem
(``rns-3phase``, ``rns-deploy-partial``), and so does the initial guess where that plan is
collision-free (else :mod:`planner.planners.nlp.warm_start`'s projected joint interpolation); the NLP frees the
switch configurations in every driven joint, the phase durations and both kinds of
path, with the reactionless phases carrying the exact null-space dynamics over the
driven joints (all arm joints unless ``[nlp] joints`` says otherwise).
"""

from __future__ import annotations

import dataclasses
from functools import partial

import numpy as np

from planner.errors import PlannerError, SolverError
from planner.model.collision import CollisionModel
from planner.planners.nlp import repair
from planner.planners.nlp.assembly import Builder
from planner.planners.nlp.clearance import ClearanceModel
from planner.planners.nlp.conventional import energy_value
from planner.planners.nlp.elastic import ELASTIC_STATUSES, elastic_mode, recover
from planner.planners.nlp.failure import solver_error
from planner.planners.nlp.monitor import Monitor, quiet
from planner.planners.nlp.plan_record import PlanSetup, Solved, attach_failed_record, history_entry, record_of
from planner.planners.nlp.problem import PointSpec, compile_points
from planner.planners.nlp.reactionless import NullSpace, momentum_value
from planner.planners.nlp.readback import read_solution
from planner.planners.nlp.settings import ARM_OBJECTIVES, ArmSettings, ipopt_options, mesh_intervals
from planner.planners.nlp.solver import solve_nlp
from planner.planners.nlp.torque import needed as torque_needed
from planner.planners.nlp.torque import torque_spec
from planner.planners.nlp.warm_start import WarmStart, choose, record_start
from planner.planners.nlp.wheels import WheelModel
from planner.record_file import check_record

FREE_FLOATING_START = "the free-floating plan"  # the start's name in RW mode


def _settings(settings: ArmSettings, options) -> ArmSettings:
    if options.objective is not None:
        if options.objective not in ARM_OBJECTIVES:
            raise PlannerError(
                f"--objective: expected {' or '.join(map(repr, ARM_OBJECTIVES))}, got '{options.objective}'"
            )
        settings = dataclasses.replace(settings, objective=options.objective)
    return settings


def driven_joints(robot, settings: ArmSettings, where: str) -> np.ndarray:
    """Arm indices of the joints the NLP drives (``[nlp] joints``, default all)."""
    if not settings.joints:
        return np.arange(robot.n)
    unknown = [j for j in settings.joints if j not in robot.arm_joints]
    if unknown:
        raise PlannerError(
            f"{where}.nlp.joints: {unknown[0]!r} is not an arm joint; arm joints: {', '.join(robot.arm_joints)}"
        )
    if len(settings.joints) < 4:
        raise PlannerError(
            f"{where}.nlp.joints: a reactionless phase needs at least 4 driven joints, got {len(settings.joints)}"
        )
    return np.array(sorted(robot.arm_joints.index(j) for j in settings.joints))


def check_guard(problem, robot, settings: ArmSettings, ws: WarmStart, driven: np.ndarray) -> None:
    """Refuse a plan whose reactionless phase must start or end where the singularity guard
    already fails: IPOPT would only report the fixed end configuration as infeasible."""
    if settings.min_singular_value <= 0:
        return
    phases = ws.phases
    ends = [(phases[0], ws.traj.t0, "start"), (phases[-1], ws.traj.t1, "end")]
    for phase, t, what in ends:
        if not phase.reactionless:
            continue
        q = ws.traj.sample(np.array([t]))[0][0]
        smallest = np.linalg.svd(robot.momentum_matrices(q)[1][:, driven], compute_uv=False).min()
        if smallest < settings.min_singular_value:
            raise PlannerError(
                f"{problem.path}: nlp.min_singular_value: expected at most the smallest singular value of "
                f"M~_wm at the plan's {what} configuration ({smallest:.3g} kg m^2, where reactionless phase "
                f"'{phase.name}' {what}s), got {settings.min_singular_value:g}"
            )


def monitor_of(options, name: str) -> Monitor:
    """The progress line and log of a plan's solves, as the run options ask (``name``: what it shows)."""
    return Monitor(name, progress=options.solver_progress, verbose=options.verbose)


def solve(
    built,
    ipopt: dict,
    homotopy: tuple[float, ...],
    parameter: str,
    name: str,
    monitor: Monitor | None = None,
    *,
    elastic: str = "fallback",
    user_ipopt: tuple = (),
):
    """IPOPT on the built NLP after a continuation in ``parameter`` (see
    :func:`planner.planners.nlp.solver.solve_nlp`), with an elastic phase as ``elastic``
    says (``[nlp] elastic``; :func:`planner.planners.nlp.elastic.recover`; ``user_ipopt``:
    the run's ``--ipopt`` pairs, over its warm options); SolverError, with IPOPT's status,
    the most violated constraint group and what to change, if it fails. The error carries
    the solve's result (``result``: the last iterate, or the point an elastic phase
    ended at) for a record of its best iterate."""
    monitor = monitor if monitor is not None else quiet()
    first = (
        recover(built, ipopt, parameter, monitor, homotopy=homotopy, user_ipopt=user_ipopt)
        if elastic == "first"
        else None
    )
    if first is not None and first.success:
        return first
    res = solve_nlp(built, ipopt, homotopy, parameter, monitor)
    if first is not None:  # the elastic phase failed: the plain solve, and what the phase cost
        res = dataclasses.replace(
            res,
            iterations=res.iterations + first.iterations,
            ipopt_time_s=res.ipopt_time_s + first.ipopt_time_s,
            elastic=first.elastic,
        )
    elif not res.success and elastic == "fallback" and res.status in ELASTIC_STATUSES:
        res = recover(built, ipopt, parameter, monitor, res, homotopy, user_ipopt) or res
    if not res.success:
        raise solver_error(name, built, res, parameter)
    return res


def wheel_model(robot, settings: ArmSettings, options, limits) -> WheelModel | None:
    """The wheels the NLP plans (``--wheels``), or None for a free-floating plan."""
    if not options.wheels:
        return None
    if settings.objective != "attitude":
        raise PlannerError(
            "--wheels: expected the attitude objective; the energy objective (T_sum, eq. 24) already "
            "assumes wheels that hold the base, so there is no wheel motion to plan"
        )
    return WheelModel.of(robot, limits)


def make_builder(
    problem, robot, settings: ArmSettings, ws: WarmStart, cmodel: CollisionModel, wheels: WheelModel | None = None
) -> Builder:
    """The NLP builder of a warm-started problem: driven joints, null space, clearance (on
    ``cmodel``, the problem's collision model), the compiled point functions its
    objective needs and, with ``wheels``, the wheels as decision variables."""
    limits = problem.resolved_limits(robot)
    driven = driven_joints(robot, settings, str(problem.path))
    q_hold = ws.traj.sample(np.array([ws.traj.t0]))[0][0]
    ns = NullSpace(robot, driven, q_hold)
    bounds = (limits.lower, limits.upper)
    cl = ClearanceModel(
        robot,
        cmodel,
        driven,
        q_hold,
        limits.clearance_m,
        bounds,
        settings.rate_smoothing,
        settings.flat_ends,
        settings.tight_base,
    )
    specs = {"momentum": PointSpec(momentum_value(robot, driven, q_hold)), **cl.point_specs()}
    if settings.objective == "energy":
        specs["energy"] = PointSpec(energy_value(robot, driven, q_hold))
    if torque_needed(limits.effort):
        specs["torque"] = torque_spec(robot, driven, q_hold)
    functions = compile_points(specs)  # on a cold cache, their libraries compile at once
    return Builder(robot, ws, settings, limits, functions, ns, cl, driven, wheels)


def plan(problem, robot, options, *, name: str, warm: str, settings: ArmSettings | None = None) -> dict:
    """Full-arm NLP plan: warm start from ``warm``, optimise, integrate and re-simulate; in
    RW mode the NLP with wheels starts from the free-floating plan (:func:`free_floating_start`).

    Parameters
    ----------
    problem, robot, options : as for every planner (``options.objective`` overrides)
    name : the record's planner name
    warm : the RNS planner whose plan warm-starts the NLP (``rns-3phase``, ``rns-deploy-partial``)
        where it is collision-free (else :func:`planner.planners.nlp.warm_start.projected_interpolation`)
    settings : ArmSettings (default: the problem's ``[nlp]`` table, else the defaults)

    Returns a SPEC record; raises SolverError (with IPOPT's return status) if IPOPT fails.
    """
    if settings is None:
        settings = problem.nlp if problem.nlp is not None else ArmSettings()
    settings = _settings(settings, options)
    check_free_floating_plan(problem, options, name)
    limits = problem.resolved_limits(robot)
    cmodel = CollisionModel(robot, limits.exclude_pairs)
    driven = driven_joints(robot, settings, str(problem.path))
    wheels = wheel_model(robot, settings, options, limits)
    # the warm start is a free-floating plan (zero wheel momentum) in either mode
    ws = choose(problem, robot, dataclasses.replace(options, wheels=False), warm, driven, cmodel, limits.clearance_m)
    check_guard(problem, robot, settings, ws, driven)
    setup = PlanSetup(name, settings, ws, cmodel, wheels, monitor_of(options, f"{name} on {problem.name}"))
    intervals = mesh_intervals(settings, ws.phases, str(problem.path))
    start, history = free_floating_start(problem, robot, options, setup, warm, intervals)
    setup = dataclasses.replace(setup, start=start)
    solved = _solve_meshes(problem, robot, options, setup, intervals, history)
    return _repaired(problem, robot, options, setup, solved, limits)


def check_free_floating_plan(problem, options, name: str) -> None:
    """Refuse ``options.free_floating_plan`` outside RW mode, or when it is not the solved
    free-floating record of ``name`` on ``problem`` with the run's objective (one line)."""
    rec = options.free_floating_plan
    if rec is None:
        return
    where = "Options.free_floating_plan"
    if not options.wheels or options.warm_start is not None:
        raise PlannerError(f"{where}: only for {name} in RW mode (--wheels) without --warm-start")
    expected = f"{where}: expected the solved free-floating record of {name} on {problem.name}"
    solver, metrics, run = (
        rec.get(key) if isinstance(rec.get(key), dict) else {} for key in ("solver", "metrics", "options")
    )
    got = (rec.get("problem"), rec.get("planner"), rec.get("mode"), solver.get("status"), run.get("objective"))
    want = (problem.name, name, "free-floating", "success", options.objective)
    if got != want or not isinstance(solver.get("return_status"), str):
        raise PlannerError(
            f"{expected} (objective {options.objective}), got problem, planner, mode, status, objective {got}"
        )
    try:  # its samples and phases, as a --warm-start file's are checked
        check_record(rec, "record")
    except PlannerError as exc:
        raise PlannerError(f"{expected}: {exc}") from None
    if not isinstance(metrics.get("mesh_history"), list):
        raise PlannerError(
            f"{where}.metrics.mesh_history: expected the record's solves, got {metrics.get('mesh_history')!r:.40}"
        )


def free_floating_start(
    problem, robot, options, setup: PlanSetup, warm: str, intervals
) -> tuple[WarmStart | None, list]:
    """In RW mode, the start of the NLP with wheels: the free-floating plan (:func:`plan`
    without wheels, on the same settings), and its ``mesh_history`` entries, marked
    ``free_floating`` with its IPOPT status.

    That plan, the wheels at rest, is feasible for the NLP with wheels (to the resampling of
    its record), which then only moves it where the wheels help instead of the whole path
    from the warm start. ``options.free_floating_plan``, when given, is that record (the
    report's free-floating run). (None, []) in free-floating mode or with the user's
    ``--warm-start``; (None, its entries) when IPOPT does not solve the free-floating NLP:
    the NLP with wheels then starts from the warm start.
    """
    if setup.wheels is None or options.warm_start is not None:
        return None, []
    record = options.free_floating_plan
    try:
        if record is None:
            setup.monitor.note("the free-floating plan first: the plan with wheels starts from it")
            free = dataclasses.replace(options, wheels=False)
            record = plan(problem, robot, free, name=setup.name, warm=warm, settings=setup.settings)
        start = record_start(record, FREE_FLOATING_START, problem, robot, setup.ws, setup.cmodel, FREE_FLOATING_START)
        status, entries = record["solver"]["return_status"], record["metrics"]["mesh_history"]
    except SolverError as exc:
        setup.monitor.note(
            f"the free-floating plan stopped with {exc.status}: the plan with wheels starts from {setup.ws.name}"
        )
        start, status = None, exc.status
        entries = (
            exc.record["metrics"]["mesh_history"] if exc.record else [history_entry(intervals, intervals, exc.result)]
        )
    return start, [{**h, "free_floating": status} for h in entries]


def _solve_meshes(problem, robot, options, setup: PlanSetup, intervals, history=()) -> Solved:
    """The NLP solved on ``intervals`` from ``setup``'s start, then on each of ``refine``
    doublings of it in the same control space
    (:meth:`planner.planners.nlp.assembly.Builder.build`): what the doublings change is the
    transcription's error and its margins between points, so the cost's change measures
    them. ``history``: the mesh history entries before this NLP's."""
    settings = setup.settings
    builder = make_builder(problem, robot, settings, setup.ws, setup.cmodel, setup.wheels)
    ipopt = ipopt_options(settings, options)
    history, label, start = list(history), f"{setup.name} on {problem.name}", setup.first_start
    for level in range(settings.refine + 1):
        mesh = tuple(n * 2**level for n in intervals)
        setup.monitor.note(f"building the NLP on mesh {list(mesh)}")
        built = builder.build(mesh, intervals, start)
        # from a coarser optimum IPOPT's default push into the bounds' interior moves the start away
        opts = repair.warm_ipopt(ipopt, options.ipopt) if level else ipopt
        setup.monitor.note(f"mesh {list(mesh)}")
        try:
            res = solve(
                built,
                opts,
                settings.clearance_homotopy,
                "relax",
                f"{label} (mesh {list(mesh)})",
                setup.monitor,
                elastic=elastic_mode(settings, level == 0),
                user_ipopt=options.ipopt,
            )
        except SolverError as exc:
            failed = Solved(builder, built, exc.result, history)
            attach_failed_record(exc, problem, robot, options, setup, failed, (mesh, intervals))
            raise
        history.append(history_entry(mesh, intervals, res))
        # the next mesh's control space holds this optimum: it starts there
        sol = read_solution(built, builder.ns, res.x, options.dt) if level < settings.refine else None
        start = WarmStart("coarser mesh", tuple(sol.phases), sol.traj) if sol else None
    return Solved(builder, built, res, history)


def _repaired(problem, robot, options, setup: PlanSetup, solved: Solved, limits) -> dict:
    """The record, after limit repairs (:mod:`planner.planners.nlp.repair`): while its samples
    exceed a rate, acceleration or torque limit, the NLP is built again with those margins
    tightened and solved from the last optimum (``limit_repairs`` in the record; a repair
    IPOPT does not solve ends them). The last solve within the limits is kept, else the
    one that exceeds them least (``limit_repair_kept``)."""
    record = record_of(problem, robot, options, setup, solved)
    records, ratios, repairs = [record], [repair.limit_ratios(record, limits, robot)], []
    mesh, controls = (tuple(solved.history[-1][k]) for k in ("intervals", "control_intervals"))
    for k in range(repair.MAX_REPAIRS):
        tightened = repair.tightened_margins(setup.settings, *ratios[-1])
        if tightened is None:
            break
        repairs.append(repair.entry(ratios[-1], record["solver"]["iterations"], tightened))
        setup = dataclasses.replace(setup, settings=tightened)
        builder = make_builder(problem, robot, tightened, setup.ws, setup.cmodel, setup.wheels)
        built = builder.build(mesh, controls)
        lo, hi = built.bounds["lbx"], built.bounds["ubx"]
        built = dataclasses.replace(built, bounds={**built.bounds, "x0": np.clip(solved.res.x, lo, hi)})
        ipopt = repair.warm_ipopt(ipopt_options(tightened, options), options.ipopt)
        setup.monitor.note(f"limit repair {k + 1}")
        try:
            res = solve(
                built,
                ipopt,
                (),
                "relax",
                f"{setup.name} on {problem.name} (limit repair {k + 1})",
                setup.monitor,
                elastic=elastic_mode(tightened, False),
                user_ipopt=options.ipopt,
            )
        except SolverError as exc:
            repairs[-1]["failed"] = exc.status
            break
        solved = Solved(builder, built, res, [*solved.history, history_entry(mesh, controls, res, limit_repair=k + 1)])
        record = record_of(problem, robot, options, setup, solved)
        records.append(record)
        ratios.append(repair.limit_ratios(record, limits, robot))
    kept = repair.least_excess(ratios)
    record = records[kept]
    record["metrics"]["limit_repairs"] = repairs
    record["metrics"]["limit_repair_kept"] = f"solve {kept + 1} of {len(records)}"
    return record


PLANNERS = {
    "nlp-3phase": partial(plan, name="nlp-3phase", warm="rns-3phase"),
    "nlp-deploy": partial(plan, name="nlp-deploy", warm="rns-deploy-partial"),
}
PLANNER_KINDS = {"nlp-3phase": frozenset({"ptp"}), "nlp-deploy": frozenset({"deploy-partial"})}
KINDS = {}
