"""The fluid planner on the paper's scenario: both presets solve the paper query with paths valid on the strict FCL
re-check, the documented stall without symmetry breaking, free space, and honest failure statuses."""

import dataclasses

import numpy as np
import pytest

from fluidbench.bench.metrics import path_length
from fluidbench.planning.contract import Status
from fluidbench.planning.fluid import FluidOptions, FluidPlanner, maps
from fluidbench.planning.fluid.obstacles import ModelNotApplicable
from fluidbench.planning.registry import load_preset
from fluidbench.world.problem import Query, load_problem, parse_problem
from fluidbench.world.scene import Wall
from tests import ROOT

STRICT = 0.001  # rad: 10x the planning resolution


def _plan(problem, options_or_preset, query="paper", budget=5.0):
    planner = (load_preset(ROOT / "planners" / f"{options_or_preset}.toml").build()
               if isinstance(options_or_preset, str) else FluidPlanner(options_or_preset))
    planner.setup(problem)
    return planner.solve(problem.query(query), budget, 1)


@pytest.mark.parametrize("preset", ["fluid", "fluid_paper"])
def test_presets_solve_the_paper_query_validly(walls, preset):
    result = _plan(walls, preset)
    assert result.status == Status.EXACT_SOLUTION, result.message
    path = result.path
    np.testing.assert_array_equal(path[0], walls.query("paper").start)
    np.testing.assert_array_equal(path[-1], walls.query("paper").goal)
    assert walls.scene.path_valid(path, STRICT)
    # longer than the blocked straight line (5.44 rad), in the range measured for the paper's scheme (7.8-8.2 rad, docs/design.md)
    assert 5.5 < path_length(path) < 9.0


@pytest.mark.parametrize("model", ["paper", "exact"])
def test_without_symmetry_break_the_paper_query_stalls(walls, model):
    """The paper's start, goal and tip-model centre are collinear: the flow meets the front stagnation point."""
    result = _plan(walls, FluidOptions(model=model, symmetry_break_rad=0.0, recoveries=0, guard_band_rad=0.0))
    assert result.status == Status.APPROXIMATE_SOLUTION
    assert "stagnation" in result.message
    assert walls.scene.path_valid(result.path, STRICT)  # the partial path is still collision-free
    assert np.linalg.norm(result.path[-1] - walls.query("paper").goal) > 1.0


def test_stall_recovery_solves_without_symmetry_break(walls):
    result = _plan(walls, FluidOptions(symmetry_break_rad=0.0, recoveries=3))
    assert result.status == Status.EXACT_SOLUTION
    assert result.info["recoveries"] >= 1
    assert walls.scene.path_valid(result.path, STRICT)


def _box_trap():
    """The box trap (boxes-1-000 random-003 before the family was regenerated): the flow from the start runs into a
    pocket where ray-cast pieces meet."""
    problem = load_problem(ROOT / "tests" / "planning" / "fluid" / "box_trap.toml")
    return problem, problem.query("random-003")


def test_subgoal_recovery_leaves_a_pocket_that_kicks_do_not():
    """The preset's recovery against the old one on the same pocket and seeds: the flow to a random subgoal leaves it
    (strictly valid paths by FCL), tangential kicks of recovery_rad stay in its basin."""
    problem, query = _box_trap()
    preset = load_preset(ROOT / "planners" / "fluid.toml")
    assert preset.params["recovery"] == "subgoal"
    solved = {}
    for recovery in ("kick", "subgoal"):
        planner = FluidPlanner.from_params("fluid", {**preset.params, "recovery": recovery})
        planner.setup(problem)
        results = [planner.solve(query, 5.0, seed) for seed in range(1, 5)]
        solved[recovery] = sum(r.status == Status.EXACT_SOLUTION and problem.scene.path_valid(r.path, STRICT)
                               for r in results)
        assert all(r.info["recoveries"] >= 1 for r in results)
    assert solved["subgoal"] >= 3 and solved["kick"] <= 1, solved


def test_a_subgoal_is_reached_then_the_flow_heads_for_the_goal(monkeypatch):
    problem, query = _box_trap()
    planner = FluidPlanner.from_params("fluid", {**load_preset(ROOT / "planners" / "fluid.toml").params})
    planner.setup(problem)
    drawn = []
    subgoal = planner._subgoal
    monkeypatch.setattr(planner, "_subgoal", lambda q, rng: drawn.append(subgoal(q, rng)) or drawn[-1])
    result = planner.solve(query, 5.0, 1)
    assert result.status == Status.EXACT_SOLUTION and drawn
    for point in drawn:  # a subgoal: within subgoal_rad, inside the bounds, outside every model
        assert np.all(point >= problem.bounds.lower) and np.all(point <= problem.bounds.upper)
        assert planner._inside(point) == ""
    near = [np.linalg.norm(result.path - point, axis=1).min() for point in drawn]
    assert min(near) <= planner.options.goal_tolerance_rad + 1e-9  # the flow reached one, and went on to the goal
    np.testing.assert_array_equal(result.path[-1], query.goal)


def test_a_subgoal_is_drawn_in_the_ball_and_falls_back_to_the_stuck_point(walls, monkeypatch):
    planner = FluidPlanner(FluidOptions(recovery="subgoal", subgoal_rad=0.3))
    planner.setup(walls)
    q = np.asarray(walls.query("paper").start, float)
    rng = np.random.default_rng(3)
    for _ in range(20):
        point = planner._subgoal(q, rng)
        assert np.linalg.norm(point - q) <= 0.3 and planner._inside(point) == ""
    monkeypatch.setattr(planner, "_inside", lambda x: "a model")  # every draw inside a model: stay where it is
    np.testing.assert_array_equal(planner._subgoal(q, rng), q)


def test_bad_recovery_options_are_clear_errors():
    with pytest.raises(ValueError, match="recovery: must be one of"):
        FluidOptions(recovery="jump")
    with pytest.raises(ValueError, match="subgoal_rad: must be a finite number > 0"):
        FluidOptions(subgoal_rad=0.0)


def test_free_space_is_the_straight_line_with_links_extended():
    """The paper's Fig. 8: without obstacles the arm moves along the C-space diagonal, all links aligned."""
    free = load_problem(ROOT / "problems" / "free_space.toml")
    result = _plan(free, "fluid")
    assert result.solved
    query = free.query("paper")
    assert path_length(result.path) == pytest.approx(np.linalg.norm(query.goal - query.start), rel=1e-3)
    assert np.max(np.ptp(result.path[2:], axis=1)) < 2e-3  # theta_1 = theta_2 = theta_3 up to the 1e-3 break


@pytest.mark.parametrize("preset", ["fluid", "fluid_paper"])
def test_alt_goal_is_outside_the_paper_models_and_both_presets_solve_it(walls, preset):
    """Fig. 11 (our reading, docs/design.md): the paper reports success there, so its own models must allow it."""
    result = _plan(walls, preset, "alt_goal")
    assert result.status == Status.EXACT_SOLUTION
    assert walls.scene.path_valid(result.path, STRICT)


def test_a_goal_inside_the_paper_tip_model_is_reported(walls):
    """(pi/2, pi/2, 0) is valid but 0.24 rad inside the paper's tip ellipsoid (radius acos(k' - 2) = 2.4575 rad about
    the origin, |q| = pi / sqrt(2) = 2.2214 rad): the paper's method cannot start its flow there; `fluid` can."""
    goal = np.array([np.pi / 2, np.pi / 2, 0.0])
    assert walls.scene.is_valid(goal)
    query = Query("inside", walls.query("paper").start, goal)
    paper = load_preset(ROOT / "planners" / "fluid_paper.toml").build()
    paper.setup(walls)
    result = paper.solve(query, 5.0, 1)
    assert result.status == Status.INFEASIBLE and "goal inside" in result.message
    exact = load_preset(ROOT / "planners" / "fluid.toml").build()
    exact.setup(walls)
    assert exact.solve(query, 5.0, 1).status == Status.EXACT_SOLUTION


def test_invalid_start_and_goal_are_reported(walls):
    planner = FluidPlanner()
    planner.setup(walls)
    stretched = np.zeros(3)  # all links along +x: the tip is beyond x = 1.25
    ok = walls.query("paper").start
    assert planner.solve(Query("bad", stretched, ok), 1.0, 1).status == Status.INVALID_START
    assert planner.solve(Query("bad", ok, stretched), 1.0, 1).status == Status.INVALID_GOAL


def test_random_queries_fluid_beats_the_paper_models():
    """docs/design.md: the paper's conservative models fail many random queries; the exact maps solve nearly all."""
    problem = load_problem(ROOT / "problems" / "paper_walls_random.toml")
    solved = {}
    for preset in ("fluid", "fluid_paper"):
        planner = load_preset(ROOT / "planners" / f"{preset}.toml").build()
        planner.setup(problem)
        results = [planner.solve(q, 2.0, 1) for q in problem.queries]
        solved[preset] = sum(r.solved and problem.scene.path_valid(r.path, STRICT) for r in results)
    assert solved["fluid"] >= 48
    assert solved["fluid_paper"] <= solved["fluid"] - 10


# ------------------------------------------------------------------------------------------ reactive interface
def test_direction_in_free_space_points_at_the_goal():
    free = parse_problem({"name": "free", "arm": {"links": [1.0, 1.0, 1.0]},
                          "queries": [{"name": "q", "start": [0.0, 0.0, 0.0], "goal": [1.0, 0.5, -0.5]}]})
    planner = FluidPlanner(FluidOptions(joint_limits=False))
    planner.setup(free)
    q, goal = np.array([0.2, 0.3, 0.1]), np.array([1.0, 0.5, -0.5])
    unit, d_min = planner.direction(q, goal)
    assert unit == pytest.approx((goal - q) / np.linalg.norm(goal - q), abs=1e-12)
    assert d_min > 1e5  # the identity model is "infinitely" far


def test_direction_never_points_into_a_model_within_the_guard_band(walls):
    """Near a model surface the no-penetration guard removes the inward component: unit . grad d >= 0."""
    planner = FluidPlanner(FluidOptions(joint_limits=False))
    planner.setup(walls)
    rng = np.random.default_rng(2)
    goal = walls.query("paper").goal
    seen = 0
    for q in rng.uniform(-np.pi, np.pi, (1500, 3)):
        unit, d_min = planner.direction(q, goal)
        near = [i for i in range(len(planner.models)) if 0.0 <= planner.models.map(i).distance(q) < 0.02]
        for i in near:
            grad = planner.models.map(i).gradient(q)
            assert unit[: len(grad)] @ grad >= -1e-9
            seen += 1
    assert seen > 0


def test_set_obstacles_rebuilds_the_models(walls):
    planner = FluidPlanner(FluidOptions(joint_limits=False))
    planner.setup(walls)
    before = planner.models.rows.copy()
    moved = (Wall((1.5, 0.0), (-1.0, 0.0)), walls.obstacles[1])
    elapsed = planner.set_obstacles(moved)
    assert elapsed > 0 and planner.models.rows.shape == before.shape
    assert not np.array_equal(planner.models.rows, before)  # the wall moved: its joint sets changed
    fresh = FluidPlanner(FluidOptions(joint_limits=False))
    fresh.setup(dataclasses.replace(walls, obstacles=moved))
    assert np.array_equal(planner.models.rows, fresh.models.rows)
    planner.set_obstacles((Wall((0.5, 0.0), (-1.0, 0.0)), walls.obstacles[1]))  # link 1 reaches it: a slab
    assert planner.models is not None and (planner.models.kinds == maps.SLAB).sum() == 1
    planner.set_obstacles((Wall((0.01, 0.0), (-1.0, 0.0)), walls.obstacles[1]))  # the base touches it: no model
    assert planner.models is None and "the base is within" in planner.not_applicable
    with pytest.raises(ModelNotApplicable, match="the base is within"):
        planner.direction(np.zeros(3), np.ones(3))
