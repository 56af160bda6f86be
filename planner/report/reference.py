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

:func:`update_reference` (``planner reference update``) is the only writer.
:func:`assert_near_equal` follows OpenMDAO's helper of the same name: the check is
``|actual - desired| <= max(rtol * |desired|, atol)``, and a failure names the entry,
the value and both numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from planner import solving
from planner.config import read_toml
from planner.errors import PlannerError
from planner.model.robot import REPO_ROOT
from planner.options import Options
from planner.problems import list_problems, load_problem
from planner.record import write_text_atomic
from planner.report.grid import reduced_grid
from planner.report.paper import metric_value

REFERENCE_DIR = REPO_ROOT / "results" / "reference"

# an entry whose solve took longer than this at update time is marked slow (CI skips it)
SLOW_S = 10.0
# a solve longer than this is not re-run for a warm time: compiling the robot functions
# (about 77 s per robot, measured) is then a small part of it, and the re-run doubles a long update
REPEAT_MAX_S = 600.0

# metrics whose value is noise, not a result: never regressed. max_reactionless_residual
# and the NLP's switch_mismatch_rad and rl_integration_defect_rad are round-off or
# integration error (1e-15..1e-5; the planners' own tests bound them); argmin_q can jump
# between symmetric, equal minima of a sweep on round-off.
_SKIP_METRICS = frozenset({"max_reactionless_residual", "switch_mismatch_rad", "rl_integration_defect_rad", "argmin_q"})

# the validity block's numbers that are regressed (the violations follow from them)
_VALIDITY_VALUES = (
    "min_clearance_m",
    "joint_limit_margin_rad",
    "max_rate_ratio",
    "max_accel_ratio",
    "max_torque_ratio",
    "max_rw_torque_ratio",
    "max_rw_speed_ratio",
)

# absolute floors by metric name (first match): below these a difference has no physical meaning
_FLOORS = (
    (r"_deg$", 1e-6, "deg", "attitudes below 1e-6 deg are round-off of a reactionless motion"),
    (r"(ratio|reduction)$", 1e-9, "", "a dimensionless ratio; 1e-9 is round-off"),
    (r"^T_", 1e-9, "J", "energies below 1e-9 J (J s) are round-off"),
    (r"torque", 1e-9, "N m", "torques below 1e-9 N m are round-off (zero in free-floating mode)"),
    (r"_rad$", 1e-9, "rad", "angles below 1e-9 rad are round-off"),
    (r"_mm$", 1e-6, "mm", "lengths below 1e-6 mm are round-off"),
    (r"saturated_s$", 2e-3, "s", "a saturated time counts 1 ms control steps: one step either way is 1e-3 s"),
    (r"clearance_m$", 1e-5, "m", "coal's GJK stops at a 1e-6 m tolerance (and warm-starts between calls)"),
    (r"", 1e-9, "", "values below 1e-9 are round-off"),
)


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


# ---------------------------------------------------------------- runs


def entry_options(options: dict, progress: bool = False):
    """The :class:`planner.options.Options` of a stored ``[options]`` table."""
    return Options(
        wheels=bool(options.get("wheels", False)),
        objective=options.get("objective"),
        grid=options.get("grid"),
        progress=progress,
    )


def solve_entry(entry: Entry, problem=None, progress: bool = False) -> dict:
    """A fresh solve of the run behind ``entry``; ``problem`` overrides the named problem (tests)."""
    return solving.solve(
        problem if problem is not None else entry.problem, entry.planner, entry_options(entry.options, progress)
    )


def variant_of(wheels: bool = False, grid: int | None = None) -> str:
    """A run's variant name: ``wheels`` in RW mode, ``grid=N`` on a reduced sweep, else ``""``."""
    return "wheels" if wheels else (f"grid={grid}" if grid is not None else "")


def planned_runs() -> list[tuple[str, str, str, dict]]:
    """Every run the reference holds: (problem, planner, variant, options), over the registry.

    One run per (problem, planner) with the problem's own settings, and one in RW mode
    (variant ``wheels``) per planner of the problem's ``rw_planners``; a problem whose full
    sweep is large (see :func:`planner.report.grid.reduced_grid`) gets a second, reduced-grid
    run, so that CI checks the sweep code on a grid it can afford.
    """

    runs = []
    for name in list_problems():
        prob = load_problem(name)
        grid = reduced_grid(prob)
        for planner in prob.planners:
            runs.append((name, planner, "", {}))
            if grid is not None:
                runs.append((name, planner, variant_of(grid=grid), {"grid": grid}))
        runs += [(name, planner, variant_of(wheels=True), {"wheels": True}) for planner in prob.rw_planners]
    return runs


def _iterations(record: dict) -> int:
    return int(record.get("solver", {}).get("iterations") or 0)


def tolerance(record: dict, path: str) -> tuple[float, float, str]:
    """(rtol, atol, one-line reason) of a regressed value.

    Counts must match exactly. Runs of an iterative solver (IPOPT: ``solver.iterations``
    > 0) get rtol 1e-4 on the cost and 1e-3 on metrics: another platform's BLAS may stop
    at a neighbouring iterate. Every other run (closed-form laws, grid sweeps: fixed
    steps, no iteration) is reproducible to round-off: rtol 1e-6. The absolute floor
    depends on the unit (``_FLOORS``).
    """
    if isinstance(_raw(record, path), int):
        return 0.0, 0.0, "a count: must match exactly"
    atol, unit, why = _floor(path)
    floor = f"floor {atol:g}{' ' + unit if unit else ''}: {why}"
    kind = record.get("solver", {}).get("return_status") or "run"
    if _iterations(record) > 0:
        rtol = 1e-4 if path == "solver.cost" else 1e-3
        return (
            rtol,
            atol,
            f"iterative optimum ({kind}); another platform may stop at a neighbouring iterate: rtol {rtol:g}; {floor}",
        )
    return (
        1e-6,
        atol,
        f"deterministic {kind} computation (fixed steps, no iteration): round-off only, rtol 1e-6; {floor}",
    )


def _floor(path: str) -> tuple[float, str, str]:
    key = path.split(".")[-1].split("[")[0]
    for pattern, atol, unit, why in _FLOORS:
        if re.search(pattern, key):
            return atol, unit, why
    raise AssertionError("unreachable: the last floor matches everything")


def values_of(record: dict) -> list[RefValue]:
    """The regressed values of a record, with tolerances and reasons.

    The optimal cost (``solver.cost``), the deviations, energies and RW torque, every
    scalar extra metric of the problem (C_err means, energy ratios, ...) and the validity
    block's clearance, margin and ratios.
    """
    paths = []
    if metric_value(record, "solver.cost") is not None:
        paths.append("solver.cost")
    for key, val in record.get("metrics", {}).items():
        if key in _SKIP_METRICS:
            continue
        if isinstance(val, list) and 0 < len(val) <= 3 and all(isinstance(x, (int, float)) for x in val):
            paths += [f"metrics.{key}[{i}]" for i in range(len(val))]
        elif isinstance(val, (int, float)) and not isinstance(val, bool):
            paths.append(f"metrics.{key}")
    paths += [f"validity.{key}" for key in _VALIDITY_VALUES if key in (record.get("validity") or {})]
    out = []
    for path in paths:
        value = metric_value(record, path)
        if value is None:
            continue
        rtol, atol, reason = tolerance(record, path)
        out.append(RefValue(path, value, rtol, atol, reason))
    return out


def _raw(record: dict, path: str):
    key = path.split("[")[0].split(".")
    node = record
    for part in key:
        node = node[part]
    return node[int(path.split("[")[1][:-1])] if "[" in path else node


# ---------------------------------------------------------------- files


def _file_name(problem: str, planner: str, variant: str) -> str:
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


def make_entry(problem: str, planner: str, variant: str, options: dict, record: dict) -> Entry:
    """An entry from a fresh record."""
    solve_time = float(record["solver"]["solve_time_s"])
    return Entry(problem, planner, variant, options, solve_time > SLOW_S, solve_time, tuple(values_of(record)))


def warm_solve(problem: str, planner: str, options) -> dict:
    """A solve whose ``solver.solve_time_s`` is a warm one: decides whether the entry is slow.

    The first solve on an empty compile cache also compiles the robot functions (tens of
    seconds for the NLP planners); when it took longer than ``SLOW_S`` (and not longer than
    ``REPEAT_MAX_S``), the run is repeated, now warm, and the second record (same values,
    warm time) is returned.
    """
    record = solving.solve(problem, planner, options)
    if SLOW_S < float(record["solver"]["solve_time_s"]) <= REPEAT_MAX_S:
        record = solving.solve(problem, planner, options)
    return record


def _selected(run, only) -> bool:
    if not only:
        return True
    problem, planner, variant, _ = run
    ids = {problem, f"{problem}/{planner}", f"{problem}/{planner}[{variant}]" if variant else f"{problem}/{planner}"}
    return any(o in ids for o in only)


def update_reference(only: list[str] | None = None, progress: bool = True, directory: Path | None = None) -> list[Path]:
    """Re-solve and rewrite the reference entries (the only writer of ``results/reference/``).

    Parameters
    ----------
    only : list of str, optional
        Entries to update, each ``problem``, ``problem/planner`` or ``problem/planner[variant]``;
        None or empty: every entry, and files of runs that no longer exist are removed.
    progress : bool
        One line per run on stderr (and the planners' own progress bars).
    directory : Path, optional
        Where to write (default ``results/reference/``).

    Returns
    -------
    list of Path
        The files written.
    """
    directory = Path(directory or REFERENCE_DIR)
    runs = [r for r in planned_runs() if _selected(r, only)]
    if only and not runs:
        raise PlannerError(f"reference update --only {' '.join(only)}: matches no (problem, planner) run")
    written = []
    start = time.perf_counter()
    for i, (problem, planner, variant, options) in enumerate(runs, 1):
        label = f"{problem}/{planner}" + (f"[{variant}]" if variant else "")
        if progress:
            print(f"[{i}/{len(runs)}] {label} ...", file=sys.stderr, flush=True)
        record = warm_solve(problem, planner, entry_options(options, progress))
        entry = make_entry(problem, planner, variant, options, record)
        path = directory / _file_name(problem, planner, variant)
        write_text_atomic(path, entry_toml(entry), "reference entry")
        written.append(path)
        if progress:
            flag = " (slow)" if entry.slow else ""
            print(
                f"[{i}/{len(runs)}] {label}: {len(entry.values)} values, {entry.solve_time_s:.2f} s{flag} -> {path.name}",
                file=sys.stderr,
                flush=True,
            )
    if not only:
        for stale in set(directory.glob("*.toml")) - set(written):
            stale.unlink()
    if progress:
        print(f"reference update: {len(written)} entries in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return written
