"""Settings of the NLP planners: IPOPT options (``[nlp.ipopt]``) and the full-arm NLP's settings."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

from planner.errors import FieldError, PlannerError


@dataclass(frozen=True)
class IpoptSettings:
    """IPOPT options of the ``[nlp.ipopt]`` sub-table (names as in IPOPT's manual)."""

    # the only default cap: an iteration count gives the same answer on any machine and under
    # any load, where a time limit would not
    max_iter: int = field(default=500, metadata={"min": 1})
    # [s] None (the default): no time limit. A limit set here or by ``--ipopt max_wall_time``
    # stops the solve with Maximum_WallTime_Exceeded, at an iterate that depends on the load
    max_wall_time: float | None = field(default=None, metadata={"min": 0.0})
    tol: float = field(default=1e-5, metadata={"min": 0.0})
    constr_viol_tol: float = field(default=1e-8, metadata={"min": 0.0})
    acceptable_tol: float = field(default=1e-4, metadata={"min": 0.0})
    # IPOPT's default: stop at acceptable_tol after this many acceptable iterations in a
    # row (0: never stop there, only at tol; ptp-random's cases 11 and 24 then converge)
    acceptable_iter: int = field(default=15, metadata={"min": 0})
    mu_strategy: Literal["monotone", "adaptive"] = "adaptive"
    mu_init: float = field(default=1e-3, metadata={"min": 0.0})
    linear_solver: str = "mumps"
    # MUMPS's extra workspace [% of its estimate] (IPOPT's default 1000): its allocation
    # each factorization cost 3 s of system time in a 57 s solve (ptp-random-05, 115
    # iterations; the same iterates at 100); IPOPT raises it when MUMPS runs short
    mumps_mem_percent: int = field(default=100, metadata={"min": 0})
    print_level: int = field(default=0, metadata={"min": 0, "max": 12})

    def options(self) -> dict:
        """The IPOPT options: every field, less those left unset (None: IPOPT's own default)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


MIN_INTERVALS = 2
MAX_INTERVALS = 200  # per phase: 10 x the named problems' meshes (100000 asked for 298 GiB)


def check_mesh_settings(settings) -> None:
    """The checks every NLP settings table shares: intervals, peak norm, duration range
    (a :class:`~planner.errors.FieldError` naming the key)."""
    if any(not MIN_INTERVALS <= i <= MAX_INTERVALS for i in settings.intervals or ()):
        raise FieldError(
            "intervals",
            f"expected {MIN_INTERVALS} to {MAX_INTERVALS} intervals per phase, got {list(settings.intervals)}",
        )
    if settings.peak_norm % 2:  # an odd power of a signed deviation is no norm
        raise FieldError("peak_norm", f"expected 0 or an even power, got {settings.peak_norm}")
    lo, hi = settings.duration_range
    if not 0.0 < lo <= 1.0 <= hi:
        raise FieldError("duration_range", f"expected 0 < min <= 1 <= max, got {list(settings.duration_range)}")


def ipopt_options(settings, options) -> dict:
    """IPOPT options: the settings' ``ipopt`` table, then the run's ``--ipopt`` pairs."""
    opts = settings.ipopt.options()
    for key, val in options.ipopt:
        opts[str(key)] = val
    opts.setdefault("sb", "yes")
    return opts


# the objectives of the 3-phase and deployment NLPs (``--objective``), and all of [nlp] objective
ARM_OBJECTIVES = ("attitude", "energy")
ELASTIC_MODES = ("fallback", "first", "off")
OBJECTIVES = (*ARM_OBJECTIVES, "motion")  # motion: nlp-reactionless (least joint motion)


@dataclass(frozen=True)
class ArmSettings:
    """Settings of the full-arm NLP (:mod:`planner.planners.nlp.fullarm`).

    joints : arm joints the NLP drives (names); () for every arm joint. The others are
        held at the start configuration's angles.
    intervals : mesh intervals per phase (one per phase of the warm start); None: 8 on
        reactionless phases, 1 per s (at least 8) on conventional ones
    substeps : RK4 steps per interval of a reactionless phase (the null-space dynamics
        are integrated inside the NLP with them)
    objective : 'attitude' or 'energy' (``--objective`` overrides); 'motion' for
        ``nlp-reactionless``, whose plan leaves the base at rest by construction
    w_peak : weight of eps^2, eps the peak roll/pitch/yaw deviation [deg]
    peak_norm : 0: eps is the exact peak (minimax epigraph variable); p > 0 (even): eps
        is the time L_p mean of the deviation, a smooth surrogate of the peak
    quarter_points : the deviation is sampled at the quarter points of each conventional
        interval (the base quaternion's Hermite interpolant between its states), not only
        at the nodes and midpoints, where it peaks up to 30 % below the executed plan's.
        Off by default: it moves the local optimum, on deploy-partial with the wheels from
        0.82 to 1.50 deg and on deploy-orbiter from 0.46 to 0.56 deg; on ptp-3phase's
        minimax table IPOPT converges with it (0.071 deg) and not without (500 iterations)
    w_rate : weight of int |omega_b|^2 dt / T_total [(deg/s)^2]
    w_final : weight of |final deviation|^2 [deg^2]
    w_energy : weight of int T dt [kJ s]
    w_motion : weight of int |qdot|^2 dt / T_total [(rad/s)^2] (the 'motion' objective)
    w_coupling : weight of int |c|^2 dt / T_total, c the momentum the coupling
        continuation lets the reactionless phases keep (see ``coupling_homotopy``)
    coupling_homotopy : values a of the coupling continuation, solved in turn before the
        exact plan (a = 0): each reactionless stage may keep the base momentum
        a * c (c a variable, in M~_wm / 100 units times rad/s), penalised by ``w_coupling``,
        so that the first stage starts from a feasible joint interpolation and each
        later one moves the plan toward exactly reactionless; () (the default): none
    w_jerk : smoothness weight: int |jerk|^2 dt / T_total [(rad/s^3)^2] on conventional
        phases, int |du/dt|^2 dt / T_total on the reactionless controls
    w_null : weight of |u - P(q) u|^2 at the reactionless control nodes: the part of the
        control the projector removes is otherwise undetermined
    clearance_homotopy : relaxations of the clearance rows solved first, in turn, each
        from the previous optimum, as fractions of each row's violation at the initial
        guess (1: the guess is feasible); then the rows as they are; () (the default)
        for one solve: the step from a relaxed optimum to the exact rows tends to stall
    elastic : when an elastic phase runs (:mod:`planner.planners.nlp.elastic`: the rows the
        start violates relaxed by slacks under an l1 penalty driven to zero, then the NLP
        from that point, the continuation going on from the stage that failed): "fallback"
        (the default) after a solve IPOPT ends infeasible (Infeasible_Problem_Detected,
        Restoration_Failed); "first" in place of a plan's first solve whenever its start
        violates a row (the plain solve still runs if the phase leaves slacks; finer meshes
        and limit repairs fall back as "fallback"); "off" never
    refine : mesh doublings after the first solve, each in the first mesh's control space
        (reactionless controls linear and the quintic one polynomial over each of its
        intervals; twice the RK4 steps, evaluation points and attitude steps): the cost's
        change (``mesh_change``; ``mesh_history``) is the transcription's error. A finer
        control space is a larger ``intervals``
    free_durations : phase durations become decision variables, total duration fixed
    duration_range : bounds of a free duration as fractions of the nominal one
    min_singular_value : singularity guard of the reactionless phases [kg m^2]: the
        smallest singular value of M~_wm over the driven joints stays above it
    rate_margin, accel_margin : fractions by which the rate and acceleration limits are
        tightened at the NLP's evaluation points (the executed samples lie between them)
    rate_smoothing : eps [rad/s] of the smooth |qdot| = sqrt(qdot^2 + eps^2) in the
        clearance rows' travel margins: it adds Lipschitz x eps x step / 2 per joint even at
        rest, which on long RK4 steps (nlp-reactionless: 0.375 s) can exceed a start's own
        clearance margin
    flat_ends : the clearance rows bound each arm cylinder's distances by its end planes
        too (:func:`planner.planners.nlp.capsules.slab_distance_bound`): where cylinders
        meet end to end their capsules' caps overlap although the cylinders do not
        (benchmarks/capsule_gap.py). Off by default: the named problems' optima were found
        without it
    tight_base : the rows against a base box bound each capsule by the box's 26 face, edge
        and corner normals over 4 pieces of its segment
        (:func:`planner.planners.nlp.capsules.box_distance_bound_tight`) instead of the
        faces' per-axis bound, which lies up to 0.44 m inside coal's distance near the box's
        edges (spart-7dof); off by default, for the same reason
    torque_margin : fraction by which the torque limits are tightened at the torque rows'
        points (:mod:`planner.planners.nlp.torque`)
    torque_eighths : torque rows also half-way between a conventional interval's points
        (s = 1/8, 3/8, 5/8, 7/8), where a quintic's torque peaks above its rows' values
    torque_reactionless : torque rows at every RK4 step start of the reactionless phases
        (with the step's mean acceleration); both off by default, see the torque module
    ipopt : IPOPT options (``options.ipopt`` pairs override them)
    """

    joints: tuple[str, ...] = ()
    intervals: tuple[int, ...] | None = None
    substeps: int = field(default=4, metadata={"min": 1, "max": 16})
    objective: Literal[OBJECTIVES] = "attitude"
    w_peak: float = field(default=1.0, metadata={"min": 0.0})
    w_rate: float = field(default=0.01, metadata={"min": 0.0})
    w_final: float = field(default=0.0, metadata={"min": 0.0})
    w_energy: float = field(default=1.0, metadata={"min": 0.0})
    w_motion: float = field(default=1.0, metadata={"min": 0.0})
    w_coupling: float = field(default=10.0, metadata={"min": 0.0})
    coupling_homotopy: tuple[float, ...] = ()
    w_jerk: float = field(default=0.1, metadata={"min": 0.0})
    w_null: float = field(default=0.01, metadata={"min": 0.0})
    peak_norm: int = field(default=4, metadata={"min": 0, "max": 16})
    quarter_points: bool = False
    clearance_homotopy: tuple[float, ...] = ()
    elastic: Literal[ELASTIC_MODES] = "fallback"
    refine: int = field(default=0, metadata={"min": 0, "max": 3})
    free_durations: bool = True
    duration_range: tuple[float, float] = (0.5, 2.0)
    min_singular_value: float = field(default=1.0, metadata={"min": 0.0})
    rate_margin: float = field(default=0.03, metadata={"min": 0.0, "max": 0.5})
    accel_margin: float = field(default=0.1, metadata={"min": 0.0, "max": 0.5})
    rate_smoothing: float = field(default=0.01, metadata={"min": 1e-6})
    flat_ends: bool = False
    tight_base: bool = False
    torque_margin: float = field(default=0.05, metadata={"min": 0.0, "max": 0.5})
    torque_eighths: bool = False
    torque_reactionless: bool = False
    ipopt: IpoptSettings = field(default_factory=IpoptSettings)

    def __post_init__(self):
        check_mesh_settings(self)
        if any(not 0.0 < a <= 1.0 for a in self.coupling_homotopy):
            raise FieldError("coupling_homotopy", f"expected values in (0, 1], got {list(self.coupling_homotopy)}")
        if any(not 0.0 < r <= 1.0 for r in self.clearance_homotopy):  # 1: as loose as the guess needs
            raise FieldError("clearance_homotopy", f"expected values in (0, 1], got {list(self.clearance_homotopy)}")
        if len(set(self.joints)) != len(self.joints):
            raise FieldError("joints", f"a joint is listed twice in {list(self.joints)}")


DEFAULT_RL_INTERVALS = 8


def mesh_intervals(settings, phases, where: str = "") -> tuple[int, ...]:
    """Intervals per phase: ``intervals`` or the default (see ArmSettings); ``where`` (the
    problem file) starts the message of a count that does not match the phases."""
    default = tuple(DEFAULT_RL_INTERVALS if p.reactionless else max(8, round(p.t1 - p.t0)) for p in phases)
    intervals = settings.intervals or default
    if len(intervals) != len(phases):
        names = ", ".join(p.name for p in phases)
        raise PlannerError(
            f"{where}{'.' if where else ''}nlp.intervals: {len(intervals)} value(s) for {len(phases)} phases ({names}); give one per phase"
        )
    return tuple(int(n) for n in intervals)
