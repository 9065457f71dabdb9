"""The planner contract's optional abilities (fluidbench.planning.contract): runtime-checkable protocols that real
planners have or lack by their methods, one return convention for set_obstacles (the time taken, s), and the dynamic
runner choosing a planner's policy by isinstance on them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from fluidbench.planning.contract import Planner, Reactive, Reposable
from fluidbench.planning.registry import resolve_presets
from fluidbench.world.problem import load_problem
from fluidbench.world.scene import Scene
from tests import ROOT
from tests.conftest import moving_scene


def _built(name, problem):
    planner = resolve_presets([name], ROOT / "planners")[0].build()
    planner.setup(problem)
    return planner


@pytest.mark.parametrize("name, reposable, reactive", [
    ("fluid", True, True), ("rrtconnect_exact", True, False), ("rrtconnect", True, False), ("straight", False, False),
])
def test_abilities_are_found_by_isinstance(walls, name, reposable, reactive):
    planner = _built(name, walls)
    assert isinstance(planner, Reposable) is reposable
    assert isinstance(planner, Reactive) is reactive


@pytest.mark.parametrize("name", ["fluid", "rrtconnect_exact"])
def test_set_obstacles_returns_the_time_taken_and_moves_what_the_planner_sees(name):
    """Both planners re-posed with the walls moved 0.6 m towards the base: set_obstacles returns a non-negative float
    (s), and a state with link 1 along +x (tip of link 1 at x = 1 m) that was free before now collides for the
    planner's own checks (the fluid planner's models, the OMPL planner's motion validator), as FCL says on a fresh
    Scene of the moved walls."""
    walls = load_problem(ROOT / "problems" / "paper_walls.toml")  # its own: an OMPL planner re-poses its scene
    planner = _built(name, walls)
    q = np.array([0.0, -np.pi / 2, -np.pi / 2])
    moved = tuple(dataclasses.replace(o, point=tuple(np.asarray(o.point) + 0.6 * np.asarray(o.normal)))
                  for o in walls.obstacles)
    assert walls.scene.is_valid(q) and not Scene(walls.arm, moved).is_valid(q)

    def free():
        return planner.distances(q)[0].min() >= 0 if name == "fluid" else planner.path_valid(q[None, :])

    before = free()
    took = planner.set_obstacles(moved)
    assert isinstance(took, float) and took >= 0.0
    assert before and not free()


def test_a_class_has_an_ability_by_its_methods_alone():
    class Turns:
        def set_obstacles(self, obstacles):
            return 0.0

    class Steers(Turns):
        def direction(self, q, goal, origin=None):
            return np.zeros(len(q)), 1.0

        def distances(self, q):
            return np.zeros(0), np.zeros((0, 3))

    assert isinstance(Turns(), Reposable) and not isinstance(Turns(), Reactive)
    assert isinstance(Steers(), Reactive)
    assert "from_params" in Planner.__dict__  # the contract names the constructor the registry calls


WALL = """
[[obstacles]]
type = "wall"
point = [1.6, 0.0]
normal = [-1.0, 0.0]
[obstacles.motion]
type = "linear"
velocity = [0.05, 0.0]
"""
"""A wall drifting away from the arm."""


def test_the_dynamic_runner_refuses_a_planner_without_the_reactive_ability(dynamic_folder):
    """The straight preset is not Reactive: its episode is an error row naming the protocol; the fluid preset runs
    (an outcome other than error)."""
    scene = moving_scene(WALL, 0.3, [-1.5, -1.5, -1.5], [-1.2, -1.5, -1.7], family="contract-test")
    _, out, _ = dynamic_folder(scene, "--planners", "straight,fluid", "--latency", "none")
    rows = pd.read_parquet(out / "episodes.parquet").set_index("preset")
    assert rows.loc["straight", "outcome"] == "error"
    assert "fluidbench.planning.contract.Reactive" in rows.loc["straight", "message"]
    assert rows.loc["fluid", "outcome"] != "error", rows.loc["fluid", "message"]
