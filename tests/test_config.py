"""TOML -> frozen dataclass validation: every bad input names the file and the key."""

import math
from dataclasses import dataclass, field

import pytest

from planner.config import build, read_toml
from planner.errors import PlannerError


@dataclass(frozen=True)
class Inner:
    gain: float = field(default=1.0, metadata={"min": 0.0})


@dataclass(frozen=True)
class Params:
    q0: tuple[float, ...]
    duration: float = field(metadata={"min": 0.0, "max": 100.0})
    steps: int = 10
    mode: str = "free"
    inner: Inner = field(default_factory=Inner)


def test_valid_and_degrees():
    p = build(Params, {"q0_deg": [90, -30], "duration": 20, "inner": {"gain": 3}}, "f.toml")
    assert p.q0 == pytest.approx((math.pi / 2, -math.pi / 6))
    assert p.duration == 20.0 and isinstance(p.duration, float)
    assert p.inner.gain == 3.0


@pytest.mark.parametrize(
    "data, pattern",
    [
        ({"q0": [0.0], "duration": 1, "extra": 1}, r"f.toml: unknown key 'extra' \(allowed: "),
        ({"q0": [0.0]}, r"f.toml: missing key\(s\) duration"),
        ({"q0": [0.0], "duration": "long"}, r"f.toml.duration: expected a number"),
        ({"q0": [0.0], "duration": 200}, r"f.toml.duration: 200 out of range"),
        ({"q0": [0.0, float("nan")], "duration": 1}, r"f.toml.q0\[1\]: expected a finite number"),
        ({"q0": [0.0], "duration": 1, "steps": 1.5}, r"f.toml.steps: expected an integer"),
        ({"q0": [0.0], "duration": 1, "inner": {"gain": -1}}, r"f.toml.inner.gain: -1 out of range"),
        ({"q0": [0.0], "duration": 1, "inner": {"gian": 1}}, r"f.toml.inner: unknown key 'gian'"),
        ({"q0": [0.0], "q0_deg": [1.0], "duration": 1}, r"given twice"),
    ],
)
def test_errors_name_file_and_key(data, pattern):
    with pytest.raises(PlannerError, match=pattern) as info:
        build(Params, data, "f.toml")
    assert "\n" not in str(info.value)


def test_malformed_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [1, 2\n")
    with pytest.raises(PlannerError, match=r"bad.toml: malformed TOML"):
        read_toml(bad)
    with pytest.raises(PlannerError, match=r"missing.toml: file not found"):
        read_toml(tmp_path / "missing.toml")
