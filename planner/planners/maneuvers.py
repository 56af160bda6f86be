"""The paper's maneuvers (section 4) and the conventional baselines, as registered planners.

Problem kinds ``inspection`` (4.1), ``ptp`` (4.2), ``deploy-full`` (4.3.1) and
``deploy-partial`` (4.3.2); their ``[params]`` schemas are in :mod:`planner.planners.kinds`.

Every planner builds a joint trajectory, simulates it with :func:`planner.model.simulate.simulate`
(free-floating, or RW mode with ``options.wheels``: eq. 26 holds the base) and returns the
SPEC record with the problem kind's own extra metrics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace

import casadi as ca
import numpy as np

from planner.errors import FieldError, PlannerError
from planner.model.collision import CollisionModel
from planner.model.simulate import simulate
from planner.model.trajectory import Trajectory, integrate_law
from planner.model.validity import check_configuration
from planner.planners import controllers as ctl
from planner.planners.fold_scan import pick
from planner.planners.kinds import DeployFullParams, DeployPartialParams, InspectionParams, PTPParams
from planner.planners.rns_path import FoldPath, fold_index, fold_path, path_from
from planner.record import Phase, make_record, solver_info

KINDS = {
    "inspection": InspectionParams,
    "ptp": PTPParams,
    "deploy-full": DeployFullParams,
    "deploy-partial": DeployPartialParams,
}


# --------------------------------------------------------------- planners


@dataclass(frozen=True)
class Plan:
    """A planned joint trajectory, its phases and planner-specific record fields.

    ``paths`` holds, per phase, the reactionless fold path the phase plays (forwards, or
    backwards in time when the path was traced from the phase's end) or None: what the
    NLP planners fit their reactionless curves to.
    """

    traj: Trajectory
    phases: list
    extra: dict = field(default_factory=dict)
    paths: tuple = ()


def _fold_path(robot, params, q0, target, duration, dt, key: str) -> FoldPath:
    """The RNS fold path from ``q0`` (the params field ``key``); a path that cannot start
    names that field and the guards that stopped it (:func:`path_from`)."""
    return path_from(key, params.rns, fold_path, robot, q0, target, duration, params.rns, dt)


def rns_inspection_law(params: InspectionParams, robot) -> ca.Function:
    """The joint-velocity law (t, q) -> qdot of eq. (7) for an inspection problem's parameters."""
    d = params.dls
    settings = ctl.InspectionSettings(
        k_g=params.k_g,
        weight=params.weight,
        k_o=params.k_o,
        damping=d.damping,
        threshold=d.threshold,
        camera=params.camera_frame,
        wrist=params.wrist_frame,
    )
    return ctl.inspection_law(robot, params.q0, params.axis, params.angle, params.duration, settings)


def plan_rns_inspection(params: InspectionParams, robot, options) -> Plan:
    """Eq. (7): reactionless camera rotation with wrist-position stabilisation."""
    traj = integrate_law(rns_inspection_law(params, robot), params.q0, 0.0, params.duration, options.dt)
    return Plan(traj, [Phase("inspection", 0.0, params.duration, True)])


def plan_wrist_inverse_jacobian(params: InspectionParams, robot, options) -> Plan:
    """Conventional wrist-only inverse-Jacobian camera rotation (Fig. 5b)."""
    d = params.dls
    law = ctl.wrist_orientation_law(
        robot,
        params.q0,
        params.axis,
        params.angle,
        params.duration,
        params.k_o,
        d.damping,
        d.threshold,
        params.camera_frame,
    )
    traj = integrate_law(law, params.q0, 0.0, params.duration, options.dt)
    return Plan(traj, [Phase("inspection", 0.0, params.duration, False)])


def plan_rns_3phase(params: PTPParams, robot, options) -> Plan:
    """3-phase method (4.2.1): RNS path q_i -> FA-1, joint interpolation FA-1 -> FA-2, reversed RNS path FA-2 -> q_f."""
    t1, t2, t3 = params.durations
    ph1 = _fold_path(robot, params, params.q_i, params.fold_angle, t1, options.dt, "q_i")
    ph3 = _fold_path(robot, params, params.q_f, params.fold_angle, t3, options.dt, "q_f")
    fa1 = ph1.traj.sample(np.array([t1]))[0][0]
    fa2 = ph3.traj.sample(np.array([t3]))[0][0]
    traj = Trajectory.concatenate(
        [ph1.traj, ctl.joint_interpolation(fa1, fa2, t1, t2), ctl.reversed_in_time(ph3.traj, t1 + t2)]
    )
    phases = [
        Phase("I: reactionless q_i -> FA-1", 0.0, t1, True),
        Phase("II: joint interpolation FA-1 -> FA-2", t1, t1 + t2, False),
        Phase("III: reactionless FA-2 -> q_f", t1 + t2, t1 + t2 + t3, True),
    ]
    extra = {"fa1_rad": fa1.tolist(), "fa2_rad": fa2.tolist(), **ph1.info("phase1"), **ph3.info("phase3")}
    return Plan(traj, phases, extra, (ph1, None, ph3))


def plan_joint_interp(params, robot, options) -> Plan:
    """JS-C: straight joint-space line q_i -> q_f with a quintic profile over the problem's total time."""
    total = params.total_time
    return Plan(ctl.joint_interpolation(params.q_i, params.q_f, 0.0, total), [Phase("joint-interp", 0.0, total, False)])


def _task_plan(law_of: Callable, params: PTPParams, robot, options, name: str) -> Plan:
    total = params.total_time
    traj = integrate_law(law_of(params), params.q_i, 0.0, total, options.dt)
    return Plan(traj, [Phase(name, 0.0, total, False)])


def plan_inverse_jacobian(params: PTPParams, robot, options) -> Plan:
    """IJ-C: camera along a straight quintic line to the task target, positioning subchain only."""
    d = params.dls
    return _task_plan(
        lambda p: ctl.inverse_jacobian_law(
            robot, p.q_i, p.target, p.total_time, p.ij_gain, d.damping, d.threshold, p.task_frame
        ),
        params,
        robot,
        options,
        "inverse-jacobian",
    )


def plan_transpose_jacobian(params: PTPParams, robot, options) -> Plan:
    """TJ-C: transpose-Jacobian tracking of the same straight line."""
    return _task_plan(
        lambda p: ctl.transpose_jacobian_law(robot, p.q_i, p.target, p.total_time, p.tj_gain, p.task_frame),
        params,
        robot,
        options,
        "transpose-jacobian",
    )


def plan_rns_deploy(params: DeployFullParams, robot, options) -> Plan:
    """Fully reactionless deployment along the 1-D RNS path of the positioning subchain (4.3.1)."""
    path = _fold_path(robot, params, params.q0, params.fold_target, params.duration, options.dt, "q0")
    return Plan(path.traj, [Phase("reactionless deployment", 0.0, params.duration, True)], path.info("deploy"))


def plan_rns_deploy_partial(params: DeployPartialParams, robot, options) -> Plan:
    """4.3.2: joint interpolation stowed -> switch, then the reversed RNS path switch -> q_f."""
    t1, t2 = params.durations
    back = _fold_path(robot, params, params.q_f, params.fold_angle, t2, options.dt, "q_f")
    q_sw = back.traj.sample(np.array([t2]))[0][0]
    traj = Trajectory.concatenate(
        [ctl.joint_interpolation(params.q_i, q_sw, 0.0, t1), ctl.reversed_in_time(back.traj, t1)]
    )
    phases = [
        Phase("conventional: stowed -> switch", 0.0, t1, False),
        Phase("reactionless: switch -> q_f", t1, t1 + t2, True),
    ]
    return Plan(traj, phases, {"switch_configuration_rad": q_sw.tolist(), **back.info("reactionless")}, (None, back))


def validate_params(problem, robot):
    """Check the params against the robot: configuration lengths, frame and fold-joint names (file and key named).

    Returns the params with every ``*_frame`` resolved to a link of the robot (``""``, the
    default of task and camera frames, is the arm's end effector), and a fold angle and
    durations where a ``ptp`` or ``deploy-partial`` problem gave none
    (:func:`planner.planners.fold_scan.pick`).
    """
    where = f"{problem.path}.params"
    params = problem.params
    limits = problem.resolved_limits(robot)
    cmodel = CollisionModel(robot, limits.exclude_pairs)
    for f in fields(params):
        value = getattr(params, f.name)
        key = f"{where}.{problem.params_key(f.name)}"
        if f.name.startswith("q") and isinstance(value, tuple):
            check_configuration(robot, limits, robot.check_q(value, key), key, cmodel)
        if f.name.endswith("_frame"):
            params = replace(params, **{f.name: robot.resolve_frame(value, f"{where}.{f.name}")})
    rns = getattr(params, "rns", None)
    if rns is not None:
        try:
            i_fold, _ = fold_index(robot, rns.fold_joint)
        except PlannerError as exc:
            raise PlannerError(f"{where}.rns.fold_joint: {exc}") from None
        lo, hi = limits.lower[i_fold], limits.upper[i_fold]
        for key in ("fold_angle", "fold_target"):
            value = getattr(params, key, None)
            if value is not None and not lo - 1e-9 <= value <= hi + 1e-9:
                raise PlannerError(
                    f"{where}.{problem.params_key(key)}: {np.rad2deg(value):.1f} deg is outside the fold joint's range "
                    f"[{np.rad2deg(lo):.1f}, {np.rad2deg(hi):.1f}] deg"
                )
    if hasattr(params, "picked"):  # a fold angle or durations left out: picked by a scan
        try:
            params = pick(params, robot, limits, cmodel)
        except FieldError as exc:
            raise PlannerError(f"{problem.path}.{file_key(problem, exc.key)}: {exc.message}") from None
    return params


def file_key(problem, key: str) -> str:
    """``key`` (from the file's top: ``params.q_i``, ``joints.positioning``) with a params
    key as the file wrote it (``params.q_i_deg`` for a configuration given in degrees)."""
    head, _, name = key.partition(".")
    return f"params.{problem.params_key(name)}" if head == "params" else key


def picked_info(params) -> dict:
    """The record metrics of what :func:`validate_params` picked for ``params`` (none: {})."""
    picked = getattr(params, "picked", None)
    return picked.info() if picked is not None else {}


def make_plan(problem, robot, options, name: str) -> Plan:
    """The Plan of planner ``name`` on ``problem`` (validated), without simulating it."""
    if name not in PLANS:
        raise PlannerError(f"unknown closed-form planner '{name}'; valid: {', '.join(sorted(PLANS))}")
    return _call(problem, validate_params(problem, robot), robot, options, name)


def _call(problem, params, robot, options, name: str) -> Plan:
    """Planner ``name`` on validated ``params``, its extra metrics with what was picked for
    them (:func:`picked_info`); a params value it cannot use names the file too."""
    try:
        plan = PLANS[name](params, robot, options)
    except FieldError as exc:
        raise PlannerError(f"{problem.path}.{file_key(problem, exc.key)}: {exc.message}") from None
    return replace(plan, extra={**plan.extra, **picked_info(params)})


def _planner(name: str) -> Callable:
    """Registry planner ``name``: its Plan, simulated, as a record."""
    plan_fn = PLANS[name]

    def run(problem, robot, options):
        params = validate_params(problem, robot)
        plan = _call(problem, params, robot, options, name)
        limits = problem.resolved_limits(robot) if options.wheels else None
        wheel_limits = (limits.wheel_effort, limits.wheel_velocity) if limits else None
        momentum = getattr(params, "momentum", None)  # kinds without one start at rest
        try:
            sim = simulate(robot, plan.traj, options.dt, options.wheels, wheel_limits=wheel_limits, momentum=momentum)
        except FieldError as exc:
            raise PlannerError(f"{problem.path}.params.{exc.key}: {exc.message}") from None
        extra = {**params.extras(robot, sim), **plan.extra}
        return make_record(problem.name, name, robot, sim, plan.phases, solver_info(), extra)

    run.__name__ = name.replace("-", "_")
    run.__doc__ = plan_fn.__doc__
    return run


PLANS = {
    "rns-inspection": plan_rns_inspection,
    "wrist-inverse-jacobian": plan_wrist_inverse_jacobian,
    "rns-3phase": plan_rns_3phase,
    "joint-interp": plan_joint_interp,
    "inverse-jacobian": plan_inverse_jacobian,
    "transpose-jacobian": plan_transpose_jacobian,
    "rns-deploy": plan_rns_deploy,
    "rns-deploy-partial": plan_rns_deploy_partial,
}
PLANNERS = {name: _planner(name) for name in PLANS}
# the problem kinds each planner applies to (the params it reads)
PLANNER_KINDS = {
    "rns-inspection": frozenset({"inspection"}),
    "wrist-inverse-jacobian": frozenset({"inspection"}),
    "rns-3phase": frozenset({"ptp"}),
    # needs only q_i, q_f and a duration
    "joint-interp": frozenset({"ptp", "deploy-partial", "ptp-reactionless"}),
    "inverse-jacobian": frozenset({"ptp"}),
    "transpose-jacobian": frozenset({"ptp"}),
    "rns-deploy": frozenset({"deploy-full"}),
    "rns-deploy-partial": frozenset({"deploy-partial"}),
}
# every planner here has the RW mode of eq. (26): the wheels hold the base (energy-compare's premise)
HOLDS_BASE = frozenset(PLANNERS)
