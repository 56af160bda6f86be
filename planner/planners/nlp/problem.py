"""An SX NLP around one compiled robot function, with exact derivatives, and its IPOPT solve.

:class:`NLPProblem` collects variables, constraints and parameters as CasADi SX; where
the NLP needs the robot (a momentum balance, an energy) at points it gets placeholders,
and :meth:`NLPProblem.assemble` wires the compiled :class:`PointFunctions` in: the NLP's
gradient, constraint Jacobian and Hessian of the Lagrangian are built from the SX part
and the compiled first and second derivatives (exact, not approximated).
:func:`planner.planners.nlp.solver.solve_nlp` runs IPOPT on it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.codegen import compiled_function_sets
from planner.planners.nlp.pointmaps import derivative_functions


@dataclass(frozen=True)
class PointFunctions:
    """The robot at one evaluation point, compiled: u -> y with its first and second derivatives.

    attitude: u = (q, qdot, omega_b) (2m + 3,), y = (M~_w omega_b + M~_wm qdot) / 100 (3,):
        the momentum balance, zero exactly when omega_b [rad/s] is the base rate. The
        base rate is a variable of the NLP defined by it: a few products per point
        instead of a symbolic 3x3 solve.
    energy: u = (q, qdot) (2m,), y = qdot^T (Lambda_m + Lambda_r) qdot / 2000 (1,) [kJ]:
        the kinetic energy with the wheels holding the base (eq. 15).

    torque: u = (q, qdot, qddot) (3m,), y = tau / 100 (n,) [hN m]: the arm's joint
        torques (:func:`planner.model.momentum.free_floating_torque`), without curvature.

    value : u -> y; jacobian : u -> dy/du (k, nu); hessian : (u, mu (k,)) -> sum_i mu_i
    d2 y_i / du2 (nu, nu), or None: the NLP's Hessian of the Lagrangian then leaves this
    function's curvature out (its rows enter through their exact Jacobian only), for a
    function whose second derivatives cost more to compile and evaluate than the Newton
    steps they sharpen. Compiled to C together (:func:`planner.model.codegen.compiled_functions`).
    """

    value: ca.Function
    jacobian: ca.Function
    hessian: ca.Function | None

    @property
    def nu(self) -> int:
        return self.value.size1_in(0)

    @property
    def size(self) -> int:
        return self.value.size1_out(0)


def _derivatives(f: ca.Function) -> list[ca.Function]:
    """Jacobian and weighted Hessian of a point function (compiled beside it), and
    CasADi's own Jacobian (as in :func:`_first_derivative`)."""
    jac, lookup = _first_derivative(f)
    sym = ca.MX if f.is_a("MXFunction") else ca.SX
    uu = sym.sym("u", f.size1_in(0))
    mu = sym.sym("mu", f.size1_out(0))
    hess = ca.Function(f"{f.name()}_hess", [uu, mu], [ca.hessian(ca.dot(mu, f(uu)), uu)[0]])
    return [jac, hess, lookup]


def _first_derivative(f: ca.Function) -> list[ca.Function]:
    """The Jacobian of a point function, and CasADi's own (:func:`casadi_jacobian`); alone
    for a function whose curvature the NLP leaves out."""
    sym = ca.MX if f.is_a("MXFunction") else ca.SX
    uu = sym.sym("u", f.size1_in(0))
    jac = ca.Function(f"{f.name()}_jac", [uu], [ca.jacobian(f(uu), uu)])
    return [jac, casadi_jacobian(f, jac)]


def casadi_jacobian(f: ca.Function, jac: ca.Function) -> ca.Function:
    """``jac_<name>``, the Jacobian CasADi looks up in a compiled library to differentiate
    ``f`` inside an MX graph (nlpsol builds a gradient function from the NLP's f and g,
    which the solve does not use): a call of ``jac`` (u -> df/du), so that the library
    holds the Jacobian's code once instead of a second copy by ``f.jacobian()`` (the
    torque library: 9.1 MB of C instead of 4.8).

    Falls back to ``f.jacobian()`` where the two Jacobians' sparsities differ.
    """
    own = f.jacobian()
    if own.sparsity_out(0) != jac.sparsity_out(0):
        return own
    u, y = ca.MX.sym("u", f.sparsity_in(0)), ca.MX.sym("y", f.sparsity_out(0))
    return ca.Function(own.name(), [u, y], [jac(u)], own.name_in(), own.name_out())


def symbolic_point(value: ca.Function) -> PointFunctions:
    """``value`` with the same exact derivatives as :func:`compile_point`, not compiled
    (CasADi's virtual machine evaluates them: for checks, where compiling costs more than
    the evaluations)."""
    return PointFunctions(value, *_derivatives(value)[:2])


@dataclass(frozen=True)
class PointSpec:
    """A point function to compile: its value (one input u, one output y; SX, or MX of SX
    functions), the C compiler's flags and whether its curvature enters the NLP's
    Hessian (False: the first derivative only, see :class:`PointFunctions`)."""

    value: ca.Function
    flags: tuple[str, ...] = ("-O1",)
    curvature: bool = True


def compile_points(specs: dict) -> dict:
    """Each :class:`PointSpec` of ``specs`` (by name) with its exact derivatives, compiled
    and cached: {name: PointFunctions}. The libraries not cached yet compile at once."""
    requests = [(sp.value, _derivatives if sp.curvature else _first_derivative, sp.flags) for sp in specs.values()]
    compiled = compiled_function_sets(requests)
    return {
        name: PointFunctions(*funs[:3]) if sp.curvature else PointFunctions(*funs[:2], None)
        for (name, sp), funs in zip(specs.items(), compiled)
    }


def compile_point(value: ca.Function, flags: tuple[str, ...] = ("-O1",), curvature: bool = True) -> PointFunctions:
    """One point function compiled as :func:`compile_points` does (see :class:`PointSpec`)."""
    return compile_points({"point": PointSpec(value, flags, curvature)})["point"]


@dataclass
class NLPProblem:
    """The NLP being assembled: variables with bounds, constraints with bounds, cost.

    Everything is SX except the robot: where the NLP needs a point function at inputs
    u (nu, N) it gets SX placeholders (:meth:`point_at`), and :meth:`assemble` puts the
    compiled functions of each :class:`PointFunctions` in between (see there).

    pfs : the point functions by name (one, or a dict when the NLP needs several)
    """

    pfs: dict
    calls: list = field(default_factory=list)
    nonlinear: list = field(default_factory=list)
    params: list = field(default_factory=list)
    x: list = field(default_factory=list)
    x0: list = field(default_factory=list)
    lbx: list = field(default_factory=list)
    ubx: list = field(default_factory=list)
    g: list = field(default_factory=list)
    lbg: list = field(default_factory=list)
    ubg: list = field(default_factory=list)
    labels: list = field(default_factory=list)
    size: int = 0

    def __post_init__(self):
        if isinstance(self.pfs, PointFunctions):
            self.pfs = {"point": self.pfs}

    def var(self, sym, x0, lo, hi) -> slice:
        """Add the decision variables ``sym`` (SX symbol, any shape).

        ``x0``, ``lo``, ``hi`` are broadcast to ``sym``'s shape. Returns the slice of the
        NLP's x that holds ``vec(sym)``.
        """
        self.x.append(ca.vec(sym))
        for arr, val in ((self.x0, x0), (self.lbx, lo), (self.ubx, hi)):
            # values shaped like ``sym``, flattened column-major as ca.vec does
            arr.append(np.broadcast_to(np.asarray(val, dtype=float), sym.shape).ravel(order="F"))
        self.size += sym.numel()
        return slice(self.size - sym.numel(), self.size)

    def con(self, expr, lo=0.0, hi=0.0, linear: bool = False, label: str = ""):
        """Constraint ``lo <= expr <= hi`` (SX of the variables, parameters and point values).

        ``label`` names the rows in a solver failure's report (:func:`planner.planners.nlp.failure.worst_violation`).

        Bounds broadcast to ``expr``'s shape (column-major). ``linear`` is the caller's
        promise that the rows are linear in x and hold no point values: they are left out
        of the Hessian of the Lagrangian, whose symbolic derivation and evaluation they
        would only slow down (tests/test_nlp.py checks the Hessian by finite differences).
        """
        expr = ca.SX(expr)
        self.nonlinear.extend([not linear] * expr.numel())
        self.labels.extend([label] * expr.numel())
        self.g.append(ca.vec(expr))
        for arr, val in ((self.lbg, lo), (self.ubg, hi)):
            arr.append(np.broadcast_to(np.asarray(val, dtype=float), expr.shape).ravel(order="F"))

    def param(self, name: str, value: float):
        """A scalar NLP parameter: the solver takes its value, so that one build serves several solves."""
        sym = ca.SX.sym(name)
        self.params.append((sym, float(value)))
        return sym

    def point_at(self, u, kind: str | None = None):
        """SX placeholders (k, N) for point function ``kind``'s values at the inputs ``u`` (nu, N).

        ``u`` is an SX expression of the variables (and parameters), one column per point;
        ``kind`` may be left out when the NLP has one point function.
        """
        kind = kind if kind is not None else next(iter(self.pfs))
        values = ca.SX.sym(f"y{len(self.calls)}", self.pfs[kind].size, u.shape[1])
        self.calls.append((kind, u, values))
        return values

    def assemble(self, f) -> tuple[dict, dict, dict]:
        """The NLP with cost ``f`` (SX scalar) and its derivative functions.

        Returns ``(nlp, bounds, functions)``: the ``nlpsol`` problem dict (MX x, p, f,
        g), the solver arguments (x0, lbx, ubx, lbg, ubg, p) and the ``grad_f``, ``jac_g``
        and ``hess_lag`` Functions to pass as ``nlpsol`` options. The three share each
        point function's last values and Jacobians (:mod:`planner.planners.nlp.pointmaps`),
        which they hold.

        With placeholders E for the point function's values at the inputs z = Z(x), the
        NLP is f(x, E(Z(x))), g(x, E(Z(x))). Its exact derivatives at x come from the
        surrogate E~(x) = F + J (Z(x) - z), which matches E's value and Jacobian at x,
        plus, for the Hessian of the Lagrangian, 1/2 (Z(x) - z)^T W (Z(x) - z) per point
        with W = sum_i mu_i d2 E_i / dz2 and mu = dL/dE: CasADi differentiates the SX
        surrogate symbolically; F, J and W are evaluated by the compiled functions.
        (Left to CasADi's AD, the same NLP as one MX graph evaluates its Hessian ~20x
        slower, and as one SX graph with the robot inlined takes ~20 s to build.)
        """
        x, g = ca.vertcat(*self.x), ca.vertcat(*self.g)
        p = ca.vertcat(*[sym for sym, _ in self.params])
        bounds = {k: np.concatenate([*getattr(self, k), np.zeros(0)]) for k in ("x0", "lbx", "ubx", "lbg", "ubg")}
        bounds["p"] = np.array([val for _, val in self.params])
        check_bounds(bounds, self.labels)
        if not self.calls:
            return {"x": x, "p": p, "f": f, "g": g}, bounds, {}
        groups = [_Group.of(kind, self.pfs[kind], [c for c in self.calls if c[0] == kind]) for kind in self.pfs]
        groups = [gr for gr in groups if gr is not None]
        E = ca.vertcat(*[ca.vec(gr.E) for gr in groups])
        tilde = ca.vertcat(*[ca.vec(gr.tilde()) for gr in groups])
        fs_all = ca.vertcat(*[ca.vec(gr.fs) for gr in groups])
        f_t, g_t = (ca.substitute(expr, E, tilde) for expr in (f, g))
        nl = [i for i, flag in enumerate(self.nonlinear) if flag]
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
        lag = lam_f * f_t + ca.dot(lam_g[nl], g_t[nl])
        f_e, g_e = ca.substitute(f, E, fs_all), ca.substitute(g, E, fs_all)  # the NLP at the computed values
        lag_e = lam_f * f_e + ca.dot(lam_g[nl], g_e[nl])
        curved = [gr for gr in groups if gr.pf.hessian is not None]
        quad = sum((gr.quadratic(x, p) for gr in curved), ca.SX(x.shape[0], x.shape[0]))
        hess = ca.triu(ca.hessian(lag, x)[0] + quad)
        fsyms = [gr.fs for gr in groups]
        dsyms = [s for gr in groups for s in (gr.zs, gr.fs, gr.js)]
        wsyms = [gr.ws for gr in curved]
        # the cost needs few point functions (the energy, none for the attitude): its
        # value and gradient evaluate only those (IPOPT calls the gradient twice an iteration)
        in_f = [ca.depends_on(f, ca.vec(gr.E)) for gr in groups]
        fsyms_f = [gr.fs for gr, used in zip(groups, in_f) if used]
        dsyms_f = [s for gr, used in zip(groups, in_f) if used for s in (gr.zs, gr.fs, gr.js)]
        points = ca.Function("points", [x, p], [gr.Z for gr in groups])
        rest = ca.Function("nlp_rest", [x, p, *fsyms], [g_e])
        cost_s = ca.Function("cost_s", [x, p, *fsyms_f], [f_e])
        grad_s = ca.Function("grad_s", [x, p, *dsyms_f], [ca.gradient(f_t, x)])
        jac = ca.jacobian(g_t, x)
        jac_s = ca.Function("jac_s", [x, p, *dsyms], [jac])
        mus = [ca.jacobian(lag_e, ca.vec(gr.fs)).reshape(gr.fs.shape) for gr in curved]
        mu_s = ca.Function("mu_s", [x, p, *fsyms, lam_f, lam_g], mus)
        hess_s = ca.Function("hess_s", [x, p, *dsyms, *wsyms, lam_f, lam_g], [hess])

        sx = {"points": points, "rest": rest, "cost": cost_s, "grad": grad_s, "jac": jac_s, "mu": mu_s, "hess": hess_s}
        nlp, functions = derivative_functions(groups, sx, in_f)
        return nlp, bounds, functions


def check_bounds(bounds: dict, labels) -> None:
    """Refuse bounds IPOPT cannot take, naming the first bad row (by its label) or variable:
    a NaN start or bound, a lower bound of +inf or an upper one of -inf, lower > upper.
    ``bounds``: x0, lbx, ubx, lbg, ubg (numpy); ``labels``: one per row."""
    for kind, lo, hi, names in (("variable", "lbx", "ubx", None), ("row", "lbg", "ubg", labels)):
        lo, hi = bounds[lo], bounds[hi]
        bad = np.isnan(lo) | np.isnan(hi) | (lo == np.inf) | (hi == -np.inf) | (lo > hi)
        if kind == "variable":
            bad |= np.isnan(bounds["x0"])
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            what = f"row {i} ('{names[i]}')" if names is not None and names[i] else f"{kind} {i}"
            raise PlannerError(
                f"the NLP's {what} has bounds [{lo[i]:g}, {hi[i]:g}]: a limit it is built from is missing or "
                "not finite; give it in the problem's [limits]"
            )


@dataclass(frozen=True)
class _Group:
    """The calls of one point function: inputs Z (nu, N), placeholders E (k, N) and the
    symbols the compiled values stand in for (z, F, J, W per point)."""

    pf: PointFunctions
    Z: ca.SX
    E: ca.SX
    zs: ca.SX
    fs: ca.SX
    js: ca.SX
    w_blocks: tuple

    @classmethod
    def of(cls, kind: str, pf: PointFunctions, calls: list):
        if not calls:
            return None
        Z = ca.horzcat(*[u for _, u, _ in calls])
        E = ca.horzcat(*[e for _, _, e in calls])
        m, nf, npts = pf.nu, pf.size, Z.shape[1]
        # per-point Hessian blocks with the point function's own sparsity (the balance is
        # bilinear: no rate-rate blocks), as the compiled function returns them
        w_blocks = ()
        if pf.hessian is not None:
            w_blocks = tuple(ca.SX.sym(f"W{kind}{k}", pf.hessian.sparsity_out(0)) for k in range(npts))
        return cls(
            pf,
            Z,
            E,
            ca.SX.sym(f"z{kind}", m, npts),
            ca.SX.sym(f"F{kind}", nf, npts),
            ca.SX.sym(f"J{kind}", nf, m * npts),
            w_blocks,
        )

    @property
    def npts(self) -> int:
        return self.Z.shape[1]

    @property
    def ws(self):
        return ca.horzcat(*self.w_blocks)

    def tilde(self):
        """The surrogate F + J (Z(x) - z) of the values, column per point."""
        m, dz = self.pf.nu, self.Z - self.zs
        return ca.horzcat(*[self.fs[:, k] + self.js[:, k * m : (k + 1) * m] @ dz[:, k] for k in range(self.npts)])

    def quadratic(self, x, p):
        """The W term of the Hessian: d2/dx2 of sum_k (Z_k - z_k)^T W_k (Z_k - z_k) / 2."""
        if ca.is_linear(ca.vec(self.Z), x) and not ca.depends_on(ca.vec(self.Z), p):
            # points linear in x with constant coefficients: the W term is J_Z^T W J_Z, no AD
            jz = ca.evalf(ca.jacobian(ca.vec(self.Z), x))
            return ca.mtimes([jz.T, ca.diagcat(*self.w_blocks), jz])
        dz = self.Z - self.zs
        return ca.hessian(sum(ca.bilin(self.w_blocks[k], dz[:, k], dz[:, k]) for k in range(self.npts)) / 2, x)[0]
