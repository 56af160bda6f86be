"""A 1-D reactionless path as a polynomial of the fold angle (for the NLP planners).

The reaction null space of the positioning subchain is one-dimensional (4 joints, 3
momentum rows), so through every configuration there is exactly one reactionless path
(eqs. 10-11), and along it every joint is a smooth function of the fold (elbow) angle
theta wherever n_fold != 0. :func:`fit_curve` fits that function, per joint, with a
Chebyshev series to the geometric trace of :func:`planner.controllers.fold_path`
(RK4 in theta, step <= 0.05 deg) and checks the fit where it matters: the tangent
dq/dtheta of the *fitted* polynomial must lie in the null space of M~_wm at the fitted
configuration, to ``tol`` relative, at every trace node and between them.

Any timing theta(t) along the curve is then reactionless by construction:
qdot = q'(theta) theta_dot, so M~_wm qdot = theta_dot M~_wm q'(theta) = 0 up to the fit's
residual. The NLP planners use this to make the reactionless phases one-dimensional:
their decision variables are the fold angle's trajectory and the switch angle, not the
joints under an equality constraint.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.polynomial import chebyshev as C

from ..errors import PlannerError
from ..momentum import held_base_inertia
from ..rns import relative_residual


@dataclass(frozen=True)
class Chebyshev:
    """A vector-valued Chebyshev series y(theta) (k,) on ``domain`` = (a, b).

    coef : (k, degree + 1) coefficients in the scaled variable x = (2 theta - a - b) / (b - a)
    """

    domain: tuple[float, float]
    coef: np.ndarray

    @property
    def degree(self) -> int:
        return self.coef.shape[1] - 1

    def _x(self, theta):
        a, b = self.domain
        return (2.0 * theta - (a + b)) / (b - a), 2.0 / (b - a)

    def _coef(self, row: int, deriv: int) -> np.ndarray:
        return C.chebder(self.coef[row], deriv) if deriv else self.coef[row]

    def evaluate(self, theta, deriv: int = 0) -> np.ndarray:
        """d^deriv y / dtheta^deriv at ``theta`` (N,): (N, k)."""
        x, scale = self._x(np.atleast_1d(np.asarray(theta, dtype=float)))
        return np.stack([C.chebval(x, self._coef(r, deriv)) for r in range(len(self.coef))], axis=1) * scale**deriv

    def symbolic(self, theta, deriv: int = 0) -> list:
        """The k rows of d^deriv y / dtheta^deriv at a scalar CasADi ``theta`` (Clenshaw recurrence)."""
        x, scale = self._x(theta)
        return [_clenshaw(x, self._coef(r, deriv)) * scale**deriv for r in range(len(self.coef))]

    def truncated(self, tol: float) -> Chebyshev:
        """The shortest leading part whose dropped coefficients sum (per row) to <= ``tol``.

        That sum bounds the truncation error of y on the domain; derivatives lose more
        (the caller bounds what it needs on the truncated series' own values).
        """
        tail = np.cumsum(np.abs(self.coef[:, ::-1]), axis=1)[:, ::-1]  # tail[:, d] = sum_{i >= d} |c_i|
        keep = max(2, int(np.max(np.argmax(np.c_[tail, np.zeros(len(tail))] <= tol, axis=1))))
        return Chebyshev(self.domain, self.coef[:, :keep].copy())


def _clenshaw(x, c):
    b1, b2 = 0.0, 0.0
    for ck in c[:0:-1]:
        b1, b2 = 2.0 * x * b1 - b2 + float(ck), b1
    return x * b1 - b2 + float(c[0])


def fit_chebyshev(theta: np.ndarray, values: np.ndarray, degree: int, domain=None) -> Chebyshev:
    """Least-squares Chebyshev fit of ``values`` (K, k) at ``theta`` (K,) on ``domain`` (default: first and last theta)."""
    domain = (float(theta[0]), float(theta[-1])) if domain is None else tuple(float(d) for d in domain)
    a, b = domain
    x = (2.0 * theta - (a + b)) / (b - a)
    return Chebyshev(domain, np.atleast_2d(C.chebfit(x, values, degree).T))  # one least-squares solve, all rows


@dataclass(frozen=True)
class RNSCurve:
    """q(theta): the arm configuration (n,) along a reactionless path [rad].

    fold : arm index of the fold joint (q[fold] = theta exactly)
    joints : arm indices of the fitted joints (the positioning subchain minus the fold)
    frozen : (n,) values of the joints the path does not move
    series : the fitted joints as a Chebyshev series on ``(theta_origin, theta_end)``:
        the trace runs from the configuration it was traced from (q_i, q_f) to the
        reachable end
    residual : largest relative reactionless residual of the fitted tangent (check grid)
    position_error : largest |q_fit - q_trace| over the trace nodes [rad]
    """

    fold: int
    joints: tuple[int, ...]
    frozen: np.ndarray
    series: Chebyshev
    residual: float
    position_error: float

    @property
    def domain(self) -> tuple[float, float]:
        return self.series.domain

    @property
    def lower(self) -> float:
        return min(self.domain)

    @property
    def upper(self) -> float:
        return max(self.domain)

    def evaluate(self, theta, deriv: int = 0) -> np.ndarray:
        """d^deriv q / dtheta^deriv at ``theta`` (N,): (N, n)."""
        theta = np.atleast_1d(np.asarray(theta, dtype=float))
        out = np.zeros((len(theta), len(self.frozen)))
        if deriv == 0:
            out[:] = self.frozen
            out[:, self.fold] = theta
        elif deriv == 1:
            out[:, self.fold] = 1.0
        out[:, list(self.joints)] = self.series.evaluate(theta, deriv)
        return out

    def symbolic(self, theta, deriv: int = 0, series: Chebyshev | None = None):
        """CasADi column (n,) of d^deriv q / dtheta^deriv at a scalar ``theta``.

        ``series`` replaces the fitted series (e.g. by :meth:`Chebyshev.truncated`).
        """
        fitted = dict(zip(self.joints, (series or self.series).symbolic(theta, deriv)))
        rows = []
        for j in range(len(self.frozen)):
            if j in fitted:
                rows.append(fitted[j])
            elif j == self.fold:
                rows.append(theta if deriv == 0 else (1.0 if deriv == 1 else 0.0))
            else:
                rows.append(float(self.frozen[j]) if deriv == 0 else 0.0)
        return ca.vertcat(*rows)

    def energy_rate(self, robot, driven, tol: float = 1e-9, points: int = 400) -> Chebyshev:
        """gamma(theta) [kJ / (rad/s)^2]: the kinetic energy with the wheels holding the base is
        gamma(theta) theta_dot^2 along the curve (eq. 15), as a Chebyshev series (1 row).

        gamma = q'^T (Lambda_m + Lambda_r) q' / 2000 over the ``driven`` joints (the NLP's
        energy integrand, :func:`planner.momentum.held_base_inertia`), evaluated at
        ``points`` Chebyshev points and fitted to ``tol`` relative; raises PlannerError if
        degree 60 does not reach it.
        """
        a, b = self.domain
        theta = 0.5 * (a + b) + 0.5 * (b - a) * np.cos(np.pi * (np.arange(points) + 0.5) / points)
        q, dq = self.evaluate(theta), self.evaluate(theta, 1)[:, driven]
        (A,) = robot.reduced_batch(q)
        lam = held_base_inertia(A, robot.n, robot.nr)[:, driven][:, :, driven]
        gamma = 0.5e-3 * np.einsum("ki,kij,kj->k", dq, lam, dq)[:, None]
        scale = np.abs(gamma).max()
        for degree in (8, 12, 18, 27, 40, 60):
            fit = fit_chebyshev(theta, gamma, degree, self.domain)
            error = np.abs(fit.evaluate(theta) - gamma).max()
            if error <= tol * scale:
                return fit
        raise PlannerError(
            f"reactionless path: the energy rate along it needs a Chebyshev degree > 60 "
            f"(relative error {error / scale:.1e} > {tol:.0e})"
        )


def fit_curve(robot, fold: int, trace_q: np.ndarray, tol: float = 1e-9, max_degree: int = 90) -> RNSCurve:
    """Fit the reactionless path through the trace ``trace_q`` (K, n) of a fold motion.

    Parameters
    ----------
    robot : the Robot the trace belongs to
    fold : arm index of the fold joint; its angle in the trace must be strictly monotone
        (the pre-trace steps in it)
    trace_q : (K, n) configurations along the path [rad]
    tol : relative reactionless residual the fit must meet
    max_degree : highest Chebyshev degree tried (and at most K - 1)

    Returns
    -------
    RNSCurve. The degree grows from 12 by factors of 1.5 until the fitted tangent's
    relative residual ``|M~_wm q'| / (|M~_wm|_2 |q'|)`` is below ``tol`` on the trace
    nodes and the midpoints between them; PlannerError if the highest degree does not
    reach it.
    """
    trace_q = np.asarray(trace_q, dtype=float)
    theta = trace_q[:, fold]
    if len(theta) < 8:
        raise PlannerError(f"reactionless path: the fold-angle trace has {len(theta)} nodes, need >= 8")
    if np.any(np.diff(theta) * np.sign(theta[-1] - theta[0]) <= 0):
        raise PlannerError("reactionless path: the fold angle of the trace is not strictly monotone")
    moving = np.flatnonzero(np.ptp(trace_q, axis=0) > 1e-12)
    joints = tuple(int(j) for j in moving if j != fold)
    check = np.sort(np.r_[theta, 0.5 * (theta[:-1] + theta[1:])])
    cap = min(max_degree, len(theta) - 1)  # least squares needs more nodes than coefficients
    degrees = []
    while not degrees or degrees[-1] < cap:
        degrees.append(min(cap, 12 if not degrees else degrees[-1] * 3 // 2))
    last = None
    for degree in degrees:
        series = fit_chebyshev(theta, trace_q[:, joints], degree)
        # the residual check costs a momentum evaluation per check point: only once the
        # series has converged far enough to pass it, and always at the last degree
        if np.abs(series.coef[:, -3:]).max() >= 1e-3 * tol and degree < cap:
            continue
        curve = RNSCurve(fold, joints, trace_q[0].copy(), series, 0.0, 0.0)
        _, mwm = robot.momentum_batch(curve.evaluate(check))
        res = float(relative_residual(mwm, curve.evaluate(check, 1)).max())
        err = float(np.abs(curve.evaluate(theta) - trace_q).max())
        last = RNSCurve(fold, joints, trace_q[0].copy(), series, res, err)
        if res < tol:
            return last
    raise PlannerError(
        f"reactionless path: a Chebyshev fit of degree {cap} leaves a residual of {last.residual:.2e} "
        f"(> {tol:.0e}); trace it with a smaller rns.trace_step_deg"
    )
