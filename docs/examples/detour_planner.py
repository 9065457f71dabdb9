"""A planner written against fluidbench's contract: the straight segment, else a detour through one random waypoint."""

import time

import numpy as np

from fluidbench import PlanResult, Status


class DetourPlanner:
    """Straight line if it is free, else start -> w -> goal through a random free waypoint w (first solution)."""

    name = "detour"   # the `preset` column when the class is given directly
    checker = "fcl"   # what it checks with: the problem's FCL scene (the `checker` column)

    def setup(self, problem):
        self.problem = problem  # per-problem work goes here (timed as setup_s)

    def solve(self, query, budget_s, seed):
        scene, bounds = self.problem.scene, self.problem.bounds
        step = self.problem.resolution_rad  # motion checks at the problem's resolution, rad
        if scene.motion_valid(query.start, query.goal, step):
            return PlanResult(Status.EXACT_SOLUTION, np.stack([query.start, query.goal]))
        rng = np.random.default_rng(seed)  # every random draw from the run's seed
        deadline = time.perf_counter() + budget_s  # the budget, s
        while time.perf_counter() < deadline:
            w = rng.uniform(bounds.lower, bounds.upper)
            if scene.is_valid(w) and scene.motion_valid(query.start, w, step) and scene.motion_valid(w, query.goal, step):
                return PlanResult(Status.EXACT_SOLUTION, np.stack([query.start, w, query.goal]))
        return PlanResult(Status.TIMEOUT, message=f"no free detour in {budget_s:g} s")
