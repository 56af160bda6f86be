"""nlp-deploy's plan on deploy-partial, solved as its reference entry's run: exact, valid,
better than rns-deploy-partial and at its reference optimum (the tests of tests/nlp_plans.py)."""

import pytest
from nlp_plans import (  # noqa: F401 (collected here with this file's plan)
    solve_plan,
    test_plan_is_exact_at_rest_at_its_ends_and_better_than_rns,
    test_plan_is_valid,
    test_plan_reproduces_its_reference_optimum,
)


@pytest.fixture(scope="module")
def plan():
    return solve_plan("deploy-partial")
