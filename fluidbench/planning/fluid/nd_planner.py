"""The n-link fluid planner behind the planner contract: what the `fluid` presets plan arms of more than 3 links with.

:mod:`fluidbench.planning.fluid.nd_field` (bounded joints; docs/design.md, "The flow in n dimensions") set up once
per problem (the models of every wall's joint sets and their periodic images, link 1's slabs, the table blocks of
every convex part of a box, disk or polygon; timed as setup_s) and solved per query (sources and sinks placed, the
field integrated, every motion certified by the exact checker at the preset's resolution; where the path meets a
bounded obstacle a ray-cast piece covering the contact joins the models and the integration goes on from there:
fluid.nd_pieces). A problem the models do not cover (a continuous joint) is refused at setup and every solve
returns INFEASIBLE "model not applicable: ...", as the 3-D planner does. Every state the exact checker tests is
counted in the problem's Scene.checks (the `checks` column), as the 3-link planner counts its own. The solve is
deterministic: the seed is not used.
"""

from __future__ import annotations

import time

import numpy as np

from fluidbench.planning.contract import PlanResult, Status
from fluidbench.planning.fluid.nd_field import REACHED, NdModels, build_models, plan, plan_among, two_walls
from fluidbench.world.exact_checker import pack_world, state_free
from fluidbench.world.problem import Problem, Query
from fluidbench.world.scene import Disk

__all__ = ["NdFluidPlanner"]

_warmed = [False]  # the kernels compiled (or loaded from numba's cache) in this process


def _warm_up() -> None:
    """Compile the n-D kernels once per process, in setup (timed as setup_s), not in the first solve: a short plan
    on the 4-link two-walls scene with a disk in its way (a piece is added; the kernels' types do not depend on the
    number of links)."""
    if not _warmed[0]:
        arm, walls = two_walls(4)
        plan(arm, [*walls, Disk((0.0, 2.2), 0.2)], np.full(4, -np.pi), np.full(4, np.pi), np.full(4, 1.2),
             np.full(4, 1.9))
        _warmed[0] = True


class NdFluidPlanner:
    """Fluid planning for an n-link arm (any n >= 2), motions certified at ``resolution_rad`` (rad)."""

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
        """Build the models of the problem's obstacles, or record why none applies."""
        self.problem = problem
        self.world = pack_world(problem.arm, list(problem.obstacles))
        self.models, self.not_applicable = None, ""
        if any(problem.bounds.wrap):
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
        start, goal = np.array(query.start, float), np.array(query.goal, float)  # writable: one kernel type
        self.problem.scene.checks += 2  # the start and goal checks below
        if not state_free(start, self.world):
            return PlanResult(Status.INVALID_START, message="start is in collision")
        if not state_free(goal, self.world):
            return PlanResult(Status.INVALID_GOAL, message="goal is in collision")
        if self.models is None:
            return PlanResult(Status.INFEASIBLE, message=f"model not applicable: {self.not_applicable}")
        lower, upper = np.asarray(self.problem.bounds.lower, float), np.asarray(self.problem.bounds.upper, float)
        try:
            result = plan_among(self.models, self.world, lower, upper, start, goal, self.resolution_rad,
                                deadline=began + budget_s)
        except ValueError as error:
            return PlanResult(Status.INFEASIBLE, message=str(error))
        self.problem.scene.checks += result.checks
        info = {"models": float(result.models), "steps": float(len(result.path)), "pieces": float(result.pieces)}
        if time.perf_counter() - began > budget_s:
            return PlanResult(Status.TIMEOUT, result.path, info=info, message=f"over the {budget_s:g} s budget")
        if result.solved:
            return PlanResult(Status.EXACT_SOLUTION, result.path, info=info)
        why = result.message if result.code != REACHED else "a motion the exact checker rejects"
        return PlanResult(Status.APPROXIMATE_SOLUTION, result.path, info=info, message=why)
