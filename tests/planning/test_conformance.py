"""One conformance suite over every preset in planners/ (scikit-learn's check-suite idea): the contract of
fluidbench.planning.contract holds for OMPL's planners and the fluid planner alike."""


import numpy as np
import pytest

from fluidbench.planning.contract import PlanResult, Status
from fluidbench.planning.registry import available_presets, resolve_presets
from fluidbench.world.problem import Query, load_problem
from tests import ROOT

VARIANTS = ["fluid@0.03", "fluid@ompl"]
"""Resolution variants held to the same contract (docs/planners.md): the fluid planner certifying at RES."""
PRESETS = sorted(available_presets(ROOT / "planners")) + VARIANTS
BUDGET_S = 0.3
BASELINES = {"straight"}
"""Presets that do not plan (docs/planners.md): they solve straight-line-feasible queries only."""


@pytest.fixture(scope="module")
def walls():
    return load_problem(ROOT / "problems" / "paper_walls.toml")


@pytest.fixture(scope="module", params=PRESETS)
def planner(request, walls):
    planner = resolve_presets([request.param], ROOT / "planners")[0].build()
    planner.setup(walls)
    return planner


def test_every_preset_is_found():
    assert {"fluid", "fluid_paper", "rrtconnect", "rrtstar", "prm", "prmstar", "bitstar"} <= set(PRESETS)


def _well_formed(result):
    assert isinstance(result, PlanResult) and isinstance(result.status, Status)
    assert isinstance(result.message, str) and isinstance(result.info, dict)
    assert all(isinstance(v, float) for v in result.info.values())
    assert all(len(sample) == 2 for sample in result.progress)
    assert result.first_solution_s is None or result.first_solution_s >= 0


def _a_path_from_start_to_goal(result, query, walls):
    assert result.status == Status.EXACT_SOLUTION, result.message
    path = np.asarray(result.path)
    assert path.ndim == 2 and path.shape[1] == walls.dof
    np.testing.assert_allclose(path[0], query.start, atol=1e-9)
    np.testing.assert_allclose(path[-1], query.goal, atol=1e-9)
    assert np.all(path >= walls.bounds.lower - 1e-9) and np.all(path <= walls.bounds.upper + 1e-9)


def test_solve_returns_a_well_formed_result(planner, walls):
    """The paper query (its straight segment crosses a wall): solved by every planner, refused with a message by a
    baseline that does not plan."""
    query = walls.query("paper")
    result = planner.solve(query, BUDGET_S, 1)
    _well_formed(result)
    if planner.name in BASELINES:
        assert result.status == Status.INFEASIBLE and not result.solved and result.message
        return
    _a_path_from_start_to_goal(result, query, walls)


ZERO_LENGTH_BUG = ("og.AORRTC (OMPL 2.0 wheel) on a query whose start and goal connect directly logs \"Zero-length "
                   "path found. May have a common start/goal.\" and returns the path [goal, goal] (the harness grades "
                   "it invalid: it does not start at the start)")
ZERO_LENGTH_PRESETS = {"aorrtc", "aorrtc_exact"}


def test_a_straight_line_feasible_query_is_solved_by_every_preset(planner, walls, request):
    if planner.name in ZERO_LENGTH_PRESETS:
        request.applymarker(pytest.mark.xfail(strict=True, reason=ZERO_LENGTH_BUG))
    query = Query("small", np.full(3, -1.5), np.array([-1.2, -1.5, -1.7]))
    assert walls.scene.motion_valid(query.start, query.goal, walls.resolution_rad / 10)
    result = planner.solve(query, BUDGET_S, 1)
    _well_formed(result)
    _a_path_from_start_to_goal(result, query, walls)


def test_start_in_collision_is_invalid_start(planner, walls):
    stretched = np.zeros(3)  # the arm along +x reaches x = 3 m, through the wall at x = 1.25 m
    result = planner.solve(Query("bad", stretched, walls.query("paper").goal), BUDGET_S, 1)
    assert result.status == Status.INVALID_START
    assert not result.solved


def test_goal_in_collision_is_invalid_goal(planner, walls):
    result = planner.solve(Query("bad", walls.query("paper").start, np.zeros(3)), BUDGET_S, 1)
    assert result.status == Status.INVALID_GOAL
