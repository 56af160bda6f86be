"""Reaction wheels as hardware: wheel-mode records re-integrated independently, saturation.

The re-integration shares nothing with :mod:`planner.model.simulate`: the base rate at each
record sample comes from Pinocchio's CRBA of the whole robot (free-flyer, arm, wheels as
joints, the wheels at the record's ``wheel_qdot``) by zero total momentum, and the
quaternion is integrated by plain RK4 of qdot = q (x) [omega, 0] / 2 with the rate
interpolated linearly between samples. The record's own attitude must agree with it.
"""

import numpy as np
import pytest
from conftest import crba_base_rates, small_nlp_problem

from planner.errors import PlannerError, SolverError
from planner.model import zero_momentum
from planner.model.attitude import deviation_deg
from planner.model.simulate import simulate
from planner.options import Options
from planner.planners.maneuvers import make_plan
from planner.problems import load_problem
from planner.solving import solve

SUBSTEPS = 10  # RK4 steps per record interval
AGREE_DEG = 1e-3  # the acceptance bound of issue 12


def pinocchio_base_rates(robot, rec) -> np.ndarray:
    """omega_b (N, 3) [rad/s], base frame, from zero total momentum of the full Pinocchio model."""
    return crba_base_rates(robot, rec["q"], rec["qdot"], np.asarray(rec["wheel_qdot"]))


def _quat_mul(a, b):
    (x1, y1, z1, w1), (x2, y2, z2, w2) = a, b
    return np.array(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
    )


def reintegrate(robot, rec) -> np.ndarray:
    """Base quaternions (N, 4) [x, y, z, w] at the record's samples, from its first one."""
    t = np.asarray(rec["t"])
    w = pinocchio_base_rates(robot, rec)
    quat = [np.asarray(rec["base_quat"][0], dtype=float)]

    def f(x, omega):
        return 0.5 * _quat_mul(x, np.r_[omega, 0.0])

    for k in range(len(t) - 1):
        x, h = quat[-1], (t[k + 1] - t[k]) / SUBSTEPS
        if h <= 0:
            quat.append(x)
            continue
        for j in range(SUBSTEPS):
            a, b = j / SUBSTEPS, (j + 1) / SUBSTEPS
            wa, wm, wb = (w[k] + s * (w[k + 1] - w[k]) for s in (a, (a + b) / 2, b))
            k1 = f(x, wa)
            k2 = f(x + h / 2 * k1, wm)
            k3 = f(x + h / 2 * k2, wm)
            k4 = f(x + h * k3, wb)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            x = x / np.linalg.norm(x)
        quat.append(x)
    return np.array(quat)


def disagreement_deg(rec, quat) -> float:
    """Largest roll/pitch/yaw difference [deg] between the record's attitude and ``quat``."""
    own = np.asarray(rec["base_quat"], dtype=float)
    return max(float(np.abs(deviation_deg(np.vstack([own[k], quat[k]]))[1]).max()) for k in range(0, len(own), 7))


@pytest.fixture(scope="module")
def records():
    return {
        "holds": solve("inspection", "rns-inspection", Options(wheels=True)),
        "saturates": solve("ptp-3phase", "joint-interp", Options(wheels=True)),
    }


def test_wheel_mode_record_carries_the_wheels(records):
    for rec in records.values():
        n = len(rec["t"])
        assert rec["mode"] == "rw" and rec["wheel_joint_names"] == ["rw_x", "rw_y", "rw_z"]
        for key in ("wheel_q", "wheel_qdot", "rw_torque"):
            assert np.asarray(rec[key]).shape == (n, 3), key
        # the wheel angles integrate the wheel rates (trapezoid on the record's samples, to its step)
        t, phi, phid = (np.asarray(rec[k]) for k in ("t", "wheel_q", "wheel_qdot"))
        again = np.concatenate([[phi[0]], phi[0] + np.cumsum(np.diff(t)[:, None] * (phid[1:] + phid[:-1]) / 2, 0)])
        assert np.abs(again - phi).max() < 1e-4 * max(1.0, np.abs(phi).max())


@pytest.mark.parametrize("case", ["holds", "saturates"])
def test_reintegration_with_the_wheels_reproduces_the_attitude(records, case):
    rec = records[case]
    robot = load_problem(rec["problem"]).load_robot()
    quat = reintegrate(robot, rec)
    gap = disagreement_deg(rec, quat)
    peak = max(rec["metrics"]["max_dev_deg"])
    print(f"\n{case}: peak deviation {peak:.4g} deg, re-integration differs by {gap:.2e} deg")
    assert gap < AGREE_DEG
    # the check is not vacuous: the same re-integration with the wheels left out disagrees
    locked = dict(rec, wheel_qdot=np.zeros_like(np.asarray(rec["wheel_qdot"])).tolist())
    if case == "saturates":
        assert disagreement_deg(rec, reintegrate(robot, locked)) > 100 * AGREE_DEG


def test_demand_above_the_torque_limit_saturates_and_the_base_moves(records):
    rec = records["saturates"]
    robot = load_problem("ptp-3phase").load_robot()
    limit = robot.wheel_effort_limit
    torque = np.abs(np.asarray(rec["rw_torque"]))
    assert torque.max() == pytest.approx(limit.max(), rel=1e-12)  # at the limit, never beyond
    assert rec["metrics"]["max_rw_torque"] <= limit.max() * (1 + 1e-12)
    assert rec["metrics"]["rw_saturated_s"] > 1.0
    assert max(rec["metrics"]["max_dev_deg"]) > 0.1
    assert rec["validity"]["max_rw_torque_ratio"] <= 1 + 1e-5
    # the same plan with ideal wheels holds the base: the deviation is the saturation's
    problem = load_problem("ptp-3phase")
    plan = make_plan(problem, robot, Options(), "joint-interp")
    ideal = simulate(robot, plan.traj, dt=1e-3, wheels=True, wheel_limits=(np.inf, np.inf))
    assert np.abs(deviation_deg(ideal.quat)).max() < 1e-5
    assert np.abs(ideal.wheel_torque).max() > 20 * limit.max()


def test_wheels_that_hold_do_not_saturate(records):
    rec = records["holds"]
    assert rec["metrics"]["rw_saturated_s"] == 0.0
    assert max(rec["metrics"]["max_dev_deg"]) < 1e-6
    assert rec["validity"]["valid"]


def test_tighter_wheel_limits_from_the_problem_saturate_sooner(tmp_path):
    """[limits] wheel_effort tightens the URDF's: the saturated time grows, the torque stays at the new limit."""
    src = load_problem("ptp-3phase").path.read_text()
    path = tmp_path / "ptp-weak-wheels.toml"
    path.write_text(
        src.replace('name = "ptp-3phase"', 'name = "ptp-weak-wheels"').replace(
            "[limits]\n", "[limits]\nwheel_effort = 0.05\n"
        )
    )
    weak = solve(load_problem(path), "rns-3phase", Options(wheels=True))
    strong = solve("ptp-3phase", "rns-3phase", Options(wheels=True))
    assert np.abs(np.asarray(weak["rw_torque"])).max() == pytest.approx(0.05, rel=1e-12)
    assert weak["metrics"]["rw_saturated_s"] > strong["metrics"]["rw_saturated_s"]


@pytest.mark.parametrize("limits", [(0.0, np.inf), (np.nan, 1.0), (0.2, -1.0)])
def test_wheel_limits_must_be_positive(limits):
    problem = load_problem("inspection")
    robot = problem.load_robot()
    plan = make_plan(problem, robot, Options(), "rns-inspection")
    with pytest.raises(PlannerError, match="wheel_limits: expected positive"):
        simulate(robot, plan.traj, dt=1e-2, wheels=True, wheel_limits=limits)


def test_the_compiled_tracking_takes_the_numpy_steps(monkeypatch):
    """saturated_momenta's C loop against its numpy steps on a demand that saturates both the
    torque (steps of a fast demand) and the speed of the wheels (a demand that runs away):
    the same momenta and torques to round-off, the same saturated steps, the torques within
    the limit."""
    rng = np.random.default_rng(11)
    N, nr, h = 3000, 3, 1e-3
    t = h * np.arange(N + 1)
    demand = np.column_stack([0.05 * np.sin(3 * t), 0.05 * t**2, 0.02 * np.sign(np.sin(0.7 * t))])
    G = np.tile(np.diag([40.0, 50.0, 60.0]), (N + 1, 1, 1)) + 1.0 * rng.normal(size=(N + 1, nr, nr))
    g = 0.1 * rng.normal(size=(N + 1, nr))
    effort, speed = np.array([0.2, 0.2, 0.15]), np.array([1.5, 1e9, 1e9])
    loops = []
    real = zero_momentum._tracking_loop
    monkeypatch.setattr(zero_momentum, "_tracking_loop", lambda: loops.append(1) or real())
    (sc, tc, satc), (sn, tn, satn) = (
        zero_momentum.saturated_momenta(demand, G, g, h, effort, speed, compiled=c) for c in (True, False)
    )
    assert loops == [1], "the first run should take the compiled loop"
    assert np.allclose(sc, sn, rtol=1e-12, atol=1e-14) and np.allclose(tc, tn, rtol=1e-12, atol=1e-14)
    assert np.array_equal(satc, satn) and 0.05 < satc.mean() < 0.95
    assert np.abs(tc).max() <= effort.max() + 1e-15 and np.all(np.abs(tc) <= effort + 1e-15)
    wanted = np.einsum("kij,kj->ki", G, demand) + g
    assert np.abs(wanted[:, 0]).max() > 1.2 * speed[0], "the demand should run wheel 1 past its speed"
    demand[1500, 1] = np.nan  # a NaN demand stays NaN from there on, as in numpy
    (sc, tc, _), (sn, tn, _) = (
        zero_momentum.saturated_momenta(demand, G, g, h, effort, speed, compiled=c) for c in (True, False)
    )
    assert np.array_equal(np.isnan(tc), np.isnan(tn)) and np.isnan(tc[1499:, 1]).all()
    with pytest.raises(ValueError, match="expected G"):
        zero_momentum.saturated_momenta(demand, G[:-1], g, h, effort, speed)


def test_rw_mode_of_the_nlp_starts_from_the_free_floating_plan_or_says_why_not(tmp_path):
    """RW mode solves the free-floating NLP first and starts the NLP with wheels from its
    optimum; when IPOPT does not solve the free-floating NLP (here: three iterations), the
    record's first mesh history entry keeps its status and the NLP with wheels starts from the
    warm start."""
    problem = load_problem(small_nlp_problem(tmp_path, "ptp-rw-start", 3))
    with pytest.raises(SolverError) as err:
        solve(problem, "nlp-3phase", Options(wheels=True))
    history = err.value.record["metrics"]["mesh_history"]
    assert [h.get("free_floating") for h in history] == ["Maximum_Iterations_Exceeded", None]
    # the solver block is the plan with wheels' own: the free-floating solve counts in its entry
    assert [h["iterations"] for h in history] == [3, 3] and err.value.record["solver"]["iterations"] == 3
    assert err.value.record["metrics"]["nlp_start"] == err.value.record["metrics"]["warm_start"] == "rns-3phase"


def test_a_free_floating_plan_is_refused_where_it_is_no_start():
    """Options.free_floating_plan (the report's): only for the NLP planners' RW mode, and only
    the free-floating record of the same planner and problem; each refusal one line, before
    any solve."""
    record = {
        "problem": "ptp-3phase",
        "planner": "nlp-3phase",
        "mode": "free-floating",
        "solver": {"status": "success"},
    }
    with pytest.raises(PlannerError, match=r"^Options.free_floating_plan: expected a record \(dict\)"):
        Options(free_floating_plan="r.json")
    with pytest.raises(PlannerError, match=r"planner 'joint-interp' does not take Options.free_floating_plan"):
        solve("ptp-3phase", "joint-interp", Options(wheels=True, free_floating_plan=record))
    with pytest.raises(PlannerError, match=r"free_floating_plan: only for nlp-3phase in RW mode \(--wheels\)"):
        solve("ptp-3phase", "nlp-3phase", Options(free_floating_plan=record))
    for other in ({**record, "mode": "rw"}, {**record, "solver": {"status": "failed"}}, record):  # the last: no samples
        with pytest.raises(PlannerError, match=r"expected the solved free-floating record of nlp-3phase on ptp-3phase"):
            solve("ptp-3phase", "nlp-3phase", Options(wheels=True, free_floating_plan=other))
    # a record that says the right things but holds no samples: checked as a --warm-start file is
    solved = {**record, "solver": {"status": "success", "return_status": "Solve_Succeeded"}}
    with pytest.raises(
        PlannerError, match=r"free-floating record of nlp-3phase on ptp-3phase: record: missing key 'metrics'"
    ):
        solve("ptp-3phase", "nlp-3phase", Options(wheels=True, free_floating_plan=solved))
