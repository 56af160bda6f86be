"""nlp-3phase / nlp-deploy: IPOPT optimum, reactionless re-sampled phases, attitude, trade-off, mesh, errors.

Every solve is the real planner through the registry (warm start from the RNS planner,
IPOPT, re-sampling by the quintic interpolant, re-simulation). The four optimal plans
are solved once per session; each test reads its invariant off them.
"""

import dataclasses

import numpy as np
import pytest

from planner import cli, nlp
from planner.attitude import quat_conj, quat_exp, quat_mul
from planner.errors import PlannerError
from planner.problems import load_problem
from planner.registry import Options, solve
from planner.transcription import hermite5_weights

# The default-mesh solves take 1-2 min each on 2 cores (see benchmarks/README.md): the
# acceptance tests on them are `slow`; CI runs the coarse-mesh test below instead.
SLOW = pytest.mark.slow

CASES = {"ptp-3phase": ("nlp-3phase", "rns-3phase"), "deploy-partial": ("nlp-deploy", "rns-deploy-partial")}


def peak(rec) -> float:
    """Largest roll/pitch/yaw deviation over the maneuver [deg]."""
    return max(abs(x) for x in rec["metrics"]["max_dev_deg"])


@pytest.fixture(scope="module")
def plans():
    out = {}
    for prob, (planner, rns) in CASES.items():
        out[prob, rns] = solve(prob, rns)
        for objective in ("attitude", "energy"):
            out[prob, objective] = solve(prob, planner, Options(objective=objective))
    return out


def test_quintic_interpolant_reproduces_quintics():
    rng = np.random.default_rng(0)
    p = np.polynomial.Polynomial(rng.normal(size=6))
    data = [p(0), p.deriv()(0), p.deriv(2)(0), p(1), p.deriv()(1), p.deriv(2)(1)]
    s = rng.uniform(0, 1, 50)
    for d in range(4):
        assert np.allclose(hermite5_weights(s, d) @ data, p.deriv(d)(s), atol=1e-10)


@SLOW
@pytest.mark.parametrize("prob", CASES)
@pytest.mark.parametrize("objective", ["attitude", "energy"])
def test_ipopt_succeeds_and_reports(plans, prob, objective):
    rec = plans[prob, objective]
    sol = rec["solver"]
    assert sol["return_status"] == "Solve_Succeeded"
    assert sol["iterations"] > 0 and np.isfinite(sol["cost"])
    assert sol["primal_infeasibility"] < 1e-6 and sol["dual_infeasibility"] < 1e-4
    assert 0 < sol["ipopt_time_s"] <= sol["solve_time_s"]
    assert np.max(np.diff(rec["t"])) <= 0.01 + 1e-9
    q = np.asarray(rec["q"])
    problem = load_problem(prob)
    assert np.allclose(q[0], problem.params.q_i, atol=1e-6) and np.allclose(q[-1], problem.params.q_f, atol=1e-6)
    assert np.allclose(rec["qdot"][0], 0.0, atol=1e-9) and np.allclose(rec["qdot"][-1], 0.0, atol=1e-9)
    # the rate limit of the [nlp] table is imposed at the five samples of every interval;
    # between them the quartic rate of the quintic may bulge slightly beyond it
    vmax = problem.nlp.velocity_limit
    assert np.abs(rec["qdot"]).max() <= vmax * 1.02


@SLOW
@pytest.mark.parametrize("prob", CASES)
@pytest.mark.parametrize("objective", ["attitude", "energy"])
def test_reactionless_on_every_resampled_sample(plans, prob, objective):
    rec = plans[prob, objective]
    assert any(p["reactionless"] for p in rec["phases"])
    # computed by make_record on the 1 kHz re-simulation grid, inside the reactionless phases
    assert rec["metrics"]["max_reactionless_residual"] < 1e-5


def _integrate_attitude(robot, rec, substeps=4):
    """Independent attitude: omega_b from the record's q/qdot, midpoint quaternion steps on a finer grid."""
    t = np.asarray(rec["t"])
    q, qd = np.asarray(rec["q"]), np.asarray(rec["qdot"])
    from planner.simulate import Trajectory

    traj = Trajectory.from_samples(t, q, qd)
    tf = np.linspace(t[0], t[-1], substeps * (len(t) - 1) + 1)
    tm = 0.5 * (tf[:-1] + tf[1:])
    qm, vm = traj.sample(tm)
    mw, mwm = robot.momentum_batch(qm)
    omega = -np.linalg.solve(mw, np.einsum("kij,kj->ki", mwm, vm)[..., None])[..., 0]
    quat = np.empty((len(tf), 4))
    quat[0] = (0, 0, 0, 1)
    steps = quat_exp(omega * np.diff(tf)[:, None])
    for k in range(len(tm)):
        quat[k + 1] = quat_mul(quat[k], steps[k])
    return tf, quat


def _angle_deg(a, b):
    rel = quat_mul(quat_conj(a), b)
    return np.rad2deg(2 * np.arcsin(np.clip(np.linalg.norm(rel[..., :3], axis=-1), 0, 1)))


def _nlerp(t, quat, ts):
    out = np.stack([np.interp(ts, t, quat[:, c]) for c in range(4)], axis=1)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


@SLOW
@pytest.mark.parametrize("prob", CASES)
def test_nlp_attitude_matches_resimulation(plans, prob):
    """The NLP's own quaternion state (attitude objective) equals the re-simulated base attitude."""
    rec = plans[prob, "attitude"]
    t_nodes = np.asarray(rec["metrics"]["nlp_node_t"])
    xi = np.asarray(rec["metrics"]["nlp_base_quat"])
    sim = _nlerp(np.asarray(rec["t"]), np.asarray(rec["base_quat"]), t_nodes)
    assert _angle_deg(xi, sim).max() < 1e-3


@SLOW
@pytest.mark.parametrize("prob", CASES)
def test_record_attitude_matches_independent_integration(plans, prob):
    """Energy plans carry no NLP attitude: integrate omega_b independently from the record."""
    robot = load_problem(prob).load_robot()
    rec = plans[prob, "energy"]
    tf, quat = _integrate_attitude(robot, rec)
    ref = np.asarray(rec["base_quat"])
    assert _angle_deg(quat[::4], ref).max() < 1e-3


@SLOW
def test_deviation_against_rns_and_tradeoff(plans):
    rows = []
    for prob, (_, rns) in CASES.items():
        base, att, en = plans[prob, rns], plans[prob, "attitude"], plans[prob, "energy"]
        rows.append((prob, peak(base), peak(att), peak(en), att["metrics"]["T_sum"], en["metrics"]["T_sum"]))
        # trade-off: each objective wins on its own measure
        assert en["metrics"]["T_sum"] < att["metrics"]["T_sum"]
        assert peak(att) < peak(en)
    print("\nproblem          rns peak  nlp(att) peak  nlp(energy) peak  T_sum att  T_sum energy")
    for r in rows:
        print("{:16s} {:8.4f} {:13.4f} {:17.4f} {:10.1f} {:13.1f}".format(*r))
    ptp, dep = rows
    assert ptp[2] <= 0.5 * ptp[1], f"nlp-3phase {ptp[2]:.3f} deg vs rns-3phase {ptp[1]:.3f} deg"
    assert dep[2] < dep[1], f"nlp-deploy {dep[2]:.3f} deg vs rns-deploy-partial {dep[1]:.3f} deg"


@SLOW
def test_mesh_doubling_changes_cost_below_one_percent(plans):
    """The default mesh is the double of the half mesh solved here: the optimal costs agree to 1 %."""
    problem = load_problem("ptp-3phase")
    fine = plans["ptp-3phase", "attitude"]["solver"]["cost"]
    half = tuple(n // 2 for n in problem.nlp.intervals)
    coarse_problem = dataclasses.replace(problem, nlp=dataclasses.replace(problem.nlp, intervals=half))
    coarse = solve(coarse_problem, "nlp-3phase", Options(objective="attitude"))["solver"]["cost"]
    print(
        f"\nmesh {half} -> {problem.nlp.intervals}: cost {coarse:.6g} -> {fine:.6g} ({100 * abs(fine - coarse) / abs(fine):.3f} %)"
    )
    assert abs(fine - coarse) / abs(fine) < 0.01


def test_infeasible_limit_fails_with_ipopt_status(tmp_path, capsys):
    """A joint limit that excludes q_f: SolverError with IPOPT's status, exit 2, no record."""
    src = load_problem("ptp-3phase").path.read_text()
    head = src.split("\n[nlp]")[0]
    problem_file = tmp_path / "ptp-infeasible.toml"
    problem_file.write_text(
        head + "\n[nlp]\nintervals = [8, 6, 8]\nvelocity_limit = 1.0\nacceleration_limit = 1.5\n"
        "lower_deg = [-100, -90, -360, -315, -360, -360, -360]\n[nlp.ipopt]\nmax_iter = 200\n"
    )
    out = tmp_path / "rec.json"
    code = cli.main(["solve", str(problem_file), "--planner", "nlp-3phase", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code != 0
    assert not out.exists()
    assert "solver status:" in err and "Solve_Succeeded" not in err
    assert len(err.strip().splitlines()) == 1


def test_settings_validation():
    with pytest.raises(PlannerError, match="intervals"):
        nlp.NLPSettings(intervals=(1, 4))
    problem = load_problem("ptp-3phase")
    bad = dataclasses.replace(problem, nlp=dataclasses.replace(problem.nlp, intervals=(10, 10)))
    with pytest.raises(PlannerError, match="one per phase"):
        solve(bad, "nlp-3phase")
    with pytest.raises(PlannerError, match="objective"):
        solve(problem, "nlp-3phase", Options(objective="speed"))


@pytest.mark.parametrize("prob", CASES)
def test_coarse_mesh_solves_reactionless_and_beats_rns(prob):
    """CI-sized run of each planner: a coarse mesh, attitude objective, all invariants checked."""
    planner, rns = CASES[prob]
    problem = load_problem(prob)
    coarse = tuple(max(4, n // 2) for n in problem.nlp.intervals)
    small = dataclasses.replace(problem, nlp=dataclasses.replace(problem.nlp, intervals=coarse))
    rec = solve(small, planner, Options(objective="attitude"))
    base = solve(problem, rns)
    print(
        f"\n{prob} mesh {coarse}: peak {peak(rec):.4f} deg vs {rns} {peak(base):.4f} deg, "
        f"residual {rec['metrics']['max_reactionless_residual']:.2e}, {rec['solver']['iterations']} iterations"
    )
    assert rec["solver"]["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    q = np.asarray(rec["q"])
    assert np.allclose(q[0], problem.params.q_i, atol=1e-6) and np.allclose(q[-1], problem.params.q_f, atol=1e-6)
    assert peak(rec) < peak(base)
    # half mesh: the quintic interpolant leaves ~3e-3 between the collocation points (the
    # acceptance bound 1e-5 on the default mesh is test_reactionless_on_every_resampled_sample)
    assert rec["metrics"]["max_reactionless_residual"] < 1e-2
