"""The report's solves on several cores: each uncached run in a worker process.

Every solver here is single-threaded (BLAS is pinned to one thread by ``planner``), so a
2-core machine runs two plans at once: the report's NLP plans, 1-2 min each, dominate its
time. Workers are spawned (not forked: CasADi and coal hold threads and file handles), load
the problem from its file and return the record or a one-line error; the parent writes the
records, so the report's files are written by one process only.
"""

from __future__ import annotations

import multiprocessing
import os
import time
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass

from planner.errors import PlannerError
from planner.problems import load_problem
from planner.solving import solve

MAX_WORKERS = 2  # the 2-core machine the project targets; more would share its cores


@dataclass(frozen=True)
class Outcome:
    """One run's result: the record, or the one-line error (and a traceback for a bug)."""

    record: dict | None
    error: str | None
    trace: str | None
    wall_s: float


def one_line(exc: BaseException) -> str:
    """``Type: first line`` of an exception."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"


def solve_one(problem_path: str, planner: str, options) -> Outcome:
    """Solve one run (in a worker or in this process); never raises."""
    start = time.perf_counter()
    try:
        record = solve(load_problem(problem_path), planner, options)
    except Exception as exc:  # a failed run is reported in its row; the report goes on
        trace = None if isinstance(exc, PlannerError) else traceback.format_exc()
        return Outcome(None, one_line(exc), trace, time.perf_counter() - start)
    return Outcome(record, None, None, time.perf_counter() - start)


def worker_count(jobs: int) -> int:
    """Worker processes for ``jobs`` runs: one per core up to ``MAX_WORKERS``, never more than the jobs."""
    return max(1, min(jobs, MAX_WORKERS, os.cpu_count() or 1))


def solve_all(
    jobs: list[tuple[str, str, object]],
    costs: list[float],
    on_done: Callable[[int, Outcome], None],
    worker: Callable[..., Outcome] = solve_one,
    waits: dict[int, tuple[int, Callable[[Outcome], tuple]]] | None = None,
) -> None:
    """Solve ``jobs`` (problem file, planner, options), calling ``on_done(index, outcome)`` as each ends.

    ``costs`` (expected seconds per job): of the jobs ready to start, the most expensive
    starts first, so that the long NLP solves do not end up one after another at the end.
    ``worker`` (a module-level function, sent to the worker processes by name) runs one job.
    ``waits``: job j -> (k, ``prepare``): job j is ready once job k has ended and ``on_done``
    has taken k's outcome; it then runs as ``prepare(k's outcome)`` (its problem file,
    planner and options) in place of ``jobs[j]`` (the list itself is not changed). An
    exception here (SIGTERM, Ctrl-C) cancels the queued jobs and ends the workers at once.
    """
    jobs, waits = list(jobs), dict(waits or {})
    _check_waits(waits, len(jobs))
    after: dict[int, list[int]] = {}
    for j, (k, _) in waits.items():
        after.setdefault(k, []).append(j)
    ready = [k for k in range(len(jobs)) if k not in waits]
    workers = worker_count(len(jobs))

    def finish(i: int, outcome: Outcome) -> None:
        on_done(i, outcome)
        for j in after.get(i, ()):
            jobs[j] = waits[j][1](outcome)
            ready.append(j)

    def take() -> int:
        ready.sort(key=lambda k: (costs[k], -k))  # the most expensive; of equal ones the first
        return ready.pop()

    if workers == 1:
        while ready:
            i = take()
            finish(i, worker(*jobs[i]))
        return
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
    try:
        running: dict = {}
        while ready or running:
            while ready and len(running) < workers:
                i = take()
                running[pool.submit(worker, *jobs[i])] = i
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                finish(running.pop(future), future.result())
    except BaseException:  # SIGTERM, Ctrl-C, a failed callback: stop now, not after the queue
        # the running solves would go on for minutes and the executor has no public way to
        # stop them: its processes (which shutdown() forgets) are ended here
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        raise
    pool.shutdown(wait=True)


def _check_waits(waits: dict, count: int) -> None:
    """ValueError when a wait names no job of the ``count``, or when following the waits from a
    job never reaches one that waits for nothing (it would never run)."""
    for j, (k, _) in waits.items():
        if not (0 <= j < count and 0 <= k < count):
            raise ValueError(f"solve_all: job {j} waits for job {k}; expected jobs 0..{count - 1}")
        seen = {j}
        while k in waits:
            if k in seen:
                raise ValueError(f"solve_all: job {j}'s waits come back to job {k}; it would never run")
            seen.add(k)
            k = waits[k][0]
