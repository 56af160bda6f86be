"""The README's two commands stay true: the test command is the one .ci/run runs."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = text.split("```sh", 1)[1].split("```", 1)[0]
    return [line.strip() for line in block.strip().splitlines()]


def test_readme_starts_with_two_commands():
    main, tests = readme_commands()
    assert "planner report" in main
    assert "pytest" in tests


def test_ci_runs_the_readme_test_command_verbatim():
    _, tests = readme_commands()
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert tests in [line.strip() for line in ci if not line.lstrip().startswith("#")]


def readme_python_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return [part.split("```", 1)[0] for part in text.split("```python\n")[1:]]


def test_readme_python_runs_as_written():
    """The "Python API" snippet runs as written, and its names mean what its comments say."""
    blocks = readme_python_blocks()
    assert blocks, "README.md has no python block"
    for block in blocks:
        scope: dict = {}
        exec(compile(block, "README.md", "exec"), scope)  # noqa: S102 - the README's own code
    robot, traj, sim, record = scope["robot"], scope["traj"], scope["sim"], scope["record"]
    assert scope["Mwm_b"].shape == (len(scope["Q"]), 3, robot.n)
    assert scope["B"].shape == (len(robot.positioning_index), len(robot.wrist_index))
    assert sim.t[-1] == traj.t1 and record["planner"] == "rns-3phase"


def test_readme_says_where_solve_writes_its_record():
    text = (ROOT / "README.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `planner solve"))
    assert "only with `--out`" in row


def _run_lines(block: str, cwd: Path) -> None:
    for line in block.strip().splitlines():
        done = subprocess.run(line, shell=True, cwd=cwd, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{line}\n{done.stderr}"


def test_readme_command_examples_run_as_written(tmp_path):
    """Every sh block after the two setup commands (the quickstart, the saved-record
    example), line by line in a fresh directory whose .venv is the environment running the
    tests, in the order a reader runs them."""
    text = (ROOT / "README.md").read_text()
    blocks = [b.split("```", 1)[0] for b in text.split("```sh\n")[2:]]
    assert any("planner export" in b for b in blocks) and any("planner animate" in b for b in blocks)
    (tmp_path / ".venv").symlink_to(sys.prefix)
    for block in blocks:
        _run_lines(block, tmp_path)
    assert (tmp_path / "joint-interp.csv").read_text().startswith("t [s],")
    assert (tmp_path / "ptp.html").stat().st_size > 100_000
    assert any(p.name.endswith("compare_deviation.png") for p in (tmp_path / "figs").iterdir())


def test_readme_problem_template_solves_on_a_urdf_given_by_path(tmp_path):
    """The "your own robot" template, as written, beside orbiter-7dof's URDF copied as the
    file it names: solve (its default planner) and info on the path."""
    text = (ROOT / "README.md").read_text()
    (toml,) = [b.split("```", 1)[0] for b in text.split("```toml\n")[1:]]
    (tmp_path / "my-arm.urdf").write_text((ROOT / "problems" / "robots" / "orbiter-7dof.urdf").read_text())
    (tmp_path / "my-ptp.toml").write_text(toml)
    (tmp_path / ".venv").symlink_to(sys.prefix)
    _run_lines(".venv/bin/planner solve my-ptp.toml --strict --quiet\n.venv/bin/planner info my-arm.urdf", tmp_path)


def test_readme_is_a_short_user_document():
    """At most 200 lines, no reference to a document outside the repository, and every
    relative link resolves to a file in it."""
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    assert not re.search(r"\b(issue|Issue) \d+|\bSPEC\b", text)
    for target in re.findall(r"\]\(([^)#]+)\)", text):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target
