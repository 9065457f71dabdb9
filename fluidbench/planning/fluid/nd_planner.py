"""The n-link fluid planner behind the planner contract: what the `fluid` presets plan arms of more than 3 links with.

:mod:`fluidbench.planning.fluid.nd_field` (walls only, bounded joints; docs/design.md, "The flow in n dimensions")
set up once per problem (the models of every wall's joint sets and their periodic images, timed as setup_s) and
solved per query (sources and sinks placed, the field integrated, every motion certified by the exact checker at
the preset's resolution). A problem the models do not cover (a box, disk or polygon; a continuous joint; link 1
reaching a wall) is refused at setup and every solve returns INFEASIBLE "model not applicable: ...", as the 3-D
planner does. The solve is deterministic: the seed is not used.
"""

from __future__ import annotations

import time

import numpy as np

from fluidbench.planning.contract import PlanResult, Status
from fluidbench.planning.fluid.nd_field import REACHED, NdModels, build_models, plan, plan_among, two_walls
from fluidbench.world.exact_checker import pack_world, state_free
from fluidbench.world.problem import Problem, Query
from fluidbench.world.scene import Wall

__all__ = ["NdFluidPlanner"]

_warmed = [False]  # the kernels compiled (or loaded from numba's cache) in this process


def _warm_up() -> None:
    """Compile the n-D kernels once per process, in setup (timed as setup_s), not in the first solve: a short plan
    on the 4-link two-walls scene (the kernels' types do not depend on the number of links)."""
    if not _warmed[0]:
        arm, walls = two_walls(4)
        plan(arm, walls, np.full(4, -np.pi), np.full(4, np.pi), np.full(4, 1.5), np.full(4, 1.6))
        _warmed[0] = True


class NdFluidPlanner:
    """Walls-only fluid planning for an n-link arm (any n >= 2), motions certified at ``resolution_rad`` (rad)."""

    checker = "exact"

    def __init__(self, resolution_rad: float, name: str = "fluid") -> None:
        if not (np.isfinite(resolution_rad) and resolution_rad > 0):
            raise ValueError(f"resolution_rad: must be a positive number, not {resolution_rad!r}")
        self.name = name
        self.resolution_rad = float(resolution_rad)
        self.problem: Problem | None = None
        self.models: NdModels | None = None
        self.not_applicable = ""

    def setup(self, problem: Problem) -> None:
        """Build the models of the problem's walls, or record why none applies."""
        self.problem = problem
        self.world = pack_world(problem.arm, list(problem.obstacles))
        self.models, self.not_applicable = None, ""
        others = [f"obstacles[{i}] is a {o.TYPE}" for i, o in enumerate(problem.obstacles) if not isinstance(o, Wall)]
        if others:
            self.not_applicable = f"{others[0]}: the fluid planner models walls only for {problem.arm.dof} links"
        elif any(problem.bounds.wrap):
            self.not_applicable = "continuous (wrap) joints"
        else:
            try:
                self.models = build_models(problem.arm.links, problem.arm.width, list(problem.obstacles),
                                           problem.bounds.lower, problem.bounds.upper)
            except ValueError as error:
                self.not_applicable = str(error).removeprefix("model not applicable: ")
            else:
                _warm_up()

    def solve(self, query: Query, budget_s: float, seed: int) -> PlanResult:
        """Integrate the n-D field from query.start to query.goal; a path found after budget_s seconds is a TIMEOUT."""
        if self.problem is None:
            raise RuntimeError("setup(problem) must be called before solve")
        began = time.perf_counter()
        start, goal = np.asarray(query.start, float), np.asarray(query.goal, float)
        if not state_free(start, self.world):
            return PlanResult(Status.INVALID_START, message="start is in collision")
        if not state_free(goal, self.world):
            return PlanResult(Status.INVALID_GOAL, message="goal is in collision")
        if self.models is None:
            return PlanResult(Status.INFEASIBLE, message=f"model not applicable: {self.not_applicable}")
        lower, upper = np.asarray(self.problem.bounds.lower, float), np.asarray(self.problem.bounds.upper, float)
        try:
            result = plan_among(self.models, self.world, lower, upper, start, goal, self.resolution_rad)
        except ValueError as error:
            return PlanResult(Status.INFEASIBLE, message=str(error))
        info = {"models": float(result.models), "steps": float(len(result.path))}
        if time.perf_counter() - began > budget_s:
            return PlanResult(Status.TIMEOUT, result.path, info=info, message=f"over the {budget_s:g} s budget")
        if result.solved:
            return PlanResult(Status.EXACT_SOLUTION, result.path, info=info)
        why = result.message if result.code != REACHED else "a motion the exact checker rejects"
        return PlanResult(Status.APPROXIMATE_SOLUTION, result.path, info=info, message=why)
