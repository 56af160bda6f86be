import os

os.environ.setdefault("MPLBACKEND", "Agg")

# planner before numpy: importing it pins numpy's kernels (planner.numerics)
import planner  # noqa: E402, I001

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
import pytest  # noqa: E402

from planner import registry  # noqa: E402
from planner.model.collision import configurations  # noqa: E402
from planner.problems import load_problem  # noqa: E402

DATA = Path(__file__).parent / "data"


# ------------------------------------------------- independent references shared by the tests
# (imported as ``from conftest import ...``): Pinocchio's CRBA, not the code under test


def crba_batch(robot, Q, data=None) -> np.ndarray:
    """Pinocchio's joint-space inertia (N, nv, nv) at the arm angles Q (N, n) (base at the
    identity pose, wheels at 0), symmetric, ordered [v_b, omega_b, qdot, phidot] (base frame)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    data = robot.model.createData() if data is None else data
    M = np.array([pin.crba(robot.model, data, c) for c in configurations(robot, Q)])  # upper triangles
    M = np.triu(M) + np.swapaxes(np.triu(M, 1), 1, 2)
    idx = robot.velocity_index()
    return M[:, idx][:, :, idx]


def crba(robot, q, data=None) -> np.ndarray:
    """:func:`crba_batch` at one configuration q (n,): (nv, nv)."""
    return crba_batch(robot, np.asarray(q)[None], data)[0]


def crba_reduced(robot, q):
    """(M, reduced): the CRBA of :func:`crba` and its block elimination of the base linear
    velocity, rows/columns [omega_b, qdot, phidot]."""
    M = crba(robot, q)
    return M, M[3:, 3:] - M[3:, :3] @ np.linalg.solve(M[:3, :3], M[:3, 3:])


def crba_base_rates(robot, Q, Qdot, Phidot, data=None) -> np.ndarray:
    """omega_b (N, 3) [rad/s], base frame, from zero linear and angular momentum (CRBA) at
    the arm angles Q, rates Qdot (N, n) and wheel rates Phidot (N, nr)."""
    M = crba_batch(robot, Q, data)
    rest = np.concatenate([np.atleast_2d(Qdot), np.reshape(Phidot, (len(M), -1))], axis=1)
    return np.linalg.solve(M[:, :6, :6], -np.einsum("kij,kj->ki", M[:, :6, 6:], rest)[:, :, None])[:, 3:, 0]


def random_q(robot, rng, size=None):
    """Uniform configurations within the joint limits and [-pi, pi]: (n,), or (size, n)."""
    lo = np.maximum(robot.lower, -np.pi)
    hi = np.minimum(robot.upper, np.pi)
    return rng.uniform(lo, hi, size=(size, robot.n) if size else robot.n)


# ------------------------------------------------- NLP solves of a few seconds


def small_nlp_problem(tmp_path, name: str, max_iter: int, limits: str = "") -> str:
    """ptp-3phase on a coarse mesh with an iteration limit, ``limits`` added to its [limits]: a
    copy under ``tmp_path``."""
    head = load_problem("ptp-3phase").path.read_text().split("\n[nlp]")[0]
    path = tmp_path / f"{name}.toml"
    path.write_text(
        head.replace('name = "ptp-3phase"', f'name = "{name}"').replace("[limits]\n", f"[limits]\n{limits}")
        + f"\n[nlp]\nintervals = [4, 8, 4]\n[nlp.ipopt]\nmax_iter = {max_iter}\n"
    )
    return str(path)


# ------------------------------------------------- hostile input (tests/test_hostile*.py)


def one_line(code, err, *needles) -> str:
    """Exit status 2 and one ``planner: error:`` line on stderr holding every needle; the line."""
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("planner: error: ")
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def no_solve(monkeypatch) -> None:
    """Make any planner call fail the test: the input must be refused before."""

    def boom(*args, **kwargs):
        raise AssertionError("a planner ran although the input is bad")

    names = registry.planner_names()
    monkeypatch.setattr(registry, "planners", lambda: dict.fromkeys(names, boom))


@pytest.fixture(scope="session")
def ets7():
    return planner.load_robot("ets7-7dof")


@pytest.fixture(scope="session")
def planar():
    return planner.load_robot(DATA / "planar2dof.urdf")


@pytest.fixture(scope="session")
def cont3():
    return planner.load_robot(
        DATA / "continuous3dof.urdf", arm_joints=["a1", "a2", "a3"], wheel_joints=["wheel_a", "wheel_b", "wheel_c"]
    )


@pytest.fixture(scope="session")
def orbiter():
    """The third-party-style robot: continuous joints, no wheels, a cylindrical bus."""
    return planner.load_robot("orbiter-7dof")


# a 2000-variable Rosenbrock chain for solve_nlp in a subprocess (about 3000 IPOPT iterations,
# 6 s): the start of the scripts of the signal tests (tests/test_hostile_cli.py, test_nlp_monitor.py)
CHAIN_SCRIPT = """
import io, os, signal, sys, threading, time
from types import SimpleNamespace
import casadi as ca, numpy as np
from planner.planners.nlp.monitor import Monitor
from planner.planners.nlp.solver import solve_nlp
from planner.terminate import Terminated, sigterm_raises
n = 2000
x, p = ca.SX.sym("x", n), ca.SX.sym("p")
f = ca.sum1(100 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2) + p
built = SimpleNamespace(nlp={"x": x, "p": p, "f": f}, bounds={"x0": np.full(n, -1.2), "p": [0.0]},
                        functions={}, param_names=["w_jerk"])
"""
