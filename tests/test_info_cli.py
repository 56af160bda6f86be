"""`planner info`: the robot summary, and one-line errors."""

import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "planner", *args], capture_output=True, text=True, timeout=120)


def test_info_reports_rns_dimensions():
    res = run("info", "ets7-7dof", "--q-deg", "90", "-30", "0", "-70", "180", "-30", "0")
    assert res.returncode == 0, res.stderr
    assert "RNS dim      4 (arm), 1 (positioning)" in res.stdout
    assert "total mass   2792.00 kg" in res.stdout


def test_info_bad_q_is_one_line():
    res = run("info", "ets7-7dof", "--q-deg", "1", "2")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "expected (7,)" in lines[0] and "Traceback" not in res.stderr


def test_info_unknown_robot():
    res = run("info", "no-such-robot")
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [res.stderr.strip()]
    assert "known robots: ets7-7dof" in res.stderr
