"""An optimal control problem in stage order, solved by IPOPT or FATROP on the same NLP.

A :class:`StageProblem` is a discrete-time OCP of N stages::

    minimise    sum_k l(x_k, u_k, p) + l_N(x_N, p)
    subject to  x_{k+1} = F(x_k, u_k, p)            k = 0 .. N-1
                lo <= c(x_k, u_k, p) <= hi          k = 0 .. N-1 (path rows)
                lo <= c_0(x_0, p) <= hi             (initial rows)
                lo <= c_N(x_N, p) <= hi             (terminal rows)
                bounds on x_k and u_k

with every function a CasADi Function of one stage. A problem may run in phases, each a
run of stages with its own dynamics, path rows and stage costs (a conventional phase, then a
reactionless one). The NLP it assembles (:meth:`StageProblem.nlp`)
is in the order FATROP's structure detection reads: variables x_0, u_0, x_1, u_1, ..., x_N; per
stage its dynamics rows, then its path rows (stage 0: then the initial rows); the terminal rows last.
Each function enters once a phase, mapped over its stages, so the NLP's graph stays a few nodes
whatever N, and its exact derivatives are CasADi's own: through functions compiled with
:func:`planner.model.codegen.twice_differentiable` they run in C, so the problem needs no
derivative build of its own. IPOPT and FATROP solve the same NLP (:func:`solve_stages`).

A step may compute more than x_{k+1} (the states inside a stage, for rows between the nodes):
its further outputs are inputs of the path rows that ask for them, evaluated once a stage. Path
rows may also hold at some stages of a phase only (rows added where a flown plan failed).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.planners.nlp.solver import single_thread_ipopt_blas

SOLVERS = ("ipopt", "fatrop")


@dataclass(frozen=True)
class Rows:
    """One group of rows: ``fun`` of one stage's (x, u, p), or (x, p) at an end, with its bounds
    (broadcast to its output) and the label a failure names them by; path rows at ``stages``
    of their phase only (indices within it), or at all of them (None)."""

    fun: ca.Function
    lo: np.ndarray
    hi: np.ndarray
    label: str
    stages: tuple[int, ...] | None = None


def _rows(fun: ca.Function, lo, hi, label: str, stages=None) -> Rows:
    size = fun.size1_out(0)
    lo, hi = (np.broadcast_to(np.asarray(v, dtype=float), (size,)).copy() for v in (lo, hi))
    return Rows(fun, lo, hi, label, None if stages is None else tuple(int(k) for k in stages))


@dataclass
class Phase:
    """A run of ``stages`` stages with one dynamics ``step`` (x, u, p) -> (x_next, *shared)."""

    stages: int
    step: ca.Function


class StageProblem:
    """A discrete-time OCP in stage order (see the module docstring), in one or more phases.

    Parameters
    ----------
    nx, nu : state and control sizes (the same in every phase)
    stages : the first phase's number of stages
    step : (x (nx,), u (nu,), p (np_,)) -> x_next (nx,), the first phase's dynamics; outputs
        after x_next are shared with the phase's path rows (see :meth:`add_path`)
    np_ : parameter size (0: none)

    :meth:`add_phase` appends a phase with other dynamics; path rows and stage costs belong
    to one phase or to all (``phase=None``: also to phases added later), each phase's in the
    order they were added. ``stages`` is the number of stages of all phases.
    """

    def __init__(self, nx: int, nu: int, stages: int, step: ca.Function, np_: int = 0):
        self.nx, self.nu, self.np_ = nx, nu, np_
        self.phases: list[Phase] = []
        self.initial: list[Rows] = []
        self.terminal: list[Rows] = []
        self.terminal_costs: list[ca.Function] = []
        self._path: list[tuple[int | None, Rows]] = []  # (phase, rows); phase None: every phase
        self._stage_costs: list[tuple[int | None, ca.Function]] = []
        self.add_phase(stages, step)

    @property
    def stages(self) -> int:
        """N, the stages of all phases."""
        return sum(ph.stages for ph in self.phases)

    def _check(self, fun: ca.Function, what: str, n_in: int, size: int | None = None, shared: bool = False):
        sizes = (self.nx, self.nu, self.np_) if n_in == 3 else (self.nx, self.np_)
        n = min(len(sizes), fun.n_in()) if shared else fun.n_in()  # shared: more inputs, the step's outputs
        got = tuple(fun.size1_in(i) for i in range(n))
        if got != sizes or any(fun.size2_in(i) > 1 for i in range(n)):
            raise PlannerError(f"StageProblem {what}: expected inputs of sizes {sizes}, got {got}")
        if size is not None and fun.size1_out(0) != size:
            raise PlannerError(f"StageProblem {what}: expected {size} outputs, got {fun.size1_out(0)}")

    def _phase(self, phase: int | None, what: str) -> int | None:
        if phase is not None and not 0 <= phase < len(self.phases):
            raise PlannerError(f"StageProblem {what}: no phase {phase} (phases 0 to {len(self.phases) - 1})")
        return phase

    def path_of(self, phase: int) -> list[Rows]:
        """The path rows of ``phase``, in the order they were added."""
        return [r for owner, r in self._path if owner in (None, phase)]

    def stage_costs_of(self, phase: int) -> list[ca.Function]:
        """The stage costs of ``phase``."""
        return [c for owner, c in self._stage_costs if owner in (None, phase)]

    # ------------------------------------------------------------ building
    def add_phase(self, stages: int, step: ca.Function) -> int:
        """Append ``stages`` stages of the dynamics ``step``; returns the phase's index."""
        if stages < 1:
            raise PlannerError(f"StageProblem: stages must be >= 1, got {stages}")
        self._check(step, "step", 3, self.nx)
        self.phases.append(Phase(stages, step))
        return len(self.phases) - 1

    def add_path(self, fun: ca.Function, lo, hi, label: str, phase: int | None = None, stages=None):
        """Rows lo <= fun(x_k, u_k, p, *shared_k) <= hi at every stage k of ``phase`` (None: of
        every phase), or at its ``stages`` only (indices within the phase). ``shared_k``: the
        first ``fun.n_in() - 3`` of the phase's step outputs after x_next at stage k, so that what
        the dynamics and the rows both need (the states inside a stage) is evaluated, and
        differentiated, once."""
        what = f"path rows '{label}'"
        self._check(fun, what, 3, shared=True)
        phase = self._phase(phase, what)
        if stages is not None:
            n = self.phases[phase].stages if phase is not None else 0
            if phase is None or not stages or any(not 0 <= k < n for k in stages) or len(set(stages)) < len(stages):
                raise PlannerError(
                    f"StageProblem {what}: expected distinct stages of one phase (0 to {n - 1}), got {list(stages)}"
                )
            stages = sorted(stages)
        self._path.append((phase, _rows(fun, lo, hi, label, stages)))

    def add_initial(self, fun: ca.Function, lo, hi, label: str):
        """Rows lo <= fun(x_0, p) <= hi."""
        self._check(fun, f"initial rows '{label}'", 2)
        self.initial.append(_rows(fun, lo, hi, label))

    def add_terminal(self, fun: ca.Function, lo, hi, label: str):
        """Rows lo <= fun(x_N, p) <= hi."""
        self._check(fun, f"terminal rows '{label}'", 2)
        self.terminal.append(_rows(fun, lo, hi, label))

    def add_stage_cost(self, fun: ca.Function, phase: int | None = None):
        """sum_k fun(x_k, u_k, p) over the stages of ``phase`` (None: every stage; a scalar function)."""
        self._check(fun, "stage cost", 3, 1)
        self._stage_costs.append((self._phase(phase, "stage cost"), fun))

    def add_terminal_cost(self, fun: ca.Function):
        """fun(x_N, p) (a scalar function)."""
        self._check(fun, "terminal cost", 2, 1)
        self.terminal_costs.append(fun)

    def _shared(self, phase: int, rows: Rows, outs: list, stages: list) -> list:
        """The step outputs of ``phase`` (``outs``, mapped) that the path ``rows`` read, at ``stages``."""
        ph, n = self.phases[phase], rows.fun.n_in() - 3
        step = ph.step
        if n > step.n_out() - 1 or any(rows.fun.size_in(3 + i) != step.size_out(1 + i) for i in range(n)):
            got = [rows.fun.size_in(3 + i) for i in range(n)]
            has = [step.size_out(1 + i) for i in range(step.n_out() - 1)]
            raise PlannerError(
                f"StageProblem path rows '{rows.label}': expected the shared inputs of phase {phase}'s step "
                f"(sizes {has}), got {got}"
            )
        if len(stages) == ph.stages:
            return outs[1 : 1 + n]
        widths = [step.size2_out(1 + i) for i in range(n)]
        return [out[:, [k * w + c for k in stages for c in range(w)]] for out, w in zip(outs[1 : 1 + n], widths)]

    # ------------------------------------------------------------ the NLP
    @property
    def size(self) -> int:
        """Decision variables: N (nx + nu) + nx."""
        return self.stages * (self.nx + self.nu) + self.nx

    def split(self, w):
        """(X (nx, N + 1), U (nu, N)) of the NLP's variables w (MX, SX or numpy)."""
        n, nx = self.stages, self.nx
        W = ca.reshape(w[: n * (nx + self.nu)], nx + self.nu, n)
        if isinstance(w, np.ndarray):
            W, last = np.array(W), np.asarray(w[n * (nx + self.nu) :])
            return np.column_stack([W[:nx], last]), W[nx:]
        return ca.horzcat(W[:nx, :], w[n * (nx + self.nu) :]), W[nx:, :]

    def pack(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """The NLP's variables of states X (nx, N + 1) and controls U (nu, N)."""
        X, U = np.asarray(X, dtype=float), np.asarray(U, dtype=float)
        if X.shape != (self.nx, self.stages + 1) or U.shape != (self.nu, self.stages):
            raise PlannerError(
                f"StageProblem: expected states ({self.nx}, {self.stages + 1}) and controls "
                f"({self.nu}, {self.stages}), got {X.shape} and {U.shape}"
            )
        return np.concatenate([np.vstack([X[:, :-1], U]).ravel(order="F"), X[:, -1]])

    def _phase_inputs(self, j: int, X, U, p, start: int) -> tuple:
        """Phase ``j``'s stage inputs (x_k, u_k, p) and next states x_{k+1}, its stages as columns."""
        n = self.phases[j].stages
        k = slice(start, start + n)
        return X[:, k], U[:, k], ca.repmat(p, 1, n), X[:, start + 1 : start + n + 1]

    def _phase_rows(self, j: int, inputs: tuple) -> list:
        """Phase ``j``'s row blocks: [(values (rows, its stages), Rows, the stages they are at)],
        the dynamics first, each function mapped once over its stages."""
        ph = self.phases[j]
        n, (Xk, Uk, P, Xn) = ph.stages, inputs
        outs = ph.step.map(n).call([Xk, Uk, P])
        zero = np.zeros(self.nx)
        blocks = [(Xn - outs[0], Rows(ph.step, zero, zero, "dynamics"), list(range(n)))]
        for r in self.path_of(j):
            at = list(range(n)) if r.stages is None else list(r.stages)
            args = (Xk, Uk, P) if len(at) == n else (Xk[:, at], Uk[:, at], P[:, at])
            blocks.append((r.fun.map(len(at))(*args, *self._shared(j, r, outs, at)), r, at))
        return blocks

    def nlp(self) -> tuple[dict, dict]:
        """The ``nlpsol`` problem (x, p, f, g in stage order) and the row bounds and labels:
        {'lbg', 'ubg', 'equality', 'labels'}."""
        w, p = ca.MX.sym("w", self.size), ca.MX.sym("p", self.np_)
        X, U = self.split(w)
        g, order, f, start = [], [], ca.MX(0), 0
        for j, ph in enumerate(self.phases):
            inputs = self._phase_inputs(j, X, U, p, start)
            blocks = self._phase_rows(j, inputs)
            for i in range(ph.stages):  # per stage its dynamics, then its path rows; stage 0: the initial rows
                for values, r, at in blocks:
                    if i in at:
                        g.append(values[:, at.index(i)])
                        order.append(r)
                if start + i == 0:
                    g += [r.fun(X[:, 0], p) for r in self.initial]
                    order += self.initial
            f += sum((ca.sum2(c.map(ph.stages)(*inputs[:3])) for c in self.stage_costs_of(j)), ca.MX(0))
            start += ph.stages
        xn = X[:, self.stages]
        g += [r.fun(xn, p) for r in self.terminal]
        order += self.terminal
        f += sum((c(xn, p) for c in self.terminal_costs), ca.MX(0))
        rows = {
            "lbg": np.concatenate([r.lo for r in order]),
            "ubg": np.concatenate([r.hi for r in order]),
            "labels": [r.label for r in order for _ in r.lo],
        }
        rows["equality"] = rows["lbg"] == rows["ubg"]
        return {"x": w, "p": p, "f": f, "g": ca.vertcat(*g)}, rows


@dataclass(frozen=True)
class StageResult:
    """A solve's outcome (see :func:`solve_stages`).

    X (nx, N + 1), U (nu, N) : the last iterate; cost : its objective
    solver : 'ipopt' or 'fatrop'; status : the solver's own return status (IPOPT's name;
        FATROP's return code as 'fatrop status K'); success : converged
    iterations, wall_s : the solver's iterations and wall time [s]
    structure : FATROP's stages as it detected them ({'nx': per stage, 'nu': per stage});
        None for IPOPT
    function_times : wall time [s] in each of CasADi's NLP functions ('nlp_hess_l',
        'nlp_jac_g', 'nlp_grad_f', 'nlp_g', 'nlp_f'): the rest of ``wall_s`` is the solver's own
    lam_x, lam_g : the multipliers of the bounds and rows (NLP order): a warm start's
    """

    X: np.ndarray
    U: np.ndarray
    cost: float
    solver: str
    status: str
    success: bool
    iterations: int
    wall_s: float
    structure: dict | None = None
    function_times: dict = field(default_factory=dict)
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None


def solve_stages(
    problem: StageProblem,
    X0: np.ndarray,
    U0: np.ndarray,
    bounds: dict | None = None,
    p: np.ndarray | None = None,
    solver: str = "ipopt",
    options: dict | None = None,
    warm: StageResult | None = None,
) -> StageResult:
    """Solve ``problem`` from the guess X0 (nx, N + 1), U0 (nu, N) with IPOPT or FATROP.

    bounds : optional 'x_lo', 'x_hi' (nx,) or (nx, N + 1) and 'u_lo', 'u_hi' (nu,) or (nu, N);
        'lbg', 'ubg' (the NLP's rows, in its order) in place of the rows' own bounds
    p : the parameters (np_,)
    warm : an earlier solve of the same NLP: its multipliers start this one (X0, U0 its iterate)
    options : the solver's own options (IPOPT's or FATROP's names); both solvers get
        CasADi's exact Hessian of the same NLP (FATROP takes no other)
    """
    if solver not in SOLVERS:
        raise PlannerError(f"unknown NLP solver {solver!r} (valid: {', '.join(SOLVERS)})")
    nlp, rows = problem.nlp()
    bounds = bounds or {}
    n = problem.stages

    def full(key, size, cols, default):
        value = np.asarray(bounds.get(key, default), dtype=float)
        return np.broadcast_to(value[:, None] if value.ndim == 1 else value, (size, cols))

    lbx = problem.pack(full("x_lo", problem.nx, n + 1, -np.inf), full("u_lo", problem.nu, n, -np.inf))
    ubx = problem.pack(full("x_hi", problem.nx, n + 1, np.inf), full("u_hi", problem.nu, n, np.inf))
    options = dict(options or {})
    if solver == "ipopt":
        single_thread_ipopt_blas()
        opts = {"ipopt": {"print_level": 0, "sb": "yes", **options}, "print_time": False, "record_time": True}
    else:
        opts = {
            "structure_detection": "auto",
            "equality": [bool(e) for e in rows["equality"]],
            "fatrop": {"print_level": 0, **options},
            "print_time": False,
            "record_time": True,
        }
    nlpsol = ca.nlpsol("stages", solver, nlp, opts)
    args = {
        "x0": problem.pack(X0, U0),
        "lbx": lbx,
        "ubx": ubx,
        "lbg": np.asarray(bounds.get("lbg", rows["lbg"]), dtype=float),
        "ubg": np.asarray(bounds.get("ubg", rows["ubg"]), dtype=float),
        "p": np.zeros(problem.np_) if p is None else np.asarray(p, dtype=float),
    }
    if warm is not None:
        args.update(lam_x0=warm.lam_x, lam_g0=warm.lam_g)
    t0 = time.perf_counter()
    sol = nlpsol(**args)
    wall = time.perf_counter() - t0
    stats = nlpsol.stats()
    status = stats.get("return_status", "unknown")
    if solver == "fatrop":
        status = f"fatrop status {status}"
    X, U = problem.split(np.array(sol["x"]).ravel())
    return StageResult(
        X=X,
        U=U,
        cost=float(sol["f"]),
        solver=solver,
        status=str(status),
        success=bool(stats.get("success", False)),
        iterations=int(stats.get("iter_count", 0)),
        wall_s=wall,
        structure={k: [int(v) for v in stats[k]] for k in ("nx", "nu")} if solver == "fatrop" else None,
        function_times={k[len("t_wall_") :]: float(v) for k, v in stats.items() if k.startswith("t_wall_nlp")},
        lam_x=np.array(sol["lam_x"]).ravel(),
        lam_g=np.array(sol["lam_g"]).ravel(),
    )
