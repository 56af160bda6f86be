"""The compiled RK4 stepper (planner.model.stepper) against its Python steps and the
exact solution of a linear ODE, backward steps, a diverging state, and the record's
reactionless integration it now takes."""

import casadi as ca
import numpy as np
import pytest

from planner.errors import PlannerError
from planner.model import trajectory
from planner.model.stepper import RK4_STAGES, RK4Stepper, rk4_step
from planner.planners.nlp import reactionless


def _linear() -> ca.Function:
    """qdot = -p * q + u: q(t) = exp(-p t) q0 for u = 0."""
    q, p, u = ca.SX.sym("q", 2), ca.SX.sym("p", 1), ca.SX.sym("u", 2)
    return ca.Function("linear_rate", [q, p, u], [-p * q + u])


def _steps(n: int, T: float, m: int = 2):
    return np.full(n, T / n), np.zeros((n, 4, m))


def test_compiled_steps_equal_the_python_steps_and_converge_at_fourth_order():
    compiled, python = RK4Stepper(_linear()), RK4Stepper(_linear(), compile=False)
    assert compiled.compiled and not python.compiled
    rng = np.random.default_rng(3)
    h, u = np.full(50, 0.04), rng.normal(size=(50, 4, 2))
    a, b = compiled([1.0, -2.0], [0.7], u, h), python([1.0, -2.0], [0.7], u, h)
    assert np.abs(a - b).max() <= 1e-14 * np.abs(b).max()
    errors = []
    for n in (40, 80):
        h, u = _steps(n, 2.0)
        q = compiled([1.0, -2.0], [3.0], u, h)
        errors.append(np.abs(q[-1] - np.exp(-6.0) * np.array([1.0, -2.0])).max())
    assert 12.0 < errors[0] / errors[1] < 20.0  # 2^4 = 16


def test_backward_steps_return_to_the_start():
    stepper = RK4Stepper(_linear())
    h, u = _steps(400, 1.0)
    forward = stepper([0.3, 0.4], [1.5], u, h)
    back = stepper(forward[-1], [1.5], u, -h)
    assert np.abs(back[-1] - [0.3, 0.4]).max() < 1e-10


def test_a_state_that_is_not_finite_is_reported_not_returned():
    q, p, u = ca.SX.sym("q", 1), ca.SX.sym("p", 1), ca.SX.sym("u", 1)
    blowup = ca.Function("blowup_rate", [q, p, u], [p * q**2])  # q0 = 1: infinite at t = 1
    for compile_ in (True, False):
        stepper = RK4Stepper(blowup, compile=compile_)
        assert stepper([1.0], [1.0], np.zeros((100, 4, 1)), np.full(100, 0.05)) is None
        assert stepper([1.0], [1.0], np.zeros((10, 4, 1)), np.full(10, 0.05)) is not None
    with pytest.raises(ValueError, match="stage controls"):
        stepper([1.0], [1.0], np.zeros((10, 3, 1)), np.full(10, 0.05))


def test_the_records_integration_is_the_null_space_rates_rk4(ets7):
    """reactionless.integrate (compiled steps) equals RK4 steps of the point-by-point
    null-space rate with the control interpolated at every stage time."""
    n = ets7.n
    ns = reactionless.NullSpace(ets7, np.arange(n), np.zeros(n))
    rng = np.random.default_rng(5)
    t_nodes = np.linspace(0.0, 2.0, 5)
    U = 0.2 * rng.normal(size=(5, n))
    q0 = rng.uniform(-1.0, 1.0, n)
    t, q, _ = reactionless.integrate(ns, t_nodes, U, q0, 0.05, backward=False)
    ref = [q0]
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        times = [t[k] + c * h for c in RK4_STAGES]
        ref.append(
            rk4_step(
                lambda x, tk: ns.velocity(x[None], reactionless.control_at(U, t_nodes, np.array([tk])))[0],
                ref[-1],
                h,
                times,
            )
        )
    assert np.abs(q - np.array(ref)).max() <= 1e-13


def test_inputs_of_the_wrong_size_are_refused_and_a_start_that_is_not_finite_is_reported():
    """The C loop reads p and writes m values a stage: a function or an input of another
    size would read or write past its buffers, so both are refused up front."""
    q, p, u = ca.SX.sym("q", 2), ca.SX.sym("p", 1), ca.SX.sym("u", 2)
    with pytest.raises(ValueError, match="expected"):
        RK4Stepper(ca.Function("wide_rate", [q, p, u], [ca.vertcat(q, u)]))
    with pytest.raises(ValueError, match="expected"):
        RK4Stepper(ca.Function("two_input_rate", [q, u], [q + u]))
    h, stages = _steps(5, 1.0)
    for compile_ in (True, False):
        stepper = RK4Stepper(_linear(), compile=compile_)
        with pytest.raises(ValueError, match="p"):
            stepper([1.0, 2.0], [], stages, h)
        with pytest.raises(ValueError, match="q0"):
            stepper([1.0], [1.0], stages, h)
        assert stepper([np.nan, 0.0], [1.0], stages, h) is None
        assert stepper([np.nan, 0.0], [1.0], stages[:0], h[:0]) is None


def test_run_returns_each_steps_first_stage_slope():
    """The slopes :meth:`RK4Stepper.run` returns are f(q_k, p, u_k0), compiled or not, and a
    control of another width than q (here the time alone) is taken."""
    q, p, t = ca.SX.sym("q", 2), ca.SX.sym("p", 1), ca.SX.sym("t", 1)
    f = ca.Function("timed_rate", [q, p, t], [ca.vertcat(ca.sin(t) * q[1], -p * q[0])])
    h = np.full(30, 0.1)
    stages = ((0.1 * np.arange(30))[:, None] + 0.1 * np.asarray(RK4_STAGES))[:, :, None]
    compiled, python = RK4Stepper(f), RK4Stepper(f, compile=False)
    assert compiled.compiled and not python.compiled
    (a, ka), (b, kb) = (s.run([1.0, 0.5], [2.0], stages, h) for s in (compiled, python))
    assert np.abs(a - b).max() <= 1e-14 and np.abs(ka - kb).max() <= 1e-14
    expect = [np.asarray(f(a[k], 2.0, stages[k, 0])).ravel() for k in range(30)]
    assert np.abs(ka - np.array(expect)).max() <= 1e-15


def _timed_law(n: int) -> ca.Function:
    """qdot = cos(t) (A q) + sin(2 t): a time-varying law of n joints."""
    t, q = ca.SX.sym("t"), ca.SX.sym("q", n)
    A = np.random.default_rng(4).normal(size=(n, n)) / n
    return ca.Function("timed_law", [t, q], [ca.cos(t) * ca.mtimes(ca.DM(A), q) + ca.sin(2 * t)])


def test_a_long_law_integration_runs_compiled_to_the_interpreters_last_bit(monkeypatch):
    """From COMPILED_MIN_STEPS steps on, integrate_law takes its steps in C: the same states
    and node rates as the interpreter's steps, bit for bit (no fused multiply-adds), across
    the chunks the steps are taken in; a law that blows up is an error on both paths."""
    law = _timed_law(3)
    built = []
    monkeypatch.setattr(trajectory, "RK4Stepper", lambda f: built.append(RK4Stepper(f)) or built[-1])
    monkeypatch.setattr(trajectory, "CHUNK_STEPS", 700)  # three chunks, the last a short one
    steps = trajectory.COMPILED_MIN_STEPS + 1
    compiled = trajectory.integrate_law(law, [0.1, -0.2, 0.3], 0.5, 0.5 + steps * 1e-3)
    monkeypatch.setattr(trajectory, "COMPILED_MIN_STEPS", 10 * steps)
    assert len(built) == 1 and built[0].compiled, "the long integration should take compiled steps"
    interpreted = trajectory.integrate_law(law, [0.1, -0.2, 0.3], 0.5, 0.5 + steps * 1e-3)
    assert len(built) == 1
    ts = np.linspace(0.5, 0.5 + steps * 1e-3, steps + 1)
    (qa, va), (qb, vb) = compiled.sample(ts), interpreted.sample(ts)
    assert np.array_equal(qa, qb) and np.array_equal(va, vb)
    assert np.abs(np.diff(qa, axis=0)).max() > 1e-4, "the law should move the joints"
    t, q = ca.SX.sym("t"), ca.SX.sym("q", 1)
    blowup = ca.Function("blowup_law", [t, q], [q**2])  # q0 = 1: infinite at t = 1
    for minimum in (1, 10**9):
        monkeypatch.setattr(trajectory, "COMPILED_MIN_STEPS", minimum)
        with pytest.raises(PlannerError, match="non-finite"):
            trajectory.integrate_law(blowup, [1.0], 0.0, 2.0, 1e-3)
