"""Optimal multi-phase plans as NLPs (CasADi + IPOPT): ``nlp-3phase`` and ``nlp-deploy``.

The paper (4.2.1) calls the optimal 3-phase path desirable but difficult and settles
for the folded-arm heuristic. Here the whole plan is optimised: the phase structure
(names, durations, which phases are reactionless) and the initial guess come from the
RNS planner of the same problem (``rns-3phase``, ``rns-deploy-partial``); the NLP keeps
``M~_wm(q) qdot = 0`` on the reactionless phases (:mod:`planner.transcription`), frees
the switch configurations (FA-1, FA-2, the deployment switch) and the conventional
phase's path, drives the joints the warm start moves (the positioning subchain on
ptp-3phase; joints 1-6 on deploy-partial) and minimises one of

``attitude``
    ``w_peak * eps^2 + w_rate * int |omega_b|^2 dt / T + w_final * |dev(T)|^2 (+ jerk)``
    with ``eps`` [deg] an upper bound (epigraph variable) of every roll/pitch/yaw
    deviation at every node and midpoint, and ``omega_b = -M~_w^-1 M~_wm qdot``
    [deg/s]. Why the peak and not only the integral or the final error: plans are
    judged by the max base deviation; the rate integral alone lets the attitude drift
    monotonically (it penalises rate, not accumulated angle) and the final error alone
    allows a large excursion mid-maneuver. The small rate term makes the minimiser
    unique (many paths share one peak); ``w_final`` is available, 0 by default. The
    base attitude is a unit-quaternion state of the NLP (Hermite-Simpson defects);
    deviations at the nodes are ``2 xi_vec`` (the small-angle ZYX angles; the record's
    metrics come from the exact re-simulation).
``energy``
    ``w_energy * int qdot^T (Lambda_m + Lambda_r) qdot / 2 dt`` [kJ s] (+ jerk):
    kinetic energy with the wheels holding the base (eq. 15), the T_sum of eq. (24). No
    attitude state is needed.

Both add ``w_jerk * int |jerk|^2 dt / T``: it keeps mesh-scale wiggles (which the
samples cannot resolve) out of the free phase.

NLP structure. Every evaluation point (node, midpoint, quarter point) has its own
variables tied to the interpolant by linear constraints, and the robot functions
(SX, expanded) are applied column-wise with ``Function.map`` inside an MX graph. The
expensive part of the exact Hessian is then block-diagonal, one small block per point:
building takes ~0.02 s, while an SX graph of the same NLP takes ~30 s to build and the
MX graph without point variables ~1 s per Hessian evaluation.

Limits: joint angles are the URDF's unless the ``[nlp]`` table overrides them; rate
and acceleration limits are the table's (the URDF's 0.1 rad/s is far below what the
paper's 5 s reactionless phases need, see the problem files). The start, end and
(by default) switch configurations are at rest.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import partial
from typing import Literal

import casadi as ca
import numpy as np

from .errors import PlannerError, SolverError
from .momentum import reduced_blocks
from .record import Phase, make_record, solver_info
from .simulate import Trajectory, simulate
from .transcription import PhaseSpec, Transcription, attitude_defects, graded_fractions

DEG = math.pi / 180.0


@dataclass(frozen=True)
class IpoptSettings:
    """IPOPT options of the ``[nlp.ipopt]`` sub-table (names as in IPOPT's manual)."""

    max_iter: int = field(default=300, metadata={"min": 1})
    tol: float = field(default=1e-5, metadata={"min": 0.0})
    constr_viol_tol: float = field(default=1e-8, metadata={"min": 0.0})
    acceptable_tol: float = field(default=1e-4, metadata={"min": 0.0})
    mu_strategy: Literal["monotone", "adaptive"] = "adaptive"
    mu_init: float = field(default=1e-3, metadata={"min": 0.0})
    linear_solver: str = "mumps"
    print_level: int = field(default=0, metadata={"min": 0, "max": 12})

    def options(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class NLPSettings:
    """Transcription settings: the schema of a problem's optional ``[nlp]`` table.

    intervals : mesh intervals per phase (one per phase of the warm start); None: 10
        intervals per 5 s, at least 8 per phase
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
        method). Without it the optimiser tends to reverse along the reactionless path so
        as to arrive at the switch already moving the way the next phase goes; at such a
        reversal qdot -> 0 and the relative reactionless residual is ill-conditioned
    grading : halving steps of the mesh of reactionless phases towards their rest nodes
        (0: uniform), where |qdot| -> 0 makes the relative residual most sensitive
    free_durations : phase durations become decision variables, total duration fixed
    duration_range : bounds of a free duration as fractions of the nominal one
    velocity_limit : joint rate limit [rad/s] (every driven joint); None: the URDF's
    acceleration_limit : joint acceleration limit [rad/s^2]; None: unlimited
    lower, upper : joint angle limits (n,) [rad] (``lower_deg`` etc. in degrees);
        None: the URDF's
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
    grading: int = field(default=4, metadata={"min": 0, "max": 6})
    free_durations: bool = False
    duration_range: tuple[float, float] = (0.5, 2.0)
    velocity_limit: float | None = field(default=None, metadata={"min": 0.0})
    acceleration_limit: float | None = field(default=None, metadata={"min": 0.0})
    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None
    ipopt: IpoptSettings = field(default_factory=IpoptSettings)

    def __post_init__(self):
        if any(i < 2 for i in self.intervals or ()):
            raise PlannerError(f"[nlp].intervals: need at least 2 intervals per phase, got {list(self.intervals)}")
        lo, hi = self.duration_range
        if not 0.0 < lo <= 1.0 <= hi:
            raise PlannerError(f"[nlp].duration_range: expected 0 < min <= 1 <= max, got {list(self.duration_range)}")


# ---------------------------------------------------------------- warm start
@dataclass(frozen=True)
class WarmStart:
    """What the NLP takes from the RNS planner's record: phases and a trajectory."""

    phases: tuple[Phase, ...]
    traj: Trajectory
    quat_t: np.ndarray
    quat: np.ndarray
    record: dict


def warm_start(problem, robot, options, planner_name: str) -> WarmStart:
    """Run the RNS planner ``planner_name`` and keep its phases and trajectory."""
    from .registry import get_planner

    rec = get_planner(planner_name)(problem, robot, dataclasses.replace(options, wheels=False))
    t = np.asarray(rec["t"])
    traj = Trajectory.from_samples(t, np.asarray(rec["q"]), np.asarray(rec["qdot"]))
    phases = tuple(Phase(p["name"], p["t0"], p["t1"], p["reactionless"]) for p in rec["phases"])
    return WarmStart(phases, traj, t, np.asarray(rec["base_quat"]), rec)


def _driven_joints(ws: WarmStart, n: int, tol: float = 1e-9) -> np.ndarray:
    """Joints the warm start moves: the NLP drives these and holds the others."""
    ts = np.linspace(ws.traj.t0, ws.traj.t1, 2001)
    q, _ = ws.traj.sample(ts)
    moving = np.flatnonzero(np.ptp(q, axis=0) > tol)
    if moving.size < 4:
        raise PlannerError(f"the warm start moves {moving.size} joint(s); a reactionless phase needs at least 4")
    return moving


# ------------------------------------------------------------------ building
def _settings(problem, options) -> NLPSettings:
    s = problem.nlp if problem.nlp is not None else NLPSettings()
    if options.objective is not None:
        if options.objective not in ("attitude", "energy"):
            raise PlannerError(f"--objective: expected 'attitude' or 'energy', got '{options.objective}'")
        s = dataclasses.replace(s, objective=options.objective)
    return s


def point_functions(robot, driven: np.ndarray, q_hold: np.ndarray, objective: str) -> tuple[ca.Function, ca.Function]:
    """Per-point robot functions (SX, expanded) of the driven joints' (q, qdot, qddot).

    Returns ``node(q, v, a) -> (r, rdot, y)`` and ``mid(q, v) -> (r, y)`` with
    r = M~_wm qdot (3) [N m s], rdot = d r / dt (3) and y the objective's integrand
    input: omega_b = -M~_w^-1 M~_wm qdot (3) [rad/s] for 'attitude', the kinetic energy
    qdot^T (Lambda_m + Lambda_r) qdot / 2 (1) [kJ] for 'energy'.
    """
    m = len(driven)
    sel = [int(i) for i in driven]
    qa, va, aa = ca.SX.sym("qa", m), ca.SX.sym("va", m), ca.SX.sym("aa", m)
    parts = [ca.SX(float(x)) for x in q_hold]
    for j, i in enumerate(sel):
        parts[i] = qa[j]
    q = ca.vertcat(*parts)
    mw, mwm = robot.f_momentum(q)
    r = mwm[:, sel] @ va
    rdot = ca.jtimes(r, qa, va) + mwm[:, sel] @ aa
    if objective == "attitude":
        y = -ca.solve(mw, r)
    elif robot.nr:  # [kJ]: keeps the NLP rows O(1..10)
        lam_m, lam_r = robot.f_lambda(q)
        y = 0.5e-3 * ca.dot(va, (lam_m[sel, sel] + lam_r[sel, sel]) @ va)
    else:  # no wheels to hold the base: the arm's own kinetic energy
        y = 0.5e-3 * ca.dot(va, reduced_blocks(robot.f_reduced(q), robot.n, robot.nr)["Mm"][sel, sel] @ va)
    node = ca.Function("node", [qa, va, aa], [r, rdot, y], ["q", "v", "a"], ["r", "rdot", "y"]).expand()
    mid = ca.Function("mid", [qa, va], [r, y], ["q", "v"], ["r", "y"]).expand()
    return node, mid


@dataclass
class _Problem:
    """The NLP being assembled: variables with bounds, constraints with bounds, cost."""

    x: list = field(default_factory=list)
    x0: list = field(default_factory=list)
    lbx: list = field(default_factory=list)
    ubx: list = field(default_factory=list)
    g: list = field(default_factory=list)
    lbg: list = field(default_factory=list)
    ubg: list = field(default_factory=list)

    def var(self, sym, x0, lo, hi):
        self.x.append(ca.vec(sym))
        for arr, val in ((self.x0, x0), (self.lbx, lo), (self.ubx, hi)):
            # values shaped like ``sym``, flattened column-major as ca.vec does
            arr.append(np.broadcast_to(np.asarray(val, dtype=float), sym.shape).ravel(order="F"))

    def con(self, expr, lo=0.0, hi=0.0):
        """Constraint ``lo <= expr <= hi``; bounds broadcast to expr's shape (column-major)."""
        self.g.append(ca.vec(expr))
        for arr, val in ((self.lbg, lo), (self.ubg, hi)):
            arr.append(np.broadcast_to(np.asarray(val, dtype=float), expr.shape).ravel(order="F"))

    def assemble(self, f) -> tuple[dict, dict]:
        nlp = {"x": ca.vertcat(*self.x), "f": f, "g": ca.vertcat(*self.g)}
        bounds = {k: np.concatenate(getattr(self, k)) for k in ("x0", "lbx", "ubx", "lbg", "ubg")}
        return nlp, bounds


def _default_intervals(phases) -> tuple[int, ...]:
    return tuple(max(8, int(round(2.0 * (p.t1 - p.t0)))) for p in phases)


def build_transcription(ws: WarmStart, settings: NLPSettings, m: int) -> Transcription:
    """The transcription mirroring the warm start's phases (durations, reactionless flags)."""
    intervals = settings.intervals or _default_intervals(ws.phases)
    if len(intervals) != len(ws.phases):
        names = ", ".join(p.name for p in ws.phases)
        raise PlannerError(
            f"[nlp].intervals: {len(intervals)} value(s) for {len(ws.phases)} phases ({names}); give one per phase"
        )
    lo, hi = settings.duration_range
    last = len(ws.phases) - 1
    specs = []
    for k, (p, n) in enumerate(zip(ws.phases, intervals)):
        # reactionless phases: mesh graded towards their rest ends (start, end, switches)
        rest_left = k == 0 or settings.rest_at_switches
        rest_right = k == last or settings.rest_at_switches
        grading = settings.grading if p.reactionless else 0
        fractions = graded_fractions(int(n), rest_left, rest_right, grading) if grading else None
        bounds = ((p.t1 - p.t0) * lo, (p.t1 - p.t0) * hi) if settings.free_durations else None
        specs.append(PhaseSpec(p.name, p.t1 - p.t0, int(n), p.reactionless, bounds, fractions))
    return Transcription(specs, m)


def _limits(robot, settings: NLPSettings, driven):
    lower = np.asarray(settings.lower if settings.lower is not None else robot.lower, dtype=float)
    upper = np.asarray(settings.upper if settings.upper is not None else robot.upper, dtype=float)
    for name, arr in (("lower", lower), ("upper", upper)):
        if arr.shape != (robot.n,):
            raise PlannerError(f"[nlp].{name}: expected {robot.n} values (one per arm joint), got {arr.size}")
    vmax = settings.velocity_limit
    vlim = robot.velocity_limit[driven] if vmax is None else np.full(len(driven), vmax)
    amax = settings.acceleration_limit
    alim = np.full(len(driven), np.inf if amax is None else amax)
    return lower[driven, None], upper[driven, None], vlim[:, None], alim[:, None]


def _initial_guess(tr: Transcription, ws: WarmStart, driven):
    durations = [p.t1 - p.t0 for p in ws.phases]
    t = tr.node_times(durations)
    q, v = ws.traj.sample(t)
    eps = 1e-4
    ta, tb = np.minimum(t + eps, ws.traj.t1), np.maximum(t - eps, ws.traj.t0)
    a = (ws.traj.sample(ta)[1] - ws.traj.sample(tb)[1]) / (ta - tb)[:, None]
    xi = np.stack([np.interp(t, ws.quat_t, ws.quat[:, c]) for c in range(4)], axis=1)
    xi /= np.linalg.norm(xi, axis=1, keepdims=True)
    return q[:, driven].T, v[:, driven].T, a[:, driven].T, xi.T, durations


@dataclass(frozen=True)
class Built:
    """An assembled NLP and what is needed to read its solution."""

    nlp: dict
    bounds: dict
    tr: Transcription
    driven: np.ndarray
    q_hold: np.ndarray
    xi_offset: int | None  # index of the node quaternions in the NLP's x (attitude objective)


def build_nlp(robot, ws: WarmStart, settings: NLPSettings) -> Built:
    """Assemble the NLP of a warm-started multi-phase plan (see the module docstring).

    Every evaluation point (node, midpoint, quarter point) has its own variables, and
    the robot functions are applied column-wise with ``Function.map``: the expensive
    part of the exact Hessian is then block-diagonal (one block per point). The
    midpoint and quarter-point variables are tied to the nodes by the quintic
    interpolant; the base rates (attitude objective) are variables tied to the robot
    functions, so the quaternion defects never differentiate through the momentum
    matrices, and the energy (energy objective) enters the cost directly.
    """
    driven = _driven_joints(ws, robot.n)
    q_start = ws.traj.sample(np.array([ws.traj.t0]))[0][0]
    q_end = ws.traj.sample(np.array([ws.traj.t1]))[0][0]
    q_hold = q_start.copy()
    tr = build_transcription(ws, settings, len(driven))
    K, m = tr.K, len(driven)
    node_f, mid_f = point_functions(robot, driven, q_hold, settings.objective)
    lo, hi, vlim, alim = _limits(robot, settings, driven)
    qg, vg, ag, xig, durations = _initial_guess(tr, ws, driven)

    nlp = _Problem()
    vlo, vhi = np.repeat(-vlim, K, axis=1), np.repeat(vlim, K, axis=1)
    rest = [0, K - 1] + (tr.first[1:] if settings.rest_at_switches else [])
    vlo[:, rest] = vhi[:, rest] = 0.0  # start and end (and switch) at rest
    nlp.var(tr.Q, qg, lo, hi)
    nlp.var(tr.V, np.clip(vg, vlo, vhi), vlo, vhi)
    nlp.var(tr.Acc, np.clip(ag, -alim, alim), -alim, alim)
    if tr.free_T:
        dlo, dhi = tr.duration_bounds()
        nlp.var(ca.vertcat(*tr.free_T), [d for d, p in zip(durations, tr.phases) if p.duration_bounds], dlo, dhi)
        nlp.con(sum(tr.T) - sum(durations))
    # boundary configurations as constraints, not bounds: a joint limit that excludes
    # them then makes an infeasible NLP, reported by IPOPT
    nlp.con(tr.Q[:, 0] - q_start[driven])
    nlp.con(tr.Q[:, -1] - q_end[driven])

    # midpoint variables, tied to the interpolant; limits hold there too
    Qm, Vm = ca.MX.sym("qm", m, K - 1), ca.MX.sym("vm", m, K - 1)
    t_nodes = tr.node_times(durations)
    qmg, vmg = ws.traj.sample(0.5 * (t_nodes[:-1] + t_nodes[1:]))
    nlp.var(Qm, qmg[:, driven].T, lo, hi)
    nlp.var(Vm, np.clip(vmg[:, driven].T, -vlim, vlim), -vlim, vlim)
    nlp.con(Qm - tr.at(0.5))
    nlp.con(Vm - tr.at(0.5, 1))

    r_n, rdot_n, y_n_expr = node_f.map(K)(tr.Q, tr.V, tr.Acc)
    r_m, y_m_expr = mid_f.map(K - 1)(Qm, Vm)
    nodes = sorted({j for k, p in enumerate(tr.phases) if p.reactionless for j in tr.nodes(k)})
    mids = [i for k, p in enumerate(tr.phases) if p.reactionless for i in tr.intervals(k)]
    if mids:
        nlp.con(r_m[:, mids] / _RSCALE)
        moving = [j for j in nodes if j not in rest]  # at the rest nodes r = M~_wm 0 identically
        nlp.con(r_n[:, moving] / _RSCALE)
        nlp.con(rdot_n[:, nodes] / _RSCALE)

    # quarter points: own variables tied to the interpolant. omega_b and the energy are
    # stiff in M~_wm qdot (Lambda_r ~ 1e6 kg m^2), and with two samples per interval the
    # optimiser hides motion between them; with five (0, 1/4, 1/2, 3/4, 1) the integrals
    # are composite Simpson / Hermite-Simpson on the half intervals
    quarter = []
    for s_q in (0.25, 0.75):
        Qq, Vq = ca.MX.sym(f"q{s_q}", m, K - 1), ca.MX.sym(f"v{s_q}", m, K - 1)
        qqg, vqg = ws.traj.sample(t_nodes[:-1] + s_q * np.diff(t_nodes))
        nlp.var(Qq, qqg[:, driven].T, lo, hi)
        nlp.var(Vq, np.clip(vqg[:, driven].T, -vlim, vlim), -vlim, vlim)
        nlp.con(Qq - tr.at(s_q))
        nlp.con(Vq - tr.at(s_q, 1))
        quarter.append((mid_f.map(K - 1)(Qq, Vq)[1], qqg[:, driven].T, vqg[:, driven].T))

    total_T = sum(tr.T)
    # Simpson on s = 0, 1/2, 1 is exact for |jerk|^2 (a quartic in s)
    jerk2 = sum(ca.sum1(tr.at(s, 3) ** 2) * wgt for s, wgt in ((0.0, 1.0), (0.5, 4.0), (1.0, 1.0)))
    cost = settings.w_jerk * ca.sum2(tr.h / 6 * jerk2) / total_T
    attitude = settings.objective == "attitude"
    if attitude:
        # the base rates as variables tied to the robot functions: the quaternion defects
        # then never differentiate through the momentum matrices (initial values: the
        # warm start's own rates)
        w_n, w_m = ca.MX.sym("w", 3, K), ca.MX.sym("wm", 3, K - 1)
        nlp.var(w_n, np.array(node_f.map(K)(qg, vg, ag)[2]), -np.inf, np.inf)
        nlp.var(w_m, np.array(mid_f.map(K - 1)(qmg[:, driven].T, vmg[:, driven].T)[1]), -np.inf, np.inf)
        nlp.con(w_n - y_n_expr)
        nlp.con(w_m - y_m_expr)
        w_q = []
        for i, (expr, qq0, vq0) in enumerate(quarter):
            sym = ca.MX.sym(f"wq{i}", 3, K - 1)
            nlp.var(sym, np.array(mid_f.map(K - 1)(qq0, vq0)[1]), -np.inf, np.inf)
            nlp.con(sym - expr)
            w_q.append(sym)
        Xi, Xm = ca.MX.sym("xi", 4, K), ca.MX.sym("xim", 4, K - 1)
        lo_xi, hi_xi = np.full((4, K), -1.5), np.full((4, K), 1.5)
        lo_xi[:, 0] = hi_xi[:, 0] = (0.0, 0.0, 0.0, 1.0)
        xi_offset = sum(v.numel() for v in nlp.x)
        nlp.var(Xi, xig, lo_xi, hi_xi)
        xmg = 0.5 * (xig[:, :-1] + xig[:, 1:])
        nlp.var(Xm, xmg / np.linalg.norm(xmg, axis=0), -1.5, 1.5)
        half = tr.h / 2
        nlp.con(attitude_defects(half, Xi[:, :-1], Xm, w_n[:, :-1], w_q[0], w_m))
        nlp.con(attitude_defects(half, Xm, Xi[:, 1:], w_m, w_q[1], w_n[:, 1:]))
        dev = 2.0 * ca.horzcat(Xi[:3, 1:], Xm[:3, :]) / DEG  # small-angle ZYX deviation [deg]
        if settings.peak_norm == 0:  # minimax: eps bounds every deviation sample
            eps = ca.MX.sym("eps")
            nlp.var(eps, float(np.max(np.abs(2.0 * xig[:3] / DEG))), 0.0, np.inf)
            nlp.con(dev - eps, -np.inf, 0.0)
            nlp.con(dev + eps, 0.0, np.inf)
        else:  # smooth L_p surrogate of the peak (no degenerate active set for IPOPT)
            # (int sum_i dev_i^p dt / T)^(1/p), trapezoidal on the half intervals: a
            # time integral, so that its value does not depend on the mesh grading
            p_n = settings.peak_norm
            f_n = ca.horzcat(ca.DM.zeros(1, 1), ca.sum1(dev[:, : K - 1] ** p_n))  # deviation 0 at t = 0
            f_m = ca.sum1(dev[:, K - 1 :] ** p_n)
            integral = ca.sum2(tr.h / 4 * (f_n[:, :-1] + 2 * f_m + f_n[:, 1:]))
            eps = (integral / total_T) ** (1.0 / p_n)
        sq = [ca.sum1(w**2) for w in (w_n[:, :-1], w_q[0], w_m, w_q[1], w_n[:, 1:])]
        rate2 = ca.sum2(tr.simpson(*sq)) / DEG**2
        cost += settings.w_peak * eps**2 + settings.w_rate * rate2 / total_T
        cost += settings.w_final * ca.sumsqr(2.0 * Xi[:3, -1] / DEG)
    else:
        # the energy enters the cost directly: each term depends on one point's variables,
        # so its Hessian stays block-diagonal (as an equality-tied variable its huge
        # curvature stalls IPOPT's line search)
        e = (y_n_expr[:, :-1], quarter[0][0], y_m_expr, quarter[1][0], y_n_expr[:, 1:])
        cost += settings.w_energy * ca.sum2(tr.simpson(*e))  # [kJ s]
    nlp_dict, bounds = nlp.assemble(cost)
    return Built(nlp_dict, bounds, tr, driven, q_hold, xi_offset if attitude else None)


# scale of the reactionless residual rows [kg m^2 rad/s]: M~_wm entries are O(100)
_RSCALE = 100.0


def nlp_quaternions(built: Built, xopt) -> np.ndarray:
    """The NLP's own base quaternions (K, 4) [x, y, z, w] at the nodes (attitude objective only)."""
    k = built.tr.K
    return np.asarray(xopt[built.xi_offset : built.xi_offset + 4 * k]).reshape(k, 4)


def _ipopt_options(settings: NLPSettings, options) -> dict:
    opts = settings.ipopt.options()
    for key, val in options.ipopt:
        opts[str(key)] = val
    opts.setdefault("sb", "yes")
    return opts


def solve_nlp(nlp: dict, bounds: dict, ipopt: dict):
    """Solve with IPOPT (exact Hessian). Returns (x (N,), stats dict, cost)."""
    solver = ca.nlpsol("nlp", "ipopt", nlp, {"ipopt": ipopt, "print_time": False, "record_time": True})
    sol = solver(**bounds)
    stats = solver.stats()
    return np.array(sol["x"]).ravel(), stats, float(sol["f"])


def _embed(driven, q_hold):
    def embed(qa, va):
        q = np.tile(q_hold, (len(qa), 1))
        v = np.zeros_like(q)
        q[:, driven] = qa
        v[:, driven] = va
        return q, v

    return embed


def plan(problem, robot, options, *, name: str, warm: str) -> dict:
    """NLP planner: warm start from ``warm``, optimise, re-sample and re-simulate.

    Returns a SPEC record; raises SolverError (with IPOPT's return status) if IPOPT fails.
    """
    settings = _settings(problem, options)
    ws = warm_start(problem, robot, options, warm)
    built = build_nlp(robot, ws, settings)
    xopt, stats, cost = solve_nlp(built.nlp, built.bounds, _ipopt_options(settings, options))
    status = stats.get("return_status", "unknown")
    iters = stats.get("iterations", {})
    inf_pr = float(iters["inf_pr"][-1]) if iters.get("inf_pr") else float("nan")
    inf_du = float(iters["inf_du"][-1]) if iters.get("inf_du") else float("nan")
    if not stats.get("success", False):
        raise SolverError(
            f"{name} on {problem.name}: IPOPT did not converge after {stats.get('iter_count', 0)} iterations "
            f"(primal infeasibility {inf_pr:.3g})",
            status,
        )
    tr = built.tr
    ntr = tr.x.numel()
    traj = tr.trajectory(xopt[:ntr], _embed(built.driven, built.q_hold))
    durations = tr.unpack(xopt[:ntr])[3]
    edges = np.r_[0.0, np.cumsum(durations)]
    phases = [Phase(p.name, float(a), float(b), p.reactionless) for p, a, b in zip(tr.phases, edges, edges[1:])]
    sim = simulate(robot, traj, dt=options.dt)
    solver = solver_info(
        status="success",
        return_status=status,
        iterations=stats.get("iter_count", 0),
        cost=cost,
        primal_infeasibility=inf_pr,
        dual_infeasibility=inf_du,
        ipopt_time_s=float(stats.get("t_wall_total", float("nan"))),
        nodes=int(tr.K),
        variables=int(built.nlp["x"].numel()),
        constraints=int(built.nlp["g"].numel()),
    )
    extra = {
        "objective": settings.objective,
        "warm_start": warm,
        "warm_start_max_dev_deg": ws.record["metrics"]["max_dev_deg"],
        "warm_start_T_sum": ws.record["metrics"]["T_sum"],
        "driven_joints": [robot.arm_joints[i] for i in built.driven],
        "nlp_node_t": tr.node_times(durations).tolist(),
    }
    if built.xi_offset is not None:
        extra["nlp_base_quat"] = nlp_quaternions(built, xopt).tolist()
    return make_record(problem.name, name, robot, sim, phases, solver, extra)


PLANNERS = {
    "nlp-3phase": partial(plan, name="nlp-3phase", warm="rns-3phase"),
    "nlp-deploy": partial(plan, name="nlp-deploy", warm="rns-deploy-partial"),
}
KINDS = {}
