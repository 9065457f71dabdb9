"""One conformance suite over every preset in planners/ (scikit-learn's check-suite idea): the checks of
fluidbench.bench.conformance (what `fluidbench check-planner` runs on any planner) pass for OMPL's planners and the
fluid planner alike; beyond the contract, every committed planning preset solves the paper query and says
INVALID_START / INVALID_GOAL as OMPL does."""

import pytest

from fluidbench.bench.conformance import CHECKS, check_planner
from fluidbench.planning.contract import Status
from fluidbench.planning.registry import available_presets, resolve_presets
from fluidbench.world.problem import load_problem
from tests import ROOT

VARIANTS = ["fluid@0.03", "fluid@ompl"]
"""Resolution variants held to the same contract (docs/planners.md): the fluid planner certifying at RES."""
PRESETS = sorted(available_presets(ROOT / "planners")) + VARIANTS
BUDGET_S = 0.3
BASELINES = {"straight"}
"""Presets that do not plan (docs/planners.md): they solve straight-line-feasible queries only."""
ZERO_LENGTH_BUG = ("og.AORRTC (OMPL 2.0 wheel) on a query whose start and goal connect directly logs \"Zero-length "
                   "path found. May have a common start/goal.\" and returns the path [goal, goal] (the harness grades "
                   "it invalid: it does not start at the start)")
ZERO_LENGTH_PRESETS = {"aorrtc", "aorrtc_exact"}


@pytest.fixture(scope="module", params=PRESETS)
def checked(request):
    preset = resolve_presets([request.param], ROOT / "planners")[0]
    return preset.name, {r.name: r for r in check_planner(preset, budget_s=BUDGET_S).results}


def test_every_preset_is_found():
    assert {"fluid", "fluid_paper", "rrtconnect", "rrtstar", "prm", "prmstar", "bitstar"} <= set(PRESETS)


def test_the_straight_query_is_free_by_fcl():
    """The check's straight-line query is what it says, by FCL at a tenth of the problem's resolution."""
    walls = load_problem(ROOT / "problems" / "paper_walls.toml")
    check = next(c for c in CHECKS if c.name == "straight_query")
    query = check.query(walls)
    assert walls.scene.motion_valid(query.start, query.goal, walls.resolution_rad / 10)
    hard = next(c for c in CHECKS if c.name == "hard_query").query(walls)
    assert not walls.scene.motion_valid(hard.start, hard.goal, walls.resolution_rad)


@pytest.mark.parametrize("check", ["setup", *(c.name for c in CHECKS)])
def test_every_check_passes(checked, check, request):
    name, results = checked
    if check == "straight_query" and name in ZERO_LENGTH_PRESETS:
        request.applymarker(pytest.mark.xfail(strict=True, reason=ZERO_LENGTH_BUG))
    assert results[check].passed, results[check].reason


def test_the_paper_query_is_solved_by_every_planner_and_refused_by_a_baseline_that_does_not_plan(checked):
    name, results = checked
    expected = Status.INFEASIBLE if name in BASELINES else Status.EXACT_SOLUTION
    assert results["hard_query"].status == expected
    assert results["independent_solves"].status == expected


def test_a_start_or_goal_in_collision_gets_ompls_status(checked):
    _, results = checked
    assert results["invalid_start"].status == Status.INVALID_START
    assert results["invalid_goal"].status == Status.INVALID_GOAL
