"""The one planner registry: tables only. Planner name -> plain function, problem kind ->
params dataclass, and which run options each planner takes.

A planner is ``fn(problem, robot, options) -> record`` (see :mod:`planner.record`).
Each module that contributes planners exports ``PLANNERS`` (name -> function) and
``KINDS`` (problem kind -> params dataclass) and ``PLANNER_KINDS`` (planner name -> the
kinds it applies to); they are merged here, once.
``APPLICABLE`` says which run options (``--wheels``, ``--objective``, ``--grid``,
``--scheduler``, ``--ipopt``, ``--warm-start``, ``--verbose``) each planner takes; :func:`planner.solving.solve`
refuses any other.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from planner.analysis import analyses, energy_compare
from planner.errors import PlannerError
from planner.options import FLAGS, Options, given_options
from planner.planners import maneuvers
from planner.planners.nlp import fullarm, pointtopoint

# modules that contribute planners and problem kinds, in registry order
_MODULES = (maneuvers, analyses, energy_compare, fullarm, pointtopoint)

_NLP = frozenset({"objective", "ipopt", "verbose"})
_SWEEP = frozenset({"grid", "scheduler"})
_RW = frozenset({"wheels"})  # RW mode: eq. (26) for the trajectory planners, planned wheels for the NLP
# the run options each planner takes; any other one given is refused (not ignored)
APPLICABLE: dict[str, frozenset] = {
    "rns-inspection": _RW,
    "wrist-inverse-jacobian": _RW,
    "rns-3phase": _RW,
    "joint-interp": _RW,
    "inverse-jacobian": _RW,
    "transpose-jacobian": _RW,
    "rns-deploy": _RW,
    "rns-deploy-partial": _RW,
    "cerr-map": _SWEEP,
    "cerr-param-variation": _SWEEP,
    "energy-compare": frozenset(),
    "nlp-3phase": _NLP
    | _RW
    | {"warm_start"},  # --wheels: the wheel torques as decision variables (planner.planners.nlp.wheels)
    "nlp-deploy": _NLP | _RW | {"warm_start"},
    # one objective (motion); no wheels to plan: the base stays at rest; --warm-start: a plan of
    # the same motion (planner.planners.nlp.retime)
    "nlp-reactionless": frozenset({"ipopt", "verbose", "warm_start"}),
}

# the planners whose RW mode starts from their free-floating plan (Options.free_floating_plan)
RW_FROM_FREE_FLOATING = frozenset(fullarm.PLANNERS)
# the planners that simulate a start with angular momentum ([params] momentum, free-floating
# mode): the closed-form ones; the NLP's dynamics are those of zero momentum
DRIFTING = frozenset(maneuvers.PLANNERS)
# the planners whose RW mode is eq. (26), the wheels holding the base (energy-compare's premise)
HOLDS_BASE = maneuvers.HOLDS_BASE
# the analyses: their records are maps and tables, with no trajectory to simulate or show
ANALYSES = frozenset(analyses.PLANNERS) | frozenset(energy_compare.PLANNERS)


def takers(option: str) -> list[str]:
    """The planners that take run option ``option``."""
    return sorted(name for name, opts in APPLICABLE.items() if option in opts)


def check_applicable(planner: str, options: Options) -> None:
    """Refuse a run option given to a planner it does not apply to (one line naming both)."""
    if options.free_floating_plan is not None and planner not in RW_FROM_FREE_FLOATING:
        raise PlannerError(
            f"planner '{planner}' does not take Options.free_floating_plan (it applies to: {', '.join(sorted(RW_FROM_FREE_FLOATING))})"
        )
    for name in given_options(options):
        if name not in APPLICABLE.get(planner, ()):
            raise PlannerError(
                f"planner '{planner}' does not take {FLAGS[name]} (it applies to: {', '.join(takers(name)) or 'none'})"
            )


def restrict(options: Options, planner: str) -> Options:
    """``options`` with every run option that does not apply to ``planner`` reset to its default."""
    default = Options()
    keep = APPLICABLE.get(planner, frozenset())
    return dataclasses.replace(options, **{n: getattr(default, n) for n in FLAGS if n not in keep})


def _merge(attr: str) -> dict:
    """``module.<attr>`` of every contributing module, merged; a name defined twice is an error."""
    table: dict = {}
    for mod in _MODULES:
        dup = set(getattr(mod, attr)) & set(table)
        if dup:
            raise RuntimeError(f"{mod.__name__} redefines {', '.join(sorted(dup))}")
        table.update(getattr(mod, attr))
    return table


PLANNERS: dict[str, Callable] = _merge("PLANNERS")
KINDS: dict[str, type] = _merge("KINDS")
PLANNER_KINDS: dict[str, frozenset] = _merge("PLANNER_KINDS")
if set(PLANNER_KINDS) != set(PLANNERS) or not set().union(*PLANNER_KINDS.values()) <= set(KINDS):
    raise RuntimeError("registry.PLANNER_KINDS must name every planner, each with known kinds")
if set(PLANNERS) != set(APPLICABLE):
    raise RuntimeError(f"registry.APPLICABLE and the planners differ: {sorted(set(PLANNERS) ^ set(APPLICABLE))}")
if HOLDS_BASE != frozenset(name for name, taken in APPLICABLE.items() if taken == _RW):
    raise RuntimeError("maneuvers.HOLDS_BASE and the RW-only planners of registry.APPLICABLE differ")


def planners() -> dict[str, Callable]:
    """Planner name -> function."""
    return dict(PLANNERS)


def planner_names() -> list[str]:
    return sorted(planners())


def problem_kinds() -> dict[str, type]:
    """Problem kind -> params dataclass."""
    return dict(KINDS)


def check_kind(planner: str, kind: str, where: str) -> None:
    """Refuse planner ``planner`` for a problem of kind ``kind`` (its params lack what the
    planner reads); the message starts with ``where`` and lists the kind's planners."""
    if kind not in PLANNER_KINDS[planner]:
        fits = sorted(name for name, kinds in PLANNER_KINDS.items() if kind in kinds)
        raise PlannerError(
            f"{where}: planner '{planner}' does not apply to kind '{kind}' (it applies to "
            f"{', '.join(sorted(PLANNER_KINDS[planner]))}); planners of kind '{kind}': {', '.join(fits)}"
        )


def get_planner(name: str) -> Callable:
    table = planners()
    if name not in table:
        raise PlannerError(f"unknown planner '{name}'; valid planners: {', '.join(sorted(table))}")
    return table[name]
