"""A joint trajectory, and its integration from a joint-velocity law ``qdot = law(t, q)``.

:class:`Trajectory` is a C1 interpolant of samples (or of parts joined end to end);
:func:`integrate_law` takes a law's RK4 steps, in compiled C for long integrations
(:class:`planner.model.stepper.RK4Stepper`) and in CasADi's interpreter (``mapaccum``)
for short ones, and :func:`accumulate` is the interpreter's chunked step loop that the
base attitude's integration (:mod:`planner.model.simulate`) shares.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.errors import PlannerError
from planner.model.compiler import find_compiler
from planner.model.stepper import RK4_STAGES, RK4Stepper, rk4_step

# the most steps one simulation or law integration may take: 1000 s at the default 1 ms
# step. The batch matrices take about 3 kB per step (3 GB at the cap); beyond it a run
# would exhaust the memory instead of failing with a message.
MAX_SIM_STEPS = 1_000_000


def step_count(duration: float, dt: float) -> int:
    """Steps of at most ``dt`` covering ``duration`` [s]; PlannerError beyond ``MAX_SIM_STEPS`` or for dt <= 0.

    Every integration over a motion takes this count (a simulation, a law's integration, a
    reactionless phase of the record), and a problem's motion is refused up front by it.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise PlannerError(f"simulation step dt must be a positive number of seconds, got {dt!r}")
    span = duration / dt
    if not np.isfinite(span) or span > MAX_SIM_STEPS:
        raise PlannerError(
            f"{duration:g} s at a {dt:g} s step is {span:.3g} simulation steps, over the limit of "
            f"{MAX_SIM_STEPS:.0e} (planner.model.trajectory.MAX_SIM_STEPS)"
        )
    return max(1, int(np.ceil(span - 1e-9)))


@dataclass(frozen=True)
class Trajectory:
    """A joint trajectory on [t0, t1] with a sampler ``ts (K,) -> (q (K, n), qdot (K, n))``."""

    t0: float
    t1: float
    sampler: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]

    def sample(self, ts) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles and rates at times ``ts`` [s]."""
        return self.sampler(np.clip(np.asarray(ts, dtype=float), self.t0, self.t1))

    @staticmethod
    def from_samples(t, q, qdot) -> Trajectory:
        """Cubic-Hermite (C1) interpolant through nodes ``t`` (K,), ``q``, ``qdot`` (K, n)."""
        t = np.asarray(t, dtype=float)
        q = np.asarray(q, dtype=float)
        qdot = np.asarray(qdot, dtype=float)
        if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
            raise PlannerError("trajectory times must be strictly increasing with at least two samples")

        def sampler(ts):
            k = np.clip(np.searchsorted(t, ts, side="right") - 1, 0, len(t) - 2)
            h = (t[k + 1] - t[k])[:, None]
            s = ((ts - t[k])[:, None]) / h
            s2, s3 = s * s, s * s * s
            qk, qk1, vk, vk1 = q[k], q[k + 1], qdot[k], qdot[k + 1]
            pos = (
                (2 * s3 - 3 * s2 + 1) * qk + (s3 - 2 * s2 + s) * h * vk + (-2 * s3 + 3 * s2) * qk1 + (s3 - s2) * h * vk1
            )
            vel = (
                (6 * s2 - 6 * s) / h * qk
                + (3 * s2 - 4 * s + 1) * vk
                + (6 * s - 6 * s2) / h * qk1
                + (3 * s2 - 2 * s) * vk1
            )
            return pos, vel

        return Trajectory(float(t[0]), float(t[-1]), sampler)

    @staticmethod
    def concatenate(parts: list[Trajectory]) -> Trajectory:
        """Join consecutive trajectories (each starts where the previous ends)."""
        bounds = np.array([p.t1 for p in parts[:-1]])

        def sampler(ts):
            idx = np.searchsorted(bounds, ts, side="left")
            q = v = None
            for i, part in enumerate(parts):
                mask = idx == i
                if not np.any(mask):
                    continue
                qi, vi = part.sample(ts[mask])
                if q is None:
                    q = np.empty((len(ts), qi.shape[1]))
                    v = np.empty_like(q)
                q[mask], v[mask] = qi, vi
            return q, v

        return Trajectory(parts[0].t0, parts[-1].t1, sampler)


# RK4 steps per compiled call: Python runs signal handlers (Ctrl-C, SIGTERM) only between
# calls, and one call over a 999 s law at 1 kHz took minutes
CHUNK_STEPS = 20_000


def accumulate(step: ca.Function, x0: np.ndarray, ts: np.ndarray) -> np.ndarray:
    """(len(ts), n) states x_{k+1} = step(x_k, ts[k]) from ``x0``, in calls of at most
    :data:`CHUNK_STEPS` steps; ``ts`` (N,) or (N, m), one row of parameters per step."""
    out, x = [], x0
    accumulator = functools.cache(step.mapaccum)  # one per chunk length: at most two
    for a in range(0, len(ts), CHUNK_STEPS):
        part = ts[a : a + CHUNK_STEPS]
        xs = np.array(accumulator(len(part))(x, part.reshape(len(part), -1).T)).T
        out.append(xs)
        x = xs[-1]
    return np.vstack(out)


def _rates(law: ca.Function, ts: np.ndarray, qs: np.ndarray) -> np.ndarray:
    """(N, n) rates law(ts[k], qs[k]), in calls of at most :data:`CHUNK_STEPS` nodes."""
    out = []
    mapped = functools.cache(law.map)  # one per chunk length: at most two
    for a in range(0, len(ts), CHUNK_STEPS):
        t, q = ts[a : a + CHUNK_STEPS], qs[a : a + CHUNK_STEPS]
        out.append(np.array(mapped(len(t))(t.reshape(1, -1), q.T)).T)
    return np.vstack(out)


# Laws integrated over at least this many steps take them in compiled C (RK4Stepper): a
# law compiles in 1-2 s (once: the compile cache), which its interpreted steps cost
# beyond a few thousand steps at the 1 ms default; shorter integrations stay interpreted
COMPILED_MIN_STEPS = 2_000


def integrate_law(law: ca.Function, q0, t0: float, t1: float, dt: float = 1e-3) -> Trajectory:
    """Integrate ``qdot = law(t, q)`` by RK4 from ``q0`` over [t0, t1].

    Parameters
    ----------
    law : casadi.Function
        (t scalar [s], q (n,) [rad]) -> qdot (n,) [rad/s].
    q0 : (n,) initial joint angles [rad]
    dt : step [s]; the number of steps is rounded up so the last node is t1.

    Returns a Trajectory through the RK4 nodes, with qdot = law(t_k, q_k). From
    :data:`COMPILED_MIN_STEPS` steps on (and with a C compiler) the steps run compiled, the
    same arithmetic in the same order as the interpreted ones.
    """
    q0 = np.asarray(q0, dtype=float)
    nsteps = step_count(t1 - t0, dt)
    h = (t1 - t0) / nsteps
    ts = t0 + h * np.arange(nsteps + 1)
    if nsteps >= COMPILED_MIN_STEPS and find_compiler():
        qs, qd = _compiled_steps(law, q0, ts, h)
    else:
        qs, qd = _interpreted_steps(law, q0, ts, h)
    if qs is None or not np.all(np.isfinite(qs)):
        raise PlannerError("joint-velocity law produced non-finite joint angles (singular configuration?)")
    return Trajectory.from_samples(ts, qs, qd)


def _interpreted_steps(law: ca.Function, q0: np.ndarray, ts: np.ndarray, h: float):
    """States and rates (N + 1, n) at the nodes ``ts``, the RK4 steps in CasADi's interpreter."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", q0.size)
    stage_times = [t + c * h for c in RK4_STAGES]
    step = ca.Function("rk4", [x, t], [rk4_step(lambda xs, ts: law(ts, xs), x, h, stage_times)])
    qs = np.vstack([q0, accumulate(step, q0, ts[:-1])])
    return qs, _rates(law, ts, qs)


def _compiled_steps(law: ca.Function, q0: np.ndarray, ts: np.ndarray, h: float):
    """States and rates (N + 1, n) at the nodes ``ts``, or (None, None) if a state is not
    finite: compiled RK4 steps, the law's time as the stage control, in calls of at most
    :data:`CHUNK_STEPS` steps (signal handlers run between them)."""
    x, p, t = ca.SX.sym("x", q0.size), ca.SX.sym("p", 0), ca.SX.sym("t")
    stepper = RK4Stepper(ca.Function(law.name(), [x, p, t], [law(t, x)]))
    qs, qd = [q0[None, :]], []
    for a in range(0, len(ts) - 1, CHUNK_STEPS):
        starts = ts[:-1][a : a + CHUNK_STEPS]  # the chunk's step start times
        stages = (starts[:, None] + h * np.asarray(RK4_STAGES))[:, :, None]
        q, slopes = stepper.run(qs[-1][-1], np.zeros(0), stages, np.full(len(starts), h))
        if q is None:
            return None, None
        qs.append(q[1:]), qd.append(slopes)
    qd.append(np.asarray(law(ts[-1], qs[-1][-1])).reshape(1, -1))
    return np.vstack(qs), np.vstack(qd)
