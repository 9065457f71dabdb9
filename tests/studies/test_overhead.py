"""fluidbench.studies.overhead: the per-stage overhead measurement and the marginal cost of a run of a whole suite."""

import math

import pytest

from fluidbench.studies.overhead import StraightLine, marginal_cost, measure_overhead
from fluidbench.world.problem import load_problem
from tests import ROOT


def test_overhead_measurement():
    m = measure_overhead(runs=2)
    for key in ("bookkeeping_s", "timing_s", "row_s", "append_s", "metrics_s", "recheck_s", "recheck_fcl_s",
                "simplify_s", "process_s", "round_trip_s", "server_start_s", "fresh_process_time_s"):
        assert m[key] >= 0 and math.isfinite(m[key]), key
    assert m["recheck_s"] < m["recheck_fcl_s"]


def test_the_trivial_planner_is_the_straight_line():
    problem = load_problem(ROOT / "problems" / "free_space.toml")
    query = problem.queries[0]
    planner = StraightLine.from_params("s", {})
    planner.setup(problem)
    result = planner.solve(query, 1.0, 1)
    assert result.solved and result.path.tolist() == [list(query.start), list(query.goal)]
    with pytest.raises(ValueError):
        StraightLine.from_params("s", {"x": 1})


@pytest.mark.parametrize("executor", ["inline", "process"])
def test_marginal_cost_runs_two_whole_suites(executor):
    cost = marginal_cost(executor, (2, 5))
    assert sorted(cost["total_s"]) == [2, 5] and all(t > 0 for t in cost["total_s"].values())
    assert cost["marginal_s"] == pytest.approx((cost["total_s"][5] - cost["total_s"][2]) / 3)
    with pytest.raises(ValueError):
        marginal_cost(executor, (5, 2))
