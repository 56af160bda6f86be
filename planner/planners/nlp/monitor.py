"""What a running IPOPT solve shows and keeps.

A :class:`Monitor` stands between IPOPT and the terminal for the length of one solve:

- IPOPT's log (CasADi prints it through Python's ``sys.stdout``) is taken off stdout, so
  that a result table there is never mixed with it; with ``verbose`` (``--verbose``) or a
  print level above 0 in the options it goes to stderr as IPOPT wrote it;
- a progress line on stderr (iteration, objective, primal and dual infeasibility, elapsed
  time) read from IPOPT's own iteration lines: rewritten in place on a terminal, one line
  every :data:`PROGRESS_EVERY_S` otherwise (a log file, a CI job);
- the best iterate IPOPT visited (:class:`BestIterate`, through CasADi's
  ``iteration_callback``), which a failed solve returns instead of nothing.

Nothing here changes an iterate: IPOPT's output and callbacks only observe.
"""

from __future__ import annotations

import contextlib
import re
import sys
import threading
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from planner.terminate import deferred, signalled

PROGRESS_EVERY_S = 5.0  # [s] between progress lines when stderr is no terminal
TTY_REFRESH_S = 0.1  # [s] between rewrites of the progress line on a terminal
CLEAR_LINE = "\r\033[K"  # back to the line's start, and erase it
ITERATION_PRINT_LEVEL = 5  # IPOPT's print level of its per-iteration summary lines
# an IPOPT iteration line: iter (r: restoration), objective, inf_pr, inf_du, lg(mu), ...
_NUMBER = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|nan|inf)"
# (IPOPT writes "%4dr%14.7e" in its restoration phase: no space before a wide objective)
ITERATION_LINE = re.compile(rf"^\s*(\d+)(?:(r)|\s)\s*({_NUMBER})\s+({_NUMBER})\s+({_NUMBER})\s+(?:{_NUMBER}|-)")


@dataclass(frozen=True)
class Iteration:
    """One of IPOPT's iteration lines: index, objective, primal and dual infeasibility."""

    index: int
    objective: float
    inf_pr: float
    inf_du: float
    restoration: bool

    @classmethod
    def parse(cls, line: str) -> Iteration | None:
        match = ITERATION_LINE.match(line)
        if match is None:
            return None
        it, r, obj, pr, du = match.groups()
        return cls(int(it), float(obj), float(pr), float(du), r is not None)


@dataclass
class BestIterate:
    """The best iterate seen: the lowest objective among the iterates within ``tol`` of
    feasibility, else the least infeasible one (max bound violation of g, unscaled).

    Fed by CasADi's ``iteration_callback`` (:meth:`callback`) with every iterate's x, f, g.
    """

    lbg: np.ndarray
    ubg: np.ndarray
    tol: float
    x: np.ndarray | None = None
    cost: float = float("nan")
    violation: float = float("inf")
    iteration: int = -1
    seen: int = 0

    def offer(self, x: np.ndarray, f: float, g: np.ndarray) -> None:
        viol = float(np.max(np.maximum(np.maximum(self.lbg - g, g - self.ubg), 0.0), initial=0.0))
        feasible, was = viol <= self.tol, self.violation <= self.tol
        better = (feasible and (not was or f < self.cost)) or (not feasible and not was and viol < self.violation)
        if self.x is None or (np.isfinite(f) and better):
            self.x, self.cost, self.violation, self.iteration = np.array(x, dtype=float), float(f), viol, self.seen
        self.seen += 1

    def callback(self, nx: int, ng: int) -> ca.Callback:
        """A CasADi ``iteration_callback`` that offers each iterate to this keeper."""
        return iterate_callback(self, nx, ng)


def iterate_callback(keeper, nx: int, ng: int) -> ca.Callback:
    """A CasADi ``iteration_callback`` (nx variables, ng rows) that hands each iterate's
    x (nx,), f and g (ng,) to ``keeper.offer(x, f, g)`` and stops the solve on a signal."""
    return _IterateCallback(keeper, nx, ng)


class _IterateCallback(ca.Callback):
    """CasADi's ``iteration_callback``: the inputs are nlpsol's outputs (x, f, g, lam_x,
    lam_g, lam_p); returns 0 (go on)."""

    def __init__(self, keeper, nx: int, ng: int):
        ca.Callback.__init__(self)
        self.keeper, self.nx, self.ng = keeper, nx, ng
        self.construct("best_iterate", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        size = {"x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng, "f": 1}.get(name, 0)
        return ca.Sparsity.dense(size, 1) if size else ca.Sparsity(0, 0)

    def eval(self, arg):
        if signalled():  # a Ctrl-C or SIGTERM the solver swallowed: stop it here (1: stop)
            return [1]
        x, f, g = (np.array(arg[k]).ravel() for k in (0, 1, 2))
        self.keeper.offer(x, float(f[0]) if f.size else float("nan"), g)
        return [0]


@dataclass
class _Sink:
    """A text stream in place of ``sys.stdout`` during a solve: IPOPT's log, line by line."""

    monitor: Monitor
    pending: str = ""

    def write(self, text: str) -> int:
        # no Ctrl-C or SIGTERM raises here (the watched solve defers them): CasADi's writer
        # would drop the exception and print the text on C's stdout
        self.pending += text
        *lines, self.pending = self.pending.split("\n")
        for line in lines:
            self.monitor.line(line)
        return len(text)

    def flush(self) -> None:
        pass


@dataclass
class Monitor:
    """Progress and log of the IPOPT solves of one plan (see the module's docstring).

    label : what the progress line names (e.g. ``nlp-3phase on ptp-3phase``)
    progress : show the progress line on stderr
    verbose : IPOPT's own log on stderr
    stream : where both go (default: ``sys.stderr`` at the time of writing)
    """

    label: str
    progress: bool = False
    verbose: bool = False
    stream: object = None
    start: float = field(default_factory=time.perf_counter)
    last: Iteration | None = None
    stage: str = ""
    shown_at: float = -float("inf")
    dirty: bool = False
    log: bool = False  # IPOPT's log is shown (``verbose``, or a print level the options set)

    @property
    def active(self) -> bool:
        return self.progress or self.log

    def _out(self):
        return self.stream if self.stream is not None else sys.stderr

    def _tty(self) -> bool:
        isatty = getattr(self._out(), "isatty", None)
        return bool(isatty and isatty())

    def ipopt_options(self, options: dict) -> dict:
        """The options of the next solve: IPOPT's log is shown when ``verbose`` or when they
        ask a print level above 0 (on stderr, never stdout); with the log or the progress line
        the print level is at least the one of IPOPT's iteration lines. Off the main thread
        (a dask worker's) nothing is redirected: stdout is the whole process's."""
        if not _main_thread():
            self.log = False
            return options
        level = int(options.get("print_level", 0))
        self.log = self.verbose or level > 0
        if not self.active:
            return options
        return {**options, "print_level": max(level, ITERATION_PRINT_LEVEL)}

    def note(self, text: str) -> None:
        """A stage of the plan (building, a continuation stage, a repair), on the progress line."""
        self.stage = text
        if self.progress:
            self._show(force=True)

    def line(self, text: str) -> None:
        """One line of IPOPT's output."""
        if self.log:
            self._say(text)
        it = Iteration.parse(text)
        if it is not None:
            self.last = it
            if self.progress:
                self._show()
        elif not self.log and "warning" in text.lower():  # CasADi's and IPOPT's warnings stay visible
            self._say(text)

    def _say(self, text: str) -> None:
        """``text`` as a line of its own (in place of a progress line being rewritten)."""
        self._clear()
        print(text, file=self._out(), flush=True)

    def _text(self) -> str:
        elapsed = time.perf_counter() - self.start
        head = f"planner: {self.label}"
        if self.stage:
            head += f" ({self.stage})"
        it = self.last
        if it is None:
            return f"{head}: {elapsed:.0f} s"
        r = "r" if it.restoration else ""
        return (
            f"{head}: iteration {it.index}{r}  objective {it.objective:.6g}  inf_pr {it.inf_pr:.2e}  "
            f"inf_du {it.inf_du:.2e}  {elapsed:.0f} s"
        )

    def _show(self, force: bool = False) -> None:
        now = time.perf_counter()
        out = self._out()
        if self._tty() and not self.log:
            if force or now - self.shown_at >= TTY_REFRESH_S:
                out.write(CLEAR_LINE + self._text())
                out.flush()
                self.shown_at, self.dirty = now, True
        elif force or now - self.shown_at >= PROGRESS_EVERY_S:
            print(self._text(), file=out, flush=True)
            self.shown_at = now

    def _clear(self) -> None:
        if self.dirty:
            self._out().write(CLEAR_LINE)
            self.dirty = False

    def finish(self, status: str) -> None:
        """The last progress line of a solve: its IPOPT status."""
        if self.progress:
            self.stage = status
            if self._tty() and not self.log:
                self._show(force=True)
                self._out().write("\n")
                self.dirty = False
            else:
                print(self._text(), file=self._out(), flush=True)

    @contextlib.contextmanager
    def watching(self):
        """During the block: IPOPT's output through :meth:`line` (never onto stdout)."""
        if not self.active or not _main_thread():
            yield
            return
        sink = _Sink(self)
        # a signal is remembered, not raised, while IPOPT writes: the iteration callback then
        # stops IPOPT, and on leaving the signal raises as it would have
        with deferred(), contextlib.redirect_stdout(sink):
            try:
                yield
            finally:
                if sink.pending:
                    self.line(sink.pending)
                self._clear()


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def quiet() -> Monitor:
    """A monitor that shows nothing (library use, report and suite workers)."""
    return Monitor("")
