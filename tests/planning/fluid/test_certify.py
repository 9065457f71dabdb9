"""The fluid planner's own collision checks: the compiled exact checker behind ``checker = "exact"`` and the
certification of every streamline step (``certify``) against FCL, on a box the obstacle models do not know about."""

import dataclasses
import tomllib

import numpy as np
import pytest

from fluidbench.bench.grading import recheck_fcl
from fluidbench.planning.contract import Status
from fluidbench.planning.fluid import FluidOptions, FluidPlanner
from fluidbench.planning.fluid.integrate import MESSAGES, Termination
from fluidbench.planning.registry import load_preset
from fluidbench.world.exact_checker import ExactChecker
from fluidbench.world.problem import parse_problem
from tests import ROOT

PAPER = ROOT / "problems" / "paper_walls.toml"


@pytest.fixture(scope="module")
def hidden_box(walls):
    """paper_walls plus a 6 cm box on the fluid path's link 3 halfway along: a sliver the models (built from the
    walls only) miss."""
    planner = load_preset(ROOT / "planners" / "fluid.toml").build()
    planner.setup(walls)
    path = planner.solve(walls.query("paper"), 5.0, 1).path
    q = path[len(path) // 2]
    joints = walls.arm.joint_positions(q)
    centre = 0.5 * (joints[-2] + joints[-1])
    data = tomllib.loads(PAPER.read_text(encoding="utf-8"))
    data["obstacles"].append({"type": "box", "center": [float(centre[0]), float(centre[1])], "size": [0.06, 0.06]})
    return parse_problem(data, source="<paper_walls + hidden box>")


def _fluid(checker: str, certify: bool) -> FluidPlanner:
    preset = load_preset(ROOT / "planners" / "fluid.toml").build()
    return FluidPlanner(dataclasses.replace(preset.options, checker=checker, certify=certify))


def _blind(walls, hidden_box, checker: str, certify: bool) -> FluidPlanner:
    """A fluid planner whose models see the walls only and whose checker sees the hidden box too."""
    planner = _fluid(checker, certify)
    planner.setup(walls)
    planner.problem = hidden_box
    if checker == "exact":
        planner._exact = ExactChecker(hidden_box)
    return planner


def test_path_checks_match_segment_by_segment(walls):
    """first_invalid_segment = the first segment ExactChecker.motion_valid rejects (itself tested against FCL in
    tests/world/test_exact_checker.py), with the same state count, on random polylines."""
    exact = ExactChecker(walls)
    rng = np.random.default_rng(7)
    lo, hi = np.asarray(walls.bounds.lower), np.asarray(walls.bounds.upper)
    seen = {True: 0, False: 0}
    for _ in range(60):
        start = rng.uniform(lo, hi)
        while not walls.scene.is_valid(start):
            start = rng.uniform(lo, hi)
        path = np.vstack([start, start + np.cumsum(rng.normal(scale=0.15, size=(6, 3)), axis=0)])
        walls.scene.reset_checks()
        index = exact.first_invalid_segment(path, 0.01)
        batch = walls.scene.checks
        walls.scene.reset_checks()
        one_by_one = next((i for i in range(len(path) - 1) if not exact.motion_valid(path[i], path[i + 1], 0.01)), -1)
        assert index == one_by_one
        assert batch == walls.scene.checks
        seen[index < 0] += 1
    assert seen[True] > 5 and seen[False] > 5  # both verdicts exercised


def test_first_invalid_segment_rejects_bad_input(walls):
    exact = ExactChecker(walls)
    with pytest.raises(ValueError, match="resolution"):
        exact.first_invalid_segment(np.zeros((2, 3)), 0.0)
    with pytest.raises(ValueError, match="shape"):
        exact.first_invalid_segment(np.zeros((2, 2)), 0.01)


def test_uncertified_path_goes_through_the_hidden_box(walls, hidden_box):
    """The premise: without certification the streamline crosses the box (FCL says so), as a solution."""
    result = _blind(walls, hidden_box, "exact", False).solve(hidden_box.query("paper"), 5.0, 1)
    assert result.status == Status.EXACT_SOLUTION
    assert not recheck_fcl(hidden_box, hidden_box.query("paper"), result.path, 10.0)[0]


@pytest.mark.parametrize("checker", ["exact", "fcl"])
def test_certified_path_never_crosses_what_the_checker_sees(walls, hidden_box, checker):
    """With certify, a rejected step is recovered (or reported): never an exact solution through the box."""
    result = _blind(walls, hidden_box, checker, True).solve(hidden_box.query("paper"), 5.0, 1)
    assert result.info["rejected_steps"] >= 1
    if result.status == Status.EXACT_SOLUTION:
        assert recheck_fcl(hidden_box, hidden_box.query("paper"), result.path, 1.0)[0]
    else:
        assert result.status == Status.APPROXIMATE_SOLUTION
        assert result.message == MESSAGES[Termination.CROSSED_OBSTACLE]
        assert hidden_box.scene.first_invalid(result.path, hidden_box.resolution_rad) is None


def test_exact_and_fcl_checkers_give_the_same_paper_path(walls):
    """checker only changes who answers the planner's own checks: same verdicts, so the same path."""
    paths = []
    for checker in ("fcl", "exact"):
        planner = _fluid(checker, True)
        planner.setup(walls)
        result = planner.solve(walls.query("paper"), 5.0, 1)
        assert result.status == Status.EXACT_SOLUTION and result.info["rejected_steps"] == 0
        paths.append(result.path)
    np.testing.assert_array_equal(paths[0], paths[1])


def test_unknown_checker_is_a_clear_error():
    with pytest.raises(ValueError, match="checker: must be one of"):
        FluidOptions(checker="bullet")
    with pytest.raises(ValueError, match="certify: must be true or false"):
        FluidOptions(certify=1)
