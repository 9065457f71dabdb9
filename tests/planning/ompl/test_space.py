"""ompl_space: conversions round-trip, the validity checker is the Scene, OMPL's motion checks are at the problem's
resolution (counted state by state), wrapped joints are SO2, and the PathSimplifier stage keeps the endpoints and, with
its compiled motion checks, gives what OMPL's own motion validator gives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ompl import base as ob

from fluidbench.bench.harness import seed_ompl, set_up
from fluidbench.bench.metrics import path_length
from fluidbench.planning.ompl.space import (
    array_to_state,
    from_path_geometric,
    make_problem_definition,
    make_space_information,
    SIMPLIFIER_SPACES_KEPT,
    simplifier_space,
    simplify_path,
    state_to_array,
    to_path_geometric,
    unwrap_path,
    wrap_flags,
)
from fluidbench.planning.registry import resolve_presets
from fluidbench.world.problem import Query, load_problem, parse_problem
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")
FREE = load_problem(ROOT / "problems" / "free_space.toml")
BOXES_0 = load_problem(ROOT / "problems" / "boxes" / "boxes-1-000.toml")
BOXES_4 = load_problem(ROOT / "problems" / "boxes" / "boxes-1-004.toml")


def _wrap_problem(resolution: float = 0.01):
    """The paper's walls with joint 0 continuous (SO2) and joints 1, 2 bounded."""
    return parse_problem({
        "name": "wrap_walls", "resolution_rad": resolution,
        "arm": {"links": [1.0, 1.0, 1.0]},
        "bounds": {"lower": [-math.pi, -math.pi, -math.pi], "upper": [math.pi, math.pi, math.pi],
                   "wrap": [True, False, False]},
        "obstacles": [{"type": "wall", "point": [1.25, 0.0], "normal": [-1.0, 0.0]},
                      {"type": "wall", "point": [-1.25, 0.0], "normal": [1.0, 0.0]}],
        "queries": [{"name": "paper", "start": [-1.5708, -1.5708, -1.5708], "goal": [1.5708, 1.5708, 1.5708]}],
    })


WRAP = _wrap_problem()


def test_real_vector_space_has_the_bounds_and_resolution() -> None:
    si = make_space_information(PAPER)
    space = si.getStateSpace()
    assert not space.isCompound() and wrap_flags(si) is None
    bounds = space.getBounds()
    np.testing.assert_array_equal(bounds.low, PAPER.bounds.lower)
    np.testing.assert_array_equal(bounds.high, PAPER.bounds.upper)
    assert space.getLongestValidSegmentLength() == pytest.approx(PAPER.resolution_rad, rel=1e-12)


def test_state_round_trip() -> None:
    rng = np.random.default_rng(1)
    for problem in (PAPER, WRAP):
        si = make_space_information(problem)
        for q in rng.uniform(-3.1, 3.1, size=(20, 3)):
            np.testing.assert_array_equal(state_to_array(si, array_to_state(si, q)), q)
    si = make_space_information(WRAP)
    q = np.array([4.0, 0.5, -0.5])  # a wrapped joint is stored in [-pi, pi)
    np.testing.assert_allclose(state_to_array(si, array_to_state(si, q)), [4.0 - 2 * math.pi, 0.5, -0.5])
    with pytest.raises(ValueError):
        array_to_state(si, [0.0, 1.0])


def test_path_round_trip_and_length() -> None:
    si = make_space_information(PAPER)
    path = np.random.default_rng(2).uniform(-3.0, 3.0, size=(9, 3))
    pg = to_path_geometric(si, path)
    assert pg.getStateCount() == 9
    np.testing.assert_array_equal(from_path_geometric(pg, si), path)
    assert pg.length() == pytest.approx(path_length(path), abs=1e-12)


def test_wrapped_path_is_unwrapped_from_the_start() -> None:
    si = make_space_information(WRAP)
    assert wrap_flags(si) == (True, False, False)
    path = np.array([[3.0, 0.1, 0.2], [-3.0, 0.1, 0.3], [-2.0, 0.2, 0.3]])  # joint 0 crosses +-pi
    pg = to_path_geometric(si, path)
    out = from_path_geometric(pg, si, start=path[0])
    np.testing.assert_allclose(out[:, 0], [3.0, 2 * math.pi - 3.0, 2 * math.pi - 2.0], atol=1e-12)
    np.testing.assert_array_equal(out[:, 1:], path[:, 1:])
    # OMPL's compound distance is the L1 sum of per-joint distances (documented)
    d = np.abs(np.diff(out, axis=0)).sum()
    assert pg.length() == pytest.approx(d, abs=1e-12)
    # anchoring: a start given as its 2 pi-equivalent is reproduced exactly
    anchored = unwrap_path(path, (True, False, False), start=np.array([3.0 - 2 * math.pi, 0.1, 0.2]))
    assert anchored[0, 0] == pytest.approx(3.0 - 2 * math.pi)


def test_validity_checker_is_the_scene() -> None:
    for problem in (PAPER, WRAP):
        si = make_space_information(problem)
        scene = problem.scene
        rng = np.random.default_rng(4)
        for q in rng.uniform(-3.1, 3.1, size=(30, 3)):
            scene.reset_checks()
            assert si.isValid(array_to_state(si, q)) == scene.is_valid(q)
            assert scene.checks == 2  # one through OMPL, one direct


def _motion_checks(problem, q0: np.ndarray, q1: np.ndarray, resolution: float | None = None) -> tuple[bool, int]:
    si = make_space_information(problem, resolution)
    problem.scene.reset_checks()
    ok = si.checkMotion(array_to_state(si, q0), array_to_state(si, q1))
    return ok, problem.scene.checks


def _longest_segment(problem, resolution: float) -> float:
    length = make_space_information(problem, resolution).getStateSpace().getLongestValidSegmentLength()
    assert length == pytest.approx(resolution, rel=1e-12)
    return length


def test_motion_check_states_euclidean_in_real_vector_space() -> None:
    # DiscreteMotionValidator: n = ceil(|dq|_2 / resolution) sub-segments; states j = 1..n are checked
    q0 = np.array([1.5, 1.5, 1.5])
    for dq, res in [((0.1, 0.0, 0.0), 0.01), ((0.1, 0.1, 0.0), 0.01), ((0.05, -0.2, 0.13), 0.01),
                    ((0.3, 0.2, 0.1), 0.001)]:
        q1 = q0 + np.array(dq)
        ok, checks = _motion_checks(FREE, q0, q1, res)
        assert ok
        assert checks == math.ceil(np.linalg.norm(q1 - q0) / _longest_segment(FREE, res))


def test_motion_check_states_max_norm_with_wrap() -> None:
    q0 = np.array([3.1, 0.2, 0.3])
    q1 = np.array([-3.1, 0.25, 0.31])  # joint 0 moves 0.0832 rad across +-pi
    si = make_space_information(WRAP)
    WRAP.scene.reset_checks()
    assert si.checkMotion(array_to_state(si, q0), array_to_state(si, q1))
    step = 2 * math.pi - 6.2  # the largest per-joint move, rad
    assert WRAP.scene.checks == math.ceil(step / 0.01)  # the Scene's own max-norm rule
    ompl_checks = WRAP.scene.checks
    WRAP.scene.reset_checks()
    assert WRAP.scene.motion_valid(q0, np.array([3.1 + step, 0.25, 0.31]))  # the same motion, unwrapped
    assert ompl_checks == WRAP.scene.checks - 1  # the Scene also checks the segment's first state


def test_motion_check_rejects_a_wall_crossing() -> None:
    # straight down to straight right: the arm sweeps through the wall x = 1.25
    q0 = np.full(3, -math.pi / 2)
    q1 = np.zeros(3) - 0.3
    ok, _ = _motion_checks(PAPER, q0, q1)
    assert not ok
    assert not PAPER.scene.motion_valid(q0, q1)


def test_problem_definition_has_explicit_path_length_objective() -> None:
    si = make_space_information(PAPER)
    query = PAPER.query("paper")
    pdef = make_problem_definition(si, query, cost_threshold=12.5)
    assert pdef.hasOptimizationObjective()
    objective = pdef.getOptimizationObjective()
    assert isinstance(objective, ob.PathLengthOptimizationObjective)
    assert objective.getCostThreshold().value() == 12.5
    # (not read back with pdef.getStartState: in the 2.x bindings the returned state is freed twice -> segfault)
    assert pdef.getStartStateCount() == 1
    default = make_problem_definition(si, query).getOptimizationObjective()
    assert default.getCostThreshold().value() == 0.0  # OMPL's default: never satisfied


def test_simplify_shortens_and_keeps_endpoints() -> None:
    query = FREE.query("paper")
    rng = np.random.default_rng(5)
    zigzag = np.vstack([query.start, rng.uniform(-2.5, 2.5, size=(6, 3)), query.goal])
    out = simplify_path(FREE, zigzag, 0.5, seed=3)
    np.testing.assert_array_equal(out[0], query.start)
    np.testing.assert_array_equal(out[-1], query.goal)
    straight = float(np.linalg.norm(query.goal - query.start))
    assert path_length(out) < path_length(zigzag)
    assert path_length(out) == pytest.approx(straight, rel=1e-3)  # free space: the straight line
    again = simplify_path(FREE, zigzag, 0.5, seed=3)
    np.testing.assert_array_equal(out, again)  # seeded: reproducible


def test_simplify_stays_valid_at_the_planning_resolution() -> None:
    query = PAPER.query("paper")
    # one joint at a time (9.42 rad): fold link 3 up, then link 2, then swing link 1 up (x <= 1.02 m throughout)
    h = math.pi / 2
    path = np.array([query.start, [-h, -h, h], [-h, h, h], query.goal])
    assert PAPER.scene.path_valid(path)
    out = simplify_path(PAPER, path, 0.5, seed=1)
    np.testing.assert_array_equal(out[[0, -1]], path[[0, -1]])
    assert path_length(out) <= path_length(path) + 1e-9
    assert PAPER.scene.path_valid(out, PAPER.resolution_rad)
    assert len(simplify_path(PAPER, path[:2], 0.5)) == 2  # nothing to simplify


def test_resolution_must_be_positive() -> None:
    with pytest.raises(ValueError):
        make_space_information(PAPER, 0.0)


def test_query_type_is_the_problem_one() -> None:
    q = Query("x", np.zeros(3), np.ones(3))
    si = make_space_information(FREE)
    pdef = make_problem_definition(si, q)
    assert pdef.getStartStateCount() == 1


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_shared_simplification_gives_the_same_path_with_either_checker(seed) -> None:
    """The stage runs on the exact checker (cheap) with OMPL's own motion validator: same verdicts as FCL outside a
    1e-10 m band, so the same seeded simplifier makes the same choices and returns the same waypoints."""
    query = PAPER.query("paper")
    h = math.pi / 2
    path = np.array([query.start, [-h, -h, h], [-h, h, h], [0.3, h, h], query.goal])
    assert PAPER.scene.path_valid(path)
    exact = simplify_path(PAPER, path, None, seed=seed)
    fcl = simplify_path(PAPER, path, None, seed=seed, checker="fcl")
    np.testing.assert_array_equal(exact, fcl)
    assert path_length(exact) < path_length(path) - 0.5  # it did simplify


def _rrtconnect_path(problem, query: str, seed: int) -> np.ndarray:
    """A real path of the committed preset rrtconnect_exact (og.RRTConnect), planned as run ``seed`` of a suite."""
    planner, _, error = set_up(resolve_presets(["rrtconnect_exact"])[0], problem)
    assert planner is not None, error
    seed_ompl(seed)
    result = planner.solve(problem.query(query), 1.0, seed)
    assert result.solved
    return np.asarray(result.path, dtype=float)


def _simplified(problem, path: np.ndarray, seed: int, per_state: bool) -> tuple[np.ndarray, int]:
    """The harness's simplification of ``path`` (time limit 1 s, its seed) and the states it checked; per_state: on
    OMPL's DiscreteMotionValidator calling the exact checker's Python callback once per state (the former stage)."""
    si = make_space_information(problem, checker="exact", compiled_motions=False) if per_state else None
    problem.scene.reset_checks()
    out = simplify_path(problem, path, 1.0, seed=seed, si=si)
    return out, problem.scene.checks


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize(("problem", "query"), [(PAPER, "paper"), (PAPER, "alt_goal"), (BOXES_0, "random-000"),
                                                (BOXES_4, "random-000")], ids=["walls", "walls-alt", "boxes0", "boxes4"])
def test_compiled_motions_simplify_as_ompl_s_own_validator(problem, query, seed) -> None:
    """The stage's compiled motion checks (ExactMotionValidator) check the states OMPL's DiscreteMotionValidator
    checks, in its order, so the seeded PathSimplifier draws and decides the same: the same waypoints bit for bit,
    the same number of states checked, on real RRTConnect paths."""
    path = _rrtconnect_path(problem, query, seed)
    compiled, checks = _simplified(problem, path, seed, per_state=False)
    per_state, per_state_checks = _simplified(problem, path, seed, per_state=True)
    np.testing.assert_array_equal(compiled, per_state)
    assert checks == per_state_checks > 1000
    assert path_length(compiled) < path_length(path) - 0.1  # it did simplify
    np.testing.assert_array_equal(compiled[[0, -1]], path[[0, -1]])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_compiled_motions_repair_as_ompl_s_own_validator(seed) -> None:
    """A path whose inner waypoints are in the wall: the shortcuts fail, and PathGeometric::checkAndRepair resamples
    waypoints (UniformValidStateSampler::sampleNear, state checks between the motion checks); the same repaired path
    and checks either way."""
    query = PAPER.query("paper")
    path = np.array([query.start, [-0.3, -0.3, -0.3], [0.0, 0.0, 0.0], [0.3, 0.3, 0.3], query.goal])
    assert [PAPER.scene.is_valid(q) for q in path] == [True, False, False, False, True]
    compiled, checks = _simplified(PAPER, path, seed, per_state=False)
    per_state, per_state_checks = _simplified(PAPER, path, seed, per_state=True)
    np.testing.assert_array_equal(compiled, per_state)
    assert checks == per_state_checks
    assert PAPER.scene.path_valid(compiled)  # repaired


def test_the_simplifier_space_is_built_once_per_problem_and_checker() -> None:
    """simplifier_space reuses one SpaceInformation per problem and checker, whose verdicts stay those of a space
    built anew (also after the scene is re-posed); at most SIMPLIFIER_SPACES_KEPT are kept."""
    problem = load_problem(ROOT / "problems" / "paper_walls.toml")  # its own scene: re-posed below
    first = simplifier_space(problem)
    assert simplifier_space(problem) is first
    assert simplifier_space(problem, "fcl") is not first
    assert simplifier_space(FREE) is not first
    q = np.array([0.0, 0.0, 0.0])  # straight along +x: the tip at x = 3 m, through the wall at x = 1.25 m
    moved = [type(w)(point=(-3.5 * w.unit_normal[0], 0.0), normal=w.normal) for w in problem.scene.obstacles]
    for re_posed in (False, True):
        if re_posed:
            problem.scene.set_obstacles(moved)  # the scene's walls at x = +-3.5 m: q is free in the scene
        for checker in ("exact", "fcl"):
            cached = simplifier_space(problem, checker)
            fresh = make_space_information(problem, checker=checker)
            expected = re_posed and checker == "fcl"  # the exact checker reads the problem's obstacles
            assert cached.isValid(array_to_state(cached, q)) is fresh.isValid(array_to_state(fresh, q)) is expected
    for _ in range(SIMPLIFIER_SPACES_KEPT):
        simplifier_space(load_problem(ROOT / "problems" / "free_space.toml"))
    assert simplifier_space(problem) is not first  # pushed out by the newer ones, built anew


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_reused_simplifier_space_simplifies_as_a_fresh_one(seed) -> None:
    """The reused space holds no random state: the same seeded simplification, run twice in it (with another
    problem's in between), gives the waypoints and state checks a space built for the call gives."""
    path = _rrtconnect_path(PAPER, "paper", seed)
    fresh = make_space_information(PAPER, checker="exact")
    got = []
    for si in (None, None, fresh):
        simplify_path(BOXES_0, _rrtconnect_path(BOXES_0, "random-000", seed), 1.0, seed=seed)
        PAPER.scene.reset_checks()
        got.append((simplify_path(PAPER, path, 1.0, seed=seed, si=si), PAPER.scene.checks))
    for out, checks in got[:2]:
        np.testing.assert_array_equal(out, got[2][0])
        assert checks == got[2][1] > 1000
