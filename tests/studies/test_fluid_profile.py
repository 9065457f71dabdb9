"""fluidbench.studies.fluid_profile: the parts of a fluid solve add up, and the checker's part is where the checks are."""

import pytest

from fluidbench.studies.fluid_profile import PARTS, profile_query
from fluidbench.world.problem import load_problem
from tests import ROOT


@pytest.fixture(scope="module")
def walls():
    return load_problem(ROOT / "problems" / "paper_walls.toml")


def test_parts_of_a_certified_solve(walls):
    out = profile_query(walls, "fluid", "paper", repeats=3, setup_repeats=1)
    assert out["solved"] == 1.0 and out["evals"] > 0 and out["models"] >= 4
    assert out["checks_s"] > 0  # start, goal, hops and every certified step
    assert sum(out[p + "_s"] for p in PARTS) <= out["total_s"] * 1.25  # disjoint parts of each solve (medians)
    assert out["kernel_s"] > out["checks_s"]  # the streamline, not its certification, is the cost
