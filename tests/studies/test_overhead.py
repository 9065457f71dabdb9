"""fluidbench.studies.overhead: the per-stage overhead measurement and the marginal cost of a run of a whole suite."""

import math

import pytest

from fluidbench.studies.overhead import StraightLine, anonymous_mb, fork_floor, marginal_cost, measure_overhead
from fluidbench.world.problem import load_problem
from tests import ROOT


def test_overhead_measurement():
    m = measure_overhead(runs=2)
    for key in ("bookkeeping_s", "timing_s", "row_s", "append_s", "metrics_s", "recheck_s", "recheck_fcl_s",
                "simplify_s", "process_s", "round_trip_s", "round_trip_fresh_s", "server_start_s",
                "fresh_process_time_s"):
        assert m[key] >= 0 and math.isfinite(m[key]), key
    assert m["server_anon_mb"] > 20  # numpy, FCL, OMPL, numba and the loaded kernels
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


@pytest.mark.parametrize(("executor", "process_per"), [("inline", "preset"), ("process", "preset"), ("process", "run")])
def test_marginal_cost_runs_two_whole_suites(executor, process_per):
    cost = marginal_cost(executor, (2, 5), process_per=process_per)
    assert cost["process_per"] == process_per
    assert sorted(cost["total_s"]) == [2, 5] and all(t > 0 for t in cost["total_s"].values())
    assert cost["marginal_s"] == pytest.approx((cost["total_s"][5] - cost["total_s"][2]) / 3)
    with pytest.raises(ValueError):
        marginal_cost(executor, (5, 2))


def test_fork_floor_probes_the_footprint_it_is_given():
    """Each probe holds the extra private memory it was asked for (its anonymous memory grows by that much) and
    reports finite fork and exit times; bad input is a clear error."""
    bare, heavy = fork_floor((0.0, 16.0), forks=3)
    assert heavy["anon_mb"] - bare["anon_mb"] == pytest.approx(16.0, abs=1.0)
    for probe in (bare, heavy):
        assert probe["spawn_s"] > 0 and probe["exit_s"] > 0 and math.isfinite(probe["spawn_s"] + probe["exit_s"])
    with pytest.raises(ValueError, match="forks"):
        fork_floor((0.0,), forks=0)
    with pytest.raises(ValueError, match="extra_mb"):
        fork_floor((-1.0,))


def test_anonymous_memory_of_a_process():
    before = anonymous_mb()
    block = bytes(range(256)) * (32 * 2**12)  # 32 MB, every page written
    assert anonymous_mb() - before == pytest.approx(32.0, abs=4.0)
    del block
    assert math.isnan(anonymous_mb(2**31 - 1))  # no such process
