"""nlp-deploy's plan on deploy-partial, solved as its reference entry's run: exact, valid,
better than rns-deploy-partial and at its reference optimum (the tests of tests/nlp_plans.py);
its RW-mode plan, started from it as the report starts it, at its reference optimum too."""

import dataclasses

import numpy as np
import pytest
from nlp_plans import (  # noqa: F401 (collected here with this file's plan)
    entry,
    peak,
    solve_plan,
    test_plan_is_exact_at_rest_at_its_ends_and_better_than_rns,
    test_plan_is_valid,
    test_plan_reproduces_its_reference_optimum,
)

from planner.planners.nlp import fullarm
from planner.report import reference as ref
from planner.report.reference_update import entry_options
from planner.solving import solve


@pytest.fixture(scope="module")
def plan():
    return solve_plan("deploy-partial")


@pytest.fixture(scope="module")
def wheel_plan(plan):
    """nlp-deploy --wheels on deploy-partial, its reference entry's run, given the free-floating
    plan's record (as the report gives its free-floating run's) instead of solving it again."""
    wheels = entry("deploy-partial", "nlp-deploy", "wheels")
    options = dataclasses.replace(entry_options(wheels.options), free_floating_plan=plan.rec)
    meshes = []
    with pytest.MonkeyPatch.context() as mp:  # count the NLP solves: the free-floating one is not solved again
        solve_meshes = fullarm._solve_meshes
        mp.setattr(fullarm, "_solve_meshes", lambda *a, **k: meshes.append(a[3].wheels) or solve_meshes(*a, **k))
        record = solve(wheels.problem, wheels.planner, options)
    assert len(meshes) == 1 and meshes[0] is not None
    return record


def test_wheel_plan_starts_from_the_free_floating_plan_and_reproduces_its_reference(plan, wheel_plan):
    """The RW-mode entry (``slow`` in tests/test_reference.py, whose fresh solve would solve the
    free-floating plan a second time) reproduced from the free-floating plan's record: the
    reference update's own solve of that plan gives the same plan with wheels. Valid, no
    wheel torque in the reactionless phase, and below the free-floating plan's peak."""
    ref.assert_matches(entry("deploy-partial", "nlp-deploy", "wheels"), wheel_plan)
    history = wheel_plan["metrics"]["mesh_history"]
    assert history[0]["free_floating"] == "Solve_Succeeded" and "free_floating" not in history[-1]
    assert history[0]["cost"] == plan.rec["solver"]["cost"]
    assert history[-1]["iterations"] < history[0]["iterations"] == plan.rec["solver"]["iterations"]
    assert wheel_plan["solver"]["iterations"] == history[-1]["iterations"]  # its own solve's
    assert wheel_plan["metrics"]["nlp_start"] == fullarm.FREE_FLOATING_START
    assert wheel_plan["mode"] == "rw" and wheel_plan["validity"]["valid"], wheel_plan["validity"]["violations"]
    t, tau = np.asarray(wheel_plan["t"]), np.asarray(wheel_plan["rw_torque"])
    for p in (p for p in wheel_plan["phases"] if p["reactionless"]):
        inside = (t > p["t0"] + 0.01) & (t < p["t1"] - 0.01)
        assert np.abs(tau[inside]).max() < 1e-9
    assert peak(wheel_plan) < peak(plan.rec)
