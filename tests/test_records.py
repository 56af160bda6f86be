"""Every maneuver record re-integrated by an integrator independent of planner.model.simulate.

From the record's own q / qdot (and wheel rates in RW mode) the base rate follows from
zero angular momentum, with the inertia taken from Pinocchio's CRBA directly (not from
the symbolic model the simulator uses); the quaternion ODE dq/dt = q * [omega, 0] / 2
(body rates) is integrated by scipy's DOP853 on a C1 spline of the record, and the
attitude deviation is taken by scipy's Rotation (ZYX). Base quaternions and the
max/final deviation metrics must agree to 1e-3 deg.
"""

import numpy as np
import pytest
from conftest import crba_base_rates
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline, CubicSpline
from scipy.spatial.transform import Rotation

from planner.options import Options
from planner.problems import load_problem
from planner.solving import solve

CASES = [
    ("inspection", "rns-inspection", False),
    ("inspection", "wrist-inverse-jacobian", False),
    ("ptp-3phase", "rns-3phase", False),
    ("ptp-3phase", "joint-interp", False),
    ("ptp-3phase", "inverse-jacobian", False),
    ("ptp-3phase", "transpose-jacobian", False),
    ("deploy-full", "rns-deploy", False),
    ("deploy-partial", "rns-deploy-partial", False),
    ("deploy-partial", "joint-interp", False),
    ("ptp-3phase", "joint-interp", True),
    ("inspection", "wrist-inverse-jacobian", True),
    pytest.param("ptp-3phase", "nlp-3phase", True, marks=pytest.mark.slow),  # planned wheels, 2-3 min
    ("ptp-orbiter", "rns-3phase", False),
    ("deploy-orbiter", "rns-deploy-partial", False),
]
TOL_DEG = 1e-3


@pytest.fixture(scope="module")
def robots():
    """Each problem's robot, loaded once."""
    cache = {}

    def get(problem):
        if problem not in cache:
            cache[problem] = load_problem(problem).load_robot()
        return cache[problem]

    return get


def _reintegrate(robot, rec):
    t = np.asarray(rec["t"])
    q = np.asarray(rec["q"])
    qd = np.asarray(rec["qdot"])
    wr = np.asarray(rec["wheel_rate"]).reshape(len(t), -1)
    spline = CubicHermiteSpline(t, q, qd)
    # base rate on a grid 4x finer than the record, then a cubic spline of it for the ODE
    tf = np.linspace(t[0], t[-1], 4 * (len(t) - 1) + 1)
    qf, qdf = spline(tf), spline(tf, 1)
    wrf = np.stack([np.interp(tf, t, wr[:, k]) for k in range(wr.shape[1])], axis=1) if wr.size else None
    omega = crba_base_rates(robot, qf, qdf, wrf if wrf is not None else np.zeros((len(tf), robot.nr)))
    w_of = CubicSpline(tf, omega)

    def rhs(_t, x):
        w = w_of(_t)
        qv, qs = x[:3], x[3]
        return 0.5 * np.concatenate([qs * w + np.cross(qv, w), [-qv @ w]])

    sol = solve_ivp(
        rhs, (t[0], t[-1]), np.asarray(rec["base_quat"][0]), method="DOP853", t_eval=t, rtol=1e-11, atol=1e-12
    )
    assert sol.success
    return sol.y.T / np.linalg.norm(sol.y.T, axis=1, keepdims=True)


@pytest.mark.parametrize("problem, planner, wheels", CASES)
def test_record_attitude_reintegrates(robots, problem, planner, wheels):
    robot = robots(problem)
    rec = solve(problem, planner, Options(wheels=wheels))
    assert rec["mode"] == ("rw" if wheels else "free-floating")
    t = np.asarray(rec["t"])
    assert np.diff(t).max() <= 0.01 + 1e-9
    quat = _reintegrate(robot, rec)
    ref = np.asarray(rec["base_quat"])
    # angle between the two attitudes at every record sample
    rel = Rotation.from_quat(ref).inv() * Rotation.from_quat(quat)
    assert np.rad2deg(rel.magnitude()).max() < TOL_DEG
    # deviation: ZYX angles of R0^T R (scipy returns yaw, pitch, roll)
    dev = (Rotation.from_quat(quat[:1]).inv() * Rotation.from_quat(quat)).as_euler("ZYX", degrees=True)[:, ::-1]
    m = rec["metrics"]
    assert np.allclose(np.abs(dev).max(axis=0), m["max_dev_deg"], atol=TOL_DEG, rtol=0)
    assert np.allclose(dev[-1], m["final_dev_deg"], atol=TOL_DEG, rtol=0)
