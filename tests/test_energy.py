"""Energy analysis (paper section 5): Lambda, C_err and T against independent dense computations."""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import crba, crba_reduced

import planner
from planner import solving
from planner.analysis import analyses, energy, jacobi
from planner.analysis.planar import PlanarModel, planar_urdf, robot_from_text
from planner.analysis.sweep import Grid, axis_values, cerr_chunk, run_sweep
from planner.errors import PlannerError
from planner.model.paths import ROBOTS_DIR
from planner.model.simulate import simulate
from planner.model.trajectory import Trajectory
from planner.options import Options
from planner.problems import load_problem
from planner.record import make_record


# ------------------------------------------------------------ independent references
def crba_blocks(robot, q):
    """The CRBA blocks of M~ (base linear motion eliminated): Mwm, Mwr, Mm, Mr."""
    red = crba_reduced(robot, q)[1]
    n = robot.n
    return {
        "Mwm": red[:3, 3 : 3 + n],
        "Mwr": red[:3, 3 + n :],
        "Mm": red[3 : 3 + n, 3 : 3 + n],
        "Mr": red[3 + n :, 3 + n :],
    }


def crba_lambda(robot, q):
    """Lambda_m, Lambda_r of eq. (15) by dense numpy algebra on the CRBA blocks.

    Wheel rates that cancel the coupling momentum (least squares, minimum norm), then
    the wheels' kinetic energy: Lambda_r = (Mwr^+ Mwm)^T Mr (Mwr^+ Mwm).
    """
    b = crba_blocks(robot, q)
    g = np.linalg.pinv(b["Mwr"]) @ b["Mwm"]
    return b["Mm"], g.T @ b["Mr"] @ g, b


def crba_cerr(robot, q, joints, rows):
    """C_err by SVDs (eq. 16 literally) on the CRBA blocks: v_n of Lambda vs the null space of M~_wm."""
    lam_m, lam_r, b = crba_lambda(robot, q)
    lam = (lam_m + lam_r)[np.ix_(joints, joints)]
    v_min = np.linalg.svd(lam)[2][-1]
    mp = b["Mwm"][np.ix_(rows, joints)]
    v_rlm = np.linalg.svd(mp)[2][-1]
    return abs(v_min @ v_rlm), np.linalg.svd(lam, compute_uv=False)[-1]


def random_q(robot, rng, size):
    return rng.uniform(-np.pi, np.pi, (size, robot.n))


@pytest.fixture(scope="module")
def planar_problem():
    return load_problem("energy-planar-2dof")


@pytest.fixture(scope="module")
def planar_record(planar_problem):
    return solving.solve(planar_problem)


@pytest.fixture(scope="module")
def planar_robot(planar_problem):
    return robot_from_text(planar_urdf(planar_problem.params.model), "planar-2dof")


# ------------------------------------------------------------------ Lambda (eq. 15)
@pytest.mark.parametrize("name", ["ets7", "planar", "cont3"])
def test_lambda_equals_crba(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(3)
    Q = random_q(robot, rng, 40)
    (A,) = robot.reduced_batch(Q)
    lam_m, lam_r = energy.lambdas_batch(A, robot.n, robot.nr)
    linkwise = energy.linkwise_lambda_function(robot)
    for k, q in enumerate(Q):
        ref_m, ref_r, b = crba_lambda(robot, q)
        scale = np.abs(ref_m + ref_r).max()
        assert np.abs(lam_m[k] - ref_m).max() < 1e-10 * scale
        assert np.abs(lam_r[k] - ref_r).max() < 1e-10 * scale
        lm, lr, mwm = (np.array(x) for x in linkwise(q))  # eqs. (9), (22)-(23)
        assert np.abs(mwm - b["Mwm"]).max() < 1e-10 * np.abs(b["Mwm"]).max()
        assert np.abs(lm - ref_m).max() < 1e-10 * scale
        assert np.abs(lr - ref_r).max() < 1e-10 * scale
        # Lambda is symmetric positive definite and Lambda_r is the wheels' energy: PSD
        assert np.linalg.eigvalsh(lam_m[k] + lam_r[k]).min() > 0
        assert np.linalg.eigvalsh(lam_r[k]).min() > -1e-9 * scale


def test_lambda_r_is_paper_form_for_equal_orthogonal_wheels(ets7):
    """Three equal wheels on the base axes: Lambda_r = I_r^-1 M~_wm^T M~_wm (eq. 15)."""
    ir = ets7.wheel_spin_inertia
    assert np.allclose(ir, 0.11)
    q = np.deg2rad([-20, -40, 0, -60, 180, 180, 0])
    _, lam_r, b = crba_lambda(ets7, q)
    assert np.allclose(lam_r, b["Mwm"].T @ b["Mwm"] / 0.11, rtol=1e-10, atol=0)
    # and the foundation's own eq. (15) agrees
    assert np.allclose(np.array(ets7.lambdas(q)[1]), lam_r, rtol=1e-9, atol=1e-9 * np.abs(lam_r).max())


# ------------------------------------------------------------------ C_err (eqs. 16-17)
def test_subchain_map_cerr_equals_dense_svd(ets7, planar_robot):
    rng = np.random.default_rng(5)
    wrist = np.array([np.pi, np.pi, 0.0])
    q_fixed = np.zeros(ets7.n)
    q_fixed[ets7.wrist_index] = wrist
    cases = [(ets7, tuple(ets7.positioning_index), q_fixed), (planar_robot, (0, 1), np.zeros(2))]
    for robot, joints, qf in cases:
        smap = energy.subchain_map(robot, joints, qf)
        X = rng.uniform(-np.pi, np.pi, (300, len(joints)))
        out = energy.cerr_from_outputs(planner.model.codegen.BatchFunction(smap.function)(X))
        for k, x in enumerate(X):
            q = qf.copy()
            q[list(joints)] = x
            c_ref, s_ref = crba_cerr(robot, q, list(joints), list(smap.rows))
            # C_err is a cosine: compare the sines where it matters (near 1 the cosine hides errors)
            assert abs(math.sqrt(max(0.0, 1 - c_ref**2)) - math.sqrt(max(0.0, 1 - out["cerr"][k] ** 2))) < 1e-6
            assert abs(out["sigma_min"][k] - s_ref) < 1e-9 * np.abs(crba_lambda(robot, q)[1]).max() + 1e-9 * s_ref
        sine = np.sqrt(np.clip(1 - out["cerr"] ** 2, 0, None))
        assert np.all(sine <= out["bound"] * (1 + 1e-9) + 1e-12), "Davis-Kahan bound violated"
    assert smap.rows == (2,), "the planar arm couples only the z axis"


def test_jacobi_eigh_matches_numpy():
    import casadi as ca

    rng = np.random.default_rng(7)
    a = ca.SX.sym("a", 4, 4)
    sym = 0.5 * (a + a.T)
    vals, vecs = jacobi.jacobi_eigh_sx(sym)
    f = ca.Function("j", [a], [ca.vertcat(*vals), ca.horzcat(*[ca.vertcat(*c) for c in vecs])])
    for scale in (1.0, 1e6):
        for _ in range(50):
            b = rng.normal(size=(4, 4))
            m = b @ b.T + np.diag([scale, 1, 1, 1e-3])
            w, v = (np.array(x) for x in f(m))
            w = w.ravel()
            order = np.argsort(w)
            assert np.allclose(w[order], np.linalg.eigvalsh(m), rtol=1e-12, atol=1e-13 * np.abs(m).max())
            assert np.allclose(m @ v, v * w, atol=1e-10 * np.abs(m).max())
            assert np.allclose(v.T @ v, np.eye(4), atol=1e-12)


def test_cerr_needs_one_dimensional_rns(ets7):
    with pytest.raises(PlannerError, match="1-D reaction null space"):
        energy.subchain_map(ets7, (0, 1, 2, 3, 4), np.zeros(ets7.n))


# ------------------------------------------------------------------ planar analysis (5.3.1)
def test_shipped_planar_urdf_is_the_problem_model(planar_problem):
    text = planar_urdf(planar_problem.params.model)
    assert (ROBOTS_DIR / "planar-2dof.urdf").read_text() == text
    robot = planar_problem.load_robot()
    assert robot.arm_joints == ("joint1", "joint2") and robot.wheel_joints == ("rw_z",)
    m = planar_problem.params.model
    assert robot.mass == pytest.approx(m.base_mass + m.wheel_mass + 2 * m.link_mass)


def test_planar_mean_cerr_matches_paper(planar_record, planar_problem):
    m = planar_record["metrics"]
    print(
        f"planar: mean C_err {m['mean_cerr']:.6f} (paper 0.9996), min {m['min_cerr']:.4f}, "
        f"offset {planar_problem.params.model.shoulder_offset} m, {m['low_points']} points < {m['low_cerr']}"
    )
    assert m["points"] == 100 * 100
    assert abs(m["mean_cerr"] - 0.9996) <= 5e-4
    assert m["min_cerr"] < 0.5, "the paper reports large errors at two points"
    assert planar_record["t"] == [] and planar_record["q"] == []


def test_planar_low_cerr_only_at_coupling_singularities(planar_record):
    """Low C_err points are the configurations where M~_wm (one row) nearly vanishes."""
    m = planar_record["metrics"]
    th1, th2 = (np.asarray(a) for a in m["axes"])
    cerr = np.asarray(m["cerr_map"])
    det = np.asarray(m["det_map"])
    low = cerr < m["low_cerr"]
    assert 0 < low.sum() < 100
    # every low point lies among the 1 % most singular configurations ...
    assert np.mean(det <= det[low].max()) < 0.01
    assert m["bound_violations"] == 0
    # ... and the most singular grid point is a low point
    assert low.ravel()[np.argmin(det)]
    # theta -> -theta mirrors the arm about the base x axis: the map is symmetric, and the
    # low points form two mirror-image clusters (the paper's "two specific points")
    n = len(th1)
    mirror = (n - np.arange(n)) % n
    assert np.allclose(th1[mirror], -th1) or np.allclose(np.abs(th1[mirror][1:]), np.abs(th1[1:]))
    assert np.allclose(cerr, cerr[np.ix_(mirror, mirror)], atol=1e-9)
    i, j = np.nonzero(low)
    assert np.all(np.sign(th1[i]) == np.sign(th2[j])), "each cluster lies in one quadrant"
    assert (th1[i] > 0).any() and (th1[i] < 0).any()


def test_planar_plots(planar_record, planar_problem, tmp_path):
    from planner.report.energy_plots import plot_analysis

    paths = plot_analysis(planar_record, planar_problem, tmp_path)
    assert len(paths) == 2 and all(p.suffix == ".png" and p.stat().st_size > 10_000 for p in paths)


def test_param_variation_small(planar_record):
    prob = load_problem("energy-param-variation")
    params = dataclasses.replace(prob.params, alpha_points=2, beta_points=2)  # alpha, beta in {0.1, 1}, {0.5, 1}
    rec = solving.solve(dataclasses.replace(prob, params=params), options=Options(grid=100))
    m = rec["metrics"]
    z = np.asarray(m["mean_cerr_map"])
    assert z.shape == (2, 2) and m["alpha"] == [0.1, 1.0] and m["beta"] == [0.5, 1.0]
    # alpha = beta = 1 is the unscaled model of energy-planar-2dof
    assert z[1, 1] == pytest.approx(planar_record["metrics"]["mean_cerr"], abs=1e-12)
    assert np.all((z > 0.9) & (z <= 1.0))


def test_scaled_planar_model_masses():
    model = PlanarModel()
    robot = robot_from_text(planar_urdf(model, alpha=0.3, beta=0.5))
    assert robot.mass == pytest.approx(model.base_mass + model.wheel_mass + 2 * 0.3 * model.link_mass)
    # the arm's own inertia about joint 1 at q = 0 (two rods in line, l* = 0.5): rod formulas
    lam_m, _ = energy.lambdas_batch(robot.reduced_batch(np.zeros((1, 2)))[0], 2, 1)
    m, l, i = 0.3 * 100.0, 0.5, 8.3 * 0.3 * 0.25
    # without base motion: I1 + I2 + m (l/2)^2 + m (3 l / 2)^2; the base's recoil only lowers it
    fixed = 2 * i + m * (l / 2) ** 2 + m * (1.5 * l) ** 2
    assert 0.8 * fixed < lam_m[0, 0, 0] < fixed


# ------------------------------------------------------------------ spatial analysis (5.3.2)
def test_spatial_small_grid_and_plots(tmp_path):
    prob = load_problem("energy-spatial-4dof")
    rec = solving.solve(prob, options=Options(grid=8))
    m = rec["metrics"]
    assert m["points"] == 8**4 and m["grid"] == [8, 8, 8, 8]
    assert 0.9 < m["mean_cerr"] <= 1.0 and m["bound_violations"] == 0
    ax = m["axes"]
    assert ax[0][0] == pytest.approx(-np.pi) and ax[0][-1] < np.pi  # periodic: no duplicate end
    assert ax[1][0] == pytest.approx(-np.pi / 2) and ax[1][-1] == pytest.approx(np.pi / 2)
    assert [s["theta1"] for s in m["slices"]] == [0.0, 0.523]
    from planner.report.energy_plots import plot_analysis

    assert len(plot_analysis(rec, prob, tmp_path)) == 2


def test_dask_cluster_equals_local_run():
    distributed = pytest.importorskip("distributed")
    prob = load_problem("energy-spatial-4dof")
    robot = prob.load_robot()
    task = analyses.spatial_task(robot, prob.params)
    p = prob.params
    axes = tuple(axis_values(lo, hi, 7, per) for lo, hi, per in zip(p.lower, p.upper, p.periodic))
    grid = Grid(axes)
    from functools import partial

    fn = partial(cerr_chunk, task, grid)
    local = run_sweep(fn, grid.size, chunk=500)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep(fn, grid.size, chunk=500, scheduler=cluster.scheduler_address)
        # and through the planner with --scheduler
        params = dataclasses.replace(prob.params, chunk=300, slices=())
        small = dataclasses.replace(prob, params=params)
        rec_d = solving.solve(small, options=Options(grid=5, scheduler=cluster.scheduler_address))
    rec_l = solving.solve(small, options=Options(grid=5))
    for key in local:
        assert np.array_equal(local[key], remote[key]), key
    assert rec_d["metrics"]["mean_cerr"] == rec_l["metrics"]["mean_cerr"]
    assert rec_d["metrics"]["projections"] == rec_l["metrics"]["projections"]


def test_bad_scheduler_address_is_one_line_error():
    prob = load_problem("energy-planar-2dof")
    with pytest.raises(PlannerError, match="dask scheduler"):
        solving.solve(prob, options=Options(grid=4, scheduler="tcp://127.0.0.1:9"))


# ------------------------------------------------------------------ T_sum, T_max (eqs. 24-26)
def wavy(q0, amplitude=0.3, period=20.0):
    q0 = np.asarray(q0, dtype=float)
    w = 2 * np.pi / period * (1 + np.arange(q0.size))[None, :] * 0.5
    phase = np.linspace(0, 2, q0.size)[None, :]

    def sampler(ts):
        arg = w * ts[:, None] + phase
        return q0 + amplitude * (np.sin(arg) - np.sin(phase)), amplitude * w * np.cos(arg)

    return Trajectory(0.0, period, sampler)


def test_energy_series_and_record_costs_equal_dense(ets7):
    q0 = np.deg2rad([90, -30, 0, -70, 180, -30, 0])
    traj = wavy(q0)
    t = np.linspace(0, 20, 2001)
    q, qd = traj.sample(t)
    T = energy.energy_series(ets7, q, qd)
    for k in range(0, len(t), 200):
        lm, lr, _ = crba_lambda(ets7, q[k])
        assert T[k] == pytest.approx(0.5 * qd[k] @ (lm + lr) @ qd[k], rel=1e-10)
    t_sum, t_max = energy.energy_costs(t, T)
    assert t_max == T.max() and t_sum == pytest.approx(np.trapezoid(T, t), rel=1e-14)
    # a record in RW mode (1 kHz simulation, 0.01 s samples): eqs. (24)-(25) recomputed from q, qdot
    sim = simulate(ets7, traj, dt=1e-3, wheels=True)
    assert np.allclose(sim.energy[::100], T[::10], rtol=1e-9)
    rec = make_record("test", "wavy", ets7, sim, [], {"status": "success"})
    again = energy.record_energy(rec)
    assert again["T_sum"] == pytest.approx(rec["metrics"]["T_sum"], rel=1e-4)
    assert again["T_max"] == pytest.approx(rec["metrics"]["T_max"], rel=1e-4)
    # the wheels carry almost all of it (eq. 23: Lambda_r >> Lambda_m)
    lam_m = np.array([crba_lambda(ets7, x)[0] for x in q[::100]])
    lam_m_part = 0.5 * np.einsum("ki,kij,kj->k", qd[::100], lam_m, qd[::100])
    assert T[::100].sum() > 10 * lam_m_part.sum()


def crba_held_wheels(robot, q, qdot):
    """Wheel rates (nr,) and generalized wheel momenta dT/dphidot (nr,) that hold the base still
    (omega_b = 0, zero linear and angular momentum), solved on Pinocchio's CRBA."""
    M = crba(robot, q)
    n = robot.n
    free = np.r_[0:3, 6 + n : 6 + n + robot.nr]  # v_b and phidot; omega_b = 0
    x = np.zeros(len(M))
    x[6 : 6 + n] = qdot
    x[free] = np.linalg.solve(M[:6, free], -M[:6, 6 : 6 + n] @ qdot)
    return x[6 + n :], M[6 + n :] @ x


def test_simulated_wheels_hold_base_pinocchio(ets7):
    """RW mode, ideal wheels: the eq. (26) wheel rates and torques of the simulation against Pinocchio.

    The wheel rates give zero total angular momentum with omega_b = 0, the wheels' energy is the
    Lambda_r part of eq. (15), and each step's torque changes the wheel momenta by what the next
    node needs: tau = -d/dt (M~_wm qdot) for wheels on the base axes.
    """
    q0 = np.deg2rad([-20, -40, 0, -60, 180, 180, 0])
    h = 5e-3
    sim = simulate(ets7, wavy(q0), dt=h, wheels=True, wheel_limits=(np.inf, np.inf))
    q, qd, phidot, torque = sim.q, sim.qdot, sim.wheel_rate, sim.wheel_torque
    assert len(sim.t) == 4001 and not sim.saturated.any()
    assert np.abs(sim.omega).max() < 1e-12
    data = ets7.model.createData()
    for k in range(0, len(sim.t) - 1, 400):
        phid_ref, s_ref = crba_held_wheels(ets7, q[k], qd[k])
        assert np.abs(phidot[k] - phid_ref).max() < 1e-9 * np.abs(phid_ref).max()
        M = crba(ets7, q[k])
        rest = np.concatenate([sim.omega[k], qd[k], phidot[k]])
        v_b = -np.linalg.solve(M[:3, :3], M[:3, 3:] @ rest)  # zero linear momentum
        v = ets7.pin_velocity(v_b, sim.omega[k], qd[k], phidot[k])
        hg = pin.computeCentroidalMomentum(ets7.model, data, ets7.pin_configuration(q[k]), v)
        assert np.abs(hg.angular).max() < 1e-9 * max(1.0, np.abs(M[3:6, 6 : 6 + ets7.n] @ qd[k]).max())
        # the wheels' kinetic energy is the Lambda_r part of eq. (15)
        _, lr, b = crba_lambda(ets7, q[k])
        assert 0.5 * phidot[k] @ b["Mr"] @ phidot[k] == pytest.approx(0.5 * qd[k] @ lr @ qd[k], rel=1e-9)
        # eq. (26): the held wheel momentum is -M~_wm qdot (equal wheels on the base axes), and the
        # step's torque carries it to the next node's
        assert np.abs(s_ref + b["Mwm"] @ qd[k]).max() < 1e-9 * np.abs(s_ref).max()
        _, s_next = crba_held_wheels(ets7, q[k + 1], qd[k + 1])
        assert np.abs(torque[k] - (s_next - s_ref) / h).max() < 1e-9 * np.abs(torque).max()
    _, mwm = ets7.momentum_batch(q)
    coupling = np.einsum("kij,kj->ki", mwm, qd)
    assert np.allclose(torque, -np.diff(coupling, axis=0) / h, atol=1e-9 * np.abs(torque).max())
    assert np.abs(torque).max() > 1e-3


# ------------------------------------------------------------------ energy comparison (5.5)
def test_energy_compare_ratios(tmp_path):
    prob = load_problem("energy-compare")
    assert len(prob.params.inspection) == 5 and len(prob.params.ptp) == 5
    assert sum(prob.params.ptp_durations) == pytest.approx(100.0)
    rec = solving.solve(prob, options=Options(dt=1e-2))  # 10 ms steps: T agrees with 1 ms to 1e-4
    m = rec["metrics"]
    for row in m["conditions"]:
        print(
            f"{row['task']:10s} {row['name']:26s} T_sum RW/RL {row['T_sum_ratio']:9.4g}  "
            f"T_max RW/RL {row['T_max_ratio']:9.4g}  reduction {100 * row['T_sum_reduction']:5.1f} % / "
            f"{100 * row['T_max_reduction']:5.1f} %"
        )
        # where the wheel class (0.2 N m) holds the base it stays still; where it saturates
        # the base moves, the record says so, and the plan stays within the wheel limits
        for tag in ("rl", "rw"):
            dev = max(abs(x) for x in row[f"{tag}_max_dev_deg"])
            if row[f"{tag}_wheels_hold"]:
                assert dev < 1e-6 and row[f"{tag}_rw_saturated_s"] == 0.0
            else:
                assert dev > 1e-4 and row[f"{tag}_rw_saturated_s"] > 0.0
                assert not any("wheel torque" in v for v in row[f"{tag}_violations"])
                assert any(row["name"] in line for line in m["wheels_cannot_hold"])
        assert row["rl_max_reactionless_residual"] < 1e-4
        assert row["rl_max_rw_torque"] < 1e-2 * row["rw_max_rw_torque"] or row["task"] == "ptp"
    assert m["inspection_T_sum_ratio"] >= 100, "paper: about 1e3 less energy for reactionless inspection"
    assert m["inspection_T_max_ratio"] >= 100
    assert m["ptp_T_sum_reduction"] > 0, "paper: about 40 % less energy for the 3-phase PTP"
    assert m["ptp_T_max_reduction"] > 0
    from planner.report.energy_plots import plot_analysis

    paths = plot_analysis(rec, prob, tmp_path)
    assert [p.name for p in paths] == ["energy-compare_fig18_inspection.png", "energy-compare_fig19_ptp.png"]

    # the figures say which conditions the wheel class cannot hold: exactly those bars are hatched
    from planner.report.energy_plots import SATURATED_HATCH, compare_figure

    for task in ("inspection", "ptp"):
        rows = [r for r in m["conditions"] if r["task"] == task]
        fig = compare_figure(rows, task)
        for ax in fig.axes:
            hatched = [p for p in ax.patches if p.get_hatch() == SATURATED_HATCH and p.get_height() > 0]
            expect = sum(not r[f"{tag}_wheels_hold"] for r in rows for tag in ("rl", "rw"))
            assert len(hatched) == expect
            labels = [t.get_text() for t in ax.texts]
            assert len(labels) == expect and all(s.startswith("sat. ") for s in labels)
