"""The commands that read saved records: ``planner plot``, ``planner export`` and
``planner animate --record``; nothing is solved again.

Each record is read by :func:`planner.saved.load_record` (one line for a file that is no
record), its problem is the named problem it names or ``--problem FILE``, and every
output is checked before anything is written.
"""

from __future__ import annotations

from pathlib import Path

from planner.animate import check_view_out
from planner.errors import PlannerError
from planner.export import EXPORT_FORMATS, export_record
from planner.figures import check_plot_dir, write_figures
from planner.model.validity import ANALYSIS_MODE
from planner.record import check_output_file, refuse_protected
from planner.report.plots import plot_compare, plot_record
from planner.saved import load_record, record_problem
from planner.view.scene import write_view


def _loaded(paths, problem=None) -> tuple[list[dict], object]:
    """The records of ``paths`` and their one problem; refused when they are of different
    problems or robots, or one record is given twice."""
    twice = sorted({str(p) for p in paths if list(map(str, paths)).count(str(p)) > 1})
    if twice:
        raise PlannerError(f"{twice[0]}: given more than once")
    records = [load_record(p) for p in paths]
    prob = record_problem(records[0], Path(paths[0]), problem)
    for path, rec in zip(paths[1:], records[1:]):
        if rec["problem"] != records[0]["problem"]:
            raise PlannerError(
                f"{path}.problem: '{rec['problem']}', not '{records[0]['problem']}' as {paths[0]}; "
                "expected records of one problem"
            )
        record_problem(rec, Path(path), problem)  # the same robot
    joints = list(prob.load_robot().arm_joints)
    for path, rec in zip(paths, records):
        if rec.get("mode") != ANALYSIS_MODE and rec["joint_names"] != joints:
            raise PlannerError(f"{path}.joint_names: {rec['joint_names']}; expected the robot's arm joints {joints}")
    return records, prob


def cmd_plot(args) -> int:
    """Figures of saved records: each record's own, and with two or more trajectory records
    the side-by-side deviation and snapshots of ``planner compare --plot``."""
    check_plot_dir(args.out, "--out")
    records, prob = _loaded(args.records, args.problem)
    paths = []
    for rec in records:
        paths += write_figures(plot_record, args.out, rec, prob, what="--out")
    motion = [r for r in records if r.get("mode") != ANALYSIS_MODE]
    if len(motion) > 1:
        paths += write_figures(plot_compare, args.out, motion, prob, what="--out")
    for path in paths:
        print(f"wrote {path}")
    return 0


def cmd_export(args) -> int:
    """A record's samples as CSV or NPZ (:func:`planner.export.export_record`)."""
    check_output_file(args.out)
    refuse_protected(args.out, "--out")
    if Path(args.out).resolve() == Path(args.record).resolve():
        raise PlannerError(f"--out {args.out}: is the record being exported; expected another path")
    record = load_record(args.record)
    if record.get("mode") == ANALYSIS_MODE:
        raise PlannerError(f"{args.record}: an analysis record ({record['planner']}) has no samples to export")
    print(f"wrote {export_record(record, args.out, args.format)}")
    return 0


def animate_records(paths, out, problem=None) -> Path:
    """The 3D view of saved trajectory records (one robot, one problem) in ``out`` (.html)."""
    out = check_view_out(out)
    records, prob = _loaded(paths, problem)
    for path, rec in zip(paths, records):
        if rec.get("mode") == ANALYSIS_MODE:
            raise PlannerError(f"{path}: an analysis record ({rec['planner']}) has no trajectory to show")
    robot = prob.load_robot()
    title = f"{prob.name}: {', '.join(r['planner'] + (' (RW)' if r.get('mode') == 'rw' else '') for r in records)}"
    return write_view(records, robot, out, title=title, limits=prob.resolved_limits(robot))


def add_record_commands(sub) -> None:
    """The ``plot`` and ``export`` subcommands (``animate --record`` is in ``animate``)."""
    s = sub.add_parser("plot", help="figures of saved records (solve --out), without solving again")
    s.add_argument("records", nargs="+", metavar="RECORD", help="record files of one problem")
    s.add_argument("--out", required=True, metavar="DIR", help="directory for the PNG figures")
    s.add_argument("--problem", help="the records' problem file, when it is no named problem")
    s.set_defaults(func=cmd_plot)

    s = sub.add_parser("export", help="a saved record's samples as CSV or NPZ (units in the column names)")
    s.add_argument("record", metavar="RECORD", help="a record file (solve --out)")
    s.add_argument("--format", required=True, choices=EXPORT_FORMATS, help="csv: a header line and one line a sample")
    s.add_argument("--out", required=True, metavar="FILE", help="the file to write")
    s.set_defaults(func=cmd_export)
