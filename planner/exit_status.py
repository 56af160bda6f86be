"""How a CLI command ends: its exit status and the one stderr line of each way it stops.

Bad input is one ``planner: error:`` line and status 2, whichever layer found it; Ctrl-C
is 130 and SIGTERM 143, as the shell gives for those signals; a closed output pipe stops
quietly, and one that cannot be written (a full disk, ``> /dev/full``) is one line before
any file is written. A path the operating system refuses (a name component over 255 bytes, a
symbolic link loop) is bad input too, wherever it is first used.
"""

from __future__ import annotations

import contextlib
import os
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


def flush_stdout() -> None:
    """Push what was printed to stdout out now: a command prints its result before it
    writes files, so a stdout that cannot take it stops the command with nothing written."""
    sys.stdout.flush()


class _GuardedStdout:
    """stdout whose failed write (a full disk, ``> /dev/full``) is one error line: a
    :class:`PlannerError` naming stdout. A closed pipe stays a :class:`BrokenPipeError`."""

    def __init__(self, stream):
        self._stream = stream

    def _guard(self, method, *args):
        try:
            return method(*args)
        except BrokenPipeError:
            raise
        except OSError as exc:
            # pointed at /dev/null: the interpreter's last flush at exit must not fail again
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
            raise PlannerError(f"stdout: cannot write the command's output ({exc.strerror or exc})") from None

    def write(self, text: str) -> int:
        return self._guard(self._stream.write, text)

    def flush(self) -> None:
        self._guard(self._stream.flush)

    def __getattr__(self, name):
        return getattr(self._stream, name)


@contextlib.contextmanager
def _guarded_stdout():
    stream = sys.stdout
    sys.stdout = _GuardedStdout(stream)
    try:
        yield
    finally:
        sys.stdout = stream


def run_command(command: Callable[[], int]) -> int:
    """Run ``command`` (SIGTERM raising :class:`~planner.terminate.Terminated` within it)
    and return its exit status, or the status of the way it stopped."""
    try:
        with sigterm_raises(), _guarded_stdout():
            status = command()
            flush_stdout()
            return status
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
