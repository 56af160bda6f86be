"""A start with angular momentum (``[params] momentum``): the drifting base, checked by
invariants computed apart from the planner (Pinocchio's CRBA and centroidal momentum,
scipy's integrator), its records read back, and the refusals where it is not modelled."""

import json
import shutil

import numpy as np
import pinocchio as pin
import pytest
from conftest import crba, one_line
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline, CubicSpline
from scipy.spatial.transform import Rotation

from planner import cli
from planner.analysis import energy_compare
from planner.errors import PlannerError
from planner.model.simulate import pinocchio_momentum, simulate
from planner.model.validity import inverse_dynamics, record_momentum
from planner.options import Options
from planner.planners.maneuvers import make_plan
from planner.problems import load_problem
from planner.saved import load_record
from planner.solving import solve

PROBLEM = "capture-drift"
TOL_DEG = 1e-3


@pytest.fixture(scope="module")
def robot():
    return load_problem(PROBLEM).load_robot()


@pytest.fixture(scope="module")
def records():
    return {name: solve(PROBLEM, name) for name in ("rns-3phase", "joint-interp")}


def _angle_deg(a, b) -> np.ndarray:
    return np.rad2deg((Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude())


def _reintegrate(robot, rec, coupling: bool = True) -> np.ndarray:
    """The base attitude at the record's samples from its joint samples and initial momentum,
    by Pinocchio's CRBA and scipy's DOP853: M_bb [v_b, omega_b] = [0, R^T L] - M_bj qdot with
    L = R(0) L_0 constant (no external torque). ``coupling=False``: the arm's term dropped (the drift)."""
    t, q, qd = (np.asarray(rec[k], dtype=float) for k in ("t", "q", "qdot"))
    quat0 = np.asarray(rec["base_quat"][0])
    inertial = Rotation.from_quat(quat0).apply(rec["initial_momentum"])
    spline = CubicHermiteSpline(t, q, qd)
    tf = np.linspace(t[0], t[-1], 4 * (len(t) - 1) + 1)
    gain, offset = [], []
    for qk, qdk in zip(spline(tf), spline(tf, 1)):
        M = crba(robot, qk)
        inv = np.linalg.inv(M[:6, :6])
        gain.append(inv[3:, 3:].ravel())
        rest = np.concatenate([qdk, np.zeros(robot.nr)])
        offset.append(-(inv @ M[:6, 6:] @ rest)[3:] if coupling else np.zeros(3))
    gain_of, offset_of = CubicSpline(tf, np.array(gain)), CubicSpline(tf, np.array(offset))

    def rhs(_t, x):
        body = Rotation.from_quat(x).inv().apply(inertial)
        w = gain_of(_t).reshape(3, 3) @ body + offset_of(_t)
        qv, qs = x[:3], x[3]
        return 0.5 * np.concatenate([qs * w + np.cross(qv, w), [-qv @ w]])

    sol = solve_ivp(rhs, (t[0], t[-1]), quat0, method="DOP853", t_eval=t, rtol=1e-11, atol=1e-12)
    assert sol.success
    return sol.y.T / np.linalg.norm(sol.y.T, axis=1, keepdims=True)


@pytest.mark.parametrize("planner", ["rns-3phase", "joint-interp"])
def test_capture_record_reintegrates(robot, records, planner):
    """The record's attitude and drift against an independent integration, to 1e-3 deg; its
    deviation metrics are the rotation from that independent drift."""
    rec = records[planner]
    assert rec["initial_momentum"] == [30.0, -20.0, 50.0]
    assert _angle_deg(rec["base_quat"], _reintegrate(robot, rec)).max() < TOL_DEG
    drift = _reintegrate(robot, rec, coupling=False)
    assert _angle_deg(rec["drift_quat"], drift).max() < TOL_DEG
    assert _angle_deg(rec["base_quat"][:1], drift[-1:])[0] > 5.0  # it drifts: ~0.5 deg/s over 30 s
    rel = Rotation.from_quat(drift).inv() * Rotation.from_quat(rec["base_quat"])
    dev = rel.as_euler("ZYX", degrees=True)[:, ::-1]
    m = rec["metrics"]
    assert np.allclose(np.abs(dev).max(axis=0), m["max_dev_deg"], atol=TOL_DEG, rtol=0)
    assert np.allclose(dev[-1], m["final_dev_deg"], atol=TOL_DEG, rtol=0)
    assert m["max_rotation_deg"] == pytest.approx(np.rad2deg(rel.magnitude()).max(), abs=TOL_DEG)


def test_reactionless_phase_follows_the_drift(records):
    """Phase I of the 3-phase method is reactionless: the base follows the drift exactly, while
    joint interpolation over the same span turns it away; the drift itself is degrees."""
    rns, jsc = records["rns-3phase"], records["joint-interp"]
    end = rns["phases"][0]["t1"]
    t = np.asarray(rns["t"])
    first = t <= end
    off_rns = _angle_deg(np.asarray(rns["drift_quat"])[first], np.asarray(rns["base_quat"])[first]).max()
    off_jsc = _angle_deg(np.asarray(jsc["drift_quat"])[first], np.asarray(jsc["base_quat"])[first]).max()
    drifted = _angle_deg(np.asarray(rns["base_quat"])[:1], np.asarray(rns["base_quat"])[first][-1:])[0]
    assert off_rns < 1e-6
    assert off_jsc > 0.1
    assert drifted > 1.0


def test_momentum_is_conserved_in_pinocchio(robot):
    """Pinocchio's centroidal momentum of the simulated state: zero linear momentum, and the
    angular momentum the initial one, rotated to the world by the start attitude, throughout."""
    problem = load_problem(PROBLEM)
    plan = make_plan(problem, robot, Options(), "joint-interp")
    quat0 = Rotation.from_euler("xyz", [20, -30, 45], degrees=True).as_quat()
    body = np.array(problem.params.momentum)
    sim = simulate(robot, plan.traj, dt=1e-3, quat0=quat0, momentum=body)
    index = np.linspace(0, len(sim.t) - 1, 9).astype(int)
    lin, ang, scale = pinocchio_momentum(robot, sim, index)
    want = Rotation.from_quat(quat0).apply(body)
    assert np.abs(lin).max() < 1e-9 * scale.max()
    assert np.abs(ang - want).max() < 1e-9 * np.linalg.norm(want)
    # the same run at zero momentum keeps none, and its drift is the start attitude
    still = simulate(robot, plan.traj, dt=1e-3, quat0=quat0)
    _, ang0, _ = pinocchio_momentum(robot, still, index)
    assert np.abs(ang0).max() < 1e-9 * scale.max()
    assert np.allclose(still.drift_quat, quat0, atol=0, rtol=0)


def test_validity_torques_carry_the_momentum(robot, records):
    """The validity check's joint torques with the momentum: Pinocchio's ABA, from a state
    built here (CRBA, the momentum in the base frame), gives back the record's accelerations;
    without the momentum the torques differ (the drift's gyroscopic terms)."""
    rec = records["joint-interp"]
    t, q, qd = (np.asarray(rec[k], dtype=float) for k in ("t", "q", "qdot"))
    k = np.array([150, 1500, 2500])
    qdd = np.gradient(qd, t, axis=0, edge_order=2)[k]
    body = record_momentum(rec)[k]
    tau = inverse_dynamics(robot, q[k], qd[k], qdd, momentum=body)
    free = inverse_dynamics(robot, q[k], qd[k], qdd)
    assert np.abs(tau - free).max() > 1e-3 * np.abs(tau).max()
    quat = np.asarray(rec["base_quat"])[k]
    model = robot.model.copy()
    model.gravity.setZero()
    data = model.createData()
    idx = robot.velocity_index()
    for i in range(len(k)):
        M = crba(robot, q[k[i]])
        rest = np.concatenate([qd[k[i]], np.zeros(robot.nr)])
        v6 = np.linalg.solve(M[:6, :6], np.r_[np.zeros(3), body[i]] - M[:6, 6:] @ rest)
        v = np.zeros(model.nv)
        v[idx] = np.concatenate([v6, rest])
        effort = np.zeros(model.nv)
        effort[idx[6:]] = tau[i]
        a = pin.aba(model, data, robot.pin_configuration(q[k[i]], quat[i]), v, effort)
        assert np.allclose(a[idx[6 : 6 + robot.n]], qdd[i], rtol=1e-6, atol=1e-9)


def test_saved_capture_record_reads_and_exports(tmp_path, capsys, records):
    """A drifting record written and read back; its export's deviation columns are from the drift."""
    path = tmp_path / "capture.json"
    path.write_text(json.dumps(records["rns-3phase"]))
    rec = load_record(path)
    assert cli.main(["export", str(path), "--format", "csv", "--out", str(tmp_path / "c.csv")]) == 0
    names = (tmp_path / "c.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(tmp_path / "c.csv", delimiter=",", skiprows=1)
    col = names.index("base rotation angle from the drift [deg]")
    drift = data[:, [names.index(f"drift quat {a}") for a in "xyzw"]]
    assert np.array_equal(drift, np.asarray(rec["drift_quat"]))
    assert data[:, col].max() == pytest.approx(rec["metrics"]["max_rotation_deg"], abs=1e-6)
    bad = dict(rec, initial_momentum=[1.0, "x", 2.0])
    path.write_text(json.dumps(bad))
    with pytest.raises(PlannerError, match=r"capture\.json\.initial_momentum: expected three numbers"):
        load_record(path)


def _with_momentum(tmp_path, momentum: str):
    """ptp-3phase with ``momentum`` added to its [params] (its robot beside it)."""
    src = load_problem("ptp-3phase")
    text = src.path.read_text().replace("[params]\n", f"[params]\nmomentum = {momentum}\n", 1)
    shutil.copytree(src.path.parent / "robots", tmp_path / "robots", dirs_exist_ok=True)
    path = tmp_path / "drifting.toml"
    path.write_text(text.replace('name = "ptp-3phase"', 'name = "drifting"'))
    return path


def test_momentum_refused_where_not_modelled(tmp_path, capsys, monkeypatch):
    """The NLP (zero-momentum dynamics) and RW mode refuse a momentum, one line naming the key;
    a malformed momentum is refused at load."""
    path = _with_momentum(tmp_path, "[30.0, -20.0, 50.0]")
    monkeypatch.chdir(tmp_path)
    code = cli.main(["solve", str(path), "--planner", "nlp-3phase", "--out", "x.json"])
    one_line(code, capsys.readouterr().err, "drifting.toml.params.momentum", "nlp-3phase", "zero angular momentum")
    code = cli.main(["solve", str(path), "--wheels", "--out", "x.json"])
    one_line(code, capsys.readouterr().err, "drifting.toml.params.momentum", "--wheels")
    assert not (tmp_path / "x.json").exists()
    for bad, needle in (("[1.0, 2.0]", "momentum"), ('["a", 0, 0]', "momentum"), ("[nan, 0, 0]", "finite")):
        code = cli.main(["solve", str(_with_momentum(tmp_path, bad))])
        one_line(code, capsys.readouterr().err, "params.momentum", needle)
    # a tumble too fast for the simulation step is refused, not integrated into noise
    code = cli.main(["solve", str(_with_momentum(tmp_path, "[1e7, 0, 0]")), "--planner", "joint-interp"])
    one_line(code, capsys.readouterr().err, "drifting.toml.params.momentum: the base turns", "in one 0.001 s")


def no_condition(*args, **kwargs):
    raise AssertionError("a condition ran although a subproblem carries momentum")


def test_energy_compare_refuses_a_drifting_subproblem_before_any_run(tmp_path, capsys, monkeypatch):
    """energy-compare runs RW mode: a subproblem with momentum is refused up front, naming its key."""
    drifting = _with_momentum(tmp_path, "[30.0, -20.0, 50.0]")
    text = load_problem("energy-compare").path.read_text()
    assert 'ptp_problem = "ptp-3phase"' in text
    path = tmp_path / "ec.toml"
    path.write_text(text.replace('ptp_problem = "ptp-3phase"', f'ptp_problem = "{drifting}"'))
    monkeypatch.setattr(energy_compare, "compare_condition", no_condition)
    code = cli.main(["solve", str(path)])
    one_line(code, capsys.readouterr().err, "drifting.toml.params.momentum", "energy-compare", "RW mode")
