"""Optimal multi-phase plans as NLPs (CasADi + IPOPT): ``nlp-3phase`` and ``nlp-deploy``.

The paper (4.2.1) calls the optimal 3-phase path desirable but difficult and settles
for the folded-arm heuristic. Here the whole plan is optimised: the phase structure
(names, durations, which phases are reactionless), the reactionless paths and the
initial guess come from the RNS planner of the same problem (``rns-3phase``,
``rns-deploy-partial``); the NLP frees the switch configurations (FA-1, FA-2, the
deployment switch), the timing along the reactionless paths and the conventional
phase's path, drives the joints the warm start moves (the positioning subchain on
ptp-3phase; joints 1-6 on deploy-partial) and minimises one of

``attitude``
    ``w_peak * eps^2 + w_rate * int |omega_b|^2 dt / T + w_final * |dev(T)|^2 (+ jerk)``
    with ``eps`` [deg] the time L_p mean (p = ``peak_norm``, 4 by default) of the
    roll/pitch/yaw deviations, a smooth surrogate of the peak, and
    ``omega_b = -M~_w^-1 M~_wm qdot`` [deg/s]. Why the peak and not only the integral
    or the final error: plans are judged by the max base deviation; the rate integral
    alone lets the attitude drift monotonically (it penalises rate, not accumulated
    angle) and the final error alone allows a large excursion mid-maneuver. The small
    rate term makes the minimiser unique (many paths share one peak); ``w_final`` is
    available, 0 by default. The base attitude is a unit-quaternion state of the NLP
    (Hermite-Simpson defects); deviations are ``2 xi_vec`` (the small-angle ZYX
    angles; the record's metrics come from the exact re-simulation).
``energy``
    ``w_energy * int qdot^T (Lambda_m + Lambda_r) qdot / 2 dt`` [kJ s] (+ jerk):
    kinetic energy with the wheels holding the base (eq. 15), the T_sum of eq. (24). No
    attitude state is needed.

Both add ``w_jerk * int |jerk|^2 dt / T`` (on a reactionless phase: the fold joint's
jerk): it keeps mesh-scale wiggles, which the samples cannot resolve, out of the plan.

Reactionless phases. Each plays a 1-D reactionless path of the positioning subchain
(eqs. 10-11, traced by the warm start) with the fold angle theta as its parameter:
:mod:`planner.rns_curve` fits q(theta) and checks that the fitted tangent lies in the
null space of M~_wm. The phase's decision variables are theta(t) (a 1-D quintic
Hermite transcription) and so the switch angle; qdot = q'(theta) theta_dot is
reactionless at every instant, between the nodes as at them, whatever the optimiser
does with the timing. (An earlier version imposed M~_wm qdot = 0 on the joints at
nodes and midpoints: the re-sampled residual stayed at 2e-4 and the NLP took a
minute.) The path itself is the RNS planner's: the NLP can move the switch along it
and re-time it, not leave it.

Conventional phases: the quintic Hermite transcription of :mod:`planner.transcription`
over the driven joints. Every evaluation point (node, midpoint, quarter point) has its
own variables tied to the interpolant by linear constraints, and so has the base rate
(attitude objective), defined by the momentum balance M~_w omega_b + M~_wm qdot = 0.
That balance (or, for the energy objective, the kinetic energy with the wheels holding
the base) is the one robot function of the NLP: compiled to C with its first and second
derivatives (:func:`planner.codegen.compiled_functions`, cached) and mapped over the
points; the rest of the NLP is SX, and its exact derivatives are assembled from both
(:meth:`planner.nlp_problem.NLPProblem.assemble`).

Solving: IPOPT with the exact Hessian, after a continuation in the jerk weight
(``jerk_homotopy``): at the problem's small jerk weight the attitude NLP has many local
minima and round-off picks one; the heavily smoothed problem has one, and following it
down gives the same optimum whatever the round-off (tests/test_nlp.py perturbs the
initial guess to check it). The weight is an NLP parameter, so the derivatives are
built once.

Limits: joint angles are the URDF's unless the ``[nlp]`` table overrides them; rate
and acceleration limits are the table's (the URDF's 0.1 rad/s is far below what the
paper's 5 s reactionless phases need, see the problem files); on reactionless phases
they apply to q(theta(t)) and its derivatives. The start, end and (by default) switch
configurations are at rest.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import partial
from typing import Literal

import casadi as ca
import numpy as np

from ..codegen import compiled_functions
from ..controllers import shifted
from ..errors import PlannerError, SolverError
from ..limits import Limits
from ..maneuvers import make_plan
from ..momentum import held_base_inertia
from ..record import Phase, make_record, solver_info
from ..simulate import Trajectory, base_rates, simulate
from .assembly import attitude_guess as _attitude_guess
from .problem import NLPProblem, PointFunctions, solve_nlp
from .rns_curve import Chebyshev, RNSCurve, fit_curve
from .settings import IpoptSettings, check_mesh_settings, ipopt_options
from .transcription import PhaseSpec, Transcription, attitude_defects

DEG = math.pi / 180.0


@dataclass(frozen=True)
class NLPSettings:
    """Transcription settings: the schema of a problem's optional ``[nlp]`` table.

    intervals : mesh intervals per phase (one per phase of the warm start); None: 1 per
        s on conventional phases, at least 8; 6 on reactionless ones (theta(t) only)
    objective : 'attitude' or 'energy' (``--objective`` overrides)
    w_peak : weight of eps^2, eps the peak roll/pitch/yaw deviation [deg]
    peak_norm : 0: eps is the exact peak (minimax epigraph variable); p > 0 (even): eps
        is the time L_p mean of the deviation, a smooth surrogate of the peak that
        IPOPT converges on much more reliably (the minimax optimum equioscillates, a
        degenerate active set)
    w_rate : weight of int |omega_b|^2 dt / T_total [(deg/s)^2]
    w_final : weight of |final deviation|^2 [deg^2]
    w_energy : weight of int T dt [kJ s]
    w_jerk : weight of int |qddot'|^2 dt / T_total [(rad/s^3)^2], a smoothness term for
        both objectives (the interpolant has no wiggles the collocation points miss)
    rest_at_switches : the arm stops at every phase switch (as in the paper's 3-phase
        method); without it, position, rate and acceleration are continuous there
    curve_tol : relative reactionless residual the fitted reactionless paths must meet
    free_durations : phase durations become decision variables, total duration fixed
    jerk_homotopy : jerk weights solved first, in turn, each from the previous optimum
        (primal and dual); then ``w_jerk``. The NLPs have many local minima at a small
        jerk weight and round-off decides which one IPOPT finds (a 1e-12 change of the
        initial guess moved nlp-deploy's optimum by 5 %; a doubled mesh, the energy
        optimum by 16 % with one stage at 10); heavily smoothed it has one, and following it
        down lands in the same minimum. () for a single solve
    refine : mesh doublings after the first solve, each solved like the first; the plan
        is the finest one's, and the record keeps every level's cost (``mesh_history``)
        and the relative change of the last doubling (``mesh_change``)
    duration_range : bounds of a free duration as fractions of the nominal one
    ipopt : IPOPT options (``options.ipopt`` pairs override them)
    """

    intervals: tuple[int, ...] | None = None
    objective: Literal["attitude", "energy"] = "attitude"
    w_peak: float = field(default=1.0, metadata={"min": 0.0})
    w_rate: float = field(default=0.01, metadata={"min": 0.0})
    w_final: float = field(default=0.0, metadata={"min": 0.0})
    w_energy: float = field(default=1.0, metadata={"min": 0.0})
    w_jerk: float = field(default=0.1, metadata={"min": 0.0})
    peak_norm: int = field(default=4, metadata={"min": 0, "max": 16})
    rest_at_switches: bool = True
    curve_tol: float = field(default=1e-9, metadata={"min": 0.0})
    free_durations: bool = False
    jerk_homotopy: tuple[float, ...] = (100.0, 3.0)
    refine: int = field(default=0, metadata={"min": 0, "max": 4})
    duration_range: tuple[float, float] = (0.5, 2.0)
    ipopt: IpoptSettings = field(default_factory=IpoptSettings)

    def __post_init__(self):
        check_mesh_settings(self)


# ---------------------------------------------------------------- warm start
@dataclass(frozen=True)
class WarmStart:
    """What the NLP takes from the RNS planner: phases, trajectory and reactionless paths.

    paths : per phase, the FoldPath it plays (reactionless phases) or None
    """

    name: str
    phases: tuple[Phase, ...]
    traj: Trajectory
    paths: tuple


def warm_start(problem, robot, options, planner_name: str) -> WarmStart:
    """The plan of the RNS planner ``planner_name`` (not simulated: only its geometry is used).

    Its reactionless paths come from the geometric pre-trace, whose step is in the fold
    angle; the time law along them only seeds the NLP, so it is integrated at >= 10 ms.
    """
    coarse = dataclasses.replace(options, wheels=False, dt=max(options.dt, 0.01))
    plan = make_plan(problem, robot, coarse, planner_name)
    phases = tuple(plan.phases)
    paths = tuple(plan.paths) if plan.paths else (None,) * len(phases)
    for ph, path in zip(phases, paths):
        if ph.reactionless and path is None:
            raise PlannerError(f"warm start {planner_name}: phase '{ph.name}' is reactionless but has no RNS path")
    return WarmStart(planner_name, phases, plan.traj, paths)


def _driven_joints(ws: WarmStart, n: int, tol: float = 1e-9) -> np.ndarray:
    """Joints the warm start moves: the NLP drives these and holds the others."""
    ts = np.linspace(ws.traj.t0, ws.traj.t1, 2001)
    q, _ = ws.traj.sample(ts)
    moving = np.flatnonzero(np.ptp(q, axis=0) > tol)
    if moving.size < 4:
        raise PlannerError(f"the warm start moves {moving.size} joint(s); a reactionless phase needs at least 4")
    return moving


def _settings(problem, options) -> NLPSettings:
    s = problem.nlp if problem.nlp is not None else NLPSettings()
    if options.objective is not None:
        if options.objective not in ("attitude", "energy"):
            raise PlannerError(f"--objective: expected 'attitude' or 'energy', got '{options.objective}'")
        s = dataclasses.replace(s, objective=options.objective)
    return s


# ------------------------------------------------------------ robot functions
def point_functions(robot, driven: np.ndarray, q_hold: np.ndarray, objective: str) -> PointFunctions:
    """The compiled point function of the objective (see PointFunctions).

    Parameters
    ----------
    robot : Robot
    driven : arm indices of the joints the NLP moves (m,)
    q_hold : (n,) angles of the other joints [rad] (constants of the compiled code)
    objective : 'attitude' or 'energy'
    """
    m = len(driven)
    sel = [int(i) for i in driven]
    qa, va, wa = ca.SX.sym("q", m), ca.SX.sym("v", m), ca.SX.sym("w", 3)
    parts = [ca.SX(float(x)) for x in q_hold]
    for j, i in enumerate(sel):
        parts[i] = qa[j]
    q = ca.vertcat(*parts)
    if objective == "attitude":
        mw, mwm = robot.f_momentum(q)
        u, y = ca.vertcat(qa, va, wa), (mw @ wa + mwm[:, sel] @ va) / _RSCALE
    else:  # [kJ]: keeps the NLP rows O(1..10)
        lam = held_base_inertia(robot.f_reduced(q), robot.n, robot.nr)
        u, y = ca.vertcat(qa, va), 0.5e-3 * ca.dot(va, lam[sel, sel] @ va)
    value = ca.Function("nlp_point", [u], [y])

    def derivatives(f: ca.Function) -> list[ca.Function]:
        uu = ca.SX.sym("u", f.size1_in(0))
        mu = ca.SX.sym("mu", f.size1_out(0))
        yy = f(uu)
        # CasADi's own Jacobian (jac_nlp_point) is in the library too, so that the NLP's
        # MX graph stays differentiable (nlpsol builds a gradient function it does not use)
        return [
            ca.Function("nlp_point_jac", [uu], [ca.jacobian(yy, uu)]),
            ca.Function("nlp_point_hess", [uu, mu], [ca.hessian(ca.dot(mu, yy), uu)[0]]),
            f.jacobian(),
        ]

    compiled = compiled_functions(value, derivatives)
    return PointFunctions(*compiled[:3])


# scale of the momentum-balance rows [kg m^2 rad/s]: M~_w, M~_wm entries are O(100)
_RSCALE = 100.0


# ------------------------------------------------------------------ segments
@dataclass(frozen=True)
class Segment:
    """One phase of the NLP: a conventional phase over the driven joints, or a reactionless
    phase parametrised by the fold angle along ``curve`` (whose origin, the configuration
    the RNS path was traced from, is the phase's start or end)."""

    phase: Phase
    tr: Transcription
    curve: RNSCurve | None = None
    origin_at_start: bool = True
    exact: ca.Function | None = None  # theta -> (q, q', q'') (n,) of the fitted curve
    approx: ca.Function | None = None  # the same, truncated: for the path limits
    gamma: Chebyshev | None = None  # energy rate along the curve (energy objective)

    @property
    def duration(self):
        return self.tr.T[0]


def mesh_intervals(settings: NLPSettings, phases) -> tuple[int, ...]:
    """Intervals per phase: ``[nlp].intervals`` or the default (see NLPSettings)."""
    intervals = settings.intervals or tuple(6 if p.reactionless else max(8, round(p.t1 - p.t0)) for p in phases)
    if len(intervals) != len(phases):
        names = ", ".join(p.name for p in phases)
        raise PlannerError(
            f"[nlp].intervals: {len(intervals)} value(s) for {len(phases)} phases ({names}); give one per phase"
        )
    return tuple(int(n) for n in intervals)


def _segments(robot, ws: WarmStart, settings: NLPSettings, driven: np.ndarray) -> list[Segment]:
    """One transcription per warm-start phase; reactionless phases get their fitted curve."""
    intervals = mesh_intervals(settings, ws.phases)
    lo, hi = settings.duration_range
    m, out = len(driven), []
    for p, n, path in zip(ws.phases, intervals, ws.paths):
        nominal = p.t1 - p.t0
        bounds = (nominal * lo, nominal * hi) if settings.free_durations else None
        spec = PhaseSpec(p.name, nominal, int(n), p.reactionless, bounds)
        if not p.reactionless:
            out.append(Segment(p, Transcription([spec], m, ca.SX)))
            continue
        curve = fit_curve(robot, path.fold, path.trace_q, tol=settings.curve_tol)
        ends = ws.traj.sample(np.array([p.t0, p.t1]))[0]
        dist = np.abs(ends - path.trace_q[0]).max(axis=1)
        if dist.min() > 1e-6:
            raise PlannerError(f"phase '{p.name}': neither end of the phase is the origin of its RNS path")
        gamma = curve.energy_rate(robot, driven, tol=1e-8) if settings.objective == "energy" else None
        exact, approx = (_curve_function(curve, series) for series in (None, curve.series.truncated(_LIMIT_TOL)))
        out.append(Segment(p, Transcription([spec], 1, ca.SX), curve, bool(dist[0] <= dist[1]), exact, approx, gamma))
    return out


# truncation of the fitted curve [rad] where it only enters the path limits: the limits are
# then evaluated on a series of degree ~15 instead of ~60, a fraction of the NLP's size
_LIMIT_TOL = 1e-5


def _curve_function(curve: RNSCurve, series: Chebyshev | None = None) -> ca.Function:
    """theta -> (q, dq/dtheta, d2q/dtheta2) (n,) along the curve."""
    th = ca.SX.sym("theta")
    c0 = curve.symbolic(th, 0, series)
    c1 = ca.jacobian(c0, th)
    return ca.Function("curve", [th], [c0, c1, ca.jacobian(c1, th)])


def _limits(limits: Limits, driven):
    """Angle, rate and acceleration limits of the driven joints, as (m, 1) columns."""
    return tuple(
        np.asarray(x, dtype=float)[driven, None]
        for x in (limits.lower, limits.upper, limits.velocity, limits.acceleration)
    )


def _sample_guess(ws: WarmStart, t: np.ndarray, cols):
    """Warm-start q, qdot, qddot (len(cols), len(t)) at times t (central differences for qddot)."""
    q, v = ws.traj.sample(t)
    eps = 1e-4
    ta, tb = np.minimum(t + eps, ws.traj.t1), np.maximum(t - eps, ws.traj.t0)
    a = (ws.traj.sample(ta)[1] - ws.traj.sample(tb)[1]) / (ta - tb)[:, None]
    return q[:, cols].T, v[:, cols].T, a[:, cols].T


def _jerk_integral(tr: Transcription):
    """int |d^3 x / dt^3|^2 dt over the transcription (Simpson on s = 0, 1/2, 1: exact for the quartic)."""
    jerk2 = sum(ca.sum1(tr.at(s, 3) ** 2) * wgt for s, wgt in ((0.0, 1.0), (0.5, 4.0), (1.0, 1.0)))
    return ca.sum2(tr.h / 6 * jerk2)


_INTERIOR = (0.25, 0.5, 0.75)


def _gamma(series: Chebyshev, theta):
    """The energy-rate series at every column of theta (1, N)."""
    t = ca.SX.sym("theta")
    return ca.Function("gamma", [t], series.symbolic(t)).map(theta.shape[1])(theta)


@dataclass(frozen=True)
class Built:
    """An assembled NLP and what is needed to read its solution.

    param_names : the NLP parameters, in the order of ``bounds["p"]``
    slices : per segment, the slice of x holding its transcription variables
    quat_slices : per segment, the slice of its node quaternions (4, K) or None
    """

    nlp: dict
    bounds: dict
    functions: dict
    param_names: tuple[str, ...]
    segments: tuple[Segment, ...]
    slices: tuple[slice, ...]
    quat_slices: tuple
    driven: np.ndarray
    q_hold: np.ndarray


class _Builder:
    """Assembles the NLP of one warm-started plan (see the module docstring); used once."""

    def __init__(self, robot, ws: WarmStart, settings: NLPSettings, limits: Limits):
        self.robot, self.ws, self.s = robot, ws, settings
        self.driven = _driven_joints(ws, robot.n)
        self.q_start = ws.traj.sample(np.array([ws.traj.t0]))[0][0]
        self.q_end = ws.traj.sample(np.array([ws.traj.t1]))[0][0]
        self.q_hold = self.q_start.copy()
        self.m = len(self.driven)
        self.segs = _segments(robot, ws, settings, self.driven)
        for seg in self.segs:
            if seg.curve is not None:
                self._check_curve(seg)
        self.pf = point_functions(robot, self.driven, self.q_hold, settings.objective)
        self.lo, self.hi, self.vlim, self.alim = _limits(limits, self.driven)
        self.nlp = NLPProblem(self.pf)
        self.total_T = sum(seg.duration for seg in self.segs)

    def _check_curve(self, seg: Segment):
        held = np.setdiff1d(np.arange(self.robot.n), self.driven)
        moved = set(seg.curve.joints) | {seg.curve.fold}
        if (
            not moved <= set(self.driven.tolist())
            or np.abs(seg.curve.frozen[held] - self.q_hold[held]).max(initial=0.0) > 1e-9
        ):
            raise PlannerError(f"phase '{seg.phase.name}': its RNS path moves or holds joints the plan does not")

    # ----------------------------------------------------------- variables
    def _rest(self, k: int) -> tuple[bool, bool]:
        last = len(self.segs) - 1
        return k == 0 or self.s.rest_at_switches, k == last or self.s.rest_at_switches

    def _add_variables(self, k: int, seg: Segment) -> slice:
        tr, K = seg.tr, seg.tr.K
        t = seg.phase.t0 + tr.node_times([seg.phase.t1 - seg.phase.t0])
        rest_l, rest_r = self._rest(k)
        if seg.curve is None:
            qg, vg, ag = _sample_guess(self.ws, t, self.driven)
            lo, hi = self.lo, self.hi
            vlo, vhi = np.repeat(-self.vlim, K, axis=1), np.repeat(self.vlim, K, axis=1)
            alo, ahi = -self.alim, self.alim
        else:
            c = seg.curve
            qg, vg, ag = _sample_guess(self.ws, t, [c.fold])
            qg = np.clip(qg, c.lower, c.upper)
            lo, hi = np.full((1, K), c.lower), np.full((1, K), c.upper)
            origin = 0 if seg.origin_at_start else K - 1
            lo[0, origin] = hi[0, origin] = c.domain[0]
            vlo, vhi = np.full((1, K), -np.inf), np.full((1, K), np.inf)
            alo, ahi = -np.inf, np.inf
        if rest_l:
            vlo[:, 0] = vhi[:, 0] = 0.0
        if rest_r:
            vlo[:, -1] = vhi[:, -1] = 0.0
        first = self.nlp.var(tr.Q, qg, lo, hi)
        self.nlp.var(tr.V, np.clip(vg, vlo, vhi), vlo, vhi)
        last = self.nlp.var(tr.Acc, np.clip(ag, alo, ahi), alo, ahi)
        if tr.free_T:
            last = self.nlp.var(ca.vertcat(*tr.free_T), seg.phase.t1 - seg.phase.t0, *tr.duration_bounds())
        return slice(first.start, last.stop)

    def _state(self, seg: Segment, j: int):
        """(q, qdot, qddot) of the driven joints (m, 1) at node ``j`` of a segment."""
        tr = seg.tr
        if seg.curve is None:
            return tr.Q[:, j], tr.V[:, j], tr.Acc[:, j]
        th, thd, thdd = tr.Q[0, j], tr.V[0, j], tr.Acc[0, j]
        c0, c1, c2 = (x[self.driven.tolist()] for x in seg.exact(th))
        return c0, c1 * thd, c2 * thd**2 + c1 * thdd

    def _links(self):
        """Start and end configurations; continuity at every switch."""
        first, last = self.segs[0], self.segs[-1]
        # boundary configurations as constraints, not bounds: a joint limit that excludes
        # them then makes an infeasible NLP, reported by IPOPT. A reactionless phase that
        # starts (ends) at its path's origin meets it through the fixed fold angle.
        if first.curve is None or not first.origin_at_start:
            self.nlp.con(self._state(first, 0)[0] - self.q_start[self.driven], linear=first.curve is None)
        if last.curve is None or last.origin_at_start:
            self.nlp.con(self._state(last, -1)[0] - self.q_end[self.driven], linear=last.curve is None)
        for a, b in zip(self.segs, self.segs[1:]):
            (qa, va, aa), (qb, vb, ab) = self._state(a, -1), self._state(b, 0)
            linear = a.curve is None and b.curve is None
            self.nlp.con(qa - qb, linear=linear)
            if not self.s.rest_at_switches:
                self.nlp.con(va - vb, linear=linear)
            self.nlp.con(aa - ab, linear=linear)

    def _value_at_guess(self, expr) -> np.ndarray:
        """Value of an SX expression of the variables added so far at their initial guess."""
        x_now, x0_now = ca.vertcat(*self.nlp.x), np.concatenate(self.nlp.x0)
        return np.array(ca.Function("at_guess", [x_now], [expr])(x0_now))

    def _energy_at(self, q, v):
        """Kinetic energy with the wheels holding the base (1, N) [kJ] at points q, v (m, N)."""
        return self.nlp.point_at(ca.vertcat(q, v))

    # ------------------------------------------------------------- samples
    def _free_samples(self, seg: Segment, t: np.ndarray):
        """Own variables (q, qdot) at s = 1/4, 1/2, 3/4 of every interval, tied to the interpolant.

        With own variables the limits are bounds there too, and the Hessian has one
        small block per point (as interpolant expressions of the nodes: blocks over
        both nodes of an interval, a larger SX Hessian and more IPOPT iterations).
        """
        tr, m, K = seg.tr, self.m, seg.tr.K
        out = {}
        for s_q in _INTERIOR:
            Qs, Vs = ca.SX.sym(f"q{s_q}", m, K - 1), ca.SX.sym(f"v{s_q}", m, K - 1)
            qg, vg = self.ws.traj.sample(t[:-1] + s_q * np.diff(t))
            self.nlp.var(Qs, qg[:, self.driven].T, self.lo, self.hi)
            self.nlp.var(Vs, np.clip(vg[:, self.driven].T, -self.vlim, self.vlim), -self.vlim, self.vlim)
            self.nlp.con(Qs - tr.at(s_q), linear=not tr.free_T)
            self.nlp.con(Vs - tr.at(s_q, 1), linear=not tr.free_T)
            out[s_q] = (Qs, Vs, qg[:, self.driven].T, vg[:, self.driven].T)
        return out

    def _curve_samples(self, seg: Segment):
        """theta, theta_dot (1, N) at the nodes and s = 1/4, 1/2, 3/4, with the path limits.

        The joint limits hold at the nodes and midpoints (angles and rates at both,
        accelerations at the nodes), evaluated on the truncated series (``_LIMIT_TOL``);
        the trajectory itself uses the full one. The fold angle stays inside the fitted
        domain at every sample (beyond it the series would be extrapolated).
        """
        tr, c = seg.tr, seg.curve
        K = tr.K
        # rows of the joints the path moves (the frozen ones are the switch node's, bounded there)
        rows = [k for k, j in enumerate(self.driven) if j == c.fold or j in c.joints]
        sel = [int(self.driven[k]) for k in rows]
        lo, hi, vlim, alim = self.lo[rows], self.hi[rows], self.vlim[rows], np.minimum(self.alim[rows], 1e20)
        out = {}
        for s_q in (0.0, *_INTERIOR):
            th, thd = (tr.Q, tr.V) if s_q == 0.0 else (tr.at(s_q), tr.at(s_q, 1))
            out[s_q] = (th, thd)
            if s_q:  # the nodes are bounded as variables
                self.nlp.con(th, c.lower, c.upper, linear=not tr.free_T)
            if s_q not in (0.0, 0.5):
                continue
            npts = th.shape[1]
            c0, c1, c2 = (x[sel, :] for x in seg.approx.map(npts)(th))
            v = c1 * ca.repmat(thd, len(sel), 1)
            self.nlp.con(c0, np.repeat(lo, npts, 1), np.repeat(hi, npts, 1))
            self.nlp.con(v, np.repeat(-vlim, npts, 1), np.repeat(vlim, npts, 1))
            if s_q == 0.0:
                acc = c2 * ca.repmat(thd**2, len(sel), 1) + c1 * ca.repmat(tr.Acc, len(sel), 1)
                self.nlp.con(acc, np.repeat(-alim, K, 1), np.repeat(alim, K, 1))
        return out

    # ------------------------------------------------------------ objective
    def build(self) -> Built:
        s = self.s
        slices = [self._add_variables(k, seg) for k, seg in enumerate(self.segs)]
        if any(seg.tr.free_T for seg in self.segs):
            self.nlp.con(self.total_T - sum(p.t1 - p.t0 for p in self.ws.phases), linear=True)
        self._links()
        w_jerk = self.nlp.param("w_jerk", s.w_jerk)
        cost = w_jerk * sum(_jerk_integral(seg.tr) for seg in self.segs) / self.total_T
        if s.objective == "attitude":
            att, quat_slices = self._attitude()
            cost += att
        else:
            cost += s.w_energy * self._energy()
            quat_slices = (None,) * len(self.segs)
        nlp, bounds, functions = self.nlp.assemble(cost)
        names = tuple(sym.name() for sym, _ in self.nlp.params)
        segs = tuple(self.segs)
        return Built(nlp, bounds, functions, names, segs, tuple(slices), tuple(quat_slices), self.driven, self.q_hold)

    def _energy(self):
        """int T dt [kJ s]: composite Simpson on the half intervals of every phase."""
        total = 0
        for seg in self.segs:
            tr = seg.tr
            if seg.curve is None:
                t = seg.phase.t0 + tr.node_times([seg.phase.t1 - seg.phase.t0])
                smp = self._free_samples(seg, t)
                pts = {0.0: (tr.Q, tr.V), **{k: v[:2] for k, v in smp.items()}}
                e = {k: self._energy_at(q, v) for k, (q, v) in pts.items()}
            else:  # gamma(theta) theta_dot^2: no inertia evaluations on the reactionless path
                e = {k: _gamma(seg.gamma, th) * thd**2 for k, (th, thd) in self._curve_samples(seg).items()}
            total += ca.sum2(tr.simpson(e[0.0][:, :-1], e[0.25], e[0.5], e[0.75], e[0.0][:, 1:]))
        return total

    def _attitude(self):
        """The attitude cost and, per segment, the slice of its node quaternions.

        The base quaternion is a state of the conventional phases; it is constant on the
        reactionless ones, which add their duration times the deviation they hold.
        """
        s, p = self.s, self.s.peak_norm
        xi = ca.DM([0.0, 0.0, 0.0, 1.0])
        xi_guess = np.array([0.0, 0.0, 0.0, 1.0])
        dev_int, rate2, peaks, quat_slices = 0, 0, [], []
        for seg in self.segs:
            tr, K = seg.tr, seg.tr.K
            if seg.curve is not None:
                self._curve_samples(seg)  # the path limits
                held = 2.0 * xi[:3] / DEG
                peaks.append(held)
                if p:
                    dev_int += seg.duration * ca.sum1(held**p)
                quat_slices.append(None)
                continue
            t = seg.phase.t0 + tr.node_times([seg.phase.t1 - seg.phase.t0])
            smp = self._free_samples(seg, t)
            qg, vg, _ = _sample_guess(self.ws, t, self.driven)
            # base rates as variables tied to the robot functions: the quaternion defects
            # then never differentiate through the inertia (initial values: the warm start's)
            w, wg = {}, {}
            for key, (q, v, q0, v0) in {0.0: (tr.Q, tr.V, qg, vg), **smp}.items():
                sym = ca.SX.sym(f"w{key}", 3, q.shape[1])
                full_q, full_v = _embed_free(self.driven, self.q_hold)(q0.T, v0.T)
                (A,) = self.robot.reduced_batch(full_q)
                wg[key] = base_rates(A, full_v, self.robot.n, self.robot.nr)[0].T
                # the variable is in deg/s (O(0.01..1)), not rad/s: better scaled for IPOPT
                self.nlp.var(sym, wg[key] / DEG, -np.inf, np.inf)
                w[key] = sym * DEG
                self.nlp.con(self.nlp.point_at(ca.vertcat(q, v, w[key])))
            Xi, Xm = ca.SX.sym("xi", 4, K), ca.SX.sym("xim", 4, K - 1)
            xig, xmg = _attitude_guess(xi_guess, np.diff(t), wg)
            quat_slices.append(self.nlp.var(Xi, xig, -1.5, 1.5))
            self.nlp.var(Xm, xmg, -1.5, 1.5)
            self.nlp.con(Xi[:, 0] - xi, linear=True)
            half = tr.h / 2
            self.nlp.con(attitude_defects(half, Xi[:, :-1], Xm, w[0.0][:, :-1], w[0.25], w[0.5]))
            self.nlp.con(attitude_defects(half, Xm, Xi[:, 1:], w[0.5], w[0.75], w[0.0][:, 1:]))
            dev_n, dev_m = 2.0 * Xi[:3, :] / DEG, 2.0 * Xm[:3, :] / DEG  # small-angle ZYX [deg]
            peaks.extend([dev_n, dev_m])
            if p:  # trapezoidal on the half intervals: a time integral, mesh-independent
                f_n, f_m = ca.sum1(dev_n**p), ca.sum1(dev_m**p)
                pieces = tr.h / 4 * (f_n[:, :-1] + 2 * f_m + f_n[:, 1:])
                # one variable per interval: a sum over all samples would be a dense
                # constraint row, whose Jacobian and Hessian colourings blow up
                d = ca.SX.sym("dev_int", 1, K - 1)
                self.nlp.var(d, self._value_at_guess(pieces), 0.0, np.inf)
                self.nlp.con(d - pieces)
                dev_int += ca.sum2(d)
            sq = [ca.sum1(x**2) for x in (w[0.0][:, :-1], w[0.25], w[0.5], w[0.75], w[0.0][:, 1:])]
            rate2 += ca.sum2(tr.simpson(*sq)) / DEG**2
            xi, xi_guess = Xi[:, -1], xig[:, -1]
        if p:  # smooth L_p surrogate of the peak (no degenerate active set for IPOPT)
            # eps as a variable defined by eps^p T = int sum dev^p dt: the cost is then a
            # function of one scalar and the constraint is separable; as the composed
            # expression the Hessian has a dense block over every quaternion sample
            nominal_T = sum(ph.t1 - ph.t0 for ph in self.ws.phases)
            start = (self._value_at_guess(dev_int).item() / nominal_T) ** (1.0 / p)
            eps = ca.SX.sym("eps")
            self.nlp.var(eps, max(start, 1e-3), 0.0, np.inf)
            self.nlp.con((eps**p * self.total_T - dev_int) / nominal_T)
        else:  # minimax: eps bounds every deviation sample
            eps = ca.SX.sym("eps")
            self.nlp.var(eps, 1.0, 0.0, np.inf)
            allp = ca.horzcat(*peaks)
            self.nlp.con(allp - eps, -np.inf, 0.0)
            self.nlp.con(allp + eps, 0.0, np.inf)
        cost = s.w_peak * eps**2 + s.w_rate * rate2 / self.total_T
        cost += s.w_final * ca.sumsqr(2.0 * xi[:3] / DEG)
        return cost, quat_slices


def build_nlp(robot, ws: WarmStart, settings: NLPSettings, limits: Limits) -> Built:
    """Assemble the NLP of a warm-started multi-phase plan (see the module docstring).

    Parameters
    ----------
    robot : Robot
    ws : the warm start (phases, trajectory, RNS paths), see :func:`warm_start`
    settings : the ``[nlp]`` table, with the objective and the mesh to use
    limits : the problem's joint limits (:func:`planner.limits.resolve`)

    Returns
    -------
    Built: the nlpsol problem, its arguments and derivative functions, and what
    :func:`read_solution` needs.
    """
    return _Builder(robot, ws, settings, limits).build()


# ---------------------------------------------------------------- solution
def _embed_free(driven, q_hold):
    def embed(qa, va):
        q = np.tile(q_hold, (len(qa), 1))
        v = np.zeros_like(q)
        q[:, driven] = qa
        v[:, driven] = va
        return q, v

    return embed


def _embed_curve(curve: RNSCurve):
    def embed(th, thd):
        return curve.evaluate(th[:, 0]), curve.evaluate(th[:, 0], 1) * thd

    return embed


@dataclass(frozen=True)
class Solution:
    """The optimal plan read off the NLP's x: trajectory, phases and per-node data."""

    traj: Trajectory
    phases: list
    node_t: np.ndarray
    node_quat: np.ndarray | None
    switch_fold_rad: list


def read_solution(built: Built, xopt: np.ndarray) -> Solution:
    """The optimum ``xopt`` (the NLP's x) as a plan.

    Returns a Solution: the transcription's own interpolant, phase by phase, as one
    Trajectory on [0, T] [s], the phases, the node times [s] and base quaternions
    ([x, y, z, w]; attitude objective, None otherwise) and the switch fold angles [rad].
    """
    parts, phases, node_t, quats, switches = [], [], [], [], []
    t0, xi = 0.0, np.array([0.0, 0.0, 0.0, 1.0])
    for seg, sl, qs in zip(built.segments, built.slices, built.quat_slices):
        x = xopt[sl]
        duration = float(seg.tr.unpack(x)[3][0])
        embed = _embed_free(built.driven, built.q_hold) if seg.curve is None else _embed_curve(seg.curve)
        parts.append(shifted(seg.tr.trajectory(x, embed), t0))
        phases.append(Phase(seg.phase.name, t0, t0 + duration, seg.phase.reactionless))
        t = t0 + seg.tr.node_times([duration])
        node_t.append(t if not node_t else t[1:])
        if qs is None:
            q_nodes = np.tile(xi, (seg.tr.K, 1))
        else:
            q_nodes = xopt[qs].reshape(seg.tr.K, 4)
            xi = q_nodes[-1]
        quats.append(q_nodes if len(quats) == 0 else q_nodes[1:])
        if seg.curve is not None:
            theta = seg.tr.unpack(x)[0][:, 0]
            switches.append(float(theta[-1] if seg.origin_at_start else theta[0]))
        t0 += duration
    has_quat = any(qs is not None for qs in built.quat_slices)
    return Solution(
        Trajectory.concatenate(parts),
        phases,
        np.concatenate(node_t),
        np.concatenate(quats) if has_quat else None,
        switches,
    )


def plan(problem, robot, options, *, name: str, warm: str) -> dict:
    """NLP planner: warm start from ``warm``, optimise, re-sample and re-simulate.

    Returns a SPEC record; raises SolverError (with IPOPT's return status) if IPOPT fails.
    """
    settings = _settings(problem, options)
    ws = warm_start(problem, robot, options, warm)
    intervals = mesh_intervals(settings, ws.phases)
    history = []
    for level in range(settings.refine + 1):
        # every mesh is solved the same way, from the warm start through the jerk-weight
        # continuation: the cost change then measures the mesh alone (started from the
        # coarse optimum instead, a refined ptp-3phase solve walks off to another minimum)
        mesh = tuple(n * 2**level for n in intervals)
        built = build_nlp(robot, ws, dataclasses.replace(settings, intervals=mesh), problem.resolved_limits(robot))
        res = solve_nlp(built, ipopt_options(settings, options), settings.jerk_homotopy)
        if not res.success:
            stage = res.stages[-1]
            raise SolverError(
                f"{name} on {problem.name} (mesh {list(mesh)}, w_jerk {stage['w_jerk']:g}): IPOPT did not "
                f"converge after {stage['iterations']} iterations (primal infeasibility {res.inf_pr:.3g})",
                res.status,
            )
        sol = read_solution(built, res.x)
        history.append({"intervals": list(mesh), "cost": res.cost, "iterations": res.iterations, "stages": res.stages})
    sim = simulate(robot, sol.traj, dt=options.dt)
    solver = solver_info(
        status="success",
        return_status=res.status,
        iterations=res.iterations,
        cost=res.cost,
        primal_infeasibility=res.inf_pr,
        dual_infeasibility=res.inf_du,
        ipopt_time_s=res.ipopt_time_s,
        nodes=int(len(sol.node_t)),
        variables=int(built.nlp["x"].numel()),
        constraints=int(built.nlp["g"].numel()),
    )
    curves = [seg.curve for seg in built.segments if seg.curve is not None]
    refine = settings.refine
    extra = {
        "objective": settings.objective,
        "warm_start": warm,
        "driven_joints": [robot.arm_joints[i] for i in built.driven],
        "switch_fold_angles_rad": sol.switch_fold_rad,
        "curve_fit_residual": max(c.residual for c in curves) if curves else None,
        "curve_fit_degree": [c.series.degree for c in curves],
        "nlp_node_t": sol.node_t.tolist(),
        "mesh_history": history,
        "mesh_change": abs(history[-1]["cost"] - history[-2]["cost"]) / abs(history[-1]["cost"]) if refine else None,
    }
    if sol.node_quat is not None:
        extra["nlp_base_quat"] = sol.node_quat.tolist()
    return make_record(problem.name, name, robot, sim, sol.phases, solver, extra)


PLANNERS = {
    "nlp-3phase": partial(plan, name="nlp-3phase", warm="rns-3phase"),
    "nlp-deploy": partial(plan, name="nlp-deploy", warm="rns-deploy-partial"),
}
KINDS = {}
