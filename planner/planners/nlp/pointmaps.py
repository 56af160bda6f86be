"""How the NLP evaluates its compiled point functions: once per input.

IPOPT asks for the constraint Jacobian and then for the Hessian of the Lagrangian at the
same iterate, and both need every point function's values and Jacobians there
(:meth:`planner.planners.nlp.problem.NLPProblem.assemble`). Evaluated twice, the
Jacobians of the torque and clearance functions would be most of the Hessian's time, so
the derivative functions call them through :class:`Memo`, which keeps the last input and
its outputs. The NLP's own f and g keep the plain maps: CasADi may differentiate those.

The maps run in one thread: threaded maps (CasADi's ``map(n, "thread", 2)``) gain on an
idle machine but not when two solves share it, as the suite and the report run them
(benchmarks/README.md).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class Memo(ca.Callback):
    """``fun`` (a CasADi Function of dense inputs) as a Callback that returns its last
    outputs again when called with the same inputs (compared exactly).

    The Python object must outlive every Function built on it: :func:`keep` attaches
    it to them.
    """

    def __init__(self, name: str, fun: ca.Function):
        ca.Callback.__init__(self)
        self.fun = fun
        self.last = None
        self.construct(name, {})

    def get_n_in(self) -> int:
        return self.fun.n_in()

    def get_n_out(self) -> int:
        return self.fun.n_out()

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self.fun.sparsity_in(i)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self.fun.sparsity_out(i)

    def eval(self, arg):
        inputs = [np.array(a) for a in arg]
        if self.last is None or not all(np.array_equal(a, b) for a, b in zip(inputs, self.last[0])):
            self.last = (inputs, self.fun.call(list(arg)))
        return self.last[1]


def keep(functions: dict, memos: list) -> dict:
    """``functions`` with ``memos`` attached to each (``_memos``), so that the callbacks
    live as long as any Function that calls them."""
    for fun in functions.values():
        fun._memos = memos
    return functions


def derivative_functions(groups, sx: dict, in_f: list) -> tuple[dict, dict]:
    """The NLP's MX problem and its derivative functions around the compiled point functions.

    Parameters
    ----------
    groups : per point function, an object with ``pf`` (its PointFunctions) and ``npts``
    sx : the SX pieces of :meth:`planner.planners.nlp.problem.NLPProblem.assemble`:
        'points' (x, p) -> the inputs z of every group; 'rest' (x, p, F...) -> g;
        'cost' (x, p, F of the groups in the cost) -> f; 'grad' (x, p, (z, F, J) of those)
        -> grad f; 'jac' (x, p, (z, F, J)...) -> dg/dx; 'mu' (x, p, F..., lam_f, lam_g)
        -> the curved groups' weights; 'hess' (x, p, (z, F, J)..., W..., lam_f, lam_g)
    in_f : per group, whether the cost uses it

    Returns
    -------
    ({'x', 'p', 'f', 'g'} for ``nlpsol``, {'grad_f', 'jac_g', 'hess_lag'} for its
    options). The problem's f and g call the point maps directly (CasADi may
    differentiate them); the derivative functions call them through memos and hold them.
    """
    xm, pm = ca.MX.sym("x", sx["points"].size1_in(0)), ca.MX.sym("p", sx["points"].size1_in(1))
    lfm, lgm = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", sx["rest"].size1_out(0))
    zms = sx["points"](xm, pm)
    zms = zms if isinstance(zms, (list, tuple)) else [zms]
    fms = [gr.pf.value.map(gr.npts)(z) for gr, z in zip(groups, zms)]
    memos = [
        Memo(f"{gr.pf.value.name()}_{what}", getattr(gr.pf, what).map(gr.npts))
        for gr in groups
        for what in ("value", "jacobian")
    ]
    fmc = [memos[2 * k](z) for k, z in enumerate(zms)]
    jms = [memos[2 * k + 1](z) for k, z in enumerate(zms)]
    dm = [v for z, fv, jv in zip(zms, fmc, jms) for v in (z, fv, jv)]
    dm_f = [v for z, fv, jv, used in zip(zms, fmc, jms, in_f) if used for v in (z, fv, jv)]
    mu_m = sx["mu"](xm, pm, *fmc, lfm, lgm)
    mu_m = mu_m if isinstance(mu_m, (list, tuple)) else [mu_m]
    curved = [(gr, z) for gr, z in zip(groups, zms) if gr.pf.hessian is not None]
    wms = [gr.pf.hessian.map(gr.npts)(z, mu) for (gr, z), mu in zip(curved, mu_m)]

    def cost(values):
        return sx["cost"](xm, pm, *[fv for fv, used in zip(values, in_f) if used])

    functions = {
        "grad_f": ca.Function("grad_f", [xm, pm], [cost(fmc), sx["grad"](xm, pm, *dm_f)]),
        "jac_g": ca.Function("jac_g", [xm, pm], [sx["rest"](xm, pm, *fmc), sx["jac"](xm, pm, *dm)]),
        "hess_lag": ca.Function("hess_lag", [xm, pm, lfm, lgm], [sx["hess"](xm, pm, *dm, *wms, lfm, lgm)]),
    }
    nlp = {"x": xm, "p": pm, "f": cost(fms), "g": sx["rest"](xm, pm, *fms)}
    return nlp, keep(functions, memos)
