"""Chunked, vectorised sweeps of C_err over joint grids, locally or on a Dask cluster.

A sweep is a Cartesian grid of joint angles cut into chunks of consecutive flat
indices. Each chunk is evaluated by the compiled batch map of
:func:`planner.analysis.energy.subchain_map` (C code through :class:`planner.model.codegen.BatchFunction`)
followed by batched numpy eigendecompositions. Locally the chunks run on a thread
pool (the compiled code and numpy's LAPACK loops release the GIL); with a scheduler
address they are mapped over a ``dask.distributed`` cluster. Tasks carry the URDF
text, not a path, so remote workers need no shared file system.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache, partial
from pathlib import Path

import numpy as np

from planner.analysis.energy import cerr_from_outputs, subchain_map
from planner.errors import PlannerError
from planner.model.codegen import BatchFunction
from planner.model.robot import load_robot

# the most configurations one sweep may evaluate: 4x the paper's 6.25e6-point 4-DoF grid.
# A sweep keeps about 40 bytes per point in memory (C_err and its diagnostics, then the
# maps cut from them): 1 GB at the cap; beyond it a run would exhaust the memory.
MAX_SWEEP_POINTS = 25_000_000

# a dask.distributed scheduler address: [protocol://]host:port
_SCHEDULER = re.compile(r"^(?:(?:tcp|tls|ucx|ws|wss|inproc)://)?[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$")


def check_points(points: int, where: str, what: str) -> None:
    """Refuse a sweep of more than ``MAX_SWEEP_POINTS`` configurations (``where``: the key, ``what``: how)."""
    if points > MAX_SWEEP_POINTS:
        raise PlannerError(
            f"{where}: {what} is {float(points):.3g} sweep points, over the limit of {MAX_SWEEP_POINTS:.3g} "
            "(planner.analysis.sweep.MAX_SWEEP_POINTS)"
        )


def check_scheduler(address) -> None:
    """Refuse a scheduler address that is not ``[protocol://]host:port`` (or a ``distributed.Client``)."""
    if address is None or not isinstance(address, str):
        return
    if not _SCHEDULER.match(address):
        raise PlannerError(f"--scheduler: expected a dask scheduler address [tcp://]HOST:PORT, got {address!r}")


@dataclass(frozen=True)
class Grid:
    """A Cartesian grid of joint angles.

    axes : one tuple of values [rad] per swept joint; the first axis varies slowest.
    """

    axes: tuple[tuple[float, ...], ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def points(self, start: int, stop: int) -> np.ndarray:
        """Grid points with flat indices ``start..stop-1``, shape (stop - start, len(axes)) [rad]."""
        idx = np.unravel_index(np.arange(start, stop), self.shape)
        return np.stack([np.asarray(a)[i] for a, i in zip(self.axes, idx)], axis=-1)


def axis_values(lower: float, upper: float, points: int, periodic: bool) -> tuple[float, ...]:
    """``points`` equally spaced values on [lower, upper] ([lower, upper) when ``periodic``) [rad]."""
    if points < 1:
        raise PlannerError(f"a sweep axis needs at least one point, got {points}")
    return tuple(float(v) for v in np.linspace(lower, upper, points, endpoint=not periodic))


@dataclass(frozen=True)
class CerrTask:
    """Everything a worker needs to evaluate C_err on part of a grid (picklable, hashable).

    urdf_text : the robot description (written to a temp file on the worker)
    arm_joints, wheel_joints : joint groups (None: the defaults of ``load_robot``)
    joints : arm-joint indices swept; q_fixed : (n,) angles of the frozen joints [rad]
    compile : compile the map to C (False: CasADi's interpreter, for tiny grids)
    """

    urdf_text: str
    arm_joints: tuple[str, ...] | None
    wheel_joints: tuple[str, ...] | None
    joints: tuple[int, ...]
    q_fixed: tuple[float, ...]
    compile: bool = True


@lru_cache(maxsize=8)
def _evaluator(task: CerrTask):
    """Build (once per process and task) the robot and the batch map of a task."""

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sweep_robot.urdf"
        path.write_text(task.urdf_text)
        robot = load_robot(
            path,
            list(task.arm_joints) if task.arm_joints else None,
            list(task.wheel_joints) if task.wheel_joints is not None else None,
        )
        smap = subchain_map(robot, task.joints, np.asarray(task.q_fixed))
    # one thread per call: parallelism comes from running chunks concurrently
    return BatchFunction(smap.function, threads=1, compile=task.compile)


def cerr_chunk(task: CerrTask, grid: Grid, start: int, stop: int) -> dict[str, np.ndarray]:
    """C_err and its diagnostics at points ``start..stop-1`` of ``grid`` (see ``energy.cerr_from_outputs``)."""
    return cerr_from_outputs(_evaluator(task)(grid.points(start, stop)))


def chunks(total: int, chunk: int) -> list[tuple[int, int]]:
    """Consecutive (start, stop) index ranges covering ``range(total)``."""
    if chunk < 1:
        raise PlannerError(f"sweep chunk size must be positive, got {chunk}")
    return [(s, min(s + chunk, total)) for s in range(0, total, chunk)]


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    # a bar only on a terminal: in a log its carriage-return redraws pile up (and the final one repeats)
    return tqdm(
        total=total,
        desc=desc,
        unit="pt",
        unit_scale=True,
        file=sys.stderr,
        disable=not enabled or not sys.stderr.isatty(),
    )


def run_sweep(
    fn: Callable[[int, int], dict[str, np.ndarray]],
    total: int,
    chunk: int = 200_000,
    scheduler: str | None = None,
    progress: bool = False,
    desc: str = "sweep",
    workers: int | None = None,
) -> dict[str, np.ndarray]:
    """Evaluate ``fn(start, stop)`` over ``range(total)`` in chunks and concatenate the results.

    Parameters
    ----------
    fn : picklable callable (start, stop) -> dict of (stop - start,) arrays
    total : number of points
    chunk : points per chunk
    scheduler : ``dask.distributed`` scheduler address (``tcp://host:port``) or a
        ``distributed.Client``; None runs locally on a thread pool
    progress : show a progress bar on stderr
    workers : local threads (default: the number of CPUs)

    Returns a dict of (total,) arrays in index order.
    """
    spans = chunks(total, chunk)
    results: list[dict | None] = [None] * len(spans)
    with _progress(total, desc, progress) as bar:
        if scheduler is None:
            with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
                futures = [pool.submit(fn, s, e) for s, e in spans]
                for i, fut in enumerate(futures):
                    results[i] = fut.result()
                    bar.update(spans[i][1] - spans[i][0])
        else:
            _run_dask(fn, spans, scheduler, results, bar)
    keys = results[0].keys() if results else ()
    return {k: np.concatenate([r[k] for r in results]) for k in keys}


@contextmanager
def dask_client(scheduler):
    """A ``distributed.Client`` for ``scheduler`` (an address, or a Client that is used as
    is); one it connected itself is closed on exit. An address that does not answer is a
    one-line PlannerError."""
    from distributed import Client

    if isinstance(scheduler, Client):
        yield scheduler
        return
    try:
        client = Client(scheduler, timeout="5s")
    except (OSError, ValueError, TypeError) as exc:
        raise PlannerError(f"cannot connect to dask scheduler '{scheduler}': {exc}") from None
    except Exception as exc:  # a server that is not dask: its reply read as a frame length (MemoryError)
        raise PlannerError(
            f"--scheduler {scheduler}: no dask scheduler answered there ({type(exc).__name__})"
        ) from None
    try:
        yield client
    finally:
        client.close()


def _run_dask(fn, spans, scheduler, results, bar) -> None:
    from distributed import as_completed

    with dask_client(scheduler) as client:
        starts = [s for s, _ in spans]
        stops = [e for _, e in spans]
        futures = client.map(fn, starts, stops, pure=False)
        position = {fut.key: i for i, fut in enumerate(futures)}
        for fut in as_completed(futures):
            i = position[fut.key]
            results[i] = fut.result()
            bar.update(spans[i][1] - spans[i][0])


def sweep_cerr(
    task: CerrTask, grid: Grid, chunk: int = 200_000, scheduler=None, progress: bool = False, desc: str = "C_err"
) -> dict[str, np.ndarray]:
    """C_err over the whole ``grid``: dict of (grid.size,) arrays (see ``cerr_chunk``)."""
    return run_sweep(partial(cerr_chunk, task, grid), grid.size, chunk, scheduler, progress, desc)
