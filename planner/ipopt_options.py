"""The IPOPT options the project allows, with their types and ranges, checked before a solve.

IPOPT itself reports a misspelt option, a wrong type or a value out of range only when
the solver is built, as a multi-line CasADi traceback. :data:`ALLOWED` is the curated
table of options ``--ipopt KEY=VALUE`` may set (names, types and ranges as in IPOPT's
manual); anything else is refused up front with one line naming the option. A problem's
``[nlp.ipopt]`` table takes the fewer keys of
:class:`planner.planners.nlp.settings.IpoptSettings` (the ones a problem tunes, with
their defaults), each checked here as well. A linear solver must also be one this IPOPT can use
(:func:`linear_solvers`).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
from dataclasses import dataclass

import casadi as ca

from planner.errors import PlannerError

_YES_NO = ("yes", "no")
_BUILT_IN_SOLVERS = ("mumps", "spral")
_HSL_SOLVERS = ("ma27", "ma57", "ma77", "ma86", "ma97")
_LINEAR_SOLVERS = (*_BUILT_IN_SOLVERS, *_HSL_SOLVERS)
_INT_MAX = 2**31 - 1  # IPOPT's integer options are C ints


@dataclass(frozen=True)
class Spec:
    """One allowed option: ``kind`` 'float', 'int' or 'str'; bounds and choices.

    lo, hi : inclusive bounds (None: unbounded); lo_open, hi_open : lo, hi themselves are excluded
    choices : the allowed strings of a 'str' option
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()

    def expected(self) -> str:
        """What the option takes, for messages: 'a number > 0', 'an integer in [0, 12]', 'one of ...'."""
        if self.kind == "str":
            return "one of " + ", ".join(self.choices)
        what = "a number" if self.kind == "float" else "an integer"
        if self.lo is not None and self.hi is not None:
            left, right = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
            return f"{what} in {left}{self.lo:g}, {self.hi:g}{right}"
        if self.lo is not None:
            return f"{what} {'>' if self.lo_open else '>='} {self.lo:g}"
        return what


def _pos() -> Spec:
    return Spec("float", lo=0.0, lo_open=True)


def _count(lo: int = 0, hi: int | None = None) -> Spec:
    return Spec("int", lo=lo, hi=hi)


def _one_of(*choices: str) -> Spec:
    return Spec("str", choices=choices)


ALLOWED: dict[str, Spec] = {
    # termination
    "tol": _pos(),
    "max_iter": _count(),
    "max_wall_time": _pos(),
    "max_cpu_time": _pos(),
    "dual_inf_tol": _pos(),
    "constr_viol_tol": _pos(),
    "compl_inf_tol": _pos(),
    "acceptable_tol": _pos(),
    "acceptable_iter": _count(),
    "acceptable_constr_viol_tol": _pos(),
    "acceptable_dual_inf_tol": _pos(),
    "acceptable_compl_inf_tol": _pos(),
    "acceptable_obj_change_tol": Spec("float", lo=0.0),
    # output
    "print_level": _count(0, 12),
    "print_timing_statistics": _one_of(*_YES_NO),
    "sb": _one_of(*_YES_NO),
    # barrier parameter
    "mu_strategy": _one_of("monotone", "adaptive"),
    "mu_oracle": _one_of("probing", "loqo", "quality-function"),
    "mu_init": _pos(),
    "mu_min": _pos(),
    "mu_max": _pos(),
    # initialisation and scaling
    "bound_push": _pos(),
    "bound_frac": Spec("float", lo=0.0, hi=0.5, lo_open=True),
    "bound_relax_factor": Spec("float", lo=0.0),
    "nlp_scaling_method": _one_of("none", "user-scaling", "gradient-based", "equilibration-based"),
    "obj_scaling_factor": _pos(),
    "warm_start_init_point": _one_of(*_YES_NO),
    "warm_start_bound_push": _pos(),
    "warm_start_mult_bound_push": _pos(),
    # step computation
    "linear_solver": _one_of(*_LINEAR_SOLVERS),
    "mumps_mem_percent": _count(),
    "mumps_pivot_order": _count(0, 7),  # 0 AMD, 2 AMF, 4 PORD, 5 METIS, 6 QAMD, 7 automatic (benchmarks/README)
    "hessian_approximation": _one_of("exact", "limited-memory"),
    "limited_memory_max_history": _count(),
    "max_soc": _count(),
    # Hessian perturbation (inertia correction): how the regularisation of a nonconvex KKT
    # system starts, grows and shrinks from one iteration to the next
    "first_hessian_perturbation": _pos(),
    "min_hessian_perturbation": Spec("float", lo=0.0),
    "max_hessian_perturbation": _pos(),
    "perturb_inc_fact_first": Spec("float", lo=1.0, lo_open=True),
    "perturb_inc_fact": Spec("float", lo=1.0, lo_open=True),
    "perturb_dec_fact": Spec("float", lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    "perturb_always_cd": _one_of(*_YES_NO),
    "derivative_test": _one_of("none", "first-order", "second-order", "only-second-order"),
}


def linear_solvers() -> tuple[str, ...]:
    """The linear solvers this IPOPT can use: MUMPS and SPRAL, compiled into CasADi's IPOPT,
    and the HSL solvers when ``libhsl`` loads.

    Nothing is probed by solving: IPOPT's HSL interface crashes the process (ma97) or
    reports the missing library only after the NLP is built. Pardiso (a library IPOPT
    would load at run time) and WSMP are not offered: neither could be tried here.
    """
    return _BUILT_IN_SOLVERS + (_HSL_SOLVERS if _hsl_loads() else ())


def _hsl_loads() -> bool:
    """Whether ``libhsl`` (the name IPOPT 3.14 loads the HSL solvers from) loads."""
    path = ctypes.util.find_library("hsl")
    if not path:
        return False
    try:
        ctypes.CDLL(path)
    except OSError:
        return False
    return True


def _number(key: str, spec: Spec, value, where: str):
    if isinstance(value, str):
        try:
            value = int(value) if spec.kind == "int" else float(value)
        except ValueError:
            raise PlannerError(f"{where}: {key} = {value!r}: expected {spec.expected()}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlannerError(f"{where}: {key} = {value!r}: expected {spec.expected()}")
    if spec.kind == "int" and not isinstance(value, int):
        raise PlannerError(f"{where}: {key} = {value!r}: expected {spec.expected()}")
    if isinstance(value, int) and abs(value) > _INT_MAX:  # before math.isfinite, which overflows
        digits = len(str(abs(value)))
        raise PlannerError(
            f"{where}: {key} = an integer of {digits} digits is out of range: expected {spec.expected()}"
        )
    if not math.isfinite(value):
        raise PlannerError(f"{where}: {key} = {value!r}: expected a finite value, {spec.expected()}")
    below = spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo)
    hi = spec.hi if spec.hi is not None else (_INT_MAX if spec.kind == "int" else math.inf)
    above = value >= hi if spec.hi_open else value > hi
    if below or above:
        raise PlannerError(f"{where}: {key} = {value!r} is out of range: expected {spec.expected()}")
    return float(value) if spec.kind == "float" else int(value)


def check_option(key: str, value, where: str):
    """The value of one IPOPT option, converted to its type; PlannerError unless allowed.

    Parameters
    ----------
    key : str
        The option's name (IPOPT's manual).
    value : int, float or str
        The value; a string is parsed for a numeric option (the ``--ipopt`` form).
    where : str
        What set it (``--ipopt`` or the file and table), put first in a message.

    Returns
    -------
    int, float or str
        The value as IPOPT takes it.
    """
    spec = ALLOWED.get(key)
    if spec is None:
        raise PlannerError(
            f"{where}: unknown or unsupported IPOPT option '{key}' (allowed: {', '.join(sorted(ALLOWED))})"
        )
    if spec.kind != "str":
        return _number(key, spec, value, where)
    if key == "linear_solver":
        usable = linear_solvers()
        if value not in usable:
            raise PlannerError(
                f"{where}: {key} = {value!r}: expected one of {', '.join(usable)} (the linear solvers "
                f"this IPOPT can use, CasADi {ca.__version__}; the HSL ones need libhsl)"
            )
    if value not in spec.choices:
        raise PlannerError(f"{where}: {key} = {value!r}: expected {spec.expected()}")
    return value


def check_options(options: dict, where: str) -> dict:
    """Every option of ``options`` checked by :func:`check_option`; returns the converted dict."""
    return {key: check_option(key, val, where) for key, val in options.items()}


def parse_pair(text: str, where: str = "--ipopt") -> tuple[str, int | float | str]:
    """``KEY=VALUE`` (the ``--ipopt`` form) as a checked (key, value) pair."""
    key, sep, val = str(text).partition("=")
    if not sep or not key:
        raise PlannerError(f"{where}: expected KEY=VALUE, got {text!r}")
    return key, check_option(key, val, where)


def check_pairs(pairs, where: str = "--ipopt") -> tuple[tuple[str, int | float | str], ...]:
    """(key, value) pairs (``Options.ipopt``) checked by :func:`check_option`."""
    out = []
    for pair in pairs:
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise PlannerError(f"{where}: expected (key, value) pairs, got {pair!r}")
        key = str(pair[0])
        if any(key == k for k, _ in out):  # the last one won silently
            raise PlannerError(f"{where}: option '{key}' given twice; expected each option once")
        out.append((key, check_option(key, pair[1], where)))
    return tuple(out)
