"""The CLI's argument checks common to every command: one ``planner: error:`` line for a
usage error, an option that takes a value given at most once, no empty string arguments.
"""

from __future__ import annotations

import argparse

from planner.errors import PlannerError

PROG = "planner"


class _Once(argparse.Action):
    """argparse's ``store``, refusing an option given twice (argparse kept the last one:
    ``--out a --out b`` wrote only b)."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(namespace, self.dest, None) is not self.default:
            parser.error(f"{option_string} given twice; expected it once")
        setattr(namespace, self.dest, values)


class OneLineParser(argparse.ArgumentParser):
    """argparse with one ``planner: error:`` line on stderr for a usage error, and options
    that take a value given at most once (its subcommands inherit both)."""

    def add_argument(self, *args, **kwargs):
        if args and str(args[0]).startswith("-") and "action" not in kwargs:
            kwargs["action"] = _Once
        return super().add_argument(*args, **kwargs)

    def error(self, message: str):
        command = self.prog.removeprefix(PROG).strip()
        where = f"{command}: " if command else ""
        self.exit(2, f"{PROG}: error: {where}{message} (see '{self.prog} --help')\n")


# what a string argument names, for the message refusing it empty (argparse takes '' as given)
_EXPECTED = {
    "robot": "a robot name or URDF path",
    "problem": "a problem name or TOML path",
    "suite": "a suite name or TOML path",
    "planner": "a planner name",
    "out": "a file path",
    "plot": "a directory",
    "scheduler": "a scheduler address",
    "ipopt": "KEY=VALUE",
    "only": "a problem/planner entry",
    "skip": "a planner name",
    "record": "a record file",
    "records": "a record file",
}
_POSITIONAL = ("robot", "problem", "suite")
_DIR_OUT = ("suite", "report", "compare", "plot")  # commands whose --out is a directory


def refuse_empty(args) -> None:
    """Refuse an empty string argument: it would silently mean the default (or the current directory)."""
    for dest, what in _EXPECTED.items():
        value = getattr(args, dest, None)
        if "" in (value if isinstance(value, list) else [value]):
            if dest == "out" and args.command in _DIR_OUT:
                what = "a directory"
            name = dest if dest in _POSITIONAL else f"--{dest}"
            raise PlannerError(f"{name}: expected {what}, got ''")
