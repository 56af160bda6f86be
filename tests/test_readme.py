"""The README's two commands stay true: the test command is the one .ci/run runs."""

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


def test_readme_saved_record_commands_run_as_written(tmp_path):
    """The saved-record example (compare --out, plot, export, animate --record), line by
    line in a fresh directory whose .venv is this checkout's."""

    text = (ROOT / "README.md").read_text()
    blocks = [b.split("```", 1)[0] for b in text.split("```sh\n")[1:]]
    block = next(b for b in blocks if "planner export" in b)
    (tmp_path / ".venv").symlink_to(sys.prefix)
    for line in block.strip().splitlines():
        done = subprocess.run(line, shell=True, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{line}\n{done.stderr}"
    assert (tmp_path / "joint-interp.csv").read_text().startswith("t [s],")
    assert (tmp_path / "ptp.html").stat().st_size > 100_000
    assert any(p.name.endswith("compare_deviation.png") for p in (tmp_path / "figs").iterdir())
