"""The `straight` preset (fluidbench.planning.straight): the straight segment or INFEASIBLE, checked at the
problem's resolution, the short way round on wrapped joints; no parameters."""

import math
import tomllib

import numpy as np
import pytest

from fluidbench.planning.contract import Status
from fluidbench.planning.registry import PresetError, load_preset
from fluidbench.planning.straight import StraightPlanner
from fluidbench.world.problem import Query, load_problem, parse_problem
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")


def test_the_preset_builds_the_straight_planner():
    preset = load_preset(ROOT / "planners" / "straight.toml")
    assert preset.algorithm == "fluidbench.planning.straight:StraightPlanner" and not preset.anytime
    assert isinstance(preset.build(), StraightPlanner) and preset.checker == "fcl"


def test_a_param_is_an_error_naming_it(tmp_path):
    path = tmp_path / "straighter.toml"
    path.write_text('impl = "fluidbench.planning.straight:StraightPlanner"\n[params]\nstep = 0.1\n', encoding="utf-8")
    with pytest.raises(PresetError, match="params: unknown param 'step'"):
        load_preset(path)


def test_it_checks_the_segment_at_the_problems_resolution():
    """A segment that clips a wall between states 0.34 rad apart: free at resolution 0.4 rad, not at 0.01 rad."""
    planner = StraightPlanner()
    coarse = parse_problem({**tomllib.loads((ROOT / "problems" / "paper_walls.toml").read_text()),
                            "resolution_rad": 0.4})
    query = Query("q", [2.7, 1.9, -1.27], [3.04, 1.8, -1.51])
    for problem, solved in ((coarse, True), (PAPER, False)):
        planner.setup(problem)
        before = problem.scene.checks
        result = planner.solve(query, 1.0, 1)
        assert result.solved is solved and problem.scene.checks > before
        if solved:
            np.testing.assert_array_equal(result.path, [query.start, query.goal])
        else:
            assert result.status == Status.INFEASIBLE and result.path is None
            assert result.message == "the straight segment collides (checked every 0.01 rad)"


def test_on_a_wrapped_joint_it_takes_the_short_way():
    """Link 1 from 3.0 to -3.0 rad: across pi (0.28 rad), not through 0 where a wall at x = 2.5 m blocks the arm."""
    text = ('name = "w"\n[arm]\nlinks = [1.0, 1.0]\n[bounds]\nlower = [-3.141592653589793, -3.141592653589793]\n'
            'upper = [3.141592653589793, 3.141592653589793]\nwrap = [true, false]\n[[obstacles]]\ntype = "wall"\n'
            'point = [1.5, 0.0]\nnormal = [-1.0, 0.0]\n[[queries]]\nname = "q"\nstart = [3.0, 3.0]\ngoal = [-3.0, 3.0]\n')
    problem = parse_problem(tomllib.loads(text))
    planner = StraightPlanner()
    planner.setup(problem)
    result = planner.solve(problem.queries[0], 1.0, 1)
    assert result.solved
    np.testing.assert_allclose(result.path, [[3.0, 3.0], [2 * math.pi - 3.0, 3.0]])
