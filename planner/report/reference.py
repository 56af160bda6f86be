"""Regression reference data: ``results/reference/*.toml``, one file per (problem, planner[, variant]).

Each file holds the optimal cost and the key metrics of one fresh solve, every value
with its own relative tolerance, absolute floor and a one-line reason::

    problem = "ptp-3phase"
    planner = "rns-3phase"
    variant = ""                      # "" or e.g. "grid=20" (a reduced sweep)
    slow = false                      # solve took longer than SLOW_S at update time
    solve_time_s = 1.23
    digest = "..."                    # SHA-256 of the rest (entry_digest): hand edits show
    [options]
    wheels = false
    [[value]]
    path = "metrics.max_dev_deg[0]"
    value = 0.1234
    rtol = 1e-06
    atol = 1e-06
    reason = "..."

:func:`planner.report.reference_update.update_reference` (``planner reference update``,
where ``SLOW_S`` lives) is the only writer; :mod:`planner.report.reference_values` chooses
the values an entry holds and their tolerances.
:func:`assert_near_equal` follows OpenMDAO's helper of the same name: the check is
``|actual - desired| <= max(rtol * |desired|, atol)``, and a failure names the entry,
the value and both numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from planner.config import read_toml
from planner.errors import PlannerError
from planner.model.paths import REPO_ROOT
from planner.report.paper import metric_value

REFERENCE_DIR = REPO_ROOT / "results" / "reference"


@dataclass(frozen=True)
class RefValue:
    """One regressed value: record ``path`` (see :func:`planner.report.paper.metric_value`), reference
    ``value``, relative tolerance ``rtol``, absolute floor ``atol`` (in the value's unit), ``reason``."""

    path: str
    value: float
    rtol: float
    atol: float
    reason: str


@dataclass(frozen=True)
class Entry:
    """A reference entry: the run that produced it and its values."""

    problem: str
    planner: str
    variant: str
    options: dict
    slow: bool
    solve_time_s: float
    values: tuple[RefValue, ...]
    path: Path | None = None
    digest: str = ""  # as stored in the file; :func:`entry_digest` recomputes it

    @property
    def id(self) -> str:
        """``problem/planner`` or ``problem/planner[variant]``: the name used in messages and test ids."""
        base = f"{self.problem}/{self.planner}"
        return f"{base}[{self.variant}]" if self.variant else base


def variant_of(wheels: bool = False, grid: int | None = None) -> str:
    """A run's variant name: ``wheels`` in RW mode, ``grid=N`` on a reduced sweep, else ``""``."""
    return "wheels" if wheels else (f"grid={grid}" if grid is not None else "")


# ---------------------------------------------------------------- comparison


def assert_near_equal(actual, desired: float, rtol: float, atol: float, name: str) -> None:
    """Raise AssertionError unless ``|actual - desired| <= max(rtol * |desired|, atol)``.

    Parameters
    ----------
    actual : float or None
        The fresh value; None or a non-finite value fails.
    desired : float
        The reference value.
    rtol : float
        Relative tolerance (fraction of ``|desired|``).
    atol : float
        Absolute floor, in the value's unit, for values near zero.
    name : str
        What is compared (entry id and value path), put first in the message.
    """
    tol = max(rtol * abs(desired), atol)
    if actual is None or not math.isfinite(actual):
        raise AssertionError(f"{name}: fresh value {actual!r} vs reference {desired:.10g}")
    diff = abs(actual - desired)
    if not diff <= tol:
        raise AssertionError(
            f"{name}: fresh {actual:.10g} vs reference {desired:.10g} "
            f"(|diff| {diff:.3g} > tol {tol:.3g} = max(rtol {rtol:g} x |ref|, atol {atol:g}))"
        )


def mismatches(entry: Entry, record: dict) -> list[str]:
    """Messages for every value of ``entry`` that ``record`` does not reproduce (empty: all match)."""
    out = []
    for v in entry.values:
        try:
            assert_near_equal(metric_value(record, v.path), v.value, v.rtol, v.atol, f"{entry.id} {v.path}")
        except AssertionError as exc:
            out.append(str(exc))
    return out


def assert_matches(entry: Entry, record: dict) -> None:
    """Raise AssertionError listing every value of ``entry`` that ``record`` misses."""
    bad = mismatches(entry, record)
    if bad:
        raise AssertionError(f"{len(bad)} of {len(entry.values)} values differ from the reference:\n" + "\n".join(bad))


# ---------------------------------------------------------------- files


def file_name(problem: str, planner: str, variant: str) -> str:
    """The file name of an entry under ``results/reference/``."""
    tail = f"__{variant.replace('=', '')}" if variant else ""
    return f"{problem}__{planner}{tail}.toml"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot store non-finite {v!r}")
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise TypeError(f"cannot store {type(v).__name__} in a reference file")


def entry_digest(entry: Entry) -> str:
    """SHA-256 of what an entry asserts (run, slow flag, options, every value with its
    tolerances and reason): the writer stores it, and a hand edit that loosens, drops or
    changes a value, or marks the entry slow, no longer matches it."""
    canonical = json.dumps(
        [
            entry.problem,
            entry.planner,
            entry.variant,
            entry.slow,
            sorted((k, v) for k, v in entry.options.items() if v is not None),
            [[v.path, repr(float(v.value)), repr(float(v.rtol)), repr(float(v.atol)), v.reason] for v in entry.values],
        ]
    )
    return hashlib.sha256(canonical.encode()).hexdigest()


def entry_toml(entry: Entry) -> str:
    """The TOML text of an entry (the format in the module docstring)."""
    lines = [
        f"# Regression reference {entry.id}: written by `planner reference update`, the only writer.",
        "# Do not edit by hand; tests/test_reference.py compares a fresh solve with these values.",
        f"# updated {datetime.now(UTC).strftime('%Y-%m-%dT%H:%M:%SZ')}",
        f"problem = {_toml_value(entry.problem)}",
        f"planner = {_toml_value(entry.planner)}",
        f"variant = {_toml_value(entry.variant)}",
        f"slow = {_toml_value(entry.slow)}",
        f"solve_time_s = {_toml_value(round(entry.solve_time_s, 3))}",
        f"digest = {_toml_value(entry_digest(entry))}",
        "",
        "[options]",
    ]
    lines += [f"{k} = {_toml_value(v)}" for k, v in sorted(entry.options.items()) if v is not None]
    for v in entry.values:
        lines += [
            "",
            "[[value]]",
            f"path = {_toml_value(v.path)}",
            f"value = {_toml_value(v.value)}",
            f"rtol = {_toml_value(float(v.rtol))}",
            f"atol = {_toml_value(float(v.atol))}",
            f"reason = {_toml_value(v.reason)}",
        ]
    return "\n".join(lines) + "\n"


_ENTRY_KEYS = frozenset({"problem", "planner", "variant", "slow", "solve_time_s", "digest", "options", "value"})
_VALUE_KEYS = frozenset({"path", "value", "rtol", "atol", "reason"})


def _check_entry_types(path: Path, data: dict) -> None:
    """Refuse what the writer never writes: unknown keys, a non-boolean ``slow``, a number as text."""
    unknown = sorted(set(data) - _ENTRY_KEYS)
    if unknown:
        raise PlannerError(f"{path}.{unknown[0]}: unknown key in a reference entry")
    if not isinstance(data.get("slow", False), bool):
        raise PlannerError(f"{path}.slow: expected true or false, got {data['slow']!r}")
    for i, v in enumerate(data.get("value", [])):
        where = f"{path}.value[{i}]"
        if not isinstance(v, dict):
            raise PlannerError(f"{where}: expected a table")
        extra = sorted(set(v) - _VALUE_KEYS)
        if extra:
            raise PlannerError(f"{where}.{extra[0]}: unknown key in a reference value")
        for key in ("value", "rtol", "atol"):
            if key in v and (isinstance(v[key], bool) or not isinstance(v[key], (int, float))):
                raise PlannerError(f"{where}.{key}: expected a number, got {v[key]!r}")


def read_entry(path: Path) -> Entry:
    """Load one reference file; a malformed file is a PlannerError naming it and the key."""
    data = read_toml(path)
    _check_entry_types(path, data)
    try:
        values = tuple(
            RefValue(str(v["path"]), float(v["value"]), float(v["rtol"]), float(v["atol"]), str(v["reason"]))
            for v in data.get("value", [])
        )
        return Entry(
            problem=str(data["problem"]),
            planner=str(data["planner"]),
            variant=str(data.get("variant", "")),
            options=dict(data.get("options", {})),
            slow=bool(data.get("slow", False)),
            solve_time_s=float(data.get("solve_time_s", 0.0)),
            values=values,
            path=Path(path),
            digest=str(data.get("digest", "")),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise PlannerError(f"{path}: malformed reference entry: {exc!r}") from None


def load_entries(directory: Path | None = None) -> list[Entry]:
    """Every entry under ``directory`` (default ``results/reference/``), sorted by id."""
    directory = Path(directory or REFERENCE_DIR)
    return sorted((read_entry(p) for p in directory.glob("*.toml")), key=lambda e: e.id)
