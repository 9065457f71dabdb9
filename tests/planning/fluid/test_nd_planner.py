"""fluidbench.planning.fluid.nd_planner: the n-link fluid planner behind the contract, graded by FCL."""

from __future__ import annotations

import numpy as np
import pytest

from fluidbench.planning.contract import Status
from fluidbench.planning.fluid.nd_planner import NdFluidPlanner
from fluidbench.world.problem import Query, load_problem
from fluidbench.world.scene import Scene

WALLS = """name = "walls5"
[arm]
links = [0.6, 0.6, 0.6, 0.6, 0.6]
[[obstacles]]
type = "wall"
point = [1.25, 0.0]
normal = [-1.0, 0.0]
[[obstacles]]
type = "wall"
point = [-1.25, 0.0]
normal = [1.0, 0.0]
"""
BOX = """[[obstacles]]
type = "box"
center = [0.0, -2.5]
size = [0.3, 0.3]
yaw = 0.0
"""


def _problem(tmp_path, text: str):
    path = tmp_path / "p.toml"
    path.write_text(text + '[[queries]]\nname = "q"\nstart = [1.2, 1.4, 1.6, 1.8, 2.0]\n'
                           'goal = [1.9, 1.7, 1.5, 1.3, 1.1]\n')
    return load_problem(path)


def _blocked_queries(problem, count: int, seed: int = 3) -> list[Query]:
    """Random valid start/goal pairs whose straight segment FCL rejects (queries that need planning)."""
    rng = np.random.default_rng(seed)
    scene, lower, upper = problem.scene, problem.bounds.lower, problem.bounds.upper
    out = []
    while len(out) < count:
        a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
        if scene.is_valid(a) and scene.is_valid(b) and not scene.motion_valid(a, b, problem.resolution_rad):
            out.append(Query(f"q{len(out)}", a, b))
    return out


def test_plans_blocked_five_link_queries_with_paths_fcl_accepts(tmp_path):
    problem = _problem(tmp_path, WALLS)
    planner = NdFluidPlanner(problem.resolution_rad)
    planner.setup(problem)
    solved = 0
    for query in _blocked_queries(problem, 6):
        result = planner.solve(query, budget_s=5.0, seed=1)
        assert result.status in (Status.EXACT_SOLUTION, Status.APPROXIMATE_SOLUTION), result
        if result.status == Status.EXACT_SOLUTION:
            solved += 1
            np.testing.assert_allclose(result.path[0], query.start)
            np.testing.assert_allclose(result.path[-1], query.goal)
            assert problem.scene.path_valid(result.path)  # FCL at the strict resolution
            assert result.info["models"] > 0
    assert solved >= 5


def test_a_box_is_planned_around_and_the_checks_are_counted(tmp_path):
    """The box below the arm: blocked queries solved with paths FCL accepts, pieces added where a path met it, and
    every state the exact checker tested counted in Scene.checks (the `checks` column)."""
    problem = _problem(tmp_path, WALLS + BOX.replace("[0.0, -2.5]", "[0.0, -1.9]").replace("[0.3, 0.3]", "[0.5, 0.5]"))
    planner = NdFluidPlanner(problem.resolution_rad)
    planner.setup(problem)
    solved = pieces = 0
    box_alone = Scene(problem.arm, [problem.obstacles[2]])
    queries = [q for q in _blocked_queries(problem, 100, seed=5)
               if not box_alone.motion_valid(q.start, q.goal, problem.resolution_rad)][:6]
    assert len(queries) == 6
    for query in queries:
        before = problem.scene.checks
        result = planner.solve(query, budget_s=5.0, seed=1)
        if result.status == Status.EXACT_SOLUTION:
            assert problem.scene.checks - before >= len(result.path) + 1  # the ends, then a state per motion at least
            solved += 1
            assert problem.scene.path_valid(result.path)
            pieces += result.info["pieces"] > 0
    assert solved >= 5 and pieces >= 1


def test_wrapping_joints_are_refused_in_words(tmp_path):
    wrapping = _problem(tmp_path, WALLS.replace("[arm]", "[bounds]\nwrap = [true, false, false, false, false]\n[arm]"))
    planner = NdFluidPlanner(wrapping.resolution_rad)
    planner.setup(wrapping)
    result = planner.solve(wrapping.queries[0], budget_s=1.0, seed=1)
    assert (result.status, result.message) == (Status.INFEASIBLE, "model not applicable: continuous (wrap) joints")


def test_invalid_ends_and_the_budget(tmp_path):
    problem = _problem(tmp_path, WALLS)
    planner = NdFluidPlanner(problem.resolution_rad)
    planner.setup(problem)
    inside = np.zeros(5)  # the stretched arm along +x: its tip 3 m out, behind the wall at x = 1.25 m
    good = problem.queries[0]
    assert planner.solve(Query("s", inside, good.goal), 1.0, 1).status == Status.INVALID_START
    assert planner.solve(Query("g", good.start, inside), 1.0, 1).status == Status.INVALID_GOAL
    (blocked,) = _blocked_queries(problem, 1)
    assert planner.solve(blocked, budget_s=0.0, seed=1).status == Status.TIMEOUT


def test_a_bad_resolution_is_refused():
    with pytest.raises(ValueError, match="resolution_rad: must be a positive number"):
        NdFluidPlanner(0.0)


@pytest.mark.parametrize("preset", ["fluid", "fluid@ompl"])
def test_the_fluid_presets_plan_more_links_through_it(tmp_path, preset):
    from fluidbench import make_planner

    problem = _problem(tmp_path, WALLS)
    planner = make_planner(preset)
    planner.setup(problem)
    query = _blocked_queries(problem, 1)[0]
    result = planner.solve(query, budget_s=5.0, seed=1)
    assert result.status == Status.EXACT_SOLUTION and problem.scene.path_valid(result.path)
    expected = 0.01 if preset == "fluid" else 2 * np.pi * 5 ** 0.5 / 100  # OMPL's 1 % of the space's extent
    assert planner._nd.resolution_rad == pytest.approx(expected)


def test_the_paper_preset_is_refused_not_crashed_and_fluid_plans_boxes(tmp_path):
    from fluidbench import make_planner

    walls = _problem(tmp_path, WALLS)
    paper = make_planner("fluid_paper")
    paper.setup(walls)
    result = paper.solve(walls.queries[0], 1.0, 1)
    assert (result.status, result.message) == (
        Status.INFEASIBLE, "model not applicable: the paper's models are 2-D and 3-D; this arm has 5 links")
    boxes = _problem(tmp_path, WALLS + BOX)
    fluid = make_planner("fluid")
    fluid.setup(boxes)
    result = fluid.solve(boxes.queries[0], 1.0, 1)
    assert result.status == Status.EXACT_SOLUTION and boxes.scene.path_valid(result.path)
