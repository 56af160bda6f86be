"""Assembly of the multi-phase NLP: phases, switches, objective, clearance rows.

Phases come from the warm start (an RNS plan): a reactionless phase carries the exact
null-space dynamics (:mod:`planner.planners.nlp.reactionless`), a conventional one the quintic
transcription (:mod:`planner.planners.nlp.conventional`). Both drive the same joints, so the
switch configurations are free in every driven joint; with ``free_durations`` so are the
phase durations (their total fixed). The arm is at rest at every switch.

Objectives (``[nlp] objective``):

``attitude``
    ``w_peak * eps^2 + w_rate * int |omega_b|^2 dt / T + w_final * |dev(T)|^2``, eps the
    time L_p mean (p = ``peak_norm``; 0: the peak) of the roll/pitch/yaw deviation [deg] at
    the nodes and midpoints (``quarter_points``: and quarter points) of conventional phases.
``energy``
    ``w_energy * int T dt`` [kJ s], T the kinetic energy with the wheels holding the base
    (eq. 15), the T_sum of eq. (24).
``motion``
    ``(w_motion * int |qdot|^2 dt + w_coupling * int |c|^2 dt) / T`` over reactionless
    phases, c the coupling continuation's momentum slack (``nlp-reactionless``).

Both add the smoothness terms (``w_jerk``, ``w_null``).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.zero_momentum import base_rates
from planner.planners.nlp import angle_limits, conventional, fallbacks, reactionless, torque, transcription, wheels
from planner.planners.nlp.clearance import ClearanceModel
from planner.planners.nlp.problem import NLPProblem
from planner.planners.nlp.transcription import PhaseSpec, Transcription, attitude_defects, attitude_guess, sample_guess

DEG = np.pi / 180.0


@dataclass(frozen=True)
class Phase:
    """One phase of the NLP: 'rl' (RLVariables) or 'conv' (ConvVariables); its warm-start
    timing, and for a reactionless phase its guess (:func:`reactionless.guess_phase`)."""

    name: str
    kind: str
    t0: float
    t1: float
    vars: object
    T: object
    guess: dict | None = None

    @property
    def nominal(self) -> float:
        return self.t1 - self.t0


@dataclass(frozen=True)
class Built:
    """An assembled NLP and what the read-back needs.

    clearance_rows : how many clearance constraints the NLP has (points and intervals)
    labels : per constraint row, the name of its group (for a failure's report)
    """

    nlp: dict
    bounds: dict
    functions: dict
    param_names: tuple[str, ...]
    phases: tuple[Phase, ...]
    quat_slices: tuple
    driven: np.ndarray
    q_hold: np.ndarray
    clearance_rows: int
    labels: tuple[str, ...]
    wheel_vars: tuple = ()  # per phase: wheels.WheelVariables (--wheels, conventional) or None


class Builder:
    """Assembles the NLP of one warm-started plan (see the module docstring)."""

    def __init__(self, robot, ws, settings, limits, functions: dict, ns, cl: ClearanceModel, driven, wheels=None):
        """``wheels``: a :class:`planner.planners.nlp.wheels.WheelModel` to plan the wheels with (RW mode), or None."""
        self.robot, self.ws, self.s, self.wheels = robot, ws, settings, wheels
        self.driven, self.m = np.asarray(driven), len(driven)
        self.q_start = ws.traj.sample(np.array([ws.traj.t0]))[0][0]
        self.q_end = ws.traj.sample(np.array([ws.traj.t1]))[0][0]
        self.q_hold = ns.q_hold
        self.ns, self.cl = ns, cl
        d = self.driven
        velocity, acceleration, self.fallbacks = fallbacks.nlp_limits(limits, ws, settings)
        self.alim = acceleration[d, None]
        self.limits = {
            "lower": np.asarray(limits.lower, dtype=float)[d, None],
            "upper": np.asarray(limits.upper, dtype=float)[d, None],
            "velocity": velocity[d, None] * (1.0 - settings.rate_margin),
            "acceleration": np.minimum(self.alim * (1.0 - settings.accel_margin), 1e20),
        }
        self.effort = np.asarray(limits.effort, dtype=float)
        self.functions = functions
        for a, b in zip(ws.phases, ws.phases[1:]):
            if a.reactionless and b.reactionless:
                raise PlannerError(
                    f"phases '{a.name}' and '{b.name}': two reactionless phases in a row are not supported"
                )

    # ----------------------------------------------------------- phases
    def phase_limits(self, longest_spacing: float) -> dict:
        """The limits at a phase's evaluation points, angles tightened by a_max delta^2 / 8
        (:func:`planner.planners.nlp.angle_limits.tightened`)."""
        return angle_limits.tightened(self.limits, self.alim, self._end_angles(), longest_spacing)

    def _end_angles(self) -> np.ndarray:
        """The plan's start and end angles (m, 2) of the driven joints."""
        return np.column_stack([self.q_start[self.driven], self.q_end[self.driven]])

    def _longest_spacing(self, p, n: int) -> float:
        """The largest spacing [s] of a phase's evaluation points (at its longest duration)."""
        longest = (p.t1 - p.t0) * (self.s.duration_range[1] if self.s.free_durations else 1.0)
        points = self.s.substeps if p.reactionless else len(conventional.INTERIOR) + 1
        return longest / (n * points)

    def _add_phases(self, intervals, controls, start) -> list[Phase]:
        lo, hi = self.s.duration_range
        out = []
        coupling = self.nlp.param("coupling", 0.0) if self.s.coupling_homotopy else None
        for p, gp, n, c in zip(self.ws.phases, start.phases, intervals, controls):
            nominal = p.t1 - p.t0
            bounds = (nominal * lo, nominal * hi) if self.s.free_durations else None
            T0 = gp.t1 - gp.t0 if bounds else nominal  # the start's duration
            limits = self.phase_limits(self._longest_spacing(p, n))
            if p.reactionless:
                T, t_slice = nominal, None
                if bounds:
                    T = ca.SX.sym(f"T_{p.name}")
                    t_slice = self.nlp.var(T, T0, *bounds)
                g = reactionless.guess_phase(self.ns, start.traj, gp.t0, T0, n, self.s.substeps, c)
                v = reactionless.add_phase(
                    self.nlp, p.name, g, T, n, self.s.substeps, limits, self.s.min_singular_value, coupling
                )
                if t_slice is not None:
                    v.slices["T"] = t_slice.start
                if "torque" in self.functions and self.s.torque_reactionless:
                    torque.reactionless_rows(self.nlp, v, self.effort, self.s.torque_margin, p.name)
            else:
                g = None
                tr = Transcription([PhaseSpec(p.name, T0, int(n), False, bounds)], self.m, ca.SX)
                # the warm start's guess as its references were made; another start's per phase
                guess = sample_guess(start.traj, self.driven, None if start is self.ws else (gp.t0, gp.t1))
                shifted = lambda t, t0=gp.t0, guess=guess: guess(t0 + t)  # noqa: E731 (the phase's own time)
                v = conventional.add_phase(self.nlp, tr, shifted, limits, (True, True))
                if "torque" in self.functions:
                    torque.conventional_rows(
                        self.nlp, v, self.effort, self.s.torque_margin, self.s.torque_eighths, p.name
                    )
                T = tr.T[0]
            if c != n:  # the control space of the coarser mesh ``controls``
                rows = reactionless.tie_controls(v.U, n // c) if p.reactionless else tr.tie_pieces(n // c)
                self.nlp.con(rows, linear=p.reactionless or not tr.free_T, label=f"{p.name}: control grid")
            out.append(Phase(p.name, "rl" if p.reactionless else "conv", p.t0, p.t1, v, T, g))
        return out

    @staticmethod
    def _ends(ph: Phase):
        if ph.kind == "rl":
            return ph.vars.Q[:, 0], ph.vars.Q[:, -1]
        return ph.vars.tr.Q[:, 0], ph.vars.tr.Q[:, -1]

    def _links(self, phases):
        """Start and end configurations; continuity at every switch (the arm rests there)."""
        d = self.driven
        self.nlp.con(self._ends(phases[0])[0] - self.q_start[d], linear=True, label="start configuration")
        self.nlp.con(self._ends(phases[-1])[1] - self.q_end[d], linear=True, label="end configuration")
        for a, b in zip(phases, phases[1:]):
            self.nlp.con(self._ends(a)[1] - self._ends(b)[0], linear=True, label=f"switch {a.name}/{b.name}")
        if self.s.free_durations:
            total = sum(ph.nominal for ph in phases)
            self.nlp.con(sum(ph.T for ph in phases) - total, linear=True, label="total duration")

    # --------------------------------------------------------- objective
    def _smoothness(self, phases):
        total = sum(ph.T for ph in phases)
        w_jerk = self.nlp.param("w_jerk", self.s.w_jerk)
        cost = 0
        for ph in phases:
            if ph.kind == "conv":
                cost += w_jerk * conventional.jerk_integral(ph.vars.tr) / total
                continue
            v = ph.vars
            hn = ph.T / v.intervals
            du = v.U[:, 1:] - v.U[:, :-1]
            cost += w_jerk * ca.sumsqr(du) / hn / total
            # the control's part outside the null space is free: pin it to the rate
            first = v.K[0][:, :: v.substeps]
            cost += self.s.w_null * ca.sumsqr(v.U[:, :-1] - first) / v.intervals
        return cost

    def _energy(self, phases):
        """int T dt [kJ s]: Simpson on conventional phases, trapezoidal on the RK4 steps."""
        total = 0
        for ph in phases:
            if ph.kind == "conv":
                tr, smp = ph.vars.tr, ph.vars.samples
                pts = {0.0: (tr.Q, tr.V), **smp}
                e = {k: self.nlp.point_at(ca.vertcat(q, v), "energy") for k, (q, v) in pts.items()}
                total += ca.sum2(tr.simpson(e[0.0][:, :-1], e[0.25], e[0.5], e[0.75], e[0.0][:, 1:]))
            else:
                v = ph.vars
                e = self.nlp.point_at(ca.vertcat(v.Q, v.rates()), "energy")
                total += v.h * ca.sum2(e[:, :-1] + e[:, 1:]) / 2
        return total

    def _motion(self, phases):
        """(w_motion int |qdot|^2 dt + w_coupling int |c|^2 dt) / T over the reactionless phases."""
        total = sum(ph.T for ph in phases)
        rl = [ph.vars for ph in phases if ph.kind == "rl"]
        motion = sum(v.stage_integral(v.K) for v in rl)
        slack = sum(v.stage_integral(v.C) for v in rl if v.C)
        return (self.s.w_motion * motion + self.s.w_coupling * slack) / total

    def _conv_attitude(self, ph: Phase, xi, xi_guess):
        """Quaternion states and base-rate variables of a conventional phase."""
        cv, tr = ph.vars, ph.vars.tr
        K = tr.K
        t = tr.node_times([tr.phases[0].duration])  # at the start's duration
        w, wg = {}, {}
        pts = {0.0: (tr.Q, tr.V, *cv.guesses[0.0])}
        pts.update({s: (*cv.samples[s], *cv.guesses[s]) for s in conventional.INTERIOR})
        wv = None
        if self.wheels is not None:
            wv = wheels.add_phase(self.nlp, ph.name, K, tr.h, self.wheels, self.s.torque_margin)
        for key, (q, v, q0, v0) in pts.items():
            sym = ca.SX.sym(f"w{key}", 3, q.shape[1])
            full_q = reactionless.embed(self.q_hold, self.driven, q0.T)
            full_v = reactionless.embed(np.zeros_like(self.q_hold), self.driven, v0.T)
            (A,) = self.robot.reduced_batch(full_q)
            wg[key] = base_rates(A, full_v, self.robot.n, self.robot.nr)[0].T
            self.nlp.var(sym, wg[key] / DEG, -np.inf, np.inf)  # deg/s: O(0.01..1) for IPOPT
            w[key] = sym * DEG
            E = self.nlp.point_at(q, "momentum")
            balance = conventional.balance_rows(E, v, w[key], self.m)
            if wv is not None:
                balance += self.wheels.balance_term(w[key], wv.points[key])
                label = f"{ph.name}: wheel speed"
                wheels.add_rate_rows(self.nlp, self.wheels, w[key], wv.points[key], self.s.rate_margin, label)
            self.nlp.con(balance, label=f"{ph.name}: momentum balance")
        Xi, Xm = ca.SX.sym("xi", 4, K), ca.SX.sym("xim", 4, K - 1)
        xig, xmg = attitude_guess(xi_guess, np.diff(t), wg)
        qs = self.nlp.var(Xi, xig, -1.5, 1.5)
        self.nlp.var(Xm, xmg, -1.5, 1.5)
        self.nlp.con(Xi[:, 0] - xi, linear=True, label=f"{ph.name}: attitude")
        half, lab = tr.h / 2, f"{ph.name}: attitude"
        self.nlp.con(attitude_defects(half, Xi[:, :-1], Xm, w[0.0][:, :-1], w[0.25], w[0.5]), label=lab)
        self.nlp.con(attitude_defects(half, Xm, Xi[:, 1:], w[0.5], w[0.75], w[0.0][:, 1:]), label=lab)
        sq = [ca.sum1(x**2) for x in (w[0.0][:, :-1], w[0.25], w[0.5], w[0.75], w[0.0][:, 1:])]
        rate2 = ca.sum2(tr.simpson(*sq)) / DEG**2
        if not self.s.quarter_points:
            return (Xi, Xm), qs, rate2, xig[:, -1], wv
        q1 = transcription.attitude_midpoints(half, Xi[:, :-1], Xm, w[0.0][:, :-1], w[0.5])
        q3 = transcription.attitude_midpoints(half, Xm, Xi[:, 1:], w[0.5], w[0.0][:, 1:])
        return (Xi, q1, Xm, q3), qs, rate2, xig[:, -1], wv

    def _attitude(self, phases):
        """The attitude cost and, per phase, the slice of its node quaternions (or None) and
        its wheel variables (or None)."""
        s, p = self.s, self.s.peak_norm
        xi, xi_guess = ca.DM([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.0, 1.0])
        rate2, peaks, quat_slices, integrands, wheel_vars = 0, [], [], [], []
        for ph in phases:
            if ph.kind == "rl":  # the attitude holds
                held = 2.0 * xi[:3] / DEG
                peaks.append(held)
                integrands.append(ph.T * ca.sum1(held**p) if p else None)
                quat_slices.append(None)
                wheel_vars.append(None)
                continue
            (Xi, *inner), qs, r2, xi_guess, wv = self._conv_attitude(ph, xi, xi_guess)
            quat_slices.append(qs)
            wheel_vars.append(wv)
            rate2 += r2
            dev_n, *dev_in = (2.0 * X[:3, :] / DEG for X in (Xi, *inner))  # small-angle ZYX [deg]
            peaks.extend([dev_n, *dev_in])
            if p:  # trapezoidal between the samples, one piece per interval
                f_n, inside = ca.sum1(dev_n**p), sum(2 * ca.sum1(d**p) for d in dev_in)
                integrands.append(ph.vars.tr.h / (2 * len(inner) + 2) * (f_n[:, :-1] + inside + f_n[:, 1:]))
            xi = Xi[:, -1]
        total = sum(ph.T for ph in phases)
        eps = ca.SX.sym("eps")
        if p:
            eps, scale = self._lp_mean(phases, integrands, eps, total)
        else:  # minimax: eps bounds every deviation sample
            scale = 1.0
            self.nlp.var(eps, 1.0, 0.0, np.inf)
            allp = ca.horzcat(*peaks)
            self.nlp.con(allp - eps, -np.inf, 0.0, label="attitude objective")
            self.nlp.con(allp + eps, 0.0, np.inf, label="attitude objective")
        cost = s.w_peak * (scale * eps) ** 2 + s.w_rate * rate2 / total + s.w_final * ca.sumsqr(2.0 * xi[:3] / DEG)
        return cost, quat_slices, wheel_vars

    def _lp_mean(self, phases, integrands, eps, total):
        """eps (in units of ``scale`` deg) with eps^p T = int sum dev^p dt, and the scale.

        The scale is the warm start's L_p mean deviation, at least 1 deg: a warm start far
        from reactionless (several degrees) would otherwise give the deviation pieces of
        order deg^p, which IPOPT meets poorly; near 1 deg the NLP is unscaled. One
        variable per conventional interval keeps the rows sparse.
        """
        p = self.s.peak_norm
        nominal = sum(ph.nominal for ph in phases)
        at_guess = [self._value_at_guess(f) for f in integrands]
        start = (sum(float(np.sum(v)) for v in at_guess) / nominal) ** (1.0 / p)
        scale = max(start, 1.0)
        dev_int = 0
        for f, v, ph in zip(integrands, at_guess, phases):
            if ph.kind == "rl":
                dev_int += f / scale**p
                continue
            d = ca.SX.sym("dev_int", 1, f.shape[1])
            self.nlp.var(d, v / scale**p, 0.0, np.inf)
            self.nlp.con(d - f / scale**p, label="attitude objective")
            dev_int += ca.sum2(d)
        self.nlp.var(eps, max(start / scale, 1e-3), 0.0, np.inf)
        self.nlp.con((eps**p * total - dev_int) / nominal, label="attitude objective")
        return eps, scale

    def _value_at_guess(self, expr) -> np.ndarray:
        """Value of an SX expression of the variables added so far at their initial guess."""
        x_now, x0_now = ca.vertcat(*self.nlp.x), np.concatenate(self.nlp.x0)
        return np.array(ca.Function("at_guess", [x_now], [expr])(x0_now))

    # ---------------------------------------------------------- clearance
    def _clearance_points(self, phases):
        """Every clearance point: Q, V (SX (m, N)), H (SX (1, N)) and the guesses of Q, V.

        Every evaluation point of every phase (every other point made IPOPT diverge from
        the warm start on ptp-3phase); H is the time to the next point, 0 at a phase end
        (the next phase starts there).
        """
        Qs, Vs, Hs, qg, vg = [], [], [], [], []
        for ph in phases:
            if ph.kind == "rl":
                v = ph.vars
                Q, V, step = v.Q, v.rates(), v.h
                q0, v0 = ph.guess["q"], np.column_stack([ph.guess["k"][0], np.zeros(self.m)])
            else:
                Q, V, q0, v0 = conventional.points(ph.vars)
                step = ph.vars.tr.h[0] / 4
            H = ca.horzcat(ca.repmat(step, 1, Q.shape[1] - 1), 0)
            Qs.append(Q), Vs.append(V), Hs.append(H), qg.append(q0), vg.append(v0)
        return ca.horzcat(*Qs), ca.horzcat(*Vs), ca.horzcat(*Hs), np.hstack(qg), np.hstack(vg)

    def build(self, intervals, controls=None, start=None) -> Built:
        """The NLP on the mesh ``intervals`` (one count per phase); each call builds a new one.

        ``controls`` (one count per phase, each dividing the phase's ``intervals``; default
        ``intervals``): the control space is that of this coarser mesh, the reactionless
        controls linear and the quintic one polynomial over each of its intervals, while the
        RK4 steps, evaluation points and attitude steps are those of ``intervals``.
        ``start``: a plan with ``phases`` and ``traj`` to start from (default the warm start),
        e.g. a coarser mesh's optimum; the duration bounds stay the warm start's.
        """
        controls = intervals if controls is None else controls
        if any(n % c for n, c in zip(intervals, controls)):
            raise PlannerError(f"[nlp]: control intervals {list(controls)} do not divide the mesh {list(intervals)}")
        self.nlp = NLPProblem(self.functions)
        phases = self._add_phases(intervals, controls, self.ws if start is None else start)
        self._links(phases)
        cost = self._smoothness(phases)
        quat_slices = wheel_vars = (None,) * len(phases)
        if self.s.objective == "attitude":
            att, quat_slices, wheel_vars = self._attitude(phases)
            cost += att
        elif self.s.objective == "energy":
            cost += self.s.w_energy * self._energy(phases)
        else:
            cost += self._motion(phases)
        Q, V, H, qg, vg = self._clearance_points(phases)
        hg = self._value_at_guess(H).ravel()
        relax = self.nlp.param("relax", 0.0)
        rows = self.cl.add_rows(self.nlp, Q, V, H, (qg, vg, hg), relax)
        spacing = max(self._longest_spacing(p, n) for p, n in zip(self.ws.phases, intervals))
        angle_limits.add_rows(self.nlp, Q, H, self.limits, self.alim, self._end_angles(), spacing)
        nlp, bounds, functions = self.nlp.assemble(cost)
        names = tuple(sym.name() for sym, _ in self.nlp.params)
        return Built(
            nlp,
            bounds,
            functions,
            names,
            tuple(phases),
            tuple(quat_slices),
            self.driven,
            self.q_hold,
            rows,
            tuple(self.nlp.labels),
            tuple(wheel_vars),
        )
