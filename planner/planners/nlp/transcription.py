"""Direct transcription of joint trajectories (quintic Hermite collocation).

Scheme and why
--------------
A phase is split into ``N`` equal intervals (``h = T / N``; the duration ``T`` may be a
decision variable). At every mesh node the decision variables are the
angles ``q``, rates ``qdot`` and accelerations ``qddot`` (the controls) of the
transcribed coordinates: the driven joints of a conventional phase, or the fold angle
of a reactionless phase played along its RNS path (:mod:`planner.planners.nlp`). Inside an
interval the trajectory is the quintic Hermite polynomial through the two end nodes'
(q, qdot, qddot): a C2 spline whose jerk is piecewise quadratic. This is
Hermite-Simpson collocation of the chain ``q''' = jerk`` with the state interpolant
raised from cubic to quintic, and it was chosen over the alternatives because:

* the same polynomial is the interpolant used to re-sample the solution at <= 0.01 s
  (:meth:`Transcription.trajectory`): what the NLP constrained is exactly what is
  simulated, with no second interpolation (trapezoidal collocation would need one, and
  multiple shooting would need an integrator inside the NLP, i.e. a much larger graph
  for the exact Hessian);
* the rates and accelerations are node variables, so rest-to-rest conditions, C2
  continuity at phase switches (also between a fold angle and the joints it drives)
  and rate and acceleration limits are bounds or simple rows.

Integrands (objectives) and the base attitude are sampled at s = 0, 1/4, 1/2, 3/4, 1
of every interval: composite Simpson for integrals, Hermite-Simpson defects on the half
intervals for the unit-quaternion attitude state. Two samples per interval are not
enough there: the base rate and the wheel energy are stiff in ``M~_wm qdot`` and an
optimiser hides motion between the samples (seen: re-simulated T_sum 30 times the
NLP's).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from planner.model.attitude import cumulative_product, quat_exp
from planner.model.trajectory import Trajectory


@cache
def _quintic_coefficients() -> np.ndarray:
    """Monomial coefficients C (6, 6): p(s) = sum_i s^i (C @ d)_i for the data
    d = [p(0), p'(0), p''(0), p(1), p'(1), p''(1)] on s in [0, 1]."""
    rows = []
    for s0 in (0.0, 1.0):
        for der in range(3):
            row = np.zeros(6)
            for i in range(der, 6):
                row[i] = np.prod(np.arange(i - der + 1, i + 1)) * s0 ** (i - der)
            rows.append(row)
    # the entries are multiples of 1/2: round off the inversion's last bits so that
    # weights that are exactly zero (s = 0 or 1) stay out of the symbolic graph
    coef = np.round(2.0 * np.linalg.inv(np.array(rows))) / 2.0
    coef.setflags(write=False)
    return coef


def hermite5_weights(s, deriv: int = 0) -> np.ndarray:
    """Weights W (K, 6) of the quintic Hermite interpolant on the unit interval.

    ``d^deriv p / ds^deriv (s_k) = W[k] @ [p0, p0', p0'', p1, p1', p1'']`` with the end
    derivatives taken with respect to ``s`` (for time, scale ``p'`` by ``h`` and ``p''``
    by ``h**2``, and divide the result by ``h**deriv``).

    Parameters
    ----------
    s : array (K,) in [0, 1]
    deriv : 0 to 5
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    powers = np.zeros((len(s), 6))
    for i in range(deriv, 6):
        powers[:, i] = np.prod(np.arange(i - deriv + 1, i + 1)) * s ** (i - deriv)
    return powers @ _quintic_coefficients()


@dataclass(frozen=True)
class PhaseSpec:
    """One phase of a multi-phase transcription.

    name : label (also the record's phase name)
    duration : nominal (or fixed) duration [s]
    intervals : number of mesh intervals
    reactionless : the phase plays a reactionless path (its coordinate is the fold angle)
    duration_bounds : (min, max) [s] to make the duration a decision variable, else None
    """

    name: str
    duration: float
    intervals: int
    reactionless: bool
    duration_bounds: tuple[float, float] | None = None

    def weights(self) -> np.ndarray:
        """Interval lengths as fractions of the phase duration (intervals,): a uniform mesh."""
        return np.full(self.intervals, 1.0 / self.intervals)


class Transcription:
    """Decision variables and interpolant of a multi-phase quintic Hermite transcription.

    All node and midpoint quantities are matrices with one column per node or interval,
    so the robot functions are evaluated with ``Function.map`` (one derivative of the
    per-point function instead of one per point: fast to build, exact Hessian).

    Parameters
    ----------
    phases : list of PhaseSpec, in time order (t starts at 0)
    m : number of driven joints (the variables; other joints are held by the caller)
    sym : ca.MX (default) or ca.SX

    Attributes
    ----------
    Q, V, Acc : (m, K) node angles [rad], rates [rad/s], accelerations [rad/s^2];
        K = sum(intervals) + 1 nodes, shared at phase boundaries
    T : list of phase durations (symbols only where free)
    h : (1, K - 1) interval lengths [s]
    """

    def __init__(self, phases: list[PhaseSpec], m: int, sym=ca.MX):
        self.phases = list(phases)
        self.m = m
        self.K = sum(p.intervals for p in phases) + 1
        self.Q = sym.sym("q", m, self.K)
        self.V = sym.sym("v", m, self.K)
        self.Acc = sym.sym("a", m, self.K)
        self.T = []
        self.free_T = []
        for p in phases:
            if p.duration_bounds is None:
                self.T.append(float(p.duration))
            else:
                var = sym.sym(f"T_{p.name}")
                self.T.append(var)
                self.free_T.append(var)
        self.h = ca.horzcat(*[sym(T) * ca.DM(p.weights()).T for T, p in zip(self.T, phases)])

    # ------------------------------------------------------------ variables
    @property
    def x(self):
        """All transcription variables as one column: [vec(Q), vec(V), vec(A), free durations]."""
        return ca.vertcat(ca.vec(self.Q), ca.vec(self.V), ca.vec(self.Acc), *self.free_T)

    def unpack(self, xval) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Node arrays q, v, a (K, m) and the phase durations (P,) from a value of :attr:`x`."""
        xval = np.asarray(xval, dtype=float).ravel()
        size = self.m * self.K
        q, v, a = (xval[i * size : (i + 1) * size].reshape(self.K, self.m) for i in range(3))
        rest = iter(xval[3 * size :])
        durations = np.array([p.duration if p.duration_bounds is None else next(rest) for p in self.phases])
        return q, v, a, durations

    def duration_bounds(self) -> tuple[list[float], list[float]]:
        """Bounds of the free durations (in :attr:`x` order)."""
        lo = [p.duration_bounds[0] for p in self.phases if p.duration_bounds is not None]
        hi = [p.duration_bounds[1] for p in self.phases if p.duration_bounds is not None]
        return lo, hi

    # ---------------------------------------------------------- interpolant
    def at(self, s: float, deriv: int = 0):
        """(m, K - 1): the ``deriv``-th time derivative at local ``s`` of every interval."""
        out = self.local(s, deriv)
        return out / ca.repmat(self.h, self.m, 1) ** deriv if deriv else out

    def local(self, s: float, deriv: int = 0):
        """(m, K - 1): the ``deriv``-th derivative with respect to the local ``s`` (0..5) of every interval."""
        w = hermite5_weights([s], deriv)[0]
        hm = ca.repmat(self.h, self.m, 1)
        data = [self.Q[:, :-1], hm * self.V[:, :-1], hm**2 * self.Acc[:, :-1], self.Q[:, 1:]]
        data += [hm * self.V[:, 1:], hm**2 * self.Acc[:, 1:]]
        return sum(float(wi) * d for wi, d in zip(w, data) if wi != 0.0)

    def tie_pieces(self, ratio: int):
        """Rows (m, 3 J) that are zero where every ``ratio`` consecutive intervals of each phase
        are one quintic: at each of the J nodes inside such a piece, (q, H qdot, H^2 qddot)
        equal the piece's quintic Hermite interpolant between its end nodes (H the piece's
        length): the pieces' quintics then are that one quintic's restrictions. The values,
        not matched higher derivatives, keep the rows' coefficients O(1)."""
        rows, start = [], 0
        for p in self.phases:
            if p.intervals % ratio:
                raise ValueError(f"phase {p.name!r}: {p.intervals} intervals are not a multiple of {ratio}")
            H = ratio * ca.repmat(self.h[:, start], self.m, 1)  # a phase's intervals are equal
            for a in range(start, start + p.intervals, ratio):
                b = a + ratio
                ends = [self.Q[:, a], H * self.V[:, a], H**2 * self.Acc[:, a]]
                ends += [self.Q[:, b], H * self.V[:, b], H**2 * self.Acc[:, b]]
                for j in range(a + 1, b):
                    node = (self.Q[:, j], H * self.V[:, j], H**2 * self.Acc[:, j])
                    for deriv, value in enumerate(node):
                        w = hermite5_weights([(j - a) / ratio], deriv)[0]
                        rows.append(value - sum(float(wi) * e for wi, e in zip(w, ends) if wi != 0.0))
            start += p.intervals
        return ca.horzcat(*rows)

    def simpson(self, f0, f25, f50, f75, f1):
        """Composite Simpson on the half intervals: integrals (rows, K - 1) per interval.

        Arguments are integrand rows at s = 0, 1/4, 1/2, 3/4 and 1 of every interval.
        """
        return self.h / 12 * (f0 + 4 * f25 + 2 * f50 + 4 * f75 + f1)

    # -------------------------------------------------------------- numerics
    def node_times(self, durations) -> np.ndarray:
        """Node times (K,) [s] for phase durations (P,)."""
        t = [0.0]
        for p, d in zip(self.phases, durations):
            t.extend(t[-1] + d * np.cumsum(p.weights()))
        return np.array(t)

    def trajectory(self, xval, embed: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]) -> Trajectory:
        """The solution's own quintic interpolant as a :class:`planner.model.trajectory.Trajectory`.

        ``embed(qa (K, m), va (K, m)) -> (q (K, n), qdot (K, n))`` puts the driven joints
        into the full arm vector.
        """
        q, v, a, durations = self.unpack(xval)
        t = self.node_times(durations)
        h = np.diff(t)

        def sampler(ts):
            idx = np.clip(np.searchsorted(t, ts, side="right") - 1, 0, len(h) - 1)
            hk = h[idx][:, None]
            s = np.clip((ts - t[idx]) / h[idx], 0.0, 1.0)
            pos = np.zeros((len(ts), self.m))
            vel = np.zeros_like(pos)
            data = (q[idx], hk * v[idx], hk**2 * a[idx], q[idx + 1], hk * v[idx + 1], hk**2 * a[idx + 1])
            for deriv, out in ((0, pos), (1, vel)):
                w = hermite5_weights(s, deriv)
                for c in range(6):
                    out += w[:, c : c + 1] * data[c]
            return embed(pos, vel / hk)

        return Trajectory(float(t[0]), float(t[-1]), sampler)


def quat_rate(xi, omega):
    """Quaternion derivative 0.5 xi * [omega, 0] (body rates), [x, y, z, w] order, column-wise (4, N)."""
    x, y, z, w = xi[0, :], xi[1, :], xi[2, :], xi[3, :]
    wx, wy, wz = omega[0, :], omega[1, :], omega[2, :]
    return 0.5 * ca.vertcat(
        w * wx + y * wz - z * wy,
        w * wy - x * wz + z * wx,
        w * wz + x * wy - y * wx,
        -x * wx - y * wy - z * wz,
    )


def attitude_defects(h, xi0, xi1, omega0, omega_mid, omega1):
    """Hermite-Simpson defects (4, N) of the base quaternion over N steps of lengths ``h`` (1, N).

    Parameters
    ----------
    h : (1, N) step lengths [s]
    xi0, xi1 : (4, N) quaternions [x, y, z, w] at the start and end of each step
    omega0, omega_mid, omega1 : (3, N) base rates at the start, middle and end [rad/s]
    """
    f0, f1 = quat_rate(xi0, omega0), quat_rate(xi1, omega1)
    h4 = ca.repmat(h, 4, 1)
    fm = quat_rate(_hermite_middle(h4, xi0, xi1, f0, f1), omega_mid)
    return xi1 - xi0 - h4 / 6 * (f0 + 4 * fm + f1)


def attitude_midpoints(h, xi0, xi1, omega0, omega1):
    """The base quaternions (4, N) half-way through N steps: the cubic Hermite interpolant
    of :func:`attitude_defects` at the middle of each step (arguments as there)."""
    return _hermite_middle(ca.repmat(h, 4, 1), xi0, xi1, quat_rate(xi0, omega0), quat_rate(xi1, omega1))


def _hermite_middle(h4, x0, x1, f0, f1):
    """The cubic Hermite interpolant of end values x0, x1 and slopes f0, f1 at the middle."""
    return 0.5 * (x0 + x1) + h4 / 8 * (f0 - f1)


GUESS_STEP = 1e-4  # [s] of the warm start's differences for qddot


def sample_guess(traj, cols, window: tuple[float, float] | None = None):
    """Warm start q, qdot, qddot (len(cols), len(t)) at times t.

    qddot by central differences, clipped at the trajectory's ends; with ``window``
    (t0, t1), by second-order one-sided differences, the mean of both sides inside the
    window and the inner side at its ends: exact to O(step^2) also where the jerk jumps
    (a quintic spline's nodes) or the acceleration does (a phase switch).
    """
    e = GUESS_STEP

    def guess(t):
        q, v = traj.sample(t)
        if window is None:
            ta, tb = np.minimum(t + e, traj.t1), np.maximum(t - e, traj.t0)
            a = (traj.sample(ta)[1] - traj.sample(tb)[1]) / (ta - tb)[:, None]
        else:
            fwd, bwd = (
                (-3.0 * v + 4.0 * traj.sample(t + 1 * d)[1] - traj.sample(t + 2 * d)[1]) / (2 * d) for d in (e, -e)
            )
            start, end = (t - 2 * e < window[0])[:, None], (t + 2 * e > window[1])[:, None]
            a = np.where(start, fwd, np.where(end, bwd, (fwd + bwd) / 2))
        return q[:, cols].T, v[:, cols].T, a[:, cols].T

    return guess


def attitude_guess(xi0: np.ndarray, h: np.ndarray, wg: dict) -> tuple[np.ndarray, np.ndarray]:
    """Node and midpoint quaternions (4, K), (4, K - 1) of the warm start: half steps at the quarter-point rates."""
    steps = np.empty((2 * len(h), 4))
    steps[0::2] = quat_exp((wg[0.25] * h / 2).T)
    steps[1::2] = quat_exp((wg[0.75] * h / 2).T)
    quats = cumulative_product(xi0, steps)
    return quats[0::2].T, quats[1::2].T
