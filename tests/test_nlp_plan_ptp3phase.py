"""nlp-3phase's plan on ptp-3phase, solved as its reference entry's run: exact, valid,
better than rns-3phase and at its reference optimum (the tests of tests/nlp_plans.py); its record read
back by plot, export and animate; with ``-m slow``, the RW-mode plan too."""

from dataclasses import replace

import numpy as np
import pytest
from nlp_plans import (  # noqa: F401 (the test_* functions are collected here with this file's plan)
    entry,
    peak,
    solve_plan,
    test_plan_is_exact_at_rest_at_its_ends_and_better_than_rns,
    test_plan_is_valid,
    test_plan_reproduces_its_reference_optimum,
)

from planner import cli
from planner.options import Options
from planner.record import write_record
from planner.report import reference as ref
from planner.report.reference_update import entry_options
from planner.solving import solve


@pytest.fixture(scope="module")
def plan():
    return solve_plan("ptp-3phase")


@pytest.fixture(scope="module")
def wheel_plan(plan):
    """nlp-3phase --wheels on ptp-3phase, its reference entry's run, given the free-floating
    plan's record (as the report gives its free-floating run's) instead of solving it again."""
    wheels = entry("ptp-3phase", "nlp-3phase", "wheels")
    return solve(wheels.problem, wheels.planner, replace(entry_options(wheels.options), free_floating_plan=plan.rec))


@pytest.mark.slow  # the RW-mode solve of the wheel test
def test_wheel_plan_reproduces_its_reference_optimum(wheel_plan):
    ref.assert_matches(entry("ptp-3phase", "nlp-3phase", "wheels"), wheel_plan)


@pytest.mark.slow  # one NLP solve with the wheels, about 2-3 min on 2 cores
def test_wheel_plan_is_valid_and_beats_free_floating_and_saturated_js_c(plan, wheel_plan):
    """nlp-3phase --wheels on ptp-3phase: RW mode, valid with both wheel ratios <= 1 (the
    validity block, from the record's wheel rates and torques), no wheel torque in the
    reactionless phases, and a peak deviation below the free-floating NLP plan's and below
    JS-C's with the URDF's (saturating) wheels."""
    problem, free = plan.problem, plan.rec
    rec = wheel_plan
    js = solve(problem, "joint-interp", Options(wheels=True))
    assert rec["mode"] == "rw" and rec["solver"]["return_status"] == "Solve_Succeeded"
    # started from the free-floating plan, which the wheels then improve in fewer iterations
    first, last = rec["metrics"]["mesh_history"][0], rec["metrics"]["mesh_history"][-1]
    assert first["free_floating"] == "Solve_Succeeded" and "free_floating" not in last
    assert first["cost"] == pytest.approx(free["solver"]["cost"], rel=1e-9)
    assert last["iterations"] < first["iterations"] and rec["solver"]["iterations"] == last["iterations"]
    block = rec["validity"]
    assert block["valid"], block["violations"]
    assert block["max_rw_torque_ratio"] <= 1.0 and block["max_rw_speed_ratio"] <= 1.0
    t, tau = np.asarray(rec["t"]), np.asarray(rec["rw_torque"])
    for p in (p for p in rec["phases"] if p["reactionless"]):
        inside = (t > p["t0"] + 0.01) & (t < p["t1"] - 0.01)
        assert np.abs(tau[inside]).max() < 1e-9
    assert np.abs(tau).max() > 1e-3, "the wheels should work in the conventional phase"
    print(f"\nnlp-3phase --wheels {peak(rec):.4f} deg, free-floating {peak(free):.4f}, JS-C RW {peak(js):.4f}")
    assert peak(rec) < peak(free) and peak(rec) < peak(js)


def test_a_saved_nlp_record_is_plotted_exported_and_viewed(plan, tmp_path, monkeypatch, capsys):
    """An NLP plan's record, as ``solve --out`` writes it, read back by ``plot``, ``export``
    and ``animate --record`` without solving again (its extra metrics and NLP node samples
    do not get in the way)."""
    monkeypatch.setattr("planner.solving.run_planner", lambda *a, **k: pytest.fail("solved again"))
    record = plan.rec
    path = write_record(record, tmp_path / "nlp.json")
    assert cli.main(["plot", str(path), "--out", str(tmp_path / "figs")]) == 0
    assert any(p.name.startswith("ptp-3phase_nlp-3phase") for p in (tmp_path / "figs").iterdir())
    csv = tmp_path / "nlp.csv"
    assert cli.main(["export", str(path), "--format", "csv", "--out", str(csv)]) == 0
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert np.array_equal(data[:, 0], record["t"]) and np.array_equal(data[:, 1:8], record["q"])
    assert cli.main(["animate", "--record", str(path), "--out", str(tmp_path / "v.html")]) == 0
    assert "nlp-3phase" in (tmp_path / "v.html").read_text()
