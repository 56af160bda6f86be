"""The paper's own numbers (Sone & Nenchev), per problem, planner and metric, with their source.

Reports print these beside our results (their own column), and docs/paper.md quotes them.
Each :class:`PaperValue` names the record field it compares with, so "ours" is read
from the records and never typed in here.

A value either belongs to one planner's record (``planner`` set; ``None`` means the
problem's default planner) or compares two planners of the same problem
(``versus`` set): ``combine="reduction"`` is ``1 - ours(planner) / ours(versus)``,
``combine="ratio"`` is ``ours(planner) / ours(versus)``; with several ``versus``
planners the largest ratio (the weakest case for the claim) is reported.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

import numpy as np

_PATH = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_.]*)(?:\[(?P<index>\d+)\])?$")


@dataclass(frozen=True)
class PaperValue:
    """One number the paper states.

    problem : problem name
    planner : planner whose record holds the metric (None: the problem's default planner)
    metric : record field, ``metrics.`` implied unless it starts with ``solver.``;
        ``name[i]`` picks a vector element (``max_dev_deg[1]`` is the pitch deviation)
    value : the paper's number, in the metric's own unit
    relation : how the paper states it: ``"="`` (a measured value), ``"~"`` (about),
        ``"<="`` (a bound: "at most")
    label : what it is, for tables
    unit : unit of ``value`` ("" for dimensionless, "%" is not used: fractions stay fractions)
    source : section and figure of the paper
    versus : planners compared against (cross-planner claims); empty for single values
    combine : how ``planner`` and ``versus`` combine, see the module docstring
    agree_abs : absolute band for "agrees" (default: the relative bands of :meth:`holds`)
    """

    problem: str
    planner: str | None
    metric: str
    value: float
    relation: Literal["=", "~", "<="]
    label: str
    unit: str
    source: str
    versus: tuple[str, ...] = ()
    combine: Literal["value", "reduction", "ratio"] = "value"
    agree_abs: float | None = None

    def display(self) -> str:
        """The paper's number as the paper states it, e.g. ``5.48 deg`` or ``<= 0.5``."""
        prefix = {"=": "", "~": "~", "<=": "<= "}[self.relation]
        unit = f" {self.unit}" if self.unit else ""
        return f"{prefix}{self.value:g}{unit}"

    def ours(self, records: dict[str, dict], default_planner: str) -> float | None:
        """Our value from the problem's records (planner name -> record); None when missing."""
        own = metric_value(records.get(self.planner or default_planner), self.metric)
        if self.combine == "value" or own is None:
            return own
        others = [metric_value(records.get(p), self.metric) for p in self.versus]
        if not others or any(o is None or o == 0 for o in others):
            return None
        worst = max(own / o for o in others)
        return 1.0 - worst if self.combine == "reduction" else worst

    def holds(self, ours: float | None) -> bool | None:
        """Whether our value agrees with the paper's statement; None when ours is missing.

        ``agree_abs`` when set; else "=": within 5 % (the paper's figures carry 3 digits,
        our robot geometry is a reconstruction); "~": within 25 %, or within a factor 3 for order-of-magnitude
        statements (value >= 100, "10^3 times"); "<=": at or below the bound.
        """
        if ours is None or not np.isfinite(ours):
            return None
        if self.agree_abs is not None and self.relation != "<=":
            return bool(abs(ours - self.value) <= self.agree_abs)
        if self.relation == "<=":
            return bool(ours <= self.value)
        if self.relation == "~" and abs(self.value) >= 100:
            return bool(self.value / 3 <= ours <= self.value * 3)
        rel = 0.05 if self.relation == "=" else 0.25
        return bool(abs(ours - self.value) <= rel * abs(self.value))


def metric_value(record: dict | None, path: str) -> float | None:
    """A scalar from a record: ``metrics.<path>`` (or ``solver.<...>``, ``validity.<...>``), ``name[i]`` for a vector element.

    Returns None when the record, the key or the element is missing or not a finite number.
    """
    if record is None:
        return None
    m = _PATH.match(path)
    if m is None:
        raise ValueError(f"bad metric path '{path}'")
    parts = m["key"].split(".")
    node = record if parts[0] in ("metrics", "solver", "validity") else record.get("metrics", {})
    for part in parts:
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    if m["index"] is not None:
        if not isinstance(node, list) or int(m["index"]) >= len(node):
            return None
        node = node[int(m["index"])]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        return None
    return float(node) if np.isfinite(node) else None


PAPER: tuple[PaperValue, ...] = (
    PaperValue(
        "deploy-partial",
        "rns-deploy-partial",
        "max_dev_deg[1]",
        5.48,
        "=",
        "max pitch deviation, proposed (partial reactionless)",
        "deg",
        "Sec. 4.3.2, Fig. 11",
    ),
    PaperValue(
        "deploy-partial",
        "joint-interp",
        "max_dev_deg[1]",
        7.66,
        "=",
        "max pitch deviation, joint interpolation",
        "deg",
        "Sec. 4.3.2, Fig. 12",
    ),
    PaperValue(
        "deploy-partial",
        "rns-deploy-partial",
        "max_dev_deg[1]",
        0.285,
        "=",
        "pitch reduction of proposed vs joint interpolation",
        "",
        "Sec. 4.3.2 (28.5 %)",
        versus=("joint-interp",),
        combine="reduction",
    ),
    PaperValue(
        "ptp-3phase",
        "rns-3phase",
        "max_dev_deg[0]",
        0.5,
        "<=",
        "max roll of 3-phase over that of JS-C, IJ-C, TJ-C (worst case)",
        "",
        "Sec. 4.2.2, Fig. 9",
        versus=("joint-interp", "inverse-jacobian", "transpose-jacobian"),
        combine="ratio",
    ),
    # C_err is near 1 everywhere: agreement is judged to the paper's last digit (5e-4;
    # the planar band is the acceptance of the energy issue)
    PaperValue(
        "energy-planar-2dof",
        None,
        "mean_cerr",
        0.9996,
        "=",
        "mean C_err, planar 2-DoF",
        "",
        "Sec. 5.3.1, Fig. 14",
        agree_abs=5e-4,
    ),
    PaperValue(
        "energy-spatial-4dof",
        None,
        "mean_cerr",
        0.995,
        "=",
        "mean C_err, spatial 4-DoF (6.25e6 points)",
        "",
        "Sec. 5.3.2, Fig. 16",
        agree_abs=5e-4,
    ),
    PaperValue(
        "energy-compare",
        None,
        "inspection_T_sum_ratio",
        1e3,
        "~",
        "inspection T_sum, RW-based over reactionless",
        "",
        "Sec. 5.5.2, Fig. 18b",
    ),
    PaperValue(
        "energy-compare",
        None,
        "inspection_T_max_ratio",
        1e3,
        "~",
        "inspection T_max, RW-based over reactionless",
        "",
        "Sec. 5.5.2, Fig. 18a",
    ),
    PaperValue(
        "energy-compare",
        None,
        "ptp_T_sum_reduction",
        0.40,
        "~",
        "PTP energy reduction by partial reactionless motion",
        "",
        "Sec. 5.5.2, Fig. 19 ('almost 40 %')",
    ),
)


def paper_values(problem: str) -> list[PaperValue]:
    """The paper's numbers for one problem, in the order above."""
    return [v for v in PAPER if v.problem == problem]
