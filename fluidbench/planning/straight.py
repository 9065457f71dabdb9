"""StraightPlanner: the straight C-space segment start -> goal, or a failure (the `straight` preset, docs/planners.md).

The sanity baseline of the suite: any query it solves (and the strict re-check accepts) is `trivial`
(docs/problems.md, "Witnesses and tiers"). It checks the segment with the problem's Scene (FCL) at the problem's
resolution, as a planner's own checks are counted (``problem.scene.checks``); on wrapped joints the segment is the
shortest arc. It has no parameters.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from fluidbench.planning.contract import PlanResult, Status
from fluidbench.world.difficulty import straight_end

if TYPE_CHECKING:
    from fluidbench.world.problem import Problem, Query


class StraightPlanner:
    """Returns [start, goal] as EXACT_SOLUTION when the straight segment is collision-free, else INFEASIBLE."""

    def __init__(self, name: str = "straight") -> None:
        self.name = name
        self.problem: Problem | None = None

    @classmethod
    def from_params(cls, name: str, params: dict[str, Any]) -> StraightPlanner:
        """Build from a preset's [params] table, which must be empty (ValueError naming an unknown param)."""
        if params:
            raise ValueError(f"unknown param {sorted(params)[0]!r} (the straight planner takes none)")
        return cls(name)

    def setup(self, problem: Problem) -> None:
        """Nothing to precompute: keep the problem."""
        self.problem = problem

    def solve(self, query: Query, budget_s: float, seed: int) -> PlanResult:
        """Check the straight segment at the problem's resolution (rad); the budget and seed are not needed."""
        if self.problem is None:
            raise RuntimeError("setup(problem) must be called before solve")
        began = time.perf_counter()
        scene, resolution = self.problem.scene, self.problem.resolution_rad
        if not scene.is_valid(query.start):
            return PlanResult(Status.INVALID_START, message="start is in collision")
        if not scene.is_valid(query.goal):
            return PlanResult(Status.INVALID_GOAL, message="goal is in collision")
        end = straight_end(query.start, query.goal, self.problem.bounds.wrap)
        if not scene.motion_valid(query.start, end, resolution):
            return PlanResult(Status.INFEASIBLE, message=f"the straight segment collides (checked every "
                                                         f"{resolution:g} rad)")
        return PlanResult(Status.EXACT_SOLUTION, np.array([query.start, end]),
                          first_solution_s=time.perf_counter() - began)
