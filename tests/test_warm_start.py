"""Warm starts of the full-arm NLP (planner.planners.nlp.warm_start), checked with Pinocchio and coal."""

import numpy as np
import pytest
from conftest import crba_reduced

from planner.model.collision import CollisionModel
from planner.model.rns import relative_residual
from planner.options import Options
from planner.planners.nlp import warm_start as W
from planner.planners.nlp.reactionless import NullSpace
from planner.problems import load_problem
from planner.suite import load_suite


@pytest.fixture(scope="module")
def case():
    """ptp-random-01: rns-3phase's folded arm goes through the base there (-0.17 m)."""
    prob = load_suite("ptp-random").cases[0]
    return prob, prob.load_robot()


def test_projected_interpolation_is_reactionless_and_joins_the_ends(case):
    prob, robot = case
    p = prob.params
    rns = W.rns_plan(prob, robot, Options(), "rns-3phase")
    ns = NullSpace(robot, np.arange(robot.n), np.array(p.q_i))
    ws = W.projected_interpolation(ns, p.q_i, p.q_f, rns.phases)
    assert [ph.name for ph in ws.phases] == [ph.name for ph in rns.phases]
    t = np.linspace(ws.traj.t0, ws.traj.t1, 3001)
    q, v = ws.traj.sample(t)
    assert np.abs(q[0] - p.q_i).max() < 1e-12 and np.abs(q[-1] - p.q_f).max() < 1e-9
    assert np.abs(v[[0, -1]]).max() < 1e-12  # at rest at both ends
    assert np.abs(np.diff(q, axis=0)).max() < 0.05  # continuous across the switches
    for ph in ws.phases:
        idx = np.flatnonzero((t > ph.t0) & (t < ph.t1))[::20]
        if ph.reactionless:
            mwm = np.stack([crba_reduced(robot, q[k])[1][:3, 3 : 3 + robot.n] for k in idx])
            moving = np.linalg.norm(v[idx], axis=1) > 1e-6
            assert moving.sum() > 5
            assert relative_residual(mwm[moving], v[idx][moving]).max() < 1e-9
        else:  # the straight line between its ends
            a, b = (ws.traj.sample(np.array([x]))[0][0] for x in (ph.t0, ph.t1))
            d = (q[idx] - a) @ (b - a) / np.dot(b - a, b - a)
            assert np.abs(q[idx] - (a + np.outer(d, b - a))).max() < 1e-9


def test_choose_falls_back_where_the_rns_plan_collides(case):
    prob, robot = case
    cm = CollisionModel(robot)
    ws = W.choose(prob, robot, Options(), "rns-3phase", np.arange(robot.n), cm, 0.02)
    assert ws.name == W.PROJECTED and "rns-3phase's plan comes -0.1" in ws.reason
    t = np.linspace(ws.traj.t0, ws.traj.t1, W.CHECK_SAMPLES)
    assert ws.min_clearance_m == pytest.approx(cm.clearance(ws.traj.sample(t)[0])[0].min())
    assert ws.min_clearance_m >= 0.02


def test_choose_keeps_a_collision_free_rns_plan():
    prob = load_problem("ptp-3phase")
    robot = prob.load_robot()
    ws = W.choose(prob, robot, Options(), "rns-3phase", np.arange(robot.n), CollisionModel(robot), 0.02)
    assert ws.name == "rns-3phase" and ws.reason == "" and ws.min_clearance_m >= 0.02
