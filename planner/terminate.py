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


SIGNALS = (signal.SIGTERM, signal.SIGINT)


class _Raiser:
    """A SIGTERM / SIGINT handler that raises Terminated / KeyboardInterrupt and remembers
    the signal: CasADi's IPOPT checks for signals between iterations and turns the raised
    exception into its own (the solve ends with NonIpopt_Exception_Thrown), so the caller
    asks afterwards (:func:`raise_if_signalled`). ``raising=False``: it only remembers
    (:func:`deferred`)."""

    def __init__(self, raising: bool = True):
        self.received = None
        self.raising = raising

    def __call__(self, signum, frame):
        self.received = signum
        if self.raising:
            raise _exception(signum)


def _exception(signum) -> type[BaseException]:
    return Terminated if signum == signal.SIGTERM else KeyboardInterrupt


def _received() -> int | None:
    """The SIGTERM or SIGINT that arrived within :func:`sigterm_raises`, or None."""
    for signum in SIGNALS:
        handler = signal.getsignal(signum)
        if isinstance(handler, _Raiser) and handler.received is not None:
            return handler.received
    return None


def signalled() -> bool:
    """A SIGTERM or SIGINT arrived within :func:`sigterm_raises` (and is remembered there)."""
    return _received() is not None


def raise_if_signalled() -> None:
    """Raise Terminated (SIGTERM) or KeyboardInterrupt (SIGINT) when such a signal arrived
    within :func:`sigterm_raises` but the exception was swallowed by C++ code on the way."""
    received = _received()
    if received is not None:
        raise _exception(received)


@contextlib.contextmanager
def deferred():
    """Within the block SIGTERM and SIGINT are only remembered (:func:`signalled` says so);
    on leaving it, one that arrived is delivered again to the handler before (it raises as
    it would have). For code in which a raised exception would be lost: a Python stream that
    C++ writes to drops it and prints its text on C's stdout (IPOPT's log during a watched
    solve, :mod:`planner.planners.nlp.monitor`). In the main thread only."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    recorder = _Raiser(raising=False)
    try:
        with _handled_by(lambda: recorder):
            yield
    finally:
        if recorder.received is not None:
            signal.raise_signal(recorder.received)


@contextlib.contextmanager
def _handled_by(handler_of):
    """Within the block SIGTERM and SIGINT go to ``handler_of()`` (one call per signal), except a
    signal ignored at start (SIGINT of ``cmd &`` in a script), which stays ignored; the
    handlers before are restored on leaving."""
    taken = [s for s in SIGNALS if signal.getsignal(s) is not signal.SIG_IGN]
    previous = {signum: signal.signal(signum, handler_of()) for signum in taken}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@contextlib.contextmanager
def sigterm_raises():
    """Within the block SIGTERM raises :class:`Terminated` and SIGINT KeyboardInterrupt, each
    remembered for :func:`raise_if_signalled` (in the main thread only: Python sets signal
    handlers there; elsewhere the block runs unchanged)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with _handled_by(_Raiser):
        yield
