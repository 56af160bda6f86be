"""The robot suite: four robots whose conventions differ, each with a point-to-point and a
deployment suite of seeded cases whose fold angle and durations are picked per case."""

import re

import numpy as np
import pytest

from planner import solving
from planner import suite as st
from planner.config import read_toml
from planner.model.collision import CollisionModel
from planner.model.paths import ROBOTS_DIR

ROBOTS = ("ets7", "orbiter", "spart", "panda")
SUITES = tuple(f"{r}-{k}" for r in ROBOTS for k in ("ptp", "deploy"))
PUBLIC = {"spart-7dof": "LGPL", "panda-sat": "Apache License 2.0"}  # URDFs fetched from public repositories


@pytest.fixture(scope="module", params=SUITES)
def loaded(request):
    return st.load_suite(request.param)


def test_public_urdfs_record_their_source_and_licence():
    for name, licence in PUBLIC.items():
        text = (ROBOTS_DIR / f"{name}.urdf").read_text()
        header = text[: text.index("-->")]
        assert re.search(r"https://github\.com/\S+", header) and re.search(r"commit\s+[0-9a-f]{40}", header)
        assert licence in header
        copied = re.search(r"problems/robots/(licenses/\S+?)[),]", header).group(1)
        assert (ROBOTS_DIR / copied).stat().st_size > 5000  # the licence text itself


def test_the_suite_spans_four_robots_of_different_conventions():
    robots = {}
    for name in SUITES:
        case = st.load_suite(name).cases[0]
        robots[case.robot] = case.load_robot()
    assert len(robots) == len(ROBOTS)
    wheels = {name: r.nr for name, r in robots.items()}
    continuous = {name: int(np.isinf(r.upper).sum()) for name, r in robots.items()}
    ratio = {name: r.model.inertias[1].mass / (r.mass - r.model.inertias[1].mass) for name, r in robots.items()}
    assert wheels["ets7-7dof"] == 3 and wheels["panda-sat"] == 0
    assert continuous["spart-7dof"] == 7 and continuous["panda-sat"] == 0
    assert max(ratio.values()) > 3 * min(ratio.values())  # base-to-arm mass ratios 5 to 19


def test_each_suite_draws_eight_admissible_cases_without_fold_or_durations(loaded):
    assert len(loaded.cases) >= 8
    case = loaded.cases[0]
    robot = case.load_robot()
    limits = case.resolved_limits(robot)
    cmodel = CollisionModel(robot, limits.exclude_pairs)
    q = np.array([x for c in loaded.cases for x in (c.params.q_i, c.params.q_f)])
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    drawn = read_toml(loaded.path)["generate"]
    assert cmodel.clearance(q)[0].min() >= drawn["min_clearance_m"] >= limits.clearance_m
    for c in loaded.cases:
        assert c.params.fold_angle is None and c.params.durations is None
        assert np.max(np.abs(np.subtract(c.params.q_f, c.params.q_i))) >= np.radians(30.0) - 1e-12
        assert hasattr(c.params, "target") == (c.kind == "ptp")


@pytest.mark.parametrize(("name", "planner"), [("spart-deploy", "rns-deploy-partial"), ("panda-ptp", "rns-3phase")])
def test_a_public_robots_case_is_planned_valid_with_its_picks(name, planner):
    case = st.load_suite(name).cases[0]
    rec = solving.solve(case, planner)
    assert rec["validity"]["valid"] is True, rec["validity"]["violations"]
    assert "picked_fold_angle_rad" in rec["metrics"] and "picked_durations_s" in rec["metrics"]
