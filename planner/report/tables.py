"""Terminal tables of result records: one row per plan, the scalar figures of an analysis."""

from __future__ import annotations

import math

from planner.model.validity import clearance_text, verdict

# the metric columns of every plan table, the terminal's (planner solve / compare) and the
# report's: the record's metric, its number format (a roll/pitch/yaw vector: .3g each) and
# its header with the unit
METRIC_COLUMNS = (
    ("max_dev_deg", ".3g", "max dev r/p/y [deg]"),
    ("max_rotation_deg", ".3g", "max rot [deg]"),
    ("final_dev_deg", ".3g", "final dev r/p/y [deg]"),
    ("final_rotation_deg", ".3g", "final rot [deg]"),
    ("T_sum", ".4g", "T_sum [J s]"),
    ("T_max", ".4g", "T_max [J]"),
    ("max_rw_torque", ".4g", "max RW torque [N m]"),
    ("max_reactionless_residual", ".2e", "RL resid [-]"),
)
# what only a robot with reaction wheels has: eq. (24)'s energies with the wheels holding
# the base, and the wheels' torque
WHEEL_METRICS = ("T_sum", "T_max", "max_rw_torque")
# the footnote of a table that shows these columns
ROTATION_NOTE = "rot: the base's rotation angle from its start attitude (the geodesic angle of R(0)^T R(t))"
RESIDUAL_NOTE = (
    "RL resid: the largest |M~_wm qdot| / (|M~_wm| |qdot|) over the reactionless phases "
    "(0: the arm turns the base not at all; '-': no reactionless phase)"
)
DRIFT_NOTE = (
    "dev, rot: from the drift where the system carries momentum (ZYX angles and geodesic angle of "
    "R_d(t)^T R(t), R_d the base's motion under that momentum with the arm's coupling removed: what a "
    "reactionless arm leaves), else from the start attitude"
)
TERMINAL_SEP = "/"  # between a vector's entries: compact on a terminal, spaced in the report
REPORT_SEP = " / "


def cell(v, spec: str = ".4g", sep: str = REPORT_SEP) -> str:
    """A table cell of a number (``spec``) or a vector of numbers (each .3g, joined by ``sep``);
    ``-`` for a missing or non-finite number or an empty vector."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, (list, tuple)):
        return sep.join(cell(x, ".3g", sep) for x in v) if v else "-"
    return format(v, spec)


def metric_cells(metrics: dict, sep: str = REPORT_SEP, keys=None) -> list[str]:
    """The :data:`METRIC_COLUMNS` cells of a record's ``metrics`` (only ``keys``, if given)."""
    return [cell(metrics.get(key), spec, sep) for key, spec, _ in METRIC_COLUMNS if keys is None or key in keys]


def metric_keys(records) -> list[str]:
    """The :data:`METRIC_COLUMNS` keys a table of ``records`` shows: the wheel columns only if a
    record's robot has wheels (a record lists them; no record at all: every column)."""
    wheels = not records or any(r.get("wheel_names") for r in records)
    return [key for key, _, _ in METRIC_COLUMNS if wheels or key not in WHEEL_METRICS]


def metric_headers(keys) -> list[str]:
    """The headers (with units) of the metric columns ``keys``."""
    return [h for key, _, h in METRIC_COLUMNS if key in keys]


def table_notes(records) -> list[str]:
    """The footnotes of a plan table of ``records``: what the rotation angle is measured from
    (the drift, if a record's base drifts: it carries ``drift_quat``) and the residual."""
    drifting = any("drift_quat" in r for r in records)
    return [DRIFT_NOTE if drifting else ROTATION_NOTE, RESIDUAL_NOTE]


def _print_analysis(record) -> None:
    """Scalar figures of an analysis record (sweeps and energy tables carry no trajectory)."""
    print(f"{record['problem']} / {record['planner']}")
    for key, val in record["metrics"].items():
        if val is not None and not isinstance(val, (list, dict)):
            print(f"  {key:28s} {cell(val, '.6g', TERMINAL_SEP)}")
    print(f"  {'solve_time_s':28s} {cell(record['solver'].get('solve_time_s'), '.3f')}")


def print_table(records) -> None:
    """Print the metric table of trajectory records (and the scalar figures of analysis records) on stdout."""
    analyses = [r for r in records if r.get("mode") == "analysis"]
    for r in analyses:
        _print_analysis(r)
    records = [r for r in records if r.get("mode") != "analysis"]
    if not records:
        return
    keys = metric_keys(records)
    head = ["planner", "mode", *metric_headers(keys), "time [s]", "status", "valid", "clearance"]
    rows = []
    for r in records:
        m, s = r["metrics"], r["solver"]
        rows.append(
            [
                r["planner"],
                r.get("mode", "-"),
                *metric_cells(m, TERMINAL_SEP, keys),
                cell(s.get("solve_time_s"), ".3f"),
                s.get("status", "-"),
                verdict(r.get("validity")),
                clearance_text(r.get("validity")),
            ]
        )
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
    for row in rows:
        print("  ".join(str(x).ljust(w) for x, w in zip(row, widths)))
    for note in table_notes(records):
        print(note)
