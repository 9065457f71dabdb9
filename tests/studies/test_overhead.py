"""fluidbench.studies.overhead: the per-stage overhead measurement and the marginal cost of a run of a whole suite."""

import math
import sys

import numpy as np
import pytest

from fluidbench.planning.ompl.space import array_to_state, make_space_information
from fluidbench.studies.overhead import (
    SIMPLIFY_SOURCES,
    StraightLine,
    anonymous_mb,
    fork_floor,
    marginal_cost,
    measure_overhead,
    python_callbacks,
    simplify_costs,
    simplify_table,
)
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


def test_the_trivial_planner_takes_its_waypoints():
    query = load_problem(ROOT / "problems" / "free_space.toml").queries[0]
    path = StraightLine.from_params("s", {"waypoints": 50}).solve(query, 1.0, 1).path
    assert path.shape == (50, 3)
    np.testing.assert_array_equal(path[[0, -1]], [query.start, query.goal])
    steps = np.diff(path, axis=0)
    np.testing.assert_allclose(steps, np.broadcast_to((query.goal - query.start) / 49, steps.shape), atol=1e-15)
    for bad in (1, 2.5, True):
        with pytest.raises(ValueError, match="waypoints"):
            StraightLine("s", bad)


def test_python_callbacks_counts_the_crossings_from_ompl():
    """One callback per state on OMPL's own motion validator, one per motion on the compiled one; the profiler that
    was set before is set again."""
    problem = load_problem(ROOT / "problems" / "paper_walls.toml")
    q0, q1 = np.full(3, -1.5), np.array([-1.5, -1.2, -1.0])
    for compiled in (False, True):
        si = make_space_information(problem, checker="exact", compiled_motions=compiled)
        a, b = array_to_state(si, q0), array_to_state(si, q1)
        problem.scene.reset_checks()
        ok, calls = python_callbacks(lambda: si.checkMotion(a, b))
        assert ok and problem.scene.checks > 10
        assert calls == (1 if compiled else problem.scene.checks)
    assert sys.getprofile() is None


def test_simplify_costs_on_the_paths_planners_return():
    """Every source: the stage gives the per-state validator's waypoints and checks as many states, with a Python
    callback per motion or state checked alone instead of one per state (the two-waypoint line: nothing to do)."""
    costs = {c["source"]: c for c in simplify_costs(runs=2)}
    assert list(costs) == [label for label, _, _ in SIMPLIFY_SOURCES]
    for c in costs.values():
        assert c["paths"] == 2 and c["same"] == 1.0
        assert c["checks"] == c["per_state_checks"] == c["per_state_callbacks"]
        assert c["simplify_s"] > 0 and c["per_state_s"] > 0
    two = costs["straight, 2 waypoints"]
    assert two["waypoints"] == two["simplified_waypoints"] == 2 and two["checks"] == two["callbacks"] == 0
    fifty = costs["straight, 50 waypoints"]
    assert fifty["waypoints"] == 50 and fifty["simplified_waypoints"] == 2
    for label in ("straight, 50 waypoints", "rrtconnect_exact", "fluid"):
        c = costs[label]
        assert c["checks"] > 1000 and c["callbacks"] < c["checks"] / 10, label
        assert c["problem"] == ("free_space" if label.startswith("straight") else "paper_walls")
    assert costs["fluid"]["waypoints"] > costs["rrtconnect_exact"]["waypoints"]  # streamlines are dense
    with pytest.raises(ValueError, match="runs"):
        simplify_costs(runs=0)
    lines = simplify_table(list(costs.values())).splitlines()
    assert len(lines) == 1 + len(costs) and lines[0].split()[:3] == ["path", "problem", "waypoints"]
    assert lines[2].split()[:7] == ["straight,", "50", "waypoints", "free_space", "50", "->", "2"]
    assert all(line.endswith("100%") for line in lines[1:])  # the same simplified paths either way


@pytest.mark.parametrize(("executor", "process_per"), [("inline", "preset"), ("process", "preset"), ("process", "run")])
def test_marginal_cost_runs_two_whole_suites(executor, process_per):
    cost = marginal_cost(executor, (2, 5), process_per=process_per)
    assert cost["process_per"] == process_per and cost["waypoints"] == 2
    assert sorted(cost["total_s"]) == [2, 5] and all(t > 0 for t in cost["total_s"].values())
    assert cost["marginal_s"] == pytest.approx((cost["total_s"][5] - cost["total_s"][2]) / 3)
    with pytest.raises(ValueError):
        marginal_cost(executor, (5, 2))


def test_marginal_cost_runs_the_paths_it_is_given():
    """The suite's rows carry the asked waypoints, and their simplification stage worked on them (~11 000 states
    checked at >= 50 ns each, where a 2-waypoint path is returned in microseconds)."""
    cost = marginal_cost("inline", (1, 2), waypoints=50)
    assert cost["waypoints"] == 50 and cost["simplify_s"] > 2e-4
    assert cost["marginal_s"] == pytest.approx(cost["total_s"][2] - cost["total_s"][1])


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
