"""The record of a solved NLP plan: what it was solved with (:class:`PlanSetup`), the solve's
outcome (:class:`Solved`), its mesh history entries and the SPEC record, for a plan and
for a failed solve's best iterate."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from planner.errors import SolverError
from planner.model.collision import CollisionModel
from planner.model.simulate import simulate
from planner.planners.nlp.assembly import Builder
from planner.planners.nlp.failure import best_result
from planner.planners.nlp.monitor import Monitor, quiet
from planner.planners.nlp.readback import read_solution
from planner.planners.nlp.settings import ArmSettings
from planner.planners.nlp.warm_start import WarmStart
from planner.planners.nlp.wheels import WheelModel
from planner.record import make_record, solver_info

# the mesh history entries that are not a solved mesh of the plan's own NLP
NOT_A_MESH = ("limit_repair", "best_iterate", "free_floating")


@dataclass(frozen=True)
class PlanSetup:
    """What an NLP plan is solved with: the record's planner ``name``, the ``[nlp]``
    settings, the warm start, the problem's collision model, the planned wheels (None:
    free-floating), what its solves show (:func:`planner.planners.nlp.fullarm.monitor_of`;
    default: nothing) and the first solve's start when it is not the warm start (the record's
    ``nlp_start``)."""

    name: str
    settings: ArmSettings
    ws: WarmStart
    cmodel: CollisionModel
    wheels: WheelModel | None = None
    monitor: Monitor = field(default_factory=quiet)
    start: WarmStart | None = None  # the first solve's start when it is not the warm start

    @property
    def first_start(self) -> WarmStart:
        """The start of the first solve: :attr:`start`, else the warm start."""
        return self.start if self.start is not None else self.ws


@dataclass(frozen=True)
class Solved:
    """An NLP solve's outcome: the builder, the NLP it built, IPOPT's result of the last
    mesh and the mesh history (per solve: 'intervals', 'cost', 'iterations', 'ipopt_time_s';
    first, marked 'free_floating', those of the free-floating plan an RW-mode plan started from)."""

    builder: Builder
    built: object
    res: object
    history: list


def _extra(setup: PlanSetup, robot, solved: Solved, sol) -> dict:
    """The record's NLP metrics: warm start, switches, clearance rows, mesh history."""
    settings, ws, cmodel, built, history = setup.settings, setup.ws, setup.cmodel, solved.built, solved.history
    meshes = [h for h in history if not any(key in h for key in NOT_A_MESH)]  # the plan's solved meshes
    return {
        "objective": settings.objective,
        "warm_start": ws.name,
        "nlp_start": setup.first_start.name,
        "warm_start_reason": ws.reason,
        "warm_start_min_clearance_m": ws.min_clearance_m,
        "driven_joints": [robot.arm_joints[i] for i in built.driven],
        "switch_configurations_rad": sol.switches,
        "switch_mismatch_rad": sol.switch_mismatch_rad,
        "rl_integration_defect_rad": sol.rl_defect_rad,
        "rl_control_correction_rad_s": sol.control_correction_rad_s,
        "clearance_rows": built.clearance_rows,
        "nlp_limit_fallbacks": solved.builder.fallbacks,
        "clearance_certified_pairs": [[cmodel.pairs[k].a, cmodel.pairs[k].b] for k in solved.builder.cl.certified],
        "nlp_node_t": sol.node_t.tolist(),
        "mesh_history": history,
        "mesh_change": abs(meshes[-1]["cost"] - meshes[-2]["cost"]) / abs(meshes[-1]["cost"])
        if settings.refine and len(meshes) > 1
        else None,
        **ws.picked,
    }


def history_entry(mesh, controls, res, **extra) -> dict:
    """One ``mesh_history`` entry: the mesh, its control intervals, IPOPT's cost, iterations
    and time (and ``extra``)."""
    return {
        "intervals": list(mesh),
        "control_intervals": list(controls),
        "cost": res.cost,
        "iterations": res.iterations,
        "ipopt_time_s": res.ipopt_time_s,
        **({"elastic": list(res.elastic)} if res.elastic else {}),
        **extra,
    }


def attach_failed_record(exc: SolverError, problem, robot, options, setup: PlanSetup, solved: Solved, meshes) -> None:
    """``exc.record``: the record of the failed solve's best iterate (``solver.success``
    False; its plan read back and simulated as any other), for ``planner solve --out`` to
    write; None when even that iterate cannot be simulated (the error line still says why).
    ``meshes``: the failed solve's (mesh, control intervals)."""
    res = best_result(solved.res)
    best = solved.res.best.iteration if solved.res.best is not None else None
    history = [*solved.history, history_entry(*meshes, res, best_iterate=best)]
    try:
        exc.record = record_of(problem, robot, options, setup, dataclasses.replace(solved, res=res, history=history))
    except Exception:  # noqa: BLE001 (the record is an extra: the SolverError says what failed)
        exc.record = None


def record_of(problem, robot, options, setup: PlanSetup, solved: Solved) -> dict:
    """The SPEC record of a solved NLP: the plan read back (the reactionless phases
    integrated again at ``options.dt``), simulated, with the solver block and NLP metrics."""
    built, res, history, wheels = solved.built, solved.res, solved.history, setup.wheels
    sol = read_solution(built, solved.builder.ns, res.x, options.dt)
    # this NLP's solves: the free-floating plan a start came from counts in its own record
    own = [h for h in history if "free_floating" not in h]
    sim = simulate(robot, sol.traj, dt=options.dt, wheels=wheels is not None, wheel_momentum=sol.wheel_momentum)
    solver = solver_info(
        status="success" if res.success else "failed",
        return_status=res.status,
        iterations=sum(h["iterations"] for h in own),
        cost=res.cost,
        primal_infeasibility=res.inf_pr,
        dual_infeasibility=res.inf_du,
        ipopt_time_s=sum(h["ipopt_time_s"] for h in own),
        nodes=int(len(sol.node_t)),
        variables=int(built.nlp["x"].numel()),
        constraints=int(built.nlp["g"].numel()),
    )
    extra = _extra(setup, robot, solved, sol)
    if sol.node_quat is not None:
        extra["nlp_base_quat"] = sol.node_quat.tolist()
    return make_record(problem.name, setup.name, robot, sim, sol.phases, solver, extra)
