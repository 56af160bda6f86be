"""Energy analyses of paper section 5 as named problems: C_err maps (the energy comparison of 5.5
is :mod:`planner.analysis.energy_compare`).

Planners (``PLANNERS``):

* ``cerr-map``: C_err (eq. 17) over a joint grid. For kind ``energy-planar`` the
  planar 2-DoF model of 5.3.1 (built from the problem's parameters, shoulder offset
  included); for kind ``energy-spatial`` the positioning subchain of the problem's
  robot with the wrist frozen (grid of eqs. 20-21).
* ``cerr-param-variation``: mean C_err of the planar model over the mass and length
  scales of eqs. (18)-(19).

Here are the kinds' params (``KINDS``), the planners and the record of an analysis; the
planar model's URDF and task are :mod:`planner.analysis.planar`, the numbers drawn from a
C_err map :mod:`planner.analysis.cerr_metrics`. A sweep's grid (the problem's ``grid`` or
``--grid``) is checked against the schema's bounds and its size against
:data:`planner.analysis.sweep.MAX_SWEEP_POINTS` before it runs.

An analysis record has the SPEC layout with an empty trajectory; its numbers and
figure data are in ``metrics``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass, field
from functools import partial

import numpy as np

from planner.analysis.cerr_metrics import cerr_metrics, mean_projection, min_projection
from planner.analysis.planar import POS, PlanarModel, planar_grid, planar_robot_path, planar_task, robot_from_text
from planner.analysis.sweep import (
    CerrTask,
    Grid,
    axis_values,
    cerr_chunk,
    check_points,
    check_scheduler,
    run_sweep,
    sweep_cerr,
)
from planner.errors import FieldError, PlannerError
from planner.record import RECORD_FORMAT, relative_path, solver_info


# ------------------------------------------------------------------ parameters
@dataclass(frozen=True)
class PlanarParams:
    """``energy-planar``: C_err over [-pi, pi)^2 on a ``grid`` x ``grid`` lattice."""

    model: PlanarModel = field(default_factory=PlanarModel)
    grid: int = field(default=100, metadata={"min": 2, "max": 4000})
    low_cerr: float = field(default=0.99, metadata={"min": 0.0, "max": 1.0})
    chunk: int = field(default=200_000, metadata={"min": 1})


@dataclass(frozen=True)
class ParamVariationParams:
    """``energy-param-variation``: m* = alpha m, l* = beta l (eqs. 18-19).

    ``scale_inertia``: the link inertia follows the rod, I* = alpha beta^2 I (the
    paper scales "mass and length"; a rod's inertia cannot stay fixed when both change).
    """

    model: PlanarModel = field(default_factory=PlanarModel)
    alpha_min: float = field(default=0.1, metadata=POS)
    alpha_max: float = field(default=1.0, metadata=POS)
    alpha_points: int = field(default=10, metadata={"min": 1})
    beta_min: float = field(default=0.5, metadata=POS)
    beta_max: float = field(default=1.0, metadata=POS)
    beta_points: int = field(default=6, metadata={"min": 1})
    scale_inertia: bool = True
    grid: int = field(default=100, metadata={"min": 2, "max": 4000})

    def __post_init__(self):
        for name in ("alpha", "beta"):
            lo, hi = getattr(self, f"{name}_min"), getattr(self, f"{name}_max")
            if hi < lo:
                raise ValueError(f"{name}_max {hi:g} is below {name}_min {lo:g}")


@dataclass(frozen=True)
class SpatialParams:
    """``energy-spatial``: C_err over the positioning subchain, wrist frozen (eqs. 20-21).

    ``lower``/``upper``/``periodic`` per positioning joint; periodic axes exclude the
    upper end (it is the lower one). ``slices``: (theta1, theta2) pairs [rad] of the
    Fig. 16 maps over (theta3, theta4) on ``slice_grid`` points per axis.
    """

    grid: int = field(default=50, metadata={"min": 2, "max": 400})
    lower: tuple[float, ...] = (-math.pi, -math.pi / 2, -math.pi, -math.pi)
    upper: tuple[float, ...] = (math.pi, math.pi / 2, math.pi, math.pi)
    periodic: tuple[bool, ...] = (True, False, True, True)
    wrist: tuple[float, ...] = (math.pi, math.pi, 0.0)
    slices: tuple[tuple[float, float], ...] = ((0.0, 0.785), (0.523, 0.0))
    slice_grid: int = field(default=50, metadata={"min": 2, "max": 1000})
    low_cerr: float = field(default=0.99, metadata={"min": 0.0, "max": 1.0})
    chunk: int = field(default=250_000, metadata={"min": 1})

    def __post_init__(self):
        if not len(self.lower) == len(self.upper) == len(self.periodic):
            raise ValueError("lower, upper and periodic need one entry per positioning joint")
        if any(lo >= hi for lo, hi in zip(self.lower, self.upper)):
            raise ValueError("every lower bound must be below its upper bound")


# ------------------------------------------------------------------ records
def analysis_record(problem, planner: str, robot_path: str, robot, metrics: dict, solver: dict | None = None) -> dict:
    """A SPEC record for an analysis: no trajectory, figures in ``metrics``.

    The trajectory metrics of the SPEC are present as None (they do not apply).
    """
    base = {
        "max_dev_deg": None,
        "max_rotation_deg": None,
        "final_dev_deg": None,
        "final_rotation_deg": None,
        "T_sum": None,
        "T_max": None,
        "max_rw_torque": None,
        "max_reactionless_residual": None,
    }
    return {
        "format": RECORD_FORMAT,
        "problem": problem.name,
        "planner": planner,
        "robot": robot_path,
        "joint_names": list(robot.arm_joints),
        "wheel_names": list(robot.wheel_joints),
        "mode": "analysis",
        "t": [],
        "q": [],
        "qdot": [],
        "base_quat": [],
        "wheel_rate": [],
        "phases": [],
        "metrics": {**base, **metrics},
        "solver": solver or solver_info(return_status="sweep"),
    }


# ------------------------------------------------------------------ planners
def sweep_grid(problem, options, dims: int, per_point: int = 1) -> int:
    """Points per joint of a sweep: ``--grid`` (checked against the schema's bounds) or ``params.grid``.

    Parameters
    ----------
    problem : Problem
        The sweep problem; its ``params.grid`` field carries the bounds.
    options : Options
        The run options (``grid``, ``scheduler``).
    dims : int
        Swept joints.
    per_point : int
        Models evaluated at each grid point (the parameter variation's alpha x beta).

    Returns
    -------
    int
        The points per joint; PlannerError when out of bounds or when the sweep would
        exceed :data:`planner.analysis.sweep.MAX_SWEEP_POINTS`.
    """
    check_scheduler(options.scheduler)
    meta = next(f.metadata for f in dataclasses.fields(problem.params) if f.name == "grid")
    key = f"{problem.path}.params.grid"
    n = problem.params.grid
    if options.grid is not None:
        n, key = options.grid, "--grid"
        lo, hi = meta.get("min"), meta.get("max")
        if (lo is not None and n < lo) or (hi is not None and n > hi):
            raise PlannerError(f"--grid: {n} is out of range [{lo}, {hi}] (the bounds of {problem.path}.params.grid)")
    check_points(per_point * n**dims, key, f"{n} per joint over {dims} joint(s) x {per_point} model(s)")
    return n


def run_planar(problem, robot, options) -> dict:
    """``cerr-map`` on the planar model: C_err over [-pi, pi)^2 (Figs. 14, 17)."""
    p = problem.params
    n = sweep_grid(problem, options, 2)
    task, grid = planar_task(p.model), planar_grid(n)
    res = sweep_cerr(task, grid, p.chunk, options.scheduler, options.progress, "planar C_err")
    planar = robot_from_text(task.urdf_text, "planar-2dof")
    shape = grid.shape
    metrics = {
        **cerr_metrics(res, grid, p.low_cerr),
        "model": asdict(p.model),
        "axes": [list(a) for a in grid.axes],
        "cerr_map": res["cerr"].reshape(shape).tolist(),
        "det_map": res["det"].reshape(shape).tolist(),  # = |M~_wm z row| = sv_min for one coupled row
        "bound_map": res["bound"].reshape(shape).tolist(),
    }
    return analysis_record(problem, "cerr-map", planar_robot_path(task.urdf_text), planar, metrics)


def variation_chunk(tasks: tuple[CerrTask, ...], grid: Grid, start: int, stop: int) -> dict[str, np.ndarray]:
    """Mean and min C_err of the models ``tasks[start:stop]`` (the whole ``grid`` each)."""
    means, mins = [], []
    for task in tasks[start:stop]:
        c = cerr_chunk(task, grid, 0, grid.size)["cerr"]
        means.append(c.mean())
        mins.append(c.min())
    return {"mean": np.array(means), "min": np.array(mins)}


def run_param_variation(problem, robot, options) -> dict:
    """``cerr-param-variation``: mean C_err over alpha x beta (eqs. 18-19, Fig. 15)."""
    p = problem.params
    n = sweep_grid(problem, options, 2, p.alpha_points * p.beta_points)
    alpha = np.round(np.linspace(p.alpha_min, p.alpha_max, p.alpha_points), 12)  # 0.3, not 0.30000000000000004
    beta = np.round(np.linspace(p.beta_min, p.beta_max, p.beta_points), 12)
    # the interpreter, not C: one small grid per model does not repay a compilation
    tasks = tuple(planar_task(p.model, float(a), float(b), p.scale_inertia, compile=False) for a in alpha for b in beta)
    fn = partial(variation_chunk, tasks, planar_grid(n))
    res = run_sweep(fn, len(tasks), 1, options.scheduler, options.progress, "param variation")
    shape = (len(alpha), len(beta))
    metrics = {
        "alpha": alpha.tolist(),
        "beta": beta.tolist(),
        "mean_cerr_map": res["mean"].reshape(shape).tolist(),
        "min_cerr_map": res["min"].reshape(shape).tolist(),
        "mean_cerr": float(res["mean"].mean()),
        "min_cerr": float(res["min"].min()),
        "points": int(len(tasks) * n * n),
        "grid": n,
        "scale_inertia": p.scale_inertia,
        "model": asdict(p.model),
    }
    planar = robot_from_text(tasks[-1].urdf_text, "planar-2dof")
    return analysis_record(
        problem, "cerr-param-variation", "generated: planar-2dof scaled by alpha, beta", planar, metrics
    )


def spatial_task(robot, p: SpatialParams) -> CerrTask:
    """C_err task over the positioning subchain of ``robot`` with the wrist at ``p.wrist``."""
    if len(p.wrist) != len(robot.wrist_index):
        raise FieldError("wrist", f"{len(p.wrist)} values for {len(robot.wrist_index)} wrist joints")
    if len(p.lower) != len(robot.positioning_index):
        raise FieldError("lower", f"{len(p.lower)} values for {len(robot.positioning_index)} positioning joints")
    q_fixed = np.zeros(robot.n)
    q_fixed[robot.wrist_index] = p.wrist
    return CerrTask(
        urdf_text=robot.urdf.read_text(),
        arm_joints=robot.arm_joints,
        wheel_joints=robot.wheel_joints,
        joints=tuple(int(j) for j in robot.positioning_index),
        q_fixed=tuple(float(v) for v in q_fixed),
    )


def run_spatial(problem, robot, options) -> dict:
    """``cerr-map`` on the positioning subchain: grid of eqs. (20)-(21), maps of Figs. 16-17."""
    p = problem.params
    n = sweep_grid(problem, options, len(p.lower))
    check_points(len(p.slices) * p.slice_grid**2, f"{problem.path}.params.slice_grid", "the Fig. 16 slices")
    axes = tuple(axis_values(lo, hi, n, per) for lo, hi, per in zip(p.lower, p.upper, p.periodic))
    try:
        task, grid = spatial_task(robot, p), Grid(axes)
    except FieldError as exc:
        raise PlannerError(f"{problem.path}.params.{exc.key}: {exc.message}") from None
    res = sweep_cerr(task, grid, p.chunk, options.scheduler, options.progress, "spatial C_err")
    shape = grid.shape
    cerr = res["cerr"].reshape(shape)
    det = res["det"].reshape(shape)
    sv = res["sv_min"].reshape(shape)
    metrics = {
        **cerr_metrics(res, grid, p.low_cerr),
        "grid": list(shape),
        "wrist": list(p.wrist),
        "axes": [list(a) for a in axes],
        "fraction_below": {str(t): float(np.mean(res["cerr"] < t)) for t in (0.999, 0.99, 0.9, 0.5)},
        # Fig. 17: C_err and the coupling determinant projected (minimum) on planes
        "projections": {
            f"{i + 1}{j + 1}": {
                "cerr_min": min_projection(cerr, (i, j)).tolist(),
                "cerr_mean": mean_projection(cerr, (i, j)).tolist(),
                "det_min": min_projection(det, (i, j)).tolist(),
                "sv_min": min_projection(sv, (i, j)).tolist(),
            }
            for i, j in ((0, 1), (2, 3), (1, 3))
        },
    }
    del cerr, det, sv, res
    # Fig. 16: maps over (theta3, theta4) at given (theta1, theta2)
    sl_axes = tuple(axis_values(p.lower[k], p.upper[k], p.slice_grid, p.periodic[k]) for k in (2, 3))
    slices = []
    for th1, th2 in p.slices:
        r = sweep_cerr(task, Grid(((float(th1),), (float(th2),), *sl_axes)), p.chunk)
        slices.append(
            {
                "theta1": float(th1),
                "theta2": float(th2),
                "cerr_map": r["cerr"].reshape(len(sl_axes[0]), len(sl_axes[1])).tolist(),
                "mean_cerr": float(r["cerr"].mean()),
                "min_cerr": float(r["cerr"].min()),
            }
        )
    metrics["slices"] = slices
    metrics["slice_axes"] = [list(a) for a in sl_axes]
    return analysis_record(problem, "cerr-map", relative_path(robot.urdf), robot, metrics)


def run_cerr_map(problem, robot, options) -> dict:
    """``cerr-map``: the C_err sweep of the problem's kind (planar model or positioning subchain)."""
    runners = {"energy-planar": run_planar, "energy-spatial": run_spatial}
    if problem.kind not in runners:
        raise PlannerError(f"planner cerr-map does not apply to kind '{problem.kind}'; kinds: {', '.join(runners)}")
    return runners[problem.kind](problem, robot, options)


PLANNERS = {
    "cerr-map": run_cerr_map,
    "cerr-param-variation": run_param_variation,
}
PLANNER_KINDS = {
    "cerr-map": frozenset({"energy-planar", "energy-spatial"}),
    "cerr-param-variation": frozenset({"energy-param-variation"}),
}
KINDS = {
    "energy-planar": PlanarParams,
    "energy-param-variation": ParamVariationParams,
    "energy-spatial": SpatialParams,
}
