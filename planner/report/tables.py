"""Terminal tables of result records: one row per plan, the scalar figures of an analysis."""

from __future__ import annotations

from planner.model.validity import clearance_text, verdict


def _fmt(v, spec=".4g"):
    if v is None:
        return "-"
    if isinstance(v, (list, tuple)):
        return "/".join(_fmt(x, ".3g") for x in v)
    return format(v, spec)


def _print_analysis(record) -> None:
    """Scalar figures of an analysis record (sweeps and energy tables carry no trajectory)."""
    print(f"{record['problem']} / {record['planner']}")
    for key, val in record["metrics"].items():
        if val is not None and not isinstance(val, (list, dict)):
            print(f"  {key:28s} {_fmt(val, '.6g')}")
    print(f"  {'solve_time_s':28s} {_fmt(record['solver'].get('solve_time_s'), '.3f')}")


def print_table(records) -> None:
    """Print the metric table of trajectory records (and the scalar figures of analysis records) on stdout."""
    analyses = [r for r in records if r.get("mode") == "analysis"]
    for r in analyses:
        _print_analysis(r)
    records = [r for r in records if r.get("mode") != "analysis"]
    if not records:
        return
    head = [
        "planner",
        "mode",
        "max dev r/p/y [deg]",
        "final dev r/p/y [deg]",
        "T_sum",
        "T_max",
        "max RW tau",
        "RL resid",
        "time [s]",
        "status",
        "valid",
        "clearance",
    ]
    rows = []
    for r in records:
        m, s = r["metrics"], r["solver"]
        rows.append(
            [
                r["planner"],
                r.get("mode", "-"),
                _fmt(m.get("max_dev_deg")),
                _fmt(m.get("final_dev_deg")),
                _fmt(m.get("T_sum")),
                _fmt(m.get("T_max")),
                _fmt(m.get("max_rw_torque")),
                _fmt(m.get("max_reactionless_residual"), ".2e"),
                _fmt(s.get("solve_time_s"), ".3f"),
                s.get("status", "-"),
                verdict(r.get("validity")),
                clearance_text(r.get("validity")),
            ]
        )
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
    for row in rows:
        print("  ".join(str(x).ljust(w) for x, w in zip(row, widths)))
