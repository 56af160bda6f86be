import os

os.environ.setdefault("MPLBACKEND", "Agg")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

import planner  # noqa: E402

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def ets7():
    return planner.load_robot("ets7-7dof")


@pytest.fixture(scope="session")
def planar():
    return planner.load_robot(DATA / "planar2dof.urdf")


@pytest.fixture(scope="session")
def cont3():
    return planner.load_robot(
        DATA / "continuous3dof.urdf", arm_joints=["a1", "a2", "a3"], wheel_joints=["wheel_a", "wheel_b", "wheel_c"]
    )


@pytest.fixture(scope="session")
def orbiter():
    """The third-party-style robot: continuous joints, no wheels, a cylindrical bus."""
    return planner.load_robot("orbiter-7dof")
