"""SIGTERM as an exception in the main thread: a terminated run cleans up as on Ctrl-C.

Python's default SIGTERM ends the process at once, leaving a compile's temporary source
in the cache or an atomic write's temporary file behind; raised as :class:`Terminated`,
the ``finally`` clauses and context managers on the way out remove them.
"""

from __future__ import annotations

import contextlib
import signal
import threading

TERMINATED_STATUS = 128 + signal.SIGTERM  # the shell's status of a process ended by SIGTERM


class Terminated(BaseException):
    """SIGTERM arrived (a BaseException, as KeyboardInterrupt: no ``except Exception`` stops it)."""


def _raise(signum, frame):
    raise Terminated


@contextlib.contextmanager
def sigterm_raises():
    """Within the block SIGTERM raises :class:`Terminated` (in the main thread only: Python
    sets signal handlers there; elsewhere the block runs unchanged)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
