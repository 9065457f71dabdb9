"""OmplPlanner through the Planner contract: every OMPL preset solves the paper query with a valid path, anytime
progress is monotone, feasibility planners stop early, seeds reproduce, and bad names/params/starts are reported."""

from __future__ import annotations

import math
import time
import tomllib

import numpy as np
import pytest

from fluidbench.bench.metrics import path_length
from fluidbench.planning.contract import Status
from fluidbench.planning.ompl.planners import OmplPlanner, available_planners, settable_params
from fluidbench.world.problem import Query, load_problem, parse_problem
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")
QUERY = PAPER.query("paper")
OMPL_PRESETS = ("rrtconnect", "rrtstar", "prm", "prmstar", "bitstar")
BUDGET_S = 0.5
STRICT_FACTOR = 10.0


def _preset(name: str) -> OmplPlanner:
    data = tomllib.loads((ROOT / "planners" / f"{name}.toml").read_text(encoding="utf-8"))
    return OmplPlanner(data["planner"], data.get("params", {}), data["anytime"], name)


@pytest.fixture(scope="module")
def paper_results() -> dict[str, list]:
    """Each OMPL preset on the paper query, seeds 1 and 2 (one planner object per preset, set up once)."""
    results = {}
    for name in OMPL_PRESETS:
        planner = _preset(name)
        planner.setup(PAPER)
        runs = []
        for seed in (1, 2):
            began = time.perf_counter()
            result = planner.solve(QUERY, BUDGET_S, seed)
            runs.append((result, time.perf_counter() - began))
        results[name] = runs
    return results


def test_presets_describe_themselves() -> None:
    for name in OMPL_PRESETS:
        data = tomllib.loads((ROOT / "planners" / f"{name}.toml").read_text(encoding="utf-8"))
        assert set(data) <= {"description", "planner", "anytime", "params"}
        kind = "Anytime planner" if data["anytime"] else "Feasibility planner"
        assert kind in data["description"]
        assert data["planner"] in available_planners()


@pytest.mark.parametrize("name", OMPL_PRESETS)
def test_preset_solves_the_paper_query(paper_results, name: str) -> None:
    strict_failures = 0
    for result, elapsed in paper_results[name]:
        assert result.status == Status.EXACT_SOLUTION and result.solved, result.message
        path = result.path
        assert path.ndim == 2 and path.shape[1] == 3 and len(path) >= 2
        np.testing.assert_array_equal(path[0], QUERY.start)
        np.testing.assert_array_equal(path[-1], QUERY.goal)
        assert PAPER.bounds.contains(path.min(axis=0)) and PAPER.bounds.contains(path.max(axis=0))
        # valid at the resolution OMPL planned with (Euclidean spacing there, max-norm here)
        assert PAPER.scene.path_valid(path, PAPER.resolution_rad)
        # a 10x stricter re-check may find sub-resolution penetrations (docs/design.md): counted, not asserted
        strict_failures += not PAPER.scene.path_valid(path, PAPER.resolution_rad / STRICT_FACTOR)
        assert elapsed < BUDGET_S + 0.25
        assert result.first_solution_s is None or 0.0 < result.first_solution_s <= elapsed
        # the last progress point is the returned path's cost (OMPL's path length = ours in R^n)
        assert result.progress[-1][1] == pytest.approx(path_length(path), rel=1e-9)
    print(f"{name}: {strict_failures}/{len(paper_results[name])} paths fail the {STRICT_FACTOR:g}x strict re-check")


@pytest.mark.parametrize("name", ("rrtstar", "prmstar", "bitstar"))
def test_anytime_progress_is_monotone_and_runs_to_the_budget(paper_results, name: str) -> None:
    for result, elapsed in paper_results[name]:
        assert result.progress, "anytime planners report progress"
        times = [t for t, _ in result.progress]
        costs = [c for _, c in result.progress]
        assert all(t1 >= t0 for t0, t1 in zip(times, times[1:]))
        assert all(c1 <= c0 for c0, c1 in zip(costs, costs[1:]))
        assert all(math.isfinite(c) and c > 0 for c in costs)
        assert elapsed >= 0.9 * BUDGET_S  # no cost threshold: it uses its budget
        if name != "prmstar":  # PRM* exposes no best cost while it runs
            assert result.first_solution_s == result.progress[0][0]
            assert costs[-1] < costs[0] or len(costs) == 1


@pytest.mark.parametrize("name", ("rrtconnect", "prm"))
def test_feasibility_planners_stop_at_the_first_solution(name: str) -> None:
    planner = _preset(name)
    planner.setup(PAPER)
    budget = 3.0
    began = time.perf_counter()
    result = planner.solve(QUERY, budget, 3)
    elapsed = time.perf_counter() - began
    assert result.solved
    assert elapsed < 0.5 * budget
    assert len(result.progress) == 1 and result.first_solution_s == result.progress[0][0]


def test_cost_threshold_stops_an_anytime_planner() -> None:
    planner = OmplPlanner("og.RRTstar", {"cost_threshold": 11.0}, anytime=True, name="rrtstar_11")
    planner.setup(PAPER)
    began = time.perf_counter()
    result = planner.solve(QUERY, 3.0, 1)
    assert time.perf_counter() - began < 1.5
    assert result.solved and path_length(result.path) < 11.0


def test_same_seed_same_path_in_process() -> None:
    planner = _preset("rrtconnect")
    planner.setup(PAPER)
    a = planner.solve(QUERY, BUDGET_S, 5)
    b = planner.solve(QUERY, BUDGET_S, 5)
    c = planner.solve(QUERY, BUDGET_S, 6)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.path.shape != c.path.shape or not np.array_equal(a.path, c.path)


def test_invalid_start_and_goal() -> None:
    in_collision = np.zeros(3)  # straight right: the tip is at x = 3 m, behind the wall x = 1.25 m
    assert not PAPER.scene.is_valid(in_collision)
    for name in OMPL_PRESETS:
        planner = _preset(name)
        planner.setup(PAPER)
        result = planner.solve(Query("bad_start", in_collision, QUERY.goal), 0.2, 1)
        assert result.status == Status.INVALID_START and not result.solved, (name, result)
        assert "start" in result.message
    planner = _preset("rrtconnect")
    planner.setup(PAPER)
    result = planner.solve(Query("bad_goal", QUERY.start, in_collision), 0.1, 1)
    assert result.status == Status.INVALID_GOAL and "goal" in result.message
    outside = Query("outside", np.array([-1.5708, -1.5708, 3.5]), QUERY.goal)
    assert planner.solve(outside, 0.1, 1).status == Status.INVALID_START


def test_tiny_budget_is_not_a_solution() -> None:
    for name in ("rrtconnect", "rrtstar"):
        planner = _preset(name)
        planner.setup(PAPER)
        result = planner.solve(QUERY, 1e-5, 1)
        if result.status == Status.EXACT_SOLUTION:  # possible on a fast machine; then it must be real
            np.testing.assert_array_equal(result.path[-1], QUERY.goal)
        else:
            assert not result.solved
            assert result.status in (Status.TIMEOUT, Status.APPROXIMATE_SOLUTION)
            if result.path is not None:
                np.testing.assert_array_equal(result.path[0], QUERY.start)


def test_unknown_planner_is_an_error_listing_the_planners() -> None:
    with pytest.raises(ValueError, match="og.NoSuchPlanner") as error:
        OmplPlanner("og.NoSuchPlanner", {}, False, "x")
    assert "og.RRTConnect" in str(error.value) and "param" not in str(error.value)
    with pytest.raises(ValueError, match="PathSimplifier"):
        OmplPlanner("PathSimplifier", {}, False, "x")  # in og, but not a planner


def test_unknown_or_bad_param_is_an_error_naming_it() -> None:
    with pytest.raises(ValueError, match="'rnage'") as error:
        OmplPlanner("og.RRTConnect", {"rnage": 0.5}, False, "x")
    assert "range" in str(error.value)  # lists what is settable
    with pytest.raises(ValueError, match="'range'"):
        OmplPlanner("og.RRTConnect", {"range": "far"}, False, "x")
    with pytest.raises(ValueError, match="'cost_threshold'"):
        OmplPlanner("og.RRTstar", {"cost_threshold": -1.0}, True, "x")


def test_params_are_applied_by_any_common_spelling() -> None:
    for params in ({"range": 0.5}, {"Range": 0.5}, {"goal_bias": 0.1, "rewire_factor": 1.2},
                   {"delay_collision_checking": False}, {"goalBias": 0.2}):
        OmplPlanner("og.RRTstar", params, True, "x")
    OmplPlanner("og.BITstar", {"samples_per_batch": 50, "use_k_nearest": False}, True, "x")
    OmplPlanner("og.PRM", {"max_nearest_neighbors": 8}, False, "x")
    assert {"range", "goal_bias", "rewire_factor", "cost_threshold"} <= set(settable_params("og.RRTstar"))
    planner = OmplPlanner("RRTConnect", {"range": 0.3}, False, "short")
    planner.setup(PAPER)
    result = planner.solve(QUERY, BUDGET_S, 1)
    assert result.solved
    steps = np.linalg.norm(np.diff(result.path, axis=0), axis=1)
    assert np.all(steps <= 0.3 + 1e-9)  # RRTConnect extends by at most `range`


def test_solve_needs_setup() -> None:
    with pytest.raises(RuntimeError):
        OmplPlanner("og.RRTConnect", {}, False, "x").solve(QUERY, 0.1, 1)


def test_wrapped_joint_is_planned_as_so2() -> None:
    problem = parse_problem({
        "name": "wrap_walls",
        "arm": {"links": [1.0, 1.0, 1.0]},
        "bounds": {"lower": [-math.pi] * 3, "upper": [math.pi] * 3, "wrap": [True, True, True]},
        "obstacles": [{"type": "wall", "point": [1.25, 0.0], "normal": [-1.0, 0.0]},
                      {"type": "wall", "point": [-1.25, 0.0], "normal": [1.0, 0.0]}],
        "queries": [{"name": "paper", "start": [-1.5708] * 3, "goal": [1.5708] * 3}],
    })
    query = problem.query("paper")
    planner = OmplPlanner("og.RRTConnect", {}, False, "rrtconnect")
    planner.setup(problem)
    result = planner.solve(query, BUDGET_S, 1)
    assert result.solved
    path = result.path
    np.testing.assert_array_equal(path[0], query.start)
    # the goal is reached modulo 2 pi; consecutive waypoints differ by the shortest angular step
    np.testing.assert_allclose(np.mod(path[-1] - query.goal + math.pi, 2 * math.pi) - math.pi, 0.0, atol=1e-9)
    assert np.all(np.abs(np.diff(path, axis=0)) <= math.pi + 1e-12)
    assert problem.scene.path_valid(path, problem.resolution_rad)
