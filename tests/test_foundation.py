"""Foundation invariants: symbolic momentum = Pinocchio, RNS algebra, momentum conservation."""

import casadi as ca
import numpy as np
import pytest
from conftest import crba_reduced, random_q

import planner
from planner.errors import PlannerError
from planner.model import rns
from planner.model.attitude import cumulative_product, deviation_deg, quat_exp, quat_mul
from planner.model.simulate import pinocchio_momentum, simulate
from planner.model.trajectory import Trajectory, integrate_law
from planner.model.zero_momentum import wheel_momentum_demand

ROBOTS = ["ets7", "cont3", "planar", "orbiter"]


@pytest.mark.parametrize("name", ROBOTS)
def test_momentum_matrices_equal_pinocchio_crba(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(1)
    Q = random_q(robot, rng, 1000)
    mw_b, mwm_b = robot.momentum_batch(Q)
    worst = 0.0
    for k, q in enumerate(Q):
        M, red = crba_reduced(robot, q)
        mw, mwm = robot.momentum_matrices(q)
        scale = np.abs(red).max()
        err = max(np.abs(mw - red[:3, :3]).max(), np.abs(mwm - red[:3, 3 : 3 + robot.n]).max()) / scale
        err_b = max(np.abs(mw_b[k] - mw).max(), np.abs(mwm_b[k] - mwm).max()) / scale
        if k % 100 == 0:  # the full matrix too: every block, not just the reduced ones
            full = np.array(robot.f_full(q))
            assert np.abs(full - M).max() / np.abs(M).max() < 1e-12, f"{name} config {k}: full inertia differs"
        worst = max(worst, err, err_b)
        assert err < 1e-9, f"{name} config {k}: relative error {err:.2e}"
        assert err_b < 1e-12, f"{name} config {k}: batch differs from single evaluation by {err_b:.2e}"
    print(f"{name}: worst relative error {worst:.2e}")


def test_continuous_joints_have_cos_sin_coordinates(cont3):
    assert cont3.model.nq != cont3.model.nv
    assert cont3.nr == 3 and cont3.n == 3


@pytest.mark.parametrize("seed", range(20))
def test_rns_projector_and_decomposition(ets7, seed):
    q = random_q(ets7, np.random.default_rng(seed))
    _, mwm = ets7.momentum_matrices(q)
    P = rns.projector(mwm)
    assert np.abs(mwm @ P).max() / np.abs(mwm).max() < 1e-10
    assert np.allclose(P @ P, P, atol=1e-10) and np.allclose(P, P.T, atol=1e-12)
    basis = rns.null_basis(mwm)
    assert basis.shape == (7, 4), "RNS of the 7-DoF arm is 4-dimensional"
    assert np.allclose(basis.T @ basis, np.eye(4), atol=1e-12)
    assert rns.null_basis(mwm[:, ets7.positioning_index]).shape == (4, 1), "positioning RNS is 1-dimensional"
    B, n = rns.decomposition(mwm, ets7.positioning_index, ets7.wrist_index)
    assert B.shape == (4, 3) and n.shape == (4,)
    assert np.abs(B.T @ n).max() <= 1e-10 * np.linalg.norm(B) * np.linalg.norm(n)
    mp = mwm[:, ets7.positioning_index]
    assert np.linalg.norm(mp @ n) <= 1e-10 * np.linalg.norm(mp) * np.linalg.norm(n)
    # eq. (5): wrist motion mapped by B plus the elbow motion is reactionless
    qdot = np.concatenate([B @ np.array([0.3, -0.2, 0.1]) + 0.7 * n / np.linalg.norm(n), [0.3, -0.2, 0.1]])
    assert np.linalg.norm(mwm @ qdot) < 1e-10 * np.linalg.norm(mwm) * np.linalg.norm(qdot)
    assert rns.singularity_measure(mwm, ets7.positioning_index) > 0


def test_cofactor_vector_symbolic_matches_numeric(ets7):
    q = random_q(ets7, np.random.default_rng(3))
    mp_sym = ca.SX.sym("m", 3, 4)
    f = ca.Function("n", [mp_sym], [rns.cofactor_null_vector(mp_sym)])
    _, mwm = ets7.momentum_matrices(q)
    mp = mwm[:, ets7.positioning_index]
    assert np.allclose(np.array(f(mp)).ravel(), rns.cofactor_null_vector(mp), rtol=1e-12)


def smooth_motion(q0, amplitude=0.3, period=30.0):
    """A random-looking smooth joint motion: distinct harmonics per joint."""
    q0 = np.asarray(q0, dtype=float)
    w = 2 * np.pi / period * (1 + np.arange(q0.size))[None, :] * 0.7
    phase = np.linspace(0, 2, q0.size)[None, :]

    def sampler(ts):
        arg = w * ts[:, None] + phase
        return q0 + amplitude * (np.sin(arg) - np.sin(phase)), amplitude * w * np.cos(arg)

    return Trajectory(0.0, period, sampler)


# wheel modes: locked, ideal wheels (eq. 26 exactly), the URDF's wheels (0.2 N m: they saturate
# on this motion, and the saturated control is first order in the step)
WHEEL_MODES = {"free": (False, None, 1e-6), "ideal": (True, (np.inf, np.inf), 1e-6), "urdf": (True, None, 1e-4)}


@pytest.mark.parametrize("mode", WHEEL_MODES)
def test_momentum_conserved_and_quaternion_unit(ets7, mode):
    wheels, limits, step_tol = WHEEL_MODES[mode]
    q0 = np.deg2rad([-20, -40, 0, -60, 180, 180, 0])
    traj = smooth_motion(q0)
    sim = simulate(ets7, traj, dt=1e-3, wheels=wheels, wheel_limits=limits)
    idx = np.linspace(0, len(sim.t) - 1, 61).astype(int)
    lin, ang, scale = pinocchio_momentum(ets7, sim, idx)
    rel = max(np.abs(lin).max(), np.abs(ang).max()) / scale.max()
    print(f"{mode}: momentum / largest link momentum = {rel:.2e}")
    assert rel < 1e-9
    assert np.abs(np.linalg.norm(sim.quat, axis=1) - 1).max() < 1e-12
    fine = simulate(ets7, traj, dt=5e-4, wheels=wheels, wheel_limits=limits)
    change = np.abs(deviation_deg(np.vstack([sim.quat[-1], fine.quat[-1]]))[1]).max()
    print(f"{mode}: halving the step changes the final attitude by {change:.2e} deg")
    assert change < step_tol
    dev = np.abs(deviation_deg(sim.quat)).max()
    if mode == "free":
        assert dev > 0.1, "the test motion must disturb a free-floating base"
    elif mode == "ideal":
        assert np.abs(sim.wheel_torque).max() > 0.1, "the wheels must work to hold the base"
        assert dev < 1e-6 and not sim.saturated.any()
    else:  # the real wheels give what they can: saturated, the base moves, less than free-floating
        assert np.abs(sim.wheel_torque).max() == pytest.approx(ets7.wheel_effort_limit.max(), rel=1e-12)
        assert sim.saturated.any() and dev > 1e-3


def test_planned_wheel_momentum_conserves_momentum(ets7):
    """RW mode with a planned wheel momentum (an NLP plan's): Pinocchio's total momentum stays
    zero, the torques are its derivative, and the demand of eq. (26) as the plan reproduces
    ideal wheels."""
    traj = smooth_motion(np.deg2rad([-20, -40, 0, -60, 180, 180, 0]))
    amp = np.array([1.0, -0.5, 0.3])  # [N m s]

    def planned(ts):
        return np.sin(0.3 * ts)[:, None] * amp

    sim = simulate(ets7, traj, dt=1e-3, wheels=True, wheel_momentum=planned)
    idx = np.linspace(0, len(sim.t) - 1, 41).astype(int)
    lin, ang, scale = pinocchio_momentum(ets7, sim, idx)
    assert max(np.abs(lin).max(), np.abs(ang).max()) / scale.max() < 1e-9
    mid = 0.5 * (sim.t[:-1] + sim.t[1:])
    assert np.abs(sim.wheel_torque - 0.3 * np.cos(0.3 * mid)[:, None] * amp).max() < 1e-6
    assert not sim.saturated.any()
    ideal = simulate(ets7, traj, dt=1e-3, wheels=True, wheel_limits=(np.inf, np.inf))
    (A,) = ets7.reduced_batch(ideal.q)
    demand = wheel_momentum_demand(A, ideal.qdot, ets7.n, ets7.nr)
    same = simulate(ets7, traj, dt=1e-3, wheels=True, wheel_momentum=lambda ts: demand)
    assert np.abs(same.quat - ideal.quat).max() < 1e-12 and np.abs(same.wheel_rate - ideal.wheel_rate).max() < 1e-9
    with pytest.raises(PlannerError, match="needs wheels=True"):
        simulate(ets7, traj, wheel_momentum=planned)


def test_pure_rns_motion_keeps_attitude(ets7):
    mwm = ets7.f_momentum(ets7.sym.q)[1]
    t = ca.SX.sym("t")
    qa = ca.vertcat(*[0.2 * ca.cos(0.2 * (k + 1) * t) for k in range(ets7.n)])
    proj = ca.SX.eye(ets7.n) - mwm.T @ ca.solve(mwm @ mwm.T, mwm)
    law = ca.Function("rns", [t, ets7.sym.q], [proj @ qa])
    q0 = np.deg2rad([90, -30, 0, -70, 180, -30, 0])
    traj = integrate_law(law, q0, 0.0, 30.0, 1e-3)
    sim = simulate(ets7, traj)
    dev = np.abs(deviation_deg(sim.quat)).max()
    moved = np.abs(sim.q[-1] - sim.q[0]).max()
    print(f"RNS motion: joints moved {np.rad2deg(moved):.1f} deg, base deviation {dev:.2e} deg")
    assert moved > 0.1
    assert dev < 1e-6


def test_cumulative_product_matches_sequential():
    rng = np.random.default_rng(0)
    steps = quat_exp(rng.normal(scale=0.1, size=(37, 3)))
    q0 = quat_exp(np.array([0.1, 0.2, 0.3]))
    seq = [q0]
    for s in steps:
        seq.append(quat_mul(seq[-1], s))
    assert np.allclose(cumulative_product(q0, steps), np.array(seq), atol=1e-14)


def test_deviation_angles_zyx():
    roll, pitch, yaw = 0.1, -0.2, 0.3
    qz, qy, qx = quat_exp([0, 0, yaw]), quat_exp([0, pitch, 0]), quat_exp([roll, 0, 0])
    q = quat_mul(quat_mul(qz, qy), qx)
    dev = deviation_deg(np.vstack([[0, 0, 0, 1.0], q]))
    assert np.allclose(dev[1], np.rad2deg([roll, pitch, yaw]), atol=1e-12)


def test_bad_input_messages(ets7, tmp_path):
    with pytest.raises(PlannerError, match="not found"):
        planner.load_robot(tmp_path / "missing.urdf")
    with pytest.raises(PlannerError, match="robot 'nope' not found"):
        planner.load_robot("nope")
    with pytest.raises(PlannerError, match="joint9"):
        planner.load_robot("ets7-7dof", arm_joints=["joint1", "joint9"])
    with pytest.raises(PlannerError, match=r"shape \(5,\), expected \(7,\)"):
        ets7.momentum_matrices(np.zeros(5))
    with pytest.raises(PlannerError, match="not finite at joint.*joint3"):
        ets7.momentum_matrices([0, 0, np.nan, 0, 0, 0, 0])
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(PlannerError, match="bad.urdf"):
        planner.load_robot(bad)
    for exc in (pytest.raises(PlannerError),):
        with exc as info:
            ets7.momentum_matrices([0, 0, np.nan, 0, 0, 0, 0])
        assert "\n" not in str(info.value)


def test_interpreted_fallback_equals_compiled(ets7):
    from planner.model.codegen import BatchFunction

    Q = random_q(ets7, np.random.default_rng(5), 5000)  # more than one 4096-point chunk
    compiled = ets7.momentum_batch
    interp = BatchFunction(ets7.f_momentum, compile=False)
    assert compiled.compiled and not interp.compiled
    for a, b in zip(compiled(Q), interp(Q), strict=True):
        assert a.shape == b.shape
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()


def test_compiled_functions_cached_by_base(tmp_path, monkeypatch):
    """compiled_functions: the library agrees with the SX functions; a cache hit does not rebuild the derivatives."""
    import casadi as ca

    from planner.model.codegen import compiled_functions

    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 2)
    base = ca.Function("cg_test", [x], [ca.vertcat(ca.sin(x[0]) * x[1], x[0] ** 3)])
    calls = []

    def derived(f):
        calls.append(1)
        return [ca.Function("cg_test_jac", [x], [ca.jacobian(f(x), x)])]

    first = compiled_functions(base, derived)
    again = compiled_functions(base, derived)
    assert len(calls) == 1 and [f.name() for f in again] == ["cg_test", "cg_test_jac"]
    u = np.array([0.3, -1.2])
    assert np.allclose(np.array(first[0](u)).ravel(), np.array(base(u)).ravel(), rtol=1e-14)
    assert np.allclose(np.array(again[1](u)), np.array(ca.Function("j", [x], [ca.jacobian(base(x), x)])(u)))
    assert any(p.suffix == ".so" for p in tmp_path.iterdir())


def test_compiled_functions_key_covers_the_derivation(tmp_path, monkeypatch):
    """A changed ``derived`` (same base) builds a new library instead of reusing the old one."""
    import casadi as ca

    from planner.model.codegen import compiled_functions

    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))
    x = ca.SX.sym("x", 2)
    base = ca.Function("cg_key", [x], [ca.vertcat(x[0] * x[1], ca.cos(x[1]))])

    def once(f):
        return [ca.Function("cg_key_d", [x], [ca.jacobian(f(x), x)])]

    def twice(f):
        return [ca.Function("cg_key_d", [x], [2 * ca.jacobian(f(x), x)])]

    u = np.array([0.7, 0.2])
    a = np.array(compiled_functions(base, once)[1](u))
    b = np.array(compiled_functions(base, twice)[1](u))
    assert np.allclose(b, 2 * a)
    assert len([p for p in tmp_path.iterdir() if p.suffix == ".so"]) == 2


def test_two_builders_of_one_library_compile_it_once(tmp_path, monkeypatch):
    """Two callers that need the same uncached library at once (the report's two workers):
    the second waits for the first's compile under the cache's lock and loads its library,
    instead of compiling it again."""
    import threading
    import time

    from planner.model import codegen

    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))
    compiles = []
    real = codegen.build_libraries

    def slow_compile(jobs):
        compiles.extend(jobs)
        time.sleep(1.0)  # long enough for the other caller to arrive while it runs
        return real(jobs)

    monkeypatch.setattr(codegen, "build_libraries", slow_compile)
    x = ca.SX.sym("x", 2)
    base = ca.Function("cg_lock", [x], [x[0] * x[1]])

    def derived(f):
        return [ca.Function("cg_lock_jac", [x], [ca.jacobian(f(x), x)])]

    results = [None, None]

    def build(k):
        results[k] = codegen.compiled_functions(base, derived)

    threads = [threading.Thread(target=build, args=(k,)) for k in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout=120)
    assert len(compiles) == 1
    for funs in results:
        assert float(funs[0](np.array([2.0, 3.0]))) == 6.0


def _scaled_twice(f):
    """A module-level helper of a derivation (for the key test below)."""
    x = ca.SX.sym("x", f.size1_in(0))
    return _twice(ca.jacobian(f(x), x))


def _twice(expr):
    """The helper's own helper: reached through it."""
    return 2 * expr


def _derived_with_helper(f):
    x = ca.SX.sym("x", f.size1_in(0))
    return [ca.Function("cg_helper_d", [x], [_scaled_twice(f)])]


def test_a_derivations_key_covers_the_helpers_of_its_module_it_calls():
    """The compile cache's key of a derived library holds the source of the functions of
    the derivation's own module it calls, directly or through each other, so a changed
    helper builds a new library."""
    from planner.model.codegen import derivation_source

    text = derivation_source(_derived_with_helper)
    assert "def _derived_with_helper" in text and "def _scaled_twice" in text and "def _twice" in text
    assert text.count("def _scaled_twice") == 1  # each function once
    assert "def derivation_source" not in text  # other modules' functions are not followed


def test_libraries_needed_together_compile_at_once_and_a_failure_leaves_nothing(tmp_path, monkeypatch):
    """compiled_function_sets: the uncached libraries of one call go to the compiler
    together (one process each) and each loads back right; a library that does not
    compile stops the others with the C file and the compiler's error, and leaves no
    library, source or temporary in the cache."""
    from planner.errors import PlannerError
    from planner.model import codegen, compiler

    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))
    batches = []
    real = codegen.build_libraries

    def record(jobs):
        batches.append([job.lib.name for job in jobs])
        return real(jobs)

    monkeypatch.setattr(codegen, "build_libraries", record)
    x = ca.SX.sym("x", 2)
    bases = [ca.Function(f"cg_set{k}", [x], [ca.sin(x[0]) * x[1] ** (k + 1)]) for k in range(3)]

    def derived(f):
        return [ca.Function(f"{f.name()}_jac", [x], [ca.jacobian(f(x), x)])]

    sets = codegen.compiled_function_sets([(b, derived, ("-O1",)) for b in bases])
    assert len(batches) == 1 and len(batches[0]) == 3
    u = np.array([0.3, -1.2])
    for b, funs in zip(bases, sets, strict=True):
        assert [f.name() for f in funs] == [b.name(), f"{b.name()}_jac"]
        assert float(funs[0](u)) == pytest.approx(float(b(u)), rel=1e-14)
    assert codegen.compiled_function_sets([(b, derived, ("-O1",)) for b in bases]) and len(batches) == 1

    before = sorted(p.name for p in tmp_path.iterdir())
    broken = [ca.Function(f"cg_bad{k}", [x], [x[0] * (k + 2)]) for k in range(2)]
    requests = [(broken[0], derived, ("-O1",)), (broken[1], derived, ("-O1", "-fno-such-flag-at-all"))]
    with pytest.raises(PlannerError, match=r"cg_bad1_\w+\.c: the C compiler .* failed"):
        codegen.compiled_function_sets(requests)
    left = sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith((".names", compiler.cache.LOCK_SUFFIX)))
    assert [n for n in left if n not in before and "cg_bad1" in n] == []
    assert not [n for n in left if n.endswith((".c", ".tmp"))]


def test_a_full_disk_while_writing_a_source_leaves_no_partial_source(tmp_path, monkeypatch):
    """A source that cannot be written (ENOSPC) is one CacheError line naming the library,
    and its temporary is removed."""
    import errno
    import os

    from planner.errors import CacheError
    from planner.model import compiler

    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))

    def full(fd, mode):
        os.close(fd)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(compiler.os, "fdopen", full)
    with pytest.raises(CacheError, match=r"cg_full_k\.so: cannot write the compile cache's entry \(No space left"):
        compiler.compile_library("int cg_full(void) { return 1; }\n", "cg_full", ("-O0",), key="k")
    assert not [p for p in tmp_path.iterdir() if p.suffix in (".c", ".tmp", ".so")]
