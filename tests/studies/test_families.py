"""Problem families: seeded and deterministic, valid labelled queries, and the geometric promises of each family."""

import tomllib

import numpy as np
import pytest

from fluidbench.studies.families import FAMILIES, generate_family
from fluidbench.world.problem import load_problem, load_problems
from fluidbench.world.scene import Box, Wall


def _scene(path):
    data = tomllib.loads(path.read_text())
    return data["arm"], data["obstacles"], [(q["start"], q["goal"]) for q in data["queries"]]


@pytest.mark.parametrize("family", [f for f in FAMILIES if f != "dynamic"])  # dynamic: its own test below
def test_family_is_seeded_and_valid(family, tmp_path):
    first = generate_family(family, 2, 5, tmp_path / "a", queries=2, label_budget_s=0.5)
    again = generate_family(family, 2, 5, tmp_path / "b", queries=2, label_budget_s=0.5)
    other = generate_family(family, 1, 6, tmp_path / "c", queries=2, label_budget_s=0.5)
    assert [_scene(p) for p in first] == [_scene(p) for p in again]
    assert _scene(first[0])[1] != _scene(other[0])[1]
    for problem in load_problems([tmp_path / "a"]):
        assert problem.family == family
        assert sum(bool(q.solvable) for q in problem.queries) >= 2 or len(problem.queries) == 6
        for q in problem.queries:
            assert problem.scene.is_valid(q.start) and problem.scene.is_valid(q.goal)
        l1 = problem.arm.links[0]
        for obstacle in problem.obstacles:
            if isinstance(obstacle, Wall):
                assert l1 + 0.1 <= obstacle.offset <= 0.9 * problem.arm.reach + 1e-9
            else:
                assert isinstance(obstacle, Box)
                if family == "boxes":  # the whole bounding circle lies beyond link 1's reach
                    assert np.linalg.norm(obstacle.center) - 0.5 * np.hypot(*obstacle.size) > l1
                else:  # a long thin box: its near face lies beyond link 1's reach
                    across = np.array([-np.sin(obstacle.yaw), np.cos(obstacle.yaw)])
                    assert abs(np.dot(obstacle.center, across)) - 0.5 * obstacle.size[1] > l1


def test_narrow_gap_is_barely_wider_than_the_arm(tmp_path):
    (path,) = generate_family("narrow", 1, 3, tmp_path, queries=1, label_budget_s=0.5)
    problem = load_problems([path])[0]
    a, b = problem.obstacles
    gap = np.linalg.norm(np.subtract(a.center, b.center)) - 0.5 * (a.size[0] + b.size[0])
    assert problem.arm.width + 0.04 <= gap <= problem.arm.width + 0.12


def test_unknown_family_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="unknown family"):
        generate_family("spirals", 1, 1, tmp_path)


def test_dynamic_family_is_seeded_moving_and_loads(tmp_path):
    from fluidbench.studies.families import DYNAMIC_KINDS, generate_dynamic

    a = generate_dynamic(5, 3, tmp_path / "a")
    b = generate_dynamic(5, 3, tmp_path / "b")
    assert [p.read_bytes() for p in a] == [p.read_bytes() for p in b]
    problems = [load_problem(p) for p in a]
    assert all(p.is_dynamic and p.family == "dynamic" for p in problems)
    assert [p.name.split("-", 3)[3] for p in problems] == list(DYNAMIC_KINDS)
    assert generate_dynamic(1, 4, tmp_path / "c")[0].read_bytes() != a[0].read_bytes()
