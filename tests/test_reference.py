"""Regression: a fresh solve of every (problem, planner) reproduces results/reference/.

Entries whose solve took longer than ``planner.report.reference_update.SLOW_S`` at update time are
marked ``slow``; CI runs ``pytest -m "not slow"``. ``planner reference update`` rewrites
the data (the only writer). The slow NLP entries of ptp-3phase and deploy-partial, and
deploy-partial's RW-mode one, are compared in CI all the same, by
tests/test_nlp_plan_ptp3phase.py and tests/test_nlp_plan_deploy.py, against the plans they
solve for their own checks.
"""

import dataclasses
import re
import shutil
import xml.etree.ElementTree as ET

import pytest

from planner.errors import PlannerError
from planner.model.paths import resolve_urdf
from planner.problems import load_problem
from planner.report import reference as ref
from planner.report import reference_update as ref_update
from planner.report import reference_values as ref_values

ENTRIES = ref.load_entries()


def _param(entry):
    return pytest.param(entry, id=entry.id, marks=[pytest.mark.slow] if entry.slow else [])


def policy_mismatches(entry, record) -> list[str]:
    """How ``entry`` departs from the reference policy for a fresh ``record`` of its run: every
    value :func:`planner.report.reference_values.values_of` regresses is stored, nothing else is, and each
    carries exactly the (rtol, atol, reason) of :func:`planner.report.reference_values.tolerance`."""
    fresh = {v.path for v in ref_values.values_of(record)}
    stored = {v.path: v for v in entry.values}
    out = [f"{entry.id} {p}: regressed by values_of but missing from the entry" for p in sorted(fresh - set(stored))]
    out += [f"{entry.id} {p}: stored but not a regressed value of the record" for p in sorted(set(stored) - fresh)]
    for path in sorted(fresh & set(stored)):
        v, want = stored[path], ref_values.tolerance(record, path)
        if (v.rtol, v.atol, v.reason) != want:
            out.append(f"{entry.id} {path}: tolerance {(v.rtol, v.atol, v.reason)} is not the policy's {want}")
    return out


@pytest.mark.parametrize("entry", [_param(e) for e in ENTRIES])
def test_reference(entry):
    record = ref_update.solve_entry(entry)
    ref.assert_matches(entry, record)
    bad = policy_mismatches(entry, record)
    assert not bad, "\n".join(bad) + "\nrun `planner reference update` (the only writer)"


def _stub(path: str, value, iterations: int, status: str) -> dict:
    """The smallest record ``tolerance`` reads for ``path``: the value there and the solver block."""
    rec = {"solver": {"iterations": iterations, "return_status": status}}
    keys = path.split("[")[0].split(".")
    node = rec
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = [value] * (int(path.split("[")[1][:-1]) + 1) if "[" in path else value
    return rec


_STATUS = re.compile(r"^(?:iterative optimum \((?P<it>[^)]+)\)|deterministic (?P<det>\S+) computation)")


def _possible_tolerances(entry, path: str) -> set:
    """Every (rtol, atol, reason) the policy can give ``path`` in a run like the entry's (its
    solver's return status is read off the stored reasons; counts and iterations either way)."""
    statuses = {m["it"] or m["det"] for v in entry.values if (m := _STATUS.match(v.reason))} or {"closed_form"}
    return {
        ref_values.tolerance(_stub(path, value, iterations, status), path)
        for status in statuses
        for value in (1, 1.5)
        for iterations in (0, 1)
    }


def off_policy(entry) -> list[str]:
    """Values of ``entry`` whose (rtol, atol, reason) the policy could not have given (no solve)."""
    return [
        f"{entry.id} {v.path}: {(v.rtol, v.atol, v.reason)}"
        for v in entry.values
        if (v.rtol, v.atol, v.reason) not in _possible_tolerances(entry, v.path)
    ]


def test_every_entry_has_the_policy_tolerances():
    """No solve: each stored tolerance is one the policy gives its path (a hand-loosened rtol fails),
    slow entries included; test_reference checks the exact one against a fresh record."""
    bad = [line for entry in ENTRIES for line in off_policy(entry)]
    assert not bad, "\n".join(bad)


def test_policy_check_catches_a_loosened_or_deleted_value():
    entry = _cheapest_simulated_entry()
    record = ref_update.solve_entry(entry)
    assert not policy_mismatches(entry, record)
    first, *rest = entry.values
    loose = dataclasses.replace(entry, values=(dataclasses.replace(first, rtol=1.0), *rest))
    assert [m for m in policy_mismatches(loose, record) if first.path in m and "tolerance" in m]
    assert off_policy(loose) and not off_policy(entry)
    fewer = dataclasses.replace(entry, values=tuple(rest))
    assert [m for m in policy_mismatches(fewer, record) if first.path in m and "missing" in m]


def test_every_entry_is_as_its_writer_left_it():
    """No solve, slow entries included: the stored digest covers the slow flag, the options and
    every value, so a value edited, loosened or deleted by hand fails here (a slow entry's
    values are otherwise compared only by ``pytest -m slow``)."""
    bad = [e.id for e in ENTRIES if e.digest != ref.entry_digest(e)]
    assert not bad, f"edited outside `planner reference update`: {', '.join(bad)}"


def test_digest_sees_each_kind_of_hand_edit():
    entry = ENTRIES[0]
    first, *rest = entry.values
    edits = [
        dataclasses.replace(entry, values=tuple(rest)),
        dataclasses.replace(entry, values=(dataclasses.replace(first, rtol=1.0), *rest)),
        dataclasses.replace(
            entry, values=(dataclasses.replace(first, value=first.value * (1 + 1e-12) + 1e-300), *rest)
        ),
        dataclasses.replace(entry, slow=not entry.slow),
    ]
    assert all(ref.entry_digest(e) != ref.entry_digest(entry) for e in edits)
    assert ref.entry_digest(dataclasses.replace(entry, solve_time_s=entry.solve_time_s + 1)) == ref.entry_digest(entry)


def test_reference_covers_every_run():
    planned = {(p, pl, v) for p, pl, v, _ in ref_update.planned_runs()}
    stored = {(e.problem, e.planner, e.variant) for e in ENTRIES}
    missing, stale = sorted(planned - stored), sorted(stored - planned)
    assert not missing and not stale, f"missing {missing}, stale {stale}: run `planner reference update`"


def test_entries_are_complete():
    for e in ENTRIES:
        assert e.values, f"{e.id}: no values"
        for v in e.values:
            assert v.rtol >= 0 and v.atol >= 0, f"{e.id} {v.path}"
            assert v.reason.strip() and "\n" not in v.reason, f"{e.id} {v.path}: a one-line reason is required"
        assert any(v.path.startswith(("solver.cost", "metrics.")) for v in e.values)


def test_assert_near_equal():
    ref.assert_near_equal(1.0 + 5e-7, 1.0, 1e-6, 0.0, "a")  # relative
    ref.assert_near_equal(3e-10, 0.0, 1e-6, 1e-9, "a")  # absolute floor near zero
    with pytest.raises(AssertionError, match=r"^p/q metrics.T_sum: fresh 1.00001 vs reference 1 "):
        ref.assert_near_equal(1.00001, 1.0, 1e-6, 1e-9, "p/q metrics.T_sum")
    with pytest.raises(AssertionError, match="fresh value None"):
        ref.assert_near_equal(None, 1.0, 1e-6, 1e-9, "a")
    with pytest.raises(AssertionError):
        ref.assert_near_equal(float("nan"), 1.0, 1.0, 1.0, "a")


def test_entry_round_trip(tmp_path):
    rec = {"metrics": {"max_dev_deg": [0.1, 2.0, 0.0], "T_sum": 12.5, "points": 10}, "solver": {"cost": 3.0}}
    rec["solver"].update(status="success", return_status="Solve_Succeeded", iterations=12, solve_time_s=11.0)
    entry = ref_update.make_entry("p", "q", "grid=5", {"grid": 5}, rec)
    path = tmp_path / "e.toml"
    path.write_text(ref.entry_toml(entry))
    back = ref.read_entry(path)
    assert back.id == "p/q[grid=5]" and back.slow and back.options == {"grid": 5}
    assert [(v.path, v.value) for v in back.values] == [(v.path, v.value) for v in entry.values]
    tol = {v.path: (v.rtol, v.atol) for v in back.values}
    assert tol["metrics.points"] == (0.0, 0.0)  # counts match exactly
    assert tol["solver.cost"][0] == 1e-4  # an IPOPT optimum
    ref.assert_matches(back, rec)


def _heavier_link_copy(urdf, arm_joints, dst, factor=1.2):
    """Copy a URDF with the mass of its heaviest arm link scaled; returns (link, old mass, new mass)."""
    tree = ET.parse(urdf)
    root = tree.getroot()
    child = {j.get("name"): j.find("child").get("link") for j in root.iter("joint")}
    links = {lk.get("name"): lk for lk in root.iter("link")}
    masses = {child[j]: links[child[j]].find("inertial/mass") for j in arm_joints}
    name = max(masses, key=lambda k: float(masses[k].get("value")))
    old = float(masses[name].get("value"))
    masses[name].set("value", repr(old * factor))
    tree.write(dst)
    return name, old, old * factor


def _copy_problem(entry, tmp_path, urdf_name):
    """A copy of the entry's problem file whose robot is the URDF ``urdf_name`` beside it."""
    src = load_problem(entry.problem).path
    text = re.sub(r"(?m)^robot\s*=.*$", f'robot = "{urdf_name}"', src.read_text())
    dst = tmp_path / src.name
    dst.write_text(text)
    return load_problem(dst)


def _cheapest_simulated_entry():
    """The fastest non-slow entry that simulates a motion (it has T_sum), on a robot URDF file."""
    cands = [e for e in ENTRIES if not e.slow and any(v.path == "metrics.T_sum" for v in e.values)]
    if not cands:
        pytest.fail("results/reference/ holds no simulated entry: run `planner reference update`")
    return min(cands, key=lambda e: e.solve_time_s)


def test_changed_link_mass_fails_with_entry_and_values(tmp_path):
    entry = _cheapest_simulated_entry()
    prob = load_problem(entry.problem)
    urdf = resolve_urdf(prob.robot_path())
    robot = prob.load_robot()

    # control: the copied problem with an unchanged copy of the URDF still matches
    shutil.copy(urdf, tmp_path / "same.urdf")
    same = _copy_problem(entry, tmp_path, "same.urdf")
    ref.assert_matches(entry, ref_update.solve_entry(entry, problem=same))

    link, old, new = _heavier_link_copy(urdf, robot.arm_joints, tmp_path / "heavy.urdf")
    heavy = _copy_problem(entry, tmp_path, "heavy.urdf")
    assert heavy.load_robot().mass == pytest.approx(robot.mass + new - old)
    record = ref_update.solve_entry(entry, problem=heavy)
    with pytest.raises(AssertionError) as info:
        ref.assert_matches(entry, record)
    message = str(info.value)
    lines = [line for line in message.splitlines() if line.startswith(entry.id + " ")]
    assert lines, f"no line names the entry {entry.id}: {message}"
    stored = {v.path: v.value for v in entry.values}
    for line in lines:
        m = re.match(re.escape(entry.id) + r" (\S+): fresh (\S+) vs reference (\S+) ", line)
        assert m, line
        path, fresh, desired = m.group(1), float(m.group(2)), float(m.group(3))
        assert desired == pytest.approx(stored[path], rel=1e-9)
        assert fresh == pytest.approx(ref.metric_value(record, path), rel=1e-9)
        assert fresh != pytest.approx(desired, rel=1e-6)


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("slow = false", 'slow = "no"', "slow: expected true or false"),
        ("[options]", "extra = 1\n\n[options]", "extra: unknown key"),
        ('reason = "', 'note = "x"\nreason = "', "value[0].note: unknown key"),
    ],
)
def test_a_malformed_entry_names_file_and_key(tmp_path, old, new, key):
    src = next(e for e in ENTRIES if not e.slow).path.read_text()
    assert old in src
    path = tmp_path / "entry.toml"
    path.write_text(src.replace(old, new, 1))
    with pytest.raises(PlannerError, match=re.escape(f"{path}.{key}")):
        ref.read_entry(path)


def _fake_record(iterations: int) -> dict:
    metrics = {"final_joint_error_rad": 5e-6, "landing_defect_rad": 4e-10, "landing_steps": 2, "T_sum": 1.0}
    return {"metrics": metrics, "solver": {"cost": 0.3, "iterations": iterations, "return_status": "Solve_Succeeded"}}


def test_landing_residuals_are_not_regressed_and_an_nlp_end_error_has_the_end_tolerance_floor():
    nlp = {v.path: v for v in ref_values.values_of(_fake_record(iterations=100))}
    assert "metrics.landing_defect_rad" not in nlp and "metrics.landing_steps" not in nlp
    assert nlp["metrics.final_joint_error_rad"].atol == 1e-4
    assert nlp["metrics.T_sum"].atol == 1e-9  # the other floors stay
    # a closed-form planner's end error is a result to round-off: the 1e-9 rad floor
    law = {v.path: v for v in ref_values.values_of(_fake_record(iterations=0))}
    assert law["metrics.final_joint_error_rad"].atol == 1e-9
    # a 10x wrong end error of an NLP plan above the end tolerance still fails
    entry_value = nlp["metrics.final_joint_error_rad"]
    ref.assert_near_equal(5e-5, entry_value.value, entry_value.rtol, entry_value.atol, "ok")
    with pytest.raises(AssertionError):
        ref.assert_near_equal(5e-4, entry_value.value, entry_value.rtol, entry_value.atol, "end error")
