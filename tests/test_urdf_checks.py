"""Physical checks of URDF input: bad masses, inertias and joint limits are one-line errors."""

import re

import numpy as np
import pytest

import planner
import planner.cli
from planner.errors import PlannerError
from planner.model.paths import ROBOTS_DIR

ETS7 = ROBOTS_DIR / "ets7-7dof.urdf"
BASE_MASS = '<mass value="2552.0"/>'
LINK1_INERTIA = 'ixx="0.0671" ixy="0" ixz="0" iyy="0.0671" iyz="0" izz="0.0851"'
JOINT2_ACCEL = 'upper="1.5707964" velocity="1.0" effort="100" acceleration="1.5"'
JOINT2_LIMIT = '<limit lower="-1.5707964" upper="1.5707964"'

# (case id, text in ets7-7dof.urdf, replacement, element named, key in the message, reason)
BAD = [
    ("base-mass-nan", BASE_MASS, '<mass value="nan"/>', "link 'base_link'", 'mass value="nan"', "finite mass > 0 kg"),
    ("mass-negative", '<mass value="45.0"/>', '<mass value="-45.0"/>', "link 'link3'", 'value="-45.0"', "mass > 0"),
    ("mass-zero", '<mass value="40.0"/>', '<mass value="0"/>', "link 'link4'", 'mass value="0"', "mass > 0"),
    ("mass-text", '<mass value="20.0"/>', '<mass value="heavy"/>', "link 'link5'", 'value="heavy"', "finite mass"),
    ("ixx-negative", 'ixx="6206.0"', 'ixx="-6206.0"', "link 'base_link'", 'ixx="-6206.0"', "positive definite"),
    ("izz-nan", LINK1_INERTIA, LINK1_INERTIA.replace("0.0851", "nan"), "link 'link1'", 'izz="nan"', "finite"),
    ("triangle", LINK1_INERTIA, LINK1_INERTIA.replace("0.0851", "0.5"), "link 'link1'", 'izz="0.5"', "triangle"),
    (
        "lower>upper",
        JOINT2_LIMIT,
        '<limit lower="1.0" upper="-1.0"',
        "joint 'joint2'",
        'lower="1.0" upper="-1.0"',
        "lower > upper",
    ),
    (
        "upper-inf",
        JOINT2_LIMIT,
        '<limit lower="-1.5707964" upper="inf"',
        "joint 'joint2'",
        'upper="inf"',
        "finite upper",
    ),
    (
        "velocity<0",
        'velocity="1.0" effort="100"',
        'velocity="-1.0" effort="100"',
        "joint 'joint1'",
        'velocity="-1.0"',
        "velocity >= 0",
    ),
    (
        "accel-negative",
        JOINT2_ACCEL,
        'upper="1.5707964" velocity="1.0" effort="100" acceleration="-0.5"',
        "joint 'joint2'",
        'acceleration="-0.5"',
        "acceleration > 0",
    ),
    (
        "accel-nan",
        JOINT2_ACCEL,
        'upper="1.5707964" velocity="1.0" effort="100" acceleration="nan"',
        "joint 'joint2'",
        'acceleration="nan"',
        "finite acceleration",
    ),
    (
        "accel-zero",
        JOINT2_ACCEL,
        'upper="1.5707964" velocity="1.0" effort="100" acceleration="0"',
        "joint 'joint2'",
        'acceleration="0"',
        "acceleration > 0",
    ),
]


def _variant(tmp_path, old, new, name="bad.urdf"):
    """A copy of ets7-7dof.urdf with the first ``old`` replaced by ``new``."""
    text = ETS7.read_text()
    assert old in text, f"{old!r} not in {ETS7}"
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(("old", "new", "where", "key", "reason"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_urdf_is_one_line_error(tmp_path, old, new, where, key, reason):
    path = _variant(tmp_path, old, new)
    with pytest.raises(PlannerError) as info:
        planner.load_robot(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: {where} <")
    assert key in message
    assert reason in message


def test_base_mass_nan_message_exact(tmp_path):
    path = _variant(tmp_path, BASE_MASS, '<mass value="nan"/>')
    expected = f"{path}: link 'base_link' <mass value=\"nan\">: expected a finite mass > 0 kg"
    with pytest.raises(PlannerError, match=f"^{re.escape(expected)}$"):
        planner.load_robot(path)


def test_shipped_robots_load():
    ets7 = planner.load_robot(ETS7)
    assert ets7.mass == pytest.approx(2792.0)
    planar = planner.load_robot(ROBOTS_DIR / "planar-2dof.urdf")
    assert planar.mass > 0
    for urdf in sorted(ROBOTS_DIR.glob("*.urdf")):
        planner.load_robot(urdf)


def _rotated_rod(moments, angle=0.7):
    """Inertia attributes of R diag(moments) R^T, R a rotation about (1, 1, 1) by ``angle``."""
    axis = np.ones(3) / np.sqrt(3.0)
    cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rot = np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross
    inertia = rot @ np.diag(moments) @ rot.T
    pairs = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2)}
    return " ".join(f'{k}="{float(inertia[i, j])!r}"' for k, (i, j) in pairs.items())


@pytest.mark.parametrize(
    "rod",
    [
        # m = 1 kg, L = 1 m: m L^2 / 12 rounded to 10 digits, two ways; iyy > izz + ixx by 1e-10
        'ixx="1e-12" ixy="0" ixz="0" iyy="0.0833333334" iyz="0" izz="0.0833333333"',
        _rotated_rod([1e-12, 8.3, 8.3]),
    ],
    ids=["rounded", "rotated"],
)
def test_thin_rod_inertia_passes(tmp_path, rod):
    """A thin rod, I = m L^2/12 on two axes and ~0 on the third, sits on the triangle bound."""
    planner.load_robot(_variant(tmp_path, LINK1_INERTIA, rod, "rod.urdf"))


def test_cli_bad_urdf_exit_2_one_line(tmp_path, capsys):
    path = _variant(tmp_path, BASE_MASS, '<mass value="nan"/>')
    assert planner.cli.main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert str(path) in err and "base_link" in err and 'mass value="nan"' in err
