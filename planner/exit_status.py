"""How a CLI command ends: its exit status and the one stderr line of each way it stops.

Bad input is one ``planner: error:`` line and status 2, whichever layer found it; Ctrl-C
is 130 and SIGTERM 143, as the shell gives for those signals; a closed output pipe stops
quietly. A path the operating system refuses (a name component over 255 bytes, a
symbolic link loop) is bad input too, wherever it is first used.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from planner.errors import PlannerError
from planner.terminate import TERMINATED_STATUS, Terminated, sigterm_raises

INPUT_ERROR_STATUS = 2
INTERRUPTED_STATUS = 130  # 128 + SIGINT
SYMLINK_LOOP = "Symlink loop from "  # the start of Path.resolve()'s RuntimeError (Python 3.11)
QUOTE = "'"


def _error(message: str) -> int:
    """One line: a newline the input put in (a path, a key) is shown escaped."""
    print(f"planner: error: {message}".replace("\r", "\\r").replace("\n", "\\n"), file=sys.stderr)
    return INPUT_ERROR_STATUS


def run_command(command: Callable[[], int]) -> int:
    """Run ``command`` (SIGTERM raising :class:`~planner.terminate.Terminated` within it)
    and return its exit status, or the status of the way it stopped."""
    try:
        with sigterm_raises():
            return command()
    except PlannerError as exc:
        return _error(str(exc))
    except KeyboardInterrupt:
        print("planner: interrupted", file=sys.stderr)
        return INTERRUPTED_STATUS
    except Terminated:
        print("planner: terminated", file=sys.stderr)
        return TERMINATED_STATUS
    except BrokenPipeError:  # output piped into head & co.: stop quietly
        sys.stderr.close()
        return 0
    except OSError as exc:  # a path the system refuses (a name too long)
        if exc.filename is None:
            raise
        return _error(f"{exc.filename}: {exc.strerror or exc}")
    except RuntimeError as exc:
        if not str(exc).startswith(SYMLINK_LOOP):
            raise
        return _error(f"{str(exc)[len(SYMLINK_LOOP) :].strip(QUOTE)}: a symbolic link loop")
